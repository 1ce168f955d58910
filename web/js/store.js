// The page's one store: the state every part of the page reads, and a
// subscribe/notify pair so that a part redraws when a topic it shows changes.
//
// Topics: 'listing' (the catalogue), 'draft' (the draft's content or which
// definition is chosen), 'selection' (the section and keypoint), 'rule' (the
// server's verdict on the draft), 'profiles' (curves from the server),
// 'preview' (the 3-D setup and positions), 'connection' (the server's state).

export const state = {
  listing: { bulges: [], diagnostics: [], skipped: [] },
  loaded: false,        // the catalogue has been read at least once
  version: null,
  project: '',          // the project's path, from GET /api/version
  code: null,           // code of the chosen definition on disk
  saved: null,          // the chosen definition as on disk
  draft: null,          // the definition being edited
  section: 0,           // index into draft.sections
  keypoint: -1,         // selected keypoint, or -1
  undo: [],
  redo: [],
  references: [],
  rule: null,           // the first rule the draft breaks, from the server
  rules: [],            // every rule it breaks: [{angle|null, error}]
  lastValid: null,      // the newest draft the server found valid (the preview shows it)
  checking: 0,
  profiles: {},         // angle -> sampled points of that section's curve
  ringP: 0.5,           // where along the bone the ring view cuts
  previewSetup: null,
  previewSerial: 0,
  previewPositions: null,
  restored: null,       // {time} when the draft came back from the browser's storage
  connection: 'up',     // 'up', 'down' (unreachable) or 'token' (the server has a new token)
};

const listeners = new Map();

export function subscribe(topic, listener) {
  if (!listeners.has(topic)) listeners.set(topic, new Set());
  listeners.get(topic).add(listener);
  return () => listeners.get(topic).delete(listener);
}

export function notify(...topics) {
  for (const topic of topics) {
    for (const listener of listeners.get(topic) || []) listener(state);
  }
}

// Exposed for the end-to-end tests and for curious riggers in the console.
window.bulgeEditor = state;
