/* Run the speed sweep: the case JSON posted to POST /v1/jobs (with an Idempotency-Key, so a double
 * click makes one job); a 422 answer is shown at the fields its errors point into. */

import { $ } from "./dom.js";
import { api, apiErrors } from "./api.js";
import { clearErrors, flushJson, parseObject, showErrors, showJsonError } from "./caseform.js";
import { upsertJob } from "./data.js";
import { shortId } from "./format.js";
import { state } from "./state.js";

/** ``onQueued(job)`` is told of the job the API accepted. */
export function startSubmit(onQueued) {
  $("case-form").addEventListener("submit", (event) => {
    event.preventDefault();
    submit(onQueued);
  });
}

async function submit(onQueued) {
  flushJson();
  let submitted;
  try {
    submitted = parseObject($("case-json").value);
    state.case = parseObject($("case-json").value);  // the form edits this one; ``submitted`` stays as sent
  } catch (err) {
    showJsonError(`Not valid JSON: ${err.message}`);
    return;
  }
  const button = $("submit");
  button.disabled = true;
  $("submit-note").textContent = "Submitting…";
  try {
    const key = (crypto.randomUUID && crypto.randomUUID()) || String(Date.now()) + Math.random();
    const job = await api("POST", "/v1/jobs", { body: { case: submitted }, headers: { "Idempotency-Key": key } });
    clearErrors();
    $("submit-note").textContent = `Job ${shortId(job.id)} queued.`;
    state.cases.set(job.case_id, submitted);  // the form may have changed while the request was out
    upsertJob(job, true);
    onQueued(job);
  } catch (err) {
    $("submit-note").textContent = "";
    const errors = apiErrors(err);
    if (errors.length) showErrors(errors);
    else showErrors([{ path: "$", msg: err.message }], `The job was not accepted (HTTP ${err.status || "error"})`);
  } finally {
    button.disabled = false;
  }
}
