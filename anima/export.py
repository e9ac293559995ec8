"""``anima export DIR --onnx FILE``: a trained policy as an ONNX model.

The model is the deterministic policy with everything around it baked in, so
a game engine feeds it the observation vector and drives the character's PD
controllers with what comes out, nothing else to know::

    obs      float32 [N, obs_dim]  the observation (anima.observations layout)
      -> normalize: clip((obs - mean) / sqrt(var + 1e-8), -10, 10)
      -> MLP: (MatMul, Add, x * sigmoid(x)) per hidden layer, then MatMul, Add
      -> clip(-1, 1)                                 the policy's reduced action
      -> symmetry expansion: full = reduced[:, index] * sign
    actions   float32 [N, 39]  the full action, normalized to [-1, 1]: the 26 DoF
                               targets then the 13 joint strengths (Env.step's input
                               after expansion)
    targets   float32 [N, 26]  PD targets in radians: lo + (a + 1) / 2 * (hi - lo)
    strengths float32 [N, 13]  joint strengths in [0, 1]: (a + 1) / 2, the fraction
                               of each joint's torque limit

The JSON sidecar FILE.json names every slot (see docs/using.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from anima.errors import UsageError
from anima.jaxpr_onnx import IR_VERSION, OPSET, Graph

FORMAT = "anima-policy-onnx"
FORMAT_VERSION = 1


def _dense_layers(params) -> list[tuple[np.ndarray, np.ndarray]]:
    layers = params["policy"]["params"]
    names = sorted(layers, key=lambda n: int(n.rsplit("_", 1)[1]))
    return [(np.asarray(layers[n]["kernel"], np.float32), np.asarray(layers[n]["bias"], np.float32))
            for n in names]


def _dof_ranges(spec) -> tuple[np.ndarray, np.ndarray]:
    from anima.evaluate import unlocked
    from anima.physics.model import build

    spec = unlocked(spec)  # a run whose locks faded out is deployed without them
    _, lay = build(spec.character_desc, scene=spec.scene.type, scene_options=spec.scene.options,
                   pose_deg=spec.initial_pose, locks=spec.locks, sim_dt=spec.physics.sim_dt)
    return lay.dof_range[:, 0].astype(np.float32), lay.dof_range[:, 1].astype(np.float32)


def _normalized_obs(g: Graph, normalizer) -> str:
    """obs -> clip((obs - mean) / sqrt(var + eps), -OBS_CLIP, OBS_CLIP)."""
    from anima.ppo.networks import NORM_EPS, OBS_CLIP

    mean = np.asarray(normalizer.mean, np.float32)
    std = np.sqrt(np.asarray(normalizer.var, np.float32) + np.float32(NORM_EPS))
    x = g.node("Sub", ["obs", g.const("norm_mean", mean)], "obs_centered")
    x = g.node("Div", [x, g.const("norm_std", std.astype(np.float32))], "obs_scaled")
    return g.node("Clip", [x, g.const("obs_clip_lo", np.float32(-OBS_CLIP)),
                           g.const("obs_clip_hi", np.float32(OBS_CLIP))], "obs_normalized")


def _mlp(g: Graph, x: str, layers: list[tuple[np.ndarray, np.ndarray]]) -> str:
    """The policy MLP: x @ W + b per layer, swish (x * sigmoid(x)) between layers."""
    for i, (w, b) in enumerate(layers):
        x = g.node("MatMul", [x, g.const(f"dense{i}_kernel", w)], f"dense{i}_matmul")
        x = g.node("Add", [x, g.const(f"dense{i}_bias", b)], f"dense{i}")
        if i < len(layers) - 1:
            s = g.node("Sigmoid", [x], f"dense{i}_sigmoid")
            x = g.node("Mul", [x, s], f"dense{i}_swish")
    return x


def _full_actions(g: Graph, x: str, acts) -> str:
    """The policy's reduced action clipped to [-1, 1], expanded by the symmetry layout:
    full = reduced[:, index] * sign (the output "actions")."""
    x = g.node("Clip", [x, g.const("act_lo", np.float32(-1.0)), g.const("act_hi", np.float32(1.0))],
               "policy_action")
    x = g.node("Gather", [x, g.const("expand_index", acts.index.astype(np.int64))], "expanded",
               axis=1)
    return g.node("Mul", [x, g.const("expand_sign", acts.sign.astype(np.float32))], "actions")


def _pd_commands(g: Graph, full: str, lo: np.ndarray, hi: np.ndarray, n_dof: int,
                 n_full: int) -> None:
    """The outputs "targets" (lo + (a + 1) / 2 * (hi - lo) of the DoF slots, radians) and
    "strengths" ((a + 1) / 2 of the strength slots)."""
    half = g.const("half", np.float32(0.5))
    plus1 = g.node("Add", [full, g.const("one", np.float32(1.0))], "actions_plus1")
    unit = g.node("Mul", [plus1, half], "unit")
    u_dof = g.node("Gather", [unit, g.const("dof_slots", np.arange(n_dof, dtype=np.int64))],
                   "unit_dof", axis=1)
    scaled = g.node("Mul", [u_dof, g.const("dof_span", (hi - lo).astype(np.float32))], "dof_scaled")
    g.node("Add", [scaled, g.const("dof_lo", lo)], "targets")
    g.node("Gather", [unit, g.const("strength_slots", np.arange(n_dof, n_full, dtype=np.int64))],
           "strengths", axis=1)


def build_model(pol, doc: str = ""):
    """The ONNX ModelProto of ``pol`` (a :class:`anima.policy.Policy`)."""
    import onnx
    from onnx import TensorProto, helper

    n_dof = pol.spec.character_desc.n_dof
    n_full = pol.actions.full_dim
    lo, hi = _dof_ranges(pol.spec)
    g = Graph()
    x = _mlp(g, _normalized_obs(g, pol.normalizer), _dense_layers(pol.params))
    full = _full_actions(g, x, pol.actions)
    _pd_commands(g, full, lo, hi, n_dof, n_full)

    f32 = TensorProto.FLOAT
    graph = helper.make_graph(
        g.nodes, "anima_policy",
        inputs=[helper.make_tensor_value_info("obs", f32, ["N", pol.obs_dim])],
        outputs=[helper.make_tensor_value_info("targets", f32, ["N", n_dof]),
                 helper.make_tensor_value_info("strengths", f32, ["N", n_full - n_dof]),
                 helper.make_tensor_value_info("actions", f32, ["N", n_full])],
        initializer=g.initializers)
    model = helper.make_model(graph, producer_name="anima", doc_string=doc,
                              opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = IR_VERSION
    helper.set_model_props(model, {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                                   "step": str(pol.step)})
    onnx.checker.check_model(model, full_check=True)
    return model


def _character_facts(spec) -> dict:
    """What a game engine needs to drive the character: its bodies (the observation's
    order) and each joint's DoFs, torque limit at strength 1 and PD gains."""
    char = spec.character_desc
    return {"name": char.name, "ref": spec.character, "root": char.root,
            "bodies": list(char.bodies),
            "joints": [{"body": j.name, "dofs": [d.name for d in j.dofs],
                        "torque_limit": j.torque_limit, "kp": j.kp, "kv": j.kv}
                       for j in char.joints]}


