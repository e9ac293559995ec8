"""Pushes and randomization (the spec's ``perturbations`` section, ``anima eval --push``):
the spec's rules, the draws through the backend seam, seeded and resumable, pushes
that move the body, eval's robustness measure, a training run with them."""

import json
from pathlib import Path

import jax
import numpy as np
import pytest

from anima import perturb, policy
from anima import spec as spec_lib
from anima import train
from anima.cli import main
from anima.env import Env, hold_pose_action
from anima.evaluate import evaluate
from anima.physics import mjx as mjx_lib

ROOT = Path(__file__).parent.parent
STAND = {
    "character": "walker",
    "rewards": [{"label": "HeadHeightRelFeet", "objective": "maximize", "tol_min": 0.0,
                 "tol_max": 2.0, "priority": 0.5}],
    "termination": {"head_below": None, "ground_contact": False, "max_seconds": 10.0},
}
RANDOMIZE = {"mass": [0.8, 1.2], "friction": [0.5, 1.5], "motor_strength": [0.6, 0.9]}


def _spec(perturbations, base=STAND):
    return spec_lib.from_dict({**base, "perturbations": perturbations})


def _env(perturbations, nsim=4, seed=3, base=STAND):
    spec = _spec(perturbations, base)
    return Env(spec, nsim=nsim, seed=seed, nthread=1, perturbations=spec.perturbations)


def _hold(env):
    return np.tile(hold_pose_action(env.static), (env.nsim, 1))


# -- the spec -------------------------------------------------------------------------

@pytest.mark.parametrize("perturbations, path, rule", [
    ({"push": {"force": [400, 100]}}, "perturbations.push.force[1]", "must be >= min"),
    ({"push": {"force": -5}}, "perturbations.push.force", "must be >= 0"),
    ({"push": {}}, "perturbations.push.force", "required key missing"),
    ({"push": {"force": 100, "duration": 0}}, "perturbations.push.duration", "must be > 0"),
    ({"push": {"force": 100, "interval": [1, 2, 3]}}, "perturbations.push.interval",
     "must be a number or a range [min, max]"),
    ({"push": {"force": 100, "bodies": ["pelvs"]}}, "perturbations.push.bodies[0]",
     "unknown body 'pelvs' (did you mean 'pelvis'?)"),
    ({"push": {"force": 100, "bodies": ["tail"]}}, "perturbations.push.bodies[0]",
     "the walker's bodies: pelvis, spine"),
    ({"push": {"force": 100, "bodies": []}}, "perturbations.push.bodies",
     "must list at least one body"),
    ({"push": {"force": "strong"}}, "perturbations.push.force", "must be a number or a range"),
    ({"randomize": {"mass": [0, 1]}}, "perturbations.randomize.mass[0]", "must be > 0"),
    ({"randomize": {"frction": [0.5, 1]}}, "perturbations.randomize.frction",
     "unknown key (did you mean 'friction'?)"),
    ({"shove": {}}, "perturbations.shove", "unknown key"),
])
def test_a_broken_rule_is_one_line_naming_the_field(perturbations, path, rule):
    with pytest.raises(spec_lib.SpecError) as err:
        _spec(perturbations)
    assert err.value.path == path
    assert rule in err.value.rule
    assert "\n" not in str(err.value)


