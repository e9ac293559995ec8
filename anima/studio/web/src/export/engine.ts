// The exported page's engine: the run's model in MuJoCo's WebAssembly build
// (@mujoco/mujoco) and its policy graph (policy.onnx) in ONNX Runtime Web, stepped as
// anima's CPU backend steps it (anima/physics/cpu.py):
//
//   evaluate(targets): the graph on the current state's arrays (float32, a batch of one:
//     qpos, qvel, xpos, xquat, xipos, cvel, subtree_com, sensordata, actuator_force,
//     target) -> obs, actions, ctrl, force_limit, values, fallen; ctrl and force_limit
//     are kept for the next advance().
//   advance(): actuator_forcerange[i] = [-force_limit[i], force_limit[i]], data.ctrl =
//     ctrl, `substeps` calls of mj_step, then mj_step1 (the position and velocity
//     stages and their sensors at the new state: what the backend's stage=mjSTAGE_VEL
//     does), so that the next evaluate sees the state the Python policy would.
//   reset(): the "init" keyframe when the model has one (else mj_resetData), the
//     manifest's qpos and qvel, zero controls, mj_step1's stages.
//
// One difference between the versions is made up here: MuJoCo 4 computes contact sensors
// with the positions (mjSTAGE_POS), 3.14 with the accelerations (mjSTAGE_ACC), so that
// after mj_step1 they would still describe the state a substep before. When the model has
// such sensors, mj_forward runs after mj_step1 and only their values are kept from it
// (the other acceleration-stage fields, actuator_force and any other sensor, stay as
// mj_step left them, as in Python).

import type { MainModule, MjData, MjModel } from "@mujoco/mujoco";
import type { InferenceSession, Tensor } from "onnxruntime-web";
import type { BodyPose, Vec3 } from "../play/protocol";
import type { Manifest } from "./manifest";
import type { Engine, Evaluation } from "./session";

// beyond these the state has diverged (as anima.physics.cpu)
export const QVEL_MAX = 1e3;
export const QPOS_MAX = 1e4;

/** What the engine needs of onnxruntime-web (the module itself, or a stand-in). */
export interface OrtLike {
  Tensor: new (type: "float32", data: Float32Array, dims: readonly number[]) => Tensor;
}

type ArrayName = "qpos" | "qvel" | "xpos" | "xquat" | "xipos" | "cvel" | "subtree_com" | "sensordata" | "actuator_force";

export class MujocoEngine implements Engine {
  private readonly feeds: Record<string, { name: ArrayName | "target"; buf: Float32Array; dims: number[] }> = {};
  private ctrl: Float32Array;
  private forceLimit: Float32Array;
  private readonly key: number;
  private readonly qposMax: number;
  /** [address, size] in sensordata of each contact sensor this MuJoCo computes late. */
  private readonly lateContacts: [number, number][] = [];
  private readonly qvelMax: number;
  private warnings = 0;

  constructor(
    readonly mj: MainModule,
    readonly model: MjModel,
    readonly data: MjData,
    readonly session: InferenceSession,
    private readonly ort: OrtLike,
    readonly manifest: Manifest,
  ) {
    const m = manifest;
    const shapes: Record<ArrayName | "target", number[]> = {
      qpos: [1, m.nq], qvel: [1, m.nv], xpos: [1, m.nbody, 3], xquat: [1, m.nbody, 4], xipos: [1, m.nbody, 3],
      cvel: [1, m.nbody, 6], subtree_com: [1, m.nbody, 3], sensordata: [1, m.nsensordata],
      actuator_force: [1, m.nu], target: [1, m.channels.length],
    };
    const counts: Record<string, number> = { nq: model.nq, nv: model.nv, nu: model.nu, nbody: model.nbody, nsensordata: model.nsensordata };
    for (const [k, v] of Object.entries(counts)) {
      if ((m as unknown as Record<string, number>)[k] !== v) {
        throw new Error(`scene.xml compiles to ${k} = ${v} but anima-web.json says ${(m as unknown as Record<string, number>)[k]}`);
      }
    }
    for (const name of session.inputNames) {
      if (!(name in shapes)) throw new Error(`policy.onnx: unknown input ${JSON.stringify(name)}`);
      const dims = shapes[name as ArrayName];
      this.feeds[name] = { name: name as ArrayName, buf: new Float32Array(dims.reduce((a, b) => a * b, 1)), dims };
    }
    for (const out of ["obs", "actions", "ctrl", "force_limit", "values", "fallen"]) {
      if (!session.outputNames.includes(out)) throw new Error(`policy.onnx: no output ${JSON.stringify(out)}`);
    }
    const contact = mj.mjtSensor.mjSENS_CONTACT.value;
    const acc = mj.mjtStage.mjSTAGE_ACC.value;
    const [type, stage, adr, dim] = [model.sensor_type, model.sensor_needstage, model.sensor_adr, model.sensor_dim] as Int32Array[];
    for (let i = 0; i < model.nsensor; i++) {
      if (type[i] === contact && stage[i] === acc) this.lateContacts.push([adr[i], dim[i]]);
    }
    this.ctrl = new Float32Array(m.nu);
    this.forceLimit = new Float32Array(m.nu);
    this.key = mj.mj_name2id(model, mj.mjtObj.mjOBJ_KEY.value, manifest.scene?.keyframe ?? "init");
    this.qposMax = manifest.diverged?.qpos_abs_max ?? QPOS_MAX;
    this.qvelMax = manifest.diverged?.qvel_abs_max ?? QVEL_MAX;
    this.reset();
  }

