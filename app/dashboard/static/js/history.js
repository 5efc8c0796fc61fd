/* The Time history view: GET /v1/jobs/{id}/history?speed=V solves one speed of the selected job again;
 * the panels are the server's (config.history_panels, drawn the same by GET …/history/{panel}.png|svg). */

import { $, el, saveBlob, toast } from "./dom.js";
import { api } from "./api.js";
import { config, quantity } from "./config.js";
import { caseName } from "./data.js";
import { fmt, shortId, speedText } from "./format.js";
import { COLORS, baseLayout, draw, hasNumbers, plain, purge, scaled } from "./plots.js";
import { vehiclePart } from "./results.js";
import { state } from "./state.js";

export function renderHistoryHead(job) {
  $("history-empty").hidden = true;
  $("history").hidden = false;
  $("h-name").textContent = caseName(job);
  const select = $("history-speed");
  const speeds = job.speeds || [];
  if (select.options.length !== speeds.length) {
    select.replaceChildren(...speeds.map((v) => el("option", { value: String(v), text: speedText(v, 6) })));
    const doc = state.docs.get(job.id) && state.docs.get(job.id).value;
    select.value = String(defaultHistorySpeed(doc, speeds));
  }
}

/** Another job is selected: its history is not this one. */
export function resetHistory() {
  state.history = null;
  $("history-plots").replaceChildren();
  $("history-json").disabled = true;
  $("history-note").textContent = "";
  $("history-speed").replaceChildren();
}

/** The speed of the largest DMF so far (the interesting one), else the middle one. */
function defaultHistorySpeed(doc, speeds) {
  if (doc && doc.speeds && doc.speeds.length) {
    for (const mon of Object.values(doc.monitors || {})) {
      const dmf = mon.displacement && mon.displacement.dmf;
      if (hasNumbers(dmf)) {
        let best = 0;
        dmf.forEach((v, i) => { if (v !== null && v > (dmf[best] ?? -Infinity)) best = i; });
        return doc.speeds[best];
      }
    }
  }
  return speeds[Math.floor(speeds.length / 2)];
}

async function runHistory() {
  const job = state.selected && state.jobs.get(state.selected);
  if (!job) return;
  const speed = $("history-speed").value;
  $("history-run").disabled = true;
  $("history-note").textContent = `Solving at ${speedText(Number(speed), 6)}…`;
  try {
    const h = await api("GET", `/v1/jobs/${encodeURIComponent(job.id)}/history?speed=${encodeURIComponent(speed)}`);
    state.history = h;
    drawHistory(h);
    $("history-note").textContent = `${h.time_steps} time steps of Δt = ${fmt(h.dt * 1e3, 4)} ms` +
      (h.stride > 1 ? ` (every ${h.stride}th shown)` : "");
    $("history-json").disabled = false;
  } catch (err) {
    $("history-note").textContent = `No time history: ${err.message}`;
  } finally {
    $("history-run").disabled = false;
  }
}

function seriesName(name, m) {
  return `${name} (${m.on === "vehicle" ? vehiclePart(name, m) : `${m.on} x = ${fmt(m.x)} m`})${m.added ? " *" : ""}`;
}

/** The lines of one of the server's panels ({name, title, on, quantity, y_label}). */
function panelTraces(h, panel) {
  const q = quantity(panel.quantity);
  const hover = `t = %{x:.4~f} s<br>%{y:.5~g} ${q.unit}<extra>%{fullData.name}</extra>`;
  const trace = (name, y, i, dash = "solid") => ({
    type: "scatter", mode: "lines", x: h.time, y: scaled(y, q.scale), name: plain(name),
    line: { color: COLORS[i % COLORS.length], width: 1.5, dash }, hovertemplate: hover,
  });
  if (panel.quantity === "contact") {
    return [trace("min over the wheels", h.contact.min, 0), trace("max over the wheels", h.contact.max, 1)];
  }
  return Object.entries(h.monitors).filter(([, m]) => panel.on.includes(m.on) && m[panel.quantity])
    .map(([name, m], i) => trace(seriesName(name, m), m[panel.quantity], i, m.on === "rail" ? "dot" : "solid"));
}

function drawHistory(h) {
  const root = $("history-plots");
  for (const p of root.querySelectorAll(".plot")) purge(p);
  root.replaceChildren();
  for (const panel of config.history_panels) {
    const plot = el("div", { class: "plot" });
    const image = (format) => el("button", { type: "button", class: "small", text: format.toUpperCase(),
      title: `download as ${format.toUpperCase()} (drawn by the server)`,
      onclick: () => downloadHistoryPlot(h, panel.name, format) });
    root.append(el("div", { class: "card", dataset: { history: panel.name } },
      el("div", { class: "card-head" }, el("h3", { text: `${panel.title} at v = ${speedText(h.speed, 5)}` }),
        el("span", { class: "card-tools" }, image("png"), image("svg"))),
      plot));
    const traces = panelTraces(h, panel);
    if (!traces.length) {
      plot.replaceWith(el("p", { class: "placeholder", text: panel.on.includes("vehicle")
        ? "No car body: the vehicle model is moving forces." : "No monitor." }));
      continue;
    }
    draw(plot, traces, baseLayout("time t [s]", panel.y_label, { hovermode: "closest", showlegend: true }));
  }
  if (Object.values(h.monitors).some((m) => m.added)) {
    const text = "* a default monitor added for the time history (the case does not monitor that part).";
    root.append(el("p", { class: "note wide-note", text }));
  }
}

async function downloadHistoryPlot(h, panel, format) {
  const query = new URLSearchParams({ speed: h.speed });
  const url = `/v1/jobs/${encodeURIComponent(h.job_id)}/history/${panel}.${format}?${query}`;
  try {
    saveBlob(await api("GET", url, { as: "blob" }), `history-${panel}-${h.speed}.${format}`);
  } catch (err) {
    toast(`No ${format.toUpperCase()}: ${err.message}`, true);
  }
}

function downloadHistory() {
  if (!state.history) return;
  saveBlob(new Blob([JSON.stringify(state.history)], { type: "application/json" }),
    `history-${shortId(state.history.job_id)}-${state.history.speed}.json`);
}

export function startHistory() {
  $("history-run").addEventListener("click", runHistory);
  $("history-json").addEventListener("click", downloadHistory);
}
