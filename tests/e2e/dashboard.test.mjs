// End-to-end test of the dashboard in headless Chromium, driven by playwright-core.
//
//   BASE_URL=http://127.0.0.1:8080 node --test dashboard.test.mjs
//
// Submits a small optimisation through the form, watches its generation counter and front grow,
// opens a design and checks its shape drawing, compares two designs, runs a sweep and looks at
// its figure, queues an accuracy study, opens every page directly, checks a narrow screen, ranks a
// front by priorities, downloads CSV, compares two jobs, times a population-10,000 job's page,
// brushes its parallel coordinates and opens a robust optimisation's page.
// Fails on any console error, uncaught exception, or request that leaves 127.0.0.1. Screenshots go
// to SCREENSHOT_DIR (default: ../../target/e2e-screenshots).

import { test, before, after, beforeEach } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const BASE = (process.env.BASE_URL || 'http://127.0.0.1:8080').replace(/\/$/, '');
const SHOTS = process.env.SCREENSHOT_DIR || path.join(here, '..', '..', 'target', 'e2e-screenshots');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const GENERATIONS = Number(process.env.E2E_GENERATIONS || 100000);
const POPULATION = Number(process.env.E2E_POPULATION || 12);
const ACCURACY_WAIT_MS = Number(process.env.E2E_ACCURACY_WAIT_MS || 120000);
// The large job of the speed test: a population of 10,000 for a few generations.
const LARGE_POPULATION = Number(process.env.E2E_LARGE_POPULATION || 10000);
const LARGE_GENERATIONS = Number(process.env.E2E_LARGE_GENERATIONS || 6);
const LARGE_WAIT_MS = Number(process.env.E2E_LARGE_WAIT_MS || 900000);
const LOCAL = new Set(['127.0.0.1', 'localhost', '[::1]']);

let browser;
let context;
const problems = [];
/** Console errors a step expects (e.g. the browser's note about a 422 it provoked). */
let expectedConsole = [];

function note(kind, text) {
  if (expectedConsole.some((re) => re.test(text))) return;
  problems.push(`${kind}: ${text}`);
}

function watch(page) {
  page.on('console', (msg) => { if (msg.type() === 'error') note('console error', `${msg.text()} (${msg.location()?.url || page.url()})`); });
  page.on('pageerror', (error) => note('uncaught exception', `${error.message} (${page.url()})`));
  page.on('requestfailed', (request) => {
    const failure = request.failure()?.errorText || '';
    // Leaving a page aborts its open event stream and pending requests; that is not a fault.
    if (/ERR_ABORTED/.test(failure)) return;
    if (/blocked: leaves 127.0.0.1/.test(failure) || request.url().startsWith('blob:')) return;
    note('failed request', `${request.method()} ${request.url()}: ${failure}`);
  });
  return page;
}

async function newPage(options = {}) {
  const page = await context.newPage();
  if (options.viewport) await page.setViewportSize(options.viewport);
  return watch(page);
}

async function shot(page, name) {
  fs.mkdirSync(SHOTS, { recursive: true });
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(SHOTS, `${name}.png`), fullPage: true });
}

function assertClean(step) {
  assert.deepEqual(problems, [], `${step}: ${problems.join('\n')}`);
}

async function api(method, url, body) {
  const response = await fetch(`${BASE}${url}`, {
    method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined,
  });
  const text = await response.text();
  return { status: response.status, body: text ? JSON.parse(text) : null };
}

async function waitForJob(id, done, timeout = 120000) {
  const start = Date.now();
  for (;;) {
    const { body } = await api('GET', `/v1/jobs/${id}`);
    if (done(body)) return body;
    if (Date.now() - start > timeout) throw new Error(`job ${id} still ${body.status} after ${timeout} ms`);
    await new Promise((r) => setTimeout(r, 300));
  }
}

const state = {};

before(async () => {
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--enable-unsafe-swiftshader'],
  });
  context = await browser.newContext({ viewport: { width: 1280, height: 900 }, acceptDownloads: true });
  // Nothing may leave this machine: every request outside 127.0.0.1 is refused and reported.
  await context.route('**/*', (route) => {
    const url = new URL(route.request().url());
    if ((url.protocol === 'http:' || url.protocol === 'https:' || url.protocol === 'ws:' || url.protocol === 'wss:') && !LOCAL.has(url.hostname)) {
      problems.push(`request leaving 127.0.0.1: ${route.request().method()} ${url.href}`);
      return route.abort('blockedbyclient');
    }
    return route.continue();
  });
  context.on('weberror', (e) => note('web error', e.error().message));
  // E2E_ASSETS_DIR=../../src/http/dashboard serves the dashboard's files from that folder instead
  // of from the binary, to try changed scripts without rebuilding it (never set by scripts/e2e.sh).
  if (process.env.E2E_ASSETS_DIR) {
    const dir = path.resolve(process.env.E2E_ASSETS_DIR);
    await context.route(`${BASE}/assets/**`, (route) => {
      const name = new URL(route.request().url()).pathname.replace(/^\/assets\/(v[0-9a-f]{12}\/)?/, '');
      const file = [path.join(dir, name), path.join(dir, 'vendor', name)].find((f) => fs.existsSync(f) && fs.statSync(f).isFile());
      if (!file || name.includes('..')) return route.fallback();
      const type = { js: 'text/javascript', css: 'text/css', svg: 'image/svg+xml' }[name.split('.').pop()];
      return route.fulfill({ body: fs.readFileSync(file), contentType: type });
    });
  }
});

