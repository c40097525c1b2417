"""Participant-facing wording and small text renderings, in one place.

Pure functions (no Textual), so the exact sentences a participant reads are unit-tested and shared by
every screen (site, outcome, trust rating) without drifting apart.
"""

from __future__ import annotations

from collections.abc import Sequence

from trustgame.study.steps import MissionHeader, Outcome, TrustRating

BLOCKS = " ▁▂▃▄▅▆▇█"


def choice_word(choice: int) -> str:
    """``1`` → "USE", ``0`` → "NOT USE" (of the armored robot)."""
    return "USE" if choice == 1 else "NOT USE"


def recommendation_sentence(recommendation: int) -> str:
    return f"The intelligent agent recommends: {choice_word(recommendation)} the armored robot"


def percent(p: float) -> str:
    """A probability 0..1 as "78.6 %"."""
    return f"{100.0 * p:.1f} %"


def seconds(s: float) -> str:
    return f"{s:.1f} s"


def clock(s: float) -> str:
    """Seconds as "mm:ss" (hours roll into minutes: a mission never takes a day)."""
    total = max(0, int(s))
    return f"{total // 60:02d}:{total % 60:02d}"


def mission_title(header: MissionHeader) -> str:
    return f"Mission {header.mission} of {header.n_missions}"


def outcome_sentence(outcome: Outcome) -> str:
    """What happened at the site, stated plainly (three cases)."""
    if not outcome.threat_present:
        return "No threat was found."
    if outcome.action == 1:
        return "A threat was present — you were protected by the armored robot."
    return f"A threat was present — you lost {outcome.health_lost:g} health."


def last_interaction_line(rating: TrustRating) -> str:
    """One line recalling the site just rated (shown above the trust slider)."""
    present = "threat present" if rating.last_threat_present else "no threat"
    return (
        f"Last site: threat {percent(rating.last_threat)} · agent recommended "
        f"{choice_word(rating.last_recommendation)} · you chose {choice_word(rating.last_action)} · "
        f"{present} · {seconds(rating.last_search_s)}"
    )


def bar(fraction: float, width: int, full: str = "█", empty: str = "░") -> str:
    """A horizontal gauge of ``width`` cells filled to ``fraction`` (clamped to 0..1)."""
    fraction = min(1.0, max(0.0, fraction))
    filled = round(fraction * width)
    return full * filled + empty * (width - filled)


def block_bars(values: Sequence[float], top: float | None = None) -> str:
    """One block character per value, scaled to ``top`` (default: the largest value).

    Used for the posterior over w_h in the researcher panel; a non-zero value never renders blank,
    so thin tails of the posterior stay visible.
    """
    if not values:
        return ""
    top = max(values) if top is None else top
    if top <= 0:
        return BLOCKS[0] * len(values)
    out = []
    for v in values:
        level = round(min(1.0, max(0.0, v / top)) * (len(BLOCKS) - 1))
        if v > 0 and level == 0:
            level = 1
        out.append(BLOCKS[level])
    return "".join(out)
