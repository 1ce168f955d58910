// The 2-D profile editor of the section on screen: circles on the bone at p,
// X icons at (x, y), the server's curve through them, and the other sections
// as ghost curves. The view is the rigger's: it is fitted when a section is
// opened or F is pressed, follows the wheel (zoom) and the middle button
// (pan), grows while a drag runs past its edge, and never jumps on release.
import { state, subscribe } from './store.js';
import { $, niceStep, svgEl, tickText, shown } from './util.js';
import { changed, currentSection, selectKeypoint, snapshot } from './draft.js';
import { badKeypoints } from './refresh.js';

let W = 640;
let H = 340;
const M = { left: 56, right: 16, top: 16, bottom: 44 };
let view = null;       // the plane's visible window {x0, x1, y0, y1}
let drag = null;       // {index, kind, before, moved} while a handle is dragged
let pan = null;        // {x, y, view} while the view is panned
let focusedHandle = null;  // {index, kind} of the handle that has focus
let fittedWithCurves = false;

export function fitView() {
  const section = currentSection();
  if (!section) return;
  let x0 = -0.05, x1 = 1.05, y0 = 0, y1 = 0.05;
  const points = [...section.keypoints.map(([p, x, y]) => [p, x, y])];
  for (const [p, x, y] of points) {
    x0 = Math.min(x0, p - 0.05, x - 0.05);
    x1 = Math.max(x1, p + 0.05, x + 0.05);
    y0 = Math.min(y0, y);
    y1 = Math.max(y1, y);
  }
  // Every section's curve, so that the ghosts are in view too.
  for (const other of state.draft.sections) {
    for (const [, x, y] of state.profiles[other.angle] || []) {
      x0 = Math.min(x0, x - 0.05);
      x1 = Math.max(x1, x + 0.05);
      y0 = Math.min(y0, y);
      y1 = Math.max(y1, y);
    }
  }
  const pad = (y1 - y0) * 0.2 || 0.01;
  view = { x0, x1, y0: y0 - pad, y1: y1 + pad };
  // Fitted before the curves came in: fitted again once, when they have.
  fittedWithCurves = state.draft.sections.every((s) => state.profiles[s.angle]);
  draw();
}

const sx = (x) => M.left + ((x - view.x0) / (view.x1 - view.x0)) * (W - M.left - M.right);
const sy = (y) => H - M.bottom - ((y - view.y0) / (view.y1 - view.y0)) * (H - M.top - M.bottom);
const ux = (px) => view.x0 + ((px - M.left) / (W - M.left - M.right)) * (view.x1 - view.x0);
const uy = (py) => view.y0 + ((H - M.bottom - py) / (H - M.top - M.bottom)) * (view.y1 - view.y0);

// Grows the view so that (x, y) lies inside it with a margin.
function include(x, y) {
  const mx = (view.x1 - view.x0) * 0.04;
  const my = (view.y1 - view.y0) * 0.06;
  if (x < view.x0 + mx) view.x0 = x - mx;
  if (x > view.x1 - mx) view.x1 = x + mx;
  if (y < view.y0 + my) view.y0 = y - my;
  if (y > view.y1 - my) view.y1 = y + my;
}

function pathOf(points) {
  return points.map(([, x, y], i) => `${i ? 'L' : 'M'}${sx(x).toFixed(2)} ${sy(y).toFixed(2)}`).join(' ');
}

