"""Live play: one simulation of a trained policy per WebSocket, stepped at real time.

Each client (browser tab) gets its own :class:`PlaySession`: its own
environment (one simulation), targets and pause state, so two tabs on one run
never disturb each other; the loaded policy is shared (:func:`policy_for`,
cached per run directory and newest checkpoint). The session's methods are
blocking (physics, the policy) and are called off the event loop
(``asyncio.to_thread``); commands arrive from the socket validated
(:func:`parse_message`) and are queued, then applied by the stepping thread
before its next control step, so the environment is only touched from one
thread at a time.

Push: ``{"type": "push", "force": [fx, fy, fz]}`` in newtons is a shove: the
force acts on the root body (at its centre of mass, world frame) for PUSH_S
seconds of simulated time (whole control steps, at least one), through the
physics backend's external forces, so it pushes the same way on every backend.
A reset, or the end of the episode, ends it.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Annotated, Literal, Union

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from anima.studio.limits import MAX_MESSAGE, Malformed, load_json

MAX_PENDING = 32         # commands waiting for the next control step (a flood is refused)
PUSH_S = 0.1             # s, how long a push acts: its impulse is force * PUSH_S
MAX_FORCE = 5000.0       # N, per component
MAX_VALUE = 1e6          # |target| accepted by "set"
MESH_DIGITS = 5          # decimals of a mesh vertex sent to the page (10 µm)

Finite = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_VALUE, le=MAX_VALUE)]
Force = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_FORCE, le=MAX_FORCE)]


class _Msg(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class SetMsg(_Msg):
    type: Literal["set"]
    label: Annotated[str, Field(max_length=100)]
    value: Union[Finite, Annotated[list[Finite], Field(min_length=2, max_length=3)]]


class ReleaseMsg(_Msg):
    type: Literal["release"]
    label: Annotated[str, Field(max_length=100)] | None = None  # None: every target


class PauseMsg(_Msg):
    type: Literal["pause"]


class ResumeMsg(_Msg):
    type: Literal["resume"]


class ResetMsg(_Msg):
    type: Literal["reset"]


class PushMsg(_Msg):
    type: Literal["push"]
    force: Annotated[list[Force], Field(min_length=3, max_length=3)]


Message = Annotated[Union[SetMsg, ReleaseMsg, PauseMsg, ResumeMsg, ResetMsg, PushMsg],
                    Field(discriminator="type")]
_ADAPTER = TypeAdapter(Message)
TYPES = ("set", "release", "pause", "resume", "reset", "push")


class BadMessage(ValueError):
    pass


def parse_message(raw: str | bytes, max_bytes: int = MAX_MESSAGE) -> BaseModel:
    """One incoming message -> its model, or BadMessage with a one-line reason. (The
    server refuses a message over ``max_bytes``, ``Limits.message_bytes``, before
    reading it; the check here holds under any server.)"""
    size = len(raw.encode() if isinstance(raw, str) else raw)
    if size > max_bytes:
        raise BadMessage(f"message too large: {size} bytes (at most {max_bytes})")
    try:
        data = load_json(raw)
    except Malformed as err:
        raise BadMessage(f"message is {err}") from None
    if not isinstance(data, dict):
        raise BadMessage("message must be a JSON object with a \"type\"")
    if data.get("type") not in TYPES:
        raise BadMessage(f"type: must be one of {', '.join(TYPES)} (got {data.get('type')!r})")
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"][1:]) or "message"  # drop the union tag
        return_msg = f"{loc}: {err['msg']}"
        raise BadMessage(return_msg) from None


# -- policies, shared between sessions ---------------------------------------

_POLICIES: dict[tuple[str, str], object] = {}
_POLICY_LOCK = threading.Lock()


def policy_for(run_dir: Path):
    """The run's policy (newest checkpoint), loaded once per checkpoint."""
    from anima import policy as policy_lib

    ck = run_dir / "checkpoints"
    newest = max((p.name for p in ck.iterdir()), default="") if ck.is_dir() else ""
    key = (str(run_dir), newest)
    with _POLICY_LOCK:
        pol = _POLICIES.get(key)
        if pol is None:
            pol = policy_lib.load(run_dir)
            for k in [k for k in _POLICIES if k[0] == key[0]]:
                del _POLICIES[k]
            _POLICIES[key] = pol
        return pol


# -- environments, reused between sessions -------------------------------------

