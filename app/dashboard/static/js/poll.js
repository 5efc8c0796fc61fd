/* Polling the API: every second while a job is queued or running, every 5 s otherwise, every 15 s in a
 * background tab; ``kick()`` asks again now (after a submit, a cancel, a new token). */

import { $ } from "./dom.js";
import { ApiError } from "./api.js";
import { ACTIVE, state } from "./state.js";

const POLL_ACTIVE_MS = 1000;
const POLL_IDLE_MS = 5000;
const POLL_HIDDEN_MS = 15000;

let steps = [];
let timer = null, polling = false, again = false;

/** Poll by running ``list`` (async functions) in turn, now and from then on. */
export function startPolling(list) {
  steps = list;
  document.addEventListener("visibilitychange", () => { if (!document.hidden) kick(); });
  poll();
}

async function poll() {
  if (polling) { again = true; return; }
  polling = true;
  clearTimeout(timer);
  try {
    for (const step of steps) await step();
    setConn("");
  } catch (err) {
    if (err instanceof ApiError) setConn(err.message, true);
    else setConn(`The service does not answer (${err.message})`, true);
  } finally {
    polling = false;
    const busy = [...state.jobs.values()].some((j) => ACTIVE.has(j.status));
    timer = setTimeout(poll, document.hidden ? POLL_HIDDEN_MS : again || busy ? POLL_ACTIVE_MS : POLL_IDLE_MS);
    again = false;
  }
}

export function kick() { clearTimeout(timer); timer = setTimeout(poll, 50); }

/** The next poll's delay for a view that follows something running (a study). */
export function activeDelay() { return document.hidden ? POLL_HIDDEN_MS : POLL_ACTIVE_MS; }

function setConn(message, bad = false) {
  $("conn").textContent = message || (state.accessControl ? "connected (token)" : "connected");
  $("conn").classList.toggle("bad", bad);
}