export function draw() {
  const svg = $('profile-svg');
  const section = currentSection();
  if (!section) return;
  if (!view) {
    fitView();
    return;
  }
  const hadFocus = focusedHandle && svg.contains(document.activeElement);
  svg.replaceChildren();
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
  const grid = svgEl('g', { class: 'grid' }, svg);
  const xs = niceStep(view.x1 - view.x0, Math.max(3, Math.round(W / 90)));
  for (let v = Math.ceil(view.x0 / xs) * xs; v <= view.x1 + 1e-9; v += xs) {
    svgEl('line', { x1: sx(v), x2: sx(v), y1: M.top, y2: H - M.bottom }, grid);
    svgEl('text', { x: sx(v), y: H - M.bottom + 17, class: 'tick', 'text-anchor': 'middle' }, grid)
      .textContent = tickText(v);
  }
  const ys = niceStep(view.y1 - view.y0, Math.max(3, Math.round(H / 60)));
  for (let v = Math.ceil(view.y0 / ys) * ys; v <= view.y1 + 1e-12; v += ys) {
    svgEl('line', { x1: M.left, x2: W - M.right, y1: sy(v), y2: sy(v) }, grid);
    svgEl('text', { x: M.left - 6, y: sy(v) + 4, class: 'tick', 'text-anchor': 'end' }, grid).textContent = tickText(v);
  }
  // The bone, from the upper joint (0) to the lower joint (1).
  svgEl('line', { x1: sx(0), x2: sx(1), y1: sy(0), y2: sy(0), class: 'bone' }, svg);
  for (const [p, label] of [[0, 'upper joint'], [1, 'lower joint']]) {
    svgEl('circle', { cx: sx(p), cy: sy(0), r: 6, class: 'joint' }, svg);
    svgEl('text', { x: sx(p), y: H - 8, class: 'axis-label', 'text-anchor': 'middle' }, svg).textContent = `${p} ${label}`;
  }
  svgEl('text', { x: 8, y: M.top + 4, class: 'axis-label' }, svg).textContent = 'y';
  svgEl('text', { x: (sx(0) + sx(1)) / 2, y: H - 8, class: 'axis-label', 'text-anchor': 'middle' }, svg).textContent = 'p and x: along the bone →';
  // The other sections, faint, so that the one on screen is seen among them.
  const ghosts = svgEl('g', { class: 'ghosts' }, svg);
  let labelled = 0;
  for (const other of state.draft.sections) {
    if (other === section) continue;
    const points = state.profiles[other.angle];
    if (!points || points.length < 2) continue;
    svgEl('path', { d: pathOf(points), class: 'ghost', 'data-testid': 'ghost-curve', 'data-angle': other.angle }, ghosts);
    // Labels at different places along the curves, so that curves that coincide keep apart labels.
    const [, lx, ly] = points[Math.floor(points.length * (0.55 + 0.12 * (labelled++ % 3)))];
    svgEl('text', { x: sx(lx) + 4, y: sy(ly) - 4, class: 'ghost-label' }, ghosts).textContent = `${other.angle}°`;
  }
  const points = state.profiles[section.angle];
  if (points && points.length >= 2) {
    svgEl('path', { d: pathOf(points), class: 'curve', 'data-testid': 'profile-curve' }, svg);
  }
  const bad = badKeypoints(section);
  const icons = svgEl('g', { class: 'icons' }, svg);
  section.keypoints.forEach(([p, x, y], i) => {
    const flags = `${i === state.keypoint ? ' selected' : ''}${bad.has(i) ? ' invalid' : ''}`;
    svgEl('line', { x1: sx(p), y1: sy(0), x2: sx(x), y2: sy(y), class: `link${flags}`, 'data-testid': 'kp-link' }, icons);
    const circle = svgEl('circle', { cx: sx(p), cy: sy(0), r: 7, class: `kp-circle${flags}`,
      'data-testid': 'kp-circle', 'data-index': i, tabindex: 0, role: 'button',
      'aria-label': `keypoint ${i + 1} on the bone: p ${shown(p)}${bad.has(i) ? ', breaks a rule' : ''}. ` +
        'Arrow keys move it, Shift for larger steps, Delete removes it.' }, icons);
    wireHandle(circle, i, 'circle');
    const g = svgEl('g', { class: `kp-x${flags}`, 'data-testid': 'kp-x', 'data-index': i, tabindex: 0, role: 'button',
      'aria-label': `keypoint ${i + 1} X: x ${shown(x)}, y ${shown(y)}${bad.has(i) ? ', breaks a rule' : ''}. ` +
        'Arrow keys move it, Shift for larger steps, Delete removes it.',
      transform: `translate(${sx(x)} ${sy(y)})` }, icons);
    svgEl('rect', { x: -11, y: -11, width: 22, height: 22, class: 'hit' }, g);
    svgEl('circle', { r: 12, class: 'focus-ring' }, g);
    svgEl('line', { x1: -6, y1: -6, x2: 6, y2: 6 }, g);
    svgEl('line', { x1: -6, y1: 6, x2: 6, y2: -6 }, g);
    wireHandle(g, i, 'x');
  });
  if (hadFocus) {
    const again = svg.querySelector(`[data-testid="kp-${focusedHandle.kind}"][data-index="${focusedHandle.index}"]`);
    if (again) again.focus({ preventScroll: true });
  }
}

