"""app.report.build_report_html on a real engine result (no browser needed)."""

from __future__ import annotations

import re

import pytest

import engine
from app.report import build_report_html


@pytest.fixture(scope="module")
def short_run() -> tuple[dict, dict, dict]:
    consist = engine.presets.load("paper")
    consist["name"] = "Report <check> & co"
    consist["scenario"].update(end="duration", duration_s=6)
    result = engine.simulate(consist).to_dict(series=True)
    series = result.pop("series")
    return consist, result, series


def test_report_is_self_contained(short_run):
    consist, result, series = short_run
    run = {"id": "r1", "name": consist["name"], "status": "succeeded"}
    page = build_report_html(run, consist, result, series)
    assert page.startswith("<!doctype html>")
    assert "<h1>Report &lt;check&gt; &amp; co</h1>" in page  # escaped, never markup
    assert "plotly.js v" in page  # the library itself is inline...
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.I)  # ...and nothing is fetched
    for div_id in (
        "fig-strokes",
        "fig-forces",
        "fig-brake",
        "fig-speed",
        "fig-max-compression",
        "fig-max-tension",
        "fig-loop",
        "fig-fill-curves",
    ):
        assert f'id="{div_id}"' in page
    # the consist table lists every vehicle, the maxima table every device
    assert page.count("<td>coach ") >= 10
    worst = max(result["couplings"], key=lambda c: c["max_compression_kn"])
    assert f"{worst['max_compression_kn']:,.2f}" in page


def test_report_takes_the_series_endpoint_shape(short_run):
    """A down-sampled selection: a few couplings and vehicles, missing quantities null."""
    consist, result, series = short_run
    picked = {
        "t_s": series["t_s"][::10],
        "stroke_mm": [row[::10] for row in series["stroke_mm"][:2]],
        "force_kn": [row[::10] for row in series["force_kn"][:2]],
        "speed_kmh": None,
        "brake_force_kn": [series["brake_force_kn"][0][::10]],
        "couplings": [1, 2],
        "vehicles": [1],
    }
    page = build_report_html({"name": "subset"}, consist, result, picked)
    assert 'id="fig-strokes"' in page and 'id="fig-speed"' not in page
    assert "device 2 (coach 1" in page  # the legend names the selected devices
    # the worst device (in the middle) is not among the selected rows: no loop figure
    assert 'id="fig-loop"' not in page