def test_check_refuses_a_bad_section_in_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "spec.yaml"
    path.write_text(spec_lib.dump(spec_lib.from_dict(STAND))
                    + "perturbations: {push: {force: [100, 400], bodies: [tail]}}\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "perturbations.push.bodies[0]: unknown body 'tail'" in err


def test_defaults_root_body_and_round_trip():
    spec = _spec({"push": {"force": 300}, "randomize": {"friction": [0.7, 1.3]}})
    push = spec.perturbations.push
    assert push.bodies == ("pelvis",) and push.force == (300.0, 300.0)
    assert push.duration == (0.1, 0.1) and push.interval == (2.0, 4.0)
    assert spec.perturbations.randomize.mass is None
    assert spec_lib.to_dict(spec)["perturbations"] == {
        "push": {"force": [300.0, 300.0]}, "randomize": {"friction": [0.7, 1.3]}}
    assert spec_lib.loads(spec_lib.dump(spec)) == spec
    assert not spec_lib.from_dict(STAND).perturbations.active
    assert "perturbations" not in spec_lib.to_dict(spec_lib.from_dict(STAND))


def test_lint_warns_of_pushes_that_never_come_or_do_nothing():
    warnings = _spec({"push": {"force": 0, "interval": 12, "duration": 0.2}}).warnings
    assert any("no episode is ever pushed" in w for w in warnings)
    assert any("force is 0 N" in w for w in warnings)
    assert any("motor_strength" in w for w in _spec({"randomize": {"motor_strength": [1, 1.5]}}).warnings)
    assert not _spec({"push": {"force": [100, 400]}}).warnings


def test_the_preset_with_pushes_checks():
    spec = spec_lib.load(ROOT / "presets" / "velocity-run-pushed.yaml")
    base = spec_lib.load(ROOT / "presets" / "velocity-run.yaml")
    assert spec.perturbations.push is not None
    assert spec.model_copy(update={"perturbations": base.perturbations}) == base  # nothing else
    assert not spec.warnings


# -- randomization through the seam ---------------------------------------------------

def _drawn(env):
    """Each simulation's (character masses / nominal, friction / nominal, torque limit /
    nominal) as the CPU backend's per-simulation models hold them."""
    lay, m0 = env.layout, env.model
    ids, act = lay.body_ids, lay.actuator_ids
    out = []
    for sim in range(env.nsim):
        m = env.backend.batch.get_model(sim)
        out.append((m.body_mass[ids] / m0.body_mass[ids],
                    m.geom_friction[:, 0] / m0.geom_friction[:, 0],
                    env.backend._forcerange[sim, act, 1] / lay.torque_limit[lay.dof_joint]))
    return out


def test_randomization_draws_each_simulation_within_the_ranges_and_again_at_reset():
    env = _env({"randomize": RANDOMIZE})
    env.reset()
    env.step(_hold(env))  # the torque limits reach the forcerange at a step
    first = _drawn(env)
    for mass, friction, motor in first:
        assert np.all((mass >= 0.8) & (mass <= 1.2)) and np.ptp(mass) > 0.05  # one per body
        assert np.allclose(friction, friction[0]) and 0.5 <= friction[0] <= 1.5  # one per sim
        assert np.all((motor >= 0.6 - 1e-9) & (motor <= 0.9 + 1e-9))
    assert len({round(f[0], 9) for _, f, _ in first}) == env.nsim  # each its own
    sim = env.backend.batch.get_model(0)
    # inertia follows the mass, and so do the derived subtree masses (set_const)
    ids = env.layout.body_ids
    np.testing.assert_allclose(sim.body_inertia[ids] / env.model.body_inertia[ids],
                               np.repeat(first[0][0][:, None], 3, 1))
    root = env.layout.body_ids[env.static.root]
    assert sim.body_subtreemass[root] == pytest.approx(sim.body_mass[env.layout.body_ids].sum())
    env.reset()
    env.step(_hold(env))
    again = _drawn(env)
    assert not np.allclose(again[0][1], first[0][1])  # new episodes draw anew
    # the same seed draws the same
    twin = _env({"randomize": RANDOMIZE})
    twin.reset()
    twin.step(_hold(twin))
    for a, b in zip(_drawn(twin), first):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def test_a_heavier_character_weighs_more_on_the_ground():
    """Masses scaled 1.5: standing still, the ground carries 1.5 times the weight (the
    constraint force on the root's vertical DoF)."""
    lift = []
    for scale in (1.5, 1.0):
        env = _env({"randomize": {"mass": scale}}, nsim=1)
        env.reset()
        for _ in range(40):
            env.step(_hold(env))
        z = env.layout.root_qvel_adr + 2
        lift.append(env.backend.batch.get_data(0).qfrc_constraint[z])
    weight = env.layout.total_mass * 9.81
    assert lift[1] == pytest.approx(weight, rel=0.02)
    assert lift[0] == pytest.approx(1.5 * weight, rel=0.02)


def test_perturbations_resume_exactly_from_get_state():
    pert = {"push": {"force": [200, 400], "duration": [0.05, 0.15], "interval": [0.2, 0.5],
                     "bodies": ["pelvis", "chest"]}, "randomize": RANDOMIZE}
    spec = _spec({**pert}, {**STAND, "termination": {"head_below": None, "ground_contact": False,
                                                     "max_seconds": 1.0}})
    env = Env(spec, nsim=4, seed=5, nthread=1, perturbations=spec.perturbations)
    env.reset()
    act = _hold(env)
    for _ in range(30):
        env.step(act)
    state = env.get_state()
    after = [env.step(act)[0] for _ in range(60)]  # episodes end (1 s) and redraw within
    fresh = Env(spec, nsim=4, seed=99, nthread=1, perturbations=spec.perturbations)
    fresh.reset()
    fresh.set_state(state)
    again = [fresh.step(act)[0] for _ in range(60)]
    np.testing.assert_array_equal(np.stack(after), np.stack(again))
    assert fresh.perturber.pushes == env.perturber.pushes > 0
    for a, b in zip(_drawn(env), _drawn(fresh)):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


# -- pushes ---------------------------------------------------------------------------

def test_a_push_moves_the_pelvis_in_its_direction():
    """500 N for 0.1 s on the pelvis at 0.5 s, against a twin pushed with 0 N (the same
    draws otherwise): the centre of mass gains about the impulse over the mass, along
    the push."""
    push = {"force": 500, "duration": 0.1, "interval": 0.5}
    pushed, twin = _env({"push": push}, nsim=2), _env({"push": {**push, "force": 0}}, nsim=2)
    for env in (pushed, twin):
        env.reset()
    lay = pushed.layout
    direction = None
    for k in range(24):  # 0.6 s: the push is held over steps 20-23 (0.5 - 0.6 s)
        for env in (pushed, twin):
            env.step(_hold(env))
        if pushed.perturber.left.max() > 0 and direction is None:
            direction = pushed.perturber.force / 500.0
    assert direction is not None and pushed.perturber.pushes == 2
    np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0)
    assert np.all(direction[:, 2] == 0)  # horizontal
    assert pushed.perturber.left.max() == 0  # removed after its 4 steps
    vel = lambda env: env.backend.raw(copy=True).sensordata[:, lay.com_vel_adr:lay.com_vel_adr + 3]  # noqa: E731
    dv = vel(pushed) - vel(twin)
    expected = 500 * 0.1 / lay.total_mass
    along = (dv * direction).sum(1)
    across = np.linalg.norm(dv[:, :2] - along[:, None] * direction[:, :2], axis=1)
    assert np.all(along > 0.6 * expected), (along, expected)
    assert np.all(across < 0.3 * along), (across, along)
    # the pelvis itself moves along the push, relative to the twin
    root = lay.body_ids[pushed.static.root]
    shift = pushed.backend.raw().xpos[:, root, :2] - twin.backend.raw().xpos[:, root, :2]
    assert np.all((shift * direction[:, :2]).sum(1) > 0.005)


