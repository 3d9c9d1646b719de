// `/jobs/{id}`: a job, live from its event stream. An optimisation is drawn by
// view-optimisation.js; a sweep shows its f_shape–f_cost scatter; an accuracy study its error
// against time.

import { h, clear, num, time, duration, statusBadge, progressBar, errorBox, download, axisLabel, FINISHED, timing } from './util.js';
import { getJson, postJson, request, del, followEvents, jobPath, ApiError } from './api.js';
import { plotSweep, plotAccuracy, purge } from './plots.js';
import { beamSvg, legend } from './beam.js';
import { optimisationView } from './view-optimisation.js';
import { csvButton } from './exports.js';
import { liveNote, setLive } from './live.js';

/** Writes `value` at the JSON Pointer `pointer` (RFC 6901) inside `doc`. */
function setPointer(doc, pointer, value) {
  const keys = pointer.split('/').slice(1).map((k) => k.replaceAll('~1', '/').replaceAll('~0', '~'));
  let node = doc;
  for (const key of keys.slice(0, -1)) node = node[Array.isArray(node) ? Number(key) : key];
  const last = keys.at(-1);
  node[Array.isArray(node) ? Number(last) : last] = value;
}

/** The simulation document of one design of a sweep: its base with the design's axis values. */
export function sweepDesignDocument(sweep, result, design) {
  const doc = structuredClone(sweep.base || {});
  if (sweep.objectives) doc.objectives = sweep.objectives;
  (result.axes || []).forEach((axis, a) => {
    const v = axis.values[design.index[a]];
    axis.paths.forEach((path, j) => setPointer(doc, path, Array.isArray(v) ? v[j] : v));
  });
  return doc;
}

export async function render(main, [id], query, { navigate }) {
  const base = jobPath(id);
  let job;
  try {
    const read = timing();
    job = await getJson(base);
    read('job read');
  } catch (e) {
    if (e instanceof ApiError && e.status === 404) {
      document.title = 'No such job · beamopt';
      main.append(h('h1', {}, 'No such job'), h('p', {}, 'There is no job ', h('code', {}, id), ' (or it belongs to someone else). ', h('a', { href: '/' }, 'Back to the jobs')));
      return null;
    }
    throw e;
  }
  const cleanups = [];
  const header = h('div', {});
  const body = h('div', {});
  main.append(h('p', { class: 'crumbs' }, h('a', { href: '/' }, 'Jobs'), ' › ', job.label || job.kind), header, body);

  function showHeader() {
    document.title = `${job.label || job.kind} · beamopt`;
    const actions = h('div', { class: 'buttons' });
    if (!FINISHED.has(job.status)) {
      actions.append(h('button', {
        type: 'button', class: 'quiet',
        onclick: async (e) => {
          e.target.disabled = true;
          try { await request('POST', `${base}/cancel`); } catch (err) { actions.append(errorBox(err)); }
        },
      }, 'Cancel job'));
    } else {
      actions.append(h('button', {
        type: 'button', class: 'quiet danger',
        onclick: async (e) => {
          if (e.target.dataset.armed !== '1') { e.target.dataset.armed = '1'; e.target.textContent = 'Really delete?'; return; }
          try { await del(base); navigate('/'); } catch (err) { actions.append(errorBox(err)); }
        },
      }, 'Delete job'));
    }
    actions.append(h('button', {
      type: 'button', class: 'quiet',
      onclick: async () => {
        try {
          const doc = await getJson(`${base}/document`);
          download(`${job.kind}-${String(job.id).slice(0, 8)}.json`, JSON.stringify(doc, null, 2));
        } catch (err) { actions.append(errorBox(err)); }
      },
    }, 'Download its document'));
    clear(header,
      h('div', { class: 'title-row' }, h('h1', {}, job.label || `${job.kind} job`), statusBadge(job.status)),
      h('dl', { class: 'meta' },
        h('div', {}, h('dt', {}, 'Kind'), h('dd', {}, job.kind)),
        h('div', {}, h('dt', {}, 'Id'), h('dd', {}, h('code', {}, job.id))),
        h('div', {}, h('dt', {}, 'Created'), h('dd', {}, time(job.created_at))),
        h('div', {}, h('dt', {}, 'Started'), h('dd', {}, time(job.started_at))),
        h('div', {}, h('dt', {}, 'Finished'), h('dd', {}, time(job.finished_at))),
        job.attempts > 1 ? h('div', {}, h('dt', {}, 'Attempts'), h('dd', {}, job.attempts)) : null),
      job.error ? h('div', { class: 'error', role: 'alert' }, h('strong', {}, 'The job failed'), h('p', {}, typeof job.error === 'string' ? job.error : (job.error.detail || JSON.stringify(job.error)))) : null,
      actions);
  }
  showHeader();

  const view = job.kind === 'sweep' ? sweepView : job.kind === 'accuracy' ? accuracyView : optimisationView;
  const handlers = view(body, job, base, query, { navigate, cleanups });

  const stream = followEvents(handlers.eventsPath || `${base}/events`, (type, data) => {
    if (type === 'status' || type === 'end') {
      const update = data && typeof data === 'object' ? (data.id ? data : { ...job, ...data }) : { ...job, status: String(data) };
      const changed = update.status !== job.status;
      job = { ...job, ...update };
      if (changed || type === 'end') showHeader();
    }
    handlers.event?.(type, data, job);
  }, { onState: (s, e) => handlers.state?.(s, e) });
  cleanups.push(() => stream.close());
  return () => { for (const c of cleanups) c(); for (const el of main.querySelectorAll('.js-plotly-plot')) purge(el); };
}

