// The live view: wires the feed, the readouts, the diagram, the chart and the operator
// controls together. Entry point of index.html.

import { adoptTokenFromUrl, getToken, request, withToken } from './api.js';
import { drawCommandChart, renderLegend } from './chart.js';
import { StateDiagram } from './diagram.js';
import { ConnState, LiveConnection, STALE_AFTER_MS } from './live.js';
import { modeInfo } from './modes.js';
import {
  eventTime,
  eventsOf,
  fmt,
  formatEvent,
  formatFault,
  isModeChange,
  num,
  sampleOf,
} from './records.js';
import { padTags, padsOf } from './status.js';
import { byId, rejection, showMessage, wirePage } from './page.js';

/** The chart's window (the last 60 s). */
const CHART_WINDOW_S = 60;
/** Events kept in the log. */
const MAX_EVENTS = 200;

const $ = byId;

/**
 * GET /api/status and each live status message (`StatusBody` in the OpenAPI document): the
 * tick record and why flight logs are not being written (`null` while they are).
 * @typedef {import('./records.js').TickRecord & { recorder_fault: ?string }} StatusBody
 */

adoptTokenFromUrl();

const state = {
  status: null,
  statusAt: -Infinity,
  samples: [],
  chartEvents: [],
  seenEvents: new Set(),
  chartQueued: false,
};

const diagram = new StateDiagram($('diagram'));

// ---- messages and token -----------------------------------------------------------------

wirePage(() => {
  live.restart();
  loadPads();
  loadPolicy();
  startVideo();
});

// ---- commands ---------------------------------------------------------------------------

async function abort() {
  try {
    await request('POST', '/api/abort');
    showMessage('Abort sent: hovering, authority released.', 'ok');
  } catch (e) {
    showMessage(rejection('Abort', e));
  }
}

$('abort-button').addEventListener('click', abort);

// Escape and Space abort from anywhere; Space still types in text fields.
document.addEventListener(
  'keydown',
  (ev) => {
    const t = ev.target;
    const typing =
      t instanceof HTMLInputElement && t.type !== 'button' && t.type !== 'submit';
    if (ev.key === 'Escape' || (ev.key === ' ' && !typing)) {
      ev.preventDefault();
      if (!ev.repeat) abort();
    }
  },
  true,
);
// A focused button clicks on Space's keyup: swallow it so Space never arms or confirms.
document.addEventListener(
  'keyup',
  (ev) => {
    const t = ev.target;
    if (ev.key === ' ' && !(t instanceof HTMLInputElement)) ev.preventDefault();
  },
  true,
);

const armDialog = /** @type {HTMLDialogElement} */ ($('arm-dialog'));
$('arm-button').addEventListener('click', () => {
  const sel = /** @type {HTMLSelectElement} */ ($('pad-select'));
  $('arm-pad').textContent = sel.value || state.status?.pad || '?';
  armDialog.returnValue = '';
  armDialog.showModal();
});
armDialog.addEventListener('close', async () => {
  if (armDialog.returnValue !== 'arm') return;
  try {
    await request('POST', '/api/arm');
    showMessage('Armed: landing started.', 'ok');
  } catch (e) {
    showMessage(rejection('Arm', e));
  }
});

// ---- policy -----------------------------------------------------------------------------

let policyLoaded = false;

/**
 * Labels the diagram's timed transitions from the policy the service runs (fixed while it
 * runs: loaded once, or again after a token is saved if reads needed one).
 */
async function loadPolicy() {
  if (policyLoaded) return;
  try {
    const policy = await request('GET', '/api/policy');
    diagram.setTimeouts(policy.timeouts_s);
    policyLoaded = true;
  } catch (e) {
    showMessage(rejection('Loading the policy', e));
  }
}

// ---- pads -------------------------------------------------------------------------------

async function loadPads() {
  const sel = /** @type {HTMLSelectElement} */ ($('pad-select'));
  try {
    const { pads, selected } = padsOf(await request('GET', '/api/pads'));
    sel.replaceChildren();
    for (const p of pads) {
      const o = document.createElement('option');
      o.value = p.id;
      o.textContent = p.label;
      sel.append(o);
    }
    const current = state.status?.pad ?? selected;
    if (current) sel.value = current;
    sel.disabled = pads.length === 0;
  } catch (e) {
    sel.replaceChildren(new Option('unavailable', ''));
    sel.disabled = true;
    showMessage(rejection('Loading the pads', e));
  }
}

