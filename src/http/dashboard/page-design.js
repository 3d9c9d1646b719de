// `/jobs/{id}/designs/{k}`: one design of a front, simulated in full: its deformed shape over the
// target, a slider through the load steps of its actuation path, its variables, objectives and
// stability events, its simulation document, and an accuracy study of it on request.

import {
  h, append, clear, num, value, axisLabel, errorBox, download, compareList, setCompareList, compareHref,
  designHref, FINISHED, progressBar, statusBadge, throttle, orderedObjectives,
} from './util.js';
import { getJson, postJson, jobPath, ApiError } from './api.js';
import { beamSvg, beamLength, legend, segmentsOf } from './beam.js';
import { accuracySection } from './page-job.js';

/** The default actuation path of the model when a scene names none. */
const DEFAULT_STAGES = ['mechanical loads', 'magnetic field', 'electric field'];

export function stageName(document, stage) {
  const sequence = document?.scene?.sequence;
  if (Array.isArray(sequence) && sequence[stage]) {
    const ramp = sequence[stage].ramp;
    return Array.isArray(ramp) ? ramp.join(', ').replaceAll('_', ' ') : `stage ${stage}`;
  }
  return DEFAULT_STAGES[stage] || `stage ${stage}`;
}

/** The model's default actuation path, for a scene that names none (model.md). */
const DEFAULT_SEQUENCE = [
  { ramp: ['tip_force', 'tip_moment', 'gravity'], steps: 1 },
  { ramp: ['magnetic_field'], steps: 15 },
  { ramp: ['electric_field'], steps: 15 },
];

function scaled(value, f) {
  if (typeof value === 'number') return value * f;
  if (Array.isArray(value)) return value.map((v) => (typeof v === 'number' ? v * f : v));
  if (value && typeof value === 'object' && typeof value.strength === 'number') return { ...value, strength: value.strength * f };
  return value;
}

/**
 * The simulation document stopped at a load step: the stages before `stage` complete, `stage`
 * ramped to `fraction` of its loads in as many of its increments, later loads not applied yet.
 */
export function partialDocument(doc, stage, fraction) {
  const out = structuredClone(doc);
  const scene = out.scene || (out.scene = {});
  const sequence = Array.isArray(scene.sequence) && scene.sequence.length ? scene.sequence : DEFAULT_SEQUENCE;
  sequence.forEach((s, i) => {
    for (const name of s.ramp || []) {
      if (i > stage) delete scene[name];
      else if (i === stage && scene[name] !== undefined) scene[name] = scaled(scene[name], fraction);
    }
  });
  scene.sequence = sequence.slice(0, stage + 1).map((s, i) => (i === stage ? { ...s, steps: Math.max(1, Math.round((s.steps || 1) * fraction)) } : s));
  delete out.objectives;
  out.output = { ...(out.output || {}), every_step: false };
  return out;
}

/** Loads design `k` of job `id` (at `generation`, if given): result, document, and its front entry. */
export async function loadDesign(id, k, generation) {
  const base = jobPath(id);
  const g = /^\d+$/.test(String(generation ?? '')) ? `?generation=${generation}` : '';
  const [result, document, front, job] = await Promise.all([
    getJson(`${base}/designs/${k}${g}`),
    getJson(`${base}/designs/${k}/document${g}`),
    getJson(`${base}/front${g}`).catch(() => null),
    getJson(base).catch(() => null),
  ]);
  const entry = front?.designs?.find((d) => Number(d.k) === Number(k)) || null;
  return { result, document, entry, front, job };
}

