// An optimisation's job page: its numbers, the Pareto front of the shown generation (3-D, the 2-D
// projections, parallel coordinates), a slider over the stored generations, hypervolume against
// generation, the priorities form and its ranked short list, the designs as a paged table, CSV
// downloads and a comparison with other jobs of the same problem.
//
// The page follows the job with the summary stream (`events?front=none`) and fetches only the
// front it shows (one request at a time, the latest wanted next), so a population of 10,000 costs
// a few hundred bytes per generation until a front is drawn. A service whose events still carry
// whole fronts works too: the front of the latest generation is then kept from its event.

import { h, append, clear, num, count, errorBox, throttle, timing, objectiveKinds, axisLabel, FINISHED, designHref } from './util.js';
import { getJson, postJson, ApiError } from './api.js';
import { plotProjections, plotFront3d, plotHypervolume, prepareFront, hasWebGL } from './plots.js';
import { parallelPlot } from './plot-parallel.js';
import { designTable } from './front-table.js';
import { prioritiesForm } from './priorities.js';
import { csvButton } from './exports.js';
import { sameProblemJobs } from './page-compare-jobs.js';
import { stat, liveNote, setLive } from './live.js';

/** Fronts kept in memory (each may be megabytes at population 10,000). */
const FRONTS_KEPT = 4;

/**
 * While the slider moves, a step redraws the projections and the table only; the 3-D view, the
 * parallel coordinates and the hypervolume chart (in a software-rendered browser most of a step's
 * time at 10,000 designs) catch up once the slider has rested this long.
 */
const SLIDER_REST_MS = 250;

/** Runs `fn` when the browser is idle (soon, where it cannot tell). */
const whenIdle = (fn) => (window.requestIdleCallback ? requestIdleCallback(fn, { timeout: 2000 }) : setTimeout(fn, 50));

/** The parallel plot's robustness axis: f_shape's standard deviation under the problem's scatter. */
const ROBUSTNESS = 'σ(f_shape)';

/**
 * The standard deviation of f_shape (else of the first objective) of a design under its
 * document's scatter, by first order (one solve); by the document's own method where first
 * order cannot differentiate an input.
 */
async function spreadOf(document) {
  let result;
  try {
    result = await postJson('/v1/simulations', { ...document, uncertainty: { ...document.uncertainty, method: 'first_order' } });
  } catch (e) {
    if (!(e instanceof ApiError) || e.status !== 422) throw e;
    result = await postJson('/v1/simulations', document);
  }
  const objectives = result.uncertainty?.objectives || {};
  return (objectives.shape || Object.values(objectives)[0])?.std;
}

