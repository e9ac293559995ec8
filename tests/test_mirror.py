"""Mirror symmetry: the mirrors are right (a wrong one lets the mirror loss vanish on an
asymmetric policy), the spec option is checked, and the learner uses it."""

from __future__ import annotations

import numpy as np
import pytest

from anima import env as env_lib
from anima import labels, mirror, spec as spec_lib, symmetry
from anima.ppo import losses
from anima.ppo.learner import Config, Learner, Rollout

from _scripts import ROOT

CHARACTERS = ("walker", "humanoid", "quadruped")


def _spec(character="walker", **extra):
    doc = {"character": character, "mirror": True,
           "realtime_info": [{"label": "CoMVelX", "min": 0.0, "max": 2.0},
                             {"label": "CoMVelY", "min": -1.0, "max": 1.0}],
           "termination": {"head_below": None, "ground_contact": False}}
    return spec_lib.from_dict({**doc, **extra})


def _symmetries(character):
    pairs = list(_spec(character).character_desc.limb_pairs)
    half = {p: ("S" if i % 2 else "A") for i, p in enumerate(pairs)}
    return [{}, half]


# -- the mirrors are involutions -------------------------------------------------------

@pytest.mark.parametrize("character", CHARACTERS)
def test_mirroring_twice_is_the_identity(character):
    for sym in _symmetries(character):
        spec = _spec(character, symmetry=sym)
        obs = mirror.observations_of(spec)
        act = mirror.actions(spec.character_desc, symmetry.layout(spec.character_desc, spec.symmetry))
        assert obs.is_involution() and act.is_involution()
        x = np.random.default_rng(0).normal(size=(5, obs.index.size))
        np.testing.assert_array_equal(obs(obs(x)), x)
        assert not np.allclose(obs(x), x)  # and it is not the identity itself
        a = np.random.default_rng(1).normal(size=(5, act.index.size))
        np.testing.assert_array_equal(act(act(a)), a)


def test_antisymmetric_pairs_mirror_their_reduced_slots_negated():
    """An A pair's right side is −mirror·left, so the mirror of its left slot is its own
    negation; an S pair's left slot mirrors to itself."""
    char = _spec().character_desc
    lay = symmetry.layout(char, {"arms": "A", "thighs": "S"})
    act = mirror.actions(char, lay)
    left_arm = [i for i, n in enumerate(lay.names) if n.startswith(char.limb_pairs["arms"][0])]
    left_thigh = [i for i, n in enumerate(lay.names) if n.startswith(char.limb_pairs["thighs"][0])]
    assert left_arm and left_thigh
    for i in left_arm:
        assert act.index[i] == i and (act.sign[i] == -1 or n_strength(lay, i))
    for i in left_thigh:
        assert act.index[i] == i and act.sign[i] == 1


def n_strength(lay, i):
    return lay.names[i].endswith("_strength")


def test_twin_labels_name_each_other():
    for lab in labels.REGISTRY.values():
        if lab.mirror not in (None, "even", "odd"):
            twin = labels.get(lab.mirror)
            assert twin.mirror == lab.name and twin.kind == lab.kind, lab.name


# -- the mirror of a simulated state ---------------------------------------------------

def _mirrored_state(char, lay, cm, qpos, qvel):
    """The mirror image of (qpos, qvel) [B, ...] through the x-z plane."""
    qpos, qvel = qpos.copy(), qvel.copy()
    out_p, out_v = qpos.copy(), qvel.copy()
    r, v = lay.root_qpos_adr, lay.root_qvel_adr
    out_p[:, r:r + 3] = qpos[:, r:r + 3] * [1, -1, 1]
    out_p[:, r + 3:r + 7] = qpos[:, r + 3:r + 7] * [1, -1, 1, -1]  # R -> M R M
    out_v[:, v:v + 3] = qvel[:, v:v + 3] * [1, -1, 1]
    out_v[:, v + 3:v + 6] = qvel[:, v + 3:v + 6] * [-1, 1, -1]  # local angular: a pseudovector
    for i in range(char.n_dof):
        t = cm.dof[i]
        out_p[:, lay.dof_qpos_adr[t]] = cm.dof_sign[i] * qpos[:, lay.dof_qpos_adr[i]]
        out_v[:, lay.dof_qvel_adr[t]] = cm.dof_sign[i] * qvel[:, lay.dof_qvel_adr[i]]
    return out_p, out_v


