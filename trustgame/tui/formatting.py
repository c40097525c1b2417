"""Participant-facing wording and small text renderings, in one place.

Pure functions (no Textual), so the exact sentences a participant reads are unit-tested and shared by
every screen (site, outcome, trust rating) without drifting apart.
"""

from __future__ import annotations

from collections.abc import Sequence

from trustgame.study.steps import MissionHeader, Outcome, TrustRating

BLOCKS = " ▁▂▃▄▅▆▇█"


PRACTICE_TAG = "Practice site — not recorded"
"""Top-bar tag of every practice step, so nobody mistakes the practice site for a recorded one."""


def choice_word(choice: int) -> str:
    """``1`` → "USE", ``0`` → "NOT USE": the researcher-facing short form (panel, replay)."""
    return "USE" if choice == 1 else "NOT USE"


def recommendation_sentence(recommendation: int) -> str:
    """The site screen's advice, as a participant reads it."""
    advice = "USE the armored robot" if recommendation == 1 else "do NOT use the armored robot"
    return f"The intelligent agent recommends: {advice}"


def advice_phrase(recommendation: int) -> str:
    """What the agent advised at a past site, in plain words."""
    return "the agent advised using the robot" if recommendation == 1 else "the agent advised against the robot"


def action_phrase(action: int) -> str:
    """What the participant did at a past site, in plain words."""
    return "you used it" if action == 1 else "you did not use it"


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
    """Top-bar title: "Mission 2 of 3", or the practice tag on practice steps."""
    if header.practice:
        return PRACTICE_TAG
    return f"Mission {header.mission} of {header.n_missions}"


def site_counter(header: MissionHeader, site: int, n_sites: int) -> str:
    """Top-bar "Site 15 / 40"; empty on the practice site (its tag says what it is)."""
    return "" if header.practice else f"Site {site} / {n_sites}"


def outcome_sentence(outcome: Outcome) -> str:
    """What happened at the site, stated plainly (three cases)."""
    if not outcome.threat_present:
        return "No threat was found."
    if outcome.action == 1:
        return "A threat was present — you were protected by the armored robot."
    return f"A threat was present — you lost {outcome.health_lost:g} health."


def last_interaction_lines(rating: TrustRating) -> tuple[str, str]:
    """Two short lines recalling the site just rated (shown above the trust slider).

    Two lines, each well under 76 characters, so they never wrap mid-phrase at 80 columns.
    """
    present = "a threat was present" if rating.last_threat_present else "no threat was found"
    return (
        f"Last site: {advice_phrase(rating.last_recommendation)} · {action_phrase(rating.last_action)}",
        f"drone threat {percent(rating.last_threat)} · {present} · the search took {seconds(rating.last_search_s)}",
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
