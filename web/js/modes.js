// The policy's states (SPEC section 5): wire names, the paper's display names and one colour
// each. The colours are shared by the mode indicator, the state diagram and the chart
// backgrounds, so one mode looks the same everywhere.

/** @typedef {{ id: string, label: string, color: string, ink: string }} ModeInfo */

/** @type {ModeInfo[]} In SPEC order; `ink` is the text colour readable on `color`. */
export const MODES = [
  { id: 'idle', label: 'Idle', color: '#c8c8c8', ink: '#000' },
  { id: 'static_search', label: 'Static Search', color: '#fff06a', ink: '#000' },
  { id: 'search_down', label: 'Search Down', color: '#ffd23f', ink: '#000' },
  { id: 'search_up', label: 'Search Up', color: '#ffaa33', ink: '#000' },
  { id: 'aim_camera', label: 'Aim Camera', color: '#8fd3ff', ink: '#000' },
  { id: 'aim_drone', label: 'Aim Drone', color: '#4fb0ff', ink: '#000' },
  { id: 'approach', label: 'Approach', color: '#35d0c8', ink: '#000' },
  { id: 'yaw_alignment', label: 'Yaw Alignment', color: '#d6a6ff', ink: '#000' },
  { id: 'horizontal_alignment', label: 'Horizontal Alignment', color: '#b38cff', ink: '#000' },
  { id: 'descent', label: 'Descent', color: '#8ee28e', ink: '#000' },
  { id: 'commit', label: 'Commit', color: '#3fbf3f', ink: '#000' },
  { id: 'landed', label: 'Landed', color: '#11661f', ink: '#fff' },
  { id: 'zoom_out_1', label: 'Zoom Out 1', color: '#ff9c9c', ink: '#000' },
  { id: 'zoom_out_2', label: 'Zoom Out 2', color: '#ff7070', ink: '#000' },
  { id: 'ascent', label: 'Ascent', color: '#ff8fcf', ink: '#000' },
  { id: 'aborted', label: 'Aborted', color: '#b00000', ink: '#fff' },
];

const BY_ID = new Map(MODES.map((m) => [m.id, m]));

/** The mode's info; an unknown wire name gets a neutral entry rather than an exception. */
export function modeInfo(id) {
  return BY_ID.get(id) ?? { id: String(id), label: String(id), color: '#ffffff', ink: '#000' };
}

/** True when the mode is one of SPEC section 5's wire names. */
export function isKnownMode(id) {
  return BY_ID.has(id);
}
