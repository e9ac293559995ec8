"""The MJX backend: the same simulations as :mod:`anima.physics.cpu`, in JAX.

MuJoCo's MJX (``mujoco.mjx``, the JAX implementation) steps a batch of
simulations as one ``jax.vmap`` over ``mjx.step``, on whatever device JAX runs
on (a GPU when there is one, the CPU otherwise). This module has two layers:

- :class:`Physics`: pure, jittable functions over a batched ``mjx.Data``
  (``blank``, ``reset``, ``step``, ``raw``). The on-device training path
  (:mod:`anima.train.device`) calls them inside one ``lax.scan`` with the
  environment's array code, so nothing goes back to the host per step.
- :class:`MjxBackend`: the :class:`anima.physics.Backend` protocol on top of
  them (numpy in, numpy out), so that :class:`anima.env.Env` runs unchanged on
  MJX (parity tests, ``anima eval`` of an MJX spec).

Semantics are the CPU backend's: per control step the PD targets go into
``ctrl`` and each simulation's torque limits, ``strength * torque_limit``, into
its own ``actuator_forcerange`` (the model field is vmapped with ``in_axes`` 0,
everything else shared); then ``substeps`` calls of ``mjx.step`` and the
position and velocity stages at the new state (kinematics, contacts,
sensors), so that the arrays describe the state the policy sees next. A reset
row is replaced by a fresh ``mjx.Data`` (time 0, zero controls, no warm start,
no applied forces) with the given qpos/qvel. Divergence is a non-finite or
out-of-range qpos/qvel (MJX keeps no warning counters); the caller resets it.

What MJX lacks and how it is handled:

- Contact sensors with *body* semantics (the Walker's "does body b touch the
  world" sensors) are not implemented in MJX. The model handed to MJX has them
  replaced by 1-dimensional clock sensors (same addresses), and :class:`Physics`
  writes the value itself after each step: the number of active contacts
  (``dist < includemargin``) between a geom of the body and a geom of the
  reference body, as MuJoCo's ``found`` field.
- Anything else MJX cannot simulate (a geom pair without a collision function,
  fluid drag with implicitfast, flex, ...) is found by :func:`unsupported`,
  which ``anima check`` runs for ``physics.backend: mjx`` specs, so the spec is
  refused at check time rather than mid-training.

Precision: MJX runs in float32 (JAX's default; x64 is not enabled), the CPU
backend in float64. Trajectories agree closely for a second of PD-held
actions (tests/test_mjx.py) and drift apart, as any two integrators of a
contact-rich system, over longer horizons.
"""

from __future__ import annotations

import copy
import logging

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from anima.physics import RawState
from anima.physics.cpu import QPOS_MAX, QVEL_MAX
from anima.physics.model import LOCK_FADE_WIDTH, LOCK_SOLIMP, Layout, lock_equalities

CONTACT_EPS = 1e-6  # m; float32 rounding of a geom resting exactly on another


def _load_mjx():
    """``mujoco.mjx``, importing it quietly (it logs that the optional Warp
    implementation is missing, which the JAX implementation does not need)."""
    logger = logging.getLogger()
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        from mujoco import mjx
    finally:
        logger.setLevel(level)
    return mjx


def import_error() -> str | None:
    """Why MJX cannot be used here (one line), or None when it can."""
    try:
        _load_mjx()
    except ImportError as err:
        return (f"MJX is not installed ({err}); install the package with its mjx extra: "
                "pip install -e '.[mjx]'")
    return None