# Building an Env (its model, its compiled step) takes seconds on a small machine; a
# session that ends gives its Env back here and the next session of the same policy
# takes it (a reconnect, a tab reopened), reset to a fresh start (seed 0, no holds).
POOL_PER_POLICY = 2
POOL_MAX = 6  # environments kept in all (the least recently returned closed first)
_ENV_POOL: dict[int, tuple[object, list]] = {}  # id(policy) -> (policy, [Env]), oldest first
_POOL_LOCK = threading.Lock()


def _take_env(pol):
    from anima.env import Env

    stale = []
    env = None
    with _POOL_LOCK:
        live = {id(p) for p in _POLICIES.values()} | {id(pol)}
        for k in [k for k in _ENV_POOL if k not in live]:  # a replaced checkpoint's
            stale.extend(_ENV_POOL.pop(k)[1])
        entry = _ENV_POOL.get(id(pol))
        if entry is not None and entry[1]:
            env = entry[1].pop()
            if not entry[1]:
                del _ENV_POOL[id(pol)]
    for e in stale:
        e.close()
    if env is None:
        from anima.evaluate import unlocked  # a run whose locks faded plays without them

        return Env(unlocked(pol.spec), nsim=1, seed=0)
    env.hold_targets(None)
    return env


def _give_env(pol, env) -> None:
    drop = [env]
    with _POOL_LOCK:
        entry = _ENV_POOL.pop(id(pol), None) or (pol, [])
        if entry[0] is pol and len(entry[1]) < POOL_PER_POLICY:
            entry[1].append(env)
            drop = []
        _ENV_POOL[id(pol)] = entry  # most recently returned last
        while sum(len(e[1]) for e in _ENV_POOL.values()) > POOL_MAX:
            oldest = next(k for k, e in _ENV_POOL.items() if e[1])
            drop.append(_ENV_POOL[oldest][1].pop(0))
            if not _ENV_POOL[oldest][1]:
                del _ENV_POOL[oldest]
    for e in drop:
        e.close()


# -- geoms ------------------------------------------------------------------

_GEOM_TYPES = {int(v): k[len("mjGEOM_"):].lower() for k, v in mujoco.mjtGeom.__members__.items()}


def geoms(model, data=None) -> list[dict]:
    """Every geom of the model: type, size, body (name, or None for a static body drawn at
    its world pose given here), local pos and quat (w, x, y, z) relative to the body, rgba."""
    out = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        moving = b != 0 and int(model.body_weldid[b]) != 0 or b != 0 and model.body_mocapid[b] >= 0
        entry = {
            "name": model.geom(g).name or None,
            "type": _GEOM_TYPES.get(int(model.geom_type[g]), str(int(model.geom_type[g]))),
            "size": [float(x) for x in model.geom_size[g]],
            "body": model.body(b).name if moving else None,
            "pos": [float(x) for x in model.geom_pos[g]],
            "quat": [float(x) for x in model.geom_quat[g]],
            "rgba": [float(x) for x in model.geom_rgba[g]],
        }
        if not moving and data is not None:  # static: its world placement
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, data.geom_xmat[g])
            entry["pos"] = [float(x) for x in data.geom_xpos[g]]
            entry["quat"] = [float(x) for x in q]
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_MESH:
            entry["mesh"] = model.mesh(int(model.geom_dataid[g])).name
        out.append(entry)
    return out


def meshes(model) -> dict[str, dict]:
    """The mesh of every mesh geom, by name: {"vertices": [x, y, z, ...], "faces": [i,
    j, k, ...]} (flat lists, vertices in metres rounded to MESH_DIGITS). The vertices
    are in the frame of the geoms that use the mesh: MuJoCo moves a mesh's vertices to
    its centre and principal axes and each geom's pos and quat by as much."""
    out = {}
    for g in range(model.ngeom):
        if int(model.geom_type[g]) != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        m = int(model.geom_dataid[g])
        if model.mesh(m).name in out:
            continue  # another geom's mesh too
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        out[model.mesh(m).name] = {
            "vertices": [round(float(x), MESH_DIGITS) for x in model.mesh_vert[v0:v0 + nv].ravel()],
            "faces": [int(i) for i in model.mesh_face[f0:f0 + nf].ravel()],
        }
    return out


def describe_model(model, data, bodies) -> dict:
    """What a 3D page needs to draw a model (the 'hello' message's model part): its
    geoms (static ones placed as in ``data``), the meshes they use, the streamed bodies."""
    return {"geoms": geoms(model, data), "meshes": meshes(model), "bodies": list(bodies)}


