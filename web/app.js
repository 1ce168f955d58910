// The Bulge Definitions Lister and Section editor (docs/serve.md).
//
// The page keeps one draft: a copy of the chosen definition being edited,
// with undo and redo. Everything that knows the format or the math is asked
// of the server: the rules (POST /api/check), the profile curve through the X
// icons (POST /api/profile), the deformed preview (POST /api/preview), and
// every save. The page only draws and collects gestures.
import { api, ApiError } from './api.js';

const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
const SVG_NS = 'http://www.w3.org/2000/svg';
const clone = (v) => JSON.parse(JSON.stringify(v));

const state = {
  listing: { bulges: [], diagnostics: [], skipped: [] },
  version: null,
  code: null,           // code of the chosen definition on disk
  saved: null,          // the chosen definition as on disk
  draft: null,          // the definition being edited
  section: 0,           // index into draft.sections
  keypoint: -1,         // selected keypoint, or -1
  undo: [],
  redo: [],
  references: [],
  rule: null,           // the rule the draft breaks, from the server
  checking: 0,
  previewSetup: null,
  previewSerial: 0,
  previewPositions: null,
};

// Exposed for the end-to-end tests and for curious riggers in the console.
window.bulgeEditor = state;

// ---------------------------------------------------------------------------
// Messages and dialogs

let bannerTimer = null;
function banner(text, kind = 'info', sticky = false) {
  const el = $('banner');
  el.textContent = text;
  el.className = `banner ${kind}`;
  clearTimeout(bannerTimer);
  if (!sticky) bannerTimer = setTimeout(() => el.classList.add('hidden'), 6000);
}

// A modal dialog; resolves to the input's value (or true) on OK, null on Cancel.
// `warn(value)` names what is allowed but worth a word (a name already used),
// shown as the value is typed; OK still goes ahead.
function dialog({ title, message, items = [], input = null, ok = 'OK', danger = false, validate = null,
  warn = null }) {
  const el = $('dialog');
  $('dialog-title').textContent = title;
  $('dialog-message').textContent = message || '';
  const list = $('dialog-list');
  list.replaceChildren(...items.map((text) => {
    const li = document.createElement('li');
    li.textContent = text;
    return li;
  }));
  list.classList.toggle('hidden', items.length === 0);
  const field = $('dialog-input');
  field.classList.toggle('hidden', input === null);
  field.value = input === null ? '' : String(input);
  $('dialog-error').textContent = '';
  const showWarning = () => { $('dialog-warning').textContent = (warn && input !== null && warn(field.value)) || ''; };
  showWarning();
  field.oninput = showWarning;
  const okButton = $('dialog-ok');
  okButton.textContent = ok;
  okButton.className = danger ? 'danger' : 'primary';
  return new Promise((resolve) => {
    const finish = (value) => {
      okButton.onclick = null;
      field.oninput = null;
      $('dialog-cancel').onclick = null;
      el.oncancel = null;
      el.close();
      resolve(value);
    };
    okButton.onclick = (e) => {
      e.preventDefault();
      const value = input === null ? true : field.value;
      const problem = validate ? validate(value) : null;
      if (problem) {
        $('dialog-error').textContent = problem;
        return;
      }
      finish(value);
    };
    $('dialog-cancel').onclick = () => finish(null);
    el.oncancel = (e) => {
      e.preventDefault();
      finish(null);
    };
    el.showModal();
    if (input !== null) {
      field.focus();
      field.select();
    } else {
      okButton.focus();
    }
  });
}

const describeRef = (r) => `${r.scene} — joint “${r.joint}”`;

function reportError(e, what) {
  const message = e instanceof ApiError ? e.message : String(e);
  banner(`${what}: ${message}`, 'error', true);
}

// ---------------------------------------------------------------------------
// The Lister

async function loadListing() {
  const listing = await api.list();
  state.listing = listing;
  state.version = listing.version;
  renderListing();
}

function matches(bulge, query) {
  if (!query) return true;
  const q = query.trim().toLowerCase();
  return bulge.name.toLowerCase().includes(q) || String(bulge.code).startsWith(q);
}

