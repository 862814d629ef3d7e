"""The train as data: vehicles, couplings, brake system, scenario (MODEL.md §6).

`parse_consist` turns the consist JSON (schema_version 1) into frozen dataclasses in SI
units. It is the single place where a consist is validated: the CLI, the REST API and the
dashboard all go through it. Bad input raises one `ConsistError` that names every offending
field by its path (``vehicles[3].mass_t``; list positions are 0-based as in JSON, while the
``index`` of a coupling override is the 1-based coupling number of MODEL.md §1).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

SCHEMA_VERSION = 1
VEHICLE_KINDS = ("locomotive", "coach", "wagon", "other")
END_MODES = ("standstill", "duration")
SOLVER_METHODS = ("auto", "compiled", "scipy-radau", "scipy-bdf")

Path = tuple[str | int, ...]


def format_path(path: Path) -> str:
    """``("vehicles", 3, "mass_t")`` -> ``"vehicles[3].mass_t"``."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text or "(root)"


@dataclass(frozen=True)
class ConsistIssue:
    """One invalid field: its path in the consist JSON and why it is rejected."""

    path: Path
    message: str

    def __str__(self) -> str:
        return f"{format_path(self.path)}: {self.message}"


class ConsistError(ValueError):
    """The consist JSON is invalid; `issues` names every offending field."""

    def __init__(self, issues: list[ConsistIssue]):
        self.issues = list(issues)
        lines = "\n".join(f"  {issue}" for issue in self.issues)
        super().__init__(f"invalid consist ({len(self.issues)} problem(s)):\n{lines}")

    def to_list(self) -> list[dict[str, Any]]:
        """The issues as JSON: ``[{"loc": [...], "path": "a.b[0]", "msg": "..."}]``."""
        return [
            {"loc": list(issue.path), "path": format_path(issue.path), "msg": issue.message}
            for issue in self.issues
        ]


# --------------------------------------------------------------------------- the data


@dataclass(frozen=True)
class DeviceLaw:
    """One side of a coupling (buffers or draw gear), MODEL.md §2, paper eq. 3.

    elastic_n_per_m : k_e or k_ec [N/m];  friction_n_per_m : k_f or k_fc [N/m]
    stroke_limit_m : travel before the device goes solid [m] (inf: none)
    solid_stiffness_n_per_m : stiffness added past the limit [N/m]
    """

    elastic_n_per_m: float
    friction_n_per_m: float
    stroke_limit_m: float = math.inf
    solid_stiffness_n_per_m: float = 0.0


@dataclass(frozen=True)
class Coupling:
    """Coupling i joins vehicle i and i+1 (1-based `index`)."""

    index: int
    buffer: DeviceLaw
    draw_gear: DeviceLaw
    friction_scale_s_per_m: float
    slack_m: float


@dataclass(frozen=True)
class Brake:
    """A vehicle's brake: B_max = mu_a*m*g or given directly (MODEL.md §3, paper eq. 4)."""

    enabled: bool
    adhesion_coefficient: float | None
    max_force_n: float | None
    fill_curve: str | None


@dataclass(frozen=True)
class Resistance:
    """Davis running resistance R(v) = a + b*v + c*v^2 [N], v in m/s (ext)."""

    a_n: float = 0.0
    b_n_per_m_s: float = 0.0
    c_n_per_m2_s2: float = 0.0


@dataclass(frozen=True)
class Vehicle:
    name: str
    kind: str
    mass_kg: float
    length_m: float
    brake: Brake
    resistance: Resistance


@dataclass(frozen=True)
class FillCurve:
    """Cylinder pressure fraction p/p_max over seconds since the distributor started."""

    times_s: tuple[float, ...]
    fractions: tuple[float, ...]


@dataclass(frozen=True)
class BrakeSystem:
    wave_speed_m_s: float
    valve_vehicle: int
    default_fill_curve: str | None
    fill_curves: dict[str, FillCurve]


@dataclass(frozen=True)
class GradientSegment:
    """Gradient from `from_m` on (track position, from the train's front at t = 0)."""

    from_m: float
    permille: float


@dataclass(frozen=True)
class Scenario:
    initial_speed_m_s: float
    brake_start_s: float
    end: str
    duration_s: float | None
    max_duration_s: float
    output_interval_s: float
    gradient: tuple[GradientSegment, ...]


