/* The Results view of the selected job: its head (status, progress, downloads), the bridges' natural
 * frequencies and resonance speeds, the code checks, and one interactive plot per plot the API draws
 * for it (GET /v1/jobs/{id}/plots: the server's list, in its order), redrawn as speeds arrive. */

import { $, el, saveBlob, setOptions, toast } from "./dom.js";
import { api } from "./api.js";
import { quantity } from "./config.js";
import { renderChecks } from "./checks.js";
import { renderConvergence } from "./convergence.js";
import { caseName, documentOf, ensureCase, figuresOf, partialQuery, progressText } from "./data.js";
import { fmt, kmh, shortId, speedRangeText, when } from "./format.js";
import { COLORS, SPEED_HOVER, hasNumbers, line, paddedRange, plain, purge, scaled, speedPlot } from "./plots.js";
import { state } from "./state.js";

function monitorLabel(name, mon) {
  if (!mon) return name;
  if (mon.on === "vehicle") {
    const which = { 0: "leading vehicle", "-1": "trailing vehicle" }[mon.vehicle] || `vehicle ${mon.vehicle}`;
    const point = { cg: "car body at its CG", rear_bogie: "car body over the rear bogie",
                    front_bogie: "car body over the front bogie" }[mon.point] || mon.point;
    return `${name} — ${which}, ${point}`;
  }
  const where = mon.x !== undefined && mon.x !== null ? ` at x = ${fmt(mon.x)} m` : "";
  return `${name} — ${mon.on === "rail" ? "rail" : "bridge deck"}${where}`;
}

/** The part of a vehicle monitor's label after its name (``leading vehicle, car body at its CG``). */
export function vehiclePart(name, mon) { return monitorLabel(name, mon).split(" — ")[1]; }

/** The train governing each speed's ``stat`` of an envelope's ``block`` (``governing_train``), or null. */
function governingTrains(block, stat) {
  const trains = block && block.governing_train && block.governing_train[stat];
  return Array.isArray(trains) && trains.some((t) => t !== null && t !== undefined) ? trains : null;
}

function hover(label, unit, trains = false) {
  const value = `${label} = %{y:.5~g}${unit ? " " + unit : ""}`;
  return `${SPEED_HOVER}<br>${value}${trains ? "%{text}" : ""}<extra>%{fullData.name}</extra>`;
}

/** The hover of ``stat``: of an envelope over trains (``governing_train``), also the train at each speed. */
function byTrain(block, stat, label, unit) {
  const trains = governingTrains(block, stat);
  if (!trains) return { hovertemplate: hover(label, unit) };
  const text = trains.map((t) => (t ? `<br>governing train: ${plain(t)}` : ""));
  return { hovertemplate: hover(label, unit, true), text };
}

/** The lines of one of the API's plots (``figure``: {name, monitor, quantity, kind}) from the document. */
function figureData(doc, figure) {
  const x = doc.speeds || [];
  const q = quantity(figure.quantity);
  if (figure.quantity === "contact") {
    const c = doc.contact;
    return {
      title: `${q.label}, over all wheels`, yTitle: `${q.label} [${q.unit}]`,
      traces: [
        line("min over the wheels", x, scaled(c.min_force, q.scale), COLORS[0],
             { hovertemplate: hover("min", q.unit) }),
        line("max over the wheels", x, scaled(c.max_force, q.scale), COLORS[1],
             { hovertemplate: hover("max", q.unit) }),
      ],
    };
  }
  if (figure.quantity === "running_safety") {
    const r = doc.running_safety;
    const cutoff = r.filter && Number.isFinite(r.filter.cutoff_hz) ? ` at ${fmt(r.filter.cutoff_hz)} Hz` : "";
    return {
      title: `${q.label} over the bridges`, yTitle: "ΔP/P [–]",
      note: `filtered: the contact force low-pass filtered${cutoff}, as the check reads it`,
      traces: [
        line(`filtered${cutoff}`, x, r.unloading_ratio, COLORS[0], byTrain(r, "unloading_ratio", "ΔP/P", "")),
        line("raw", x, r.unloading_ratio_raw, COLORS[1], byTrain(r, "unloading_ratio_raw", "ΔP/P raw", "")),
      ],
    };
  }
  const block = doc.monitors[figure.monitor][figure.quantity];
  if (figure.kind === "dmf") {
    const traces = [line("DMF = max / static max", x, block.dmf, COLORS[0], byTrain(block, "dmf", "DMF", ""))];
    if (hasNumbers(block.dmf_min)) {
      traces.push(line("min / static min", x, block.dmf_min, COLORS[1],
                       byTrain(block, "dmf_min", "DMF of the minimum", "")));
    }
    const statics = [`static max ${fmt(block.static_max * q.scale)} ${q.unit}`];
    if (block.static_min) statics.push(`static min ${fmt(block.static_min * q.scale)} ${q.unit}`);
    return { title: `DMF of the ${q.label}`, note: statics.join(", "), yTitle: `DMF of the ${q.label} [–]`, traces };
  }
  if ("max_abs" in block) {
    return {
      title: `peak ${q.label}`, yTitle: `max |a| [${q.unit}]`,
      traces: [line("max |a|", x, scaled(block.max_abs, q.scale), COLORS[0],
                    byTrain(block, "max_abs", "max |a|", q.unit))],
    };
  }
  return {
    title: `peak ${q.label}`, yTitle: `${q.label} [${q.unit}]`,
    traces: [
      line("max", x, scaled(block.max, q.scale), COLORS[0], byTrain(block, "max", "max", q.unit)),
      line("min", x, scaled(block.min, q.scale), COLORS[1], byTrain(block, "min", "min", q.unit)),
    ],
  };
}

