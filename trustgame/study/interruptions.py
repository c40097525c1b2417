"""Interruptions of a step: what took it away from the participant, when, and for how long.

A driver tells the Protocol when something covers the step being answered — the "please enlarge your
window" notice, the withdraw dialog, the process stopped with Ctrl+Z — and when the step is back
(``Protocol.interruption_began`` / ``interruption_ended``). Each becomes one ``interruption`` event
when it ends; the mission clock stands still meanwhile; and every answer records, next to its response
time, how many seconds of its response window were interrupted (``interrupted_s``). Response times are
not corrected: the analysis decides what to do with ``rt_s − interrupted_s`` (the codebook says so).

A session that was left and resumed is one ``suspended`` interruption, logged by the welcome-back step
(``step_kinds.WelcomeBackKind``) when the participant goes on: from :func:`left_at` until then.

Two interruptions at once (a dialog open while the window is too small) are two events, but their
seconds count once: :class:`Interruptions` adds up the time *anything* was open. An interruption still
open when the step is answered goes on into the next step's window.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Opened:
    """One interruption under way: since when (the Protocol's clock, and UTC) and at which step."""

    cause: str
    start: float
    start_utc: str
    step: tuple[Any, ...]


class Interruptions:
    """The interruptions open now and the seconds they covered of the current response window."""

    def __init__(self, window_start: float) -> None:
        self.window_start = window_start
        self.open: dict[str, Opened] = {}
        self._covered_s = 0.0
        self._since: float | None = None  # since when something has been open (within the window)

    @property
    def active(self) -> bool:
        return bool(self.open)

    def begin(self, opened: Opened) -> bool:
        """Note ``opened``; True when nothing else was open (the clock stops at ``opened.start``).
        An interruption of a cause already open is the same one going on: ignored (False)."""
        if opened.cause in self.open:
            return False
        self.open[opened.cause] = opened
        if self._since is not None:
            return False
        self._since = max(opened.start, self.window_start)
        return True

    def end(self, cause: str, t: float) -> tuple[Opened | None, bool]:
        """Close ``cause`` at ``t``: its record (None if it was not open) and whether nothing is open now."""
        opened = self.open.pop(cause, None)
        if opened is None or self.open:
            return opened, False
        self._covered_s = self.covered(t)
        self._since = None
        return opened, True

    def covered(self, t: float) -> float:
        """Seconds of the window up to ``t`` during which an interruption was open."""
        running = max(0.0, t - self._since) if self._since is not None else 0.0
        return self._covered_s + running

    def new_window(self, t: float) -> None:
        """The next step's response window starts at ``t`` (an open interruption goes on into it)."""
        self.window_start, self._covered_s = t, 0.0
        if self._since is not None:
            self._since = t


def left_at(events: Sequence[dict[str, Any]], answer_kinds: Collection[str]) -> str | None:
    """When the participant last left a session being resumed (UTC), from its log (``events``, before the
    resume's own): the first ``suspend`` after their last answer (to a planned step or an on-resume notice);
    after a kill, which logs nothing, the last event its process logged. None for an empty log."""
    last = max((i for i, e in enumerate(events) if e.get("kind") in answer_kinds and "key" in e), default=-1)
    before: dict[str, Any] | None = events[last] if last >= 0 else None
    for event in events[last + 1:]:
        if event.get("kind") == "suspend":
            return str(event.get("utc"))
        if event.get("kind") == "resume":  # a resumed process that was killed before any answer
            break
        before = event
    return None if before is None else str(before.get("utc"))
