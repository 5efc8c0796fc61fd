/* The "Convergence" panel of the Results view: the results document's ``convergence`` block (where the case
 * asked for a convergence check) — per reported peak the speed where it governs, its change with Δt/2 and
 * with the elements halved against the tolerance of its group, flagged where a change exceeds it. */

import { $, el } from "./dom.js";
import { fmt, speedText } from "./format.js";

const GROUPS = { bridge: "bridge", rail: "rail", car_body: "car body", contact: "contact force" };

function percent(change) {
  return Number.isFinite(change) ? `${fmt(100 * change, 3)} %` : "–";
}

function changeCell(change, tolerance) {
  const over = Number.isFinite(change) && change > tolerance;
  return el("td", { class: over ? "exceeded" : undefined, dataset: { value: String(change) }, text: percent(change) });
}

function itemRow(it) {
  const what = [it.monitor || "contact", `${it.quantity} ${it.stat}`, it.train].filter(Boolean).join(" · ");
  const status = it.exceeded ? "fail" : "pass";
  return el("tr", { dataset: { group: String(it.group), status } },
    el("td", { class: "text" }, GROUPS[it.group] || String(it.group), el("span", { class: "quantity", text: what })),
    el("td", { class: "text", text: speedText(it.speed) }),
    changeCell(it.change_dt_half, it.tolerance),
    changeCell(it.change_l_half, it.tolerance),
    el("td", { text: `${fmt(100 * it.tolerance, 3)} %${it.group === "contact" ? " of P" : ""}` }),
    el("td", { class: "text" }, el("span", { class: `badge ${status}`, text: it.exceeded ? "EXCEEDED" : "within" })));
}

export function renderConvergence(doc) {
  const block = doc && doc.convergence;
  const items = block && Array.isArray(block.items) ? block.items : [];
  $("convergence").hidden = !items.length;
  $("convergence-table").replaceChildren();
  $("convergence-summary").textContent = "";
  if (!items.length) return;
  const exceeded = items.filter((it) => it.exceeded).length;
  const speeds = (block.runs || []).map((r) => speedText(r.speed) + (r.train ? ` (${r.train})` : ""));
  $("convergence-summary").textContent = [
    exceeded ? `${exceeded} beyond the tolerance` : "all within the tolerances",
    speeds.length ? `governing speeds ${speeds.join(", ")}` : "",
  ].filter(Boolean).join(" · ");
  const th = (text, left = false) => el("th", { class: left ? "text" : undefined, text });
  $("convergence-table").append(el("tr", {}, th("peak", true), th("at speed", true), th("change Δt/2"),
    th("change l/2"), th("tolerance"), th("result", true)), ...items.map(itemRow));
}
