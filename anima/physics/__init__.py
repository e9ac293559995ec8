"""Physics backends behind one small interface.

A backend steps ``nsim`` simulations of one compiled model (see
:func:`anima.physics.model.build`) and exposes the full MuJoCo state arrays as a
:class:`RawState`; everything above it (info labels, observations, rewards) is
array code that gathers what it needs using the :class:`~anima.physics.model.Layout`.

Backends: :class:`anima.physics.cpu.CpuBackend` (``mujoco.batch``, float64) and
:class:`anima.physics.mjx.MjxBackend` (MJX, float32, on JAX's default device).
The protocol is everything the layers above need: stepping, resets, the state
arrays, a checkpointable state, external forces (pushes), per-simulation
parameter scales (randomization) and one simulation as an ``MjData`` to render.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import mujoco
import numpy as np


class RawState(NamedTuple):
    """State and derived fields of every simulation, full model arrays (float64).

    All fields describe the state after the last ``step`` (or ``reset``), except
    ``actuator_force``, which is the force of the last substep applied.
    The CPU backend returns live read-only views unless asked for copies: they
    change at the next ``step``/``reset``.
    """

    qpos: np.ndarray            # (nsim, nq)
    qvel: np.ndarray            # (nsim, nv)
    xpos: np.ndarray            # (nsim, nbody, 3) body frame origins, world
    xquat: np.ndarray           # (nsim, nbody, 4) body orientations (w, x, y, z), world
    xipos: np.ndarray           # (nsim, nbody, 3) body centres of mass, world
    cvel: np.ndarray            # (nsim, nbody, 6) com-based velocity (angular, linear)
    subtree_com: np.ndarray     # (nsim, nbody, 3)
    sensordata: np.ndarray      # (nsim, nsensordata)
    actuator_force: np.ndarray  # (nsim, nu)
    time: np.ndarray            # (nsim,)


@runtime_checkable
class Backend(Protocol):
    """What the environment needs from a physics backend."""

    nsim: int
    substeps: int

    def reset(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set simulations ``ids`` to (qpos, qvel), clear their other state
        (time, controls, warm start, applied forces) and compute derived fields."""
        ...

    def step(self, targets: np.ndarray, strength: np.ndarray) -> np.ndarray:
        """Apply PD targets (nsim, ndof) radians and strengths (nsim, njoint) in
        [0, 1], run ``substeps`` physics steps; return the (nsim,) bool mask of
        simulations that diverged (the caller resets them)."""
        ...

    def raw(self) -> RawState:
        ...

    def apply_force(self, ids: np.ndarray, body: int, force: np.ndarray) -> None:
        """Hold ``force`` (3 numbers, N, world frame) on ``body`` (a model body id) of
        simulations ``ids`` until it is changed or they are reset."""
        ...

    def set_scales(self, ids: np.ndarray, mass: np.ndarray | None = None,
                   friction: np.ndarray | None = None, motor: np.ndarray | None = None) -> None:
        """Scale simulations ``ids``' parameters relative to the model's own (domain
        randomization): ``mass`` (n, nbody) each body's mass and inertia, ``friction``
        (n,) every geom's friction, ``motor`` (n, njoint) each joint's torque limit;
        None leaves one as it is. Held across resets until changed; not part of
        :meth:`get_state` (the caller re-applies them after :meth:`set_state`)."""
        ...

    def set_lock_strength(self, strength: float) -> None:
        """Every lock (:func:`anima.physics.model.build`'s equalities) at ``strength`` in
        [0, 1], in every simulation, until changed: 1 holds as built, 0 is no lock at all
        (the equalities inactive), in between a partial hold
        (:func:`anima.physics.model.lock_solimp`). Not part of :meth:`get_state` but for
        which locks are active: the caller sets it again after :meth:`set_state`."""
        ...

    def get_state(self) -> Any:
        """The simulations' full state, numpy arrays (an array or a dict of them), for a
        checkpoint: :meth:`set_state` continues from it exactly."""
        ...

    def set_state(self, state: Any) -> None:
        ...

    def get_data(self, sim: int) -> mujoco.MjData:
        """Simulation ``sim`` as an MjData (with mj_forward run), to render it."""
        ...


from anima.physics.model import Layout, build  # noqa: E402

__all__ = ["Backend", "Layout", "RawState", "build"]
