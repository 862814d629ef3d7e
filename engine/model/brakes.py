"""The brakes of a consist as the kernels' tables: B_max, the distributors' start times
and fill curves (docs/model.md §3, paper eq. 4), the rigging's force laws; the pneumatic
model's cylinder pressures as fill curves (engine.model.pneumatic, docs/air-brake.md). The
kernels that read them are `engine.kernels.brakes`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.kernels.brakes import FRICTION_GIVEN, FRICTION_KARWATZKI, karwatzki_mu
from engine.kernels.constants import G
from engine.model import pneumatic
from engine.model.consist import Brake, Consist

ADHESION_WARNING_LIMIT = 0.15
"""Braking adhesion above which wheels are likely to lock on dry rail (UIC 544-1 plans
passenger brakes for at most 0.15). A `max_force_kn` above mu*m*g with this mu warns."""


@dataclass(frozen=True)
class BrakeTables:
    """The brakes of a train as arrays for the kernel.

    max_force_n : (n,) [N]        B_max,i (0 for a vehicle without brake, and for every
                                  vehicle in a trip without air brake)
    start_s : (n,) [s]            t_i, when vehicle i's distributor starts (docs/model.md §3)
    curve_index : (n,) int        row of the vehicle's fill curve, -1 for no brake
    curve_times_s, curve_fractions : packed points of all curves
    curve_offsets : (n_curves + 1,)  points of curve k are [offsets[k], offsets[k+1])
    full_s : (n,) [s]             time after t_i when the curve first reaches its top
    friction : FrictionTable      the brakes' force laws for the kernel (`brake_force`)
    pneumatic_solution : PneumaticSolution | None   the pneumatic model's pressures the curves were
                                  made from (brake_system.model "pneumatic" with the air
                                  brake applied), kept for the result's pressure series
                                  and summary (engine.results); None for the wave model
    """

    max_force_n: np.ndarray
    start_s: np.ndarray
    curve_index: np.ndarray
    curve_times_s: np.ndarray
    curve_fractions: np.ndarray
    curve_offsets: np.ndarray
    full_s: np.ndarray
    warnings: tuple[str, ...]
    friction: FrictionTable
    pneumatic_solution: pneumatic.PneumaticSolution | None = None

    def breakpoints(self, t_end: float) -> np.ndarray:
        """Times in [0, t_end] where a fill curve has a corner: the solver steps onto them."""
        points = [t_end]
        for i, k in enumerate(self.curve_index):
            if k < 0:
                continue
            lo, hi = self.curve_offsets[k], self.curve_offsets[k + 1]
            points.extend(self.start_s[i] + self.curve_times_s[lo:hi])
        bp = np.unique(np.asarray(points, dtype=float))
        return bp[(bp > 0.0) & (bp <= t_end)]


def distributor_start_times(consist: Consist) -> np.ndarray:
    """t_i = brake_start + d_i / c + delay_i, at least brake_start (docs/model.md §3) [s].

    d_i is the distance between the midpoints of the valve vehicle and vehicle i, measured
    over the lengths over buffers; delay_i is the vehicle's `brake.delay_s` (response
    scatter of its distributor). A negative delay cannot start a distributor before the
    valve opens: the start is held at brake_start.
    """
    lengths = np.array([v.length_m for v in consist.vehicles])
    midpoints = np.cumsum(lengths) - 0.5 * lengths
    valve = consist.brake_system.valve_vehicle - 1
    distance = np.abs(midpoints - midpoints[valve])
    delay = np.array([v.brake.delay_s for v in consist.vehicles])
    start = consist.scenario.brake_start_s
    return np.maximum(start, start + distance / consist.brake_system.wave_speed_m_s + delay)


def full_brake_force_n(adhesion_coefficient: float, mass_kg: float) -> float:
    """B_max = mu*m*g [N] of a vehicle of `mass_kg` braking at `adhesion_coefficient` mu
    (paper eq. 4): the brake force's one formula (the page asks POST /previews/brake-effort)."""
    return adhesion_coefficient * mass_kg * G


def adhesion_of_force(max_force_n: float, mass_kg: float) -> float:
    """The mu at which B_max = mu*m*g is `max_force_n` [N] on `mass_kg`: eq. 4 read backwards."""
    return max_force_n / (mass_kg * G)


