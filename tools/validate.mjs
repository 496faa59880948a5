#!/usr/bin/env node
// Validates glTF 2.0 assets with the Khronos glTF-Validator pinned in package-lock.json.
//
//   node tools/validate.mjs [--ignore CODE]... FILE...
//
// FILE is a .gltf, .glb or .vrm (a .vrm is a GLB); other names are validated with the
// format detected from the first byte. External resources (buffers, images) are read
// relative to the asset; data URIs are decoded by the validator itself.
//
// Prints one JSON line per FILE, in argument order:
//   {"file", "errors", "warnings", "infos", "hints",
//    "messages": [{"code", "severity", "pointer", "message", "offset"?}]}
// severity: 0 error, 1 warning, 2 info, 3 hint. `pointer` is the JSON pointer of the
// issue ("" when the validator gives none; binary-data issues carry a byte `offset`).
// A file that cannot be read reports one IO_ERROR, and a file the validator refuses (it
// rejects its promise) one VALIDATOR_FAILED, both counted as errors.
//
// Every issue is reported (no maxIssues cap, nothing ignored unless --ignore CODE).
// Exit code: 0 when every file has 0 errors, 1 when any has errors, 2 on bad usage.

import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const USAGE = "usage: node tools/validate.mjs [--ignore CODE]... FILE...";

function parseArgs(argv) {
  const files = [];
  const ignored = [];
  for (let i = 0; i < argv.length; i++) {
    const arg = argv[i];
    if (arg === "--ignore") {
      if (i + 1 >= argv.length) throw new Error("--ignore needs an issue code");
      ignored.push(argv[++i]);
    } else if (arg === "--help" || arg === "-h") {
      console.log(USAGE);
      process.exit(0);
    } else if (arg === "--") {
      files.push(...argv.slice(i + 1));
      break;
    } else if (arg.startsWith("-")) {
      throw new Error(`unknown option ${arg}`);
    } else {
      files.push(arg);
    }
  }
  if (files.length === 0) throw new Error("no files given");
  return { files, ignored };
}

function formatOf(file) {
  switch (path.extname(file).toLowerCase()) {
    case ".gltf":
      return "gltf";
    case ".glb":
    case ".vrm":
      return "glb";
    default:
      return undefined; // let the validator detect it
  }
}

function failure(file, code, message) {
  return {
    file,
    errors: 1,
    warnings: 0,
    infos: 0,
    hints: 0,
    messages: [{ code, severity: 0, pointer: "", message }],
  };
}

async function validateFile(file, ignored) {
  let data;
  try {
    data = new Uint8Array(await readFile(file));
  } catch (err) {
    return failure(file, "IO_ERROR", String(err.message ?? err));
  }
  const dir = path.dirname(path.resolve(file));
  let report;
  try {
    report = await validator.validateBytes(data, {
      uri: path.basename(file),
      format: formatOf(file),
      maxIssues: 0, // 0 = unlimited: counts are never truncated
      ignoredIssues: ignored,
      writeTimestamp: false,
      externalResourceFunction: async (uri) =>
        new Uint8Array(await readFile(path.resolve(dir, decodeURIComponent(uri)))),
    });
  } catch (err) {
    return failure(file, "VALIDATOR_FAILED", String(err?.message ?? err));
  }
  const issues = report.issues;
  return {
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    hints: issues.numHints,
    messages: issues.messages.map((m) => ({
      code: m.code,
      severity: m.severity,
      pointer: m.pointer ?? "",
      message: m.message,
      ...(m.offset !== undefined ? { offset: m.offset } : {}),
    })),
  };
}

let args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (err) {
  console.error(`validate.mjs: ${err.message}\n${USAGE}`);
  process.exit(2);
}

let anyErrors = false;
for (const file of args.files) {
  const result = await validateFile(file, args.ignored);
  anyErrors ||= result.errors > 0;
  process.stdout.write(JSON.stringify(result) + "\n");
}
// Set the code rather than calling exit() so that a piped stdout is flushed.
process.exitCode = anyErrors ? 1 : 0;
