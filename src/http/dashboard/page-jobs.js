// `/`: the jobs, live, and a form to submit one.

import { h, clear, time, statusBadge, progressBar, errorBox, FINISHED, fieldPath, locateInJson } from './util.js';
import { getJson, postJson, del, request, jobPath, ApiError } from './api.js';

const EXAMPLES = [
  { file: 'm-shape.json', title: 'M-shape optimisation (the paper’s case study)', label: 'M-shape' },
  { file: 'ramp.json', title: 'Ramp optimisation', label: 'Ramp' },
  { file: 'parameter-study.json', title: 'Parameter study (sweep of 125 designs)', label: 'Parameter study' },
];

/** Fields of the form that stand for a place in the document, so that errors can go next to them. */
const FORM_FIELDS = [
  { field: 'algorithm.population', pointer: ['algorithm', 'population'], label: 'Population', min: 4, step: 2 },
  { field: 'algorithm.generations', pointer: ['algorithm', 'generations'], label: 'Generations', min: 1, step: 1 },
  { field: 'algorithm.seed', pointer: ['algorithm', 'seed'], label: 'Seed', min: 0, step: 1 },
];

const POLL_MS = 1500;

export async function render(main, _params, query, { navigate }) {
  document.title = 'Jobs · beamopt';
  const state = { status: query.get('status') || '', timer: null, stopped: false, rows: new Map(), cursor: null, extra: [] };

  const list = h('tbody', {});
  const empty = h('p', { class: 'muted', hidden: true }, 'No jobs yet. Submit one above.');
  const listError = h('div', {});
  const more = h('button', { type: 'button', class: 'quiet', hidden: true, onclick: () => loadMore() }, 'Show older jobs');
  const statusFilter = h('select', { id: 'status-filter', onchange: () => { state.status = statusFilter.value; state.extra = []; refresh(); } },
    ['', 'queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) => h('option', { value: s, selected: s === state.status }, s || 'all')));

  main.append(
    h('h1', {}, 'Jobs'),
    submitForm(navigate, () => refresh()),
    h('section', { 'aria-labelledby': 'jobs-title' },
      h('div', { class: 'section-head' },
        h('h2', { id: 'jobs-title' }, 'Queued, running and finished jobs'),
        h('label', { class: 'inline' }, 'Status ', statusFilter)),
      listError,
      h('div', { class: 'table-wrap' },
        h('table', { class: 'jobs' },
          h('caption', { class: 'visually-hidden' }, 'Jobs, newest first, updated every few seconds'),
          h('thead', {}, h('tr', {}, ['Job', 'Kind', 'Status', 'Progress', 'Created', 'Actions'].map((c) => h('th', { scope: 'col' }, c)))),
          list)),
      empty, more),
  );

  async function refresh() {
    if (state.stopped) return;
    clearTimeout(state.timer);
    try {
      const query = new URLSearchParams({ limit: '50' });
      if (state.status) query.set('status', state.status);
      const page = await getJson(`/v1/jobs?${query}`);
      if (state.stopped) return;
      state.cursor = page.next_cursor || null;
      show([...(page.jobs || []), ...state.extra]);
      clear(listError);
    } catch (e) {
      if (state.stopped) return;
      clear(listError, errorBox(e, { title: 'The jobs could not be read' }));
    }
    if (!state.stopped) state.timer = setTimeout(refresh, document.hidden ? 5 * POLL_MS : POLL_MS);
  }

  async function loadMore() {
    if (!state.cursor) return;
    const query = new URLSearchParams({ limit: '50', cursor: state.cursor });
    if (state.status) query.set('status', state.status);
    try {
      const page = await getJson(`/v1/jobs?${query}`);
      state.extra.push(...(page.jobs || []));
      state.cursor = page.next_cursor || null;
      refresh();
    } catch (e) { clear(listError, errorBox(e)); }
  }

  function show(jobs) {
    const seen = new Set();
    let previous = null;
    for (const job of jobs) {
      if (seen.has(job.id)) continue;
      seen.add(job.id);
      const key = JSON.stringify(job);
      let entry = state.rows.get(job.id);
      if (!entry || entry.key !== key) {
        const row = jobRow(job, refresh);
        if (entry) entry.row.replaceWith(row);
        entry = { row, key };
        state.rows.set(job.id, entry);
      }
      if (previous ? previous.nextSibling !== entry.row : list.firstChild !== entry.row) {
        if (previous) previous.after(entry.row); else list.prepend(entry.row);
      }
      previous = entry.row;
    }
    for (const [id, entry] of state.rows) {
      if (!seen.has(id)) { entry.row.remove(); state.rows.delete(id); }
    }
    empty.hidden = jobs.length > 0;
    more.hidden = !state.cursor;
  }

  refresh();
  return () => { state.stopped = true; clearTimeout(state.timer); };
}

function jobRow(job, refresh) {
  const name = job.label || `${job.kind} ${String(job.id).slice(0, 8)}`;
  const actions = h('td', { class: 'actions' });
  if (!FINISHED.has(job.status)) {
    actions.append(h('button', {
      type: 'button', class: 'quiet', 'aria-label': `Cancel ${name}`,
      onclick: async (e) => {
        e.target.disabled = true;
        try { await request('POST', `${jobPath(job.id)}/cancel`); } catch (err) { alertRow(actions, err); }
        refresh();
      },
    }, 'Cancel'));
  } else {
    const button = h('button', { type: 'button', class: 'quiet danger', 'aria-label': `Delete ${name}` }, 'Delete');
    let armed = null;
    button.addEventListener('click', async () => {
      if (!armed) {
        button.textContent = 'Really delete?';
        button.setAttribute('aria-label', `Really delete ${name}?`);
        armed = setTimeout(() => { armed = null; button.textContent = 'Delete'; button.setAttribute('aria-label', `Delete ${name}`); }, 4000);
        return;
      }
      clearTimeout(armed);
      button.disabled = true;
      try { await del(jobPath(job.id)); } catch (err) { alertRow(actions, err); }
      refresh();
    });
    actions.append(button);
  }
  return h('tr', { 'data-testid': 'job-row', 'data-job-id': job.id, 'data-status': job.status },
    h('td', {}, h('a', { href: `/jobs/${encodeURIComponent(job.id)}` }, name),
      job.error ? h('div', { class: 'row-error' }, typeof job.error === 'string' ? job.error : (job.error.detail || JSON.stringify(job.error))) : null),
    h('td', {}, job.kind),
    h('td', {}, statusBadge(job.status)),
    h('td', {}, progressBar(job)),
    h('td', {}, h('time', { datetime: job.created_at }, time(job.created_at))),
    actions);
}

function alertRow(cell, error) {
  cell.append(h('div', { class: 'row-error', role: 'alert' }, error.message));
}

function submitForm(navigate, refresh) {
  const select = h('select', { id: 'example' },
    EXAMPLES.map((e) => h('option', { value: e.file }, e.title)),
    h('option', { value: '' }, 'My own document (paste it below)'));
  const textarea = h('textarea', {
    id: 'document', name: 'document', rows: 14, spellcheck: false,
    'aria-describedby': 'document-help document-errors', autocomplete: 'off',
  });
  const inputs = FORM_FIELDS.map((f) => {
    const id = `field-${f.field.replace(/\W/g, '-')}`;
    const input = h('input', { id, type: 'number', min: f.min, step: f.step, inputmode: 'numeric', 'aria-describedby': `${id}-error` });
    const error = h('div', { class: 'field-error', id: `${id}-error`, role: 'alert' });
    const wrap = h('div', { class: 'field' }, h('label', { for: id }, f.label), input, error);
    input.addEventListener('input', () => writeField(f, input.value));
    return { ...f, input, error, wrap };
  });
  const labelInput = h('input', { id: 'field-label', type: 'text', maxlength: 200, autocomplete: 'off', placeholder: 'optional' });
  const documentErrors = h('div', { id: 'document-errors', class: 'document-errors' });
  const status = h('div', { class: 'submit-status', role: 'status', 'aria-live': 'polite' });
  const submit = h('button', { type: 'submit', class: 'primary' }, 'Submit job');
  const algorithmFields = h('fieldset', { class: 'fields' }, h('legend', {}, 'Optimisation settings'), inputs.map((i) => i.wrap));

  function parsed() {
    try { return JSON.parse(textarea.value); } catch { return null; }
  }

  function writeField(f, raw) {
    const doc = parsed();
    if (!doc || raw === '') return;
    let node = doc;
    for (const key of f.pointer.slice(0, -1)) node = node[key] ??= {};
    node[f.pointer.at(-1)] = Number(raw);
    textarea.value = JSON.stringify(doc, null, 2);
  }

  function readFields() {
    const doc = parsed();
    const optimisation = doc && typeof doc === 'object' && 'variables' in doc;
    algorithmFields.hidden = !optimisation;
    for (const f of inputs) {
      let node = doc;
      for (const key of f.pointer) node = node?.[key];
      f.input.value = typeof node === 'number' ? String(node) : '';
    }
  }

  async function loadExample() {
    clearErrors();
    const example = EXAMPLES.find((e) => e.file === select.value);
    labelInput.value = example ? example.label : '';
    if (!select.value) { textarea.value = ''; readFields(); textarea.focus(); return; }
    try {
      const response = await fetch(`/assets/examples/${select.value}`);
      if (!response.ok) throw new Error(`HTTP ${response.status}`);
      const doc = await response.json();
      if (doc.algorithm) {
        // A small first run: the bundled examples are sized for the paper's 100 × 200.
        doc.algorithm.population = 20;
        doc.algorithm.generations = 10;
      }
      textarea.value = JSON.stringify(doc, null, 2);
    } catch (e) {
      textarea.value = '';
      status.textContent = `The example could not be loaded: ${e.message}`;
    }
    readFields();
  }

  function clearErrors() {
    clear(documentErrors);
    for (const f of inputs) { clear(f.error); f.input.removeAttribute('aria-invalid'); }
    textarea.removeAttribute('aria-invalid');
  }

  function showErrors(error) {
    clearErrors();
    const rest = [];
    for (const e of error.errors) {
      const field = String(e.field || '').replace(/^\//, '').replaceAll('/', '.');
      const match = inputs.find((f) => field === f.field || field.endsWith(`.${f.field}`));
      if (match && !match.wrap.closest('[hidden]')) {
        match.error.append(h('div', {}, e.message));
        match.input.setAttribute('aria-invalid', 'true');
      } else {
        rest.push(e);
      }
    }
    if (rest.length || !error.errors.length) {
      textarea.setAttribute('aria-invalid', 'true');
      const problem = error.problem || {};
      documentErrors.append(h('div', { class: 'error', role: 'alert' },
        h('strong', {}, error.status === 422 ? 'The service did not accept this document' : problem.title || 'The document was not accepted'),
        problem.detail || error.message ? h('p', {}, problem.detail || error.message) : null,
        rest.length ? h('ul', {}, rest.map((e) => {
          const where = locateInJson(textarea.value, fieldPath(e.field));
          return h('li', {}, h('code', {}, e.field || '(document)'), ': ', e.message, ' ',
            where && e.field ? h('button', {
              type: 'button', class: 'link',
              onclick: () => { textarea.focus(); textarea.setSelectionRange(where[0], where[1]); scrollToSelection(textarea, where[0]); },
            }, 'show in the document') : null);
        })) : null));
    }
    const first = inputs.find((f) => f.input.getAttribute('aria-invalid'));
    (first ? first.input : textarea).focus();
  }

  const form = h('form', { class: 'submit card', novalidate: true, 'aria-labelledby': 'submit-title' },
    h('h2', { id: 'submit-title' }, 'Submit a job'),
    h('div', { class: 'field-row' },
      h('div', { class: 'field grow' }, h('label', { for: 'example' }, 'Start from'), select),
      h('div', { class: 'field' }, h('label', { for: 'field-label' }, 'Label'), labelInput)),
    algorithmFields,
    h('div', { class: 'field' },
      h('label', { for: 'document' }, 'Document (JSON)'),
      h('p', { id: 'document-help', class: 'help' },
        'A problem document (with "variables") runs an optimisation; a sweep document (with "axes") a parameter study. Quantities are SI, angles in degrees.'),
      textarea, documentErrors),
    h('div', { class: 'buttons' }, submit, status));

  select.addEventListener('change', loadExample);
  textarea.addEventListener('change', readFields);
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    clearErrors();
    status.textContent = '';
    let doc;
    try {
      doc = JSON.parse(textarea.value);
    } catch (e) {
      showErrors({ status: 400, errors: [], message: `Not valid JSON: ${e.message}`, problem: { title: 'The document is not valid JSON', detail: e.message } });
      return;
    }
    submit.disabled = true;
    status.textContent = 'Submitting…';
    try {
      const label = labelInput.value.trim();
      const job = await postJson(`/v1/jobs${label ? `?label=${encodeURIComponent(label)}` : ''}`, doc);
      clear(status, 'Queued: ', h('a', { href: `/jobs/${encodeURIComponent(job.id)}`, 'data-testid': 'submitted-job' }, job.label || job.id), '.');
      refresh();
    } catch (e) {
      status.textContent = '';
      if (e instanceof ApiError) showErrors(e); else throw e;
    } finally {
      submit.disabled = false;
    }
  });
  loadExample();
  void navigate;
  return form;
}

/** Scrolls a textarea so that the character at `offset` is in view. */
function scrollToSelection(textarea, offset) {
  const line = textarea.value.slice(0, offset).split('\n').length - 1;
  const height = parseFloat(getComputedStyle(textarea).lineHeight) || 18;
  textarea.scrollTop = Math.max(0, line * height - textarea.clientHeight / 2);
}