// ------------------------------------------------------------------ resonance speeds

/** The resonance speeds of the results as the server computed them (``resonance``: per train the distance d
 * at which its loads repeat and, per bridge, v_n = d·f1/n), each row tagged with its train and bridge where
 * there are several; bridges of equal f1 once. ``without`` lists the trains that have none, with why. */
function resonanceRows(doc) {
  const entries = (doc && doc.resonance) || [];
  const bridges = new Set(entries.flatMap((r) => r.bridges.map((b) => b.bridge)));
  const rows = [];
  for (const r of entries) {
    const seen = new Set();
    for (const b of r.bridges) {
      if (seen.has(b.f1.toPrecision(6))) continue;
      seen.add(b.f1.toPrecision(6));
      const tags = [entries.length > 1 ? r.train : "", bridges.size > 1 ? `b${b.bridge}` : ""].filter(Boolean);
      rows.push({ ...b, entry: r, tag: tags.join(", ") });
    }
  }
  return { rows, without: entries.filter((r) => r.d === null) };
}

function speedRange(job, doc) {
  const speeds = (job && job.speeds && job.speeds.length ? job.speeds : doc && doc.speeds) || [];
  if (!speeds.length) return null;
  return [Math.min(...speeds), Math.max(...speeds)];
}

const inside = (range, v) => range && v >= range[0] - 1e-9 && v <= range[1] + 1e-9;

function resonanceMarks(reso, range) {
  if (!range || !$("show-resonance").checked) return { shapes: [], annotations: [] };
  const shapes = [], annotations = [];
  for (const row of reso.rows) {
    row.speeds.forEach((v, i) => {
      if (!inside(range, v)) return;
      shapes.push({ type: "line", xref: "x", yref: "paper", x0: v, x1: v, y0: 0, y1: 1,
                    line: { color: "#8a94a3", width: 1, dash: "dot" } });
      annotations.push({ xref: "x", yref: "paper", x: v, y: 1, yanchor: "top", xanchor: "left", showarrow: false,
                         font: { size: 10, color: "#5b6676" }, bgcolor: "rgba(255,255,255,0.8)",
                         text: row.tag ? `n=${i + 1} (${plain(row.tag)})` : `n=${i + 1}` });  // a train's name as text
    });
  }
  return { shapes, annotations };
}

// ------------------------------------------------------------------ the plots

const figures = new Map();  // plot name -> {card, plot, heading, note, monitor}
let figuresJob = null;

function clearFigures() {
  for (const { plot } of figures.values()) purge(plot);
  figures.clear();
  $("plots").replaceChildren();
  figuresJob = null;
}

/** A plot as PNG or SVG, drawn by the server in the units shown here (``units=display``). */
async function downloadPlot(job, figure, format) {
  const query = new URLSearchParams(partialQuery(job));
  query.set("units", "display");
  try {
    saveBlob(await api("GET", `${figure[format]}?${query}`, { as: "blob" }), `${figure.name}.${format}`);
  } catch (err) {
    toast(`No ${format.toUpperCase()}: ${err.message}`, true);
  }
}

