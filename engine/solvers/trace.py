"""Where a run's steps go: every step attempt of the compiled backend traced, then sorted by
what limited it (issue #26, docs/performance.md "Where the steps go on long trains").

`trace_steps` runs a consist exactly as `engine.simulate` does (the same steps: tracing
only writes rows, `engine.kernels.rodas.trace_attempt`) and returns one row per attempt:
its time, step, error, whether it was accepted or landed on a break, and the state whose
term dominates Rodas4's error estimate, with the coupling that state belongs to and that
coupling's stroke at the step's start and end. `attribute` sorts the attempts by

- **kind**: which state dominated (a stroke, a stroke rate, a gear's force, a coupling's
  friction work, the lead speed or position, another work integral);
- **regime**: where that coupling was (in its slack, on its draw gear, on its buffers,
  past its stroke limit), and whether the step **crossed** a regime boundary (slack closing
  or opening: the force law's corner in space);
- **position**: the coupling's place in the train, in fifths from the front;
- **break**: whether the step was shortened to land on a corner in time (a notch change,
  a fill curve's point).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.kernels.devices import (
    BUFF_FROM,
    BUFF_TO,
    DRAFT_FROM,
    DRAFT_TO,
    GEAR_SLOT,
    GP_DEFLECTION,
    HALF_SLACK,
    LIM_BUF,
    LIM_DRAW,
    N_SERIES,
    ROUND,
    _segment,
    gear_envelope,
)
from engine.kernels.rodas import (
    TR_ACCEPTED,
    TR_COUPLING,
    TR_H,
    TR_HIT,
    TR_INDEX,
    TR_STROKE,
    TR_STROKE_END,
    TR_Z,
    TRACE_COLUMNS,
)
from engine.kernels.steps import C_TRACE
from engine.model.consist import Consist, parse_consist
from engine.model.train import Train, build_train
from engine.solvers.rodas import integrate_compiled
from engine.solvers.run import Run

TRACE_ROWS = 1_000_000
"""Most attempts traced (96 MB of rows, touched only as written); a longer run is traced up
to there (a 5000 s trip of benchmark train 3 makes about 145 000)."""


@dataclass(frozen=True)
class StepTrace:
    """A traced run: its attempts (rows of `TR_*` columns) and what they refer to."""

    consist: Consist
    train: Train
    rows: np.ndarray
    simulated_s: float

    @property
    def couplings(self) -> int:
        return self.train.n - 1


def trace_steps(consist: Consist | dict[str, Any], rows: int = TRACE_ROWS) -> StepTrace:
    """Run `consist` on the compiled backend (whatever its solver.method) with every step
    attempt traced, up to `rows` attempts. The steps are those of `engine.simulate`."""
    if not isinstance(consist, Consist):
        consist = parse_consist(consist)
    train = build_train(consist)
    run = Run(consist, train, consist.solver.rtol, series=False)
    run.trace = np.zeros((rows, TRACE_COLUMNS))
    if not run.start():
        integrate_compiled(run, None)
    return StepTrace(consist, train, run.trace[: run.counters[C_TRACE]].copy(), run.t)


def state_kind(index: int, nc: int, gear_base: int) -> str:
    """What state index `index` of `engine.kernels.motion`'s layout is ("none" for -1: an
    attempt whose error estimate was NaN throughout)."""
    if index < 0:
        return "none (non-finite)"
    if index < nc:
        return "stroke"
    if index < 2 * nc:
        return "stroke rate"
    if index == 2 * nc:
        return "lead speed"
    if index == 2 * nc + 1:
        return "lead position"
    if index < 3 * nc + 2:
        return "friction work"
    if index < gear_base:
        return "work integral"
    return "gear force"


def regime(stroke: float, row: np.ndarray) -> str:
    """Where a coupling of parameter row `row` is at `stroke` [m]: in its slack, on its
    draw gear or buffers, or past the stroke limit of either."""
    half = row[HALF_SLACK]
    if stroke > half:
        return "draw gear, solid" if stroke - half > row[LIM_DRAW] else "draw gear"
    if stroke < -half:
        return "buffers, solid" if -half - stroke > row[LIM_BUF] else "buffers"
    return "slack"


def gear_state(stroke: float, z: float, row: np.ndarray, points: np.ndarray) -> str:
    """Where a gear_table connection's force z [N] is at `stroke` [m] against its branches
    (`gear_envelope`): sliding on the upper or lower branch (within 5 rounding widths
    delta of it), or sticking between them."""
    lo, hi, _, _, de = gear_envelope(stroke, row, points)
    if de == 0.0:
        return "in the slack"
    band = 5.0 * row[ROUND]
    if z >= hi - band:
        return "on the upper branch" if stroke > 0 else "on the upper branch (buff unloading)"
    if z <= lo + band:
        return "on the lower branch (draft unloading)" if stroke > 0 else "on the lower branch"
    return "sticking between the branches"


def curve_segment(stroke: float, row: np.ndarray, points: np.ndarray) -> int:
    """The segment of its gear curve a connection's stroke [m] lies on (-1 in the slack):
    a change within a step is a corner of the piecewise-linear curve crossed."""
    half = row[HALF_SLACK]
    if stroke > half:
        e, first, last = stroke - half, int(row[DRAFT_FROM]), int(row[DRAFT_TO])
    elif stroke < -half:
        e, first, last = -half - stroke, int(row[BUFF_FROM]), int(row[BUFF_TO])
    else:
        return -1
    # the kernel's own lookup (`gear_envelope` finds its branches by it)
    return int(_segment(e / row[N_SERIES], points[GP_DEFLECTION], first, last))


def _share(counter: Counter[str], total: int) -> list[tuple[str, int, float]]:
    return [(name, count, count / total) for name, count in counter.most_common()]


def attribute(trace: StepTrace) -> dict[str, Any]:
    """The attempts of `trace` sorted by kind, regime, crossing, position and break, for
    accepted and rejected attempts apart: ``{"accepted": {...}, "rejected": {...},
    "summary": {...}}``, each table a list of (name, attempts, share)."""
    rows = trace.rows
    nc = trace.couplings
    couplings = trace.train.couplings
    gear_base = trace.train.gear_base
    tables: dict[str, Any] = {}
    points = trace.train.tables().gear_points
    for label, mask in (
        ("accepted", rows[:, TR_ACCEPTED] > 0.5),
        ("rejected", rows[:, TR_ACCEPTED] < 0.5),
    ):
        chosen = rows[mask]
        kinds: Counter[str] = Counter()
        regimes: Counter[str] = Counter()
        crossing: Counter[str] = Counter()
        places: Counter[str] = Counter()
        hits: Counter[str] = Counter()
        gears: Counter[str] = Counter()
        sliding: Counter[str] = Counter()
        corners: Counter[str] = Counter()
        for r in chosen:
            index = int(r[TR_INDEX])
            kinds[state_kind(index, nc, gear_base)] += 1
            hits["landed on a break" if r[TR_HIT] > 0.5 else "free"] += 1
            c = int(r[TR_COUPLING])
            if c < 0:
                regimes["no coupling"] += 1
                continue
            params = couplings[c]
            start, end = regime(r[TR_STROKE], params), regime(r[TR_STROKE_END], params)
            regimes[start] += 1
            crossing[f"{start} -> {end}" if start != end else "stayed"] += 1
            fifth = min(4, 5 * c // max(nc, 1))
            places[f"{fifth * 20}-{fifth * 20 + 20} % from the front"] += 1
            gears["gear_table" if params[GEAR_SLOT] >= 0 else "spring_friction"] += 1
            if params[GEAR_SLOT] >= 0:
                sliding[gear_state(r[TR_STROKE], r[TR_Z], params, points)] += 1
                crossed = curve_segment(r[TR_STROKE], params, points) != curve_segment(
                    r[TR_STROKE_END], params, points
                )
                corners["crossed a corner of its curve" if crossed else "one segment"] += 1
        total = max(len(chosen), 1)
        tables[label] = {
            "attempts": len(chosen),
            "kind": _share(kinds, total),
            "regime": _share(regimes, total),
            "crossing": _share(crossing, total),
            "position": _share(places, total),
            "break": _share(hits, total),
            "law": _share(gears, total),
            "gear": _share(sliding, total),
            "curve": _share(corners, total),
        }
    accepted = rows[rows[:, TR_ACCEPTED] > 0.5]
    tables["summary"] = {
        "vehicles": trace.train.n,
        "simulated_s": trace.simulated_s,
        "attempts": len(rows),
        "accepted": len(accepted),
        "rejected": len(rows) - len(accepted),
        "steps_per_s": len(accepted) / trace.simulated_s if trace.simulated_s > 0 else 0.0,
        "median_step_s": float(np.median(accepted[:, TR_H])) if len(accepted) else 0.0,
    }
    return tables


def format_attribution(tables: dict[str, Any], top: int = 6) -> str:
    """`attribute`'s tables as text, the largest `top` entries of each."""
    s = tables["summary"]
    lines = [
        f"{s['vehicles']} vehicles, {s['simulated_s']:g} s: {s['attempts']} attempts, "
        f"{s['accepted']} accepted ({s['steps_per_s']:.1f} per simulated s, median step "
        f"{s['median_step_s'] * 1e3:.2f} ms), {s['rejected']} rejected "
        f"({s['rejected'] / max(s['attempts'], 1):.0%})"
    ]
    for label in ("accepted", "rejected"):
        table = tables[label]
        lines.append(f"  {label} ({table['attempts']}):")
        for key in ("kind", "regime", "crossing", "position", "break", "law", "gear", "curve"):
            parts = ", ".join(
                f"{name} {share:.0%}" for name, _, share in table[key][:top] if share >= 0.005
            )
            lines.append(f"    {key:9} {parts}")
    return "\n".join(lines)
