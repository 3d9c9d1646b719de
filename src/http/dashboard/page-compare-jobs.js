// `/compare/jobs?jobs=ID,ID,…`: two or more optimisations of the same problem on one plot — their
// last stored fronts, and their hypervolumes against generation on one common reference point
// (each job reports its own, from its own first population, so theirs cannot be compared).

import { h, append, num, axisLabel, shortLabel, errorBox } from './util.js';
import { getJson, jobPath } from './api.js';
import { hypervolume } from './hypervolume.js';
import { hasWebGL, WEBGL_POINTS } from './plots.js';

const COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf'];
/** Generations per job whose fronts are read for the hypervolume history. */
const SAMPLES = 24;
const MAX_JOBS = 6;

/** What makes two documents the same problem: everything but the algorithm's settings. */
export function problemKey(doc) {
  const { algorithm: _algorithm, label: _label, ...problem } = doc || {};
  return JSON.stringify(problem);
}

export const compareJobsHref = (ids) => `/compare/jobs?jobs=${ids.map(encodeURIComponent).join(',')}`;

/** A job page's list of other optimisations of its problem, to pick some to compare with. */
export async function sameProblemJobs(job) {
  const [own, list] = await Promise.all([getJson(`${jobPath(job.id)}/document`), getJson('/v1/jobs?limit=100')]);
  const key = problemKey(own);
  const candidates = (list.jobs || []).filter((j) => j.id !== job.id && j.kind === job.kind && j.status !== 'queued').slice(0, 40);
  const docs = await Promise.all(candidates.map((j) => getJson(`${jobPath(j.id)}/document`).catch(() => null)));
  const same = candidates.filter((_, i) => docs[i] && problemKey(docs[i]) === key);
  if (!same.length) return h('p', { class: 'muted', 'data-testid': 'no-other-jobs' }, 'No other job of yours solves this same problem.');
  const boxes = same.map((j, i) => h('input', { type: 'checkbox', value: j.id, checked: i < 3, 'aria-label': `compare with ${j.label || j.id}` }));
  const link = h('a', { class: 'button', 'data-testid': 'compare-jobs-link' }, 'Compare the fronts');
  const update = () => {
    const ids = [job.id, ...boxes.filter((b) => b.checked).map((b) => b.value)];
    link.href = compareJobsHref(ids);
    link.hidden = ids.length < 2;
  };
  boxes.forEach((b) => b.addEventListener('change', update));
  update();
  return h('div', {},
    h('ul', { class: 'plain' }, same.map((j, i) => h('li', {}, h('label', { class: 'inline' }, boxes[i], ' ', j.label || j.kind, ' ',
      h('code', {}, j.id.slice(0, 8)), ` — ${j.status}, generation ${j.progress?.generation ?? '—'}`)))),
    link);
}

/** Evenly spaced generations of `list`, always with the last. */
function sample(list, n) {
  if (list.length <= n) return list;
  const out = [];
  for (let i = 0; i < n - 1; i++) out.push(list[Math.floor((i * (list.length - 1)) / (n - 1))]);
  out.push(list.at(-1));
  return [...new Set(out)];
}

async function loadJob(id) {
  const base = jobPath(id);
  const [info, doc, generations] = await Promise.all([getJson(base), getJson(`${base}/document`), getJson(`${base}/generations`)]);
  const list = (Array.isArray(generations) ? generations : generations.generations || []).map((g) => g.generation);
  const picked = sample(list, SAMPLES);
  const fronts = [];
  // A few requests at a time: the fronts of a large job are megabytes each.
  for (let i = 0; i < picked.length; i += 4) {
    fronts.push(...await Promise.all(picked.slice(i, i + 4).map((g) => getJson(`${base}/front?generation=${g}`))));
  }
  return { id, info, doc, fronts };
}

