/* plotly.js (served by the app, loaded before the modules as the global ``Plotly``) as the page uses it.
 *
 * Every plot against speed has the speed in m/s along the bottom and in km/h along the top
 * (:func:`speedPlot`); its hover gives both.  Nothing leaves this machine: no "share chart" upload to
 * Plotly's cloud, no link to it.  PNG and SVG come from the API's plot routes, drawn in the units shown
 * here (``?units=display``), not from plotly's own export (which would need images from data: URLs).
 */

import { KMH_PER_MS, fmt, kmh } from "./format.js";

export const COLORS = ["#1f5fa8", "#c2410c", "#15803d", "#7e22ce", "#b91c1c", "#0e7490", "#a16207", "#4d7c0f",
                       "#be185d", "#334155"];
const FONT = { family: 'system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif', size: 12,
               color: "#1d2530" };
const AXIS_LINE = "#8a94a3";
const PLOT_CONFIG = {
  responsive: true, displaylogo: false, scrollZoom: false, showSendToCloud: false, showEditInChartStudio: false,
  showLink: false, plotlyServerURL: "",
  modeBarButtonsToRemove: ["toImage", "sendChartToCloud", "select2d", "lasso2d", "autoScale2d"],
};
const SPEED_AXIS = "train speed v [m/s]";
const KMH_AXIS = "train speed v [km/h]";
export const SPEED_HOVER = "v = %{x:.4~g} m/s (%{customdata:.0f} km/h)";
/** The legend of an overlay (one line per job or variant): a column at the top. */
export const OVERLAY_LEGEND = { orientation: "v", x: 0, y: 1, yref: "container", yanchor: "top", font: { size: 12 } };

export function hasPlotly() { return Boolean(window.Plotly); }

/** Text for plotly, which reads a few HTML-like tags in labels: escape them so that a name stays a name. */
export function plain(text) {
  return String(text).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

export function hasNumbers(list) { return Array.isArray(list) && list.some((v) => v !== null && v !== undefined); }
export function scaled(list, k) { return (list || []).map((v) => (v === null || v === undefined ? null : v * k)); }

/** A line against speed; ``customdata`` is the speed in km/h, for the hover. */
export function line(name, x, y, color, extra = {}) {
  return {
    type: "scatter", mode: "lines+markers", name: plain(name), x, y, customdata: x.map(kmh),
    line: { color, width: 2 }, marker: { color, size: 5 }, connectgaps: false, ...extra,
  };
}

export function baseLayout(xTitle, yTitle, extra = {}) {
  const axis = { zeroline: false, automargin: true, showline: true, linecolor: AXIS_LINE, ticks: "outside" };
  return {
    font: FONT, margin: { l: 70, r: 14, t: 30, b: 46 }, hovermode: "x",
    xaxis: { ...axis, title: { text: xTitle } },
    yaxis: { ...axis, title: { text: yTitle }, exponentformat: "power" },
    legend: { orientation: "h", x: 0, xanchor: "left", y: 1.0, yanchor: "bottom", font: { size: 11 } },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff", ...extra,
  };
}

/** Round km/h values over [lo, hi] m/s, placed at their speed in m/s (about six of them). */
function kmhTicks(lo, hi) {
  const a = kmh(lo), b = kmh(hi);
  const rough = Math.max(b - a, 1e-9) / 6;
  const power = 10 ** Math.floor(Math.log10(rough));
  const step = [1, 2, 5, 10].map((k) => k * power).find((s) => s >= rough);
  const values = [];
  for (let k = Math.ceil(a / step) * step; k <= b + step * 1e-9; k += step) values.push(Number(k.toPrecision(12)));
  return { tickvals: values.map((k) => k / KMH_PER_MS), ticktext: values.map((k) => fmt(k, 6)) };
}

/** The speeds [lo, hi] of ``traces`` with a margin of 3 % (at least 0.5 m/s) on each side. */
export function paddedRange(lo, hi) {
  const pad = Math.max((hi - lo) * 0.03, 0.5);
  return [lo - pad, hi + pad];
}

function rangeOf(traces) {
  const xs = traces.flatMap((t) => t.x).filter(Number.isFinite);
  return xs.length ? paddedRange(Math.min(...xs), Math.max(...xs)) : [0, 1];
}

/** A plot against speed: m/s along the bottom, km/h along the top (an axis that follows the bottom one:
 * ``matches``; plotly draws an axis only with a trace on it, so an empty one carries it, the last). */
export function speedPlot(node, traces, yTitle, { range, ...extra } = {}) {
  const [lo, hi] = range || rangeOf(traces);
  const layout = baseLayout(SPEED_AXIS, yTitle, {
    margin: { l: 70, r: 14, t: 34, b: 46 },
    legend: { orientation: "h", x: 0, xanchor: "left", y: 1, yref: "container", yanchor: "top", font: { size: 11 } },
    ...extra,
  });
  layout.xaxis.range = [lo, hi];
  layout.xaxis2 = {
    matches: "x", overlaying: "x", side: "top", showline: true, linecolor: AXIS_LINE, ticks: "outside",
    showgrid: false, zeroline: false, automargin: true, title: { text: KMH_AXIS, font: { size: 11 }, standoff: 4 },
    ...kmhTicks(lo, hi),
  };
  const carrier = { type: "scatter", mode: "markers", x: [lo], y: [null], xaxis: "x2", showlegend: false,
                    hoverinfo: "skip", name: "km/h" };
  return draw(node, [...traces, carrier], layout);
}

/** Draw (or redraw in place) ``traces`` on ``node``; nothing without plotly.js. */
export function draw(node, traces, layout) {
  return hasPlotly() ? window.Plotly.react(node, traces, layout, PLOT_CONFIG) : Promise.resolve();
}

export function purge(node) { if (hasPlotly()) window.Plotly.purge(node); }

export function resizeAll(root) {
  if (!hasPlotly()) return;
  for (const plot of root.querySelectorAll(".js-plotly-plot")) window.Plotly.Plots.resize(plot);
}
