// Drawing a deformed beam as the project's figures do: each segment's layers as bands along the
// computed centre line, coloured by material (magnetised layers red, deeper with remanence;
// electro-active layers green; passive layers blue), the target dashed over them, on axes in mm.
// Band thicknesses are exaggerated (they grow with the cube root of the layer thickness).

import { h, num } from './util.js';

/** Remanence drawn at full red (the case study's upper bound). */
const FULL_RED_REMANENCE = 0.6;
const EAP = 'rgb(60,170,60)';
const PASSIVE = 'rgb(60,110,200)';

function shade([r, g, b], t) {
  t = Math.max(0, Math.min(1, t));
  const mix = (c) => Math.round(255 + (c - 255) * t);
  return `rgb(${mix(r)},${mix(g)},${mix(b)})`;
}

export function maeColor(remanence) {
  return shade([200, 20, 20], 0.15 + 0.85 * (remanence / FULL_RED_REMANENCE));
}

/** What the drawing needs of a simulation document: segments with coloured layers. */
export function segmentsOf(document) {
  const beam = document?.beam || {};
  const materials = beam.materials || {};
  return (beam.segments || []).map((segment, i) => ({
    index: i,
    length: Number(segment.length) || 0,
    layers: (segment.layers || []).map((layer) => {
      const material = materials[layer.material] || {};
      const remanence = layer.magnetization?.remanence;
      const kind = remanence !== undefined ? 'mae' : material.electrostriction ? 'eap' : 'passive';
      return {
        material: layer.material,
        thickness: Number(layer.thickness) || 0,
        remanence,
        angle: layer.magnetization?.angle_deg,
        kind,
        color: kind === 'mae' ? maeColor(remanence) : kind === 'eap' ? EAP : PASSIVE,
      };
    }),
  }));
}

export function beamLength(document) {
  return segmentsOf(document).reduce((s, seg) => s + seg.length, 0);
}

const TARGETS = {
  'm-shape': [[0.25, 60], [0.25, -60], [0.25, 60], [0.25, -60]],
  ramp: [[1 / 3, 0], [1 / 3, 45], [1 / 3, 0]],
};

/** The target of the document's first shape objective as a polyline, or null. */
export function targetPolyline(document, length) {
  const shape = (document?.objectives || []).find((o) => o.kind === 'shape');
  if (!shape || !shape.target || !(length > 0)) return null;
  const t = shape.target;
  if (t && typeof t === 'object' && Array.isArray(t.points)) return t.points.map((p) => [p[0], p[1]]);
  const panels = typeof t === 'string' ? TARGETS[t] : Array.isArray(t?.panels) ? t.panels : null;
  if (!panels) return null;
  const out = [[0, 0]];
  let [x, z] = [0, 0];
  for (const [fraction, angle] of panels) {
    const a = (angle * Math.PI) / 180;
    x += fraction * length * Math.cos(a);
    z += fraction * length * Math.sin(a);
    out.push([x, z]);
  }
  return out;
}

/** Points of the centre line between arc lengths `from` and `to`, with unit upper normals. */
function piece(shape, length, from, to) {
  const n = shape.length - 1;
  const at = (s) => {
    const u = Math.max(0, Math.min(n, (s / length) * n));
    const k = Math.min(Math.floor(u), n - 1);
    const f = u - k;
    const [a, b] = [shape[k], shape[k + 1]];
    const p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
    const [dx, dz] = [b[0] - a[0], b[1] - a[1]];
    const norm = Math.max(Math.hypot(dx, dz), 1e-300);
    return [p, [-dz / norm, dx / norm]];
  };
  const out = [at(from)];
  for (let k = Math.floor((from / length) * n) + 1; k <= n; k++) {
    const s = (k * length) / n;
    if (s >= to) break;
    out.push(at(s));
  }
  out.push(at(to));
  return out;
}

/** The box holding shapes, targets and the clamp, in metres: [xmin, xmax, zmin, zmax]. */
export function boundsOf(items) {
  const b = [0, 0, 0, 0];
  let length = 0;
  for (const { document, shape, extra } of items) {
    const L = beamLength(document);
    length = Math.max(length, L);
    const pts = [...(shape || []), ...(targetPolyline(document, L) || []), ...(extra || [])];
    for (const [x, z] of pts) {
      b[0] = Math.min(b[0], x); b[1] = Math.max(b[1], x);
      b[2] = Math.min(b[2], z); b[3] = Math.max(b[3], z);
    }
  }
  const margin = 0.08 * (length || 0.01);
  return [b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin];
}

