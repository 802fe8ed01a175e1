// The control-signal chart in the paper's style: forward, right, up (m/s) and yaw rate (deg/s)
// over time, one strip each on a shared time axis, the background coloured by mode and
// vertical lines at events. Used by the live view (last 60 s) and the flights page (a whole
// flight).

import { modeInfo, MODES } from './modes.js';
import { modeRuns } from './records.js';

/** The strips: key in a sample, label, unit and the SPEC section 5 clamp as the base range. */
export const SERIES = [
  { key: 'forward', label: 'forward', unit: 'm/s', min: -0.5, max: 2.0, color: '#000000' },
  { key: 'right', label: 'right', unit: 'm/s', min: -1.0, max: 1.0, color: '#0033cc' },
  { key: 'up', label: 'up', unit: 'm/s', min: -0.5, max: 1.0, color: '#b30000' },
  { key: 'yaw', label: 'yaw', unit: 'deg/s', min: -10, max: 10, color: '#6a00a8' },
];

/** Samples further apart than this (s) are not joined by a line. */
const GAP_S = 1.0;

function niceStep(span, target) {
  const raw = span / Math.max(1, target);
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

/**
 * Draws the chart.
 * @param {HTMLCanvasElement} canvas
 * @param {Array<{t:number, mode:string}>} samples In time order.
 * @param {{t0: number, t1: number, events?: Array<{t:number, label:string}>,
 *          timeLabel?: (t:number) => string}} view
 * @returns {string[]} The modes drawn, in order of first appearance.
 */
export function drawCommandChart(canvas, samples, view) {
  const dpr = window.devicePixelRatio || 1;
  const cssW = Math.max(200, canvas.clientWidth);
  const cssH = Math.max(160, canvas.clientHeight);
  if (canvas.width !== Math.round(cssW * dpr) || canvas.height !== Math.round(cssH * dpr)) {
    canvas.width = Math.round(cssW * dpr);
    canvas.height = Math.round(cssH * dpr);
  }
  const ctx = canvas.getContext('2d');
  if (!ctx) return [];
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, cssW, cssH);
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, cssW, cssH);

  const left = 104;
  const right = 12;
  const top = 6;
  const bottom = 26;
  const plotW = cssW - left - right;
  const stripGap = 6;
  const stripH = (cssH - top - bottom - stripGap * (SERIES.length - 1)) / SERIES.length;
  const { t0, t1 } = view;
  const span = Math.max(1e-6, t1 - t0);
  const x = (t) => left + ((t - t0) / span) * plotW;

  const visible = samples.filter((s) => s.t >= t0 - GAP_S && s.t <= t1 + GAP_S);
  const runs = modeRuns(visible);
  const drawn = [];
  for (const r of runs) if (!drawn.includes(r.mode)) drawn.push(r.mode);

  ctx.font = '13px system-ui, sans-serif';
  SERIES.forEach((series, i) => {
    const y0 = top + i * (stripH + stripGap);
    // Mode background.
    for (const r of runs) {
      const xa = Math.max(left, x(r.from));
      const xb = Math.min(left + plotW, x(r.to));
      if (xb <= xa) continue;
      ctx.fillStyle = modeInfo(r.mode).color;
      ctx.globalAlpha = 0.55;
      ctx.fillRect(xa, y0, xb - xa, stripH);
      ctx.globalAlpha = 1;
    }
    // Range: the clamp, widened to the data.
    let lo = series.min;
    let hi = series.max;
    for (const s of visible) {
      const v = s[series.key];
      if (v === null || v === undefined) continue;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
    const pad = (hi - lo) * 0.06;
    lo -= pad;
    hi += pad;
    const y = (v) => y0 + stripH - ((v - lo) / (hi - lo)) * stripH;

    ctx.strokeStyle = '#000';
    ctx.lineWidth = 1;
    ctx.strokeRect(left + 0.5, y0 + 0.5, plotW - 1, stripH - 1);
    // Zero line.
    if (lo < 0 && hi > 0) {
      ctx.strokeStyle = '#555';
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      ctx.moveTo(left, Math.round(y(0)) + 0.5);
      ctx.lineTo(left + plotW, Math.round(y(0)) + 0.5);
      ctx.stroke();
      ctx.setLineDash([]);
    }
    // Labels.
    ctx.fillStyle = '#000';
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    ctx.font = 'bold 13px system-ui, sans-serif';
    ctx.fillText(series.label, left - 38, y0 + stripH / 2 - 7);
    ctx.font = '12px system-ui, sans-serif';
    ctx.fillText(series.unit, left - 38, y0 + stripH / 2 + 8);
    ctx.fillText(String(+hi.toFixed(1)), left - 4, y0 + 8);
    ctx.fillText(String(+lo.toFixed(1)), left - 4, y0 + stripH - 8);
    // Series.
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, y0, plotW, stripH);
    ctx.clip();
    ctx.strokeStyle = series.color;
    ctx.lineWidth = 2;
    ctx.beginPath();
    let prev = null;
    for (const s of visible) {
      const v = s[series.key];
      if (v === null || v === undefined) {
        prev = null;
        continue;
      }
      if (prev === null || s.t - prev.t > GAP_S) ctx.moveTo(x(s.t), y(v));
      else ctx.lineTo(x(s.t), y(v));
      prev = s;
    }
    ctx.stroke();
    ctx.restore();
  });

  // Events: vertical lines through every strip.
  const plotBottom = cssH - bottom;
  for (const ev of view.events ?? []) {
    if (ev.t < t0 || ev.t > t1) continue;
    const xe = Math.round(x(ev.t)) + 0.5;
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 1.5;
    ctx.setLineDash([2, 2]);
    ctx.beginPath();
    ctx.moveTo(xe, top);
    ctx.lineTo(xe, plotBottom);
    ctx.stroke();
    ctx.setLineDash([]);
  }

  // Time axis.
  ctx.fillStyle = '#000';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  ctx.font = '12px system-ui, sans-serif';
  const step = niceStep(span, Math.max(2, Math.floor(plotW / 90)));
  const label = view.timeLabel ?? ((t) => `${+t.toFixed(1)} s`);
  for (let t = Math.ceil(t0 / step) * step; t <= t1 + 1e-9; t += step) {
    const xt = x(t);
    ctx.fillRect(Math.round(xt), plotBottom, 1, 5);
    ctx.fillText(label(t), xt, plotBottom + 7);
  }
  return drawn;
}

/** Fills `el` with a swatch and name for each mode, in SPEC order. */
export function renderLegend(el, modes) {
  el.replaceChildren();
  for (const m of MODES) {
    if (!modes.includes(m.id)) continue;
    const item = document.createElement('span');
    item.className = 'legend-item';
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.style.background = m.color;
    item.append(sw, m.label);
    el.append(item);
  }
}
