"""``trustgame pilot``: try the study as a researcher (data to sessions/pilot, researcher panel)."""

from __future__ import annotations

import argparse
from datetime import datetime

from trustgame.cli._common import add_override_args, add_study_args

HELP = "Pilot the study: same game, data to sessions/pilot, researcher panel on 'r', 's' skips waits."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--participant", metavar="ID", help="pilot participant ID (default: pilot_<date>_<time>)")
    add_study_args(p)
    p.add_argument("--order", type=int, metavar="K", help="force counterbalancing order K")
    p.add_argument("--time-scale", type=float, metavar="X", help="multiply the real search waits (0 = none)")
    add_override_args(p)


def run(args: argparse.Namespace) -> int:
    from trustgame.cli.play import launch

    if not args.participant:
        args.participant = datetime.now().strftime("pilot_%Y%m%d_%H%M%S")
    args.locked = False
    return launch(args, pilot=True)
