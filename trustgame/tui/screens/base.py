"""``StepScreen``: the base of every screen that shows one Protocol step.

It owns what all step screens share: the top bar (mission, or the practice tag), the pilot banner and the
researcher panel (pilot mode only), the footer, the terminal-size check, and the *answer-once* guard:
:meth:`answer` posts :class:`Answered` at most once per screen, so a double key press or a click during
the hand-off to the next screen can never record a choice twice.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from textual import events
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.screen import Screen
from textual.widgets import Label, Static

from trustgame.study.steps import MissionHeader, Step
from trustgame.tui.formatting import mission_title
from trustgame.tui.messages import Answered
from trustgame.tui.widgets.keys_footer import KeysFooter
from trustgame.tui.widgets.researcher_panel import ResearcherPanel

if TYPE_CHECKING:
    from trustgame.tui.app import TrustGameApp


class StepScreen(Screen):
    """Shows ``step``; subclasses implement :meth:`compose_body` and call :meth:`answer`."""

    DEFAULT_CSS = "StepScreen { layers: default overlay; }"  # the researcher panel's overlay layer

    TITLE_TEXT = ""
    """Top-bar title for steps outside a mission (consent, break, end)."""

    def __init__(self, step: Step) -> None:
        super().__init__()
        self.step = step
        self.answered = False

    @property
    def game(self) -> TrustGameApp:
        return self.app  # type: ignore[return-value]

    @property
    def header(self) -> MissionHeader | None:
        return getattr(self.step, "header", None)

    # -- layout ------------------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        if getattr(self.app, "pilot", False):
            yield Static(self.game.pilot_banner, id="pilot-banner")
            panel = ResearcherPanel(id="researcher")
            panel.display = self.game.panel_visible
            panel.set_class(self.game.panel_overlay, "-overlay")
            yield panel
        with Horizontal(id="topbar"):
            yield Label(self.top_left(), id="top-left")
            yield Label(self.top_middle(), id="top-middle")
            yield Label(self.top_right(), id="top-right")
        yield from self.compose_body()
        yield KeysFooter()

    def compose_body(self) -> ComposeResult:
        yield from ()

    def top_left(self) -> str:
        header = self.header
        if header is None:
            return self.TITLE_TEXT
        return mission_title(header)

    def top_middle(self) -> str:
        return ""

    def top_right(self) -> str:
        return ""

    def on_mount(self) -> None:
        if self.header is not None and self.header.practice:
            self.query_one("#top-left", Label).add_class("-practice")
        if getattr(self.app, "pilot", False):
            self.game.refresh_researcher_panel(self)

    def on_resize(self, event: events.Resize) -> None:
        check = getattr(self.app, "check_terminal_size", None)
        if check is not None:
            check()

    # -- answering ---------------------------------------------------------------------------------
    def answer(self, value: Any) -> bool:
        """Send the answer once; later calls (double presses) are ignored and return False."""
        if self.answered:
            return False
        self.answered = True
        self.app.post_message(Answered(self.step, value))
        return True

    def answer_rejected(self, reason: str) -> None:
        """The Protocol refused the answer: let the participant try again."""
        self.answered = False
        self.notify(reason, severity="error", title="Please check your answer")
