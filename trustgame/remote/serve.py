"""Serving the game to browser participants with textual-serve.

textual-serve (aiohttp + xterm.js) starts **one app process per browser tab** (per websocket), so each
participant has their own Protocol, recorder and lock exactly as in a terminal. It serves from this
machine: no hosted relay (unlike textual-web), so the data never leaves our infrastructure.

The process it spawns is ``trustgame play --sessions-dir DIR [--study FILE]`` *without* ``--participant``:
the game's participant-code entry screen comes first, and typing the same code after a closed tab resumes
that participant's session. It is not ``--locked`` (which needs an ID baked in); in a browser there is no
shell behind the app anyway, and participant mode never shows pilot mode or the researcher panel.

textual-serve has no authentication: it binds to loopback unless told otherwise, and exposing it needs a
TLS reverse proxy in front (see the README's *Remote participants* section).
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import math
import os
import shlex
import time
from pathlib import Path
from typing import Any

from trustgame.study.code_attempts import EXIT_TOO_MANY_WRONG_CODES, MAX_WRONG_CODES, WrongCodeLedger
from trustgame.study.ui_text import UIText, default_ui_text

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000
DEFAULT_MAX_SESSIONS = 20
PUBLIC_WARNING = (
    "trustgame serve: WARNING: listening on {host}, not loopback. textual-serve has no authentication and "
    "no TLS: anyone who reaches this port can start sessions. Put a TLS reverse proxy in front (and pass "
    "--public-url https://…), or bind to 127.0.0.1 behind the proxy instead.")


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (127.0.0.0/8, ::1)."""
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a host name other than localhost: it may resolve to anything


def app_command(trustgame: Path | str, sessions_dir: Path | str, *, study: Path | str | None = None,
                pilot: bool = False, codes: Path | str | None = None) -> str:
    """The shell command textual-serve runs for each browser tab (absolute paths, shell-quoted)."""
    argv = [os.path.abspath(trustgame), "play", "--sessions-dir", os.path.abspath(sessions_dir)]
    if study is not None:
        argv += ["--study", os.path.abspath(study)]
    if codes is not None:
        argv += ["--codes", os.path.abspath(codes)]
    if pilot:
        argv.append("--pilot")
    return shlex.join(argv)


PAGE_DIR = Path(__file__).with_name("page")
"""Our page templates: textual-serve's own loads Roboto Mono from a third-party font host and has no
``<title>``; ours loads every asset from this server (textual-serve's static files) and is worded by the
study's UI text (``page.*``)."""


def client_address(request: Any) -> str:
    """The participant's address: the peer, or, when the peer is a proxy on this machine, the address that
    proxy appended last to ``X-Forwarded-For`` (the only entry it vouches for; earlier ones the client can
    write itself)."""
    peer = request.remote or ""
    forwarded = request.headers.get("X-Forwarded-For", "")
    if forwarded and is_loopback(peer):
        return forwarded.rsplit(",", 1)[-1].strip() or peer
    return peer


def make_server(command: str, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, public_url: str | None = None,
                max_sessions: int = DEFAULT_MAX_SESSIONS, text: UIText | None = None) -> Any:
    """A textual-serve ``Server`` for ``command`` (one game process per tab) with the study's page.

    It refuses tabs beyond ``max_sessions`` running at once: each tab is a Python process (~100 MB RSS
    measured), so an unbounded number of tabs could exhaust a small VM; a refused tab gets HTTP 503 and
    can simply be reloaded later. An address whose tab closed after too many wrong participant codes
    waits (HTTP 429) out the next delay, and its next tab starts with that count (see
    :mod:`trustgame.study.code_attempts`). ``text``: the study's UI text (default the shipped one).
    """
    import aiohttp_jinja2
    from aiohttp import web
    from textual_serve.app_service import AppService
    from textual_serve.server import Server, to_int

    wording = text or default_ui_text()

    class StudyServer(Server):
        active = 0
        ledger = WrongCodeLedger()

        def page_context(self, request: web.Request) -> dict[str, Any]:
            static = f"{self.public_url}{request.app.router['static'].url_for(filename='/')}".rstrip("/") + "/"
            ws = f"{self.public_url}{request.app.router['websocket'].url_for()}"
            return {"title": wording("window.title"), "language": wording.language, "static_url": static,
                    "websocket_url": ("wss:" if ws.startswith("https:") else "ws:") + ws.split(":", 1)[1],
                    "font_size": to_int(request.query.get("fontsize", "16"), 16),
                    **{k: wording(f"page.{k}") for k in ("loading", "closed", "reload")}}

        async def handle_index(self, request: web.Request) -> web.StreamResponse:
            return aiohttp_jinja2.render_template("app_index.html", request, self.page_context(request))

        def message_page(self, request: web.Request, status: int, message: str,
                         headers: dict[str, str] | None = None) -> web.StreamResponse:
            response = aiohttp_jinja2.render_template(
                "message.html", request, {"title": wording("window.title"), "language": wording.language,
                                          "message": message}, status=status)
            response.headers.update(headers or {})
            return response

        # aiohttp serves any StreamResponse; textual-serve's narrower annotation cannot express the refusals
        async def handle_websocket(self, request: web.Request) -> web.StreamResponse:  # type: ignore[override]
            if StudyServer.active >= max_sessions:
                return self.message_page(request, 503, wording("page.busy"))
            address = client_address(request)
            wait = self.ledger.wait_s(address, time.monotonic())
            if wait > 0:
                seconds = str(math.ceil(wait))
                return self.message_page(request, 429, wording("page.wait", seconds=seconds),
                                         {"Retry-After": seconds})
            tab_command = command
            if earlier := self.ledger.count(address, time.monotonic()):
                tab_command += f" --wrong-codes {earlier}"
            StudyServer.active += 1
            try:
                websocket, exit_code = await self.run_tab(request, tab_command)
            finally:
                StudyServer.active -= 1
            if exit_code == EXIT_TOO_MANY_WRONG_CODES:
                self.ledger.record(address, MAX_WRONG_CODES, time.monotonic())
            return websocket

        async def run_tab(self, request: web.Request, tab_command: str) -> tuple[web.WebSocketResponse, int | None]:
            """textual-serve's websocket session for ``tab_command``; also returns the game's exit code."""
            websocket = web.WebSocketResponse(heartbeat=15)
            width = to_int(request.query.get("width", "80"), 80)
            height = to_int(request.query.get("height", "24"), 24)
            service = AppService(tab_command, write_bytes=websocket.send_bytes, write_str=websocket.send_str,
                                 close=websocket.close,  # type: ignore[arg-type]  # textual-serve's own call
                                 download_manager=self.download_manager, debug=self.debug)
            try:
                await websocket.prepare(request)
                await service.start(width, height)
                try:
                    await self._process_messages(websocket, service)
                finally:
                    await service.stop()
            except asyncio.CancelledError:
                await websocket.close()
            except Exception as error:  # as textual-serve does: one tab's failure must not stop the server
                log.exception(error)
            return websocket, await _exit_code(service)

    return StudyServer(command, host=host, port=port, title=wording("window.title"), public_url=public_url,
                       templates_path=PAGE_DIR)


async def _exit_code(service: Any) -> int | None:
    """The tab's game process's exit code (textual-serve keeps the process as ``_process``), or None."""
    process = getattr(service, "_process", None)
    if process is None:
        return None
    try:
        return await asyncio.wait_for(process.wait(), 10)
    except TimeoutError:
        return None
