// The morphmix viewer: polls /state.json, loads /asset.glb when the build number moves,
// and draws it with WebGL2 in one to three panels. Nothing moves unless the user moves
// it: frames are drawn on demand (a slider, the camera, a new build), and the asset's
// morph weight animations play only after a click on "play".

import { sampleWeights, weightAnimations } from './animation.js';
import { imageBytes, loadScene } from './glb.js';

const POLL_MS = 250;
const FOV = (30 * Math.PI) / 180;
const BACKGROUND = [0.114, 0.122, 0.137];

const $ = (id) => document.getElementById(id);
const canvas = $('canvas');
const gl = canvas.getContext('webgl2', { preserveDrawingBuffer: true, antialias: true });

const view = {
  state: null, // the last /state.json
  scene: null, // { doc, draws } of the shown build
  shownBuild: 0,
  weights: new Map(), // target name → slider weight
  mode: 'result',
  newTarget: null, // a new target's name
  region: 0,
  heat: false,
  hard: false,
  uvMask: false,
  camera: { yaw: 0, pitch: 0, distance: 1, center: [0, 0, 0], radius: 1 },
  pending: false,
  frames: 0,
  playing: null, // { name, start } while an animation plays
};

// ---- GL setup ----------------------------------------------------------------------

const ATTRIBUTES = ['a_position', 'a_from', 'a_heat', 'a_uv'];
const SIZES = { a_heat: 1, a_uv: 2 };
// As in mesh.vert: the regions of one target the engine-side blend takes.
const MAX_REGIONS = 32;
// Texture units: u_mask0..3 on 0..3, then the blend's data textures.
const STEPS_UNIT = 4;
const WEIGHTS_UNIT = 5;
let program = null;
let blank = null;
// The width of the blend's data textures.
let dataWidth = 4096;

function texture2d(width, height, pixels) {
  const t = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
  if (pixels instanceof Uint8Array) gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, width, height, 0, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  else gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  return t;
}

// The embedded mask textures of a build (glTF texture index → GL texture), decoded
// without colour conversion or premultiplied alpha: the channels are weights.
async function maskTextures(scene) {
  const wanted = new Set();
  for (const mesh of scene.doc.meshes || [])
    for (const v of Object.values(mesh.extras?.morphmixMasks || {})) for (const e of [v].flat()) wanted.add(e.texture);
  const out = new Map();
  for (const t of wanted) {
    const source = scene.doc.textures?.[t]?.source;
    const image = source === undefined ? null : imageBytes(scene.doc, scene.bin, source);
    if (!image) continue;
    const bitmap = await createImageBitmap(new Blob([image.bytes], { type: image.type }), { premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
    out.set(t, texture2d(bitmap.width, bitmap.height, bitmap));
  }
  return out;
}

// The UV mask of each region of `entry` on `draw` — {texture, channel, uv} — or null
// when some region has none there (or there are more than the shader's four samplers).
function textureMasks(draw, entry) {
  if (entry.regions.length > 4) return null;
  const masks = view.scene.doc.meshes[draw.mesh]?.extras?.morphmixMasks || {};
  const out = [];
  for (const r of entry.regions) {
    const found = masks[`${entry.name}/${r.label}`];
    const item = Array.isArray(found) ? found.find((e) => (e.material ?? null) === draw.material) : found;
    const texture = item && view.scene.textures.get(item.texture);
    if (!texture || r.textureUv === null || r.textureUv === undefined || !draw.uvs[r.textureUv]) return null;
    out.push({ texture, channel: item.channel, uv: draw.uvs[r.textureUv], key: `${view.shownBuild}/${r.textureUv}` });
  }
  return out;
}
let uniforms = {};

function compile(type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
  return shader;
}

async function setupGl() {
  if (!gl) throw new Error('this browser has no WebGL2');
  const [vs, fs] = await Promise.all(['mesh.vert', 'mesh.frag'].map((f) => fetch(f).then((r) => r.text())));
  program = gl.createProgram();
  gl.attachShader(program, compile(gl.VERTEX_SHADER, vs));
  gl.attachShader(program, compile(gl.FRAGMENT_SHADER, fs));
  ATTRIBUTES.forEach((name, i) => gl.bindAttribLocation(program, i, name));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
  const names = ['u_model', 'u_view', 'u_projection', 'u_engine', 'u_weight', 'u_strength', 'u_regions', 'u_overlap', 'u_hard', 'u_heatOn', 'u_texMask'];
  names.push('u_steps', 'u_weights', 'u_vertices', 'u_dataWidth');
  for (let k = 0; k < 4; k++) names.push(`u_mask${k}`, `u_channel${k}`);
  for (const u of names) uniforms[u] = gl.getUniformLocation(program, u);
  gl.useProgram(program);
  for (let k = 0; k < 4; k++) gl.uniform1i(uniforms[`u_mask${k}`], k);
  gl.uniform1i(uniforms.u_steps, STEPS_UNIT);
  gl.uniform1i(uniforms.u_weights, WEIGHTS_UNIT);
  dataWidth = Math.min(4096, gl.getParameter(gl.MAX_TEXTURE_SIZE));
  // Every sampler always has a texture: a black texel where no mask is in use.
  blank = texture2d(1, 1, new Uint8Array(4));
  gl.enable(gl.DEPTH_TEST);
}

// Per draw: a VAO over one buffer per attribute; a_position is rewritten per panel.
function upload(draw) {
  draw.vao = gl.createVertexArray();
  gl.bindVertexArray(draw.vao);
  draw.buffers = {};
  ATTRIBUTES.forEach((name, i) => {
    const buffer = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(draw.count * (SIZES[name] || 3)), gl.DYNAMIC_DRAW);
    gl.enableVertexAttribArray(i);
    gl.vertexAttribPointer(i, SIZES[name] || 3, gl.FLOAT, false, 0, 0);
    draw.buffers[name] = buffer;
  });
  draw.indexBuffer = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, draw.indexBuffer);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, draw.indices, gl.STATIC_DRAW);
  gl.bindVertexArray(null);
  draw.uploaded = {};
}

