"""Small studies for tests: the shipped default study with few sites and no real waiting.

One home for the test studies, in memory (``tiny_study``) or as a study file (``tiny_study_file``), so a
change to the default study or its TOML layout is adapted in one place.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path


def tiny_study(n_sites: int = 4, threats: int | None = None):
    """The default StudyConfig with ``n_sites`` per mission (``threats`` of them, default ≤ 2), time_scale 0."""
    from trustgame.study.config import load_study

    study = load_study()
    model = dataclasses.replace(study.model, n_sites=n_sites, threats=min(2, n_sites) if threats is None else threats)
    return dataclasses.replace(study, model=model, timing=dataclasses.replace(study.timing, time_scale=0.0))


def tiny_study_file(folder: Path, n_sites: int = 3, threats: int = 1) -> Path:
    """The default study file rewritten with ``n_sites`` and ``threats`` per mission and time_scale 0."""
    from trustgame.resources import default_study_path

    text = default_study_path().read_text(encoding="utf-8")
    for key, value in (("n_sites", n_sites), ("threats", threats), ("time_scale", 0.0)):
        text, count = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text)
        assert count == 1, f"default study has no single '{key} =' line"
    path = Path(folder) / "tiny.toml"
    path.write_text(text, encoding="utf-8")
    return path