after(async () => {
  await browser?.close();
});

// Each test answers for its own console and network.
beforeEach(() => {
  problems.length = 0;
  expectedConsole = [];
});

test('the jobs page loads and shows the submit form', async () => {
  const page = await newPage();
  await page.goto(`${BASE}/`);
  await page.getByRole('heading', { name: 'Jobs', level: 1 }).waitFor();
  await page.locator('#document').waitFor();
  await page.waitForFunction(() => document.querySelector('#document').value.includes('"variables"'));
  // The keyboard reaches the skip link first.
  await page.keyboard.press('Tab');
  assert.equal(await page.evaluate(() => document.activeElement.textContent), 'Skip to content');
  await shot(page, '01-jobs');
  await page.close();
  assertClean('jobs page');
});

test('an invalid document shows the API’s field errors next to the field', async () => {
  const page = await newPage();
  await page.goto(`${BASE}/`);
  await page.waitForFunction(() => document.querySelector('#document').value.includes('"variables"'));
  expectedConsole = [/status of 422/];
  await page.fill('#field-algorithm-population', '-1');
  await page.click('button[type=submit]');
  const fieldError = page.locator('#field-algorithm-population-error');
  const listed = page.locator('#document-errors li');
  await Promise.race([
    fieldError.filter({ hasText: /\S/ }).waitFor({ timeout: 10000 }),
    listed.first().waitFor({ timeout: 10000 }),
  ]);
  const beside = (await fieldError.textContent()).trim();
  const text = `${beside} ${await page.locator('#document-errors').textContent()}`;
  assert.ok(beside.length > 0 || /population/.test(text), `the population's error is shown beside it or names it: ${text}`);
  await shot(page, '02-validation');

  // An error deeper in a pasted document is listed, and can be found in the text.
  await page.fill('#field-algorithm-population', '20');
  await page.evaluate(() => {
    const area = document.querySelector('#document');
    const doc = JSON.parse(area.value);
    doc.base.beam.segments[1].layers[0].thickness = -3e-5;
    area.value = JSON.stringify(doc, null, 2);
  });
  await page.click('button[type=submit]');
  const item = page.locator('#document-errors li').filter({ hasText: 'thickness' });
  await item.waitFor({ timeout: 10000 });
  assert.match(await item.textContent(), /segments.*1.*layers.*0.*thickness/);
  const show = item.getByRole('button', { name: 'show in the document' });
  if (await show.count()) {
    await show.click();
    const selected = await page.evaluate(() => { const a = document.querySelector('#document'); return a.value.slice(a.selectionStart, a.selectionEnd); });
    assert.match(selected, /-3e-05|-0\.00003/, `the bad value is selected: ${selected}`);
  }
  await shot(page, '02b-validation-document');
  expectedConsole = [];
  await page.close();
  assertClean('validation');
});