def test_pushes_land_on_the_chosen_bodies_at_the_intervals():
    env = _env({"push": {"force": [100, 200], "duration": 0.05, "interval": [0.25, 0.25],
                         "bodies": ["chest", "head"]}}, nsim=8)
    env.reset()
    allowed = {int(env.layout.body_ids[env.static.names.index(b)]) for b in ("chest", "head")}
    seen = set()
    for k in range(40):  # 1 s: pushes start at 0.25, 0.5, 0.75 s (steps 11, 21, 31)
        env.step(_hold(env))
        xfrc = env.backend.batch.xfrc_applied
        on = np.flatnonzero(np.abs(xfrc).sum(axis=(0, 2)))
        seen |= set(on.tolist())
        active = np.abs(xfrc[..., :3]).sum(-1).max(-1) > 0
        # each push is held over two steps (0.05 s), k and k + 1: seen here after the first
        assert active.all() if k in (10, 20, 30) else not active.any(), k
    assert seen == allowed or seen < allowed
    assert env.perturber.pushes == 3 * 8
    assert np.all((np.linalg.norm(env.perturber.force, axis=1) == 0))


# -- eval --push ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def shipped():
    path = ROOT / "presets" / "velocity-run"
    if not (path / "checkpoints").is_dir():
        pytest.skip("no shipped velocity-run policy")
    return policy.load(path)


@pytest.mark.slow
def test_eval_push_zero_is_plain_eval_and_a_huge_push_fells_it(shipped):
    kw = dict(episodes=4, seconds=5.0, seed=1)
    plain = evaluate(shipped, **kw)
    zero = evaluate(shipped, push=0.0, **kw)
    for key in ("episodes", "fall_rate", "mean_episode_seconds", "tracking", "rewards"):
        assert zero[key] == plain[key], key
    assert {k: v for k, v in zero["push"].items() if k != "pushes"} == {
        "force": 0.0, "duration": 0.1, "interval": 2.0, "body": "pelvis"}
    assert zero["push"]["pushes"] >= 4  # at 2 s in every episode at least
    huge = evaluate(shipped, push=6000.0, **kw)
    assert huge["fall_rate"] > plain["fall_rate"] and huge["fall_rate"] >= 0.5
    again = evaluate(shipped, push=6000.0, **kw)
    assert again["fall_rate"] == huge["fall_rate"]  # deterministic with the seed