function renderListing() {
  const query = $('lister-search').value;
  const rows = state.listing.bulges.filter((b) => matches(b, query)).map((b) => {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'lister-row';
    tr.dataset.code = b.code;
    tr.tabIndex = 0;
    tr.className = b.code === state.code ? 'selected' : '';
    const angles = b.sections.map((s) => s.angle).sort((x, y) => x - y).join('°, ') + '°';
    tr.innerHTML = '<td class="num"></td><td class="name"></td><td class="angles"></td>';
    tr.children[0].textContent = b.code;
    tr.children[1].textContent = b.name;
    tr.children[2].textContent = `${b.sections.length} · ${angles}`;
    tr.addEventListener('click', () => choose(b.code));
    tr.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') choose(b.code);
    });
    return tr;
  });
  $('lister-list').replaceChildren(...rows);
  $('lister-count').textContent = `${state.listing.bulges.length} definitions`;
  const skipped = state.listing.skipped || [];
  $('skipped-block').classList.toggle('hidden', skipped.length === 0);
  $('skipped-list').replaceChildren(...skipped.map((s) => {
    const li = document.createElement('li');
    li.dataset.testid = 'skipped-row';
    const who = s.bulge !== null ? `“${s.bulge}”${s.code !== null ? ` (code ${s.code})` : ''}` : 'text';
    li.innerHTML = '<strong></strong><span class="where"></span><span class="why"></span>';
    li.children[0].textContent = who;
    li.children[1].textContent = ` line ${s.line}, column ${s.column}: `;
    li.children[2].textContent = s.message;
    return li;
  }));
  const chosen = state.code !== null;
  for (const id of ['btn-duplicate', 'btn-rename', 'btn-recode', 'btn-delete']) $(id).disabled = !chosen;
}

async function choose(code, { keepDraft = false } = {}) {
  if (!keepDraft && isDirty() && code !== state.code) {
    const go = await dialog({
      title: 'Discard your changes?',
      message: `“${state.draft.name}” has changes that are not saved.`,
      ok: 'Discard', danger: true,
    });
    if (!go) return;
  }
  const bulge = state.listing.bulges.find((b) => b.code === code);
  if (!bulge) return;
  state.code = code;
  state.saved = clone(bulge);
  if (!keepDraft) {
    state.draft = clone(bulge);
    state.draft.sections.sort((a, b) => a.angle - b.angle);
    state.section = 0;
    state.keypoint = -1;
    state.undo = [];
    state.redo = [];
  }
  renderListing();
  renderEditor();
  refreshReferences();
  await setupPreview();
  onDraftChanged({ record: false });
}

function isDirty() {
  return state.draft !== null && state.saved !== null &&
    JSON.stringify(normalised(state.draft)) !== JSON.stringify(normalised(state.saved));
}

function normalised(definition) {
  const d = clone(definition);
  d.sections.sort((a, b) => a.angle - b.angle);
  return d;
}

// A reply that comes back after the user has chosen another row is for a
// definition no longer on screen: each of these drops it rather than paint it.
const stillChosen = (code) => state.code === code;

async function refreshReferences() {
  if (state.code === null) return;
  const code = state.code;
  let references = [];
  try {
    references = (await api.get(code)).references;
  } catch {
    // Listed as none: the save and delete dialogs ask the server again.
  }
  if (!stillChosen(code)) return;
  state.references = references;
  const el = $('refs');
  if (state.references.length === 0) {
    el.innerHTML = '<h4>Used by</h4><p class="hint">No scene in wire/ references this code.</p>';
  } else {
    el.innerHTML = '<h4>Used by</h4><ul></ul>';
    el.querySelector('ul').replaceChildren(...state.references.map((r) => {
      const li = document.createElement('li');
      li.textContent = describeRef(r);
      return li;
    }));
  }
}

// ---------------------------------------------------------------------------
// Lister actions

const nameProblem = (name) => (name.trim() === '' ? 'A name needs at least one character.' : null);

// The words of `bulge add` and `bulge rename` for a name another bulge has.
const nameWarning = (exceptCode) => (name) => {
  const others = (state.listing ? state.listing.bulges : []).filter((b) => b.name === name && b.code !== exceptCode);
  return others.map((b) => `Another bulge is also named “${name}” (code ${b.code}).`).join(' ') || null;
};

// What the server warned about while making the edit (the same as the command line's).
const warningsOf = (reply) => (reply && Array.isArray(reply.warnings) && reply.warnings.length
  ? ` Warning: ${reply.warnings.join('; ')}.` : '');

async function createDefinition() {
  const name = await dialog({ title: 'New definition', message: 'Name of the new bulge:', input: 'New Bulge',
    ok: 'Create', validate: nameProblem, warn: nameWarning(null) });
  if (name === null) return;
  const definition = { name, sections: [{ angle: 0, keypoints: [[0, 0, 0], [0.5, 0.5, 0.05], [1, 1, 0]] }] };
  await createFrom(definition, 'Created');
}

async function createFrom(definition, verb) {
  try {
    const made = await api.create(definition, state.version);
    state.version = made.version;
    await loadListing();
    const warned = warningsOf(made);
    banner(`${verb} “${made.definition.name}” with code ${made.definition.code}.${warned}`, warned ? 'warn' : 'ok');
    await choose(made.definition.code, { keepDraft: false });
  } catch (e) {
    if (e.status === 409) return staleRefused();
    reportError(e, `Cannot create “${definition.name}”`);
  }
}

