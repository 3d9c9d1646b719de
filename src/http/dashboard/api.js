// Talking to the service: JSON requests with the browser's token, problem+json errors, and the
// job event stream (Server-Sent Events read with fetch, so that the token can be sent).

const TOKEN_KEY = 'beamopt.token';

/** An error answer of the API (application/problem+json), or a network failure. */
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
    /** `[{field, message}]` for an invalid document. */
    this.errors = Array.isArray(problem.errors) ? problem.errors : [];
  }
}

export function token() {
  try { return localStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
}

function setToken(value) {
  try {
    if (value) localStorage.setItem(TOKEN_KEY, value); else localStorage.removeItem(TOKEN_KEY);
  } catch { /* private mode: the token lives for this page only */ }
  memoryToken = value;
}

let memoryToken = token();
let asking = null;

/** Shows the token dialog once, however many requests are waiting for it. */
export function askToken() {
  if (asking) return asking;
  const dialog = document.getElementById('token-dialog');
  const input = document.getElementById('token-input');
  input.value = '';
  asking = new Promise((resolve) => {
    dialog.addEventListener('close', () => {
      asking = null;
      const value = dialog.returnValue === 'ok' ? input.value.trim() : '';
      if (value) setToken(value);
      document.getElementById('token-button').hidden = !memoryToken;
      resolve(Boolean(value));
    }, { once: true });
    document.getElementById('token-cancel').onclick = () => dialog.close('cancel');
    dialog.showModal();
    input.focus();
  });
  return asking;
}

export function forgetToken() { setToken(''); }

function headers(extra = {}) {
  const h = { Accept: 'application/json', ...extra };
  if (memoryToken) h.Authorization = `Bearer ${memoryToken}`;
  return h;
}

async function problemOf(response) {
  const text = await response.text();
  try {
    const body = JSON.parse(text);
    if (body && typeof body === 'object') return body;
  } catch { /* not JSON */ }
  return { title: response.statusText || `HTTP ${response.status}`, status: response.status, detail: text.slice(0, 300) };
}

/**
 * `fetch` with the token; on 401 asks for a token (once) and tries again. Resolves to the
 * response of a 2xx; rejects with an `ApiError` otherwise.
 */
export async function request(method, path, { body, accept, signal } = {}) {
  for (let attempt = 0; ; attempt++) {
    const init = { method, signal, headers: headers(accept ? { Accept: accept } : {}) };
    if (body !== undefined) {
      init.body = typeof body === 'string' ? body : JSON.stringify(body);
      init.headers['Content-Type'] = 'application/json';
    }
    let response;
    try {
      response = await fetch(path, init);
    } catch (e) {
      if (e.name === 'AbortError') throw e;
      throw new ApiError(0, { title: 'The service cannot be reached', detail: String(e.message || e) });
    }
    if (response.status === 401 && attempt < 2) {
      if (await askToken()) continue;
    }
    if (!response.ok) throw new ApiError(response.status, await problemOf(response));
    return response;
  }
}

export async function getJson(path, options) {
  const response = await request('GET', path, options);
  return response.json();
}

export async function postJson(path, body, options) {
  const response = await request('POST', path, { ...options, body });
  return response.status === 204 ? null : response.json();
}

export async function del(path) {
  await request('DELETE', path);
}

/**
 * Follows a job's event stream. `onEvent(type, data, id)` for every event; reconnects with
 * `Last-Event-ID` after a dropped connection; stops after `end` or `close()`.
 */
export function followEvents(path, onEvent, { onState } = {}) {
  const controller = new AbortController();
  let lastId = null;
  let ended = false;
  let retry = 1000;

  async function connect() {
    while (!ended && !controller.signal.aborted) {
      try {
        const extra = { Accept: 'text/event-stream' };
        if (lastId !== null) extra['Last-Event-ID'] = lastId;
        let response = await fetch(path, { headers: headers(extra), signal: controller.signal, cache: 'no-store' });
        if (response.status === 401 && await askToken()) continue;
        if (!response.ok) throw new ApiError(response.status, await problemOf(response));
        onState?.('open');
        retry = 1000;
        await readStream(response.body);
        if (!ended) onState?.('reconnecting');
      } catch (e) {
        if (controller.signal.aborted) return;
        if (e instanceof ApiError && e.status >= 400 && e.status < 500) {
          onState?.('error', e);
          return;
        }
        onState?.('reconnecting', e);
      }
      if (ended || controller.signal.aborted) return;
      await new Promise((r) => setTimeout(r, retry));
      retry = Math.min(retry * 2, 10000);
    }
  }

  async function readStream(stream) {
    const reader = stream.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = '';
    let scanned = 0; // no line break before this offset of `buffer`: a megabyte line is scanned once
    let event = { type: 'message', data: [], id: null };
    const lineBreak = /\r\n|\r|\n/g;
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buffer += value;
      for (;;) {
        lineBreak.lastIndex = scanned;
        const found = lineBreak.exec(buffer);
        // A lone '\r' at the end may be the first half of '\r\n': wait for the next chunk.
        if (!found || (found[0] === '\r' && found.index === buffer.length - 1)) { scanned = Math.max(0, buffer.length - 1); break; }
        const line = buffer.slice(0, found.index);
        buffer = buffer.slice(found.index + found[0].length);
        scanned = 0;
        if (line === '') {
          if (event.data.length) dispatch(event);
          event = { type: 'message', data: [], id: null };
          continue;
        }
        if (line.startsWith(':')) continue;
        const colon = line.indexOf(':');
        const field = colon < 0 ? line : line.slice(0, colon);
        let content = colon < 0 ? '' : line.slice(colon + 1);
        if (content.startsWith(' ')) content = content.slice(1);
        if (field === 'event') event.type = content;
        else if (field === 'data') event.data.push(content);
        else if (field === 'id') event.id = content;
        else if (field === 'retry' && /^\d+$/.test(content)) retry = Number(content);
      }
    }
  }

  function dispatch(event) {
    if (event.id !== null) lastId = event.id;
    let data = event.data.join('\n');
    try { data = JSON.parse(data); } catch { /* plain text */ }
    if (event.type === 'end') {
      ended = true;
      onState?.('ended');
    }
    onEvent(event.type, data, event.id);
  }

  connect();
  return { close() { ended = true; controller.abort(); } };
}

export const jobPath = (id) => `/v1/jobs/${encodeURIComponent(id)}`;
