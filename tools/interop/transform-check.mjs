// glTF-Transform client: reads an asset with the pinned @gltf-transform/core NodeIO (all
// extensions of @gltf-transform/extensions registered) and compares its document with
// the file: targets per primitive, target names, and the new targets' POSITION arrays
// element for element (bit-exact), sparse accessors included.

import { Logger, NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";

import { readAccessor } from "./gltf-raw.mjs";

function sameComponent(a, b) {
  return a === b || (Number.isNaN(a) && Number.isNaN(b));
}

export async function readWithTransform(raw) {
  const messages = [];
  const logger = new Logger(Logger.Verbosity.WARN);
  logger.warn = (text) => messages.push(`warn: ${text}`);
  logger.error = (text) => messages.push(`error: ${text}`);
  const io = new NodeIO().setLogger(logger).registerExtensions(ALL_EXTENSIONS);
  // GLB (.glb/.vrm) by content; .gltf by path so that its .bin is read beside it.
  const doc = raw.glb ? await io.readBinary(raw.bytes) : await io.read(raw.file);
  return { doc, messages };
}

/** Returns a summary; throws on a mismatch. `ctx` as in three-check.mjs, plus `samples`. */
export async function checkTransform(ctx) {
  const { doc, messages } = await readWithTransform(ctx.raw);
  const json = ctx.raw.json;
  const meshes = doc.getRoot().listMeshes();
  const problems = [];
  if (meshes.length !== (json.meshes ?? []).length)
    problems.push(`${meshes.length} meshes read, the file has ${(json.meshes ?? []).length}`);
  let compared = 0;
  let sparse = 0;
  for (const [m, meshDef] of (json.meshes ?? []).entries()) {
    const mesh = meshes[m];
    if (!mesh) continue;
    const prims = mesh.listPrimitives();
    if (prims.length !== meshDef.primitives.length)
      problems.push(`mesh ${m}: ${prims.length} primitives read, the file has ${meshDef.primitives.length}`);
    const names = meshDef.extras?.targetNames;
    const readNames = mesh.getExtras()?.targetNames;
    if (Array.isArray(names) && JSON.stringify(names) !== JSON.stringify(readNames))
      problems.push(`mesh ${m}: extras.targetNames read as ${JSON.stringify(readNames)?.slice(0, 200)}`);
    for (const [p, primDef] of meshDef.primitives.entries()) {
      const prim = prims[p];
      if (!prim) continue;
      const targets = prim.listTargets();
      const want = (primDef.targets ?? []).length;
      if (targets.length !== want) problems.push(`mesh ${m} primitive ${p}: ${targets.length} targets read, the file has ${want}`);
      for (const t of ctx.newTargets.filter((t) => t.mesh === m)) {
        const accIndex = primDef.targets?.[t.index]?.POSITION;
        const attr = targets[t.index]?.getAttribute("POSITION");
        if (accIndex === undefined || !attr) {
          problems.push(`mesh ${m} primitive ${p}: new target ${t.name} (#${t.index}) has no POSITION`);
          continue;
        }
        const file = readAccessor(ctx.raw, accIndex);
        if (file.sparse) sparse++;
        const got = attr.getArray();
        if (got.constructor !== file.array.constructor || got.length !== file.array.length) {
          problems.push(`mesh ${m} primitive ${p}: ${t.name} POSITION read as ${got.constructor.name}[${got.length}], the file holds ${file.array.constructor.name}[${file.array.length}]`);
          continue;
        }
        let bad = 0;
        let first = "";
        for (let i = 0; i < got.length; i++) {
          if (!sameComponent(got[i], file.array[i])) {
            if (!bad) first = `vertex ${Math.floor(i / 3)}[${i % 3}]: glTF-Transform ${got[i]}, file ${file.array[i]}`;
            bad++;
          }
        }
        if (bad) problems.push(`mesh ${m} primitive ${p}: ${t.name} POSITION differs in ${bad} components (first: ${first})`);
        compared += got.length / 3;
      }
      for (const mask of ctx.masks.filter((k) => k.mesh === m)) {
        const accIndex = primDef.attributes[mask.attribute];
        if (accIndex === undefined) continue;
        const a = prim.getAttribute(mask.attribute);
        if (!a) {
          problems.push(`mesh ${m} primitive ${p}: no attribute ${mask.attribute}`);
          continue;
        }
        const file = readAccessor(ctx.raw, accIndex);
        const got = a.getArray();
        if (got.length !== file.array.length || got.some((x, i) => !sameComponent(x, file.array[i])))
          problems.push(`mesh ${m} primitive ${p}: ${mask.attribute} differs from the file`);
      }
    }
  }
  // Morphed positions of the sample vertices (base + delta, as a renderer would at weight 1).
  for (const s of ctx.samples) {
    const prim = meshes[s.mesh]?.listPrimitives()[s.primitive];
    const base = prim?.getAttribute("POSITION")?.getElement(s.vertex, []);
    const delta = prim?.listTargets()[s.target]?.getAttribute("POSITION")?.getElement(s.vertex, []);
    if (!base || !delta) {
      problems.push(`sample mesh ${s.mesh} primitive ${s.primitive} vertex ${s.vertex}: not readable`);
      continue;
    }
    for (let c = 0; c < 3; c++) {
      if (!sameComponent(base[c], s.base[c]) || !sameComponent(delta[c], s.delta[c]) || Math.fround(base[c] + delta[c]) !== Math.fround(s.expected[c])) {
        problems.push(`sample ${s.targetName} mesh ${s.mesh} primitive ${s.primitive} vertex ${s.vertex}: base ${base} + delta ${delta}, the file holds ${s.base} + ${s.delta}`);
        break;
      }
    }
  }
  if (problems.length) throw new Error(problems.slice(0, 8).join("; ") + (problems.length > 8 ? `; … ${problems.length - 8} more` : ""));
  const counts = ctx.newTargetMeshes.map((m) => (json.meshes[m].primitives.map((p) => p.targets.length)).join("+"));
  const warn = messages.length ? `; reader said: ${[...new Set(messages)].join(" | ").slice(0, 300)}` : "";
  return `targets per primitive ${counts.join(", ")}, new: ${ctx.newTargets.map((t) => `${t.name}@${t.index}`).join(", ")}; ${compared} new-target POSITIONs bit-equal to the file (${sparse} sparse accessors), ${ctx.samples.length} sample vertices base+delta ok${warn}`;
}
