/* What a part of the page asks of the whole: select a job, tick one for comparison.  These compose
 * several views (the job list, results, time history, compare), so main.js wires them (``wire``) and
 * the views call them here, rather than import each other in a circle. */

const wired = {};

export function wire(actions) { Object.assign(wired, actions); }

function call(name, ...args) {
  if (!wired[name]) throw new Error(`the page's action ${name} is not wired (main.js)`);
  return wired[name](...args);
}

/** Show the job ``id`` in the results and time-history views. */
export function selectJob(id) { return call("selectJob", id); }

/** Overlay the job ``id`` in the compare view (``on``) or take it out. */
export function toggleCompare(id, on) { return call("toggleCompare", id, on); }
