"""The train-consist JSON (MODEL.md §6, schema_version 1) as pydantic models.

These models document the request body in OpenAPI (/docs). They do not validate it: the
one authority on what a valid consist is, is ``engine.parse_consist`` (STYLE.md: one
source for each fact), and the API answers 422 with exactly its list of issues.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.json_schema import SkipJsonSchema

from engine import presets

# An optional field the engine wants absent rather than null: the schema shows it without
# null (``X | None`` would tell clients that null is valid, and the engine rejects it).
# Where null means something (``stroke_limit_mm: null`` = unlimited), ``| None`` stays.
Absent = SkipJsonSchema[None]


def _paper_example() -> dict:
    try:
        return presets.load("paper")
    except KeyError:
        return {}


def _absent_means_default(schema: dict) -> None:
    """Drop ``"default": null`` where null is not allowed: absent is the way to omit it."""
    for prop in schema.get("properties", {}).values():
        allows_null = any(alt.get("type") == "null" for alt in prop.get("anyOf", []))
        if "default" in prop and prop["default"] is None and not allows_null:
            del prop["default"]


class _Doc(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra=_absent_means_default)


class Resistance(_Doc):
    """Davis running resistance R(v) = a + b·v + c·v² (MODEL.md §4, ext)."""

    a_n: float = Field(0, ge=0, description="constant term a [N]")
    b_n_per_m_s: float = Field(0, ge=0, description="linear term b [N/(m/s)]")
    c_n_per_m2_s2: float = Field(0, ge=0, description="quadratic term c [N/(m/s)²]")


class Brake(_Doc):
    """A vehicle's brake (MODEL.md §3): exactly one of adhesion_coefficient / max_force_kn."""

    enabled: bool = Field(True, description="false: this vehicle has no brake force")
    adhesion_coefficient: float | None = Field(
        None, gt=0, le=1, description="μ_a: B_max = μ_a·m·g (paper eq. 4) [-]"
    )
    max_force_kn: float | None = Field(None, ge=0, description="B_max given directly [kN]")
    fill_curve: str | None = Field(
        None, description="name of a curve in brake_system.fill_curves; absent: the default one"
    )


class Vehicle(_Doc):
    """Vehicle i (1-based, from the front; vehicle 1 leads)."""

    name: str | Absent = Field(None, description='label; default "vehicle <i>"')
    kind: Literal["locomotive", "coach", "wagon", "other"] = "coach"
    mass_t: float = Field(gt=0, description="mass [t]")
    length_m: float = Field(gt=0, description="length over buffers [m]")
    brake: Brake | Absent = Field(None, description="absent: no brake")
    resistance: Resistance | Absent = None


class DeviceLaw(_Doc):
    """One side of a coupling: F = k·Δ + k_f·|Δ|·tanh(u·Δ̇) (MODEL.md §2, paper eq. 3)."""

    elastic_n_per_m: float = Field(
        gt=0, description="elastic stiffness k_e (buffer) or k_ec (draw gear) [N/m]"
    )
    friction_n_per_m: float = Field(
        ge=0, description="friction coefficient k_f or k_fc [N/m]; at most elastic_n_per_m"
    )
    stroke_limit_mm: float | None = Field(
        None, gt=0, description="travel before the device goes solid [mm]; null: unlimited"
    )
    solid_stiffness_n_per_m: float | None = Field(
        None, gt=0, description="stiffness added past stroke_limit_mm [N/m]; required with it"
    )


class DeviceLawOverride(_Doc):
    elastic_n_per_m: float | Absent = Field(None, gt=0, description="[N/m]")
    friction_n_per_m: float | Absent = Field(None, ge=0, description="[N/m]")
    stroke_limit_mm: float | None = Field(None, gt=0, description="[mm]")
    solid_stiffness_n_per_m: float | None = Field(None, gt=0, description="[N/m]")


class CouplingDefault(_Doc):
    buffer: DeviceLaw = Field(description="buffers: work in compression (Δ < 0)")
    draw_gear: DeviceLaw = Field(description="draw gear: works in extension (Δ > 0)")
    friction_scale_s_per_m: float = Field(1e4, gt=0, description="u in tanh(u·Δ̇) [s/m]")
    slack_mm: float = Field(0, ge=0, description="free play around Δ = 0 [mm]")


class CouplingOverride(_Doc):
    """Merged over the default for one coupling."""

    index: int = Field(ge=1, description="coupling number 1..n-1 (joins vehicle i and i+1)")
    buffer: DeviceLawOverride | Absent = None
    draw_gear: DeviceLawOverride | Absent = None
    friction_scale_s_per_m: float | Absent = Field(None, gt=0, description="[s/m]")
    slack_mm: float | Absent = Field(None, ge=0, description="[mm]")


class Couplings(_Doc):
    default: CouplingDefault
    overrides: list[CouplingOverride] = Field(default_factory=list)


class FillCurve(_Doc):
    points: list[tuple[float, float]] = Field(
        description="[seconds since the distributor started, p/p_max in 0..1], "
        "non-decreasing in time; 0 before the first point, held after the last"
    )


class BrakeSystem(_Doc):
    wave_speed_m_s: float = Field(250, gt=0, description="braking-wave speed c [m/s]")
    valve_vehicle: int = Field(1, ge=1, description="vehicle (1-based) with the brake valve")
    default_fill_curve: str | None = Field(None, description="curve for brakes that name none")
    fill_curves: dict[str, FillCurve] = Field(default_factory=dict)


class GradientSegment(_Doc):
    from_m: float = Field(description="track position where it starts [m], from the front at t = 0")
    permille: float = Field(ge=-100, le=100, description="gradient, positive uphill [‰]")


class Track(_Doc):
    gradient: list[GradientSegment] = Field(
        default_factory=lambda: [GradientSegment(from_m=0, permille=0)]
    )


class Scenario(_Doc):
    initial_speed_kmh: float = Field(
        ge=0, le=600, description="speed of every vehicle at t = 0 [km/h]"
    )
    brake_start_s: float = Field(0, ge=0, description="time the brake valve opens [s]")
    end: Literal["standstill", "duration"] = Field(
        "standstill", description="stop at standstill, or after duration_s"
    )
    duration_s: float | None = Field(
        None, gt=0, description='simulated time when end = "duration" [s]'
    )
    max_duration_s: float = Field(300, gt=0, description="upper bound of the simulated time [s]")
    output_interval_s: float = Field(0.01, gt=0, description="sampling interval of the series [s]")
    track: Track | Absent = None


class Solver(_Doc):
    method: Literal["auto", "compiled", "scipy-radau", "scipy-bdf"] = "auto"
    rtol: float = Field(1e-6, ge=1e-12, le=1e-2, description="relative tolerance [-]")


def consist_json_schema() -> dict:
    """The JSON Schema of the consist (served at GET /api/v1/schemas/consist)."""
    return ConsistModel.model_json_schema()


def _consist_extra(schema: dict) -> None:
    _absent_means_default(schema)
    schema["examples"] = [_paper_example()]


class ConsistModel(_Doc):
    """A train and its braking scenario (MODEL.md §6). Validated by engine.parse_consist."""

    model_config = ConfigDict(
        extra="forbid",
        title="Consist",
        json_schema_extra=_consist_extra,
    )

    schema_version: Literal[1] = 1
    name: str | Absent = Field(None, description="label of the train/run")
    vehicles: list[Vehicle] = Field(min_length=1, description="vehicles 1..n from the front")
    couplings: Couplings | Absent = Field(None, description="required for more than one vehicle")
    brake_system: BrakeSystem | Absent = None
    scenario: Scenario
    solver: Solver | Absent = None
