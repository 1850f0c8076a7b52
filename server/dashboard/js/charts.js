// Charts: lines and scatter on uPlot (vendor/uPlot.iife.min.js, a global), a heat map on a
// canvas. Lines differ by dash and marker as well as colour, and every axis carries its
// unit. A chart's container gets data-points: the number of points drawn.
import { h, axisLabel, num } from './format.js';

// Okabe and Ito's palette, told apart by people with colour-vision deficiencies.
const COLOURS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#000000', '#8C6D1F'];
const DASHES = [[], [8, 4], [2, 3], [10, 3, 2, 3], [4, 4], [12, 6], [1, 2], [6, 2, 2, 2]];

function width(element) {
  return Math.max(280, Math.floor(element.getBoundingClientRect().width || 640));
}

// Calls redraw when the element's width changes (not for the first report, which a
// ResizeObserver makes at once: the chart was just drawn at that width).
function onWidthChange(element, redraw) {
  let drawnAt = width(element);
  const observer = new ResizeObserver(() => {
    const now = width(element);
    if (now !== drawnAt) { drawnAt = now; redraw(); }
  });
  observer.observe(element);
  return observer;
}

// Draws into `target` (emptied); answers the uPlot. xs: ascending numbers; series:
// [{label, values (null where missing), points: true for markers only, size}].
// xName/yName are field names whose units label the axes (or give xLabel/yLabel).
// integerX: ticks on whole numbers only (evaluations, counts). A series with `stepped` is
// drawn as a staircase (a best-so-far holds until the next improvement).
// A series may carry `errors`: each point's half width (2u, docs/results.md "The error
// bar"), drawn as a vertical bar with caps over the point.
function drawErrorBars(u, series) {
  const g = u.ctx;
  let bars = 0;
  series.forEach((s, i) => {
    if (!s.errors) return;
    g.save();
    g.strokeStyle = s.colour || COLOURS[i % COLOURS.length];
    g.lineWidth = 1.5 * (window.devicePixelRatio || 1);
    const cap = 4 * (window.devicePixelRatio || 1);
    u.data[0].forEach((xv, k) => {
      const v = s.values[k], e = s.errors[k];
      if (v === null || v === undefined || e === null || e === undefined || !(e > 0)) return;
      const x = u.valToPos(xv, 'x', true);
      const top = u.valToPos(v + e, 'y', true), bottom = u.valToPos(v - e, 'y', true);
      g.beginPath();
      g.moveTo(x, top); g.lineTo(x, bottom);
      g.moveTo(x - cap, top); g.lineTo(x + cap, top);
      g.moveTo(x - cap, bottom); g.lineTo(x + cap, bottom);
      g.stroke();
      bars++;
    });
    g.restore();
  });
  return bars;
}

export function lineChart(target, { xName, yName, xLabel, yLabel, xs, series, height = 300, title, integerX = false }) {
  target.replaceChildren();
  const withErrors = series.some((s) => s.errors);
  const options = {
    title,
    width: width(target),
    height,
    // With error bars the y range holds the bars too, not only the points.
    scales: { x: { time: false }, ...(withErrors ? { y: { range: (u, lo, hi) => errorRange(series, lo, hi) } } : {}) },
    hooks: withErrors ? { draw: [(u) => { target.dataset.errorBars = String(drawErrorBars(u, series)); }] } : {},
    cursor: { focus: { prox: 24 } },
    // Past a dozen lines a legend is a wall of labels: the caption says what they are.
    legend: { show: series.length <= 12, live: true },
    axes: [
      { label: xLabel || axisLabel(xName), labelSize: 24, incrs: integerX ? [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000] : undefined },
      { label: yLabel || axisLabel(yName), labelSize: 24, size: 70 },
    ],
    series: [
      { label: xLabel || axisLabel(xName), value: (u, v) => num(v) },
      ...series.map((s, i) => ({
        label: s.label,
        stroke: s.colour || COLOURS[i % COLOURS.length],
        width: s.points ? 0 : 2,
        dash: s.points ? undefined : DASHES[i % DASHES.length],
        spanGaps: true,
        paths: s.points ? () => null : s.stepped ? uPlot.paths.stepped({ align: 1 }) : undefined,
        value: (u, v) => num(v),
        points: {
          // Markers on every point of a short line; a long trace is drawn as a line.
          show: s.points || xs.length <= 80,
          size: s.size || (s.points ? 8 : 7),
          width: 2,
          // Filled and hollow markers take turns, a second cue beside the colour.
          fill: i % 2 === 0 ? (s.colour || COLOURS[i % COLOURS.length]) : '#fff',
        },
      })),
    ],
  };
  const data = [xs, ...series.map((s) => s.values)];
  const chart = new uPlot(options, data, target);
  let points = 0;
  for (const s of series) for (const v of s.values) if (v !== null && v !== undefined) points++;
  target.dataset.points = String(points);
  target.dataset.series = String(series.length);
  const observer = onWidthChange(target, () => chart.setSize({ width: width(target), height }));
  chart.dispose = () => { observer.disconnect(); chart.destroy(); };
  return chart;
}

