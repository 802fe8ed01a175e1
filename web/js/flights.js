// The flights page: lists the recorder's logs, plots one over time from its JSON lines (in the
// browser) and offers the file for download. Entry point of flights.html.

import { adoptTokenFromUrl, request, requestText } from './api.js';
import { drawCommandChart, renderLegend } from './chart.js';
import { modeInfo } from './modes.js';
import {
  eventTime,
  eventsOf,
  formatEvent,
  isModeChange,
  modeRuns,
  num,
  parseJsonLines,
  sampleOf,
} from './records.js';
import { byId, rejection, showMessage, wirePage } from './page.js';

const $ = byId;

adoptTokenFromUrl();

wirePage(loadList);

/**
 * One entry of GET /api/flights (`FlightSummary` in /api/openapi.json).
 * @typedef {{ id: string, bytes: number, ticks: number, started_utc: ?string,
 *   duration_s: ?number, pad: ?string, outcome: string, abort_reason: ?string }} FlightSummary
 */

const OUTCOMES = { landed: 'landed', aborted: 'aborted', unfinished: 'not finished', empty: 'no ticks' };

/** The flights of GET /api/flights (`{ flights: FlightSummary[] }`), each with its text. */
export function flightsOf(body) {
  const list = Array.isArray(body?.flights) ? body.flights : [];
  return list
    .filter((f) => f && typeof f.id === 'string')
    .map((f) => ({ id: f.id, title: flightTitle(f), meta: describeFlight(f) }));
}

/** When the flight started ("2026-12-24 18:30:05 UTC"), else its id. */
export function flightTitle(f) {
  return typeof f.started_utc === 'string' ? f.started_utc.replace('T', ' ').replace('Z', ' UTC') : f.id;
}

/** "28.5 s · active-ir · aborted (pilot override) · 0.20 MB". */
export function describeFlight(f) {
  const parts = [];
  if (typeof f.duration_s === 'number') parts.push(`${f.duration_s.toFixed(1)} s`);
  if (typeof f.pad === 'string') parts.push(f.pad);
  const outcome = OUTCOMES[f.outcome] ?? String(f.outcome);
  const why = typeof f.abort_reason === 'string' ? ` (${f.abort_reason.replace(/_/g, ' ')})` : '';
  parts.push(`${outcome}${why}`);
  if (typeof f.bytes === 'number') parts.push(`${(f.bytes / 1e6).toFixed(2)} MB`);
  return parts.join(' \u00b7 ');
}

let selectedId = null;
let downloadUrl = null;

async function loadList() {
  const list = $('flight-list');
  try {
    const flights = flightsOf(await request('GET', '/api/flights'));
    list.replaceChildren();
    if (flights.length === 0) {
      const li = document.createElement('li');
      li.textContent = 'No flights recorded yet: arm a landing on the live page.';
      list.append(li);
    }
    for (const f of flights) {
      const li = document.createElement('li');
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'flight';
      b.dataset.id = f.id;
      b.setAttribute('aria-pressed', String(f.id === selectedId));
      const meta = document.createElement('span');
      meta.className = 'meta';
      meta.textContent = f.meta;
      b.title = f.id;
      b.append(document.createTextNode(f.title), meta);
      b.addEventListener('click', () => openFlight(f.id));
      li.append(b);
      list.append(li);
    }
  } catch (e) {
    list.replaceChildren();
    showMessage(rejection('Listing the flights', e));
  }
}
$('refresh').addEventListener('click', loadList);

async function openFlight(id) {
  selectedId = id;
  for (const b of document.querySelectorAll('.flight-list button')) {
    b.setAttribute('aria-pressed', String(b.getAttribute('data-id') === id));
  }
  $('flight-title').textContent = id;
  $('flight-summary').textContent = 'loading…';
  let text;
  try {
    text = await requestText(`/api/flights/${encodeURIComponent(id)}`);
  } catch (e) {
    $('flight-summary').textContent = '';
    showMessage(rejection(`Opening flight ${id}`, e));
    return;
  }
  const { records, bad } = parseJsonLines(text);
  const samples = records.map(sampleOf).filter((s) => s !== null);
  samples.sort((a, b) => a.t - b.t);
  const events = [];
  for (const r of records) {
    for (const ev of eventsOf(r)) {
      const t = eventTime(ev, r.time_s);
      if (num(t) !== null) events.push({ t, label: formatEvent(ev), line: !isModeChange(ev) });
    }
  }

  if (downloadUrl) URL.revokeObjectURL(downloadUrl);
  downloadUrl = URL.createObjectURL(new Blob([text], { type: 'application/x-ndjson' }));
  const a = /** @type {HTMLAnchorElement} */ ($('flight-download'));
  a.href = downloadUrl;
  a.download = `${id}.jsonl`;
  a.hidden = false;

  const t0 = samples.length ? samples[0].t : 0;
  const t1 = samples.length ? samples[samples.length - 1].t : 1;
  const last = samples[samples.length - 1];
  $('flight-summary').textContent =
    `${samples.length} ticks · ${(t1 - t0).toFixed(1)} s · final mode ` +
    `${last ? modeInfo(last.mode).label : '—'}` +
    (bad ? ` · ${bad} unreadable line(s) skipped` : '');

  const canvas = /** @type {HTMLCanvasElement} */ ($('flight-chart'));
  canvas.hidden = false;
  const modes = drawCommandChart(canvas, samples, {
    t0,
    t1: Math.max(t1, t0 + 1),
    events: events.filter((e) => e.line),
  });
  renderLegend($('flight-legend'), modes);

  const runs = modeRuns(samples);
  const body = /** @type {HTMLTableElement} */ ($('flight-runs')).tBodies[0];
  body.replaceChildren();
  for (const r of runs) {
    const tr = document.createElement('tr');
    const cells = [modeInfo(r.mode).label, r.from.toFixed(1), r.to.toFixed(1), (r.to - r.from).toFixed(1)];
    for (const c of cells) {
      const td = document.createElement('td');
      td.textContent = c;
      tr.append(td);
    }
    const first = /** @type {HTMLElement | null} */ (tr.firstElementChild);
    if (first) {
      // A style property, not a style attribute: the service's CSP forbids inline styles.
      first.style.background = modeInfo(r.mode).color;
      first.style.color = modeInfo(r.mode).ink;
    }
    body.append(tr);
  }
  $('flight-runs').hidden = runs.length === 0;

  const evList = $('flight-events');
  evList.replaceChildren();
  for (const ev of events) {
    const li = document.createElement('li');
    const time = document.createElement('span');
    time.className = 'ev-time';
    time.textContent = `${ev.t.toFixed(1)} s`;
    li.append(time, document.createTextNode(ev.label));
    evList.append(li);
  }
  $('flight-events-title').hidden = events.length === 0;
}

loadList();
const wanted = new URLSearchParams(window.location.search).get('id');
if (wanted) openFlight(wanted);
