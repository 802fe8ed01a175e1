// Reading the control loop's tick records (the body of /api/status, the 10 Hz messages of
// /api/live and the lines of a flight log) into what the pages draw. Every field is read
// defensively: a missing field shows as a dash, never as an exception.

/**
 * One control tick (`TickRecord` in /api/openapi.json): each line of a flight log after the
 * header, and with `recorder_fault` the body of GET /api/status and of each live status message.
 * `estimate_update`, `events`, `faults` and `policy` are tagged by `kind` (see the schema).
 * @typedef {{ time_s: number, mode: string, armed: boolean, pad: string, sensor: ?string,
 *   zoom: number, angles: ?Angles, detection: ?DetectionRecord, estimate: ?EstimateRecord,
 *   estimate_update: ?{ kind: string }, command: CommandRecord, vehicle: VehicleRecord,
 *   events: { kind: string }[], abort_reason: ?string, faults: { kind: string }[],
 *   policy: object }} TickRecord
 */

/**
 * SPEC section 3's angles of the current detection, degrees (`Angles` in /api/openapi.json).
 * @typedef {{ phi: number, theta: number, psi: number, phi_g: number, theta_g: number,
 *   phi_u: number, theta_v: number }} Angles
 */

/**
 * The current detection of the selected pad (`DetectionRecord` in /api/openapi.json).
 * @typedef {{ tags: { family: string, id: number }[], center: number[], corners: number[][],
 *   area_fraction: number, age_ms: number }} DetectionRecord
 */

/**
 * The pad estimator's estimate (`EstimateRecord` in /api/openapi.json).
 * @typedef {{ sigma_deg: number, height_m: ?number, ground: ?GroundOffset,
 *   pad_velocity: ?GroundVelocity }} EstimateRecord
 */

/**
 * Where the pad lies from the aircraft along the heading, m
 * (`GroundOffset` in /api/openapi.json).
 * @typedef {{ forward_m: number, right_m: number, sigma_m: number }} GroundOffset
 */

/**
 * The pad's velocity over the ground along the heading, m/s
 * (`GroundVelocity` in /api/openapi.json).
 * @typedef {{ forward_mps: number, right_mps: number, sigma_mps: number, moving: boolean,
 *   relative_speed_mps: number }} GroundVelocity
 */

/**
 * What was sent to the vehicle this tick (`CommandRecord` in /api/openapi.json); `gimbal` is
 * tagged by `kind`, `zoom` and `stream` are names.
 * @typedef {{ forward: number, right: number, up: number, yaw: number, gimbal: ?object,
 *   zoom: ?string, stream: ?string, land: boolean }} CommandRecord
 */

/**
 * The vehicle's state as the loop sees it (`VehicleRecord` in /api/openapi.json).
 * @typedef {{ on_ground: boolean, authority: boolean, link: boolean }} VehicleRecord
 */

/** A finite number or null. */
export function num(v) {
  return typeof v === 'number' && Number.isFinite(v) ? v : null;
}

/** `v` formatted with `digits` decimals, or an em dash when it is not a number. */
export function fmt(v, digits = 1) {
  const n = num(v);
  return n === null ? '\u2014' : n.toFixed(digits);
}

/**
 * One chart sample from a tick record: time and the four velocity commands.
 * @returns {{t: number, mode: string, forward: number|null, right: number|null,
 *            up: number|null, yaw: number|null} | null}
 */
export function sampleOf(rec) {
  if (!rec || typeof rec !== 'object') return null;
  const t = num(rec.time_s);
  if (t === null || typeof rec.mode !== 'string') return null;
  const c = rec.command && typeof rec.command === 'object' ? rec.command : {};
  return {
    t,
    mode: rec.mode,
    forward: num(c.forward),
    right: num(c.right),
    up: num(c.up),
    yaw: num(c.yaw),
  };
}

/** The record's events as a list (a tick may carry none, one or several). */
export function eventsOf(rec) {
  if (!rec || !Array.isArray(rec.events)) return [];
  return rec.events;
}

function words(s) {
  return String(s).replace(/_/g, ' ');
}

function fields(obj, skip) {
  const parts = [];
  for (const [k, v] of Object.entries(obj)) {
    if (skip.includes(k)) continue;
    parts.push(`${words(k)} ${v !== null && typeof v === 'object' ? JSON.stringify(v) : v}`);
  }
  return parts.join(', ');
}

/** A fault (`{"kind": ..., ...}`) in words. */
export function formatFault(f) {
  if (f == null) return '';
  if (typeof f !== 'object') return words(f);
  const rest = fields(f, ['kind']);
  return `${words(f.kind ?? 'fault')}${rest ? ' (' + rest + ')' : ''}`;
}

/** One line of text for a loop event (`{"kind": ..., ...}`, see alight-autopilot's LoopEvent). */
export function formatEvent(ev) {
  if (ev == null) return '';
  if (typeof ev !== 'object') return words(ev);
  const kind = ev.kind ?? 'event';
  if (kind === 'mode_changed') return `mode ${ev.from} \u2192 ${ev.to}`;
  if (kind === 'fault_raised' || kind === 'fault_cleared') {
    return `${words(kind)}: ${formatFault(ev.fault)}`;
  }
  const rest = fields(ev, ['kind', 'time_s']);
  return rest ? `${words(kind)}: ${rest}` : words(kind);
}

/** True for the loop's `mode_changed` event. */
export function isModeChange(ev) {
  return !!ev && typeof ev === 'object' && ev.kind === 'mode_changed';
}

/** The event's time on the loop clock if it has one. */
export function eventTime(ev, fallback) {
  return ev && typeof ev === 'object' && num(ev.time_s) !== null ? ev.time_s : fallback;
}

/**
 * Parses a flight log (JSON lines). Lines that are not JSON objects are counted, not fatal.
 * @returns {{records: object[], bad: number}}
 */
export function parseJsonLines(text) {
  const records = [];
  let bad = 0;
  for (const line of String(text).split('\n')) {
    const s = line.trim();
    if (!s) continue;
    try {
      const v = JSON.parse(s);
      if (v && typeof v === 'object') records.push(v);
      else bad += 1;
    } catch {
      bad += 1;
    }
  }
  return { records, bad };
}

/**
 * The runs of one mode in a sequence of samples: [{mode, from, to}], `to` being the time of the
 * first sample of the next run (or of the last sample).
 */
export function modeRuns(samples) {
  const runs = [];
  for (const s of samples) {
    const last = runs[runs.length - 1];
    if (last && last.mode === s.mode) {
      last.to = s.t;
    } else {
      if (last) last.to = s.t;
      runs.push({ mode: s.mode, from: s.t, to: s.t });
    }
  }
  return runs;
}
