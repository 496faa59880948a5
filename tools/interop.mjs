#!/usr/bin/env node
// Interoperability suite: builds every asset with morphmix and loads each output in real
// glTF clients.
//
//   node tools/interop.mjs --morphmix target/release/morphmix \
//     --assets samples --assets ../shared/assets --out DIR \
//     [--recipes tests/interop/recipes] [--clients validator,three,three-vrm,gltf-transform,formula,blender]
//     [--sparse auto|always|never] [--blender-python tools/.venv-blender/bin/python]
//
// For every .gltf/.glb/.vrm under each --assets folder (searched recursively) it
//  1. picks the recipe tests/interop/recipes/<stem>.yaml, or else <prefix>.yaml where the
//     asset's stem is "<prefix>_…" (head_10k.glb and head_100k.glb use head.yaml); an
//     asset without a recipe fails;
//  2. runs `morphmix build RECIPE -i ASSET -o DIR/<name>_<ext>/<name>.<ext> --json` and
//     checks with `morphmix inspect --json` that the output has the input's targets, in
//     order, plus the new ones;
//  3. reads the new targets' POSITION deltas back from the output file with its own
//     reader (tools/interop/gltf-raw.mjs) and writes, per asset, expect.json: a few
//     sample vertices (the most moved, one partly moved, unmoved ones) with base
//     position, delta and base + delta;
//  4. checks with each client, one line per client per asset:
//       validator       Khronos glTF-Validator (tools/validate.mjs): 0 errors, and no
//                       warning code that the input does not already have;
//       three           three.js GLTFLoader: morphTargetDictionary, morph attribute
//                       count and the new targets' values (tools/interop/three-check.mjs);
//       three-vrm       VRM outputs only: @pixiv/three-vrm's expression manager has one
//                       new expression per registered target, and setting it to 1 gives
//                       influence 1 at the target's index, 0 elsewhere
//                       (tools/interop/three-vrm-check.mjs);
//       gltf-transform  NodeIO: target counts per primitive, names, bit-equal POSITION
//                       arrays and the samples' base + delta (transform-check.mjs);
//       formula         the new deltas against the recipe's formula and its float masks
//                       (formula.mjs);
//       blender         Blender's glTF importer (PyPI bpy in tools/.venv-blender,
//                       tools/blender_check.py): shape keys by name and index, and the
//                       samples' key.data[i].co against base + delta.
// Lines look like `interop: three.js ict_facekit.glb ok (targets 59, new: …)` or
// `interop: three.js X FAIL: …`. The last line is `interop: N passed, N failed`. The exit
// code is 1 when anything failed, 2 on bad usage.

import { spawnSync } from "node:child_process";
import { existsSync } from "node:fs";
import { mkdir, readdir, readFile, rm, writeFile } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath } from "node:url";

import YAML from "yaml";

import { checkFormula } from "./interop/formula.mjs";
import { loadGltf, readAccessorFloat, targetNamesOf } from "./interop/gltf-raw.mjs";
import { checkThree } from "./interop/three-check.mjs";
import { checkThreeVrm } from "./interop/three-vrm-check.mjs";
import { checkTransform } from "./interop/transform-check.mjs";

const TOOLS = path.dirname(fileURLToPath(import.meta.url));
const ROOT = path.dirname(TOOLS);
const ALL_CLIENTS = ["validator", "three", "three-vrm", "gltf-transform", "formula", "blender"];
const CLIENT_LABEL = {
  validator: "validator",
  three: "three.js",
  "three-vrm": "three-vrm",
  "gltf-transform": "gltf-transform",
  formula: "formula",
  blender: "blender",
};
const USAGE =
  "usage: node tools/interop.mjs --morphmix BIN --assets DIR [--assets DIR]... --out DIR [--recipes DIR] [--clients LIST] [--sparse MODE] [--blender-python PY]";

function parseArgs(argv) {
  const opts = {
    morphmix: path.join(ROOT, "target/release/morphmix"),
    assets: [],
    out: null,
    recipes: path.join(ROOT, "tests/interop/recipes"),
    clients: ALL_CLIENTS,
    sparse: "auto",
    blenderPython: path.join(TOOLS, ".venv-blender/bin/python"),
  };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) throw new Error(`${a} needs a value`);
      return argv[++i];
    };
    if (a === "--morphmix") opts.morphmix = path.resolve(value());
    else if (a === "--assets") opts.assets.push(path.resolve(value()));
    else if (a === "--out") opts.out = path.resolve(value());
    else if (a === "--recipes") opts.recipes = path.resolve(value());
    else if (a === "--sparse") opts.sparse = value();
    else if (a === "--blender-python") opts.blenderPython = path.resolve(value());
    else if (a === "--clients") {
      opts.clients = value().split(",").filter(Boolean);
      const unknown = opts.clients.filter((c) => !ALL_CLIENTS.includes(c));
      if (unknown.length) throw new Error(`unknown client(s) ${unknown.join(", ")}; known: ${ALL_CLIENTS.join(", ")}`);
    } else if (a === "--help" || a === "-h") {
      console.log(USAGE);
      process.exit(0);
    } else throw new Error(`unknown argument ${a}`);
  }
  if (!opts.out) throw new Error("--out is required");
  if (opts.assets.length === 0) throw new Error("at least one --assets folder is required");
  return opts;
}

