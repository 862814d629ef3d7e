"""The step bookkeeping every backend shares: `accept_step` and the slots of a run's arrays.

A backend integrates; after every accepted step [t0, t0 + h] it hands (Y0, f0, Y1, f1) to
`accept_step`, which books the step into the run's `RunBuffers` (`engine.kernels.tables`,
allocated by `engine.solvers.run.Run`; the solver contract of `engine.solvers.dispatch`).
The arrays are plain numpy, indexed by the slot names below, so that the compiled kernel
(`engine.kernels.rodas`) fills them without leaving numba and `engine.results` reads them by
name.
"""

from __future__ import annotations

import math

from numba import njit

from engine.kernels.devices import GEAR_SLOT, HALF_SLACK, LIM_BUF, LIM_DRAW, coupling_force
from engine.kernels.motion import QUADRATURES, STANDSTILL_M_S

H_MAX_S = 0.25
"""Largest step [s]: keeps the dense output of the long stopping phase fine."""
H_FIRST_S = 1e-4
"""First step tried [s]."""
# stats slots: the lead vehicle's stop time [s] (-1 until it stops) and distance [m], the
# largest deceleration of any vehicle [m/s^2], its time [s] and the vehicle (0-based)
S_LEAD_STOP_T, S_LEAD_STOP_X, S_MAX_DECEL, S_MAX_DECEL_T, S_MAX_DECEL_VEHICLE = range(5)
# counters slots: samples written, accepted steps, rejected steps, evaluations of the
# right-hand side (reported as ``nfev``), samples of the chosen positions written, rows of
# the step trace written (`engine.kernels.rodas.trace_attempt`)
C_SAMPLES, C_STEPS, C_REJECTED, C_EVALS, C_POSITION_SAMPLES, C_TRACE = range(6)
COUNTER_SLOTS = 6
# envelope slots (axis 1 of Run.envelope, one row per sample, one column per coupling): the
# least and largest force [N] and stroke [m] over the sample's interval (t_{k-1}, t_k]
E_FORCE_MIN, E_FORCE_MAX, E_STROKE_MIN, E_STROKE_MAX = range(4)
ENVELOPE_SLOTS = 4
# position slots (axis 1 of Run.position_samples, one column per chosen coupling): stroke
# [m] and force [N] every position_interval_s
PS_STROKE, PS_FORCE = range(2)
POSITION_SLOTS = 2
# peaks columns, one row per coupling: largest tension [N] and its time [s] (-1: none yet),
# largest compression [N] (a magnitude) and its time [s], smallest and largest stroke [m],
# the first time the buffers or the draw gear went past their stroke limit [s] (-1: never)
(
    P_TENSION,
    P_TENSION_T,
    P_COMPRESSION,
    P_COMPRESSION_T,
    P_MIN_STROKE,
    P_MAX_STROKE,
    P_SOLID_T,
) = range(7)
PEAK_COLUMNS = 7


@njit(cache=True)
def hermite(theta, h, a0, d0, a1, d1):
    """The cubic Hermite interpolant of a step at theta = (t - t0)/h in [0, 1].

    a0, a1 are the values at the step's ends, d0, d1 their time derivatives [per s], h the
    step [s]; fourth-order accurate, as the methods' own dense outputs.
    """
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
    """Largest speed of any vehicle [m/s] at theta of the step, from the interpolated lead
    speed and stroke rates (v_{i+1} = v_i - w_i)."""
    nc = n - 1
    v = hermite(theta, h, Y0[2 * nc], f0[2 * nc], Y1[2 * nc], f1[2 * nc])
    top = v
    for i in range(nc):
        v -= hermite(theta, h, Y0[nc + i], f0[nc + i], Y1[nc + i], f1[nc + i])
        if v > top:
            top = v
    return top


@njit(cache=True)
def stroke_and_force(theta, h, Y0, f0, Y1, f1, couplings, i, nc):
    """Coupling i's stroke [m] and force [N] at theta of the step."""
    y = hermite(theta, h, Y0[i], f0[i], Y1[i], f1[i])
    slot = couplings[i, GEAR_SLOT]
    if slot >= 0.0:  # a gear_table connection: its force is a state
        zi = 3 * nc + 2 + QUADRATURES + int(slot)
        return y, hermite(theta, h, Y0[zi], f0[zi], Y1[zi], f1[zi])
    w = hermite(theta, h, Y0[nc + i], f0[nc + i], Y1[nc + i], f1[nc + i])
    return y, coupling_force(y, w, couplings[i])[0]


