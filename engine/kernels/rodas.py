"""Rodas4 in numba: `rodas_advance`, the compiled backend's integrator.

Rodas4 of Hairer & Wanner, *Solving ODEs II* (1996), §IV.7: 6 stages, order 4(3),
L-stable, stiffly accurate, with the exact Jacobian of `engine.kernels.motion.evaluate`
and the O(n) linear solve of `engine.kernels.motion.solve_linear`; steps land on the
corners of the fill curves. Every accepted step goes to `engine.kernels.steps.accept_step`
inside the kernel. Its driver loop, which calls it again and again and reports progress in
between, is `engine.solvers.rodas.integrate_compiled`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from engine.kernels.devices import GEAR_SLOT
from engine.kernels.motion import JAC_ROWS, QUADRATURES, evaluate, solve_linear
from engine.kernels.steps import (
    C_EVALS,
    C_POSITION_SAMPLES,
    C_REJECTED,
    C_SAMPLES,
    C_TRACE,
    H_MAX_S,
    accept_step,
    hermite,
)


class RodasTableau(NamedTuple):
    """The coefficients of a Rosenbrock method in the form of `rodas_advance`."""

    gamma: float
    alpha: np.ndarray  # (6,) stage times
    g: np.ndarray  # (6,) the f_t weights
    a: np.ndarray  # (6, 6) stage points
    c: np.ndarray  # (6, 6) stage couplings
    m: np.ndarray  # (6,) weights of the solution


class StepLimits(NamedTuple):
    """What bounds `rodas_advance`'s steps beside the state: the tolerances (the error of a
    step is measured against atol + rtol*|Y|), the times steps land on, where the run ends
    and how many attempts one call makes before it returns to Python."""

    rtol: float
    atol: np.ndarray  # (N,) in the units of Y
    breaks: np.ndarray  # [s] increasing: corners of the right-hand side in time
    t_stop: float  # [s]
    max_attempts: int


# Rodas4 of Hairer & Wanner (1996), §IV.7, in the form
#   (1/(h*gamma) - J) K_i = f(t + alpha_i h, Y + sum_j A_ij K_j) + sum_j C_ij/h K_j + h*g_i*f_t
#   Y1 = Y + sum_j M_j K_j,   error estimate K_6.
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
RODAS4 = RodasTableau(gamma=0.25, alpha=_ALPHA, g=_G, a=_A, c=_C, m=_M)
"""Rodas4's tableau, the one `engine.solvers.rodas` integrates with."""

STATUS_DONE, STATUS_STANDSTILL, STATUS_BUFFER, STATUS_STEP_SMALL, STATUS_NONFINITE = range(5)
STATUS_BUDGET = 5  # t_report passed or max_attempts made: back to Python for progress

# trace columns (RunBuffers.trace, one row per step attempt while rows are left): the time
# [s] and step tried [s], its error estimate (<= 1 accepted), whether it was accepted and
# whether it landed on a break (a corner in time), the state index whose term of the error
# sum is largest and that term's share of the sum (0..1); the coupling that state belongs
# to (0-based; -1: none, e.g. the lead speed), its stroke [m] and stroke rate [m/s] at the
# step's start and its stroke at the step's end (NaN without a coupling), and the force z
# [N] of its gear at the start (NaN for a spring_friction law)
TR_T, TR_H, TR_ERR, TR_ACCEPTED, TR_HIT, TR_INDEX, TR_SHARE = range(7)
TR_COUPLING, TR_STROKE, TR_RATE, TR_STROKE_END, TR_Z = range(7, 12)
TRACE_COLUMNS = 12

# ctrl: the step controller's memory carried from one call to the next, so that returning
# to Python does not change the sequence of steps: [last attempt rejected, h_acc, err_acc]
CTRL_REJECTED, CTRL_H_ACC, CTRL_ERR_ACC = range(3)


@njit(cache=True, nogil=True)
def budget_status(t, h, t_report, attempts, limits, run):
    """Why `rodas_advance` returns before its next attempt at t with step h [s]: a status
    (done, a samples buffer too short for the step, the attempts' or t_report's budget
    spent), or -1 to go on."""
    samples, counters = run.samples, run.counters
    position_samples = run.position_samples
    tiny = 1e-12 * max(1.0, abs(t))
    status = -1
    if t >= limits.t_stop - tiny:
        status = STATUS_DONE
    elif samples.shape[0] - counters[C_SAMPLES] < h / run.dt + 3:
        status = STATUS_BUFFER  # (the envelope has the samples' rows)
    elif position_samples.shape[0] > 0 and (
        position_samples.shape[0] - counters[C_POSITION_SAMPLES] < h / run.position_dt + 3
    ):
        status = STATUS_BUFFER
    elif attempts >= limits.max_attempts or (attempts > 0 and t >= t_report):
        status = STATUS_BUDGET
    return status


