// The page's only way to the project: the JSON API of `bulge serve`
// (docs/serve.md). Every call carries the session token.

const TOKEN_KEY = 'bulgekit.token';

// The token arrives in the URL printed by `bulge serve`. It is kept for this
// tab only and taken out of the address bar, so that it does not end up in
// bookmarks, history or a screen share.
function sessionToken() {
  const params = new URLSearchParams(location.search);
  const fromUrl = params.get('token');
  if (fromUrl) {
    sessionStorage.setItem(TOKEN_KEY, fromUrl);
    params.delete('token');
    const rest = params.toString();
    history.replaceState(null, '', location.pathname + (rest ? '?' + rest : '') + location.hash);
    return fromUrl;
  }
  return sessionStorage.getItem(TOKEN_KEY) || '';
}

let token = sessionToken();

// Every failed request is told here (status 0: the server is unreachable), so
// the page can say so and reconnect (js/connection.js).
const failureListeners = [];
export const onRequestFailure = (listener) => failureListeners.push(listener);
const failed = (status, path) => { for (const l of failureListeners) l(status, path); };

export class ApiError extends Error {
  constructor(status, body) {
    super((body && body.error) || `HTTP ${status}`);
    this.status = status;
    this.body = body || {};
  }
}

async function request(method, path, body, { binary = false } = {}) {
  const headers = { Authorization: `Bearer ${token}` };
  const init = { method, headers, cache: 'no-store' };
  if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (e) {
    failed(0, path);
    throw new ApiError(0, { error: 'the server is not reachable (is bulge serve still running?)' });
  }
  if (!response.ok) {
    let parsed = null;
    try {
      parsed = await response.json();
    } catch (e) {
      parsed = { error: `HTTP ${response.status}` };
    }
    failed(response.status, path);
    throw new ApiError(response.status, parsed);
  }
  if (binary) {
    return { buffer: await response.arrayBuffer(), headers: response.headers };
  }
  const data = await response.json();
  const version = response.headers.get('X-Bulge-Version');
  if (version && data && typeof data === 'object' && !Array.isArray(data) && !('version' in data)) {
    Object.defineProperty(data, 'version', { value: version, enumerable: false });
  }
  return data;
}

export const api = {
  hasToken: () => token !== '',
  // A new token (the server was restarted): kept for this tab, like the first.
  setToken: (value) => {
    token = value;
    sessionStorage.setItem(TOKEN_KEY, value);
  },
  list: () => request('GET', '/api/bulges'),
  version: () => request('GET', '/api/version'),
  get: (code) => request('GET', `/api/bulges/${code}`),
  create: (definition, version) => request('POST', '/api/bulges', { definition, version }),
  update: (code, definition, version, confirm) =>
    request('PUT', `/api/bulges/${code}`, { definition, version, confirm }),
  rename: (code, name, version, confirm) =>
    request('POST', `/api/bulges/${code}/rename`, { name, version, confirm }),
  recode: (code, to, version, confirm) =>
    request('POST', `/api/bulges/${code}/recode`, { code: to, version, confirm }),
  remove: (code, version, confirm) => request('DELETE', `/api/bulges/${code}`, { version, confirm }),
  refs: (code) => request('GET', code === undefined ? '/api/refs' : `/api/refs?code=${code}`),
  scenes: () => request('GET', '/api/scenes'),
  errlog: (tail) => request('GET', tail ? `/api/errlog?tail=${tail}` : '/api/errlog'),
  check: (definition, originalCode) =>
    request('POST', '/api/check', { definition, original_code: originalCode }),
  profile: (section, samples = 96) => request('POST', '/api/profile', { section, samples }),
  previewSetup: (code) => request('GET', `/api/preview/setup?code=${code}`),
  preview: (code, definition, bend) =>
    request('POST', '/api/preview', { code, definition, bend, format: 'f32' }, { binary: true }),
};
