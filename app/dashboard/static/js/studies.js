/* The Studies view: parametric studies (POST /v1/studies), one job per variant, and the overlay of
 * the variants (one line each) for the figures the server's comparison names. */

import { $, el, saveBlob, setOptions, toast } from "./dom.js";
import { api, apiErrors } from "./api.js";
import { selectJob } from "./actions.js";
import { quantity, statAxis, statText } from "./config.js";
import { plural, shortId } from "./format.js";
import { COLORS, OVERLAY_LEGEND, SPEED_HOVER, line, purge, scaled, speedPlot } from "./plots.js";
import { activeDelay, kick } from "./poll.js";
import { ACTIVE } from "./state.js";
import { showView } from "./views.js";

export const study = { examples: [], id: null, data: null, comparison: null, timer: null };

async function loadStudies() {
  try {
    const examples = await api("GET", "/v1/studies/examples");
    study.examples = examples.data;
    $("study-example").replaceChildren(el("option", { value: "", text: "— choose a shipped study —" }),
      ...examples.data.map((e) => el("option", { value: e.id, text: e.name })));
    await refreshStudyList();
  } catch (err) {
    toast(`Studies: ${err.message}`, true);
  }
}

async function refreshStudyList() {
  const list = await api("GET", "/v1/studies?limit=50");
  const pick = $("study-pick");
  pick.replaceChildren(el("option", { value: "", text: list.count ? "— pick one —" : "none yet" }),
    ...list.data.map((s) => el("option", { value: s.id, text: `${s.name} (${shortId(s.id)}, ${s.status})` })));
  pick.value = list.data.some((s) => s.id === study.id) ? study.id : "";
}

function onStudyExample() {
  const example = study.examples.find((e) => e.id === $("study-example").value);
  $("study-description").textContent = example ? example.description || "" : "";
  $("study-json").value = example ? JSON.stringify(example.study, null, 2) : "";
  $("study-submit").disabled = !example;
}

function showStudyErrors(title, errors = []) {
  $("study-errors").replaceChildren(el("strong", { text: title }),
    el("ul", {}, ...errors.map((e) => el("li", {}, el("code", { text: e.path }), " ", e.msg))));
  $("study-errors").hidden = false;
}

async function submitStudy() {
  let body;
  try {
    body = JSON.parse($("study-json").value);
  } catch (err) {
    showStudyErrors(`The study JSON does not parse: ${err.message}`);
    return;
  }
  $("study-submit").disabled = true;
  $("study-errors").hidden = true;
  try {
    const created = await api("POST", "/v1/studies", { body });
    toast(`Study ${shortId(created.id)} queued: ${created.variants.length} jobs`);
    openStudy(created.id, created);
    await refreshStudyList();
    kick();
  } catch (err) {
    const errors = apiErrors(err);
    const head = errors.length ? `The API refused the study: ${plural(errors.length, "problem")}` : err.message;
    showStudyErrors(head, errors);
  } finally {
    $("study-submit").disabled = !$("study-json").value.trim();
  }
}

function openStudy(id, data = null) {
  if (study.id !== id) {
    study.comparison = null;
    purge($("study-plot"));
  }
  study.id = id;
  study.data = data;
  $("study-pick").value = id || "";
  if (data) renderStudy();
  refreshStudy().catch((err) => toast(err.message, true));
}

function variantRow(v, i) {
  return el("li", { class: "job", dataset: { jobId: v.job.id } },
    el("span", { class: "swatch", title: v.label, text: "■", dataset: { color: String(i % COLORS.length) } }),
    el("button", { type: "button", class: "link", title: "show this variant's results", text: v.label,
                   onclick: () => { selectJob(v.job.id); showView("results"); } }),
    el("span", { class: `status ${v.job.status}`, text: v.job.status }),
    el("span", { class: "note", text: `${v.job.progress.done} / ${v.job.progress.total} · job ${shortId(v.job.id)}` }),
    v.job.error ? el("span", { class: "field-error", text: v.job.error }) : null);
}

