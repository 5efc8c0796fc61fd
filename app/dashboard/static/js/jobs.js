/* The job list (GET /v1/jobs, newest first): status, live progress, *compare* and *Cancel*
 * (DELETE /v1/jobs/{id}).  Rows are updated in place, so clicks and focus survive polling. */

import { $, el, toast } from "./dom.js";
import { api } from "./api.js";
import { selectJob, toggleCompare } from "./actions.js";
import { caseName, progressText, upsertJob } from "./data.js";
import { shortId, when } from "./format.js";
import { kick } from "./poll.js";
import { ACTIVE, JOBS_PAGE, MAX_JOBS, state } from "./state.js";
import { showView } from "./views.js";

const jobRows = new Map();  // job id -> the elements of its row

function jobRow(id) {
  const row = {
    title: el("div", { class: "job-title" }),
    sub: el("div", { class: "job-sub" }),
    status: el("span", { class: "status" }),
    progress: el("progress", { max: 1, value: 0, "aria-label": "progress" }),
    text: el("span", { class: "job-progress" }),
    box: el("input", { type: "checkbox", "aria-label": "compare this job",
                       onchange: (e) => toggleCompare(id, e.target.checked) }),
    cancel: el("button", { type: "button", class: "small danger", text: "Cancel",
                           onclick: (e) => { e.stopPropagation(); cancelJob(id); } }),
  };
  row.li = el("li", {
    class: "job", tabindex: "0", dataset: { jobId: id },
    onclick: () => { selectJob(id); showView(state.view === "compare" ? "results" : state.view); },
    onkeydown: (e) => { if (e.key === "Enter" && e.target === row.li) selectJob(id); },
  },
  el("div", { class: "job-name" }, row.title, row.sub), row.status, row.progress, row.text,
  el("label", { class: "check", onclick: (e) => e.stopPropagation() }, row.box, "compare"),
  el("span", {}, row.cancel));
  return row;
}

function updateJobRow(row, job) {
  const name = caseName(job);
  row.li.classList.toggle("selected", job.id === state.selected);
  row.li.dataset.status = job.status;
  row.title.textContent = name;
  row.title.title = name;
  row.sub.textContent = `${when(job.created_at)} · job ${shortId(job.id)} · ${(job.speeds || []).length} speeds`;
  row.status.textContent = job.status;
  row.status.className = `status ${job.status}`;
  row.progress.max = Math.max(job.progress.total, 1);
  row.progress.value = job.progress.done;
  row.text.textContent = progressText(job);
  row.box.checked = state.compare.includes(job.id);
  row.cancel.hidden = !ACTIVE.has(job.status);
}

export function renderJobs() {
  const list = $("jobs");
  const ids = state.order.filter((id) => state.jobs.has(id));
  for (const [id, row] of jobRows) {
    if (!ids.includes(id)) { row.li.remove(); jobRows.delete(id); }
  }
  ids.forEach((id, i) => {
    let row = jobRows.get(id);
    if (!row) { row = jobRow(id); jobRows.set(id, row); }
    updateJobRow(row, state.jobs.get(id));
    if (list.children[i] !== row.li) list.insertBefore(row.li, list.children[i] || null);
  });
  $("jobs-empty").hidden = ids.length > 0;
  $("jobs-more").hidden = state.jobsCount <= state.jobsLimit || state.jobsLimit >= MAX_JOBS;
}

async function cancelJob(id) {
  try {
    const job = await api("DELETE", `/v1/jobs/${encodeURIComponent(id)}`);
    upsertJob(job);
    toast(`Job ${shortId(id)} cancelled.`);
  } catch (err) {
    toast(`Could not cancel: ${err.message}`, true);
  }
  kick();
}

export function startJobList() {
  $("jobs-more").addEventListener("click", () => {
    state.jobsLimit = Math.min(state.jobsLimit + JOBS_PAGE, MAX_JOBS);
    kick();
  });
}
