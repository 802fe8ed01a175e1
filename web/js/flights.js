// The flights page: lists the recorder's logs, plots one over time from its JSON lines (in the
// browser) and offers the file for download. Entry point of flights.html.

import { adoptTokenFromUrl, ApiError, getToken, request, requestText, setToken } from './api.js';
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

const $ = (id) => {
  const e = document.getElementById(id);
  if (!e) throw new Error(`flights.html lacks #${id}`);
  return e;
};

adoptTokenFromUrl();

function showMessage(text, kind = 'error') {
  $('message-text').textContent = text;
  $('message').className = `message ${kind}`;
  $('message').hidden = false;
}
$('message-close').addEventListener('click', () => ($('message').hidden = true));

function rejection(what, e) {
  if (e instanceof ApiError) {
    const who = e.status === 0 ? 'could not reach the service' : `rejected (${e.status} ${e.error})`;
    return `${what} ${who}${e.detail ? ': ' + e.detail : ''}`;
  }
  return `${what} failed: ${e instanceof Error ? e.message : String(e)}`;
}

function showTokenState() {
  $('token-state').textContent = getToken() ? 'set' : 'none';
  $('token-state').classList.toggle('ok', !!getToken());
}
$('token-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  const input = /** @type {HTMLInputElement} */ ($('token-input'));
  setToken(input.value);
  input.value = '';
  showTokenState();
  loadList();
});
showTokenState();

/** The flights from GET /api/flights: a list of ids or of objects with `id`. */
export function flightsOf(body) {
  const list = Array.isArray(body) ? body : Array.isArray(body?.flights) ? body.flights : [];
  const out = [];
  for (const f of list) {
    if (typeof f === 'string') out.push({ id: f, meta: '' });
    else if (f && typeof f === 'object' && (typeof f.id === 'string' || typeof f.id === 'number')) {
      const meta = Object.entries(f)
        .filter(([k, v]) => k !== 'id' && v !== null && typeof v !== 'object')
        .map(([k, v]) => `${k}: ${v}`)
        .join(' · ');
      out.push({ id: String(f.id), meta });
    }
  }
  return out;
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
      b.append(document.createTextNode(f.id), meta);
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
