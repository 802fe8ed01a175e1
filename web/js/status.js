// Reading the parts of the service's answers whose shape the live view interprets: the pad
// list and the detection's tags. Each reads exactly the server's shape (the Rust types named).

/**
 * One pad of GET /api/pads (`PadSummary` in /api/openapi.json).
 * @typedef {{ id: string, name: string, sensor: string, tags: string[], selected: boolean }}
 *   PadSummary
 */

/**
 * The pads from GET /api/pads (`PadList`: `{selected, pads}`), each with the label the
 * selector shows, and the selected id.
 * @param {{ selected: string, pads: PadSummary[] }} body
 * @returns {{ pads: { id: string, label: string }[], selected: string | null }}
 */
export function padsOf(body) {
  const list = Array.isArray(body?.pads) ? body.pads : [];
  const pads = list.map((p) => ({
    id: p.id,
    label: p.name && p.name !== p.id ? `${p.id} (${p.name}, ${p.sensor})` : `${p.id} (${p.sensor})`,
  }));
  const selected = typeof body?.selected === 'string' ? body.selected : null;
  return { pads, selected };
}

/**
 * The selected pad's tags in the current detection (`DetectionRecord.tags` of the tick
 * record: `{family, id}` each), as `family:id`; none when the pad is not in view.
 * @param {{ detection?: { tags: { family: string, id: number }[] } | null }} status
 * @returns {string[]}
 */
export function padTags(status) {
  const tags = status?.detection?.tags;
  return Array.isArray(tags) ? tags.map((t) => `${t.family}:${t.id}`) : [];
}
