/* The REST API, with fetch: the bearer token (asked for once, kept for this tab) and the errors. */

import { $ } from "./dom.js";
import { state } from "./state.js";

export const TOKEN_KEY = "ttbi.token";

export class ApiError extends Error {
  constructor(status, body, message) {
    super(message);
    this.status = status;
    this.body = body;
  }
}

function errorMessage(status, body) {
  if (body && typeof body.detail === "string") return body.detail;
  return `HTTP ${status}`;
}

let tokenPromise = null;

/** Ask for the access token (once, whatever the number of requests waiting for it). */
export function askToken(message) {
  if (!tokenPromise) {
    tokenPromise = new Promise((resolve) => {
      const dialog = $("token-dialog");
      $("token-error").hidden = !message;
      $("token-error").textContent = message || "";
      $("token-input").value = "";
      const done = (event) => {
        event.preventDefault();
        const value = $("token-input").value.trim();
        if (!value) return;
        sessionStorage.setItem(TOKEN_KEY, value);
        $("token-form").removeEventListener("submit", done);
        dialog.close();
        tokenPromise = null;
        resolve(value);
      };
      $("token-form").addEventListener("submit", done);
      dialog.addEventListener("cancel", (event) => event.preventDefault(), { once: true });
      if (!dialog.open) dialog.showModal();
      $("token-input").focus();
    });
  }
  return tokenPromise;
}

/** fetch with the bearer token; JSON in and out unless ``as`` says otherwise (blob, text, response). */
export async function api(method, url, { body, as = "json", headers = {} } = {}) {
  for (let attempt = 0; attempt < 4; attempt++) {
    const h = { Accept: as === "json" ? "application/json" : "*/*", ...headers };
    const token = sessionStorage.getItem(TOKEN_KEY);
    if (token) h.Authorization = `Bearer ${token}`;
    if (body !== undefined) h["Content-Type"] = "application/json";
    const response = await fetch(url, {
      method, headers: h, body: body === undefined ? undefined : JSON.stringify(body),
      cache: "no-store", credentials: "same-origin",
    });
    if (response.status === 401) {
      state.accessControl = true;
      $("token-button").hidden = false;
      if (token) sessionStorage.removeItem(TOKEN_KEY);
      await askToken(token ? "That token was not accepted." : "");
      continue;
    }
    if (!response.ok) {
      let data = null;
      try { data = await response.json(); } catch (_) { /* not JSON */ }
      throw new ApiError(response.status, data, errorMessage(response.status, data));
    }
    if (as === "blob") return response.blob();
    if (as === "text") return response.text();
    return response.status === 204 ? null : response.json();
  }
  throw new ApiError(401, null, "No accepted access token");
}

/** The problems of a 422 answer as the API gives them ({loc, path, msg}), or none. */
export function apiErrors(err) {
  return (err && err.status === 422 && err.body && Array.isArray(err.body.errors)) ? err.body.errors : [];
}
