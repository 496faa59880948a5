#!/usr/bin/env node
// What three.js's GLTFLoader (pinned in package-lock.json, with its MeshoptDecoder for
// EXT_meshopt_compression) makes of an asset's morph targets, for morphmix's tests.
//
//   node tools/three-morphs.mjs FILE
//
// Prints one JSON line:
//   {"file", "warnings": [text…],
//    "meshes": [{"mesh", "primitive", "names": [name by index…],
//                "targets": [{"count", "sum_abs", "max_abs"}…]}]}
// one entry per glTF primitive (the first THREE.Mesh that shows it), with the sum and
// the largest of the absolute POSITION morph values of each target as three.js reads
// them (normalized attributes denormalized). Exit code: 0 when the file loaded, 1 when
// loading failed, 2 on bad usage.

import { loadGltf } from "./interop/gltf-raw.mjs";
import { loadWithThree, meshesByPrimitive } from "./interop/three-check.mjs";

const file = process.argv[2];
if (!file || process.argv.length > 3) {
  console.error("usage: node tools/three-morphs.mjs FILE");
  process.exit(2);
}
try {
  const { gltf, warnings } = await loadWithThree(await loadGltf(file));
  const meshes = [];
  for (const [key, objs] of meshesByPrimitive(gltf)) {
    const [mesh, primitive] = key.split("/").map(Number);
    const obj = objs[0];
    const dict = obj.morphTargetDictionary ?? {};
    const morph = obj.geometry.morphAttributes.position ?? [];
    const names = new Array(morph.length).fill(null);
    for (const [name, i] of Object.entries(dict)) names[i] = name;
    const targets = morph.map((attr) => {
      let sum = 0;
      let max = 0;
      for (let i = 0; i < attr.count; i++) {
        for (const v of [attr.getX(i), attr.getY(i), attr.getZ(i)]) {
          sum += Math.abs(v);
          max = Math.max(max, Math.abs(v));
        }
      }
      return { count: attr.count, sum_abs: sum, max_abs: max };
    });
    meshes.push({ mesh, primitive, names, targets });
  }
  meshes.sort((a, b) => a.mesh - b.mesh || a.primitive - b.primitive);
  console.log(JSON.stringify({ file, warnings, meshes }));
} catch (err) {
  console.error(`three-morphs.mjs: ${file}: ${err?.stack ?? err}`);
  process.exit(1);
}
