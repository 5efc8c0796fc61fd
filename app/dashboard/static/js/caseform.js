/* The case being edited: the form of its main parameters, its JSON (kept in step both ways), the
 * shipped examples, an uploaded file, a train of axles from a CSV file (read by the server:
 * POST /v1/trains/axles), and the API's validation errors shown at their fields.
 *
 * Every field knows its place in the case as a list of keys (``["bridges", 0, "spans"]``); an error of
 * the API (``{loc, path, msg}``) goes to the field whose keys begin its ``loc``, and is listed with the
 * ``path`` the API wrote. */

import { $, el } from "./dom.js";
import { api } from "./api.js";
import { config } from "./config.js";
import { fmt, kmh, plural } from "./format.js";
import { state } from "./state.js";

const NUMBER = "number", INT = "int", TEXT = "text", LIST = "list", SELECT = "select";
/** The case schema's vehicle models (``vehicle.model``) as options, from the server. */
const vehicleModels = () => config.vehicle_models.map((m) => [m.name, m.label]);

function formGroups(caseDoc) {
  const bridges = Array.isArray(caseDoc && caseDoc.bridges) && caseDoc.bridges.length ? caseDoc.bridges : [{}];
  return [
    { legend: "Case", cols: 1, fields: [{ path: ["name"], label: "Name", type: TEXT }] },
    trainGroup(caseDoc),
    ...bridges.map((_, i) => ({
      legend: bridges.length > 1 ? `Bridge ${i + 1} of ${bridges.length}` : "Bridge", cols: 2, bridge: i,
      fields: [
        { path: ["bridges", i, "spans"], label: "Spans (comma-separated)", unit: "m", type: LIST, wide: true },
        { path: ["bridges", i, "E"], label: "E", unit: "Pa", type: NUMBER, title: "Young's modulus of the deck" },
        { path: ["bridges", i, "I"], label: "I", unit: "m⁴", type: NUMBER, title: "second moment of area of the deck" },
        { path: ["bridges", i, "mass_per_length"], label: "mass", unit: "kg/m", type: NUMBER,
          title: "deck mass per length" },
        { path: ["bridges", i, "damping_ratio"], label: "damping ratio ζ", unit: "–", type: NUMBER,
          title: "Rayleigh damping ratio of the bare bridge (eq. 20)" },
      ],
    })),
    {
      legend: "Mesh and analysis", cols: 3, fields: [
        { path: ["analysis", "speeds", "start"], label: "speeds from", unit: "m/s", type: NUMBER, speed: true },
        { path: ["analysis", "speeds", "stop"], label: "to", unit: "m/s", type: NUMBER, speed: true,
          title: "last speed, included" },
        { path: ["analysis", "speeds", "step"], label: "step", unit: "m/s", type: NUMBER, speed: true },
        { path: ["analysis", "time_steps"], label: "time steps", unit: "–", type: INT,
          title: "equal time steps over the passage of the train (the paper: 2000)" },
        { path: ["mesh", "element_length"], label: "element length", unit: "m", type: NUMBER,
          title: "length of every rail and bridge element; it must divide every span" },
        { path: ["analysis", "convergence_check"], label: "convergence check", type: SELECT, optional: true,
          bool: true, options: [["", "no"], ["true", "yes: Δt/2 and l/2 at the governing speeds"]],
          title: "solve the speeds of the reported peaks again with half the time step and with half the element " +
                 "length, and report the change of each peak against its tolerance" },
      ],
    },
  ];
}

/** Where the case's one train is: ``train`` as a case is given, ``trains[0]`` as the API gives it back
 * (after parsing the trains are a list); null for several trains (an envelope over them). */
export function trainPath(caseDoc) {
  const trains = caseDoc && !caseDoc.train && caseDoc.trains;
  if (!Array.isArray(trains)) return ["train"];
  return trains.length === 1 ? ["trains", 0] : null;
}

/** A case's train is n copies of its vehicle ({n_vehicles, Ld}), a named load model ({library}) or a
 * consist ({vehicles: [...]}); the form edits the first two, a consist (and a list of several trains)
 * is edited in the JSON. */
