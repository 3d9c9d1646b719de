// The scientific plots, drawn with Plotly (embedded; see vendor/VENDORED.md): the Pareto front
// in 3-D and its 2-D projections, hypervolume against generation, a sweep's f_shape against
// f_cost, and an accuracy study's error against time.

import { axisLabel, shortLabel, num, value } from './util.js';

const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22', '#17becf'];
const FONT = { family: 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif', size: 13, color: '#1b1f24' };

const CONFIG = {
  displaylogo: false,
  responsive: true,
  modeBarButtonsToRemove: ['lasso2d', 'select2d'],
  toImageButtonOptions: { format: 'svg' },
  // WebGL canvases at the screen's resolution (Plotly's default is twice it): four times fewer
  // pixels to clear and fill on a 1× screen, where a software renderer draws every one.
  plotGlPixelRatio: Math.min(2, Math.max(1, window.devicePixelRatio || 1)),
};

function plotly() {
  if (!window.Plotly) throw new Error('the plotting library did not load');
  return window.Plotly;
}

let webgl;
/** Whether this browser can draw WebGL (the 3-D scatter needs it). */
export function hasWebGL() {
  if (webgl === undefined) {
    try {
      const canvas = document.createElement('canvas');
      webgl = Boolean(canvas.getContext('webgl') || canvas.getContext('experimental-webgl'));
    } catch { webgl = false; }
  }
  return webgl;
}

function axis(title, extra = {}) {
  return { title: { text: title }, zeroline: false, automargin: true, gridcolor: '#e3e6ea', linecolor: '#8a939d', exponentformat: 'e', ...extra };
}

function layout(extra = {}) {
  return {
    font: FONT,
    margin: { l: 10, r: 10, t: 30, b: 10 },
    paper_bgcolor: '#ffffff',
    plot_bgcolor: '#ffffff',
    hoverlabel: { font: { family: FONT.family } },
    showlegend: false,
    ...extra,
  };
}

function react(el, data, lay) {
  return plotly().react(el, data, lay, CONFIG);
}

/** The text shown when hovering a front design. */
function hoverText(kinds, d) {
  const lines = [`<b>design ${d.k}</b>`];
  for (const kind of kinds) lines.push(`${axisLabel(kind)}: ${num(d.objectives?.[kind], 4)}`);
  return lines.join('<br>');
}

function bindClick(el, onClick) {
  if (!onClick || el.dataset.clickBound) return;
  el.dataset.clickBound = '1';
  el.on('plotly_click', (event) => {
    const point = event?.points?.[0];
    if (point && point.customdata !== undefined) onClick(Number(point.customdata));
  });
}

/** Above this many points the 2-D projections are drawn with WebGL (`scattergl`), not SVG. */
export const WEBGL_POINTS = 400;

/** Per front (the designs array) and kinds: its columns, ks and hover texts, built once. */
const prepared = new WeakMap();

/**
 * The front's columns (a typed array per objective), ks and hover texts, cached per designs
 * array, so that a front drawn again (a slider step back, the 3-D view after the projections)
 * costs no second pass over 10,000 designs (the hover texts alone take 100 ms or more). The page
 * prepares the fronts it reads ahead while the browser is idle.
 */
export function prepareFront(kinds, designs) {
  const key = kinds.join(',');
  const hit = prepared.get(designs);
  if (hit?.key === key) return hit;
  const n = designs.length;
  const columns = {};
  for (const kind of kinds) {
    const c = new Float64Array(n);
    for (let i = 0; i < n; i++) c[i] = designs[i].objectives?.[kind];
    columns[kind] = c;
  }
  const ks = Float64Array.from(designs, (d) => d.k);
  const text = designs.map((d) => hoverText(kinds, d));
  const data = { key, columns, ks, text };
  prepared.set(designs, data);
  return data;
}

/** The front, then the short list over it (a trace drawn later lies on top): `[[indices|null, on]]`. */
function groups(ks, highlight) {
  if (!highlight.size) return [[null, false]];
  const front = [];
  const marked = [];
  ks.forEach((k, i) => (highlight.has(k) ? marked : front).push(i));
  return marked.length ? [[front, false], [marked, true]] : [[null, false]];
}

/** `values` at `idx` (all of them, as they are, for null). */
const pick = (values, idx) => (idx ? idx.map((i) => values[i]) : values);

/**
 * The 2-D projections of every pair of objectives of a front. `pairs`: three elements;
 * `onClick(k)` when a point is clicked; `highlight`: the ks drawn larger and red on top (a
 * ranked short list). Writes the number of points drawn in `dataset.points` of the first
 * projection, then resolves.
 */
export async function plotProjections(els, kinds, designs, { onClick, highlight = new Set() } = {}) {
  const n = designs.length;
  const { columns, ks, text } = prepareFront(kinds, designs);
  const traceGroups = groups(ks, highlight);
  const pairs = [];
  for (let i = 0; i < kinds.length; i++) for (let j = i + 1; j < kinds.length; j++) pairs.push([kinds[i], kinds[j]]);
  if (kinds.length === 1) pairs.push([null, kinds[0]]);
  const type = n > WEBGL_POINTS && hasWebGL() ? 'scattergl' : 'scatter';
  const drawn = els.map((el, p) => {
    const pair = pairs[p];
    el.hidden = !pair;
    if (!pair) return null;
    const [a, b] = pair;
    const xs = a ? columns[a] : ks;
    // Markers need no order: the columns go to the plot as they are (typed arrays, no copy).
    const data = traceGroups.map(([idx, on]) => ({
      type, mode: 'markers',
      x: pick(xs, idx), y: pick(columns[b], idx),
      customdata: pick(ks, idx), text: pick(text, idx), hovertemplate: '%{text}<extra></extra>',
      marker: on ? { size: 11, color: '#d62728', line: { width: 1, color: '#5c0f10' } }
        : { size: n > WEBGL_POINTS ? 4 : 7, color: '#1f77b4', line: { width: n > WEBGL_POINTS ? 0 : 0.5, color: '#0b3d66' } },
    }));
    const done = react(el, data, layout({
      xaxis: axis(a ? axisLabel(a) : 'design k'), yaxis: axis(axisLabel(b)),
      title: { text: a ? `${shortLabel(b)} against ${shortLabel(a)}` : shortLabel(b), font: { size: 13 } },
      uirevision: `pair-${p}`,
    }));
    bindClick(el, onClick);
    return done;
  });
  await Promise.all(drawn);
  els[0].dataset.points = String(n);
}

/**
 * The front as a rotatable 3-D scatter (three objectives, WebGL; hidden otherwise), the short
 * list as in the projections. Writes the number of points drawn in `dataset.points`.
 */
export async function plotFront3d(el, kinds, designs, { onClick, highlight = new Set() } = {}) {
  const n = designs.length;
  if (kinds.length !== 3 || !hasWebGL()) {
    el.hidden = true;
    return;
  }
  const { columns, ks, text } = prepareFront(kinds, designs);
  const data = groups(ks, highlight).map(([idx, on]) => ({
    type: 'scatter3d', mode: 'markers',
    x: pick(columns[kinds[0]], idx), y: pick(columns[kinds[1]], idx), z: pick(columns[kinds[2]], idx),
    customdata: pick(ks, idx), text: pick(text, idx), hovertemplate: '%{text}<extra></extra>',
    marker: on ? { size: 7, color: '#d62728', line: { width: 1, color: '#5c0f10' } }
      : { size: n > WEBGL_POINTS ? 2.5 : 5, color: '#1f77b4', line: { width: n > WEBGL_POINTS ? 0 : 0.5, color: '#0b3d66' } },
  }));
  el.hidden = false;
  await react(el, data, layout({
    scene: {
      xaxis: axis(axisLabel(kinds[0])), yaxis: axis(axisLabel(kinds[1])), zaxis: axis(axisLabel(kinds[2])),
      camera: { eye: { x: 1.55, y: 1.55, z: 1.05 } },
    },
    margin: { l: 0, r: 0, t: 10, b: 0 },
    uirevision: 'front',
  }));
  bindClick(el, onClick);
  el.dataset.points = String(n);
}

/** `hypervolume ($·J)`: the product of the objectives' units. */
function hypervolumeLabel(kinds) {
  const units = kinds.map((k) => axisLabel(k).match(/\(([^)]*)\)$/)?.[1]).filter((u) => u && u !== '–');
  return `hypervolume (${units.length ? units.join('·') : '–'})`;
}

