"""``anima export RUN_DIR --web OUT``: a trained run as a static web page.

The folder runs the character in a browser with no server: MuJoCo's WebAssembly
build steps the physics, ONNX Runtime Web runs ``policy.onnx``, three.js draws::

    OUT/index.html, assets/  the page (anima/studio/static_export, built by `make web`)
    OUT/scene.xml            the model as anima.physics.model.build compiles the run's
                             spec (character, scene, locks; a run whose locks faded out
                             without them), assets it reads under OUT/model/
    OUT/policy.onnx          the step graph (below)
    OUT/anima-web.json       the manifest: sizes, timing, the initial state, the real-time
                             channels, the loop, and the studio's 'hello' (docs/web-export.md)

The step graph is everything between MuJoCo's arrays and its controls, so that the
page computes exactly what training computed without a copy of it in TypeScript: the
labels, the heading-frame observation and its normalization, the policy, the symmetry
expansion, the PD targets and torque limits. It is traced from the same JAX functions
the environment runs (:func:`anima.env.make_frame`, ``_channels``, ``_observe``,
:func:`anima.env.fell`, :func:`anima.ppo.networks.deterministic_action`,
:func:`anima.env.controls`) and converted by :mod:`anima.jaxpr_onnx`; float32,
batch N first::

    inputs   qpos [N, nq], qvel [N, nv], xpos [N, nbody, 3], xquat [N, nbody, 4],
             xipos [N, nbody, 3], cvel [N, nbody, 6], subtree_com [N, nbody, 3],
             sensordata [N, nsensordata], actuator_force [N, nu]   MjData's fields
             target [N, C]        the real-time targets, channels in Env order
    outputs  obs [N, obs_dim]     the observation
             actions [N, NA]      the full action in [-1, 1], symmetry expanded
             ctrl [N, nu]         data.ctrl: PD targets (rad) of the character's
                                  actuators, 0 for any other
             force_limit [N, nu]  actuator_forcerange = [-l, l]: strength x torque limit
             values [N, C]        each channel's current value
             fallen [N]           1.0 when the termination rules end the episode as a fall

Every input stays an input, used or not, so the contract does not change with the spec.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from anima.errors import UsageError

FORMAT = "anima-web"
FORMAT_VERSION = 1
PAGE = Path(__file__).parent / "studio" / "static_export"
SIZE_BUDGET = 20_000_000  # bytes: a shipped preset's folder
MANIFEST, GRAPH, SCENE, ASSETS = "anima-web.json", "policy.onnx", "scene.xml", "model"
RAW_INPUTS = ("qpos", "qvel", "xpos", "xquat", "xipos", "cvel", "subtree_com", "sensordata",
              "actuator_force")
OUTPUTS = ("obs", "actions", "ctrl", "force_limit", "values", "fallen")
# The page's loop, as anima.env.Env.step and anima.physics.cpu.CpuBackend run it
LOOP = {
    "reset": ["mj_resetDataKeyframe(model, data, keyframe 'init': init.qpos, init.qvel, ctrl 0)",
              "mj_step1 (positions, velocities and their sensors at the new state)"],
    "control_step": ["run policy.onnx on the arrays and the held targets",
                     "actuator_forcerange[i] = [-force_limit[i], force_limit[i]]; ctrl = ctrl",
                     "mj_step, substeps times", "mj_step1",
                     "run policy.onnx again: the episode ends if fallen > 0, if max_steps "
                     "control steps have passed since the reset, or if the state diverged "
                     "(|qpos| > qpos_abs_max, |qvel| > qvel_abs_max, or not finite): reset"],
}


# -- the step graph --------------------------------------------------------------

def graph_inputs(lay, n_channels: int) -> list[tuple[str, tuple, type]]:
    """(name, shape, dtype) of the step graph's inputs."""
    nb = lay.nbody
    shapes = {"qpos": (lay.nq,), "qvel": (lay.nv,), "xpos": (nb, 3), "xquat": (nb, 4),
              "xipos": (nb, 3), "cvel": (nb, 6), "subtree_com": (nb, 3),
              "sensordata": (lay.nsensordata,), "actuator_force": (lay.nu,),
              "target": (n_channels,)}
    return [(name, ("N",) + shape, np.float32) for name, shape in shapes.items()]


