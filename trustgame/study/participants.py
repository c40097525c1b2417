"""Participant IDs and the per-participant lock.

IDs become part of folder names, so only a small safe alphabet is allowed (no ``..``, slashes, spaces
or look-alike unicode). The lock stops the same participant from being run twice at once — e.g. a
second terminal resuming a session that is still being played — while a lock left behind by a crashed
process on this machine is recognised (its pid is dead) and taken over.
"""

from __future__ import annotations

import json
import logging
import os
import re
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from trustgame.study.schema import RUN_MODES
from trustgame.study.storage import StorageError, describe_os_error, fsync_dir

log = logging.getLogger(__name__)

PARTICIPANT_ID_RE = re.compile(r"[A-Za-z0-9_-]{1,32}")
ID_RULE = "1 to 32 characters, each an ASCII letter, digit, '_' or '-'"
LOCK_DIR = ".locks"
_UNREADABLE_GRACE_S = 10.0  # a lock file being written right now may briefly be empty


def validate_participant_id(participant_id: str) -> str:
    """Return the ID unchanged if allowed, else raise ``ValueError`` saying what is allowed."""
    if not isinstance(participant_id, str) or PARTICIPANT_ID_RE.fullmatch(participant_id) is None:
        raise ValueError(f"participant ID {participant_id!r} is not allowed: use {ID_RULE} "
                         "(e.g. P01 or lab-3_007)")
    return participant_id


def load_allowed_ids(path: Path | str) -> frozenset[str]:
    """Participant IDs allowed to start or resume a session from an entry screen (``--codes FILE``).

    One ID per line; blank lines and ``#`` comments are ignored. Issue unguessable IDs (e.g. ``P07-k3v9x2``)
    so that nobody who reaches a served page can type their way into another participant's session.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ValueError(f"codes file {path}: cannot read it ({exc.strerror or exc})") from None
    ids = []
    for n, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        try:
            ids.append(validate_participant_id(text))
        except ValueError as exc:
            raise ValueError(f"codes file {path}, line {n}: {exc}") from None
    if not ids:
        raise ValueError(f"codes file {path}: no participant IDs in it")
    return frozenset(ids)


def validate_run_mode(run_mode: str) -> str:
    if run_mode not in RUN_MODES:
        raise ValueError(f"run mode {run_mode!r} is not allowed: use one of {', '.join(RUN_MODES)}")
    return run_mode


class SessionLocked(RuntimeError):
    """The participant is already being run by a live process."""


@dataclass
class ParticipantLock:
    """A held lock. ``taken_over`` holds the stale lock's contents when one was replaced (else None)."""

    path: Path
    owner: dict[str, Any]
    taken_over: dict[str, Any] | None = None
    notice: str = field(default="")


def lock_path(sessions_root: Path, run_mode: str, participant_id: str) -> Path:
    validate_run_mode(run_mode)
    validate_participant_id(participant_id)
    return Path(sessions_root) / run_mode / LOCK_DIR / f"{participant_id}.lock"


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _read_lock(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return data if isinstance(data, dict) else None
    except (OSError, ValueError):
        return None


def _is_stale(path: Path, info: dict[str, Any] | None) -> bool:
    if info is None:  # empty or garbled: a writer that died between create and write, or is writing now
        try:
            age = time.time() - path.stat().st_mtime
        except FileNotFoundError:
            return True
        return age > _UNREADABLE_GRACE_S
    if info.get("host") != socket.gethostname():
        return False  # cannot tell whether a process on another machine is alive
    try:
        return not _pid_alive(int(info.get("pid", -1)))
    except (TypeError, ValueError):
        return True


def _create_exclusive(path: Path, owner: dict[str, Any]) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    try:
        os.write(fd, (json.dumps(owner) + "\n").encode("utf-8"))
        os.fsync(fd)
    finally:
        os.close(fd)
    fsync_dir(path.parent)
    return True


def acquire(sessions_root: Path, run_mode: str, participant_id: str) -> ParticipantLock:
    """Take the participant's lock or raise :class:`SessionLocked`. Prefer :func:`participant_lock`."""
    path = lock_path(sessions_root, run_mode, participant_id)
    owner = {"pid": os.getpid(), "host": socket.gethostname(),
             "time_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
             "participant_id": participant_id, "run_mode": run_mode}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if _create_exclusive(path, owner):
            return ParticipantLock(path, owner)
        info = _read_lock(path)
        if not _is_stale(path, info):
            who = (f"process {info.get('pid')} on {info.get('host')} since {info.get('time_utc')}"
                   if info else "another process (lock file being written)")
            raise SessionLocked(
                f"participant {participant_id!r} ({run_mode}) is already running in {who}. Close that "
                f"session first; if you are sure nothing is running, delete {path}")
        # Stale: take it over. A guard file serialises two processes taking over at the same moment.
        guard = path.with_name(path.name + ".takeover")
        if not _create_exclusive(guard, owner):
            raise SessionLocked(f"participant {participant_id!r} ({run_mode}): another process is taking "
                                f"over the stale lock {path} right now")
        try:
            if _read_lock(path) != info:  # someone else replaced it meanwhile
                raise SessionLocked(f"participant {participant_id!r} ({run_mode}) was locked by another "
                                    f"process just now ({path})")
            path.unlink(missing_ok=True)
            if not _create_exclusive(path, owner):
                raise SessionLocked(f"participant {participant_id!r} ({run_mode}) was locked by another "
                                    f"process just now ({path})")
        finally:
            guard.unlink(missing_ok=True)
        prev = info or {}
        notice = (f"took over a stale lock for participant {participant_id!r} ({run_mode}) left by process "
                  f"{prev.get('pid', '?')} on {prev.get('host', '?')} at {prev.get('time_utc', '?')}, "
                  "which is no longer running")
        log.warning(notice)
        return ParticipantLock(path, owner, taken_over=prev, notice=notice)
    except OSError as exc:
        if isinstance(exc, StorageError):
            raise
        raise StorageError(describe_os_error(exc, path, "create the lock")) from exc


def release(lock: ParticipantLock) -> None:
    """Remove the lock file if it is still ours."""
    info = _read_lock(lock.path)
    if info is not None and info.get("pid") == lock.owner["pid"] and info.get("host") == lock.owner["host"] \
            and info.get("time_utc") == lock.owner["time_utc"]:
        lock.path.unlink(missing_ok=True)


@contextmanager
def participant_lock(sessions_root: Path, run_mode: str, participant_id: str) -> Iterator[ParticipantLock]:
    """Hold the participant's lock for the ``with`` block; released on exit (also on errors).

    Raises :class:`SessionLocked` if a live process holds it. A stale lock (dead pid on this host) is
    taken over: the yielded lock's ``notice`` says so (and it is logged as a warning).
    """
    lock = acquire(sessions_root, run_mode, participant_id)
    try:
        yield lock
    finally:
        release(lock)