async function duplicateDefinition() {
  if (!state.draft) return;
  const name = await dialog({ title: 'Duplicate definition', message: 'Name of the copy:',
    input: `${state.draft.name} copy`, ok: 'Duplicate', validate: nameProblem, warn: nameWarning(null) });
  if (name === null) return;
  const copy = clone(state.draft);
  copy.name = name;
  delete copy.code;
  await createFrom(copy, 'Duplicated as');
}

async function renameDefinition() {
  if (state.code === null) return;
  const name = await dialog({ title: 'Rename definition', message: `New name for code ${state.code}:`,
    input: state.saved.name, ok: 'Rename', validate: nameProblem, warn: nameWarning(state.code) });
  if (name === null) return;
  let confirm = false;
  for (;;) {
    try {
      const done = await api.rename(state.code, name, state.version, confirm);
      state.version = done.version;
      state.draft.name = name;
      await loadListing();
      await choose(state.code, { keepDraft: true });
      const warned = warningsOf(done);
      banner(`Renamed to “${name}”.${warned}`, warned ? 'warn' : 'ok');
      return;
    } catch (e) {
      // As `bulge rename` asks: a referenced definition is renamed only once confirmed.
      if (e.status === 428 && !confirm) {
        const go = await dialog({
          title: 'Rename a referenced definition?',
          message: `Code ${state.code} is used by these joints; they keep the code, and the catalogue names it “${name}”:`,
          items: e.body.references.map(describeRef), ok: 'Rename',
        });
        if (!go) return;
        confirm = true;
        continue;
      }
      if (e.status === 409) return staleRefused();
      reportError(e, 'Cannot rename');
      return;
    }
  }
}

async function recodeDefinition() {
  if (state.code === null) return;
  const from = state.code;
  const answer = await dialog({ title: 'Recode definition', message: `New code for “${state.saved.name}”:`,
    input: String(from), ok: 'Recode',
    validate: (v) => (/^\d+$/.test(v.trim()) ? null : 'A code is a whole number from 0 to 2147483647.') });
  if (answer === null) return;
  const to = Number(answer.trim());
  if (to === from) return;
  let confirm = false;
  for (;;) {
    try {
      const done = await api.recode(from, to, state.version, confirm);
      state.version = done.version;
      state.draft.code = to;
      await loadListing();
      state.code = to;
      await choose(to, { keepDraft: true });
      const scenes = done.scenes_updated.length;
      banner(`Recoded ${from} → ${to}${scenes ? `; ${scenes} joint${scenes > 1 ? 's' : ''} updated in wire/` : ''}.`,
        done.scene_errors.length ? 'error' : 'ok', done.scene_errors.length > 0);
      return;
    } catch (e) {
      if (e.status === 428 && !confirm) {
        const go = await dialog({
          title: 'Recode a referenced definition?',
          message: `Code ${from} is used by these joints. Their scenes will be changed to use code ${to}:`,
          items: e.body.references.map(describeRef), ok: 'Recode and update scenes',
        });
        if (!go) return;
        confirm = true;
        continue;
      }
      if (e.status === 409) return staleRefused();
      reportError(e, 'Cannot recode');
      return;
    }
  }
}

async function deleteDefinition() {
  if (state.code === null) return;
  const code = state.code;
  let references = [];
  try {
    references = (await api.get(code)).references;
  } catch (e) { /* the delete itself will say what is wrong */ }
  const scenes = [...new Set(references.map((r) => r.scene))];
  const go = await dialog({
    title: `Delete “${state.saved.name}” (code ${code})?`,
    message: references.length
      ? `Joints store only the code. These scenes reference code ${code} and will lose their bulge:`
      : 'No scene in wire/ references this code. The definition is removed from the catalogue.',
    items: references.length
      ? scenes.map((s) => `${s}: ${references.filter((r) => r.scene === s).map((r) => r.joint).join(', ')}`)
      : [],
    ok: 'Delete', danger: true,
  });
  if (!go) return;
  try {
    const done = await api.remove(code, state.version, true);
    state.version = done.version;
    state.code = null;
    state.draft = null;
    state.saved = null;
    await loadListing();
    renderEditor();
    banner(`Deleted code ${code}.`, 'ok');
  } catch (e) {
    if (e.status === 409) return staleRefused();
    reportError(e, 'Cannot delete');
  }
}

// ---------------------------------------------------------------------------
// Saving

