#!/usr/bin/env node
// What three-vrm (@pixiv/three-vrm, pinned in package-lock.json) makes of a VRM's
// expressions, for morphmix's tests.
//
//   node tools/vrm-expressions.mjs FILE [NAME]...
//
// Loads FILE (a .vrm or .glb with VRM 0.x `VRM` or VRM 1.0 `VRMC_vrm`) with three.js's
// GLTFLoader and three-vrm's VRMLoaderPlugin under Node, then, for each NAME, sets that
// expression alone to 1, calls vrm.update(0) and reads every morphed mesh's
// morphTargetInfluences. Prints one JSON line:
//   {"file", "version": "0"|"1"|null, "expressions": [name…], "warnings": [text…],
//    "checks": [{"name", "found", "influences": [{"node", "mesh", "primitive", "influences": [w…]}]}]}
// (interop/three-vrm-check.mjs). Exit code: 0 when the file loaded (whatever it holds),
// 1 when loading failed, 2 on bad usage.

import { vrmExpressionReport } from "./interop/three-vrm-check.mjs";

const USAGE = "usage: node tools/vrm-expressions.mjs FILE [NAME]...";

const args = process.argv.slice(2);
if (args.length === 0 || args[0] === "--help" || args[0] === "-h") {
  console.error(USAGE);
  process.exit(args.length === 0 ? 2 : 0);
}
const [file, ...names] = args;
try {
  console.log(JSON.stringify(await vrmExpressionReport(file, names)));
} catch (err) {
  console.error(`vrm-expressions.mjs: ${file}: ${err?.stack ?? err}`);
  process.exit(1);
}
