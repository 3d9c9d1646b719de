// The priorities form of a job page: weights per objective (or knee points) and bounds, sent as
// `GET …/front?generation=k&rank=asf&weights=shape:0.6,…&max=cost:1.0&top=5`; the service answers
// the front's designs within the bounds, best first, each with a `score`. The ranked short list is
// listed here and handed to `onShortList(ks)` to be drawn on top of the plots.

import { h, clear, num, axisLabel, errorBox, designHref } from './util.js';
import { getJson } from './api.js';

/** The query of a ranking: `rank=asf&weights=shape:0.6,cost:0.2&max=cost:1&top=5`. */
export function rankQuery({ method, weights, max, top }) {
  const q = new URLSearchParams({ rank: method });
  const pairs = (m) => Object.entries(m).filter(([, v]) => Number.isFinite(v)).map(([k, v]) => `${k}:${v}`).join(',');
  if (method === 'asf' && pairs(weights)) q.set('weights', pairs(weights));
  if (pairs(max)) q.set('max', pairs(max));
  if (top) q.set('top', String(top));
  return q.toString().replaceAll('%3A', ':').replaceAll('%2C', ',');
}

/**
 * The form, in `el`. `generation()` says which front to rank; `onShortList(ks, generation)` gets
 * the ranked designs' ks (an empty set when cleared).
 */
export function prioritiesForm(el, { jobId, base, generation, onShortList }) {
  let kinds = [];
  const method = h('select', { id: 'rank-method' },
    h('option', { value: 'asf' }, 'my weights (achievement scalarising)'),
    h('option', { value: 'knee' }, 'knee points (best trade-offs, no weights)'));
  const top = h('input', { type: 'number', id: 'rank-top', min: 1, max: 100, step: 1, value: 5, class: 'short' });
  const fields = h('div', { class: 'fields priorities-fields' });
  const result = h('div', { 'aria-live': 'polite' });
  const submit = h('button', { type: 'submit', class: 'primary' }, 'Rank the front');
  const clearButton = h('button', { type: 'button', class: 'quiet', onclick: () => { clear(result); onShortList(new Set(), null); } }, 'Clear the short list');
  const form = h('form', { 'data-testid': 'priorities', novalidate: true },
    h('div', { class: 'field-row' },
      h('div', { class: 'field' }, h('label', { for: 'rank-method' }, 'Rank by'), method),
      h('div', { class: 'field' }, h('label', { for: 'rank-top' }, 'Designs listed'), top)),
    fields,
    h('p', { class: 'help' }, 'Weights say how much each objective matters (they are relative). A bound keeps only the designs at or below it. Leave a bound empty for none.'),
    h('div', { class: 'buttons' }, submit, clearButton),
    result);
  clear(el, form);

  method.addEventListener('change', () => {
    for (const input of fields.querySelectorAll('.weight')) input.disabled = method.value !== 'asf';
  });

  function setKinds(next) {
    if (next.join() === kinds.join()) return;
    kinds = next;
    clear(fields, kinds.map((k) => h('div', { class: 'field' },
      h('label', { for: `weight-${k}` }, `weight of ${axisLabel(k)}`),
      h('input', { type: 'number', id: `weight-${k}`, class: 'weight', min: 0, step: 'any', value: num(1 / kinds.length) }),
      h('label', { for: `max-${k}` }, `${axisLabel(k)} at most`),
      h('input', { type: 'number', id: `max-${k}`, class: 'bound', step: 'any', placeholder: 'no bound' }))));
  }

  const read = (id) => { const v = fields.querySelector(`#${id}`)?.value.trim(); return v === '' || v === undefined ? NaN : Number(v); };

  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const g = generation();
    if (g === null) return;
    const query = rankQuery({
      method: method.value,
      weights: Object.fromEntries(kinds.map((k) => [k, read(`weight-${k}`)])),
      max: Object.fromEntries(kinds.map((k) => [k, read(`max-${k}`)])),
      top: Math.max(1, Math.round(Number(top.value) || 5)),
    });
    submit.disabled = true;
    clear(result, h('p', { class: 'muted' }, 'Ranking…'));
    try {
      const front = await getJson(`${base}/front?generation=${g}&${query}`);
      const designs = front.designs || [];
      // A service without ranking ignores `rank` and answers the whole front, unscored.
      if (designs.length && designs.every((d) => d.score === undefined)) {
        clear(result, h('p', { class: 'muted', 'data-testid': 'ranking-unavailable' }, 'This service does not rank fronts yet (its answer carried no scores).'));
        onShortList(new Set(), null);
        return;
      }
      if (!designs.length) {
        clear(result, h('p', { role: 'alert', 'data-testid': 'ranking-empty' }, front.detail || front.note || 'No design of this front is within the bounds.'));
        onShortList(new Set(), null);
        return;
      }
      clear(result, h('div', { class: 'table-wrap' }, h('table', { class: 'front' },
        h('caption', {}, `Best first, generation ${front.generation ?? g}`),
        h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Rank'), h('th', { scope: 'col' }, 'Design'), h('th', { scope: 'col', class: 'num' }, 'Score'),
          kinds.map((k) => h('th', { scope: 'col', class: 'num' }, axisLabel(k))))),
        h('tbody', {}, designs.map((d, i) => h('tr', { 'data-testid': 'ranked-design', 'data-k': d.k },
          h('td', { class: 'num' }, i + 1),
          h('th', { scope: 'row' }, h('a', { href: designHref(jobId, d.k, front.generation ?? g) }, `design ${d.k}`)),
          h('td', { class: 'num' }, num(d.score, 4)),
          kinds.map((k) => h('td', { class: 'num' }, num(d.objectives?.[k], 4)))))))));
      onShortList(new Set(designs.map((d) => d.k)), front.generation ?? g);
    } catch (e) {
      clear(result, errorBox(e, { title: 'The front could not be ranked' }));
    } finally {
      submit.disabled = false;
    }
  });

  return { setKinds };
}
