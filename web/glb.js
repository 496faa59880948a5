// GLB → plain arrays: the document, its accessors (dense, sparse, normalized integers,
// interleaved views) and the scene's triangle primitives with their world matrices.
// Only what the viewer draws is decoded: positions, indices, morph target POSITION
// deltas, scalar `_MASK_*` attributes, UVs, and embedded images on request.

const COMPONENTS = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT4: 16 };
const TYPES = {
  5120: [Int8Array, 1, 127],
  5121: [Uint8Array, 1, 255],
  5122: [Int16Array, 2, 32767],
  5123: [Uint16Array, 2, 65535],
  5125: [Uint32Array, 4, 4294967295],
  5126: [Float32Array, 4, 1],
};

/// Splits a GLB into its JSON document and binary chunk.
export function parseGlb(buffer) {
  const view = new DataView(buffer);
  if (buffer.byteLength < 20 || view.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB file');
  const length = Math.min(view.getUint32(8, true), buffer.byteLength);
  let offset = 12;
  let json = null;
  let bin = null;
  while (offset + 8 <= length) {
    const size = view.getUint32(offset, true);
    const type = view.getUint32(offset + 4, true);
    const start = offset + 8;
    if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, start, size)));
    else if (type === 0x004e4942) bin = new Uint8Array(buffer, start, size);
    offset = start + ((size + 3) & ~3);
  }
  if (!json) throw new Error('GLB without a JSON chunk');
  return { json, bin };
}

function bufferBytes(doc, bin, index) {
  const buffer = doc.buffers[index];
  if (buffer.uri === undefined) return bin;
  const comma = buffer.uri.indexOf(',');
  if (!buffer.uri.startsWith('data:') || comma < 0) throw new Error(`buffer ${index} is not embedded`);
  const raw = atob(buffer.uri.slice(comma + 1));
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}

/// Reads `count` elements of `n` components from a bufferView into a Float32Array
/// (normalized integers scaled to [0, 1] or [-1, 1]).
function readView(doc, bin, viewIndex, byteOffset, componentType, n, count, normalized) {
  const bv = doc.bufferViews[viewIndex];
  const bytes = bufferBytes(doc, bin, bv.buffer);
  const [Type, size, max] = TYPES[componentType];
  const stride = bv.byteStride || size * n;
  const base = bytes.byteOffset + (bv.byteOffset || 0) + (byteOffset || 0);
  const dv = new DataView(bytes.buffer);
  const out = new Float32Array(count * n);
  const get = {
    5120: (o) => dv.getInt8(o),
    5121: (o) => dv.getUint8(o),
    5122: (o) => dv.getInt16(o, true),
    5123: (o) => dv.getUint16(o, true),
    5125: (o) => dv.getUint32(o, true),
    5126: (o) => dv.getFloat32(o, true),
  }[componentType];
  if (!get || !Type) throw new Error(`component type ${componentType}`);
  for (let i = 0; i < count; i++) {
    for (let c = 0; c < n; c++) {
      let v = get(base + i * stride + c * size);
      if (normalized && componentType !== 5126) v = Math.max(v / max, -1);
      out[i * n + c] = v;
    }
  }
  return out;
}

function readIndices(doc, bin, viewIndex, byteOffset, componentType, count) {
  const values = readView(doc, bin, viewIndex, byteOffset, componentType, 1, count, false);
  return Uint32Array.from(values);
}

/// An accessor as a Float32Array of count × components.
export function readAccessor(doc, bin, index) {
  const a = doc.accessors[index];
  const n = COMPONENTS[a.type];
  const out =
    a.bufferView === undefined
      ? new Float32Array(a.count * n)
      : readView(doc, bin, a.bufferView, a.byteOffset, a.componentType, n, a.count, a.normalized);
  if (a.sparse) {
    const s = a.sparse;
    const at = readIndices(doc, bin, s.indices.bufferView, s.indices.byteOffset, s.indices.componentType, s.count);
    const values = readView(doc, bin, s.values.bufferView, s.values.byteOffset, a.componentType, n, s.count, a.normalized);
    for (let i = 0; i < s.count; i++) for (let c = 0; c < n; c++) out[at[i] * n + c] = values[i * n + c];
  }
  return out;
}