export function trainForm(caseDoc) {
  const path = trainPath(caseDoc);
  if (!path) return "several";
  const train = getPath(caseDoc, path);
  if (train && typeof train === "object" && "library" in train) return "library";
  if (train && typeof train === "object" && "vehicles" in train) return "consist";
  if (train && typeof train === "object" && "axles" in train) return "axles";
  return "uniform";
}

/** The case's one train (null for several). */
export function theTrain(caseDoc) {
  const path = trainPath(caseDoc);
  return path ? getPath(caseDoc, path) : null;
}

function trainGroup(caseDoc) {
  return { ...oneTrainGroup(caseDoc), axlesCsv: trainForm(caseDoc) !== "several" };
}

function oneTrainGroup(caseDoc) {
  const form = trainForm(caseDoc);
  const at = trainPath(caseDoc);
  if (form === "several") {
    const note = `${caseDoc.trains.length} trains, one after the other over the same bridges (an envelope): `
               + "edit them in the case JSON.";
    return { legend: "Trains", cols: 1, note, fields: [] };
  }
  if (form === "library") {
    return {
      legend: "Train (a load model)", cols: 2, fields: [
        { path: [...at, "library"], label: "Load model", type: SELECT, wide: true,
          options: config.trains.map((t) => [t.name, t.label]) },
        { path: [...at, "model"], label: "Vehicle model", type: SELECT, optional: true,
          options: [["", "(default)"], ...vehicleModels()] },
        { path: [...at, "n_vehicles"], label: "Vehicles", unit: "–", type: INT, optional: true },
      ],
    };
  }
  if (form === "axles") {
    const n = Array.isArray(theTrain(caseDoc).axles) ? theTrain(caseDoc).axles.length : 0;
    const note = `${n} axles by position and load: edit them in the case JSON, or load another CSV file.`;
    return { legend: "Train (axle forces)", cols: 1, note, fields: [] };
  }
  if (form === "consist") {
    const n = (theTrain(caseDoc).vehicles || []).reduce((sum, v) => sum + (Number(v && v.count) || 1), 0);
    const note = `${n} vehicles in running order, each its own: edit them in the case JSON.`;
    return { legend: "Train (a consist)", cols: 1, note, fields: [] };
  }
  return {
    legend: "Train", cols: 2, fields: [
      { path: ["vehicle", "model"], label: "Vehicle model", type: SELECT, options: vehicleModels(), wide: true },
      { path: [...at, "n_vehicles"], label: "Vehicles", unit: "–", type: INT },
      { path: [...at, "Ld"], label: "Ld", unit: "m", type: NUMBER,
        title: "rear bogie centre of a vehicle to the front bogie centre of the next "
               + "(vehicle length d = L1 + L2 + Ld)" },
    ],
  };
}

function getPath(obj, path) {
  let node = obj;
  for (const key of path) {
    if (node === null || typeof node !== "object") return undefined;
    node = node[key];
  }
  return node;
}

function setPath(obj, path, value) {
  let node = obj;
  path.slice(0, -1).forEach((key, i) => {
    if (node[key] === null || typeof node[key] !== "object") node[key] = typeof path[i + 1] === "number" ? [] : {};
    node = node[key];
  });
  node[path[path.length - 1]] = value;
}

function shownValue(field, value) {
  if (field.bool) return value === true ? "true" : "";
  if (value === undefined || value === null) return "";
  if (field.type === LIST) return Array.isArray(value) ? value.join(", ") : String(value);
  return String(value);
}

/** A field's text as case JSON: numbers where they parse, the text itself where not (the API then
 * says what is wrong, at that field). */
function parsedValue(field, text) {
  const t = text.trim();
  const number = (s) => (s !== "" && Number.isFinite(Number(s)) ? Number(s) : s);
  if (field.bool) return text === "true";
  if (field.type === TEXT || field.type === SELECT) return text;
  if (field.type === LIST) return t === "" ? [] : t.split(/[,;\s]+/).filter(Boolean).map(number);
  return number(t);
}

