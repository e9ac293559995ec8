"""Locks that fade out: the partial hold on both backends, the schedule, the spec's
``lock_fade``, training (metrics, exact resume) and evaluation, play and render without
locks."""

import io
import json
import re
from pathlib import Path

import jax
import numpy as np
import pytest

from anima import characters, policy
from anima import spec as spec_lib
from anima import train
from anima.cli import main
from anima.evaluate import make_env, unlocked, without_locks_default
from anima.physics.cpu import CpuBackend
from anima.physics import mjx as mjx_lib
from anima.physics.model import LOCK_SOLIMP, build, lock_equalities, lock_solimp
from anima.train.fade import STRENGTH_KEY, Fade
from anima.train.tally import EpisodeSums

from _runs import deterministic, make_run, metrics_rows, train_as_a_fresh_process

WALKER = characters.get("walker")
ROOT = Path(__file__).parent.parent
SUB = 4  # substeps per control step
CHEST = WALKER.bodies.index("chest")

pytestmark = pytest.mark.usefixtures("mjx_compilation_cache")  # its MJX tests compile for minutes


def _limp(be, lay, seconds):
    """Step with zero torque (a limp character) for ``seconds``; the raw state after."""
    n, nd, nj = be.nsim, lay.dof_range.shape[0], lay.torque_limit.size
    for _ in range(int(round(seconds / (0.005 * SUB)))):
        assert not be.step(np.zeros((n, nd)), np.zeros((n, nj))).any()
    return be.raw()


def _chest_drift(locks, strength, seconds=1.0):
    """How far (m) the limp Walker's chest moves in ``seconds`` with ``locks`` at
    ``strength`` (None: never set)."""
    m, lay = build(WALKER, locks=locks)
    be = CpuBackend(m, lay, nsim=1, substeps=SUB, nthread=1)
    if strength is not None:
        be.set_lock_strength(strength)
    b = lay.body_ids[CHEST]
    x0 = be.raw().xpos[0, b].copy()
    return float(np.linalg.norm(_limp(be, lay, seconds).xpos[0, b] - x0))


# -- the partial hold (CPU backend) ------------------------------------------------

def test_lock_solimp_is_the_lock_as_built_at_one_and_blends_below():
    np.testing.assert_array_equal(lock_solimp(1.0), LOCK_SOLIMP)
    np.testing.assert_array_equal(lock_solimp(7.0), LOCK_SOLIMP)  # clipped
    half = lock_solimp(0.5)
    assert half[0] == pytest.approx(0.5 * LOCK_SOLIMP[1]) and half[1] == LOCK_SOLIMP[1]
    assert lock_solimp(0.0)[0] > 0  # MuJoCo's minimum impedance; the lock is also switched off


def test_strength_one_is_identical_to_a_lock_never_faded():
    locks = {"chest": ["rotation"], "head": ["rotation"], "left_foot": ["translation"]}
    m, lay = build(WALKER, locks=locks)
    a = CpuBackend(m, lay, nsim=2, substeps=SUB, nthread=1)
    b = CpuBackend(m, lay, nsim=2, substeps=SUB, nthread=1)
    b.set_lock_strength(0.3)
    b.set_lock_strength(1.0)  # back to full: exactly the built model
    rng = np.random.default_rng(0)
    lo, hi = lay.dof_range[:, 0], lay.dof_range[:, 1]
    for _ in range(50):
        t, s = rng.uniform(lo, hi, (2, lo.size)), rng.uniform(0, 1, (2, lay.torque_limit.size))
        a.step(t, s)
        b.step(t, s)
    np.testing.assert_array_equal(a.raw().qpos, b.raw().qpos)
    np.testing.assert_array_equal(a.get_state(), b.get_state())


