// End-to-end test of the browser Lister and Section editor: playwright-core
// drives Debian's chromium against a running `bulge serve`.
//
//   BULGE=path/to/bulge BULGE_URL=http://127.0.0.1:PORT/?token=... BULGE_PROJECT_DIR=DIR \
//   ARTIFACTS=DIR node tests/e2e/editor.spec.mjs
//
// BULGE is started again by the restart step (tests/e2e/rigger_steps.mjs).
//
// The project must hold the default catalogue and wire/arm.gltf, whose
// "shoulder" joint references "Biceps" (code 2), as `bulge demo DIR` makes it.
// Screenshots go to $ARTIFACTS. Exits non-zero on the first failed step.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { riggerSteps } from './rigger_steps.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '..', '..', 'package.json'));
const { chromium } = require('playwright-core');

const url = process.env.BULGE_URL;
const project = process.env.BULGE_PROJECT_DIR;
const artifacts = process.env.ARTIFACTS || path.join(here, '..', '..', 'build', 'artifacts');
assert.ok(url, 'BULGE_URL is required');
assert.ok(project, 'BULGE_PROJECT_DIR is required');
fs.mkdirSync(artifacts, { recursive: true });
const catalogue = path.join(project, 'misc_data', 'bulge_types');
const readCatalogue = () => fs.readFileSync(catalogue, 'utf8');
const defaultCatalogue = readCatalogue();

const tid = (id) => `[data-testid="${id}"]`;
let step = 0;
const pageErrors = [];

async function shot(page, name) {
  step += 1;
  const file = path.join(artifacts, `${String(step).padStart(2, '0')}-${name}.png`);
  await page.screenshot({ path: file, fullPage: true });
}

function log(message) {
  process.stdout.write(`e2e: ${message}\n`);
}

function watch(page) {
  page.on('pageerror', (e) => pageErrors.push(String(e)));
  page.on('console', (m) => {
    // Refused requests (409, 428) are part of the flows under test; Chrome logs each one.
    if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) {
      pageErrors.push(`console: ${m.text()}`);
    }
  });
}

async function openPage(browser) {
  const page = await browser.newPage({ viewport: { width: 1500, height: 900 } });
  watch(page);
  await page.goto(url);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 20000 });
  return page;
}

async function chooseRow(page, code) {
  await page.click(`${tid('lister-row')}[data-code="${code}"]`);
  await page.waitForFunction((c) => window.bulgeEditor.code === c && window.bulgeEditor.previewSetup !== null &&
    window.bulgeEditor.previewSetup.code === c, code);
  await waitPreviewSettled(page);
}

// The preview is up to date when a reply has come back for the latest request.
async function waitPreviewSettled(page) {
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="preview-status"]');
    return s.dataset.serial && Number(s.dataset.serial) === window.bulgeEditor.previewSerial;
  }, null, { timeout: 20000 });
  await page.waitForTimeout(150);
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="preview-status"]');
    return Number(s.dataset.serial) === window.bulgeEditor.previewSerial;
  });
}

const previewPositions = (page) => page.evaluate(() => Array.from(window.bulgeEditor.previewPositions || []));

async function dragX(page, index, dx, dy, { shift = false } = {}) {
  const handle = page.locator(`${tid('kp-x')}[data-index="${index}"]`);
  const box = await handle.boundingBox();
  assert.ok(box, `X icon ${index} is on screen`);
  const x = box.x + box.width / 2;
  const y = box.y + box.height / 2;
  await page.mouse.move(x, y);
  await page.mouse.down();
  if (shift) await page.keyboard.down('Shift');
  for (let i = 1; i <= 8; i += 1) await page.mouse.move(x + (dx * i) / 8, y + (dy * i) / 8);
  if (shift) await page.keyboard.up('Shift');
  await page.mouse.up();
}

async function dialogShown(page) {
  await page.waitForSelector(`${tid('dialog')}[open]`);
  return {
    title: await page.textContent(tid('dialog-title')),
    message: await page.textContent(tid('dialog-message')),
    items: await page.$$eval(`${tid('dialog-list')} li`, (lis) => lis.map((li) => li.textContent)),
  };
}

async function answer(page, ok, input) {
  if (input !== undefined) await page.fill(tid('dialog-input'), input);
  await page.click(tid(ok ? 'dialog-ok' : 'dialog-cancel'));
  await page.waitForSelector(`${tid('dialog')}:not([open])`, { state: 'attached' });
}

async function waitSaved(page) {
  await page.waitForFunction(() => {
    const el = document.querySelector('[data-testid="rule-message"]');
    return el.textContent.includes('saved') && !el.textContent.includes('not saved');
  });
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});

