"""The bookkeeping of one run, shared by every backend: the state, the tolerances, the
arrays the steps are booked into (`Run`, the Python side of
`engine.kernels.steps.accept_step`), and the layout of the samples."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.kernels.devices import K_T
from engine.kernels.motion import QUADRATURES, STANDSTILL_M_S, speeds
from engine.kernels.rodas import TRACE_COLUMNS
from engine.kernels.steps import (
    C_POSITION_SAMPLES,
    C_SAMPLES,
    COUNTER_SLOTS,
    E_FORCE_MAX,
    E_FORCE_MIN,
    E_STROKE_MAX,
    E_STROKE_MIN,
    ENVELOPE_SLOTS,
    P_COMPRESSION_T,
    P_SOLID_T,
    P_TENSION_T,
    PEAK_COLUMNS,
    POSITION_SLOTS,
    PS_FORCE,
    PS_STROKE,
    S_LEAD_STOP_T,
    book_envelope,
    stroke_and_force,
)
from engine.kernels.tables import RunBuffers
from engine.model.consist import Consist
from engine.model.train import Train, initial_state

Progress = Callable[[float], None]
"""Called with the fraction of the run done, in [0, 1]."""


STROKE_SCALE_M = 1e-3
"""Scale of the strokes in the absolute tolerance [m]; a gear force's scale is what the
transitional stiffness k_t makes of it (7e5 N for the benchmark's 7e8 N/m): the force is
held as finely as the stroke it stands for. A scale of 1 kN took 1.9x the steps of it on a
52-vehicle gear train (50 s from rest, rtol 1e-6) with the same peaks to 1e-6."""


def sampled_state(Y: np.ndarray, nc: int) -> np.ndarray:
    """The columns of the samples from a state: Y[:2nc+2] and the gear forces."""
    return np.concatenate((Y[: 2 * nc + 2], Y[3 * nc + 2 + QUADRATURES :]))


class Run:
    """The mutable bookkeeping of one integration, shared by the backends.

    It is the Python side of `engine.kernels.steps.accept_step`, the two being one
    contract: it allocates the arrays `accept_step` fills (stats, counters, peaks by the
    slots there; the samples, grown on demand) and hands them over as `buffers()`, sets the
    tolerances every backend uses, and books t = 0.
    """

    def __init__(self, consist: Consist, train: Train, rtol: float, series: bool = True):
        self.consist = consist
        self.train = train
        self.rtol = rtol
        n = train.n
        nc = n - 1
        v0 = consist.scenario.initial_speed_m_s
        self.Y = initial_state(train, v0)
        self.kinetic0 = 0.5 * float(train.mass_kg.sum()) * v0 * v0
        scale = np.empty(train.n_state)
        scale[:nc] = STROKE_SCALE_M
        # 0.1 m/s: at rtol 1e-6 the stroke rates are then held to 1e-7 m/s, a thousandth
        # of the width 1/u = 1e-4 m/s in which the friction term switches (docs/model.md §9)
        scale[nc : 2 * nc] = 1e-1
        speed_scale = 1.0  # [m/s]
        scale[2 * nc] = speed_scale
        scale[2 * nc + 1] = 10.0
        # the work integrals: the initial kinetic energy, or for a train that starts slower
        # (a trip from rest) its kinetic energy at the lead speed's scale, so that the
        # works' first joules do not hold the steps to an absolute tolerance of 1e-6 J
        mass = float(train.mass_kg.sum())
        scale[2 * nc + 2 : train.gear_base] = max(self.kinetic0, 0.5 * mass * speed_scale**2)
        for i in range(nc):
            zi = train.gear_index(i)
            if zi >= 0:
                scale[zi] = train.couplings[i, K_T] * STROKE_SCALE_M
        self.atol = rtol * scale
        self.t_end = consist.t_end_s
        # without series, sample only the start and the end
        self.dt = consist.scenario.output_interval_s if series else 2.0 * self.t_end
        self.end_at_standstill = consist.scenario.end == "standstill"
        capacity = self._initial_capacity()
        self.samples = np.zeros((capacity, 2 * nc + 2 + train.n_gears))
        outputs = consist.scenario.outputs
        self.envelope = self._empty_envelope(capacity if series and outputs.envelope else 0)
        chosen = outputs.positions if series else ()
        self.positions = np.array([c - 1 for c in chosen], dtype=np.int64)
        self.position_dt = outputs.position_interval_s
        rows = self._initial_capacity(self.position_dt) if chosen else 0
        self.position_samples = np.zeros((rows, POSITION_SLOTS, len(chosen)))
        self.counters = np.zeros(COUNTER_SLOTS, dtype=np.int64)
        self.trace = np.zeros((0, TRACE_COLUMNS))  # untraced; `trace_steps` gives it rows
        self.peaks = np.zeros((nc, PEAK_COLUMNS))
        self.peaks[:, P_TENSION_T] = -1.0
        self.peaks[:, P_COMPRESSION_T] = -1.0
        self.peaks[:, P_SOLID_T] = -1.0
        self.stats = np.array([-1.0, 0.0, 0.0, 0.0, 0.0])
        self.breaks = train.breakpoints(self.t_end)
        self.t = 0.0

    def _initial_capacity(self, dt: float | None = None) -> int:
        horizon = self.t_end
        if self.end_at_standstill:
            horizon = min(horizon, 1.5 * self.estimated_stop_s() + 5.0)
        return int(horizon / (dt or self.dt)) + 3

    def _empty_envelope(self, rows: int) -> np.ndarray:
        """Envelope rows that any value widens: min slots +inf, max slots -inf."""
        envelope = np.empty((rows, ENVELOPE_SLOTS, self.train.n - 1))
        envelope[:, [E_FORCE_MIN, E_STROKE_MIN]] = np.inf
        envelope[:, [E_FORCE_MAX, E_STROKE_MAX]] = -np.inf
        return envelope

    def buffers(self) -> RunBuffers:
        """The arrays `accept_step` books into (`engine.kernels.tables.RunBuffers`), as they
        are now: taken again after `grow_samples`, which replaces them."""
        return RunBuffers(
            dt=float(self.dt),
            samples=self.samples,
            counters=self.counters,
            peaks=self.peaks,
            stats=self.stats,
            end_at_standstill=self.end_at_standstill,
            envelope=self.envelope,
            positions=self.positions,
            position_dt=float(self.position_dt),
            position_samples=self.position_samples,
            trace=self.trace,
        )

    def buffers_short(self, h: float) -> bool:
        """Whether the next step of up to h [s] might write past the samples' rows (the
        margin of 3 also holds the envelope's last interval)."""
        if self.samples.shape[0] - self.counters[C_SAMPLES] < h / self.dt + 3:
            return True
        free = self.position_samples.shape[0] - self.counters[C_POSITION_SAMPLES]
        return self.position_samples.shape[0] > 0 and free < h / self.position_dt + 3

    def estimated_stop_s(self) -> float:
        """Rough stopping time for progress reports [s]: full brakes after the fill time."""
        brakes = self.train.brakes
        total = float(brakes.max_force_n.sum())
        if total <= 0.0:
            return self.t_end
        v0 = self.consist.scenario.initial_speed_m_s
        fill = float(np.max(brakes.start_s + brakes.full_s))
        return min(self.t_end, 0.5 * fill + v0 * float(self.train.mass_kg.sum()) / total)

    def grow_samples(self) -> None:
        """Double the rows of the samples, the envelope and the positions' samples."""
        bigger = np.zeros((2 * self.samples.shape[0], self.samples.shape[1]))
        bigger[: self.samples.shape[0]] = self.samples
        self.samples = bigger
        if self.envelope.shape[0] > 0:
            envelope = self._empty_envelope(self.samples.shape[0])
            envelope[: self.envelope.shape[0]] = self.envelope
            self.envelope = envelope
        if self.position_samples.shape[0] > 0:
            rows, slots, chosen = self.position_samples.shape
            positions = np.zeros((2 * rows, slots, chosen))
            positions[:rows] = self.position_samples
            self.position_samples = positions

    def start(self) -> bool:
        """Book t = 0; True if the train already stands."""
        nc = self.train.n - 1
        self.samples[0] = sampled_state(self.Y, nc)
        self.counters[C_SAMPLES] = 1
        # t = 0 as a step of no length (both ends the initial state) books it as every
        # later sample is booked: the envelope's first interval and the positions at 0
        if self.envelope.shape[0] > 0 or self.position_samples.shape[0] > 0:
            for i in range(nc):
                y, force = stroke_and_force(
                    0.0,
                    1.0,
                    self.Y,
                    self.Y * 0.0,
                    self.Y,
                    self.Y * 0.0,
                    self.train.couplings,
                    i,
                    nc,
                )
                if self.envelope.shape[0] > 0:
                    book_envelope(self.envelope, 0, i, y, force)
                for p in np.flatnonzero(self.positions == i):
                    self.position_samples[0, PS_STROKE, p] = y
                    self.position_samples[0, PS_FORCE, p] = force
            self.counters[C_POSITION_SAMPLES] = 1 if self.position_samples.shape[0] > 0 else 0
        n = self.train.n
        if self.end_at_standstill and speeds(self.Y, n, np.empty(n)).max() < STANDSTILL_M_S:
            self.stats[S_LEAD_STOP_T] = 0.0
            return True
        return False

    def outputs(self) -> dict[str, np.ndarray]:
        """The written rows of the envelope and of the positions' samples, for
        `engine.results.build.build_result`."""
        return {
            "envelope": self.envelope[: self.counters[C_SAMPLES] + 1],
            "position_samples": self.position_samples[: self.counters[C_POSITION_SAMPLES]],
        }

    def progress_fraction(self) -> float:
        horizon = self.estimated_stop_s() if self.end_at_standstill else self.t_end
        return min(0.99, self.t / max(horizon, 1e-9))
