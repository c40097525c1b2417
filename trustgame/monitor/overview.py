"""``OverviewScreen``: every session in progress or recently ended, the counterbalancing state and the
alerts — redrawn from the App's latest Snapshot (data-bound), so the screen holds no state of its own
beyond where the researcher's cursor is."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.reactive import reactive
from textual.screen import Screen
from textual.widgets import Footer, Static

from trustgame.monitor.render import ORDER_LEGEND, ORDER_TITLE, empty_text, order_text, status_line
from trustgame.monitor.snapshot import Snapshot
from trustgame.monitor.widgets import AlertList, OpenSession, SessionTable


class OverviewScreen(Screen[None]):
    BINDINGS = [
        Binding("enter", "open", "Details", show=True),
        Binding("tab", "app.focus_next", "Sessions/alerts", show=True),
        Binding("q", "app.quit", "Quit"),
    ]

    snapshot: reactive[Snapshot | None] = reactive(None)

    def compose(self) -> ComposeResult:
        yield Static("trustgame monitor · reading the sessions folder…", id="status")
        yield Static(id="orders")
        with Horizontal(id="main"):
            with Vertical(id="sessions-box"):
                yield SessionTable(id="sessions")
                yield Static(id="empty")
            yield AlertList(id="alerts")
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#orders").border_title = ORDER_TITLE
        self.query_one("#orders").border_subtitle = ORDER_LEGEND
        self.query_one("#sessions-box").border_title = "sessions"
        self.query_one("#alerts").border_title = "alerts"
        self.query_one(SessionTable).focus()

    def watch_snapshot(self, snapshot: Snapshot | None) -> None:
        if snapshot is None:
            return
        self.query_one("#status", Static).update(status_line(snapshot))
        self.query_one("#orders", Static).update(order_text(snapshot.orders))
        table = self.query_one(SessionTable)
        table.show(snapshot)
        self.query_one("#sessions-box").border_title = f"sessions ({len(snapshot.rows)} listed of {snapshot.sessions})"
        empty = self.query_one("#empty", Static)
        empty.display = not snapshot.rows
        empty.update(empty_text(snapshot) if not snapshot.rows else "")
        alerts = self.query_one(AlertList)
        alerts.show(snapshot.alerts)
        alerts.border_title = f"alerts ({len(snapshot.alerts)})" if snapshot.alerts else "alerts (none)"

    def action_open(self) -> None:
        """Enter on the focused list: the session under the cursor, or the alert's session."""
        focused = self.focused
        if isinstance(focused, AlertList):
            focused.action_select()
            return
        key = self.query_one(SessionTable).selected
        if key is not None:
            self.post_message(OpenSession(key))
