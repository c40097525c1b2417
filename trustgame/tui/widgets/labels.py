"""``set_text``: the one way the TUI changes a Label's text in place."""

from __future__ import annotations

from textual.widgets import Label


def set_text(label: Label, text: str) -> None:
    """Show ``text`` in ``label``; nothing happens if it is already shown (an update costs a layout
    pass of the screen, which kept screens would otherwise pay for every unchanged label of a site)."""
    if str(label.content) != text:
        label.update(text)