function wireHandle(node, index, kind) {
  node.addEventListener('pointerdown', (e) => startDrag(e, index, kind));
  node.addEventListener('focus', () => {
    focusedHandle = { index, kind };
    if (state.keypoint !== index) selectKeypoint(index);
  });
  node.addEventListener('keydown', (e) => nudge(e, index, kind));
}

// Arrow keys move the focused handle: a hundredth of the axis's grid step,
// or a tenth with Shift.
function nudge(e, index, kind) {
  const dirs = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
  const dir = dirs[e.key];
  if (!dir) return;
  e.preventDefault();
  e.stopPropagation();
  fittedWithCurves = true;
  const k = currentSection().keypoints[index];
  const scale = e.shiftKey ? 10 : 1;
  const xstep = 0.01 * scale;
  const ystep = (niceStep(view.y1 - view.y0) / 10) * scale;
  const before = snapshot();
  const round = (v, step) => Math.round(v / step) * step;
  if (kind === 'circle') {
    if (!dir[0]) return;
    k[0] = Number(round(k[0] + dir[0] * xstep, 1e-6).toFixed(6));
  } else {
    k[1] = Number(round(k[1] + dir[0] * xstep, 1e-6).toFixed(6));
    k[2] = Number((k[2] + dir[1] * ystep).toPrecision(12));
    include(k[1], k[2]);
  }
  state.keypoint = index;
  changed({ before });
}

function svgPoint(e) {
  const svg = $('profile-svg');
  const pt = svg.createSVGPoint();
  pt.x = e.clientX;
  pt.y = e.clientY;
  const local = pt.matrixTransform(svg.getScreenCTM().inverse());
  return { px: local.x, py: local.y, x: ux(local.x), y: uy(local.y) };
}

const snap = (value, step) => Math.round(value / step) * step;

function startDrag(e, index, kind) {
  if (e.button !== 0) return;
  e.preventDefault();
  e.stopPropagation();
  drag = { index, kind, before: snapshot(), moved: false };
  fittedWithCurves = true;
  focusedHandle = { index, kind };
  state.keypoint = index;
  $('profile-svg').setPointerCapture(e.pointerId);
  // The handle takes focus (out of any table cell), so Delete and Ctrl+Z act on the plot.
  e.currentTarget.focus({ preventScroll: true });
  selectKeypoint(index);
}

function onPointerMove(e) {
  if (pan) {
    const point = svgPoint(e);
    const dx = ((point.px - pan.px) / (W - M.left - M.right)) * (pan.view.x1 - pan.view.x0);
    const dy = ((point.py - pan.py) / (H - M.top - M.bottom)) * (pan.view.y1 - pan.view.y0);
    view = { x0: pan.view.x0 - dx, x1: pan.view.x1 - dx, y0: pan.view.y0 + dy, y1: pan.view.y1 + dy };
    draw();
    return;
  }
  if (!drag) return;
  const point = svgPoint(e);
  const k = currentSection().keypoints[drag.index];
  const xstep = 0.05;
  const ystep = niceStep(view.y1 - view.y0) / 4;
  if (drag.kind === 'circle') {
    k[0] = e.shiftKey ? snap(point.x, xstep) : Math.round(point.x * 1e4) / 1e4;
    include(k[0], 0);
  } else {
    k[1] = e.shiftKey ? snap(point.x, xstep) : Math.round(point.x * 1e4) / 1e4;
    k[2] = e.shiftKey ? snap(point.y, ystep) : Math.round(point.y * 1e5) / 1e5;
    include(k[1], k[2]);
  }
  drag.moved = true;
  changed();
}

function onPointerUp() {
  if (pan) {
    pan = null;
    return;
  }
  if (!drag) return;
  const finished = drag;
  drag = null;
  if (finished.moved) {
    state.undo.push(finished.before);
    state.redo = [];
    changed();
  }
}

// Escape puts the dragged keypoint back where the drag began.
export function cancelDrag() {
  if (!drag) return false;
  const { before } = drag;
  drag = null;
  state.draft = before.draft;
  state.section = before.section;
  state.keypoint = before.keypoint;
  changed();
  return true;
}

function onPointerDown(e) {
  if (e.button === 1 || (e.button === 0 && e.altKey)) {
    e.preventDefault();
    const point = svgPoint(e);
    pan = { px: point.px, py: point.py, view: { ...view } };
    fittedWithCurves = true;
    $('profile-svg').setPointerCapture(e.pointerId);
  }
}

