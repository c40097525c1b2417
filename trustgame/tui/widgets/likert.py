"""``LikertScale``: one 1..points item as a horizontal ``RadioSet`` between its anchors.

A ``RadioSet`` starts with nothing pressed, which is exactly the "unanswered" state we need.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Label, RadioButton, RadioSet


class LikertScale(Horizontal):
    """``value`` is ``None`` until a point is chosen, then 1..points."""

    DEFAULT_CSS = """
    LikertScale { height: auto; align: center middle; }
    LikertScale > RadioSet { layout: horizontal; width: auto; height: auto; }
    LikertScale > RadioSet > RadioButton { width: auto; margin: 0 1; }
    LikertScale > .anchor { width: 1fr; padding: 1 1 0 1; }
    LikertScale .anchor-left { text-align: right; }
    """

    def __init__(self, left_label: str, right_label: str, *, points: int = 7, set_id: str | None = None,
                 id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        if points < 2:
            raise ValueError("a Likert item needs at least 2 points")
        self.left_label = left_label
        self.right_label = right_label
        self.points = points
        self.radio_set = RadioSet(*(RadioButton(str(i)) for i in range(1, points + 1)), id=set_id)

    def compose(self) -> ComposeResult:
        yield Label(self.left_label, classes="anchor anchor-left")
        yield self.radio_set
        yield Label(self.right_label, classes="anchor anchor-right")

    @property
    def value(self) -> int | None:
        index = self.radio_set.pressed_index
        return None if index < 0 else index + 1
