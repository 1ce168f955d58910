// Messages and dialogs.
import { $ } from './util.js';
import { ApiError } from './api.js';

// A message over the page (it never pushes the layout down). Errors stay
// until dismissed, or (about the draft) until the draft is valid.
let bannerTimer = null;
export function banner(text, kind = 'info', sticky = false, { aboutDraft = false } = {}) {
  const el = $('banner');
  $('banner-text').textContent = text;
  el.className = `banner ${kind}`;
  el.dataset.kind = kind;
  el.dataset.aboutDraft = aboutDraft ? 'true' : 'false';
  clearTimeout(bannerTimer);
  if (!sticky) bannerTimer = setTimeout(() => el.classList.add('hidden'), 6000);
}

// A message about what was wrong with the draft goes once the draft is valid.
export function clearDraftBanner() {
  const el = $('banner');
  if (el.dataset.aboutDraft !== 'true') return;
  clearTimeout(bannerTimer);
  el.classList.add('hidden');
}

export function reportError(e, what) {
  const message = e instanceof ApiError ? e.message : String(e);
  banner(`${what}: ${message}`, 'error', true);
}

// A modal dialog; resolves to the input's value (or true) on OK, null on Cancel.
// `warn(value)` names what is allowed but worth a word (a name already used),
// shown as the value is typed; OK still goes ahead. A dialog without an input
// opens with focus on Cancel, its safe button, so a stray Enter does nothing
// harmful; `cancel: false` shows OK alone (a dialog that only informs).
export function dialog({ title, message, items = [], input = null, ok = 'OK', danger = false, validate = null,
  warn = null, cancel = true }) {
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
  const cancelButton = $('dialog-cancel');
  okButton.textContent = ok;
  okButton.className = danger ? 'danger' : 'primary';
  cancelButton.classList.toggle('hidden', !cancel);
  return new Promise((resolve) => {
    const finish = (value) => {
      okButton.onclick = null;
      field.oninput = null;
      cancelButton.onclick = null;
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
    cancelButton.onclick = () => finish(null);
    el.oncancel = (e) => {
      e.preventDefault();
      finish(null);
    };
    el.showModal();
    if (input !== null) {
      field.focus();
      field.select();
    } else if (cancel) {
      cancelButton.focus();
    } else {
      okButton.focus();
    }
  });
}
