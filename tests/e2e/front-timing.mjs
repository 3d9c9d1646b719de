// How fast a large optimisation's job page draws its front, load after load: a measuring tool,
// not a test (scripts/e2e.sh does not run it; the e2e test prints the same timings once).
//
//   BASE_URL=http://127.0.0.1:8080 JOB=<id> node front-timing.mjs
//   BASE_URL=… JOB=… LOADS=5 A=old/plotly.min.js B=../../src/http/dashboard node front-timing.mjs
//   BASE_URL=… JOB=… A=http://127.0.0.1:8081 B=http://127.0.0.1:8080 node front-timing.mjs
//
// Without JOB it submits the bundled m-shape example with POPULATION (10,000) and GENERATIONS (6) and
// waits for it. Each load is in a fresh browser context (nothing cached; with WARM=1 after a
// first visit in that context, so what the browser caches is cached). With A and B, loads
// alternate between two variants, so they are compared under the same load of the machine: each
// is a plotting-library file (served in place of the binary's), a folder of dashboard files
// laid out as src/http/dashboard (served in place of all the binary's assets and its shell), or
// the address of another service holding the same job (a copy of the database: `beamopt
// backup`), e.g. an older build. The browser caches nothing it is served by the first two (the
// interception turns its cache off); WARM=1 measures caching with the third only.
// Printed per load: when the scripts started (DOMContentLoaded), the first projection drawn, the
// whole front (3-D too) drawn, the page's own timing marks, and STEPS (3) slider steps back: to
// the projections drawn and to the whole page settled.

import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

const BASE = (process.env.BASE_URL || 'http://127.0.0.1:8080').replace(/\/$/, '');
const LOADS = Number(process.env.LOADS || 3);
const variants = process.env.A && process.env.B ? [['A', process.env.A], ['B', process.env.B]] : [['binary', null]];
const WARM = Boolean(process.env.WARM);
// Slider steps per load, and the pause after each (a person reading the front).
const STEPS = Number(process.env.STEPS || 3);
const PAUSE_MS = Number(process.env.PAUSE_MS || 1000);
const TYPES = { js: 'text/javascript', css: 'text/css', svg: 'image/svg+xml', json: 'application/json' };

/** Serves the assets of a variant: one plotting-library file, or a folder of dashboard files. */
async function serveVariant(context, source) {
  if (source.startsWith('http')) return;
  if (source.endsWith('.js')) {
    const body = fs.readFileSync(source);
    await context.route('**/assets/**/plotly.min.js', (route) => route.fulfill({ body, contentType: TYPES.js }));
    return;
  }
  await context.route('**/assets/**', (route) => {
    const name = new URL(route.request().url()).pathname.replace(/^\/assets\/(v[0-9a-f]{12}\/)?/, '');
    const file = [path.join(source, name), path.join(source, 'vendor', name)].find((f) => fs.existsSync(f) && fs.statSync(f).isFile());
    if (!file || name.includes('..')) return route.fallback();
    return route.fulfill({ body: fs.readFileSync(file), contentType: TYPES[name.split('.').pop()] || 'text/plain' });
  });
  // The folder's shell, naming its assets under an address the route above serves.
  const shell = fs.readFileSync(path.join(source, 'index.html'), 'utf8').replaceAll('{{ASSETS}}', '/assets/v000000000000');
  await context.route('**/jobs/*', (route) => (route.request().resourceType() === 'document'
    ? route.fulfill({ body: shell, contentType: 'text/html; charset=utf-8' })
    : route.fallback()));
}

async function api(method, url, body) {
  const response = await fetch(`${BASE}${url}`, {
    method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined,
  });
  if (!response.ok) throw new Error(`${method} ${url}: ${response.status} ${await response.text()}`);
  return response.json();
}

