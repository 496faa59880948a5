// A small, independent reader of glTF 2.0 files for the interop checks: the JSON, the
// buffers, and accessors decoded straight from the bytes (byteStride and sparse
// substitution included), so that what a client reports can be compared with what the
// file holds. It shares no code with morphmix or with any of the clients checked.

import { readFile } from "node:fs/promises";
import path from "node:path";

const GLB_MAGIC = 0x46546c67; // "glTF"
const CHUNK_JSON = 0x4e4f534a;
const CHUNK_BIN = 0x004e4942;

const COMPONENT = {
  5120: Int8Array,
  5121: Uint8Array,
  5122: Int16Array,
  5123: Uint16Array,
  5125: Uint32Array,
  5126: Float32Array,
};
const TYPE_SIZE = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT2: 4, MAT3: 9, MAT4: 16 };

export function isGlb(bytes) {
  return bytes.length >= 12 && new DataView(bytes.buffer, bytes.byteOffset, 4).getUint32(0, true) === GLB_MAGIC;
}

function parseGlb(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const length = view.getUint32(8, true);
  let offset = 12;
  let json;
  let bin;
  while (offset + 8 <= length) {
    const chunkLength = view.getUint32(offset, true);
    const chunkType = view.getUint32(offset + 4, true);
    const data = bytes.subarray(offset + 8, offset + 8 + chunkLength);
    if (chunkType === CHUNK_JSON) json = JSON.parse(new TextDecoder().decode(data));
    else if (chunkType === CHUNK_BIN && bin === undefined) bin = data;
    offset += 8 + chunkLength;
  }
  if (!json) throw new Error("GLB without a JSON chunk");
  return { json, bin };
}

function decodeDataUri(uri) {
  const comma = uri.indexOf(",");
  const header = uri.slice(5, comma);
  const payload = uri.slice(comma + 1);
  return header.endsWith(";base64")
    ? new Uint8Array(Buffer.from(payload, "base64"))
    : new Uint8Array(Buffer.from(decodeURIComponent(payload), "latin1"));
}

/** Loads a .gltf/.glb/.vrm: `{ file, glb, json, buffers: Uint8Array[], externalBuffers }`. */
export async function loadGltf(file) {
  const bytes = new Uint8Array(await readFile(file));
  const dir = path.dirname(path.resolve(file));
  let json;
  let bin;
  const glb = isGlb(bytes);
  if (glb) ({ json, bin } = parseGlb(bytes));
  else json = JSON.parse(new TextDecoder().decode(bytes));
  const buffers = [];
  const externalBuffers = {}; // uri → absolute path, for loaders that fetch by URI
  for (const [i, buffer] of (json.buffers ?? []).entries()) {
    if (buffer.uri === undefined && buffer.extensions?.EXT_meshopt_compression?.fallback) {
      // An EXT_meshopt_compression fallback buffer: no bytes, only compressed views point into it.
      buffers.push(new Uint8Array(0));
    } else if (buffer.uri === undefined) {
      if (!glb || i !== 0 || !bin) throw new Error(`buffer ${i} has no uri and is not the GLB's BIN chunk`);
      buffers.push(bin);
    } else if (buffer.uri.startsWith("data:")) {
      buffers.push(decodeDataUri(buffer.uri));
    } else {
      const abs = path.resolve(dir, decodeURIComponent(buffer.uri));
      externalBuffers[buffer.uri] = abs;
      buffers.push(new Uint8Array(await readFile(abs)));
    }
  }
  return { file, glb, bytes, json, buffers, externalBuffers };
}

function readElements(gltf, bufferViewIndex, byteOffset, count, TypedArray, ncomp) {
  const bv = gltf.json.bufferViews[bufferViewIndex];
  const buf = gltf.buffers[bv.buffer];
  const csize = TypedArray.BYTES_PER_ELEMENT;
  const stride = bv.byteStride ?? ncomp * csize;
  const start = buf.byteOffset + (bv.byteOffset ?? 0) + (byteOffset ?? 0);
  const view = new DataView(buf.buffer);
  const out = new TypedArray(count * ncomp);
  const getter = {
    1: (o) => (TypedArray === Int8Array ? view.getInt8(o) : view.getUint8(o)),
    2: (o) => (TypedArray === Int16Array ? view.getInt16(o, true) : view.getUint16(o, true)),
    4: (o) => (TypedArray === Float32Array ? view.getFloat32(o, true) : view.getUint32(o, true)),
  }[csize];
  for (let e = 0; e < count; e++) {
    for (let c = 0; c < ncomp; c++) out[e * ncomp + c] = getter(start + e * stride + c * csize);
  }
  return out;
}

/**
 * Accessor `index` as stored: `{ array, count, size, componentType, normalized, sparse }`,
 * where `array` has the accessor's component type (normalized integers are NOT scaled)
 * and sparse substitution applied over the bufferView data (or zeros without one).
 */
export function readAccessor(gltf, index) {
  const acc = gltf.json.accessors[index];
  const TypedArray = COMPONENT[acc.componentType];
  const size = TYPE_SIZE[acc.type];
  if (!TypedArray || !size) throw new Error(`accessor ${index}: unsupported ${acc.componentType}/${acc.type}`);
  if (size > 4 && acc.type !== "SCALAR") throw new Error(`accessor ${index}: matrices are not needed here`);
  const array =
    acc.bufferView !== undefined
      ? readElements(gltf, acc.bufferView, acc.byteOffset, acc.count, TypedArray, size)
      : new TypedArray(acc.count * size);
  if (acc.sparse) {
    const s = acc.sparse;
    const indices = readElements(gltf, s.indices.bufferView, s.indices.byteOffset, s.count, COMPONENT[s.indices.componentType], 1);
    const values = readElements(gltf, s.values.bufferView, s.values.byteOffset, s.count, TypedArray, size);
    for (let k = 0; k < s.count; k++) {
      for (let c = 0; c < size; c++) array[indices[k] * size + c] = values[k * size + c];
    }
  }
  return { array, count: acc.count, size, componentType: acc.componentType, normalized: !!acc.normalized, sparse: !!acc.sparse };
}

/** An accessor's elements as plain numbers, normalized integers decoded as the spec says. */
export function readAccessorFloat(gltf, index) {
  const a = readAccessor(gltf, index);
  if (a.componentType === 5126 || !a.normalized) return { ...a, values: Array.from(a.array) };
  const decode = {
    5120: (v) => Math.max(v / 127, -1),
    5121: (v) => v / 255,
    5122: (v) => Math.max(v / 32767, -1),
    5123: (v) => v / 65535,
  }[a.componentType];
  return { ...a, values: Array.from(a.array, decode) };
}

/** The target names glTF readers use: mesh.extras.targetNames, else the first primitive's. */
export function targetNamesOf(meshDef) {
  const fromMesh = meshDef.extras?.targetNames;
  if (Array.isArray(fromMesh)) return fromMesh;
  const fromPrim = meshDef.primitives?.[0]?.extras?.targetNames;
  return Array.isArray(fromPrim) ? fromPrim : null;
}

/** Bit-exact equality of two numbers as float32 (NaN == NaN, -0 != +0). */
export function sameFloat32(a, b) {
  const x = new Float32Array([a, b]);
  const u = new Uint32Array(x.buffer);
  return u[0] === u[1];
}