@dataclass(frozen=True)
class SolverOptions:
    method: str = "auto"
    rtol: float = 1e-6


@dataclass(frozen=True)
class Consist:
    """A validated train and its scenario, in SI units."""

    name: str
    vehicles: tuple[Vehicle, ...]
    couplings: tuple[Coupling, ...]
    brake_system: BrakeSystem
    scenario: Scenario
    solver: SolverOptions
    source: dict[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @property
    def n_vehicles(self) -> int:
        return len(self.vehicles)

    @property
    def t_end_s(self) -> float:
        """Upper bound of the simulated time [s] (MODEL.md §5)."""
        if self.scenario.end == "duration":
            return min(self.scenario.duration_s, self.scenario.max_duration_s)
        return self.scenario.max_duration_s


# --------------------------------------------------------------------------- validation

_MISSING = object()


class _Reader:
    """Reads typed fields out of JSON objects, collecting every problem on the way."""

    def __init__(self) -> None:
        self.issues: list[ConsistIssue] = []

    def fail(self, path: Path, message: str) -> None:
        self.issues.append(ConsistIssue(tuple(path), message))

    def obj(self, value: Any, path: Path, allowed: tuple[str, ...]) -> dict[str, Any] | None:
        if not isinstance(value, dict):
            self.fail(path, f"must be an object, got {_type_name(value)}")
            return None
        for key in value:
            if key not in allowed:
                self.fail((*path, key), f"unknown field (allowed: {', '.join(allowed)})")
        return value

    def number(
        self,
        parent: dict[str, Any],
        key: str,
        path: Path,
        *,
        default: Any = _MISSING,
        minimum: float | None = None,
        exclusive_minimum: float | None = None,
        maximum: float | None = None,
        nullable: bool = False,
    ) -> float | None:
        where = (*path, key)
        if key not in parent:
            if default is _MISSING:
                self.fail(where, "field required")
                return None
            return default
        value = parent[key]
        if value is None:
            if nullable:
                return None
            self.fail(where, "must be a number, got null")
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(where, f"must be a number, got {_type_name(value)}")
            return None
        value = float(value)
        if not math.isfinite(value):
            self.fail(where, "must be a finite number")
            return None
        if minimum is not None and value < minimum:
            self.fail(where, f"must be >= {minimum:g}, got {value:g}")
            return None
        if exclusive_minimum is not None and value <= exclusive_minimum:
            self.fail(where, f"must be > {exclusive_minimum:g}, got {value:g}")
            return None
        if maximum is not None and value > maximum:
            self.fail(where, f"must be <= {maximum:g}, got {value:g}")
            return None
        return value

    def integer(
        self, parent: dict[str, Any], key: str, path: Path, *, default: Any = _MISSING
    ) -> int | None:
        where = (*path, key)
        if key not in parent:
            if default is _MISSING:
                self.fail(where, "field required")
                return None
            return default
        value = parent[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
            or value != int(value)
        ):
            self.fail(where, f"must be an integer, got {_shown(value)}")
            return None
        return int(value)

    def string(
        self,
        parent: dict[str, Any],
        key: str,
        path: Path,
        *,
        default: Any = _MISSING,
        choices: tuple[str, ...] | None = None,
        nullable: bool = False,
    ) -> str | None:
        where = (*path, key)
        if key not in parent:
            if default is _MISSING:
                self.fail(where, "field required")
                return None
            return default
        value = parent[key]
        if value is None and nullable:
            return None
        if not isinstance(value, str) or not value.strip():
            self.fail(where, f"must be a non-empty string, got {_shown(value)}")
            return None
        if choices is not None and value not in choices:
            self.fail(where, f"must be one of {', '.join(choices)}; got {_shown(value)}")
            return None
        return value

    def boolean(self, parent: dict[str, Any], key: str, path: Path, *, default: bool) -> bool:
        value = parent.get(key, default)
        if not isinstance(value, bool):
            self.fail((*path, key), f"must be true or false, got {_shown(value)}")
            return default
        return value


def _shown(value: Any) -> str:
    """A value as JSON spells it (null, true, "text", NaN); containers by their type."""
    if isinstance(value, dict | list):
        return _type_name(value)
    try:
        return json.dumps(value)
    except TypeError:
        return _type_name(value)


def _type_name(value: Any) -> str:
    if value is None:
        return "null"
    return {dict: "object", list: "array", str: "string", bool: "boolean"}.get(
        type(value), type(value).__name__
    )


_DEVICE_FIELDS = (
    "elastic_n_per_m",
    "friction_n_per_m",
    "stroke_limit_mm",
    "solid_stiffness_n_per_m",
)
_COUPLING_FIELDS = ("buffer", "draw_gear", "friction_scale_s_per_m", "slack_mm")


def _merge(default: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    merged = dict(default)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def _read_device(r: _Reader, raw: Any, path: Path) -> DeviceLaw | None:
    obj = r.obj(raw, path, _DEVICE_FIELDS)
    if obj is None:
        return None
    elastic = r.number(obj, "elastic_n_per_m", path, exclusive_minimum=0)
    friction = r.number(obj, "friction_n_per_m", path, minimum=0)
    limit_mm = r.number(
        obj, "stroke_limit_mm", path, default=None, exclusive_minimum=0, nullable=True
    )
    solid = r.number(
        obj, "solid_stiffness_n_per_m", path, default=None, exclusive_minimum=0, nullable=True
    )
    if elastic is not None and friction is not None and friction > elastic:
        # Unloading follows (k - k_f)*stroke: with k_f > k the device would pull while
        # compressed, which no RINGFEDER device does (MODEL.md §2).
        r.fail(
            (*path, "friction_n_per_m"),
            "must not exceed elastic_n_per_m (unloading branch k - k_f would turn negative)",
        )
    if limit_mm is not None and solid is None:
        r.fail((*path, "solid_stiffness_n_per_m"), "required when stroke_limit_mm is set")
    if None in (elastic, friction):
        return None
    return DeviceLaw(
        elastic_n_per_m=elastic,
        friction_n_per_m=friction,
        stroke_limit_m=math.inf if limit_mm is None else limit_mm / 1000.0,
        solid_stiffness_n_per_m=0.0 if solid is None or limit_mm is None else solid,
    )


def _read_coupling(r: _Reader, raw: dict[str, Any], path: Path, index: int) -> Coupling | None:
    obj = r.obj(raw, path, _COUPLING_FIELDS)
    if obj is None:
        return None
    buffer = _read_device(r, obj.get("buffer"), (*path, "buffer")) if "buffer" in obj else None
    draw_gear = (
        _read_device(r, obj.get("draw_gear"), (*path, "draw_gear")) if "draw_gear" in obj else None
    )
    for key in ("buffer", "draw_gear"):
        if key not in obj:
            r.fail((*path, key), "field required")
    scale = r.number(obj, "friction_scale_s_per_m", path, default=1e4, exclusive_minimum=0)
    slack_mm = r.number(obj, "slack_mm", path, default=0.0, minimum=0)
    if None in (buffer, draw_gear, scale, slack_mm):
        return None
    return Coupling(index, buffer, draw_gear, scale, slack_mm / 1000.0)


def _read_fill_curve(r: _Reader, raw: Any, path: Path) -> FillCurve | None:
    obj = r.obj(raw, path, ("points",))
    if obj is None:
        return None
    points = obj.get("points")
    where = (*path, "points")
    if not isinstance(points, list) or not points:
        r.fail(where, "must be a non-empty array of [seconds, fraction] pairs")
        return None
    times: list[float] = []
    fractions: list[float] = []
    ok = True
    for k, point in enumerate(points):
        if (
            not isinstance(point, list | tuple)
            or len(point) != 2
            or any(isinstance(p, bool) or not isinstance(p, int | float) for p in point)
            or not all(math.isfinite(p) for p in point)
        ):
            r.fail((*where, k), "must be a pair [seconds, fraction] of finite numbers")
            ok = False
            continue
        t, p = float(point[0]), float(point[1])
        if t < 0:
            r.fail((*where, k, 0), f"time must be >= 0 s, got {t:g}")
            ok = False
        if not 0.0 <= p <= 1.0:
            r.fail((*where, k, 1), f"fraction must be in [0, 1], got {p:g}")
            ok = False
        if times and t < times[-1]:
            r.fail((*where, k, 0), f"times must be non-decreasing ({t:g} s after {times[-1]:g} s)")
            ok = False
        times.append(t)
        fractions.append(p)
    return FillCurve(tuple(times), tuple(fractions)) if ok else None


def _read_vehicle(r: _Reader, raw: Any, path: Path, number: int) -> Vehicle | None:
    obj = r.obj(raw, path, ("name", "kind", "mass_t", "length_m", "brake", "resistance"))
    if obj is None:
        return None
    name = r.string(obj, "name", path, default=f"vehicle {number}")
    kind = r.string(obj, "kind", path, default="coach", choices=VEHICLE_KINDS)
    mass_t = r.number(obj, "mass_t", path, exclusive_minimum=0)
    length_m = r.number(obj, "length_m", path, exclusive_minimum=0)

    brake_path = (*path, "brake")
    brake = None
    braw = r.obj(
        obj.get("brake", {"enabled": False}),
        brake_path,
        ("enabled", "adhesion_coefficient", "max_force_kn", "fill_curve"),
    )
    if braw is not None:
        enabled = r.boolean(braw, "enabled", brake_path, default=True)
        mu = r.number(
            braw,
            "adhesion_coefficient",
            brake_path,
            default=None,
            exclusive_minimum=0,
            maximum=1,
            nullable=True,
        )
        force_kn = r.number(
            braw, "max_force_kn", brake_path, default=None, minimum=0, nullable=True
        )
        curve = r.string(braw, "fill_curve", brake_path, default=None, nullable=True)
        # Given = present and not null; a given value that failed its own check is reported
        # there, and is not "missing" here.
        given_mu = braw.get("adhesion_coefficient") is not None
        given_force = braw.get("max_force_kn") is not None
        if enabled and given_mu and given_force:
            r.fail(brake_path, "give exactly one of adhesion_coefficient or max_force_kn, not both")
        elif enabled and not given_mu and not given_force:
            r.fail(brake_path, "an enabled brake needs adhesion_coefficient or max_force_kn")
        brake = Brake(enabled, mu, None if force_kn is None else force_kn * 1000.0, curve)

    res_path = (*path, "resistance")
    resistance = None
    rraw = r.obj(obj.get("resistance", {}), res_path, ("a_n", "b_n_per_m_s", "c_n_per_m2_s2"))
    if rraw is not None:
        values = [
            r.number(rraw, key, res_path, default=0.0, minimum=0)
            for key in ("a_n", "b_n_per_m_s", "c_n_per_m2_s2")
        ]
        if None not in values:
            resistance = Resistance(*values)

    if None in (name, kind, mass_t, length_m, brake, resistance):
        return None
    return Vehicle(name, kind, mass_t * 1000.0, length_m, brake, resistance)


def parse_consist(data: Any) -> Consist:
    """Validate consist JSON (already decoded) and return it in SI units.

    Raises
    ------
    ConsistError
        naming every offending field by its path; nothing is partly accepted.
    """
    r = _Reader()
    root = r.obj(
        data,
        (),
        ("schema_version", "name", "vehicles", "couplings", "brake_system", "scenario", "solver"),
    )
    if root is None:
        raise ConsistError(r.issues)

    version = r.integer(root, "schema_version", (), default=SCHEMA_VERSION)
    if version is not None and version != SCHEMA_VERSION:
        r.fail(
            ("schema_version",),
            f"unsupported schema_version {version} (this engine reads {SCHEMA_VERSION})",
        )
    name = r.string(root, "name", (), default="unnamed train")

    # vehicles
    vehicles: list[Vehicle | None] = []
    raw_vehicles = root.get("vehicles")
    if not isinstance(raw_vehicles, list) or not raw_vehicles:
        r.fail(("vehicles",), "must be a non-empty array of vehicles")
        raw_vehicles = []
    for k, raw in enumerate(raw_vehicles):
        vehicles.append(_read_vehicle(r, raw, ("vehicles", k), k + 1))
    n = len(raw_vehicles)

    # couplings: default merged with per-index overrides
    couplings: list[Coupling | None] = []
    craw = (
        r.obj(
            root.get("couplings", _MISSING if n > 1 else {}),
            ("couplings",),
            ("default", "overrides"),
        )
        if ("couplings" in root or n <= 1)
        else None
    )
    if "couplings" not in root and n > 1:
        r.fail(("couplings",), "field required for a train of more than one vehicle")
    if craw is not None and n == 1 and craw.get("overrides"):
        r.fail(("couplings", "overrides"), "a train of one vehicle has no couplings to override")
    if craw is not None and n > 1:
        default = craw.get("default")
        if not isinstance(default, dict):
            r.fail(("couplings", "default"), "must be an object with buffer and draw_gear")
            default = None
        overrides: dict[int, tuple[int, dict[str, Any]]] = {}
        raw_overrides = craw.get("overrides", [])
        if not isinstance(raw_overrides, list):
            r.fail(("couplings", "overrides"), "must be an array")
            raw_overrides = []
        for k, ov in enumerate(raw_overrides):
            opath = ("couplings", "overrides", k)
            oobj = r.obj(ov, opath, ("index", *_COUPLING_FIELDS))
            if oobj is None:
                continue
            index = r.integer(oobj, "index", opath)
            if index is None:
                continue
            if not 1 <= index <= n - 1:
                r.fail(
                    (*opath, "index"),
                    f"must be a coupling number from 1 to {n - 1} (n-1 for {n} vehicles), got {index}",
                )
            elif index in overrides:
                r.fail((*opath, "index"), f"coupling {index} is overridden twice")
            else:
                overrides[index] = (k, {key: v for key, v in oobj.items() if key != "index"})
        if default is not None:
            default_path = ("couplings", "default")
            base = _read_coupling(r, default, default_path, 0)
            # a fault of the default is reported once, at the default, not again under
            # every override merged over it
            known = {
                (issue.path[len(default_path) :], issue.message)
                for issue in r.issues
                if issue.path[: len(default_path)] == default_path
            }
            for index in range(1, n):
                if index in overrides:
                    k, ov = overrides[index]
                    opath = ("couplings", "overrides", k)
                    sub = _Reader()
                    couplings.append(_read_coupling(sub, _merge(default, ov), opath, index))
                    r.issues.extend(
                        issue
                        for issue in sub.issues
                        if (issue.path[len(opath) :], issue.message) not in known
                    )
                elif base is not None:
                    couplings.append(
                        Coupling(
                            index,
                            base.buffer,
                            base.draw_gear,
                            base.friction_scale_s_per_m,
                            base.slack_m,
                        )
                    )
                else:
                    couplings.append(None)

    # brake system
    bpath = ("brake_system",)
    braw = r.obj(
        root.get("brake_system", {}),
        bpath,
        ("wave_speed_m_s", "valve_vehicle", "default_fill_curve", "fill_curves"),
    )
    brake_system = None
    if braw is not None:
        wave = r.number(braw, "wave_speed_m_s", bpath, default=250.0, exclusive_minimum=0)
        valve = r.integer(braw, "valve_vehicle", bpath, default=1)
        if valve is not None and n and not 1 <= valve <= n:
            r.fail(
                (*bpath, "valve_vehicle"), f"must be a vehicle number from 1 to {n}, got {valve}"
            )
            valve = None
        curves: dict[str, FillCurve] = {}
        raw_curves = braw.get("fill_curves", {})
        if not isinstance(raw_curves, dict):
            r.fail((*bpath, "fill_curves"), "must be an object of named curves")
            raw_curves = {}
        curves_ok = True
        for cname, craw_curve in raw_curves.items():
            curve = _read_fill_curve(r, craw_curve, (*bpath, "fill_curves", cname))
            if curve is None:
                curves_ok = False
            else:
                curves[cname] = curve
        default_curve = r.string(braw, "default_fill_curve", bpath, default=None, nullable=True)
        if default_curve is not None and default_curve not in raw_curves:
            r.fail(
                (*bpath, "default_fill_curve"),
                f"unknown fill curve {default_curve!r} (defined: {', '.join(raw_curves) or 'none'})",
            )
        for k, vehicle in enumerate(vehicles):
            if vehicle is None or not vehicle.brake.enabled:
                continue
            cname = vehicle.brake.fill_curve or default_curve
            if vehicle.brake.fill_curve is not None and cname not in raw_curves:
                r.fail(
                    ("vehicles", k, "brake", "fill_curve"),
                    f"unknown fill curve {cname!r} (defined: {', '.join(raw_curves) or 'none'})",
                )
            elif cname is None:
                r.fail(
                    ("vehicles", k, "brake", "fill_curve"),
                    "no fill curve: name one here or set brake_system.default_fill_curve",
                )
        if None not in (wave, valve) and curves_ok:
            brake_system = BrakeSystem(wave, valve, default_curve, curves)

    # scenario
    spath = ("scenario",)
    sraw = r.obj(
        root.get("scenario"),
        spath,
        (
            "initial_speed_kmh",
            "brake_start_s",
            "end",
            "duration_s",
            "max_duration_s",
            "output_interval_s",
            "track",
        ),
    )
    scenario = None
    if sraw is not None:
        speed = r.number(sraw, "initial_speed_kmh", spath, minimum=0, maximum=600)
        start = r.number(sraw, "brake_start_s", spath, default=0.0, minimum=0)
        end = r.string(sraw, "end", spath, default="standstill", choices=END_MODES)
        duration = r.number(
            sraw, "duration_s", spath, default=None, exclusive_minimum=0, nullable=True
        )
        max_duration = r.number(sraw, "max_duration_s", spath, default=300.0, exclusive_minimum=0)
        interval = r.number(sraw, "output_interval_s", spath, default=0.01, exclusive_minimum=0)
        if (
            end == "duration"
            and duration is None
            and "duration_s" not in sraw
            or end == "duration"
            and duration is None
            and sraw.get("duration_s") is None
        ):
            r.fail((*spath, "duration_s"), 'required when end is "duration"')
        segments: list[GradientSegment] = []
        tpath = (*spath, "track")
        traw = r.obj(sraw.get("track", {}), tpath, ("gradient",))
        if traw is not None:
            graw = traw.get("gradient", [{"from_m": 0, "permille": 0}])
            if not isinstance(graw, list) or not graw:
                r.fail((*tpath, "gradient"), "must be a non-empty array of {from_m, permille}")
                graw = []
            for k, seg in enumerate(graw):
                gpath = (*tpath, "gradient", k)
                sobj = r.obj(seg, gpath, ("from_m", "permille"))
                if sobj is None:
                    continue
                from_m = r.number(sobj, "from_m", gpath)
                permille = r.number(sobj, "permille", gpath, minimum=-100, maximum=100)
                if from_m is None or permille is None:
                    continue
                if segments and from_m <= segments[-1].from_m:
                    r.fail(
                        (*gpath, "from_m"),
                        f"must increase along the track ({from_m:g} m after {segments[-1].from_m:g} m)",
                    )
                    continue
                segments.append(GradientSegment(from_m, permille))
        if None not in (speed, start, end, max_duration, interval) and (
            interval is None or max_duration is None or max_duration / interval <= 2_000_000
        ):
            scenario = Scenario(
                speed / 3.6, start, end, duration, max_duration, interval, tuple(segments)
            )
        elif (
            max_duration is not None
            and interval is not None
            and max_duration / interval > 2_000_000
        ):
            r.fail(
                (*spath, "output_interval_s"),
                f"too fine: {max_duration / interval:.0f} samples over max_duration_s (at most 2,000,000)",
            )

    # solver
    opath = ("solver",)
    oraw = r.obj(root.get("solver", {}), opath, ("method", "rtol"))
    solver = None
    if oraw is not None:
        method = r.string(oraw, "method", opath, default="auto", choices=SOLVER_METHODS)
        rtol = r.number(oraw, "rtol", opath, default=1e-6, minimum=1e-12, maximum=1e-2)
        if None not in (method, rtol):
            solver = SolverOptions(method, rtol)

    if r.issues:
        raise ConsistError(r.issues)
    return Consist(
        name=name,
        vehicles=tuple(vehicles),  # type: ignore[arg-type]
        couplings=tuple(couplings),  # type: ignore[arg-type]
        brake_system=brake_system,  # type: ignore[arg-type]
        scenario=scenario,  # type: ignore[arg-type]
        solver=solver,  # type: ignore[arg-type]
        source=data,
    )
