// Reading the parts of the service's answers whose shape the live view interprets: the pad
// list and the detection's tags (selected pad versus foreign).

/**
 * The pads from GET /api/pads: `[{id, label}]` and the selected id if the answer names one.
 * Accepts a list of ids, a list of objects with `id`, or `{pads: [...], selected}`.
 */
export function padsOf(body) {
  const list = Array.isArray(body) ? body : Array.isArray(body?.pads) ? body.pads : [];
  const pads = [];
  for (const p of list) {
    if (typeof p === 'string') pads.push({ id: p, label: p });
    else if (p && typeof p === 'object' && typeof p.id === 'string') {
      const extra = [p.name, p.kind, p.sensor].filter((x) => typeof x === 'string' && x !== p.id);
      pads.push({ id: p.id, label: extra.length ? `${p.id} (${extra.join(', ')})` : p.id });
    }
  }
  const selected =
    typeof body?.selected === 'string'
      ? body.selected
      : (list.find((p) => p && typeof p === 'object' && p.selected === true)?.id ?? null);
  return { pads, selected };
}

function tagName(t) {
  if (typeof t === 'number' || typeof t === 'string') return String(t);
  if (t && typeof t === 'object') {
    const id = t.id ?? t.tag_id ?? '?';
    return t.family ? `${t.family}:${id}` : String(id);
  }
  return '?';
}

/**
 * The tags in view split into the selected pad's and foreign ones. `foreign` is null when the
 * service does not report foreign tags (the loop's record lists only the pad's tags); a tag
 * object marked `foreign: true` or `selected: false` counts as foreign.
 * @returns {{selected: string[], foreign: string[] | null}}
 */
export function splitTags(status) {
  const d = status?.detection ?? {};
  const selected = [];
  const marked = [];
  for (const t of Array.isArray(d.tags) ? d.tags : []) {
    const isForeign =
      t && typeof t === 'object' && (t.foreign === true || t.selected === false);
    (isForeign ? marked : selected).push(tagName(t));
  }
  const extra = d.foreign_tags ?? status?.foreign_tags;
  if (Array.isArray(extra)) return { selected, foreign: marked.concat(extra.map(tagName)) };
  return { selected, foreign: marked.length ? marked : null };
}
