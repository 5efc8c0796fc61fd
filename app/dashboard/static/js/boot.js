/* The page's first script: a classic one (not a module), so that it runs even when the modules cannot.
 *
 * The page opens with "Starting the dashboard…" in #boot.  When main.js has started it says so
 * (``ttbiBoot.started()``) and the notice goes; when a module does not load (a missing file, a syntax
 * error, an import that is not there) or the start fails (``ttbiBoot.failed(err)``), #boot says what
 * failed instead: never a silent blank page.
 */
"use strict";

(() => {
  const problems = [];
  let started = false;

  /** The page's files the browser could not get (HTTP 4xx/5xx), by name. */
  function failedFiles() {
    return performance.getEntriesByType("resource")
      .filter((e) => e.responseStatus >= 400 && /\/static\//.test(e.name))
      .map((e) => `${new URL(e.name).pathname} (HTTP ${e.responseStatus})`);
  }

  function show() {
    const box = document.getElementById("boot");
    if (!box) return;
    const files = failedFiles();
    box.classList.add("failed");
    box.replaceChildren();
    const head = document.createElement("strong");
    head.textContent = "The dashboard did not start.";
    const list = document.createElement("ul");
    for (const text of [...problems, ...files.map((f) => `not loaded: ${f}`)]) {
      const item = document.createElement("li");
      item.textContent = text;
      list.append(item);
    }
    const hint = document.createElement("p");
    hint.textContent = "Reload the page; if this stays, the service's installation is incomplete (its log says more).";
    box.append(head, list, hint);
    box.hidden = false;
  }

  function fail(text) {
    if (started) return;
    problems.push(text);
    if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", show, { once: true });
    else show();
  }

  // a <script> that does not load (for a module: it or a module it imports), and errors thrown while
  // the modules load and run (a syntax error, a missing export), before the start is done
  window.addEventListener("error", (event) => {
    const target = event.target;
    if (target instanceof HTMLScriptElement) {
      fail(`${new URL(target.src).pathname} (or a module it imports) did not load`);
    } else if (event instanceof ErrorEvent) {
      const where = event.filename ? ` (${new URL(event.filename).pathname}:${event.lineno})` : "";
      fail(`${event.message}${where}`);
    }
  }, true);

  window.ttbiBoot = {
    started() {
      started = true;
      const box = document.getElementById("boot");
      if (box) box.hidden = true;
    },
    failed(err) { fail(`the start failed: ${err && err.message ? err.message : err}`); },
  };
})();
