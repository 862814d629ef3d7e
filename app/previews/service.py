"""What the page shows of a consist without running it, computed once, here.

The trip card's effort curves come from ``engine.kernels.traction``'s own force laws (the only
effort code: the page computes no physics), the driver's schedule as the engine unrolls
it, and the derived facts the run page and the report both show (``has_air_brake``,
``driver_schedule``, ``schedule_text``): the report imports these functions, the page reads
them from ``POST /api/v1/previews/trip``.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

import engine
from app.platform.consist_input import consist_for_queue
from app.platform.settings import Settings
from engine.kernels.traction import NOTCHES, dynamic_brake_force, traction_force
from engine.model.brakes import adhesion_of_force, full_brake_force_n
from engine.model.consist import Vehicle
from engine.model.traction import unrolled_commands
from engine.schema import Scenario

EFFORT_TOP_KMH = 120.0
"""The effort curves' speed range [km/h], 0 up to this (the benchmark's line speeds)."""
EFFORT_STEP_KMH = 0.5
"""Their speed step [km/h]: fine enough to show each law's corners."""


class EffortCurve(BaseModel):
    """One notch of a locomotive: force against the preview's speeds."""

    notch: int = Field(
        description="signed notch: 1..8 traction, -1..-8 the dynamic brake at that notch"
    )
    force_kn: list[float] = Field(
        description="force [kN] at each of speeds_kmh: traction positive, dynamic brake "
        "negative (engine.kernels.traction.traction_force, dynamic_brake_force)"
    )


class LocomotiveEffort(BaseModel):
    """A vehicle with traction and its effort curves per notch."""

    index: int = Field(description="the vehicle's index in vehicles (0-based)")
    name: str = Field(description="the vehicle's name")
    remote: bool = Field(description="a remote (distributed power) locomotive")
    curves: list[EffortCurve] = Field(
        description="per notch 1..8: traction, then (with a dynamic brake) its notch"
    )


class DriverSchedule(BaseModel):
    """The driver's schedule as the page and the report state it."""

    notches: str = Field(description='the range of commanded notches, e.g. "−8 to 8"')
    rows: int = Field(description="rows of the printed schedule")
    repeat_s: float | None = Field(description="the repeated block's period [s], or null")
    end_s: float = Field(description="the run's end [s]: max_duration_s, or duration_s if less")
    text: str = Field(
        description='in words: "notch −8 to 8, 12 rows, repeated every 408 s, 5000 s"'
    )
    time_s: list[float] = Field(description="the printed rows' times [s], with 0 first")
    notch: list[float] = Field(description="the printed rows' notches, with 0 (idle) first")
    commands: list[tuple[float, float]] = Field(
        description="(time [s], command) at each change up to end_s, the repeated block "
        "unrolled, as the engine evaluates it (engine.model.traction.unrolled_commands)"
    )
    repeat_start_s: float | None = Field(description="where the repeated block starts [s]")


class TripPreview(BaseModel):
    """What the editor's trip card and the run page show of a consist."""

    speeds_kmh: list[float] = Field(description="the speeds [km/h] of every effort curve")
    locomotives: list[LocomotiveEffort] = Field(description="every vehicle with traction")
    schedule: DriverSchedule | None = Field(description="the driver's schedule, or null")
    has_air_brake: bool = Field(
        description="a run brakes: scenario.air_brake is not false and some vehicle has a "
        "brake enabled (absent: none, docs/model.md §6)"
    )


# ------------------------------------------------------------------ brake effort

BRAKE_EFFORT_FORMS = ("adhesion_coefficient", "max_force_kn", "percent_of_weight")
"""The three forms of a vehicle's full brake force B_max the editor shows."""
BRAKE_EFFORT_MAX_VEHICLES = 1000
"""Most vehicles in one brake-effort preview (the editor asks in batches of 500): a request
one vehicle longer stays well inside LTDSIM_MAX_BODY_BYTES, so it answers 422, not 413."""


def _exactly_one_form(schema: dict[str, Any]) -> None:
    """The JSON Schema says what the validator does: each form a number when given (null is
    refused, not read as absent), and exactly one of the three given."""
    for name in BRAKE_EFFORT_FORMS:
        field = schema["properties"][name]
        number = next(branch for branch in field.pop("anyOf") if branch.get("type") == "number")
        field.pop("default", None)
        field.update(number)
    schema["oneOf"] = [{"required": [name]} for name in BRAKE_EFFORT_FORMS]


