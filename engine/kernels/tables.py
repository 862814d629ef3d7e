"""The named tables the kernels take: a train's arrays and a run's buffers.

numba passes a `typing.NamedTuple` to a kernel as a heterogeneous tuple and reads its
fields by name (``train.vehicles``), so a kernel takes a few tables rather than long lists
of positional arrays, and a new field is one line here plus its use. Each table is built in
one place: `TrainTables` by `engine.model.train.Train.tables`, `RunBuffers` by
`engine.solvers.run.Run.buffers`; the integrator's own tables (`StepLimits`,
`RodasTableau`) are in `engine.kernels.rodas`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class TrainTables(NamedTuple):
    """A train as the kernels read it, SI units (`engine.kernels.motion.evaluate`).

    vehicles : (n, VEHICLE_FIELDS)        one row per vehicle, columns V_* of
                                          `engine.kernels.motion`
    couplings : (n-1, COUPLING_FIELDS)    one row per coupling, columns of
                                          `engine.kernels.devices`
    curve_times : (k,) [s]                the fill curves' points, packed; curve j is
    curve_fractions : (k,) [-]            [curve_offsets[j], curve_offsets[j+1])
    curve_offsets : (n_curves + 1,) int
    midpoint : (n,) [m]                   track position of each vehicle's midpoint at t = 0
    gradient_from : (g,) [m]              where each gradient step starts, increasing
    gradient_sin : (g,) [-]               sine of its slope angle
    curves : (CURVE_ROWS, c)              the curves (rows CURVE_* of `engine.kernels.route`)
    notch : (NOTCH_ROWS, K)               the driver's command changes (rows N_* of
                                          `engine.kernels.traction`)
    lag : float [s]                       tau of the notch's first-order lag (0: steps)
    gear_points : (3, p)                  the gear curves of the gear_table connections
                                          (rows GP_* of `engine.kernels.devices`)
    """

    vehicles: np.ndarray
    couplings: np.ndarray
    curve_times: np.ndarray
    curve_fractions: np.ndarray
    curve_offsets: np.ndarray
    midpoint: np.ndarray
    gradient_from: np.ndarray
    gradient_sin: np.ndarray
    curves: np.ndarray
    notch: np.ndarray
    lag: float
    gear_points: np.ndarray


class RunBuffers(NamedTuple):
    """What `engine.kernels.steps.accept_step` books a run's accepted steps into.

    dt : float [s]                  interval of the samples
    samples : (rows, 2nc+2+ng)      the sampled state (`sampled_index`), grown on demand
    counters : (COUNTER_SLOTS,) int slots C_* of `engine.kernels.steps`
    peaks : (nc, PEAK_COLUMNS)      per coupling, columns P_*
    stats : (5,)                    slots S_*
    end_at_standstill : bool        the run ends once every vehicle stands
    envelope : (rows, ENVELOPE_SLOTS, nc)  per sample interval, slots E_* (zero rows: none)
    positions : (p,) int            the couplings (0-based) sampled every position_dt
    position_dt : float [s]
    position_samples : (rows, POSITION_SLOTS, p)  slots PS_* (zero rows: none)
    trace : (rows, TRACE_COLUMNS)   one row per step attempt of the Rodas kernel, columns
                                    TR_* of `engine.kernels.rodas` (zero rows: not traced)
    """

    dt: float
    samples: np.ndarray
    counters: np.ndarray
    peaks: np.ndarray
    stats: np.ndarray
    end_at_standstill: bool
    envelope: np.ndarray
    positions: np.ndarray
    position_dt: float
    position_samples: np.ndarray
    trace: np.ndarray
