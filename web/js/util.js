// Small helpers shared by the parts of the page.

export const $ = (id) => document.querySelector(`[data-testid="${id}"]`);
export const clone = (v) => JSON.parse(JSON.stringify(v));
export const SVG_NS = 'http://www.w3.org/2000/svg';

export function svgEl(name, attributes = {}, parent = null) {
  const node = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attributes)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

// A number as shown: rounded to 5 significant digits, never cut. Fields keep
// the full value; this is only what is displayed (docs/serve.md).
export function shown(v) {
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return '0';
  return String(Number(v.toPrecision(5)));
}

// A grid or tick value: rounded to the step, without float noise.
export const tickText = (v) => String(Math.round(v * 1e9) / 1e9);

export function niceStep(span, count = 6) {
  const raw = span / count;
  const power = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (raw <= m * power) return m * power;
  return 10 * power;
}

// Latest-wins scheduling: one request in flight per kind, the newest state
// sent when it returns, so a fast drag never queues up stale work.
export function coalesce(task) {
  let running = null;
  let again = false;
  return function run() {
    if (running) {
      again = true;
      return running;
    }
    running = (async () => {
      try {
        await task();
      } finally {
        running = null;
        if (again) {
          again = false;
          run();
        }
      }
    })();
    return running;
  };
}

export const describeRef = (r) => `${r.scene} — joint “${r.joint}”`;
