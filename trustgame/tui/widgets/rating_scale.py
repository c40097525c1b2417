"""``RatingScale``: a ``TrustSlider`` between its two anchor labels, with the chosen number below.

Used by every 0–100 question (preference, trust ratings, slider questionnaire items) so they look and
behave the same.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Label

from trustgame.tui.widgets.trust_slider import TrustSlider

UNANSWERED_HINT = "Move the slider to answer  (← → keys, or click on the line)"


class RatingScale(Vertical):
    """Anchors + slider + a value line. ``value`` mirrors the slider's."""

    DEFAULT_CSS = """
    RatingScale { height: auto; }
    RatingScale > Horizontal { height: auto; }
    RatingScale .anchor { width: auto; max-width: 26; padding: 0 1; }
    RatingScale .anchor-left { text-align: right; }
    RatingScale .rating-value { width: 100%; text-align: center; color: $text-muted; }
    RatingScale .rating-value.-answered { color: $text; text-style: bold; }
    """

    def __init__(self, left_label: str, right_label: str, *, step: int = 2, slider_id: str | None = None,
                 id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.left_label = left_label
        self.right_label = right_label
        self.slider = TrustSlider(step=step, id=slider_id)

    def compose(self) -> ComposeResult:
        with Horizontal():
            yield Label(self.left_label, classes="anchor anchor-left")
            yield self.slider
            yield Label(self.right_label, classes="anchor anchor-right")
        yield Label(UNANSWERED_HINT, classes="rating-value")

    @property
    def value(self) -> int | None:
        return self.slider.value

    def on_trust_slider_changed(self, event: TrustSlider.Changed) -> None:
        label = self.query_one(".rating-value", Label)
        if event.value is None:
            label.update(UNANSWERED_HINT)
            label.remove_class("-answered")
        else:
            label.update(str(event.value))
            label.add_class("-answered")