def _worst_mirror_gap(character, action_mirror=None, steps=5):
    """Simulations in random states and their mirror images, stepped with random actions
    and their mirrors: the largest gap between the mirror of one's observations and the
    other's, over ``steps`` control steps (``action_mirror`` replaces the true one)."""
    spec = _spec(character, symmetry=_symmetries(character)[1])
    env = env_lib.Env(spec, nsim=8, seed=0)
    char, lay = spec.character_desc, env.layout
    cm = mirror.of_character(char)
    m_obs = mirror.observations_of(spec)
    m_act = action_mirror or mirror.actions(char, env.static.actions)
    rng = np.random.default_rng(0)
    half = env.nsim // 2
    # targets: an even label held equal, an odd one held opposite
    vy = rng.uniform(-1, 1, half)
    env.hold_targets({"CoMVelX": np.tile(rng.uniform(0, 2, half), 2),
                      "CoMVelY": np.concatenate([vy, -vy])})
    env.reset()
    qpos = np.repeat(lay.qpos0[None], half, 0)
    qpos[:, lay.dof_qpos_adr] += rng.uniform(-0.3, 0.3, (half, char.n_dof))
    qpos[:, lay.dof_qpos_adr] = np.clip(qpos[:, lay.dof_qpos_adr], *lay.dof_range.T)
    qpos[:, lay.root_qpos_adr + 1] += rng.uniform(-0.5, 0.5, half)
    yaw = rng.uniform(-np.pi, np.pi, half)
    qpos[:, lay.root_qpos_adr + 3:lay.root_qpos_adr + 7] = np.stack(
        [np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)
    qvel = np.zeros((half, lay.nv))
    qvel[:, lay.root_qvel_adr:lay.root_qvel_adr + 6] = rng.normal(0, 0.5, (half, 6))
    qvel[:, lay.dof_qvel_adr] = rng.normal(0, 1.0, (half, char.n_dof))
    mp, mv = _mirrored_state(char, lay, cm, qpos, qvel)
    env.backend.reset(np.arange(env.nsim), np.concatenate([qpos, mp]), np.concatenate([qvel, mv]))
    obs = np.asarray(env._observe(env.state, env.backend.raw()))
    worst = float(np.abs(m_obs(obs[:half]) - obs[half:]).max())
    for _ in range(steps):
        a = rng.uniform(-1, 1, (half, env.action_dim)).astype(np.float32)
        obs, _, term, trunc, _ = env.step(np.concatenate([a, m_act(a)]))
        assert not (term | trunc).any()
        worst = max(worst, float(np.abs(m_obs(obs[:half]) - obs[half:]).max()))
    return worst


@pytest.mark.parametrize("character", CHARACTERS)
def test_the_mirror_of_a_state_stepped_with_the_mirrored_action_is_the_mirror_of_the_next(character):
    worst = _worst_mirror_gap(character)
    print(f"{character}: worst mirror gap over 5 steps {worst:.2e}")
    assert worst < 1e-4  # float32 observations of float64 physics


def test_one_wrong_sign_in_the_action_mirror_breaks_it():
    """The stepped-state check is sharp: one DoF's mirror sign flipped shows at once."""
    spec = _spec(symmetry=_symmetries("walker")[1])
    true = mirror.actions(spec.character_desc, symmetry.layout(spec.character_desc, spec.symmetry))
    sign = true.sign.copy()
    sign[0] *= -1
    assert _worst_mirror_gap("walker", mirror.SignedPermutation(true.index, sign), steps=2) > 1e-2


# -- the spec option -----------------------------------------------------------------

REWARD = {"rewards": [{"label": "CoMVelX", "objective": "maximize", "tol_min": 1, "tol_max": 2,
                       "priority": 0.5}]}


@pytest.mark.parametrize("doc, message", [
    ({"mirror": {"augment": False}}, "mirror.augment: is false and loss is 0, so nothing mirrors"),
    ({"mirror": {"loss": -1}}, "mirror.loss:"),
    ({"mirror": {"agument": True}}, "mirror.agument: unknown key (did you mean 'augment'?)"),
    ({"mirror": True, "realtime_positions": [{"label": "LeftHand", "min": [0, 0, 0], "max": [1, 1, 1]}]},
     "realtime_positions[0].label: mirror: LeftHand mirrors to RightHand, which must be in realtime_positions too"),
])
def test_spec_mistakes_are_one_line(doc, message):
    with pytest.raises(spec_lib.SpecError) as err:
        spec_lib.from_dict({"character": "walker", **REWARD, **doc})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_mirror_true_means_augmentation():
    spec = _spec(mirror=True)
    assert spec.mirror.augment and spec.mirror.loss == 0
    assert _spec(mirror=False).mirror is None
    assert _spec(mirror=None).mirror is None


def test_a_plugin_label_without_a_mirror_rule_is_refused(tmp_path):
    (tmp_path / "lab.py").write_text(
        "from anima.labels import label\n"
        "@label()\n"
        "def TestMirrorlessLabel(f):\n"
        "    return f.com[:, 1]\n")
    with pytest.raises(spec_lib.SpecError, match="does not declare how it mirrors"):
        spec_lib.from_dict({"plugins": ["lab.py"], "mirror": True,
                            "realtime_info": [{"label": "TestMirrorlessLabel", "min": 0, "max": 1}]},
                           base_dir=tmp_path)


# -- the learner -------------------------------------------------------------------------

def _rollout(obs_dim, act_dim, t=8, b=4, seed=0):
    rng = np.random.default_rng(seed)
    f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    z = np.zeros((t, b), np.float32)
    return Rollout(obs=f(t, b, obs_dim), last_obs=f(b, obs_dim), action=f(t, b, act_dim),
                   logp=f(t, b), reward=f(t, b), terminated=z, truncated=z, diverged=z,
                   boot_value=z)


def _mirror_of(o, a, **kw):
    rng = np.random.default_rng(3)
    oi, ai = rng.permutation(o).astype(np.int32), rng.permutation(a).astype(np.int32)
    return losses.Mirror(obs_index=oi, obs_sign=np.ones(o, np.float32),
                         act_index=ai, act_sign=np.ones(a, np.float32), **kw)


def test_mirror_loss_falls_as_the_learner_trains_on_it():
    o, a = 6, 3
    cfg = Config(steps=10_000, envs=4, seed=0, hidden=(16,), learning_rate=3e-3, entropy_coef=0,
                 clip_epsilon=0.2, gae_lambda=0.95, gamma=0.99, batch_size=16, unroll=8, epochs=4,
                 normalize=False)
    m = _mirror_of(o, a, loss_weight=10.0)
    learner = Learner(cfg, o, a, mirror=m)
    state = learner.init(0)
    state = state._replace(params={**state.params, "policy": jax_tree_scale(state.params["policy"], 30.0)})
    first = last = None
    for i in range(30):
        state, metrics = learner.update(state, _rollout(o, a, seed=i), np.float32(3e-3))
        first = float(metrics["mirror_loss"]) if first is None else first
        last = float(metrics["mirror_loss"])
    assert last < 0.5 * first


def jax_tree_scale(tree, k):
    import jax

    return jax.tree.map(lambda x: x * k, tree)


def test_augmentation_doubles_the_batch_with_its_mirror_image():
    o, a = 5, 2
    m = _mirror_of(o, a, augment=True)
    rng = np.random.default_rng(0)
    n = 7
    batch = losses.Batch(*(rng.normal(size=s).astype(np.float32) for s in
                           [(n, o), (n, a), (n,), (n,), (n,), (n,), (n,)]))
    both = losses.mirrored(batch, m)
    assert both.obs.shape == (2 * n, o)
    np.testing.assert_array_equal(both.obs[n:], m.obs(batch.obs))
    np.testing.assert_array_equal(both.action[n:], m.action(batch.action))
    for field in ("logp", "value", "advantage", "target", "mask"):
        np.testing.assert_array_equal(getattr(both, field)[n:], getattr(batch, field))


# -- training ----------------------------------------------------------------------------

def _mirror_gap(pol, spec, obs):
    """Mean squared gap between the policy mean on mirrored observations and the mirror
    of its mean, per action slot."""
    from anima.ppo import networks

    m = mirror.for_learner(spec.model_copy(update={"mirror": spec_lib.models.Mirror()}))
    mean = lambda o: np.asarray(pol.policy_apply(pol.params, networks.normalize(pol.normalizer, o))[0])  # noqa: E731
    return float(np.mean((mean(m.obs(obs)) - m.action(mean(obs))) ** 2))


@pytest.mark.slow
def test_training_with_the_mirror_makes_the_policy_mirror_symmetric(tmp_path):
    """The same short velocity run trained with and without ``mirror: true``: the
    mirrored run's policy answers mirrored states with mirrored actions far more closely."""
    from anima import policy as policy_lib
    from anima.train import train

    base = spec_lib.load(ROOT / "presets" / "velocity-run.yaml")
    env = env_lib.Env(base, nsim=32, seed=1)
    obs = [env.reset()]
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs.append(env.step(rng.uniform(-1, 1, (env.nsim, env.action_dim)).astype(np.float32))[0])
    obs = np.concatenate(obs)
    gaps = {}
    for name, on in (("free", None), ("mirror", spec_lib.models.Mirror())):
        spec = base.model_copy(update={"mirror": on})
        train(spec, tmp_path / name, steps=40_960, progress=lambda line: None)
        pol = policy_lib.load(tmp_path / name)
        gaps[name] = _mirror_gap(pol, spec, obs)
    print(f"mirror gap after 40,960 decisions: {gaps}")
    assert gaps["mirror"] < 0.5 * gaps["free"]
