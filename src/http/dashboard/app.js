// The dashboard's entry point: picks the page for the address, and follows links inside the
// dashboard without reloading (the server answers every page's address with this same shell).

import { h, clear, errorBox } from './util.js';
import { forgetToken, token } from './api.js';
import * as jobs from './page-jobs.js';
import * as job from './page-job.js';
import * as design from './page-design.js';
import * as compare from './page-compare.js';
import * as compareJobs from './page-compare-jobs.js';

const ROUTES = [
  [/^\/(?:jobs\/?)?$/, jobs],
  [/^\/jobs\/([^/]+)\/?$/, job],
  [/^\/jobs\/([^/]+)\/designs\/(\d+)\/?$/, design],
  [/^\/compare\/jobs\/?$/, compareJobs],
  [/^\/compare\/?$/, compare],
];

const main = document.getElementById('main');
let cleanup = null;
let generation = 0;

function route(pathname) {
  for (const [pattern, page] of ROUTES) {
    const m = pathname.match(pattern);
    if (m) return { page, params: m.slice(1).map(decodeURIComponent) };
  }
  return null;
}

async function show({ focus = false } = {}) {
  const current = ++generation;
  if (cleanup) { try { cleanup(); } catch (e) { console.warn(e); } }
  cleanup = null;
  const url = new URL(location.href);
  const found = route(url.pathname);
  clear(main);
  if (!found) {
    document.title = 'Not found · beamopt';
    main.append(h('h1', {}, 'Not found'), h('p', {}, 'No dashboard page at ', h('code', {}, url.pathname), '. ', h('a', { href: '/' }, 'Back to the jobs')));
    return;
  }
  try {
    const done = await found.page.render(main, found.params, url.searchParams, { navigate });
    if (current !== generation) { if (typeof done === 'function') done(); return; }
    cleanup = typeof done === 'function' ? done : null;
  } catch (e) {
    if (current !== generation) return;
    main.append(errorBox(e, { title: 'This page could not be shown' }));
  }
  markNav(url.pathname);
  if (focus) main.focus({ preventScroll: false });
}

function markNav(pathname) {
  for (const a of document.querySelectorAll('header nav a')) {
    const here = a.getAttribute('href') === '/' ? pathname === '/' || pathname.startsWith('/jobs') : pathname.startsWith(a.getAttribute('href'));
    if (here) a.setAttribute('aria-current', 'page'); else a.removeAttribute('aria-current');
  }
}

/** Goes to a dashboard address without reloading. */
export function navigate(href, { replace = false } = {}) {
  const url = new URL(href, location.href);
  if (url.origin !== location.origin || !route(url.pathname)) { location.href = url.href; return; }
  if (replace) history.replaceState(null, '', url); else history.pushState(null, '', url);
  window.scrollTo(0, 0);
  show({ focus: true });
}

document.addEventListener('click', (event) => {
  if (event.defaultPrevented || event.button !== 0 || event.metaKey || event.ctrlKey || event.shiftKey || event.altKey) return;
  const a = event.target.closest?.('a[href]');
  if (!a || a.target || a.hasAttribute('download')) return;
  const url = new URL(a.href, location.href);
  if (url.origin !== location.origin || !route(url.pathname)) return;
  event.preventDefault();
  if (url.href !== location.href) navigate(url.href);
});

window.addEventListener('popstate', () => show());

const tokenButton = document.getElementById('token-button');
tokenButton.hidden = !token();
tokenButton.textContent = 'Forget token';
tokenButton.addEventListener('click', () => {
  forgetToken();
  tokenButton.hidden = true;
  show();
});

show();
