"""The step trace (engine.solvers.trace, issue #26): one row per attempt of the very run
`engine.simulate` makes, and an attribution that accounts for every attempt."""

from __future__ import annotations

import numpy as np
import pytest

from engine import presets, simulate
from engine.kernels.devices import COUPLING_FIELDS, HALF_SLACK, LIM_BUF, LIM_DRAW
from engine.kernels.rodas import TR_ACCEPTED, TR_COUPLING, TR_INDEX, TR_SHARE
from engine.solvers.trace import attribute, format_attribution, regime, state_kind, trace_steps


def _paper_short() -> dict:
    data = presets.load("paper")
    data["scenario"].update(end="duration", duration_s=6.0, max_duration_s=6.0)
    return data


def test_the_trace_is_the_runs_attempts_and_changes_nothing():
    data = _paper_short()
    plain = simulate(data, series=False)
    trace = trace_steps(data)
    solver = plain.summary["solver"]
    accepted = int((trace.rows[:, TR_ACCEPTED] > 0.5).sum())
    # one row per attempt: accepted ones are the steps, the others the rejections
    assert accepted == solver["steps"]
    assert len(trace.rows) - accepted == solver["rejected_steps"]
    # the traced run ends where the plain one does: tracing writes rows, it steers nothing
    assert trace.simulated_s == plain.summary["end_time_s"]
    nc = trace.couplings
    index = trace.rows[:, TR_INDEX].astype(int)
    assert ((index >= 0) & (index < trace.train.n_state)).all()
    share = trace.rows[:, TR_SHARE]
    assert ((share > 0) & (share <= 1)).all()
    coupling = trace.rows[:, TR_COUPLING].astype(int)
    assert ((coupling >= -1) & (coupling < nc)).all()
    # a stroke or stroke-rate state belongs to its own coupling
    strokes = index < 2 * nc
    assert (coupling[strokes] == index[strokes] % nc).all()


def test_a_full_trace_stops_writing_and_the_run_goes_on():
    data = _paper_short()
    plain = simulate(data, series=False)
    trace = trace_steps(data, rows=10)
    assert len(trace.rows) == 10
    assert trace.simulated_s == plain.summary["end_time_s"]


def test_the_attribution_accounts_for_every_attempt():
    tables = attribute(trace_steps(_paper_short()))
    summary = tables["summary"]
    assert summary["accepted"] + summary["rejected"] == summary["attempts"]
    for label in ("accepted", "rejected"):
        table = tables[label]
        assert table["attempts"] == summary[label]
        if table["attempts"] == 0:
            continue
        for key in ("kind", "break"):  # every attempt has a kind and a break flag
            assert sum(count for _, count, _ in table[key]) == table["attempts"]
            assert sum(share for _, _, share in table[key]) == pytest.approx(1.0, abs=1e-12)
    assert "attempts" in format_attribution(tables)


def test_state_kinds_follow_the_state_layout():
    nc, gear_base = 4, 3 * 4 + 2 + 5
    kinds = [state_kind(j, nc, gear_base) for j in range(gear_base + 2)]
    assert kinds[:4] == ["stroke"] * 4 and kinds[4:8] == ["stroke rate"] * 4
    assert kinds[8:10] == ["lead speed", "lead position"]
    assert kinds[10:14] == ["friction work"] * 4
    assert kinds[14:19] == ["work integral"] * 5
    assert kinds[19:] == ["gear force"] * 2


def test_regimes_of_a_coupling():
    row = np.zeros(COUPLING_FIELDS)
    row[HALF_SLACK], row[LIM_DRAW], row[LIM_BUF] = 0.01, 0.1, 0.08
    assert regime(0.0, row) == regime(0.0099, row) == "slack"
    assert regime(0.05, row) == "draw gear" and regime(0.12, row) == "draw gear, solid"
    assert regime(-0.05, row) == "buffers" and regime(-0.1, row) == "buffers, solid"
