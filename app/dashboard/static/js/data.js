/* The jobs as the API has them: the job list, the cases, and each job's results document and plots
 * (fetched again while the job runs, or when it has changed). */

import { api } from "./api.js";
import { ACTIVE, state } from "./state.js";
import { shortId } from "./format.js";

export function caseName(job) {
  const doc = state.cases.get(job.case_id);
  return doc && doc.name ? doc.name : `case ${shortId(job.case_id)}`;
}

export async function ensureCase(caseId) {
  if (state.cases.has(caseId)) return state.cases.get(caseId);
  if (!state.casePending.has(caseId)) {
    state.casePending.set(caseId, api("GET", `/v1/cases/${encodeURIComponent(caseId)}`)
      .then((row) => { state.cases.set(caseId, row.case); return row.case; })
      .finally(() => state.casePending.delete(caseId)));
  }
  return state.casePending.get(caseId);
}

export function upsertJob(job, front = false) {
  state.jobs.set(job.id, job);
  if (!state.order.includes(job.id)) {
    if (front) state.order.unshift(job.id); else state.order.push(job.id);
  }
}

/** The newest jobs (``state.jobsLimit`` of them) and their cases. */
export async function refreshJobs() {
  const page = await api("GET", `/v1/jobs?limit=${state.jobsLimit}&offset=0`);
  state.jobsCount = page.count;
  state.order = page.data.map((j) => j.id);
  for (const job of page.data) state.jobs.set(job.id, job);
  for (const extra of [state.selected, ...state.compare]) {  // keep what is shown, even if off the page
    if (extra && state.jobs.has(extra) && !state.order.includes(extra)) state.order.push(extra);
  }
  const missing = [...new Set(page.data.map((j) => j.case_id))].filter((id) => !state.cases.has(id));
  await Promise.all(missing.map((id) => ensureCase(id).catch(() => null)));
}

export function progressText(job) {
  const { done, total } = job.progress;
  const pct = total ? Math.floor((100 * done) / total) : 0;
  return `${done} / ${total} speeds (${pct} %)`;
}

/** ``?partial=true`` unless the job has succeeded (its results are final only then). */
export function partialQuery(job) { return job.status === "succeeded" ? "" : "?partial=true"; }

/** What ``/v1/jobs/{id}/<what>`` answers, from ``cache`` while the job's status and progress are the same. */
async function jobResource(cache, id, what) {
  const job = state.jobs.get(id);
  if (!job) return null;
  const cached = cache.get(id);
  if (cached && cached.status === job.status && cached.done === job.progress.done) return cached.value;
  if (job.progress.done === 0 && ACTIVE.has(job.status)) return cached ? cached.value : null;
  try {
    const value = await api("GET", `/v1/jobs/${encodeURIComponent(id)}/${what}${partialQuery(job)}`);
    cache.set(id, { value, done: job.progress.done, status: job.status });
    return value;
  } catch (err) {
    if (err.status === 409 || err.status === 404) return cached ? cached.value : null;
    throw err;
  }
}

/** The job's results document (null before its first speed). */
export function documentOf(id) { return jobResource(state.docs, id, "results"); }

/** The job's plots as the API draws them: [{name, monitor, quantity, kind, png, svg}] (null before its first speed). */
export async function figuresOf(id) {
  const list = await jobResource(state.figures, id, "plots");
  return list ? list.data : null;
}
