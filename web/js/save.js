// Saving the draft, and what happens when the catalogue changed on disk.
import { api } from './api.js';
import { state, notify } from './store.js';
import { $, describeRef } from './util.js';
import { banner, dialog, reportError } from './dialogs.js';
import { normalised, forgetStoredDraft } from './draft.js';
import { loadListing, choose } from './lister.js';

export async function save() {
  if (!state.draft || state.code === null) return;
  if (state.rule) {
    banner(`Cannot save: ${state.rule}`, 'error', false, { aboutDraft: true });
    return;
  }
  const draft = normalised(state.draft);
  let confirm = false;
  for (;;) {
    try {
      const done = await api.update(state.code, draft, state.version, confirm);
      state.version = done.version;
      state.restored = null;
      forgetStoredDraft();
      await loadListing();
      await choose(state.code, { keepDraft: true });
      banner(done.unchanged ? 'Nothing to save.' : `Saved “${draft.name}”.`, 'ok');
      notify('draft');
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
        banner(`Cannot save: ${e.message}`, 'error', true, { aboutDraft: true });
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
export async function staleRefused() {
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
  await reloadKeepingDraft();
  banner('Reloaded the catalogue; your edit is kept. Save again to apply it.', 'warn', true);
  $('banner').dataset.kind = 'reloaded';
}

// Reads the catalogue again; the draft stays as it is.
export async function reloadKeepingDraft() {
  await loadListing();
  if (state.code !== null) {
    if (state.listing.bulges.some((b) => b.code === state.code)) {
      await choose(state.code, { keepDraft: true });
    } else {
      // Deleted meanwhile: keep the draft, to be created again.
      state.saved = null;
      notify('draft');
    }
  }
}
