"""`ltdsim bench --long-trains`: the steps of a heavy-haul trip as the train grows (issue #26).

Benchmark train 3 (3 head-end locomotives, 240 wagons on gear_table draft gears,
docs/benchmark.md) cut or grown to 60, 120, 243 and 500 vehicles, its first 1 000 s of the
trip (quick: 100 s): wall time, accepted and rejected steps, steps per simulated second, the
cost of one attempt per vehicle, and where the steps go (`engine.solvers.trace`: which
state limits each step and each rejection, in which regime of which coupling). The wall
times are of `engine.simulate` without series; the attribution is a second, traced run
(the same steps) and is not timed.
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import asdict, dataclass, field
from typing import Any

from engine import presets
from engine.kernels.rodas import TR_ACCEPTED
from engine.solvers.dispatch import simulate, warm_up
from engine.solvers.trace import attribute, format_attribution, trace_steps

SIZES = (60, 120, 243, 500)
"""Vehicles of the trains measured: the issue's table."""


def train3_of(vehicles: int, duration_s: float) -> dict[str, Any]:
    """Benchmark train 3 cut or grown to `vehicles`: its three locomotives, then its wagons
    (repeated as needed), the bar couplings (no slack) on every second coupling from the
    fourth as in the preset, and the first `duration_s` of its trip."""
    data = copy.deepcopy(presets.load("benchmark-t3"))
    locomotives = [v for v in data["vehicles"] if v["kind"] == "locomotive"]
    wagons = [v for v in data["vehicles"] if v["kind"] != "locomotive"]
    needed = vehicles - len(locomotives)
    grown = [{**wagons[k % len(wagons)], "name": f"wagon2 {k + 1}"} for k in range(max(needed, 0))]
    data["vehicles"] = (locomotives + grown)[:vehicles]
    bar = {o["slack_mm"] for o in data["couplings"]["overrides"]}
    assert bar == {0.0}, bar  # the preset's overrides are the bar couplings alone
    data["couplings"]["overrides"] = [
        {"index": index, "slack_mm": 0.0} for index in range(4, vehicles, 2)
    ]
    data["scenario"].update(duration_s=duration_s, max_duration_s=duration_s)
    data["name"] = f"benchmark-t3 at {vehicles} vehicles, {duration_s:g} s"
    return data


@dataclass
class SizeRow:
    vehicles: int
    simulated_s: float
    wall_s: float
    steps: int
    rejected: int
    steps_per_s: float
    us_per_attempt_vehicle: float
    real_time_factor: float
    attribution: dict[str, Any] = field(default_factory=dict)


def measure(vehicles: int, duration_s: float, *, traced: bool = True) -> SizeRow:
    consist = train3_of(vehicles, duration_s)
    started = time.perf_counter()
    result = simulate(consist, series=False)
    wall = time.perf_counter() - started
    solver = result.summary["solver"]
    steps, rejected = solver["steps"], solver["rejected_steps"]
    row = SizeRow(
        vehicles=vehicles,
        simulated_s=duration_s,
        wall_s=wall,
        steps=steps,
        rejected=rejected,
        steps_per_s=steps / duration_s,
        us_per_attempt_vehicle=wall / ((steps + rejected) * vehicles) * 1e6,
        real_time_factor=duration_s / wall,
    )
    if traced:
        trace = trace_steps(consist)
        # tracing writes rows only: the traced run takes the very same steps
        accepted = int((trace.rows[:, TR_ACCEPTED] > 0.5).sum())
        assert (accepted, len(trace.rows) - accepted) == (steps, rejected), (accepted, steps)
        row.attribution = attribute(trace)
    return row


def run_long_train_bench(quick: bool = False, as_json: bool = False) -> int:
    """Print the table (and the attribution of each size); exit code 0."""
    warm_up()
    duration = 100.0 if quick else 1000.0
    sizes = (60, 120) if quick else SIZES
    rows = [measure(n, duration) for n in sizes]
    if as_json:
        print(json.dumps([asdict(r) for r in rows], indent=2))
        return 0
    print(
        f"benchmark train 3 cut or grown, first {duration:g} s of its trip (series off)\n"
        f"{'vehicles':>8} {'wall':>8} {'steps':>7} {'rejected':>8} {'steps/s':>8} "
        f"{'us/att/veh':>10} {'x real time':>11}"
    )
    for r in rows:
        print(
            f"{r.vehicles:8d} {r.wall_s:7.2f}s {r.steps:7d} {r.rejected:8d} "
            f"{r.steps_per_s:8.1f} {r.us_per_attempt_vehicle:10.2f} {r.real_time_factor:11.0f}"
        )
    ratio = rows[-1].steps_per_s / rows[0].steps_per_s
    print(
        f"steps per simulated second at {rows[-1].vehicles} vehicles / at {rows[0].vehicles}: "
        f"{ratio:.2f} (issue #26's goal: within 1.5)"
    )
    for r in rows:
        print()
        print(format_attribution(r.attribution))
    return 0
