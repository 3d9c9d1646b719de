// Small helpers shared by the pages: building DOM, formatting numbers, objective names and units.

/** `h('a', {href: '/'}, 'text', child)`: an element with attributes, properties and children. */
export function h(tag, attrs = {}, ...children) {
  const el = tag.includes(':')
    ? document.createElementNS('http://www.w3.org/2000/svg', tag.split(':')[1])
    : document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith('on') && typeof value === 'function') el.addEventListener(key.slice(2), value);
    else if (key === 'class') el.setAttribute('class', value);
    else if (key === 'dataset') Object.assign(el.dataset, value);
    else if (key in el && !tag.includes(':') && key !== 'list' && key !== 'form') el[key] = value;
    else el.setAttribute(key, value === true ? '' : String(value));
  }
  append(el, ...children);
  return el;
}

export function append(el, ...children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

export function clear(el, ...children) {
  el.replaceChildren();
  append(el, ...children);
  return el;
}

/** A number for people: 3 significant digits, exponent form when very small or large. */
export function num(value, digits = 3) {
  if (value === null || value === undefined || Number.isNaN(value)) return '—';
  if (typeof value !== 'number') return String(value);
  if (value === 0) return '0';
  const a = Math.abs(value);
  if (a < 1e-3 || a >= 1e5) return value.toExponential(digits - 1).replace('e+', 'e');
  return Number(value.toPrecision(digits)).toString();
}

/** A variable's value: a number, or a list of numbers (a simplex group such as segment lengths). */
export function value(v) {
  if (Array.isArray(v)) return v.map((x) => num(x)).join(', ');
  return num(v);
}

const OBJECTIVES = {
  shape: { label: 'f_shape', unit: '–', long: 'shape error f_shape (–)' },
  cost: { label: 'f_cost', unit: '$', long: 'cost f_cost ($)' },
  work: { label: 'f_work', unit: 'J', long: 'work f_work (J)' },
};

/** The name of an objective kind as the documents write it (`shape`, `cost`, `work`). */
export function objectiveName(o) {
  return typeof o === 'string' ? o : (o && (o.kind || o.name)) || String(o);
}

/** `f_cost ($)`: an axis label with its unit. */
export function axisLabel(kind) {
  const o = OBJECTIVES[kind];
  return o ? `${o.label} (${o.unit})` : kind;
}

export function shortLabel(kind) {
  return OBJECTIVES[kind]?.label || kind;
}

/** Objective kinds of a front: from its `objectives` list if present, else from its designs. */
export function objectiveKinds(front) {
  if (Array.isArray(front?.objectives) && front.objectives.length) return front.objectives.map(objectiveName);
  const first = front?.designs?.[0] || front?.front?.[0];
  return first ? Object.keys(first.objectives || {}) : [];
}

export function count(v) {
  if (Array.isArray(v)) return v.length;
  return typeof v === 'number' ? v : 0;
}

// One formatter for every date: `toLocaleString` with options builds a new one per call, 20–30 ms
// each in a loaded browser (three on a job's page before its front is asked for, one per job
// listed).
let dateTime = null;

export function time(iso) {
  if (!iso) return '—';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return iso;
  dateTime ??= new Intl.DateTimeFormat(undefined, { dateStyle: 'short', timeStyle: 'medium' });
  return dateTime.format(d);
}

export function duration(seconds) {
  if (seconds === null || seconds === undefined) return '—';
  if (seconds < 60) return `${num(seconds, 3)} s`;
  const m = Math.floor(seconds / 60);
  if (m < 60) return `${m} min ${Math.round(seconds - 60 * m)} s`;
  return `${Math.floor(m / 60)} h ${m % 60} min`;
}

export const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);

export function statusBadge(status) {
  return h('span', { class: `badge status-${status}` }, status || 'unknown');
}

/** A job's progress as a fraction in [0, 1] and a sentence. */
export function progressOf(job) {
  const p = job.progress || {};
  if (p.total !== undefined) {
    const done = p.done || 0;
    if (job.kind === 'accuracy') return { fraction: p.total ? done / p.total : 0, text: done >= p.total ? 'study done' : 'measuring every discretisation…' };
    return { fraction: p.total ? done / p.total : 0, text: `${done} / ${p.total} designs${count(p.failures) ? `, ${count(p.failures)} failed` : ''}` };
  }
  if (p.generations !== undefined || p.generation !== undefined) {
    const g = p.generation ?? 0;
    const text = `generation ${g}${p.generations ? ` / ${p.generations}` : ''}, ${p.evaluations ?? 0} evaluations`;
    return { fraction: p.generations ? g / p.generations : 0, text };
  }
  if (job.status === 'succeeded') return { fraction: 1, text: 'done' };
  return { fraction: 0, text: job.status === 'running' ? 'running' : '' };
}

export function progressBar(job) {
  const { fraction, text } = progressOf(job);
  const pct = Math.round(Math.max(0, Math.min(1, job.status === 'succeeded' ? 1 : fraction)) * 100);
  return h('div', { class: 'progress' },
    h('progress', { max: 100, value: pct, 'aria-label': `progress ${pct} %` }),
    h('span', { class: 'progress-text' }, text));
}