function onWheel(e) {
  if (!view) return;
  e.preventDefault();
  const point = svgPoint(e);
  fittedWithCurves = true;
  const f = Math.exp(e.deltaY * 0.0015);
  const zx = e.shiftKey ? 1 : f;
  view = {
    x0: point.x + (view.x0 - point.x) * zx, x1: point.x + (view.x1 - point.x) * zx,
    y0: point.y + (view.y0 - point.y) * f, y1: point.y + (view.y1 - point.y) * f,
  };
  draw();
}

function insertKeypoint(at, keypoint) {
  const before = snapshot();
  currentSection().keypoints.splice(at, 0, keypoint);
  state.keypoint = at;
  focusedHandle = { index: at, kind: 'x' };
  changed({ before });
}

function addKeypointAt(e) {
  if (!state.draft || e.target.closest('[role="button"]')) return;
  const point = svgPoint(e);
  const p = Math.min(1, Math.max(0, Math.round(point.x * 1e4) / 1e4));
  const keypoints = currentSection().keypoints;
  let at = keypoints.findIndex((k) => k[0] > p);
  if (at < 0) at = keypoints.length;
  insertKeypoint(at, [p, Math.round(point.x * 1e4) / 1e4, Math.round(point.y * 1e5) / 1e5]);
}

// "Add keypoint": halfway between the selected keypoint and the next one
// (or, with none selected, in the widest gap of p).
function addKeypoint() {
  const section = currentSection();
  if (!section) return;
  const k = section.keypoints;
  if (k.length < 2) {
    insertKeypoint(k.length, k.length ? [1, 1, 0] : [0, 0, 0]);
    return;
  }
  let at = state.keypoint;
  if (at < 0 || at >= k.length - 1) {
    at = 0;
    for (let i = 1; i < k.length - 1; i += 1) if (k[i + 1][0] - k[i][0] > k[at + 1][0] - k[at][0]) at = i;
  }
  const mid = (i) => Number(((k[at][i] + k[at + 1][i]) / 2).toPrecision(10));
  insertKeypoint(at + 1, [mid(0), mid(1), mid(2)]);
  const again = $('profile-svg').querySelector(`[data-testid="kp-x"][data-index="${at + 1}"]`);
  if (again) again.focus({ preventScroll: true });
}

export function deleteSelectedKeypoint() {
  const section = currentSection();
  if (!section || state.keypoint < 0 || state.keypoint >= section.keypoints.length) return;
  const before = snapshot();
  section.keypoints.splice(state.keypoint, 1);
  state.keypoint = Math.min(state.keypoint, section.keypoints.length - 1);
  if (focusedHandle) focusedHandle.index = state.keypoint;
  changed({ before });
}

export const dragging = () => drag !== null;

export function wireProfile() {
  const svg = $('profile-svg');
  svg.addEventListener('pointerdown', onPointerDown);
  svg.addEventListener('pointermove', onPointerMove);
  svg.addEventListener('pointerup', onPointerUp);
  svg.addEventListener('pointercancel', onPointerUp);
  svg.addEventListener('dblclick', addKeypointAt);
  svg.addEventListener('wheel', onWheel, { passive: false });
  svg.addEventListener('auxclick', (e) => e.preventDefault());
  $('btn-add-keypoint').addEventListener('click', addKeypoint);
  $('btn-frame').addEventListener('click', fitView);
  new ResizeObserver(() => {
    const w = Math.round(svg.clientWidth);
    const h = Math.round(svg.clientHeight);
    if (w > 0 && h > 0 && (w !== W || h !== H)) {
      W = w;
      H = h;
      draw();
    }
  }).observe(svg);
  let shownSection = null;
  subscribe('chosen', () => {
    view = null;
    shownSection = null;
  });
  subscribe('draft', () => {
    const key = `${state.code}:${state.section}`;
    if (key !== shownSection) {
      shownSection = key;
      view = null;
    }
    draw();
  });
  subscribe('selection', () => {
    const key = `${state.code}:${state.section}`;
    if (key !== shownSection) {
      shownSection = key;
      view = null;
    }
    draw();
  });
  subscribe('profiles', () => {
    if (!fittedWithCurves && !drag && !pan && state.draft &&
        state.draft.sections.every((s) => state.profiles[s.angle])) fitView();
    else draw();
  });
  subscribe('rule', draw);
}
