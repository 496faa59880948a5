// three.js client: loads an asset with the pinned GLTFLoader (three/examples/jsm) under
// Node and reports, per glTF mesh and primitive, what three.js made of the morph targets.
//
// Node has no DOM, so two things are set up, minimally and only for this loader:
//  - `self` (GLTFLoader reads `self.URL` for images in bufferViews) is set to globalThis;
//  - images are not decoded: a plugin replaces the parser's texture loader with one that
//    hands back an empty THREE.Texture for every image (embedded or by URI). Materials
//    still get their texture slots; only pixel data is absent, which no check here reads.
// External buffers of a .gltf are given to three's FileLoader through THREE.Cache
// (FileLoader looks there before it fetches, and Node's fetch cannot read file: URLs).

import { readFile } from "node:fs/promises";
import path from "node:path";

import { readAccessorFloat } from "./gltf-raw.mjs";

globalThis.self ??= globalThis;

const THREE = await import("three");
const { GLTFLoader } = await import("three/examples/jsm/loaders/GLTFLoader.js");
// Decodes EXT_meshopt_compression (the loader uses it only for assets with that extension).
const { MeshoptDecoder } = await import("three/examples/jsm/libs/meshopt_decoder.module.js");

class NoImageLoader {
  load(_url, onLoad) {
    const texture = new THREE.Texture();
    setTimeout(() => onLoad(texture), 0);
    return texture;
  }
}

/**
 * Parses `raw` (from gltf-raw.mjs loadGltf) with GLTFLoader; resolves to { gltf, warnings }.
 * `plugins` are more GLTFLoader plugin factories (three-vrm's VRMLoaderPlugin, say).
 */