async function largeJob() {
  if (process.env.JOB) return process.env.JOB;
  const doc = await (await fetch(`${BASE}/assets/examples/m-shape.json`)).json();
  doc.algorithm.population = Number(process.env.POPULATION || 10000);
  doc.algorithm.generations = Number(process.env.GENERATIONS || 6);
  const job = await api('POST', '/v1/jobs', doc);
  const start = Date.now();
  for (;;) {
    const now = await api('GET', `/v1/jobs/${job.id}`);
    if (now.status === 'succeeded') break;
    if (['failed', 'cancelled'].includes(now.status)) throw new Error(`job ${job.id} ${now.status}`);
    await new Promise((r) => setTimeout(r, 1000));
  }
  console.log(`job ${job.id} ran ${((Date.now() - start) / 1000).toFixed(1)} s`);
  return job.id;
}

const id = await largeJob();
const generations = await api('GET', `/v1/jobs/${id}/generations`);
const last = generations.at(-1);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--enable-unsafe-swiftshader'],
});
console.log(`job ${id}: ${generations.length} generations, last front ${last.front_size} designs; load average ${os.loadavg().map((l) => l.toFixed(2)).join(' ')}`);
for (let load = 0; load < LOADS; load++) {
  for (const [name, file] of variants) {
    const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
    if (file) await serveVariant(context, file);
    const base = file?.startsWith('http') ? file.replace(/\/$/, '') : BASE;
    if (WARM) {
      // A first visit fills the browser's cache; the measured one comes after it.
      const first = await context.newPage();
      await first.goto(`${base}/jobs/${id}`);
      await first.waitForFunction((n) => document.querySelector('[data-testid=front-plots]')?.dataset.points === String(n), last.front_size, { timeout: 120000 });
      await first.close();
    }
    const page = await context.newPage();
    page.on('pageerror', (e) => console.log(`  page error: ${e.message}`));
    const t0 = Date.now();
    await page.goto(`${base}/jobs/${id}`);
    await page.waitForFunction(() => document.getElementById('front-pair-0')?.dataset.points, null, { timeout: 120000 });
    const projections = Date.now() - t0;
    await page.waitForFunction((n) => document.querySelector('[data-testid=front-plots]')?.dataset.points === String(n), last.front_size, { timeout: 120000 });
    const whole = Date.now() - t0;
    const marks = await page.evaluate(() => [
      `scripts started ${performance.getEntriesByType('navigation')[0].domContentLoadedEventEnd.toFixed(0)}`,
      ...performance.getEntriesByType('measure').map((m) => `${m.name} ${m.duration.toFixed(0)} (at ${m.startTime.toFixed(0)})`),
    ]);
    // Each step: to the projections drawn (`dataset.projected`; a dashboard without it draws
    // everything before `dataset.generation`), then to the whole page settled.
    const steps = [];
    const settled = [];
    const stepsFrom = await page.evaluate(() => performance.now());
    const stored = generations.map((g) => g.generation);
    await page.locator('#generation-slider').focus();
    for (let i = 0; i < Math.min(STEPS, stored.length - 1); i++) {
      const before = Number(await page.evaluate(() => document.querySelector('[data-testid=front-plots]').dataset.generation));
      const next = stored[stored.indexOf(before) - 1];
      const t = Date.now();
      await page.keyboard.press('ArrowLeft');
      await page.waitForFunction((g) => { const d = document.querySelector('[data-testid=front-plots]').dataset; return (d.projected ?? d.generation) === String(g); }, next, { timeout: 60000 });
      steps.push(Date.now() - t);
      await page.waitForFunction((g) => document.querySelector('[data-testid=front-plots]').dataset.generation === String(g), next, { timeout: 60000 });
      settled.push(Date.now() - t);
      await page.waitForTimeout(PAUSE_MS);
    }
    console.log(`${name} load ${load + 1}: projections ${projections} ms, whole front ${whole} ms; slider steps to the projections ${steps.join(', ')} ms, to a settled page ${settled.join(', ')} ms; load average ${os.loadavg()[0].toFixed(2)}`);
    const stepMarks = await page.evaluate((from) => performance.getEntriesByType('measure').filter((m) => m.startTime >= from)
      .map((m) => `${m.name} ${m.duration.toFixed(0)}`), stepsFrom);
    console.log(`  marks (ms): ${marks.join('; ')}`);
    console.log(`  slider marks (ms): ${stepMarks.join('; ')}`);
    await context.close();
  }
}
await browser.close();
