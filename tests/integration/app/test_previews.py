"""POST /api/v1/previews/trip: the trip card's effort curves are engine.kernels.traction's, the
schedule and the facts are the ones the report writes, and a bad consist is a 422 naming
its field."""

from __future__ import annotations

import copy

import pytest

import engine
from app.platform.settings import Settings
from app.previews.service import has_air_brake, schedule_text
from engine import presets
from engine.kernels.traction import dynamic_brake_force, traction_force
from engine.model.traction import unrolled_commands
from tests.integration.app.conftest import lab_settings

API = "/api/v1"


@pytest.fixture(scope="module")
def app_settings(tmp_path_factory: pytest.TempPathFactory) -> Settings:
    return lab_settings(tmp_path_factory)


def test_trip_preview_is_engine_traction(client) -> None:
    consist = presets.load("benchmark-t1")
    answer = client.post(f"{API}/previews/trip", json=consist)
    assert answer.status_code == 200, answer.text
    preview = answer.json()
    speeds = preview["speeds_kmh"]
    assert speeds[0] == 0 and speeds[-1] == 120 and len(speeds) == 241
    locos = [k for k, v in enumerate(consist["vehicles"]) if "traction" in v]
    assert [loco["index"] for loco in preview["locomotives"]] == locos
    vehicle = consist["vehicles"][locos[0]]
    t, db = vehicle["traction"], vehicle["dynamic_brake"]
    curves = {c["notch"]: c["force_kn"] for c in preview["locomotives"][0]["curves"]}
    assert sorted(curves) == [*range(-8, 0), *range(1, 9)]
    for j, kmh in enumerate(speeds):
        v = kmh / 3.6
        for n in (1, 4, 8):
            te = traction_force(n, v, t["max_effort_kn"] * 1e3, t["max_power_kw"] * 1e3)[0]
            dbf = dynamic_brake_force(
                n,
                v,
                db["max_force_kn"] * 1e3,
                db["max_power_kw"] * 1e3,
                db["full_force_from_kmh"] / 3.6,
                db["full_force_to_kmh"] / 3.6,
            )[0]
            # the same law in float64 with the same SI parameters: equal to rounding
            assert curves[n][j] == pytest.approx(te * 1e-3, rel=1e-12, abs=1e-12)
            assert curves[-n][j] == pytest.approx(-dbf * 1e-3, rel=1e-12, abs=1e-12)
    schedule = preview["schedule"]
    rows = consist["scenario"]["driver"]["notches"]
    assert schedule["time_s"] == [0, *(r[0] for r in rows)]
    assert schedule["notch"] == [0, *(r[1] for r in rows)]
    assert schedule["text"] == schedule_text(consist)
    assert schedule["text"] == f"notch \u22128 to 8, {len(rows)} rows, repeated every 408 s, 5000 s"

    driver = engine.parse_consist(consist).scenario.driver
    expected = unrolled_commands(driver, 5000.0)
    assert [tuple(c) for c in schedule["commands"]] == expected
    assert preview["has_air_brake"] is has_air_brake(consist) is False


def test_trip_preview_of_a_train_without_traction(client) -> None:
    consist = presets.load("paper")
    preview = client.post(f"{API}/previews/trip", json=consist).json()
    assert preview["locomotives"] == [] and preview["schedule"] is None
    assert preview["has_air_brake"] is True


def test_a_bad_consist_is_422_naming_the_field(client) -> None:
    consist = copy.deepcopy(presets.load("benchmark-t1"))
    consist["vehicles"][0]["traction"]["max_power_kw"] = -5
    answer = client.post(f"{API}/previews/trip", json=consist)
    assert answer.status_code == 422
    paths = [item["path"] for item in answer.json()["detail"]]
    assert "vehicles[0].traction.max_power_kw" in paths, paths
    not_json = client.post(
        f"{API}/previews/trip", content=b"{", headers={"content-type": "application/json"}
    )
    assert not_json.status_code == 422 and "invalid JSON" in not_json.json()["detail"][0]["msg"]


