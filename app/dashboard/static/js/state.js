/* What the page knows: the jobs and their documents, the case being edited, what is selected. */

export const ACTIVE = new Set(["queued", "running"]);
export const JOBS_PAGE = 20;
export const MAX_JOBS = 100;  // the API's largest page

export const state = {
  accessControl: false,     // the API asks for a bearer token (GET /health)
  examples: [],
  case: null,               // the case being edited
  jobs: new Map(),          // id -> job (GET /v1/jobs)
  order: [],                // job ids, newest first
  jobsLimit: JOBS_PAGE,
  jobsCount: 0,
  cases: new Map(),         // case id -> case document (GET /v1/cases/{id})
  casePending: new Map(),   // case id -> promise
  docs: new Map(),          // job id -> {value: results document, done, status}
  figures: new Map(),       // job id -> {value: its plots (GET /v1/jobs/{id}/plots), done, status}
  selected: null,           // job id of the results view
  compare: [],              // job ids overlaid in the compare view
  view: "results",
  history: null,            // last time history document
};
