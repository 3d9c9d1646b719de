// Exact hypervolume of a front of two or three objectives (all minimised) against a reference
// point, for comparing jobs on one reference (each job's own reports use its own).

/** The hypervolume of `points` (arrays of 2 or 3 numbers) against `reference`; null otherwise. */
export function hypervolume(points, reference) {
  const inside = points.filter((p) => p.length === reference.length && p.every((v, i) => Number.isFinite(v) && v < reference[i]));
  if (reference.length === 2) return area(inside, reference);
  if (reference.length === 3) return volume(inside, reference);
  if (reference.length === 1) return inside.length ? reference[0] - Math.min(...inside.map((p) => p[0])) : 0;
  return null;
}

function area(points, [rx, ry]) {
  const xs = [];
  const ys = [];
  for (const [x, y] of points) insert(xs, ys, x, y);
  return staircaseArea(xs, ys, rx, ry);
}

/**
 * A sweep along the third objective: between consecutive z, the dominated area of the points
 * below in (x, y), kept as a staircase (x ascending, y descending).
 */
function volume(points, [rx, ry, rz]) {
  const sorted = [...points].sort((a, b) => a[2] - b[2]);
  const xs = [];
  const ys = [];
  let total = 0;
  for (let i = 0; i < sorted.length; i++) {
    const [x, y, z] = sorted[i];
    insert(xs, ys, x, y);
    const nextZ = i + 1 < sorted.length ? sorted[i + 1][2] : rz;
    if (nextZ > z) total += staircaseArea(xs, ys, rx, ry) * (nextZ - z);
  }
  return total;
}

function insert(xs, ys, x, y) {
  // First point with xs[j] > x; the one before it (if any) has the largest x <= x.
  let lo = 0;
  let hi = xs.length;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (xs[mid] <= x) lo = mid + 1; else hi = mid; }
  if (lo > 0 && ys[lo - 1] <= y) return; // dominated (or equal)
  let end = lo;
  while (end < xs.length && ys[end] >= y) end++;
  // Points at the same x with a larger y are dominated too.
  let start = lo;
  while (start > 0 && xs[start - 1] === x) start--;
  xs.splice(start, end - start, x);
  ys.splice(start, end - start, y);
}

function staircaseArea(xs, ys, rx, ry) {
  let total = 0;
  for (let i = 0; i < xs.length; i++) total += ((i + 1 < xs.length ? xs[i + 1] : rx) - xs[i]) * (ry - ys[i]);
  return total;
}
