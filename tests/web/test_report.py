"""app.report.build_report_html on a real engine result (no browser needed)."""

from __future__ import annotations

import json
import math
import re
from importlib import resources

import pytest

import engine
from app.report import build_report_html, time_window_s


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


def _figure(page: str, div_id: str) -> dict:
    """The figure JSON that plotly's to_html wrote for one div (data, layout)."""
    start = page.index(f'id="{div_id}"')
    call = page.index("Plotly.newPlot(", start)
    decoder = json.JSONDecoder()
    rest = page[call + len("Plotly.newPlot(") :]
    _, k = decoder.raw_decode(rest.lstrip())  # the div id
    rest = rest.lstrip()[k:].lstrip().removeprefix(",").lstrip()
    data, k = decoder.raw_decode(rest)
    rest = rest[k:].lstrip().removeprefix(",").lstrip()
    layout, _ = decoder.raw_decode(rest)
    return {"data": data, "layout": layout}


@pytest.fixture(scope="module")
def full_stop() -> tuple[dict, dict, dict]:
    """The paper's run to standstill: about 43 s, the brakes full after about 5.4 s."""
    consist = engine.presets.load("paper")
    result = engine.simulate(consist).to_dict(series=True)
    series = result.pop("series")
    return consist, result, series


def test_report_opens_on_the_braking_window(full_stop):
    consist, result, series = full_stop
    page = build_report_html({"name": "paper"}, consist, result, series)
    all_full = result["summary"]["phases"]["all_full_pressure_s"]
    end = series["t_s"][-1]
    window = time_window_s(result["summary"]["phases"], end)
    # the dashboard's rule (web/js/runs.js, web/plot-style.json): max(10, ceil(1.8 * all
    # full)) when the run is longer than 1.3 windows; for the paper 1.8 * 5.4 s < 10 s
    assert window == max(10, math.ceil(1.8 * all_full)) == 10
    assert end > 30
    for div_id in ("fig-strokes", "fig-forces", "fig-brake"):
        assert _figure(page, div_id)["layout"]["xaxis"]["range"] == [0, window]
    assert "range" not in _figure(page, "fig-speed")["layout"]["xaxis"]  # the whole stop
    marker = _figure(page, "fig-loop")["data"][0]["marker"]
    assert (marker["cmin"], marker["cmax"]) == (0, window)


def test_report_short_run_shows_it_whole(short_run):
    """A 6 s run is shorter than the window: no zoom, the loop's colours span the run."""
    consist, result, series = short_run
    page = build_report_html({"name": "short"}, consist, result, series)
    assert time_window_s(result["summary"]["phases"], series["t_s"][-1]) is None
    assert "range" not in _figure(page, "fig-strokes")["layout"]["xaxis"]
    assert "cmax" not in _figure(page, "fig-loop")["data"][0]["marker"]


def test_report_holds_the_fill_curve_after_its_last_point(short_run):
    consist, result, series = short_run
    page = build_report_html({"name": "curves"}, consist, result, series)
    (curve,) = _figure(page, "fig-fill-curves")["data"]
    points = consist["brake_system"]["fill_curves"]["P"]["points"]
    assert curve["x"][:-1] == [p[0] for p in points]
    # one more point 1.5 s later at the last value, as the editor's preview draws it
    assert curve["x"][-1] == pytest.approx(points[-1][0] + 1.5)
    assert curve["y"][-1] == points[-1][1]


def test_report_draws_with_the_pages_plot_style(short_run):
    """Colours, the train ramp and the phase marks come from web/plot-style.json, the file
    the page's plots.js imports: the report and the page cannot drift apart."""
    style = json.loads(resources.files("web").joinpath("plot-style.json").read_text("utf-8"))
    consist, result, series = short_run
    page = build_report_html({"name": "style"}, consist, result, series)
    for div_id, which in (("fig-max-compression", "compression"), ("fig-max-tension", "tension")):
        assert _figure(page, div_id)["data"][0]["marker"]["color"] == style["bars"][which]
    strokes = _figure(page, "fig-strokes")
    colours = [trace["line"]["color"] for trace in strokes["data"]]
    stops = style["train_ramp"]["stops"]
    assert colours[0] == "rgb({},{},{})".format(*stops[0])  # the front on the first stop
    # the rear at `end` along the ramp (the page's trainColor), short of the last stop
    pos = style["train_ramp"]["end"] * (len(stops) - 1)
    i, f = int(pos), pos - int(pos)
    rear = [round(a + (b - a) * f) for a, b in zip(stops[i], stops[i + 1], strict=True)]
    assert colours[-1] == "rgb({},{},{})".format(*rear)
    assert strokes["layout"]["yaxis"]["gridcolor"] == style["grid"]
    shapes = _figure(page, "fig-brake")["layout"]["shapes"]
    assert shapes and all(s["line"] == style["phase_marks"]["line"] for s in shapes)
    (curve,) = _figure(page, "fig-fill-curves")["data"]
    assert curve["line"]["color"] == style["run_colors"][0]
