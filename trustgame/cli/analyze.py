"""``trustgame analyze``: sessions (or any long-format CSV) → RM-ANOVA results table, report.md, figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = "Analyse sessions: repeated-measures ANOVAs per measure, report.md and PNG figures."

DEFAULT_OUT = "analysis_out"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sessions_dir", nargs="?", default="sessions", metavar="SESSIONS_DIR",
                        help="folder holding real/ pilot/ sim/ (default: sessions)")
    parser.add_argument("--include", default="", metavar="MODES",
                        help="also analyse these run modes, comma-separated: pilot,sim (real is always read)")
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                        help=f"where report.md, measures.csv and figures go (default: ./{DEFAULT_OUT})")
    parser.add_argument("--json", action="store_true", help="print the results as one JSON object on stdout")
    table = parser.add_argument_group("any long-format table instead of sessions")
    table.add_argument("--table", metavar="FILE.csv", help="long-format CSV, one row per subject × level")
    table.add_argument("--dv", metavar="COL", help="dependent-variable column")
    table.add_argument("--within", metavar="COL", help="within-subject factor column")
    table.add_argument("--subject", metavar="COL", help="subject column")
    table.add_argument("--levels", metavar="A,B,...", help="order of the within levels (default: as they appear)")


def _check_out_dir(out: Path, sessions_dir: Path | None) -> None:
    """Results never go inside the sessions folder (participant data stays untouched)."""
    if sessions_dir is None:
        return
    o, s = out.resolve(), sessions_dir.resolve()
    if o == s or s in o.parents:
        from trustgame.cli import CliError

        raise CliError(f"--out {out} is inside the sessions folder {sessions_dir}; choose a folder outside it")


def run(args: argparse.Namespace) -> int:
    from trustgame.analysis.pipeline import analyze_sessions, analyze_table
    from trustgame.analysis.report import UNTESTABLE, fmt_test, testable
    from trustgame.analysis.sessions import parse_include
    from trustgame.cli import CliError

    out_dir = Path(args.out)
    if args.table:
        missing = [f"--{n}" for n in ("dv", "within", "subject") if not getattr(args, n)]
        if missing:
            raise CliError(f"--table needs {', '.join(missing)}")
        _check_out_dir(out_dir, Path(args.sessions_dir) if Path(args.sessions_dir).is_dir() else None)
        levels = [x.strip() for x in args.levels.split(",") if x.strip()] if args.levels else None
        result = analyze_table(args.table, args.dv, args.within, args.subject, out_dir, levels)
    else:
        root = Path(args.sessions_dir)
        _check_out_dir(out_dir, root)
        result = analyze_sessions(root, parse_include(args.include), out_dir)

    info = sys.stderr if args.json else sys.stdout
    all_excl = list(result.exclusions) + [e for o in result.outcomes.values() for e in o.dropped]
    for e in result.exclusions:
        print(f"excluded {e.subject}: {e.reason}", file=info)
    for o in result.outcomes.values():
        for e in o.dropped:
            print(f"excluded {e.subject} from {e.measure}: {e.reason}", file=info)
    if args.json:
        print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    else:
        print(f"{len(result.subjects)} participant(s) analysed, {len(all_excl)} exclusion(s)")
        width = max(len(k) for k in result.outcomes)
        for key, o in result.outcomes.items():
            if o.result is None:
                text = o.message
            elif not testable(o.result):
                text = f"not testable: {UNTESTABLE}"
            else:
                text = fmt_test(o.result)
            print(f"  {key:<{width}}  {text}")
    print(f"report: {result.report_path}" + (f" (+ {len(result.figure_paths)} figure(s))" if result.figure_paths else ""),
          file=info)
    if all(o.result is None for o in result.outcomes.values()):
        raise CliError("no measure could be analysed: " + "; ".join(o.message or "" for o in result.outcomes.values()), code=1)
    return 0