async function save() {
  if (!state.draft || state.code === null) return;
  if (state.rule) {
    banner(`Cannot save: ${state.rule}`, 'error');
    return;
  }
  const draft = normalised(state.draft);
  let confirm = false;
  for (;;) {
    try {
      const done = await api.update(state.code, draft, state.version, confirm);
      state.version = done.version;
      await loadListing();
      await choose(state.code, { keepDraft: true });
      banner(done.unchanged ? 'Nothing to save.' : `Saved “${draft.name}”.`, 'ok');
      renderEditor();
      return;
    } catch (e) {
      if (e.status === 428 && !confirm) {
        const go = await dialog({
          title: 'Change a referenced definition?',
          message: `Joints store only the code, so this change reaches every scene that uses code ${state.code}:`,
          items: e.body.references.map(describeRef), ok: 'Save for all of them',
        });
        if (!go) return;
        confirm = true;
        continue;
      }
      if (e.status === 409) return staleRefused();
      if (e.status === 422) {
        banner(`Cannot save: ${e.message}`, 'error', true);
        return;
      }
      reportError(e, 'Cannot save');
      return;
    }
  }
}

// The catalogue changed since the page read it. The draft stays as it is:
// reloading brings the new version of everything else, and the rigger saves
// again on top of it (or not).
async function staleRefused() {
  const go = await dialog({
    title: 'The catalogue changed on disk',
    message: 'misc_data/bulge_types was changed since this page loaded it (in another tab, by the command ' +
      'line or by hand). Nothing was written. Reload the catalogue? Your unsaved edit is kept.',
    ok: 'Reload, keep my edit',
  });
  if (!go) {
    banner('Not saved: the catalogue changed on disk. Reload to save your edit on top of the new version.',
      'error', true);
    return;
  }
  await loadListing();
  if (state.code !== null) {
    if (state.listing.bulges.some((b) => b.code === state.code)) {
      await choose(state.code, { keepDraft: true });
    } else {
      // Deleted meanwhile: keep the draft, to be created again.
      state.saved = null;
      renderEditor();
    }
  }
  banner('Reloaded the catalogue; your edit is kept. Save again to apply it.', 'warn', true);
  $('banner').dataset.kind = 'reloaded';
}

// ---------------------------------------------------------------------------
// Editing the draft

function record() {
  state.undo.push({ draft: clone(state.draft), section: state.section, keypoint: state.keypoint });
  if (state.undo.length > 500) state.undo.shift();
  state.redo = [];
}

function restore(from, to) {
  const snapshot = from.pop();
  if (!snapshot) return;
  to.push({ draft: clone(state.draft), section: state.section, keypoint: state.keypoint });
  state.draft = snapshot.draft;
  state.section = Math.min(snapshot.section, state.draft.sections.length - 1);
  state.keypoint = snapshot.keypoint;
  onDraftChanged({ record: false });
}

const undo = () => restore(state.undo, state.redo);
const redo = () => restore(state.redo, state.undo);

function currentSection() {
  return state.draft ? state.draft.sections[state.section] : null;
}

// Called after every change of the draft: redraw, ask the server for the
// rules, the curve and the preview.
function onDraftChanged({ record: shouldRecord = true, before = null } = {}) {
  if (shouldRecord && before) {
    state.undo.push(before);
    state.redo = [];
  }
  renderEditor();
  scheduleCheck();
  scheduleProfile();
  schedulePreview();
}

// Latest-wins scheduling: one request in flight per kind, the newest state
// sent when it returns, so a fast drag never queues up stale work.
function coalesce(task) {
  let running = false;
  let again = false;
  return async function run() {
    if (running) {
      again = true;
      return;
    }
    running = true;
    try {
      await task();
    } finally {
      running = false;
      if (again) {
        again = false;
        run();
      }
    }
  };
}

const scheduleCheck = coalesce(async () => {
  if (!state.draft) return;
  state.checking++;
  try {
    const result = await api.check(normalised(state.draft), state.code);
    state.rule = result.ok ? null : result.error;
    state.sectionRules = result.sections;
  } catch (e) {
    state.rule = e.message;
  } finally {
    state.checking--;
  }
  renderRule();
});

let profilePoints = [];
const scheduleProfile = coalesce(async () => {
  const section = currentSection();
  if (!section) return;
  try {
    const result = await api.profile(section);
    profilePoints = result.points;
  } catch (e) {
    profilePoints = [];
  }
  drawCurve();
});

function renderRule() {
  const el = $('rule-message');
  const dirty = isDirty();
  if (state.rule) {
    el.textContent = `Cannot be saved: ${state.rule}`;
    el.className = 'rule bad';
  } else {
    el.textContent = dirty ? 'Valid — not saved yet.' : 'Valid — saved.';
    el.className = dirty ? 'rule pending' : 'rule ok';
  }
  $('btn-save').disabled = !state.draft || state.rule !== null || !dirty;
  $('btn-revert').disabled = !dirty;
  $('btn-undo').disabled = state.undo.length === 0;
  $('btn-redo').disabled = state.redo.length === 0;
  document.title = `${dirty ? '● ' : ''}Bulge Definitions — bulgekit`;
}