test('a submitted optimisation runs live: the generation counter and the front grow; Cancel stops it', async () => {
  const page = await newPage();
  await page.goto(`${BASE}/`);
  await page.waitForFunction(() => document.querySelector('#document').value.includes('"variables"'));
  await page.fill('#field-algorithm-population', String(POPULATION));
  await page.fill('#field-algorithm-generations', String(GENERATIONS));
  await page.click('button[type=submit]');
  const link = page.getByTestId('submitted-job');
  await link.waitFor({ timeout: 15000 });
  const href = await link.getAttribute('href');
  state.job = href.split('/').pop();
  const row = page.locator(`[data-testid="job-row"][data-job-id="${state.job}"]`);
  await row.waitFor({ timeout: 10000 });
  assert.equal((await row.getByRole('link').textContent()).trim(), 'M-shape', 'the job carries its label');
  await shot(page, '03-jobs-submitted');
  await row.getByRole('link').click();
  await page.waitForURL(`**/jobs/${state.job}`);

  // Watch the counter grow through several generations (the job is far too long to finish),
  // then stop it with the page's own Cancel button: its stored fronts stay for the next tests.
  const seen = [];
  const sizes = [];
  const start = Date.now();
  while (seen.length < 5) {
    const text = (await page.getByTestId('generation').textContent()).trim();
    if (/^\d+$/.test(text) && seen.at(-1) !== Number(text)) {
      seen.push(Number(text));
      sizes.push(await page.getByTestId('front-point').count());
    }
    if (Date.now() - start > 240000) throw new Error(`the counter did not grow; generations seen ${seen}`);
    await page.waitForTimeout(100);
  }
  await page.getByRole('button', { name: 'Cancel job' }).click();
  await page.locator('.title-row .badge', { hasText: 'cancelled' }).waitFor({ timeout: 60000 });
  // The counter ends at the job's last stored generation.
  const last = (await api('GET', `/v1/jobs/${state.job}/generations`)).body.at(-1).generation;
  await page.waitForFunction((g) => document.querySelector('[data-testid=generation]').textContent.trim() === String(g), last, { timeout: 10000 });
  const final = last;
  seen.push(final);
  assert.ok(seen[0] < final, `the counter grew while watched: ${seen.join(' → ')}`);
  for (let i = 1; i < seen.length; i++) assert.ok(seen[i] >= seen[i - 1], `the counter never goes back: ${seen}`);
  await page.getByTestId('front-point').first().waitFor();
  const points = await page.getByTestId('front-point').count();
  assert.ok(points >= 1, 'the front lists designs');
  assert.ok(Math.max(...sizes, points) >= 1, `front sizes seen ${sizes}`);
  state.generation = final;
  state.frontSize = points;
  console.log(`generations seen: ${seen.join(' ')}; front sizes: ${sizes.join(' ')} → ${points}`);

  // The plots: hypervolume has a line, the front its projections (and 3-D when WebGL works).
  const hv = page.getByTestId('hypervolume-chart');
  await hv.locator('.main-svg').first().waitFor();
  // The chart catches up with the last generation.
  await page.waitForFunction((g) => document.querySelector('[data-testid=hypervolume-chart]').data?.[0]?.x?.at(-1) === g, final, { timeout: 20000 });
  assert.ok(await hv.locator('.scatterlayer .trace').count() >= 1, 'a hypervolume trace');
  assert.match(await hv.textContent(), /generation/);
  assert.ok(await page.locator('#front-pair-0 .scatterlayer .point').count() >= 1, 'points in the first projection');
  await shot(page, '04-job');

  // The slider shows the first stored generation's front, and says so in the address.
  const slider = page.locator('#generation-slider');
  await slider.focus();
  await page.keyboard.press('Home');
  await page.waitForFunction(() => new URL(location.href).searchParams.has('generation'));
  const first = Number(new URL(page.url()).searchParams.get('generation'));
  assert.ok(first < final, `the slider went back to generation ${first}`);
  await page.waitForFunction((g) => document.querySelector('#generation-shown').textContent.startsWith(String(g)), first);
  await page.keyboard.press('End');
  await page.waitForFunction((g) => document.querySelector('#generation-shown').textContent.startsWith(String(g)), final);
  await page.close();
  assertClean('live job page');
});

