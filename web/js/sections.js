// The Section editor's frame: the title, the section tabs, Add and Remove
// section, the buttons, and the rule box listing every rule the draft breaks.
import { state, subscribe } from './store.js';
import { $, clone } from './util.js';
import { banner } from './dialogs.js';
import { changed, currentSection, isDirty, selectSection, snapshot } from './draft.js';
import { badKeypoints } from './refresh.js';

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
    banner(problem, 'error', false, { aboutDraft: true });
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
  changed({ before });
}

function removeSection() {
  if (!state.draft || state.draft.sections.length <= 1) return;
  const before = snapshot();
  state.draft.sections.splice(state.section, 1);
  state.section = Math.max(0, state.section - 1);
  state.keypoint = -1;
  changed({ before });
}

// A section the server or the keypoint order says is broken.
export function sectionBroken(section) {
  return state.rules.some((r) => r.angle === section.angle) || badKeypoints(section).size > 0;
}

function renderFrame() {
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
  const focusedAngle = document.activeElement && document.activeElement.dataset.testid === 'section-tab'
    ? document.activeElement.dataset.angle : null;
  $('section-list').replaceChildren(...order.map((i) => {
    const b = document.createElement('button');
    const section = d.sections[i];
    b.type = 'button';
    b.dataset.testid = 'section-tab';
    b.dataset.angle = section.angle;
    b.setAttribute('role', 'tab');
    b.setAttribute('aria-selected', i === state.section ? 'true' : 'false');
    b.tabIndex = i === state.section ? 0 : -1;
    const broken = sectionBroken(section);
    b.className = `tab${i === state.section ? ' active' : ''}${broken ? ' invalid' : ''}`;
    if (broken) b.setAttribute('aria-invalid', 'true');
    b.textContent = `${section.angle}°${broken ? ' !' : ''}`;
    b.title = `${section.keypoints.length} keypoints${broken ? '; breaks a rule' : ''}`;
    b.addEventListener('click', () => selectSection(i));
    b.addEventListener('keydown', (e) => {
      const at = order.indexOf(i);
      let next = null;
      if (e.key === 'ArrowRight') next = order[(at + 1) % order.length];
      if (e.key === 'ArrowLeft') next = order[(at - 1 + order.length) % order.length];
      if (next === null) return;
      e.preventDefault();
      selectSection(next);
      const tab = $('section-list').querySelector(`[data-angle="${d.sections[next].angle}"]`);
      if (tab) tab.focus();
    });
    return b;
  }));
  if (focusedAngle !== null) {
    const again = $('section-list').querySelector(`[data-angle="${focusedAngle}"]`);
    if (again) again.focus();
  }
  $('btn-remove-section').disabled = d.sections.length <= 1;
  renderRule();
}

function renderRule() {
  const el = $('rule-message');
  const list = $('rule-list');
  const dirty = isDirty();
  if (state.rule) {
    el.textContent = state.rules.length > 1 ? `Cannot be saved: ${state.rules.length} rules are broken.`
      : `Cannot be saved: ${state.rule}`;
    el.className = 'rule bad';
    list.replaceChildren(...(state.rules.length > 1 ? state.rules : []).map((r) => {
      const li = document.createElement('li');
      li.dataset.testid = 'rule-item';
      li.textContent = r.angle === null ? r.error : `${r.angle}°: ${r.error}`;
      return li;
    }));
  } else {
    el.textContent = dirty ? 'Valid — not saved yet.' : 'Valid — saved.';
    el.className = dirty ? 'rule pending' : 'rule ok';
    list.replaceChildren();
  }
  list.classList.toggle('hidden', list.children.length === 0);
  $('btn-save').disabled = !state.draft || state.rule !== null || !dirty;
  $('btn-revert').disabled = !dirty;
  $('btn-undo').disabled = state.undo.length === 0;
  $('btn-redo').disabled = state.redo.length === 0;
  document.title = `${dirty ? '● ' : ''}Bulge Definitions — bulgekit`;
}

export function wireSections() {
  $('btn-add-section').addEventListener('click', addSection);
  $('section-angle-input').addEventListener('keydown', (e) => {
    if (e.key === 'Enter') addSection();
  });
  $('btn-remove-section').addEventListener('click', removeSection);
  subscribe('draft', renderFrame);
  subscribe('chosen', renderFrame);
  subscribe('selection', renderFrame);
  subscribe('rule', renderFrame);
  renderFrame();
}
