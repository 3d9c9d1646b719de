// Parallel coordinates of a front: one axis per objective and per variable (a simplex group as
// one axis per entry, `lengths[0]` …), lines coloured by a chosen objective, a ranked short list
// drawn in red on top. Drag along an axis to brush a range; the designs inside every brushed range
// are handed to `onFilter(visible)` (their indices; null when nothing is brushed). A short click on
// an axis drops its range.
//
// Drawn on a 2-D canvas (lines, batched by colour) under an SVG of axes and brushes: Plotly's WebGL
// `parcoords` took 49 s for 10,000 lines on 15 axes in a software-rendered browser, where this
// takes a fraction of a second.

import { h, num, axisLabel, shortLabel } from './util.js';

const SVG = 'http://www.w3.org/2000/svg';
const VIRIDIS = ['#440154', '#472d7b', '#3b528b', '#2c728e', '#21918c', '#28ae80', '#5ec962', '#addc30', '#fde725'];
const SHORT_LIST = '#d62728';
const MARGIN = { top: 64, right: 90, bottom: 28, left: 36 };

/**
 * The axes of `designs`: `{key, label, values}` per objective (f_shape in decades when it spans
 * more than two: its values are then log10) and per variable entry.
 */
export function parallelAxes(designs, kinds) {
  const axes = kinds.map((kind) => {
    const values = designs.map((d) => d.objectives?.[kind]);
    const positive = values.length > 0 && values.every((v) => v > 0);
    const spread = positive ? Math.max(...values) / Math.min(...values) : 0;
    return spread > 100
      ? { key: kind, label: `log₁₀ ${shortLabel(kind)}`, values: values.map(Math.log10), objective: kind }
      : { key: kind, label: axisLabel(kind), values, objective: kind };
  });
  const first = designs[0]?.variables || {};
  for (const [name, v] of Object.entries(first)) {
    if (Array.isArray(v)) {
      v.forEach((_, j) => axes.push({ key: `${name}[${j}]`, label: `${name}[${j}]`, values: designs.map((d) => d.variables?.[name]?.[j]) }));
    } else {
      axes.push({ key: name, label: name, values: designs.map((d) => d.variables?.[name]) });
    }
  }
  for (const a of axes) {
    const finite = a.values.filter(Number.isFinite);
    a.min = finite.length ? Math.min(...finite) : 0;
    a.max = finite.length ? Math.max(...finite) : 1;
    if (a.max === a.min) { a.min -= 0.5; a.max += 0.5; }
  }
  return axes;
}

/** The designs inside every range of `ranges` (axis key -> [lo, hi]); null when there is none. */
export function insideRanges(axes, ranges) {
  const active = axes.filter((a) => ranges.has(a.key));
  if (!active.length) return null;
  const n = axes[0]?.values.length || 0;
  const out = [];
  for (let i = 0; i < n; i++) {
    if (active.every((a) => { const [lo, hi] = ranges.get(a.key); const v = a.values[i]; return v >= lo && v <= hi; })) out.push(i);
  }
  return out;
}

function svg(tag, attrs = {}, ...children) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  el.append(...children);
  return el;
}

