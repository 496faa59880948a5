// The recipe's own arithmetic, re-done from the output file: for a new target with base
// expression E0 and regions r (target E_r, strength s_r), docs/recipe.md and
// src/compose.rs define, per glTF vertex,
//
//   Δ = Δ_E0 + Σ_r s_r · w̃_r · (Δ_Er − Δ_E0)
//
// with w_r the region weight that the recipe's float mask _MASK_<TARGET>_<REGION> exports
// (before overlap and strength) and w̃ the overlap rule applied (normalize: scaled to sum 1
// where the sum exceeds 1; add: as is; max: only the strongest). Everything is read from
// the output file: the old targets' POSITION deltas, the masks and the new target.

import { readAccessorFloat, targetNamesOf } from "./gltf-raw.mjs";

function resolveTarget(name, names) {
  const m = /^#(\d+)$/.exec(name);
  if (m) return Number(m[1]);
  const i = names ? names.indexOf(name) : -1;
  if (i < 0) throw new Error(`expression names an unknown target ${JSON.stringify(name)}`);
  return i;
}

/** An expression as [[targetIndex, weight]]. */
function terms(expr, names) {
  if (expr === undefined || expr === null || expr === "neutral") return [];
  if (typeof expr === "string") return [[resolveTarget(expr, names), 1]];
  if (typeof expr === "object") return Object.entries(expr).map(([k, w]) => [resolveTarget(k, names), Number(w)]);
  throw new Error(`unreadable expression ${JSON.stringify(expr)}`);
}

function regionName(use) {
  if (use.name) return use.name;
  if (typeof use.region === "string") return use.region;
  return null;
}

/**
 * Checks every new target whose recipe entry has float masks for all of its regions.
 * Returns { checked: [names], skipped: [names], vertices }; throws on a mismatch.
 */
export function checkFormula(ctx, recipe) {
  const json = ctx.raw.json;
  const checked = [];
  const skipped = [];
  let vertices = 0;
  const problems = [];
  const defaults = recipe.defaults ?? {};
  for (const t of ctx.newTargets) {
    const entry = (recipe.targets ?? []).find((e) => e.name === t.name);
    if (!entry) throw new Error(`new target ${t.name} is not in the recipe`);
    const meshDef = json.meshes[t.mesh];
    const names = targetNamesOf(meshDef);
    const uses = entry.regions ?? [];
    const regionNames = uses.map(regionName);
    const maskNames = regionNames.map((r) => (r === null ? null : `_MASK_${t.name}_${r}`));
    if (maskNames.some((n) => n === null || meshDef.primitives.some((p) => p.attributes[n] === undefined))) {
      skipped.push(t.name);
      continue;
    }
    const overlap = entry.overlap ?? defaults.overlap ?? "normalize";
    const base = terms(entry.base, names);
    const regionTerms = uses.map((u) => terms(u.target, names));
    const strengths = uses.map((u) => Number(u.strength ?? defaults.strength ?? 1));
    for (const [p, primDef] of meshDef.primitives.entries()) {
      const deltaOf = new Map();
      const delta = (ti) => {
        if (!deltaOf.has(ti)) {
          const acc = primDef.targets[ti]?.POSITION;
          deltaOf.set(ti, acc === undefined ? null : readAccessorFloat(ctx.raw, acc).values);
        }
        return deltaOf.get(ti);
      };
      const exprDelta = (ts, v, c) => ts.reduce((sum, [ti, w]) => sum + w * (delta(ti)?.[v * 3 + c] ?? 0), 0);
      const masks = maskNames.map((n) => readAccessorFloat(ctx.raw, primDef.attributes[n]).values);
      const written = readAccessorFloat(ctx.raw, primDef.targets[t.index].POSITION).values;
      const n = json.accessors[primDef.attributes.POSITION].count;
      let bad = 0;
      let first = "";
      for (let v = 0; v < n; v++) {
        let w = masks.map((mask) => mask[v]);
        if (overlap === "normalize") {
          const sum = w.reduce((a, b) => a + b, 0);
          if (sum > 1) w = w.map((x) => x / sum);
        } else if (overlap === "max") {
          const best = w.indexOf(Math.max(...w));
          w = w.map((x, i) => (i === best ? x : 0));
        }
        const k = w.map((x, i) => x * strengths[i]);
        for (let c = 0; c < 3; c++) {
          const from = exprDelta(base, v, c);
          let want = from;
          let scale = Math.abs(from);
          for (const [i, ts] of regionTerms.entries()) {
            const to = exprDelta(ts, v, c);
            want += k[i] * (to - from);
            scale += Math.abs(to);
          }
          const got = written[v * 3 + c];
          if (Math.abs(got - want) > 1e-5 * scale + 1e-9) {
            if (!bad) first = `vertex ${v}[${c}]: file ${got}, recipe ${want} (weights ${w.map((x) => x.toFixed(4))})`;
            bad++;
          }
        }
      }
      vertices += n;
      if (bad) problems.push(`${t.name} primitive ${p}: ${bad} components differ from the recipe's formula (first: ${first})`);
    }
    checked.push(t.name);
  }
  if (problems.length) throw new Error(problems.slice(0, 6).join("; "));
  return { checked, skipped, vertices };
}