function renderEditor() {
  const has = state.draft !== null;
  $('editor-empty').classList.toggle('hidden', has);
  $('editor-body').classList.toggle('hidden', !has);
  if (!has) {
    $('editor-title').textContent = 'Section editor';
    renderRule();
    return;
  }
  const d = state.draft;
  $('editor-title').textContent = `${d.name} · code ${state.code ?? d.code}`;
  const order = d.sections.map((s, i) => i).sort((a, b) => d.sections[a].angle - d.sections[b].angle);
  $('section-list').replaceChildren(...order.map((i) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.dataset.testid = 'section-tab';
    b.dataset.angle = d.sections[i].angle;
    b.setAttribute('role', 'tab');
    b.setAttribute('aria-selected', i === state.section ? 'true' : 'false');
    b.className = `tab${i === state.section ? ' active' : ''}`;
    b.textContent = `${d.sections[i].angle}°`;
    b.title = `${d.sections[i].keypoints.length} keypoints`;
    b.addEventListener('click', () => {
      state.section = i;
      state.keypoint = -1;
      renderEditor();
      scheduleProfile();
    });
    return b;
  }));
  $('btn-remove-section').disabled = d.sections.length <= 1;
  renderTable();
  drawSvg();
  renderRule();
}

// --- sections

function freeAngleProblem(value) {
  if (!/^\d+$/.test(String(value).trim())) return 'An angle is a whole number from 0 to 360.';
  const angle = Number(value);
  if (angle > 360) return 'An angle is a whole number from 0 to 360.';
  const used = state.draft.sections.map((s) => s.angle % 360);
  if (used.includes(angle % 360)) {
    return angle % 360 === 0 ? 'There is already a section at 0° (0 and 360 are the same place).'
      : `There is already a section at ${angle}°.`;
  }
  return null;
}

function addSection() {
  const input = $('section-angle-input');
  const problem = freeAngleProblem(input.value);
  if (problem) {
    banner(problem, 'error');
    return;
  }
  const before = snapshot();
  const angle = Number(input.value);
  const template = currentSection();
  state.draft.sections.push({ angle, keypoints: clone(template ? template.keypoints : [[0, 0, 0], [1, 1, 0]]) });
  state.draft.sections.sort((a, b) => a.angle - b.angle);
  state.section = state.draft.sections.findIndex((s) => s.angle === angle);
  state.keypoint = -1;
  input.value = '';
  onDraftChanged({ before });
}

function removeSection() {
  if (!state.draft || state.draft.sections.length <= 1) return;
  const before = snapshot();
  state.draft.sections.splice(state.section, 1);
  state.section = Math.max(0, state.section - 1);
  state.keypoint = -1;
  onDraftChanged({ before });
}

function snapshot() {
  return { draft: clone(state.draft), section: state.section, keypoint: state.keypoint };
}

// --- the keypoint table

const fmt = (v) => (Math.round(v * 1e6) / 1e6).toString();

function renderTable() {
  const section = currentSection();
  const body = $('kp-table').querySelector('tbody');
  if (!section) {
    body.replaceChildren();
    return;
  }
  const active = document.activeElement;
  const focused = active && active.dataset && active.dataset.field
    ? { row: Number(active.dataset.row), field: active.dataset.field } : null;
  body.replaceChildren(...section.keypoints.map((k, i) => {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'kp-row';
    tr.className = i === state.keypoint ? 'selected' : '';
    const index = document.createElement('td');
    index.textContent = String(i + 1);
    tr.appendChild(index);
    tr.addEventListener('click', () => select(i));
    ['p', 'x', 'y'].forEach((field, f) => {
      const td = document.createElement('td');
      const input = document.createElement('input');
      input.type = 'number';
      input.step = '0.01';
      input.value = fmt(k[f]);
      input.dataset.testid = `kp-input-${field}`;
      input.dataset.row = String(i);
      input.dataset.field = field;
      input.setAttribute('aria-label', `keypoint ${i + 1} ${field}`);
      input.addEventListener('change', () => {
        const value = Number(input.value);
        if (input.value.trim() === '' || !Number.isFinite(value)) {
          input.value = fmt(k[f]);
          return;
        }
        const before = snapshot();
        currentSection().keypoints[i][f] = value;
        state.keypoint = i;
        onDraftChanged({ before });
      });
      td.appendChild(input);
      tr.appendChild(td);
    });
    return tr;
  }));
  if (focused) {
    const again = body.querySelector(`input[data-row="${focused.row}"][data-field="${focused.field}"]`);
    if (again) again.focus();
  }
}

