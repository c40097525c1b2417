"""Issue 10.13: wrong participant codes are braked — each one locks the entry screen for a doubling delay,
a screen takes at most five, and ``serve`` carries the count over to the address's next tab."""

from __future__ import annotations

import asyncio
import time

import pytest

from studies import tiny_study
from trustgame.study import code_attempts
from trustgame.study.code_attempts import MAX_WRONG_CODES, WrongCodeLedger, wrong_code_delay
from trustgame.tui.app import TrustGameApp
from trustgame.tui.screens import EntryScreen


def test_the_delay_doubles_per_wrong_code_up_to_ten_minutes() -> None:
    assert [wrong_code_delay(n) for n in range(7)] == [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0]
    assert wrong_code_delay(11) == 600.0 and wrong_code_delay(10**9) == 600.0


def test_the_ledger_makes_an_address_wait_after_a_tab_used_up_its_codes() -> None:
    ledger = WrongCodeLedger()
    assert ledger.wait_s("10.0.0.1", now=100.0) == 0.0
    ledger.record("10.0.0.1", MAX_WRONG_CODES, now=100.0)
    assert ledger.wait_s("10.0.0.1", now=100.0) == 16.0  # the 5th wrong code's successor
    assert ledger.wait_s("10.0.0.1", now=110.0) == 6.0
    assert ledger.wait_s("10.0.0.2", now=110.0) == 0.0  # another address is not affected
    ledger.record("10.0.0.1", MAX_WRONG_CODES, now=120.0)
    assert ledger.wait_s("10.0.0.1", now=120.0) == 512.0
    assert ledger.wait_s("10.0.0.1", now=120.0 + code_attempts.FORGET_AFTER_S + 1) == 0.0  # forgotten


def error_text(app: TrustGameApp) -> str:
    return " ".join(str(app.screen.query_one("#entry-error").content).split())


async def type_code(pilot, app: TrustGameApp, code: str) -> None:
    app.screen.query_one("#participant-id").value = ""
    await pilot.press(*code, "enter")
    await pilot.pause()


async def test_a_wrong_code_locks_the_entry_screen_for_a_second(tmp_path) -> None:
    app = TrustGameApp(None, study=tiny_study(), sessions_root=tmp_path, run_mode="sim",
                       allowed_ids=frozenset({"P07"}))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        before_code = time.monotonic()  # the hold starts after this, so it ends ≥ 1 s after it
        await type_code(pilot, app, "P08")
        assert "not on this study's list" in error_text(app) and "try again in 1 s" in error_text(app)
        field = app.screen.query_one("#participant-id")
        assert field.disabled
        await pilot.press("enter", "enter")  # hammering Enter during the wait is not another attempt
        await pilot.pause()
        assert app.wrong_codes == 1
        while field.disabled:
            assert time.monotonic() - before_code < 10, "the entry screen never took codes again"
            await asyncio.sleep(0.02)
        assert time.monotonic() - before_code >= 1.0
        await type_code(pilot, app, "P07")
        assert app.protocol is not None and app.protocol.participant_id == "P07"


async def test_after_five_wrong_codes_the_game_closes(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(code_attempts, "wrong_code_delay", lambda n: 0.01)
    monkeypatch.setattr(code_attempts, "CLOSE_AFTER_S", 0.2)
    app = TrustGameApp(None, study=tiny_study(), sessions_root=tmp_path, run_mode="sim",
                       allowed_ids=frozenset({"P07"}))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        for n in range(MAX_WRONG_CODES):
            await pilot.pause(0.05)
            await type_code(pilot, app, f"X{n}")
        assert "Too many participant IDs" in error_text(app)
        assert app.screen.query_one("#participant-id").disabled
        await type_code(pilot, app, "P07")  # even the right code is not taken any more
        assert app.protocol is None
        await pilot.pause(0.5)
    assert app.return_code == code_attempts.EXIT_TOO_MANY_WRONG_CODES
    assert not (tmp_path / "sim").exists() or not any((tmp_path / "sim").glob("*/session.json"))


@pytest.mark.parametrize("before, shown", [(0, "1 s"), (5, "32 s")])
async def test_earlier_wrong_codes_of_the_address_keep_the_delay_doubling(tmp_path, before, shown) -> None:
    app = TrustGameApp(None, study=tiny_study(), sessions_root=tmp_path, run_mode="sim",
                       allowed_ids=frozenset({"P07"}), wrong_codes=before)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        await type_code(pilot, app, "P08")
        assert f"try again in {shown}" in error_text(app)
        assert isinstance(app.screen, EntryScreen)
