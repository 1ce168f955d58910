// The draft: a copy of the chosen definition being edited, its undo and redo,
// and its copy in the browser's storage, so that a reload, a crash of the tab
// or a restarted server (a new token) loses nothing (docs/serve.md).
import { state, notify } from './store.js';
import { clone } from './util.js';

export function normalised(definition) {
  const d = clone(definition);
  d.sections.sort((a, b) => a.angle - b.angle);
  return d;
}

export function isDirty() {
  return state.draft !== null && (state.saved === null ||
    JSON.stringify(normalised(state.draft)) !== JSON.stringify(normalised(state.saved)));
}

export function currentSection() {
  return state.draft ? state.draft.sections[state.section] || null : null;
}

export function snapshot() {
  return { draft: clone(state.draft), section: state.section, keypoint: state.keypoint };
}

// Starts editing `bulge` afresh (no undo history).
export function startDraft(bulge) {
  state.draft = clone(bulge);
  state.draft.sections.sort((a, b) => a.angle - b.angle);
  state.section = 0;
  state.keypoint = -1;
  state.undo = [];
  state.redo = [];
  state.lastValid = null;
}

// After every change of the draft: `before` (a snapshot) goes on the undo stack.
export function changed({ before = null } = {}) {
  if (before) {
    state.undo.push(before);
    if (state.undo.length > 500) state.undo.shift();
    state.redo = [];
  }
  notify('draft');
}

function restore(from, to) {
  const taken = from.pop();
  if (!taken) return;
  to.push(snapshot());
  state.draft = taken.draft;
  state.section = Math.min(taken.section, state.draft.sections.length - 1);
  state.keypoint = taken.keypoint;
  notify('draft');
}

export const undo = () => restore(state.undo, state.redo);
export const redo = () => restore(state.redo, state.undo);

export function selectKeypoint(i) {
  state.keypoint = i;
  notify('selection');
}

export function selectSection(i) {
  state.section = i;
  state.keypoint = -1;
  notify('selection');
}

// ---------------------------------------------------------------------------
// The copy in the browser. One per project: the draft, the definition it
// started from, and when. Stored on every change, dropped once saved.

const storageKey = () => `bulgekit.draft:${state.project}`;
const HASH_KEY = '#draft=';

export function storeDraft() {
  if (!state.project) return;
  try {
    if (isDirty()) {
      localStorage.setItem(storageKey(), JSON.stringify({
        code: state.code, saved: state.saved, draft: state.draft, section: state.section, time: Date.now(),
      }));
    } else if (!state.restored) {
      localStorage.removeItem(storageKey());
    }
  } catch {
    // Storage full or refused (private window): the draft is still on screen.
  }
}

export function forgetStoredDraft() {
  try {
    localStorage.removeItem(storageKey());
  } catch { /* nothing stored */ }
}

// A draft handed over in the address (a restarted server on another port is
// another origin, with its own storage): moved into this origin's storage.
export function takeDraftFromAddress() {
  if (!location.hash.startsWith(HASH_KEY)) return null;
  let carried = null;
  try {
    carried = JSON.parse(decodeURIComponent(location.hash.slice(HASH_KEY.length)));
  } catch { /* not ours */ }
  history.replaceState(null, '', location.pathname + location.search);
  return carried;
}

export function addressWithDraft(url) {
  const stored = { code: state.code, saved: state.saved, draft: state.draft, section: state.section, time: Date.now() };
  return `${url.split('#')[0]}${HASH_KEY}${encodeURIComponent(JSON.stringify(stored))}`;
}

export function storedDraft(carried) {
  if (carried) {
    try {
      localStorage.setItem(storageKey(), JSON.stringify(carried));
    } catch { /* kept in memory below */ }
    return carried;
  }
  try {
    const text = localStorage.getItem(storageKey());
    return text ? JSON.parse(text) : null;
  } catch {
    return null;
  }
}
