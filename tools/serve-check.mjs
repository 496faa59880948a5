// The viewer in a real browser: starts `morphmix serve RECIPE -i ASSET --port 0`, opens
// the page in the system Chromium (headless, WebGL2 through ANGLE's SwiftShader) with
// puppeteer-core, and checks what a user relies on:
//
//   1. the page loads and shows the first build, and logs nothing to the console;
//   2. the canvas is not blank;
//   3. moving a new target's slider changes the face's pixels (none in the top sixth
//      of the head (the scalp), which the sample's target does not move) and none of the
//      background's;
//   4. a save of the recipe (a region radius) reaches the page, with another image (how
//      soon is printed, not checked: with a debug build on a loaded machine it took 0.5
//      to 1 s; the wait's 30 s timeout is there for a save that never shows);
//   5. a broken recipe shows its error in the page and keeps the last image exactly;
//   6. the engine-side masked blend at weight 1 matches the baked target (tolerance
//      below);
//   7. the weight heat map and the hard-mask toggle change the picture;
//   8. with --texture-recipe (a recipe that bakes a UV mask texture of a target), the
//      engine-side blend from that texture matches the baked target too, within a
//      looser tolerance (below);
//   9. nothing is drawn while the page is left alone; "play" runs the asset's morph
//      weight animation and "pause" stops it (run before 8, which loads another page);
//  10. with --many-recipe, the engine-side blend of its target with the most regions
//      (more than four) matches the baked target within the tolerance of 6.
//
// Writes a screenshot of the page (base · target · result with the heat map) to
// --screenshot. Prints one JSON line of figures; exits 1 with the failed checks.
//
//   node tools/serve-check.mjs --morphmix target/debug/morphmix --recipe R.yaml \
//     --asset samples/head_10k.glb --screenshot out.png [--chromium /usr/bin/chromium]
//     [--texture-recipe samples/brows_and_mouth.yaml] [--many-recipe R6.yaml]
//
// The recipe is edited in place: pass a copy.

import { spawn } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import { createInterface } from 'node:readline';
import puppeteer from 'puppeteer-core';

// The masked blend against the baked target: at most this share of a panel's pixels
// may differ by more than DIFF_LEVEL (of 255) in some channel. Both panels are lit from
// the same screen-space normals; what differs is float rounding in the blend (the
// shader sums base + w·step where the baked target stores the composite), which moves
// a few silhouette and crease pixels by a shade.
const DIFF_LEVEL = 8;
const MAX_DIFF_SHARE = 0.002;
// The blend from a UV mask texture samples baked texels at each vertex's UV (8 or 16 bit,
// bilinear), not the vertex's own weight: near the border of a region, where the weight
// falls off, a vertex can move a little differently. At most this share of a panel's
// pixels may differ by more than DIFF_LEVEL.
const MAX_TEXTURE_DIFF_SHARE = 0.01;

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
for (const required of ['morphmix', 'recipe', 'asset', 'screenshot'])
  if (!args[required]) {
    console.error(`usage: --${required} is required`);
    process.exit(2);
  }

const failures = [];
const figures = {};
const check = (ok, what) => {
  if (!ok) failures.push(what);
  return ok;
};

