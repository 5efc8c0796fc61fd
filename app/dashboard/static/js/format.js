/* Numbers, dates, ids and speeds as the page writes them.
 *
 * Speeds are given and stored in m/s; wherever the page shows one it shows km/h beside it
 * (design speeds are given in km/h).
 */

/** 1 m/s = 3.6 km/h. */
export const KMH_PER_MS = 3.6;

/** ``digits`` significant digits, no trailing zeros; exponent form outside [1e-3, 1e6); "–" for no number. */
export function fmt(value, digits = 4) {
  if (value === null || value === undefined || !Number.isFinite(value)) return "–";
  const a = Math.abs(value);
  if (a !== 0 && (a >= 1e6 || a < 1e-3)) return value.toExponential(digits - 1);
  return Number(value.toPrecision(digits)).toString();
}

export function kmh(v) { return v * KMH_PER_MS; }

/** ``96 m/s (345.6 km/h)``. */
export function speedText(v, digits = 4) {
  return Number.isFinite(v) ? `${fmt(v, digits)} m/s (${fmt(kmh(v), digits)} km/h)` : "–";
}

/** ``90–100 m/s (324–360 km/h)``. */
export function speedRangeText([lo, hi]) {
  return `${fmt(lo)}–${fmt(hi)} m/s (${fmt(kmh(lo))}–${fmt(kmh(hi))} km/h)`;
}

export function when(iso) {
  if (!iso) return "";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? String(iso) : d.toLocaleString();
}

export function shortId(id) { return String(id).slice(0, 8); }

export function plural(n, word) { return `${n} ${word}${n === 1 ? "" : "s"}`; }