function select(i) {
  state.keypoint = i;
  renderTable();
  drawSvg();
}

// --- the 2-D profile editor

const W = 640;
const H = 340;
const M = { left: 52, right: 20, top: 18, bottom: 38 };
let view = null;       // the plane's visible window, frozen while dragging
let drag = null;

function computeView() {
  const section = currentSection();
  let x0 = -0.05, x1 = 1.05, y0 = 0, y1 = 0.05;
  for (const [p, x, y] of section.keypoints) {
    x0 = Math.min(x0, p - 0.05, x - 0.05);
    x1 = Math.max(x1, p + 0.05, x + 0.05);
    y0 = Math.min(y0, y);
    y1 = Math.max(y1, y);
  }
  const pad = (y1 - y0) * 0.2 || 0.01;
  return { x0, x1, y0: y0 - pad, y1: y1 + pad };
}

const sx = (x) => M.left + ((x - view.x0) / (view.x1 - view.x0)) * (W - M.left - M.right);
const sy = (y) => H - M.bottom - ((y - view.y0) / (view.y1 - view.y0)) * (H - M.top - M.bottom);
const ux = (px) => view.x0 + ((px - M.left) / (W - M.left - M.right)) * (view.x1 - view.x0);
const uy = (py) => view.y0 + ((H - M.bottom - py) / (H - M.top - M.bottom)) * (view.y1 - view.y0);

function el(name, attributes = {}, parent = null) {
  const node = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attributes)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

function niceStep(span) {
  const raw = span / 6;
  const power = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (raw <= m * power) return m * power;
  return 10 * power;
}

function drawSvg() {
  const svg = $('profile-svg');
  const section = currentSection();
  if (!section) return;
  if (!drag) view = computeView();
  svg.replaceChildren();
  const grid = el('g', { class: 'grid' }, svg);
  const xs = niceStep(view.x1 - view.x0);
  for (let v = Math.ceil(view.x0 / xs) * xs; v <= view.x1 + 1e-9; v += xs) {
    el('line', { x1: sx(v), x2: sx(v), y1: M.top, y2: H - M.bottom }, grid);
    const t = el('text', { x: sx(v), y: H - M.bottom + 16, class: 'tick', 'text-anchor': 'middle' }, grid);
    t.textContent = fmt(v);
  }
  const ys = niceStep(view.y1 - view.y0);
  for (let v = Math.ceil(view.y0 / ys) * ys; v <= view.y1 + 1e-12; v += ys) {
    el('line', { x1: M.left, x2: W - M.right, y1: sy(v), y2: sy(v) }, grid);
    const t = el('text', { x: M.left - 6, y: sy(v) + 4, class: 'tick', 'text-anchor': 'end' }, grid);
    t.textContent = fmt(v);
  }
  // The bone, from the upper joint (0) to the lower joint (1).
  el('line', { x1: sx(0), x2: sx(1), y1: sy(0), y2: sy(0), class: 'bone' }, svg);
  for (const [p, label] of [[0, 'upper joint'], [1, 'lower joint']]) {
    el('circle', { cx: sx(p), cy: sy(0), r: 6, class: 'joint' }, svg);
    const t = el('text', { x: sx(p), y: H - 6, class: 'axis-label', 'text-anchor': 'middle' }, svg);
    t.textContent = `${p} ${label}`;
  }
  const axis = el('text', { x: 14, y: M.top + 4, class: 'axis-label' }, svg);
  axis.textContent = 'y';
  el('g', { class: 'curve-layer' }, svg);
  drawCurve();
  const icons = el('g', { class: 'icons' }, svg);
  section.keypoints.forEach(([p, x, y], i) => {
    const selected = i === state.keypoint ? ' selected' : '';
    el('line', { x1: sx(p), y1: sy(0), x2: sx(x), y2: sy(y), class: `link${selected}`, 'data-testid': 'kp-link' }, icons);
    const circle = el('circle', { cx: sx(p), cy: sy(0), r: 7, class: `kp-circle${selected}`,
      'data-testid': 'kp-circle', 'data-index': i }, icons);
    circle.addEventListener('pointerdown', (e) => startDrag(e, i, 'circle'));
    const g = el('g', { class: `kp-x${selected}`, 'data-testid': 'kp-x', 'data-index': i,
      transform: `translate(${sx(x)} ${sy(y)})` }, icons);
    el('rect', { x: -9, y: -9, width: 18, height: 18, class: 'hit' }, g);
    el('line', { x1: -6, y1: -6, x2: 6, y2: 6 }, g);
    el('line', { x1: -6, y1: 6, x2: 6, y2: -6 }, g);
    g.addEventListener('pointerdown', (e) => startDrag(e, i, 'x'));
  });
}

