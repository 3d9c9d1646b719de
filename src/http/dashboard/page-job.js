// `/jobs/{id}`: a job, live from its event stream. An optimisation shows its Pareto front (3-D and
// the 2-D projections), hypervolume against generation and a slider over the stored generations;
// a sweep its f_shape–f_cost scatter; an accuracy study its error against time.

import {
  h, append, clear, num, value, time, duration, count, statusBadge, progressBar, errorBox, download, throttle,
  axisLabel, objectiveKinds, FINISHED, designHref, compareList, setCompareList, compareHref,
} from './util.js';
import { getJson, postJson, request, del, followEvents, jobPath, ApiError } from './api.js';
import { plotFront, plotHypervolume, plotSweep, plotAccuracy, purge, hasWebGL } from './plots.js';
import { beamSvg, legend } from './beam.js';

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
    job = await getJson(base);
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

  const stream = followEvents(`${base}/events`, (type, data) => {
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

function stat(label, testid, initial = '—') {
  const dd = h('dd', { 'data-testid': testid }, initial);
  return { el: h('div', { class: 'stat' }, h('dt', {}, label), dd), dd };
}

function liveNote() {
  return h('p', { class: 'live muted', role: 'status', 'aria-live': 'polite' }, 'Connecting to the event stream…');
}

function setLive(note, state, error) {
  note.textContent = {
    open: 'Live: updated as the job runs.',
    reconnecting: 'The event stream dropped; reconnecting…',
    ended: 'The job has finished; nothing more to follow.',
    error: `The event stream could not be read${error ? `: ${error.message}` : ''}.`,
  }[state] || '';
}

// ---------------------------------------------------------------------------------------------
// An optimisation.

function optimisationView(body, job, base, query, { navigate }) {
  const history = new Map(); // generation -> {generation, evaluations, hypervolume, front_size, elapsed_seconds}
  const fronts = new Map(); // generation -> designs
  let kinds = [];
  let latest = null;
  let shown = /^\d+$/.test(query.get('generation') || '') ? Number(query.get('generation')) : null;
  let follow = shown === null;
  let failures = count(job.progress?.failures);

  const gen = stat('Generation', 'generation', String(job.progress?.generation ?? '—'));
  const of = h('span', { class: 'muted' });
  gen.el.append(of);
  const evals = stat('Evaluations', 'evaluations', String(job.progress?.evaluations ?? '—'));
  const fails = stat('Failures', 'failures', String(failures));
  const hv = stat('Hypervolume', 'hypervolume', num(job.progress?.hypervolume));
  const size = stat('Designs on the front', 'front-size');
  const note = liveNote();

  const slider = h('input', { type: 'range', id: 'generation-slider', min: 0, max: 0, step: 1, value: 0, disabled: true, 'aria-describedby': 'generation-shown' });
  const shownLabel = h('output', { id: 'generation-shown', for: 'generation-slider' }, '—');
  const followBox = h('input', { type: 'checkbox', id: 'follow-latest', checked: follow });
  const three = h('div', { class: 'plot plot-3d', id: 'front-3d', 'aria-label': 'Pareto front in 3-D: drag to rotate' });
  const pairs = [0, 1, 2].map((i) => h('div', { class: 'plot plot-2d', id: `front-pair-${i}` }));
  const hvChart = h('div', { class: 'plot plot-hv', 'data-testid': 'hypervolume-chart', role: 'img', 'aria-label': 'Hypervolume against generation' });
  const table = h('div', { class: 'table-wrap' });
  const compareBar = h('div', { class: 'compare-bar' });
  const waiting = h('p', { class: 'muted', 'data-testid': 'waiting' }, FINISHED.has(job.status) ? 'This job stored no generation.' : 'Waiting for the first generation…');
  const noWebGL = hasWebGL() ? null : h('p', { class: 'muted' }, 'This browser cannot draw WebGL, so the 3-D view is off; the three projections below show the same front.');

  append(body,
    h('dl', { class: 'stats' }, gen.el, evals.el, fails.el, hv.el, size.el),
    note,
    h('section', { 'aria-labelledby': 'front-title' },
      h('h2', { id: 'front-title' }, 'Pareto front'),
      h('div', { class: 'slider-row' },
        h('label', { for: 'generation-slider' }, 'Generation shown'), slider, shownLabel,
        h('label', { class: 'inline' }, followBox, ' follow the latest')),
      h('p', { class: 'help' }, 'Hover a point for its objectives; click it to open the design. Drag the 3-D view to rotate it.'),
      noWebGL,
      waiting,
      h('div', { class: 'front-grid' }, three, ...pairs)),
    h('section', { 'aria-labelledby': 'hv-title' },
      h('h2', { id: 'hv-title' }, 'Hypervolume against generation'), hvChart),
    h('section', { 'aria-labelledby': 'designs-title' },
      h('h2', { id: 'designs-title' }, 'Designs of the shown front'),
      compareBar, table),
  );

  const generations = () => [...history.keys()].sort((a, b) => a - b);

  function openDesign(k) {
    navigate(designHref(job.id, k, shown));
  }

  function updateStats() {
    const last = latest !== null ? history.get(latest) : null;
    gen.dd.textContent = String(last?.generation ?? job.progress?.generation ?? '—');
    of.textContent = job.progress?.generations ? ` of ${job.progress.generations}` : '';
    evals.dd.textContent = String(last?.evaluations ?? job.progress?.evaluations ?? '—');
    fails.dd.textContent = String(failures);
    hv.dd.textContent = num(last?.hypervolume ?? job.progress?.hypervolume, 4);
    size.dd.textContent = last?.front_size !== undefined ? String(last.front_size) : '—';
  }

  function updateSlider() {
    const list = generations();
    slider.disabled = list.length < 2;
    slider.max = String(Math.max(0, list.length - 1));
    if (follow && list.length) shown = list.at(-1);
    const index = Math.max(0, list.indexOf(shown));
    slider.value = String(index);
    slider.setAttribute('aria-valuetext', `generation ${shown ?? '—'}`);
    shownLabel.textContent = shown === null ? '—' : `${shown}${shown === list.at(-1) ? ' (latest)' : ''}`;
  }

  async function frontOf(g) {
    if (fronts.has(g)) return fronts.get(g);
    const front = await getJson(`${base}/front?generation=${encodeURIComponent(g)}`);
    if (!kinds.length) kinds = objectiveKinds(front);
    fronts.set(g, front.designs || []);
    return front.designs || [];
  }

  let drawing = 0;
  async function drawFront() {
    const mine = ++drawing;
    if (shown === null) return;
    let designs;
    try { designs = await frontOf(shown); } catch (e) { clear(table, errorBox(e)); return; }
    if (mine !== drawing) return;
    if (!kinds.length && designs.length) kinds = Object.keys(designs[0].objectives || {});
    plotFront({ three, pairs }, kinds, designs, { onClick: openDesign });
    drawTable(designs);
  }

  function drawTable(designs) {
    const picked = new Set(compareList().filter((d) => d.job === job.id).map((d) => `${d.k}:${d.generation}`));
    const varNames = [...new Set(designs.flatMap((d) => Object.keys(d.variables || {})))];
    const rows = designs.map((d) => {
      const box = h('input', {
        type: 'checkbox', 'aria-label': `compare design ${d.k}`, checked: picked.has(`${d.k}:${shown}`),
        onchange: (e) => toggleCompare(d.k, e.target.checked, e.target),
      });
      const row = h('tr', { 'data-testid': 'front-point', 'data-k': d.k, class: 'clickable' },
        h('td', {}, box),
        h('th', { scope: 'row' }, h('a', { href: designHref(job.id, d.k, shown) }, `design ${d.k}`)),
        kinds.map((k) => h('td', { class: 'num' }, num(d.objectives?.[k], 4))),
        h('td', { class: 'vars' }, varNames.map((n) => h('span', { class: 'var' }, `${n} = ${value(d.variables?.[n])}`))));
      row.addEventListener('click', (e) => {
        if (e.target.closest('a, input, button, label')) return;
        openDesign(d.k);
      });
      return row;
    });
    clear(table, h('table', { class: 'front' },
      h('caption', { class: 'visually-hidden' }, `Designs of generation ${shown}, by the first objective`),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Compare'), h('th', { scope: 'col' }, 'Design'),
        kinds.map((k) => h('th', { scope: 'col', class: 'num' }, axisLabel(k))), h('th', { scope: 'col' }, 'Variables'))),
      h('tbody', {}, rows)));
    drawCompareBar();
  }

  function toggleCompare(k, on, box) {
    let list = compareList().filter((d) => !(d.job === job.id && d.k === k && d.generation === shown));
    if (on) {
      if (list.length >= 4) { box.checked = false; clear(compareBar, h('p', { role: 'alert' }, 'At most four designs can be compared; untick one first.')); return; }
      list.push({ job: job.id, k, generation: shown });
    }
    setCompareList(list);
    drawCompareBar();
  }

  function drawCompareBar() {
    const list = compareList();
    clear(compareBar, list.length
      ? [h('span', {}, `${list.length} of 4 designs picked for comparison. `), h('a', { href: compareHref(list), class: 'button' }, 'Compare them')]
      : h('span', { class: 'muted' }, 'Tick up to four designs to compare them side by side.'));
  }

  // Numbers update four times a second; the plots (the 3-D one is costly) at most once a second
  // while generations stream in, and at once when the slider moves.
  const drawPlots = () => {
    plotHypervolume(hvChart, generations().map((g) => history.get(g)), shown, kinds);
    drawFront();
  };
  const plotsSoon = throttle(drawPlots, 1000);
  const plotsNow = throttle(drawPlots, 60);
  const numbers = throttle(() => {
    waiting.hidden = history.size > 0;
    updateStats();
    updateSlider();
  }, 250);
  const redraw = ({ now = false } = {}) => {
    numbers();
    (now ? plotsNow : plotsSoon)();
  };

  slider.addEventListener('input', () => {
    const list = generations();
    shown = list[Number(slider.value)] ?? shown;
    follow = shown === list.at(-1) && followBox.checked;
    if (shown !== list.at(-1)) followBox.checked = false;
    const url = new URL(location.href);
    url.searchParams.set('generation', String(shown));
    window.history.replaceState(null, '', url);
    redraw({ now: true });
  });
  followBox.addEventListener('change', () => {
    follow = followBox.checked;
    if (follow) {
      const url = new URL(location.href);
      url.searchParams.delete('generation');
      window.history.replaceState(null, '', url);
    }
    redraw({ now: true });
  });

  function addGeneration(g) {
    const entry = { ...(history.get(g.generation) || {}), ...g };
    history.set(g.generation, entry);
    if (latest === null || g.generation >= latest) latest = g.generation;
  }

  // The objectives in the document's order (an event's designs name them in no particular order).
  getJson(`${base}/document`).then((doc) => {
    const list = Array.isArray(doc?.objectives) ? doc.objectives.map((o) => o?.kind).filter(Boolean) : [];
    if (list.length) { kinds = list; redraw(); }
  }, () => {});

  // What is stored already; the event stream then replays and continues it.
  (async () => {
    try {
      const list = await getJson(`${base}/generations`);
      for (const g of Array.isArray(list) ? list : list.generations || []) addGeneration(g);
      if (!generations().length) return;
      redraw();
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 404)) clear(table, errorBox(e, { title: 'The generations could not be read' }));
    }
  })();
  updateStats();
  drawCompareBar();

  return {
    state: (s, e) => setLive(note, s, e),
    event(type, data, current) {
      job = current;
      if (type === 'generation' && data && typeof data === 'object') {
        const front = Array.isArray(data.front) ? data.front : null;
        addGeneration({
          generation: data.generation, evaluations: data.evaluations, hypervolume: data.hypervolume,
          ...(front ? { front_size: front.length } : {}),
          ...(data.elapsed_seconds !== undefined ? { elapsed_seconds: data.elapsed_seconds } : {}),
        });
        if (data.failures !== undefined) failures = count(data.failures);
        if (front) {
          fronts.set(data.generation, front);
          if (!kinds.length && Array.isArray(data.objectives)) kinds = data.objectives.map(String);
        }
        redraw();
      } else if (type === 'status' || type === 'end') {
        if (job.progress?.failures !== undefined) failures = count(job.progress.failures);
        redraw();
      }
    },
  };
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
        plot, detail),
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
