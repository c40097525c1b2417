"""Read session folders (data contract, architecture.md §3) into tidy pandas frames.

Only completed sessions of participants who did not withdraw are analysed; every other session (and
every participant with nothing analysable) is listed as an :class:`Exclusion` with its reason, so the
report can print who was left out — exclusions are never silent.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from trustgame.analysis.long_format import Exclusion

RUN_MODES: tuple[str, ...] = ("real", "pilot", "sim")
"""Subfolders of the sessions directory; analysis reads ``real`` unless told otherwise."""

SESSION_FILES: tuple[str, ...] = ("session.json", "trials.csv", "missions.csv", "questionnaires.csv")

TRIAL_COLUMNS_USED = ("participant_id", "mission", "strategy", "site", "agreed", "trust_after", "agent_wh_mean")
MISSION_COLUMNS_USED = ("participant_id", "mission", "strategy", "preference_health", "final_health", "time_spent")
QUESTIONNAIRE_COLUMNS_USED = ("participant_id", "mission", "strategy", "instrument", "item_id", "response")

MODEL_DEFAULTS: dict[str, float] = {"n_sites": 40, "time_penalty": 10.0, "health_start": 100.0}
"""Used when a session's ``config.model`` lacks a key (older or hand-made sessions)."""


@dataclass
class SessionData:
    """Tidy frames of the analysed sessions plus every exclusion.

    ``subject`` identifies a participant across frames: the participant id, prefixed by the run mode
    when several run modes are loaded (bots in ``sim/`` and people in ``real/`` may share ids).
    """

    sessions: pd.DataFrame
    trials: pd.DataFrame
    missions: pd.DataFrame
    questionnaires: pd.DataFrame
    exclusions: list[Exclusion] = field(default_factory=list)
    run_modes: tuple[str, ...] = ("real",)


def parse_include(text: str | None) -> tuple[str, ...]:
    """``--include pilot,sim`` → ("real", "pilot", "sim"); "real" is always read."""
    modes = ["real"]
    for part in (text or "").split(","):
        part = part.strip()
        if not part:
            continue
        if part not in RUN_MODES:
            raise ValueError(f"--include: unknown run mode {part!r} (choose from {', '.join(RUN_MODES)})")
        if part not in modes:
            modes.append(part)
    return tuple(modes)


def _read_session_json(folder: Path) -> dict[str, Any]:
    with open(folder / "session.json", encoding="utf-8") as fh:
        meta = json.load(fh)
    if not isinstance(meta, dict):
        raise ValueError("session.json is not an object")
    return meta


def _model_value(meta: dict[str, Any], key: str) -> float:
    model = (meta.get("config") or {}).get("model") or {}
    value = model.get(key)
    return float(value) if value is not None else float(MODEL_DEFAULTS[key])


def _read_csv(folder: Path, name: str, needed: Sequence[str]) -> pd.DataFrame:
    frame = pd.read_csv(folder / name)
    missing = [c for c in needed if c not in frame.columns]
    if missing:
        raise ValueError(f"{name} lacks column(s) {', '.join(missing)}")
    return frame


def session_folders(root: Path, run_modes: Iterable[str]) -> list[tuple[str, Path]]:
    """(run mode, folder) of every folder holding a session.json, sorted for reproducible output."""
    found = []
    for mode in run_modes:
        base = root / mode
        if base.is_dir():
            found.extend((mode, p) for p in sorted(base.iterdir()) if p.is_dir() and (p / "session.json").exists())
    return found


def load_sessions(root: str | Path, run_modes: Sequence[str] = ("real",)) -> SessionData:
    """Load every session under ``root/<mode>/`` for the given run modes.

    Raises ``ValueError`` if ``root`` does not exist or holds no session folder at all.
    """
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"sessions folder {str(root)!r} does not exist")
    folders = session_folders(root, run_modes)
    if not folders:
        raise ValueError(
            f"no session folders under {root} for run mode(s) {', '.join(run_modes)} "
            f"(expected {root}/<mode>/<session>/session.json)"
        )
    multi = len(run_modes) > 1
    exclusions: list[Exclusion] = []
    rows: list[dict[str, Any]] = []
    frames: dict[str, list[pd.DataFrame]] = {"trials": [], "missions": [], "questionnaires": []}
    for mode, folder in folders:
        label = f"{mode}/{folder.name}"
        try:
            meta = _read_session_json(folder)
        except (OSError, ValueError) as exc:
            exclusions.append(Exclusion(label, f"unreadable session.json ({exc})"))
            continue
        pid = str(meta.get("participant_id", folder.name))
        subject = f"{mode}/{pid}" if multi else pid
        status = str(meta.get("status", "unknown"))
        rows.append({
            "subject": subject, "participant_id": pid, "run_mode": mode,
            "session_id": str(meta.get("session_id", folder.name)), "status": status,
            "order_index": meta.get("order_index"), "strategy_order": tuple(meta.get("strategy_order") or ()),
            "n_sites": int(_model_value(meta, "n_sites")), "time_penalty": _model_value(meta, "time_penalty"),
            "health_start": _model_value(meta, "health_start"), "folder": str(folder),
        })
    sessions = pd.DataFrame(rows, columns=[
        "subject", "participant_id", "run_mode", "session_id", "status", "order_index", "strategy_order",
        "n_sites", "time_penalty", "health_start", "folder",
    ])

    keep = []
    for subject, group in sessions.groupby("subject", sort=True):
        statuses = list(group["status"])
        if "withdrawn" in statuses:
            exclusions.append(Exclusion(subject, "withdrew from the study (all of their data excluded)"))
            continue
        done = group[group["status"] == "completed"]
        if done.empty:
            exclusions.append(Exclusion(subject, "incomplete: no completed session (status "
                                        + ", ".join(sorted(set(statuses))) + ")"))
            continue
        if len(done) > 1:
            exclusions.append(Exclusion(subject, f"{len(done)} completed sessions "
                                        f"({', '.join(done['session_id'])}); keep one and re-run"))
            continue
        keep.append(done.index[0])
    analysed = sessions.loc[keep].reset_index(drop=True)

    good = []
    for _, s in analysed.iterrows():
        folder = Path(s["folder"])
        try:
            parts = {
                "trials": _read_csv(folder, "trials.csv", TRIAL_COLUMNS_USED),
                "missions": _read_csv(folder, "missions.csv", MISSION_COLUMNS_USED),
                "questionnaires": _read_csv(folder, "questionnaires.csv", QUESTIONNAIRE_COLUMNS_USED),
            }
        except (OSError, ValueError, pd.errors.ParserError) as exc:
            exclusions.append(Exclusion(s["subject"], f"completed session {s['session_id']} has unreadable files ({exc})"))
            continue
        for name, frame in parts.items():
            frame = frame.copy()
            frame["participant_id"] = frame["participant_id"].astype(str)
            frame.insert(0, "subject", s["subject"])
            frame["run_mode"] = s["run_mode"]
            frames[name].append(frame)
        good.append(s["subject"])
    analysed = analysed[analysed["subject"].isin(good)].reset_index(drop=True)

    def cat(name: str, cols: Sequence[str]) -> pd.DataFrame:
        return pd.concat(frames[name], ignore_index=True) if frames[name] else pd.DataFrame(columns=["subject", *cols])

    return SessionData(
        sessions=analysed,
        trials=cat("trials", TRIAL_COLUMNS_USED),
        missions=cat("missions", MISSION_COLUMNS_USED),
        questionnaires=cat("questionnaires", QUESTIONNAIRE_COLUMNS_USED),
        exclusions=exclusions,
        run_modes=tuple(run_modes),
    )
