// The Preview panel: asks the server for the deformed positions of the
// draft (POST /api/preview) and hands them to the 3-D view, tinted by how far
// the bulges move each vertex, on the scale of `bulge render --compare`
// (docs/pictures.md): 0 is the clay colour, the largest move red.
import { api } from './api.js';
import { state, notify, subscribe } from './store.js';
import { $, coalesce, shown } from './util.js';
import { normalised } from './draft.js';

let view = null;  // the three.js view (js/preview3d.js), once it has loaded

export function attachView(v) {
  view = v;
  if (state.previewSetup) {
    view.setMesh(state.previewSetup);
    if (state.previewPositions) view.setPositions(state.previewPositions, lastDisplacement);
  }
}

// The same ramp as src/render.cpp's rampColour (sRGB, 0..1).
export const RAMP = [
  [0.0, [0.80, 0.77, 0.74]],
  [0.25, [0.98, 0.86, 0.42]],
  [0.6, [0.96, 0.55, 0.16]],
  [1.0, [0.82, 0.13, 0.12]],
];

export function rampColour(t) {
  t = Math.min(1, Math.max(0, t));
  for (let i = 1; i < RAMP.length; i += 1) {
    if (t <= RAMP[i][0]) {
      const f = (t - RAMP[i - 1][0]) / (RAMP[i][0] - RAMP[i - 1][0]);
      return RAMP[i - 1][1].map((c, k) => c + f * (RAMP[i][1][k] - c));
    }
  }
  return RAMP[RAMP.length - 1][1];
}

let lastDisplacement = null;

async function setupPreview() {
  if (state.code === null) {
    state.previewSetup = null;
    notify('preview');
    return;
  }
  const code = state.code;
  // No frames are asked for until this code's mesh is known.
  if (state.previewSetup && state.previewSetup.code !== code) state.previewSetup = null;
  try {
    const setup = await api.previewSetup(code);
    if (state.code !== code) return;
    state.previewSetup = setup;
    skinnedCache.clear();
    const slider = $('bend-slider');
    // The server bends up to 180°: past bulge_angle the bulge stays full, and
    // riggers over-bend to see that.
    slider.max = '180';
    const mark = $('bend-mark');
    mark.style.left = `${(setup.bulge_angle / 180) * 100}%`;
    mark.title = `bulge_angle ${shown(setup.bulge_angle)}°`;
    $('bend-mark-label').textContent = `bulge_angle ${shown(setup.bulge_angle)}°`;
    updateBendLabel();
    const joints = setup.joints.map((j) => j.joint).join(', ');
    $('preview-source').textContent = setup.source === 'demo'
      ? 'built-in arm (no scene uses this code)'
      : `${setup.scene} · ${joints}`;
    if (view) view.setMesh(setup);
    notify('preview');
    schedulePreview();
  } catch (e) {
    if (state.code !== code) return;
    state.previewSetup = null;
    $('preview-status').textContent = `No preview: ${e.message}`;
  }
}

function updateBendLabel() {
  const slider = $('bend-slider');
  const value = Number(slider.value);
  const past = state.previewSetup && value > state.previewSetup.bulge_angle;
  $('bend-value').textContent = `${value}°`;
  slider.setAttribute('aria-valuetext', `${value} degrees${past ? ', past bulge_angle' : ''}`);
}

// The skinned-only positions at a bend (every bulge flat), for the tint.
const skinnedCache = new Map();
async function skinnedAt(bend) {
  if (skinnedCache.has(bend)) return skinnedCache.get(bend);
  const flat = { name: 'flat', code: state.code, sections: [{ angle: 0, keypoints: [[0, 0, 0], [1, 1, 0]] }] };
  const { buffer } = await api.preview(state.code, flat, bend);
  const positions = new Float32Array(buffer);
  if (skinnedCache.size > 64) skinnedCache.clear();
  skinnedCache.set(bend, positions);
  return positions;
}

function displacement(bulged, skinned) {
  const n = bulged.length / 3;
  const magnitudes = new Float32Array(n);
  let largest = 0;
  for (let i = 0; i < n; i += 1) {
    const dx = bulged[3 * i] - skinned[3 * i];
    const dy = bulged[3 * i + 1] - skinned[3 * i + 1];
    const dz = bulged[3 * i + 2] - skinned[3 * i + 2];
    magnitudes[i] = Math.hypot(dx, dy, dz);
    largest = Math.max(largest, magnitudes[i]);
  }
  return { magnitudes, largest };
}

function showLegend(largest) {
  const legend = $('preview-legend');
  legend.classList.toggle('hidden', !(largest > 0));
  // glTF scenes are in metres; the legend says millimetres, as `bulge render` does.
  $('legend-largest').textContent = `${shown(largest * 1000)} mm`;
}

export const schedulePreview = coalesce(async () => {
  // The verdict on the newest draft comes first: it says which draft to show.
  if (!state.previewSetup || !state.draft || state.checking > 0) return;
  const definition = state.rule ? state.lastValid : normalised(state.draft);
  $('preview-view').classList.toggle('stale', Boolean(state.rule));
  $('preview-invalid').classList.toggle('hidden', !state.rule);
  if (!definition) return;
  const serial = ++state.previewSerial;
  const bend = Number($('bend-slider').value);
  const started = performance.now();
  const setup = state.previewSetup;
  try {
    const [{ buffer, headers }, skinned] = await Promise.all([
      api.preview(state.code, definition, bend), skinnedAt(bend)]);
    // Positions for another mesh: the newer setup schedules its own request.
    if (state.previewSetup !== setup) return;
    const positions = new Float32Array(buffer);
    state.previewPositions = positions;
    lastDisplacement = skinned.length === positions.length ? displacement(positions, skinned) : null;
    state.previewLargest = lastDisplacement ? lastDisplacement.largest : null;
    showLegend(state.previewLargest);
    if (view) view.setPositions(positions, lastDisplacement);
    let sum = 0;
    for (let i = 0; i < positions.length; i += 7) sum += positions[i] * ((i % 13) + 1);
    const status = $('preview-status');
    status.dataset.serial = String(serial);
    status.dataset.checksum = sum.toFixed(6);
    const timing = headers.get('Server-Timing') || '';
    const server = [...timing.matchAll(/dur=([\d.]+)/g)].reduce((a, m) => a + Number(m[1]), 0);
    status.textContent = `${positions.length / 3} vertices · bend ${bend}° · server ${server.toFixed(1)} ms · ` +
      `round trip ${(performance.now() - started).toFixed(0)} ms`;
  } catch (e) {
    if (state.previewSetup !== setup) return;
    $('preview-status').textContent = `Preview: ${e.message}`;
  }
});

export function wirePreviewPanel() {
  subscribe('chosen', setupPreview);
  $('bend-slider').addEventListener('input', () => {
    updateBendLabel();
    schedulePreview();
  });
  $('btn-frame-3d').addEventListener('click', () => view && view.frame());
  $('btn-reset-3d').addEventListener('click', () => view && view.reset());
  const bar = $('legend-bar');
  bar.style.background = `linear-gradient(to right, ${RAMP.map(([at, c]) =>
    `rgb(${c.map((v) => Math.round(v * 255)).join(' ')}) ${at * 100}%`).join(', ')})`;
  updateBendLabel();
}