def brake_tables(consist: Consist) -> BrakeTables:
    """Arrays of B_max, t_i and fill curves of `consist` (docs/model.md §3, paper eq. 4)."""
    system = consist.brake_system
    names = sorted(system.fill_curves)
    offsets = np.zeros(len(names) + 1, dtype=np.int64)
    times: list[float] = []
    fractions: list[float] = []
    for k, name in enumerate(names):
        curve = system.fill_curves[name]
        times.extend(curve.times_s)
        fractions.extend(curve.fractions)
        offsets[k + 1] = len(times)

    n = consist.n_vehicles
    max_force = np.zeros(n)
    curve_index = np.full(n, -1, dtype=np.int64)
    full = np.zeros(n)
    warnings: list[str] = []
    rigged: dict[int, RiggingForces] = {}
    applied = consist.scenario.air_brake  # False: a trip in which the valve never opens
    for i, vehicle in enumerate(consist.vehicles):
        brake = vehicle.brake
        if not brake.enabled or not applied:
            continue
        if brake.max_force_n is not None or brake.rigging is not None:
            if brake.rigging is not None:
                # the largest force the law gives: full pressure, Karwatzki's mu at v = 0
                forces = rigging_forces(brake, full_cylinder_pressure_pa(consist, brake))
                max_force[i] = forces.max_force_n
                given = "its rigging's largest brake force"
                if forces.max_force_n > 0.0:
                    rigged[i] = forces
                else:
                    warnings.append(
                        f"vehicle {i + 1} ({vehicle.name}): the cylinder's force at full "
                        "pressure does not overcome its return spring: no brake force"
                    )
            else:
                max_force[i] = brake.max_force_n
                given = "max_force_kn"
            holding = full_brake_force_n(ADHESION_WARNING_LIMIT, vehicle.mass_kg)
            if max_force[i] > holding:
                warnings.append(
                    f"vehicle {i + 1} ({vehicle.name}): {given} "
                    f"{max_force[i] / 1000:.1f} exceeds mu*m*g = {holding / 1000:.1f} kN "
                    f"for mu = {ADHESION_WARNING_LIMIT}: its wheels would lock"
                )
        else:
            assert brake.adhesion_coefficient is not None  # the schema's rule: one of the three
            max_force[i] = full_brake_force_n(brake.adhesion_coefficient, vehicle.mass_kg)
        if system.model == "pneumatic":
            continue
        curve_name = brake.fill_curve or system.default_fill_curve
        assert curve_name is not None  # the schema requires a default one for the wave model
        k = names.index(curve_name)
        curve_index[i] = k
        lo, hi = offsets[k], offsets[k + 1]
        top = max(fractions[lo:hi])
        full[i] = next(t for t, f in zip(times[lo:hi], fractions[lo:hi], strict=True) if f == top)
    friction = _friction_table(max_force, rigged)
    if system.model == "pneumatic":
        return _pneumatic_tables(consist, max_force, tuple(warnings), friction)
    return BrakeTables(
        max_force_n=max_force,
        start_s=distributor_start_times(consist),
        curve_index=curve_index,
        curve_times_s=np.asarray(times, dtype=float),
        curve_fractions=np.asarray(fractions, dtype=float),
        curve_offsets=offsets,
        full_s=full,
        warnings=tuple(warnings),
        friction=friction,
    )


# ----------------------------------------------------------- cylinder to brake force


@dataclass(frozen=True)
class RiggingForces:
    """The forces of a vehicle's rigging for the kernel (docs/air-brake.md, "Cylinder to
    brake force"): the force at fill fraction phi is max(0, phi*full_force_n -
    spring_force_n), a normal force for FRICTION_KARWATZKI (times mu(v, K/blocks)), the
    brake force itself for FRICTION_GIVEN (a constant mu is folded in).

    full_force_n [N]   p_full*A*ratio*efficiency (times mu for the constant law)
    spring_force_n [N] F_spring*ratio*efficiency (times mu for the constant law)
    law : int          FRICTION_GIVEN or FRICTION_KARWATZKI
    blocks : int       blocks or pads the normal force is spread over
    max_force_n [N]    the largest brake force the law gives: at full pressure, and for
                       Karwatzki's law at standstill (mu falls with speed)
    """

    full_force_n: float
    spring_force_n: float
    law: int
    blocks: int
    max_force_n: float


@dataclass(frozen=True)
class FrictionTable:
    """Per vehicle (n,) the arrays of `RiggingForces` the kernel reads; a vehicle without
    rigging has full_force_n = B_max, spring 0, FRICTION_GIVEN: its force is B_max*phi
    exactly as before rigging existed."""

    full_force_n: np.ndarray
    spring_force_n: np.ndarray
    law: np.ndarray
    blocks: np.ndarray


def full_cylinder_pressure_pa(consist: Consist, brake: Brake) -> float:
    """The cylinder pressure a fill fraction of 1 stands for [Pa]: the rigging's
    full_pressure_kpa in the wave model, the distributor's full_kpa in the pneumatic one
    (its fill curves are p_c / full_kpa, engine.model.pneumatic.fill_curves)."""
    system = consist.brake_system
    if system.model == "pneumatic":
        assert system.pneumatic is not None  # the schema requires the block with the model
        return system.pneumatic.distributor.full_kpa * 1000.0
    assert brake.rigging is not None  # called for a brake with a rigging only
    return brake.rigging.full_pressure_pa


