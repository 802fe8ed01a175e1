// What the live view and the flights page share: their elements by id, the message under the
// top bar, the reason a request was refused, and the token form.

import { ApiError, getToken, setToken } from './api.js';

/** The page's element `#id`; a missing one is a bug of the page, named. */
export function byId(id) {
  const e = document.getElementById(id);
  if (!e) throw new Error(`${window.location.pathname} lacks #${id}`);
  return e;
}

let messageTimer = null;

/** Shows a message under the top bar; errors stay until dismissed, notices fade. */
export function showMessage(text, kind = 'error') {
  const box = byId('message');
  byId('message-text').textContent = text;
  box.className = `message ${kind}`;
  box.dataset.kind = kind;
  box.hidden = false;
  if (messageTimer !== null) clearTimeout(messageTimer);
  messageTimer = kind === 'error' ? null : setTimeout(() => (box.hidden = true), 4000);
}

/** The text of a request `what` that failed with `e`: the server's reason when it gave one. */
export function rejection(what, e) {
  if (e instanceof ApiError) {
    const who = e.status === 0 ? 'could not reach the service' : `rejected (${e.status} ${e.error})`;
    return `${what} ${who}${e.detail ? ': ' + e.detail : ''}`;
  }
  return `${what} failed: ${e instanceof Error ? e.message : String(e)}`;
}

function showTokenState() {
  byId('token-state').textContent = getToken() ? 'set' : 'none';
  byId('token-state').classList.toggle('ok', !!getToken());
}

/**
 * Wires the message's close button and the token form: a saved token is kept for the browser
 * session (an empty one forgets it), said so, and `onSaved` runs (reload what needed it).
 */
export function wirePage(onSaved) {
  byId('message-close').addEventListener('click', () => (byId('message').hidden = true));
  byId('token-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    const input = /** @type {HTMLInputElement} */ (byId('token-input'));
    setToken(input.value);
    input.value = '';
    showTokenState();
    showMessage(getToken() ? 'Token saved for this browser session.' : 'Token cleared.', 'ok');
    onSaved();
  });
  showTokenState();
}