// The y range of points and their error bars, with a little room above and below.
function errorRange(series, lo, hi) {
  let min = lo, max = hi;
  for (const s of series) {
    s.values.forEach((v, k) => {
      if (v === null || v === undefined) return;
      const e = s.errors ? s.errors[k] || 0 : 0;
      min = Math.min(min, v - e); max = Math.max(max, v + e);
    });
  }
  const pad = (max - min) * 0.05 || Math.abs(max) * 0.05 || 1;
  return [min - pad, max + pad];
}

// Sizes `canvas` to w x height CSS pixels at the screen's pixel ratio and paints it white;
// answers its 2-D context (in CSS pixels) and the width.
function blankCanvas(canvas, w, height) {
  const ratio = window.devicePixelRatio || 1;
  canvas.width = w * ratio; canvas.height = height * ratio;
  canvas.style.width = `${w}px`; canvas.style.height = `${height}px`;
  const g = canvas.getContext('2d');
  g.scale(ratio, ratio);
  g.fillStyle = '#fff'; g.fillRect(0, 0, w, height);
  return { g, w };
}

// Viridis at five stops, interpolated: dark to light, so order reads in grey too.
const RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function rampColour(t) {
  const x = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(x));
  const f = x - i;
  const c = RAMP[i].map((a, k) => Math.round(a + (RAMP[i + 1][k] - a) * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

// A heat map of `values[iy][ix]` (null: no result) over the grid xs × ys, each cell
// labelled with its value where it is large enough; hovering names a cell's value.
export function heatMap(target, { xName, yName, zName, xs, ys, values, height = 360 }) {
  target.replaceChildren();
  const canvas = h('canvas', { role: 'img', 'aria-label': `heat map of ${axisLabel(zName)} over ${axisLabel(xName)} and ${axisLabel(yName)}` });
  const readout = h('p', { class: 'readout' }, 'Point at a cell for its value.');
  target.append(canvas, readout);
  let lo = Infinity, hi = -Infinity, points = 0;
  for (const row of values) for (const v of row) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); points++; }
  if (!(hi > lo)) { hi = lo + 1; }
  const margin = { left: 80, right: 110, top: 12, bottom: 56 };
  const draw = () => {
    const { g, w } = blankCanvas(canvas, width(target), height);
    const plotW = w - margin.left - margin.right, plotH = height - margin.top - margin.bottom;
    const cw = plotW / xs.length, ch = plotH / ys.length;
    g.font = '12px system-ui, sans-serif';
    g.textAlign = 'center'; g.textBaseline = 'middle';
    for (let iy = 0; iy < ys.length; iy++) {
      for (let ix = 0; ix < xs.length; ix++) {
        const v = values[iy][ix];
        const x = margin.left + ix * cw, y = margin.top + (ys.length - 1 - iy) * ch;
        if (v === null) {
          g.fillStyle = '#eee'; g.fillRect(x, y, cw, ch);
          continue;
        }
        const t = (v - lo) / (hi - lo);
        g.fillStyle = rampColour(t); g.fillRect(x, y, Math.ceil(cw), Math.ceil(ch));
        if (cw >= 44 && ch >= 18) {
          g.fillStyle = t > 0.6 ? '#000' : '#fff';
          g.fillText(num(v, 3), x + cw / 2, y + ch / 2);
        }
      }
    }
    g.fillStyle = '#000';
    const every = (n, room) => Math.max(1, Math.ceil(n / Math.max(1, Math.floor(room))));
    const xStep = every(xs.length, plotW / 56), yStep = every(ys.length, plotH / 18);
    g.textBaseline = 'top';
    xs.forEach((v, i) => { if (i % xStep === 0) g.fillText(num(v, 3), margin.left + (i + 0.5) * cw, margin.top + plotH + 4); });
    g.fillText(axisLabel(xName), margin.left + plotW / 2, margin.top + plotH + 24);
    g.textAlign = 'right'; g.textBaseline = 'middle';
    ys.forEach((v, i) => { if (i % yStep === 0) g.fillText(num(v, 3), margin.left - 6, margin.top + (ys.length - 1 - i + 0.5) * ch); });
    g.save(); g.translate(14, margin.top + plotH / 2); g.rotate(-Math.PI / 2); g.textAlign = 'center';
    g.fillText(axisLabel(yName), 0, 0); g.restore();
    // The colour bar, with its ends and unit.
    const bx = w - margin.right + 16, bw = 16;
    for (let k = 0; k < plotH; k++) { g.fillStyle = rampColour(1 - k / plotH); g.fillRect(bx, margin.top + k, bw, 1); }
    g.fillStyle = '#000'; g.textAlign = 'left'; g.textBaseline = 'top';
    g.fillText(num(hi, 3), bx + bw + 4, margin.top);
    g.textBaseline = 'bottom';
    g.fillText(num(lo, 3), bx + bw + 4, margin.top + plotH);
    g.save(); g.translate(bx + bw + 30, margin.top + plotH / 2); g.rotate(-Math.PI / 2); g.textAlign = 'center'; g.textBaseline = 'middle';
    g.fillText(axisLabel(zName), 0, 0); g.restore();
    canvas.onmousemove = (e) => {
      const r = canvas.getBoundingClientRect();
      const ix = Math.floor((e.clientX - r.left - margin.left) / cw);
      const iy = ys.length - 1 - Math.floor((e.clientY - r.top - margin.top) / ch);
      if (ix < 0 || iy < 0 || ix >= xs.length || iy >= ys.length) return;
      const v = values[iy][ix];
      readout.textContent = `${axisLabel(xName)} = ${num(xs[ix])}, ${axisLabel(yName)} = ${num(ys[iy])}: ${axisLabel(zName)} = ${v === null ? 'no result' : num(v)}`;
    };
  };
  draw();
  target.dataset.points = String(points);
  target.dataset.series = String(ys.length);
  const observer = onWidthChange(target, draw);
  return { dispose: () => observer.disconnect() };
}

