"""Studies (engine.studies): the design, its checks, the rows and the statistics."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import engine
from engine import presets, studies
from engine.studies import StudyError, parse_study, run_chunk, summarise


def _paper(duration_s: float = 6.0, vehicles: int | None = None) -> dict:
    """The paper's train over its first seconds: the compressive peaks are at 1.3–1.7 s
    (docs/paper-reproduction.md), so 6 s holds every maximum of the couplings."""
    data = presets.load("paper")
    if vehicles is not None:
        data["vehicles"] = data["vehicles"][:vehicles]
    data["scenario"].update(end="duration", duration_s=duration_s, max_duration_s=duration_s)
    return data


def _grid_spec() -> dict:
    return {
        "name": "wave speed x holding coefficient",
        "base": _paper(),
        "parameters": [
            {"path": "brake_system.wave_speed_m_s", "values": [200, 250, 300]},
            {"path": "vehicles[*].brake.adhesion_coefficient", "values": [0.09, 0.11, 0.13]},
        ],
        "design": {"kind": "grid"},
    }


def _issue(err: StudyError) -> tuple[tuple, str]:
    issue = err.issues[0]
    return issue.path, issue.message


def test_grid_rows_equal_single_runs_and_trends():
    """The 3x3 grid's rows are the maxima of 9 single runs exactly (same consist JSON, same
    deterministic solver); the peak compression falls with the wave speed (the brakes
    along the train apply closer together) and rises with mu_a (larger brake forces)."""
    spec = _grid_spec()
    built = parse_study(spec)
    assert built.size == 9
    rows = run_chunk(built.to_json(), list(range(9)))
    for entry in rows:
        k = entry["index"]
        c, mu = entry["parameters"].values()
        single = _paper()
        single["brake_system"]["wave_speed_m_s"] = c
        for v in single["vehicles"]:
            v["brake"]["adhesion_coefficient"] = mu
        result = engine.simulate(single, series=False)
        expected = studies.run_row(result)
        assert entry["row"] == expected, k
        assert entry["row"]["max_compression_kn"] == max(
            cp["max_compression_kn"] for cp in result.couplings
        )
    peak = np.array([r["row"]["max_compression_kn"] for r in rows]).reshape(3, 3)
    assert np.all(np.diff(peak, axis=0) < 0)  # rows: wave speed 200, 250, 300
    assert np.all(np.diff(peak, axis=1) > 0)  # columns: mu_a 0.09, 0.11, 0.13
    summary = summarise(built, rows)
    assert summary["done"] == 9 and summary["failed"] == 0
    assert summary["surface"]["z"]["max_compression_kn"][2][0] == peak[0, 2]
    assert summary["outputs"]["max_compression_kn"]["max"] == peak.max()
    assert summary["outputs"]["max_compression_kn"]["worst_run"] == int(np.argmax(peak))
    assert summary["verdict"] == "pass"  # 77 kN against the default 2000 kN


def test_consist_of_a_run_and_its_parameters():
    built = parse_study(_grid_spec())
    data = built.consist(5)
    assert data["brake_system"]["wave_speed_m_s"] == 250
    assert {v["brake"]["adhesion_coefficient"] for v in data["vehicles"]} == {0.13}
    assert built.parameters_of(5) == {
        "brake_system.wave_speed_m_s": 250.0,
        "vehicles[*].brake.adhesion_coefficient": 0.13,
    }
    assert built.base == _paper()  # runs are copies: the base is left as it was
    assert built.to_json()["design"]["seed"] is not None


@pytest.mark.parametrize(
    ("change", "path", "words"),
    [
        (
            {"path": "brake_system.wave_speeds", "values": [250]},
            ("parameters", 0, "path"),
            "no field",
        ),
        ({"path": "vehicles[0..3].mass_t", "values": [50]}, ("parameters", 0, "path"), "1..11"),
        (
            {"path": "brake_system.wave_speed_m_s", "values": [250, 400]},
            ("parameters", 0, "values", 1),
            "<= 350 m/s, got 400",
        ),
        (
            {"path": "vehicles[*].mass_t", "distribution": {"kind": "normal", "mean": 5, "sd": 3}},
            ("parameters", 0, "distribution"),
            "truncnormal",
        ),
        (
            {"path": "vehicles[*].mass_t", "distribution": {"kind": "gamma", "a": 2}},
            ("parameters", 0, "distribution"),
            "unknown distribution kind 'gamma'",
        ),
        (
            {"path": "brake_system.fill_curves.P.points[9][1]", "values": [0.5]},
            ("parameters", 0, "path"),
            "no position",
        ),
    ],
)
def test_errors_name_the_field(change, path, words):
    spec = _grid_spec()
    spec["parameters"] = [change]
    if "distribution" in change:
        spec["design"] = {"kind": "random", "samples": 4}
    with pytest.raises(StudyError) as caught:
        parse_study(spec)
    got_path, message = _issue(caught.value)
    assert got_path == path, caught.value
    assert words in message, message
    assert isinstance(caught.value, engine.ConsistError)


def test_base_errors_are_under_base():
    spec = _grid_spec()
    spec["base"]["vehicles"][3]["mass_t"] = 0
    with pytest.raises(StudyError) as caught:
        parse_study(spec)
    assert _issue(caught.value)[0] == ("base", "vehicles", 3, "mass_t")


def test_size_is_bounded():
    spec = _grid_spec()
    spec["parameters"] = [{"path": "vehicles[*].mass_t", "range": [40, 60]}]
    spec["design"] = {"kind": "random", "samples": studies.MAX_RUNS + 1}
    with pytest.raises(StudyError) as caught:
        parse_study(spec)
    assert _issue(caught.value)[0] == ("design", "samples")


def test_random_design_is_seeded_and_sampled_within_bounds():
    spec = _grid_spec()
    spec["parameters"] = [
        {
            "path": "vehicles[2..11].mass_t",
            "distribution": {"kind": "truncnormal", "mean": 47, "sd": 5, "low": 40, "high": 55},
            "per_vehicle": True,
        }
    ]
    spec["design"] = {"kind": "random", "samples": 200, "seed": 7}
    a, b = parse_study(spec), parse_study(copy.deepcopy(spec))
    assert np.array_equal(a.matrix, b.matrix)
    assert a.matrix.shape == (200, 10)
    assert a.matrix.min() >= 40 and a.matrix.max() <= 55
    assert a.consist(3)["vehicles"][0]["mass_t"] == 120  # vehicle 1 is not addressed
    assert a.consist(3)["vehicles"][1]["mass_t"] == a.parameters_of(3)["vehicles[2].mass_t"]


def test_distributor_delay_moves_that_vehicles_fill_start():
    """brake.delay_s shifts vehicle 4's distributor start, and with it its whole cylinder
    fraction, by exactly the delay (the fill curve is evaluated in closed form at
    t - t_i, so the sampled fractions agree to rounding); the other vehicles are untouched;
    a negative delay at the valve vehicle is held at brake_start_s."""
    from engine.brakes import brake_tables

    base = _paper(duration_s=8.0)
    delayed = copy.deepcopy(base)
    delayed["vehicles"][3]["brake"]["delay_s"] = 0.5
    delayed["vehicles"][0]["brake"]["delay_s"] = -1.0
    t0 = brake_tables(engine.parse_consist(base)).start_s
    t1 = brake_tables(engine.parse_consist(delayed)).start_s
    assert t1[3] - t0[3] == pytest.approx(0.5, abs=1e-12)
    assert t1[0] == t0[0] == 0.0  # held at brake_start_s = 0
    assert np.array_equal(np.delete(t1, [0, 3]), np.delete(t0, [0, 3]))
    a = engine.simulate(base).series["cylinder_fraction"][3]
    b = engine.simulate(delayed).series["cylinder_fraction"][3]
    shift = 50  # 0.5 s at output_interval_s = 0.01 s
    assert np.max(np.abs(b[shift:] - a[: a.size - shift])) < 1e-9
    assert np.all(b[:shift] <= a[:shift])


def test_delay_bounds_are_checked():
    data = _paper()
    data["vehicles"][2]["brake"]["delay_s"] = -3
    with pytest.raises(engine.ConsistError) as caught:
        engine.parse_consist(data)
    assert caught.value.issues[0].path == ("vehicles", 2, "brake", "delay_s")
