"""``ResearcherPanel``: the agent's internals for pilot sessions (never mounted in participant mode).

Shows what a researcher tuning a study needs at a glance: the posterior over the participant's health
weight w_h, the trust model's estimate against the participant's own ratings (now and over the
mission), the trust parameters θ̂ = (α₀, β₀, w_s, w_f), the predicted P(follow), both Q-values and why
the agent recommended what it did.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rich.text import Text
from textual.widgets import Static

from trustgame.tui.formatting import block_bars, choice_word


def _num(belief: Mapping[str, Any], key: str, fmt: str = ".2f") -> str:
    value = belief.get(key)
    if value is None:
        return "–"
    try:
        return format(float(value), fmt)
    except (TypeError, ValueError):
        return str(value)


def panel_text(belief: Mapping[str, Any], strategy: str, recommendation: int | None,
               estimates: Sequence[float] = (), ratings: Sequence[float] = ()) -> Text:
    """The panel's content as Rich text (a pure function, unit-tested without an App)."""
    text = Text()
    text.append(f"agent: {strategy or '–'}\n", style="bold")
    if not belief:
        text.append("(no agent state yet: it appears on the first site)\n", style="dim")
        return text
    posterior = [float(p) for p in belief.get("posterior", ())]
    grid = [float(w) for w in belief.get("grid", ())]
    text.append("posterior over w_h\n")
    if posterior:
        text.append(block_bars(posterior) + "\n", style="cyan")
        lo = f"{grid[0]:g}" if grid else "0"
        hi = f"{grid[-1]:g}" if grid else "1"
        text.append(lo + " " * max(1, len(posterior) - len(lo) - len(hi)) + hi + "\n", style="dim")
        if grid and len(grid) == len(posterior):
            mode_w = grid[max(range(len(posterior)), key=posterior.__getitem__)]
            text.append(f"mode w_h = {mode_w:.2f}   ")
    text.append(f"ŵ_h = {_num(belief, 'wh_mean')}\n", style="bold")
    text.append(f"trust: estimate {_num(belief, 'trust_estimate')} · rated {_num(belief, 'last_rating')}\n")
    if estimates:
        text.append("est.   " + block_bars(list(estimates)[-28:], top=1.0) + "\n", style="green")
        text.append("rated  " + block_bars(list(ratings)[-28:], top=1.0) + "\n", style="yellow")
    text.append(
        f"θ̂: α₀ {_num(belief, 'alpha0', '.3g')}  β₀ {_num(belief, 'beta0', '.3g')}  "
        f"w_s {_num(belief, 'ws', '.3g')}  w_f {_num(belief, 'wf', '.3g')}\n"
    )
    text.append(f"P(follow) {_num(belief, 'p_follow')}\n")
    text.append(f"Q(use) {_num(belief, 'q_robot')}  Q(no) {_num(belief, 'q_no_robot')}")
    if recommendation is not None:
        text.append(f"   → {choice_word(recommendation)}", style="bold")
    text.append("\n")
    text.append(f"d = {_num(belief, 'd', '.3f')}   d̄ = {_num(belief, 'd_bar', '.3f')}   w_r = {_num(belief, 'w_r')}\n")
    reason = belief.get("reason")
    if reason:
        text.append(f"why: {reason}\n", style="italic")
    return text


class ResearcherPanel(Static):
    """Docked right in pilot mode; the App feeds it with :meth:`show`."""

    DEFAULT_CSS = """
    ResearcherPanel {
        dock: right;
        width: 40;
        height: 100%;
        border: round $warning;
        border-title-color: $warning;
        padding: 0 1;
        background: $surface;
    }
    """

    def on_mount(self) -> None:
        self.border_title = "researcher panel (r)"

    def show(self, belief: Mapping[str, Any], strategy: str, recommendation: int | None,
             estimates: Sequence[float] = (), ratings: Sequence[float] = ()) -> None:
        self.update(panel_text(belief, strategy, recommendation, estimates, ratings))