@njit(cache=True, nogil=True)
def step_target(t, h, bidx, limits):
    """The step to try from t [s] with step h [s]: at most H_MAX_S, shortened to land on
    the next break or t_stop. bidx: the index of the first break not yet passed. Returns
    (bidx, t_target, h_try, hit: whether the step lands on t_target)."""
    breaks = limits.breaks
    nb = breaks.shape[0]
    tiny = 1e-12 * max(1.0, abs(t))
    while bidx < nb and breaks[bidx] <= t + tiny:
        bidx += 1
    t_target = limits.t_stop
    if bidx < nb and breaks[bidx] < t_target:
        t_target = breaks[bidx]
    hit = False
    h_try = min(h, H_MAX_S)
    if t + h_try >= t_target - tiny:
        h_try = t_target - t
        hit = True
    return bidx, t_target, h_try, hit


@njit(cache=True, nogil=True)
def rodas_stages(t, h_try, t_target, hit, Y, start, train, tableau, scratch, counters):
    """The six stages K of a step h_try [s] from (t, Y), the step landing on t_target when
    it `hit`s it: start is (f0, ft0, jac0) at the step's start; scratch: from
    `rodas_scratch` (its K is filled)."""
    f0, ft0, jac0 = start
    fs, fts, jacs, K, Ys, rhs, _, work, work_solve = scratch
    N = Y.shape[0]
    alpha_c, g_c, a_c, c_c = tableau.alpha, tableau.g, tableau.a, tableau.c
    alpha = 1.0 / (h_try * tableau.gamma)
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
            evaluate(ts, Ys, left, train, fs, jacs, fts, work)
            counters[C_EVALS] += 1
        for j in range(N):
            acc = fs[j] + h_try * g_c[s] * ft0[j]
            for q in range(s):
                acc += c_c[s, q] / h_try * K[q, j]
            rhs[j] = acc
        solve_linear(alpha, train, jac0, rhs, K[s], work_solve)


@njit(cache=True, nogil=True)
def step_error(Y, K, m_c, limits, Ynew):
    """The solution Ynew of a step from Y with stages K and weights m_c, and its error
    estimate: (the RMS of K_6 against atol + rtol*|Y|, whether Ynew is finite)."""
    N = Y.shape[0]
    rtol, atol = limits.rtol, limits.atol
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
    return err, finite


@njit(cache=True, nogil=True)
def state_coupling(j, nc, train):
    """The coupling (0-based) state index j belongs to (its stroke, stroke rate, friction
    work or gear force; `engine.kernels.motion`'s layout), or -1 (also for j = -1: no
    state, as for an error estimate that is NaN throughout)."""
    if j < 0:
        return -1
    if j < 2 * nc:
        return j % nc if nc > 0 else -1
    if 2 * nc + 2 <= j < 3 * nc + 2:
        return j - (2 * nc + 2)
    g = j - (3 * nc + 2 + QUADRATURES)
    if g >= 0:
        for c in range(nc):
            if train.couplings[c, GEAR_SLOT] == g:
                return c
    return -1


@njit(cache=True, nogil=True)
def trace_attempt(t, h_try, err, accepted, hit, Y, K, Ynew, limits, train, run):
    """Book a step attempt into the run's trace (`TR_*`): which state's error term is the
    largest, its share, and the coupling it belongs to, recomputed from K_6 as `step_error`
    weighs it. Called only for a traced run, so an untraced one does no work for it."""
    row = run.counters[C_TRACE]
    trace = run.trace
    rtol, atol = limits.rtol, limits.atol
    total = 0.0
    largest = -1.0
    index = -1
    for j in range(Y.shape[0]):
        e = K[5, j] / (atol[j] + rtol * max(abs(Y[j]), abs(Ynew[j])))
        e2 = e * e
        total += e2
        if e2 > largest:
            largest = e2
            index = j
    nc = train.couplings.shape[0]
    c = state_coupling(index, nc, train)
    trace[row, TR_T] = t
    trace[row, TR_H] = h_try
    trace[row, TR_ERR] = err
    trace[row, TR_ACCEPTED] = 1.0 if accepted else 0.0
    trace[row, TR_HIT] = 1.0 if hit else 0.0
    trace[row, TR_INDEX] = index
    trace[row, TR_SHARE] = largest / total if total > 0.0 else 0.0
    trace[row, TR_COUPLING] = c
    trace[row, TR_STROKE] = Y[c] if c >= 0 else np.nan
    trace[row, TR_RATE] = Y[nc + c] if c >= 0 else np.nan
    trace[row, TR_STROKE_END] = Ynew[c] if c >= 0 else np.nan
    g = int(train.couplings[c, GEAR_SLOT]) if c >= 0 else -1
    trace[row, TR_Z] = Y[3 * nc + 2 + QUADRATURES + g] if g >= 0 else np.nan
    run.counters[C_TRACE] = row + 1