// ---------------------------------------------------------------------------------------------
// A sweep.

function sweepView(body, job, base) {
  const note = liveNote();
  const progress = h('div', {}, progressBar(job));
  const content = h('div', {});
  body.append(progress, note, content);
  let loaded = false;

  async function loadResult() {
    if (loaded) return;
    loaded = true;
    let result;
    try { result = await getJson(`${base}/result`); } catch (e) { loaded = false; clear(content, errorBox(e, { title: 'The result could not be read' })); return; }
    const axisSelect = h('select', { id: 'color-by' }, (result.axes || []).map((a) => h('option', { value: a.name }, a.name)));
    const logBox = h('input', { type: 'checkbox', id: 'log-shape', checked: true });
    const plot = h('div', { class: 'plot plot-sweep', 'data-testid': 'sweep-chart', role: 'img', 'aria-label': 'f_shape against f_cost' });
    const detail = h('div', { class: 'sweep-detail', 'aria-live': 'polite' });
    const draw = () => plotSweep(plot, result, axisSelect.value, {
      log: logBox.checked,
      onClick: (i) => showDesign(result.designs[i]),
    });
    let sweepDocument = null;
    async function showDesign(d) {
      clear(detail, h('h3', {}, d.label), h('p', {}, d.non_dominated ? 'Non-dominated.' : 'Dominated by another design of the sweep.'),
        h('ul', {}, Object.entries(d.objectives || {}).map(([k, v]) => h('li', {}, `${axisLabel(k)}: ${num(v, 4)}`))));
      if (!d.objectives) return;
      try {
        sweepDocument ??= await getJson(`${base}/document`);
        const doc = sweepDesignDocument(sweepDocument, result, d);
        // A sweep keeps the shapes of its non-dominated designs only; the others are simulated
        // again on demand, from the same document.
        const shape = d.shape || (await postJson('/v1/simulations', doc)).shape;
        detail.append(beamSvg(doc, shape, { width: Math.round(Math.min(640, Math.max(300, detail.clientWidth || 600))), testid: 'sweep-shape', title: `${d.label}: deformed shape over the target` }), legend(doc));
      } catch (e) {
        detail.append(errorBox(e, { title: 'The design could not be drawn' }));
      }
    }
    axisSelect.addEventListener('change', draw);
    logBox.addEventListener('change', draw);
    const nd = (result.designs || []).filter((d) => d.non_dominated && d.objectives);
    const kinds = result.objectives || [];
    const failed = (result.designs || []).filter((d) => d.failure);
    clear(content,
      h('dl', { class: 'stats' },
        h('div', { class: 'stat' }, h('dt', {}, 'Designs evaluated'), h('dd', {}, result.evaluated)),
        h('div', { class: 'stat' }, h('dt', {}, 'Failed'), h('dd', {}, result.failed)),
        h('div', { class: 'stat' }, h('dt', {}, 'Non-dominated'), h('dd', {}, nd.length)),
        h('div', { class: 'stat' }, h('dt', {}, 'Run time'), h('dd', {}, duration(result.elapsed_seconds)))),
      h('section', { 'aria-labelledby': 'sweep-title' },
        h('h2', { id: 'sweep-title' }, `${axisLabel('shape')} against ${axisLabel('cost')}`),
        h('div', { class: 'controls' },
          h('label', { for: 'color-by' }, 'Colour by '), axisSelect,
          h('label', { class: 'inline' }, logBox, ' logarithmic f_shape axis')),
        h('p', { class: 'help' }, 'Ringed points are non-dominated. Click a point for its objectives.'),
        plot, detail,
        h('div', { class: 'buttons' }, csvButton('Download every design (CSV)', [
          { path: `${base}/result.csv` },
          { path: `${base}/designs.csv` },
          { path: `${base}/result`, accept: 'text/csv' },
        ], `sweep-${String(job.id).slice(0, 8)}.csv`, { testid: 'download-sweep-csv' }))),
      h('section', { 'aria-labelledby': 'nd-title' },
        h('h2', { id: 'nd-title' }, 'Non-dominated designs'),
        h('div', { class: 'table-wrap' }, h('table', {},
          h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Design'), kinds.map((k) => h('th', { scope: 'col', class: 'num' }, axisLabel(k))))),
          h('tbody', {}, nd.sort((a, b) => a.objectives[kinds[0]] - b.objectives[kinds[0]]).map((d) => h('tr', { 'data-testid': 'sweep-design' },
            h('th', { scope: 'row' }, d.label), kinds.map((k) => h('td', { class: 'num' }, num(d.objectives[k], 4))))))))),
      failed.length ? h('section', {}, h('h2', {}, 'Failed designs'), h('ul', {}, failed.map((d) => h('li', {}, `${d.label}: ${d.failure}`)))) : null);
    draw();
  }
  if (job.status === 'succeeded') loadResult();

  return {
    state: (s, e) => setLive(note, s, e),
    event(type, data, current) {
      if (type === 'progress' && data) clear(progress, progressBar({ ...current, progress: data }));
      if (type === 'status' || type === 'end') clear(progress, progressBar(current));
      if ((type === 'end' || type === 'status') && current.status === 'succeeded') loadResult();
    },
  };
}