function release(scene) {
  for (const t of scene?.textures?.values() || []) gl.deleteTexture(t);
  for (const d of scene?.draws || []) {
    releaseEngine(d);
    gl.deleteVertexArray(d.vao);
    Object.values(d.buffers).forEach((b) => gl.deleteBuffer(b));
    gl.deleteBuffer(d.indexBuffer);
  }
}

// Writes an attribute unless the same data is there already.
function setAttribute(draw, name, data, key) {
  if (draw.uploaded[name] === key) return;
  gl.bindBuffer(gl.ARRAY_BUFFER, draw.buffers[name]);
  gl.bufferSubData(gl.ARRAY_BUFFER, 0, data);
  draw.uploaded[name] = key;
}

// ---- Morphing on the CPU ------------------------------------------------------------

// Neutral + Σ w_t Δ_t, for the (target index, weight) terms.
function morphed(draw, terms) {
  const out = Float32Array.from(draw.positions);
  for (const [t, w] of terms) {
    const delta = draw.targets[t];
    if (!delta || w === 0) continue;
    for (let i = 0; i < out.length; i++) out[i] += w * delta[i];
  }
  return out;
}

function delta(draw, terms) {
  const out = new Float32Array(draw.positions.length);
  for (const [t, w] of terms) {
    const d = draw.targets[t];
    if (d) for (let i = 0; i < out.length; i++) out[i] += w * d[i];
  }
  return out;
}

const meshTargets = (m) => view.state?.scene?.meshes?.[m]?.targets || [];
const newEntries = () => view.state?.scene?.new || [];
const entryOn = (name, mesh) => newEntries().find((e) => e.name === name && e.mesh === mesh);

function sliderTerms(mesh) {
  const terms = [];
  meshTargets(mesh).forEach((name, t) => {
    const w = view.weights.get(name) || 0;
    if (w !== 0) terms.push([t, w]);
  });
  return terms;
}

function ownTerms(name, mesh, weight) {
  const t = meshTargets(mesh).indexOf(name);
  return t < 0 ? [] : [[t, weight]];
}

// ---- Panels ---------------------------------------------------------------------------