def _by_actuator(lay) -> np.ndarray:
    """(nu,) int: the DoF slot of each actuator, n_dof (a zero column) for any other."""
    n_dof = len(lay.actuator_ids)
    slot = np.full(lay.nu, n_dof, np.int32)
    slot[np.asarray(lay.actuator_ids)] = np.arange(n_dof)
    return slot


def step_function(pol, st):
    """The page's step as one pure function of MuJoCo's arrays and the targets (traced)."""
    import jax.numpy as jnp

    from anima import env as env_lib
    from anima.physics import RawState
    from anima.ppo import networks

    lay = st.layout
    slot = _by_actuator(lay)
    dof_limit = np.asarray(lay.torque_limit, np.float32)[lay.dof_joint]

    def step(qpos, qvel, xpos, xquat, xipos, cvel, subtree_com, sensordata, actuator_force,
             target):
        raw = RawState(qpos, qvel, xpos, xquat, xipos, cvel, subtree_com, sensordata,
                       actuator_force, time=None)
        # no label the graph reads takes the last action (_refuse_action_readers)
        unused = jnp.zeros((qpos.shape[0], st.actions.full_dim), jnp.float32)
        frame = env_lib.make_frame(raw, st, unused, unused)
        scalars, positions, values = env_lib._channels(st, frame)
        obs = env_lib._observe(st, frame, scalars, positions, target)
        action = networks.deterministic_action(pol.policy_apply, pol.params, pol.normalizer, obs)
        full, pd_target, strength = env_lib.controls(st, action)
        torque = jnp.clip(strength, 0.0, 1.0)[:, lay.dof_joint] * dof_limit  # CpuBackend.step
        pad = jnp.zeros((qpos.shape[0], 1), jnp.float32)
        ctrl = jnp.concatenate([pd_target, pad], -1)[:, slot]
        force_limit = jnp.concatenate([torque, pad], -1)[:, slot]
        return obs, full, ctrl, force_limit, values, env_lib.fell(st, frame).astype(jnp.float32)

    return step


def _reads_action(st, label: str) -> bool:
    """Whether ``label``'s value depends on the frame's last action (its jaxpr, traced)."""
    import jax
    import jax.numpy as jnp
    from jax.extend import core as jcore

    from anima import env as env_lib
    from anima import labels as labels_lib
    from anima.physics import RawState

    lay = st.layout
    raw = RawState(*(jnp.zeros((1,) + s[1:]) for _, s, _ in graph_inputs(lay, 0)[:-1]), time=None)
    closed = jax.make_jaxpr(lambda a: labels_lib.read(label, env_lib.make_frame(raw, st, a, a)))(
        jnp.zeros((1, st.actions.full_dim), jnp.float32))
    dep = set(closed.jaxpr.invars)
    for eqn in closed.jaxpr.eqns:  # an equation reading a dependent value makes dependent ones
        if any(not isinstance(v, jcore.Literal) and v in dep for v in eqn.invars):
            dep.update(eqn.outvars)
    return any(v in dep for v in closed.jaxpr.outvars if not isinstance(v, jcore.Literal))


def _refuse_action_readers(st) -> None:
    """The page feeds the graph MuJoCo's arrays only: a real-time item or a termination
    label that reads the last action (ActionRate) cannot be computed there."""
    read = [("realtime_info", lab) for lab in st.scalar_labels] + \
        [("realtime_positions", lab) for lab in st.position_labels]
    if st.head_below is not None:
        read.append(("termination.head_below", "HeadHeightRelFeet"))
    for field, lab in read:
        if _reads_action(st, lab):
            raise UsageError(f"{field}: {lab} reads the last action, which a web page does not "
                             "feed the policy (--web takes labels of the simulation state only)")


def step_graph(pol, st):
    """The step graph of ``pol`` (ONNX ModelProto) over the environment constants ``st``."""
    from anima import jaxpr_onnx

    _refuse_action_readers(st)
    return jaxpr_onnx.convert(
        step_function(pol, st), graph_inputs(st.layout, st.targets.size), OUTPUTS,
        name="anima_step", doc=f"anima web step graph, policy step {pol.step}",
        props={"format": FORMAT, "format_version": str(FORMAT_VERSION), "step": str(pol.step)})


# -- the model -------------------------------------------------------------------

def _asset_elements(spec: mujoco.MjSpec):
    """(element, the compiler folder its file is read from) of every asset read from a file."""
    for kind, folder in (("meshes", spec.meshdir), ("hfields", spec.meshdir),
                         ("skins", spec.meshdir), ("textures", spec.texturedir)):
        for element in getattr(spec, kind):
            if element.file:
                yield element, folder