class BrakeEffortGiven(BaseModel):
    """A vehicle's mass and its brake force in exactly one of the three forms."""

    # strict: true is not 1.0
    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra=_exactly_one_form)

    # from 1 kg: every answer stays a finite number
    mass_t: float = Field(ge=0.001, le=10_000, allow_inf_nan=False, description="mass [t]")
    adhesion_coefficient: float | None = Field(
        None, ge=0, le=10, allow_inf_nan=False, description="μ of B_max = μ·m·g [-]"
    )
    max_force_kn: float | None = Field(
        None, ge=0, le=1e6, allow_inf_nan=False, description="B_max [kN]"
    )
    percent_of_weight: float | None = Field(
        None, ge=0, le=1000, allow_inf_nan=False, description="B_max/(m·g) [%] (= 100·μ)"
    )

    @model_validator(mode="after")
    def _one_form(self) -> BrakeEffortGiven:
        nulls = [
            n for n in BRAKE_EFFORT_FORMS if n in self.model_fields_set and getattr(self, n) is None
        ]
        if nulls:
            raise ValueError(f"{', '.join(nulls)}: must be a number when given, not null")
        given = [name for name in BRAKE_EFFORT_FORMS if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of adhesion_coefficient, max_force_kn or percent_of_weight"
                + (f", not {' and '.join(given)}" if given else "")
            )
        return self


class BrakeEffortRequest(BaseModel):
    """Vehicles whose brake force the editor shows in its three forms."""

    model_config = ConfigDict(extra="forbid")

    vehicles: list[BrakeEffortGiven] = Field(
        min_length=1, max_length=BRAKE_EFFORT_MAX_VEHICLES, description="in any order"
    )


class BrakeEffort(BaseModel):
    """A vehicle's full brake force B_max = μ·m·g (paper eq. 4) in the three forms; the
    one given is returned as given."""

    adhesion_coefficient: float = Field(description="μ [-]")
    max_force_kn: float = Field(description="B_max [kN]")
    percent_of_weight: float = Field(
        description="B_max over the vehicle's weight m·g [%] (= 100·μ; not UIC braked weight λ)"
    )


class BrakeEfforts(BaseModel):
    """The vehicles' brake forces, in the order of the request."""

    vehicles: list[BrakeEffort]


def brake_effort(given: BrakeEffortGiven) -> dict[str, float]:
    """`given`'s B_max in its three forms, by engine.model.brakes' B_max = μ·m·g (the
    engine's g): the form given is kept as it is."""
    mass_kg = given.mass_t * 1000.0
    if given.adhesion_coefficient is not None:
        mu = given.adhesion_coefficient
    elif given.max_force_kn is not None:
        mu = adhesion_of_force(given.max_force_kn * 1000.0, mass_kg)
    else:
        assert given.percent_of_weight is not None  # _one_form
        mu = given.percent_of_weight / 100.0
    force_kn = full_brake_force_n(mu, mass_kg) / 1000.0
    return {
        "adhesion_coefficient": mu,
        "max_force_kn": force_kn if given.max_force_kn is None else given.max_force_kn,
        "percent_of_weight": (
            100.0 * mu if given.percent_of_weight is None else given.percent_of_weight
        ),
    }


def brake_efforts(request: BrakeEffortRequest) -> dict[str, Any]:
    """Every vehicle's brake effort (BrakeEfforts)."""
    return {"vehicles": [brake_effort(given) for given in request.vehicles]}


# ------------------------------------------------------------------ derived facts (JSON)


def has_air_brake(consist: dict[str, Any]) -> bool:
    """Whether a run of the consist JSON brakes: its valve opens (scenario.air_brake) and
    some vehicle has a brake enabled (absent: none, docs/model.md §6)."""
    if (consist.get("scenario") or {}).get("air_brake") is False:
        return False
    vehicles = consist.get("vehicles") or []
    return any(
        isinstance(v, dict)
        and isinstance(v.get("brake"), dict)
        and v["brake"].get("enabled", True) is not False
        for v in vehicles
    )


def _minus(value: float) -> str:
    return f"{value:g}".replace("-", "\u2212")