def mjx_model(model: mujoco.MjModel) -> tuple[mujoco.MjModel, dict[str, np.ndarray]]:
    """A copy of ``model`` that MJX accepts, and the contact sensors to emulate.

    Contact sensors between two bodies (the only kind :func:`anima.physics.model.build`
    makes) become clock sensors of the same size and address; their values are
    computed by :class:`Physics`. Returns (model copy, {"adr", "body", "ref"}).
    """
    m = copy.deepcopy(model)
    contact = np.flatnonzero(m.sensor_type == mujoco.mjtSensor.mjSENS_CONTACT)
    body = mujoco.mjtObj.mjOBJ_BODY
    for s in contact:
        if (m.sensor_objtype[s] != body or m.sensor_reftype[s] != body or m.sensor_dim[s] != 1
                or m.sensor_intprm[s, 0] != 1):
            raise NotImplementedError(
                f"contact sensor {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, s)!r}: the MJX "
                "backend emulates only body-to-body contact sensors reporting 'found'")
    table = {"adr": m.sensor_adr[contact].astype(np.int32),
             "body": m.sensor_objid[contact].astype(np.int32),
             "ref": m.sensor_refid[contact].astype(np.int32)}
    m.sensor_type[contact] = mujoco.mjtSensor.mjSENS_CLOCK
    m.sensor_objtype[contact] = mujoco.mjtObj.mjOBJ_UNKNOWN
    m.sensor_reftype[contact] = mujoco.mjtObj.mjOBJ_UNKNOWN
    m.sensor_objid[contact] = -1
    m.sensor_refid[contact] = -1
    return m, table


def unsupported(model: mujoco.MjModel) -> list[str]:
    """What in ``model`` the MJX backend cannot simulate (one line each; empty: all)."""
    why = import_error()
    if why:
        return [why]
    mjx = _load_mjx()
    try:
        m, _ = mjx_model(model)
        mjx.put_model(m)
    except NotImplementedError as err:
        return [f"MJX does not implement a feature this scene uses: {err}"]
    return []


def spec_problems(spec) -> list[str]:
    """What in ``spec`` (its character, scene and locks as compiled) the MJX backend
    cannot simulate; ``anima check`` and ``anima train`` refuse such a spec for MJX."""
    from anima.physics.model import build

    model, _ = build(spec.character_desc, scene=spec.scene.type, scene_options=spec.scene.options,
                     pose_deg=spec.initial_pose, locks=spec.locks, sim_dt=spec.physics.sim_dt)
    return unsupported(model)