function multiply(a, b) {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++)
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  return out;
}

function localMatrix(node) {
  if (node.matrix) return Float32Array.from(node.matrix);
  const [x, y, z, w] = node.rotation || [0, 0, 0, 1];
  const [sx, sy, sz] = node.scale || [1, 1, 1];
  const [tx, ty, tz] = node.translation || [0, 0, 0];
  return Float32Array.from([
    (1 - 2 * (y * y + z * z)) * sx, 2 * (x * y + z * w) * sx, 2 * (x * z - y * w) * sx, 0,
    2 * (x * y - z * w) * sy, (1 - 2 * (x * x + z * z)) * sy, 2 * (y * z + x * w) * sy, 0,
    2 * (x * z + y * w) * sz, 2 * (y * z - x * w) * sz, (1 - 2 * (x * x + y * y)) * sz, 0,
    tx, ty, tz, 1,
  ]);
}

/// The triangle primitives the default scene shows: per primitive its mesh, world
/// matrix, neutral positions, triangle indices, POSITION deltas per target and the
/// scalar `_MASK_*` attributes by name. Skins are not applied (the bind pose shows).
export function loadScene(buffer) {
  const { json: doc, bin } = parseGlb(buffer);
  const draws = [];
  const decoded = new Map();
  const visit = (n, parent, depth) => {
    const node = doc.nodes?.[n];
    if (!node || depth > 256) return;
    const world = multiply(parent, localMatrix(node));
    if (node.mesh !== undefined) {
      for (const prim of primitivesOf(doc, bin, node.mesh, decoded)) draws.push({ ...prim, world });
    }
    for (const child of node.children || []) visit(child, world, depth + 1);
  };
  const identity = Float32Array.from([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
  const scene = doc.scenes?.[doc.scene ?? 0];
  const roots = scene ? scene.nodes || [] : (doc.meshes || []).map((_, m) => ({ mesh: m }));
  if (scene) for (const n of roots) visit(n, identity, 0);
  else for (const { mesh } of roots) for (const prim of primitivesOf(doc, bin, mesh, decoded)) draws.push({ ...prim, world: identity });
  return { doc, bin, draws };
}

/// The bytes and MIME type of an image stored in a bufferView (what morphmix embeds).
export function imageBytes(doc, bin, index) {
  const image = doc.images?.[index];
  if (!image || image.bufferView === undefined) return null;
  const bv = doc.bufferViews[image.bufferView];
  const bytes = bufferBytes(doc, bin, bv.buffer);
  return { bytes: bytes.slice(bv.byteOffset || 0, (bv.byteOffset || 0) + bv.byteLength), type: image.mimeType || 'image/png' };
}

function primitivesOf(doc, bin, m, decoded) {
  if (decoded.has(m)) return decoded.get(m);
  const mesh = doc.meshes[m];
  const out = [];
  mesh.primitives.forEach((p, index) => {
    if ((p.mode ?? 4) !== 4 || p.attributes.POSITION === undefined) return;
    const positions = readAccessor(doc, bin, p.attributes.POSITION);
    const count = positions.length / 3;
    const indices =
      p.indices === undefined
        ? Uint32Array.from({ length: count }, (_, i) => i)
        : Uint32Array.from(readAccessor(doc, bin, p.indices));
    const targets = (p.targets || []).map((t) => (t.POSITION === undefined ? null : readAccessor(doc, bin, t.POSITION)));
    const masks = {};
    const uvs = {};
    for (const [name, accessor] of Object.entries(p.attributes)) {
      if (name.startsWith('_MASK_') && doc.accessors[accessor].type === 'SCALAR') masks[name] = readAccessor(doc, bin, accessor);
      if (name.startsWith('TEXCOORD_')) uvs[Number(name.slice(9))] = readAccessor(doc, bin, accessor);
    }
    out.push({ mesh: m, primitive: index, material: p.material ?? null, positions, indices, targets, masks, uvs, count });
  });
  decoded.set(m, out);
  return out;
}
