// The Section editor as a rigger works in it (issue 15): each step below
// fails on the page as it was before and passes now. Run by editor.spec.mjs
// with the shared browser and the running `bulge serve`.
import assert from 'node:assert/strict';
import path from 'node:path';
import { spawn } from 'node:child_process';

const tid = (id) => `[data-testid="${id}"]`;

function log(message) {
  process.stdout.write(`e2e: ${message}\n`);
}

const draftOf = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.bulgeEditor.draft)));
const keypoints = async (page) => {
  const d = await draftOf(page);
  const s = await page.evaluate(() => window.bulgeEditor.section);
  return d.sections[s].keypoints;
};
const focusedTestid = (page) => page.evaluate(() => {
  const a = document.activeElement;
  return a ? `${a.dataset.testid || a.tagName}${a.dataset.row !== undefined ? `:${a.dataset.row}` : ''}` +
    `${a.dataset.index !== undefined ? `#${a.dataset.index}` : ''}` : null;
});
const cell = (row, field) => `${tid('kp-row')}:nth-child(${row}) ${tid(`kp-input-${field}`)}`;

async function settled(page) {
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="preview-status"]');
    return window.bulgeEditor.checking === 0 && s.dataset.serial &&
      Number(s.dataset.serial) === window.bulgeEditor.previewSerial;
  }, null, { timeout: 20000 });
  await page.waitForTimeout(120);
  await page.waitForFunction(() => window.bulgeEditor.checking === 0 &&
    Number(document.querySelector('[data-testid="preview-status"]').dataset.serial) === window.bulgeEditor.previewSerial);
}

async function choose(page, code) {
  // A step that failed (in a survey) may leave a draft: put it back first.
  if (await page.evaluate(() => document.title.startsWith('●'))) await page.click(tid('btn-revert'));
  await page.click(`${tid('lister-row')}[data-code="${code}"]`);
  await page.waitForFunction((c) => window.bulgeEditor.code === c && window.bulgeEditor.previewSetup &&
    window.bulgeEditor.previewSetup.code === c, code);
  await settled(page);
}

// The plot is redrawn as replies come in: a handle measured mid-redraw is measured again.
async function box(page, selector) {
  let b = null;
  for (let i = 0; i < 20 && !b; i += 1) {
    b = await page.locator(selector).boundingBox({ timeout: 5000 }).catch(() => null);
    if (!b) await page.waitForTimeout(50);
  }
  assert.ok(b, `${selector} is on screen`);
  return b;
}

async function ready(page, url) {
  await page.goto(url);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
}

// Starts `bulge serve` on PORT (0: a free one) and resolves to {child, url}.
function startServe(bulge, project, port) {
  return new Promise((resolve, reject) => {
    const child = spawn(bulge, ['serve', '--project', project, '--port', String(port)],
      { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^http:\/\/\S+$/m);
      if (m) resolve({ child, url: m[0] });
    });
    child.on('exit', (code) => reject(new Error(`bulge serve exited (${code}): ${out}`)));
  });
}

function stopServe(child) {
  return new Promise((resolve) => {
    if (child.exitCode !== null) return resolve();
    child.removeAllListeners('exit');
    child.on('exit', () => resolve());
    child.kill('SIGTERM');
  });
}