def test_a_translation_lock_holds_at_one_partly_at_half_and_not_at_zero():
    locks = {"chest": ["translation"]}
    full, half, none = (_chest_drift(locks, s) for s in (1.0, 0.5, 0.0))
    free = _chest_drift({}, None)
    # measured: about 1e-5 m at 1, 1.1e-3 m at 0.5, 0.43 m at 0 (a limp fall)
    assert full < 1e-4
    assert 10 * full < half < free / 10
    assert none == pytest.approx(free, rel=1e-6, abs=1e-9)  # moves like an unlocked body


def test_a_rotation_lock_weakens_with_strength():
    m, lay = build(WALKER, locks={"pelvis": ["rotation", "translation"]})
    b = lay.body_ids[0]
    out = {}
    for s in (1.0, 0.5, 0.1, 0.0):
        be = CpuBackend(m, lay, nsim=1, substeps=SUB, nthread=1)
        be.set_lock_strength(s)
        q0 = be.raw().xquat[0, b].copy()
        q = _limp(be, lay, 1.0).xquat[0, b]
        out[s] = np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q, q0))))))
    # measured: 1e-4°, 0.07°, 14°, 47°
    assert out[1.0] < 0.01 < out[0.5] < 1.0 < out[0.1] < out[0.0]


def test_strength_zero_survives_resets_and_the_state_carries_it():
    m, lay = build(WALKER, locks={"chest": ["translation"]})
    eqs = lock_equalities(lay)
    assert eqs.size == 1
    be = CpuBackend(m, lay, nsim=2, substeps=SUB, nthread=1)
    be.set_lock_strength(0.0)
    be.reset([0], lay.qpos0[None], lay.qvel0[None])
    assert (be.batch.bind("eq_active")[:, eqs] == 0).all()  # off across resets
    state = be.get_state()
    fresh = CpuBackend(m, lay, nsim=2, substeps=SUB, nthread=1)
    fresh.set_state(state)
    assert (fresh.batch.bind("eq_active")[:, eqs] == 0).all()  # part of the integration state
    be.set_lock_strength(1.0)
    assert (be.batch.bind("eq_active")[:, eqs] == 1).all()


def test_the_host_collector_sets_the_strength_on_its_backend():
    from anima.train.host import HostCollector

    spec = spec_lib.from_dict({**TINY, "training": {"preset": "fast"}})
    col = HostCollector(spec, 2, 0)
    eqs = lock_equalities(col.env.backend.layout)
    col.set_lock_strength(0.0)
    assert col.env.backend.lock_strength == 0.0
    assert (col.env.backend.batch.bind("eq_active")[:, eqs] == 0).all()
    col.close()


@pytest.mark.slow
@pytest.mark.skipif(mjx_lib.import_error() is not None, reason="MJX is not installed")
def test_the_mjx_backend_holds_partly_as_the_cpu_backend():
    from anima.physics.mjx import MjxBackend

    m, lay = build(WALKER, locks={"chest": ["translation"]})
    be = MjxBackend(m, lay, nsim=1, substeps=SUB)
    b = lay.body_ids[CHEST]
    drift = {}
    for s in (1.0, 0.5, 0.0):
        be.reset([0], lay.qpos0[None], lay.qvel0[None])
        be.set_lock_strength(s)
        x0 = be.raw().xpos[0, b].copy()
        drift[s] = float(np.linalg.norm(_limp(be, lay, 1.0).xpos[0, b] - x0))
    cpu = {s: _chest_drift({"chest": ["translation"]}, s) for s in (0.5, 0.0)}
    # measured (float32): 4e-5 m at 1, 1.1e-3 m at 0.5, 0.47 m at 0
    assert drift[1.0] < 2e-4
    assert drift[0.5] == pytest.approx(cpu[0.5], rel=0.2)
    assert drift[0.0] > 0.3 and cpu[0.0] > 0.3


# -- the schedule -----------------------------------------------------------------

def _fade(text, last_start=10_000, terms=("CoMVelXError",)):
    spec = spec_lib.loads(FADING_BASE + text + "\n", base_dir=ROOT / "presets")
    return Fade(spec.lock_fade, last_start, terms)


