"""Messages the screens send to the App.

A screen never talks to the Protocol: it posts :class:`Answered` with the step it showed, and the App
(the one place that holds the Protocol) records it. Carrying the step lets the App drop a late or
duplicate answer to a step that is no longer current.
"""

from __future__ import annotations

from typing import Any

from textual.message import Message

from trustgame.study.steps import Step


class Answered(Message):
    """The participant answered ``step`` with ``value`` (see the step's docstring for the type)."""

    def __init__(self, step: Step, value: Any) -> None:
        super().__init__()
        self.step = step
        self.value = value


class WithdrawRequested(Message):
    """The participant asked to stop (Ctrl+C/Ctrl+Q, or declining consent): the App confirms first."""