function figureCard(job, doc, figure) {
  if (![...figures.values()].some((f) => f.monitor === figure.monitor)) {
    const title = figure.monitor ? monitorLabel(figure.monitor, doc.monitors[figure.monitor]) : "wheel–rail contact";
    $("plots").append(el("h3", { class: "group-title", dataset: { monitor: figure.monitor || "" }, text: title }));
  }
  const plot = el("div", { class: "plot" });
  const note = el("span", { class: "note" });
  const heading = el("h3", {});
  const button = (format) => el("button", { type: "button", class: "small", text: format.toUpperCase(),
    title: `download as ${format.toUpperCase()} (drawn by the server, in these units)`,
    onclick: () => downloadPlot(state.jobs.get(job.id) || job, figure, format) });
  const card = el("div", { class: "card", dataset: { figure: figure.name, monitor: figure.monitor || "" } },
    el("div", { class: "card-head" }, heading, el("span", { class: "card-tools" }, button("png"), button("svg"))),
    note, plot);
  $("plots").append(card);
  return { card, plot, heading, note, monitor: figure.monitor || "" };
}

function drawFigures(job, doc, list) {
  if (figuresJob !== job.id) clearFigures();
  figuresJob = job.id;
  const range = speedRange(job, doc);
  const marks = resonanceMarks(resonanceRows(doc), range);
  const filter = $("monitor-filter").value;
  for (const figure of list) {
    let fig = figures.get(figure.name);
    if (!fig) {
      fig = figureCard(job, doc, figure);
      figures.set(figure.name, fig);
    }
    const data = figureData(doc, figure);
    fig.heading.textContent = `${figure.monitor ? figure.monitor + " · " : ""}${data.title}`;
    fig.note.textContent = data.note || "";
    fig.card.hidden = Boolean(filter) && fig.monitor !== filter;
    speedPlot(fig.plot, data.traces, data.yTitle, {
      range: range ? paddedRange(...range) : undefined, uirevision: figure.name,
      shapes: marks.shapes, annotations: marks.annotations,
    });
  }
  for (const title of $("plots").querySelectorAll(".group-title")) {
    title.hidden = Boolean(filter) && title.dataset.monitor !== filter;
  }
}

/** Redraw the selected job's plots (the monitor filter or the resonance marks changed). */
function redraw() {
  const job = state.jobs.get(state.selected);
  const doc = job && state.docs.get(job.id);
  const list = job && state.figures.get(job.id);
  if (doc && list) drawFigures(job, doc.value, list.value.data);
}

// ------------------------------------------------------------------ the facts

function renderModes(doc) {
  const modes = $("modes");
  modes.replaceChildren(el("tr", {}, el("th", { text: "bridge" }), el("th", { text: "f₁ [Hz]" }),
    el("th", { text: "f₂ [Hz]" }), el("th", { text: "f₃ [Hz]" }), el("th", { text: "ω₁ [rad/s]" })));
  for (const m of (doc && doc.bridge_modes) || []) {
    const f = m.frequency_hz || [];
    modes.append(el("tr", {}, el("td", { text: String(m.bridge) }),
      ...[0, 1, 2].map((i) => el("td", { text: fmt(f[i], 4) })), el("td", { text: fmt((m.omega || [])[0], 5) })));
  }
}

function renderResonance(job, doc) {
  const { rows, without } = resonanceRows(doc);
  const table = $("resonance");
  table.replaceChildren();
  const range = speedRange(job, doc);
  const named = (r) => (r.train ? `${r.train}: ` : "");
  const lengths = [...new Set(rows.map((row) => row.entry))].map((r) => `${named(r)}${r.how}`);
  const f1 = new Map(rows.map((row) => [row.bridge, row.f1]));  // a bridge's f1 is every train's
  const f1s = [...f1].map(([b, f]) => `f₁ = ${fmt(f)} Hz${f1.size > 1 ? ` (bridge ${b})` : ""}`);
  const none = without.map((r) => `${named(r)}none, ${r.how}`);
  if (!rows.length) {
    $("resonance-note").textContent = none.length ? `Not shown: ${none.join("; ")}.` : "";
    return;
  }
  $("resonance-note").textContent = [...lengths, f1s.join(", "), ...none].join("; ") +
    (range ? `; in bold: within this job's ${speedRangeText(range)}` : "");
  const N = 8;
  table.append(el("tr", {}, el("th", { text: "n" }),
    ...Array.from({ length: N }, (_, i) => el("th", { text: String(i + 1) }))));
  for (const row of rows) {
    const tag = row.tag ? ` (${row.tag})` : "";
    for (const [label, unit] of [["v [m/s]", (v) => v], ["v [km/h]", kmh]]) {
      table.append(el("tr", {}, el("th", { text: label + tag }),
        ...row.speeds.slice(0, N).map((v) =>
          el("td", { class: inside(range, v) ? "in-range" : "", text: fmt(unit(v), 4) }))));
    }
  }
}

