"""Studies through REST against a real server (uvicorn, the process pool, SQLite and
PostgreSQL): a grid's runs equal single runs, the run table as JSON, CSV and Parquet, a
run opened as a normal run, cancel, and the 422s that name the field."""

from __future__ import annotations

import copy
import io
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pandas as pd
import pytest

import engine
from app.settings import Settings
from engine import presets
from engine.studies import parse_study, summarise
from tests.app.conftest import serve_app, wait_for

API = "/api/v1"
WAVE = "brake_system.wave_speed_m_s"
ADHESION = "vehicles[*].brake.adhesion_coefficient"


def grid_study(name: str = "wave speed x holding") -> dict[str, Any]:
    """The issue's 3 x 3 grid on the paper's train."""
    return {
        "name": name,
        "kind": "sample",
        "base": presets.load("paper"),
        "parameters": [
            {"path": WAVE, "values": [200, 250, 300]},
            {"path": ADHESION, "values": [0.09, 0.11, 0.13]},
        ],
        "design": {"kind": "grid"},
    }


def wide_study(runs: int, name: str = "wide") -> dict[str, Any]:
    """``runs`` paper runs of a Latin hypercube over the wave speed."""
    return {
        "name": name,
        "base": presets.load("paper"),
        "parameters": [{"path": WAVE, "range": [150, 330]}],
        "design": {"kind": "lhs", "samples": runs, "seed": 7},
    }


@pytest.fixture(scope="module")
def app_settings(backend_url: str) -> Settings:
    return Settings(
        database_url=backend_url,
        workers=2,
        max_study_runs=400,
        study_chunk_runs=5,
        api_keys="",
    )


@pytest.fixture(scope="module")
def client(app_settings: Settings) -> Iterator[httpx.Client]:
    with serve_app(app_settings) as url, httpx.Client(base_url=url, timeout=60) as http:
        yield http


def post_study(client: httpx.Client, spec: dict[str, Any]) -> dict[str, Any]:
    response = client.post(f"{API}/studies", json=spec)
    assert response.status_code == 202, response.text
    assert response.headers["location"] == f"{API}/studies/{response.json()['id']}"
    return response.json()


def wait_study(client: httpx.Client, study_id: str, timeout_s: float = 120) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        study = client.get(f"{API}/studies/{study_id}").json()
        if study["status"] not in ("queued", "running"):
            return study
        assert time.monotonic() < deadline, f"study {study_id} stuck: {study['status']}"
        time.sleep(0.1)


@pytest.fixture(scope="module")
def grid(client: httpx.Client) -> dict[str, Any]:
    created = post_study(client, grid_study())
    assert (created["status"], created["size"]) == ("queued", 9)
    return wait_study(client, created["id"])


def consist_of(parameters: dict[str, Any]) -> dict[str, Any]:
    """The paper's train with a grid point's values, built here without engine.studies."""
    consist = presets.load("paper")
    consist["brake_system"]["wave_speed_m_s"] = parameters[WAVE]
    for vehicle in consist["vehicles"]:
        vehicle["brake"]["adhesion_coefficient"] = parameters[ADHESION]
    return consist