// Parallel coordinates: a vertical axis per field (from its lower to its upper value,
// labelled with its unit), a polyline per design across them. Lines with `style` 'best'
// are thick and solid, 'base' thick and dashed, the rest thin: told apart without colour.
export function parallelCoordinates(target, { axes, lines, height = 320 }) {
  target.replaceChildren();
  const canvas = h('canvas', { role: 'img', 'aria-label': `parallel coordinates of ${lines.length} designs over ${axes.map((a) => axisLabel(a.name)).join(', ')}` });
  target.append(canvas);
  const margin = { left: 60, right: 60, top: 40, bottom: 30 };
  const draw = () => {
    const { g, w } = blankCanvas(canvas, width(target), height);
    const plotH = height - margin.top - margin.bottom;
    const gap = (w - margin.left - margin.right) / Math.max(1, axes.length - 1);
    const at = (k, v) => {
      const a = axes[k];
      const t = a.upper > a.lower ? (v - a.lower) / (a.upper - a.lower) : 0.5;
      return [margin.left + k * gap, margin.top + (1 - t) * plotH];
    };
    const order = [...lines].sort((a, b) => (a.style ? 1 : 0) - (b.style ? 1 : 0));  // emphasis on top
    for (const line of order) {
      g.beginPath();
      g.setLineDash(line.style === 'base' ? [8, 4] : []);
      g.lineWidth = line.style ? 3 : 1;
      g.strokeStyle = line.style === 'best' ? '#009E73' : line.style === 'base' ? '#CC79A7' : 'rgba(0,114,178,0.55)';
      line.values.forEach((v, k) => { const [x, y] = at(k, v); if (k === 0) g.moveTo(x, y); else g.lineTo(x, y); });
      g.stroke();
    }
    g.setLineDash([]);
    g.fillStyle = '#000'; g.strokeStyle = '#000'; g.lineWidth = 1;
    g.font = '12px system-ui, sans-serif'; g.textAlign = 'center';
    axes.forEach((a, k) => {
      const x = margin.left + k * gap;
      g.beginPath(); g.moveTo(x, margin.top); g.lineTo(x, margin.top + plotH); g.stroke();
      // A label kept inside the canvas at either end.
      const label = axisLabel(a.name);
      const half = g.measureText(label).width / 2;
      g.textBaseline = 'bottom'; g.fillText(label, Math.min(w - half - 2, Math.max(half + 2, x)), margin.top - 18);
      g.fillText(num(a.upper, 3), x, margin.top - 3);
      g.textBaseline = 'top'; g.fillText(num(a.lower, 3), x, margin.top + plotH + 4);
    });
  };
  draw();
  target.dataset.series = String(lines.length);
  target.dataset.points = String(lines.length * axes.length);
  const observer = onWidthChange(target, draw);
  return { dispose: () => observer.disconnect() };
}
