"""``PreviewApp``: show one step screen without a session, for widget tests, snapshots and design review.

It is the real ``TrustGameApp`` (same CSS, bindings, guards) with no Protocol: answers are collected in
``answers`` instead of being recorded, and nothing is written anywhere.
"""

from __future__ import annotations

from typing import Any

from trustgame.study.steps import Step
from trustgame.tui.app import TrustGameApp
from trustgame.tui.messages import Answered


class PreviewApp(TrustGameApp):
    def __init__(self, step: Step, *, pilot: bool = False, run_mode: str | None = None) -> None:
        super().__init__(None, run_mode=run_mode or ("pilot" if pilot else "real"), pilot=pilot)
        self.preview_step = step
        self.answers: list[Any] = []
        self.live_clock = False

    def show_first_screen(self) -> None:
        self.show_step(self.preview_step)

    def record_answer(self, message: Answered) -> None:
        if message.step is self.preview_step:
            self.answers.append(message.value)

    def action_request_withdraw(self) -> None:
        from trustgame.tui.screens import WithdrawDialog

        if not self._withdraw_open:
            self._withdraw_open = True
            self.push_screen(WithdrawDialog(), self._preview_withdraw_answered)

    def _preview_withdraw_answered(self, confirmed: bool | None) -> None:
        self._withdraw_open = False
        self.answers.append(("withdraw", bool(confirmed)))
