"""The batched environment: B characters of one spec, stepped together.

A physics backend (:mod:`anima.physics`) steps the simulations and exposes raw
state arrays; everything above it (label values, observations, targets,
rewards, terminations) is pure jax.numpy over those arrays: :func:`measure`,
:func:`observe` and :func:`begin_episodes`, closing over the spec's
:class:`Tables` (built from the spec alone, :func:`tables`). :class:`Env` runs
them jitted in one host loop per control step; the device collector
(:mod:`anima.train.device`) runs the same functions inside one jitted scan
over MJX. The host loop::

    action --expand symmetry, map to PD targets--> backend.step --raw arrays-->
    frame -> targets advance -> rewards, terminations, observations
    -> reset the finished simulations -> new episodes' targets and observations

Episodes end on a fall (terminated), at ``termination.max_seconds``
(truncated), or when a simulation diverges (reset, counted, flagged in
``info["diverged"]`` and never to be trained on). Observations returned for a
finished simulation are those of its new episode; the last ones of a
truncated episode, which a learner bootstraps from, are in
``info["final_obs"]`` (Gymnasium's same-step autoreset). Observations are
computed once per step: after the resets, for every row at once.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

import mujoco

from anima import labels as labels_lib
from anima import observations, perturb, rewards, symmetry, targets
from anima.labels import Frame
from anima.physics.cpu import CpuBackend
from anima.physics.model import Layout, build


class EnvState(NamedTuple):
    """What the environment carries between control steps (jax arrays)."""

    key: jax.Array          # PRNG key
    t: jax.Array            # int32 [B] control steps since the episode started
    target: jax.Array       # float32 [B, C] real-time targets, by channel
    phase: jax.Array        # float32 [B, C] sweep phases
    action: jax.Array       # float32 [B, NA] the last full action applied
    prev_action: jax.Array  # float32 [B, NA] the one before it
    hold: jax.Array         # bool [B, C] channels whose target is held (e.g. by a slider)
    held: jax.Array         # float32 [B, C] the held values


class StepOut(NamedTuple):
    """What a control step measured, before any reset (jax arrays)."""

    reward: jax.Array        # float32 [B]
    terminated: jax.Array    # bool [B] fell
    truncated: jax.Array     # bool [B] reached the episode length
    terms: jax.Array         # float32 [B, T] each reward term
    r_norm: jax.Array        # float32 [B, T] each term's normalized value
    errors: jax.Array        # float32 [B, I] |target - current| of each real-time item
    values: jax.Array        # float32 [B, C] current values of the real-time channels
    target: jax.Array        # float32 [B, C] their targets
    recorded: jax.Array      # float32 [B, R] the labels tables(record=...) asked for


@dataclasses.dataclass(frozen=True)
class Static:
    """Constants the jitted code closes over (numpy)."""

    layout: Layout
    names: tuple[str, ...]
    roles: tuple[tuple[str, str], ...]
    root: int
    dof_lo: np.ndarray
    dof_hi: np.ndarray
    n_dof: int
    actions: symmetry.ActionLayout
    targets: targets.TargetTable
    scalar_labels: tuple[str, ...]
    position_labels: tuple[str, ...]
    horizontal: np.ndarray      # bool [P]
    terms: tuple                # RewardTerm
    term_table: dict
    max_steps: int
    head_below: float | None
    forbidden: np.ndarray       # bool [NB] bodies whose ground contact ends an episode
    record: tuple[str, ...] = ()  # extra registry labels measured each step (eval metrics)


def observation_size(spec) -> int:
    """obs_dim of a spec, without building the physics."""
    char = spec.character_desc
    return observations.size(len(char.bodies), len(spec.realtime_info), len(spec.realtime_positions))


def observation_names(spec) -> list[str]:
    return observations.names(spec.character_desc.bodies,
                              [i.label for i in spec.realtime_info],
                              [p.label for p in spec.realtime_positions])


def make_frame(raw, st: Static, action, prev_action) -> Frame:
    """Gather the character's part of the backend's raw arrays into a Frame."""
    lay = st.layout
    ids = lay.body_ids
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    xpos = f32(raw.xpos)[:, ids]
    cvel = f32(raw.cvel)[:, ids]
    com = f32(raw.subtree_com)[:, ids[st.root]]
    ang, lin = cvel[..., :3], cvel[..., 3:]
    # cvel is the spatial velocity at the tree's centre of mass; move it to each origin
    linvel = lin + jnp.cross(ang, xpos - com[:, None, :])
    sensors = f32(raw.sensordata)
    return Frame(
        xpos=xpos,
        xquat=f32(raw.xquat)[:, ids],
        xipos=f32(raw.xipos)[:, ids],
        linvel=linvel,
        angvel=ang,
        com=com,
        com_vel=sensors[:, lay.com_vel_adr:lay.com_vel_adr + 3],
        contact=(sensors[:, lay.contact_adr] > 0).astype(jnp.float32),
        q=f32(raw.qpos)[:, lay.dof_qpos_adr],
        qd=f32(raw.qvel)[:, lay.dof_qvel_adr],
        torque=f32(raw.actuator_force)[:, lay.actuator_ids],
        action=action,
        prev_action=prev_action,
        names=st.names,
        roles=st.roles,
    )


def _channels(st: Static, frame: Frame):
    """Current values of the real-time items: scalars [B, S], positions [B, P, 3], channels [B, C]."""
    b = frame.xpos.shape[0]
    scal = [labels_lib.read(n, frame) for n in st.scalar_labels]
    pos = [labels_lib.read(n, frame) for n in st.position_labels]
    scalars = jnp.stack(scal, -1) if scal else jnp.zeros((b, 0))
    positions = jnp.stack(pos, 1) if pos else jnp.zeros((b, 0, 3))
    return scalars, positions, jnp.concatenate([scalars, positions.reshape(b, -1)], -1)


def _errors(st: Static, scalars, positions, target):
    """|target − current| per real-time item, [B, I]; vertical zeroed for horizontal_only."""
    b = scalars.shape[0]
    s = scalars.shape[1]
    err_s = jnp.abs(target[:, :s] - scalars)
    delta = target[:, s:].reshape(b, -1, 3) - positions
    delta = delta * jnp.where(st.horizontal[:, None], jnp.array([1.0, 1.0, 0.0]), 1.0)
    return jnp.concatenate([err_s, jnp.linalg.norm(delta, axis=-1)], -1)


def _observe(st: Static, frame, scalars, positions, target):
    b = frame.xpos.shape[0]
    s = scalars.shape[1]
    return observations.observe(frame, st.root, scalars, target[:, :s],
                                positions, target[:, s:].reshape(b, -1, 3))


def _held(state: EnvState, target):
    return jnp.where(state.hold, state.held, target)


def controls(st: Static, action):
    """Policy actions [B, A] -> full actions [B, NA], PD targets [B, ND] (rad), strengths [B, J].

    Written with array methods only, so it runs on numpy (the CPU backend's
    host loop) and on jax arrays (jitted, for a device backend) alike.
    """
    full = st.actions.expand(action.clip(-1.0, 1.0))
    unit = 0.5 * (full + 1.0)
    target = st.dof_lo + unit[:, :st.n_dof] * (st.dof_hi - st.dof_lo)
    return full, target, unit[:, st.n_dof:]


def fell(st: Static, frame: Frame):
    """bool [B]: the spec's termination rules end the episode as a fall (the head below
    ``head_below``, a forbidden ground contact)."""
    fallen = jnp.zeros(frame.xpos.shape[0], bool)
    if st.head_below is not None:
        fallen |= labels_lib.read("HeadHeightRelFeet", frame) < st.head_below
    return fallen | ((frame.contact * st.forbidden).sum(-1) > 0)


def measure(st: Static, state: EnvState, raw, full_action):
    """Everything a control step measures after the physics but the observations:
    labels, targets, reward terms, terminations. Returns (state, StepOut)."""
    frame = make_frame(raw, st, full_action, state.action)
    key, k_adv = jax.random.split(state.key)
    t = state.t + 1
    target = _held(state, targets.advance(k_adv, st.targets, state.target, state.phase, t))
    scalars, positions, chan = _channels(st, frame)
    errors = _errors(st, scalars, positions, target)
    # reward terms: manual ones read their label, auto ones their item's error
    manual = [labels_lib.read(term.label, frame) for term in st.terms if not term.auto]
    b = frame.xpos.shape[0]
    values = jnp.concatenate(
        [jnp.stack(manual, -1) if manual else jnp.zeros((b, 0)), errors], -1)
    terms, r_norm = rewards.evaluate_terms(values, st.term_table)
    fallen = fell(st, frame)
    truncated = (t >= st.max_steps) & ~fallen
    rec = [jnp.reshape(labels_lib.read_record(n, frame), (b, -1)) for n in st.record]
    recorded = jnp.concatenate(rec, -1) if rec else jnp.zeros((b, 0))
    new = state._replace(key=key, t=t, target=target, action=full_action, prev_action=state.action)
    return new, StepOut(terms.sum(-1), fallen, truncated, terms, r_norm, errors, chan, target,
                        recorded)


def observe(st: Static, state: EnvState, raw):
    """Observations of the current state, float32 [B, O]."""
    frame = make_frame(raw, st, state.action, state.prev_action)
    scalars, positions, _ = _channels(st, frame)
    return _observe(st, frame, scalars, positions, state.target)


def begin_episodes(st: Static, state: EnvState, raw, starting):
    """New episodes for the ``starting`` rows (targets drawn); observations of every row."""
    zeros = jnp.zeros_like(state.action)
    action = jnp.where(starting[:, None], zeros, state.action)
    prev_action = jnp.where(starting[:, None], zeros, state.prev_action)
    frame = make_frame(raw, st, action, prev_action)
    key, k_begin = jax.random.split(state.key)
    scalars, positions, chan = _channels(st, frame)
    target, phase = targets.begin(k_begin, st.targets, state.target, state.phase, chan, starting)
    target = _held(state, target)
    state = state._replace(key=key, t=jnp.where(starting, 0, state.t), target=target,
                           phase=phase, action=action, prev_action=prev_action)
    return state, _observe(st, frame, scalars, positions, target)


@dataclasses.dataclass(frozen=True)
class Tables:
    """An environment of a spec apart from its simulations: the compiled model and
    the constants, built from the spec alone (:func:`tables`)."""

    model: mujoco.MjModel
    static: Static
    substeps: int           # physics steps per control step
    ctrl_dt: float          # s per control step
    reset_noise: float      # rad, the uniform noise on the joint angles at a reset
    record_names: tuple[str, ...]  # columns of StepOut.recorded

    @property
    def layout(self) -> Layout:
        return self.static.layout

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.static.terms)

    @property
    def item_labels(self) -> tuple[str, ...]:
        return self.static.scalar_labels + self.static.position_labels

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.static.scalar_labels + tuple(
            f"{p}.{c}" for p in self.static.position_labels for c in "xyz")

    @property
    def obs_dim(self) -> int:
        st = self.static
        return observations.size(len(st.names), len(st.scalar_labels), len(st.position_labels))

    @property
    def action_dim(self) -> int:
        return self.static.actions.dim


def tables(spec, record: tuple[str, ...] = ()) -> Tables:
    """The model and constants of ``spec``'s environment. ``record``: registry labels
    (or ``contact:<body>`` records, see :func:`anima.labels.read_record`) measured after
    every step into ``StepOut.recorded`` (a position label gives three columns,
    ``Label.x`` / ``.y`` / ``.z``), for metrics beyond the rewards."""
    char = spec.character_desc
    contacts = {labels_lib.contact_record(b) for b in char.bodies}
    unknown = [n for n in record if n not in labels_lib.REGISTRY and n not in contacts]
    if unknown:
        raise KeyError(f"unknown labels to record: {', '.join(unknown)}")
    model, lay = build(char, scene=spec.scene.type, scene_options=spec.scene.options,
                       pose_deg=spec.initial_pose, locks=spec.locks, sim_dt=spec.physics.sim_dt)
    ctrl_dt = spec.physics.ctrl_dt
    record_names = tuple(
        n2 for n in record for n2 in
        ((f"{n}.{c}" for c in "xyz") if labels_lib.record_kind(n) == "position" else (n,)))
    return Tables(model=model, static=_static(spec, lay, ctrl_dt, tuple(record)),
                  substeps=int(round(ctrl_dt / spec.physics.sim_dt)), ctrl_dt=ctrl_dt,
                  reset_noise=float(np.deg2rad(spec.physics.reset_noise_deg)),
                  record_names=record_names)


def _static(spec, lay: Layout, ctrl_dt: float, record: tuple[str, ...]) -> Static:
    char = spec.character_desc
    terms = spec.reward_terms()  # manual terms first, then one auto term per item, in order
    allowed = set(spec.termination.allowed_contacts)
    return Static(
        layout=lay,
        names=char.bodies,
        roles=tuple(sorted(char.roles.items())),
        root=char.bodies.index(char.root),
        dof_lo=lay.dof_range[:, 0].astype(np.float32),
        dof_hi=lay.dof_range[:, 1].astype(np.float32),
        n_dof=char.n_dof,
        actions=symmetry.layout(char, spec.symmetry),
        targets=targets.table(spec, ctrl_dt),
        scalar_labels=tuple(i.label for i in spec.realtime_info),
        position_labels=tuple(p.label for p in spec.realtime_positions),
        horizontal=np.array([p.horizontal_only for p in spec.realtime_positions], bool),
        terms=terms,
        term_table=rewards.term_table(terms),
        max_steps=int(round(spec.termination.max_seconds / ctrl_dt)),
        head_below=spec.termination.head_below,
        forbidden=np.array([spec.termination.ground_contact and b not in allowed
                            for b in char.bodies], np.float32),
        record=record,
    )


def hold_pose_action(st: Static) -> np.ndarray:
    """The policy action [A] whose PD targets are the initial pose, at full strength."""
    lay = st.layout
    unit = (lay.qpos0[lay.dof_qpos_adr] - st.dof_lo) / (st.dof_hi - st.dof_lo)
    full = np.concatenate([2.0 * unit - 1.0, np.ones(lay.torque_limit.size)])
    return st.actions.reduce(full.astype(np.float32))


def initial_state(st: Static, key, nsim: int) -> EnvState:
    """The state of ``nsim`` simulations before their first episode begins."""
    c, na = st.targets.size, st.actions.full_dim
    return EnvState(key=key, t=jnp.zeros(nsim, jnp.int32),
                    target=jnp.zeros((nsim, c)), phase=jnp.zeros((nsim, c)),
                    action=jnp.zeros((nsim, na)), prev_action=jnp.zeros((nsim, na)),
                    hold=jnp.zeros((nsim, c), bool), held=jnp.zeros((nsim, c)))


class Env:
    """``nsim`` simulations of ``spec`` on a physics backend, stepped from the host."""

    def __init__(self, spec, nsim: int = 64, seed: int = 0, nthread: int = 0,
                 record: tuple[str, ...] = (), backend: str = "cpu", perturbations=None):
        """``record``: labels measured after every step into ``info["recorded"]``
        (columns :attr:`record_names`, see :func:`tables`). ``backend``: "cpu"
        (mujoco.batch, ``nthread`` threads) or "mjx" (:mod:`anima.physics.mjx`).
        ``perturbations``: pushes and randomization (a spec's ``perturbations``
        section, :mod:`anima.perturb`); None, the default, runs the nominal model
        (training passes the spec's own, ``anima eval --push`` its pushes)."""
        self.spec = spec
        self.nsim = nsim
        self.tables = t = tables(spec, tuple(record))
        self.model, self.layout, self.static = t.model, t.layout, t.static
        self.substeps, self.ctrl_dt = t.substeps, t.ctrl_dt
        self.record_names, self.term_names = t.record_names, t.term_names
        self.item_labels, self.channel_names = t.item_labels, t.channel_names
        self.obs_dim, self.action_dim = t.obs_dim, t.action_dim
        self.full_action_dim = t.static.actions.full_dim
        self.backend = _backend(backend, t, nsim, nthread)
        self.diverged_resets = 0
        self.physics_seconds = 0.0  # time spent in backend.step, for the benchmarks
        self._rng = np.random.default_rng(seed)
        self._seed = seed
        tab = perturb.table(perturbations, spec.character_desc, self.layout, self.ctrl_dt)
        self.perturber = None if tab is None else perturb.HostPerturber(tab, nsim, seed)
        self._measure = jax.jit(functools.partial(measure, self.static))
        self._observe = jax.jit(functools.partial(observe, self.static))
        self._begin = jax.jit(functools.partial(begin_episodes, self.static))
        self.state: EnvState | None = None
        c = self.static.targets.size
        # [B, C] each, kept across resets
        self._holds = (np.zeros((nsim, c), bool), np.zeros((nsim, c), np.float32))

    # -- episodes -----------------------------------------------------------

    def _reset_physics(self, ids: np.ndarray) -> None:
        lay, noise = self.layout, self.tables.reset_noise
        if self.perturber is not None:  # new scales before the reset computes the state
            self.perturber.begin(ids, self.backend)
        qpos = np.repeat(lay.qpos0[None], len(ids), 0)
        if noise > 0:
            adr = lay.dof_qpos_adr
            noisy = qpos[:, adr] + self._rng.uniform(-noise, noise, (len(ids), len(adr)))
            qpos[:, adr] = np.clip(noisy, lay.dof_range[:, 0], lay.dof_range[:, 1])
        self.backend.reset(ids, qpos, np.repeat(lay.qvel0[None], len(ids), 0))

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start a new episode in every simulation; returns observations [B, O]."""
        if seed is not None or self.state is None:
            self._seed = self._seed if seed is None else seed
            self._rng = np.random.default_rng(self._seed)
            key = jax.random.PRNGKey(self._seed)
            if self.perturber is not None:
                self.perturber.seed(self._seed)
        else:  # no new seed: the random streams carry on
            key = self.state.key
        self._reset_physics(np.arange(self.nsim))
        hold, held = self._holds
        self.state = initial_state(self.static, key, self.nsim)._replace(
            hold=jnp.asarray(hold), held=jnp.asarray(held))
        self.state, obs = self._begin(self.state, self.backend.raw(), jnp.ones(self.nsim, bool))
        return np.asarray(obs)

    def hold_targets(self, values: dict[str, object] | None) -> None:
        """Hold real-time targets fixed (channel name -> value; a position label takes a
        3-vector, ``Label.x`` one coordinate) from the next step and across resets;
        None releases them all. A value may also be one per simulation (an array of
        ``nsim`` numbers, or ``nsim`` 3-vectors for a position label): ``anima eval
        --sweep`` holds each simulation at its own value."""
        c, b = self.static.targets.size, self.nsim
        hold, held = np.zeros((b, c), bool), np.zeros((b, c), np.float32)
        for name, value in (values or {}).items():
            v = np.asarray(value, np.float32)
            if name in self.static.position_labels:
                k = self.channel_names.index(f"{name}.x")
                if v.shape not in ((3,), (b, 3)):
                    raise ValueError(f"{name}: a position takes 3 numbers or {b} x 3")
                hold[:, k:k + 3], held[:, k:k + 3] = True, np.broadcast_to(v, (b, 3))
                continue
            if name not in self.channel_names:
                raise KeyError(f"{name!r} is not a real-time channel ({', '.join(self.channel_names)})")
            if v.shape not in ((), (b,)):
                raise ValueError(f"{name}: a channel takes one number or one per simulation ({b})")
            k = self.channel_names.index(name)
            hold[:, k], held[:, k] = True, v
        self._holds = (hold, held)
        if self.state is not None:
            self.state = self.state._replace(hold=jnp.asarray(hold), held=jnp.asarray(held))

    # -- stepping -----------------------------------------------------------

    def step(self, action, final_obs: str = "truncated"):
        """Apply ``action`` (float32 [B, A] in [-1, 1]) for one control step.

        Returns (obs, reward, terminated, truncated, info) as numpy arrays. A
        finished simulation is reset at once and ``obs`` is its new episode's;
        ``info["final_obs"]`` holds the old episode's last observations for the
        truncated rows (all finished rows with ``final_obs="all"``; other rows
        repeat ``obs``), the ones a learner bootstraps from. info also holds
        diverged, terms, r_norm, errors, values and targets (before resets).
        """
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        full, pd_target, strength = controls(self.static, np.asarray(action, np.float32))
        if self.perturber is not None:
            self.perturber.before_step(self.backend)
        start = time.perf_counter()
        diverged = self.backend.step(pd_target, strength)
        self.physics_seconds += time.perf_counter() - start
        if self.perturber is not None:
            self.perturber.after_step(self.backend)
        raw = self.backend.raw()
        self.state, out = self._measure(self.state, raw, full)
        terminated = np.asarray(out.terminated) & ~diverged
        truncated = np.asarray(out.truncated) | diverged
        done = terminated | truncated
        wanted = (done if final_obs == "all" else truncated) & ~diverged
        last = np.asarray(self._observe(self.state, raw)) if wanted.any() else None
        if done.any():
            self.diverged_resets += int(diverged.sum())
            self._reset_physics(np.flatnonzero(done))
            raw = self.backend.raw()
        self.state, obs = self._begin(self.state, raw, jnp.asarray(done))
        obs = np.asarray(obs)
        info = {
            "final_obs": obs if last is None else np.where(wanted[:, None], last, obs),
            "diverged": diverged,
            "terms": np.asarray(out.terms), "r_norm": np.asarray(out.r_norm),
            "errors": np.asarray(out.errors), "values": np.asarray(out.values),
            "targets": np.asarray(out.target), "recorded": np.asarray(out.recorded),
        }
        reward = np.where(diverged, 0.0, np.asarray(out.reward)).astype(np.float32)
        return obs, reward, terminated, truncated, info

    # -- exact resume -------------------------------------------------------

    def get_state(self) -> dict:
        """Everything the next steps depend on, as numpy arrays (for a checkpoint)."""
        rng = json.dumps(self._rng.bit_generator.state).encode()
        out = {"physics": self.backend.get_state(),
               "env": {k: np.asarray(v) for k, v in self.state._asdict().items()},
               "rng": np.frombuffer(rng, np.uint8).copy(),
               "diverged_resets": self.diverged_resets, "seed": self._seed}
        if self.perturber is not None:
            out["perturbations"] = self.perturber.get_state()
        return out

    def set_state(self, d: dict) -> None:
        """Continue from :meth:`get_state`'s output, as if never interrupted."""
        if self.perturber is not None:
            if "perturbations" not in d:
                raise ValueError("the state has no perturbations (it was saved without them)")
            self.perturber.set_state(d["perturbations"])
            self.perturber.reapply(self.backend)  # the scales, before the state's forward pass
        self.backend.set_state(d["physics"])
        self.state = EnvState(**{k: jnp.asarray(np.asarray(d["env"][k]))
                                 for k in EnvState._fields})
        self._holds = (np.asarray(self.state.hold), np.asarray(self.state.held))
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = json.loads(np.asarray(d["rng"], np.uint8).tobytes())
        self.diverged_resets = int(d["diverged_resets"])
        self._seed = int(d["seed"])

    def close(self) -> None:
        self.backend = None


def _backend(name: str, t: Tables, nsim: int, nthread: int):
    if name == "mjx":
        from anima.physics.mjx import MjxBackend

        return MjxBackend(t.model, t.layout, nsim, t.substeps)
    return CpuBackend(t.model, t.layout, nsim, t.substeps, nthread=nthread)