FADING_BASE = (ROOT / "presets" / "biped-balanced.yaml").read_text()


def _sums(satisfied, samples=100.0):
    z = np.zeros(())
    return EpisodeSums(z, z, z, np.asarray(samples), np.zeros(1), np.asarray([satisfied]),
                       np.zeros(1), z)


def test_a_fade_by_steps_is_linear_from_start_to_end():
    f = _fade("lock_fade: {start: 1000, end: 3000}")
    assert [f.strength(s) for s in (0, 1000, 1500, 2000, 2500, 3000, 9000)] == \
        [1.0, 1.0, 0.75, 0.5, 0.25, 0.0, 0.0]
    assert f.note() is None


def test_a_fade_past_the_runs_last_iteration_ends_there():
    f = _fade("lock_fade: {start: 1000, end: 30000}", last_start=5000)
    assert f.strength(1000) == 1.0 and f.strength(3000) == 0.5 and f.strength(5000) == 0.0
    assert "5,000" in f.note()


def test_a_triggered_fade_begins_after_the_iteration_that_satisfies_the_term():
    f = _fade("lock_fade: {start: 1000, end: 9000, over: 2000, "
              "when: {term: CoMVelXError, satisfied: 0.6}}")
    assert f.strength(5000) == 1.0  # not triggered: full until its deadline
    assert not f.observe(500, _sums(90))  # before start: not counted
    assert not f.observe(2000, _sums(59))  # 59% < 60%
    assert f.observe(3000, _sums(60))  # begins at step 3000
    assert not f.observe(4000, _sums(100))  # once
    assert f.began == 3000
    assert [f.strength(s) for s in (3000, 4000, 5000, 6000)] == [1.0, 0.5, 0.0, 0.0]
    restored = _fade("lock_fade: {start: 1000, end: 9000, over: 2000, "
                     "when: {term: CoMVelXError, satisfied: 0.6}}")
    restored.load(f.state())
    assert restored.began == 3000 and restored.strength(4000) == 0.5


def test_a_triggered_fade_that_never_triggers_still_ends_by_end():
    f = _fade("lock_fade: {end: 9000, over: 2000, when: {term: CoMVelXError, satisfied: 0.9}}")
    assert [f.strength(s) for s in (6999, 7000, 8000, 9000)] == [1.0, 1.0, 0.5, 0.0]


# -- the spec ---------------------------------------------------------------------

@pytest.mark.parametrize("text, line", [
    ("lock_fade: {start: 100, end: 50}", "lock_fade.end: must be greater than start (got 50 <= 100)"),
    ("lock_fade: {end: 1000, over: 10}", "lock_fade.over: is only for a fade with when"),
    ("lock_fade: {end: 1000, when: {term: CoMVelXError, satisfied: 0.5}}",
     "lock_fade.over: required with when"),
    ("lock_fade: {end: 1000, over: 100, when: {term: CoMVelXErr, satisfied: 0.5}}",
     "lock_fade.when.term: unknown reward term 'CoMVelXErr' (did you mean 'CoMVelXError'?)"),
    ("lock_fade: {end: 1000, over: 100, when: {term: CoMVelXError, satisfied: 0}}",
     "lock_fade.when.satisfied: must be"),
    ("lock_fade: {end: 1000, over: 2000, when: {term: CoMVelXError, satisfied: 0.5}}",
     "lock_fade.over: must be <= end - start (1000)"),
    ("lock_fade: {end: 0}", "lock_fade.end: "),
    ("lock_fade: {end: 100, stop: 3}", "lock_fade.stop: unknown key"),
    ("lock_fade: {start: 10}", "lock_fade.end: required key missing"),
])
def test_lock_fade_mistakes_are_one_line_naming_the_field(text, line):
    with pytest.raises(spec_lib.SpecError) as err:
        spec_lib.loads(FADING_BASE + text + "\n", base_dir=ROOT / "presets")
    assert str(err.value).startswith(line) and "\n" not in str(err.value)


