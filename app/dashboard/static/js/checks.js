/* The "Code checks" panel of the Results view: the results document's ``checks`` (limit, value, governing
 * speed in m/s and km/h, monitor and train, PASS / FAIL / not applicable) and the deck-acceleration filter. */

import { $, el } from "./dom.js";
import { fmt, kmh, speedText } from "./format.js";
import { quantity } from "./config.js";

const CHECK_NAMES = {
  deck_acceleration: "deck acceleration", deck_deflection: "deck deflection",
  dynamic_enhancement_displacement: "dynamic enhancement φ′dyn, displacement",
  dynamic_enhancement_moment: "dynamic enhancement φ′dyn, moment", car_body_acceleration: "car-body acceleration",
  wheel_unloading: "wheel unloading ΔP/P", contact_loss: "loss of wheel–rail contact",
};
const CHECK_BADGES = { pass: "PASS", fail: "FAIL", not_applicable: "not applicable", reported: "reported",
                       not_evaluated: "not evaluated" };

/** A check's unit as the plots show it (a deflection in the displacement's unit, mm). */
function shownUnit(unit) {
  if (unit === "m") return { unit: quantity("displacement").unit, scale: quantity("displacement").scale };
  if (unit === "m/s^2") return { unit: quantity("acceleration").unit, scale: quantity("acceleration").scale };
  return { unit: unit === "-" ? "" : unit || "", scale: 1 };
}

function checkNumber(value, unit) {
  const u = shownUnit(unit);
  if (value === null || value === undefined) return el("td", { text: "–" });
  return el("td", { dataset: { value: String(value) }, text: `${fmt(value * u.scale)} ${u.unit}`.trim() });
}

function filterText(record, doc) {
  if (!record || !Array.isArray(record.cutoff_hz)) return "";
  const modes = (doc && doc.bridge_modes) || [];
  const cut = record.cutoff_hz.map((f, i) =>
    `${fmt(f)} Hz${record.cutoff_hz.length > 1 ? ` (bridge ${modes[i] ? modes[i].bridge : i})` : ""}`).join(", ");
  const kind = record.type === "butterworth_lowpass" ? "Butterworth low-pass" : String(record.type || "low-pass");
  return `Deck acceleration low-pass filtered before the check: ${kind}` +
    (record.order ? ` of order ${record.order}` : "") +
    (record.zero_phase ? ", zero phase (forward and backward, −6 dB at the cut-off)" : "") +
    `, cut-off f_c = ${cut}` + (record.cutoff_rule ? ` — ${record.cutoff_rule}.` : ".");
}

function summary(checks, fails) {
  return [
    fails ? `${fails} failing` : "none failing",
    Number.isFinite(checks.design_speed) ? `design speed v_d = ${speedText(checks.design_speed)}` : "",
    Number.isFinite(checks.max_speed) ? `checked up to 1.2 v_d = ${speedText(checks.max_speed)}` : "",
    Number.isFinite(checks.speeds_checked) ? `over ${checks.speeds_checked} speeds` : "",
  ].filter(Boolean).join(" · ");
}

function checkRow(it) {
  const value = checkNumber(it.value, it.unit);
  if (Number.isFinite(it.raw_value)) {
    const u = shownUnit(it.unit);
    value.append(el("span", { class: "quantity", text: `unfiltered ${fmt(it.raw_value * u.scale)} ${u.unit}` +
      (Number.isFinite(it.raw_speed) ? ` at ${speedText(it.raw_speed)}` : "") }));
  }
  const where = [it.monitor, it.train].filter((w) => w !== null && w !== undefined && w !== "").join(" / ");
  const status = String(it.status || (it.passed === true ? "pass" : it.passed === false ? "fail" : "reported"));
  return el("tr", { dataset: { check: String(it.id), status } },
    el("td", { class: "text" }, CHECK_NAMES[it.id] || String(it.id),
      el("span", { class: "quantity", text: it.quantity || "" })),
    el("td", { class: "text", text: it.clause || "" }),
    checkNumber(it.limit, it.unit),
    value,
    el("td", { class: "speed", text: fmt(it.speed) }),
    el("td", { class: "kmh", text: Number.isFinite(it.speed) ? fmt(kmh(it.speed)) : "–" }),
    el("td", { class: "text where" }, where || "–",
      it.reason ? el("span", { class: "quantity", text: it.reason }) : null),
    el("td", { class: "text" },
      el("span", { class: `badge ${status}`, text: CHECK_BADGES[status] || status.replace(/_/g, " ") })));
}

export function renderChecks(doc) {
  const checks = doc && doc.checks;
  const items = checks && Array.isArray(checks.items) ? checks.items : [];
  $("checks").hidden = !items.length;
  $("checks-table").replaceChildren();
  $("checks-notes").replaceChildren();
  $("checks-filter").textContent = "";
  $("checks-summary").textContent = "";
  if (!items.length) return;
  $("checks-summary").textContent = summary(checks, items.filter((it) => it.status === "fail").length);
  const th = (text, left = false) => el("th", { class: left ? "text" : undefined, text });
  $("checks-table").append(el("tr", {}, th("check", true), th("clause", true), th("limit"), th("value"),
    th("at v [m/s]"), th("[km/h]"), th("governing monitor / train", true), th("result", true)),
  ...items.map(checkRow));
  const acc = items.find((it) => it.id === "deck_acceleration");
  $("checks-filter").textContent = filterText((acc && acc.filter) || doc.acceleration_filter, doc);
  $("checks-notes").replaceChildren(...(checks.notes || []).map((n) => el("li", { text: String(n) })));
}