  async evaluate(targets: Float32Array): Promise<Evaluation> {
    const d = this.data as unknown as Record<ArrayName, Float64Array>;
    const feeds: Record<string, Tensor> = {};
    for (const [input, f] of Object.entries(this.feeds)) {
      if (f.name === "target") f.buf.set(targets);
      else f.buf.set(d[f.name]);
      feeds[input] = new this.ort.Tensor("float32", f.buf, f.dims);
    }
    const out = await this.session.run(feeds);
    const get = (name: string) => out[name].data as Float32Array;
    this.ctrl = Float32Array.from(get("ctrl"));
    this.forceLimit = Float32Array.from(get("force_limit"));
    const fallen = out.fallen.data as ArrayLike<number | boolean>;
    return {
      obs: Float32Array.from(get("obs")),
      actions: Float32Array.from(get("actions")),
      values: Float32Array.from(get("values")),
      fallen: Number(fallen[0]) > 0.5,
    };
  }

  advance(): boolean {
    const { mj, model, data } = this;
    const range = model.actuator_forcerange as Float64Array;
    for (let i = 0; i < this.forceLimit.length; i++) {
      range[2 * i] = -this.forceLimit[i];
      range[2 * i + 1] = this.forceLimit[i];
    }
    (data.ctrl as Float64Array).set(this.ctrl);
    for (let k = 0; k < this.manifest.substeps; k++) mj.mj_step(model, data);
    this.positionStages();
    const warned = this.countWarnings();
    const fresh = warned > this.warnings;
    this.warnings = warned;
    return !fresh && maxAbs(data.qpos as Float64Array) <= this.qposMax && maxAbs(data.qvel as Float64Array) <= this.qvelMax;
  }

  reset(qpos?: ArrayLike<number>, qvel?: ArrayLike<number>): void {
    const { mj, model, data } = this;
    if (this.key >= 0) mj.mj_resetDataKeyframe(model, data, this.key);
    else mj.mj_resetData(model, data);
    (data.qpos as Float64Array).set(qpos ?? this.manifest.init.qpos);
    (data.qvel as Float64Array).set(qvel ?? this.manifest.init.qvel);
    (data.ctrl as Float64Array).fill(0);
    (data.xfrc_applied as Float64Array).fill(0);
    this.positionStages();
    this.warnings = this.countWarnings();
  }

  /** The position and velocity stages and their sensors at the current state (mj_step1),
   * contact sensors included (see above). */
  private positionStages(): void {
    const { mj, model, data } = this;
    mj.mj_step1(model, data);
    if (!this.lateContacts.length) return;
    const sensors = Float64Array.from(data.sensordata as Float64Array);
    const force = Float64Array.from(data.actuator_force as Float64Array);
    mj.mj_forward(model, data);
    const now = data.sensordata as Float64Array;
    for (const [a, n] of this.lateContacts) sensors.set(now.subarray(a, a + n), a);
    now.set(sensors);
    (data.actuator_force as Float64Array).set(force);
  }

  setForce(body: number, force: Vec3): void {
    const x = this.data.xfrc_applied as Float64Array;
    x.set([force[0], force[1], force[2], 0, 0, 0], 6 * body);
  }

  pose(id: number): BodyPose {
    const p = this.data.xpos as Float64Array;
    const q = this.data.xquat as Float64Array;
    return [p[3 * id], p[3 * id + 1], p[3 * id + 2], q[4 * id], q[4 * id + 1], q[4 * id + 2], q[4 * id + 3]];
  }

  qpos(): number[] {
    return Array.from(this.data.qpos as Float64Array);
  }

  qvel(): number[] {
    return Array.from(this.data.qvel as Float64Array);
  }

  /** MuJoCo's warnings so far, all kinds (a bad acceleration resets the state in mj_step). */
  private countWarnings(): number {
    const w = this.data.warning; // a view of the data's own array: not to be deleted
    let n = 0;
    for (let i = 0; i < w.size(); i++) {
      const s = w.get(i);
      if (s) {
        n += s.number;
        s.delete(); // a copy
      }
    }
    return n;
  }

  dispose(): void {
    void this.session.release();
    this.data.delete();
    this.model.delete();
  }
}

function maxAbs(a: Float64Array): number {
  let m = 0;
  for (let i = 0; i < a.length; i++) {
    const v = Math.abs(a[i]);
    if (Number.isNaN(v)) return Infinity;
    if (v > m) m = v;
  }
  return m;
}
