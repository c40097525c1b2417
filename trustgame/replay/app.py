"""``ReplayApp``: the read-only session viewer behind ``trustgame replay SESSION_DIR``.

The session is loaded (``load.load_session``) before the App exists, so a bad folder fails with one
line before the terminal switches to full screen, and the App itself never touches the folder again:
it renders an immutable :class:`~trustgame.replay.load.SessionReplay`.
"""

from __future__ import annotations

from pathlib import Path

from textual.app import App

from trustgame.replay.load import SessionReplay, load_session
from trustgame.replay.screens import ReplayScreen


class ReplayApp(App[None]):
    CSS_PATH = Path(__file__).parent / "replay.tcss"
    TITLE = "trustgame replay"
    ENABLE_COMMAND_PALETTE = False

    def __init__(self, session: SessionReplay) -> None:
        super().__init__()
        self.session = session
        self.sub_title = f"{session.participant_id} · {session.session_id}"

    def on_mount(self) -> None:
        self.push_screen(ReplayScreen(self.session))


def make_replay_app(session_dir: Path | str) -> ReplayApp:
    """Build the viewer the way the CLI does (``ValueError`` if the folder is not a readable session)."""
    return ReplayApp(load_session(session_dir))
