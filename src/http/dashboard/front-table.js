// The designs of a shown front as a paged table: a page at a time (a front may hold 10,000
// designs; the page stays a few screens tall), sortable by any objective, only the designs that
// pass the parallel-coordinates brushes, with a tick box per design for the comparison list.

import { h, clear, num, value, axisLabel, compareList, setCompareList, compareHref, designHref } from './util.js';

export const PAGE_SIZE = 25;

/**
 * A table in `wrap` with its compare bar in `bar`. `show({designs, kinds, generation, visible})`
 * draws it: `visible` is the list of indices into `designs` to list (null: all of them).
 */
export function designTable(wrap, bar, { jobId, openDesign }) {
  let current = { designs: [], kinds: [], generation: null, visible: null };
  let page = 0;
  let sort = { kind: null, descending: false };

  const count = h('p', { class: 'muted', 'data-testid': 'design-count', role: 'status' });
  const pager = h('div', { class: 'pager' });
  const table = h('div', { class: 'table-wrap' });
  clear(wrap, count, table, pager);

  function rowsInOrder() {
    const { designs, visible } = current;
    const idx = visible ? [...visible] : designs.map((_, i) => i);
    if (sort.kind) {
      const v = (i) => designs[i].objectives?.[sort.kind];
      idx.sort((a, b) => (sort.descending ? v(b) - v(a) : v(a) - v(b)));
    }
    return idx;
  }

  function draw() {
    const { designs, kinds, generation } = current;
    const order = rowsInOrder();
    const pages = Math.max(1, Math.ceil(order.length / PAGE_SIZE));
    page = Math.min(page, pages - 1);
    const slice = order.slice(page * PAGE_SIZE, (page + 1) * PAGE_SIZE);
    const picked = new Set(compareList().filter((d) => d.job === jobId).map((d) => `${d.k}:${d.generation}`));
    const varNames = [...new Set(slice.flatMap((i) => Object.keys(designs[i].variables || {})))];
    count.dataset.shown = String(order.length);
    count.dataset.total = String(designs.length);
    count.textContent = order.length === designs.length
      ? `${designs.length} designs on this front`
      : `${order.length} of the front’s ${designs.length} designs pass the brushed ranges`;
    if (order.length > PAGE_SIZE) count.textContent += `; designs ${page * PAGE_SIZE + 1}–${page * PAGE_SIZE + slice.length} listed`;
    const rows = slice.map((i) => {
      const d = designs[i];
      const box = h('input', {
        type: 'checkbox', 'aria-label': `compare design ${d.k}`, checked: picked.has(`${d.k}:${generation}`),
        onchange: (e) => toggleCompare(d.k, e.target.checked, e.target),
      });
      const row = h('tr', { 'data-testid': 'front-point', 'data-k': d.k, class: 'clickable' },
        h('td', {}, box),
        h('th', { scope: 'row' }, h('a', { href: designHref(jobId, d.k, generation) }, `design ${d.k}`)),
        kinds.map((k) => h('td', { class: 'num' }, num(d.objectives?.[k], 4))),
        h('td', { class: 'vars' }, varNames.map((n) => h('span', { class: 'var' }, `${n} = ${value(d.variables?.[n])}`))));
      row.addEventListener('click', (e) => {
        if (e.target.closest('a, input, button, label')) return;
        openDesign(d.k);
      });
      return row;
    });
    const header = (k) => {
      const on = sort.kind === k;
      return h('th', { scope: 'col', class: 'num', 'aria-sort': on ? (sort.descending ? 'descending' : 'ascending') : 'none' },
        h('button', {
          type: 'button', class: 'link',
          onclick: () => { sort = { kind: k, descending: on ? !sort.descending : false }; page = 0; draw(); },
        }, axisLabel(k), on ? (sort.descending ? ' ▼' : ' ▲') : ''));
    };
    clear(table, h('table', { class: 'front' },
      h('caption', { class: 'visually-hidden' }, `Designs of generation ${generation}`),
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Compare'), h('th', { scope: 'col' }, 'Design'),
        kinds.map(header), h('th', { scope: 'col' }, 'Variables'))),
      h('tbody', {}, rows)));
    clear(pager, pages > 1 ? [
      h('button', { type: 'button', class: 'quiet', disabled: page === 0, onclick: () => { page = 0; draw(); } }, 'First'),
      h('button', { type: 'button', class: 'quiet', disabled: page === 0, onclick: () => { page--; draw(); } }, 'Previous'),
      h('span', { 'data-testid': 'design-page' }, `page ${page + 1} of ${pages}`),
      h('button', { type: 'button', class: 'quiet', disabled: page >= pages - 1, onclick: () => { page++; draw(); } }, 'Next'),
      h('button', { type: 'button', class: 'quiet', disabled: page >= pages - 1, onclick: () => { page = pages - 1; draw(); } }, 'Last'),
    ] : null);
    drawCompareBar();
  }

  function toggleCompare(k, on, box) {
    const generation = current.generation;
    const list = compareList().filter((d) => !(d.job === jobId && d.k === k && d.generation === generation));
    if (on) {
      if (list.length >= 4) { box.checked = false; clear(bar, h('p', { role: 'alert' }, 'At most four designs can be compared; untick one first.')); return; }
      list.push({ job: jobId, k, generation });
    }
    setCompareList(list);
    drawCompareBar();
  }

  function drawCompareBar() {
    const list = compareList();
    clear(bar, list.length
      ? [h('span', {}, `${list.length} of 4 designs picked for comparison. `), h('a', { href: compareHref(list), class: 'button' }, 'Compare them')]
      : h('span', { class: 'muted' }, 'Tick up to four designs to compare them side by side.'));
  }

  drawCompareBar();
  return {
    show(next) {
      // A new generation or a new filter starts at the first page; the same one keeps its page.
      if (next.generation !== current.generation || next.visible !== current.visible) page = 0;
      current = { ...current, ...next };
      draw();
    },
  };
}
