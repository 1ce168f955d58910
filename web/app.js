// The Bulge Definitions Lister and Section editor (docs/serve.md): the entry
// point, which puts the parts of the page together. Each part is a module
// under js/ that reads the one store (js/store.js) and redraws when a topic
// it shows is notified.
//
// Everything that knows the format or the math is asked of the server: the
// rules (POST /api/check), the profile curves (POST /api/profile), the
// deformed preview (POST /api/preview), and every save. The page only draws
// and collects gestures.
import { api } from './js/api.js';
import { state, notify, subscribe } from './js/store.js';
import { $ } from './js/util.js';
import { banner, dialog, reportError } from './js/dialogs.js';
import { changed, forgetStoredDraft, isDirty, redo, snapshot, storeDraft, storedDraft,
  takeDraftFromAddress, undo } from './js/draft.js';
import { choose, loadListing, wireLister } from './js/lister.js';
import { reloadKeepingDraft, save } from './js/save.js';
import { wireSections } from './js/sections.js';
import { wireTable } from './js/table.js';
import { cancelDrag, deleteSelectedKeypoint, fitView, wireProfile } from './js/profile.js';
import { wireRing } from './js/ring.js';
import { attachView, wirePreviewPanel } from './js/preview_panel.js';
import { scheduleCheck, scheduleProfiles, wireRefresh } from './js/refresh.js';
import { wireConnection } from './js/connection.js';
import { clone } from './js/util.js';

function revert() {
  if (!state.saved) return;
  const before = snapshot();
  state.draft = clone(state.saved);
  state.draft.sections.sort((a, b) => a.angle - b.angle);
  state.section = Math.min(state.section, state.draft.sections.length - 1);
  state.keypoint = -1;
  changed({ before });
}

async function showErrlog() {
  try {
    const { lines } = await api.errlog(200);
    await dialog({ title: 'misc_data/errlog', message: lines.length ? 'The latest records, oldest first:' : 'The errlog is empty.',
      items: lines, ok: 'Close', cancel: false });
  } catch (e) {
    reportError(e, 'Cannot read the errlog');
  }
}

function wireKeys() {
  document.addEventListener('keydown', (e) => {
    if ($('dialog').open) return;
    const typing = e.target instanceof HTMLInputElement || e.target instanceof HTMLTextAreaElement;
    const mod = e.ctrlKey || e.metaKey;
    const key = e.key.toLowerCase();
    if (e.key === 'Escape' && cancelDrag()) {
      e.preventDefault();
    } else if (mod && key === 'z' && !typing) {
      e.preventDefault();
      if (e.shiftKey) redo();
      else undo();
    } else if (mod && key === 'y' && !typing) {
      e.preventDefault();
      redo();
    } else if (mod && key === 's') {
      e.preventDefault();
      if (typing) e.target.dispatchEvent(new Event('change'));
      save();
    } else if ((e.key === 'Delete' || e.key === 'Backspace') && !typing) {
      e.preventDefault();
      deleteSelectedKeypoint();
    } else if (key === 'f' && !mod && !typing && !e.target.closest('.preview-view')) {
      e.preventDefault();
      fitView();
    }
  });
}

// A draft left in the browser (a reload, a closed tab, a restarted server)
// comes back on top of the catalogue, with an offer to discard it.
async function restoreFromBrowser(carried) {
  const stored = storedDraft(carried);
  if (!stored || !stored.draft) return;
  const code = stored.code;
  const onDisk = state.listing.bulges.find((b) => b.code === code);
  if (!onDisk) {
    forgetStoredDraft();
    return;
  }
  await choose(code);
  state.draft = stored.draft;
  state.section = Math.min(stored.section || 0, state.draft.sections.length - 1);
  state.keypoint = -1;
  if (!isDirty()) {
    forgetStoredDraft();
    notify('draft');
    return;
  }
  state.restored = { time: stored.time };
  notify('draft', 'restored');
}

function renderRestored() {
  const bar = $('restore-bar');
  bar.classList.toggle('hidden', !state.restored);
  if (!state.restored) return;
  const when = new Date(state.restored.time);
  $('restore-text').textContent = `Restored your unsaved edit of “${state.draft.name}” from ` +
    `${when.toLocaleString()} (kept in this browser).`;
}

function wire() {
  wireLister();
  wireSections();
  wireTable();
  wireProfile();
  wireRing();
  wirePreviewPanel();
  wireRefresh();
  $('btn-save').addEventListener('click', save);
  $('btn-undo').addEventListener('click', undo);
  $('btn-redo').addEventListener('click', redo);
  $('btn-revert').addEventListener('click', revert);
  $('btn-errlog').addEventListener('click', showErrlog);
  $('banner-close').addEventListener('click', () => $('banner').classList.add('hidden'));
  $('btn-keep-restored').addEventListener('click', () => {
    state.restored = null;
    notify('restored');
  });
  $('btn-discard-restored').addEventListener('click', () => {
    state.restored = null;
    forgetStoredDraft();
    revert();
    state.undo = [];
    state.redo = [];
    notify('restored', 'draft');
  });
  subscribe('draft', storeDraft);
  subscribe('restored', renderRestored);
  subscribe('draft', renderRestored);
  wireKeys();
  wireConnection(async () => {
    await reloadKeepingDraft();
    scheduleCheck();
    scheduleProfiles();
  });
  window.addEventListener('beforeunload', (e) => {
    // The draft is in the browser's storage as well; the question is still fair.
    if (isDirty() && !state.restored) e.preventDefault();
  });
}

// three.js loads on its own, after the Lister asked for the catalogue, so
// that the Lister and the editor work while it loads or where it cannot
// (no WebGL, or a build that did not embed it).
async function loadView() {
  const container = $('preview-view');
  container.dataset.loading = 'true';
  try {
    const { Preview } = await import('./js/preview3d.js');
    attachView(new Preview(container));
  } catch (e) {
    const note = document.createElement('div');
    note.className = 'no-webgl';
    note.textContent = `The 3-D view is not available (${e.message}); the preview is still computed.`;
    container.appendChild(note);
  } finally {
    delete container.dataset.loading;
  }
}

async function main() {
  const carried = takeDraftFromAddress();
  wire();
  if (!api.hasToken()) {
    banner('This page needs the URL printed by bulge serve (it carries the session token).', 'error', true);
    loadView();
    return;
  }
  const catalogue = (async () => {
    try {
      const info = await api.version();
      state.project = info.project;
      $('project-path').textContent = `${info.project} · ${info.catalogue}`;
      await loadListing();
      await restoreFromBrowser(carried);
      document.body.dataset.ready = 'true';
    } catch (e) {
      reportError(e, 'Cannot load the catalogue');
    }
  })();
  loadView();
  await catalogue;
}

main();