function localProblem(field, value) {
  const bad = (v) => typeof v === "string";
  if (field.type === LIST && Array.isArray(value) && value.some(bad)) return "every span must be a number";
  if ((field.type === NUMBER || field.type === INT) && bad(value)) {
    return value === "" ? "a value is needed" : "not a number";
  }
  if (field.type === INT && !Number.isInteger(value)) return "a whole number is needed";
  return "";
}

const formInputs = [];  // {field, input, wrap, error, kmh}
let formShape = "";

/** What the form looks like for a case (its groups and the places of their fields): a new look, a new form. */
function shapeOf(caseDoc) {
  const look = (g) => [g.legend, g.note || "", ...g.fields.map((f) => f.path.join("."))].join(",");
  return formGroups(caseDoc).map(look).join("|");
}

function fieldInput(field, id) {
  if (field.type === SELECT) {
    return el("select", { id }, field.options.map(([v, t]) => el("option", { value: v, text: t })));
  }
  return el("input", {
    id, type: "text", autocomplete: "off", spellcheck: "false",
    inputmode: field.type === TEXT ? undefined : field.type === INT ? "numeric" : "decimal",
  });
}

function bridgeTools(group, n) {
  return el("span", { class: "card-tools" },
    el("button", { type: "button", class: "link", text: "add a bridge", onclick: () => addBridge(group.bridge) }),
    n > 1 ? el("button", { type: "button", class: "link danger", text: "remove",
                           onclick: () => removeBridge(group.bridge) }) : null);
}

function renderForm() {
  const groups = formGroups(state.case);
  formShape = shapeOf(state.case);
  formInputs.length = 0;
  const root = $("form-fields");
  root.replaceChildren();
  const bridges = groups.filter((g) => g.bridge !== undefined).length;
  for (const group of groups) {
    const grid = el("div", { class: group.cols === 3 ? "grid3" : group.cols === 2 ? "grid2" : "" });
    const legend = el("legend", {}, group.legend);
    if (group.bridge !== undefined) legend.append(" ", bridgeTools(group, bridges));
    root.append(el("fieldset", {}, legend, group.note ? el("p", { class: "note", text: group.note }) : null, grid,
      group.axlesCsv ? axlesCsvInput() : null));
    for (const field of group.fields) {
      const id = "f-" + field.path.join("-");
      const unit = field.unit ? [" ", el("span", { class: "unit", text: `[${field.unit}]` })] : [];
      const input = fieldInput(field, id);
      const error = el("p", { class: "field-error", role: "alert", hidden: true });
      const speed = field.speed ? el("span", { class: "kmh note" }) : null;
      const wrap = el("div", { class: "field" + (field.wide ? " wide" : ""), title: field.title },
        el("label", { for: id }, field.label, ...unit), input, speed, error);
      if (field.wide && group.cols > 1) wrap.classList.add("span-all");
      const entry = { field, input, wrap, error, speed };
      input.addEventListener("input", () => onFieldInput(entry));
      input.addEventListener("change", () => onFieldInput(entry));
      formInputs.push(entry);
      grid.append(wrap);
    }
  }
  syncForm();
}

/** The km/h of a speed field's value, under it (the case gives speeds in m/s). */
function showKmh(entry) {
  if (!entry.speed) return;
  const v = getPath(state.case || {}, entry.field.path);
  entry.speed.textContent = typeof v === "number" && Number.isFinite(v) ? `= ${fmt(kmh(v))} km/h` : "";
}

/** Put the case's values into the form (the field being typed in keeps its text). */
function syncForm() {
  if (shapeOf(state.case) !== formShape) return renderForm();
  for (const entry of formInputs) {
    showKmh(entry);
    if (document.activeElement === entry.input) continue;
    const value = shownValue(entry.field, getPath(state.case || {}, entry.field.path));
    if (entry.input.value !== value) entry.input.value = value;
  }
}

