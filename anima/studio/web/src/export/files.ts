// The exported folder's files, apart from fetching them: gzip-compressed WebAssembly, and
// the files scene.xml names.

/** ``bytes`` inflated when they are gzip data (a host that sent them with
 * Content-Encoding: gzip has inflated them already: they are returned as they are). */
export async function gunzip(bytes: Uint8Array): Promise<Uint8Array> {
  if (bytes[0] !== 0x1f || bytes[1] !== 0x8b) return bytes;
  const stream = new Blob([bytes as BlobPart]).stream().pipeThrough(new DecompressionStream("gzip"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/** The value of attribute ``name`` in one XML start tag's text, or null. */
function attr(tag: string, name: string): string | null {
  const m = new RegExp(`\\s${name}\\s*=\\s*("([^"]*)"|'([^']*)')`).exec(tag);
  return m ? (m[2] ?? m[3]) : null;
}

/** The files scene.xml reads (meshes, textures, height fields, skins), relative to its
 * folder: each ``file`` attribute under the compiler's meshdir / texturedir / assetdir.
 * (Read with a regular expression: a worker has no DOMParser. scene.xml is MuJoCo's own
 * output, one element per tag.) */
export function assetFiles(xml: string): string[] {
  const text = xml.replace(/<!--[\s\S]*?-->/g, "");
  const compiler = /<compiler\b[^>]*>/.exec(text)?.[0] ?? "";
  const assetdir = attr(compiler, "assetdir") ?? "";
  const meshdir = attr(compiler, "meshdir") ?? assetdir;
  const dirs: Record<string, string> = { mesh: meshdir, skin: meshdir, hfield: meshdir, texture: attr(compiler, "texturedir") ?? assetdir };
  const out = new Set<string>();
  for (const m of text.matchAll(/<([A-Za-z_]+)\b[^>]*>/g)) {
    const file = attr(m[0], "file");
    if (file === null) continue;
    const dir = dirs[m[1]] ?? "";
    out.add(dir && !dir.endsWith("/") ? `${dir}/${file}` : `${dir}${file}`);
  }
  return [...out];
}

/** scene.xml as MuJoCo 3.14 reads it: MuJoCo 4 writes input="pos" on every general
 * actuator (its default, no change to the model), which 3.14 refuses outside so3, pid
 * and dcmotor actuators. Anything else is left as it is. */
export function forMujoco3(xml: string): string {
  return xml.replace(/(<general\b[^>]*?)\s+input="pos"/g, "$1");
}

/** Fields whose rows MuJoCo 4 made longer by slots at their end: the field, and the count
 * of rows in the model (eq_data: mjNEQDATA 12 in 4.0, 11 in 3.14, the same first 11). */
const LONGER_ROWS: Record<string, string> = { eq_data: "neq" };

/** Write ``patches`` (field -> values, "opt.x" and "stat.x" for those structs) into a
 * MuJoCo model's fields; a field this MuJoCo lacks, or of another size, is an Error (but
 * for LONGER_ROWS, whose extra slots are left out). */
export function applyPatches(model: object, patches: Record<string, number[]>): void {
  for (const [name, values] of Object.entries(patches)) {
    const dot = name.indexOf(".");
    const holder = (dot > 0 ? (model as Record<string, unknown>)[name.slice(0, dot)] : model) as Record<string, unknown>;
    const field = dot > 0 ? name.slice(dot + 1) : name;
    const current = holder?.[field];
    if (ArrayBuffer.isView(current) && !(current instanceof DataView)) {
      const arr = current as unknown as { length: number; set(v: ArrayLike<number>): void };
      const rows = name in LONGER_ROWS ? Number((model as Record<string, unknown>)[LONGER_ROWS[name]]) : 0;
      if (rows > 0 && arr.length !== values.length && arr.length % rows === 0 && values.length % rows === 0 &&
          values.length / rows > arr.length / rows) {
        const [have, got] = [arr.length / rows, values.length / rows];
        const kept: number[] = [];
        for (let r = 0; r < rows; r++) kept.push(...values.slice(r * got, r * got + have));
        arr.set(kept);
        continue;
      }
      if (arr.length !== values.length) {
        throw new Error(`scene.patches: ${name} has ${arr.length} numbers in this MuJoCo, ${values.length} in the manifest`);
      }
      arr.set(values);
    } else if (typeof current === "number" && values.length === 1) {
      holder[field] = values[0];
    } else {
      throw new Error(`scene.patches: ${name} is not a numeric field of this MuJoCo's model`);
    }
  }
}