class Physics:
    """Pure functions over a batch of ``mjx.Data`` (leading axis: simulation).

    Every method is traceable: jit it, or call it inside a jitted scan. With a
    ``mesh`` (one axis, ``mesh.axis_names[0]``, along which the batch is split over
    devices), each device simulates its own share (``jax.shard_map``): the physics
    needs nothing of the other simulations, so nothing in it crosses devices.
    """

    def __init__(self, model: mujoco.MjModel, layout: Layout, substeps: int, mesh=None):
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1 (got {substeps})")
        mjx = _load_mjx()
        self.mjx = mjx
        self.layout = layout
        self.substeps = int(substeps)
        self.mesh = mesh
        m, self._contacts = mjx_model(model)
        self.model = m
        self.mx = mjx.put_model(m)
        self._geom_body = jnp.asarray(m.geom_bodyid, jnp.int32)
        self._act = np.asarray(layout.actuator_ids)
        self._dof_joint = np.asarray(layout.dof_joint)
        self._dof_limit = jnp.asarray(np.asarray(layout.torque_limit, float)[self._dof_joint],
                                      jnp.float32)
        # in_axes of the model: shared, but for each simulation's torque limits
        self._axes = jax.tree.map(lambda _: None, self.mx).tree_replace({"actuator_forcerange": 0})
        # [nbody, nbody] 1 where the column's body is in the row's subtree (subtree masses)
        parent = np.asarray(m.body_parentid)
        sub = np.eye(m.nbody, dtype=np.float32)
        for body in range(m.nbody - 1, 0, -1):  # children come after their parents
            sub[parent[body]] += sub[body]
        self._subtree = jnp.asarray(sub)
        self._template = mjx.make_data(self.mx)
        integ = mujoco.mjtIntegrator
        self._implicit = m.opt.integrator == integ.mjINT_IMPLICITFAST
        acc_sensors = (m.sensor_needstage == mujoco.mjtStage.mjSTAGE_ACC).any()
        self._split = m.opt.integrator in (integ.mjINT_EULER, integ.mjINT_IMPLICITFAST) and not acc_sensors

    # -- the stages -------------------------------------------------------------

    def _contact_sensors(self, d):
        """Write the emulated contact sensors of one simulation's Data."""
        t = self._contacts
        if t["adr"].size == 0:
            return d
        con = d._impl.contact
        if con.dist.size == 0:
            return d.replace(sensordata=d.sensordata.at[t["adr"]].set(0.0))
        # active contacts, as MuJoCo's (dist < margin) but for float32 rounding: a body
        # placed exactly on the ground (the initial state) is not touching it yet
        active = (con.dist - con.includemargin) < -CONTACT_EPS  # [ncon]
        b1 = self._geom_body[con.geom[:, 0]]
        b2 = self._geom_body[con.geom[:, 1]]
        body, ref = jnp.asarray(t["body"])[:, None], jnp.asarray(t["ref"])[:, None]
        match = ((b1[None] == body) & (b2[None] == ref)) | ((b2[None] == body) & (b1[None] == ref))
        found = (match & active[None]).sum(-1).astype(d.sensordata.dtype)  # [nsensor]
        return d.replace(sensordata=d.sensordata.at[t["adr"]].set(found))

    def _derived(self, m, d):
        """The position and velocity stages (and their sensors) at the current state:
        what ``mj_forward`` to mjSTAGE_VEL computes on the CPU backend (the emulated
        contact sensors are written once per control step, after it)."""
        mjx = self.mjx
        d = mjx.fwd_position(m, d)
        d = mjx.sensor_pos(m, d)
        d = mjx.fwd_velocity(m, d)
        return mjx.sensor_vel(m, d)

    def _substep(self, m, d):
        """One ``mj_step`` from a state whose position and velocity stages are done
        (as after :meth:`_derived`), ending with them done at the new state: the
        stages of ``mjx.step`` in a different cut, so that a control step costs
        ``substeps`` physics steps and no extra forward pass."""
        mjx = self.mjx
        if not self._split:
            return self._derived(m, mjx.step(m, d))
        d = mjx.fwd_actuation(m, d)
        d = mjx.fwd_acceleration(m, d)
        if d._impl.efc_J.size:
            d = mjx.solve(m, d)
        else:
            d = d.replace(qacc=d.qacc_smooth)
        d = mjx.implicit(m, d) if self._implicit else mjx.euler(m, d)
        return self._derived(m, d)

    def _fresh(self, qpos, qvel):
        """[B] fresh Data rows at (qpos, qvel), derived fields not yet computed."""
        n = qpos.shape[0]
        d = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), self._template)
        return d.replace(qpos=jnp.asarray(qpos, d.qpos.dtype), qvel=jnp.asarray(qvel, d.qvel.dtype))

    def _forward_all(self, d, params=None):
        one = lambda m, d: self._contact_sensors(self._derived(m, d))  # noqa: E731
        m, axes = self._batched(params)
        return self._per_simulation(one, axes)(m, d)

    def _per_simulation(self, one, axes):
        """``one(model, data)`` of one simulation, mapped over the batch: ``axes`` are the
        model's in_axes (0 for per-simulation fields, None for shared ones)."""
        mapped = jax.vmap(one, in_axes=(axes, 0))
        if self.mesh is None:
            return mapped
        from jax.sharding import PartitionSpec

        share, whole = PartitionSpec(self.mesh.axis_names[0]), PartitionSpec()
        specs = jax.tree.map(lambda a: whole if a is None else share, axes,
                             is_leaf=lambda a: a is None)
        return jax.shard_map(mapped, mesh=self.mesh, in_specs=(specs, share), out_specs=share,
                             check_vma=False)

    def _batched(self, params, extra=None):
        """The model with ``params``' per-simulation fields (and ``extra``'s), and the
        matching ``in_axes`` (0 for those, None for the shared rest)."""
        fields = {**_fields(params), **(extra or {})}
        shared = jax.tree.map(lambda _: None, self.mx)
        return self.mx.tree_replace(fields), shared.tree_replace({k: 0 for k in fields})

    def scales(self, mass=None, friction=None, motor=None) -> dict:
        """Per-simulation parameters (traceable) from scales of the model's own values, as
        :meth:`anima.physics.cpu.CpuBackend.set_scales` takes them: ``mass`` [B, nbody]
        (masses, inertias and the subtree masses that follow), ``friction`` [B] (every
        geom's), ``motor`` [B, njoint] (torque limits). The dict goes to :meth:`reset`
        and :meth:`step` as ``params``; an empty one is the nominal model."""
        mx, out = self.mx, {}
        if mass is not None:
            mass = jnp.asarray(mass, mx.body_mass.dtype)
            out["body_mass"] = mx.body_mass * mass
            out["body_inertia"] = mx.body_inertia * mass[..., None]
            out["body_subtreemass"] = out["body_mass"] @ self._subtree.T
        if friction is not None:
            friction = jnp.asarray(friction, mx.geom_friction.dtype)
            out["geom_friction"] = mx.geom_friction * friction[:, None, None]
        if motor is not None:
            out["motor"] = jnp.asarray(motor, jnp.float32)
        return out

    # -- the interface ------------------------------------------------------------

    def blank(self, nsim: int):
        """``nsim`` fresh rows whose derived fields are not computed: a batch to
        :meth:`reset` in full before use."""
        lay = self.layout
        return self._fresh(jnp.zeros((nsim, lay.nq), jnp.float32), jnp.zeros((nsim, lay.nv), jnp.float32))

    def reset(self, d, mask, qpos, qvel, params=None):
        """Rows where ``mask`` [B] restart from (qpos, qvel) [B, nq], [B, nv] (other rows'
        values ignored) with time 0, zero controls, no warm start, no applied forces;
        derived fields recomputed (with ``params``, :meth:`scales`' per-simulation
        parameters). A batch without resets costs nothing."""
        def do(d):
            fresh = self._fresh(qpos, qvel)
            pick = lambda a, b: jnp.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)  # noqa: E731
            return self._forward_all(jax.tree.map(pick, fresh, d), params)
        return jax.lax.cond(jnp.any(mask), do, lambda d: d, d)

    def step(self, d, targets, strength, params=None, lock=None):
        """One control step: PD targets [B, ND] rad, strengths [B, NJ] in [0, 1]; with
        ``params``, :meth:`scales`' per-simulation parameters; with ``lock`` (a scalar
        in [0, 1], traceable), every lock at that strength (:meth:`with_lock`).
        Returns (data, diverged [B] bool)."""
        n = targets.shape[0]
        ctrl = d.ctrl.at[:, self._act].set(jnp.asarray(targets, d.ctrl.dtype))
        s = jnp.clip(jnp.asarray(strength, jnp.float32), 0.0, 1.0)[:, self._dof_joint] * self._dof_limit
        if params and "motor" in params:
            s = s * params["motor"][:, self._dof_joint]
        fr = jnp.broadcast_to(self.mx.actuator_forcerange, (n,) + self.mx.actuator_forcerange.shape)
        fr = fr.at[:, self._act, 0].set(-s).at[:, self._act, 1].set(s)
        m, axes = self._batched(params, {"actuator_forcerange": fr})
        if lock is not None:
            m, d = self.with_lock(m, d, lock)

        def one(m, d):
            d = jax.lax.fori_loop(0, self.substeps, lambda _, d: self._substep(m, d), d)
            return self._contact_sensors(d)

        d = self._per_simulation(one, axes)(m, d.replace(ctrl=ctrl))
        ok = (jnp.abs(d.qpos).max(-1) <= QPOS_MAX) & (jnp.abs(d.qvel).max(-1) <= QVEL_MAX)
        return d, ~ok  # NaN compares false: diverged

    def with_lock(self, m, d, lock):
        """(model, data) with every lock equality at strength ``lock`` (a scalar in [0, 1]):
        the CPU backend's ``set_lock_strength`` (:func:`anima.physics.model.lock_solimp`),
        traceable: the solimp of the shared model, and eq_active (off at 0) of every row."""
        eqs = lock_equalities(self.layout)
        if eqs.size == 0:
            return m, d
        solimp = jnp.asarray(m.eq_solimp)
        lock = jnp.clip(jnp.asarray(lock, solimp.dtype), 0.0, 1.0)
        dmax = LOCK_SOLIMP[1]
        faded = jnp.stack([jnp.maximum(lock * dmax, mujoco.mjMINIMP)] + [
            jnp.asarray(v, solimp.dtype) for v in (dmax, LOCK_FADE_WIDTH, *LOCK_SOLIMP[3:])])
        row = jnp.where(lock >= 1.0, jnp.asarray(LOCK_SOLIMP, solimp.dtype), faded)
        m = m.tree_replace({"eq_solimp": solimp.at[eqs].set(row)})
        return m, d.replace(eq_active=d.eq_active.at[:, eqs].set(lock > 0))

    @staticmethod
    def raw(d) -> RawState:
        """The state arrays (jax, float32) as the CPU backend's RawState."""
        return RawState(qpos=d.qpos, qvel=d.qvel, xpos=d.xpos, xquat=d.xquat, xipos=d.xipos,
                        cvel=d.cvel, subtree_com=d.subtree_com, sensordata=d.sensordata,
                        actuator_force=d.actuator_force, time=d.time)