// Each panel says, per draw, which CPU terms to show, or that it blends on the GPU.
function panels() {
  const target = view.newTarget;
  const weight = target === null ? 0 : view.weights.get(target) || 0;
  if (view.mode === 'compare' && target !== null) {
    const region = (e) => e.regions[Math.min(view.region, e.regions.length - 1)];
    return [
      { title: 'base', terms: (d) => entryOn(target, d.mesh)?.base || [] },
      { title: 'target', terms: (d) => (entryOn(target, d.mesh) ? region(entryOn(target, d.mesh)).target : []) },
      { title: `result: ${target}`, terms: (d) => ownTerms(target, d.mesh, 1) },
    ];
  }
  if (view.mode === 'engine' && target !== null) {
    return [
      { title: `baked ${target} = ${weight.toFixed(2)}`, terms: (d) => ownTerms(target, d.mesh, weight) },
      { title: 'engine-side masked blend', engine: true, weight, terms: () => [] },
    ];
  }
  return [{ title: '', terms: (d) => sliderTerms(d.mesh) }];
}

// A float data texture of `texels` texels (`channels` floats each, 1 or 4), laid out in
// rows of dataWidth, read with texelFetch.
function dataTexture(channels, texels, fill) {
  const height = Math.max(1, Math.ceil(texels / dataWidth));
  if (height > gl.getParameter(gl.MAX_TEXTURE_SIZE)) return null;
  const data = new Float32Array(dataWidth * height * channels);
  fill(data);
  const t = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, t);
  const [internal, format] = channels === 4 ? [gl.RGBA32F, gl.RGBA] : [gl.R32F, gl.RED];
  gl.texImage2D(gl.TEXTURE_2D, 0, internal, dataWidth, height, 0, format, gl.FLOAT, data);
  // Float textures are not filterable: nearest, which texelFetch ignores anyway.
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  return t;
}

function releaseEngine(draw) {
  if (!draw.engine) return;
  gl.deleteTexture(draw.engine.steps);
  gl.deleteTexture(draw.engine.weights);
  draw.engine = null;
  draw.engineKey = null;
}

// What the engine-side blend needs on a draw — the base delta, and each region's step
// and mask weight in data textures — or null when some region's mask is missing (or
// the target has more than MAX_REGIONS regions).
function engineInputs(draw, entry) {
  if (!entry || entry.regions.length > MAX_REGIONS || entry.regions.some((r) => !r.mask || !draw.masks[r.mask])) return null;
  const key = `${view.shownBuild}/${entry.name}`;
  if (draw.engineKey !== key) {
    releaseEngine(draw);
    const from = delta(draw, entry.base);
    const n = draw.count;
    const texels = entry.regions.length * n;
    const steps = dataTexture(4, texels, (data) =>
      entry.regions.forEach((r, k) => {
        const to = delta(draw, r.target);
        for (let i = 0; i < n; i++)
          for (let c = 0; c < 3; c++) data[(k * n + i) * 4 + c] = to[i * 3 + c] - (r.blend === 'replace' ? from[i * 3 + c] : 0);
      }),
    );
    const weights = dataTexture(1, texels, (data) => entry.regions.forEach((r, k) => data.set(draw.masks[r.mask], k * n)));
    if (!steps || !weights) {
      gl.deleteTexture(steps);
      gl.deleteTexture(weights);
      return null;
    }
    draw.engine = { from, steps, weights };
    draw.engineKey = key;
  }
  return draw.engine;
}

function heatOf(draw) {
  const entry = view.newTarget === null ? null : entryOn(view.newTarget, draw.mesh);
  const region = entry?.regions[Math.min(view.region, entry.regions.length - 1)];
  const mask = region?.mask && draw.masks[region.mask];
  return { data: mask || new Float32Array(draw.count), key: mask ? `${view.shownBuild}/${region.mask}` : 'none' };
}

// ---- Camera ---------------------------------------------------------------------------

function perspective(aspect, near, far) {
  const f = 1 / Math.tan(FOV / 2);
  return Float32Array.from([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0]);
}

