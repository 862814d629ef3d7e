"""A study on the Dask backend (``LTDSIM_EXECUTOR=dask``, a real ``LocalCluster`` whose
workers cannot import ``app``): a worker killed while it computes a chunk of the study is
replaced, the scheduler computes the chunk again, and the study finishes with every run
stored exactly once."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import dask
import httpx
import pytest
from distributed import Client, LocalCluster

from tests.app.test_studies import wide_study
from tests.dask import worker_probe
from tests.support.server import ServerProcess

pytestmark = pytest.mark.timeout(400)

PRELOAD = Path(__file__).with_name("no_app_on_workers.py")
RUNS = 200


@pytest.fixture(scope="module")
def cluster():
    with dask.config.set({"distributed.scheduler.allowed-failures": 2}):
        local = LocalCluster(
            processes=True,
            n_workers=2,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            preload=[str(PRELOAD)],
        )
    try:
        yield local
    finally:
        local.close()


def _computing_a_chunk(observer: Client, study_id: str) -> str | None:
    """Address of a worker computing a chunk of ``study_id`` now, or None."""
    for address, keys in observer.processing().items():
        if any(f"study-{study_id}-" in str(key) for key in keys):
            return address
    return None


def test_a_study_survives_a_killed_dask_worker(cluster, tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = {
        "LTDSIM_EXECUTOR": "dask",
        "LTDSIM_DASK_SCHEDULER": cluster.scheduler_address,
        "LTDSIM_STUDY_CHUNK_RUNS": "5",
    }
    with (
        Client(cluster.scheduler_address, set_as_default=False) as observer,
        ServerProcess(tmp_path, env=env, wait_for_workers=False) as server,
        httpx.Client(base_url=f"{server.base_url}/api/v1", timeout=30) as client,
    ):
        observer.wait_for_workers(2, timeout=60)
        created = client.post("/studies", json=wide_study(RUNS, "on dask"))
        assert created.status_code == 202, created.text
        study_id = created.json()["id"]
        deadline = time.monotonic() + 120
        while True:
            study = client.get(f"/studies/{study_id}").json()
            address = _computing_a_chunk(observer, study_id) if study["done"] >= 10 else None
            if address is not None:
                break
            assert study["status"] in ("queued", "running"), study
            assert time.monotonic() < deadline, f"no chunk seen computing: {study}"
            time.sleep(0.01)
        pid = observer.run(worker_probe.pid, workers=[address])[address]
        os.kill(pid, signal.SIGKILL)

        deadline = time.monotonic() + 240
        while (study := client.get(f"/studies/{study_id}").json())["status"] in (
            "queued",
            "running",
        ):
            assert time.monotonic() < deadline, f"the study did not finish: {study}"
            time.sleep(0.1)
        assert study["status"] == "done", study
        assert (study["done"], study["failed"]) == (RUNS, 0), "the lost chunk was computed again"
        table = client.get(f"/studies/{study_id}/runs", params={"limit": 1000}).json()
        assert [item["index"] for item in table["items"]] == list(range(RUNS))
        assert table["total"] == RUNS
        observer.wait_for_workers(2, timeout=60)  # the nanny replaced the killed worker
        assert pid not in observer.run(worker_probe.pid).values()