export async function render(main, [id, k], query) {
  const generation = /^\d+$/.test(query.get('generation') || '') ? query.get('generation') : null;
  document.title = `Design ${k} · beamopt`;
  let data;
  try {
    data = await loadDesign(id, k, generation);
  } catch (e) {
    if (e instanceof ApiError && e.status === 404) {
      main.append(h('h1', {}, 'No such design'), h('p', {}, `Job ${id} has no design ${k}${generation ? ` in generation ${generation}` : ''}. `, h('a', { href: `/jobs/${encodeURIComponent(id)}` }, 'Back to the job')));
      return null;
    }
    throw e;
  }
  const { result, document: doc, entry, front, job } = data;
  const shownGeneration = generation ?? result.generation ?? front?.generation;
  const cleanups = [];

  const jobName = job?.label || job?.kind || 'job';
  append(main,
    h('p', { class: 'crumbs' }, h('a', { href: '/' }, 'Jobs'), ' › ', h('a', { href: `/jobs/${encodeURIComponent(id)}${generation ? `?generation=${generation}` : ''}` }, jobName), ' › ', `design ${k}`),
    h('div', { class: 'title-row' }, h('h1', {}, `Design ${k}`),
      shownGeneration !== undefined && shownGeneration !== null ? h('span', { class: 'muted' }, `generation ${shownGeneration}`) : null),
  );

  // The shape and the load steps.
  const steps = Array.isArray(result.steps) ? result.steps : [];
  const figure = h('div', { class: 'figure' });
  const stepInfo = h('p', { class: 'step-info', id: 'step-info', 'aria-live': 'polite' });
  const slider = steps.length
    ? h('input', { type: 'range', id: 'step-slider', min: 0, max: steps.length - 1, step: 1, value: steps.length - 1, 'aria-describedby': 'step-info' })
    : null;
  const tips = steps.map((s) => [s.tip?.x ?? 0, s.tip?.z ?? 0]);
  // The shape at a load step: the final one is the result's; an earlier one is simulated on
  // demand (POST /v1/simulations) from the same document stopped at that step of the path.
  const shapes = new Map();
  if (steps.length) shapes.set(steps.length - 1, result.shape);
  const pending = new Set();
  const mismatched = new Map();
  let lastDrawn = result.shape;
  const fetchShape = throttle(async (i) => {
    if (shapes.has(i) || pending.has(i)) return;
    pending.add(i);
    try {
      const partial = await postJson('/v1/simulations', partialDocument(doc, steps[i].stage, steps[i].fraction));
      shapes.set(i, partial.shape);
      const t = steps[i].tip;
      const length = beamLength(doc);
      if (partial.tip && t && Math.hypot(partial.tip.x - t.x, partial.tip.z - t.z) > 1e-3 * length) {
        mismatched.set(i, partial.tip);
      }
    } catch (e) {
      shapes.set(i, null);
      console.warn(`load step ${i + 1}: ${e.message}`);
    } finally {
      pending.delete(i);
    }
    if (slider && Number(slider.value) === i) drawStep();
  }, 120);
  function drawStep() {
    const i = slider ? Number(slider.value) : -1;
    const step = i >= 0 ? steps[i] : null;
    let shape = result.shape;
    let drawn = 'final';
    if (step && i < steps.length - 1) {
      if (step.shape) { shape = step.shape; drawn = 'step'; }
      else if (shapes.get(i)) { shape = shapes.get(i); drawn = 'step'; }
      else if (shapes.has(i)) { shape = result.shape; drawn = 'failed'; }
      else { shape = lastDrawn; drawn = 'pending'; fetchShape(i); }
    }
    lastDrawn = shape;
    // The spread of the tip belongs to the final state: shown there only.
    const final = !step || i === steps.length - 1;
    const svg = beamSvg(doc, shape, {
      width: Math.round(Math.max(300, Math.min(900, figure.clientWidth || 640))),
      tipPath: tips.length > 1 ? tips.slice(0, i + 1) : null,
      marker: step ? tips[i] : null,
      title: `Design ${k}: deformed shape over the target${step ? `, load step ${i + 1}` : ''}`,
      extra: spread ? [...tips, ...spreadCorners(spread)] : tips,
      tipSpread: final ? spread : null,
    });
    svg.dataset.step = String(i + 1);
    svg.dataset.drawn = drawn;
    clear(figure, svg);
    if (step) {
      clear(stepInfo,
        h('strong', {}, `Load step ${i + 1} of ${steps.length}`), `: ${stageName(doc, step.stage)} at ${num(100 * step.fraction, 3)} %`,
        `, tip at (${num(step.tip.x * 1000, 4)}, ${num(step.tip.z * 1000, 4)}) mm, ${num(step.tip.angle_deg, 4)}°`,
        step.stable === false ? h('span', { class: 'badge status-failed' }, 'unstable') : h('span', { class: 'badge status-succeeded' }, 'stable'),
        `, ${step.newton_iterations ?? '—'} Newton iterations.`,
        { pending: ' Simulating the shape at this step…', failed: ' The shape at this step could not be simulated; drawn: the final shape.' }[drawn] || '',
        mismatched.has(i) ? h('span', { class: 'warn' }, ` Re-simulated to this step, the tip ends at (${num(mismatched.get(i).x * 1000, 4)}, ${num(mismatched.get(i).z * 1000, 4)}) mm: the solver took another branch, so the drawing may differ from the path.`) : '');
    }
  }

  const spread = tipSpreadOf(result.uncertainty);
  const objectives = result.objectives || entry?.objectives || {};
  const tip = result.tip || entry?.tip;
  const variables = result.variables || entry?.variables || {};
  const events = Array.isArray(result.events) ? result.events : [];
  const compareButton = h('button', { type: 'button', class: 'quiet', 'aria-pressed': 'false' });
  const compareLink = h('span', {});
  const me = { job: id, k: Number(k), generation: shownGeneration !== undefined && shownGeneration !== null ? Number(shownGeneration) : undefined };
  const same = (d) => d.job === me.job && d.k === me.k && d.generation === me.generation;
  function drawCompare() {
    const list = compareList();
    const picked = list.some(same);
    compareButton.textContent = picked ? 'Remove from comparison' : 'Add to comparison';
    compareButton.setAttribute('aria-pressed', String(picked));
    compareButton.disabled = !picked && list.length >= 4;
    clear(compareLink, list.length ? h('a', { href: compareHref(list) }, `Compare ${list.length} design${list.length > 1 ? 's' : ''}`) : null);
  }
  compareButton.addEventListener('click', () => {
    const list = compareList();
    setCompareList(list.some(same) ? list.filter((d) => !same(d)) : [...list, me]);
    drawCompare();
  });
  drawCompare();

  const accuracy = h('div', { class: 'accuracy-area' });
  const accuracyButton = h('button', { type: 'button', class: 'primary', 'data-testid': 'run-accuracy' }, 'Run an accuracy study on this design');
  accuracyButton.addEventListener('click', () => runAccuracy(doc, accuracy, accuracyButton, cleanups));

  append(main,
    h('div', { class: 'design-layout' },
      h('section', { class: 'card', 'aria-labelledby': 'shape-title' },
        h('h2', { id: 'shape-title' }, 'Deformed shape'),
        figure,
        slider ? h('div', { class: 'slider-row' }, h('label', { for: 'step-slider' }, 'Load step'), slider) : h('p', { class: 'muted' }, 'This result has no per-step states.'),
        stepInfo,
        legend(doc),
        h('p', { class: 'help' }, 'Layer thicknesses are exaggerated (not to scale) so that thin films stay visible.')),
      h('section', { class: 'card', 'aria-labelledby': 'numbers-title' },
        h('h2', { id: 'numbers-title' }, 'Objectives and variables'),
        h('table', { class: 'kv' }, h('tbody', {},
          orderedObjectives(objectives, doc).map(([name, v]) => h('tr', {}, h('th', { scope: 'row' }, axisLabel(name)), h('td', { class: 'num', 'data-testid': `objective-${name}` }, num(v, 5)))),
          tip ? [
            h('tr', {}, h('th', { scope: 'row' }, 'tip x (mm)'), h('td', { class: 'num' }, num(tip.x * 1000, 5))),
            h('tr', {}, h('th', { scope: 'row' }, 'tip z (mm)'), h('td', { class: 'num' }, num(tip.z * 1000, 5))),
            h('tr', {}, h('th', { scope: 'row' }, 'tip angle (°)'), h('td', { class: 'num' }, num(tip.angle_deg, 5))),
          ] : null)),
        Object.keys(variables).length
          ? h('table', { class: 'kv' }, h('caption', {}, 'Variables'), h('tbody', {},
            Object.entries(variables).map(([name, v]) => h('tr', {}, h('th', { scope: 'row' }, name), h('td', { class: Array.isArray(v) ? 'num wrap' : 'num' }, value(v))))))
          : null,
        h('h3', {}, 'Stability events'),
        events.length
          ? h('ul', { class: 'events', 'data-testid': 'events' }, events.map((e) => h('li', {}, h('strong', {}, e.kind), ` in ${stageName(doc, e.stage)} at ${num(100 * (e.fraction ?? 0), 3)} %`, e.detail ? `: ${e.detail}` : '')))
          : h('p', { class: 'muted', 'data-testid': 'events' }, 'None: the beam stayed on a stable branch along the whole actuation path.'),
        result.diagnostics ? h('p', { class: 'help' }, `Solved with ${result.diagnostics.method}, ${result.diagnostics.nodes} nodes, ${result.diagnostics.newton_iterations} Newton iterations in ${num((result.diagnostics.elapsed_us || 0) / 1000, 3)} ms.`) : null,
        h('div', { class: 'buttons' },
          h('button', { type: 'button', class: 'quiet', onclick: () => download(`design-${k}${shownGeneration !== undefined && shownGeneration !== null ? `-g${shownGeneration}` : ''}.json`, JSON.stringify(doc, null, 2)) }, 'Download its simulation document'),
          compareButton, compareLink))),
    result.uncertainty ? scatterSection(result.uncertainty, doc) : null,
    h('section', { class: 'card', 'aria-labelledby': 'segments-title' },
      h('h2', { id: 'segments-title' }, 'Segments and layers'),
      segmentTable(doc)),
    h('section', { class: 'card', 'aria-labelledby': 'accuracy-title' },
      h('h2', { id: 'accuracy-title' }, 'Accuracy against time'),
      h('p', {}, 'Measure how the error of this design’s solution falls with the time spent on it, for every discretisation, with the named presets marked. This queues an accuracy job; it takes from seconds to minutes.'),
      accuracyButton, accuracy),
  );
  slider?.addEventListener('input', drawStep);
  drawStep();
  // Redraw at the new width, so that the labels keep their size on a phone and on a wide screen.
  let lastWidth = figure.clientWidth;
  const onResize = throttle(() => { if (figure.clientWidth !== lastWidth) { lastWidth = figure.clientWidth; drawStep(); } }, 200);
  window.addEventListener('resize', onResize);
  cleanups.push(() => window.removeEventListener('resize', onResize));
  return () => { for (const c of cleanups) c(); };
}