function writeJson() {
  const text = state.case ? JSON.stringify(state.case, null, 2) : "";
  if ($("case-json").value !== text) $("case-json").value = text;
  $("json-error").hidden = true;
  $("case-json").classList.remove("invalid");
}

function onFieldInput(entry) {
  if (!state.case) state.case = {};
  const { field, input } = entry;
  if (field.optional && input.value.trim() === "") {
    const parent = getPath(state.case, field.path.slice(0, -1));
    if (parent && typeof parent === "object") delete parent[field.path[field.path.length - 1]];
    setFieldError(entry, "");
  } else {
    const value = parsedValue(field, input.value);
    setPath(state.case, field.path, value);
    setFieldError(entry, localProblem(field, value));
  }
  showKmh(entry);
  writeJson();
}

function addBridge(i) {
  if (!Array.isArray(state.case.bridges)) state.case.bridges = [{}];
  const copy = JSON.parse(JSON.stringify(state.case.bridges[i] || {}));
  state.case.bridges.splice(i + 1, 0, copy);
  writeJson();
  renderForm();
}

function removeBridge(i) {
  state.case.bridges.splice(i, 1);
  writeJson();
  renderForm();
}

let jsonTimer = null;

/** Stop a pending JSON -> form update (the JSON is read as it is now). */
export function flushJson() { clearTimeout(jsonTimer); }

export function showJsonError(message) {
  $("json-view").open = true;
  $("json-error").textContent = message;
  $("json-error").hidden = false;
  $("case-json").classList.add("invalid");
}

function onJsonInput() {
  clearTimeout(jsonTimer);
  jsonTimer = setTimeout(() => {
    try {
      state.case = parseObject($("case-json").value);
      $("json-error").hidden = true;
      $("case-json").classList.remove("invalid");
      clearErrors();
      syncForm();
    } catch (err) {
      $("json-error").textContent = `Not valid JSON: ${err.message}`;
      $("json-error").hidden = false;
      $("case-json").classList.add("invalid");
    }
  }, 250);
}

/** ``text`` as a JSON object (a case is one), or an Error saying why not. */
export function parseObject(text) {
  const value = JSON.parse(text);
  if (value === null || typeof value !== "object" || Array.isArray(value)) throw new Error("a case is a JSON object");
  return value;
}

function useCase(doc, note) {
  state.case = JSON.parse(JSON.stringify(doc));
  clearErrors();
  writeJson();
  renderForm();
  $("source-note").textContent = note || "";
}

export async function loadExamples() {
  try {
    const list = await api("GET", "/v1/examples");
    state.examples = list.data || [];
  } catch (err) {
    state.examples = [];
    $("source-note").textContent = `The example cases could not be loaded: ${err.message}`;
    return;
  }
  const select = $("example");
  for (const example of state.examples) select.append(el("option", { value: example.id, text: example.name }));
  const first = state.examples.find((e) => e.id === "lou2007-verification") || state.examples[0];
  if (first && !state.case) {
    select.value = first.id;
    useCase(first.case, `Example ${first.id}.json loaded: edit it below or pick another.`);
  }
}

function onExample() {
  const example = state.examples.find((e) => e.id === $("example").value);
  if (example) useCase(example.case, `Example ${example.id}.json loaded.`);
}

function onUpload() {
  const file = $("upload").files[0];
  if (!file) return;
  if (file.size > 1_000_000) {
    $("source-note").textContent = `${file.name} is larger than 1 MB: not a case.`;
    return;
  }
  file.text().then((text) => {
    try {
      const doc = parseObject(text);
      $("example").value = "";
      useCase(doc, `${file.name} loaded.`);
    } catch (err) {
      $("source-note").textContent = `${file.name} is not valid JSON: ${err.message}`;
    }
  });
  $("upload").value = "";
}

// ------------------------------------------------------------------ a train of axles from CSV