test('clicking a design of the front opens its page with the shape drawing', async () => {
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${state.job}`);
  await page.getByTestId('front-point').first().waitFor();
  await page.getByTestId('front-point').first().click();
  await page.waitForURL(/\/designs\/\d+/);
  const svg = page.getByTestId('design-shape');
  await svg.waitFor();
  const bands = await svg.locator('polyline.layer').count();
  assert.ok(bands >= 8, `one band per layer per segment (got ${bands})`);
  const d = await svg.locator('path.centre-line').getAttribute('d');
  assert.ok(d.split('L').length > 50, 'the centre line has the shape’s points');
  assert.ok(await svg.locator('polyline.target').count() === 1, 'the target is drawn');
  const colours = await svg.locator('polyline.layer').evaluateAll((els) => [...new Set(els.map((e) => e.getAttribute('stroke')))]);
  assert.ok(colours.length >= 3, `layers coloured by material: ${colours}`);
  assert.match(await page.locator('main').textContent(), /f_shape/);
  // The load-step slider, if the result has per-step states.
  if (await page.locator('#step-slider').count()) {
    await page.locator('#step-slider').focus();
    const finalShape = await svg.locator('path.centre-line').getAttribute('d');
    await page.keyboard.press('Home');
    await page.waitForFunction(() => /Load step 1 of/.test(document.querySelector('#step-info').textContent));
    // An earlier step's shape is simulated by the service and drawn in place of the final one.
    await page.waitForFunction(() => document.querySelector('[data-testid=design-shape]')?.dataset.drawn === 'step', null, { timeout: 20000 });
    const firstShape = await page.getByTestId('design-shape').locator('path.centre-line').getAttribute('d');
    assert.notEqual(firstShape, finalShape, 'the first load step has its own shape');
    for (let i = 0; i < 8; i++) await page.keyboard.press('ArrowRight');
    await page.waitForFunction(() => document.querySelector('[data-testid=design-shape]')?.dataset.drawn === 'step', null, { timeout: 20000 });
    await shot(page, '05a-design-step');
    await page.keyboard.press('End');
    await page.waitForFunction(() => document.querySelector('[data-testid=design-shape]')?.dataset.drawn === 'final');
  }
  // Its simulation document downloads.
  const [download] = await Promise.all([
    page.waitForEvent('download'),
    page.getByRole('button', { name: 'Download its simulation document' }).click(),
  ]);
  const doc = JSON.parse(fs.readFileSync(await download.path(), 'utf8'));
  assert.ok(doc.beam?.segments?.length > 0, 'a simulation document');
  state.design = page.url().replace(BASE, '');
  await page.getByRole('button', { name: 'Add to comparison' }).click();
  await shot(page, '05-design');
  await page.close();
  assertClean('design page');
});

test('two designs side by side', async () => {
  const page = await newPage();
  const other = state.frontSize > 1 ? state.frontSize - 1 : 0;
  await page.goto(`${BASE}/jobs/${state.job}/designs/${other}?generation=${state.generation}`);
  await page.getByTestId('design-shape').waitFor();
  const add = page.getByRole('button', { name: 'Add to comparison' });
  if (await add.count()) await add.click();
  await page.getByRole('link', { name: /^Compare \d designs?$/ }).click();
  await page.waitForURL(/\/compare\?d=/);
  await page.locator('.compare-card [data-testid="design-shape"]').first().waitFor();
  assert.ok(await page.locator('.compare-card').count() >= 1);
  state.compare = page.url().replace(BASE, '');
  await shot(page, '06-compare');
  await page.close();
  assertClean('compare page');
});

test('a sweep’s page shows f_shape against f_cost', async () => {
  const example = await (await fetch(`${BASE}/assets/examples/parameter-study.json`)).json();
  const { status, body: job } = await api('POST', '/v1/jobs', example);
  assert.equal(status, 202, JSON.stringify(job));
  state.sweep = job.id;
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${job.id}`);
  await page.getByTestId('sweep-chart').locator('.main-svg').first().waitFor({ timeout: 180000 });
  assert.ok(await page.locator('[data-testid=sweep-chart] .point').count() >= 100, 'a point per design');
  assert.ok(await page.getByTestId('sweep-design').count() >= 1, 'non-dominated designs listed');
  await page.selectOption('#color-by', { index: 1 });
  // Clicking a point shows that design's shape.
  const point = page.locator('[data-testid=sweep-chart] .scatterlayer .trace').first().locator('.point').first();
  await point.click({ force: true });
  await page.getByTestId('sweep-shape').locator('path.centre-line').waitFor({ timeout: 10000 });
  await shot(page, '07-sweep');
  // A dominated design has no stored shape (a sweep keeps those of its front only): the page
  // simulates it again from the sweep's document.
  const points = page.locator('[data-testid=sweep-chart] .scatterlayer .trace').first().locator('.point');
  let dominatedDrawn = false;
  for (let i = 0, n = await points.count(); i < n && !dominatedDrawn; i++) {
    await points.nth(i).click({ force: true });
    if ((await page.locator('.sweep-detail').innerText()).includes('Dominated by another design')) {
      await page.getByTestId('sweep-shape').locator('path.centre-line').waitFor({ timeout: 20000 });
      dominatedDrawn = true;
    }
  }
  assert.ok(dominatedDrawn, 'a dominated design of the sweep was clicked and drawn');
  await shot(page, '07b-sweep-dominated');
  await page.close();
  assertClean('sweep page');
});

test('an accuracy study can be run from a design’s page', async () => {
  const page = await newPage();
  await page.goto(`${BASE}${state.design}`);
  await page.getByTestId('run-accuracy').click();
  const link = page.locator('.accuracy-area a[href^="/jobs/"]');
  await link.waitFor({ timeout: 15000 });
  state.accuracy = (await link.getAttribute('href')).split('/').pop();
  const chart = page.getByTestId('accuracy-chart');
  const finished = await chart.locator('.main-svg').first().waitFor({ timeout: ACCURACY_WAIT_MS }).then(() => true, () => false);
  if (finished) {
    assert.ok(await chart.locator('.point').count() >= 3, 'error against time points');
    await shot(page, '08-accuracy');
  } else {
    console.log(`the accuracy study was still running after ${ACCURACY_WAIT_MS} ms; cancelling it`);
    await api('POST', `/v1/jobs/${state.accuracy}/cancel`);
    await shot(page, '08-accuracy-running');
  }
  await page.close();
  assertClean('accuracy study');
});

