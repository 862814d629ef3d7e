"""Integration backends, step bookkeeping (peaks, samples, standstill) and `simulate`.

Solver contract
---------------
Every backend integrates the right-hand side of `engine.motion.evaluate` from t = 0 with
the state of `engine.motion.initial_state`, and after every accepted step [t0, t0 + h]
hands (Y0, f0, Y1, f1) to `accept_step`, which

- samples the series every `output_interval_s` from the cubic Hermite interpolant of the
  step (fourth-order accurate, as the methods' own dense outputs),
- updates the per-coupling peaks at four points of the step (MODEL.md §5: peaks from every
  accepted step, not from the sampled series),
- finds the lead vehicle's stop and, for ``end: standstill``, the time at which every
  vehicle is below 0.01 m/s (bisection on the interpolant), which ends the run.

Backends
--------
``compiled``     Rodas4 (Hairer & Wanner, *Solving ODEs II*, §IV.7: 6 stages, order 4(3),
                 L-stable, stiffly accurate) in numba, with the exact Jacobian of `evaluate`
                 and the O(n) linear solve of `motion.solve_linear`; steps land on the
                 corners of the fill curves.
``scipy-radau``  scipy.integrate.Radau with the analytic Jacobian as a sparse matrix
``scipy-bdf``    scipy.integrate.BDF, likewise.
``auto``         the compiled backend.

Tolerances: `rtol` from the consist; absolute tolerances rtol * scale with scales of 1 mm
for strokes, 0.1 m/s for stroke rates, 1 m/s for the lead speed, 10 m for its position and
the initial kinetic energy for the work integrals, so that a 100x tighter rtol is a 100x
tighter run in every component.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from numba import njit
from scipy import integrate, sparse

from engine.consist import Consist, parse_consist
from engine.devices import coupling_force
from engine.motion import (
    STANDSTILL_M_S,
    Train,
    build_train,
    evaluate,
    initial_state,
    jacobian_matrix,
    solve_linear,
    speeds,
)
from engine.result import Result, build_result

Progress = Callable[[float], None]

H_MAX_S = 0.25
"""Largest step [s]: keeps the dense output of the long stopping phase fine."""
H_FIRST_S = 1e-4
MAX_STEPS = 2_000_000


class SimulationError(RuntimeError):
    """The solver could not integrate the consist; the message says why."""


# --------------------------------------------------------------------------- step bookkeeping

# stats slots
S_LEAD_STOP_T, S_LEAD_STOP_X, S_MAX_DECEL, S_MAX_DECEL_T = range(4)
# counters slots
C_SAMPLES, C_STEPS, C_REJECTED, C_EVALS = range(4)
# peaks columns
P_TENSION, P_TENSION_T, P_COMPRESSION, P_COMPRESSION_T, P_MIN_STROKE, P_MAX_STROKE = range(6)


@njit(cache=True)
def _hermite(theta, h, a0, d0, a1, d1):
    t2 = theta * theta
    t3 = t2 * theta
    return (
        (2 * t3 - 3 * t2 + 1) * a0
        + (t3 - 2 * t2 + theta) * h * d0
        + (-2 * t3 + 3 * t2) * a1
        + (t3 - t2) * h * d1
    )


@njit(cache=True)
def _max_speed(theta, h, Y0, f0, Y1, f1, n):
    nc = n - 1
    v = _hermite(theta, h, Y0[2 * nc], f0[2 * nc], Y1[2 * nc], f1[2 * nc])
    top = v
    for i in range(nc):
        v -= _hermite(theta, h, Y0[nc + i], f0[nc + i], Y1[nc + i], f1[nc + i])
        if v > top:
            top = v
    return top


@njit(cache=True)
def accept_step(
    t0,
    h,
    Y0,
    f0,
    Y1,
    f1,
    couplings,
    n,
    dt,
    samples,
    counters,
    peaks,
    stats,
    end_at_standstill,
):
    """Book one accepted step; returns the fraction of it that the run keeps (1.0, or
    less when every vehicle came to a standstill inside it)."""
    nc = n - 1
    theta_end = 1.0
    if end_at_standstill and _max_speed(1.0, h, Y0, f0, Y1, f1, n) < STANDSTILL_M_S:
        lo = 0.0
        hi = 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if _max_speed(mid, h, Y0, f0, Y1, f1, n) < STANDSTILL_M_S:
                hi = mid
            else:
                lo = mid
        theta_end = hi

    # peaks at four points of the step (the start was the end of the previous step)
    for q in range(1, 5):
        theta = theta_end * q / 4.0
        tq = t0 + theta * h
        for i in range(nc):
            y = _hermite(theta, h, Y0[i], f0[i], Y1[i], f1[i])
            w = _hermite(theta, h, Y0[nc + i], f0[nc + i], Y1[nc + i], f1[nc + i])
            force = coupling_force(y, w, couplings[i])[0]
            if force > peaks[i, P_TENSION]:
                peaks[i, P_TENSION] = force
                peaks[i, P_TENSION_T] = tq
            if -force > peaks[i, P_COMPRESSION]:
                peaks[i, P_COMPRESSION] = -force
                peaks[i, P_COMPRESSION_T] = tq
            if y < peaks[i, P_MIN_STROKE]:
                peaks[i, P_MIN_STROKE] = y
            if y > peaks[i, P_MAX_STROKE]:
                peaks[i, P_MAX_STROKE] = y

    # the lead vehicle's stop
    iv = 2 * nc
    ix = 2 * nc + 1
    lead_stopped = _hermite(theta_end, h, Y0[iv], f0[iv], Y1[iv], f1[iv]) < STANDSTILL_M_S
    if stats[S_LEAD_STOP_T] < 0.0 and lead_stopped:
        lo = 0.0
        hi = theta_end
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if _hermite(mid, h, Y0[iv], f0[iv], Y1[iv], f1[iv]) < STANDSTILL_M_S:
                hi = mid
            else:
                lo = mid
        stats[S_LEAD_STOP_T] = t0 + hi * h
        stats[S_LEAD_STOP_X] = _hermite(hi, h, Y0[ix], f0[ix], Y1[ix], f1[ix])

    # largest deceleration of any vehicle, at the end of the step
    if theta_end == 1.0:
        a = f1[iv]
        for i in range(n):
            if i > 0:
                a -= f1[nc + i - 1]
            if -a > stats[S_MAX_DECEL]:
                stats[S_MAX_DECEL] = -a
                stats[S_MAX_DECEL_T] = t0 + h

    # samples every dt
    t_keep = t0 + theta_end * h
    width = samples.shape[1]
    k = counters[C_SAMPLES]
    while k < samples.shape[0]:
        ts = k * dt
        if ts > t_keep + 1e-9 * dt:
            break
        theta = (ts - t0) / h
        theta = min(max(theta, 0.0), theta_end)
        for j in range(width):
            samples[k, j] = _hermite(theta, h, Y0[j], f0[j], Y1[j], f1[j])
        k += 1
    counters[C_SAMPLES] = k
    counters[C_STEPS] += 1
    return theta_end


# --------------------------------------------------------------------------- Rodas4 kernel

# Rodas4 of Hairer & Wanner (1996), §IV.7, in the form
#   (1/(h*gamma) - J) K_i = f(t + alpha_i h, Y + sum_j A_ij K_j) + sum_j C_ij/h K_j + h*g_i*f_t
#   Y1 = Y + sum_j M_j K_j,   error estimate K_6.
_GAMMA = 0.25
_ALPHA = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
_G = np.array([0.25, -0.1043, 0.1035, -0.03620000000000023, 0.0, 0.0])
_A = np.zeros((6, 6))
_A[1, 0] = 1.544
_A[2, :2] = [0.9466785280815826, 0.2557011698983284]
_A[3, :3] = [3.314825187068521, 2.896124015972201, 0.9986419139977817]
_A[4, :4] = [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950]
_A[5, :5] = [*_A[4, :4], 1.0]
_C = np.zeros((6, 6))
_C[1, 0] = -5.6688
_C[2, :2] = [-2.430093356833875, -0.2063599157091915]
_C[3, :3] = [-0.1073529058151375, -9.594562251023355, -20.47028614809616]
_C[4, :4] = [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160]
_C[5, :5] = [
    8.083246795921522,
    -7.981132988064893,
    -31.52159432874371,
    16.31930543123136,
    -6.058818238834054,
]
_M = np.array([*_A[4, :4], 1.0, 1.0])

STATUS_DONE, STATUS_STANDSTILL, STATUS_BUFFER, STATUS_STEP_SMALL, STATUS_NONFINITE = range(5)
STATUS_BUDGET = 5  # t_report passed or max_attempts made: back to Python for progress

# The kernel returns to Python, which reports progress (and may be cancelled), after
# ATTEMPTS_PER_CALL step attempts or once an accepted step passes t_report, whichever comes
# first: steps for the braking transient, where most of them are, simulated time for the
# rest. Neither shortens a step, so the steps do not depend on how often it returns.
ATTEMPTS_PER_CALL = 256
# ctrl: the step controller's memory carried from one call to the next, so that returning
# to Python does not change the sequence of steps: [last attempt rejected, h_acc, err_acc]
CTRL_REJECTED, CTRL_H_ACC, CTRL_ERR_ACC = range(3)


# nogil: a run computing in a thread (a Dask worker's) must not starve the threads beside it
# (the worker's event loop sends heartbeats and the run's progress events meanwhile).
@njit(cache=True, nogil=True)
def rodas_advance(
    t,
    h,
    Y,
    t_stop,
    t_report,
    max_attempts,
    ctrl,
    rtol,
    atol,
    breaks,
    vehicles,
    couplings,
    curve_times,
    curve_fractions,
    curve_offsets,
    midpoint,
    gradient_from,
    gradient_sin,
    dt,
    samples,
    counters,
    peaks,
    stats,
    end_at_standstill,
    alpha_c,
    g_c,
    a_c,
    c_c,
    m_c,
):
    """Integrate from t towards t_stop with Rodas4, returning early after ``max_attempts``
    step attempts or past ``t_report``; returns (status, t, h). Y and ctrl (the step
    controller's memory) are updated."""
    n = vehicles.shape[0]
    N = Y.shape[0]
    f0 = np.empty(N)
    ft0 = np.empty(N)
    jac0 = np.zeros((8, n))
    f1 = np.empty(N)
    ft1 = np.empty(N)
    jac1 = np.zeros((8, n))
    fs = np.empty(N)
    fts = np.empty(N)
    jacs = np.zeros((8, n))
    K = np.empty((6, N))
    Ys = np.empty(N)
    rhs = np.empty(N)
    Ynew = np.empty(N)
    work = np.zeros((3, n + 1))
    work_solve = np.zeros((5, n))
    ct, cf, co = curve_times, curve_fractions, curve_offsets
    mp, gf, gs = midpoint, gradient_from, gradient_sin
    evaluate(t, Y, False, vehicles, couplings, ct, cf, co, mp, gf, gs, f0, jac0, ft0, work)
    counters[C_EVALS] += 1
    rejected = ctrl[CTRL_REJECTED] > 0.5
    h_acc = ctrl[CTRL_H_ACC]
    err_acc = ctrl[CTRL_ERR_ACC]
    nb = breaks.shape[0]
    bidx = 0
    attempts = 0
    while True:
        tiny = 1e-12 * max(1.0, abs(t))
        status = -1
        if t >= t_stop - tiny:
            status = STATUS_DONE
        elif samples.shape[0] - counters[C_SAMPLES] < h / dt + 3:
            status = STATUS_BUFFER
        elif attempts >= max_attempts or (attempts > 0 and t >= t_report):
            status = STATUS_BUDGET
        if status >= 0:
            ctrl[CTRL_REJECTED] = 1.0 if rejected else 0.0
            ctrl[CTRL_H_ACC] = h_acc
            ctrl[CTRL_ERR_ACC] = err_acc
            return status, t, h
        attempts += 1
        while bidx < nb and breaks[bidx] <= t + tiny:
            bidx += 1
        t_target = t_stop
        if bidx < nb and breaks[bidx] < t_target:
            t_target = breaks[bidx]
        hit = False
        h_try = min(h, H_MAX_S)
        if t + h_try >= t_target - tiny:
            h_try = t_target - t
            hit = True
        if h_try < 1e-14 * max(1.0, abs(t)):
            return STATUS_STEP_SMALL, t, h
        alpha = 1.0 / (h_try * _GAMMA)
        for s in range(6):
            if s == 0:
                for j in range(N):
                    fs[j] = f0[j]
            else:
                for j in range(N):
                    acc = Y[j]
                    for q in range(s):
                        acc += a_c[s, q] * K[q, j]
                    Ys[j] = acc
                left = hit and alpha_c[s] == 1.0
                ts = t_target if left else t + alpha_c[s] * h_try
                evaluate(
                    ts, Ys, left, vehicles, couplings, ct, cf, co, mp, gf, gs, fs, jacs, fts, work
                )
                counters[C_EVALS] += 1
            for j in range(N):
                acc = fs[j] + h_try * g_c[s] * ft0[j]
                for q in range(s):
                    acc += c_c[s, q] / h_try * K[q, j]
                rhs[j] = acc
            solve_linear(alpha, vehicles, jac0, rhs, K[s], work_solve)
        err = 0.0
        finite = True
        for j in range(N):
            acc = Y[j]
            for q in range(6):
                acc += m_c[q] * K[q, j]
            Ynew[j] = acc
            scale = atol[j] + rtol * max(abs(Y[j]), abs(acc))
            e = K[5, j] / scale
            err += e * e
            if not math.isfinite(acc):
                finite = False
        err = math.sqrt(err / N)
        if not finite or not math.isfinite(err):
            h = 0.2 * h_try
            counters[C_REJECTED] += 1
            rejected = True
            if h < 1e-14 * max(1.0, abs(t)):
                return STATUS_NONFINITE, t, h
            continue
        if err <= 1.0:
            t_new = t_target if hit else t + h_try
            evaluate(
                t_new, Ynew, hit, vehicles, couplings, ct, cf, co, mp, gf, gs, f1, jac1, ft1, work
            )
            counters[C_EVALS] += 1
            theta = accept_step(
                t,
                h_try,
                Y,
                f0,
                Ynew,
                f1,
                couplings,
                n,
                dt,
                samples,
                counters,
                peaks,
                stats,
                end_at_standstill,
            )
            if theta < 1.0:
                for j in range(N):
                    Y[j] = _hermite(theta, h_try, Y[j], f0[j], Ynew[j], f1[j])
                return STATUS_STANDSTILL, t + theta * h_try, h
            # step-size control of Hairer's RODAS: the standard estimate, and
            # Gustafsson's predictive one once there is a previous accepted step
            quot = min(5.0, max(1.0 / 6.0, err**0.25 / 0.9))
            if h_acc > 0.0:
                pred = h_acc / h_try * (err * err / err_acc) ** 0.25 / 0.9
                quot = max(quot, min(5.0, max(1.0 / 6.0, pred)))
            h_acc = h_try
            err_acc = max(1e-2, err)
            h_new = h_try / quot
            if rejected:
                h_new = min(h_new, h_try)
            if hit and h_new < h and err < 1.0:
                h_new = h  # a step shortened to land on a corner says little of the next one
            t = t_new
            for j in range(N):
                Y[j] = Ynew[j]
            if hit:
                evaluate(
                    t, Y, False, vehicles, couplings, ct, cf, co, mp, gf, gs, f0, jac0, ft0, work
                )
                counters[C_EVALS] += 1
            else:
                f0, f1 = f1, f0
                ft0, ft1 = ft1, ft0
                jac0, jac1 = jac1, jac0
            h = h_new
            rejected = False
        else:
            h = h_try / min(5.0, max(1.0 / 6.0, err**0.25 / 0.9))
            counters[C_REJECTED] += 1
            rejected = True


# --------------------------------------------------------------------------- driver


class _Run:
    """The mutable bookkeeping of one integration, shared by the backends."""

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
        scale[:nc] = 1e-3
        # 0.1 m/s: at rtol 1e-6 the stroke rates are then held to 1e-7 m/s, a thousandth
        # of the width 1/u = 1e-4 m/s in which the friction term switches (MODEL.md §9)
        scale[nc : 2 * nc] = 1e-1
        scale[2 * nc] = 1.0
        scale[2 * nc + 1] = 10.0
        scale[2 * nc + 2 :] = max(self.kinetic0, 1.0)
        self.atol = rtol * scale
        self.t_end = consist.t_end_s
        # without series, sample only the start and the end
        self.dt = consist.scenario.output_interval_s if series else 2.0 * self.t_end
        self.end_at_standstill = consist.scenario.end == "standstill"
        self.samples = np.zeros((self._initial_capacity(), 2 * nc + 2))
        self.counters = np.zeros(4, dtype=np.int64)
        self.peaks = np.zeros((nc, 6))
        self.peaks[:, P_TENSION_T] = -1.0
        self.peaks[:, P_COMPRESSION_T] = -1.0
        self.stats = np.array([-1.0, 0.0, 0.0, 0.0])
        self.breaks = train.brakes.breakpoints(self.t_end)
        self.t = 0.0

    def _initial_capacity(self) -> int:
        horizon = self.t_end
        if self.end_at_standstill:
            horizon = min(horizon, 1.5 * self.estimated_stop_s() + 5.0)
        return int(horizon / self.dt) + 3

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
        bigger = np.zeros((2 * self.samples.shape[0], self.samples.shape[1]))
        bigger[: self.samples.shape[0]] = self.samples
        self.samples = bigger

    def start(self) -> bool:
        """Book t = 0; True if the train already stands."""
        self.samples[0] = self.Y[: self.samples.shape[1]]
        self.counters[C_SAMPLES] = 1
        n = self.train.n
        if self.end_at_standstill and speeds(self.Y, n, np.empty(n)).max() < STANDSTILL_M_S:
            self.stats[S_LEAD_STOP_T] = 0.0
            return True
        return False

    def progress_fraction(self) -> float:
        horizon = self.estimated_stop_s() if self.end_at_standstill else self.t_end
        return min(0.99, self.t / max(horizon, 1e-9))


def _report(progress: Progress | None, fraction: float) -> None:
    if progress is not None:
        progress(fraction)


def _integrate_compiled(run: _Run, progress: Progress | None) -> str:
    args = run.train.args()
    h = H_FIRST_S
    ctrl = np.array([0.0, 0.0, 1.0])  # not rejected, no previous step (CTRL_*)
    report_every_s = max(run.t_end / 50.0, 0.5)
    while True:
        status, t, h = rodas_advance(
            run.t,
            h,
            run.Y,
            run.t_end,
            run.t + report_every_s,
            ATTEMPTS_PER_CALL,
            ctrl,
            run.rtol,
            run.atol,
            run.breaks,
            *args,
            run.dt,
            run.samples,
            run.counters,
            run.peaks,
            run.stats,
            run.end_at_standstill,
            _ALPHA,
            _G,
            _A,
            _C,
            _M,
        )
        run.t = t
        if status == STATUS_BUFFER:
            run.grow_samples()
            continue
        if status == STATUS_STEP_SMALL:
            raise SimulationError(f"step size too small at t = {t:.6g} s")
        if status == STATUS_NONFINITE:
            raise SimulationError(f"the solution became non-finite at t = {t:.6g} s")
        if run.counters[C_STEPS] > MAX_STEPS:
            raise SimulationError(f"more than {MAX_STEPS} steps by t = {t:.6g} s")
        if status == STATUS_STANDSTILL or t >= run.t_end - 1e-12 * max(1.0, run.t_end):
            return "standstill" if status == STATUS_STANDSTILL else "end"
        _report(progress, run.progress_fraction())


def _integrate_scipy(run: _Run, method: str, progress: Progress | None) -> str:
    train = run.train
    args = train.args()
    n, N = train.n, train.n_state
    jac_buf = np.zeros((8, n))
    ft_buf = np.empty(N)
    work = np.zeros((3, n + 1))

    def fun(t: float, Y: np.ndarray) -> np.ndarray:
        dY = np.empty(N)
        evaluate(t, Y, False, *args, dY, jac_buf, ft_buf, work)
        return dY

    def jac(t: float, Y: np.ndarray) -> sparse.csc_matrix:
        coeff = np.zeros((8, n))
        evaluate(t, Y, False, *args, np.empty(N), coeff, np.empty(N), work)
        return sparse.csc_matrix(jacobian_matrix(train, coeff))

    solver_class = {"scipy-radau": integrate.Radau, "scipy-bdf": integrate.BDF}[method]
    solver = solver_class(
        fun,
        0.0,
        run.Y.copy(),
        run.t_end,
        rtol=run.rtol,
        atol=run.atol,
        jac=jac,
        max_step=H_MAX_S,
        first_step=H_FIRST_S,
    )
    f0 = fun(0.0, run.Y)
    Y0 = run.Y.copy()
    last_report = time.monotonic()
    while solver.status == "running":
        message = solver.step()
        if solver.status == "failed":
            raise SimulationError(f"{method}: {message} (t = {solver.t:.6g} s)")
        t0, t1 = solver.t_old, solver.t
        Y1 = solver.y.copy()
        f1 = fun(t1, Y1)
        while run.samples.shape[0] - run.counters[C_SAMPLES] < (t1 - t0) / run.dt + 3:
            run.grow_samples()
        theta = accept_step(
            t0,
            t1 - t0,
            Y0,
            f0,
            Y1,
            f1,
            train.couplings,
            n,
            run.dt,
            run.samples,
            run.counters,
            run.peaks,
            run.stats,
            run.end_at_standstill,
        )
        if theta < 1.0:
            run.Y = _hermite(theta, t1 - t0, Y0, f0, Y1, f1)
            run.t = t0 + theta * (t1 - t0)
            return "standstill"
        Y0, f0 = Y1, f1
        run.t = t1
        run.Y = Y1
        if progress is not None and time.monotonic() - last_report > 0.2:
            last_report = time.monotonic()
            progress(run.progress_fraction())
    run.counters[C_REJECTED] = 0  # scipy does not report rejected steps
    return "end"


def simulate(
    consist: Consist | dict[str, Any],
    *,
    progress: Progress | None = None,
    series: bool = True,
) -> Result:
    """Run a consist to its end and return the result (MODEL.md §5, §8).

    Parameters
    ----------
    consist : Consist or consist JSON (validated here)
    progress : callable(fraction in [0, 1]), called every few percent of the run
    series : False to skip the sampled series (peaks and summary are unchanged)

    Raises
    ------
    ConsistError
        for invalid input (nothing is run).
    SimulationError
        if the solver fails.
    """
    if not isinstance(consist, Consist):
        consist = parse_consist(consist)
    started = time.perf_counter()
    train = build_train(consist)
    method = consist.solver.method
    if method == "auto":
        method = "compiled"
    run = _Run(consist, train, consist.solver.rtol, series)
    _report(progress, 0.0)
    if run.start():
        ending = "standstill"
    elif method == "compiled":
        ending = _integrate_compiled(run, progress)
    else:
        ending = _integrate_scipy(run, method, progress)
    wall = time.perf_counter() - started
    result = build_result(
        consist,
        train,
        samples=run.samples[: run.counters[C_SAMPLES]],
        dt=run.dt,
        final_state=run.Y,
        t_end=run.t,
        peaks=run.peaks,
        stats=run.stats,
        solver={
            "method": "rodas4-numba" if method == "compiled" else method,
            "rtol": run.rtol,
            "steps": int(run.counters[C_STEPS]),
            "rejected_steps": int(run.counters[C_REJECTED]),
            "wall_s": wall,
        },
        ended_by=ending,
    )
    _report(progress, 1.0)
    return result


def _simulate_for_batch(consist: Consist | dict[str, Any], series: bool) -> Result:
    return simulate(consist, series=series)


def simulate_many(
    consists: Iterable[Consist | dict[str, Any]],
    workers: int | None = None,
    *,
    series: bool = False,
) -> list[Result]:
    """Run many consists on a process pool (default: one worker per CPU), in order.

    Series are left out unless asked for: a study of many runs wants the peaks, and the
    series of a thousand runs would be gigabytes to send back from the workers.
    """
    items = list(consists)
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(items) <= 1:
        return [simulate(c, series=series) for c in items]
    with ProcessPoolExecutor(max_workers=workers, initializer=warm_up) as pool:
        chunk = max(1, len(items) // (8 * workers))
        return list(pool.map(_simulate_for_batch, items, [series] * len(items), chunksize=chunk))


_WARM = False


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels once in this process."""
    global _WARM
    if _WARM:
        return
    from engine import presets

    data = presets.load("paper")
    data["vehicles"] = data["vehicles"][:2]
    data["scenario"].update(end="duration", duration_s=0.2, max_duration_s=0.2)
    simulate(data)
    _WARM = True
