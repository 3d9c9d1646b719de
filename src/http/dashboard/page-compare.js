// `/compare?d=JOB:K[:GENERATION],…`: up to four designs side by side, drawn on one scale.

import { h, append, num, axisLabel, orderedObjectives, errorBox, compareList, setCompareList, compareHref, designHref } from './util.js';
import { beamSvg, boundsOf, legend } from './beam.js';
import { loadDesign } from './page-design.js';

function parse(query) {
  const raw = query.get('d');
  if (!raw) return compareList();
  return raw.split(',').filter(Boolean).slice(0, 4).map((part) => {
    const [job, k, generation] = decodeURIComponent(part).split(':');
    return { job, k: Number(k), generation: /^\d+$/.test(generation || '') ? Number(generation) : undefined };
  }).filter((d) => d.job && Number.isInteger(d.k));
}

export async function render(main, _params, query, { navigate }) {
  document.title = 'Compare designs · beamopt';
  const picks = parse(query);
  main.append(h('p', { class: 'crumbs' }, h('a', { href: '/' }, 'Jobs'), ' › compare'), h('h1', {}, 'Compare designs'));
  if (!picks.length) {
    main.append(h('p', {}, 'Nothing to compare yet. On a job’s page, tick up to four designs of its front (or use “Add to comparison” on a design’s page), then come back here.'));
    return null;
  }
  const status = h('p', { role: 'status' }, `Loading ${picks.length} design${picks.length > 1 ? 's' : ''}…`);
  main.append(status);
  const loaded = await Promise.all(picks.map((p) => loadDesign(p.job, p.k, p.generation).then(
    (d) => ({ pick: p, result: d.result, document: d.document, info: d.job }),
    (error) => ({ pick: p, error }))));
  status.remove();
  const ok = loaded.filter((d) => !d.error);
  const bounds = ok.length ? boundsOf(ok.map((d) => ({ document: d.document, shape: d.result.shape }))) : null;
  const kinds = [...new Set(ok.flatMap((d) => orderedObjectives(d.result.objectives, d.document).map(([k]) => k)))];

  function remove(pick) {
    const rest = picks.filter((p) => p !== pick);
    setCompareList(rest);
    navigate(compareHref(rest), { replace: true });
  }

  // Every drawing at the width of one column, so that the labels stay readable.
  const columns = window.innerWidth <= 560 ? 1 : window.innerWidth <= 900 ? Math.min(2, loaded.length) : Math.min(4, loaded.length);
  const svgWidth = Math.round(Math.max(280, Math.min(640, (main.clientWidth - 16 * columns) / columns - 40)));
  const cards = loaded.map(({ pick, result, document: doc, info, error }) => {
    const href = designHref(pick.job, pick.k, pick.generation);
    const where = `${info?.label || info?.kind || `job ${String(pick.job).slice(0, 8)}`}${pick.generation !== undefined ? `, generation ${pick.generation}` : ''}`;
    const removeButton = h('button', { type: 'button', class: 'quiet', onclick: () => remove(pick) }, 'Remove from comparison');
    if (error) return h('section', { class: 'card compare-card' }, h('h2', {}, h('a', { href }, `Design ${pick.k}`)), h('p', { class: 'muted' }, where), errorBox(error), removeButton);
    return h('section', { class: 'card compare-card', 'aria-label': `design ${pick.k}` },
      h('h2', {}, h('a', { href }, `Design ${pick.k}`)),
      h('p', { class: 'muted' }, where),
      beamSvg(doc, result.shape, { bounds, width: svgWidth, title: `Design ${pick.k}, deformed shape over the target` }),
      h('table', { class: 'kv' }, h('tbody', {},
        orderedObjectives(result.objectives, doc).map(([k, v]) => h('tr', {}, h('th', { scope: 'row' }, axisLabel(k)), h('td', { class: 'num' }, num(v, 4)))),
        result.tip ? h('tr', {}, h('th', { scope: 'row' }, 'tip x, z (mm)'), h('td', { class: 'num' }, `${num(result.tip.x * 1000, 4)}, ${num(result.tip.z * 1000, 4)}`)) : null,
        h('tr', {}, h('th', { scope: 'row' }, 'stability events'), h('td', { class: 'num' }, (result.events || []).length)))),
      removeButton);
  });

  append(main,
    h('div', { class: 'compare-grid', style: `--columns: ${Math.min(4, loaded.length)}` }, cards),
    ok.length ? legend(ok[0].document) : null,
    kinds.length > 0 && ok.length > 1 ? h('section', { class: 'card' }, h('h2', {}, 'Objectives side by side'),
      h('div', { class: 'table-wrap' }, h('table', {},
        h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'Design'), kinds.map((k) => h('th', { scope: 'col', class: 'num' }, axisLabel(k))))),
        h('tbody', {}, ok.map((d) => h('tr', {}, h('th', { scope: 'row' }, `design ${d.pick.k}`), kinds.map((k) => h('td', { class: 'num' }, num(d.result.objectives?.[k], 4))))))))) : null,
  );
  return null;
}
