// The Bulge Definitions Lister: the catalogue's definitions, the search, and
// New, Duplicate, Rename, Recode and Delete.
import { api } from './api.js';
import { state, notify, subscribe } from './store.js';
import { $, clone, describeRef } from './util.js';
import { banner, dialog, reportError } from './dialogs.js';
import { isDirty, startDraft } from './draft.js';
import { staleRefused } from './save.js';

export async function loadListing() {
  const listing = await api.list();
  state.listing = listing;
  state.version = listing.version;
  state.loaded = true;
  notify('listing');
}

function matches(bulge, query) {
  if (!query) return true;
  const q = query.trim().toLowerCase();
  return bulge.name.toLowerCase().includes(q) || String(bulge.code).startsWith(q);
}

function renderListing() {
  const query = $('lister-search').value;
  const all = state.listing.bulges;
  const found = all.filter((b) => matches(b, query));
  const rows = found.map((b) => {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'lister-row';
    tr.dataset.code = b.code;
    tr.tabIndex = 0;
    tr.className = b.code === state.code ? 'selected' : '';
    if (b.code === state.code) tr.setAttribute('aria-current', 'true');
    const angles = b.sections.map((s) => s.angle).sort((x, y) => x - y).join('°, ') + '°';
    tr.innerHTML = '<td class="num"></td><td class="name"><span class="label"></span>' +
      '<span class="unsaved-mark" title="unsaved changes" data-testid="unsaved-mark">●<span class="sr-only"> unsaved changes</span></span></td><td class="angles"></td>';
    tr.children[0].textContent = b.code;
    tr.querySelector('.label').textContent = b.name;
    tr.children[2].textContent = `${b.sections.length} · ${angles}`;
    tr.addEventListener('click', () => choose(b.code));
    tr.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') choose(b.code);
    });
    return tr;
  });
  if (state.loaded && found.length === 0) {
    const tr = document.createElement('tr');
    tr.className = 'no-match';
    tr.dataset.testid = 'lister-empty';
    tr.innerHTML = '<td colspan="3"></td>';
    tr.firstChild.textContent = all.length === 0 ? 'The catalogue holds no definition yet.'
      : `No definition matches “${query.trim()}”.`;
    rows.push(tr);
  }
  $('lister-list').replaceChildren(...rows);
  const count = $('lister-count');
  if (!state.loaded) count.textContent = 'Loading…';
  else if (query.trim()) count.textContent = `${found.length} of ${all.length} definitions`;
  else count.textContent = `${all.length} definitions`;
  $('lister-loading').classList.toggle('hidden', state.loaded);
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
  markUnsaved();
}

// The row being edited carries a mark while its draft differs from the file.
function markUnsaved() {
  const dirty = isDirty();
  for (const tr of $('lister-list').querySelectorAll('[data-testid="lister-row"]')) {
    tr.classList.toggle('unsaved', dirty && Number(tr.dataset.code) === state.code);
  }
}

export async function choose(code, { keepDraft = false } = {}) {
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
  const other = code !== state.code;
  state.code = code;
  state.saved = clone(bulge);
  if (!keepDraft) {
    startDraft(bulge);
    state.restored = null;
  }
  if (other) state.references = [];
  notify('listing', 'chosen', 'draft');
  refreshReferences();
}

// A reply that comes back after the user has chosen another row is for a
// definition no longer on screen: each of these drops it rather than paint it.
export const stillChosen = (code) => state.code === code;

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
    el.innerHTML = '<h3>Used by</h3><p class="hint">No scene in wire/ references this code.</p>';
  } else {
    el.innerHTML = '<h3>Used by</h3><ul></ul>';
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
    state.restored = null;
    await loadListing();
    notify('chosen', 'draft');
    banner(`Deleted code ${code}.`, 'ok');
  } catch (e) {
    if (e.status === 409) return staleRefused();
    reportError(e, 'Cannot delete');
  }
}

export function wireLister() {
  $('lister-search').addEventListener('input', renderListing);
  $('btn-new').addEventListener('click', createDefinition);
  $('btn-duplicate').addEventListener('click', duplicateDefinition);
  $('btn-rename').addEventListener('click', renameDefinition);
  $('btn-recode').addEventListener('click', recodeDefinition);
  $('btn-delete').addEventListener('click', deleteDefinition);
  subscribe('listing', renderListing);
  subscribe('draft', markUnsaved);
  renderListing();
}