function lookAt() {
  const c = view.camera;
  const eye = [
    c.center[0] + c.distance * Math.cos(c.pitch) * Math.sin(c.yaw),
    c.center[1] + c.distance * Math.sin(c.pitch),
    c.center[2] + c.distance * Math.cos(c.pitch) * Math.cos(c.yaw),
  ];
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const norm = (a) => { const l = Math.hypot(...a) || 1; return a.map((x) => x / l); };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const z = norm(sub(eye, c.center));
  const x = norm(cross([0, 1, 0], z));
  const y = cross(z, x);
  return Float32Array.from([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
}

function frame(scene) {
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (const d of scene.draws) {
    const m = d.world;
    for (let i = 0; i < d.positions.length; i += 3) {
      const [x, y, z] = [d.positions[i], d.positions[i + 1], d.positions[i + 2]];
      const p = [0, 1, 2].map((r) => m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r]);
      for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
    }
  }
  if (!isFinite(lo[0])) return;
  view.camera.center = lo.map((l, k) => (l + hi[k]) / 2);
  view.camera.radius = Math.max(Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2, 1e-6);
  view.camera.distance = (1.15 * view.camera.radius) / Math.sin(FOV / 2);
}

// ---- Drawing --------------------------------------------------------------------------

function render() {
  view.pending = false;
  const dpr = window.devicePixelRatio || 1;
  const width = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const height = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== width || canvas.height !== height) { canvas.width = width; canvas.height = height; }
  gl.disable(gl.SCISSOR_TEST);
  gl.viewport(0, 0, width, height);
  gl.clearColor(...BACKGROUND, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  const labels = $('labels');
  labels.replaceChildren();
  if (!view.scene) return;
  const list = panels();
  const c = view.camera;
  gl.useProgram(program);
  gl.uniformMatrix4fv(uniforms.u_view, false, lookAt());
  gl.uniform1i(uniforms.u_hard, view.hard ? 1 : 0);
  gl.uniform1i(uniforms.u_heatOn, view.heat ? 1 : 0);
  let missing = false;
  let missingTexture = false;
  for (let k = 0; k < 4; k++) {
    gl.activeTexture(gl.TEXTURE0 + k);
    gl.bindTexture(gl.TEXTURE_2D, blank);
  }
  gl.uniform1i(uniforms.u_texMask, 0);
  list.forEach((panel, p) => {
    const x0 = Math.round((p * width) / list.length);
    const x1 = Math.round(((p + 1) * width) / list.length);
    gl.viewport(x0, 0, x1 - x0, height);
    gl.uniformMatrix4fv(uniforms.u_projection, false, perspective((x1 - x0) / height, c.distance * 0.02, c.distance + 4 * c.radius));
    for (const draw of view.scene.draws) {
      const entry = panel.engine ? entryOn(view.newTarget, draw.mesh) : null;
      const engine = panel.engine && entry ? engineInputs(draw, entry) : null;
      if (panel.engine && entry && !engine) missing = true;
      if (engine) {
        setAttribute(draw, 'a_position', draw.positions, 'neutral');
        setAttribute(draw, 'a_from', engine.from, draw.engineKey);
        gl.activeTexture(gl.TEXTURE0 + STEPS_UNIT);
        gl.bindTexture(gl.TEXTURE_2D, engine.steps);
        gl.activeTexture(gl.TEXTURE0 + WEIGHTS_UNIT);
        gl.bindTexture(gl.TEXTURE_2D, engine.weights);
        gl.uniform1i(uniforms.u_vertices, draw.count);
        gl.uniform1i(uniforms.u_dataWidth, dataWidth);
        const strengths = new Float32Array(MAX_REGIONS);
        entry.regions.forEach((r, k) => (strengths[k] = r.strength ?? 0));
        gl.uniform1fv(uniforms.u_strength, strengths);
        gl.uniform1i(uniforms.u_regions, entry.regions.length);
        gl.uniform1i(uniforms.u_overlap, { normalize: 0, add: 1, max: 2 }[entry.overlap] ?? 0);
        gl.uniform1f(uniforms.u_weight, panel.weight);
        gl.uniform1i(uniforms.u_engine, 1);
        const textures = view.uvMask ? textureMasks(draw, entry) : null;
        if (view.uvMask && !textures) missingTexture = true;
        gl.uniform1i(uniforms.u_texMask, textures ? 1 : 0);
        for (let k = 0; k < 4; k++) {
          gl.activeTexture(gl.TEXTURE0 + k);
          gl.bindTexture(gl.TEXTURE_2D, textures?.[k]?.texture || blank);
          const c = textures?.[k]?.channel;
          gl.uniform4f(uniforms[`u_channel${k}`], c === 0 ? 1 : 0, c === 1 ? 1 : 0, c === 2 ? 1 : 0, c === 3 ? 1 : 0);
        }
        if (textures) setAttribute(draw, 'a_uv', textures[0].uv, textures[0].key);
      } else {
        const terms = panel.terms(draw);
        setAttribute(draw, 'a_position', morphed(draw, terms), JSON.stringify(terms));
        gl.uniform1i(uniforms.u_engine, 0);
      }
      const heat = heatOf(draw);
      setAttribute(draw, 'a_heat', heat.data, heat.key);
      gl.uniformMatrix4fv(uniforms.u_model, false, draw.world);
      gl.bindVertexArray(draw.vao);
      gl.drawElements(gl.TRIANGLES, draw.indices.length, gl.UNSIGNED_INT, 0);
    }
    if (panel.title) {
      const label = document.createElement('div');
      label.className = 'label';
      label.textContent = panel.title;
      label.style.left = `${((x0 + x1) / 2 / width) * 100}%`;
      labels.append(label);
    }
  });
  gl.bindVertexArray(null);
  const note = $('note');
  note.hidden = !missing && !missingTexture;
  note.textContent = missing
    ? `this target has no _MASK_ attribute for every region (or more than ${MAX_REGIONS} regions): shown unblended`
    : missingTexture
      ? 'the recipe bakes no UV mask texture of every region of this target (or it has more than four regions): the attributes are used'
      : '';
  view.frames++;
}

function requestRender() {
  if (view.pending) return;
  view.pending = true;
  requestAnimationFrame(render);
}

// ---- Controls -------------------------------------------------------------------------

function allTargets() {
  const names = [];
  for (const m of view.state?.scene?.meshes || []) for (const n of m.targets) if (!names.includes(n)) names.push(n);
  const isNew = new Set(newEntries().map((e) => e.name));
  return [...names.filter((n) => isNew.has(n)), ...names.filter((n) => !isNew.has(n))].map((name) => ({ name, isNew: isNew.has(name) }));
}

function buildControls() {
  const sliders = $('sliders');
  sliders.replaceChildren();
  for (const { name, isNew } of allTargets()) {
    const row = document.createElement('label');
    row.className = isNew ? 'slider new' : 'slider';
    const title = document.createElement('span');
    title.className = 'name';
    title.textContent = name;
    title.title = name;
    const input = document.createElement('input');
    Object.assign(input, { type: 'range', min: 0, max: 1, step: 0.01 });
    input.value = view.weights.get(name) || 0;
    input.dataset.target = name;
    const out = document.createElement('output');
    out.textContent = Number(input.value).toFixed(2);
    input.addEventListener('input', () => {
      view.weights.set(name, Number(input.value));
      out.textContent = Number(input.value).toFixed(2);
      requestRender();
    });
    row.append(title, input, out);
    sliders.append(row);
  }
  const names = [...new Set(newEntries().map((e) => e.name))];
  if (!names.includes(view.newTarget)) view.newTarget = names[0] ?? null;
  fillSelect($('new-target'), names, view.newTarget);
  const entry = newEntries().find((e) => e.name === view.newTarget);
  const regions = entry ? entry.regions.map((r) => r.label) : [];
  view.region = Math.min(view.region, Math.max(regions.length - 1, 0));
  fillSelect($('region'), regions, regions[view.region]);
}

// Sets a slider (and the weight it stands for) without an input event.
function setWeight(name, weight) {
  view.weights.set(name, weight);
  const input = document.querySelector(`input[data-target="${CSS.escape(name)}"]`);
  if (!input) return;
  input.value = weight;
  input.nextElementSibling.textContent = weight.toFixed(2);
}

function buildAnimationControls() {
  const names = (view.scene?.animations || []).map((a) => a.name);
  const chosen = $('animation').value;
  fillSelect($('animation'), names, names.includes(chosen) ? chosen : names[0]);
  $('play').disabled = names.length === 0;
  if (view.playing && !names.includes(view.playing.name)) stopAnimation();
}

function stopAnimation() {
  view.playing = null;
  $('play').textContent = 'play';
}

// One frame of the playing animation: its weights onto the sliders, then a render.
function animate(now) {
  const playing = view.playing;
  const animation = view.scene?.animations?.find((a) => a.name === playing?.name);
  if (!playing || !animation) return;
  const t = animation.duration > 0 ? ((now - playing.start) / 1000) % animation.duration : 0;
  for (const channel of animation.channels) {
    const names = meshTargets(channel.mesh);
    sampleWeights(channel, t).forEach((w, j) => {
      if (names[j] !== undefined) setWeight(names[j], Math.max(0, Math.min(1, w)));
    });
  }
  requestRender();
  requestAnimationFrame(animate);
}

function fillSelect(select, values, chosen) {
  select.replaceChildren(...values.map((v) => Object.assign(document.createElement('option'), { value: v, textContent: v })));
  if (chosen !== undefined && chosen !== null) select.value = chosen;
  select.disabled = values.length === 0;
}

function bindControls() {
  for (const radio of document.querySelectorAll('input[name=mode]'))
    radio.addEventListener('change', () => { view.mode = radio.value; requestRender(); });
  $('new-target').addEventListener('change', (e) => { view.newTarget = e.target.value; view.region = 0; buildControls(); requestRender(); });
  $('region').addEventListener('change', (e) => { view.region = e.target.selectedIndex; requestRender(); });
  $('heat').addEventListener('change', (e) => { view.heat = e.target.checked; requestRender(); });
  $('hard').addEventListener('change', (e) => { view.hard = e.target.checked; requestRender(); });
  $('uv-mask').addEventListener('change', (e) => { view.uvMask = e.target.checked; requestRender(); });
  $('play').addEventListener('click', () => {
    if (view.playing) {
      stopAnimation();
      return;
    }
    if (!$('animation').value) return;
    view.playing = { name: $('animation').value, start: performance.now() };
    $('play').textContent = 'pause';
    requestAnimationFrame(animate);
  });
  $('animation').addEventListener('change', () => {
    if (view.playing) view.playing = { name: $('animation').value, start: performance.now() };
  });
  $('reset-camera').addEventListener('click', () => { view.camera.yaw = 0; view.camera.pitch = 0; if (view.scene) frame(view.scene); requestRender(); });
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    view.camera.yaw -= (e.clientX - drag.x) * 0.01;
    view.camera.pitch = Math.max(-1.5, Math.min(1.5, view.camera.pitch + (e.clientY - drag.y) * 0.01));
    drag = { x: e.clientX, y: e.clientY };
    requestRender();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    view.camera.distance *= Math.exp(e.deltaY * 0.001);
    requestRender();
  }, { passive: false });
  window.addEventListener('resize', requestRender);
}