$('pad-select').addEventListener('change', async (ev) => {
  const sel = /** @type {HTMLSelectElement} */ (ev.target);
  const id = sel.value;
  try {
    await request('PUT', '/api/pad', { id });
    showMessage(`Pad ${id} selected.`, 'ok');
  } catch (e) {
    showMessage(rejection(`Selecting pad ${id}`, e));
    if (state.status?.pad) sel.value = state.status.pad;
  }
});

// ---- rendering --------------------------------------------------------------------------

function setText(id, text) {
  const e = $(id);
  if (e.textContent !== text) e.textContent = text;
}

function deg(v) {
  return num(v) === null ? '\u2014' : `${fmt(v, 1)}\u00b0`;
}

/** A command part in words: a name as it is, a `kind`-tagged object as its kind and fields. */
function describe(v) {
  if (v == null) return '\u2014';
  if (typeof v === 'object') {
    const kind = v.kind;
    const rest = Object.entries(v)
      .filter(([k]) => k !== 'kind')
      .map(([k, x]) => `${k} ${typeof x === 'number' ? fmt(x, 1) : JSON.stringify(x)}`);
    return [kind, ...rest].filter(Boolean).join(' ') || JSON.stringify(v);
  }
  return String(v);
}

/** @param {StatusBody} s */
function renderDetection(s) {
  const box = $('detection');
  const d = s.detection;
  if (!d) {
    box.replaceChildren(document.createTextNode('no pad in view'));
    box.classList.remove('seen');
    setText('det-age', '');
    return;
  }
  box.classList.add('seen');
  const line = (cls, label, tags) => {
    const p = document.createElement('div');
    p.className = cls;
    const strong = document.createElement('strong');
    strong.textContent = label;
    p.append(strong, document.createTextNode(tags.length ? tags.join(', ') : 'none'));
    return p;
  };
  const center = Array.isArray(d.center) ? d.center.map((c) => fmt(c, 0)).join(', ') : '\u2014';
  const where = document.createElement('div');
  where.textContent = `centre (${center}) px`;
  box.replaceChildren(
    line('tags-selected', 'pad tags: ', padTags(s)),
    where,
  );
  const age = num(d.age_ms);
  setText('det-age', age === null ? '' : `${age.toFixed(0)} ms old`);
  box.classList.toggle('old', age !== null && age > STALE_AFTER_MS);
}

/** @param {StatusBody} s */
function renderCommand(s) {
  const c = s.command;
  if (!c) {
    setText('command', '\u2014');
    return;
  }
  const parts = [
    `fwd ${fmt(c.forward, 2)} m/s`,
    `right ${fmt(c.right, 2)} m/s`,
    `up ${fmt(c.up, 2)} m/s`,
    `yaw ${fmt(c.yaw, 1)} \u00b0/s`,
    `gimbal ${describe(c.gimbal)}`,
    `zoom ${describe(c.zoom)}`,
  ];
  if (c.stream) parts.push(`stream \u2192 ${describe(c.stream)}`);
  if (c.land) parts.push('LAND');
  setText('command', parts.join(' \u00b7 '));
}

/**
 * The pad estimator's estimate: direction uncertainty, height above the pad, where the pad
 * lies along the heading, and whether it moves (the record's `estimate`).
 * @param {StatusBody} s
 */
function renderEstimate(s) {
  const e = s.estimate;
  if (!e) {
    setText('estimate', '\u2014');
    return;
  }
  const parts = [`direction \u00b1${fmt(e.sigma_deg, 2)}\u00b0`];
  const h = num(e.height_m);
  if (h !== null) parts.push(`${fmt(h, 1)} m above the pad`);
  const g = e.ground;
  if (g) {
    parts.push(
      `pad ${fmt(g.forward_m, 1)} m ahead, ${fmt(g.right_m, 1)} m right (\u00b1${fmt(g.sigma_m, 1)} m)`,
    );
  }
  const w = e.pad_velocity;
  if (w) {
    const speed = Math.hypot(num(w.forward_mps) ?? 0, num(w.right_mps) ?? 0);
    parts.push(
      w.moving
        ? `pad moving ${fmt(speed, 1)} m/s (\u00b1${fmt(w.sigma_mps, 1)})`
        : `pad still (\u00b1${fmt(w.sigma_mps, 1)} m/s)`,
    );
  }
  setText('estimate', parts.join(' \u00b7 '));
}

/** `VehicleRecord.link` in words (unknown before the first record). */
function linkText(link) {
  if (link === true) return 'ok';
  if (link === false) return 'lost';
  return '?';
}