/** Bars of ± two standard deviations around the tip's mean, from a result's `uncertainty`. */
export function tipSpreadOf(uncertainty) {
  const { x, z } = uncertainty?.tip || {};
  if (![x?.mean, x?.std, z?.mean, z?.std].every(Number.isFinite)) return null;
  return { x: x.mean, z: z.mean, dx: 2 * x.std, dz: 2 * z.std };
}

function spreadCorners(s) {
  return [[s.x - s.dx, s.z - s.dz], [s.x + s.dx, s.z + s.dz]];
}

/** The method of an analysis in words: "first order" or "256 Sobol' draws (seed 1)". */
export function methodLabel(method) {
  const sampling = method?.sampling;
  if (!sampling) return 'first order (adjoint sensitivities)';
  const sequence = sampling.sequence === 'sobol' ? 'Sobol’' : 'Latin-hypercube';
  return `${sampling.samples} ${sequence} draws (seed ${sampling.seed})`;
}

/**
 * The input that drives the variance of an output most, and its share of gᵀΣg: for f_shape when
 * the analysis has it, else for the first output with contributions.
 */
export function mainDriver(uncertainty) {
  const contributions = uncertainty?.contributions || {};
  const output = ['shape', 'tip.angle_deg', 'tip.z', 'tip.x'].find((o) => contributions[o])
    || Object.keys(contributions)[0];
  if (!output) return null;
  const [input, share] = Object.entries(contributions[output]).sort((a, b) => b[1] - a[1])[0] || [];
  return input === undefined ? null : { output, input, share, shares: contributions[output] };
}