def test_brake_effort_is_the_engines_b_max(client) -> None:
    """The editor's three forms of B_max are the engine's: the force the kernels' tables hold
    for a vehicle of that mass and mu (brake_tables, paper eq. 4), to rounding, each form
    given kept exactly."""
    consist = presets.load("paper")
    tables = engine.model.brakes.brake_tables(engine.parse_consist(consist))
    coaches = [(k, v) for k, v in enumerate(consist["vehicles"]) if "brake" in v][:3]
    givens = [
        {"mass_t": v["mass_t"], "adhesion_coefficient": v["brake"]["adhesion_coefficient"]}
        for _, v in coaches
    ]
    answer = client.post(f"{API}/previews/brake-effort", json={"vehicles": givens})
    assert answer.status_code == 200, answer.text
    efforts = answer.json()["vehicles"]
    for (k, v), effort in zip(coaches, efforts, strict=True):
        mu = v["brake"]["adhesion_coefficient"]
        assert effort["adhesion_coefficient"] == mu
        # the same product in another order (t*1000 then /1000): equal to a few ulps
        assert effort["max_force_kn"] == pytest.approx(tables.max_force_n[k] / 1e3, rel=1e-14)
        assert effort["percent_of_weight"] == pytest.approx(100 * mu, rel=1e-15)

    mass = coaches[0][1]["mass_t"]
    force = efforts[0]["max_force_kn"]
    back = client.post(
        f"{API}/previews/brake-effort",
        json={
            "vehicles": [
                {"mass_t": mass, "max_force_kn": force},
                {"mass_t": mass, "percent_of_weight": 12.5},
            ]
        },
    ).json()["vehicles"]
    # the force read back as mu: the mu it came from, to rounding; the force kept as given
    assert back[0]["adhesion_coefficient"] == pytest.approx(
        givens[0]["adhesion_coefficient"], rel=1e-14
    )
    assert back[0]["max_force_kn"] == force
    assert back[1]["adhesion_coefficient"] == 0.125 and back[1]["percent_of_weight"] == 12.5
    assert back[1]["max_force_kn"] == pytest.approx(
        0.125 * mass * engine.kernels.constants.G, rel=1e-14
    )


@pytest.mark.parametrize(
    ("body", "path", "words"),
    [
        ({"vehicles": [{"mass_t": 40}]}, "vehicles[0]", "give exactly one of"),
        (
            {"vehicles": [{"mass_t": 40, "adhesion_coefficient": 0.1, "max_force_kn": 40}]},
            "vehicles[0]",
            "not adhesion_coefficient and max_force_kn",
        ),
        (
            {"vehicles": [{"mass_t": 0, "adhesion_coefficient": 0.1}]},
            "vehicles[0].mass_t",
            ">= 0.001",
        ),
        (
            {"vehicles": [{"mass_t": 40, "percent_of_weight": -1}]},
            "vehicles[0].percent_of_weight",
            ">= 0",
        ),
        ({"vehicles": []}, "vehicles", "at least 1"),
        (
            {"vehicles": [{"mass_t": 40, "mu": 0.1}]},
            "vehicles[0].mu",
            "unknown field (allowed: mass_t, adhesion_coefficient, max_force_kn,",
        ),
        (
            {"vehicles": [{"mass_t": 40, "adhesion_coefficient": None, "max_force_kn": 9}]},
            "vehicles[0]",
            "adhesion_coefficient: must be a number when given, not null",
        ),
        ({"vehicles": [1]}, "vehicles[0]", "must be an object, got number"),
        ({"vehicles": {}}, "vehicles", "must be an array, got object"),
        (
            {"vehicles": [{"mass_t": True, "percent_of_weight": 10}]},
            "vehicles[0].mass_t",
            "finite number",
        ),
        ([], "(root)", "must be a JSON object"),
    ],
)
def test_brake_effort_names_the_bad_field(client, body, path, words) -> None:
    answer = client.post(f"{API}/previews/brake-effort", json=body)
    assert answer.status_code == 422, answer.text
    detail = answer.json()["detail"]
    assert any(d["path"] == path and words in d["msg"] for d in detail), detail


def test_brake_effort_schema_states_the_one_of_rule(client) -> None:
    """The OpenAPI document says what the validator does: exactly one form, each a number
    (no null), the mass from 1 kg (every answer finite)."""
    spec = client.get("/openapi.json").json()
    given = spec["components"]["schemas"]["BrakeEffortGiven"]
    forms = ["adhesion_coefficient", "max_force_kn", "percent_of_weight"]
    assert given["oneOf"] == [{"required": [name]} for name in forms]
    assert given["additionalProperties"] is False and given["required"] == ["mass_t"]
    for name in forms:
        assert (
            given["properties"][name]["type"] == "number"
            and "anyOf" not in given["properties"][name]
        )
    assert given["properties"]["mass_t"]["minimum"] == 0.001
