"""Buffer and draw-gear force laws (MODEL.md §2, paper eq. 1-3).

The kernel `coupling_force` is jit-compiled and shared by every solver backend. A coupling
row of parameters is laid out as `COUPLING_FIELDS` (see `coupling_table`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from engine.consist import Coupling

# columns of the coupling parameter table, one row per coupling
KE_BUF, KF_BUF, LIM_BUF, KS_BUF, KE_DRAW, KF_DRAW, LIM_DRAW, KS_DRAW, U_SCALE, HALF_SLACK = range(
    10
)
COUPLING_FIELDS = 10


def coupling_table(couplings: tuple[Coupling, ...]) -> np.ndarray:
    """Parameter rows of the couplings, SI units, shape (n-1, COUPLING_FIELDS).

    A stroke limit of inf (no limit) is stored as 1e300 so that the kernel stays branch-free.
    """
    table = np.zeros((len(couplings), COUPLING_FIELDS))
    for row, c in zip(table, couplings, strict=True):
        if c.law != "spring_friction":
            raise NotImplementedError("the gear_table law is not in the kernel yet")
        row[KE_BUF] = c.buffer.elastic_n_per_m
        row[KF_BUF] = c.buffer.friction_n_per_m
        row[LIM_BUF] = min(c.buffer.stroke_limit_m, 1e300)
        row[KS_BUF] = c.buffer.solid_stiffness_n_per_m
        row[KE_DRAW] = c.draw_gear.elastic_n_per_m
        row[KF_DRAW] = c.draw_gear.friction_n_per_m
        row[LIM_DRAW] = min(c.draw_gear.stroke_limit_m, 1e300)
        row[KS_DRAW] = c.draw_gear.solid_stiffness_n_per_m
        row[U_SCALE] = c.friction_scale_s_per_m
        row[HALF_SLACK] = 0.5 * c.slack_m
    return table


@njit(cache=True)
def coupling_force(stroke, stroke_rate, p):
    """Force of one coupling and its partial derivatives (MODEL.md §2, paper eq. 3).

    F = k_e*d + k_f*|d|*tanh(u*dd) for the side that works, plus
    k_s*(|d| - limit) past the stroke limit, where d is the stroke beyond the free play
    (slack/2 on either side of zero).

    Parameters
    ----------
    stroke : float [m]         Delta_i, > 0 extension (draw gear), < 0 compression (buffers)
    stroke_rate : float [m/s]  d(Delta_i)/dt
    p : array (COUPLING_FIELDS,)  parameter row from `coupling_table`

    Returns
    -------
    force : float [N]           positive in tension
    friction_force : float [N]  the friction part k_f*|d|*tanh(u*dd); its power
                                friction_force*stroke_rate >= 0 is dissipated
    stiffness : float [N/m]     dF/d(stroke)
    damping : float [N s/m]     dF/d(stroke_rate)
    friction_stiffness : float [N/m]  d(friction_force)/d(stroke)
    """
    half_slack = p[HALF_SLACK]
    if stroke > half_slack:
        d = stroke - half_slack
        ke, kf, lim, ks = p[KE_DRAW], p[KF_DRAW], p[LIM_DRAW], p[KS_DRAW]
        sign = 1.0
    elif stroke < -half_slack:
        d = -half_slack - stroke
        ke, kf, lim, ks = p[KE_BUF], p[KF_BUF], p[LIM_BUF], p[KS_BUF]
        sign = -1.0
    else:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    # here d = |travel| > 0 and sign gives its direction
    u = p[U_SCALE]
    th = math.tanh(u * stroke_rate)
    friction = kf * d * th
    force = sign * ke * d + friction
    friction_stiffness = sign * kf * th
    stiffness = ke + friction_stiffness
    if d > lim:
        force += sign * ks * (d - lim)
        stiffness += ks
    damping = kf * d * u * (1.0 - th * th)
    return force, friction, stiffness, damping, friction_stiffness


@njit(cache=True)
def coupling_energy(stroke, p):
    """Elastic energy stored in one coupling [J] (springs and the solid part)."""
    half_slack = p[HALF_SLACK]
    if stroke > half_slack:
        d = stroke - half_slack
        ke, lim, ks = p[KE_DRAW], p[LIM_DRAW], p[KS_DRAW]
    elif stroke < -half_slack:
        d = -half_slack - stroke
        ke, lim, ks = p[KE_BUF], p[LIM_BUF], p[KS_BUF]
    else:
        return 0.0
    energy = 0.5 * ke * d * d
    if d > lim:
        energy += 0.5 * ks * (d - lim) ** 2
    return energy


@njit(cache=True)
def coupling_forces(strokes, stroke_rates, table):
    """Forces [N] for arrays of strokes [m] and stroke rates [m/s], shape (n-1, m)."""
    out = np.empty(strokes.shape)
    for i in range(strokes.shape[0]):
        for k in range(strokes.shape[1]):
            out[i, k] = coupling_force(strokes[i, k], stroke_rates[i, k], table[i])[0]
    return out