def relocate_assets(spec: mujoco.MjSpec, folder: Path) -> list[str]:
    """Copy every file the spec's assets read into ``folder``/model/ and point the spec at
    the copies (relative to ``folder``, where the MJCF will lie); returns their names."""
    base = Path(spec.modelfiledir)
    names = []
    for i, (element, where) in enumerate(list(_asset_elements(spec))):
        src = Path(element.file)
        src = src if src.is_absolute() else base / (where or "") / src
        name = f"{i}_{src.name}"
        (folder / ASSETS).mkdir(exist_ok=True)
        shutil.copyfile(src, folder / ASSETS / name)
        element.file = name
        names.append(name)
    spec.meshdir = spec.texturedir = ASSETS
    spec.modelfiledir = str(folder)
    return names


def _model_arrays(m: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every numeric field of a model: its arrays, and those of ``opt`` and ``stat``."""
    out = {}
    for prefix, obj in (("", m), ("opt.", m.opt), ("stat.", m.stat)):
        for name in dir(obj):
            value = getattr(obj, name, None) if not name.startswith("_") else None
            if isinstance(value, (np.ndarray, float, int)) and not isinstance(value, bool):
                out[prefix + name] = np.asarray(value)
    return out


def model_patches(built: mujoco.MjModel, loaded: mujoco.MjModel) -> dict[str, list]:
    """The fields in which the model loaded from the written MJCF differs from the built
    one, with the built values: MuJoCo writes numbers to 6 significant digits, and a
    connect lock's world anchor (set after compiling) is no MJCF attribute. The page
    writes them into its model after loading it. Sizes that differ are a ValueError."""
    want, got = _model_arrays(built), _model_arrays(loaded)
    out = {}
    for name, value in want.items():
        if got[name].shape != value.shape:
            raise ValueError(f"the written MJCF changes the model's {name} shape "
                             f"{value.shape} -> {got[name].shape}")
        if not np.array_equal(got[name], value, equal_nan=True):
            out[name] = value.ravel().tolist()
    return out


def apply_patches(m: mujoco.MjModel, patches: dict[str, list]) -> None:
    """Write :func:`model_patches`' values into ``m`` (what the page does after loading)."""
    for name, values in patches.items():
        obj, _, field = name.rpartition(".")
        holder = getattr(m, obj) if obj else m
        current = getattr(holder, field)
        if isinstance(current, np.ndarray):
            current[...] = np.asarray(values, current.dtype).reshape(current.shape)
        else:
            setattr(holder, field, type(current)(values[0]))


def _compose(spec):
    from anima.physics.model import compose

    return compose(spec.character_desc, scene=spec.scene.type, scene_options=spec.scene.options,
                   pose_deg=spec.initial_pose, locks=spec.locks, sim_dt=spec.physics.sim_dt)


def write_scene(spec, folder: Path) -> dict[str, list]:
    """``folder``/scene.xml (and its assets) of ``spec`` (as evaluated: see
    :func:`anima.evaluate.unlocked`); returns the model patches. The written model is
    reloaded and checked: the same sizes and qpos0, and once patched the same numbers."""
    mj_spec, built, lay = _compose(spec)
    relocate_assets(mj_spec, folder)
    (folder / SCENE).write_text(mj_spec.to_xml())
    loaded = mujoco.MjModel.from_xml_path(str(folder / SCENE))
    sizes = ("nq", "nv", "nu", "nbody", "nsensordata", "nkey")
    if any(getattr(loaded, s) != getattr(built, s) for s in sizes) or \
            not np.array_equal(loaded.qpos0, built.qpos0):
        raise AssertionError("the written scene.xml does not reload to the built model")
    patches = model_patches(built, loaded)
    apply_patches(loaded, patches)
    if model_patches(built, loaded):
        raise AssertionError("the model patches do not restore the built model")
    return patches


# -- the manifest ----------------------------------------------------------------

def play_env(pol):
    """The environment the studio plays ``pol`` in (one simulation, seed 0), reset."""
    from anima.env import Env
    from anima.evaluate import unlocked

    env = Env(unlocked(pol.spec), nsim=1, seed=0)
    env.reset(seed=0)
    return env


def channel_defaults(env) -> list[float]:
    """The target of each channel after :func:`play_env`'s reset: where the studio's
    play starts them, and where the page holds them until the user moves one."""
    return np.asarray(env.state.target, float)[0].tolist()


def manifest(pol, env, patches: dict[str, list]) -> dict:
    """anima-web.json: what the page needs beside the graph and the model."""
    from anima.physics.cpu import QPOS_MAX, QVEL_MAX
    from anima.studio.play import hello

    lay, st, spec = env.layout, env.static, env.spec
    char = spec.character_desc
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "mujoco_python": mujoco.__version__, "step": int(pol.step),
        "ctrl_dt": env.ctrl_dt, "sim_dt": spec.physics.sim_dt, "substeps": env.substeps,
        "nq": lay.nq, "nv": lay.nv, "nu": lay.nu, "nbody": lay.nbody,
        "nsensordata": lay.nsensordata,
        "init": {"qpos": lay.qpos0.tolist(), "qvel": lay.qvel0.tolist()},
        "max_seconds": spec.termination.max_seconds, "max_steps": st.max_steps,
        "channels": list(env.channel_names),
        "channel_defaults": channel_defaults(env),
        "body_ids": {b: int(i) for b, i in zip(char.bodies, lay.body_ids)},
        "follow_body": char.root,
        "diverged": {"qpos_abs_max": QPOS_MAX, "qvel_abs_max": QVEL_MAX},
        "scene": {"file": SCENE, "keyframe": "init", "patches": patches},
        "graph": {"file": GRAPH,
                  "inputs": [{"name": n, "shape": list(s)} for n, s, _ in
                             graph_inputs(lay, st.targets.size)],
                  "outputs": list(OUTPUTS), "obs_dim": env.obs_dim,
                  "action_names": list(st.actions.full_names)},
        "loop": LOOP,
        "hello": hello(pol, env),
    }