let serverLog = '';
const servers = [];
async function serve(recipe) {
  const server = spawn(args.morphmix, ['serve', recipe, '-i', args.asset, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
  servers.push(server);
  server.stderr.on('data', (d) => (serverLog += d));
  return new Promise((resolve, reject) => {
    const lines = createInterface({ input: server.stdout });
    lines.once('line', (line) => resolve(line.trim()));
    server.once('exit', (code) => reject(new Error(`morphmix serve exited (${code}): ${serverLog}`)));
  });
}
const url = await serve(args.recipe);

const browser = await puppeteer.launch({
  executablePath: args.chromium || '/usr/bin/chromium',
  headless: true,
  args: ['--headless=new', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox', '--window-size=1280,720'],
});
const consoleMessages = [];

// The left and right halves of the canvas (two panels), pixel by pixel.
function compareHalves(both, maxShare, what) {
  const half = Math.floor(both.width / 2);
  check(both.width % 2 === 0, 'the canvas width is odd');
  let differ = 0;
  let maxDiff = 0;
  let sumDiff = 0;
  let lit = 0;
  for (let y = 0; y < both.height; y++)
    for (let x = 0; x < half; x++) {
      const a = (y * both.width + x) * 4;
      const b = a + half * 4;
      let d = 0;
      for (let c = 0; c < 3; c++) d = Math.max(d, Math.abs(both.data[a + c] - both.data[b + c]));
      if (d > DIFF_LEVEL) differ++;
      maxDiff = Math.max(maxDiff, d);
      sumDiff += d;
      const [r, g, bl] = [both.data[a], both.data[a + 1], both.data[a + 2]];
      if (Math.abs(r - 29) > 1 || Math.abs(g - 31) > 1 || Math.abs(bl - 35) > 1) lit++;
    }
  const n = half * both.height;
  check(lit > 0.02 * n, `${what}: the baked panel is blank`);
  check(differ <= maxShare * n, `${what}: ${differ} pixels (${((100 * differ) / n).toFixed(3)} %) differ by more than ${DIFF_LEVEL}`);
  return { panel: [half, both.height], litPixels: lit, over: differ, share: differ / n, maxDiff, meanDiff: sumDiff / n, level: DIFF_LEVEL, maxShare };
}
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 720, deviceScaleFactor: 1 });
  page.on('console', (m) => consoleMessages.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => consoleMessages.push(`pageerror: ${e.message}`));
  page.on('requestfailed', (r) => consoleMessages.push(`requestfailed: ${r.url()}`));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.morphmix && window.morphmix.shownBuild >= 1, { timeout: 30000 });

  // Serves another recipe and shows its first build in the page.
  const openServed = async (recipe) => {
    await page.goto(await serve(recipe), { waitUntil: 'load' });
    await page.waitForFunction(() => window.morphmix && window.morphmix.shownBuild >= 1, { timeout: 60000 });
  };
  const pixels = async () => {
    const { width, height, data } = await page.evaluate(() => window.morphmix.pixels());
    return { width, height, data: Buffer.from(data, 'base64') };
  };
  const background = (img, i) => {
    const [r, g, b] = [img.data[i], img.data[i + 1], img.data[i + 2]];
    return Math.abs(r - 29) <= 1 && Math.abs(g - 31) <= 1 && Math.abs(b - 35) <= 1;
  };
  const setSlider = (name, value) =>
    page.evaluate(
      (name, value) => {
        const input = document.querySelector(`input[data-target="${CSS.escape(name)}"]`);
        input.value = String(value);
        input.dispatchEvent(new Event('input', { bubbles: true }));
      },
      name,
      value,
    );
  const click = (selector) => page.evaluate((s) => document.querySelector(s).click(), selector);

  // 2. Not blank.
  const neutral = await pixels();
  const n = neutral.width * neutral.height;
  let face = 0;
  for (let i = 0; i < n; i++) if (!background(neutral, i * 4)) face++;
  figures.canvas = [neutral.width, neutral.height];
  figures.facePixels = face;
  check(face > n * 0.02, `the canvas is blank: ${face} of ${n} pixels are not background`);

  // 3. The new target's slider moves the face, not the background.
  const newTarget = await page.evaluate(() => document.querySelector('.slider.new input')?.dataset.target);
  check(newTarget, 'no slider is marked new');
  await setSlider(newTarget, 1);
  const moved = await pixels();
  let changed = 0;
  let changedInBackground = 0;
  let changedLow = 0;
  let [top, bottom] = [neutral.height, 0];
  for (let i = 0; i < n; i++) {
    if (!background(neutral, i * 4)) {
      const y = neutral.height - 1 - Math.floor(i / neutral.width);
      top = Math.min(top, y);
      bottom = Math.max(bottom, y);
    }
  }
  const lowFrom = top + (bottom - top) / 6;
  let firstChanged = neutral.height;
  for (let i = 0; i < n; i++) {
    const o = i * 4;
    if (moved.data[o] === neutral.data[o] && moved.data[o + 1] === neutral.data[o + 1] && moved.data[o + 2] === neutral.data[o + 2]) continue;
    changed++;
    if (background(neutral, o) && background(moved, o)) changedInBackground++;
    const y = neutral.height - 1 - Math.floor(i / neutral.width);
    if (y >= lowFrom) changedLow++;
    firstChanged = Math.min(firstChanged, y);
  }
  figures.slider = { target: newTarget, changed, changedInBackground, changedBelowTopSixth: changedLow, firstChangedRowOfHead: (firstChanged - top) / (bottom - top) };
  check(changed > face * 0.01, `moving ${newTarget} to 1 changed only ${changed} pixels`);
  check(changedInBackground === 0, `moving ${newTarget} changed ${changedInBackground} background pixels`);
  check(changedLow === changed, `moving ${newTarget} changed ${changed - changedLow} pixels in the top sixth of the head`);

  // 4. A save reaches the page.
  const recipe = readFileSync(args.recipe, 'utf8');
  const radius = recipe.match(/radius: ([0-9.]+)/);
  check(radius, 'the recipe has no `radius:` to edit');
  const before = await page.evaluate(() => window.morphmix.shownBuild);
  const edited = recipe.replace(radius[0], `radius: ${(Number(radius[1]) * 1.5).toFixed(4)}`);
  const saved = Date.now();
  writeFileSync(args.recipe, edited);
  await page.waitForFunction((b) => window.morphmix.shownBuild > b, { timeout: 30000, polling: 10 }, before);
  figures.saveToPageMs = Date.now() - saved;
  const rebuilt = await pixels();
  check(!rebuilt.data.equals(moved.data), 'the larger region shows no change');

  // 5. A broken recipe: its error shows, the image stays.
  writeFileSync(args.recipe, edited.replace('targets:', 'targets: ['));
  await page.waitForFunction(() => !document.getElementById('error').hidden, { timeout: 30000, polling: 20 });
  const errorText = await page.evaluate(() => document.getElementById('error').textContent);
  figures.errorText = errorText.split('\n')[0];
  check(/\.yaml:\d+:\d+/.test(errorText), `the error names no recipe position: ${errorText}`);
  const kept = await pixels();
  check(kept.data.equals(rebuilt.data), 'the broken recipe changed the image');
  writeFileSync(args.recipe, edited);
  await page.waitForFunction(() => document.getElementById('error').hidden, { timeout: 30000, polling: 20 });

  // 6. Engine-side masked blend against the baked target, at weight 1.
  await click('input[name=mode][value=engine]');
  figures.engine = compareHalves(await pixels(), MAX_DIFF_SHARE, 'engine-side blend vs baked');

  // 7. Heat map and hard mask.
  await click('input[name=mode][value=compare]');
  const plain = await pixels();
  await click('#heat');
  const heat = await pixels();
  let blue = 0;
  for (let i = 0; i < heat.width * heat.height; i++) {
    const o = i * 4;
    if (heat.data[o + 2] > heat.data[o] + 40) blue++;
  }
  figures.heatBluePixels = blue;
  check(blue > 100 && !heat.data.equals(plain.data), 'the heat map shows no weights');
  await click('input[name=mode][value=engine]');
  const soft = await pixels();
  await click('#hard');
  const hard = await pixels();
  check(!hard.data.equals(soft.data), 'the hard mask changes nothing');
  await click('#hard');

  // The README's picture: base · target · result with the weights.
  await click('input[name=mode][value=compare]');
  await page.evaluate(() => window.morphmix.renderNow());
  await page.screenshot({ path: args.screenshot });

  // 9. Still until asked: no frame is drawn while nobody touches the page; "play" runs
  //    the asset's morph weight animation (the face moves) and "pause" stops it. The
  //    result view is the one the sliders drive.
  await click('input[name=mode][value=result]');
  // A build still on its way from the edits above draws once when it lands; idleness is
  //    measured over a window in which no build arrived (a few tries).
  const snapshot = () => page.evaluate(() => ({ frames: window.morphmix.frames, build: window.morphmix.shownBuild }));
  let idle = null;
  for (let attempt = 0; attempt < 5 && idle === null; attempt++) {
    await new Promise((r) => setTimeout(r, 300));
    const before = await snapshot();
    await new Promise((r) => setTimeout(r, 600));
    const after = await snapshot();
    if (after.build === before.build) idle = after.frames - before.frames;
  }
  figures.idleFrames = idle;
  check(idle === 0, `the page drew ${idle} frames while idle`);
  const idleFrames = await page.evaluate(() => window.morphmix.frames);
  const animations = await page.evaluate(() => document.getElementById('animation').options.length);
  check(animations > 0, 'the sample asset\'s animation is not offered');
  const stillImage = await pixels();
  await click('#play');
  await page.waitForFunction((f) => window.morphmix.frames > f + 10, { timeout: 10000 }, idleFrames);
  const playedImage = await pixels();
  await click('#play');
  const pausedFrames = await page.evaluate(() => window.morphmix.frames);
  await new Promise((r) => setTimeout(r, 400));
  figures.animation = { offered: animations, framesWhilePlaying: pausedFrames - idleFrames };
  check(!playedImage.data.equals(stillImage.data), 'playing the animation changed no pixel');
  check(!(await page.evaluate(() => window.morphmix.playing)), '"pause" did not stop the animation');
  check((await page.evaluate(() => window.morphmix.frames)) <= pausedFrames + 1, 'frames kept coming after "pause"');

  // 8. The blend from a baked UV mask texture.
  if (args['texture-recipe']) {
    await openServed(args['texture-recipe']);
    const withTexture = await page.evaluate(() => {
      const meshes = window.morphmix.state.scene.new;
      return meshes.find((e) => e.regions.every((r) => r.textureUv !== null))?.name;
    });
    check(withTexture, 'the texture recipe bakes no UV mask texture of every region of a target');
    if (withTexture) {
      await page.select('#new-target', withTexture);
      await setSlider(withTexture, 1);
      await click('input[name=mode][value=engine]');
      figures.textureAttributes = compareHalves(await pixels(), MAX_DIFF_SHARE, `${withTexture}: attribute blend vs baked`);
      await click('#uv-mask');
      const fromTexture = await pixels();
      figures.texture = compareHalves(fromTexture, MAX_TEXTURE_DIFF_SHARE, `${withTexture}: UV-texture blend vs baked`);
      figures.texture.target = withTexture;
      const note = await page.evaluate(() => document.getElementById('note').hidden);
      check(note, 'the page says the texture masks are missing');
    }
  }

  // 10. The blend of a target of more regions than a vertex has spare attributes.
  if (args['many-recipe']) {
    await openServed(args['many-recipe']);
    const most = await page.evaluate(() => {
      const entries = window.morphmix.state.scene.new;
      const e = entries.reduce((a, b) => (b.regions.length > a.regions.length ? b : a), entries[0]);
      return { name: e.name, regions: e.regions.length };
    });
    check(most.regions > 4, `the many-region recipe's largest target has ${most.regions} regions`);
    await page.select('#new-target', most.name);
    await setSlider(most.name, 1);
    await click('input[name=mode][value=engine]');
    figures.manyRegions = compareHalves(await pixels(), MAX_DIFF_SHARE, `${most.name}: ${most.regions}-region blend vs baked`);
    figures.manyRegions.target = most.name;
    figures.manyRegions.regions = most.regions;
    check(await page.evaluate(() => document.getElementById('note').hidden), `${most.name}: the page shows it unblended`);
  }

  check(consoleMessages.length === 0, `the page logged: ${consoleMessages.join(' | ')}`);
} catch (err) {
  failures.push(`${err.stack || err}`);
} finally {
  await browser.close();
  for (const server of servers) server.kill('SIGINT');
}
console.log(JSON.stringify({ failures, figures, console: consoleMessages }));
if (failures.length) {
  for (const f of failures) console.error(`FAILED: ${f}`);
  console.error(serverLog);
  process.exit(1);
}