@njit(cache=True, nogil=True)
def next_step_size(h, h_try, err, hit, rejected, h_acc, err_acc):
    """After an accepted step h_try [s] of error err (h: the step asked for before it was
    shortened, hit: whether it landed on a corner): step-size control of Hairer's RODAS,
    the standard estimate, and Gustafsson's predictive one once there is a previous
    accepted step (h_acc, err_acc). Returns (the next step, h_acc, err_acc)."""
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
    return h_new, h_acc, err_acc


@njit(cache=True, nogil=True)
def rodas_scratch(N, n):
    """The scratch arrays of a step for N states and n vehicles: the stages' f, f_t and
    Jacobian, K (6, N), the stage point, the right-hand side, Y1 and `evaluate`'s and
    `solve_linear`'s work."""
    return (
        np.empty(N),
        np.empty(N),
        np.zeros((JAC_ROWS, n)),
        np.empty((6, N)),
        np.empty(N),
        np.empty(N),
        np.empty(N),
        np.zeros((3, n + 1)),
        np.zeros((5, n)),
    )


# nogil: a run computing in a thread (a Dask worker's) must not starve the threads beside it
# (the worker's event loop sends heartbeats and the run's progress events meanwhile).
@njit(cache=True, nogil=True)
def rodas_advance(t, h, Y, t_report, ctrl, limits, train, run, tableau):
    """Integrate the `train` (`TrainTables`) from t towards limits.t_stop with the
    Rosenbrock method of `tableau` (Rodas4: `RODAS4`), returning early after
    ``limits.max_attempts`` step attempts or past ``t_report``; returns (status, t, h). Y,
    ctrl (the step controller's memory) and the `run`'s buffers (`RunBuffers`) are updated.

    counters[C_EVALS] counts the calls of `evaluate`: one at the start of each call, five
    per step attempt (stages 2-6; stage 1 is f at the step's start), one at the end of each
    accepted step (f1, which is the next step's first stage) and one more after a step that
    landed on a corner (the right limit there, where f jumps).

    The parts: `budget_status`, `step_target`, `rodas_stages`, `step_error`,
    `next_step_size`, and `accept_step` for every accepted step.
    """
    n = train.vehicles.shape[0]
    N = Y.shape[0]
    counters = run.counters
    f0 = np.empty(N)
    ft0 = np.empty(N)
    jac0 = np.zeros((JAC_ROWS, n))
    f1 = np.empty(N)
    ft1 = np.empty(N)
    jac1 = np.zeros((JAC_ROWS, n))
    scratch = rodas_scratch(N, n)
    K, Ynew, work = scratch[3], scratch[6], scratch[7]
    evaluate(t, Y, False, train, f0, jac0, ft0, work)
    counters[C_EVALS] += 1
    rejected = ctrl[CTRL_REJECTED] > 0.5
    h_acc = ctrl[CTRL_H_ACC]
    err_acc = ctrl[CTRL_ERR_ACC]
    bidx = 0
    attempts = 0
    while True:
        status = budget_status(t, h, t_report, attempts, limits, run)
        if status >= 0:
            ctrl[CTRL_REJECTED] = 1.0 if rejected else 0.0
            ctrl[CTRL_H_ACC] = h_acc
            ctrl[CTRL_ERR_ACC] = err_acc
            return status, t, h
        attempts += 1
        bidx, t_target, h_try, hit = step_target(t, h, bidx, limits)
        if h_try < 1e-14 * max(1.0, abs(t)):
            return STATUS_STEP_SMALL, t, h
        start = (f0, ft0, jac0)
        rodas_stages(t, h_try, t_target, hit, Y, start, train, tableau, scratch, counters)
        err, finite = step_error(Y, K, tableau.m, limits, Ynew)
        if run.trace.shape[0] > counters[C_TRACE]:
            accepted = finite and math.isfinite(err) and err <= 1.0
            trace_attempt(t, h_try, err, accepted, hit, Y, K, Ynew, limits, train, run)
        if not finite or not math.isfinite(err):
            h = 0.2 * h_try
            counters[C_REJECTED] += 1
            rejected = True
            if h < 1e-14 * max(1.0, abs(t)):
                return STATUS_NONFINITE, t, h
            continue
        if err <= 1.0:
            t_new = t_target if hit else t + h_try
            evaluate(t_new, Ynew, hit, train, f1, jac1, ft1, work)
            counters[C_EVALS] += 1
            theta = accept_step(t, h_try, Y, f0, Ynew, f1, train, run)
            if theta < 1.0:
                for j in range(N):
                    Y[j] = hermite(theta, h_try, Y[j], f0[j], Ynew[j], f1[j])
                return STATUS_STANDSTILL, t + theta * h_try, h
            h_new, h_acc, err_acc = next_step_size(h, h_try, err, hit, rejected, h_acc, err_acc)
            t = t_new
            for j in range(N):
                Y[j] = Ynew[j]
            if hit:
                evaluate(t, Y, False, train, f0, jac0, ft0, work)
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