// ---- Polling --------------------------------------------------------------------------

function showState(state) {
  const s = state.scene;
  const base = (p) => p.split(/[\\/]/).pop();
  const where = s ? [s.recipe, s.asset].filter(Boolean).map(base).join(' on ') : '';
  $('status').textContent = state.build ? `build ${state.build}${where ? ` · ${where}` : ''}` : 'no good build yet';
  const error = $('error');
  error.hidden = !state.error;
  error.textContent = state.error ? `${state.error}\n(showing the last good build)` : '';
}

async function poll() {
  try {
    const state = await (await fetch('state.json', { cache: 'no-store' })).json();
    if (state.build !== view.shownBuild && state.build > 0) {
      const bytes = await (await fetch(`asset.glb?build=${state.build}`, { cache: 'no-store' })).arrayBuffer();
      const scene = loadScene(bytes);
      scene.textures = await maskTextures(scene);
      scene.animations = weightAnimations(scene);
      scene.draws.forEach(upload);
      const first = view.scene === null;
      release(view.scene);
      view.scene = scene;
      view.state = state;
      view.shownBuild = state.build;
      if (first) frame(scene);
      buildControls();
      buildAnimationControls();
      requestRender();
    }
    view.state = { ...state, scene: view.shownBuild === state.build ? state.scene : view.state?.scene };
    showState(state);
  } catch (err) {
    $('status').textContent = `server not answering (${err.message})`;
  }
  setTimeout(poll, POLL_MS);
}

// For tests and scripts: what is shown, and the pixels of the canvas.
window.morphmix = {
  get shownBuild() { return view.shownBuild; },
  get frames() { return view.frames; },
  get playing() { return view.playing !== null; },
  get state() { return view.state; },
  renderNow() { render(); },
  pixels() {
    render();
    const { width, height } = canvas;
    const data = new Uint8Array(width * height * 4);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, data);
    let binary = '';
    for (let i = 0; i < data.length; i += 0x8000) binary += String.fromCharCode(...data.subarray(i, i + 0x8000));
    return { width, height, data: btoa(binary) };
  },
};

(async () => {
  try {
    await setupGl();
  } catch (err) {
    $('error').hidden = false;
    $('error').textContent = `cannot start WebGL2: ${err.message}`;
    return;
  }
  bindControls();
  poll();
})();