const steps = [
  {
    name: 'the Lister before three.js',
    code: null,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // The Lister before three.js: the catalogue is asked for first.
      let release;
      const held = new Promise((resolve) => { release = resolve; });
      await page.route('**/vendor/three.module.js', async (route) => {
        await held;
        await route.continue();
      });
      await page.goto(url);
      await page.waitForFunction(() => document.querySelectorAll('[data-testid="lister-row"]').length >= 11,
        null, { timeout: 20000 });
      assert.ok(await page.$(`${tid('preview-view')}[data-loading]`), 'the 3-D view says it is loading');
      release();
      await page.waitForSelector('body[data-ready="true"]');
      await page.unroute('**/vendor/three.module.js');
      log('the Lister is shown while three.js loads');
    },
  },
  {
    name: 'small points',
    code: null,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Small points: an empty search says so; the Errlog dialog has one button.
      await page.fill(tid('lister-search'), 'zzzz');
      await page.waitForSelector(tid('lister-empty'));
      assert.match(await page.textContent(tid('lister-count')), /^0 of \d+ definitions$/);
      await page.fill(tid('lister-search'), '');
      await page.click(tid('btn-errlog'));
      await page.waitForSelector(`${tid('dialog')}[open]`);
      assert.equal(await page.isVisible(tid('dialog-cancel')), false, 'the Errlog dialog shows Close alone');
      await page.keyboard.press('Escape');
      await page.waitForSelector(`${tid('dialog')}:not([open])`, { state: 'attached' });
      log('empty search and Errlog dialog ok');

      await choose(page, 5);
      // three.js takes seconds to load on a busy machine; the canvas comes with it (when WebGL works).
      await page.waitForSelector(`${tid('preview-view')}:not([data-loading])`, { timeout: 60000 });
      const canvas = await page.$(tid('preview-canvas'));
      if (canvas) assert.match(await canvas.getAttribute('aria-label'), /3-D preview/, 'the canvas has a label');
      const tick = await page.$eval(`${tid('profile-svg')} .tick`, (t) => {
        const cs = getComputedStyle(t);
        return { size: parseFloat(cs.fontSize), fill: cs.fill };
      });
      assert.ok(tick.size >= 12, `axis labels are at least 12 px (${tick.size})`);
    },
  },
  {
    name: 'full-precision fields',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Numbers: the full value is kept, the display rounds and never cuts.
      await page.fill(cell(2, 'x'), '0.5219');
      await page.press(cell(2, 'x'), 'Tab');
      assert.equal(await focusedTestid(page), 'kp-input-y:1', 'Tab goes from x to y on the same row');
      await page.keyboard.type('0.123456789');
      await page.keyboard.press('Tab');
      await settled(page);
      assert.equal(await page.inputValue(cell(2, 'x')), '0.5219');
      assert.equal(await page.inputValue(cell(2, 'y')), '0.12346', 'y is rounded for display');
      assert.equal((await keypoints(page))[1][2], 0.123456789, 'the draft keeps every digit');
      await page.focus(cell(2, 'y'));
      assert.equal(await page.inputValue(cell(2, 'y')), '0.123456789', 'a focused field shows every digit');
      await page.press(cell(2, 'y'), 'Tab');
      assert.equal((await keypoints(page))[1][2], 0.123456789, 'leaving a field unchanged changes nothing');
      await page.fill(cell(2, 'y'), '0.09906');
      await page.press(cell(2, 'y'), 'Enter');
      await page.click(tid('editor-title'));
      assert.equal(await page.inputValue(cell(2, 'y')), '0.09906');
      log('fields keep full precision and round for display; Tab walks the row');
    },
  },
  {
    name: 'Tab through the table',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Tab through the table: an edit and Tab lands in the next cell, and typing goes there.
      await page.fill(cell(1, 'p'), '0.02');
      await page.press(cell(1, 'p'), 'Tab');
      assert.equal(await focusedTestid(page), 'kp-input-x:0', 'focus is on the next cell after an edit');
      await page.keyboard.type('0.03');
      await page.keyboard.press('Tab');
      assert.equal(await focusedTestid(page), 'kp-input-y:0');
      const afterTab = await keypoints(page);
      assert.deepEqual(afterTab[0].slice(0, 2), [0.02, 0.03], 'what is typed after Tab lands in the cell');
      log('Tab walks the table after an edit');
    },
  },
  {
    name: 'Delete and Ctrl+Z after clicking an X',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // From a table cell, click an X: the handle takes focus; Delete and Ctrl+Z act on the draft.
      const rows = (await keypoints(page)).length;
      await page.focus(cell(2, 'y'));
      const x2 = await box(page, `${tid('kp-x')}[data-index="1"]`);
      await page.mouse.click(x2.x + x2.width / 2, x2.y + x2.height / 2);
      assert.equal(await focusedTestid(page), 'kp-x#1', 'the clicked X has focus');
      await page.keyboard.press('Delete');
      await page.waitForFunction((n) => document.querySelectorAll('[data-testid="kp-row"]').length === n - 1, rows);
      await page.keyboard.press('Control+z');
      await page.waitForFunction((n) => document.querySelectorAll('[data-testid="kp-row"]').length === n, rows);
      assert.notEqual(await page.inputValue(cell(2, 'y')), '', 'Ctrl+Z undid the delete, it blanked no cell');
      // ... and Ctrl+Z in an untouched cell undoes the draft too.
      const yBefore = (await keypoints(page))[1][2];
      await page.fill(cell(2, 'y'), '0.2');
      await page.press(cell(2, 'y'), 'Enter');
      await page.keyboard.press('Control+z');
      assert.equal((await keypoints(page))[1][2], yBefore, 'Ctrl+Z in a committed cell undoes the edit');
      log('Delete and Ctrl+Z after clicking an X from a table cell');
    },
  },
  {
    name: 'arrow keys on a focused handle',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Nudging a focused handle with the arrow keys (Shift: ten times the step).
      await page.focus(`${tid('kp-x')}[data-index="1"]`);
      const k0 = (await keypoints(page))[1];
      await page.keyboard.press('ArrowUp');
      const k1 = (await keypoints(page))[1];
      const step = k1[2] - k0[2];
      assert.ok(step > 0, `ArrowUp raises y (${k0[2]} -> ${k1[2]})`);
      await page.keyboard.press('Shift+ArrowUp');
      const k2 = (await keypoints(page))[1];
      assert.ok(Math.abs((k2[2] - k1[2]) - 10 * step) < 1e-9, 'Shift+ArrowUp is ten steps');
      await page.keyboard.press('ArrowRight');
      const k3 = (await keypoints(page))[1];
      assert.ok(Math.abs(k3[1] - k2[1] - 0.01) < 1e-9, 'ArrowRight moves x by 0.01');
      assert.equal(await focusedTestid(page), 'kp-x#1', 'the handle keeps focus while nudged');
      await page.focus(`${tid('kp-circle')}[data-index="1"]`);
      await page.keyboard.press('ArrowLeft');
      assert.ok(Math.abs((await keypoints(page))[1][0] - (k3[0] - 0.01)) < 1e-9, 'ArrowLeft moves a circle along the bone');
      for (let i = 0; i < 4; i += 1) await page.keyboard.press('Control+z');
      assert.deepEqual((await keypoints(page))[1], k0, 'each nudge is one undo');
      // The Add keypoint button.
      const rows = (await keypoints(page)).length;
      await page.click(tid('btn-add-keypoint'));
      assert.equal((await keypoints(page)).length, rows + 1, 'Add keypoint adds one');
      await page.keyboard.press('Control+z');
      log('handles are focusable and nudged with the arrow keys; Add keypoint');
    },
  },
  {
    name: 'Escape, a drag past the top, F',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Escape cancels a drag.
      const k0 = (await keypoints(page))[1];
      const xb = await box(page, `${tid('kp-x')}[data-index="1"]`);
      await page.mouse.move(xb.x + xb.width / 2, xb.y + xb.height / 2);
      await page.mouse.down();
      await page.mouse.move(xb.x + xb.width / 2, xb.y - 50, { steps: 4 });
      await page.keyboard.press('Escape');
      await page.mouse.up();
      assert.deepEqual((await keypoints(page))[1], k0, 'Escape puts the X back');

      // A drag past the top of the plot: the axis grows, the X stays in view, and nothing jumps on release.
      const svgBox = await box(page, tid('profile-svg'));
      const start = await box(page, `${tid('kp-x')}[data-index="1"]`);
      const sx = start.x + start.width / 2;
      const sy = start.y + start.height / 2;
      await page.mouse.move(sx, sy);
      await page.mouse.down();
      const top = svgBox.y - 120;
      for (let i = 1; i <= 10; i += 1) await page.mouse.move(sx, sy + ((top - sy) * i) / 10);
      const beforeRelease = await box(page, `${tid('kp-x')}[data-index="1"]`);
      assert.ok(beforeRelease.y >= svgBox.y - 1, `the X stays inside the plot during the drag (${beforeRelease.y} >= ${svgBox.y})`);
      await page.mouse.up();
      await settled(page);
      const afterRelease = await box(page, `${tid('kp-x')}[data-index="1"]`);
      assert.ok(Math.abs(afterRelease.x - beforeRelease.x) < 1.5 && Math.abs(afterRelease.y - beforeRelease.y) < 1.5,
        `no jump on release (${JSON.stringify(beforeRelease)} -> ${JSON.stringify(afterRelease)})`);
      assert.ok((await keypoints(page))[1][2] > k0[2], 'the drag raised y');
      // F frames all.
      await page.focus(`${tid('kp-x')}[data-index="1"]`);
      await page.keyboard.press('f');
      const framed = await box(page, `${tid('kp-x')}[data-index="1"]`);
      assert.ok(framed.y > svgBox.y + 5, 'F frames the keypoints');
      await page.click(tid('btn-revert'));
      log('a drag past the top of the plot grows the axis, no jump on release; Escape cancels; F frames');
    },
  },
  {
    name: 'invalid drafts marked',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Invalid drafts: marked on the row, the icon and the tab; every rule listed; the preview keeps the last valid draft.
      await choose(page, 2);
      await page.click(`${tid('section-tab')}[data-angle="0"]`);
      const validPositions = await page.evaluate(() => Array.from(window.bulgeEditor.previewPositions));
      await page.fill(cell(1, 'p'), '0.9');
      await page.press(cell(1, 'p'), 'Enter');
      await page.click(`${tid('section-tab')}[data-angle="90"]`);
      await page.fill(cell(1, 'p'), '0.95');
      await page.press(cell(1, 'p'), 'Enter');
      await page.waitForFunction(() => document.querySelectorAll('[data-testid="rule-item"]').length >= 2);
      await settled(page);
      const items = await page.$$eval(tid('rule-item'), (li) => li.map((x) => x.textContent));
      assert.ok(items.some((t) => t.startsWith('0°')) && items.some((t) => t.startsWith('90°')), items.join('|'));
      assert.ok(await page.$(`${tid('section-tab')}[data-angle="0"].invalid`), 'the 0° tab is marked');
      assert.ok(await page.$(`${tid('section-tab')}[data-angle="90"].invalid`), 'the 90° tab is marked');
      assert.ok(await page.$(`${tid('kp-row')}.invalid`), 'the row is marked');
      assert.ok(await page.$(`${tid('kp-x')}.invalid`), 'the X icon is marked');
      assert.ok(await page.isVisible(tid('preview-invalid')), 'the preview says it shows the last valid draft');
      const shownPositions = await page.evaluate(() => Array.from(window.bulgeEditor.previewPositions));
      assert.deepEqual(shownPositions, validPositions, 'the preview shows the last valid draft');
      await page.screenshot({ path: path.join(artifacts, 'invalid-draft.png') });
      await page.keyboard.press('Control+z');
      await page.keyboard.press('Control+z');
      await page.waitForFunction(() => document.querySelector('[data-testid="rule-message"]').classList.contains('ok'));
      assert.equal(await page.$(`${tid('section-tab')}.invalid`), null, 'no mark is left once fixed');
      log('invalid drafts are marked where they are, every rule listed, the preview keeps the last valid draft');
    },
  },
  {
    name: 'ring view and ghost curves',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // The ring and the ghost curves; a click on a spoke opens that section.
      const sections = (await draftOf(page)).sections.length;
      // One spoke per section, once every section's curve has come back.
      await page.waitForFunction((n) => document.querySelectorAll('[data-testid="ring-spoke"]').length === n, sections);
      await page.waitForFunction((n) => document.querySelectorAll('[data-testid="ghost-curve"]').length === n - 1, sections);
      await page.click(`${tid('ring-spoke')}[data-angle="180"]`);
      await page.waitForSelector(`${tid('section-tab')}[data-angle="180"].active`);
      log(`ring view with ${sections} spokes and ${sections - 1} ghost curves; a spoke opens its section`);
    },
  },
  {
    name: '3-D view',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // The 3-D view: bending past bulge_angle, the tint, the bone, frame and reset.
      const setup = await page.evaluate(() => window.bulgeEditor.previewSetup);
      assert.ok(Number(await page.getAttribute(tid('bend-slider'), 'max')) > setup.bulge_angle, 'the slider goes past bulge_angle');
      await page.fill(tid('bend-slider'), '150');
      await settled(page);
      assert.match(await page.textContent(tid('preview-status')), /bend 150°/);
      assert.ok(await page.evaluate(() => window.bulgeEditor.previewLargest) > 0, 'the displacement has a scale');
      assert.ok(await page.isVisible(tid('preview-legend')), 'the colour legend is shown');
      assert.ok(setup.bones.length >= 1, 'the setup names the bone');
      const three = await page.evaluate(() => window.bulgePreview || null);
      if (three) {
        assert.ok(three.bones >= 1 && three.tinted > 0, `the bone is drawn and vertices tinted (${JSON.stringify(three)})`);
        await page.click(tid('btn-frame-3d'));
        const framedDistance = await page.evaluate(() => window.bulgePreview.distance);
        const canvas = await box(page, tid('preview-canvas'));
        await page.mouse.move(canvas.x + canvas.width / 2, canvas.y + canvas.height / 2);
        await page.mouse.wheel(0, 600);
        const zoomed = await page.evaluate(() => window.bulgePreview.distance);
        await page.click(tid('btn-reset-3d'));
        const reset = await page.evaluate(() => window.bulgePreview.distance);
        assert.ok(Math.abs(zoomed - reset) > 1e-3 && Math.abs(reset - framedDistance) < 1e-6, 'Reset view frames again');
      }
      await page.fill(tid('bend-slider'), '60');
      await settled(page);
      log('3-D view: bends past bulge_angle, tinted, bone drawn, frame and reset');
    },
  },
  {
    name: 'dialogs open on their safe button',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Dialogs open on their safe button: a stray Enter deletes nothing.
      await page.click(tid('btn-delete'));
      await page.waitForSelector(`${tid('dialog')}[open]`);
      assert.equal(await focusedTestid(page), 'dialog-cancel', 'the delete dialog opens on Cancel');
      await page.keyboard.press('Enter');
      await page.waitForSelector(`${tid('dialog')}:not([open])`, { state: 'attached' });
      assert.ok(await page.$(`${tid('lister-row')}[data-code="2"]`), 'Enter kept the definition');
    },
  },
  {
    name: 'axe-core',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // Accessibility: no serious or critical violation (axe-core).
      await page.addScriptTag({ path: path.join(path.dirname(new URL(import.meta.url).pathname), '..', '..',
        'node_modules', 'axe-core', 'axe.min.js') });
      const violations = await page.evaluate(async () => {
        const result = await window.axe.run(document, { resultTypes: ['violations'] });
        return result.violations.filter((v) => v.impact === 'serious' || v.impact === 'critical')
          .map((v) => `${v.id} (${v.impact}): ${v.nodes.slice(0, 3).map((n) => n.target.join(' ')).join(', ')}`);
      });
      assert.deepEqual(violations, [], `axe-core: ${violations.join('\n')}`);
      log('axe-core: no serious or critical violation');
    },
  },
  {
    name: 'layout',
    code: 2,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // The layout at the three sizes; the screenshots are kept as artifacts.
      await page.click(`${tid('section-tab')}[data-angle="0"]`);
      await page.click(`${tid('kp-x')}[data-index="1"]`);
      for (const [w, h] of [[800, 900], [1280, 720], [1920, 1080]]) {
        await page.setViewportSize({ width: w, height: h });
        await page.waitForTimeout(300);
        await settled(page);
        const plot = await box(page, tid('profile-svg'));
        const view = await box(page, tid('preview-view'));
        assert.ok(plot.width >= 480 && plot.height >= 280,
          `the profile keeps a working size at ${w}×${h} (${plot.width}×${plot.height})`);
        if (w >= 1280) {
          assert.ok(view.x >= plot.x + plot.width, `profile and preview side by side at ${w}×${h}`);
          assert.ok(view.y + view.height <= h && plot.y + plot.height <= h, `both fit in ${w}×${h}`);
        }
        await page.screenshot({ path: path.join(artifacts, `editor-${w}x${h}.png`) });
      }
      await page.setViewportSize({ width: 1600, height: 900 });
      log('layout at 800×900, 1280×720 and 1920×1080');
    },
  },
  {
    name: 'reload with an unsaved draft',
    code: 5,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // A reload with an unsaved draft: it comes back, marked in the Lister, with an offer to discard.
      await choose(page, 5);
      await page.focus(`${tid('kp-x')}[data-index="1"]`);
      await page.keyboard.press('Shift+ArrowUp');
      await settled(page);
      assert.ok(await page.$(`${tid('lister-row')}[data-code="5"].unsaved`), 'the Lister marks the unsaved edit');
      const edited = await draftOf(page);
      await page.reload();
      await page.waitForSelector('body[data-ready="true"]', { timeout: 20000 });
      await page.waitForSelector(tid('restore-bar'), { state: 'visible' });
      assert.deepEqual(await draftOf(page), edited, 'the draft is restored after a reload');
      assert.equal(await page.evaluate(() => window.bulgeEditor.code), 5);
      await page.click(tid('btn-discard-restored'));
      await page.waitForSelector(tid('restore-bar'), { state: 'hidden' });
      assert.notDeepEqual(await draftOf(page), edited, 'Discard goes back to the saved definition');
      await page.reload();
      await page.waitForSelector('body[data-ready="true"]', { timeout: 20000 });
      assert.equal(await page.isVisible(tid('restore-bar')), false, 'a discarded draft does not come back');
      log('a reload restores the unsaved draft, with an offer to discard');
    },
  },
  {
    name: 'restart of the server mid-edit',
    code: null,
    run: async (page, ctx) => {
      const { browser, url, project, artifacts, bulge, watch } = ctx;
      // A restart of the server mid-edit, on a server of this step's own.
      const first = await startServe(bulge, project, 0);
      const port = new URL(first.url).port;
      const own = await browser.newContext({ viewport: { width: 1600, height: 900 } });
      const tab = await own.newPage();
      watch(tab, /Failed to load resource|ERR_CONNECTION_REFUSED/);
      let server = first;
      try {
        await ready(tab, first.url);
        await choose(tab, 5);
        await tab.focus(`${tid('kp-x')}[data-index="1"]`);
        await tab.keyboard.press('Shift+ArrowUp');
        await settled(tab);
        const mid = await draftOf(tab);
        await stopServe(first.child);
        await tab.focus(`${tid('kp-x')}[data-index="1"]`);
        await tab.keyboard.press('ArrowUp');
        await tab.waitForSelector(`body[data-connection="down"]`);
        assert.ok(await tab.$(tid('profile-curve')), 'the curve stays drawn while the server is down');
        assert.match(await tab.textContent(tid('connection-text')), /not reachable/);
        const moved = await draftOf(tab);
        assert.notDeepEqual(moved, mid, 'editing goes on while the server is down');
        server = await startServe(bulge, project, port);
        await tab.waitForSelector(`body[data-connection="token"]`, { timeout: 20000 });
        await tab.fill(tid('connection-url'), server.url);
        await tab.click(tid('btn-reconnect'));
        await tab.waitForSelector(`body[data-connection="up"]`);
        await settled(tab);
        assert.deepEqual(await draftOf(tab), moved, 'the draft survives the restart');
        // Opening the new URL in a tab instead: the draft comes back from the browser.
        await ready(tab, server.url);
        await tab.waitForSelector(tid('restore-bar'), { state: 'visible' });
        assert.deepEqual(await draftOf(tab), moved, 'the new URL restores the draft');
        await tab.click(tid('btn-discard-restored'));
        log('a restart of the server mid-edit: the page reconnects with the new URL and keeps the draft');
      } finally {
        await own.close();
        await stopServe(server.child);
      }
    },
  },
];

