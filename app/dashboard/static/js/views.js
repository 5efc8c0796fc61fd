/* The four views (Results, Compare jobs, Time history, Studies) behind their tabs. */

import { $ } from "./dom.js";
import { state } from "./state.js";
import { resizeAll } from "./plots.js";

export const VIEWS = ["results", "compare", "history", "studies"];

export function showView(view) {
  state.view = view;
  for (const name of VIEWS) {
    $(`view-${name}`).hidden = name !== view;
    $(`tab-${name}`).setAttribute("aria-selected", String(name === view));
  }
  resizeAll($(`view-${view}`));
}
