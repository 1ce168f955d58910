// What the server says about the draft, asked after every change: the rules
// (POST /api/check), the curve of every section (POST /api/profile). Each is
// latest-wins, so a fast drag never queues up stale work.
import { api } from './api.js';
import { state, notify, subscribe } from './store.js';
import { clone, coalesce } from './util.js';
import { normalised } from './draft.js';
import { schedulePreview } from './preview_panel.js';
import { clearDraftBanner } from './dialogs.js';

// Which keypoints of a section the server's rule points at: the ones whose p
// leaves [0, 1] or falls below the one before (docs/format.md). Only used to
// mark them; the words of the rule are the server's.
export function badKeypoints(section) {
  const bad = new Set();
  section.keypoints.forEach(([p], i) => {
    if (!(p >= 0 && p <= 1)) bad.add(i);
    if (i > 0 && p < section.keypoints[i - 1][0]) bad.add(i);
  });
  return bad;
}

// The keypoints a curve can be drawn through: those before the first bad one.
function validRun(section) {
  const bad = badKeypoints(section);
  const first = bad.size ? Math.min(...bad) : section.keypoints.length;
  return section.keypoints.slice(0, first);
}

export const scheduleCheck = coalesce(async () => {
  if (!state.draft) return;
  const draft = normalised(state.draft);
  const code = state.code;
  state.checking++;
  try {
    const result = await api.check(draft, state.code);
    if (code !== state.code) return;
    state.rule = result.ok ? null : result.error;
    const rules = [];
    for (const s of result.sections || []) if (s.error) rules.push({ angle: s.angle, error: s.error });
    if (result.error && !rules.some((r) => r.error === result.error)) rules.push({ angle: null, error: result.error });
    state.rules = rules;
    if (result.ok) {
      state.lastValid = draft;
      clearDraftBanner();
    }
  } catch (e) {
    // Unreachable: the verdict stays as it was (js/connection.js says why).
    if (e.status !== 0) {
      state.rule = e.message;
      state.rules = [{ angle: null, error: e.message }];
    }
  } finally {
    state.checking--;
  }
  notify('rule');
  schedulePreview();
});

const profileKey = (keypoints) => JSON.stringify(keypoints);
const asked = new Map();  // angle -> key of the keypoints last drawn

export const scheduleProfiles = coalesce(async () => {
  if (!state.draft) return;
  const sections = state.draft.sections.map((s) => ({ angle: s.angle, keypoints: validRun(s) }));
  const current = state.draft.sections[state.section];
  // The section on screen first, so that a drag's curve follows the hand.
  sections.sort((a, b) => (b.angle === (current && current.angle)) - (a.angle === (current && current.angle)));
  const wanted = new Set(sections.map((s) => String(s.angle)));
  for (const angle of Object.keys(state.profiles)) {
    if (!wanted.has(angle)) {
      delete state.profiles[angle];
      asked.delete(angle);
    }
  }
  for (const section of sections) {
    const key = profileKey(section.keypoints);
    if (asked.get(String(section.angle)) === key) continue;
    if (section.keypoints.length < 2) {
      state.profiles[section.angle] = [];
      asked.set(String(section.angle), key);
      continue;
    }
    try {
      const result = await api.profile(clone(section));
      state.profiles[section.angle] = result.points;
      asked.set(String(section.angle), key);
    } catch {
      // The last curve stays drawn while the server cannot be reached.
      break;
    }
    notify('profiles');
  }
  notify('profiles');
});

export function forgetProfiles() {
  asked.clear();
  state.profiles = {};
}

export function wireRefresh() {
  subscribe('draft', () => {
    scheduleCheck();
    scheduleProfiles();
    schedulePreview();
  });
  subscribe('chosen', forgetProfiles);
}