function renderWarnings(doc) {
  $("r-warnings").replaceChildren(...((doc && doc.warnings) || []).map((w) =>
    el("li", { text: typeof w === "string" ? w : w.text || w.message || JSON.stringify(w) })));
}

function renderMonitorFilter(doc) {
  setOptions($("monitor-filter"), [["", "all monitors"],
    ...Object.entries(doc.monitors || {}).map(([n, mon]) => [n, monitorLabel(n, mon)])]);
}

function renderJobHead(job) {
  $("results-empty").hidden = true;
  $("results").hidden = false;
  $("r-name").textContent = caseName(job);
  $("r-status").textContent = job.status;
  $("r-status").className = `status ${job.status}`;
  const range = speedRange(job, null);
  $("r-meta").textContent = [
    `job ${job.id}`,
    range ? `${job.speeds.length} speeds, ${speedRangeText(range)}` : "",
    `submitted ${when(job.created_at)}`,
    job.finished_at ? `finished ${when(job.finished_at)}` : "",
  ].filter(Boolean).join(" · ");
  $("r-error").hidden = !job.error || job.status === "cancelled";
  $("r-error").textContent = job.error || "";
  const p = $("r-progress");
  p.max = Math.max(job.progress.total, 1);
  p.value = job.progress.done;
  $("r-progress-text").textContent = progressText(job);
}

/** The selected job's view, from what the API has now. */
export async function refreshSelected() {
  const job = state.selected && state.jobs.get(state.selected);
  if (!job) return;
  renderJobHead(job);
  await ensureCase(job.case_id).catch(() => null);
  $("r-name").textContent = caseName(job);
  const [doc, list] = await Promise.all([documentOf(job.id), figuresOf(job.id)]);
  renderModes(doc);
  renderResonance(job, doc);
  renderWarnings(doc);
  renderChecks(doc);
  renderConvergence(doc);
  if (doc && list) {
    renderMonitorFilter(doc);
    drawFigures(job, doc, list);
  } else {
    clearFigures();
    $("plots").append(el("p", { class: "placeholder", text: "Waiting for the first speed…" }));
  }
}

/** Another job is selected: nothing of the last one stays. */
export function resetResults() {
  clearFigures();
  $("monitor-filter").value = "";
}

async function downloadResults(kind) {
  const job = state.selected && state.jobs.get(state.selected);
  if (!job) return;
  try {
    if (kind === "case") {
      const doc = await ensureCase(job.case_id);
      const blob = new Blob([JSON.stringify(doc, null, 2)], { type: "application/json" });
      saveBlob(blob, `case-${shortId(job.case_id)}.json`);
    } else if (kind === "csv") {
      const blob = await api("GET", `/v1/jobs/${job.id}/results.csv${partialQuery(job)}`, { as: "blob" });
      saveBlob(blob, `results-${shortId(job.id)}.csv`);
    } else {
      const text = await api("GET", `/v1/jobs/${job.id}/results${partialQuery(job)}`, { as: "text" });
      saveBlob(new Blob([text], { type: "application/json" }), `results-${shortId(job.id)}.json`);
    }
  } catch (err) {
    toast(`Download failed: ${err.message}`, true);
  }
}

/** ``onFilter()`` is told when the monitor filter changes. */
export function startResults(onFilter) {
  $("dl-json").addEventListener("click", () => downloadResults("json"));
  $("dl-csv").addEventListener("click", () => downloadResults("csv"));
  $("dl-case").addEventListener("click", () => downloadResults("case"));
  $("monitor-filter").addEventListener("change", () => { redraw(); onFilter(); });
  $("show-resonance").addEventListener("change", redraw);
}