# -- the folder ------------------------------------------------------------------

def check_page() -> None:
    if not (PAGE / "index.html").is_file():
        raise UsageError(f"the web page is not built ({PAGE} is missing): run `make web`")


def check_out(out: Path, force: bool) -> None:
    """OUT may be new, an empty folder, or (``force``) a folder to replace."""
    if not out.parent.is_dir():
        raise UsageError(f"--web {out}: folder {out.parent} does not exist")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--web {out}: is a file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UsageError(f"--web {out}: the folder is not empty (--force replaces it)")


def folder_size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def _fill(pol, folder: Path) -> None:
    """Everything of the export, written into the (new, empty) ``folder``."""
    import onnx

    env = play_env(pol)
    try:
        patches = write_scene(env.spec, folder)
        onnx.save_model(step_graph(pol, env.static), folder / GRAPH)
        data = manifest(pol, env, patches)
    finally:
        env.close()
    (folder / MANIFEST).write_text(json.dumps(data) + "\n")
    shutil.copytree(PAGE, folder, dirs_exist_ok=True)


def export_web(run_dir, out, force: bool = False) -> Path:
    """Write the web export of ``run_dir``'s policy into the folder ``out``: built beside
    it (OUT.tmp-XXXX) and renamed into place, so OUT is never half written."""
    from anima import policy as policy_lib

    out = Path(out)
    check_out(out, force)
    check_page()
    pol = policy_lib.load(run_dir)
    tmp = Path(tempfile.mkdtemp(prefix=f"{out.name}.tmp-", dir=out.parent))
    tmp.chmod(0o755)  # a folder to serve, not mkdtemp's private one
    try:
        _fill(pol, tmp)
        _replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _replace(new: Path, out: Path) -> None:
    """Rename ``new`` to ``out``; a folder already there is moved aside, then removed."""
    if not out.exists():
        os.replace(new, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f"{out.name}.old-", dir=out.parent))
    os.replace(out, old / out.name)
    os.replace(new, out)
    shutil.rmtree(old, ignore_errors=True)


def cli(args) -> int:
    start = time.perf_counter()
    out = export_web(args.run_dir, args.web, force=args.force)
    size = folder_size(out)
    over = f", over the {SIZE_BUDGET / 1e6:.0f} MB budget" if size > SIZE_BUDGET else ""
    print(f"wrote {out}/ ({size / 1e6:.1f} MB{over}; {time.perf_counter() - start:.0f} s): "
          f"open {out}/index.html through a web server (python -m http.server -d {out})")
    return 0
