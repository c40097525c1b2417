"""`trustgame check STUDY.toml`: validate a study file and summarise its design.

Exit 0: valid (a one-screen summary follows); 1: invalid (every problem with its key path and what is
allowed); 2: the file is missing or unreadable.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

HELP = "Validate a study file (every problem with its key path) and summarise its design."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from trustgame.cli._common import add_override_args

    parser.add_argument("study", nargs="?", type=Path, default=None,
                        help="study file (default: the shipped assets/studies/default.toml)")
    add_override_args(parser)


def non_learner_lines(m) -> list[str]:
    """What the non-learner can recommend under this model, and the options that change it."""
    from trustgame.engine import non_learner_never_uses_robot

    wr, hl, tc = m.robot_wh, m.reward_health, m.reward_time
    if not non_learner_never_uses_robot(m):
        return [f"non-learner  can recommend the armored robot: with w_r = {wr:g}, w_r·hl > (1 − w_r)·tc"]
    return [(f"non-learner  never recommends the armored robot: with w_r = {wr:g}, hl = {hl:g}, tc = {tc:g} "
             "the robot's"),
            (f"             time cost (1 − w_r)·tc = {(1 - wr) * tc:g} is never below the health cost it saves, "
             f"w_r·hl·d ≤ {wr * hl:g}"),
            (f"             (the paper's design). To change it raise model.robot_wh above {tc / (hl + tc):.3g}; "
             "an informed"),
            "             model.irl_prior = [a, b] moves only the learners' prior, so set robot_wh to its mean too"]


def summary(cfg) -> str:
    """A one-screen description of a valid study (a variant's overrides listed under its file)."""
    from trustgame.study.overrides import toml_value

    m, ui = cfg.model, cfg.texts.ui
    threats = (f"{m.threats} threats per mission" if m.threats is not None
               else f"threat probability {m.threat_rate} per site")
    lines = [
        f"study        {cfg.name} (version {cfg.version}), seed {cfg.seed}",
        f"file         {cfg.path}",
        *(f"{'overrides' if i == 0 else '':<13}{o.key} = {toml_value(o.value)}" for i, o in enumerate(cfg.overrides)),
        f"hash         {cfg.study_hash[:16]}" + (" (of this variant)" if cfg.variant else ""),
    ]
    if cfg.description:
        lines.append(f"             {cfg.description[:88]}{'…' if len(cfg.description) > 88 else ''}")
    lines += [
        f"missions     {cfg.missions} × {m.n_sites} sites, {threats}, prior threat d̄ = {m.threat_prior:.3f}",
        f"strategies   {', '.join(cfg.strategies)}",
        *(non_learner_lines(m) if "non_learner" in cfg.strategies else []),
        f"design       {cfg.counterbalancing.design}: {len(cfg.orders)} orders",
    ]
    for k, order in enumerate(cfg.orders):
        lines.append(f"  order {k}    {' → '.join(order)}")
    lines += [
        (f"model        κ = {m.kappa}, γ = {m.gamma}, grid {m.grid_size}, robot w_r = {m.robot_wh}, "
         f"hl = {m.reward_health}, tc = {m.reward_time}"),
        (f"             health {m.health_start:g} − {m.health_penalty:g} per unprotected threat, "
         f"+{m.time_penalty:g} time units per robot use, rating step {m.rating_step}"),
        f"             drone Beta{m.drone_beta_threat} if threat, Beta{m.drone_beta_clear} if clear",
        (f"timing       search {cfg.timing.search_s_robot} s with robot, {cfg.timing.search_s_no_robot} s without, "
         f"time_scale {cfg.timing.time_scale:g}"),
        "practice     " + (f"1 site, drone reading {cfg.practice.drone_threat:.2f}, threat "
                            f"{'present' if cfg.practice.threat_present else 'absent'}, recommendation "
                            f"{cfg.practice.recommendation}" if cfg.practice.enabled else "none"),
        f"texts        consent, {len(cfg.texts.instructions)} instruction pages, break, end",
        (f"UI text      language {ui.language}, {cfg.texts.sources.get('ui') or 'shipped (assets/text/ui.toml)'}; "
         f"keys {ui.key('yes').upper()} = yes, {ui.key('no').upper()} = no"),
        f"look         theme {cfg.ui.theme}, choices {cfg.ui.choice_style}",
        "questionnaires after each mission:",
    ]
    for q in cfg.questionnaires:
        kinds = sorted({i.type for i in q.items})
        checks = len(q.items) - len(q.scored_items)
        lines.append(f"  {q.id:<20} {len(q.scored_items)} items ({', '.join(kinds)})"
                     + (f" + {checks} attention check{'s' if checks > 1 else ''}" if checks else "") + f"  {q.title}")
    if not cfg.questionnaires:
        lines.append("  (none)")
    limit = cfg.exclusions.max_failed_checks
    lines.append("exclusions   incomplete session, failed verification"
                 + (f", failed attention checks (more than {limit})" if limit is not None else ""))
    if cfg.recruitment is not None:
        lines += recruitment_lines(cfg.recruitment)
    return "\n".join(lines)


def recruitment_lines(rec) -> list[str]:
    """What a panel link does, and what the panel gets back (said plainly when nothing is handed back)."""
    kept = ", ".join(rec.keep) if rec.keep else "no other parameters"
    lines = [f"recruitment  {rec.panel}: participant ID = {rec.id_prefix or ''}<{rec.id_param}>, keeps {kept}"]
    for what, completed in (("completion", True), ("withdraw", False)):
        handoff = rec.handoff(completed, "<participant>", {"params": {rec.id_param: f"<{rec.id_param}>"}})
        if handoff is None:
            lines.append(f"  {what:<11} nothing handed back to the panel"
                         + (" (set completion_code)" if completed else ""))
            continue
        lines.append(f"  {what:<11} code {handoff.code or '(none)'}"
                     + (f", link {handoff.url}" if handoff.url else "")
                     + (f", redirect after {handoff.redirect_s:g} s" if handoff.redirect_s is not None else ""))
    return lines


def run(args: argparse.Namespace) -> int:
    from trustgame.cli import CliError
    from trustgame.cli._common import overrides_arg
    from trustgame.resources import default_study_path
    from trustgame.study.config import load_study, validate_study
    from trustgame.study.printable import printable

    path: Path = args.study if args.study is not None else default_study_path()
    if not path.exists():
        raise CliError(f"study file not found: {path}")
    if not path.is_file():
        raise CliError(f"not a study file (it is a folder or device): {path}")
    if not os.access(path, os.R_OK):
        raise CliError(f"study file is not readable: {path}")
    args.study = path
    overrides = overrides_arg(args)
    with_them = f" with {len(overrides)} override{'s' if len(overrides) != 1 else ''}" if overrides else ""
    problems = validate_study(path, overrides)
    if problems:
        print(f"{path}{with_them}: {len(problems)} problem{'s' if len(problems) != 1 else ''}")
        for p in problems:  # a message may quote the file
            print(printable(f"  {p.key_path or '(file)'}: {p.message}"))
        return 1
    print(f"{path}{with_them}: valid")
    print(printable(summary(load_study(path, overrides)), multiline=True))
    return 0
