"""anima.bars: the verdicts of docs/results.md, and the specs a bar cannot judge."""

from pathlib import Path

import pytest

from anima import bars
from anima import spec as spec_lib

PRESETS = Path(__file__).parent.parent / "presets"


def _preset(name: str):
    return spec_lib.load(PRESETS / f"{name}.yaml")


def _result(**extra):
    r = {"tracking": {}, "gait": {}, "means": {}, "fall_rate": 0.0}
    r.update(extra)
    return r


def test_gait_bars_read_the_contact_correlation():
    run = _result(gait={"contact_correlation": -0.42})
    biped, kangaroo, gallop = _preset("biped"), _preset("kangaroo"), _preset("gallop")
    assert bars.judge("biped", run, biped)[2] is False  # -0.42 is not <= -0.5
    assert bars.judge("biped", _result(gait={"contact_correlation": -0.5}), biped)[2] is True
    assert bars.judge("kangaroo", _result(gait={"contact_correlation": 0.64}), kangaroo)[2] is True
    assert bars.judge("kangaroo", _result(gait={"contact_correlation": None}), kangaroo)[2] is False
    assert bars.judge("gallop", run, gallop)[2] is None  # no numeric bar: "see text"


def test_stairs_and_doors_bars_use_the_episode_mean_not_the_best():
    assert bars.judge("stairs", _result(stairs={"steps_climbed_mean": 4.9,
                                                "steps_climbed_max": 10}), _preset("stairs"))[2] is False
    doors = _result(doors={"openings_passed_mean": 1.04, "openings_passed_max": 3})
    what, measured, ok = bars.judge("doors", doors, _preset("doors"))
    assert ok is False and measured == "mean 1.0, best 3"


SWEEP = {"label": "CoMVelX", "worst_mae": 0.2, "mean_mae": 0.1, "values": [0.0, 1.5, 3.0],
         "mae": [0.1, 0.2, 0.1]}


def test_velocity_bar_needs_the_whole_range_and_few_falls():
    preset = _preset("velocity-run")
    assert bars.judge("velocity-run", _result(sweep=SWEEP), preset)[2] is True
    assert bars.judge("velocity-run", _result(sweep=SWEEP, fall_rate=0.34), preset)[2] is False
    short = dict(SWEEP, values=[0.0, 1.0, 2.0])
    assert bars.judge("velocity-run", _result(sweep=short), preset)[2] is False
    # the range is the given spec's: a preset trained to 2 m/s is judged over 0..2
    slow = preset.model_copy(update={"realtime_info": (
        preset.realtime_info[0].model_copy(update={"max": 2.0}),)})
    assert bars.judge("velocity-run", _result(sweep=short), slow)[:3:2] == (
        "every speed 0..2 m/s within 0.4 m/s MAE, falls <= 1/3", True)


def test_an_evaluation_without_tracking_samples_meets_no_bar():
    sweep = {"label": "CoMVelX", "worst_mae": 0.0, "mean_mae": 0.0, "values": [0.0, 3.0],
             "mae": [0.0, 0.0]}
    result = _result(sweep=sweep)
    preset = _preset("velocity-run")
    assert bars.judge("velocity-run", {**result, "tracking_samples": 40}, preset)[2] is True
    assert bars.judge("velocity-run", {**result, "tracking_samples": 0}, preset)[2] is False


@pytest.mark.parametrize("name, preset, why", [
    ("velocity-run", "velocity-run", None),
    ("anything", "velocity-run", None),  # a CoMVelX sweep is held to the speed bar
    ("squat", "squat", None),
    ("hands", "hands", None),
    ("path-far", "path", None),
    ("stairs", "stairs", None),
    ("biped-balanced", "biped", None),
    ("gallop", "gallop", "has no bar to meet: docs/results.md judges it by eye"),
    ("reach", "hands", "has no bar in docs/results.md (bars: any spec whose evaluation "
                       "sweeps CoMVelX; squat, hands, stairs, doors, quadruped-trot, "
                       "quadruped-bound; path..., biped..., kangaroo...)"),
    ("squat", "hands", "judges a sweep of a steered scalar: the spec has none with a fixed range"),
    ("hands", "biped", "judges a tracking error: the spec has no real-time targets"),
    ("doors", "stairs", "judges the doors scene's episodes: the spec's scene is stairs"),
])
def test_problem_says_why_a_bar_cannot_judge_a_spec(name, preset, why):
    assert bars.problem(name, _preset(preset)) == why