def test_fading_without_locks_is_an_error():
    text = FADING_BASE.replace("locks:", "# locks:") + "lock_fade: {end: 1000}\n"
    with pytest.raises(spec_lib.SpecError) as err:
        spec_lib.loads(text, base_dir=ROOT / "presets")
    assert str(err.value) == ("lock_fade: there are no locks to fade (add a locks section, "
                              "or remove lock_fade)")


def test_the_fading_preset_checks_round_trips_and_ends_within_its_steps(capsys):
    path = ROOT / "presets" / "biped-balanced-fading.yaml"
    spec = spec_lib.load(path)
    assert spec.lock_fade is not None and spec.locks
    assert spec_lib.loads(spec_lib.dump(spec), base_dir=path.parent) == spec
    assert not [w for w in spec.warnings if w.startswith("lock_fade")]
    plain = spec_lib.load(ROOT / "presets" / "biped-balanced.yaml")
    assert spec.model_copy(update={"lock_fade": None, "training": plain.training}) == plain
    assert main(["check", str(path)]) == 0
    assert "lock fade: strength 1 -> 0" in capsys.readouterr().out
    assert main(["check", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["lock_fade"]["end"] == spec.lock_fade.end


def test_a_fade_ending_after_the_training_steps_is_a_warning():
    spec = spec_lib.loads(FADING_BASE + "lock_fade: {end: 3000000}\n", base_dir=ROOT / "presets")
    assert any(w.startswith("lock_fade: end 3,000,000 is after the run's 2,000,000 training steps")
               for w in spec.warnings)


# -- evaluation without locks -------------------------------------------------------

def test_eval_without_locks_builds_a_model_without_lock_equalities():
    plain = spec_lib.load(ROOT / "presets" / "biped-balanced.yaml")
    fading = spec_lib.load(ROOT / "presets" / "biped-balanced-fading.yaml")
    pol = policy.init(plain, (8,))
    locked = make_env(pol, 1)
    assert locked.backend.model.neq > 0 and not without_locks_default(plain)
    free = make_env(pol, 1, without_locks=True)
    assert free.backend.model.neq == 0 and free.layout.equality_ids == {}
    faded = policy.init(fading, (8,))
    assert without_locks_default(fading)
    assert make_env(faded, 1).backend.model.neq == 0  # faded: no locks by default
    assert make_env(faded, 1, without_locks=False).backend.model.neq > 0
    assert unlocked(plain, True).locks == {} and unlocked(plain, True).lock_fade is None
    for env in (locked, free):
        env.close()


@pytest.mark.parametrize("command", [["eval"], ["play"], ["render", "--out", "x.png"]])
def test_eval_play_and_render_take_without_locks_or_with_locks_not_both(command, capsys):
    from anima.cli import build_parser

    parse = build_parser().parse_args
    name, *rest = command
    assert parse([name, "run", *rest]).without_locks is None  # the run decides
    assert parse([name, "run", *rest, "--without-locks"]).without_locks is True
    assert parse([name, "run", *rest, "--with-locks"]).without_locks is False
    assert main([name, "run", *rest, "--with-locks", "--without-locks"]) == 2
    assert "not allowed with" in capsys.readouterr().err


# The pelvis held in place by a translation lock; its height is printed every second.
HELD_PELVIS = """
character: walker
initial_pose: stand
realtime_info:
  - {label: PelvisHeight, min: 0.5, max: 1.2}
locks: {pelvis: [translation]}
termination: {head_below: null, ground_contact: false, max_seconds: 10}
"""


def test_play_without_locks_lets_the_held_pelvis_fall(tmp_path):
    from anima.play import play

    pol = policy.load(make_run(tmp_path / "run", HELD_PELVIS, scramble=True))

    def pelvis_height_after_two_seconds(without_locks):
        out = io.StringIO()
        play(pol, 2.0, out=out, realtime=False, without_locks=without_locks)
        return float(re.findall(r"current\s+([-\d.]+)", out.getvalue())[-1])

    held = pelvis_height_after_two_seconds(False)
    assert abs(held - 1.0) < 0.02  # the standing pelvis's height, kept by the lock
    assert pelvis_height_after_two_seconds(True) < held - 0.3  # the untrained policy collapses


# -- training ---------------------------------------------------------------------

LOCKED = {b: ["rotation", "translation"] for b in (
    "pelvis", "spine", "chest", "head", "left_thigh", "left_shin", "left_foot",
    "right_thigh", "right_shin", "right_foot")}
TINY = {
    "character": "walker",
    "realtime_positions": [
        {"label": "LeftHand", "min": [0.1, 0.1, 0.9], "max": [0.5, 0.5, 1.5],
         "error_reward": {"tol_min": 0.0, "tol_max": 0.6, "priority": 0.5}}],
    "locks": LOCKED,
    "lock_fade": {"start": 64, "end": 192},
    "termination": {"head_below": None, "ground_contact": False, "max_seconds": 2.0},
    "training": {"preset": "fast", "envs": 8, "unroll": 8, "batch_size": 32,
                 "hidden": [16, 16], "epochs": 2},
}


@pytest.mark.slow
def test_a_fading_run_ends_unlocked_and_resumes_exactly(tmp_path):
    spec = spec_lib.from_dict(TINY)
    quiet = dict(report_steps=64, checkpoint_steps=10_000, progress=lambda line: None)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    train.train(spec, whole, steps=256, **quiet)
    rows = metrics_rows(whole)
    # iterations of 64 decisions starting at 0, 64, 128, 192: strengths 1, 1, 0.5, 0
    assert [r["step"] for r in rows] == [64, 128, 192, 256]
    assert [r[STRENGTH_KEY] for r in rows] == [1.0, 1.0, 0.5, 0.0]
    first = train.train(spec, cut, steps=256, stop_at=128, **quiet)
    assert first["stopped"] and first["step"] == 128
    second = train.train(spec, cut, resume=True, **quiet)
    assert second["step"] == 256
    a = jax.tree.leaves(policy.load(whole).params)
    b = jax.tree.leaves(policy.load(cut).params)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert [deterministic(r) for r in metrics_rows(cut)] == [deterministic(r) for r in rows]
    # the fade acts on the physics: until it begins the run is the unfaded one's, then not
    held = tmp_path / "held"
    train.train(spec.model_copy(update={"lock_fade": None}), held, steps=256, **quiet)
    plain = [deterministic(r) for r in metrics_rows(held)]
    faded = [{k: v for k, v in deterministic(r).items() if not k.startswith("Locks/")}
             for r in rows]
    assert faded[:2] == plain[:2] and faded[2:] != plain[2:]


@pytest.mark.slow
@pytest.mark.skipif(mjx_lib.import_error() is not None, reason="MJX is not installed")
def test_a_fading_run_on_mjx_fades_and_resumes_exactly(tmp_path):
    spec = spec_lib.from_dict(TINY)
    quiet = dict(backend="mjx", report_steps=64, checkpoint_steps=10_000,
                 progress=lambda line: None)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    train_as_a_fresh_process(spec, whole, steps=256, **quiet)
    rows = metrics_rows(whole)
    assert [r[STRENGTH_KEY] for r in rows] == [1.0, 1.0, 0.5, 0.0]
    train_as_a_fresh_process(spec, cut, steps=256, stop_at=128, **quiet)
    train_as_a_fresh_process(spec, cut, resume=True, **quiet)
    for x, y in zip(jax.tree.leaves(policy.load(whole).params),
                    jax.tree.leaves(policy.load(cut).params), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert [deterministic(r) for r in metrics_rows(cut)] == [deterministic(r) for r in rows]
