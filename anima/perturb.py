"""Pushes and randomization: the spec's ``perturbations`` section, per simulation.

Two parts, both drawn per simulation from a random stream of their own (so that a
spec without perturbations, or with pushes of 0 N, runs exactly as before):

- **randomization**: at every episode start each simulation draws scales of the
  model's values, uniform in the spec's ranges: one per character body for the
  mass (and inertia), one per simulation for the friction of every geom, one per
  joint for the torque limit. They reach the physics through the backend seam
  (``Backend.set_scales`` on the host, ``Physics.scales`` on the device).
- **pushes**: every ``interval`` seconds (drawn per push, counted from the start of
  the previous push or of the episode) a force of a drawn magnitude, in a random
  horizontal direction, on one of the push bodies (drawn; at its centre of mass),
  held for ``duration`` seconds rounded to whole control steps (at least one), then
  removed. A new push replaces one still held.

:class:`HostPerturber` drives both from :class:`anima.env.Env`'s host loop (numpy);
:func:`device_begin`, :func:`device_push` and :func:`device_after` do the same in the
device collector's scan (jax, the push as MJX's ``xfrc_applied``).
"""

from __future__ import annotations

import dataclasses
import json
from typing import NamedTuple

import numpy as np

PERTURB_KEY = 0x9E57  # seeds the perturbations' own stream: [seed, PERTURB_KEY]
Range = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class Table:
    """A spec's perturbations in model terms (numpy constants)."""

    ctrl_dt: float
    nbody: int                  # the model's bodies
    njoint: int                 # torque-limited joints (strength columns)
    push_bodies: np.ndarray     # int [K] model body ids pushed; empty: no pushes
    force: Range                # N
    duration: Range             # s
    interval: Range             # s
    mass_bodies: np.ndarray     # int [NB] model body ids whose masses are scaled
    mass: Range | None
    friction: Range | None
    motor: Range | None

    @property
    def pushes(self) -> bool:
        return self.push_bodies.size > 0

    @property
    def randomizes(self) -> bool:
        return any(r is not None for r in (self.mass, self.friction, self.motor))


def table(perturbations, character, layout, ctrl_dt: float) -> Table | None:
    """The :class:`Table` of a ``perturbations`` section (a
    :class:`anima.spec.models.Perturbations`) for ``character`` compiled as ``layout``;
    None when it perturbs nothing."""
    if perturbations is None or not perturbations.active:
        return None
    push, rand = perturbations.push, perturbations.randomize
    ids = np.asarray(layout.body_ids)
    bodies = () if push is None else (push.bodies or (character.root,))
    return Table(
        ctrl_dt=float(ctrl_dt), nbody=int(layout.nbody), njoint=int(len(layout.torque_limit)),
        push_bodies=np.array([ids[character.bodies.index(b)] for b in bodies], np.int64),
        force=(0.0, 0.0) if push is None else push.force,
        duration=(0.1, 0.1) if push is None else push.duration,
        interval=(1.0, 1.0) if push is None else push.interval,
        mass_bodies=ids.astype(np.int64),
        mass=None if rand is None else rand.mass,
        friction=None if rand is None else rand.friction,
        motor=None if rand is None else rand.motor_strength)


def eval_pushes(character, force: float, duration: float = 0.1, interval: float = 2.0):
    """The perturbations of ``anima eval --push F``: ``force`` N for ``duration`` s every
    ``interval`` s on the root body, from a random horizontal direction."""
    from anima.spec.models import Perturbations, Push

    return Perturbations(push=Push(bodies=[character.root], force=force, duration=duration,
                                   interval=interval))


def _steps(seconds, dt: float):
    """Seconds -> whole control steps, at least one."""
    return np.maximum(1, np.round(np.asarray(seconds) / dt)).astype(np.int64)


# -- the host loop ------------------------------------------------------------