def driver_schedule(consist: dict[str, Any]) -> dict[str, Any] | None:
    """The driver's schedule of the consist JSON in the words the page and the report use
    (``DriverSchedule`` without the engine's commands), or None without one."""
    scenario = consist.get("scenario") or {}
    driver = scenario.get("driver") or {}
    rows = driver.get("notches") or []
    if not rows:
        return None
    notches = [float(row[1]) for row in rows]
    repeat = driver.get("repeat")
    end = float(scenario.get("max_duration_s", Scenario.model_fields["max_duration_s"].default))
    if scenario.get("end") == "duration" and scenario.get("duration_s") is not None:
        end = min(end, float(scenario["duration_s"]))
    repeat_s = float(repeat["period_s"]) if repeat else None
    text = ", ".join(
        [
            f"notch {_minus(min(notches))} to {_minus(max(notches))}",
            f"{len(rows)} rows" + (f", repeated every {repeat_s:g} s" if repeat_s else ""),
            f"{end:g} s",
        ]
    )
    return {
        "notches": f"{_minus(min(notches))} to {_minus(max(notches))}",
        "rows": len(rows),
        "repeat_s": repeat_s,
        "end_s": end,
        "text": text,
        "time_s": [0.0, *(float(row[0]) for row in rows)],
        "notch": [0.0, *notches],
        "repeat_start_s": float(repeat["start_s"]) if repeat else None,
    }


def schedule_text(consist: dict[str, Any]) -> str | None:
    """The driver's schedule in words ("notch −3 to 8, 12 rows, 5000 s"), or None."""
    schedule = driver_schedule(consist)
    return None if schedule is None else str(schedule["text"])


# ------------------------------------------------------------------ effort curves


def effort_speeds_kmh() -> list[float]:
    """0, 0.5, ... 120 km/h: the speeds of every effort curve."""
    steps = round(EFFORT_TOP_KMH / EFFORT_STEP_KMH)
    return [k * EFFORT_STEP_KMH for k in range(steps + 1)]


def locomotive_effort(vehicle: Vehicle, speeds_kmh: list[float]) -> list[dict[str, Any]]:
    """A validated vehicle's (engine.model.consist.Vehicle, SI units) curves per notch [kN] at
    `speeds_kmh`: engine.kernels.traction's laws (traction +, dynamic brake −)."""
    curves: list[dict[str, Any]] = []
    traction, brake = vehicle.traction, vehicle.dynamic_brake
    speeds = [kmh / 3.6 for kmh in speeds_kmh]
    for n in range(1, NOTCHES + 1):
        if traction is not None:
            effort, power = traction.max_effort_n, traction.max_power_w
            force = [traction_force(n, v, effort, power)[0] * 1e-3 for v in speeds]
            curves.append({"notch": n, "force_kn": force})
        if brake is not None:
            args = (
                brake.max_force_n,
                brake.max_power_w,
                brake.full_force_from_m_s,
                brake.full_force_to_m_s,
            )
            force = [-dynamic_brake_force(n, v, *args)[0] * 1e-3 for v in speeds]
            curves.append({"notch": -n, "force_kn": force})
    return curves


def validated(data: Any, settings: Settings) -> engine.Consist:
    """``data`` validated as POST /simulations validates it (a preview is of a train that
    could be run); raises ConsistRejected."""
    return consist_for_queue(data=data, settings=settings)


def trip_preview(*, data: dict[str, Any], consist: engine.Consist) -> dict[str, Any]:
    """The trip card's and the run page's facts of the consist JSON `data`, validated by
    the engine as `consist` (TripPreview)."""
    speeds = effort_speeds_kmh()
    # a train's locomotives are mostly of one or two kinds: each kind's curves computed once
    curves_of: dict[tuple[Any, Any], list[dict[str, Any]]] = {}
    locomotives = []
    for k, vehicle in enumerate(consist.vehicles):
        if vehicle.traction is None:
            continue
        kind = (vehicle.traction, vehicle.dynamic_brake)
        if kind not in curves_of:
            curves_of[kind] = locomotive_effort(vehicle, speeds)
        locomotives.append(
            {"index": k, "name": vehicle.name, "remote": vehicle.remote, "curves": curves_of[kind]}
        )
    schedule = driver_schedule(data)
    driver = consist.scenario.driver
    if schedule is not None and driver is not None:
        schedule["commands"] = unrolled_commands(driver, consist.t_end_s)
    return {
        "speeds_kmh": speeds,
        "locomotives": locomotives,
        "schedule": schedule,
        "has_air_brake": has_air_brake(data),
    }