function niceStep(span, ticks) {
  const raw = span / ticks;
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

const fmt = (v) => v.map((x) => x.toFixed(1)).join(',');

/**
 * An SVG of the deformed beam. `options`: `bounds` (to share a scale), `width` (px),
 * `tipPath` (points the tip went through), `marker` (a point to mark, e.g. the tip at a load step),
 * `extra` (more points the view must hold), `title`, `tipSpread` (`{x, z, dx, dz}`: bars of
 * ± dx and ± dz around the tip's mean (x, z), e.g. two standard deviations under scatter).
 */
export function beamSvg(document, shape, options = {}) {
  const segments = segmentsOf(document);
  const length = segments.reduce((s, seg) => s + seg.length, 0);
  const bounds = options.bounds || boundsOf([{ document, shape, extra: options.extra || options.tipPath }]);
  const [x0, x1, z0, z1] = bounds;
  const pad = { left: 52, right: 14, top: 14, bottom: 44 };
  const width = options.width || 640;
  const plotW = width - pad.left - pad.right;
  const scale = plotW / (x1 - x0);
  const plotH = Math.max(80, (z1 - z0) * scale);
  const height = plotH + pad.top + pad.bottom;
  const sx = (x) => pad.left + (x - x0) * scale;
  const sz = (z) => pad.top + (z1 - z) * scale;
  const screen = ([x, z]) => [sx(x), sz(z)];

  const svg = h('svg:svg', {
    viewBox: `0 0 ${width} ${height.toFixed(1)}`,
    class: 'beam-svg',
    role: 'img',
    'aria-label': options.title || 'Deformed shape of the beam over its target',
    'data-testid': options.testid === false ? null : options.testid || 'design-shape',
  });
  svg.style.maxWidth = `${width}px`;
  svg.append(h('svg:title', {}, options.title || 'Deformed shape (solid bands) and target (dashed), x and z in mm'));

  // Axes in millimetres.
  const grid = h('svg:g', { class: 'axes' });
  const step = niceStep((x1 - x0) * 1000, 7) / 1000;
  const zstep = Math.min(step, niceStep((z1 - z0) * 1000, 3) / 1000);
  for (let x = Math.ceil(x0 / step) * step; x <= x1 + 1e-12; x += step) {
    grid.append(h('svg:line', { x1: sx(x), x2: sx(x), y1: pad.top, y2: pad.top + plotH, class: 'grid' }));
    grid.append(h('svg:text', { x: sx(x), y: pad.top + plotH + 16, 'text-anchor': 'middle' }, num(x * 1000)));
  }
  for (let z = Math.ceil(z0 / zstep) * zstep; z <= z1 + 1e-12; z += zstep) {
    grid.append(h('svg:line', { x1: pad.left, x2: pad.left + plotW, y1: sz(z), y2: sz(z), class: 'grid' }));
    grid.append(h('svg:text', { x: pad.left - 6, y: sz(z) + 4, 'text-anchor': 'end' }, num(Math.abs(z) < 1e-12 ? 0 : z * 1000)));
  }
  grid.append(h('svg:rect', { x: pad.left, y: pad.top, width: plotW, height: plotH, class: 'frame' }));
  grid.append(h('svg:text', { x: pad.left + plotW / 2, y: height - 8, 'text-anchor': 'middle', class: 'axis-label' }, 'x (mm)'));
  grid.append(h('svg:text', { x: 14, y: pad.top + plotH / 2, 'text-anchor': 'middle', class: 'axis-label', transform: `rotate(-90 14 ${pad.top + plotH / 2})` }, 'z (mm)'));
  svg.append(grid);

  // The clamp.
  const [cx, cz] = screen([0, 0]);
  svg.append(h('svg:rect', { x: cx - 8, y: cz - 14, width: 8, height: 28, class: 'clamp' }));

  if (shape?.length >= 2 && length > 0) {
    const thicknesses = segments.flatMap((s) => s.layers.map((l) => l.thickness)).filter((t) => t > 0);
    const thinnest = Math.min(...thicknesses);
    const band = (t) => 0.008 * length * scale * Math.cbrt(t / thinnest);
    const layers = h('svg:g', { class: 'layers' });
    let start = 0;
    for (const segment of segments) {
      const end = start + segment.length;
      if (segment.length > 0) {
        const stack = segment.layers.reduce((s, l) => s + band(l.thickness), 0);
        let below = -stack / 2;
        const pts = piece(shape, length, start, end);
        segment.layers.forEach((layer, j) => {
          const w = band(layer.thickness);
          const offset = below + w / 2;
          const points = pts.map(([p, n]) => {
            const [px, py] = screen(p);
            return [px + n[0] * offset, py - n[1] * offset];
          });
          const line = h('svg:polyline', {
            points: points.map(fmt).join(' '),
            stroke: layer.color,
            'stroke-width': w.toFixed(2),
            fill: 'none',
            'stroke-linejoin': 'round',
            class: `layer layer-${layer.kind}`,
          });
          line.append(h('svg:title', {}, `segment ${segment.index + 1}, layer ${j + 1}: ${layer.material}, ${num(layer.thickness * 1e6)} µm${layer.remanence !== undefined ? `, remanence ${num(layer.remanence)} T` : ''}`));
          layers.append(line);
          below += w;
        });
      }
      start = end;
    }
    svg.append(layers);
    const d = shape.map((p, i) => `${i ? 'L' : 'M'}${fmt(screen(p))}`).join(' ');
    svg.append(h('svg:path', { d, class: 'centre-line', fill: 'none' }));
  }

  const target = targetPolyline(document, length);
  if (target) {
    svg.append(h('svg:polyline', { points: target.map((p) => fmt(screen(p))).join(' '), class: 'target', fill: 'none' }));
  }
  if (options.tipPath?.length >= 2) {
    svg.append(h('svg:polyline', { points: options.tipPath.map((p) => fmt(screen(p))).join(' '), class: 'tip-path', fill: 'none' }));
  }
  const spread = options.tipSpread;
  if (spread && [spread.x, spread.z, spread.dx, spread.dz].every(Number.isFinite)) {
    const bars = h('svg:g', { class: 'tip-spread', 'data-testid': 'tip-spread' });
    const [mx, mz] = screen([spread.x, spread.z]);
    const [left, right] = [sx(spread.x - spread.dx), sx(spread.x + spread.dx)];
    const [top, bottom] = [sz(spread.z + spread.dz), sz(spread.z - spread.dz)];
    bars.append(
      h('svg:title', {}, `tip under scatter: x ${num(spread.x * 1000, 4)} ± ${num(spread.dx * 1000, 3)} mm, z ${num(spread.z * 1000, 4)} ± ${num(spread.dz * 1000, 3)} mm`),
      h('svg:line', { x1: left, x2: right, y1: mz, y2: mz }),
      h('svg:line', { x1: mx, x2: mx, y1: top, y2: bottom }),
      ...[left, right].map((x) => h('svg:line', { x1: x, x2: x, y1: mz - 4, y2: mz + 4 })),
      ...[top, bottom].map((y) => h('svg:line', { x1: mx - 4, x2: mx + 4, y1: y, y2: y })),
      h('svg:circle', { cx: mx, cy: mz, r: 3 }));
    svg.append(bars);
  }
  if (options.marker) {
    const [mx, mz] = screen(options.marker);
    svg.append(h('svg:circle', { cx: mx, cy: mz, r: 5, class: 'tip-marker' }));
  }
  return svg;
}

/** The colour key of a document's materials. */
export function legend(document) {
  const segments = segmentsOf(document);
  const seen = new Map();
  for (const s of segments) for (const l of s.layers) {
    const key = l.kind === 'mae' ? 'mae' : `${l.kind}:${l.material}`;
    if (!seen.has(key)) seen.set(key, l);
  }
  const items = [];
  for (const [key, l] of seen) {
    if (key === 'mae') {
      items.push(h('li', {}, h('span', { class: 'swatch gradient', style: `background: linear-gradient(90deg, ${maeColor(0)}, ${maeColor(FULL_RED_REMANENCE)})` }),
        `${l.material} (magnetised; deeper red = higher remanence, 0 → ${FULL_RED_REMANENCE} T)`));
    } else {
      items.push(h('li', {}, h('span', { class: 'swatch', style: `background: ${l.color}` }), `${l.material} (${l.kind === 'eap' ? 'electro-active' : 'passive'})`));
    }
  }
  items.push(h('li', {}, h('span', { class: 'swatch dashed' }), 'target'));
  return h('ul', { class: 'legend' }, items);
}