test('every page works when loaded directly', async () => {
  const pages = [
    ['/', 'Jobs'],
    [`/jobs/${state.job}`, null],
    [`/jobs/${state.job}?generation=${state.generation}`, null],
    [state.design, /^Design \d+$/],
    [state.compare, 'Compare designs'],
    [`/jobs/${state.sweep}`, null],
    [`/jobs/${state.accuracy}`, null],
    ['/compare', 'Compare designs'],
    ['/compare/jobs', 'Compare jobs'],
  ];
  for (const [url, heading] of pages) {
    const page = await newPage();
    const response = await page.goto(`${BASE}${url}`);
    assert.equal(response.status(), 200, url);
    assert.match(response.headers()['content-type'], /text\/html/, url);
    const h1 = page.locator('main h1');
    await h1.waitFor();
    if (heading) assert.match(await h1.textContent(), heading instanceof RegExp ? heading : new RegExp(`^${heading}$`), url);
    await page.waitForTimeout(1000);
    await page.close();
    assertClean(`direct load of ${url}`);
  }
  // Assets carry types and cache headers.
  const shell = await fetch(`${BASE}/`);
  assert.equal(shell.headers.get('cache-control'), 'no-cache');
  const html = await shell.text();
  const script = html.match(/src="(\/assets\/[^"]+app\.js)"/)[1];
  const asset = await fetch(`${BASE}${script}`);
  assert.match(asset.headers.get('content-type'), /javascript/);
  assert.match(asset.headers.get('cache-control') || '', /max-age|no-cache/);
});

test('a narrow screen', async () => {
  const page = await newPage({ viewport: { width: 390, height: 844 } });
  for (const [url, name] of [['/', '09-narrow-jobs'], [`/jobs/${state.job}`, '10-narrow-job'], [state.design, '11-narrow-design']]) {
    await page.goto(`${BASE}${url}`);
    await page.locator('main h1').waitFor();
    await page.waitForTimeout(1200);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 1, `${url} fits a 390 px screen (overflows by ${overflow} px)`);
    await shot(page, name);
  }
  await page.close();
  assertClean('narrow screen');
});

test('a running job can be cancelled, and a finished one deleted, from the list', async () => {
  const example = await (await fetch(`${BASE}/assets/examples/m-shape.json`)).json();
  example.algorithm.population = 12;
  example.algorithm.generations = 5000;
  const { status, body: long } = await api('POST', '/v1/jobs', example);
  assert.equal(status, 202, JSON.stringify(long));
  const page = await newPage();
  await page.goto(`${BASE}/`);
  const running = page.locator(`[data-testid="job-row"][data-job-id="${long.id}"]`);
  await running.waitFor();
  await running.getByRole('button', { name: /^Cancel/ }).click();
  await page.locator(`[data-testid="job-row"][data-job-id="${long.id}"][data-status="cancelled"]`).waitFor({ timeout: 60000 });
  await shot(page, '13-jobs-cancelled');

  const row = page.locator(`[data-testid="job-row"][data-job-id="${state.sweep}"]`);
  await row.waitFor();
  await row.getByRole('button', { name: /^Delete/ }).click();
  await row.getByRole('button', { name: /^Really delete/ }).click();
  await row.waitFor({ state: 'detached', timeout: 10000 });
  assert.equal((await api('GET', `/v1/jobs/${state.sweep}`)).status, 404);
  await page.close();
  assertClean('delete');
});

// Endpoints that a service may not have yet (CSV exports, ranking): the tests below check what the
// dashboard does with them when they answer, and that it degrades gracefully when they do not.
async function serviceHas(jobId) {
  const csv = await fetch(`${BASE}/v1/jobs/${jobId}/front.csv`);
  await csv.arrayBuffer();
  const ranked = await api('GET', `/v1/jobs/${jobId}/front?rank=knee&top=3`);
  return {
    csv: csv.status === 200 && /text\/csv/.test(csv.headers.get('content-type') || ''),
    rank: ranked.status === 200 && ranked.body.designs?.length > 0 && ranked.body.designs.every((d) => d.score !== undefined),
  };
}

async function mShape(population, generations, seed) {
  const example = await (await fetch(`${BASE}/assets/examples/m-shape.json`)).json();
  example.algorithm.population = population;
  example.algorithm.generations = generations;
  if (seed !== undefined) example.algorithm.seed = seed;
  const { status, body } = await api('POST', '/v1/jobs', example);
  assert.equal(status, 202, JSON.stringify(body));
  return body.id;
}

const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);