@njit(cache=True)
def book_envelope(envelope, k, i, y, force):
    """Widen the interval k of coupling i's envelope to hold (stroke y [m], force [N])."""
    if force < envelope[k, E_FORCE_MIN, i]:
        envelope[k, E_FORCE_MIN, i] = force
    if force > envelope[k, E_FORCE_MAX, i]:
        envelope[k, E_FORCE_MAX, i] = force
    if y < envelope[k, E_STROKE_MIN, i]:
        envelope[k, E_STROKE_MIN, i] = y
    if y > envelope[k, E_STROKE_MAX, i]:
        envelope[k, E_STROKE_MAX, i] = y


@njit(cache=True)
def sampled_index(j, nc):
    """The index in Y of column j of the samples: the strokes, stroke rates, lead speed and
    position (the first 2nc+2 of Y), then the gear forces (the last ng of Y)."""
    return j if j < 2 * nc + 2 else j + nc + QUADRATURES


@njit(cache=True)
def standstill_fraction(h, Y0, f0, Y1, f1, n):
    """The fraction of the step at which every vehicle has come to a standstill (its
    largest speed below STANDSTILL_M_S, bisected), 1.0 if some vehicle still moves at its
    end."""
    theta_end = 1.0
    if _max_speed(1.0, h, Y0, f0, Y1, f1, n) < STANDSTILL_M_S:
        lo = 0.0
        hi = 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if _max_speed(mid, h, Y0, f0, Y1, f1, n) < STANDSTILL_M_S:
                hi = mid
            else:
                lo = mid
        theta_end = hi
    return theta_end


@njit(cache=True)
def book_peaks(t0, h, theta_end, Y0, f0, Y1, f1, train, run):
    """The couplings' peaks (tension, compression, strokes, when first solid) at four
    points of the kept part of the step (the start was the end of the previous step), each widening the envelope's interval that holds it."""
    couplings = train.couplings
    nc = train.vehicles.shape[0] - 1
    peaks = run.peaks
    envelope = run.envelope
    has_envelope = envelope.shape[0] > 0
    for q in range(1, 5):
        theta = theta_end * q / 4.0
        tq = t0 + theta * h
        kq = int(math.ceil(tq / run.dt - 1e-9)) if has_envelope else 0
        for i in range(nc):
            y, force = stroke_and_force(theta, h, Y0, f0, Y1, f1, couplings, i, nc)
            if has_envelope:
                book_envelope(envelope, kq, i, y, force)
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
            if peaks[i, P_SOLID_T] < 0.0:
                # travel beyond the free play past the limit of the side that works
                hs = couplings[i, HALF_SLACK]
                buffers_solid = -y - hs > couplings[i, LIM_BUF]
                draw_solid = y - hs > couplings[i, LIM_DRAW]
                if buffers_solid or draw_solid:
                    peaks[i, P_SOLID_T] = tq


@njit(cache=True)
def book_stats(t0, h, theta_end, Y0, f0, Y1, f1, n, stats):
    """The lead vehicle's stop: its speed falls through STANDSTILL_M_S (a train that
    starts at rest has not stopped until it has run and come to a stand); and the largest
    deceleration of any vehicle, at the end of the step."""
    nc = n - 1
    iv = 2 * nc
    ix = 2 * nc + 1
    lead_stopped = hermite(theta_end, h, Y0[iv], f0[iv], Y1[iv], f1[iv]) < STANDSTILL_M_S
    if stats[S_LEAD_STOP_T] < 0.0 and lead_stopped and Y0[iv] >= STANDSTILL_M_S:
        lo = 0.0
        hi = theta_end
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if hermite(mid, h, Y0[iv], f0[iv], Y1[iv], f1[iv]) < STANDSTILL_M_S:
                hi = mid
            else:
                lo = mid
        stats[S_LEAD_STOP_T] = t0 + hi * h
        stats[S_LEAD_STOP_X] = hermite(hi, h, Y0[ix], f0[ix], Y1[ix], f1[ix])
    if theta_end == 1.0:
        a = f1[iv]
        for i in range(n):
            if i > 0:
                a -= f1[nc + i - 1]
            if -a > stats[S_MAX_DECEL]:
                stats[S_MAX_DECEL] = -a
                stats[S_MAX_DECEL_T] = t0 + h
                stats[S_MAX_DECEL_VEHICLE] = i


