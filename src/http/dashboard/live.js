// Pieces every job view shares: a labelled number and the note saying how the event stream is.

import { h } from './util.js';

/** A `<dt>label</dt><dd data-testid=…>` pair; write the value into `.dd`. */
export function stat(label, testid, initial = '—') {
  const dd = h('dd', { 'data-testid': testid }, initial);
  return { el: h('div', { class: 'stat' }, h('dt', {}, label), dd), dd };
}

export function liveNote() {
  return h('p', { class: 'live muted', role: 'status', 'aria-live': 'polite' }, 'Connecting to the event stream…');
}

export function setLive(note, state, error) {
  note.textContent = {
    open: 'Live: updated as the job runs.',
    reconnecting: 'The event stream dropped; reconnecting…',
    ended: 'The job has finished; nothing more to follow.',
    error: `The event stream could not be read${error ? `: ${error.message}` : ''}.`,
  }[state] || '';
}
