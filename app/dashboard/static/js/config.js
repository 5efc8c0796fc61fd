/* What the page takes from the server instead of knowing it itself (GET /dashboard/config.json):
 *
 * * ``quantities`` — per quantity of the results (displacement, acceleration, moment, contact) its words,
 *   the unit the page shows and the factor from SI (app/display.py; the plots the page downloads are
 *   drawn by the server in the same units, ``?units=display``);
 * * ``stats`` — the words for the per-speed statistics (max, min, max_abs, dmf, dmf_min);
 * * ``history_panels`` — the panels of a time history (the server draws the same ones);
 * * ``trains`` — the solver's train library (HSLM-A1 … A10 and the paper's train);
 * * ``vehicle_models`` — the vehicle models of the case schema (``vehicle.model``: full, half, moving_force).
 *
 * The resonance speeds come with the results document (``resonance``), computed by the solver.
 *
 * The figures of a job come from GET /v1/jobs/{id}/plots, the paths of errors from the API's 422 answers.
 */

import { api } from "./api.js";

export const config = { quantities: {}, stats: {}, history_panels: [], trains: [], vehicle_models: [] };

export async function loadConfig() {
  Object.assign(config, await api("GET", "/dashboard/config.json"));
}

/** ``quantity``'s words, unit and factor from SI, as the page shows it. */
export function quantity(name) {
  const q = config.quantities[name];
  if (!q) throw new Error(`the server's configuration has no quantity ${name}`);
  return q;
}

/** The axis title of a statistic of a quantity: ``maximum vertical displacement [mm]``, ``DMF … [–]``. */
export function statAxis(name, stat) {
  const q = quantity(name);
  return stat.startsWith("dmf") ? `DMF of the ${q.label} [–]` : `${config.stats[stat]} ${q.label} [${q.unit}]`;
}

/** A statistic of a quantity in a menu: ``vertical displacement — DMF (max / static max)``. */
export function statText(name, stat) { return `${quantity(name).label} — ${config.stats[stat]}`; }
