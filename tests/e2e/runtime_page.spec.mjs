// The three.js example page (examples/three/, docs/runtime.md) in Debian's chromium through
// playwright-core, served over real HTTP with the demo's bake:
//
//   PAGE_URL=http://127.0.0.1:PORT/examples/three/ ARTIFACTS=DIR node tests/e2e/runtime_page.spec.mjs
//
// Pauses the clips at t = 0 (both leave the elbow straight there), moves the elbow slider
// and checks the biceps influence follows: A = clamp(bend / 90°, 0, 1) for the demo's
// Biceps (bulge_angle 90, factor 1). Then the clips alone at t = 0.5 s: elbow_bend holds the
// elbow at 60°, elbow_wave at 70° (docs/scenes.md). Screenshots go to $ARTIFACTS.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '..', '..', 'package.json'));
const { chromium } = require('playwright-core');

const url = process.env.PAGE_URL;
const artifacts = process.env.ARTIFACTS;
assert.ok(url, 'PAGE_URL is required');
assert.ok(artifacts, 'ARTIFACTS is required');
fs.mkdirSync(artifacts, { recursive: true });
const tid = (id) => `[data-testid="${id}"]`;
const log = (message) => process.stdout.write(`runtime_page: ${message}\n`);

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const pageErrors = [];
let page;
try {
  page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });
  await page.goto(url);
  await page.waitForFunction(() => document.querySelector('[data-testid="status"]').dataset.ready, null,
    { timeout: 60000 });
  const ready = await page.$eval(tid('status'), (el) => [el.dataset.ready, el.textContent]);
  assert.equal(ready[0], 'true', `the page loaded the bake: ${ready[1]}`);

  // The influence the page shows and the one three.js holds, after the next frame.
  const influence = async () => {
    await page.evaluate(() => new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve))));
    return page.evaluate(() => {
      const t = window.bulgeDemo.bulges.targets[0];
      return { held: t.mesh.morphTargetInfluences[t.target],
               shown: Number(document.querySelector('[data-testid="influence"]').value) };
    });
  };
  const setRange = (id, value) => page.$eval(tid(id), (el, v) => {
    el.value = String(v);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, value);

  // Paused at t = 0: the clips leave the elbow straight, the hand slider alone bends it.
  await setRange('time', 0);
  assert.equal(await page.isChecked(tid('play')), false, 'moving the time slider pauses');
  for (const degrees of [0, 30, 45, 60, 90, 120, -75]) {
    await setRange('elbow', degrees);
    const got = await influence();
    const expected = Math.min(Math.abs(degrees) / 90, 1);
    assert.ok(Math.abs(got.held - expected) < 1e-3,
      `elbow by hand at ${degrees}°: influence ${got.held}, expected ${expected}`);
    assert.ok(Math.abs(got.shown - got.held) < 1e-4, `the page shows the influence (${got.shown})`);
    log(`elbow slider ${degrees}°: influence ${got.held.toFixed(4)} (expected ${expected.toFixed(4)})`);
  }
  await setRange('elbow', 60);
  await influence();
  await page.screenshot({ path: path.join(artifacts, 'elbow_60.png') });

  // The clips alone at t = 0.5 s: elbow_bend 60°, elbow_wave 70°, and a blend in between.
  await setRange('elbow', 0);
  await setRange('time', 0.5);
  const at = async (blend) => {
    await setRange('blend', blend);
    return (await influence()).held;
  };
  const bendOnly = await at(0);
  const waveOnly = await at(1);
  const blended = await at(0.7);
  assert.ok(Math.abs(bendOnly - 60 / 90) < 2e-3, `elbow_bend at 0.5 s: ${bendOnly}, expected ${60 / 90}`);
  assert.ok(Math.abs(waveOnly - 70 / 90) < 2e-3, `elbow_wave at 0.5 s: ${waveOnly}, expected ${70 / 90}`);
  assert.ok(blended > bendOnly + 1e-3 && blended < waveOnly - 1e-3,
    `30/70 blend at 0.5 s: ${blended}, between ${bendOnly} and ${waveOnly}`);
  log(`clips at 0.5 s: elbow_bend ${bendOnly.toFixed(4)}, elbow_wave ${waveOnly.toFixed(4)}, 30/70 ${blended.toFixed(4)}`);

  // Both: the clips blended 30/70 at 0.5 s plus 15° by hand. There both clips turn the
  // elbow about -Y alone (the twist is 0), so the hand's 15° add to the blend's bend.
  await setRange('elbow', 15);
  const both = (await influence()).held;
  assert.ok(Math.abs(both - (blended + 15 / 90)) < 1e-3,
    `15° by hand on top of the blend: ${both}, expected ${blended + 15 / 90}`);
  await page.screenshot({ path: path.join(artifacts, 'runtime_page.png') });
  log(`blend 30/70 + 15° by hand: influence ${both.toFixed(4)} (expected ${(blended + 15 / 90).toFixed(4)})`);
  assert.deepEqual(pageErrors, [], 'no errors in the page');
  log('all passed');
} catch (e) {
  if (page) await page.screenshot({ path: path.join(artifacts, 'failure.png') }).catch(() => {});
  process.stderr.write(`runtime_page: FAILED: ${e.stack || e}\n`);
  if (pageErrors.length) process.stderr.write(`page errors:\n${pageErrors.join('\n')}\n`);
  process.exitCode = 1;
} finally {
  await browser.close();
}