function axlesCsvInput() {
  const input = el("input", { type: "file", id: "axles-csv", accept: ".csv,text/csv,text/plain" });
  input.addEventListener("change", onAxlesCsv);
  return el("label", { for: "axles-csv", class: "upload",
                       title: "a line per axle: x [m] behind the first axle, load [N]; a header x, load optional" },
    "or the train's axles from a CSV file (x [m], load [N])", input);
}

/** The CSV file's axles (read by the server, which names the line of any problem) as the case's train; the
 * case's vehicle is left out (a train of axles carries its own loads). */
async function onAxlesCsv(event) {
  const file = event.target.files[0];
  event.target.value = "";
  if (!file) return;
  if (file.size > 1_000_000) {
    $("source-note").textContent = `${file.name} is larger than 1 MB: not a list of axles.`;
    return;
  }
  const name = file.name.replace(/\.[^.]*$/, "").slice(0, 100) || undefined;
  let train;
  try {
    train = await api("POST", "/v1/trains/axles", { body: { csv: await file.text(), name } });
  } catch (err) {
    const errors = (err.body && err.body.errors) || [{ path: "$.csv", msg: err.message }];
    showErrors(errors, `${file.name} is not a train of axles: ${plural(errors.length, "problem")}`, "");
    return;
  }
  if (!state.case) state.case = {};
  setPath(state.case, trainPath(state.case) || ["train"], train);
  const dropped = state.case.vehicle !== undefined && state.case.vehicle !== null;
  delete state.case.vehicle;
  clearErrors();
  writeJson();
  renderForm();
  $("source-note").textContent = `${file.name}: ${plural(train.axles.length, "axle")} loaded as the train`
    + (dropped ? " (the case's vehicle left out: the axles carry their own loads)." : ".");
}

// ------------------------------------------------------------------ validation errors

function setFieldError(entry, message) {
  entry.wrap.classList.toggle("invalid", !!message);
  entry.error.hidden = !message;
  entry.error.textContent = message || "";
}

export function clearErrors() {
  for (const entry of formInputs) setFieldError(entry, "");
  $("errors").hidden = true;
  $("errors").replaceChildren();
}

/** The form field an error of the job request points into: the one with the most keys that begin the
 * error's ``loc`` after ``case`` (the request is ``{"case": …}``), if any. */
function fieldFor(loc) {
  if (!Array.isArray(loc) || loc[0] !== "case") return null;
  const keys = loc.slice(1);
  let best = null;
  for (const entry of formInputs) {
    const path = entry.field.path;
    const inside = path.length <= keys.length && path.every((k, i) => k === keys[i]);
    if (inside && (!best || path.length > best.field.path.length)) best = entry;
  }
  return best;
}

/** The API's problems ({loc, path, msg}) at their fields and, with their paths, in one list (``elsewhere``
 * follows a problem that is at no field of the form). */
export function showErrors(errors, title, elsewhere = " (edit it in the case JSON)") {
  clearErrors();
  const messages = new Map();
  const list = el("ul");
  let first = null;
  for (const error of errors) {
    const entry = fieldFor(error.loc);
    if (entry) {
      const item = error.loc[entry.field.path.length + 1];  // the k-th value of a list field (the spans)
      const where = typeof item === "number" ? `#${item + 1}: ` : "";
      messages.set(entry, (messages.get(entry) ? messages.get(entry) + "; " : "") + where + error.msg);
      first = first || entry;
    }
    list.append(el("li", {}, el("code", { text: error.path || "$" }), " ", error.msg, entry ? "" : elsewhere));
  }
  for (const [entry, text] of messages) setFieldError(entry, text);
  const box = $("errors");
  const head = title || `The API refused the case: ${plural(errors.length, "problem")}`;
  box.replaceChildren(el("strong", { text: head }), list);
  box.hidden = false;
  if (first) first.input.scrollIntoView({ block: "center", behavior: "smooth" });
  else $("json-view").open = true;
}

export function startCaseForm() {
  $("example").addEventListener("change", onExample);
  $("upload").addEventListener("change", onUpload);
  $("case-json").addEventListener("input", onJsonInput);
  renderForm();
}
