"""Counterbalancing: Williams / Latin orders are balanced; only completed real sessions count."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from itertools import permutations

import pytest

from trustgame.engine.config import STRATEGIES
from trustgame.study.config import load_study
from trustgame.study.counterbalance import next_order_index, orders, williams_rows
from trustgame.study.recorder import SessionRecorder

NL, NAL, AL = STRATEGIES


def test_williams_three_is_all_six_orders_in_study_md_order():
    o = orders("williams", STRATEGIES)
    assert o == [(NL, NAL, AL), (NAL, AL, NL), (AL, NL, NAL), (AL, NAL, NL), (NL, AL, NAL), (NAL, NL, AL)]
    assert sorted(o) == sorted(permutations(STRATEGIES))


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_williams_position_and_carryover_balanced(n):
    rows = williams_rows(n)
    k = len(rows)
    for pos in range(n):  # each condition equally often in each position
        assert Counter(r[pos] for r in rows) == {c: k // n for c in range(n)}
    pairs = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
    expected = {(a, b) for a in range(n) for b in range(n) if a != b}
    assert set(pairs) == expected and len(set(pairs.values())) == 1  # each ordered pair equally often


def test_latin_is_cyclic_square():
    o = orders("latin", STRATEGIES)
    assert o == [(NL, NAL, AL), (NAL, AL, NL), (AL, NL, NAL)]
    for pos in range(3):
        assert {r[pos] for r in o} == set(STRATEGIES)


def test_bad_design_or_duplicates():
    with pytest.raises(ValueError, match="williams"):
        orders("balanced", STRATEGIES)
    with pytest.raises(ValueError, match="distinct"):
        orders("latin", [NL, NL])


def _session(root, study, k, status, mode="real", pid="P1"):
    rec = SessionRecorder.create(root, mode, pid, study.session_info(k))
    if status != "in_progress":
        rec.update_session(status=status)
    rec.close()


def test_next_order_counts_only_completed_real_sessions_of_this_study(tmp_path):
    study = load_study()
    assert next_order_index(tmp_path, study) == 0  # no sessions at all
    _session(tmp_path, study, 0, "completed")
    assert next_order_index(tmp_path, study) == 1
    # none of these count toward the balance
    _session(tmp_path, study, 1, "aborted")
    _session(tmp_path, study, 1, "withdrawn")
    _session(tmp_path, study, 1, "in_progress")
    _session(tmp_path, study, 1, "completed", mode="pilot")
    _session(tmp_path, study, 1, "completed", mode="sim")
    other_version = replace(study, version="2")
    _session(tmp_path, other_version, 1, "completed")
    other_name = replace(study, name="another-study")
    _session(tmp_path, other_name, 1, "completed")
    # orders 1..5 are equally least used; the session still running with order 1 breaks the tie
    assert next_order_index(tmp_path, study) == 2
    for k in range(1, 6):
        _session(tmp_path, study, k, "completed", pid=f"P{k + 1}")
    assert next_order_index(tmp_path, study) == 0  # all used once: tie → fewest running → lowest index
    _session(tmp_path, study, 0, "completed", pid="P7")
    _session(tmp_path, study, 2, "completed", pid="P8")
    assert next_order_index(tmp_path, study) == 3  # least used (1, 3, 4, 5); 1 has one running


def test_concurrent_starts_spread_over_orders_but_stale_in_progress_sessions_do_not_count(tmp_path):
    study = load_study()
    for k in range(3):
        _session(tmp_path, study, k, "in_progress", pid=f"R{k}")
    assert next_order_index(tmp_path, study) == 3
    stale = replace(study, resume=replace(study.resume, max_age_hours=0.0))
    assert next_order_index(tmp_path, stale) == 0


def test_twelve_participants_get_each_williams_order_twice(tmp_path):
    study = load_study()
    got = []
    for p in range(12):
        k = next_order_index(tmp_path, study)
        got.append(k)
        _session(tmp_path, study, k, "completed", pid=f"P{p:02d}")
    assert got == [0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5]
