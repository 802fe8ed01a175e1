// HTTP access to the service: the operator token (kept for the browser session only), JSON
// requests with the Bearer header, and the server's rejection reason as a typed error.

const TOKEN_KEY = 'alight.token';

/** The operator token for this browser session, or '' if none was entered. */
export function getToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY) ?? '';
  } catch {
    return '';
  }
}

/** Keeps the token for this browser session; an empty token forgets it. */
export function setToken(token) {
  const t = String(token).trim();
  try {
    if (t) sessionStorage.setItem(TOKEN_KEY, t);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    // Storage disabled (private mode with quota 0): the token lives only in this page.
  }
  memoryToken = t;
}

let memoryToken = '';

function currentToken() {
  return getToken() || memoryToken;
}

/**
 * Takes a token handed over in the page's address into the session and removes it from the
 * address bar and history. `alight serve` prints `/#token=...`: a fragment never reaches the
 * server, so it stays out of access logs and proxies. `/?token=...` (older links) is taken too.
 */
export function adoptTokenFromUrl(loc = window.location) {
  const url = new URL(loc.href);
  const fragment = new URLSearchParams(url.hash.slice(1));
  const t = fragment.get('token') ?? url.searchParams.get('token');
  if (t === null) return;
  setToken(t);
  fragment.delete('token');
  url.searchParams.delete('token');
  const rest = fragment.toString();
  window.history.replaceState(null, '', url.pathname + url.search + (rest ? `#${rest}` : ''));
}

/** A GET URL with the token as `?token=` for what cannot send a header (an `<img>`). */
export function withToken(path) {
  const token = currentToken();
  if (!token) return path;
  return `${path}${path.includes('?') ? '&' : '?'}token=${encodeURIComponent(token)}`;
}

/** A request the server refused (status >= 400) or that never reached it (status 0). */
export class ApiError extends Error {
  /**
   * @param {number} status HTTP status, 0 for a network failure.
   * @param {string} error The server's short error name.
   * @param {string} detail The server's sentence of detail.
   */
  constructor(status, error, detail) {
    super(`${status ? status + ' ' : ''}${error}${detail ? ': ' + detail : ''}`);
    this.name = 'ApiError';
    this.status = status;
    this.error = error;
    this.detail = detail;
  }
}

/**
 * One JSON request. Resolves to the parsed body (or the text when it is not JSON); rejects with
 * an ApiError carrying the server's `{"error", "detail"}`.
 * @param {string} method
 * @param {string} path
 * @param {unknown} [body]
 */
export async function request(method, path, body) {
  const headers = { Accept: 'application/json' };
  const token = currentToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const init = { method, headers, cache: 'no-store' };
  if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let resp;
  try {
    resp = await fetch(path, init);
  } catch (e) {
    throw new ApiError(0, 'network error', e instanceof Error ? e.message : String(e));
  }
  const text = await resp.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    json = null;
  }
  if (!resp.ok) {
    const error = json && typeof json.error === 'string' ? json.error : resp.statusText || 'error';
    const detail = json && json.detail != null ? detailText(json.detail) : json ? '' : text;
    throw new ApiError(resp.status, error, detail);
  }
  return json ?? text;
}

/** Fetches a text body (a flight log) with the token. */
export async function requestText(path) {
  const headers = {};
  const token = currentToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  let resp;
  try {
    resp = await fetch(path, { headers, cache: 'no-store' });
  } catch (e) {
    throw new ApiError(0, 'network error', e instanceof Error ? e.message : String(e));
  }
  const text = await resp.text();
  if (!resp.ok) {
    let error = resp.statusText || 'error';
    let detail = text;
    try {
      const json = JSON.parse(text);
      if (typeof json.error === 'string') error = json.error;
      detail = json.detail != null ? detailText(json.detail) : '';
    } catch {
      // Not JSON: keep the raw text as the detail.
    }
    throw new ApiError(resp.status, error, detail);
  }
  return text;
}

function detailText(detail) {
  if (typeof detail === 'string') return detail;
  try {
    return JSON.stringify(detail);
  } catch {
    return String(detail);
  }
}

/** The URL of the live WebSocket for this page's origin, with the token as a query. */
export function liveUrl(loc = window.location) {
  const scheme = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  const token = currentToken();
  const query = token ? `?token=${encodeURIComponent(token)}` : '';
  return `${scheme}//${loc.host}/api/live${query}`;
}