// Runs every step on one page; with E2E_SURVEY=1 (to show that each step
// fails on an older page) a failed step is reported, a fresh page opened, and
// the next step run.
export async function riggerSteps(ctx) {
  const { browser, url, pageErrors, watch } = ctx;
  const survey = process.env.E2E_SURVEY === '1';
  // bypassCSP lets the accessibility check inject axe-core; the page itself needs none of it.
  const context = await browser.newContext({ viewport: { width: 1600, height: 900 }, bypassCSP: true });
  let page = null;
  const fresh = async () => {
    if (page) await page.close();
    page = await context.newPage();
    watch(page);
  };
  await fresh();
  const failures = [];
  for (const step of steps) {
    try {
      // The first step opens the page itself (it holds three.js back first).
      if (step !== steps[0] && page.url() === 'about:blank') await ready(page, url);
      if (step.code !== null) await choose(page, step.code);
      await step.run(page, ctx);
    } catch (e) {
      if (!survey) throw e;
      failures.push(step.name);
      log(`FAILS: ${step.name}: ${String(e.message).split('\n')[0]}`);
      await fresh();
    }
  }
  await context.close();
  if (survey) {
    log(`${failures.length} of ${steps.length} steps fail: ${failures.join('; ')}`);
    pageErrors.length = 0;
  }
}
