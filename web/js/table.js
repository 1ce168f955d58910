// The keypoint table: exact values for the section on screen. Each field
// holds the full value (shown whole while it has focus) and displays it
// rounded to 5 significant digits otherwise; a field left unchanged changes
// nothing. The table is updated in place, so focus and Tab order survive
// every redraw.
import { state, subscribe } from './store.js';
import { $, shown } from './util.js';
import { changed, currentSection, selectKeypoint, snapshot, undo, redo } from './draft.js';
import { badKeypoints } from './refresh.js';

const FIELDS = ['p', 'x', 'y'];
let builtFor = null;  // {section index, keypoint count} the rows were made for

function valueOf(row, f) {
  const section = currentSection();
  return section && section.keypoints[row] ? section.keypoints[row][f] : NaN;
}

function makeInput(i, field, f) {
  const input = document.createElement('input');
  input.type = 'text';
  input.inputMode = 'decimal';
  input.autocomplete = 'off';
  input.spellcheck = false;
  input.dataset.testid = `kp-input-${field}`;
  input.dataset.row = String(i);
  input.dataset.field = field;
  input.setAttribute('aria-label', `keypoint ${i + 1} ${field}`);
  input.addEventListener('focus', () => {
    const whole = String(valueOf(i, f));
    if (input.value !== whole) {
      input.value = whole;
      input.select();
    }
    input.dataset.committed = whole;
    if (state.keypoint !== i) selectKeypoint(i);
  });
  input.addEventListener('blur', () => {
    input.value = shown(valueOf(i, f));
  });
  input.addEventListener('change', () => {
    const text = input.value.trim();
    const value = Number(text);
    if (text === '' || !Number.isFinite(value)) {
      input.value = String(valueOf(i, f));
      return;
    }
    if (value === valueOf(i, f)) return;
    const before = snapshot();
    currentSection().keypoints[i][f] = value;
    state.keypoint = i;
    input.dataset.committed = String(value);
    changed({ before });
  });
  input.addEventListener('keydown', (e) => {
    const mod = e.ctrlKey || e.metaKey;
    const untouched = input.value === input.dataset.committed;
    // Undo in a field that holds no typing of its own undoes the draft.
    if (mod && e.key.toLowerCase() === 'z' && untouched) {
      e.preventDefault();
      e.stopPropagation();
      if (e.shiftKey) redo();
      else undo();
    } else if (mod && e.key.toLowerCase() === 'y' && untouched) {
      e.preventDefault();
      e.stopPropagation();
      redo();
    } else if (e.key === 'Escape' && !untouched) {
      e.preventDefault();
      input.value = input.dataset.committed;
    } else if (e.key === 'Enter') {
      input.dispatchEvent(new Event('change'));
      input.select();
    }
  });
  return input;
}

function build(section) {
  const body = $('kp-table').querySelector('tbody');
  body.replaceChildren(...section.keypoints.map((k, i) => {
    const tr = document.createElement('tr');
    tr.dataset.testid = 'kp-row';
    const index = document.createElement('th');
    index.scope = 'row';
    index.textContent = String(i + 1);
    tr.appendChild(index);
    tr.addEventListener('click', (e) => {
      if (!(e.target instanceof HTMLInputElement)) selectKeypoint(i);
    });
    FIELDS.forEach((field, f) => {
      const td = document.createElement('td');
      td.appendChild(makeInput(i, field, f));
      tr.appendChild(td);
    });
    return tr;
  }));
  builtFor = { section: state.section, count: section.keypoints.length, code: state.code };
}

function renderTable() {
  const section = currentSection();
  const body = $('kp-table').querySelector('tbody');
  if (!section) {
    body.replaceChildren();
    builtFor = null;
    return;
  }
  if (!builtFor || builtFor.section !== state.section || builtFor.count !== section.keypoints.length ||
      builtFor.code !== state.code) {
    const active = document.activeElement;
    const focused = active && active.dataset && active.dataset.field && body.contains(active)
      ? { row: active.dataset.row, field: active.dataset.field } : null;
    build(section);
    if (focused) {
      const again = body.querySelector(`input[data-row="${focused.row}"][data-field="${focused.field}"]`);
      if (again) again.focus();
    }
  }
  const bad = badKeypoints(section);
  [...body.children].forEach((tr, i) => {
    tr.classList.toggle('selected', i === state.keypoint);
    tr.classList.toggle('invalid', bad.has(i));
    tr.querySelectorAll('input').forEach((input, f) => {
      if (bad.has(i) && f === 0) input.setAttribute('aria-invalid', 'true');
      else input.removeAttribute('aria-invalid');
      const v = section.keypoints[i][f];
      if (input === document.activeElement) {
        // Typing in progress is left alone; a value changed elsewhere (a drag, an undo) shows whole.
        if (input.value === input.dataset.committed && input.value !== String(v)) {
          input.value = String(v);
          input.dataset.committed = input.value;
        }
      } else {
        input.value = shown(v);
      }
    });
  });
}

export function wireTable() {
  subscribe('draft', renderTable);
  subscribe('selection', renderTable);
  subscribe('chosen', () => { builtFor = null; });
  subscribe('rule', renderTable);
}
