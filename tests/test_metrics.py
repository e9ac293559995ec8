"""Eval's episode metrics (anima.metrics): gait phase, stairs, doors; --sweep; recorded labels."""

import json

import numpy as np
import pytest

from anima import evaluate, metrics
from anima import policy as policy_lib
from anima import spec as spec_lib
from anima.cli import main
from anima.env import Env

from _runs import make_run
from _scripts import ROOT, load_benchmark


def square(n, period, shift=0, duty=0.5):
    """0/1 contact series: on for duty x period steps of every period, shifted."""
    t = (np.arange(n) + shift) % period
    return (t < duty * period).astype(float)


def test_alternating_feet_correlate_negatively_and_hopping_positively():
    left = square(400, 20)
    assert metrics.contact_correlation(left, square(400, 20, shift=10)) == pytest.approx(-1.0)
    assert metrics.contact_correlation(left, left) == pytest.approx(1.0)
    assert np.isnan(metrics.contact_correlation(left, np.ones(400)))  # a foot never lifts


def test_lead_consistency_sees_which_foot_lands_first():
    left = square(400, 20)
    right = square(400, 20, shift=-3)  # right lands 3 steps after left, every stride
    lf, rf = metrics.lead_counts(left, right, window=20)
    assert lf > 15 and rf == 0
    lf, rf = metrics.lead_counts(right, left, window=20)
    assert rf > 15 and lf == 0
    lf, rf = metrics.lead_counts(left, left, window=20)  # together: no lead
    assert lf == rf == 0


def test_phase_offset_tells_a_run_from_a_skip_and_a_hop_whatever_the_flight():
    left = square(400, 20, duty=0.2)  # 60% of the time in flight
    run = square(400, 20, duty=0.2, shift=10)
    # the correlation of a clean alternating run with much flight is weak ...
    assert -0.3 < metrics.contact_correlation(left, run) < -0.2
    # ... its touchdowns are half a stride apart all the same
    np.testing.assert_allclose(metrics.phase_offsets(left, run), 0.5)
    np.testing.assert_allclose(metrics.phase_offsets(left, square(400, 20, duty=0.2, shift=-5)), 0.25)
    np.testing.assert_allclose(metrics.phase_offsets(left, square(400, 20, duty=0.2, shift=-15)), 0.25)
    np.testing.assert_allclose(metrics.phase_offsets(left, left), 0.0)  # a hop
    assert len(metrics.phase_offsets(left, np.zeros(400))) == 0  # the right foot never lands
    flat = spec_lib.loads("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, "
                          "tol_max: 2, priority: 0.4}]\n")
    rows = [metrics.episode_metrics({"LeftFootContact": left, "RightFootContact": run}, flat,
                                    0.025)]
    assert metrics.summarize(rows)["gait"]["phase_offset"] == pytest.approx(0.5)
    assert metrics.summarize(rows)["gait"]["phase_strides"] == 18  # 19 left touchdowns


def test_an_alternating_run_reads_minus_d_over_1_minus_d_the_bar_needs_a_third_on_the_ground():
    # docs/results.md (biped): with no double support and duty d per foot, a perfect
    # alternation's correlation is -d / (1 - d); -0.5 needs d >= 1/3 (flight <= 1/3)
    for duty in (1 / 6, 0.25, 1 / 3, 0.5):  # 4, 6, 8 and 12 steps of 24
        left = square(1200, 24, duty=duty)
        right = square(1200, 24, duty=duty, shift=12)
        assert metrics.contact_correlation(left, right) == pytest.approx(-duty / (1 - duty), abs=1e-9)