export async function render(main, _params, query) {
  document.title = 'Compare jobs · beamopt';
  const ids = [...new Set((query.get('jobs') || '').split(',').map((s) => s.trim()).filter(Boolean))].slice(0, MAX_JOBS);
  main.append(h('p', { class: 'crumbs' }, h('a', { href: '/' }, 'Jobs'), ' › compare jobs'), h('h1', {}, 'Compare jobs'));
  if (ids.length < 2) {
    main.append(h('p', {}, 'Name two or more optimisations of the same problem: open a job’s page and use “Compare with other jobs of this problem”.'));
    return null;
  }
  const status = h('p', { role: 'status' }, `Reading the fronts of ${ids.length} jobs…`);
  main.append(status);
  const loaded = await Promise.all(ids.map((id) => loadJob(id).catch((error) => ({ id, error }))));
  status.remove();
  for (const bad of loaded.filter((j) => j.error)) main.append(errorBox(bad.error, { title: `Job ${bad.id.slice(0, 8)} could not be read` }));
  const jobs = loaded.filter((j) => !j.error && j.fronts.length);
  if (jobs.length < 2) { main.append(h('p', {}, 'Fewer than two of these jobs have a stored front.')); return null; }

  const kinds = (jobs[0].doc.objectives || []).map((o) => o.kind);
  if (jobs.some((j) => (j.doc.objectives || []).map((o) => o.kind).join() !== kinds.join())) {
    main.append(h('div', { class: 'error', role: 'alert' }, h('strong', {}, 'These jobs have different objectives'), h('p', {}, 'Only jobs with the same objectives can share a plot.')));
    return null;
  }
  const same = jobs.every((j) => problemKey(j.doc) === problemKey(jobs[0].doc));

  // The common reference point: beyond the worst value of every front read, by a tenth of the range.
  const all = jobs.flatMap((j) => j.fronts.flatMap((f) => (f.designs || []).map((d) => kinds.map((k) => d.objectives[k]))));
  const reference = kinds.map((_, i) => {
    const values = all.map((p) => p[i]).filter(Number.isFinite);
    const lo = Math.min(...values);
    const hi = Math.max(...values);
    return hi + 0.1 * (hi - lo || Math.abs(hi) || 1);
  });
  const series = jobs.map((j) => j.fronts.map((f) => ({
    generation: f.generation,
    hypervolume: hypervolume((f.designs || []).map((d) => kinds.map((k) => d.objectives[k])), reference),
  })));
  const name = (j) => `${j.info.label || j.info.kind} ${j.id.slice(0, 8)} (seed ${j.doc.algorithm?.seed ?? '—'}${Array.isArray(j.doc.algorithm?.initial) ? ', seeded' : ''})`;

  const hvPlot = h('div', { class: 'plot plot-hv', 'data-testid': 'compare-hypervolume', role: 'img', 'aria-label': 'Hypervolume against generation, one line per job' });
  const three = h('div', { class: 'plot plot-3d', 'aria-label': 'Last fronts in 3-D' });
  const pairs = [0, 1, 2].map(() => h('div', { class: 'plot plot-2d' }));
  append(main,
    same ? null : h('p', { class: 'warning', role: 'note' }, 'These jobs do not solve quite the same problem (their documents differ beyond the algorithm): compare with care.'),
    h('div', { class: 'table-wrap' }, h('table', { 'data-testid': 'compared-jobs' },
      h('thead', {}, h('tr', {}, ['Job', 'Population', 'Generations stored', 'Designs on the last front', 'Hypervolume of the last front'].map((c) => h('th', { scope: 'col' }, c)))),
      h('tbody', {}, jobs.map((j, i) => h('tr', {},
        h('th', { scope: 'row' }, h('span', { class: 'swatch', style: `background:${COLOURS[i % COLOURS.length]}` }), ' ', h('a', { href: `/jobs/${encodeURIComponent(j.id)}` }, name(j))),
        h('td', { class: 'num' }, j.doc.algorithm?.population ?? '—'),
        h('td', { class: 'num' }, j.fronts.at(-1).generation),
        h('td', { class: 'num' }, (j.fronts.at(-1).designs || []).length),
        h('td', { class: 'num', 'data-testid': 'compared-hypervolume' }, num(series[i].at(-1).hypervolume, 5))))))),
    h('p', { class: 'help' }, `Every hypervolume on this page is against one reference point, (${reference.map((r, i) => `${shortLabel(kinds[i])} ${num(r, 4)}`).join(', ')}): a tenth beyond the worst value of every front read. Up to ${SAMPLES} stored generations of each job are read.`),
    h('section', {}, h('h2', {}, 'Hypervolume against generation'), hvPlot),
    h('section', {}, h('h2', {}, 'Last fronts'), h('div', { class: 'front-grid', 'data-testid': 'compare-fronts' }, three, ...pairs)));

  const Plotly = window.Plotly;
  const font = { family: 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif', size: 13, color: '#1b1f24' };
  const config = { displaylogo: false, responsive: true };
  Plotly.react(hvPlot, jobs.map((j, i) => ({
    type: 'scatter', mode: 'lines+markers', name: name(j), x: series[i].map((s) => s.generation), y: series[i].map((s) => s.hypervolume),
    line: { color: COLOURS[i % COLOURS.length], width: 2 }, marker: { size: 5 },
  })), { font, margin: { l: 60, r: 10, t: 10, b: 40 }, showlegend: true, legend: { orientation: 'h', y: -0.25 }, xaxis: { title: { text: 'generation' } }, yaxis: { title: { text: 'hypervolume (common reference)' } } }, config);

  const last = (j) => j.fronts.at(-1).designs || [];
  const large = jobs.some((j) => last(j).length > WEBGL_POINTS) && hasWebGL();
  if (kinds.length === 3 && hasWebGL()) {
    Plotly.react(three, jobs.map((j, i) => ({
      type: 'scatter3d', mode: 'markers', name: name(j),
      x: last(j).map((d) => d.objectives[kinds[0]]), y: last(j).map((d) => d.objectives[kinds[1]]), z: last(j).map((d) => d.objectives[kinds[2]]),
      marker: { size: large ? 2.5 : 4, color: COLOURS[i % COLOURS.length] },
    })), { font, margin: { l: 0, r: 0, t: 10, b: 0 }, showlegend: true, legend: { orientation: 'h' }, scene: { xaxis: { title: { text: axisLabel(kinds[0]) } }, yaxis: { title: { text: axisLabel(kinds[1]) } }, zaxis: { title: { text: axisLabel(kinds[2]) } } } }, config);
  } else {
    three.hidden = true;
  }
  const pairList = [];
  for (let a = 0; a < kinds.length; a++) for (let b = a + 1; b < kinds.length; b++) pairList.push([kinds[a], kinds[b]]);
  pairs.forEach((el, p) => {
    if (!pairList[p]) { el.hidden = true; return; }
    const [a, b] = pairList[p];
    Plotly.react(el, jobs.map((j, i) => ({
      type: large ? 'scattergl' : 'scatter', mode: 'markers', name: name(j),
      x: last(j).map((d) => d.objectives[a]), y: last(j).map((d) => d.objectives[b]),
      marker: { size: large ? 4 : 6, color: COLOURS[i % COLOURS.length] },
    })), { font, margin: { l: 60, r: 10, t: 30, b: 40 }, showlegend: false, title: { text: `${shortLabel(b)} against ${shortLabel(a)}`, font: { size: 13 } }, xaxis: { title: { text: axisLabel(a) } }, yaxis: { title: { text: axisLabel(b) } } }, config);
  });
  return () => { for (const el of main.querySelectorAll('.js-plotly-plot')) Plotly.purge(el); };
}
