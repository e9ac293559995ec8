// Loading the exported folder in the page: the manifest, the model (scene.xml and the
// files it names), the policy graph, and the two WebAssembly runtimes, shipped
// gzip-compressed (wasm/mujoco.wasm.gz, wasm/ort-wasm-simd-threaded.wasm.gz) and
// inflated here with the browser's DecompressionStream, then handed to MuJoCo's
// emscripten loader (its `wasmBinary` option) and to ONNX Runtime (`env.wasm.wasmBinary`),
// so neither fetches a file of its own. ONNX Runtime runs single-threaded
// (`env.wasm.numThreads = 1`, no proxy worker): no cross-origin isolation is needed, and
// any static host serves the folder.

import loadMujoco, { type MainModule } from "@mujoco/mujoco";
import * as ort from "onnxruntime-web/wasm";
import { MujocoEngine } from "./engine";
import { applyPatches, assetFiles, forMujoco3, gunzip } from "./files";
import { type Manifest, checkManifest } from "./manifest";

export const MUJOCO_WASM = "wasm/mujoco.wasm.gz";
export const ORT_WASM = "wasm/ort-wasm-simd-threaded.wasm.gz";

/** What loading is doing, for the page's progress line. */
export type Progress = (what: string) => void;

async function fetchBytes(url: URL): Promise<Uint8Array> {
  let r: Response;
  try {
    r = await fetch(url);
  } catch (err) {
    throw new Error(`${url.pathname.split("/").pop()}: cannot be fetched (${(err as Error).message}); serve this folder over http, e.g. python -m http.server`);
  }
  if (!r.ok) throw new Error(`${url.pathname}: ${r.status} ${r.statusText}`);
  return new Uint8Array(await r.arrayBuffer());
}

export interface Loaded {
  manifest: Manifest;
  engine: MujocoEngine;
  /** ONNX Runtime Web's version ("1.31.1"). */
  ort: string;
}

/** Load the folder at ``base`` (the page's own, by default) and build its engine. */
export async function load(base: URL, progress: Progress = () => {}): Promise<Loaded> {
  const at = (p: string) => new URL(p, base);
  progress("reading anima-web.json");
  const manifestBytes = await fetchBytes(at("anima-web.json"));
  const manifest = checkManifest(JSON.parse(new TextDecoder().decode(manifestBytes)));
  progress("fetching the model, the policy and the runtimes");
  const [xmlBytes, onnx, mjWasm, ortWasm] = await Promise.all([
    fetchBytes(at(manifest.scene?.file ?? "scene.xml")),
    fetchBytes(at("policy.onnx")),
    fetchBytes(at(MUJOCO_WASM)).then(gunzip),
    fetchBytes(at(ORT_WASM)).then(gunzip),
  ]);
  const xml = forMujoco3(new TextDecoder().decode(xmlBytes));
  const assets = await Promise.all(assetFiles(xml).map(async (f) => [f, await fetchBytes(at(f))] as const));

  progress("starting MuJoCo");
  const mj = (await loadMujoco({ wasmBinary: mjWasm.buffer })) as MainModule;
  const vfs = new mj.MjVFS();
  let model;
  try {
    vfs.addBuffer("scene.xml", new TextEncoder().encode(xml));
    for (const [name, bytes] of assets) vfs.addBuffer(name, bytes);
    model = mj.MjModel.mj_loadXML("scene.xml", vfs);
  } catch (err) {
    throw new Error(`scene.xml does not compile in MuJoCo ${mujocoVersion(mj)}: ${errorText(mj, err)}`);
  } finally {
    vfs.delete();
  }
  applyPatches(model, manifest.scene?.patches ?? {});
  const data = new mj.MjData(model);

  progress("starting ONNX Runtime");
  ort.env.wasm.wasmBinary = ortWasm;
  ort.env.wasm.numThreads = 1;
  ort.env.wasm.proxy = false;
  const session = await ort.InferenceSession.create(onnx, { executionProviders: ["wasm"], graphOptimizationLevel: "all" });
  return { manifest, engine: new MujocoEngine(mj, model, data, session, ort, manifest), ort: ort.env.versions.web ?? "?" };
}

/** MuJoCo's version in the page ("3.14.0"). */
export function mujocoVersion(mj: MainModule): string {
  try {
    return String((mj as unknown as { mj_versionString(): string }).mj_versionString());
  } catch {
    return "?";
  }
}

function errorText(mj: MainModule, err: unknown): string {
  if (err instanceof Error) return err.message;
  if (typeof err === "number") {
    // an emscripten C++ exception pointer
    const get = (mj as unknown as { getExceptionMessage?: (e: number) => [string, string] }).getExceptionMessage;
    if (get) return get(err).join(": ");
  }
  return String(err);
}