const OUTPUT_LABELS = { 'tip.x': 'tip x (mm)', 'tip.z': 'tip z (mm)', 'tip.angle_deg': 'tip angle (°)' };

/** The design under fabrication scatter: the spread of its tip and objectives, the probability
 * of another branch, and the input that drives the variance. */
export function scatterSection(uncertainty, doc) {
  const levels = (statistic) => Object.keys(statistic?.quantiles || {}).sort((a, b) => Number(a) - Number(b));
  const rows = [
    ...['x', 'z', 'angle_deg'].map((c) => [`tip.${c}`, uncertainty.tip?.[c], c === 'angle_deg' ? 1 : 1000]),
    ...orderedObjectives(uncertainty.objectives || {}, doc).map(([name, s]) => [name, s, 1]),
  ].filter(([, s]) => s);
  const quantileLevels = levels(rows[0]?.[1]);
  const cell = (v, f, se) => h('td', { class: 'num' }, Number.isFinite(v) ? num(v * f, 4) : '—',
    Number.isFinite(se) ? h('span', { class: 'muted' }, ` ± ${num(se * f, 2)}`) : null);
  const probability = uncertainty.branch_change_probability;
  const driver = mainDriver(uncertainty);
  const outputName = (o) => OUTPUT_LABELS[o] || axisLabel(o);
  return h('section', { class: 'card', 'aria-labelledby': 'scatter-title', 'data-testid': 'scatter' },
    h('h2', { id: 'scatter-title' }, 'Under fabrication scatter'),
    h('p', {}, `The job’s problem scatters ${(doc?.uncertainty?.inputs || []).length || 'some'} input${(doc?.uncertainty?.inputs || []).length === 1 ? '' : 's'}; estimated by ${methodLabel(uncertainty.method)}. The shape’s bars span ± 2 standard deviations of the tip.`),
    h('p', { 'data-testid': 'branch-change' },
      h('strong', {}, 'Branch-change probability: '),
      Number.isFinite(probability)
        ? [`${num(100 * probability, 3)} %`, Number.isFinite(uncertainty.branch_change_standard_error) ? ` ± ${num(100 * uncertainty.branch_change_standard_error, 2)} %` : '',
          uncertainty.failed ? ` (${uncertainty.failed} draws failed)` : '']
        : 'not estimated (first order sees no branch; sampling counts them).'),
    driver
      ? h('p', { 'data-testid': 'main-driver' }, h('strong', {}, 'Drives the variance most: '),
        `${driver.input}, ${num(100 * driver.share, 3)} % of the variance of ${outputName(driver.output)} (its share of gᵀΣg).`)
      : null,
    driver
      ? h('table', { class: 'kv' }, h('caption', {}, `Shares of the variance of ${outputName(driver.output)}`), h('tbody', {},
        Object.entries(driver.shares).sort((a, b) => b[1] - a[1]).map(([input, share]) => h('tr', {},
          h('th', { scope: 'row' }, input),
          h('td', { class: 'num' }, h('span', { class: 'share-bar', style: `width: ${(6 * share).toFixed(2)}em` }), `${num(100 * share, 3)} %`)))))
      : null,
    h('div', { class: 'table-wrap' }, h('table', {},
      h('thead', {}, h('tr', {}, ['Output', 'Mean', 'Standard deviation', ...quantileLevels.map((q) => `q ${q}`)].map((c) => h('th', { scope: 'col' }, c)))),
      h('tbody', {}, rows.map(([name, s, f]) => h('tr', {},
        h('th', { scope: 'row' }, outputName(name)),
        cell(s.mean, f, s.standard_error?.mean),
        cell(s.std, f, s.standard_error?.std),
        ...quantileLevels.map((q) => cell(s.quantiles?.[q], f, s.standard_error?.quantiles?.[q]))))))));
}

