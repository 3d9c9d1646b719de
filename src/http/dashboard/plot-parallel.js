// Parallel coordinates of a front (Plotly's WebGL `parcoords`): one axis per objective and per
// variable (a simplex group as one axis per entry, `lengths[0]` …), lines coloured by a chosen
// objective, a ranked short list drawn in red on top. Brushing an axis (drag along it) keeps the
// designs inside every brushed range; `onFilter(visible)` then gets their indices (null: no brush).

import { axisLabel, shortLabel } from './util.js';

// Lines are coloured on this scale; the short list sits above it, in red.
const SCALE = ['#440154', '#3b528b', '#21918c', '#5ec962', '#fde725'];
const SCALE_TOP = 0.85;
const SHORT_LIST = '#d62728';

/**
 * The axes of `designs`: `{label, values}` per objective (f_shape in decades when it spans more
 * than two: its values are then log10) and per variable entry.
 */
export function parallelAxes(designs, kinds) {
  const axes = kinds.map((kind) => {
    const values = designs.map((d) => d.objectives?.[kind]);
    const positive = values.every((v) => v > 0);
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
  return axes;
}

/** Whether `x` lies in a parcoords constraint range (`[a, b]` or `[[a, b], …]`). */
function inRange(x, range) {
  const ranges = Array.isArray(range[0]) ? range : [range];
  return ranges.some(([a, b]) => x >= Math.min(a, b) && x <= Math.max(a, b));
}

/**
 * A parallel-coordinates plot in `el`. `draw(designs, kinds, {colourBy, highlight})` (re)draws it,
 * keeping the brushed ranges of axes with the same name.
 */
export function parallelPlot(el, { onFilter }) {
  let axes = []; // values in the designs' order, whatever order the lines are drawn in
  let ranges = new Map(); // axis key -> constraint range

  function visible() {
    const active = axes.filter((a) => ranges.has(a.key));
    if (!active.length) return null;
    const n = axes[0]?.values.length || 0;
    const out = [];
    for (let i = 0; i < n; i++) if (active.every((a) => inRange(a.values[i], ranges.get(a.key)))) out.push(i);
    return out;
  }

  function readBrushes() {
    const dims = el.data?.[0]?.dimensions || [];
    ranges = new Map();
    dims.forEach((dim, j) => {
      const range = dim.constraintrange;
      if (range && range.length) ranges.set(axes[j].key, range);
    });
    el.dataset.brushed = String(ranges.size);
    onFilter(visible());
  }

  return {
    async draw(designs, kinds, { colourBy, highlight = new Set() } = {}) {
      axes = parallelAxes(designs, kinds);
      for (const key of [...ranges.keys()]) if (!axes.some((a) => a.key === key)) ranges.delete(key);
      // The short list last, so that its lines are drawn over the others.
      const all = designs.map((_, i) => i);
      const order = [...all.filter((i) => !highlight.has(designs[i].k)), ...all.filter((i) => highlight.has(designs[i].k))];
      const colourAxis = axes.find((a) => a.objective === colourBy) || axes[0];
      const finite = colourAxis.values.filter(Number.isFinite);
      const lo = Math.min(...finite);
      const hi = Math.max(...finite);
      // The short list gets the value at the top of the scale, above every other line's.
      const top = hi + ((hi - lo || 1) * (1 - SCALE_TOP)) / SCALE_TOP;
      const colour = order.map((i) => (highlight.has(designs[i].k) ? top : colourAxis.values[i]));
      const colorscale = SCALE.map((c, s) => [(s / (SCALE.length - 1)) * SCALE_TOP, c]);
      colorscale.push([SCALE_TOP + 1e-6, SHORT_LIST], [1, SHORT_LIST]);
      const dimensions = axes.map((a) => {
        const values = order.map((i) => a.values[i]);
        const dim = { label: a.label, values };
        if (ranges.has(a.key)) dim.constraintrange = ranges.get(a.key);
        return dim;
      });
      await window.Plotly.react(el, [{
        type: 'parcoords',
        line: {
          color: colour, colorscale, cmin: lo, cmax: top, showscale: true,
          colorbar: { title: { text: colourAxis.label, side: 'right' }, thickness: 12 },
        },
        dimensions,
        labelangle: -25,
        labelfont: { size: 11 },
        tickfont: { size: 10 },
      }], {
        font: { family: 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif', size: 12, color: '#1b1f24' },
        margin: { l: 50, r: 40, t: 70, b: 20 },
        paper_bgcolor: '#ffffff',
      }, { displaylogo: false, responsive: true });
      if (!el.dataset.brushBound) {
        el.dataset.brushBound = '1';
        el.on('plotly_restyle', readBrushes);
      }
      el.dataset.lines = String(order.length);
      return visible();
    },
    /** The designs inside every brushed range (indices into the last designs drawn), or null. */
    visible,
    clear() { ranges = new Map(); },
  };
}