/** Hypervolume against generation, the shown generation marked. */
export function plotHypervolume(el, history, shown, kinds = []) {
  const x = history.map((g) => g.generation);
  const y = history.map((g) => g.hypervolume);
  const data = [{
    type: 'scatter', mode: history.length > 60 ? 'lines' : 'lines+markers', x, y,
    customdata: history.map((g) => [g.evaluations, g.front_size ?? '']),
    hovertemplate: 'generation %{x}<br>hypervolume %{y:.4g}<br>%{customdata[0]} evaluations<extra></extra>',
    line: { color: '#1f77b4', width: 2 }, marker: { size: 5 },
  }];
  const point = history.find((g) => g.generation === shown);
  if (point) {
    data.push({ type: 'scatter', mode: 'markers', x: [point.generation], y: [point.hypervolume], hoverinfo: 'skip', marker: { size: 12, color: 'rgba(214,39,40,0.9)', symbol: 'circle-open', line: { width: 2 } } });
  }
  react(el, data, layout({
    xaxis: axis('generation', { rangemode: 'tozero' }),
    yaxis: axis(hypervolumeLabel(kinds)),
    margin: { l: 10, r: 10, t: 10, b: 10 },
    uirevision: 'hv',
  }));
}

/** A sweep: f_shape against f_cost coloured by the values of one axis, non-dominated designs marked. */
export function plotSweep(el, result, axisName, { log = true, onClick } = {}) {
  const kinds = result.objectives || [];
  const xKind = kinds.includes('cost') ? 'cost' : kinds[0];
  const yKind = kinds.includes('shape') ? 'shape' : kinds[1] || kinds[0];
  const axisIndex = Math.max(0, (result.axes || []).findIndex((a) => a.name === axisName));
  const ax = result.axes?.[axisIndex] || { name: '', labels: [] };
  const labels = ax.labels?.length ? ax.labels : (ax.values || []).map((v) => value(v));
  const designs = (result.designs || []).map((d, i) => ({ ...d, i })).filter((d) => d.objectives);
  const data = labels.map((label, v) => {
    const group = designs.filter((d) => d.index?.[axisIndex] === v);
    return {
      type: 'scatter', mode: 'markers', name: `${ax.name} = ${label}`,
      x: group.map((d) => d.objectives[xKind]), y: group.map((d) => d.objectives[yKind]),
      customdata: group.map((d) => d.i),
      text: group.map((d) => `<b>${d.label}</b>${d.non_dominated ? ' (non-dominated)' : ''}<br>${axisLabel(xKind)}: ${num(d.objectives[xKind], 4)}<br>${axisLabel(yKind)}: ${num(d.objectives[yKind], 4)}`),
      hovertemplate: '%{text}<extra></extra>',
      marker: { size: 9, color: PALETTE[v % PALETTE.length], opacity: 0.85 },
    };
  });
  const nd = designs.filter((d) => d.non_dominated);
  data.push({
    type: 'scatter', mode: 'markers', name: 'non-dominated',
    x: nd.map((d) => d.objectives[xKind]), y: nd.map((d) => d.objectives[yKind]),
    customdata: nd.map((d) => d.i), hoverinfo: 'skip',
    marker: { size: 17, color: '#111', symbol: 'circle-open', line: { width: 2, color: '#111' } },
  });
  react(el, data, layout({
    showlegend: true,
    legend: { orientation: 'h', y: -0.2 },
    xaxis: axis(axisLabel(xKind)),
    // Decades only on the log axis: the 2…9 labels overlap on a chart this short.
    yaxis: axis(axisLabel(yKind), log ? { type: 'log', dtick: 1 } : { type: 'linear' }),
    margin: { l: 10, r: 10, t: 10, b: 10 },
  }));
  if (onClick) bindClick(el, onClick);
}