/** @param {StatusBody} s */
function renderVehicle(s) {
  const v = s.vehicle ?? {};
  const link = linkText(v.link);
  setText(
    'vehicle',
    `${v.on_ground ? 'on ground' : 'airborne'} \u00b7 authority ${v.authority ? 'held' : 'released'} \u00b7 link ${link}`,
  );
  const badge = $('link-badge');
  badge.textContent = `link ${link}`;
  const good = v.link === true;
  badge.classList.toggle('ok', good);
  badge.classList.toggle('bad', !good);
}

/** @param {StatusBody} s */
function renderFaults(s) {
  const box = $('faults');
  const faults = Array.isArray(s.faults) ? s.faults : [];
  box.hidden = faults.length === 0;
  box.textContent = faults.length ? `FAULT: ${faults.map(formatFault).join('; ')}` : '';
  const rec = $('recorder-fault');
  const why = typeof s.recorder_fault === 'string' ? s.recorder_fault : '';
  rec.hidden = why === '';
  rec.textContent = why ? `NOT RECORDING: ${why}` : '';
}

/** @param {StatusBody} s */
function renderStatus(s) {
  const mode = typeof s.mode === 'string' ? s.mode : 'unknown';
  const info = modeInfo(mode);
  const ind = $('mode-indicator');
  ind.dataset.mode = mode;
  ind.style.background = info.color;
  ind.style.color = info.ink;
  const name = $('mode-name');
  name.dataset.mode = mode;
  setText('mode-name', info.label);
  // Why an aborted landing was aborted (`abort_reason`, kept while it stays aborted).
  const why = typeof s.abort_reason === 'string' ? ` \u00b7 ${s.abort_reason.replace(/_/g, ' ')}` : '';
  setText('mode-wire', `${mode}${why}`);
  setText('mode-age', `t = ${fmt(s.time_s, 1)} s`);
  diagram.setMode(mode);

  const armed = $('armed-badge');
  armed.textContent = s.armed ? 'ARMED' : 'disarmed';
  armed.classList.toggle('armed', !!s.armed);

  const a = s.angles ?? {};
  setText('r-phi', deg(a.phi));
  setText('r-theta', deg(a.theta));
  setText('r-psi', deg(a.psi));
  setText('r-phi_g', deg(a.phi_g));
  setText('r-theta_g', deg(a.theta_g));
  setText('r-phi_u', deg(a.phi_u));
  setText('r-theta_v', deg(a.theta_v));
  const sp = num(s.detection?.area_fraction);
  setText('r-sp', sp === null ? '\u2014' : `${(sp * 100).toFixed(2)} %`);
  setText('r-sensor', s.sensor ? String(s.sensor) : '\u2014');
  setText('r-zoom', num(s.zoom) === null ? '\u2014' : `\u00d7${fmt(s.zoom, 1)}`);

  renderDetection(s);
  renderEstimate(s);
  renderCommand(s);
  renderVehicle(s);
  renderFaults(s);

  const sel = /** @type {HTMLSelectElement} */ ($('pad-select'));
  if (s.pad && document.activeElement !== sel && sel.value !== s.pad) {
    if ([...sel.options].some((o) => o.value === s.pad)) sel.value = s.pad;
  }
  $('arm-button').toggleAttribute('disabled', !!s.armed);
}

function addEvent(ev, tFallback) {
  const t = eventTime(ev, tFallback);
  const text = formatEvent(ev);
  const key = `${num(t) === null ? '' : t.toFixed(3)}|${text}`;
  if (state.seenEvents.has(key)) return;
  state.seenEvents.add(key);
  if (state.seenEvents.size > MAX_EVENTS * 4) state.seenEvents = new Set([key]);
  const li = document.createElement('li');
  const time = document.createElement('span');
  time.className = 'ev-time';
  time.textContent = num(t) === null ? '' : `${t.toFixed(1)} s`;
  li.append(time, document.createTextNode(text));
  const list = $('events');
  list.prepend(li);
  while (list.children.length > MAX_EVENTS) list.lastElementChild?.remove();
  // Mode changes already show as the chart's background; lines mark everything else.
  if (num(t) !== null && !isModeChange(ev)) state.chartEvents.push({ t, label: text });
}

