"""The pneumatic air brake through the REST API and the CLI (issue #13, "Done when": a
100-wagon freight train braked by service application runs through the CLI, REST and the
dashboard): the Spiryagin minimum-service preset as a client would send it, under the
service's default limits."""

from __future__ import annotations

import json

import numpy as np
import pytest

import engine
from app.settings import Settings
from tests.app.conftest import lab_settings, submit, wait_for
from tests.engine.test_result_json import ltdsim

API = "/api/v1"
PRESET = "spiryagin-5.67a"


@pytest.fixture(scope="module")
def app_settings(tmp_path_factory: pytest.TempPathFactory) -> Settings:
    return lab_settings(tmp_path_factory)


def test_service_application_through_rest_is_the_engines(client) -> None:
    consist = client.get(f"{API}/presets/{PRESET}").json()
    assert consist["brake_system"]["model"] == "pneumatic"
    assert len(consist["vehicles"]) == 101  # a locomotive and 100 wagons, 2 km of pipe
    run = wait_for(client, submit(client, consist)["id"], timeout_s=300)
    assert run["status"] == "succeeded", run
    result = client.get(f"{API}/simulations/{run['id']}/result").json()
    expected = engine.simulate(consist, series=False).to_dict()
    # the service runs the same pipe model ahead of the same kernel: the same peaks
    assert result["couplings"] == expected["couplings"]
    assert abs(result["summary"]["energy_balance_residual"]) < 1e-4
    series = client.get(
        f"{API}/simulations/{run['id']}/series",
        params={"quantities": "cylinder_fraction", "vehicles": "2,51,101", "max_points": 0},
    ).json()
    t = np.asarray(series["t_s"])
    head, middle, tail = (np.asarray(row) for row in series["cylinder_fraction"])
    onset = [float(t[np.argmax(row > 1e-3)]) for row in (head, middle, tail)]
    # a service application travels down the pipe: the rear cylinders fill later ...
    assert onset[0] < onset[1] < onset[2], onset
    # ... and less: the pipe's reduction is smaller at the tail (its own figure 5.67 (a))
    assert head[-1] > middle[-1] > tail[-1] > 0, (head[-1], middle[-1], tail[-1])


def test_service_application_through_the_cli(tmp_path) -> None:
    consist = engine.presets.load(PRESET)
    path = tmp_path / f"{PRESET}.json"
    path.write_text(json.dumps(consist))
    done = ltdsim("simulate", str(path))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    reference = engine.simulate(consist, series=False)
    # same engine, same input: the same peaks to the printed precision
    for got, ref in zip(out["couplings"], reference.couplings, strict=True):
        assert got["max_compression_kn"] == pytest.approx(ref["max_compression_kn"], rel=1e-12)
    assert out["summary"]["stopping_time_s"] is None  # a 31 s minimum application: no stop
