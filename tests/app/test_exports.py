"""Downloads of a run: the series in a time window, as CSV with a metadata header and
as Parquet, the maxima as JSON/CSV/XLSX, and file names after the train."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
import pytest

from tests.app.conftest import small_consist, submit, wait_for

API = "/api/v1"


@pytest.fixture(scope="module")
def braking_run(base_url: str) -> dict[str, Any]:
    """A succeeded 5-vehicle run of 6 s at 0.01 s output: 601 samples."""
    with httpx.Client(base_url=base_url, timeout=60) as http:
        consist = small_consist(5, duration_s=6.0, speed_kmh=120.0, name="Paper train")
        return wait_for(http, submit(http, consist)["id"])


def _series(client: httpx.Client, run_id: str, **params: Any) -> httpx.Response:
    return client.get(f"{API}/simulations/{run_id}/series", params=params)


def test_time_window_keeps_every_peak_within_it(
    client: httpx.Client, braking_run: dict[str, Any]
) -> None:
    full = _series(client, braking_run["id"], max_points=0).json()
    t = np.array(full["t_s"])
    force = np.array(full["force_kn"])
    from_s, to_s = 1.234, 4.5
    inside = (t >= from_s) & (t <= to_s)
    window = _series(
        client, braking_run["id"], from_s=from_s, to_s=to_s, max_points=40, quantities="force_kn"
    ).json()
    times = np.array(window["t_s"])
    # Only samples of the window, its first and last kept, down-sampled within it.
    assert times.min() >= from_s and times.max() <= to_s
    assert times[0] == t[inside][0] and times[-1] == t[inside][-1]
    assert window["downsampled"] is True and len(times) <= 40
    # samples counts what the window held before down-sampling.
    assert window["samples"] == int(inside.sum())
    # Every coupling's extreme within the window survives exactly (not the run's extreme,
    # which may lie outside it).
    kept = np.array(window["force_kn"])
    np.testing.assert_array_equal(kept.max(axis=1), force[:, inside].max(axis=1))
    np.testing.assert_array_equal(kept.min(axis=1), force[:, inside].min(axis=1))
    # A window at full resolution is the stored samples themselves.
    whole = _series(client, braking_run["id"], from_s=from_s, to_s=to_s, max_points=0).json()
    assert whole["t_s"] == t[inside].tolist()
    assert whole["force_kn"] == force[:, inside].tolist()


def test_open_ended_and_outside_windows(client: httpx.Client, braking_run: dict[str, Any]) -> None:
    full = _series(client, braking_run["id"], max_points=0).json()
    after = _series(client, braking_run["id"], from_s=5.0, max_points=0).json()
    assert after["t_s"][0] == pytest.approx(5.0, abs=1e-9) and after["t_s"][-1] == full["t_s"][-1]
    before = _series(client, braking_run["id"], to_s=0.5, max_points=0).json()
    assert before["t_s"][0] == full["t_s"][0] and before["t_s"][-1] <= 0.5
    # Past the end of the 6 s run: an empty selection, not an error (a panned plot).
    beyond = _series(client, braking_run["id"], from_s=100.0, to_s=200.0).json()
    assert beyond["t_s"] == [] and beyond["samples"] == 0
    assert beyond["force_kn"] == [[] for _ in beyond["couplings"]]


@pytest.mark.parametrize(
    ("params", "param", "words"),
    [
        ({"from_s": "3", "to_s": "2"}, "to_s", "greater than from_s"),
        ({"from_s": "2", "to_s": "2"}, "to_s", "greater than from_s"),
        ({"from_s": "soon"}, "from_s", "number"),
        ({"to_s": "nan"}, "to_s", "finite"),
        ({"format": "xml"}, "format", "'json'"),
    ],
)
def test_bad_window_or_format_is_422_naming_the_parameter(
    client: httpx.Client,
    braking_run: dict[str, Any],
    params: dict[str, str],
    param: str,
    words: str,
) -> None:
    response = _series(client, braking_run["id"], **params)
    assert response.status_code == 422
    detail = response.json()["detail"]
    assert [item["loc"] for item in detail] == [["query", param]]
    assert words in detail[0]["msg"]
    assert "pattern" not in detail[0]["msg"]  # plain words, never a regex