def model_description(env) -> dict:
    """What a 3D page needs to draw the character and scene (the 'hello' message's body)."""
    data = mujoco.MjData(env.model)
    data.qpos[:] = env.layout.qpos0
    mujoco.mj_forward(env.model, data)
    return describe_model(env.model, data, env.spec.character_desc.bodies)


def items(spec) -> list[dict]:
    """The real-time items a page steers: label, kind, range, generation."""
    out = [{"label": i.label, "kind": "scalar", "min": i.min, "max": i.max,
            "generation": i.generation} for i in spec.realtime_info]
    out += [{"label": p.label, "kind": "position", "min": list(p.min), "max": list(p.max),
             "generation": p.generation, "horizontal_only": p.horizontal_only}
            for p in spec.realtime_positions]
    return out


def hello(pol, env) -> dict:
    """The 'hello' of a live simulation of ``pol`` in ``env``: the model to draw and what
    can be steered (the studio's Play tab; a web export's page reads the same)."""
    return {"type": "hello", "ctrl_dt": env.ctrl_dt, "step": int(pol.step),
            "items": items(pol.spec), "channels": list(env.channel_names),
            "push": {"impulse_s": PUSH_S, "max_force": MAX_FORCE},
            **model_description(env)}


# -- one live simulation ----------------------------------------------------

