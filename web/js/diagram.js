// The state-machine diagram of SPEC section 5 as SVG: every state, every transition (grouped
// the statechart way where several states share one: "any search state", "any tracking
// state"), the current state highlighted and the last transition taken drawn bold.

import { MODES, modeInfo } from './modes.js';

const SVG_NS = 'http://www.w3.org/2000/svg';
const W = 140;
const H = 40;

/** Top-left corner of each state's box in the 1000 x 470 view. */
const NODES = {
  idle: [30, 30],
  static_search: [230, 30],
  search_down: [420, 30],
  search_up: [610, 30],
  aim_camera: [30, 150],
  aim_drone: [220, 150],
  approach: [410, 150],
  yaw_alignment: [600, 150],
  horizontal_alignment: [790, 150],
  zoom_out_1: [60, 280],
  landed: [410, 280],
  commit: [600, 280],
  descent: [790, 280],
  aborted: [250, 380],
  ascent: [600, 380],
  zoom_out_2: [790, 380],
};

/** Groups of states that share a transition: [x, y, w, h] and label. */
const GROUPS = {
  search: {
    box: [215, 14, 550, 72],
    label: 'SEARCH',
    members: ['static_search', 'search_down', 'search_up'],
  },
  tracking: {
    box: [15, 128, 930, 86],
    label: 'TRACKING',
    members: ['aim_camera', 'aim_drone', 'approach', 'yaw_alignment', 'horizontal_alignment'],
  },
  reacquire: { box: [585, 366, 360, 68], label: '', members: ['zoom_out_2', 'ascent'] },
  // Lost low down and climbed after at once (not in SPEC): a reflecting pad under the drone's
  // own reflection, or a moving pad through a lens that cannot widen.
  over_pad: { box: null, label: '', members: ['horizontal_alignment', 'descent'] },
  any: { box: null, label: '', members: MODES.map((m) => m.id) },
};

/**
 * The running policy's state timeouts, seconds (`StateTimeouts` in /api/openapi.json).
 * @typedef {{ static_search: number, search_down: number, search_up: number,
 *   zoom_out_1: number, zoom_out_2: number, ascent: number }} StateTimeouts
 */

/** The text of a timed transition's label until the running policy's timeouts arrive. */
const PENDING = '… s';

/**
 * Transitions, in SPEC section 5's order of evaluation. `from` / `to` are states or
 * `group:NAME`; `pts` the polyline; `label` text at [x, y] with an anchor. A timed transition
 * names its `timeout` (a key of `timeouts_s` in `GET /api/policy`): its label is that time,
 * from the policy the service runs (`StateDiagram.setTimeouts`).
 */
