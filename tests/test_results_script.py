"""benchmarks/results.py: the verdicts docs/results.md prints, and its head-to-head table."""

import json

import pytest

from _scripts import load_benchmark


@pytest.fixture(scope="module")
def results():
    return load_benchmark("results")


def _result(**extra):
    r = {"tracking": {}, "gait": {}, "means": {}, "fall_rate": 0.0}
    r.update(extra)
    return r


def test_gait_bars_read_the_contact_correlation(results):
    run = _result(gait={"contact_correlation": -0.42})
    assert results._bar("biped", run)[2] is False  # -0.42 is not <= -0.5
    assert results._bar("biped", _result(gait={"contact_correlation": -0.5}))[2] is True
    assert results._bar("kangaroo", _result(gait={"contact_correlation": 0.64}))[2] is True
    assert results._bar("kangaroo", _result(gait={"contact_correlation": None}))[2] is False
    assert results._bar("gallop", run)[2] is None  # no numeric bar: "see text"


def test_stairs_and_doors_bars_use_the_episode_mean_not_the_best(results):
    assert results._bar("stairs", _result(stairs={"steps_climbed_mean": 4.9,
                                                  "steps_climbed_max": 10}))[2] is False
    doors = _result(doors={"openings_passed_mean": 1.04, "openings_passed_max": 3})
    what, measured, ok = results._bar("doors", doors)
    assert ok is False and measured == "mean 1.0, best 3"


def test_velocity_bar_needs_the_whole_range_and_few_falls(results):
    sweep = {"label": "CoMVelX", "worst_mae": 0.2, "mean_mae": 0.1, "values": [0.0, 1.5, 3.0],
             "mae": [0.1, 0.2, 0.1]}
    assert results._bar("velocity-run", _result(sweep=sweep))[2] is True
    assert results._bar("velocity-run", _result(sweep=sweep, fall_rate=0.34))[2] is False
    short = dict(sweep, values=[0.0, 1.0, 2.0])
    assert results._bar("velocity-run", _result(sweep=short))[2] is False


def test_table_prints_mean_spread_and_every_run(results, tmp_path, capsys):
    table = {"steps": 4000000, "seeds": 2, "presets": {"biped": {
        "contact_correlation": {"mean": -0.35, "std": 0.05, "runs": [-0.3, -0.4]},
        "flight_fraction": {"mean": 0.5, "std": 0.1, "runs": [0.4, 0.6]},
        "phase_offset": {"mean": 0.44, "std": 0.0, "runs": [None, 0.44]}}}}
    path = tmp_path / "compare-biped.json"
    path.write_text(json.dumps(table))
    assert results.main(["table", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "| 4,000,000 decisions, 2 seeds | biped |"
    assert "| L/R foot-contact correlation | -0.35 ± 0.05 (-0.30, -0.40) |" in out
    assert "| time with both feet off the ground (fraction) | 0.50 ± 0.1 (0.40, 0.60) |" in out
    # a seed without a value keeps its place, so each run reads against its seed
    assert "| touchdown phase offset (0.5 alternating, 0 together) | 0.44 ± 0 (–, 0.44) |" in out
    assert not any("speed MAE" in line for line in out)  # rows without data are left out