/** A parallel-coordinates plot in `el`; `draw(designs, kinds, {colourBy, highlight})` (re)draws. */
export function parallelPlot(el, { onFilter }) {
  const canvas = h('canvas', { class: 'parallel-lines' });
  const overlay = svg('svg', { class: 'parallel-axes' });
  el.replaceChildren(canvas, overlay);
  let axes = [];
  let ranges = new Map(); // axis key -> [lo, hi], kept across draws for axes of the same key
  let last = null; // the arguments of the last draw
  let geometry = null;
  let drag = null;
  let stale = false; // drawn with `paint: false` and not painted since

  function layout() {
    const width = Math.max(200, el.clientWidth);
    const height = Math.max(240, el.clientHeight);
    const inner = { left: MARGIN.left, top: MARGIN.top, width: width - MARGIN.left - MARGIN.right, height: height - MARGIN.top - MARGIN.bottom };
    const x = (j) => inner.left + (axes.length > 1 ? (j * inner.width) / (axes.length - 1) : inner.width / 2);
    const y = (a, v) => inner.top + (1 - (v - a.min) / (a.max - a.min)) * inner.height;
    const value = (a, py) => a.min + (1 - (py - inner.top) / inner.height) * (a.max - a.min);
    return { width, height, inner, x, y, value };
  }

  function paintLines(visible) {
    const { designs, colourAxis, highlight } = last;
    const { width, height, x, y } = geometry;
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    canvas.style.width = `${width}px`;
    canvas.style.height = `${height}px`;
    const ctx = canvas.getContext('2d');
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, width, height);
    const n = designs.length;
    const keep = visible ? new Uint8Array(n) : null;
    if (visible) for (const i of visible) keep[i] = 1;
    const path = (i) => {
      for (let j = 0; j < axes.length; j++) {
        const v = axes[j].values[i];
        if (!Number.isFinite(v)) return;
        if (j === 0) ctx.moveTo(x(j), y(axes[j], v)); else ctx.lineTo(x(j), y(axes[j], v));
      }
    };
    const alpha = n > 2000 ? 0.22 : n > 300 ? 0.45 : 0.8;
    // Lines outside the brushes in grey, below; the others in one batch per colour.
    if (keep) {
      ctx.strokeStyle = 'rgba(150, 155, 165, 0.12)';
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (let i = 0; i < n; i++) if (!keep[i] && !highlight.has(designs[i].k)) path(i);
      ctx.stroke();
    }
    const buckets = VIRIDIS.map(() => []);
    for (let i = 0; i < n; i++) {
      if ((keep && !keep[i]) || highlight.has(designs[i].k)) continue;
      const t = (colourAxis.values[i] - colourAxis.min) / (colourAxis.max - colourAxis.min);
      buckets[Math.max(0, Math.min(VIRIDIS.length - 1, Math.floor((Number.isFinite(t) ? t : 0) * VIRIDIS.length)))].push(i);
    }
    ctx.globalAlpha = alpha;
    ctx.lineWidth = 1;
    buckets.forEach((list, b) => {
      ctx.strokeStyle = VIRIDIS[b];
      ctx.beginPath();
      for (const i of list) path(i);
      ctx.stroke();
    });
    ctx.globalAlpha = 1;
    ctx.strokeStyle = SHORT_LIST;
    ctx.lineWidth = 2.5;
    ctx.beginPath();
    for (let i = 0; i < n; i++) if (highlight.has(designs[i].k)) path(i);
    ctx.stroke();
    el.dataset.lines = String(n);
    el.dataset.brushed = String(ranges.size);
  }

  function paintAxes() {
    const { width, height, inner, x, y } = geometry;
    overlay.setAttribute('width', width);
    overlay.setAttribute('height', height);
    overlay.setAttribute('viewBox', `0 0 ${width} ${height}`);
    const parts = [];
    axes.forEach((a, j) => {
      const ax = x(j);
      const ticks = [0, 0.25, 0.5, 0.75, 1].map((t) => a.min + t * (a.max - a.min));
      const range = ranges.get(a.key);
      const g = svg('g', { class: 'axis', 'data-axis': a.key },
        svg('line', { x1: ax, x2: ax, y1: inner.top, y2: inner.top + inner.height, class: 'axis-line' }),
        ...ticks.map((v) => svg('text', { x: ax - 4, y: y(a, v) + 3, class: 'tick', 'text-anchor': 'end' }, num(v, 2))),
        svg('text', { x: ax, y: inner.top - 10, class: 'axis-title', transform: `rotate(-28 ${ax} ${inner.top - 10})` }, a.label));
      if (range) {
        const top = y(a, range[1]);
        g.append(svg('rect', { x: ax - 7, y: top, width: 14, height: Math.max(2, y(a, range[0]) - top), class: 'brush-range' }));
      }
      // The brush catches drags a little either side of the axis.
      const catcher = svg('rect', { x: ax - 12, y: inner.top, width: 24, height: inner.height, class: 'axis-brush', 'data-axis': a.key });
      catcher.addEventListener('pointerdown', (e) => startDrag(e, j));
      g.append(catcher);
      parts.push(g);
    });
    // The colour bar, with the short list's red above it.
    const { colourAxis } = last;
    const barX = width - MARGIN.right + 30;
    const stops = VIRIDIS.map((c, i) => svg('stop', { offset: `${(i / (VIRIDIS.length - 1)) * 100}%`, 'stop-color': c }));
    parts.push(svg('defs', {}, svg('linearGradient', { id: 'parallel-scale', x1: 0, x2: 0, y1: 1, y2: 0 }, ...stops)),
      svg('rect', { x: barX, y: inner.top, width: 12, height: inner.height, fill: 'url(#parallel-scale)' }),
      svg('rect', { x: barX, y: inner.top - 22, width: 12, height: 10, fill: SHORT_LIST }),
      svg('text', { x: barX + 16, y: inner.top - 13, class: 'tick' }, 'short list'),
      svg('text', { x: barX + 16, y: inner.top + 8, class: 'tick' }, num(colourAxis.max, 3)),
      svg('text', { x: barX + 16, y: inner.top + inner.height, class: 'tick' }, num(colourAxis.min, 3)),
      svg('text', { x: barX + 6, y: inner.top + inner.height / 2, class: 'axis-title', transform: `rotate(90 ${barX + 20} ${inner.top + inner.height / 2})` }, colourAxis.label));
    overlay.replaceChildren(...parts);
  }

  function startDrag(event, j) {
    event.preventDefault();
    const rect = overlay.getBoundingClientRect();
    const at = (e) => Math.max(geometry.inner.top, Math.min(geometry.inner.top + geometry.inner.height, e.clientY - rect.top));
    drag = { j, from: at(event), to: at(event) };
    const move = (e) => {
      drag.to = at(e);
      const a = axes[j];
      if (Math.abs(drag.to - drag.from) >= 3) {
        const [v1, v2] = [geometry.value(a, drag.from), geometry.value(a, drag.to)];
        ranges.set(a.key, [Math.min(v1, v2), Math.max(v1, v2)]);
        paintAxes();
      }
    };
    const up = (e) => {
      window.removeEventListener('pointermove', move);
      window.removeEventListener('pointerup', up);
      move(e);
      const a = axes[j];
      if (Math.abs(drag.to - drag.from) < 3) ranges.delete(a.key);
      drag = null;
      redraw();
    };
    window.addEventListener('pointermove', move);
    window.addEventListener('pointerup', up);
  }

  function redraw() {
    if (!last) return;
    geometry = layout();
    const visible = insideRanges(axes, ranges);
    paintLines(visible);
    paintAxes();
    stale = false;
    onFilter(visible);
  }

  new ResizeObserver(() => { if (last && geometry && Math.abs(el.clientWidth - geometry.width) > 2) { stale = true; paint(); } }).observe(el);

  /** Paints what the last `draw` took, if it is not painted yet. */
  function paint() {
    if (!stale || !last) return;
    stale = false;
    geometry = layout();
    if (axes.length) { paintLines(insideRanges(axes, ranges)); paintAxes(); }
  }
  return {
    /**
     * Takes a front and returns the designs inside the brushes (as `onFilter` gets them). Paints
     * it at once, or with `paint: false` at the next `paint()` (the lines of 10,000 designs cost
     * tens of milliseconds, which a slider step need not wait for).
     */
    draw(designs, kinds, { colourBy, highlight = new Set(), paint: paintNow = true } = {}) {
      axes = parallelAxes(designs, kinds);
      for (const key of [...ranges.keys()]) if (!axes.some((a) => a.key === key)) ranges.delete(key);
      const colourAxis = axes.find((a) => a.objective === colourBy) || axes[0];
      last = { designs, colourAxis, highlight };
      const visible = insideRanges(axes, ranges);
      stale = true;
      if (paintNow) paint();
      return visible;
    },
    paint,
    clear() { ranges = new Map(); redraw(); },
  };
}