def test_a_grid_gives_the_maxima_of_single_runs(client: httpx.Client, grid: dict) -> None:
    assert grid["status"] == "done", grid
    assert (grid["done"], grid["failed"], grid["progress"]) == (9, 0, 1.0)
    table = client.get(f"{API}/studies/{grid['id']}/runs").json()
    assert table["total"] == 9
    assert [item["index"] for item in table["items"]] == list(range(9))
    points = {(i["parameters"][WAVE], i["parameters"][ADHESION]) for i in table["items"]}
    assert points == {(w, a) for w in (200, 250, 300) for a in (0.09, 0.11, 0.13)}
    peaks = {}
    for item in table["items"]:
        single = engine.simulate(consist_of(item["parameters"]), series=False).to_dict()
        couplings = single["couplings"]
        # the same kernel on the same input in another process: equal to the last bit
        assert item["row"]["max_compression_kn"] == max(c["max_compression_kn"] for c in couplings)
        assert item["row"]["max_tension_kn"] == max(c["max_tension_kn"] for c in couplings)
        assert item["row"]["compression_kn"] == [c["max_compression_kn"] for c in couplings]
        peaks[item["parameters"][WAVE], item["parameters"][ADHESION]] = item["row"][
            "max_compression_kn"
        ]
    # the physics: a faster braking wave evens the train's braking (lower peak), a
    # higher holding coefficient brakes the front harder against the rear (higher peak)
    for adhesion in (0.09, 0.11, 0.13):
        assert peaks[200, adhesion] > peaks[250, adhesion] > peaks[300, adhesion]
    for wave in (200, 250, 300):
        assert peaks[wave, 0.09] < peaks[wave, 0.11] < peaks[wave, 0.13]
    summary = grid["summary"]
    # served whole: every key engine.studies.summarise makes, none dropped by the answer's
    # model (the JSON round trip of a float64 is exact)
    assert summary == summarise(parse_study(grid["spec"]), table["items"])
    assert summary["done"] == 9 and summary["verdict"] in ("pass", "fail", "inconclusive")
    assert summary["outputs"]["max_compression_kn"]["max"] == max(peaks.values())
    assert summary["surface"]["x"] in (WAVE, ADHESION)
    listed = client.get(f"{API}/studies", params={"limit": 50}).json()
    assert grid["id"] in [item["id"] for item in listed["items"]]
    assert listed["total"] >= 1


def test_the_run_table_downloads_as_csv_and_parquet(client: httpx.Client, grid: dict) -> None:
    url = f"{API}/studies/{grid['id']}/runs"
    items = client.get(url).json()["items"]
    csv = client.get(url, params={"format": "csv"})
    assert csv.headers["content-type"].startswith("text/csv")
    assert 'filename="wave-speed-x-holding-' in csv.headers["content-disposition"]
    parquet = client.get(url, params={"format": "parquet"})
    assert parquet.headers["content-type"] == "application/vnd.apache.parquet"
    for frame in (pd.read_csv(io.StringIO(csv.text)), pd.read_parquet(io.BytesIO(parquet.content))):
        assert list(frame["index"]) == list(range(9))
        assert list(frame[WAVE]) == [item["parameters"][WAVE] for item in items]
        # CSV writes the shortest text that reads back as the same float64
        assert list(frame["max_compression_kn"]) == [
            item["row"]["max_compression_kn"] for item in items
        ]
        assert frame["error"].isna().all()
        assert "compression_kn" not in frame.columns  # the per-coupling lists stay in JSON
    page = client.get(url, params={"offset": 3, "limit": 2}).json()
    assert [item["index"] for item in page["items"]] == [3, 4] and page["total"] == 9


def test_a_run_opens_as_a_normal_run(client: httpx.Client, grid: dict) -> None:
    row = client.get(f"{API}/studies/{grid['id']}/runs", params={"offset": 4, "limit": 1}).json()
    item = row["items"][0]
    opened = client.post(f"{API}/studies/{grid['id']}/runs/4/simulation")
    assert opened.status_code == 202, opened.text
    run = wait_for(client, opened.json()["id"])
    assert run["status"] == "succeeded", run
    result = client.get(f"{API}/simulations/{run['id']}/result").json()
    assert [c["max_compression_kn"] for c in result["couplings"]] == item["row"]["compression_kn"]
    series = client.get(f"{API}/simulations/{run['id']}/series", params={"max_points": 0})
    assert series.status_code == 200 and series.json()["samples"] > 100  # with its series
    assert client.post(f"{API}/studies/{grid['id']}/runs/9/simulation").status_code == 404
    assert client.post(f"{API}/studies/nothing/runs/0/simulation").status_code == 404


def test_cancel_stops_a_study(client: httpx.Client) -> None:
    created = post_study(client, wide_study(300, "to cancel"))
    study_id = created["id"]
    deadline = time.monotonic() + 60
    while client.get(f"{API}/studies/{study_id}").json()["done"] < 10:
        assert time.monotonic() < deadline, "the study did not get going"
        time.sleep(0.05)
    cancelled = client.post(f"{API}/studies/{study_id}/cancel")
    assert cancelled.status_code == 200, cancelled.text
    assert cancelled.json()["status"] == "cancelled"
    time.sleep(2.0)  # chunks being computed at the cancel end within a second or so
    stored = client.get(f"{API}/studies/{study_id}/runs", params={"limit": 1}).json()["total"]
    time.sleep(1.5)
    after = client.get(f"{API}/studies/{study_id}").json()
    assert after["status"] == "cancelled"
    # the partial summary made while it ran stays: of runs stored, not of the design
    assert after["summary"]["runs"] == 300 and 0 < after["summary"]["done"] <= stored
    assert client.get(f"{API}/studies/{study_id}/runs").json()["total"] == stored < 300
    # delete: gone with its runs
    assert client.delete(f"{API}/studies/{study_id}").status_code == 204
    assert client.get(f"{API}/studies/{study_id}").status_code == 404
    assert client.get(f"{API}/studies/{study_id}/runs").status_code == 404