export function optimisationView(body, job, base, query, { navigate }) {
  const history = new Map(); // generation -> {generation, evaluations, hypervolume, front_size, elapsed_seconds}
  const fronts = new Map(); // generation -> designs, the most recently used last
  let kinds = [];
  let latest = null;
  let shown = /^\d+$/.test(query.get('generation') || '') ? Number(query.get('generation')) : null;
  let follow = shown === null;
  let failures = count(job.progress?.failures);
  let current = { generation: null, designs: [] }; // the front drawn
  let visible = null; // indices into current.designs inside every brush (null: all)
  let shortList = { generation: null, ks: new Set() };
  let streamEnded = false;
  const reading = new Map(); // generation -> the promise of its front, while it is read

  // The latest front is asked for first, before the page is built (50–100 ms of a loaded
  // browser's time, during which the front is on its way), and read while the generations and the
  // event stream are.
  if (follow && job.progress?.generation) frontOf(job.progress.generation).catch(() => {});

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
  const grid = h('div', { class: 'front-grid', 'data-testid': 'front-plots' }, three, ...pairs);
  const parallelEl = h('div', { class: 'plot plot-parallel', 'data-testid': 'parallel-coordinates', role: 'img', 'aria-label': 'Parallel coordinates of the shown front: drag along an axis to keep a range' });
  const colourBy = h('select', { id: 'parallel-colour' });
  const clearBrushes = h('button', { type: 'button', class: 'quiet', 'data-testid': 'clear-brushes' }, 'Clear the brushed ranges');
  // Shown when the job's problem has an uncertainty block: one analysis per design, on request.
  const robustButton = h('button', { type: 'button', class: 'quiet', 'data-testid': 'colour-robustness', hidden: true, title: 'Analyse every design of the shown front under the problem’s scatter (first order, one simulation each) and add its σ(f_shape) as an axis' }, 'Colour by robustness');
  const robustness = new Map(); // generation -> Map(k -> σ(f_shape))
  let uncertaintyChecked = false;
  const hvChart = h('div', { class: 'plot plot-hv', 'data-testid': 'hypervolume-chart', role: 'img', 'aria-label': 'Hypervolume against generation' });
  const tableWrap = h('div', {});
  const compareBar = h('div', { class: 'compare-bar' });
  const frontError = h('div', {});
  const waiting = h('p', { class: 'muted', 'data-testid': 'waiting' }, FINISHED.has(job.status) ? 'This job stored no generation.' : 'Waiting for the first generation…');
  const noWebGL = hasWebGL() ? null : h('p', { class: 'muted' }, 'This browser cannot draw WebGL, so the 3-D view is off; the three projections below show the same front.');
  const prioritiesEl = h('div', {});
  const otherJobs = h('details', { class: 'other-jobs' }, h('summary', {}, 'Compare with other jobs of this problem'));

  const id8 = String(job.id).slice(0, 8);
  const downloads = h('div', { class: 'buttons' },
    csvButton('Download the shown front (CSV)', () => [
      { path: `${base}/front.csv?generation=${shown}` },
      { path: `${base}/front?generation=${shown}`, accept: 'text/csv' },
    ], () => `front-${id8}-generation-${shown}.csv`, { testid: 'download-front-csv' }),
    csvButton('Download the hypervolume history (CSV)', [
      { path: `${base}/generations.csv` },
      { path: `${base}/generations`, accept: 'text/csv' },
    ], `generations-${id8}.csv`, { testid: 'download-generations-csv' }));

  append(body,
    h('dl', { class: 'stats' }, gen.el, evals.el, fails.el, hv.el, size.el),
    note,
    h('section', { 'aria-labelledby': 'front-title' },
      h('h2', { id: 'front-title' }, 'Pareto front'),
      h('div', { class: 'slider-row' },
        h('label', { for: 'generation-slider' }, 'Generation shown'), slider, shownLabel,
        h('label', { class: 'inline' }, followBox, ' follow the latest')),
      h('p', { class: 'help' }, 'Hover a point for its objectives; click it to open the design. Drag the 3-D view to rotate it. Red points are the ranked short list.'),
      noWebGL,
      waiting,
      frontError,
      grid),
    h('section', { 'aria-labelledby': 'parallel-title' },
      h('h2', { id: 'parallel-title' }, 'Objectives and variables in parallel'),
      h('div', { class: 'controls' }, h('label', { for: 'parallel-colour' }, 'Colour by '), colourBy, ' ', clearBrushes, ' ', robustButton),
      h('p', { class: 'help' }, 'One axis per objective and per variable. Drag along an axis to keep only the designs in that range (again on another axis to narrow it further, click the axis outside the range to drop it): the plots above and the table below follow. The ranked short list is drawn in red on top.'),
      parallelEl),
    h('section', { 'aria-labelledby': 'priorities-title' },
      h('h2', { id: 'priorities-title' }, 'Choose by your priorities'),
      prioritiesEl),
    h('section', { 'aria-labelledby': 'hv-title' },
      h('h2', { id: 'hv-title' }, 'Hypervolume against generation'), hvChart),
    h('section', { 'aria-labelledby': 'designs-title' },
      h('h2', { id: 'designs-title' }, 'Designs of the shown front'),
      compareBar, tableWrap, downloads),
    otherJobs,
  );

  const generations = () => [...history.keys()].sort((a, b) => a - b);
  const openDesign = (k) => navigate(designHref(job.id, k, shown));
  const table = designTable(tableWrap, compareBar, { jobId: job.id, openDesign });
  const highlight = () => (shortList.generation === current.generation ? shortList.ks : new Set());

  const parallel = parallelPlot(parallelEl, {
    onFilter: (v) => { visible = v; filteredSoon(); },
  });
  clearBrushes.addEventListener('click', () => parallel.clear());
  colourBy.addEventListener('change', () => drawParallel());
  robustButton.addEventListener('click', async () => {
    const { generation, designs } = current;
    robustButton.disabled = true;
    const values = new Map();
    try {
      const g = generation !== null ? `?generation=${generation}` : '';
      for (const [i, d] of designs.entries()) {
        robustButton.textContent = `Analysing design ${i + 1} of ${designs.length}…`;
        values.set(d.k, await spreadOf(await getJson(`${base}/designs/${d.k}/document${g}`)));
      }
      robustness.set(generation, values);
      if (![...colourBy.options].some((o) => o.value === ROBUSTNESS)) colourBy.append(h('option', { value: ROBUSTNESS }, ROBUSTNESS));
      colourBy.value = ROBUSTNESS;
      robustButton.textContent = `Coloured by robustness (generation ${generation})`;
      await drawParallel();
    } catch (e) {
      robustButton.textContent = 'Colour by robustness';
      clear(frontError, errorBox(e, { title: 'The designs could not be analysed under scatter' }));
    } finally {
      robustButton.disabled = false;
    }
  });

  const priorities = prioritiesForm(prioritiesEl, {
    jobId: job.id, base, generation: () => shown,
    onShortList: (ks, g) => {
      shortList = { generation: g, ks };
      drawParallel();
    },
  });

  function setKinds(next) {
    if (!next.length) return;
    kinds = next;
    priorities.setKinds(kinds);
    if (colourBy.options.length !== kinds.length) {
      clear(colourBy, kinds.map((k) => h('option', { value: k }, axisLabel(k))));
    }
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
    followLatest();
    const index = Math.max(0, list.indexOf(shown));
    slider.value = String(index);
    slider.setAttribute('aria-valuetext', `generation ${shown ?? '—'}`);
    shownLabel.textContent = shown === null ? '—' : `${shown}${shown === list.at(-1) ? ' (latest)' : ''}`;
  }

  function keepFront(g, designs) {
    fronts.delete(g);
    fronts.set(g, designs);
    while (fronts.size > FRONTS_KEPT) fronts.delete(fronts.keys().next().value);
  }

  function frontOf(g, signal) {
    if (fronts.has(g)) { const designs = fronts.get(g); keepFront(g, designs); return Promise.resolve(designs); }
    if (!reading.has(g)) {
      const fetched = timing();
      reading.set(g, getJson(`${base}/front?generation=${encodeURIComponent(g)}`, { signal }).then((front) => {
        fetched(`front requested to parsed (generation ${g})`);
        if (!kinds.length) setKinds(objectiveKinds(front));
        keepFront(g, front.designs || []);
        return front.designs || [];
      }).finally(() => reading.delete(g)));
    }
    return reading.get(g);
  }

  // One front request at a time; only the latest wish is drawn next.
  let inFlight = null;
  let again = false;
  async function drawFront() {
    if (shown === null) return;
    // While the stream replays a job's stored generations, the latest is known already (and its
    // front being read): drawing each older one on the way would only delay it.
    if (follow && !streamEnded && job.progress?.generation > shown) return;
    if (inFlight) {
      // Following a running job, the drawing in progress is finished first (aborting it each
      // generation could starve it); a slider moved elsewhere does not wait for it.
      if (inFlight.generation !== shown && !follow) inFlight.controller.abort();
      again = true;
      return;
    }
    const g = shown;
    inFlight = { generation: g, controller: new AbortController() };
    try {
      const read = timing();
      const designs = await frontOf(g, inFlight.controller.signal);
      read(`front read (generation ${g})`);
      if (!kinds.length && designs.length) setKinds(Object.keys(designs[0].objectives || {}));
      if (g === shown && (current.generation !== g || current.designs !== designs)) {
        current = { generation: g, designs };
        clear(frontError);
        await drawParallel();
      }
      // On the slider (or once the job is over, the slider's likely next stop), the generations
      // either side are read ahead, so the next step draws at once.
      if (!follow || FINISHED.has(job.status)) {
        const list = generations();
        const at = list.indexOf(g);
        for (const next of [list[at - 1], list[at + 1]]) {
          if (next === undefined || reading.has(next)) continue;
          frontOf(next).then((designs) => whenIdle(() => prepareFront(kinds, designs))).catch(() => {});
        }
      }
    } catch (e) {
      if (e.name !== 'AbortError') clear(frontError, errorBox(e, { title: `The front of generation ${g} could not be read` }));
    } finally {
      inFlight = null;
      // Through drawPlots, so that the hypervolume chart (skipped while this drawing was under way) follows.
      if (again) { again = false; drawPlots(); }
    }
  }

  /** Parallel coordinates, then (with its brushes applied) the front's plots and table. */
  async function drawParallel() {
    if (!current.designs.length && current.generation === null) return;
    if (current.designs.length) {
      if (!uncertaintyChecked) {
        uncertaintyChecked = true;
        const g = current.generation !== null ? `?generation=${current.generation}` : '';
        getJson(`${base}/designs/${current.designs[0].k}/document${g}`)
          .then((doc) => { robustButton.hidden = !doc?.uncertainty; })
          .catch(() => {});
      }
      // With robustness analysed for this generation, one more axis: σ(f_shape) under scatter.
      const spreads = robustness.get(current.generation);
      const designs = spreads
        ? current.designs.map((d) => ({ ...d, objectives: { ...d.objectives, [ROBUSTNESS]: spreads.get(d.k) } }))
        : current.designs;
      // Painted with the other slow views, after the projections (drawSettled).
      visible = parallel.draw(designs, spreads ? [...kinds, ROBUSTNESS] : kinds, { colourBy: colourBy.value || kinds[0], highlight: highlight(), paint: false });
    } else {
      visible = null;
    }
    await drawFiltered();
  }

  /** The designs drawn: those inside every brush, and the short list whether or not it is. */
  function subsetShown() {
    const { designs } = current;
    const marked = highlight();
    return visible
      ? [...visible.map((i) => designs[i]), ...designs.filter((d, i) => marked.has(d.k) && !visible.includes(i))]
      : designs;
  }

  // A slider step's timings: from the slider's move to the projections drawn (`slider step`) and
  // to every view of the front drawn (`slider to a settled page`).
  let sliderTiming = null;
  let sliderMovedAt = -Infinity;
  const sliding = () => performance.now() - sliderMovedAt < SLIDER_REST_MS;
  let restTimer = null;
  function settleWhenRested() {
    clearTimeout(restTimer);
    restTimer = setTimeout(() => {
      restTimer = null;
      if (sliding()) settleWhenRested(); else drawSettled();
    }, SLIDER_REST_MS);
  }

  let subset = []; // the designs of the projections, for the 3-D view to draw the same
  /** The table and the projections of the shown front; the slower views follow unless the slider moves. */
  async function drawFiltered() {
    const { designs, generation } = current;
    subset = subsetShown();
    const tableTime = timing();
    table.show({ designs, kinds, generation, visible });
    tableTime('design table');
    const projections = timing();
    await plotProjections(pairs, kinds, subset, { onClick: openDesign, highlight: highlight() });
    projections(`front projections (${subset.length} points)`);
    grid.dataset.projected = String(generation);
    sliderTiming?.projected?.(`slider step (generation ${generation})`);
    if (sliderTiming) sliderTiming.projected = null;
    if (sliding()) settleWhenRested(); else await drawSettled();
  }
  const filteredSoon = throttle(drawFiltered, 120);

  /**
   * The 3-D view, the parallel coordinates and the hypervolume chart of the shown front, once
   * the projections are painted (a task after the next frame): on screen first.
   */
  async function drawSettled() {
    await new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
    const { generation } = current;
    const drawn = subset;
    if (generation === null) return;
    const parallelTime = timing();
    parallel.paint();
    parallelTime(`parallel coordinates (${current.designs.length} lines)`);
    const three3d = timing();
    await plotFront3d(three, kinds, drawn, { onClick: openDesign, highlight: highlight() });
    three3d(`front in 3-D (${drawn.length} points)`);
    drawHypervolume();
    // The whole front (3-D too) is drawn for this generation.
    grid.dataset.generation = String(generation);
    grid.dataset.points = String(drawn.length);
    if (sliderTiming && !sliding()) {
      sliderTiming.settled(`slider to a settled page (generation ${generation})`);
      sliderTiming = null;
    }
  }

  let hypervolumeDrawn = null; // what the chart shows: the shown generation and the history's size
  function drawHypervolume() {
    const what = `${shown} ${history.size} ${kinds.join()} ${latest !== null ? history.get(latest)?.hypervolume : ''}`;
    if (what === hypervolumeDrawn) return;
    hypervolumeDrawn = what;
    const hvTime = timing();
    plotHypervolume(hvChart, generations().map((g) => history.get(g)), shown, kinds);
    hvTime('hypervolume chart');
  }

  // Numbers update four times a second; the plots (the 3-D one is costly) at most once a second
  // while generations stream in, and at once when the slider moves.
  // The front first: the hypervolume chart, lower on the page, waits for it (drawSettled draws
  // it after the front; here it is drawn when no front is being drawn: at the page's start it
  // would hold up the first projections by the plotting library's first chart, 0.6 s here).
  const drawPlots = () => drawFront().finally(() => { if (!sliding() && !inFlight) drawHypervolume(); });
  const plotsSoon = throttle(drawPlots, 1000);
  const plotsNow = throttle(drawPlots, 30);
  const numbers = throttle(() => {
    waiting.hidden = history.size > 0;
    updateStats();
    updateSlider();
  }, 250);
  // Following, the latest generation is the one shown as soon as it is known (the numbers,
  // throttled, may come after the plots).
  function followLatest() {
    if (follow && latest !== null) shown = latest;
  }
  const redraw = ({ now = false } = {}) => {
    followLatest();
    numbers();
    (now ? plotsNow : plotsSoon)();
  };

  slider.addEventListener('input', () => {
    sliderMovedAt = performance.now();
    sliderTiming = { projected: timing(), settled: timing() };
    const list = generations();
    shown = list[Number(slider.value)] ?? shown;
    follow = shown === list.at(-1) && followBox.checked;
    if (shown !== list.at(-1)) followBox.checked = false;
    shownLabel.textContent = `${shown}${shown === list.at(-1) ? ' (latest)' : ''}`;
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
    if (list.length) { setKinds(list); redraw(); }
  }, () => {});


  // What is stored already; the event stream then replays and continues it.
  (async () => {
    try {
      const list = await getJson(`${base}/generations`);
      for (const g of Array.isArray(list) ? list : list.generations || []) addGeneration(g);
      if (!generations().length) return;
      redraw({ now: true });
    } catch (e) {
      if (!(e instanceof ApiError && e.status === 404)) clear(frontError, errorBox(e, { title: 'The generations could not be read' }));
    }
  })();
  updateStats();

  otherJobs.addEventListener('toggle', () => {
    if (otherJobs.open && !otherJobs.dataset.loaded) {
      otherJobs.dataset.loaded = '1';
      sameProblemJobs(job).then((el) => otherJobs.append(el), (e) => otherJobs.append(errorBox(e)));
    }
  });

  return {
    eventsPath: `${base}/events?front=none`,
    state: (s, e) => setLive(note, s, e),
    event(type, data, currentJob) {
      job = currentJob;
      if (type === 'generation' && data && typeof data === 'object') {
        // A summary (`front=none`) names the front's size; a full event carries the front itself.
        const front = Array.isArray(data.front) ? data.front : null;
        addGeneration({
          generation: data.generation, evaluations: data.evaluations, hypervolume: data.hypervolume,
          ...(front ? { front_size: front.length } : {}),
          ...(data.front_size !== undefined ? { front_size: data.front_size } : {}),
          ...(data.elapsed_seconds !== undefined ? { elapsed_seconds: data.elapsed_seconds } : {}),
        });
        if (data.failures !== undefined) failures = count(data.failures);
        if (front && data.generation === latest) {
          keepFront(data.generation, front);
          if (!kinds.length && Array.isArray(data.objectives)) setKinds(data.objectives.map(String));
        }
        redraw();
      } else if (type === 'status' || type === 'end') {
        if (type === 'end') streamEnded = true;
        if (job.progress?.failures !== undefined) failures = count(job.progress.failures);
        redraw();
      }
    },
  };
}
