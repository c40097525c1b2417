"""What a researcher can set for ``trustgame monitor`` (standard library only: the CLI reads the defaults
for its help without loading the monitor)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DEFAULT_IDLE_S = 300.0
DEFAULT_RECENT_HOURS = 12.0
DEFAULT_DISK_WARN_BYTES = 500 * 2**20
DEFAULT_INTERVAL_S = 1.0


@dataclass(frozen=True)
class MonitorOptions:
    sessions_root: Path
    run_modes: tuple[str, ...] = ("real",)
    """The run modes shown (real always; ``--include pilot,sim`` adds the others)."""
    idle_s: float = DEFAULT_IDLE_S
    """A participant on one screen longer than this is an alert."""
    recent_hours: float = DEFAULT_RECENT_HOURS
    """Ended sessions stay listed this long after their last activity."""
    disk_warn_bytes: int = DEFAULT_DISK_WARN_BYTES
    """Less free space than this on the sessions folder's disk is an alert."""
    interval_s: float = DEFAULT_INTERVAL_S
    """Seconds between polls (at most 1 s: a participant's answer shows within 2 s)."""