async function findAssets(dir) {
  const out = [];
  for (const entry of await readdir(dir, { withFileTypes: true })) {
    const p = path.join(dir, entry.name);
    if (entry.isDirectory()) out.push(...(await findAssets(p)));
    else if (/\.(gltf|glb|vrm)$/i.test(entry.name)) out.push(p);
  }
  return out.sort();
}

function findRecipe(recipesDir, asset) {
  const stem = path.basename(asset).replace(/\.[^.]+$/, "");
  const exact = path.join(recipesDir, `${stem}.yaml`);
  if (existsSync(exact)) return exact;
  const parts = stem.split("_");
  for (let n = parts.length - 1; n >= 1; n--) {
    const candidate = path.join(recipesDir, `${parts.slice(0, n).join("_")}.yaml`);
    if (existsSync(candidate)) return candidate;
  }
  return null;
}

function run(cmd, args, options = {}) {
  const started = process.hrtime.bigint();
  const r = spawnSync(cmd, args, { encoding: "utf8", maxBuffer: 256 * 1024 * 1024, ...options });
  const seconds = Number(process.hrtime.bigint() - started) / 1e9;
  if (r.error) throw new Error(`${path.basename(cmd)}: ${r.error.message}`);
  return { ...r, seconds };
}

function firstLines(text, n = 6) {
  return (text ?? "").trim().split("\n").slice(0, n).join(" | ");
}

function morphmixJson(opts, args) {
  const r = run(opts.morphmix, args);
  if (r.status !== 0) throw new Error(`morphmix ${args[0]} exited ${r.status}: ${firstLines(r.stderr || r.stdout)}`);
  return { json: JSON.parse(r.stdout), seconds: r.seconds, stderr: r.stderr };
}

/** Sample vertices of each new target: the most moved, one partly moved, unmoved ones. */
function pickSamples(raw, newTargets) {
  const samples = [];
  for (const t of newTargets) {
    const meshDef = raw.json.meshes[t.mesh];
    const maskNames = [...new Set(meshDef.primitives.flatMap((p) => Object.keys(p.attributes)))].filter((n) => n.startsWith(`_MASK_${t.name}_`));
    const all = [];
    for (const [p, primDef] of meshDef.primitives.entries()) {
      const base = readAccessorFloat(raw, primDef.attributes.POSITION).values;
      const delta = readAccessorFloat(raw, primDef.targets[t.index].POSITION).values;
      for (let v = 0; v < base.length / 3; v++) {
        const d = delta.slice(v * 3, v * 3 + 3);
        all.push({ p, v, b: base.slice(v * 3, v * 3 + 3), d, len: Math.hypot(...d) });
      }
    }
    const moved = all.filter((s) => s.len > 0).sort((a, b) => b.len - a.len);
    const still = all.filter((s) => s.len === 0);
    const picked = [];
    const key = (s) => s.b.map((x) => x.toPrecision(6)).join(",");
    const seen = new Set();
    const take = (s) => {
      if (s && !seen.has(key(s))) {
        seen.add(key(s));
        picked.push(s);
      }
    };
    for (const s of moved) {
      if (picked.length >= 3) break;
      take(s);
    }
    const partly = moved.filter((s) => s.len < 0.9 * moved[0].len);
    take(partly[Math.floor(partly.length / 2)]);
    take(still[0]);
    take(still[Math.floor(still.length / 2)]);
    for (const s of picked) {
      samples.push({
        targetName: t.name,
        target: t.index,
        mesh: t.mesh,
        primitive: s.p,
        vertex: s.v,
        base: s.b,
        delta: s.d,
        expected: s.b.map((x, c) => Math.fround(x + s.d[c])),
        masks: Object.fromEntries(
          maskNames
            .filter((n) => meshDef.primitives[s.p].attributes[n] !== undefined)
            .map((n) => [n, readAccessorFloat(raw, meshDef.primitives[s.p].attributes[n]).values[s.v]]),
        ),
      });
    }
  }
  return samples;
}

