/* The engineering dashboard of the train–track–bridge service: the page's entry module.
 *
 * It talks to the REST API with fetch and draws with plotly.js (served by the app: nothing comes from
 * elsewhere).  No inline script or style anywhere (the page's Content-Security-Policy allows only its
 * own origin).  The modules, from the bottom up:
 *
 *   format.js, dom.js            numbers, speeds (m/s with km/h), elements, text only
 *   state.js, api.js, config.js  what the page knows; the API with its token; what the server defines
 *   poll.js, views.js, data.js   polling, the tabs, the jobs and their documents and plots
 *   plots.js                     plotly.js: layouts, the km/h axis of every plot against speed
 *   caseform.js, submit.js       the case (form and JSON), its validation errors, POST /v1/jobs
 *   jobs.js, results.js, checks.js, compare.js, history.js, studies.js   the views
 *   actions.js, main.js          selecting and comparing jobs across views; the start
 *
 * Units: the API works in SI; the page shows what GET /dashboard/config.json says (mm, kN·m, kN,
 * m/s²), speeds in m/s with km/h beside them, and downloads plots drawn in those units.
 */

import { $, toast } from "./dom.js";
import { TOKEN_KEY, askToken } from "./api.js";
import { wire } from "./actions.js";
import { loadConfig } from "./config.js";
import { loadExamples, startCaseForm } from "./caseform.js";
import { refreshCompare, startCompare } from "./compare.js";
import { refreshJobs } from "./data.js";
import { renderHistoryHead, resetHistory, startHistory } from "./history.js";
import { renderJobs, startJobList } from "./jobs.js";
import { hasPlotly } from "./plots.js";
import { kick, startPolling } from "./poll.js";
import { refreshSelected, resetResults, startResults } from "./results.js";
import { state } from "./state.js";
import { startStudies, study } from "./studies.js";
import { startSubmit } from "./submit.js";
import { VIEWS, showView } from "./views.js";

function selectJob(id) {
  if (state.selected !== id) {
    state.selected = id;
    resetResults();
    resetHistory();
  }
  renderJobs();
  refreshSelection().catch((err) => toast(err.message, true));
}

async function refreshSelection() {
  await refreshSelected();
  const job = state.selected && state.jobs.get(state.selected);
  if (job) renderHistoryHead(job);
}

function toggleCompare(id, on) {
  state.compare = state.compare.filter((j) => j !== id);
  if (on) state.compare.push(id);
  renderJobs();
  if (on) showView("compare");
  refreshCompare().catch((err) => toast(err.message, true));
}

async function askTokenIfNeeded() {
  try {
    const health = await fetch("/health", { cache: "no-store" }).then((r) => r.json());
    state.accessControl = !!health.access_control;
    $("token-button").hidden = !state.accessControl;
    if (state.accessControl && !sessionStorage.getItem(TOKEN_KEY)) await askToken("");
  } catch (_) { /* the API says so itself below */ }
}

async function start() {
  wire({ selectJob, toggleCompare });
  if (!hasPlotly()) toast("plotly.js did not load: plots are not available.", true);
  for (const view of VIEWS) $(`tab-${view}`).addEventListener("click", () => showView(view));
  $("token-button").addEventListener("click", () => { sessionStorage.removeItem(TOKEN_KEY); askToken("").then(kick); });
  startSubmit((job) => { selectJob(job.id); showView("results"); kick(); });
  startJobList();
  startResults(() => showView("results"));
  startCompare();
  startHistory();
  await loadConfig();
  startCaseForm();
  await askTokenIfNeeded();
  await loadExamples();
  await startStudies();
  startPolling([async () => { await refreshJobs(); renderJobs(); }, refreshSelection, refreshCompare]);
}

window.ttbiDashboard = { state, study };  // for the browser tests and the curious
start().then(() => window.ttbiBoot.started(), (err) => window.ttbiBoot.failed(err));