def sidecar(pol, onnx_path: Path, spec_path: Path | None) -> dict:
    """What FILE.json holds: every input and output slot by name, and the run's facts."""
    from anima.env import observation_names

    spec = pol.spec
    acts = pol.actions
    n_dof = spec.character_desc.n_dof
    lo, hi = _dof_ranges(spec)
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "onnx": onnx_path.name,
        "spec": str(spec_path) if spec_path else None,
        "step": pol.step,
        "ctrl_dt": spec.physics.ctrl_dt,
        "obs_dim": pol.obs_dim,
        "action_dim": pol.action_dim,
        "hidden": list(pol.hidden),
        "inputs": {
            "obs": {"shape": ["N", pol.obs_dim], "dtype": "float32",
                    "names": observation_names(spec)},
        },
        "outputs": {
            "targets": {"shape": ["N", n_dof], "dtype": "float32", "unit": "rad",
                        "names": list(acts.full_names[:n_dof]),
                        "lo": [float(v) for v in lo], "hi": [float(v) for v in hi]},
            "strengths": {"shape": ["N", acts.full_dim - n_dof], "dtype": "float32",
                          "range": [0.0, 1.0], "names": list(acts.full_names[n_dof:])},
            "actions": {"shape": ["N", acts.full_dim], "dtype": "float32", "range": [-1.0, 1.0],
                        "names": list(acts.full_names)},
        },
        "policy_actions": list(acts.names),
        "character": _character_facts(spec),
        "symmetry": dict(spec.symmetry),
        "realtime_info": [i.model_dump(mode="json") for i in spec.realtime_info],
        "realtime_positions": [p.model_dump(mode="json") for p in spec.realtime_positions],
    }


def export(pol, onnx_path, spec_path=None) -> tuple[Path, Path]:
    """Write ``pol`` as ONNX to ``onnx_path`` and its sidecar beside it (``onnx_path`` + .json)."""
    import onnx

    onnx_path = Path(onnx_path)
    model = build_model(pol, doc=f"anima policy, step {pol.step}, spec {spec_path}")
    json_path = onnx_path.with_name(onnx_path.name + ".json")
    tmp = onnx_path.with_name(onnx_path.name + ".tmp")
    onnx.save_model(model, tmp)
    tmp.replace(onnx_path)
    json_path.write_text(json.dumps(sidecar(pol, onnx_path, spec_path), indent=2) + "\n")
    return onnx_path, json_path


def cli(args) -> int:
    from anima import policy as policy_lib

    pol = policy_lib.load(args.run_dir)
    out = Path(args.onnx)
    if not out.parent.is_dir():
        raise UsageError(f"--onnx {args.onnx}: folder {out.parent} does not exist")
    if out.is_dir():
        raise UsageError(f"--onnx {args.onnx}: is a folder; give a file name")
    spec_path = (Path(args.run_dir) / "spec.yaml").resolve()
    onnx_path, json_path = export(pol, out, spec_path)
    print(f"wrote {onnx_path} (obs [N, {pol.obs_dim}] -> targets [N, {pol.spec.character_desc.n_dof}],"
          f" strengths, actions) and {json_path}")
    return 0
