"""Counterbalanced strategy orders and the assignment of the next participant (``research/study.md`` §4).

A Williams design balances both position (each strategy equally often 1st, 2nd, 3rd) and first-order
carry-over (each ordered pair adjacent equally often); for 3 strategies it is all 6 orders. The cyclic
Latin square (3 orders) balances position only and copies the paper's "3 × 3 Latin square" literally.

Assignment counts only **completed real** sessions of the same study name and version — never pilot,
simulated, aborted, withdrawn or in-progress ones (psiTurk counted debug participants; see
``research/platforms.md`` §2) — and gives the least-used order, lowest index on ties.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from trustgame.study.config import StudyConfig

DESIGNS: tuple[str, ...] = ("williams", "latin")


def williams_rows(n: int) -> list[list[int]]:
    """Williams design over conditions 0..n−1: first row 0, 1, n−1, 2, n−2, …; row r adds r (mod n);
    for odd n the mirror image of every row is appended (2n rows)."""
    if n < 1:
        raise ValueError("a design needs at least one condition")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


def latin_rows(n: int) -> list[list[int]]:
    """Cyclic Latin square: row r is r, r+1, … (mod n)."""
    if n < 1:
        raise ValueError("a design needs at least one condition")
    return [[(r + c) % n for c in range(n)] for r in range(n)]


def orders(design: str, strategies: Sequence[str]) -> list[tuple[str, ...]]:
    """The design's strategy orders; index k is the order index stored with a session."""
    if design not in DESIGNS:
        raise ValueError(f"counterbalancing design {design!r} is not allowed: use one of {', '.join(DESIGNS)}")
    if len(set(strategies)) != len(strategies):
        raise ValueError(f"strategies must be distinct, got {list(strategies)}")
    rows = williams_rows(len(strategies)) if design == "williams" else latin_rows(len(strategies))
    return [tuple(strategies[i] for i in row) for row in rows]


def order_counts(sessions_root: Path, study_name: str, study_version: str, n_orders: int,
                 status: str = "completed", max_age_hours: float | None = None) -> Counter[int]:
    """How often each order index was used by real sessions of this study name and version with this
    status (and, if given, last updated within ``max_age_hours``)."""
    from datetime import datetime, timedelta, timezone

    from trustgame.study.recorder import iter_sessions

    cutoff = None if max_age_hours is None else datetime.now(timezone.utc) - timedelta(hours=max_age_hours)
    counts: Counter[int] = Counter({k: 0 for k in range(n_orders)})
    for s in iter_sessions(sessions_root, ("real",)):
        if s.info.get("run_mode") != "real" or s.status != status:
            continue
        if s.study_name != study_name or s.study_version != str(study_version):
            continue
        if cutoff is not None and _updated(s.info) < cutoff:
            continue
        k = s.info.get("order_index")
        if isinstance(k, int) and not isinstance(k, bool) and 0 <= k < n_orders:
            counts[k] += 1
    return counts


def _updated(info: dict) -> "datetime":
    from datetime import datetime, timezone

    stamp = str(info.get("updated_utc") or info.get("created_utc") or "")
    try:
        return datetime.fromisoformat(stamp.replace("Z", "+00:00"))
    except ValueError:
        return datetime.min.replace(tzinfo=timezone.utc)


def next_order_index(sessions_root: Path, study: "StudyConfig") -> int:
    """The least-used order among *completed* real sessions of ``study``.

    Ties are broken by the number of real sessions of each order still in progress (started within the
    study's resume limit), then by the lowest index — so participants who start at the same time get
    different orders, while only completed sessions decide the balance (abandoned ones never do).
    """
    n = len(study.orders)
    counts = order_counts(sessions_root, study.name, study.version, n)
    running = order_counts(sessions_root, study.name, study.version, n, status="in_progress",
                           max_age_hours=study.resume.max_age_hours)
    return min(range(n), key=lambda k: (counts[k], running[k], k))
