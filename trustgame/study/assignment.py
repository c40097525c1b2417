"""Session assignment: which session a participant gets when they start, and with which strategy order.

The rules, in the order :meth:`trustgame.study.protocol.Protocol.start` applies them (under the
participant's own lock, ``participants.acquire``):

0. **Every folder readable.** A session folder of this run mode that can't be read (a damaged or lost
   ``session.json``) may hold the participant's data: their ID is refused, with a message naming the
   folder, until it is repaired or moved away — else they would silently get a second session. A
   folder whose name does not say whose it is blocks every ID of its run mode.
1. **Resume.** The participant's newest ``in_progress`` session of this run mode is resumed — unless it
   was last written longer ago than its own study's ``[resume] max_age_hours``: then it is closed as
   ``aborted`` (an ``abort`` event, its data kept) and a new session starts.
2. **A real ID takes part once.** A real participant ID that already has a session (of any status) is
   refused; pilot and simulated IDs may be reused.
3. **Counterbalancing.** The new session gets the least-used order, counting the *completed real*
   sessions of the same study name and version and, as provisional slots, its real sessions still in
   progress (last written within the study's resume limit: they may yet complete). Pilot, simulated,
   aborted, withdrawn and expired sessions never count (psiTurk counted debug participants), nor does a
   variant of the study (a session started with command-line overrides, whatever its run mode). So a group
   that starts at the same moment spreads over the orders instead of piling onto the few that
   completed sessions left short. Ties go to the lowest index. A provisional slot lost (withdrawn,
   aborted, expired) is simply refilled by a later participant.
4. **One at a time.** Choosing the order and creating the folder happen under one cross-process lock
   (:func:`assignment_lock`), so concurrent starts see each other's new sessions.
"""

from __future__ import annotations

import contextlib
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trustgame.study.participants import (
    LOCK_DIR,
    file_lock,
    validate_participant_id,
    validate_run_mode,
)
from trustgame.study.reader import SessionInfo, iter_sessions, scan_sessions
from trustgame.study.recorder import SessionRecorder
from trustgame.study.schema import SESSION_FILE
from trustgame.study.storage import StorageError, describe_os_error
from trustgame.study.timestamps import format_utc, utc_now

if TYPE_CHECKING:  # pragma: no cover
    from trustgame.study.config import StudyConfig

ASSIGNMENT_LOCK = "order-assignment"
"""The lock file (in ``sessions/<run mode>/.locks/``) that serialises order choice and folder creation."""


@contextlib.contextmanager
def assignment_lock(sessions_root: Path, run_mode: str) -> Iterator[None]:
    """Serialise "choose the order + create the session folder" across processes (an flock, released
    by the kernel even if the holder dies), so participants starting together get different orders."""
    lock_dir = Path(sessions_root) / run_mode / LOCK_DIR
    with contextlib.ExitStack() as held:
        try:
            lock_dir.mkdir(parents=True, exist_ok=True)
            held.enter_context(file_lock(lock_dir / ASSIGNMENT_LOCK))
        except OSError as exc:
            raise StorageError(describe_os_error(exc, lock_dir, "create the order-assignment lock")) from exc
        yield


# -- 0. every folder readable ----------------------------------------------------------------------------

def check_readable(sessions_root: Path, run_mode: str, participant_id: str) -> None:
    """Raise ``ValueError`` naming the folder if a session folder of this run mode that can't be read
    may belong to ``participant_id`` (rule 0)."""
    for bad in scan_sessions(sessions_root, (run_mode,)).unreadable:
        if bad.participant_id not in (participant_id, None):
            continue
        whose = ("it may hold this participant's data" if bad.participant_id is not None
                 else "its folder name does not say whose session it is")
        raise ValueError(f"participant {participant_id!r} ({run_mode}) can't start: the session folder "
                         f"{bad.path} can't be read and {whose} ({bad.message}). Repair its "
                         f"{SESSION_FILE} or move the folder out of {bad.path.parent}; nothing was changed")


# -- 1. resume ------------------------------------------------------------------------------------------

def expired(session: SessionInfo, now: datetime | None = None) -> bool:
    """Whether an in-progress session was last written longer ago than its study's resume limit
    (a session whose time can't be read never expires: it is resumed rather than closed)."""
    written = session.last_written
    if written is None:
        return False
    return ((now or utc_now()) - written).total_seconds() > session.resume_limit_hours * 3600.0


def find_in_progress(sessions_root: Path, run_mode: str, participant_id: str) -> SessionInfo | None:
    """The newest in-progress session of this participant and run mode, or None."""
    validate_run_mode(run_mode)
    validate_participant_id(participant_id)
    found = [s for s in iter_sessions(sessions_root, (run_mode,))
             if s.participant_id == participant_id and s.status == "in_progress"]
    return found[-1] if found else None