class PlaySession:
    """One simulation of ``pol`` (a loaded Policy); blocking methods, one stepping thread."""

    def __init__(self, pol):
        self.pol = pol
        self.spec = pol.spec
        self.env = _take_env(pol)
        self.dt = self.env.ctrl_dt
        self.scalars = [i.label for i in self.spec.realtime_info]
        self.positions = {p.label: p for p in self.spec.realtime_positions}
        self.holds: dict[str, float] = {}
        self.paused = False
        self.t = 0.0          # simulated seconds in the current episode
        self.steps = 0        # control steps since the session started
        self.episodes = 0
        self.falls = 0
        self._pending: list = []
        self._lock = threading.Lock()   # the command queue
        self._busy = threading.Lock()   # the environment (a step, or closing)
        self._last_info = None
        self._push_steps = 0  # control steps the current push still acts
        self.obs = self.env.reset(seed=0)
        self._ids = np.asarray(self.env.layout.body_ids)
        self._root = int(self._ids[self.env.static.root])  # the model id of the root body
        self._names = list(self.spec.character_desc.bodies)

    # -- commands (from the event loop) ---------------------------------------

    def check(self, msg) -> None:
        """Raise BadMessage for a well-formed message this run cannot take (an unknown label)."""
        if isinstance(msg, SetMsg):
            self._holds_of(msg)
        elif isinstance(msg, ReleaseMsg) and msg.label is not None:
            if msg.label not in self.scalars and msg.label not in self.positions and \
                    msg.label not in self.env.channel_names:
                raise BadMessage(f"label: not a real-time item of this run ({self._known()})")

    def submit(self, msg) -> None:
        """Queue ``msg`` for the next control step; BadMessage when it cannot be taken
        (or MAX_PENDING commands are waiting already)."""
        self.check(msg)
        with self._lock:
            if len(self._pending) >= MAX_PENDING:
                raise BadMessage(f"too many commands waiting ({MAX_PENDING}): wait for the next frame")
            self._pending.append(msg)

    def _known(self) -> str:
        labels = self.scalars + list(self.positions)
        return f"its real-time labels: {', '.join(labels)}" if labels else "it has no real-time items"

    def _holds_of(self, msg: SetMsg) -> dict[str, float]:
        label, value = msg.label, msg.value
        vec = value if isinstance(value, list) else None
        if label in self.scalars:
            if vec is not None:
                raise BadMessage(f"value: {label} is a scalar: give one number")
            return {label: float(value)}
        if label in self.positions:
            item = self.positions[label]
            if vec is None:
                raise BadMessage(f"value: {label} is a position: give [x, y, z] "
                                 f"(or [x, y] for a horizontal target), or set {label}.x")
            if len(vec) == 2:
                if not item.horizontal_only:
                    raise BadMessage(f"value: {label} is not horizontal_only: give [x, y, z]")
                return {f"{label}.x": vec[0], f"{label}.y": vec[1]}
            return {f"{label}.{c}": float(v) for c, v in zip("xyz", vec)}
        base, _, coord = label.rpartition(".")
        if base in self.positions and coord in ("x", "y", "z"):
            if vec is not None:
                raise BadMessage(f"value: {label} is one coordinate: give one number")
            return {label: float(value)}
        raise BadMessage(f"label: {label!r} is not a real-time item of this run ({self._known()})")

    # -- stepping (off the event loop) ----------------------------------------

    def _apply(self, msg) -> None:
        if isinstance(msg, SetMsg):
            self.holds.update(self._holds_of(msg))
            self.env.hold_targets(self.holds)
        elif isinstance(msg, ReleaseMsg):
            if msg.label is None:
                self.holds.clear()
            else:
                self.holds = {k: v for k, v in self.holds.items()
                              if k != msg.label and k.rpartition(".")[0] != msg.label}
            self.env.hold_targets(self.holds)
        elif isinstance(msg, PauseMsg):
            self.paused = True
        elif isinstance(msg, ResumeMsg):
            self.paused = False
        elif isinstance(msg, ResetMsg):
            self.obs = self.env.reset()
            self.t = 0.0
            self._last_info = None
            self._push_steps = 0
        elif isinstance(msg, PushMsg):
            self._push(msg.force)

    def _push(self, force) -> None:
        """Start a push: ``force`` on the root body for PUSH_S seconds."""
        self.env.backend.apply_force([0], self._root, force)
        self._push_steps = max(1, round(PUSH_S / self.dt))

    def _push_stepped(self, episode_ended: bool) -> None:
        """After a control step: end the push once it has acted long enough (a new
        episode starts without one: the reset cleared it)."""
        if self._push_steps == 0:
            return
        self._push_steps = 0 if episode_ended else self._push_steps - 1
        if self._push_steps == 0 and not episode_ended:
            self.env.backend.apply_force([0], self._root, np.zeros(3))

    def advance(self) -> dict:
        """Apply the queued commands, then one control step unless paused; the frame."""
        with self._busy:  # close() waits for a step still running in its worker thread
            if self.env is None:
                raise RuntimeError("the session is closed")
            return self._advance()

    def _advance(self) -> dict:
        with self._lock:
            pending, self._pending = self._pending, []
        for msg in pending:
            self._apply(msg)
        events = []
        if not self.paused:
            obs, _, terminated, truncated, info = self.env.step(self.pol.act(self.obs))
            self.obs = obs
            self.steps += 1
            self.t += self.dt
            self._last_info = info
            self._push_stepped(bool(terminated[0] or truncated[0]))
            if terminated[0] or truncated[0]:
                self.episodes += 1
                self.falls += int(terminated[0])
                why = "fell" if terminated[0] else ("diverged" if info["diverged"][0] else "time limit")
                events.append({"episode_end": why, "after_s": round(self.t, 3)})
                self.t = 0.0
        return self.frame(events)

    def frame(self, events=()) -> dict:
        raw = self.env.backend.raw()
        pos = raw.xpos[0, self._ids]
        quat = raw.xquat[0, self._ids]
        bodies = {n: [round(float(v), 5) for v in (*pos[i], *quat[i])] for i, n in enumerate(self._names)}
        info = self._last_info
        chan = list(self.env.channel_names)
        if info is not None:
            tgt, val = info["targets"][0], info["values"][0]
        else:  # after a reset, before a step: the state's targets, values unknown yet
            tgt = np.asarray(self.env.state.target)[0]
            val = np.full(len(chan), np.nan)
        tgt = np.array(tgt, float)
        for k, name in enumerate(chan):  # a held target shows at once, even while paused
            if name in self.holds:
                tgt[k] = self.holds[name]
        targets, values = self._by_item(tgt), self._by_item(val)
        return {"type": "frame", "t": round(self.t, 4), "step": self.steps, "paused": self.paused,
                "bodies": bodies, "targets": targets, "values": values,
                "held": sorted(self.holds), "episodes": self.episodes, "falls": self.falls,
                "events": list(events)}

    def _by_item(self, arr) -> dict:
        out, k = {}, 0
        for label in self.scalars:
            out[label] = _num(arr[k])
            k += 1
        for label in self.positions:
            out[label] = [_num(v) for v in arr[k:k + 3]]
            k += 3
        return out

    def hello(self) -> dict:
        """The first message: the model to draw and what can be steered."""
        return hello(self.pol, self.env)

    def close(self) -> None:
        """End the session: its Env goes back to the pool (or is closed)."""
        with self._busy:
            env, self.env = self.env, None
        if env is not None:
            _give_env(self.pol, env)


def _num(v) -> float | None:
    v = float(v)
    return round(v, 5) if math.isfinite(v) else None