export const EDGES = [
  {
    from: 'idle',
    to: 'static_search',
    pts: [[170, 50], [230, 50]],
    label: ['arm', 200, 43],
    // The loop also arms from Landed and Aborted (a new landing starts with Static Search).
    note: ['arm also from\nLanded, Aborted', 100, 86, 'middle', 'plain'],
  },
  { from: 'commit', to: 'landed', pts: [[600, 300], [550, 300]], label: ['on ground', 575, 337] },
  {
    from: 'static_search',
    to: 'search_down',
    pts: [[370, 50], [420, 50]],
    label: [PENDING, 395, 43],
    timeout: 'static_search',
  },
  {
    from: 'search_down',
    to: 'search_up',
    pts: [[560, 44], [610, 44]],
    label: [PENDING, 585, 37],
    timeout: 'search_down',
  },
  {
    from: 'search_up',
    to: 'search_down',
    pts: [[610, 58], [560, 58]],
    label: [PENDING, 585, 77],
    timeout: 'search_up',
  },
  {
    from: 'zoom_out_1',
    to: 'static_search',
    pts: [[60, 300], [8, 300], [8, 6], [290, 6], [290, 30]],
    label: [PENDING, 34, 293],
    timeout: 'zoom_out_1',
  },
  {
    from: 'zoom_out_2',
    to: 'ascent',
    pts: [[790, 400], [740, 400]],
    label: [PENDING, 765, 393],
    timeout: 'zoom_out_2',
  },
  {
    from: 'ascent',
    to: 'static_search',
    pts: [[670, 420], [670, 454], [8, 454], [8, 6], [290, 6], [290, 30]],
    label: [PENDING, 676, 447, 'start'],
    timeout: 'ascent',
  },
  {
    from: 'group:tracking',
    to: 'zoom_out_1',
    pts: [[100, 214], [100, 280]],
    label: ['pad lost', 94, 252, 'end'],
  },
  {
    from: 'descent',
    to: 'zoom_out_2',
    pts: [[860, 320], [860, 380]],
    label: ['pad lost', 866, 355, 'start'],
  },
  {
    from: 'group:over_pad',
    to: 'ascent',
    pts: [[800, 320], [740, 380]],
    label: ['lost: climb', 766, 362, 'end'],
  },
  {
    from: 'descent',
    to: 'horizontal_alignment',
    pts: [[890, 280], [890, 190]],
    label: ['not aligned', 896, 240, 'start'],
  },
  {
    from: 'aim_camera',
    to: 'aim_drone',
    pts: [[170, 170], [220, 170]],
    label: ['aimed', 195, 206],
  },
  {
    from: 'aim_drone',
    to: 'approach',
    pts: [[360, 170], [410, 170]],
    label: ['drone aimed', 385, 206],
  },
  {
    from: 'approach',
    to: 'yaw_alignment',
    pts: [[550, 170], [600, 170]],
    label: ['above pad', 575, 206],
  },
  {
    from: 'yaw_alignment',
    to: 'horizontal_alignment',
    pts: [[740, 170], [790, 170]],
    label: ['yaw aligned', 765, 206],
  },
  {
    from: 'horizontal_alignment',
    to: 'descent',
    pts: [[830, 190], [830, 280]],
    label: ['aligned', 824, 240, 'end'],
  },
  {
    from: 'descent',
    to: 'commit',
    pts: [[790, 300], [740, 300]],
    label: ['S_p > S_max', 765, 337],
  },
  {
    from: 'group:search',
    to: 'aim_camera',
    pts: [[300, 86], [300, 112], [100, 112], [100, 150]],
    label: ['pad present', 200, 106],
  },
  {
    from: 'zoom_out_1',
    to: 'group:tracking',
    pts: [[160, 280], [160, 214]],
    label: ['pad present: resume', 166, 252, 'start'],
  },
  {
    from: 'group:reacquire',
    to: 'horizontal_alignment',
    pts: [[945, 400], [980, 400], [980, 170], [930, 170]],
    label: ['pad present', 992, 285, 'middle', -90],
  },
  {
    from: 'group:any',
    to: 'aborted',
    pts: [[120, 400], [250, 400]],
    label: ['abort / pilot', 185, 393],
    note: ['any state', 114, 404, 'end'],
  },
];