function drawCurve() {
  const layer = $('profile-svg').querySelector('.curve-layer');
  if (!layer || !view) return;
  layer.replaceChildren();
  if (profilePoints.length < 2) return;
  const d = profilePoints.map(([, x, y], i) => `${i ? 'L' : 'M'}${sx(x).toFixed(2)} ${sy(y).toFixed(2)}`).join(' ');
  el('path', { d, class: 'curve', 'data-testid': 'profile-curve' }, layer);
}

function svgPoint(e) {
  const svg = $('profile-svg');
  const pt = svg.createSVGPoint();
  pt.x = e.clientX;
  pt.y = e.clientY;
  const local = pt.matrixTransform(svg.getScreenCTM().inverse());
  return { x: ux(local.x), y: uy(local.y) };
}

function snap(value, step) {
  return Math.round(value / step) * step;
}

function startDrag(e, index, kind) {
  e.preventDefault();
  e.stopPropagation();
  drag = { index, kind, before: snapshot(), moved: false };
  state.keypoint = index;
  $('profile-svg').setPointerCapture(e.pointerId);
  renderTable();
  drawSvg();
}

function onDragMove(e) {
  if (!drag) return;
  const point = svgPoint(e);
  const k = currentSection().keypoints[drag.index];
  const xstep = 0.05;
  const ystep = niceStep(view.y1 - view.y0) / 4;
  if (drag.kind === 'circle') {
    k[0] = e.shiftKey ? snap(point.x, xstep) : Math.round(point.x * 1e4) / 1e4;
  } else {
    k[1] = e.shiftKey ? snap(point.x, xstep) : Math.round(point.x * 1e4) / 1e4;
    k[2] = e.shiftKey ? snap(point.y, ystep) : Math.round(point.y * 1e5) / 1e5;
  }
  drag.moved = true;
  drawSvg();
  renderTable();
  scheduleCheck();
  scheduleProfile();
  schedulePreview();
}

function onDragEnd() {
  if (!drag) return;
  const finished = drag;
  drag = null;
  if (finished.moved) {
    onDraftChanged({ before: finished.before });
  } else {
    drawSvg();
  }
}

function addKeypointAt(e) {
  if (!state.draft) return;
  const point = svgPoint(e);
  const p = Math.min(1, Math.max(0, Math.round(point.x * 1e4) / 1e4));
  const before = snapshot();
  const keypoints = currentSection().keypoints;
  let at = keypoints.findIndex((k) => k[0] > p);
  if (at < 0) at = keypoints.length;
  keypoints.splice(at, 0, [p, Math.round(point.x * 1e4) / 1e4, Math.round(point.y * 1e5) / 1e5]);
  state.keypoint = at;
  onDraftChanged({ before });
}

function deleteSelectedKeypoint() {
  const section = currentSection();
  if (!section || state.keypoint < 0 || state.keypoint >= section.keypoints.length) return;
  const before = snapshot();
  section.keypoints.splice(state.keypoint, 1);
  state.keypoint = Math.min(state.keypoint, section.keypoints.length - 1);
  onDraftChanged({ before });
}

// ---------------------------------------------------------------------------
// The 3-D preview

let preview = null;

async function setupPreview() {
  if (state.code === null) return;
  const code = state.code;
  // No frames are asked for until this code's mesh is known.
  if (state.previewSetup && state.previewSetup.code !== code) state.previewSetup = null;
  try {
    const setup = await api.previewSetup(code);
    if (!stillChosen(code)) return;
    state.previewSetup = setup;
    const slider = $('bend-slider');
    slider.max = String(Math.round(setup.bulge_angle));
    if (Number(slider.value) > setup.bulge_angle) slider.value = String(Math.round(setup.bulge_angle));
    updateBendLabel();
    const joints = setup.joints.map((j) => j.joint).join(', ');
    $('preview-source').textContent = setup.source === 'demo'
      ? 'built-in arm (no scene uses this code)'
      : `${setup.scene} · ${joints}`;
    if (preview) preview.setMesh(setup.indices, setup.vertex_count);
  } catch (e) {
    if (!stillChosen(code)) return;
    state.previewSetup = null;
    $('preview-status').textContent = `No preview: ${e.message}`;
  }
}

function updateBendLabel() {
  $('bend-value').textContent = `${$('bend-slider').value}°`;
}