class HostPerturber:
    """Pushes and randomization of ``nsim`` simulations on a host backend."""

    def __init__(self, tab: Table, nsim: int, seed: int):
        self.tab, self.nsim = tab, int(nsim)
        self.seed(seed)

    def seed(self, seed: int) -> None:
        """Restart the stream (and forget every push and scale)."""
        n, tab = self.nsim, self.tab
        self.rng = np.random.default_rng([int(seed), PERTURB_KEY])
        self.wait = np.zeros(n, np.int64)      # control steps until the next push starts
        self.left = np.zeros(n, np.int64)      # control steps the current push still holds
        self.body = np.full(n, -1, np.int64)   # model body of the current push; -1: none
        self.force = np.zeros((n, 3))          # its force, N, world frame
        self.scales: dict[str, np.ndarray] = {}
        if tab.mass is not None:
            self.scales["mass"] = np.ones((n, tab.nbody))
        if tab.friction is not None:
            self.scales["friction"] = np.ones(n)
        if tab.motor is not None:
            self.scales["motor"] = np.ones((n, tab.njoint))
        self.pushes = 0                        # pushes begun since the seed

    def begin(self, ids: np.ndarray, backend) -> None:
        """New episodes in simulations ``ids`` (before the backend resets them): new
        scales, and the first push an interval away."""
        ids = np.asarray(ids, np.int64)
        tab, rng, k = self.tab, self.rng, ids.size
        if k == 0:
            return
        if tab.randomizes:
            drawn = {}
            if tab.mass is not None:
                drawn["mass"] = m = np.ones((k, tab.nbody))
                m[:, tab.mass_bodies] = rng.uniform(*tab.mass, (k, tab.mass_bodies.size))
            if tab.friction is not None:
                drawn["friction"] = rng.uniform(*tab.friction, k)
            if tab.motor is not None:
                drawn["motor"] = rng.uniform(*tab.motor, (k, tab.njoint))
            for name, value in drawn.items():
                self.scales[name][ids] = value
            backend.set_scales(ids, **drawn)
        if tab.pushes:
            self.wait[ids] = _steps(rng.uniform(*tab.interval, k), tab.ctrl_dt)
            self.left[ids] = 0
            self.body[ids] = -1
            self.force[ids] = 0.0

    def before_step(self, backend) -> None:
        """Begin the pushes that are due (held from this control step on)."""
        if not self.tab.pushes:
            return
        due = np.flatnonzero(self.wait <= 0)
        if due.size == 0:
            return
        tab, rng, k = self.tab, self.rng, due.size
        held = due[self.left[due] > 0]
        self._apply(held, np.zeros((held.size, 3)), self.body[held], backend)  # replaced
        body = tab.push_bodies[rng.integers(tab.push_bodies.size, size=k)]
        magnitude = rng.uniform(*tab.force, k)
        angle = rng.uniform(0.0, 2.0 * np.pi, k)
        force = magnitude[:, None] * np.stack([np.cos(angle), np.sin(angle), np.zeros(k)], -1)
        self.left[due] = _steps(rng.uniform(*tab.duration, k), tab.ctrl_dt)
        self.wait[due] = _steps(rng.uniform(*tab.interval, k), tab.ctrl_dt)
        self.body[due], self.force[due] = body, force
        self._apply(due, force, body, backend)
        self.pushes += k

    def after_step(self, backend) -> None:
        """One control step passed: remove the pushes whose time is up."""
        if not self.tab.pushes:
            return
        held = self.left > 0
        self.left[held] -= 1
        ended = np.flatnonzero(held & (self.left == 0))
        self._apply(ended, np.zeros((ended.size, 3)), self.body[ended], backend)
        self.body[ended] = -1
        self.force[ended] = 0.0
        self.wait -= 1

    @staticmethod
    def _apply(ids, force, body, backend) -> None:
        for b in np.unique(body):
            rows = body == b
            backend.apply_force(ids[rows], int(b), force[rows])

    def reapply(self, backend) -> None:
        """Hand the backend the current scales again (after its set_state)."""
        if self.scales:
            backend.set_scales(np.arange(self.nsim), **self.scales)

    def get_state(self) -> dict:
        rng = json.dumps(self.rng.bit_generator.state).encode()
        return {"rng": np.frombuffer(rng, np.uint8).copy(), "wait": self.wait.copy(),
                "left": self.left.copy(), "body": self.body.copy(), "force": self.force.copy(),
                "scales": {k: v.copy() for k, v in self.scales.items()},
                "pushes": self.pushes}

    def set_state(self, d: dict) -> None:
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = json.loads(np.asarray(d["rng"], np.uint8).tobytes())
        for name in ("wait", "left", "body"):
            setattr(self, name, np.array(d[name], np.int64))
        self.force = np.array(d["force"], float)
        self.scales = {k: np.array(v, float) for k, v in d["scales"].items()}
        self.pushes = int(d["pushes"])


# -- the device scan -----------------------------------------------------------


class DeviceState(NamedTuple):
    """The perturbations between control steps, on the device (jax arrays)."""

    key: object     # PRNG key of their own stream
    wait: object    # int32 [B]
    left: object    # int32 [B]
    body: object    # int32 [B] model body of the current push (0 when none)
    force: object   # float32 [B, 3]
    scales: dict    # "mass" [B, nbody], "friction" [B], "motor" [B, njoint], those in use