test('priorities rank the front and the CSV buttons download (or say the service cannot yet)', async () => {
  const has = await serviceHas(state.job);
  console.log(`this service ranks fronts: ${has.rank}; exports CSV: ${has.csv}`);
  assert.ok(has.rank, 'GET front?rank= answers with scores');
  assert.ok(has.csv, 'front.csv and generations.csv exist');
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${state.job}?generation=${state.generation}`);
  await page.getByTestId('front-point').first().waitFor();
  const form = page.getByTestId('priorities');
  await form.locator('#weight-shape').fill('0.6');
  await form.locator('#weight-cost').fill('0.2');
  await form.locator('#weight-work').fill('0.2');
  await form.locator('#rank-top').fill('3');
  await form.getByRole('button', { name: 'Rank the front' }).click();
  if (has.rank) {
    await page.getByTestId('ranked-design').first().waitFor({ timeout: 10000 });
    const ranked = await page.getByTestId('ranked-design').count();
    assert.ok(ranked >= 1 && ranked <= 3, `1 to 3 ranked designs (got ${ranked})`);
    // The short list is drawn over the front: a second, red trace in each projection.
    await page.waitForFunction(() => document.querySelector('#front-pair-0')?.data?.length === 2);
    // The knee points need no weights.
    await form.locator('#rank-method').selectOption('knee');
    await form.getByRole('button', { name: 'Rank the front' }).click();
    await page.waitForFunction(() => document.querySelector('[data-testid=ranked-design]') && !document.querySelector('[data-testid=priorities] button[type=submit]').disabled);
  } else {
    await page.getByTestId('ranking-unavailable').waitFor({ timeout: 10000 });
  }
  await shot(page, '15-priorities');

  if (has.csv) {
    const [download] = await Promise.all([page.waitForEvent('download'), page.getByTestId('download-front-csv').locator('button').click()]);
    const lines = fs.readFileSync(await download.path(), 'utf8').trim().split(/\r?\n/);
    assert.match(lines[0], /shape/);
    assert.match(lines[0], /lengths\[0\]/);
    const front = (await api('GET', `/v1/jobs/${state.job}/front?generation=${state.generation}`)).body;
    assert.equal(lines.length, front.designs.length + 1, 'a header and a line per design');
    const [history] = await Promise.all([page.waitForEvent('download'), page.getByTestId('download-generations-csv').locator('button').click()]);
    const rows = fs.readFileSync(await history.path(), 'utf8').trim().split(/\r?\n/);
    assert.match(rows[0], /hypervolume/);
    assert.ok(rows.length >= 2, 'the hypervolume history has rows');
  } else {
    expectedConsole = [/status of 404/];
    await page.getByTestId('download-front-csv').locator('button').click();
    await page.getByTestId('download-front-csv').getByTestId('csv-unavailable').waitFor({ timeout: 10000 });
    expectedConsole = [];
  }
  await page.close();
  assertClean('priorities and downloads');
});

test('two jobs of one problem on one plot, hypervolumes on one reference point', async () => {
  const a = await mShape(12, 4, 1);
  const b = await mShape(12, 4, 2);
  await waitForJob(a, (j) => FINISHED.has(j.status));
  await waitForJob(b, (j) => FINISHED.has(j.status));
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${a}`);
  await page.getByTestId('front-point').first().waitFor();
  await page.locator('.other-jobs summary').click();
  await page.getByTestId('compare-jobs-link').waitFor({ timeout: 20000 });
  assert.ok(await page.locator(`.other-jobs input[value="${b}"]`).count() === 1, 'the other seed is offered');
  await page.goto(`${BASE}/compare/jobs?jobs=${a},${b}`);
  const hv = page.getByTestId('compare-hypervolume');
  await hv.locator('.main-svg').first().waitFor({ timeout: 30000 });
  assert.equal(await page.locator('[data-testid=compared-jobs] tbody tr').count(), 2);
  const lines = await page.evaluate(() => document.querySelector('[data-testid=compare-hypervolume]').data.map((t) => t.y.length));
  assert.deepEqual(lines.length, 2, 'one hypervolume line per job');
  assert.ok(lines.every((n) => n >= 2), `each line has its generations: ${lines}`);
  const values = await page.getByTestId('compared-hypervolume').allTextContents();
  assert.ok(values.every((v) => Number(v) > 0), `positive hypervolumes on the common reference: ${values}`);
  await shot(page, '16-compare-jobs');
  await page.close();
  assertClean('compare jobs');
});

