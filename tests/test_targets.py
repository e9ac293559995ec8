import jax
import jax.numpy as jnp
import numpy as np

from anima.targets import DURING, START, SWEEP, TargetTable, advance, begin, triangle


def tab(mode, lo=0.0, hi=3.0, period=40.0, interval=8, c=1):
    return TargetTable(
        lo=np.full(c, lo, np.float32), hi=np.full(c, hi, np.float32),
        mode=np.full(c, mode, np.int32), period_steps=np.full(c, period, np.float32),
        interval_steps=np.full(c, interval, np.int32),
    )


def run(t, steps, batch=64, seed=0, current=None):
    key = jax.random.PRNGKey(seed)
    zeros = jnp.zeros((batch, t.size))
    current = zeros if current is None else current
    target, phase = begin(key, t, zeros, zeros, current, jnp.ones(batch, bool))
    out = [target]
    for step in range(1, steps + 1):
        key, sub = jax.random.split(key)
        target = advance(sub, t, target, phase, jnp.full(batch, step, jnp.int32))
        out.append(target)
    return np.stack([np.asarray(x) for x in out])  # [T+1, B, C]


def test_triangle():
    np.testing.assert_allclose(triangle(jnp.array([0.0, 0.25, 0.5, 0.75, 1.0])),
                               [0, 0.5, 1, 0.5, 0], atol=1e-6)


def test_random_at_episode_start_is_held_and_in_range():
    traj = run(tab(START), 30)
    assert (traj >= 0).all() and (traj <= 3).all()
    np.testing.assert_array_equal(traj, np.broadcast_to(traj[0], traj.shape))
    assert traj[0].std() > 0.5  # differs between simulations


def test_sweep_covers_the_whole_range_within_one_period():
    traj = run(tab(SWEEP, period=40.0), 40)[:, :, 0]
    assert traj.min(axis=0).max() < 0.08 and traj.max(axis=0).min() > 2.92
    assert (traj >= -1e-6).all() and (traj <= 3 + 1e-6).all()
    # continuous: one step moves at most range / (period / 2)
    assert np.abs(np.diff(traj, axis=0)).max() <= 3.0 / 20 + 1e-5


def test_random_during_episode_changes_only_at_interval_multiples():
    current = jnp.full((64, 1), 10.0)
    traj = run(tab(DURING, lo=-1.0, hi=1.0, interval=8), 40, current=current)[:, :, 0]
    assert (np.abs(traj[0] - 10.0) <= 1.0).all()  # the first is relative to the value now
    change = np.abs(np.diff(traj, axis=0)) > 0
    steps_changed = np.nonzero(change.any(axis=1))[0] + 1
    assert set(steps_changed) == {8, 16, 24, 32, 40}
    # offsets are relative: each jump is within [lo, hi]
    assert np.abs(np.diff(traj, axis=0)).max() <= 1.0 + 1e-6


def test_begin_only_renews_starting_rows():
    t = tab(START, c=3)
    key = jax.random.PRNGKey(3)
    old = jnp.full((4, 3), -7.0)
    starting = jnp.array([True, False, True, False])
    new, _ = begin(key, t, old, old, old, starting)
    new = np.asarray(new)
    assert (new[[1, 3]] == -7.0).all()
    assert ((new[[0, 2]] >= 0) & (new[[0, 2]] <= 3)).all()
