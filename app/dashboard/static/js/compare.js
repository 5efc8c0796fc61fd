/* The Compare view: one statistic of one monitor of every ticked job on one plot, the legend naming
 * each case.  The monitors and statistics offered are those the jobs' documents have; PNG and SVG from
 * GET /v1/compare/plot.png|svg (in the units shown here), CSV of the plotted numbers. */

import { $, el, saveBlob, setOptions, toast } from "./dom.js";
import { api } from "./api.js";
import { toggleCompare } from "./actions.js";
import { config, quantity, statAxis, statText } from "./config.js";
import { caseName, documentOf } from "./data.js";
import { kmh, shortId } from "./format.js";
import { COLORS, OVERLAY_LEGEND, SPEED_HOVER, hasNumbers, line, scaled, speedPlot } from "./plots.js";
import { state } from "./state.js";

const QUANTITIES = ["displacement", "acceleration", "moment"];
const STAT_ORDER = ["dmf", "dmf_min", "max", "min", "max_abs"];  // the menu's order: DMF first

function compareLabels(ids) {
  const names = ids.map((id) => caseName(state.jobs.get(id)));
  const twice = (name) => names.filter((n) => n === name).length > 1;
  return ids.map((id, i) => (twice(names[i]) ? `${names[i]} (job ${shortId(id)})` : names[i]));
}

/** [value "quantity:stat", menu text] of every statistic (of the server's) that some document has numbers of. */
function statOptions(docs) {
  const options = [];
  for (const q of QUANTITIES) {
    for (const stat of STAT_ORDER.filter((s) => s in config.stats)) {
      const has = docs.some((doc) => doc && Object.values(doc.monitors || {})
        .some((m) => m[q] && hasNumbers(m[q][stat])));
      if (has) options.push([`${q}:${stat}`, statText(q, stat)]);
    }
  }
  return options;
}

function compareValues(doc, monitor, q, stat) {
  const block = doc.monitors && doc.monitors[monitor] && doc.monitors[monitor][q];
  if (!block || !block[stat]) return null;
  return stat.startsWith("dmf") ? block[stat] : scaled(block[stat], quantity(q).scale);
}

let compared = null;  // what the plot shows: {title, axis, columns, ids, monitor, quantity, stat}

function renderChips(ids, labels) {
  $("compare-jobs").replaceChildren(...ids.map((id, i) => el("li", { class: "chip", dataset: { jobId: id } },
    el("span", { title: labels[i], text: labels[i] }),
    el("button", { type: "button", "aria-label": "remove from the comparison", text: "×",
                   onclick: () => toggleCompare(id, false) }))));
}

export async function refreshCompare() {
  const ids = state.compare.filter((id) => state.jobs.has(id));
  const labels = compareLabels(ids);
  renderChips(ids, labels);
  if (!ids.length) {
    $("compare-note").textContent = "No jobs ticked yet.";
    $("compare-plot-card").hidden = true;
    return;
  }
  const docs = await Promise.all(ids.map((id) => documentOf(id).catch(() => null)));
  const monitors = [...new Set(docs.flatMap((doc) => Object.keys((doc && doc.monitors) || {})))];
  setOptions($("compare-monitor"), monitors.map((n) => [n, n]));
  setOptions($("compare-quantity"), statOptions(docs));
  const [q, stat] = $("compare-quantity").value.split(":");
  const monitor = $("compare-monitor").value;
  const traces = [], missing = [], columns = [];
  ids.forEach((id, i) => {
    const doc = docs[i];
    const y = doc && q && compareValues(doc, monitor, q, stat);
    if (!y || !hasNumbers(y)) { missing.push(labels[i]); return; }
    traces.push(line(labels[i], doc.speeds, y, COLORS[i % COLORS.length], {
      hovertemplate: `${SPEED_HOVER}<br>%{y:.5~g}<extra>%{fullData.name}</extra>`,
    }));
    columns.push({ label: labels[i], x: doc.speeds, y });
  });
  const title = q ? `${monitor} · ${$("compare-quantity").selectedOptions[0].textContent}` : monitor;
  $("compare-title").textContent = title;
  $("compare-note").textContent = missing.length ? `Not in every job: no data for ${missing.join(", ")}.` : "";
  $("compare-plot-card").hidden = traces.length === 0;
  const axis = q ? statAxis(q, stat) : "";
  compared = { title, axis, columns, monitor, quantity: q, stat,
               ids: ids.filter((id, i) => !missing.includes(labels[i])) };
  if (traces.length) {
    await speedPlot($("compare-plot"), traces, axis, { uirevision: "compare", hovermode: "closest",
                                                       legend: OVERLAY_LEGEND });
  }
}

/** The overlay as PNG or SVG, drawn by the server in the units shown (GET /v1/compare/plot.png|svg). */
async function exportCompare(format) {
  if (!compared || !compared.ids.length) return;
  const q = new URLSearchParams();
  for (const id of compared.ids) q.append("job", id);
  q.set("monitor", compared.monitor);
  q.set("quantity", compared.quantity);
  q.set("stat", compared.stat);
  q.set("units", "display");
  try {
    const blob = await api("GET", `/v1/compare/plot.${format}?${q}`, { as: "blob" });
    saveBlob(blob, `compare-${compared.monitor}-${compared.quantity}-${compared.stat}.${format}`);
  } catch (err) {
    toast(`Export failed: ${err.message}`, true);
  }
}

function exportCompareCsv() {
  if (!compared) return;
  const esc = (s) => `"${String(s).replace(/"/g, '""')}"`;
  const rows = [["case", "speed [m/s]", "speed [km/h]", compared.axis].map(esc).join(",")];
  for (const c of compared.columns) {
    c.x.forEach((v, i) => rows.push([esc(c.label), v, Number(kmh(v).toPrecision(12)), c.y[i] ?? ""].join(",")));
  }
  saveBlob(new Blob([rows.join("\n") + "\n"], { type: "text/csv" }), "compare.csv");
}

export function startCompare() {
  $("compare-monitor").addEventListener("change", () => refreshCompare());
  $("compare-quantity").addEventListener("change", () => refreshCompare());
  $("compare-png").addEventListener("click", () => exportCompare("png"));
  $("compare-svg").addEventListener("click", () => exportCompare("svg"));
  $("compare-csv").addEventListener("click", exportCompareCsv);
}
