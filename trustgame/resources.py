"""Where the shipped assets (default study, questionnaires, texts) are found.

In a wheel they are force-included as ``trustgame/assets``; in a source checkout they are the repo's
top-level ``assets/``. One function decides, so nothing else hard-codes a path.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def assets_dir() -> Path:
    """Return the folder holding ``studies/``, ``questionnaires/`` and ``text/``."""
    installed = _PACKAGE_DIR / "assets"
    if installed.is_dir():
        return installed
    return _PACKAGE_DIR.parent / "assets"


def default_study_path() -> Path:
    """The study a newcomer gets: ``assets/studies/default.toml``."""
    return assets_dir() / "studies" / "default.toml"
