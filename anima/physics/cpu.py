"""The CPU backend: ``mujoco.batch.Batch``, many simulations on a thread pool.

Per control step the backend writes the PD targets into ``ctrl`` (the
``position`` actuators are the PD controllers, run at every substep) and each
simulation's torque limits, ``strength * torque_limit``, into its own copy of
``actuator_forcerange`` (``Batch.expand``), then runs ``substeps`` calls of
``mj_step`` and the position and velocity stages at the new state, so that
kinematics, contacts and sensors describe the state the policy sees next.

A diverged simulation never touches the others (each is its own state row);
:meth:`CpuBackend.step` reports it in a mask and the caller resets it.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from anima.physics import RawState
from anima.physics.model import Layout, lock_equalities, lock_solimp

STAGE_VEL = mujoco.mjtStage.mjSTAGE_VEL.value
STAGE_NONE = mujoco.mjtStage.mjSTAGE_NONE.value

# beyond these a simulation is considered diverged (rad/s or m/s; m or rad)
QVEL_MAX = 1e3
QPOS_MAX = 1e4


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


class CpuBackend:
    """``nsim`` simulations of ``model`` stepped ``substeps`` physics steps per
    control step, on ``nthread`` threads (0: all CPUs).

    persistent: keep one MjData per simulation (mujoco.batch's persistent mode),
    so that the derived fields computed at the end of a step are reused by the
    next one instead of recomputed. Faster here (see benchmarks/physics.py).
    """

    def __init__(self, model: mujoco.MjModel, layout: Layout, nsim: int, substeps: int,
                 nthread: int = 0, persistent: bool = True):
        if nsim < 1:
            raise ValueError(f"nsim must be >= 1 (got {nsim})")
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1 (got {substeps})")
        self.model = model
        self.layout = layout
        self.nsim = int(nsim)
        self.substeps = int(substeps)
        self.batch = mjbatch.Batch(model, self.nsim, nthread, persistent)
        b = self.batch
        self._key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "init")
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._time = b.bind("time")
        self._xfrc = b.bind("xfrc_applied")  # (nsim, nbody, 6) external wrenches
        self._out = {n: b.bind(n) for n in
                     ("xpos", "xquat", "xipos", "cvel", "subtree_com", "sensordata", "actuator_force")}
        self._forcerange = b.expand("actuator_forcerange")  # (nsim, nu, 2)
        act = np.asarray(layout.actuator_ids)
        # a slice when the actuators are in DoF order (the Walker's are): cheaper writes
        self._act = (slice(act[0], act[0] + act.size)
                     if act.size and np.array_equal(act, np.arange(act[0], act[0] + act.size)) else act)
        self._dof_joint = np.asarray(layout.dof_joint)
        self._dof_limit = np.asarray(layout.torque_limit, float)[self._dof_joint]  # (ndof,)
        self._strength_dof = np.empty((self.nsim, act.size))
        self._limit = self._dof_limit  # (ndof,) or, once set_scales scales them, (nsim, ndof)
        self._scaled: dict[str, np.ndarray] = {}  # model fields given per-simulation values
        self._warn_seen = self._warnings()
        self.reset(np.arange(self.nsim), np.broadcast_to(layout.qpos0, (self.nsim, layout.nq)),
                   np.broadcast_to(layout.qvel0, (self.nsim, layout.nv)))
        self._view = RawState(
            qpos=_readonly(self._qpos), qvel=_readonly(self._qvel),
            time=_readonly(self._time), **self._out)

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    def _warnings(self) -> np.ndarray:
        return self.batch.warning[:, :, 1].sum(axis=1)

    def reset(self, ids, qpos, qvel) -> None:
        """Simulations ``ids`` restart from (qpos, qvel) with time 0, zero controls,
        no applied forces and every lock active; derived fields are recomputed."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        qpos = np.asarray(qpos, dtype=float).reshape(ids.size, self.layout.nq)
        qvel = np.asarray(qvel, dtype=float).reshape(ids.size, self.layout.nv)
        if ids.size == 0:
            return
        order = np.argsort(ids, kind="stable")
        ids, qpos, qvel = ids[order], qpos[order], qvel[order]
        if np.any(ids[1:] == ids[:-1]):
            raise ValueError("reset ids must be unique")
        b = self.batch
        b.reset(ids, keyframe=self._key if self._key >= 0 else -1, stage=STAGE_NONE)
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        self._ctrl[ids] = 0.0
        try:
            b.forward(ids, stage=STAGE_VEL)
        except mjbatch.SimulationError:
            pass  # flagged at the next step (non-finite state), as any divergence
        self._warn_seen[ids] = self._warnings()[ids]

    def step(self, targets, strength) -> np.ndarray:
        """One control step; returns the (nsim,) bool mask of diverged simulations."""
        targets = np.asarray(targets, dtype=np.float64)
        strength = np.asarray(strength, dtype=np.float64)
        if targets.shape != self._strength_dof.shape:
            raise ValueError(f"targets must have shape {self._strength_dof.shape}, got {targets.shape}")
        if strength.shape != (self.nsim, self.layout.torque_limit.size):
            raise ValueError(f"strength must have shape {(self.nsim, self.layout.torque_limit.size)}, "
                             f"got {strength.shape}")
        self._ctrl[:, self._act] = targets
        s = self._strength_dof
        np.take(np.clip(strength, 0.0, 1.0), self._dof_joint, axis=1, out=s)
        s *= self._limit
        fr = self._forcerange
        fr[:, self._act, 1] = s
        np.negative(s, out=s)
        fr[:, self._act, 0] = s
        diverged = np.zeros(self.nsim, dtype=bool)
        try:
            self.batch.step(nstep=self.substeps, stage=STAGE_VEL)
        except mjbatch.SimulationError as e:
            diverged[e.ids] = True
        qpos, qvel = self._qpos, self._qvel
        diverged |= ~(np.abs(qpos).max(axis=1) <= QPOS_MAX)  # catches NaN too
        diverged |= ~(np.abs(qvel).max(axis=1) <= QVEL_MAX)
        warn = self._warnings()
        diverged |= warn > self._warn_seen
        self._warn_seen = warn
        return diverged

    def apply_force(self, ids, body: int, force) -> None:
        """Hold ``force`` (N, world frame, at the body's centre of mass) on ``body`` of
        simulations ``ids`` until it is changed or the simulation is reset."""
        self._xfrc[np.asarray(ids), int(body), :3] = np.asarray(force, dtype=float)

    def set_scales(self, ids, mass=None, friction=None, motor=None) -> None:
        """Scale simulations ``ids``' physical parameters relative to the model's own:
        ``mass`` (n, nbody) each body's mass and inertia, ``friction`` (n,) every geom's
        friction coefficients, ``motor`` (n, njoint) each joint's torque limit (the
        forcerange ``step`` writes). None leaves a parameter as it is. Held across resets
        until changed; not part of :meth:`get_state` (the caller re-applies them: Env
        does). The per-simulation values are ``Batch.expand``'s; after new masses
        ``Batch.set_const`` recomputes the constants derived from them (subtree masses,
        the inverse weights) for those simulations."""
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        m, b = self.model, self.batch
        if mass is not None:
            mass = np.asarray(mass, float).reshape(ids.size, m.nbody)
            for name in ("body_mass", "body_inertia"):
                if name not in self._scaled:
                    self._scaled[name] = b.expand(name)
            self._scaled["body_mass"][ids] = m.body_mass * mass
            self._scaled["body_inertia"][ids] = m.body_inertia * mass[:, :, None]
            b.set_const(ids)
        if friction is not None:
            friction = np.asarray(friction, float).reshape(ids.size)
            if "geom_friction" not in self._scaled:
                self._scaled["geom_friction"] = b.expand("geom_friction")
            self._scaled["geom_friction"][ids] = m.geom_friction * friction[:, None, None]
        if motor is not None:
            motor = np.asarray(motor, float).reshape(ids.size, self.layout.torque_limit.size)
            if self._limit.ndim == 1:
                self._limit = np.repeat(self._dof_limit[None], self.nsim, 0)
            self._limit[ids] = self._dof_limit * motor[:, self._dof_joint]

    def set_lock_strength(self, strength: float) -> None:
        """Every lock at ``strength`` in [0, 1] in every simulation: 1 holds as built, 0 is
        no lock (its equalities inactive, across resets too), in between a partial hold
        (:func:`anima.physics.model.lock_solimp`). The solimp is a model field, not part of
        :meth:`get_state` (the caller sets the strength again after :meth:`set_state`);
        whether a lock is active is (MuJoCo's eq_active)."""
        eqs = lock_equalities(self.layout)
        self.lock_strength = s = float(np.clip(strength, 0.0, 1.0))
        if eqs.size == 0:
            return
        b = self.batch
        if not hasattr(self, "_lock_fields"):  # per-simulation copies, made on first use
            self._lock_fields = {n: b.expand(n) for n in ("eq_solimp", "eq_active0")}
        self._lock_fields["eq_solimp"][:, eqs] = lock_solimp(s)
        self._lock_fields["eq_active0"][:, eqs] = s > 0
        b.bind("eq_active")[:, eqs] = float(s > 0)

    def get_state(self) -> np.ndarray:
        """Every simulation's full integration state (MuJoCo's mjSTATE_INTEGRATION:
        time, qpos, qvel, controls, applied forces, warm start), (nsim, nstate)."""
        return np.array(self.batch.state)

    def set_state(self, state) -> None:
        """Continue from :meth:`get_state`'s output; derived fields are recomputed."""
        b = self.batch
        b.state[...] = np.asarray(state).reshape(b.state.shape)
        b.forward(None, stage=STAGE_VEL)
        self._warn_seen = self._warnings()

    def raw(self, copy: bool = False) -> RawState:
        """The state arrays: live read-only views (valid until the next step or
        reset) or, with ``copy``, copies."""
        if copy:
            return RawState(*(np.array(a) for a in self._view))
        return self._view

    def get_data(self, sim: int) -> mujoco.MjData:
        """Simulation ``sim`` as an MjData (with mj_forward run), to render it."""
        d = self.batch.get_data(int(sim))
        mujoco.mj_forward(self.batch.get_model(int(sim)), d)
        return d