function renderStudy() {
  const s = study.data;
  $("study").hidden = !s;
  if (!s) return;
  $("s-name").textContent = s.name;
  $("s-status").textContent = s.status;
  $("s-status").className = `status ${s.status}`;
  $("s-progress").value = s.progress.total ? s.progress.done / s.progress.total : 0;
  const { done, total } = s.progress;
  $("s-progress-text").textContent = `${done} / ${total} speeds over ${s.variants.length} variants`;
  $("study-variants").replaceChildren(...s.variants.map(variantRow));
}

async function refreshStudy() {
  clearTimeout(study.timer);
  if (!study.id) { $("study").hidden = true; return; }
  const id = study.id;
  const data = await api("GET", `/v1/studies/${encodeURIComponent(id)}`);
  if (study.id !== id) return;
  study.data = data;
  renderStudy();
  if (data.progress.done > 0) {
    const partial = data.status === "succeeded" ? "" : "?partial=true";
    study.comparison = await api("GET", `/v1/studies/${encodeURIComponent(id)}/comparison${partial}`);
    drawStudy();
  } else {
    $("study-note").textContent = "Waiting for the first speeds…";
  }
  if (ACTIVE.has(data.status)) study.timer = setTimeout(() => refreshStudy().catch(() => {}), activeDelay());
  else await refreshStudyList();  // the list names each study's status
}

function drawStudy() {
  const c = study.comparison;
  if (!c) return;
  setOptions($("study-figure"), c.figures.map((f) => [f.name, `${f.monitor} · ${statText(f.quantity, f.stat)}`]));
  const figure = c.figures.find((f) => f.name === $("study-figure").value);
  const partial = c.status === "succeeded" ? "" : `Partial: ${c.status}, the lines grow as speeds arrive.`;
  $("study-note").textContent = figure ? partial : "No overlay yet: the variants have no common monitor.";
  if (!figure) return;
  const scale = figure.stat.startsWith("dmf") ? 1 : quantity(figure.quantity).scale;
  const traces = c.variants.map((v, i) => {
    const block = v.results.monitors[figure.monitor][figure.quantity];
    return line(v.label, v.results.speeds, scaled(block[figure.stat], scale), COLORS[i % COLORS.length], {
      hovertemplate: `${SPEED_HOVER}<br>%{y:.5~g}<extra>%{fullData.name}</extra>`,
    });
  });
  speedPlot($("study-plot"), traces, statAxis(figure.quantity, figure.stat),
            { uirevision: `study-${study.id}`, hovermode: "closest", legend: OVERLAY_LEGEND });
}

/** The overlay as PNG or SVG, drawn by the server in the units shown (GET /v1/studies/{id}/plots/{name}.png|svg). */
async function exportStudy(format) {
  const name = $("study-figure").value;
  if (!study.id || !name) return;
  const query = new URLSearchParams({ units: "display" });
  if (study.data && study.data.status !== "succeeded") query.set("partial", "true");
  try {
    const url = `/v1/studies/${encodeURIComponent(study.id)}/plots/${encodeURIComponent(name)}.${format}?${query}`;
    saveBlob(await api("GET", url, { as: "blob" }), `study-${shortId(study.id)}-${name}.${format}`);
  } catch (err) {
    toast(`Export failed: ${err.message}`, true);
  }
}

export function startStudies() {
  $("study-example").addEventListener("change", onStudyExample);
  $("study-json").addEventListener("input", () => { $("study-submit").disabled = !$("study-json").value.trim(); });
  $("study-submit").addEventListener("click", submitStudy);
  $("study-pick").addEventListener("change", () => openStudy($("study-pick").value || null));
  $("study-figure").addEventListener("change", drawStudy);
  $("study-png").addEventListener("click", () => exportStudy("png"));
  $("study-svg").addEventListener("click", () => exportStudy("svg"));
  return loadStudies();
}
