// The asset's morph weight animations, played only when the user asks: a channel that
// animates a node's `weights` drives the sliders of that node's mesh. Samplers follow
// glTF 2.0 §3.11: STEP, LINEAR, and CUBICSPLINE (in-tangent, value, out-tangent per key,
// tangents scaled by the key interval).

import { readAccessor } from './glb.js';

/// The animations of `scene` with at least one weights channel:
/// [{ name, duration, channels: [{ mesh, times, values, width, interpolation }] }].
export function weightAnimations(scene) {
  const doc = scene.doc;
  const out = [];
  (doc.animations || []).forEach((animation, i) => {
    const channels = [];
    for (const channel of animation.channels || []) {
      if (channel.target?.path !== 'weights') continue;
      const mesh = doc.nodes?.[channel.target.node]?.mesh;
      const sampler = animation.samplers?.[channel.sampler];
      if (mesh === undefined || !sampler) continue;
      const times = readAccessor(doc, scene.bin, sampler.input);
      const values = readAccessor(doc, scene.bin, sampler.output);
      const interpolation = sampler.interpolation || 'LINEAR';
      const perKey = interpolation === 'CUBICSPLINE' ? 3 : 1;
      const width = times.length > 0 ? Math.floor(values.length / (times.length * perKey)) : 0;
      if (width > 0) channels.push({ mesh, times, values, width, interpolation });
    }
    if (channels.length === 0) return;
    const duration = Math.max(...channels.map((c) => c.times[c.times.length - 1] || 0));
    out.push({ name: animation.name || `animation ${i}`, duration, channels });
  });
  return out;
}

/// The weights of `channel` at time `t` (seconds), one per morph target it animates.
export function sampleWeights(channel, t) {
  const { times, values, width, interpolation } = channel;
  const last = times.length - 1;
  const cubic = interpolation === 'CUBICSPLINE';
  const stride = cubic ? 3 * width : width;
  const value = (k, j) => values[k * stride + (cubic ? width : 0) + j];
  const out = new Float32Array(width);
  if (t <= times[0] || last === 0) {
    for (let j = 0; j < width; j++) out[j] = value(0, j);
    return out;
  }
  if (t >= times[last]) {
    for (let j = 0; j < width; j++) out[j] = value(last, j);
    return out;
  }
  let k = 0;
  while (k < last - 1 && times[k + 1] <= t) k++;
  const dt = times[k + 1] - times[k];
  const s = dt > 0 ? (t - times[k]) / dt : 0;
  for (let j = 0; j < width; j++) {
    const v0 = value(k, j);
    const v1 = value(k + 1, j);
    if (interpolation === 'STEP') out[j] = v0;
    else if (!cubic) out[j] = v0 + (v1 - v0) * s;
    else {
      const b0 = values[k * stride + 2 * width + j] * dt;
      const a1 = values[(k + 1) * stride + j] * dt;
      const s2 = s * s;
      const s3 = s2 * s;
      out[j] = (2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * b0 + (-2 * s3 + 3 * s2) * v1 + (s3 - s2) * a1;
    }
  }
  return out;
}
