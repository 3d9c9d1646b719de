// Download buttons for the service's CSV exports (`…/front.csv?generation=k`, `…/generations.csv`,
// a sweep's designs). The file is fetched with the page's token and saved from memory; a service
// that does not export CSV yet says so beside the button.

import { h, errorBox, download } from './util.js';
import { request, ApiError } from './api.js';

/**
 * A button that downloads `name` from the first of `sources` (`[{path, accept}]`) that answers
 * CSV; a 404 (or a non-CSV answer) moves on to the next source.
 */
export function csvButton(label, sources, name, { testid } = {}) {
  const note = h('span', { class: 'muted', role: 'status' });
  const button = h('button', {
    type: 'button', class: 'quiet',
    onclick: async () => {
      button.disabled = true;
      note.replaceChildren();
      try {
        for (const { path, accept = 'text/csv' } of typeof sources === 'function' ? sources() : sources) {
          let response;
          try {
            response = await request('GET', path, { accept });
          } catch (e) {
            if (e instanceof ApiError && [404, 405, 406].includes(e.status)) continue;
            throw e;
          }
          if (!/text\/csv/.test(response.headers.get('content-type') || '')) continue;
          download(typeof name === 'function' ? name() : name, await response.text(), 'text/csv');
          return;
        }
        note.textContent = ' This service does not export it as CSV yet.';
        note.setAttribute('data-testid', 'csv-unavailable');
      } catch (e) {
        note.replaceChildren(errorBox(e, { title: 'The download failed' }));
      } finally {
        button.disabled = false;
      }
    },
  }, label);
  return h('span', { class: 'download', 'data-testid': testid }, button, note);
}