try {
  const page = await openPage(browser);
  const rows = await page.$$(tid('lister-row'));
  assert.ok(rows.length >= 11, `the Lister shows the default catalogue (${rows.length} rows)`);
  assert.ok(!page.url().includes('token='), 'the token is taken out of the address bar');
  await shot(page, 'lister');

  // Search by name and by code.
  await page.fill(tid('lister-search'), 'bice');
  assert.equal((await page.$$(tid('lister-row'))).length, 1);
  await page.fill(tid('lister-search'), '5');
  assert.ok((await page.$$eval(tid('lister-row'), (r) => r.map((x) => x.dataset.code))).includes('5'));
  await page.fill(tid('lister-search'), '');
  log('lister and search ok');

  // 1. Create a definition.
  await page.click(tid('btn-new'));
  await dialogShown(page);
  await answer(page, true, 'E2E Bulge');
  await page.waitForSelector(`${tid('lister-row')}:has-text("E2E Bulge")`);
  const created = await page.evaluate(() => window.bulgeEditor.code);
  assert.equal(created, 12, 'the new definition got the next free code');
  assert.match(readCatalogue(), /bulge: "E2E Bulge" code: 12/);
  await chooseRow(page, 12);
  assert.match(await page.textContent(tid('preview-source')), /built-in arm/);
  await shot(page, 'created');
  log('create ok');

  // 2. Drag an X icon: the preview positions change.
  const before = await previewPositions(page);
  assert.ok(before.length > 300, 'the preview has positions');
  await dragX(page, 1, 0, -80);
  await waitPreviewSettled(page);
  const after = await previewPositions(page);
  assert.equal(after.length, before.length);
  let moved = 0;
  for (let i = 0; i < after.length; i += 1) moved = Math.max(moved, Math.abs(after[i] - before[i]));
  assert.ok(moved > 1e-4, `the preview follows the X icon (moved ${moved})`);
  const y1 = await page.inputValue(`${tid('kp-row')}:nth-child(2) ${tid('kp-input-y')}`);
  assert.ok(Number(y1) > 0.05, `the table shows the dragged y (${y1})`);
  // The profile curve is drawn from the server's samples.
  assert.ok(await page.$(tid('profile-curve')), 'the profile curve is drawn');
  await shot(page, 'dragged');
  // Undo and redo.
  await page.click(tid('btn-undo'));
  assert.equal(Number(await page.inputValue(`${tid('kp-row')}:nth-child(2) ${tid('kp-input-y')}`)), 0.05);
  await page.click(tid('btn-redo'));
  assert.equal(await page.inputValue(`${tid('kp-row')}:nth-child(2) ${tid('kp-input-y')}`), y1);
  log(`drag moves the preview (max ${moved.toFixed(4)}), undo/redo ok`);

  // A rule broken in the table: p decreasing. Save is refused and the rule named.
  await page.fill(`${tid('kp-row')}:nth-child(1) ${tid('kp-input-p')}`, '0.8');
  await page.press(`${tid('kp-row')}:nth-child(1) ${tid('kp-input-p')}`, 'Tab');
  await page.waitForFunction(() => document.querySelector('[data-testid="rule-message"]').classList.contains('bad'));
  const rule = await page.textContent(tid('rule-message'));
  assert.match(rule, /Cannot be saved/);
  assert.ok(await page.isDisabled(tid('btn-save')), 'an invalid state cannot be saved');
  await shot(page, 'rule');
  await page.click(tid('btn-undo'));
  await page.waitForFunction(() => !document.querySelector('[data-testid="rule-message"]').classList.contains('bad'));
  log(`rule shown: ${rule.trim()}`);

  // Sections: add one at a free angle, refuse a taken one.
  await page.fill(tid('section-angle-input'), '90');
  await page.click(tid('btn-add-section'));
  await page.waitForSelector(`${tid('section-tab')}[data-angle="90"]`);
  await page.fill(tid('section-angle-input'), '360');
  await page.click(tid('btn-add-section'));
  assert.equal((await page.$$(tid('section-tab'))).length, 2, '360 is refused next to 0');
  // Double-click adds a keypoint, Delete removes it.
  const count = (await page.$$(tid('kp-row'))).length;
  const svgBox = await page.locator(tid('profile-svg')).boundingBox();
  await page.mouse.dblclick(svgBox.x + svgBox.width * 0.4, svgBox.y + svgBox.height * 0.4);
  await page.waitForFunction((n) => document.querySelectorAll('[data-testid="kp-row"]').length === n + 1, count);
  await page.keyboard.press('Delete');
  await page.waitForFunction((n) => document.querySelectorAll('[data-testid="kp-row"]').length === n, count);

  // Save (unreferenced: no confirmation).
  await page.waitForFunction(() => !document.querySelector('[data-testid="btn-save"]').disabled);
  await page.click(tid('btn-save'));
  await waitSaved(page);
  assert.match(readCatalogue(), /bulge: "E2E Bulge" code: 12\nangle: 0\n[^]*angle: 90/);
  log('sections, keypoints and save ok');

  // A reply that comes back late, for a row no longer chosen, is dropped: the
  // preview setup of "E2E Bulge" is held until "Biceps" is on screen.
  const isHeldSetup = (u) => u.pathname === '/api/preview/setup' && u.searchParams.get('code') === '12';
  let heldRoute = null;
  const held = new Promise((resolve) => {
    page.route(isHeldSetup, (route) => {
      heldRoute = route;
      resolve();
    });
  });
  await page.click(`${tid('lister-row')}[data-code="12"]`);
  await held;
  await chooseRow(page, 2);
  const late = page.waitForResponse((r) => isHeldSetup(new URL(r.url())));
  await heldRoute.continue();
  await late;
  await page.unroute(isHeldSetup);
  await page.waitForTimeout(300);
  await waitPreviewSettled(page);
  assert.equal(await page.evaluate(() => window.bulgeEditor.previewSetup.code), 2, 'a late reply is dropped');
  log('a late reply for another row is dropped');

  // 3. Save a referenced change: the dialog names the scene and the joint.
  assert.match(await page.textContent(tid('preview-source')), /wire\/arm\.gltf/);
  await page.waitForSelector(`${tid('refs')} li`);
  const bicepsBefore = await previewPositions(page);
  await dragX(page, 2, 0, -40);
  await waitPreviewSettled(page);
  const bicepsAfter = await previewPositions(page);
  assert.notDeepEqual(bicepsAfter, bicepsBefore, 'the scene preview follows the X icon');
  const textBefore = readCatalogue();
  await page.click(tid('btn-save'));
  const confirm = await dialogShown(page);
  assert.match(confirm.title, /referenced/);
  assert.ok(confirm.items.some((i) => i.includes('wire/arm.gltf') && i.includes('shoulder')), confirm.items.join('|'));
  await shot(page, 'confirm-referenced');
  await answer(page, false);
  assert.equal(readCatalogue(), textBefore, 'cancel writes nothing');
  await page.click(tid('btn-save'));
  await dialogShown(page);
  await answer(page, true);
  await waitSaved(page);
  assert.notEqual(readCatalogue(), textBefore);
  assert.ok(fs.existsSync(`${catalogue}.bak`), 'a .bak is kept');
  log('referenced save confirmed');

  // 4. Delete: always confirmed, naming every referencing scene.
  await page.click(tid('btn-delete'));
  const askDelete = await dialogShown(page);
  assert.match(askDelete.title, /Delete “Biceps”/);
  assert.ok(askDelete.items.some((i) => i.includes('wire/arm.gltf')), askDelete.items.join('|'));
  await shot(page, 'confirm-delete-referenced');
  await answer(page, false);
  assert.match(readCatalogue(), /"Biceps" code: 2/);
  await chooseRow(page, 12);
  await page.click(tid('btn-delete'));
  const askDelete2 = await dialogShown(page);
  assert.match(askDelete2.title, /Delete “E2E Bulge”/);
  await answer(page, true);
  await page.waitForFunction(() => !document.querySelector('[data-testid="lister-row"][data-code="12"]'));
  assert.doesNotMatch(readCatalogue(), /E2E Bulge/);
  log('delete with confirmation ok');

  // 5. A stale save: the file changes behind the page's back.
  await chooseRow(page, 5);
  await dragX(page, 1, 0, -30);
  await waitPreviewSettled(page);
  const edited = await page.evaluate(() => JSON.stringify(window.bulgeEditor.draft));
  fs.appendFileSync(catalogue, '\nbulge: "Outside Edit" code: 600\nangle: 0\n0 0 0\n1 1 0\n');
  await page.click(tid('btn-save'));
  const stale = await dialogShown(page);
  assert.match(stale.title, /changed on disk/);
  await shot(page, 'stale');
  await answer(page, true);
  await page.waitForSelector(`${tid('lister-row')}[data-code="600"]`);
  await page.waitForFunction(() => document.querySelector('[data-testid="banner"]').textContent.includes('edit is kept'));
  assert.equal(await page.evaluate(() => JSON.stringify(window.bulgeEditor.draft)), edited, 'the edit is kept');
  await page.click(tid('btn-save'));
  await waitSaved(page);
  const final = readCatalogue();
  assert.match(final, /"Outside Edit" code: 600/, 'the outside edit is kept');
  const generic = JSON.parse(edited);
  const y = generic.sections.find((s) => s.angle === 0).keypoints[1][2];
  assert.ok(final.includes(y.toFixed(6)) || final.includes(String(y)), `the page's edit is saved (y ${y})`);
  log('stale save refused, reloaded, saved');

  // ... and a save from another tab.
  const other = await openPage(browser);
  await chooseRow(other, 1);
  await chooseRow(page, 3);
  await dragX(other, 1, 0, -20);
  await waitPreviewSettled(other);
  await other.click(tid('btn-save'));
  await waitSaved(other);
  await dragX(page, 1, 0, -20);
  await waitPreviewSettled(page);
  await page.click(tid('btn-save'));
  const staleTab = await dialogShown(page);
  assert.match(staleTab.title, /changed on disk/);
  await answer(page, true);
  await page.click(tid('btn-save'));
  await waitSaved(page);
  await shot(page, 'after-two-tabs');
  await other.close();
  log('stale save from another tab refused and recovered');

  // 6. A file written by hand with a skipped definition that holds code 12:
  // New takes 13 and warns about the name it repeats; deleting the first
  // definition leaves the rest, the skipped one included, byte for byte.
  const partA = 'bulge: "A" code: 1\r\nangle: 0\r\n0 0 0\r\n.5 .5 1e-1\r\n1 1 0';
  const partB = 'bulge: "B" code: 2\r\nangle: 0\r\n0 0 0\r\n1 1 .25';
  const broken = 'bulge: "Broken" code: 12\r\nangle: 400\r\n0 0 0\r\n1 1 0';
  const partC = 'bulge: "C" code: 3\r\nangle: 0\r\n0  0 0\r\n1 1 0';
  const handMade = `${partA}\r\n\r\n\r\n${partB}\r\n\r\n${broken}\r\n\r\n\r\n${partC}\r\n`;
  fs.writeFileSync(catalogue, handMade);
  await page.reload();
  await page.waitForSelector('body[data-ready="true"]', { timeout: 20000 });
  await page.waitForSelector(`${tid('lister-row')}[data-code="3"]`);
  await page.click(tid('btn-new'));
  await dialogShown(page);
  await page.fill(tid('dialog-input'), 'B');
  assert.match(await page.textContent(tid('dialog-warning')), /Another bulge is also named “B” \(code 2\)/);
  await shot(page, 'new-duplicate-name');
  await answer(page, true);
  await page.waitForSelector(`${tid('lister-row')}[data-code="13"]`);
  assert.match(await page.textContent(tid('banner')), /also named "B" \(code 2\)/);
  const afterNew = readCatalogue();
  assert.ok(afterNew.startsWith(handMade), 'New leaves every other byte as it was');
  assert.match(afterNew.slice(handMade.length), /^\r\nbulge: "B" code: 13\r\n/, 'New appends with code 13, not 12');
  await chooseRow(page, 1);
  await page.click(tid('btn-delete'));
  await dialogShown(page);
  await answer(page, true);
  await page.waitForFunction(() => !document.querySelector('[data-testid="lister-row"][data-code="1"]'));
  assert.equal(readCatalogue(), `${partB}\r\n\r\n${broken}\r\n\r\n\r\n${afterNew.slice(afterNew.indexOf(partC))}`,
    'deleting A leaves B, the skipped definition and C where they were');
  log('a skipped code is not handed out; delete keeps the skipped definition in place');

  assert.deepEqual(pageErrors, [], 'no errors in the page');

  // 7. The Section editor as a rigger works in it (issue 15).
  await page.close();
  fs.writeFileSync(catalogue, defaultCatalogue);
  await riggerSteps({ browser, url, project, artifacts, bulge: process.env.BULGE, pageErrors, watch });
  log('all passed');
} catch (e) {
  const pages = browser.contexts().flatMap((c) => c.pages());
  if (pages.length) await pages[0].screenshot({ path: path.join(artifacts, 'failure.png'), fullPage: true }).catch(() => {});
  process.stderr.write(`e2e: FAILED: ${e.stack || e}\n`);
  if (pageErrors.length) process.stderr.write(`page errors:\n${pageErrors.join('\n')}\n`);
  process.exitCode = 1;
} finally {
  await browser.close();
}