def _problems(response: httpx.Response) -> dict[str, str]:
    assert response.status_code == 422, response.text
    return {item["path"]: item["msg"] for item in response.json()["detail"]}


def test_invalid_studies_answer_422_naming_the_field(client: httpx.Client) -> None:
    bad_value = grid_study()
    bad_value["parameters"][0]["values"] = [200, -5]
    problems = _problems(client.post(f"{API}/studies", json=bad_value))
    assert "parameters[0].values[1]" in problems, problems

    too_big = grid_study()
    too_big["parameters"][0]["values"] = [150 + 5 * k for k in range(40)]
    too_big["parameters"][1]["values"] = [0.05 + 0.01 * k for k in range(11)]  # 440 runs
    problems = _problems(client.post(f"{API}/studies", json=too_big))
    assert "LTDSIM_MAX_STUDY_RUNS" in problems["design"]

    bad_base = grid_study()
    bad_base["base"]["vehicles"][3]["mass_t"] = -5
    problems = _problems(client.post(f"{API}/studies", json=bad_base))
    assert any(path.startswith("base.vehicles[3].mass_t") for path in problems), problems

    unknown = grid_study()
    unknown["parameters"][1]["path"] = "vehicles[*].brake.no_such_field"
    assert any(
        p.startswith("parameters[1]")
        for p in _problems(client.post(f"{API}/studies", json=unknown))
    )

    assert "(root)" in _problems(client.post(f"{API}/studies", content=b"{not json"))
    assert client.get(f"{API}/studies/nothing").status_code == 404
    assert client.get(f"{API}/studies", params={"limit": 0}).status_code == 422


def test_the_base_is_held_to_the_service_limits(client: httpx.Client) -> None:
    long_train = grid_study()
    vehicles = long_train["base"]["vehicles"]
    long_train["base"]["vehicles"] = [
        {**copy.deepcopy(vehicles[1]), "name": f"coach {k}"} for k in range(600)
    ]
    problems = _problems(client.post(f"{API}/studies", json=long_train))
    assert problems.get("base.vehicles", "").endswith("(service limit LTDSIM_MAX_VEHICLES)")


def test_a_calibration_recovers_a_known_holding_coefficient(client: httpx.Client) -> None:
    """One task on a worker (engine.studies.calibrate): fitted to the couplings' peak
    compressions of a run made with mu_a = 0.125, from the preset's 0.11."""
    truth = presets.load("paper")
    for vehicle in truth["vehicles"]:
        vehicle["brake"]["adhesion_coefficient"] = 0.125
    couplings = engine.simulate(truth, series=False).to_dict()["couplings"]
    spec = {
        "name": "fit the holding coefficient",
        "kind": "calibration",
        "base": presets.load("paper"),
        "parameters": [{"path": ADHESION, "range": [0.08, 0.16]}],
        "targets": {
            "couplings": [
                {"index": c["index"], "max_compression_kn": c["max_compression_kn"]}
                for c in couplings
            ]
        },
    }
    created = post_study(client, spec)
    assert created["size"] == 1
    study = wait_study(client, created["id"], timeout_s=180)
    assert study["status"] == "done", study
    fit = study["calibration"]
    assert fit["success"] is True, fit
    # the targets are the model's own output at 0.125: only the solver's and the finite
    # differences' noise (well under 0.1 %, docs/studies.md) stands between fit and truth
    assert fit["parameters"][ADHESION]["value"] == pytest.approx(0.125, rel=1e-3)
    assert study["summary"] is None and study["progress"] == 1.0
    assert client.post(f"{API}/studies/{created['id']}/runs/0/simulation").status_code == 404
