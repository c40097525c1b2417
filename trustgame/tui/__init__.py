"""The Textual UI: renders the study Protocol's steps and sends the participant's answers back.

``make_app`` builds the App for the CLI and the tests alike; ``PreviewApp`` shows one constructed step
without a session (widget tests, snapshots, design review).
"""

from __future__ import annotations

from trustgame.tui.app import TrustGameApp, make_app

__all__ = ["TrustGameApp", "make_app"]