def device_init(tab: Table, key, nsim: int) -> DeviceState:
    import jax.numpy as jnp

    scales = {}
    if tab.mass is not None:
        scales["mass"] = jnp.ones((nsim, tab.nbody), jnp.float32)
    if tab.friction is not None:
        scales["friction"] = jnp.ones(nsim, jnp.float32)
    if tab.motor is not None:
        scales["motor"] = jnp.ones((nsim, tab.njoint), jnp.float32)
    zi = jnp.zeros(nsim, jnp.int32)
    return DeviceState(key, zi, zi, zi, jnp.zeros((nsim, 3), jnp.float32), scales)


def _uniform(key, r: Range, shape):
    import jax

    return jax.random.uniform(key, shape, minval=r[0], maxval=r[1])


def _device_steps(seconds, dt: float):
    import jax.numpy as jnp

    return jnp.maximum(1, jnp.round(seconds / dt)).astype(jnp.int32)


def device_begin(tab: Table, ps: DeviceState, mask) -> DeviceState:
    """New episodes in the ``mask`` [B] rows: new scales, the first push an interval away."""
    import jax
    import jax.numpy as jnp

    n = mask.shape[0]
    key, k_mass, k_fric, k_motor, k_wait = jax.random.split(ps.key, 5)
    scales = dict(ps.scales)
    if tab.mass is not None:
        drawn = jnp.ones((n, tab.nbody), jnp.float32).at[:, tab.mass_bodies].set(
            _uniform(k_mass, tab.mass, (n, tab.mass_bodies.size)))
        scales["mass"] = jnp.where(mask[:, None], drawn, scales["mass"])
    if tab.friction is not None:
        scales["friction"] = jnp.where(mask, _uniform(k_fric, tab.friction, (n,)), scales["friction"])
    if tab.motor is not None:
        scales["motor"] = jnp.where(mask[:, None], _uniform(k_motor, tab.motor, (n, tab.njoint)),
                                    scales["motor"])
    wait = jnp.where(mask, _device_steps(_uniform(k_wait, tab.interval, (n,)), tab.ctrl_dt), ps.wait)
    left = jnp.where(mask, 0, ps.left)
    force = jnp.where(mask[:, None], 0.0, ps.force)
    return ps._replace(key=key, wait=wait, left=left, force=force, scales=scales)


def device_push(tab: Table, ps: DeviceState, data):
    """Begin the pushes that are due; ``data`` with every row's push as its
    ``xfrc_applied`` (the training path applies no other external force)."""
    import jax
    import jax.numpy as jnp

    if not tab.pushes:
        return ps, data
    n = ps.wait.shape[0]
    key, k_body, k_mag, k_ang, k_dur, k_wait = jax.random.split(ps.key, 6)
    due = ps.wait <= 0
    bodies = jnp.asarray(tab.push_bodies, jnp.int32)
    body = bodies[jax.random.randint(k_body, (n,), 0, bodies.size)]
    magnitude = _uniform(k_mag, tab.force, (n,))
    angle = jax.random.uniform(k_ang, (n,), maxval=2.0 * jnp.pi)
    force = magnitude[:, None] * jnp.stack([jnp.cos(angle), jnp.sin(angle), jnp.zeros(n)], -1)
    ps = ps._replace(
        key=key,
        body=jnp.where(due, body, ps.body),
        force=jnp.where(due[:, None], force, ps.force),
        left=jnp.where(due, _device_steps(_uniform(k_dur, tab.duration, (n,)), tab.ctrl_dt), ps.left),
        wait=jnp.where(due, _device_steps(_uniform(k_wait, tab.interval, (n,)), tab.ctrl_dt), ps.wait))
    on = (ps.left > 0)[:, None]
    xfrc = jnp.zeros_like(data.xfrc_applied)
    xfrc = xfrc.at[jnp.arange(n), ps.body, :3].set(jnp.where(on, ps.force, 0.0).astype(xfrc.dtype))
    return ps, data.replace(xfrc_applied=xfrc)


def device_after(tab: Table, ps: DeviceState) -> DeviceState:
    """One control step passed (the push's force leaves xfrc_applied at the next
    :func:`device_push` once ``left`` reaches 0)."""
    import jax.numpy as jnp

    if not tab.pushes:
        return ps
    left = jnp.maximum(ps.left - 1, 0)
    return ps._replace(left=left, wait=ps.wait - 1,
                       force=jnp.where((left > 0)[:, None], ps.force, 0.0))