def rigging_forces(brake: Brake, full_pressure_pa: float) -> RiggingForces:
    """The kernel's forces of a brake with `rigging` and `friction`
    (engine.model.consist.Brake).

    Total normal force of the blocks K(p) = max(0, p*A - F_spring)*ratio*efficiency at the
    cylinder pressure p = phi*full_pressure_pa; the brake force is mu*K."""
    rig, friction = brake.rigging, brake.friction
    assert rig is not None and friction is not None  # the schema gives a rigging both
    lever = rig.rigging_ratio * rig.efficiency
    full = full_pressure_pa * rig.piston_area_m2 * lever
    spring = rig.return_spring_n * lever
    top = max(0.0, full - spring)
    if friction.law == "karwatzki":
        mu = karwatzki_mu(0.0, top / rig.blocks)[0]
        return RiggingForces(full, spring, FRICTION_KARWATZKI, rig.blocks, mu * top)
    mu = friction.mu
    assert mu is not None  # the constant law's mu
    return RiggingForces(mu * full, mu * spring, FRICTION_GIVEN, rig.blocks, mu * top)


def _friction_table(max_force_n: np.ndarray, rigged: dict[int, RiggingForces]) -> FrictionTable:
    """The kernel's friction arrays: B_max*phi for every vehicle (`max_force_n`) but those
    whose rigging gives a brake force in this run (`rigged`, by 0-based vehicle)."""
    n = max_force_n.size
    full = np.array(max_force_n, dtype=float)
    spring = np.zeros(n)
    law = np.full(n, FRICTION_GIVEN, dtype=np.int64)
    blocks = np.ones(n, dtype=np.int64)
    for i, forces in rigged.items():
        full[i] = forces.full_force_n
        spring[i] = forces.spring_force_n
        law[i] = forces.law
        blocks[i] = forces.blocks
    return FrictionTable(full, spring, law, blocks)


def braked_vehicles(consist: Consist) -> np.ndarray:
    """(n,) bool: the vehicles whose distributor fills a cylinder in this run."""
    applied = consist.scenario.air_brake
    return np.array([applied and v.brake.enabled for v in consist.vehicles], dtype=bool)


def pneumatic_solution(consist: Consist) -> pneumatic.PneumaticSolution:
    """The pneumatic model of `consist` (brake_system.model "pneumatic"), its times counted
    from the brake action at scenario.brake_start_s, up to pneumatic.duration_s or the end
    of the run, whichever comes first."""
    params = consist.brake_system.pneumatic
    assert params is not None  # the schema requires the block with the model
    left = consist.t_end_s - consist.scenario.brake_start_s
    if left < params.duration_s:
        params = params.model_copy(update={"duration_s": max(left, params.knot_interval_s)})
    lengths = np.array([v.length_m for v in consist.vehicles])
    masses = np.array([v.mass_kg for v in consist.vehicles]) / 1000.0  # empty/loaded [t]
    return pneumatic.solve(lengths, braked_vehicles(consist), params, masses_t=masses)


def _pneumatic_tables(
    consist: Consist, max_force: np.ndarray, warnings: tuple[str, ...], friction: FrictionTable
) -> BrakeTables:
    """The cylinder pressures of the pneumatic model as one fill curve per vehicle, started
    at its distributor's onset (docs/air-brake.md §3): the kernel is the wave model's."""
    n = consist.n_vehicles
    braked = braked_vehicles(consist)
    curve_index = np.full(n, -1, dtype=np.int64)
    full = np.zeros(n)
    offsets = [0]
    times: list[np.ndarray] = []
    fractions: list[np.ndarray] = []
    start = np.full(n, consist.scenario.brake_start_s)
    solution = None
    if consist.scenario.air_brake:
        # solved also when no vehicle is braked: the pipe pressures are a result of their own
        solution = pneumatic_solution(consist)
        for i, curve in enumerate(pneumatic.fill_curves(solution, braked)):
            if curve is None:
                continue
            t, f = curve
            onset = solution.onset_s[i]
            if np.isfinite(onset):  # t_i: the application front reaches vehicle i
                # (the knots before it fall at negative times, all at fraction 0)
                start[i] += onset
                t = t - onset
            curve_index[i] = len(times)
            times.append(t)
            fractions.append(f)
            offsets.append(offsets[-1] + t.size)
            # full pressure: within 1 % of the top (the fill approaches it exponentially)
            full[i] = t[int(np.argmax(f >= 0.99 * f.max()))]
    return BrakeTables(
        max_force_n=np.where(braked, max_force, 0.0),
        start_s=start,
        curve_index=curve_index,
        curve_times_s=np.concatenate(times) if times else np.zeros(0),
        curve_fractions=np.concatenate(fractions) if fractions else np.zeros(0),
        curve_offsets=np.asarray(offsets, dtype=np.int64),
        full_s=full,
        warnings=warnings,
        friction=friction,
        pneumatic_solution=solution,
    )