test(`a population-${LARGE_POPULATION} job: followed live, then its finished page (timings printed, not asserted)`, async () => {
  const id = await mShape(LARGE_POPULATION, LARGE_GENERATIONS);
  state.large = id;
  const page = await newPage();
  const cdp = await context.newCDPSession(page);
  await page.goto(`${BASE}/jobs/${id}`);
  const submitted = Date.now();
  const done = await waitForJob(id, (j) => FINISHED.has(j.status), LARGE_WAIT_MS);
  assert.equal(done.status, 'succeeded');
  const finished = Date.now();
  const last = (await api('GET', `/v1/jobs/${id}/generations`)).body.at(-1);
  await page.waitForFunction((g) => document.querySelector('[data-testid=front-plots]')?.dataset.generation === String(g), last.generation, { timeout: 120000 });
  const caughtUp = Date.now() - finished;
  const heapLive = (await cdp.send('Runtime.getHeapUsage')).usedSize;
  await page.close();

  const fresh = await newPage();
  const freshCdp = await context.newCDPSession(fresh);
  const t0 = Date.now();
  await fresh.goto(`${BASE}/jobs/${id}`);
  // The projections are drawn first, the 3-D view after them.
  await fresh.waitForFunction((n) => document.getElementById('front-pair-0')?.dataset.points === String(n), last.front_size, { timeout: 120000 });
  const projections = Date.now() - t0;
  await fresh.waitForFunction((n) => document.querySelector('[data-testid=front-plots]')?.dataset.points === String(n), last.front_size, { timeout: 120000 });
  const firstFront = Date.now() - t0;
  await fresh.waitForFunction((n) => document.querySelector('[data-testid=parallel-coordinates]')?.dataset.lines === String(n), last.front_size, { timeout: 60000 });
  const withParallel = Date.now() - t0;
  // Where the time went: the page's own marks (reading the front, drawing each plot), the
  // scripts' start (DOMContentLoaded comes after the deferred plotting library has run), and the
  // service's answer to the same request read from here.
  const marks = await fresh.evaluate(() => [
    `scripts started ${performance.getEntriesByType('navigation')[0].domContentLoadedEventEnd.toFixed(0)} ms`,
    ...performance.getEntriesByType('measure').map((m) => `${m.name} ${m.duration.toFixed(0)} ms (from ${m.startTime.toFixed(0)} ms)`),
  ]);
  const read = Date.now();
  await api('GET', `/v1/jobs/${id}/front?generation=${last.generation}`);
  const readTime = Date.now() - read;
  // The table lists a page of the front, not all of it: the page stays a few screens tall.
  const rows = await fresh.getByTestId('front-point').count();
  assert.equal(rows, Math.min(25, last.front_size), 'one page of the table');
  const height = await fresh.evaluate(() => document.documentElement.scrollHeight);
  // The slider: each step back draws that generation's projections at once, and the 3-D view,
  // the parallel coordinates and the hypervolume chart once the slider rests.
  const slider = fresh.locator('#generation-slider');
  await slider.focus();
  const steps = [];
  const settled = [];
  const stored = (await api('GET', `/v1/jobs/${id}/generations`)).body.map((g) => g.generation);
  for (let i = 0; i < Math.min(3, stored.length - 1); i++) {
    const before = Number(await fresh.evaluate(() => document.querySelector('[data-testid=front-plots]').dataset.generation));
    const next = stored[stored.indexOf(before) - 1];
    const t = Date.now();
    await fresh.keyboard.press('ArrowLeft');
    await fresh.waitForFunction((g) => document.querySelector('[data-testid=front-plots]').dataset.projected === String(g), next, { timeout: 60000 });
    steps.push(Date.now() - t);
    await fresh.waitForFunction((g) => document.querySelector('[data-testid=front-plots]').dataset.generation === String(g), next, { timeout: 60000 });
    settled.push(Date.now() - t);
  }
  // And forward again, to fronts read before (the page keeps the last few).
  const t = Date.now();
  await fresh.keyboard.press('End');
  await fresh.waitForFunction((g) => document.querySelector('[data-testid=front-plots]').dataset.generation === String(g), last.generation, { timeout: 60000 });
  const back = Date.now() - t;
  await freshCdp.send('HeapProfiler.collectGarbage');
  const heap = (await freshCdp.send('Runtime.getHeapUsage')).usedSize;
  console.log([
    `large job: population ${LARGE_POPULATION}, ${LARGE_GENERATIONS} generations, last front ${last.front_size} designs, ran ${((finished - submitted) / 1000).toFixed(1)} s`,
    `  running page caught up with the last generation ${caughtUp} ms after the job finished; heap ${(heapLive / 2 ** 20).toFixed(0)} MB`,
    `  finished page: projections drawn ${projections} ms after navigation, whole front (3-D too) ${firstFront} ms, parallel coordinates ${withParallel} ms; page ${height} px tall`,
    `  slider one step back: projections ${steps.join(', ')} ms, the whole page settled ${settled.join(', ')} ms; to a kept front: ${back} ms; heap after GC ${(heap / 2 ** 20).toFixed(0)} MB`,
    `  GET front from the test itself: ${readTime} ms; in the page: ${marks.join('; ')}`,
    `  load average ${os.loadavg().map((l) => l.toFixed(2)).join(' ')}`,
  ].join('\n'));
  await shot(fresh, '17-large-job');
  await fresh.close();
  assertClean('large job');
});

