// The ring view: the cross-section around the bone at one p, from every
// section's curve (the server's samples), blended between sections as
// docs/deformer.md ("Around the bone") says, with θ = 0 at the top and 90° to
// the right as `bulge plot` draws it (docs/pictures.md). A click on a
// section's spoke opens that section.
import { state, subscribe } from './store.js';
import { $, svgEl, shown } from './util.js';
import { selectSection } from './draft.js';

const SIZE = 220;
const C = SIZE / 2;
const R0 = 44;      // the skin at rest
const R1 = 76;      // the skin at the largest move of the definition

// The section's out value at p, read off its sampled curve.
function outAt(points, p) {
  if (!points || points.length === 0) return null;
  if (p <= points[0][0]) return points[0][2];
  for (let i = 1; i < points.length; i += 1) {
    const [p1, , y1] = points[i];
    if (p <= p1) {
      const [p0, , y0] = points[i - 1];
      return p1 > p0 ? y0 + ((p - p0) / (p1 - p0)) * (y1 - y0) : y1;
    }
  }
  return points[points.length - 1][2];
}

function aroundTheBone(values, theta) {
  const n = values.length;
  if (n === 1) return values[0].y;
  let low = n - 1;
  for (let i = 0; i < n; i += 1) if (values[i].angle <= theta) low = i;
  const high = (low + 1) % n;
  let gap = values[high].angle - values[low].angle;
  let from = theta - values[low].angle;
  if (gap <= 0) gap += 360;
  if (from < 0) from += 360;
  const t = from / gap;
  const s = t * t * (3 - 2 * t);
  return (1 - s) * values[low].y + s * values[high].y;
}

const polar = (theta, r) => {
  const a = (theta * Math.PI) / 180;
  return [C + r * Math.sin(a), C - r * Math.cos(a)];
};

function draw() {
  const svg = $('ring-svg');
  svg.replaceChildren();
  if (!state.draft) return;
  const p = state.ringP;
  $('ring-p-value').textContent = shown(p);
  const sections = state.draft.sections
    .map((s, index) => ({ angle: s.angle % 360, index, y: outAt(state.profiles[s.angle], p),
      points: state.profiles[s.angle] }))
    .filter((v) => v.y !== null)
    .sort((a, b) => a.angle - b.angle);
  let largest = 0;
  for (const s of sections) for (const [, , y] of s.points) largest = Math.max(largest, Math.abs(y));
  const scale = largest > 0 ? (R1 - R0) / largest : 0;
  svgEl('circle', { cx: C, cy: C, r: R0, class: 'ring-rest' }, svg);
  svgEl('circle', { cx: C, cy: C, r: 4, class: 'ring-bone' }, svg);
  if (sections.length) {
    const d = [];
    for (let theta = 0; theta < 360; theta += 3) {
      const [x, y] = polar(theta, R0 + aroundTheBone(sections, theta) * scale);
      d.push(`${d.length ? 'L' : 'M'}${x.toFixed(1)} ${y.toFixed(1)}`);
    }
    svgEl('path', { d: `${d.join(' ')} Z`, class: 'ring-shape', 'data-testid': 'ring-shape' }, svg);
  }
  for (const s of sections) {
    const current = s.index === state.section;
    const [ex, ey] = polar(s.angle, R1 + 8);
    const spoke = svgEl('g', { class: `ring-spoke${current ? ' current' : ''}`, 'data-testid': 'ring-spoke',
      'data-angle': s.angle, tabindex: 0, role: 'button',
      'aria-label': `section at ${s.angle}°: out ${shown(s.y)} at p ${shown(p)}${current ? ' (open)' : ''}` }, svg);
    svgEl('line', { x1: C, y1: C, x2: ex, y2: ey }, spoke);
    const [dx, dy] = polar(s.angle, R0 + s.y * scale);
    svgEl('circle', { cx: dx, cy: dy, r: current ? 6 : 5 }, spoke);
    const [lx, ly] = polar(s.angle, R1 + 16);
    svgEl('text', { x: lx, y: ly + 4, 'text-anchor': 'middle' }, spoke).textContent = `${s.angle}°`;
    const open = () => selectSection(s.index);
    spoke.addEventListener('click', open);
    spoke.addEventListener('keydown', (e) => {
      if (e.key === 'Enter' || e.key === ' ') {
        e.preventDefault();
        open();
      }
    });
  }
}

export function wireRing() {
  const slider = $('ring-p');
  slider.addEventListener('input', () => {
    state.ringP = Number(slider.value);
    draw();
  });
  subscribe('profiles', draw);
  subscribe('draft', draw);
  subscribe('selection', () => {
    const section = state.draft && state.draft.sections[state.section];
    const k = section && section.keypoints[state.keypoint];
    if (k && k[0] >= 0 && k[0] <= 1) {
      state.ringP = k[0];
      slider.value = String(k[0]);
    }
    draw();
  });
}