@pytest.mark.slow
def test_footfalls_draw_the_longest_episodes_first_settled_seconds(run_dir):
    flat = spec_lib.loads("rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, "
                          "tol_max: 2, priority: 0.4}]\n")
    long = {"LeftFootContact": square(400, 8, duty=0.25),
            "RightFootContact": square(400, 8, duty=0.25, shift=4)}
    short = {"LeftFootContact": np.ones(10), "RightFootContact": np.zeros(10)}
    rows = [metrics.episode_metrics(short, flat, 0.025),
            metrics.episode_metrics(long, flat, 0.025, settle_steps=40)]
    ff = metrics.summarize(rows)["gait"]["footfalls"]
    assert ff["step_s"] == 0.025 and len(ff["left"]) == len(ff["right"]) == 120  # 3 s
    assert ff["left"].startswith("##......##......") and ff["right"].startswith("....##......##..")
    # anima eval prints the diagram under the gait figures (the untrained run falls
    # within the settling second, so its own diagram is empty and not printed)
    result = evaluate.evaluate(policy_lib.load(run_dir), episodes=2, seconds=1.0)
    assert "footfalls" not in evaluate.format_table(result)
    result["gait"]["footfalls"] = ff
    lines = evaluate.format_table(result).splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip().startswith("footfalls"))
    assert "one mark per 0.025 s (3 s after settling)" in lines[k]
    assert lines[k + 1] == "    L " + ff["left"] and lines[k + 2] == "    R " + ff["right"]


def test_summary_of_a_gallop_and_of_a_biped_run():
    gallop = [{"correlation": 0.3, "left_first": 20, "right_first": 0, "flight_steps": 10,
               "steps": 100, "sums": {"ArmAngVelSumMag": 250.0}},
              {"correlation": 0.5, "left_first": 0, "right_first": 0, "flight_steps": 0,
               "steps": 100, "sums": {"ArmAngVelSumMag": 150.0}}]
    assert metrics.summarize(gallop)["means"] == {"ArmAngVelSumMag": 2.0}
    s = metrics.summarize(gallop)["gait"]
    assert s["contact_correlation"] == pytest.approx(0.4) and s["gait_episodes"] == 2
    assert s["lead_consistency"] == 1.0 and s["leading_foot"] == "left"
    assert s["flight_fraction"] == pytest.approx(0.05)
    biped = [{"correlation": -0.9, "left_first": 10, "right_first": 10, "flight_steps": 0,
              "steps": 100}]
    s = metrics.summarize(biped)["gait"]
    assert s["contact_correlation"] == -0.9 and s["lead_consistency"] == 0.0
    assert s["leading_foot"] is None


def test_steps_climbed_counts_the_lower_foots_rise():
    h = 0.1
    left = np.array([0.08, 0.3, 0.18, 0.28, 0.38, 0.38])
    right = np.array([0.08, 0.08, 0.25, 0.38, 0.30, 0.48])
    # lower foot: 0.08 0.08 0.18 0.28 0.30 0.38 -> rise 0.30 -> 3 steps
    assert metrics.steps_climbed(np.stack([left, right], 1), h, 10) == 3
    assert metrics.steps_climbed(np.stack([left, right], 1) * 10, h, 10) == 10  # clipped


def test_openings_passed_counts_walls_crossed_inside_their_extent():
    x = np.linspace(0, 9, 50)
    inside = np.stack([x, np.zeros_like(x), np.ones_like(x)], 1)
    assert metrics.openings_passed(inside, (3.0, 7.0, 11.0), 0.2, (-3, 3)) == 2
    around = inside.copy()
    around[:, 1] = 4.0  # beyond the walls' y extent: walked round them
    assert metrics.openings_passed(around, (3.0, 7.0), 0.2, (-3, 3)) == 0


@pytest.mark.slow
def test_env_records_registry_labels_each_step():
    spec = spec_lib.load("presets/velocity-run.yaml")
    env = Env(spec, nsim=3, seed=0, record=("LeftFootContact", "Pelvis"))
    assert env.record_names == ("LeftFootContact", "Pelvis.x", "Pelvis.y", "Pelvis.z")
    env.reset()
    _, _, _, _, info = env.step(np.zeros((3, env.action_dim), np.float32))
    rec = info["recorded"]
    assert rec.shape == (3, 4)
    assert set(np.unique(rec[:, 0])) <= {0.0, 1.0}
    assert 0.7 < rec[0, 3] < 1.2  # the pelvis stands at about 1 m
    with pytest.raises(KeyError, match="NoSuchLabel"):
        Env(spec, nsim=1, record=("NoSuchLabel",))


@pytest.mark.slow
def test_per_simulation_holds_give_each_simulation_its_target():
    spec = spec_lib.load("presets/velocity-run.yaml")
    env = Env(spec, nsim=4, seed=0)
    env.hold_targets({"CoMVelX": np.array([0.0, 1.0, 2.0, 3.0])})
    env.reset()
    _, _, _, _, info = env.step(np.zeros((4, env.action_dim), np.float32))
    np.testing.assert_allclose(info["targets"][:, 0], [0.0, 1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="one per simulation"):
        env.hold_targets({"CoMVelX": np.zeros(3)})


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("run"))


