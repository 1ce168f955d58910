// The server's state as the page sees it. When it cannot be reached the page
// says so, keeps everything on screen (the draft is also in the browser's
// storage) and tries again every second; when it answers with "wrong session
// token" it was restarted, and the page asks for the new URL it printed.
import { api, onRequestFailure } from './api.js';
import { state, notify, subscribe } from './store.js';
import { $ } from './util.js';
import { addressWithDraft } from './draft.js';

let retry = null;
let onBack = async () => {};

function setConnection(value) {
  if (state.connection === value) return;
  state.connection = value;
  notify('connection');
}

async function probe() {
  retry = null;
  try {
    await api.version();
    setConnection('up');
    await onBack();
  } catch (e) {
    if (e.status === 401) setConnection('token');
    else if (state.connection === 'down') retry = setTimeout(probe, 1000);
  }
}

function render() {
  const bar = $('connection-bar');
  bar.classList.toggle('hidden', state.connection === 'up');
  $('connection-form').classList.toggle('hidden', state.connection !== 'token');
  $('connection-text').textContent = state.connection === 'down'
    ? 'The server is not reachable (was bulge serve stopped?). Trying again every second; your draft is kept in this browser.'
    : 'The server was restarted: it has a new session token. Paste the URL it printed to carry on with your draft.';
  document.body.dataset.connection = state.connection;
}

async function connectTo(text) {
  let url;
  try {
    url = new URL(text.trim());
  } catch {
    $('connection-error').textContent = 'That is not a URL; copy the whole line that starts with http://.';
    return;
  }
  const token = url.searchParams.get('token');
  if (!token) {
    $('connection-error').textContent = 'That URL has no ?token=…; copy the whole line bulge serve printed.';
    return;
  }
  $('connection-error').textContent = '';
  if (url.origin === location.origin) {
    api.setToken(token);
    await probe();
  } else {
    // Another port is another origin, with its own storage: the draft goes along in the address.
    location.assign(addressWithDraft(url.href));
  }
}

export function wireConnection(whenBack) {
  onBack = whenBack;
  onRequestFailure((status) => {
    if (!state.loaded && status !== 0) return;
    if (status === 0) {
      setConnection('down');
      if (!retry) retry = setTimeout(probe, 1000);
    } else if (status === 401 && state.loaded) {
      setConnection('token');
    }
  });
  $('connection-form').addEventListener('submit', (e) => {
    e.preventDefault();
    connectTo($('connection-url').value);
  });
  subscribe('connection', render);
  render();
}
