"""How often a wrong participant code may be tried: the brake on guessing someone else's code.

With a codes file (``--codes``) the entry screen is the door to every listed participant's session. Before
this brake a script typed 199 codes in 11 s into one browser tab. Now each wrong code locks the entry
screen for a delay that doubles with every wrong code (1, 2, 4, 8 s …), and after
:data:`MAX_WRONG_CODES` the game closes (exit :data:`EXIT_TOO_MANY_WRONG_CODES`). ``trustgame serve``
carries the count on per client address (:class:`WrongCodeLedger`): a new tab from an address whose
tabs ended that way waits out the next delay of the same doubling series, so reconnecting does not
reset the brake. A participant who mistypes once waits one second.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MAX_WRONG_CODES = 5
"""Wrong codes one entry screen (one terminal, one browser tab) accepts before it closes."""

EXIT_TOO_MANY_WRONG_CODES = 4
"""``trustgame play``'s exit code after :data:`MAX_WRONG_CODES` wrong codes (1 = left the entry screen,
2 = bad input, 3 = withdrawn)."""

CLOSE_AFTER_S = 3.0
"""Seconds the "too many" message stays before the game closes."""

FIRST_DELAY_S = 1.0
MAX_DELAY_S = 600.0
FORGET_AFTER_S = 3600.0
"""An address with no wrong code for an hour starts afresh (a lab's shared address is not punished all day)."""


def wrong_code_delay(n_wrong: int) -> float:
    """Seconds before the next code may be typed after the ``n_wrong``-th wrong one (1 s, doubling, ≤ 10 min)."""
    if n_wrong < 1:
        return 0.0
    return min(MAX_DELAY_S, FIRST_DELAY_S * 2.0 ** min(n_wrong - 1, 30))


@dataclass
class WrongCodeLedger:
    """Wrong codes per client address, across connections (in memory, in ``trustgame serve``)."""

    wrong: dict[str, tuple[int, float]] = field(default_factory=dict)
    """address → (wrong codes so far, when the last connection that used them up ended)."""

    def record(self, address: str, n_wrong: int, now: float) -> None:
        """A connection from ``address`` ended after ``n_wrong`` wrong codes."""
        count, _ = self._current(address, now)
        self.wrong[address] = (count + n_wrong, now)

    def count(self, address: str, now: float) -> int:
        """Wrong codes ``address`` has used up in connections so far (forgotten after an hour)."""
        return self._current(address, now)[0]

    def wait_s(self, address: str, now: float) -> float:
        """How long a new connection from ``address`` must still wait (0 = it may start now)."""
        count, since = self._current(address, now)
        return max(0.0, since + wrong_code_delay(count) - now) if count else 0.0

    def _current(self, address: str, now: float) -> tuple[int, float]:
        count, since = self.wrong.get(address, (0, 0.0))
        if count and now - since > FORGET_AFTER_S:
            del self.wrong[address]
            return 0, 0.0
        return count, since