function onStatus(s) {
  if (!s || typeof s !== 'object') return;
  state.status = s;
  state.statusAt = performance.now();
  const sample = sampleOf(s);
  if (sample) {
    const last = state.samples[state.samples.length - 1];
    // The loop clock went back: a new service run. Start the chart afresh.
    if (last && sample.t < last.t - 0.5) {
      state.samples = [];
      state.chartEvents = [];
    }
    if (!last || sample.t > last.t) state.samples.push(sample);
    const cutoff = sample.t - CHART_WINDOW_S - 5;
    while (state.samples.length && state.samples[0].t < cutoff) state.samples.shift();
    state.chartEvents = state.chartEvents.filter((e) => e.t >= cutoff);
  }
  for (const ev of eventsOf(s)) addEvent(ev, s.time_s);
  renderStatus(s);
  queueChart();
  checkStale();
}

function queueChart() {
  if (state.chartQueued) return;
  state.chartQueued = true;
  requestAnimationFrame(() => {
    state.chartQueued = false;
    const last = state.samples[state.samples.length - 1];
    const t1 = last ? last.t : 0;
    const modes = drawCommandChart(
      /** @type {HTMLCanvasElement} */ ($('chart')),
      state.samples,
      { t0: t1 - CHART_WINDOW_S, t1, events: state.chartEvents },
    );
    renderLegend($('legend'), modes);
  });
}
window.addEventListener('resize', queueChart);

function checkStale() {
  const age = performance.now() - state.statusAt;
  const stale = age > STALE_AFTER_MS;
  document.body.classList.toggle('stale', stale);
  const badge = $('stale-badge');
  badge.hidden = !stale;
  badge.textContent = Number.isFinite(age) ? `STALE ${(age / 1000).toFixed(1)} s` : 'NO DATA';
}
setInterval(checkStale, 200);

// ---- live feed --------------------------------------------------------------------------

// While the live feed is down, poll /api/status (open to read unless configured otherwise) so
// the operator still sees the aircraft; the staleness marking tells how fresh it is.
const POLL_MS = 500;
let liveUp = false;
let polling = false;
setInterval(async () => {
  if (liveUp || polling) return;
  polling = true;
  try {
    const s = await request('GET', '/api/status');
    const last = state.status?.time_s;
    if (!liveUp && (num(last) === null || num(s?.time_s) === null || s.time_s !== last)) {
      onStatus(s);
    }
  } catch {
    // The badge already says the service is unreachable.
  } finally {
    polling = false;
  }
}, POLL_MS);

const live = new LiveConnection({
  onStatus,
  onEvent: (ev, t) => addEvent(ev, num(t) ?? state.status?.time_s),
  onState: (st, detail) => {
    liveUp = st === ConnState.LIVE;
    const b = $('conn-badge');
    b.dataset.state = st;
    const hint = getToken() ? '' : ': no token';
    b.textContent = st === ConnState.LIVE ? 'live' : `${st}${st === ConnState.RETRYING ? hint : ''}`;
    b.title = detail || 'connection to the service';
    b.classList.toggle('ok', st === ConnState.LIVE);
    b.classList.toggle('bad', st !== ConnState.LIVE);
  },
});

// ---- camera -----------------------------------------------------------------------------

const video = /** @type {HTMLImageElement} */ ($('video'));
let videoRetryMs = 1000;
let videoTimer = null;

/** (Re)starts the MJPEG stream; the token goes in the query since an <img> sends no header. */
function startVideo() {
  if (videoTimer !== null) clearTimeout(videoTimer);
  videoTimer = null;
  video.src = withToken(`/api/video.mjpeg?start=${Date.now()}`);
}
video.addEventListener('load', () => {
  videoRetryMs = 1000;
  video.classList.remove('broken');
  $('video-none').hidden = true;
  setText('video-state', '');
});
video.addEventListener('error', () => {
  video.classList.add('broken');
  $('video-none').hidden = false;
  setText('video-state', `(no video; retry in ${(videoRetryMs / 1000).toFixed(0)} s)`);
  if (videoTimer !== null) clearTimeout(videoTimer);
  videoTimer = setTimeout(startVideo, videoRetryMs);
  videoRetryMs = Math.min(videoRetryMs * 2, 10000);
});

// ---- start ------------------------------------------------------------------------------

checkStale();
// The MJPEG stream never finishes loading: start it after the page's load event, so the page
// counts as loaded (no endless spinner, and automation sees a loaded page).
if (document.readyState === 'complete') startVideo();
else window.addEventListener('load', startVideo, { once: true });
live.start();
loadPads();
loadPolicy();
request('GET', '/api/status')
  .then((s) => {
    // The feed may have delivered a newer one already.
    if (!state.status) onStatus(s);
  })
  .catch(() => {
    // The feed's connection state already tells the operator.
  });