def _fields(params) -> dict:
    """The model fields of :meth:`Physics.scales`' parameters (all but the torque scales)."""
    return {k: v for k, v in (params or {}).items() if k != "motor"}


def tree_arrays(tree) -> dict[str, np.ndarray]:
    """A pytree's leaves as a checkpointable dict of numpy arrays, in leaf order."""
    return {f"{i:04d}": np.asarray(x) for i, x in enumerate(jax.tree.leaves(tree))}


def tree_from_arrays(template, arrays: dict):
    """:func:`tree_arrays`'s output back into ``template``'s structure, dtypes and
    shapes, on the device. ValueError if it does not have the template's leaves."""
    leaves, treedef = jax.tree.flatten(template)
    if len(arrays) != len(leaves):
        raise ValueError(f"{len(arrays)} arrays for a state of {len(leaves)}")
    new = [jnp.asarray(np.asarray(arrays[f"{i:04d}"]), dtype=x.dtype).reshape(x.shape)
           for i, x in enumerate(leaves)]
    return jax.device_put(jax.tree.unflatten(treedef, new), jax.devices()[0])


def _settle_dtypes(data, step):
    """``data`` cast leaf by leaf to the dtypes ``step`` returns and committed to the
    device, so that jitted functions compile once for it and for their outputs."""
    shapes = jax.eval_shape(step, data)
    data = jax.tree.map(lambda x, s: jnp.asarray(x, s.dtype), data, shapes)
    return jax.device_put(data, jax.devices()[0])  # committed, as jitted outputs are


