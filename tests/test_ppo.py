"""PPO's pure functions on hand-computed examples: GAE, the clipped loss, the normalizer,
the settings' resolution."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from anima import spec as spec_lib
from anima.errors import UsageError
from anima.ppo import learner, losses, networks


def test_gae_bootstraps_truncation_and_zeroes_termination():
    gamma, lam = 0.9, 0.5
    # column 0: truncated at t=1 (final observation's value 7); column 1: fell at t=0
    reward = jnp.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0]])
    value = jnp.array([[0.5, 2.0], [1.0, 2.0], [1.5, 2.0]])
    next_value = jnp.array([[1.0, 9.0], [7.0, 2.0], [2.0, 4.0]])
    terminated = jnp.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    done = jnp.array([[0.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    adv, target = losses.gae(reward, value, next_value, terminated, done, gamma, lam)
    # column 0: δ2 = 3 + .9·2 − 1.5 = 3.3; δ1 = 2 + .9·7 − 1 = 7.3 (the episode ends: A1 = δ1);
    #           δ0 = 1 + .9·1 − .5 = 1.4, A0 = 1.4 + .45·7.3 = 4.685
    # column 1: δ2 = 1 + .9·4 − 2 = 2.6; δ1 = 1 + .9·2 − 2 = .8, A1 = .8 + .45·2.6 = 1.97;
    #           δ0 = 1 + 0 − 2 = −1 (terminal: the 9 is ignored), A0 = −1
    np.testing.assert_allclose(adv, [[4.685, -1.0], [7.3, 1.97], [3.3, 2.6]], rtol=1e-6)
    np.testing.assert_allclose(target, adv + value, rtol=1e-6)


def test_rollout_advantages_use_the_final_observation_value_and_mask_divergence():
    # one character, two steps; truncated at t=0: the next obs (value 100) is a new episode's
    z = jnp.zeros((2, 1))
    data = learner.Rollout(
        obs=None, last_obs=None, action=None, logp=None,
        reward=jnp.array([[1.0], [1.0]]), terminated=z,
        truncated=jnp.array([[1.0], [1.0]]), diverged=jnp.array([[0.0], [1.0]]),
        boot_value=jnp.array([[5.0], [0.0]]))
    values = jnp.array([[2.0], [100.0], [3.0]])
    value, adv, target, mask = learner.advantages(values, data, gamma=0.5, lam=1.0)
    np.testing.assert_allclose(adv[0, 0], 1.0 + 0.5 * 5.0 - 2.0)
    np.testing.assert_allclose(mask[:, 0], [1.0, 0.0])
    np.testing.assert_allclose(value[:, 0], [2.0, 100.0])


def _fake_nets():
    policy_apply = lambda p, o: (p["mean"] * jnp.ones((o.shape[0], 1)), p["log_std"])  # noqa: E731
    value_apply = lambda p, o: p["v"] * jnp.ones(o.shape[0])  # noqa: E731
    return policy_apply, value_apply


def test_clipped_loss_on_a_hand_example():
    policy_apply, value_apply = _fake_nets()
    s = -math.log(1.5)  # new log_std: the density at the mean grows 1.5×, so ratio = 1.5
    params = {"mean": jnp.array(0.0), "log_std": jnp.array([s]), "v": jnp.array(2.0)}
    old_logp = -0.5 * math.log(2 * math.pi)  # N(0; 0, 1)
    batch = losses.Batch(
        obs=jnp.zeros((3, 1)), action=jnp.zeros((3, 1)),
        logp=jnp.array([old_logp, old_logp, 0.0]), value=jnp.array([1.0, 1.0, 50.0]),
        advantage=jnp.array([1.0, -1.0, 1e3]), target=jnp.array([3.0, 3.0, -50.0]),
        mask=jnp.array([1.0, 1.0, 0.0]))  # the third row is masked out: no weight at all
    norm = networks.normalizer_init(1)
    loss_fn = lambda p: losses.ppo_loss(  # noqa: E731
        p, norm, batch, policy_apply=policy_apply, value_apply=value_apply, clip_epsilon=0.2,
        entropy_coef=0.01, value_coef=0.5, normalize_advantage=False)
    loss, m = loss_fn(params)
    # A=+1: max(−1.5, −1.2) = −1.2 (clipped); A=−1: max(1.5, 1.2) = 1.5 → mean 0.15
    np.testing.assert_allclose(m["policy_loss"], 0.15, rtol=1e-5)
    # value 2, old 1, target 3: unclipped (2−3)² = 1, clipped (1.2−3)² = 3.24 → ½·3.24
    np.testing.assert_allclose(m["value_loss"], 1.62, rtol=1e-5)
    entropy = s + 0.5 * (math.log(2 * math.pi) + 1)
    np.testing.assert_allclose(m["entropy"], entropy, rtol=1e-5)
    np.testing.assert_allclose(m["clipfrac"], 1.0)
    np.testing.assert_allclose(m["approx_kl"], 0.5 - math.log(1.5), rtol=1e-5)
    np.testing.assert_allclose(loss, 0.15 + 0.5 * 1.62 - 0.01 * entropy, rtol=1e-5)
    # the clipped row gives no gradient: d/ds of the A=−1 row's ratio e^{−s} is −1.5, halved;
    # the entropy bonus adds −0.01
    grads = jax.grad(lambda p: loss_fn(p)[0])(params)
    np.testing.assert_allclose(grads["log_std"], [-0.75 - 0.01], rtol=1e-5)


def test_unclipped_value_loss_follows_the_target_past_the_clip():
    policy_apply, value_apply = _fake_nets()
    params = {"mean": jnp.array(0.0), "log_std": jnp.array([0.0]), "v": jnp.array(2.0)}
    # value 2, acting value 1, target 3: past the clip (1.2), so clipped the loss is flat in v
    batch = losses.Batch(obs=jnp.zeros((1, 1)), action=jnp.zeros((1, 1)), logp=jnp.zeros(1),
                         value=jnp.array([1.0]), advantage=jnp.zeros(1),
                         target=jnp.array([3.0]), mask=jnp.ones(1))
    norm = networks.normalizer_init(1)

    def value_loss(p, clip_value):
        return losses.ppo_loss(p, norm, batch, policy_apply=policy_apply, value_apply=value_apply,
                               clip_epsilon=0.2, entropy_coef=0.0, normalize_advantage=False,
                               clip_value=clip_value)[1]["value_loss"]

    np.testing.assert_allclose(value_loss(params, False), 0.5, rtol=1e-6)  # ½ (2 − 3)²
    np.testing.assert_allclose(jax.grad(value_loss)(params, False)["v"], -1.0, rtol=1e-6)
    np.testing.assert_allclose(value_loss(params, True), 1.62, rtol=1e-6)  # ½ (1.2 − 3)²
    assert float(jax.grad(value_loss)(params, True)["v"]) == 0.0


def test_clip_value_is_a_training_setting():
    task = "realtime_info: [{label: CoMVelX, min: 0, max: 2}]\n"
    on, off = spec_lib.loads(task), spec_lib.loads(task + "training: {clip_value: false}\n")
    assert learner.resolve(on.training).clip_value is True
    assert learner.resolve(off.training).clip_value is False
    with pytest.raises(spec_lib.SpecError, match="training.clip_value"):
        spec_lib.loads(task + "training: {clip_value: 3}\n")


def test_gaussian_logp_matches_the_density():
    mean, log_std, a = jnp.array([0.5, -1.0]), jnp.array([0.0, math.log(2.0)]), jnp.array([1.0, 0.0])
    expected = sum(-0.5 * ((x - m) / math.exp(s)) ** 2 - s - 0.5 * math.log(2 * math.pi)
                   for x, m, s in zip([1.0, 0.0], [0.5, -1.0], [0.0, math.log(2.0)]))
    np.testing.assert_allclose(losses.gaussian_logp(mean, log_std, a), expected, rtol=1e-6)


def test_normalizer_running_statistics_equal_the_whole_batch():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, (500, 4)).astype(np.float32)
    norm = networks.normalizer_init(4)
    for chunk in np.split(x, [100, 350]):
        norm = networks.normalizer_update(norm, jnp.asarray(chunk))
    np.testing.assert_allclose(norm.mean, x.mean(0), rtol=1e-4)
    np.testing.assert_allclose(norm.var, x.var(0), rtol=1e-3)
    z = networks.normalize(norm, jnp.asarray(x))
    np.testing.assert_allclose(np.asarray(z).mean(0), 0.0, atol=1e-3)
    assert float(networks.normalize(norm, jnp.full(4, 1e6)).max()) == networks.OBS_CLIP


def test_explained_variance():
    y = jnp.array([1.0, 2.0, 3.0, 4.0])
    one = jnp.ones(4)
    assert float(losses.explained_variance(y, y, one)) == pytest.approx(1.0)
    assert float(losses.explained_variance(jnp.full(4, 2.5), y, one)) == pytest.approx(0.0)


# -- settings --------------------------------------------------------------------------

def _training(**kw):
    return spec_lib.Training(**kw)


def test_walker_preset_is_the_seeds_ml_agents_configuration():
    cfg = learner.resolve(_training(preset="walker"))
    assert (cfg.batch_size, cfg.buffer_size, cfg.epochs) == (2048, 20480, 3)
    assert (cfg.learning_rate, cfg.entropy_coef, cfg.clip_epsilon) == (3e-4, 0.005, 0.2)
    assert (cfg.gae_lambda, cfg.gamma, cfg.normalize) == (0.95, 0.995, True)
    assert cfg.hidden == (512, 512, 512) and cfg.steps == 30_000_000
    assert cfg.minibatches == 10


def test_spec_overrides_preset_and_flags_override_spec():
    cfg = learner.resolve(_training(preset="walker", envs=128, learning_rate=1e-4, hidden=[64]),
                          envs=64, seed=7)
    assert cfg.envs == 64 and cfg.seed == 7 and cfg.learning_rate == 1e-4 and cfg.hidden == (64,)
    assert cfg.buffer_size == 20480 and cfg.unroll == 320  # the buffer is kept, the unroll follows
    cfg = learner.resolve(_training(preset="fast", unroll=8, batch_size=64), envs=16)
    assert (cfg.unroll, cfg.buffer_size, cfg.minibatches) == (8, 128, 2)
    with pytest.raises(UsageError, match="batch_size"):
        learner.resolve(_training(preset="fast", batch_size=4096), envs=2)