async function validatorCheck(assetPath, outPath) {
  const r = run(process.execPath, [path.join(TOOLS, "validate.mjs"), assetPath, outPath]);
  const lines = r.stdout.trim().split("\n").filter(Boolean).map((l) => JSON.parse(l));
  if (lines.length !== 2) throw new Error(`validate.mjs printed ${lines.length} reports: ${firstLines(r.stderr)}`);
  const [input, output] = lines;
  const codes = (rep, severity) => new Set(rep.messages.filter((m) => m.severity === severity).map((m) => m.code));
  const problems = [];
  if (output.errors > 0) {
    const errs = output.messages.filter((m) => m.severity === 0).slice(0, 5);
    problems.push(`${output.errors} errors: ${errs.map((m) => `${m.code} at ${m.pointer || m.offset}: ${m.message}`).join("; ")}`);
  }
  const inWarn = codes(input, 1);
  const newWarn = output.messages.filter((m) => m.severity === 1 && !inWarn.has(m.code));
  if (newWarn.length)
    problems.push(`new warning codes: ${newWarn.slice(0, 5).map((m) => `${m.code} at ${m.pointer}: ${m.message}`).join("; ")}`);
  if (problems.length) throw new Error(problems.join("; "));
  const carried = [...codes(output, 1)];
  return `0 errors, ${output.warnings} warnings${carried.length ? ` (${carried.join(", ")}, as in the input: ${input.warnings})` : ""}, ${output.infos} infos, ${output.hints} hints`;
}

function blenderCheck(opts, expectPath, label) {
  if (!existsSync(opts.blenderPython))
    throw new Error(`no Blender Python at ${opts.blenderPython}: run bash tools/setup-blender.sh`);
  const r = run(opts.blenderPython, [path.join(TOOLS, "blender_check.py"), expectPath], { timeout: 600_000 });
  const lines = (r.stdout ?? "").split("\n").filter((l) => l.startsWith("interop: blender "));
  const last = lines.at(-1);
  if (r.status === 0 && last && / ok( |$)/.test(last)) return last.replace(`interop: blender ${label} ok `, "").replace(/^\(|\)$/g, "");
  const reason = last ? last.replace(`interop: blender ${label} FAIL: `, "") : `exited ${r.status ?? r.signal}: ${firstLines(r.stderr, 10) || firstLines(r.stdout, 10)}`;
  throw new Error(reason);
}

