"""``trustgame simulate``: simulated participants play the whole study through the Protocol and Recorder."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from trustgame.cli import CliError
from trustgame.cli._common import (
    add_check_failure_rate,
    add_override_args,
    add_population_arg,
    add_sessions_dir,
    add_study_args,
    fixed_order,
    load_population_arg,
    load_study_arg,
    user_errors,
)
from trustgame.cli._progress import Progress, jobs, jobs_argument

HELP = "Simulated participants play all three strategies (counterbalanced) and write full session folders (sim)."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--participants", type=int, default=12, metavar="N", help="number of simulated participants")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--human-wh", type=float, metavar="W", help="true health weight of every participant (default: drawn from the population)")
    g.add_argument("--human-wh-dist", metavar="DIST", help="draw true health weights, e.g. beta:2,2 or uniform:0.2,0.9")
    p.add_argument("--human-kappa", type=float, metavar="K",
                   help="every simulated participant's own rationality κ (default: drawn from the population)")
    add_population_arg(p)
    p.add_argument("--seed", type=int, default=1, help="seed of the simulated participants (default 1)")
    add_sessions_dir(p, "the sessions folder to write to", old=("--out",))
    add_check_failure_rate(p)
    jobs_argument(p, "participants")
    add_study_args(p, sessions=False)
    add_override_args(p)


def run(args: argparse.Namespace) -> int:

    from trustgame.engine import sample_participants
    from trustgame.parallel import ordered_map

    if args.participants < 1:
        raise CliError(f"--participants: must be ≥ 1 (got {args.participants})")
    study = load_study_arg(args, time_scale=0.0)
    population = load_population_arg(args)
    people = sample_participants(args.participants, seed=args.seed, population=population)
    root = args.sessions_dir
    fixed = fixed_order(args, study)
    tasks = [(study, population, root, p, args.seed, args.check_failure_rate, fixed) for p in people]
    rows = []
    with Progress(len(people), "simulate", unit="participants") as bar, \
            ordered_map(min(jobs(args), len(tasks))) as pmap:
        for participant_rows in pmap(_play_one, tasks):  # each participant is seeded on its own: any --jobs
            rows.extend(participant_rows)
            bar.advance()
    print(f"wrote {len(people)} session folders under {root / 'sim'} (population: {population.name})")
    print(summary_table(rows))
    return 0


def _play_one(task) -> list[dict[str, str]]:
    """One simulated participant's whole session (in a worker process when ``--jobs`` > 1)."""
    from trustgame.study.protocol import Protocol
    from trustgame.study.simdriver import SimulatedDriver, participant_record, play_through

    study, population, root, p, seed, check_failure_rate, fixed = task
    pid = f"sim{seed}_{p.index + 1:04d}"
    with user_errors():
        proto = Protocol.start(study, root, pid, "sim", order=p.index % len(study.orders) if fixed is None else fixed,
                               simulated=participant_record(p, seed, population.name))
    try:
        play_through(proto, SimulatedDriver(study.model, p, seed=seed, check_failure_rate=check_failure_rate,
                                            population=population))
    finally:
        proto.close()
    return mission_rows(proto.session_dir)


def mission_rows(session_dir) -> list[dict[str, str]]:
    """The missions.csv rows of a session folder."""
    from trustgame.study.reader import read_table
    from trustgame.study.schema import MISSIONS_FILE

    return list(read_table(session_dir, MISSIONS_FILE).rows)


def summary_table(rows: list[dict[str, str]]) -> str:
    """Per-strategy means of missions.csv's agreements, mean and end trust (shown 0..1, as the analysis
    does), final health and time."""
    from trustgame.engine import STRATEGIES
    from trustgame.engine.config import rating_to_unit

    def same(x: float) -> float:
        return x

    cols: list[tuple[str, str, Callable[[float], float]]] = [
        ("agreements", "agreements", same), ("mean trust", "mean_trust", rating_to_unit),
        ("end trust", "end_trust", rating_to_unit), ("final health", "final_health", same),
        ("time", "time_spent", same)]
    lines = [f"{'strategy':<22}" + "".join(f"{c[0]:>14}" for c in cols) + f"{'n':>5}"]
    for s in STRATEGIES:
        sel = [r for r in rows if r["strategy"] == s]
        if not sel:
            continue
        vals = [to(sum(float(r[key]) for r in sel) / len(sel)) for _, key, to in cols]
        lines.append(f"{s:<22}" + "".join(f"{v:>14.2f}" for v in vals) + f"{len(sel):>5}")
    return "\n".join(lines)