function el(name, attrs = {}, text) {
  const e = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

function matches(end, state) {
  if (!state) return false;
  if (end.startsWith('group:')) {
    const g = GROUPS[end.slice(6)];
    return !!g && g.members.includes(state);
  }
  return end === state;
}

/** The transition drawn for a change from `prev` to `cur`, or null (no such edge). */
export function edgeFor(prev, cur) {
  if (!prev || !cur || prev === cur) return null;
  if (cur === 'static_search' && (prev === 'landed' || prev === 'aborted')) {
    return EDGES[0];
  }
  const direct = EDGES.find((e) => e.from === prev && e.to === cur);
  if (direct) return direct;
  return EDGES.find((e) => matches(e.from, prev) && matches(e.to, cur)) ?? null;
}

export class StateDiagram {
  /** @param {HTMLElement} container */
  constructor(container) {
    this.svg = el('svg', {
      viewBox: '0 0 1000 470',
      role: 'img',
      'aria-label': 'state machine of the landing policy',
      class: 'diagram',
    });
    const defs = el('defs');
    for (const [id, color] of [['arrow', '#444'], ['arrow-active', '#000']]) {
      const m = el('marker', {
        id,
        viewBox: '0 0 10 10',
        refX: 9,
        refY: 5,
        // In view units, so the bold (taken) edge keeps a normal-sized head.
        markerUnits: 'userSpaceOnUse',
        markerWidth: 11,
        markerHeight: 11,
        orient: 'auto-start-reverse',
      });
      m.append(el('path', { d: 'M0,0 L10,5 L0,10 z', fill: color }));
      defs.append(m);
    }
    this.svg.append(defs);

    for (const [name, g] of Object.entries(GROUPS)) {
      if (!g.box) continue;
      const [x, y, w, h] = g.box;
      this.svg.append(
        el('rect', { x, y, width: w, height: h, rx: 10, class: 'group', 'data-group': name }),
      );
      if (g.label) this.svg.append(el('text', { x: x + 8, y: y + 12, class: 'group-label' }, g.label));
    }

    this.edges = new Map();
    /** @type {Map<string, SVGElement>} a timed transition's label by its timeout's key */
    this.timed = new Map();
    for (const e of EDGES) {
      const d = e.pts.map(([x, y], i) => `${i ? 'L' : 'M'}${x},${y}`).join(' ');
      const path = el('path', {
        d,
        class: 'edge',
        'marker-end': 'url(#arrow)',
        'data-from': e.from,
        'data-to': e.to,
      });
      this.svg.append(path);
      const [text, lx, ly, anchor = 'middle', rotate = 0] = e.label;
      const attrs = { x: lx, y: ly, class: 'edge-label', 'text-anchor': anchor };
      if (rotate) attrs.transform = `rotate(${rotate} ${lx} ${ly})`;
      if (e.timeout) attrs['data-timeout'] = e.timeout;
      const label = el('text', attrs, text);
      this.svg.append(label);
      if (e.timeout) this.timed.set(e.timeout, label);
      if (e.note) {
        const [nt, nx, ny, na, style = 'bold'] = e.note;
        const cls = style === 'bold' ? 'edge-label note' : 'edge-label';
        nt.split('\n').forEach((line, i) => {
          const attrs = { x: nx, y: ny + i * 13, class: cls, 'text-anchor': na };
          this.svg.append(el('text', attrs, line));
        });
      }
      this.edges.set(e, path);
    }

    this.nodes = new Map();
    for (const m of MODES) {
      const pos = NODES[m.id];
      if (!pos) continue;
      const [x, y] = pos;
      const g = el('g', { class: 'node', 'data-mode': m.id });
      g.append(el('rect', { x, y, width: W, height: H, rx: 8 }));
      const lines = m.label.length > 14 ? m.label.split(' ') : [m.label];
      lines.forEach((line, i) => {
        const ty = y + H / 2 + (i - (lines.length - 1) / 2) * 15;
        g.append(el('text', { x: x + W / 2, y: ty, 'text-anchor': 'middle' }, line));
      });
      this.svg.append(g);
      this.nodes.set(m.id, g);
    }
    container.replaceChildren(this.svg);
    this.current = null;
  }

  /**
   * Labels the timed transitions with the running policy's timeouts.
   * @param {StateTimeouts} timeouts `timeouts_s` of `GET /api/policy`
   */
  setTimeouts(timeouts) {
    for (const [key, label] of this.timed) {
      const s = timeouts[key];
      label.textContent = typeof s === 'number' ? `${Number(s.toFixed(2))} s` : PENDING;
    }
  }

  /** Highlights `mode`; when it differs from the previous one, draws the edge taken bold. */
  setMode(mode) {
    if (mode === this.current) return;
    const prev = this.current;
    this.current = mode;
    for (const [id, g] of this.nodes) {
      const active = id === mode;
      g.classList.toggle('active', active);
      const rect = g.querySelector('rect');
      if (rect) rect.style.fill = active ? modeInfo(id).color : '#ffffff';
      for (const t of g.querySelectorAll('text')) t.style.fill = active ? modeInfo(id).ink : '#000';
    }
    const taken = edgeFor(prev, mode);
    for (const [e, path] of this.edges) {
      const on = e === taken;
      path.classList.toggle('taken', on);
      path.setAttribute('marker-end', on ? 'url(#arrow-active)' : 'url(#arrow)');
    }
  }
}
