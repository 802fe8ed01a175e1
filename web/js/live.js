// The live feed: a WebSocket on /api/live that reconnects by itself with exponential back-off,
// and a staleness clock (data older than STALE_AFTER_MS is marked stale in the page).

import { liveUrl } from './api.js';

/** Data older than this is marked stale (1 s). */
export const STALE_AFTER_MS = 1000;
/** First reconnect delay; doubles after every failed attempt up to BACKOFF_MAX_MS. */
export const BACKOFF_MIN_MS = 500;
export const BACKOFF_MAX_MS = 10000;

/**
 * Splits one message of /api/live into a status snapshot or an event. The service sends
 * `{"type": "status", "data": TickRecord}` at 10 Hz and `{"type": "event", "time_s": ...,
 * "event": {...}}` as things happen.
 * @returns {{kind: 'status', status: object} |
 *           {kind: 'event', event: object, time_s: number|undefined} | null}
 */
export function parseLiveMessage(text) {
  let msg;
  try {
    msg = JSON.parse(text);
  } catch {
    return null;
  }
  if (!msg || typeof msg !== 'object') return null;
  if (msg.type === 'status' && msg.data && typeof msg.data === 'object') {
    return { kind: 'status', status: msg.data };
  }
  if (msg.type === 'event' && msg.event && typeof msg.event === 'object') {
    return { kind: 'event', event: msg.event, time_s: msg.time_s };
  }
  return null;
}

/** Connection states shown in the header. */
export const ConnState = Object.freeze({
  CONNECTING: 'connecting',
  LIVE: 'live',
  RETRYING: 'retrying',
});

export class LiveConnection {
  /**
   * @param {object} handlers
   * @param {(status: object) => void} handlers.onStatus
   * @param {(event: object, time_s: number|undefined) => void} handlers.onEvent
   * @param {(state: string, detail: string) => void} handlers.onState
   */
  constructor({ onStatus, onEvent, onState }) {
    this.onStatus = onStatus;
    this.onEvent = onEvent;
    this.onState = onState;
    this.ws = null;
    this.backoffMs = BACKOFF_MIN_MS;
    this.timer = null;
    this.stopped = true;
    this.attempt = 0;
  }

  start() {
    this.stopped = false;
    this.connect();
  }

  /** Reconnects now (after a token change), resetting the back-off. */
  restart() {
    this.backoffMs = BACKOFF_MIN_MS;
    this.teardown();
    if (!this.stopped) this.connect();
  }

  stop() {
    this.stopped = true;
    this.teardown();
  }

  teardown() {
    if (this.timer !== null) {
      clearTimeout(this.timer);
      this.timer = null;
    }
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.onopen = ws.onmessage = ws.onclose = ws.onerror = null;
      try {
        ws.close();
      } catch {
        // Already closed.
      }
    }
  }

  connect() {
    this.attempt += 1;
    this.onState(ConnState.CONNECTING, `attempt ${this.attempt}`);
    let ws;
    try {
      ws = new WebSocket(liveUrl());
    } catch (e) {
      this.scheduleRetry(e instanceof Error ? e.message : String(e));
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      this.onState(ConnState.LIVE, '');
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data !== 'string') return;
      const msg = parseLiveMessage(ev.data);
      if (!msg) return;
      // A message proves the link: the next failure starts again from the shortest delay.
      this.backoffMs = BACKOFF_MIN_MS;
      this.attempt = 0;
      if (msg.kind === 'status') this.onStatus(msg.status);
      else this.onEvent(msg.event, msg.time_s);
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.scheduleRetry(ev.reason || `closed (${ev.code})`);
    };
    ws.onerror = () => {
      // onclose follows and schedules the retry.
    };
  }

  scheduleRetry(reason) {
    if (this.stopped) return;
    const delay = this.backoffMs;
    this.backoffMs = Math.min(this.backoffMs * 2, BACKOFF_MAX_MS);
    this.onState(ConnState.RETRYING, `${reason}; retry in ${(delay / 1000).toFixed(1)} s`);
    this.timer = setTimeout(() => {
      this.timer = null;
      this.connect();
    }, delay);
  }
}