class MjxBackend:
    """The :class:`anima.physics.Backend` protocol on MJX: ``nsim`` simulations of
    ``model``, ``substeps`` physics steps per control step, on JAX's default device.

    Host-facing (numpy in and out, one device round trip per call); the
    jitted training path uses :class:`Physics` directly.
    """

    nthread = 1  # for reports that print the CPU backend's thread count

    def __init__(self, model: mujoco.MjModel, layout: Layout, nsim: int, substeps: int):
        if nsim < 1:
            raise ValueError(f"nsim must be >= 1 (got {nsim})")
        self.model = model
        self.layout = layout
        self.nsim = int(nsim)
        self.substeps = int(substeps)
        self.physics = p = Physics(model, layout, substeps)
        nd, nj = self._act_shape = (len(layout.actuator_ids), len(layout.torque_limit))
        self._step = jax.jit(p.step)
        self._reset = jax.jit(p.reset)
        probe = (jnp.zeros((self.nsim, nd), jnp.float32), jnp.ones((self.nsim, nj), jnp.float32))
        self.data = _settle_dtypes(p.blank(self.nsim), lambda d: p.step(d, *probe)[0])
        self._raw = None
        self._scales: dict[str, np.ndarray] = {}  # set_scales' scales, full (nsim, ...) arrays
        self._params: dict = {}  # their per-simulation model fields (Physics.scales)
        self.reset(np.arange(self.nsim), np.broadcast_to(layout.qpos0, (self.nsim, layout.nq)),
                   np.broadcast_to(layout.qvel0, (self.nsim, layout.nv)))

    def reset(self, ids, qpos, qvel) -> None:
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        if np.unique(ids).size != ids.size:
            raise ValueError("reset ids must be unique")
        lay = self.layout
        mask = np.zeros(self.nsim, bool)
        mask[ids] = True
        full_q = np.zeros((self.nsim, lay.nq), np.float32)
        full_v = np.zeros((self.nsim, lay.nv), np.float32)
        full_q[ids] = np.asarray(qpos, float).reshape(ids.size, lay.nq)
        full_v[ids] = np.asarray(qvel, float).reshape(ids.size, lay.nv)
        self.data = self._reset(self.data, mask, full_q, full_v, self._params)
        self._raw = None

    def step(self, targets, strength) -> np.ndarray:
        targets = np.asarray(targets, np.float32)
        strength = np.asarray(strength, np.float32)
        nd, nj = self._act_shape
        if targets.shape != (self.nsim, nd):
            raise ValueError(f"targets must have shape {(self.nsim, nd)}, got {targets.shape}")
        if strength.shape != (self.nsim, nj):
            raise ValueError(f"strength must have shape {(self.nsim, nj)}, got {strength.shape}")
        self.data, diverged = self._step(self.data, targets, strength, self._params,
                                         getattr(self, "_lock", None))
        self._raw = None
        return np.asarray(diverged)

    def apply_force(self, ids, body: int, force) -> None:
        """Hold ``force`` (N, world frame, at the body's centre of mass) on ``body`` of
        simulations ``ids`` until it is changed or the simulation is reset."""
        xfrc = np.array(self.data.xfrc_applied)
        xfrc[np.asarray(ids), int(body), :3] = np.asarray(force, np.float32)
        xfrc = jax.device_put(jnp.asarray(xfrc, self.data.xfrc_applied.dtype), jax.devices()[0])
        self.data = self.data.replace(xfrc_applied=xfrc)

    def set_scales(self, ids, mass=None, friction=None, motor=None) -> None:
        """Scale simulations ``ids``' parameters as the CPU backend's ``set_scales``: the
        batched model fields of :meth:`Physics.scales`, vmapped with ``in_axes`` 0."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        m = self.model
        shapes = {"mass": (m.nbody,), "friction": (), "motor": (len(self.layout.torque_limit),)}
        for name, value in (("mass", mass), ("friction", friction), ("motor", motor)):
            if value is None:
                continue
            full = self._scales.setdefault(name, np.ones((self.nsim,) + shapes[name]))
            full[ids] = np.asarray(value, float).reshape((ids.size,) + shapes[name])
        self._params = self.physics.scales(**{k: jnp.asarray(v, jnp.float32)
                                              for k, v in self._scales.items()})

    def set_lock_strength(self, strength: float) -> None:
        """Every lock at ``strength`` in [0, 1] (the CPU backend's): applied at each step
        (:meth:`Physics.with_lock`); not part of :meth:`get_state` but for eq_active (the
        caller sets the strength again after :meth:`set_state`)."""
        self.lock_strength = float(np.clip(strength, 0.0, 1.0))
        self._lock = jnp.float32(self.lock_strength)
        eqs = lock_equalities(self.layout)
        if eqs.size:
            self.data = self.data.replace(
                eq_active=self.data.eq_active.at[:, eqs].set(self.lock_strength > 0))
            self._raw = None

    def get_state(self) -> dict[str, np.ndarray]:
        """Every field of the batched ``mjx.Data`` (numpy, in leaf order)."""
        return tree_arrays(self.data)

    def set_state(self, state: dict) -> None:
        """Continue from :meth:`get_state`'s output."""
        try:
            self.data = tree_from_arrays(self.data, state)
        except ValueError as err:
            raise ValueError(f"not an MJX state of this model: {err}") from None
        self._raw = None

    def raw(self, copy: bool = False) -> RawState:
        """The state arrays as numpy float32 copies (valid until the next step or reset)."""
        if self._raw is None:
            self._raw = RawState(*(np.asarray(a) for a in Physics.raw(self.data)))
        return self._raw

    def get_data(self, sim: int) -> mujoco.MjData:
        """Simulation ``sim`` as an MjData (with mj_forward run), to render it."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = np.asarray(self.data.qpos[sim], float)
        d.qvel[:] = np.asarray(self.data.qvel[sim], float)
        d.time = float(self.data.time[sim])
        mujoco.mj_forward(self.model, d)
        return d