@njit(cache=True)
def book_samples(t0, h, theta_end, Y0, f0, Y1, f1, train, run):
    """The samples every run.dt up to the kept end of the step (with an envelope, each
    also widens its own interval, so that min <= sample <= max holds exactly)."""
    couplings = train.couplings
    nc = train.vehicles.shape[0] - 1
    dt = run.dt
    samples = run.samples
    envelope = run.envelope
    has_envelope = envelope.shape[0] > 0
    t_keep = t0 + theta_end * h
    width = samples.shape[1]
    k = run.counters[C_SAMPLES]
    while k < samples.shape[0]:
        ts = k * dt
        if ts > t_keep + 1e-9 * dt:
            break
        theta = (ts - t0) / h
        theta = min(max(theta, 0.0), theta_end)
        for j in range(width):
            src = sampled_index(j, nc)
            samples[k, j] = hermite(theta, h, Y0[src], f0[src], Y1[src], f1[src])
        if has_envelope:
            for i in range(nc):
                y, force = stroke_and_force(theta, h, Y0, f0, Y1, f1, couplings, i, nc)
                book_envelope(envelope, k, i, y, force)
        k += 1
    run.counters[C_SAMPLES] = k


@njit(cache=True)
def book_positions(t0, h, theta_end, Y0, f0, Y1, f1, train, run):
    """The chosen couplings' strokes and forces every run.position_dt up to the kept end
    of the step."""
    couplings = train.couplings
    nc = train.vehicles.shape[0] - 1
    positions = run.positions
    position_dt = run.position_dt
    position_samples = run.position_samples
    t_keep = t0 + theta_end * h
    k = run.counters[C_POSITION_SAMPLES]
    while k < position_samples.shape[0]:
        ts = k * position_dt
        if ts > t_keep + 1e-9 * position_dt:
            break
        theta = (ts - t0) / h
        theta = min(max(theta, 0.0), theta_end)
        for p in range(positions.shape[0]):
            y, force = stroke_and_force(theta, h, Y0, f0, Y1, f1, couplings, positions[p], nc)
            position_samples[k, PS_STROKE, p] = y
            position_samples[k, PS_FORCE, p] = force
        k += 1
    run.counters[C_POSITION_SAMPLES] = k


@njit(cache=True)
def accept_step(t0, h, Y0, f0, Y1, f1, train, run):
    """Book one accepted step [t0, t0 + h] of the `train` (`TrainTables`) into the `run`'s
    buffers (`RunBuffers`); returns the fraction of it that the run keeps (1.0, or less
    when every vehicle came to a standstill inside it).

    With an envelope (rows: the samples; none: zero rows), every point at which the peaks
    are taken and every sample widens the interval (t_{k-1}, t_k] of sample k that holds
    it. The couplings `run.positions` (0-based) are sampled every `run.position_dt` [s]
    into `run.position_samples` (zero rows: none).

    The parts: `standstill_fraction`, `book_peaks`, `book_stats`, `book_samples`,
    `book_positions`.
    """
    n = train.vehicles.shape[0]
    theta_end = 1.0
    if run.end_at_standstill:
        theta_end = standstill_fraction(h, Y0, f0, Y1, f1, n)
    book_peaks(t0, h, theta_end, Y0, f0, Y1, f1, train, run)
    book_stats(t0, h, theta_end, Y0, f0, Y1, f1, n, run.stats)
    book_samples(t0, h, theta_end, Y0, f0, Y1, f1, train, run)
    book_positions(t0, h, theta_end, Y0, f0, Y1, f1, train, run)
    run.counters[C_STEPS] += 1
    return theta_end
