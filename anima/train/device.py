"""The device collector: the rollout as one jitted ``lax.scan`` over MJX.

With ``--backend mjx`` (or ``physics.backend: mjx``) an iteration is two jitted
calls and no host round trip per control step: this collector's scan of
policy act → :func:`anima.env.controls` → MJX step
(:class:`anima.physics.mjx.Physics`) → :func:`anima.env.measure` (labels,
targets, rewards, terminations) → bootstrap values → per-simulation resets →
:func:`anima.env.begin_episodes` (new targets, observations), then the
learner's update. The environment functions are those :class:`anima.env.Env`
runs; the scan body is its host loop in the same order. Differences from the
host collector: reset noise is drawn from JAX's PRNG (not numpy's), and the
physics is float32.

Every local device of JAX's default backend is used, data parallel
(:class:`Devices`): the characters are split evenly among the devices along
their batch axis (a one-axis mesh, ``sim``), each device steps its share, and
the learner's arrays are replicated, so the update's losses, and with them the
gradients, are means over every device's transitions. The compiler partitions
the jitted functions by those shardings (JAX's ``NamedSharding``); the code is
the one-device code, and the results differ from it only by the order of the
floating-point sums across devices (random draws do not depend on the layout).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from anima import env as env_lib
from anima import perturb
from anima.errors import UsageError
from anima.physics import mjx as mjx_lib
from anima.ppo.learner import Learner, Rollout, TrainingState
from anima.train.host import COLLECT_KEY
from anima.train.tally import EpisodeSums, step_sums

RESET_KEY = 0x5E7  # fold-in constant of the reset-noise stream


class Carry(NamedTuple):
    """The environment between control steps, on the device."""

    data: object             # batched mjx.Data
    env: env_lib.EnvState
    obs: jax.Array           # float32 [B, O] observations in hand
    key: jax.Array           # reset noise
    ep_return: jax.Array     # float32 [B] running episode return
    ep_length: jax.Array     # float32 [B]
    perturb: object = None   # perturb.DeviceState; None without perturbations (no leaves)


class StepResult(NamedTuple):
    """What one scanned control step hands the rollout (before its resets)."""

    reward: jax.Array        # float32 [B]
    terminated: jax.Array    # bool [B]
    truncated: jax.Array     # bool [B] time limit or divergence
    diverged: jax.Array      # bool [B]
    final_obs: jax.Array     # float32 [B, O] the observations before the resets
    out: env_lib.StepOut


class DeviceEnv:
    """The environment of one spec, ``nsim`` characters, as pure jittable functions
    over MJX: :meth:`init` and :meth:`step` (:class:`anima.env.Env`'s reset and step)."""

    def __init__(self, tables: env_lib.Tables, nsim: int, perturbations: perturb.Table | None = None,
                 mesh=None):
        """``perturbations``: pushes and randomization (:func:`anima.perturb.table`);
        ``mesh``: the devices the batch is split over (:class:`Devices`), if several."""
        self.tables = tables
        self.perturb = perturbations
        self.st = st = tables.static
        self.nsim = int(nsim)
        self.physics = mjx_lib.Physics(tables.model, st.layout, tables.substeps, mesh)
        lay = st.layout
        self._noise = tables.reset_noise
        self._dof_adr = jnp.asarray(lay.dof_qpos_adr)
        self._lo, self._hi = jnp.asarray(st.dof_lo), jnp.asarray(st.dof_hi)
        self._qpos0 = jnp.asarray(lay.qpos0, jnp.float32)
        self._qvel0 = jnp.broadcast_to(jnp.asarray(lay.qvel0, jnp.float32), (self.nsim, lay.nv))

    def _initial_qpos(self, key):
        """[B, nq] the initial state with uniform noise on the joint angles (as Env)."""
        qpos = jnp.broadcast_to(self._qpos0, (self.nsim, self._qpos0.size))
        if self._noise > 0:
            adr = self._dof_adr
            noise = jax.random.uniform(key, (self.nsim, adr.size), minval=-self._noise,
                                       maxval=self._noise)
            qpos = qpos.at[:, adr].set(jnp.clip(qpos[:, adr] + noise, self._lo, self._hi))
        return qpos

    def init(self, seed) -> Carry:
        """Every simulation at the start of an episode (Env.reset)."""
        key = jax.random.PRNGKey(seed)
        k_reset, k = jax.random.split(jax.random.fold_in(key, RESET_KEY))
        everyone = jnp.ones(self.nsim, bool)
        ps = params = None
        if self.perturb is not None:
            k_perturb = jax.random.fold_in(key, perturb.PERTURB_KEY)
            ps = perturb.device_begin(self.perturb, perturb.device_init(self.perturb, k_perturb,
                                                                        self.nsim), everyone)
            params = self.physics.scales(**ps.scales)
        data = self.physics.reset(self.physics.blank(self.nsim), everyone,
                                  self._initial_qpos(k), self._qvel0, params)
        es = env_lib.initial_state(self.st, key, self.nsim)
        es, obs = env_lib.begin_episodes(self.st, es, self.physics.raw(data), everyone)
        zeros = jnp.zeros(self.nsim, jnp.float32)
        return Carry(data, es, obs, k_reset, zeros, zeros, ps)

    def step(self, carry: Carry, action, lock=None) -> tuple[Carry, StepResult]:
        """One control step of every simulation (Env.step, same order); ``lock``: the
        locks' strength (a traced scalar; None: as built)."""
        st, phys = self.st, self.physics
        full, pd_target, strength = env_lib.controls(st, action)
        data, ps, params = carry.data, carry.perturb, None
        if ps is not None:
            params = phys.scales(**ps.scales)
            ps, data = perturb.device_push(self.perturb, ps, data)
        data, diverged = phys.step(data, pd_target, strength, params, lock)
        if ps is not None:
            ps = perturb.device_after(self.perturb, ps)
        raw = phys.raw(data)
        es, out = env_lib.measure(st, carry.env, raw, full)
        terminated = out.terminated & ~diverged
        truncated = out.truncated | diverged
        final_obs = env_lib.observe(st, es, raw)
        key, k = jax.random.split(carry.key)
        done = terminated | truncated
        if ps is not None:  # new scales before the reset computes the new episodes' state
            ps = perturb.device_begin(self.perturb, ps, done)
            params = phys.scales(**ps.scales)
        data = phys.reset(data, done, self._initial_qpos(k), self._qvel0, params)
        es, obs = env_lib.begin_episodes(st, es, phys.raw(data), done)
        reward = jnp.where(diverged, 0.0, out.reward).astype(jnp.float32)
        carry = carry._replace(data=data, env=es, obs=obs, key=key, perturb=ps)
        return carry, StepResult(reward, terminated, truncated, diverged, final_obs, out)


def collect(denv: DeviceEnv, learner: Learner, unroll: int, state: TrainingState,
            carry: Carry, lock=None) -> tuple[Carry, Rollout, EpisodeSums]:
    """``unroll`` control steps of every character under the current policy, one
    scan (traceable: :class:`DeviceCollector` jits it); ``lock``: the locks' strength
    (a scalar; None: as built)."""
    k_collect = jax.random.fold_in(state.key, COLLECT_KEY)

    def body(c: Carry, t):
        obs = c.obs
        action, logp = learner.act(state.params, state.normalizer, obs, k_collect, t)
        c, r = denv.step(c, action, lock)
        boot = jnp.where(r.truncated, learner.value(state.params, state.normalizer, r.final_obs), 0.0)
        sums, ep_return, ep_length = step_sums(
            c.ep_return, c.ep_length, r.reward, r.terminated, r.truncated, r.diverged,
            terms=r.out.terms, r_norm=r.out.r_norm, errors=r.out.errors)
        c = c._replace(ep_return=ep_return, ep_length=ep_length)
        f32 = lambda x: x.astype(jnp.float32)  # noqa: E731
        row = (obs, action, logp, r.reward, f32(r.terminated), f32(r.truncated), f32(r.diverged),
               boot)
        return c, (row, sums)

    carry, (rows, sums) = jax.lax.scan(body, carry, jnp.arange(unroll))
    obs, action, logp, reward, terminated, truncated, diverged, boot = rows
    data = Rollout(obs=obs, last_obs=carry.obs, action=action, logp=logp, reward=reward,
                   terminated=terminated, truncated=truncated, diverged=diverged,
                   boot_value=boot)
    return carry, data, jax.tree.map(lambda x: x.sum(0), sums)


class Devices:
    """The local devices the collector uses and how its arrays lie on them: arrays
    with a batch axis of the ``nsim`` characters split along it, evenly, and every
    other array (the learner's, the random keys, the sums) replicated."""

    AXIS = "sim"

    def __init__(self, nsim: int, devices=None):
        devices = list(devices if devices is not None else jax.local_devices())
        if nsim % len(devices):
            raise UsageError(f"training.envs: {nsim} characters do not split evenly over the "
                             f"{len(devices)} {devices[0].platform} devices; give a multiple "
                             f"of {len(devices)}")
        self.nsim, self.count = nsim, len(devices)
        self.mesh = Mesh(np.asarray(devices), (self.AXIS,))
        self.replicated = NamedSharding(self.mesh, PartitionSpec())

    def split(self, tree):
        """Shardings for ``tree`` (arrays or shapes): split along the first axis where it
        is the characters' batch, replicated elsewhere."""
        by_sim = NamedSharding(self.mesh, PartitionSpec(self.AXIS))
        return jax.tree.map(lambda x: by_sim if x.shape[:1] == (self.nsim,) else self.replicated, tree)

    def rollout(self) -> Rollout:
        """The shardings of a :class:`Rollout`: time-major, so split along axis 1, but
        ``last_obs`` [B, O] along axis 0."""
        by_time = NamedSharding(self.mesh, PartitionSpec(None, self.AXIS))
        by_sim = NamedSharding(self.mesh, PartitionSpec(self.AXIS))
        return Rollout(*[by_sim if f == "last_obs" else by_time for f in Rollout._fields])


class DeviceCollector:
    """``nsim`` characters of ``spec`` on MJX, collected on the device (or devices:
    :class:`Devices`)."""

    backend = "mjx"

    def __init__(self, spec, nsim: int, seed: int):
        why = mjx_lib.import_error()
        if why:
            raise UsageError(why)
        self.tables = env_lib.tables(spec)
        problems = mjx_lib.unsupported(self.tables.model)
        if problems:
            raise UsageError(problems[0])
        tab = perturb.table(spec.perturbations, spec.character_desc, self.tables.layout,
                            self.tables.ctrl_dt)
        self.devices = Devices(nsim)
        self.device_env = DeviceEnv(self.tables, nsim, tab,
                                    self.devices.mesh if self.devices.count > 1 else None)
        carry = jax.jit(self.device_env.init)(seed)  # traced once: its shapes give the layout
        self._carry_shardings = self.devices.split(carry)
        self.carry = jax.device_put(carry, self._carry_shardings)
        self.diverged_resets = 0
        self._collect = None

    @property
    def obs(self):
        return self.carry.obs

    def prepare(self, learner: Learner, unroll: int) -> None:
        """Collect for ``learner``, ``unroll`` control steps per iteration (jitted once)."""
        self._collect = jax.jit(functools.partial(collect, self.device_env, learner, unroll),
                                out_shardings=(self._carry_shardings, self.devices.rollout(),
                                               self.devices.replicated))

    def collect(self, state: TrainingState) -> tuple[Rollout, EpisodeSums]:
        """One iteration's rollout; ``state`` (the learner's) is replicated on the devices
        first (a no-op once it is: the update's outputs keep their inputs' layout)."""
        state = jax.device_put(state, self.devices.replicated)
        self.carry, data, sums = self._collect(state, self.carry, getattr(self, "_lock", None))
        jax.block_until_ready(data)
        self.diverged_resets += int(jax.device_get(sums.diverged))
        return data, sums

    def set_lock_strength(self, strength: float) -> None:
        """The locks' strength for the next iterations (``Physics.with_lock``, each step)."""
        self._lock = jnp.float32(min(max(float(strength), 0.0), 1.0))

    def get_state(self) -> dict:
        """The device carry (physics, environment, running episodes) as numpy arrays."""
        return {"device": mjx_lib.tree_arrays(self.carry), "diverged_resets": self.diverged_resets}

    def set_state(self, d: dict) -> None:
        try:
            self.carry = jax.device_put(mjx_lib.tree_from_arrays(self.carry, d["device"]),
                                        self._carry_shardings)
        except ValueError:
            raise UsageError("the checkpoint's environment state is not an MJX run's of this "
                             "spec; resume it with the backend it was trained with") from None
        self.diverged_resets = int(d["diverged_resets"])

    def close(self) -> None:
        self.carry = None