export async function loadWithThree(raw, { plugins = [] } = {}) {
  const basePath = path.dirname(path.resolve(raw.file)) + path.sep;
  THREE.Cache.enabled = true;
  const cacheKeys = [];
  for (const [uri, abs] of Object.entries(raw.externalBuffers)) {
    const bytes = await readFile(abs);
    const key = `file:${THREE.LoaderUtils.resolveURL(uri, basePath)}`;
    THREE.Cache.add(key, bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
    cacheKeys.push(key);
  }
  const loader = new GLTFLoader(new THREE.LoadingManager());
  loader.setMeshoptDecoder(MeshoptDecoder);
  loader.register((parser) => {
    parser.textureLoader = new NoImageLoader();
    return { name: "interop_no_image_decoding" };
  });
  for (const plugin of plugins) loader.register(plugin);
  const warnings = [];
  const saved = { warn: console.warn, error: console.error };
  console.warn = (...args) => warnings.push(args.map(String).join(" "));
  console.error = (...args) => warnings.push(args.map(String).join(" "));
  const data = raw.bytes.buffer.slice(raw.bytes.byteOffset, raw.bytes.byteOffset + raw.bytes.byteLength);
  try {
    const gltf = await new Promise((resolve, reject) => loader.parse(data, basePath, resolve, reject));
    return { gltf, warnings };
  } finally {
    console.warn = saved.warn;
    console.error = saved.error;
    for (const key of cacheKeys) THREE.Cache.remove(key);
  }
}

/** three.js Mesh objects per glTF mesh and primitive: Map "m/p" → Mesh[]. */
export function meshesByPrimitive(gltf) {
  const out = new Map();
  gltf.scene.traverse((obj) => {
    if (!obj.isMesh) return;
    const assoc = gltf.parser.associations.get(obj);
    if (!assoc || assoc.meshes === undefined) return;
    const key = `${assoc.meshes}/${assoc.primitives ?? 0}`;
    if (!out.has(key)) out.set(key, []);
    out.get(key).push(obj);
  });
  return out;
}

/**
 * The three.js check of one output. `ctx` has raw (the output, gltf-raw), rawIn (the
 * input), newTargets [{mesh, index, name}], masks [{mesh, attribute}]. Returns a summary
 * string; throws on a mismatch.
 */
export async function checkThree(ctx) {
  const { gltf, warnings } = await loadWithThree(ctx.raw);
  const { warnings: inputWarnings } = await loadWithThree(ctx.rawIn);
  const newWarnings = warnings.filter((w) => !inputWarnings.includes(w));
  if (newWarnings.length) throw new Error(`GLTFLoader warned on the output only: ${newWarnings.join(" | ")}`);

  const json = ctx.raw.json;
  const byPrim = meshesByPrimitive(gltf);
  const problems = [];
  let checkedValues = 0;
  const newMeshes = new Set(ctx.newTargets.map((t) => t.mesh));
  for (const m of newMeshes) {
    const meshDef = json.meshes[m];
    const names = meshDef.extras?.targetNames;
    for (const [p, primDef] of meshDef.primitives.entries()) {
      const objs = byPrim.get(`${m}/${p}`) ?? [];
      if (objs.length === 0) {
        problems.push(`mesh ${m} primitive ${p}: no THREE.Mesh in the scene`);
        continue;
      }
      const n = primDef.targets.length;
      for (const obj of objs) {
        const where = `mesh ${m} primitive ${p} (${obj.name || "unnamed"})`;
        const morph = obj.geometry.morphAttributes.position ?? [];
        if (morph.length !== n) problems.push(`${where}: morphAttributes.position has ${morph.length}, the file ${n} targets`);
        if ((obj.morphTargetInfluences ?? []).length !== n)
          problems.push(`${where}: morphTargetInfluences has ${(obj.morphTargetInfluences ?? []).length}, the file ${n}`);
        const dict = obj.morphTargetDictionary ?? {};
        if (Array.isArray(names)) {
          for (const [i, name] of names.entries()) {
            // Duplicate names keep the last index in three.js: compare only names that are unique.
            if (names.indexOf(name) === names.lastIndexOf(name) && dict[name] !== i)
              problems.push(`${where}: morphTargetDictionary[${JSON.stringify(name)}] = ${dict[name]}, expected ${i}`);
          }
        }
        for (const t of ctx.newTargets.filter((t) => t.mesh === m)) {
          if (dict[t.name] !== t.index)
            problems.push(`${where}: morphTargetDictionary[${JSON.stringify(t.name)}] = ${dict[t.name]}, expected ${t.index}`);
          const attr = morph[t.index];
          const accIndex = primDef.targets[t.index]?.POSITION;
          if (!attr || accIndex === undefined) {
            problems.push(`${where}: new target ${t.name} has no POSITION morph attribute`);
            continue;
          }
          const file = readAccessorFloat(ctx.raw, accIndex);
          if (attr.count !== file.count) problems.push(`${where}: ${t.name} POSITION count ${attr.count} != ${file.count}`);
          if (!obj.geometry.morphTargetsRelative) problems.push(`${where}: morphTargetsRelative is false`);
          let bad = 0;
          let first = "";
          for (let v = 0; v < Math.min(attr.count, file.count); v++) {
            for (let c = 0; c < 3; c++) {
              const got = attr.getComponent(v, c);
              const want = file.values[v * 3 + c];
              if (got !== want && !(Number.isNaN(got) && Number.isNaN(want))) {
                if (!bad) first = `vertex ${v}[${c}]: three ${got}, file ${want}`;
                bad++;
              }
            }
          }
          checkedValues += attr.count;
          if (bad) problems.push(`${where}: ${t.name} POSITION differs in ${bad} components (first: ${first})`);
        }
        for (const mask of ctx.masks.filter((k) => k.mesh === m)) {
          if (primDef.attributes[mask.attribute] === undefined) continue;
          const a = obj.geometry.getAttribute(mask.attribute.toLowerCase());
          if (!a) problems.push(`${where}: no geometry attribute ${mask.attribute.toLowerCase()} (from ${mask.attribute})`);
          else if (a.count !== json.accessors[primDef.attributes.POSITION].count)
            problems.push(`${where}: ${mask.attribute} has ${a.count} elements`);
        }
      }
    }
  }
  if (problems.length) throw new Error(problems.slice(0, 8).join("; ") + (problems.length > 8 ? `; … ${problems.length - 8} more` : ""));
  const counts = [...newMeshes].map((m) => json.meshes[m].primitives[0].targets.length);
  return `targets ${counts.join("/")}, new: ${ctx.newTargets.map((t) => `${t.name}@${t.index}`).join(", ")}; ${checkedValues} new-target vertices equal to the file's floats${ctx.masks.length ? `; masks as ${[...new Set(ctx.masks.map((k) => k.attribute.toLowerCase()))].join(", ")}` : ""}`;
}
