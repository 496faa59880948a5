// three-vrm client: loads a VRM (0.x or 1.0) with three.js's GLTFLoader and the pinned
// @pixiv/three-vrm VRMLoaderPlugin under Node, and reports what its expression manager
// makes of the file: the expressions it registered and, for each expression asked for,
// the morph target influences of every mesh after setting that expression alone to 1
// and updating the VRM.
//
// This is what a VRM app does with a face (VSeeFace, VTube tools and three-vrm apps
// drive expressions, not raw morph target indices), so it is the check that a new
// target is registered where those apps look. Loading goes through three-check.mjs's
// loader (no DOM, no image decoding); three-vrm's own warnings are collected, not
// printed.

import { loadGltf } from "./gltf-raw.mjs";
import { loadWithThree } from "./three-check.mjs";

const { VRMLoaderPlugin } = await import("@pixiv/three-vrm");

/** The glTF node index of a three.js object: its own association, or its nearest ancestor's. */
function nodeOf(gltf, obj) {
  for (let o = obj; o; o = o.parent) {
    const nodes = gltf.parser.associations.get(o)?.nodes;
    if (nodes !== undefined) return nodes;
  }
  return null;
}

/** Every morphed THREE.Mesh as { node, mesh, primitive, object }, in glTF order. */
function morphedMeshes(gltf) {
  const out = [];
  gltf.scene.traverse((obj) => {
    if (!obj.isMesh || !obj.morphTargetInfluences) return;
    const assoc = gltf.parser.associations.get(obj);
    if (!assoc || assoc.meshes === undefined) return;
    out.push({ node: nodeOf(gltf, obj), mesh: assoc.meshes, primitive: assoc.primitives ?? 0, object: obj });
  });
  return out.sort((a, b) => a.node - b.node || a.mesh - b.mesh || a.primitive - b.primitive);
}

/** The influences of every morphed mesh, as plain numbers. */
function influences(meshes) {
  return meshes.map((m) => ({
    node: m.node,
    mesh: m.mesh,
    primitive: m.primitive,
    influences: Array.from(m.object.morphTargetInfluences),
  }));
}

/**
 * Loads `file` with three-vrm and, for each name in `names`, sets that expression alone to
 * 1, runs `vrm.update(0)` (which updates the expression manager) and records the morph
 * influences. Resolves to
 *   { file, version: "0" | "1" | null, expressions: [name…], warnings: [text…],
 *     checks: [{ name, found, influences: [{ node, mesh, primitive, influences: [w…] }] }] }
 * `version` is three-vrm's meta version (null when it found no VRM).
 */
export async function vrmExpressionReport(file, names) {
  const raw = await loadGltf(file);
  const { gltf, warnings } = await loadWithThree(raw, { plugins: [(parser) => new VRMLoaderPlugin(parser)] });
  const vrm = gltf.userData.vrm;
  const report = { file, version: vrm?.meta?.metaVersion ?? null, expressions: [], warnings, checks: [] };
  const manager = vrm?.expressionManager;
  if (!manager) return report;
  report.expressions = manager.expressions.map((e) => e.expressionName);
  const meshes = morphedMeshes(gltf);
  for (const name of names) {
    for (const e of manager.expressions) manager.setValue(e.expressionName, 0);
    const found = manager.getExpression(name) != null;
    if (found) manager.setValue(name, 1);
    vrm.update(0);
    report.checks.push({ name, found, influences: influences(meshes) });
  }
  return report;
}

/**
 * The three-vrm check of one interop output (`ctx` as in three-check.mjs, plus outPath,
 * asset and recipe): the expressions three-vrm finds in the output but not in the input
 * are exactly one per registered recipe target, and setting each alone to 1 gives
 * influence 1 at that target's index on every mesh that got it and 0 everywhere else.
 * Returns a summary string; throws on a mismatch.
 */
export async function checkThreeVrm(ctx) {
  const before = await vrmExpressionReport(ctx.asset, []);
  const registered = ctx.newTargets.filter((t) => {
    const entry = (ctx.recipe.targets ?? []).find((e) => e.name === t.name);
    return entry?.vrm !== false;
  });
  const byName = new Map();
  for (const t of registered) {
    const entry = (ctx.recipe.targets ?? []).find((e) => e.name === t.name);
    const name = entry?.vrm?.name ?? t.name;
    if (entry?.vrm?.preset) throw new Error(`target ${t.name}: presets are not checked here`);
    if (!byName.has(name)) byName.set(name, []);
    byName.get(name).push(t);
  }
  const after = await vrmExpressionReport(ctx.outPath, [...byName.keys()]);
  const added = after.expressions.filter((e) => !before.expressions.includes(e));
  const problems = [];
  if (JSON.stringify([...added].sort()) !== JSON.stringify([...byName.keys()].sort()))
    problems.push(`new expressions ${JSON.stringify(added)}, expected ${JSON.stringify([...byName.keys()])}`);
  const newWarnings = after.warnings.filter((w) => !before.warnings.includes(w));
  if (newWarnings.length) problems.push(`three-vrm warned on the output only: ${newWarnings.join(" | ")}`);
  const driven = [];
  for (const check of after.checks) {
    if (!check.found) {
      problems.push(`getExpression(${JSON.stringify(check.name)}) is null`);
      continue;
    }
    const targets = byName.get(check.name);
    for (const m of check.influences) {
      const t = targets.find((x) => x.mesh === m.mesh);
      m.influences.forEach((w, i) => {
        const want = t && i === t.index ? 1 : 0;
        if (w !== want) problems.push(`${check.name}: node ${m.node} mesh ${m.mesh} primitive ${m.primitive} influence ${i} = ${w}, expected ${want}`);
      });
    }
    for (const t of targets) {
      if (!check.influences.some((m) => m.mesh === t.mesh)) problems.push(`${check.name}: three-vrm shows no mesh ${t.mesh}`);
      else driven.push(`${check.name}→#${t.index}`);
    }
  }
  if (problems.length) throw new Error(problems.slice(0, 8).join("; ") + (problems.length > 8 ? `; … ${problems.length - 8} more` : ""));
  return `VRM ${after.version === "1" ? "1.0" : "0.x"}: ${after.expressions.length} expressions, new ${driven.join(", ")} at influence 1, 0 elsewhere`;
}