// ---------------------------------------------------------------------------------------------
// An accuracy study.

function accuracyView(body, job, base) {
  const note = liveNote();
  const progress = h('div', {}, progressBar(job));
  const content = h('div', {});
  body.append(progress, note, content);
  let loaded = false;
  async function loadResult() {
    if (loaded) return;
    loaded = true;
    try {
      const report = await getJson(`${base}/result`);
      clear(content, accuracySection(report));
    } catch (e) { loaded = false; clear(content, errorBox(e, { title: 'The result could not be read' })); }
  }
  if (job.status === 'succeeded') loadResult();
  return {
    state: (s, e) => setLive(note, s, e),
    event(type, _data, current) {
      if (type === 'status' || type === 'end') clear(progress, progressBar(current));
      if (current.status === 'succeeded') loadResult();
    },
  };
}

/** An accuracy study's plot and tables (also used on a design's page). */
export function accuracySection(report) {
  const metric = h('select', { id: 'accuracy-metric' },
    h('option', { value: 'tip' }, 'tip error / L'), h('option', { value: 'shape' }, 'f_shape relative error'), h('option', { value: 'work' }, 'f_work relative error'));
  const plot = h('div', { class: 'plot plot-accuracy', 'data-testid': 'accuracy-chart', role: 'img', 'aria-label': 'Error against time per discretisation' });
  metric.addEventListener('change', () => plotAccuracy(plot, report, { metric: metric.value }));
  const rowCells = (r) => r?.measured
    ? [h('td', {}, r.method), h('td', { class: 'num' }, r.elements), h('td', { class: 'num' }, num(r.tolerance)), h('td', { class: 'num' }, num(r.measured.errors.tip)), h('td', { class: 'num' }, num(r.measured.time_us))]
    : [h('td', { colspan: 5 }, r?.failure ? `failed: ${r.failure}` : 'none')];
  const section = h('section', { class: 'accuracy' },
    h('h2', {}, 'What accuracy costs in time'),
    h('p', { class: 'help' }, `Each point is one discretisation (method, elements, tolerance) of this scene, timed per evaluation${report.quick ? ' (a quick study: one timing run per cell)' : ''}. Diamonds (and the dotted line) are Pareto-optimal in tip error and time; stars are the named presets.`),
    h('div', { class: 'controls' }, h('label', { for: 'accuracy-metric' }, 'Error '), metric),
    plot,
    h('h3', {}, 'Presets (measured)'),
    h('div', { class: 'table-wrap' }, h('table', {},
      h('thead', {}, h('tr', {}, ['Preset', 'Path tolerance', 'Final refinements', 'Method', 'Elements', 'Tolerance', 'Tip error / L', 'Time (µs)'].map((c) => h('th', { scope: 'col' }, c)))),
      h('tbody', {}, (report.presets || []).map((p) => h('tr', {}, h('th', { scope: 'row' }, p.preset),
        h('td', { class: 'num' }, num(p.path_tolerance)), h('td', { class: 'num' }, p.final_refinements ?? ''), rowCells(p.row)))))),
    h('p', { class: 'help' }, 'All presets follow the same path (its mesh is the elements shown, its Newton tolerance the path tolerance) and solve the answer to their tolerance on the path’s mesh halved as often as the final refinements say.'),
    h('h3', {}, 'Fastest row within each preset’s bound'),
    h('div', { class: 'table-wrap' }, h('table', {},
      h('thead', {}, h('tr', {}, ['Preset', 'Bound', 'Method', 'Elements', 'Tolerance', 'Tip error / L', 'Time (µs)'].map((c) => h('th', { scope: 'col' }, c)))),
      h('tbody', {}, (report.suggestions || []).map((s) => h('tr', {}, h('th', { scope: 'row' }, s.preset), h('td', { class: 'num' }, num(s.tip_bound)), rowCells(s.row)))))));
  requestAnimationFrame(() => plotAccuracy(plot, report));
  return section;
}