async function main() {
  let opts;
  try {
    opts = parseArgs(process.argv.slice(2));
  } catch (err) {
    console.error(`interop.mjs: ${err.message}\n${USAGE}`);
    process.exit(2);
  }
  if (!existsSync(opts.morphmix)) {
    console.error(`interop.mjs: no morphmix binary at ${opts.morphmix} (cargo build --release)`);
    process.exit(2);
  }
  const assets = [];
  for (const dir of opts.assets) assets.push(...(await findAssets(dir)));
  const labels = new Map();
  for (const a of assets) {
    const label = path.basename(a);
    if (labels.has(label)) {
      console.error(`interop.mjs: two assets named ${label}: ${labels.get(label)} and ${a}`);
      process.exit(2);
    }
    labels.set(label, a);
  }
  await mkdir(opts.out, { recursive: true });

  const results = [];
  const report = (client, label, ok, detail, seconds) => {
    results.push({ client, label, ok, detail, seconds });
    const time = seconds !== undefined ? ` [${seconds.toFixed(1)} s]` : "";
    console.log(`interop: ${CLIENT_LABEL[client] ?? client} ${label} ${ok ? `ok (${detail})` : `FAIL: ${detail}`}${time}`);
  };
  const timed = async (client, label, fn) => {
    const started = process.hrtime.bigint();
    try {
      const detail = await fn();
      report(client, label, true, detail, Number(process.hrtime.bigint() - started) / 1e9);
    } catch (err) {
      report(client, label, false, err?.message ?? String(err), Number(process.hrtime.bigint() - started) / 1e9);
    }
  };

  for (const asset of assets) {
    const label = path.basename(asset);
    const outDir = path.join(opts.out, label.replace(/\./g, "_"));
    const outPath = path.join(outDir, label);
    const recipePath = findRecipe(opts.recipes, asset);
    let ctx = null;
    await timed("morphmix", label, async () => {
      if (!recipePath) throw new Error(`no recipe for ${asset} in ${opts.recipes} (add ${label.replace(/\.[^.]+$/, "")}.yaml)`);
      await rm(outDir, { recursive: true, force: true });
      await mkdir(outDir, { recursive: true });
      const build = morphmixJson(opts, ["build", recipePath, "-i", asset, "-o", outPath, "--sparse", opts.sparse, "--json"]);
      await writeFile(path.join(outDir, "build.json"), JSON.stringify(build.json, null, 2));
      const before = morphmixJson(opts, ["inspect", asset, "--json"]).json;
      const after = morphmixJson(opts, ["inspect", outPath, "--json"]).json;
      const newTargets = [];
      for (const t of build.json.targets) {
        const idx = after.meshes[t.mesh].targets.findIndex((x) => x.name === t.name);
        if (idx < 0) throw new Error(`inspect of the output has no target ${t.name} in mesh ${t.mesh}`);
        newTargets.push({ mesh: t.mesh, index: idx, name: t.name });
      }
      if (newTargets.length === 0) throw new Error("the build added no target");
      for (const [m, mesh] of after.meshes.entries()) {
        const old = before.meshes[m].targets.map((t) => t.name);
        const added = newTargets.filter((t) => t.mesh === m).map((t) => t.name);
        const got = mesh.targets.map((t) => t.name);
        // Unnamed inputs ("#0") get names in the output: compare count and named ones.
        const wantNames = before.meshes[m].names_from === "index" ? null : [...old, ...added];
        if (got.length !== old.length + added.length || (wantNames && JSON.stringify(got) !== JSON.stringify(wantNames)))
          throw new Error(`mesh ${m}: output targets ${JSON.stringify(got).slice(0, 300)}, expected the input's ${old.length} then ${JSON.stringify(added)}`);
      }
      const raw = await loadGltf(outPath);
      const rawIn = await loadGltf(asset);
      const masks = [];
      for (const m of new Set(newTargets.map((t) => t.mesh))) {
        const inAttrs = new Set(rawIn.json.meshes[m].primitives.flatMap((p) => Object.keys(p.attributes)));
        const attrs = new Set(raw.json.meshes[m].primitives.flatMap((p) => Object.keys(p.attributes)));
        for (const a of attrs) if (!inAttrs.has(a) && a.startsWith("_MASK_")) masks.push({ mesh: m, attribute: a });
      }
      if (masks.length === 0) throw new Error("the build wrote no _MASK_ attribute");
      const samples = pickSamples(raw, newTargets);
      const newTargetMeshes = [...new Set(newTargets.map((t) => t.mesh))];
      const expect = {
        asset: label,
        file: outPath,
        meshes: newTargetMeshes.map((m) => ({
          index: m,
          name: raw.json.meshes[m].name ?? null,
          targets: raw.json.meshes[m].primitives[0].targets.length,
          targetNames: targetNamesOf(raw.json.meshes[m]),
          diameter: after.meshes[m].diameter,
        })),
        newTargets,
        masks,
        samples,
      };
      const expectPath = path.join(outDir, "expect.json");
      await writeFile(expectPath, JSON.stringify(expect, null, 2));
      const recipe = YAML.parse(await readFile(recipePath, "utf8"));
      ctx = { label, asset, outPath, raw, rawIn, newTargets, newTargetMeshes, masks, samples, expectPath, recipe };
      const counts = newTargetMeshes.map((m) => after.meshes[m].targets.length).join("/");
      return `${path.relative(ROOT, recipePath)} → ${path.relative(process.cwd(), outPath)}: targets ${counts}, new: ${newTargets.map((t) => `${t.name}@${t.index}`).join(", ")}; masks ${masks.map((k) => k.attribute).join(", ")}; build ${build.seconds.toFixed(2)} s`;
    });
    for (const client of opts.clients) {
      // three-vrm reads only VRM files: other assets have nothing for it to check.
      if (client === "three-vrm" && ctx && !ctx.raw.json.extensions?.VRM && !ctx.raw.json.extensions?.VRMC_vrm) continue;
      if (!ctx) {
        report(client, label, false, "not run: the morphmix build failed");
        continue;
      }
      await timed(client, label, async () => {
        switch (client) {
          case "validator":
            return validatorCheck(asset, outPath);
          case "three":
            return checkThree(ctx);
          case "three-vrm":
            return checkThreeVrm(ctx);
          case "gltf-transform":
            return checkTransform(ctx);
          case "formula": {
            const r = checkFormula(ctx, ctx.recipe);
            if (r.checked.length === 0) throw new Error(`no new target has float masks for all its regions (skipped ${r.skipped.join(", ")})`);
            return `${r.checked.join(", ")} = base + Σ s·w̃·(target − base) with w from their masks, over ${r.vertices} vertices${r.skipped.length ? `; not checked (regions without a mask): ${r.skipped.join(", ")}` : ""}`;
          }
          case "blender":
            return blenderCheck(opts, ctx.expectPath, label);
        }
      });
    }
  }

  const failed = results.filter((r) => !r.ok);
  if (failed.length) {
    console.log("\ninterop: failures:");
    for (const f of failed) console.log(`  ${CLIENT_LABEL[f.client] ?? f.client} ${f.label}: ${f.detail}`);
  }
  console.log(`\ninterop: ${results.length - failed.length} passed, ${failed.length} failed`);
  process.exitCode = failed.length ? 1 : 0;
}

await main();