function segmentTable(doc) {
  const segments = segmentsOf(doc);
  return h('div', { class: 'table-wrap' }, h('table', {},
    h('thead', {}, h('tr', {}, ['Segment', 'Length (mm)', 'Layers, bottom to top'].map((c) => h('th', { scope: 'col' }, c)))),
    h('tbody', {}, segments.map((s) => h('tr', {},
      h('th', { scope: 'row' }, s.index + 1),
      h('td', { class: 'num' }, num(s.length * 1000, 4)),
      h('td', {}, s.layers.map((l) => h('span', { class: 'layer-chip' },
        h('span', { class: 'swatch', style: `background: ${l.color}` }),
        `${l.material} ${num(l.thickness * 1e6, 3)} µm${l.remanence !== undefined ? `, ${num(l.remanence, 3)} T at ${num(l.angle ?? 0)}°` : ''}`))))))));
}

async function runAccuracy(doc, area, button, cleanups) {
  button.disabled = true;
  clear(area, h('p', { role: 'status' }, 'Queueing the accuracy study…'));
  let job;
  try {
    job = await postJson('/v1/studies/accuracy', doc);
  } catch (e) {
    button.disabled = false;
    clear(area, errorBox(e, { title: 'The accuracy study could not be queued' }));
    return;
  }
  let stopped = false;
  let timer = null;
  cleanups.push(() => { stopped = true; clearTimeout(timer); });
  const status = h('div', { role: 'status', 'aria-live': 'polite' });
  clear(area, h('p', {}, 'Accuracy job ', h('a', { href: `/jobs/${encodeURIComponent(job.id)}` }, job.id), '.'), status);
  const poll = async () => {
    if (stopped) return;
    try {
      job = await getJson(jobPath(job.id));
      clear(status, statusBadge(job.status), ' ', progressBar(job));
      if (job.status === 'succeeded') {
        const report = await getJson(`${jobPath(job.id)}/result`);
        if (stopped) return;
        area.append(accuracySection(report));
        button.disabled = false;
        return;
      }
      if (FINISHED.has(job.status)) {
        button.disabled = false;
        if (job.error) status.append(h('p', { class: 'error' }, typeof job.error === 'string' ? job.error : JSON.stringify(job.error)));
        return;
      }
    } catch (e) {
      clear(status, errorBox(e));
    }
    timer = setTimeout(poll, 1500);
  };
  poll();
}

export { designHref };
