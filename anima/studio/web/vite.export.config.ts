import { existsSync } from "node:fs";
import { join } from "node:path";
import { gzipSync } from "node:zlib";
import { defineConfig, type Plugin } from "vite";

// The exported page (`npm run build:export`): export/index.html and src/export/, built into
// anima/studio/static_export/, which `anima export RUN --web OUT` copies into OUT beside
// the run's scene.xml, policy.onnx and anima-web.json (docs/web-export.md). Every script
// is in the folder; the two WebAssembly runtimes go in gzip-compressed as
// wasm/NAME.wasm.gz (the page inflates them: src/export/loader.ts), not as the .wasm
// files the packages' loaders would fetch.
const WASM = ["mujoco.wasm", "ort-wasm-simd-threaded.wasm"];

/** Each WebAssembly asset of a bundle as wasm/NAME.wasm.gz instead (the worker's bundle:
 * the runtimes load there). */
function gzipWasm(): Plugin {
  return {
    name: "anima-gzip-wasm",
    apply: "build",
    enforce: "post",
    generateBundle(_options, bundle) {
      for (const [fileName, out] of Object.entries(bundle)) {
        if (out.type !== "asset" || !fileName.endsWith(".wasm")) continue;
        const names = [...(out.names ?? []), ...(out.originalFileNames ?? [])].map((n) => n.split("/").pop()!);
        const name = WASM.find((w) => names.includes(w));
        if (!name) this.error(`unexpected WebAssembly asset ${fileName} (${names.join(", ")}): add it to WASM`);
        this.emitFile({ type: "asset", fileName: `wasm/${name}.gz`, source: gzipSync(Buffer.from(out.source), { level: 9 }) });
        delete bundle[fileName];
      }
    },
  };
}

/** The page fails to start without both runtimes: so does the build. */
function checkWasm(): Plugin {
  return {
    name: "anima-check-wasm",
    apply: "build",
    writeBundle(options) {
      for (const w of WASM) {
        const path = join(options.dir!, "wasm", `${w}.gz`);
        if (!existsSync(path)) this.error(`${path} is not in the build: the page could not start`);
      }
    },
  };
}

export default defineConfig({
  root: "export",
  base: "./",
  publicDir: false,
  plugins: [gzipWasm(), checkWasm()],
  worker: { format: "es", plugins: () => [gzipWasm()] },
  build: {
    outDir: "../../static_export",
    emptyOutDir: true,
    chunkSizeWarningLimit: 2000,
    sourcemap: false,
  },
});