def test_eval_refuses_a_negative_push_in_one_line(capsys):
    assert main(["eval", str(ROOT / "presets" / "velocity-run"), "--push", "-100"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--push" in err[0] and ">= 0" in err[0]


# -- training -------------------------------------------------------------------------

TINY = {**STAND, "termination": {"head_below": 0.6, "ground_contact": False, "max_seconds": 1.0},
        "perturbations": {"push": {"force": [100, 300], "duration": [0.05, 0.1],
                                   "interval": [0.2, 0.4]}, "randomize": RANDOMIZE},
        "training": {"preset": "fast", "envs": 8, "unroll": 8, "batch_size": 32,
                     "hidden": [16, 16], "epochs": 2}}


@pytest.mark.slow
def test_a_tiny_training_run_with_perturbations_resumes_exactly(tmp_path):
    spec = spec_lib.from_dict(TINY)
    quiet = dict(report_steps=64, checkpoint_steps=10_000, progress=lambda line: None)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    out = train.train(spec, whole, steps=256, **quiet)
    assert out["step"] == 256
    assert spec_lib.load(whole / "spec.yaml") == spec
    train.train(spec, cut, steps=256, stop_at=128, **quiet)
    train.train(spec, cut, resume=True, **quiet)
    for a, b in zip(jax.tree.leaves(policy.load(whole).params),
                    jax.tree.leaves(policy.load(cut).params), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    rows = [json.loads(line) for line in (cut / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["step"] == 256


# -- MJX --------------------------------------------------------------------------------

@pytest.mark.slow  # MJX compiles the device step for minutes on a CPU
@pytest.mark.skipif(mjx_lib.import_error() is not None, reason=str(mjx_lib.import_error()))
def test_device_env_pushes_and_randomizes_in_its_scan():
    """The device collector's step (as it runs in the scan): the draws land within the
    ranges, a push moves the standing character's centre of mass along it (it stands
    nearly still otherwise), and the force leaves xfrc_applied when its time is up."""
    from anima import env as env_lib
    from anima.train.device import DeviceEnv

    spec = _spec({"push": {"force": 500, "duration": 0.1, "interval": 0.25},
                  "randomize": {"mass": [0.9, 1.1], "motor_strength": [0.8, 1.0]}})
    tables = env_lib.tables(spec)
    lay = tables.layout
    tab = perturb.table(spec.perturbations, spec.character_desc, lay, tables.ctrl_dt)
    denv = DeviceEnv(tables, 2, tab)
    act = jax.numpy.asarray(np.tile(hold_pose_action(tables.static), (2, 1)))
    step = jax.jit(denv.step)
    carry = jax.jit(denv.init)(0)
    mass = np.asarray(carry.perturb.scales["mass"])[:, lay.body_ids]
    motor = np.asarray(carry.perturb.scales["motor"])
    assert np.all((mass >= 0.9) & (mass <= 1.1)) and np.ptp(mass) > 0
    assert np.all((motor >= 0.8) & (motor <= 1.0)) and np.ptp(motor) > 0
    vel = lambda c: np.asarray(c.data.sensordata)[:, lay.com_vel_adr:lay.com_vel_adr + 2]  # noqa: E731
    for _ in range(10):
        carry, _ = step(carry, act)
    before = vel(carry)
    carry, _ = step(carry, act)  # step 11 (0.25 s): the push begins, held 4 steps
    force = np.asarray(carry.perturb.force)[:, :2]
    np.testing.assert_allclose(np.linalg.norm(force, axis=1), 500.0, rtol=1e-5)
    assert np.abs(np.asarray(carry.data.xfrc_applied)).sum() > 0
    for _ in range(4):  # steps 12-15: the force is gone from step 15 on
        carry, _ = step(carry, act)
    assert np.all(np.asarray(carry.data.xfrc_applied) == 0)
    dv = vel(carry) - before
    along = (dv * force / 500.0).sum(1)
    assert np.all(along > 0.5 * 500 * 0.1 / lay.total_mass), along
    assert np.all(np.abs(before).max(1) < 0.2)  # standing still before the push