def session_to_resume(sessions_root: Path, run_mode: str, participant_id: str) -> Path | None:
    """The folder of the participant's session to resume (rule 1), or None when a new one must start.

    An in-progress session past its resume limit is closed here: an ``abort`` event and status
    ``aborted``, every recorded row kept. ``ValueError`` if a folder can't be read (rule 0).
    """
    check_readable(sessions_root, run_mode, participant_id)
    existing = find_in_progress(sessions_root, run_mode, participant_id)
    if existing is None:
        return None
    if not expired(existing):
        return existing.path
    with SessionRecorder.open(existing.path) as old:
        old.append_event("abort", reason=f"not resumed within {existing.resume_limit_hours} h")
        old.update_session(status="aborted", aborted_utc=format_utc())
    return None


# -- 2. a real ID once ----------------------------------------------------------------------------------

def check_new_participant(sessions_root: Path, run_mode: str, participant_id: str) -> None:
    """Raise ``ValueError`` if a real participant ID already has a session (rule 2)."""
    if run_mode != "real":
        return
    done = [s for s in iter_sessions(sessions_root, ("real",)) if s.participant_id == participant_id]
    if done:
        raise ValueError(f"participant {participant_id!r} already has a real session ({done[-1].status}: "
                         f"{done[-1].path}); nothing was changed — use a new participant ID")


# -- 3. counterbalancing --------------------------------------------------------------------------------

def order_counts(sessions: Iterable[SessionInfo], study_name: str, study_version: str, n_orders: int,
                 status: str = "completed", max_age_hours: float | None = None,
                 now: datetime | None = None) -> Counter[int]:
    """How often each order index 0..n_orders−1 was used by real sessions of this study name and version
    (not variants of it) with this status (and, if given, last written within ``max_age_hours`` of ``now``; a session whose
    time can't be read is not)."""
    cutoff = None if max_age_hours is None else (now or utc_now()) - timedelta(hours=max_age_hours)
    counts: Counter[int] = Counter(dict.fromkeys(range(n_orders), 0))
    for s in sessions:
        if s.run_mode != "real" or s.status != status or s.variant:  # a variant is another design
            continue
        if s.study_name != study_name or s.study_version != str(study_version):
            continue
        if cutoff is not None and (s.last_written is None or s.last_written < cutoff):
            continue
        if s.order_index is not None and 0 <= s.order_index < n_orders:
            counts[s.order_index] += 1
    return counts


@dataclass(frozen=True)
class OrderUsage:
    """The counterbalancing state of one study name and version (rule 3): per order index, its completed
    real sessions and its provisional slots (real sessions in progress within the resume limit)."""

    completed: Counter[int]
    provisional: Counter[int]

    @property
    def n_orders(self) -> int:
        return len(self.completed)

    def used(self, index: int) -> int:
        """What the next assignment counts for ``index``: completed plus provisional."""
        return self.completed[index] + self.provisional[index]

    @property
    def next_index(self) -> int:
        """The order the next real participant gets: the least used, ties to the lowest index."""
        return min(range(self.n_orders), key=lambda k: (self.used(k), k))


def order_usage(sessions: Iterable[SessionInfo], study_name: str, study_version: str, n_orders: int,
                max_age_hours: float, now: datetime | None = None) -> OrderUsage:
    """Rule 3's counts over ``sessions`` (any run modes: only real ones count), as of ``now``."""
    sessions = list(sessions)
    return OrderUsage(order_counts(sessions, study_name, study_version, n_orders),
                      order_counts(sessions, study_name, study_version, n_orders, status="in_progress",
                                   max_age_hours=max_age_hours, now=now))


def next_order_index(sessions_root: Path, study: StudyConfig) -> int:
    """The order index the next real participant of ``study`` gets (rule 3)."""
    return order_usage(iter_sessions(sessions_root, ("real",)), study.name, study.version, len(study.orders),
                       study.resume.max_age_hours).next_index


# -- 4. the new session ---------------------------------------------------------------------------------

def new_session(sessions_root: Path, run_mode: str, participant_id: str, study: StudyConfig,
                order: int | None = None, extra_info: Mapping[str, Any] | None = None) -> SessionRecorder:
    """Create the participant's new session folder with its order (rules 2–4).

    ``order`` overrides counterbalancing (``--order K``); ``extra_info`` is added to session.json (the
    missions' layouts). Raises ``ValueError`` (a used real ID, an order out of range) before anything
    is written, or ``StorageError``.
    """
    check_new_participant(sessions_root, run_mode, participant_id)
    if order is not None:
        study.order(order)  # ValueError naming the allowed range
    with assignment_lock(sessions_root, run_mode):  # concurrent starts see each other's new sessions
        index = next_order_index(sessions_root, study) if order is None else order
        return SessionRecorder.create(sessions_root, run_mode, participant_id,
                                      {**study.session_info(index), **(extra_info or {})})