const schedulePreview = coalesce(async () => {
  if (!state.previewSetup || !state.draft) return;
  const serial = ++state.previewSerial;
  const bend = Number($('bend-slider').value);
  const started = performance.now();
  const setup = state.previewSetup;
  try {
    const { buffer, headers } = await api.preview(state.code, normalised(state.draft), bend);
    // Positions for another mesh: the newer setup schedules its own request.
    if (state.previewSetup !== setup) return;
    const positions = new Float32Array(buffer);
    state.previewPositions = positions;
    if (preview) preview.setPositions(positions);
    let sum = 0;
    for (let i = 0; i < positions.length; i += 7) sum += positions[i] * ((i % 13) + 1);
    const status = $('preview-status');
    status.dataset.serial = String(serial);
    status.dataset.checksum = sum.toFixed(6);
    const timing = headers.get('Server-Timing') || '';
    const server = [...timing.matchAll(/dur=([\d.]+)/g)].reduce((a, m) => a + Number(m[1]), 0);
    status.textContent = `${positions.length / 3} vertices · bend ${bend}° · server ${server.toFixed(1)} ms · ` +
      `round trip ${(performance.now() - started).toFixed(0)} ms`;
  } catch (e) {
    if (state.previewSetup !== setup) return;
    $('preview-status').textContent = `Preview: ${e.message}`;
  }
});

// ---------------------------------------------------------------------------
// Errlog

async function showErrlog() {
  try {
    const { lines } = await api.errlog(200);
    await dialog({ title: 'misc_data/errlog', message: lines.length ? 'The latest records, oldest first:' : 'The errlog is empty.',
      items: lines, ok: 'Close' });
  } catch (e) {
    reportError(e, 'Cannot read the errlog');
  }
}

// ---------------------------------------------------------------------------
// Wiring

function wire() {
  $('lister-search').addEventListener('input', renderListing);
  $('btn-new').addEventListener('click', createDefinition);
  $('btn-duplicate').addEventListener('click', duplicateDefinition);
  $('btn-rename').addEventListener('click', renameDefinition);
  $('btn-recode').addEventListener('click', recodeDefinition);
  $('btn-delete').addEventListener('click', deleteDefinition);
  $('btn-save').addEventListener('click', save);
  $('btn-undo').addEventListener('click', undo);
  $('btn-redo').addEventListener('click', redo);
  $('btn-revert').addEventListener('click', () => {
    if (!state.saved) return;
    const before = snapshot();
    state.draft = clone(state.saved);
    state.draft.sections.sort((a, b) => a.angle - b.angle);
    state.section = Math.min(state.section, state.draft.sections.length - 1);
    state.keypoint = -1;
    onDraftChanged({ before });
  });
  $('btn-add-section').addEventListener('click', addSection);
  $('section-angle-input').addEventListener('keydown', (e) => {
    if (e.key === 'Enter') addSection();
  });
  $('btn-remove-section').addEventListener('click', removeSection);
  $('btn-errlog').addEventListener('click', showErrlog);
  const svg = $('profile-svg');
  svg.addEventListener('pointermove', onDragMove);
  svg.addEventListener('pointerup', onDragEnd);
  svg.addEventListener('pointercancel', onDragEnd);
  svg.addEventListener('dblclick', addKeypointAt);
  $('bend-slider').addEventListener('input', () => {
    updateBendLabel();
    schedulePreview();
  });
  document.addEventListener('keydown', (e) => {
    if ($('dialog').open) return;
    const typing = e.target instanceof HTMLInputElement;
    const mod = e.ctrlKey || e.metaKey;
    if (mod && e.key.toLowerCase() === 'z' && !typing) {
      e.preventDefault();
      if (e.shiftKey) redo();
      else undo();
    } else if (mod && e.key.toLowerCase() === 'y' && !typing) {
      e.preventDefault();
      redo();
    } else if (mod && e.key.toLowerCase() === 's') {
      e.preventDefault();
      save();
    } else if ((e.key === 'Delete' || e.key === 'Backspace') && !typing) {
      e.preventDefault();
      deleteSelectedKeypoint();
    }
  });
  window.addEventListener('beforeunload', (e) => {
    if (isDirty()) e.preventDefault();
  });
}

async function main() {
  wire();
  // three.js is loaded on its own, so that the Lister and the editor work even
  // where it cannot be (no WebGL, or a build that did not embed it).
  try {
    const { Preview } = await import('./preview.js');
    preview = new Preview($('preview-view'));
  } catch (e) {
    preview = null;
    const note = document.createElement('div');
    note.className = 'no-webgl';
    note.textContent = `The 3-D view is not available (${e.message}); the preview is still computed.`;
    $('preview-view').appendChild(note);
  }
  renderEditor();
  if (!api.hasToken()) {
    banner('This page needs the URL printed by bulge serve (it carries the session token).', 'error', true);
    return;
  }
  try {
    const info = await api.version();
    $('project-path').textContent = `${info.project} · ${info.catalogue}`;
    await loadListing();
    document.body.dataset.ready = 'true';
  } catch (e) {
    reportError(e, 'Cannot load the catalogue');
  }
}

main();
