// Unit tests of the dashboard's pure modules (no browser): the hypervolume of the job comparison,
// the parallel-coordinates axes and brushes, the ranking query, and the page's timing measures.
//
//   node --test dashboard-units.test.mjs

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { hypervolume } from '../../src/http/dashboard/hypervolume.js';
import { parallelAxes, insideRanges } from '../../src/http/dashboard/plot-parallel.js';
import { rankQuery } from '../../src/http/dashboard/priorities.js';
import { timing, MEASURES_KEPT } from '../../src/http/dashboard/util.js';

test('hypervolume of two objectives: the union of the boxes', () => {
  assert.equal(hypervolume([[1, 2], [2, 1]], [3, 3]), 3);
  // A dominated point and a point beyond the reference add nothing.
  assert.equal(hypervolume([[1, 2], [2, 1], [2, 2], [4, 0]], [3, 3]), 3);
  assert.equal(hypervolume([], [3, 3]), 0);
});

test('hypervolume of three objectives: inclusion and exclusion by hand', () => {
  assert.equal(hypervolume([[1, 1, 1]], [2, 2, 2]), 1);
  // Boxes 2·2·1 and 1·1·2 overlapping in 1·1·1.
  assert.equal(hypervolume([[0, 0, 1], [1, 1, 0]], [2, 2, 2]), 5);
  // Three boxes of volume 2 pairwise overlapping in 1, all three in 1: 3·2 - 3·1 + 1 = 4.
  assert.equal(hypervolume([[0, 1, 1], [1, 0, 1], [1, 1, 0]], [2, 2, 2]), 4);
  // Equal x with different y: only the better one counts.
  assert.equal(hypervolume([[1, 1, 0], [1, 1.5, 0]], [2, 2, 1]), 1);
});

test('hypervolume does not depend on the order of the points', () => {
  const points = Array.from({ length: 60 }, (_, i) => [((i * 37) % 60) / 60, ((i * 11) % 60) / 60, (60 - i) / 60]);
  const reversed = [...points].reverse();
  assert.equal(hypervolume(points, [1.1, 1.1, 1.1]), hypervolume(reversed, [1.1, 1.1, 1.1]));
});

const designs = [
  { k: 0, objectives: { shape: 1e-4, cost: 1 }, variables: { M2: 0.1, lengths: [1, 2] } },
  { k: 1, objectives: { shape: 1e-2, cost: 0.5 }, variables: { M2: 0.3, lengths: [2, 1] } },
  { k: 2, objectives: { shape: 1e-1, cost: 0.2 }, variables: { M2: 0.5, lengths: [1.5, 1.5] } },
];

test('parallel coordinates: an axis per objective and per simplex entry, f_shape in decades', () => {
  const axes = parallelAxes(designs, ['shape', 'cost']);
  assert.deepEqual(axes.map((a) => a.key), ['shape', 'cost', 'M2', 'lengths[0]', 'lengths[1]']);
  assert.match(axes[0].label, /log/);
  assert.deepEqual(axes[0].values, [-4, -2, -1]);
  assert.deepEqual(axes[4].values, [2, 1, 1.5]);
  assert.equal(axes[2].min, 0.1);
  assert.equal(axes[2].max, 0.5);
});

test('parallel coordinates: brushes keep the designs inside every range', () => {
  const axes = parallelAxes(designs, ['shape', 'cost']);
  assert.equal(insideRanges(axes, new Map()), null);
  assert.deepEqual(insideRanges(axes, new Map([['cost', [0.4, 1]]])), [0, 1]);
  assert.deepEqual(insideRanges(axes, new Map([['cost', [0.4, 1]], ['lengths[0]', [1.9, 2.1]]])), [1]);
  assert.deepEqual(insideRanges(axes, new Map([['M2', [0.6, 0.7]]])), []);
});

test('the ranking query names weights and bounds as the service reads them', () => {
  assert.equal(rankQuery({ method: 'asf', weights: { shape: 0.6, cost: 0.2, work: 0.2 }, max: { cost: 1, shape: NaN }, top: 5 }),
    'rank=asf&weights=shape:0.6,cost:0.2,work:0.2&max=cost:1&top=5');
  assert.equal(rankQuery({ method: 'knee', weights: { shape: 0.6 }, max: {}, top: 3 }), 'rank=knee&top=3');
});

test('timing measures leave no marks and stay bounded however long the page lives', () => {
  performance.clearMarks();
  performance.clearMeasures();
  const end = timing();
  end('first');
  const [first] = performance.getEntriesByName('first');
  assert.equal(first.entryType, 'measure');
  assert.ok(first.duration >= 0);
  for (let i = 0; i < 3 * MEASURES_KEPT; i++) timing()(`draw ${i}`);
  assert.equal(performance.getEntriesByType('mark').length, 0, 'no marks left behind');
  const held = performance.getEntriesByType('measure');
  assert.ok(held.length > 0 && held.length <= MEASURES_KEPT, `${held.length} measures held`);
  assert.equal(held.at(-1).name, `draw ${3 * MEASURES_KEPT - 1}`, 'the latest is kept');
});