/** Shows an error message in `el` (an ApiError's title, detail and field errors). */
export function errorBox(error, { title } = {}) {
  const problem = error.problem || {};
  return h('div', { class: 'error', role: 'alert' },
    h('strong', {}, title || problem.title || 'Something went wrong'),
    problem.detail || error.message ? h('p', {}, problem.detail || error.message) : null,
    error.errors?.length
      ? h('ul', {}, error.errors.map((e) => h('li', {}, h('code', {}, e.field || '(document)'), ': ', e.message)))
      : null);
}

/** Downloads `text` as a file named `name`. */
export function download(name, text, type = 'application/json') {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h('a', { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/** Timing measures held at most; past it the list starts again. */
export const MEASURES_KEPT = 200;

/**
 * Starts a timing; `end(name)` records it as a performance measure named `name`. No marks are
 * left behind and at most MEASURES_KEPT measures are held (past it they are cleared), so a page
 * that follows a job for hours holds no growing list of entries.
 */
export function timing() {
  const start = performance.now();
  return (name) => {
    if (performance.getEntriesByType('measure').length >= MEASURES_KEPT) performance.clearMeasures();
    performance.measure(name, { start });
  };
}

/** Calls `fn` at most once per `ms`, always with the latest arguments. */
export function throttle(fn, ms) {
  let timer = null;
  let pending = null;
  return (...args) => {
    pending = args;
    if (timer) return;
    timer = setTimeout(() => { timer = null; const a = pending; pending = null; fn(...a); }, ms);
  };
}

const COMPARE_KEY = 'beamopt.compare';

/** The designs picked for comparison: `[{job, k, generation}]`, at most four. */
export function compareList() {
  try {
    const list = JSON.parse(localStorage.getItem(COMPARE_KEY) || '[]');
    return Array.isArray(list) ? list.slice(0, 4) : [];
  } catch { return []; }
}

export function setCompareList(list) {
  try { localStorage.setItem(COMPARE_KEY, JSON.stringify(list.slice(0, 4))); } catch { /* ignore */ }
  document.dispatchEvent(new CustomEvent('compare-changed'));
}

export function designRef(d) {
  return `${d.job}:${d.k}${d.generation !== undefined && d.generation !== null ? `:${d.generation}` : ''}`;
}

export function compareHref(list) {
  return `/compare?d=${list.map(designRef).map(encodeURIComponent).join(',')}`;
}

export function designHref(job, k, generation) {
  const g = generation !== undefined && generation !== null ? `?generation=${generation}` : '';
  return `/jobs/${encodeURIComponent(job)}/designs/${k}${g}`;
}

/** `base.beam.segments[3].layers[1].thickness` (or a JSON Pointer) as keys and indices. */
export function fieldPath(field) {
  const text = String(field || '');
  if (text.startsWith('/')) return text.slice(1).split('/').map((k) => k.replaceAll('~1', '/').replaceAll('~0', '~')).map((k) => (/^\d+$/.test(k) ? Number(k) : k));
  const out = [];
  for (const m of text.matchAll(/([^.[\]]+)|\[(\d+)\]/g)) out.push(m[2] !== undefined ? Number(m[2]) : m[1]);
  return out;
}

/**
 * Where the value at `path` is written in the JSON `text`: `[start, end]` character offsets of the
 * deepest part of the path that exists, or null when the text is not JSON.
 */
export function locateInJson(text, path) {
  let i = 0;
  const ws = () => { while (i < text.length && ' \t\n\r'.includes(text[i])) i++; };
  const string = () => {
    const start = i++;
    while (i < text.length && text[i] !== '"') i += text[i] === '\\' ? 2 : 1;
    i++;
    return JSON.parse(text.slice(start, i));
  };
  // Parses the value at i; when `depth` < path.length, returns the location found inside it.
  function value(depth) {
    ws();
    const start = i;
    let found = null;
    if (text[i] === '{') {
      i++; ws();
      if (text[i] === '}') { i++; } else {
        for (;;) {
          ws();
          const key = string();
          ws(); i++; // ':'
          const inner = value(key === path[depth] ? depth + 1 : Infinity);
          if (key === path[depth]) found = inner;
          ws();
          if (text[i] === ',') { i++; continue; }
          i++; break;
        }
      }
    } else if (text[i] === '[') {
      i++; ws();
      if (text[i] === ']') { i++; } else {
        for (let n = 0; ; n++) {
          const inner = value(n === path[depth] ? depth + 1 : Infinity);
          if (n === path[depth]) found = inner;
          ws();
          if (text[i] === ',') { i++; continue; }
          i++; break;
        }
      }
    } else if (text[i] === '"') {
      string();
    } else {
      const m = /^-?[\w.+-]+/.exec(text.slice(i, i + 64));
      if (!m) throw new Error('not JSON');
      i += m[0].length;
    }
    return depth >= path.length || found === null ? (depth === Infinity ? null : found || [start, i]) : found;
  }
  try {
    JSON.parse(text);
    return value(0);
  } catch {
    return null;
  }
}

/** `[name, value]` pairs of an objectives map, in the order the document lists its objectives. */
export function orderedObjectives(objectives, document) {
  const order = (document?.objectives || []).map((o) => o?.kind);
  const rank = (name) => { const i = order.indexOf(name); return i < 0 ? order.length : i; };
  return Object.entries(objectives || {}).sort((a, b) => rank(a[0]) - rank(b[0]));
}