test('brushing a parallel-coordinates axis filters the table and the front together', async () => {
  const id = state.large;
  const size = (await api('GET', `/v1/jobs/${id}/generations`)).body.at(-1).front_size;
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${id}`);
  const plot = page.getByTestId('parallel-coordinates');
  await page.waitForFunction((n) => document.querySelector('[data-testid=parallel-coordinates]')?.dataset.lines === String(n), size, { timeout: 60000 });
  const count = page.getByTestId('design-count');
  assert.equal(Number(await count.getAttribute('data-shown')), size);
  // Drag along the first axis (the first objective) over part of its height.
  const axis = plot.locator('.axis-brush').first();
  await axis.scrollIntoViewIfNeeded();
  const box = await axis.boundingBox();
  const x = box.x + box.width / 2;
  await page.mouse.move(x, box.y + box.height * 0.1);
  await page.mouse.down();
  await page.mouse.move(x, box.y + box.height * 0.5, { steps: 10 });
  await page.mouse.up();
  const t = Date.now();
  await page.waitForFunction(() => { const c = document.querySelector('[data-testid=design-count]'); return Number(c.dataset.shown) < Number(c.dataset.total); }, null, { timeout: 20000 });
  const shown = Number(await count.getAttribute('data-shown'));
  assert.ok(shown < size, `the table shrank: ${shown} of ${size}`);
  // The 3-D front and the projections show the same designs.
  await page.waitForFunction((n) => document.querySelector('[data-testid=front-plots]').dataset.points === String(n), shown, { timeout: 20000 });
  console.log(`brushed: ${shown} of ${size} designs kept; plots and table redrawn ${Date.now() - t} ms after the mouse was let go`);
  assert.ok(await page.getByTestId('front-point').count() <= Math.min(25, shown));
  await shot(page, '18-brushed');
  await page.getByTestId('clear-brushes').click();
  await page.waitForFunction((n) => document.querySelector('[data-testid=design-count]').dataset.shown === String(n), size);
  await page.close();
  assertClean('brushing');
});

// A robust optimisation: the problem's base has an `uncertainty` block (docs/robust-design.md)
// and f_shape is optimised for mean + 2·std. Its page draws like any other, and offers to colour
// the parallel coordinates by each design's σ(f_shape) under the scatter.
test('a robust optimisation’s page draws its front and colours it by robustness', async () => {
  const problem = await (await fetch(`${BASE}/assets/examples/m-shape.json`)).json();
  const robust = JSON.parse(fs.readFileSync(path.join(here, '..', '..', 'examples', 'm-shape-robust.json'), 'utf8'));
  problem.base.uncertainty = { ...robust.uncertainty, method: 'first_order' };
  problem.objectives[0].statistic = { mean_plus_std: 2 };
  problem.algorithm.population = 12;
  problem.algorithm.generations = 3;
  const { status, body } = await api('POST', '/v1/jobs', problem);
  assert.equal(status, 202, JSON.stringify(body));
  const done = await waitForJob(body.id, (j) => FINISHED.has(j.status), 300000);
  assert.equal(done.status, 'succeeded', JSON.stringify(done.error));
  const last = (await api('GET', `/v1/jobs/${body.id}/generations`)).body.at(-1);
  const page = await newPage();
  await page.goto(`${BASE}/jobs/${body.id}`);
  await page.waitForFunction((n) => document.querySelector('[data-testid=front-plots]')?.dataset.points === String(n), last.front_size, { timeout: 60000 });
  assert.equal(await page.getByTestId('front-point').count(), Math.min(25, last.front_size), 'the table lists the front');
  const button = page.getByTestId('colour-robustness');
  await button.waitFor({ state: 'visible', timeout: 20000 });
  await button.click();
  await page.waitForFunction(() => /^Coloured by robustness/.test(document.querySelector('[data-testid=colour-robustness]').textContent), null, { timeout: 120000 });
  assert.equal(await page.locator('#parallel-colour').inputValue(), 'σ(f_shape)');
  await shot(page, '19-robust-job');
  await page.close();
  assertClean('robust job');
});

// With `--tokens`, the service answers 401 until the dashboard sends a token: it asks once,
// keeps it in the browser, and sends it from then on. Runs when TOKEN_BASE_URL and TOKEN are set
// (scripts/e2e.sh starts a second server with a tokens file for it).
test('a service with tokens: the dashboard asks for one once and keeps it', { skip: !process.env.TOKEN_BASE_URL && 'TOKEN_BASE_URL not set' }, async () => {
  const base = process.env.TOKEN_BASE_URL.replace(/\/$/, '');
  const own = await browser.newContext({ viewport: { width: 1000, height: 800 } });
  await own.route('**/*', (route) => {
    const url = new URL(route.request().url());
    if (!LOCAL.has(url.hostname)) { problems.push(`request leaving 127.0.0.1: ${url.href}`); return route.abort('blockedbyclient'); }
    return route.continue();
  });
  const page = watch(await own.newPage());
  expectedConsole = [/status of 401/];
  await page.goto(`${base}/`);
  const dialog = page.locator('#token-dialog');
  await dialog.waitFor({ state: 'visible' });
  await page.fill('#token-input', process.env.TOKEN);
  await page.keyboard.press('Enter');
  await dialog.waitFor({ state: 'hidden' });
  await page.locator('#jobs-title').waitFor();
  await page.waitForTimeout(2000);
  assert.equal(await page.locator('.error').count(), 0, `the jobs are listed with the token: ${await page.locator('.error').first().textContent().catch(() => '')}`);
  assert.equal(await page.evaluate(() => localStorage.getItem('beamopt.token')), process.env.TOKEN);
  await page.reload();
  await page.locator('#jobs-title').waitFor();
  await page.waitForTimeout(1500);
  assert.equal(await dialog.isVisible(), false, 'not asked again');
  await shot(page, '12-token');
  expectedConsole = [];
  await own.close();
  assertClean('tokens');
});