/**
 * An accuracy study: error against time, one line per discretisation (method and elements),
 * the measured presets marked.
 */
export function plotAccuracy(el, report, { metric = 'tip' } = {}) {
  const data = [];
  const studies = report.studies || [];
  const many = studies.length > 1;
  const label = { tip: 'tip error / L (–)', shape: 'f_shape relative error (–)', work: 'f_work relative error (–)' }[metric];
  studies.forEach((study, s) => {
    const methods = [...new Set(study.rows.map((r) => r.method))];
    methods.forEach((method, m) => {
      const rows = study.rows.filter((r) => r.method === method && r.measured && r.measured.errors[metric] > 0);
      rows.sort((a, b) => a.measured.time_us - b.measured.time_us);
      data.push({
        type: 'scatter', mode: 'markers', name: many ? `${method} · ${study.name}` : method,
        x: rows.map((r) => r.measured.time_us), y: rows.map((r) => r.measured.errors[metric]),
        text: rows.map((r) => `<b>${r.method}</b>, ${r.elements} elements, tolerance ${num(r.tolerance)}${r.pareto ? ' ★ Pareto-optimal' : ''}<br>${label}: ${num(r.measured.errors[metric], 3)}<br>time: ${num(r.measured.time_us, 3)} µs<br>${r.measured.newton_iterations} Newton iterations`),
        hovertemplate: '%{text}<extra></extra>',
        marker: {
          size: rows.map((r) => (r.pareto ? 11 : 8)),
          symbol: rows.map((r) => (r.pareto ? 'diamond' : 'circle')),
          color: PALETTE[(m + 3 * s) % PALETTE.length], line: { width: 0.5, color: '#222' },
        },
      });
    });
  });
  studies.forEach((study) => {
    const front = study.rows.filter((r) => r.pareto && r.measured && r.measured.errors[metric] > 0)
      .sort((a, b) => a.measured.time_us - b.measured.time_us);
    if (metric === 'tip' && front.length > 1) {
      data.push({
        type: 'scatter', mode: 'lines', name: many ? `Pareto-optimal · ${study.name}` : 'Pareto-optimal',
        x: front.map((r) => r.measured.time_us), y: front.map((r) => r.measured.errors[metric]),
        line: { color: '#555', width: 1, dash: 'dot', shape: 'hv' }, hoverinfo: 'skip',
      });
    }
  });
  const presets = (report.presets || []).filter((p) => p.row?.measured && p.row.measured.errors[metric] > 0);
  data.push({
    type: 'scatter', mode: 'markers+text', name: 'presets',
    x: presets.map((p) => p.row.measured.time_us), y: presets.map((p) => p.row.measured.errors[metric]),
    text: presets.map((p) => p.preset), textposition: 'top center',
    customdata: presets.map((p) => `${p.row.method}, ${p.row.elements} elements, tolerance ${num(p.row.tolerance)}`),
    hovertemplate: 'preset <b>%{text}</b><br>%{customdata}<br>%{y:.3g} at %{x:.3g} µs<extra></extra>',
    marker: { size: 16, symbol: 'star', color: '#111', line: { width: 1, color: '#fff' } },
  });
  react(el, data, layout({
    showlegend: true,
    legend: { orientation: 'h', y: -0.22 },
    xaxis: axis('time per evaluation (µs)', { type: 'log' }),
    yaxis: axis(label, { type: 'log' }),
    margin: { l: 10, r: 10, t: 10, b: 10 },
  }));
}

export function purge(el) {
  try { window.Plotly?.purge(el); } catch { /* not a plot */ }
}