@pytest.mark.slow
def test_eval_sweep_spreads_the_targets_and_reports_each(run_dir, capsys):
    assert main(["eval", str(run_dir), "--episodes", "3", "--seconds", "1.5",
                 "--sweep", "CoMVelX", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    pol = policy_lib.load(run_dir)
    lo, hi = next((i.min, i.max) for i in pol.spec.realtime_info if i.label == "CoMVelX")
    sw = out["sweep"]
    assert sw["label"] == "CoMVelX" and sw["values"] == pytest.approx([lo, (lo + hi) / 2, hi])
    assert len(sw["mae"]) == 3 and sw["worst_mae"] == max(sw["mae"])
    assert out["held"]["CoMVelX"] == "sweep"
    assert {"contact_correlation", "lead_consistency", "flight_fraction"} <= set(out["gait"])
    assert set(metrics.MEAN_LABELS) == set(out["means"])


def test_eval_sweep_of_an_unknown_label_is_a_one_line_error(run_dir, capsys):
    assert main(["eval", str(run_dir), "--sweep", "PelvisHeight"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --sweep PelvisHeight") and err.count("\n") == 1
    assert "can sweep: CoMVelX" in err


def _results_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "results.py"
    mod_spec = importlib.util.spec_from_file_location("results", path)
    results = importlib.util.module_from_spec(mod_spec)
    mod_spec.loader.exec_module(results)
    return results


def test_results_spec_path_resolves_a_variant():
    """results.py's NAME is a preset, or a head-to-head variant in benchmarks/variants/."""
    results = _results_module()
    assert results.spec_path("reference-run").parent.name == "presets"
    assert results.spec_path("reference-run-first").parent.name == "variants"


@pytest.mark.slow
def test_results_script_plots_a_runs_curves(tmp_path):
    results = _results_module()
    runs = tmp_path / "runs"
    (runs / "tiny").mkdir(parents=True)
    rows = [{"step": 2048 * k, "Environment/Cumulative Reward": 1.0 + k,
             "Environment/Episode Length": 10 + k, "Tracking/CoMVelX": 1.0 / (k + 1),
             "Rewards/CoMVelXError": 0.1 * k, "Rewards/CoMVelXError/satisfied": 0.05 * k}
            for k in range(10)]
    (runs / "tiny" / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert results.main(["plot", "tiny", "--runs", str(runs), "--out", str(tmp_path)]) == 0
    png = (tmp_path / "tiny.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 5000


def test_episode_metrics_read_the_stairs_and_doors_scenes():
    n = 40
    stairs = spec_lib.loads("scene: {type: stairs, step_height: 0.1}\n"
                            "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, "
                            "tol_max: 2, priority: 0.4}]\n")
    assert {"LeftFoot", "RightFoot"} <= set(metrics.gait_labels(stairs))
    rise = np.linspace(0.08, 0.38, n)  # both feet 0.3 m up: three steps
    trace = {"LeftFootContact": square(n, 10), "RightFootContact": square(n, 10, shift=5),
             "LeftFoot.z": rise, "RightFoot.z": rise + 0.05}
    trace.update({k: np.zeros(n) for k in metrics.MEAN_LABELS})
    assert metrics.episode_metrics(trace, stairs, 0.025)["steps_climbed"] == 3
    doors = spec_lib.loads("scene: {type: doors}\n"
                           "rewards: [{label: CoMVelX, objective: maximize, tol_min: 0, "
                           "tol_max: 2, priority: 0.4}]\n")
    x = np.linspace(0, 8, n)  # the default walls stand at x = 3, 7, 11
    trace.update({"Pelvis.x": x, "Pelvis.y": np.zeros(n), "Pelvis.z": np.ones(n)})
    row = metrics.episode_metrics(trace, doors, 0.025)
    assert row["openings_passed"] == 2 and "steps_climbed" not in row
    assert metrics.summarize([row])["doors"] == {"openings_passed_mean": 2.0,
                                                 "openings_passed_max": 2}


@pytest.mark.slow
def test_squat_reach_bounds_the_deep_squat():
    """benchmarks/squat_reach.py on the first squat preset (chest locked): a pose it
    returns keeps the locks (ankles pinned, chest pitch held) and stays above the
    ground; standing tall keeps the CoM over the feet, a deep squat cannot
    (docs/results.md, squat)."""
    reach_mod = load_benchmark("squat_reach")
    first = spec_lib.load(ROOT / "benchmarks" / "variants" / "squat-first.yaml")
    reach, rng = reach_mod.Reach(first), np.random.default_rng(0)
    assert len(reach.pinned) == 1 and len(reach.pitched) == 1  # mirrored feet; the head rides the chest
    assert np.degrees(next(iter(reach.pitched.values()))) == pytest.approx(25.0, abs=1.0)
    offset = lambda x: reach.com_offset(x) ** 2
    high = reach.solve(offset, 0.80, 6, rng)
    assert reach.pelvis_z(high.x) == pytest.approx(0.80, abs=1e-3)
    assert np.abs(reach.locks(high.x)).max() < 1e-3 and reach.clearance(high.x) > -1e-3
    assert abs(reach.com_offset(high.x)) < 0.02
    low = reach.solve(offset, 0.44, 6, rng)
    assert abs(reach.com_offset(low.x)) > 0.1


# -- step asymmetry ----------------------------------------------------------------------

def _alternating_gait(left_step_s, right_step_s, left_len, right_len, cycles=8, dt=0.025):
    """Contacts and foot positions of a biped walking along +x: each foot lands, stays
    down 0.05 s, lifts; the left lands left_len ahead of the right, and so on."""
    n = int(round(cycles * (left_step_s + right_step_s) / dt)) + 10
    contact = np.zeros((n, 2))
    feet = np.zeros((n, 2, 3))
    feet[:, 0, 1], feet[:, 1, 1] = 0.1, -0.1
    t, x, side = 2, 0.0, 0
    while True:
        step = left_step_s if side == 0 else right_step_s
        t += int(round(step / dt))
        if t + 2 >= n:
            break
        x += left_len if side == 0 else right_len
        contact[t:t + 2, side] = 1
        feet[t:, side, 0] = x
        side = 1 - side
    return contact[:, 0], contact[:, 1], feet, dt


def test_a_symmetric_gait_has_no_step_asymmetry():
    left, right, feet, dt = _alternating_gait(0.3, 0.3, 0.6, 0.6)
    s = metrics.steps(left, right, feet, dt)
    assert len(s["left_time"]) >= 5 and len(s["right_time"]) >= 5
    np.testing.assert_allclose(s["left_time"], 0.3)
    np.testing.assert_allclose(s["left_length"], 0.6)
    assert metrics.asymmetry(s["left_time"], s["right_time"]) == pytest.approx(0.0)
    assert metrics.asymmetry(s["left_length"], s["right_length"]) == pytest.approx(0.0)


def test_a_limp_reads_as_step_asymmetry():
    """Left steps 0.4 s and 0.8 m, right 0.2 s and 0.4 m: both asymmetries are 2/3."""
    left, right, feet, dt = _alternating_gait(0.4, 0.2, 0.8, 0.4)
    s = metrics.steps(left, right, feet, dt)
    assert metrics.asymmetry(s["left_time"], s["right_time"]) == pytest.approx(2 / 3, abs=0.02)
    assert metrics.asymmetry(s["left_length"], s["right_length"]) == pytest.approx(2 / 3, abs=0.02)


def test_a_flickering_contact_is_not_a_step_and_standing_still_has_no_length():
    left, right, feet, dt = _alternating_gait(0.3, 0.3, 0.6, 0.6)
    flicker = left.copy()
    down = np.flatnonzero(flicker > 0.5)
    flicker[down[0] + 2] = 0  # one step in the air, then down again
    flicker[down[0] + 3] = 1
    assert len(metrics.steps(flicker, right, feet, dt)["left_time"]) == len(
        metrics.steps(left, right, feet, dt)["left_time"])
    still = np.repeat(feet[:1], len(feet), 0)
    s = metrics.steps(left, right, still, dt)
    assert s["left_time"] and not s["left_length"]
    assert metrics.asymmetry([], [1.0]) is None
