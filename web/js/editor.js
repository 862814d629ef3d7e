// The consist editor: vehicles, couplings, brake system (fill curves), scenario, solver.
// Every input carries data-path = its JSON path (engine.consist.format_path), so a 422
// detail item {"path": "vehicles[3].mass_t", "msg": ...} lands next to the field it names.

import { api, ApiError } from "./api.js";
import { parseFillCurveCsv, fillCurveToCsv } from "./csv.js";
import { clear, h, saveJson, slug, toast, fmt } from "./dom.js";
import {
  clone,
  copiesOf,
  describePath,
  detailPath,
  emptyConsist,
  formatPath,
  getPath,
  newFillCurve,
  newGradientSegment,
  newVehicle,
  normalise,
  parsePath,
  setPath,
  trainStats,
} from "./model.js";
import { plotFillCurves, plotGradient } from "./plots.js";
import { choicesOf, constant, example, fieldInfo, rangeText, unitOf, withUnit } from "./schema.js";

const DRAFT_KEY = "ltdsim.draft";
const LOADED_KEY = "ltdsim.loaded"; // the draft's last loaded or saved state

const state = {
  consist: null,
  errors: [], // [{path, msg}]
  warnings: [], // what a run of the draft will warn of (POST /validate)
  selected: new Set(), // vehicle indices
  showResistance: false,
  csvNotes: {}, // curve name -> {notes, errors}
  csvText: {}, // curve name -> text in its paste box (kept over re-renders and failed reads)
  loaded: null, // JSON of the consist as last loaded, imported or submitted (confirm on overwrite)
  presets: [],
  root: null,
};

// ------------------------------------------------------------------ state and persistence

function saveDraft() {
  try {
    localStorage.setItem(DRAFT_KEY, JSON.stringify(state.consist));
  } catch {
    /* storage full or disabled: the editor still works */
  }
}

function loadDraft() {
  try {
    const text = localStorage.getItem(DRAFT_KEY);
    return text ? JSON.parse(text) : null;
  } catch {
    return null;
  }
}

function storedLoaded() {
  try {
    return localStorage.getItem(LOADED_KEY);
  } catch {
    return null;
  }
}

/** Remember the draft as loaded or saved: replacing it from now on needs no confirmation. */
function markLoaded() {
  state.loaded = JSON.stringify(state.consist);
  try {
    localStorage.setItem(LOADED_KEY, state.loaded);
  } catch {
    /* as saveDraft */
  }
}

/** Replace the edited consist (preset, import, a past run's consist). */
export function setConsist(consist) {
  state.consist = normalise(consist);
  markLoaded();
  state.selected.clear();
  state.csvNotes = {};
  state.csvText = {};
  state.errors = [];
  state.warnings = [];
  state.showResistance = state.consist.vehicles.some(
    (v) => v && v.resistance && Object.values(v.resistance).some((x) => Number(x) !== 0),
  );
  saveDraft();
  if (state.root) render();
  scheduleCheck();
}

/** After an edit; `focus(root)` names the element to focus once a structural edit re-rendered. */
function changed({ structural = false, focus = null } = {}) {
  saveDraft();
  if (structural) render({ focus });
  else updateStats();
  scheduleCheck();
}

// ------------------------------------------------------------------ checking while editing

const CHECK_DELAY_MS = 500;
let checkTimer = null;
let checkSeq = 0;

/** Check the draft with the service a moment after the last edit (POST /validate answers
 * 200 either way): its problems appear next to the fields and its warnings under the
 * toolbar as the engineer types, before anything is run. */
function scheduleCheck() {
  clearTimeout(checkTimer);
  checkTimer = setTimeout(checkDraft, CHECK_DELAY_MS);
}

async function checkDraft() {
  if (!state.consist || !state.root) return;
  const seq = ++checkSeq;
  const sent = JSON.stringify(state.consist);
  let report;
  try {
    report = await api.validate(JSON.parse(sent));
  } catch {
    return; // service unreachable or a key missing: Run says so when pressed
  }
  // the answer for an older draft is dropped: the edits since have a check of their own
  if (seq !== checkSeq || sent !== JSON.stringify(state.consist)) return;
  applyReport(report);
}

function applyReport(report) {
  state.warnings = report.warnings;
  renderWarnings();
  showErrors(report.detail);
}

/** The summary box `selector` emptied, hidden without items; returned only when it has some. */
function summaryBox(selector, count) {
  const box = state.root && state.root.querySelector(selector);
  if (!box) return null;
  clear(box);
  box.hidden = count === 0;
  return count ? box : null;
}

function renderWarnings() {
  const box = summaryBox("#editor-warnings", state.warnings.length);
  if (!box) return;
  box.append(
    h("strong", {}, `A run of this train will warn: ${state.warnings.length}`),
    h(
      "ul",
      {},
      state.warnings.map((text) => h("li", {}, text)),
    ),
  );
}

/** True when the draft holds edits that loading another train would lose. */
function draftEdited() {
  return (
    state.consist !== null &&
    state.loaded !== null &&
    JSON.stringify(state.consist) !== state.loaded
  );
}

/** The input bound to `path`, if it is on the page. */
function inputAt(root, path) {
  return [...root.querySelectorAll("[data-path]")].find((e) => e.dataset.path === path) || null;
}

/** The name input of vehicle row k (clamped to the train), for focus after a row change. */
function vehicleNameInput(k) {
  const n = state.consist.vehicles.length;
  return (root) => inputAt(root, `vehicles[${Math.max(0, Math.min(k, n - 1))}].name`);
}

// ------------------------------------------------------------------ inputs bound to paths

function readValue(el, kind) {
  if (kind === "bool") return el.checked;
  const raw = el.value.trim();
  switch (kind) {
    case "text":
      return el.value;
    case "num":
    case "num?":
    case "int":
      return raw === "" ? null : Number(raw); // a number input's value is a number or ""
    case "inherit":
      return raw === "" ? undefined : Number(raw);
    case "select?":
      return raw === "" ? undefined : el.value;
    case "select-null":
      return raw === "" ? null : el.value;
    default:
      return el.value;
  }
}

function showValue(value) {
  return value === null || value === undefined ? "" : String(value);
}

/**
 * An input bound to `path` of the consist. kind: text | num | num? | inherit | int | bool |
 * select | select? | select-null. `after(value)` runs after the state changed.
 */
function field(path, kind, opts = {}) {
  const parts = parsePath(path);
  const value = getPath(state.consist, parts);
  let el;
  if (kind.startsWith("select")) {
    el = h(
      "select",
      { dataset: { path } },
      (opts.options || []).map(([v, text]) =>
        h("option", { value: v, selected: showValue(value) === v }, text),
      ),
    );
  } else if (kind === "bool") {
    const absent = (fieldInfo(parts) || {}).default; // an absent flag means its default
    el = h("input", { type: "checkbox", checked: value === undefined ? !!absent : !!value });
    el.dataset.path = path;
  } else {
    // a number's input has the schema's bounds as min and max, so the browser marks a value
    // out of range as it is typed (:out-of-range); the service's message follows next to the
    // field. Integers step by 1, other numbers by any amount (2.8e6 and 1e-6 are typed as is).
    const info = kind === "text" ? null : fieldInfo(parts);
    el = h("input", {
      type: info ? "number" : "text",
      placeholder: opts.placeholder,
      value: showValue(value),
      size: opts.size,
      class: opts.class,
      min: info ? info.min : undefined,
      max: info ? info.max : undefined,
      step: info ? (info.type === "integer" ? 1 : "any") : undefined,
    });
    el.dataset.path = path;
    // a wheel over a focused number input would step its value while the page is scrolled:
    // the field lets go of the focus instead, and the page scrolls
    if (info) el.addEventListener("wheel", () => document.activeElement === el && el.blur());
  }
  if (opts.label) el.setAttribute("aria-label", opts.label);
  const hint = fieldHint(parts);
  if (opts.title || hint) el.title = opts.title || hint;
  if (opts.id) el.id = opts.id;
  if (opts.disabled) el.disabled = true;
  const commit = () => {
    const v = readValue(el, kind);
    setPath(state.consist, parts, v);
    clearError(path);
    if (opts.after) opts.after(v);
    changed({ structural: !!opts.structural });
  };
  el.addEventListener(kind === "bool" || kind.startsWith("select") ? "change" : "input", commit);
  return el;
}

/** A field's description and accepted range from the schema, for its tooltip. */
function fieldHint(parts) {
  const info = fieldInfo(parts);
  if (!info) return "";
  const range = rangeText(parts);
  return [info.description, range ? `accepted: ${range}` : ""].filter(Boolean).join(" — ");
}

/** A table header cell for the field at `path`: its label with the schema's unit, and the
 * field's description as the tooltip. */
function headerFor(label, path) {
  const parts = parsePath(path);
  return h("th", { title: fieldHint(parts) || undefined }, withUnit(label, parts));
}

/** "Initial speed" -> "Initial speed [km/h]": a label with the unit of the field at `path`. */
function labelFor(label, path) {
  return withUnit(label, parsePath(path));
}

/** The select options of an enum field, from the schema; `names` may give display text. */
function choices(path, names = {}) {
  return choicesOf(parsePath(path)).map((value) => [value, names[value] || value]);
}

/** The ✕ button of a table row; `label` names what it removes, for screen readers. */
function removeButton(label, onRemove, disabled = false) {
  return h(
    "button",
    {
      type: "button",
      class: "icon",
      title: "Remove",
      "aria-label": label,
      disabled,
      onclick: onRemove,
    },
    "✕",
  );
}

/** A labelled form row: <label>text <input></label> with an optional unit/hint. */
function labelled(text, input, hint) {
  return h(
    "label",
    { class: "field" },
    h("span", { class: "label" }, text),
    input,
    hint ? h("span", { class: "hint" }, hint) : null,
  );
}

// ------------------------------------------------------------------ validation messages

function clearError(path) {
  state.errors = state.errors.filter((e) => e.path !== path);
  const root = state.root;
  if (!root) return;
  for (const msg of root.querySelectorAll(".field-error")) {
    if (msg.dataset.errorFor === path) msg.remove();
  }
  for (const el of root.querySelectorAll("[data-path].invalid")) {
    if (el.dataset.path === path) {
      el.classList.remove("invalid");
      el.removeAttribute("aria-invalid");
    }
  }
  renderErrorSummary();
}

/** The element showing `path`, or the nearest ancestor path that has one. */
function targetFor(path) {
  let parts = parsePath(path);
  while (parts.length) {
    const p = formatPath(parts);
    const el = [...state.root.querySelectorAll("[data-path]")].find((e) => e.dataset.path === p);
    if (el) return el;
    parts = parts.slice(0, -1);
  }
  return null;
}

function showErrors(detail) {
  state.errors = detail.map((d) => {
    const path = detailPath(d);
    return {
      path, // as data-path spells it
      apiPath: typeof d.path === "string" ? d.path : path, // as the service spelled it
      label: describePath(parsePath(path), state.consist),
      msg: d.msg || String(d),
    };
  });
  if (state.root) {
    applyErrors();
    renderErrorSummary();
  }
}

function applyErrors() {
  const root = state.root;
  for (const msg of root.querySelectorAll(".field-error")) msg.remove();
  for (const el of root.querySelectorAll(".invalid")) {
    el.classList.remove("invalid");
    el.removeAttribute("aria-invalid");
  }
  state.errors.forEach((err, k) => {
    const el = targetFor(err.path);
    if (!el) return;
    const id = `field-error-${k}`;
    const msg = h(
      "div",
      {
        class: "field-error",
        id,
        role: "alert",
        title: err.apiPath,
        dataset: { errorFor: err.path, apiPath: err.apiPath },
      },
      `${err.label}: ${err.msg}`,
    );
    el.classList.add("invalid");
    if (/^(INPUT|SELECT|TEXTAREA)$/.test(el.tagName)) {
      el.setAttribute("aria-invalid", "true");
      el.setAttribute("aria-describedby", id);
      el.insertAdjacentElement("afterend", msg);
    } else {
      el.append(msg);
    }
  });
}

function renderErrorSummary() {
  const box = summaryBox("#editor-errors", state.errors.length);
  if (!box) return;
  box.append(
    h("h3", {}, `The service cannot run this train: ${state.errors.length} problem(s)`),
    h(
      "ul",
      {},
      state.errors.map((err) =>
        h(
          "li",
          {},
          h(
            "button",
            {
              type: "button",
              class: "link",
              title: err.apiPath,
              dataset: { apiPath: err.apiPath },
              onclick: () => {
                const el = targetFor(err.path);
                if (el) {
                  el.scrollIntoView({ block: "center" });
                  if (el.focus) el.focus();
                }
              },
            },
            err.label,
          ),
          ": ",
          err.msg,
        ),
      ),
    ),
  );
}

// ------------------------------------------------------------------ the sections

function toolbar() {
  const presetSelect = h(
    "select",
    { id: "preset-select", "aria-label": "Preset" },
    state.presets.map((p) =>
      h("option", { value: p.name }, p.title ? `${p.name} — ${p.title}` : p.name),
    ),
  );
  if (state.presets.some((p) => p.name === "paper")) presetSelect.value = "paper";
  const importInput = h("input", {
    type: "file",
    id: "import-json",
    accept: ".json,application/json",
    class: "visually-hidden",
    tabindex: "-1", // the label before it is the Tab stop (Enter/Space open the dialog)
    onchange: async (event) => {
      const file = event.target.files[0];
      if (!file) return;
      if (!confirmDiscard(`Import ${file.name}`)) {
        event.target.value = "";
        return;
      }
      try {
        setConsist(JSON.parse(await file.text()));
        toast(`Imported ${file.name}`);
      } catch (err) {
        toast(`${file.name} is not valid JSON: ${err.message}`, "error");
      }
      event.target.value = "";
    },
  });
  return h(
    "div",
    { class: "card toolbar-card" },
    h(
      "div",
      { class: "toolbar" },
      h("label", { class: "inline", for: "preset-select" }, "Start from"),
      presetSelect,
      h(
        "button",
        {
          type: "button",
          id: "load-preset",
          onclick: () => {
            if (confirmDiscard(`Load preset ${presetSelect.value}`)) loadPreset(presetSelect.value);
          },
        },
        "Load preset",
      ),
      h(
        "button",
        {
          type: "button",
          id: "new-train",
          onclick: () => {
            if (confirmDiscard("Start an empty train")) setConsist(emptyConsist());
          },
        },
        "Empty train",
      ),
      h("span", { class: "sep" }),
      h(
        "label",
        { class: "button", for: "import-json", tabindex: "0", onkeydown: keyClick },
        "Import JSON…",
      ),
      importInput,
      h(
        "button",
        {
          type: "button",
          id: "export-json",
          onclick: () => {
            saveJson(state.consist, `${slug(state.consist.name)}.json`);
            markLoaded();
          },
        },
        "Export JSON",
      ),
      h("span", { class: "spacer" }),
      h(
        "button",
        { type: "button", class: "primary", id: "run-button", onclick: runConsist },
        "Run simulation ▶",
      ),
    ),
    h(
      "div",
      { class: "toolbar" },
      labelled("Name", field("name", "text", { size: 60, id: "consist-name" })),
      h("span", { id: "train-stats", class: "stats" }),
    ),
    h("div", { id: "editor-errors", class: "error-summary", role: "alert", hidden: true }),
    h("div", { id: "editor-warnings", class: "warnings", role: "status", hidden: true }),
  );
}

/** Ask before an edited draft is replaced; unedited drafts are replaced silently. */
function confirmDiscard(what) {
  return (
    !draftEdited() || window.confirm(`${what}? Your edits to "${state.consist.name}" will be lost.`)
  );
}

function keyClick(event) {
  if (event.key === "Enter" || event.key === " ") {
    event.preventDefault();
    event.currentTarget.click();
  }
}

function updateStats() {
  const el = state.root && state.root.querySelector("#train-stats");
  if (!el) return;
  const s = trainStats(state.consist);
  el.textContent = `${s.vehicles} vehicles · ${s.couplings} couplings · ${fmt(s.mass_t, 1)} t · ${fmt(s.length_m, 1)} m over buffers`;
}

function curveNames() {
  return Object.keys(state.consist.brake_system.fill_curves || {});
}

function vehicleRow(v, k) {
  const p = `vehicles[${k}]`;
  const brake = v.brake || {};
  const byForce = brake.max_force_kn !== undefined && brake.max_force_kn !== null;
  const valuePath = byForce ? `${p}.brake.max_force_kn` : `${p}.brake.adhesion_coefficient`;
  const defaultCurve = state.consist.brake_system.default_fill_curve;
  const mode = h(
    "select",
    { "aria-label": `vehicle ${k + 1} brake force from`, dataset: { path: `${p}.brake` } },
    h("option", { value: "mu", selected: !byForce }, "adhesion μ"),
    h(
      "option",
      { value: "force", selected: byForce },
      labelFor("max force", `${p}.brake.max_force_kn`),
    ),
  );
  mode.addEventListener("change", () => {
    // B_max = μ·m·g (paper eq. 4), with the engine's g; a new vehicle's μ where there is none
    const mass = Number(v.mass_t) || 0;
    const g = constant("g_m_s2");
    const sampleMu = (newVehicle(k + 1, v.kind || "coach").brake || {}).adhesion_coefficient;
    if (mode.value === "force") {
      const mu = Number(brake.adhesion_coefficient) || sampleMu;
      delete v.brake.adhesion_coefficient;
      v.brake.max_force_kn = Math.round(mu * mass * g * 10) / 10; // kN: t·m/s² = kN
    } else {
      const force = Number(brake.max_force_kn) || 0;
      delete v.brake.max_force_kn;
      v.brake.adhesion_coefficient =
        mass > 0 && force > 0 ? Math.round((force / (mass * g)) * 1000) / 1000 : sampleMu;
    }
    changed({ structural: true });
  });
  const selectBox = h("input", {
    type: "checkbox",
    checked: state.selected.has(k),
    "aria-label": `select vehicle ${k + 1}`,
    dataset: { select: k },
    onchange: (e) => {
      if (e.target.checked) state.selected.add(k);
      else state.selected.delete(k);
      updateSelectionButtons();
    },
  });
  const act = (label, text, fn, disabled) =>
    h(
      "button",
      {
        type: "button",
        class: "icon",
        title: label,
        "aria-label": `${label} vehicle ${k + 1}`,
        dataset: { action: label, index: k },
        disabled,
        onclick: fn,
      },
      text,
    );
  return h(
    "tr",
    {},
    h("td", {}, selectBox),
    h("td", { class: "num", dataset: { path: p } }, String(k + 1)),
    h("td", {}, field(`${p}.name`, "text", { label: `vehicle ${k + 1} name`, size: 14 })),
    h(
      "td",
      {},
      field(`${p}.kind`, "select", {
        label: `vehicle ${k + 1} kind`,
        options: choices(`${p}.kind`),
      }),
    ),
    h(
      "td",
      {},
      field(`${p}.mass_t`, "num", {
        label: labelFor(`vehicle ${k + 1} mass`, `${p}.mass_t`),
        class: "w-num",
      }),
    ),
    h(
      "td",
      {},
      field(`${p}.length_m`, "num", {
        label: labelFor(`vehicle ${k + 1} length over buffers`, `${p}.length_m`),
        class: "w-num",
      }),
    ),
    h(
      "td",
      { class: "center" },
      field(`${p}.brake.enabled`, "bool", {
        label: `vehicle ${k + 1} brake on`,
        structural: true,
      }),
    ),
    h("td", {}, mode),
    h(
      "td",
      {},
      field(valuePath, "num", {
        label: labelFor(
          `vehicle ${k + 1} ${byForce ? "max brake force" : "adhesion coefficient"}`,
          valuePath,
        ),
        class: "w-num",
        disabled: brake.enabled === false,
      }),
    ),
    h(
      "td",
      {},
      field(`${p}.brake.fill_curve`, "select?", {
        label: `vehicle ${k + 1} fill curve`,
        options: [
          ["", `default${defaultCurve ? ` (${defaultCurve})` : ""}`],
          ...curveNames().map((n) => [n, n]),
        ],
        disabled: brake.enabled === false,
      }),
    ),
    state.showResistance
      ? ["a_n", "b_n_per_m_s", "c_n_per_m2_s2"].map((key) =>
          h(
            "td",
            {},
            field(`${p}.resistance.${key}`, "inherit", {
              label: `vehicle ${k + 1} resistance ${key}`,
              class: "w-num",
              placeholder: showValue(
                (fieldInfo(parsePath(`${p}.resistance.${key}`)) || {}).default,
              ),
            }),
          ),
        )
      : null,
    h(
      "td",
      { class: "actions" },
      act("Move up", "↑", () => moveVehicle(k, -1), k === 0),
      act("Move down", "↓", () => moveVehicle(k, 1), k === state.consist.vehicles.length - 1),
      act("Duplicate", "copy", () =>
        insertVehicles(k + 1, copiesOf([v], state.consist.vehicles, 1)),
      ),
      act("Remove", "✕", () => removeVehicles([k]), state.consist.vehicles.length <= 1),
    ),
  );
}

/** Insert vehicles at row `at`; the keyboard moves to the first new row unless `keepFocus`. */
function insertVehicles(at, vehicles, { keepFocus = false } = {}) {
  state.consist.vehicles.splice(at, 0, ...vehicles);
  state.selected.clear();
  state.errors = [];
  changed({ structural: true, focus: keepFocus ? null : vehicleNameInput(at) });
}

function moveVehicle(k, delta) {
  const vs = state.consist.vehicles;
  const j = k + delta;
  if (j < 0 || j >= vs.length) return;
  [vs[k], vs[j]] = [vs[j], vs[k]];
  state.selected.clear();
  state.errors = [];
  changed({ structural: true });
  // keep the keyboard on the moved vehicle's button
  const btn = state.root.querySelector(
    `[data-action="${delta < 0 ? "Move up" : "Move down"}"][data-index="${j}"]`,
  );
  if (btn && !btn.disabled) btn.focus();
}

function removeVehicles(indices) {
  const drop = new Set(indices);
  if (drop.size >= state.consist.vehicles.length) {
    toast("A train needs at least one vehicle", "error");
    return;
  }
  state.consist.vehicles = state.consist.vehicles.filter((_, k) => !drop.has(k));
  state.selected.clear();
  state.errors = [];
  // the keyboard goes to the row that took the first removed row's place
  changed({ structural: true, focus: vehicleNameInput(Math.min(...drop)) });
}

function updateSelectionButtons() {
  const none = state.selected.size === 0;
  for (const id of ["repeat-selected", "remove-selected"]) {
    const b = state.root.querySelector(`#${id}`);
    if (b) b.disabled = none;
  }
  const count = state.root.querySelector("#selection-count");
  if (count) count.textContent = none ? "no vehicle selected" : `${state.selected.size} selected`;
}

function vehiclesCard() {
  const vs = state.consist.vehicles;
  const timesInput = h("input", {
    type: "number",
    id: "repeat-times",
    min: 1,
    step: 1,
    value: 1,
    class: "w-int",
    "aria-label": "repeat the selected vehicles how many times",
    oninput: () => {
      repeatButton.setAttribute(
        "aria-label",
        `Repeat the selected vehicles ${repeatTimes()} times`,
      );
    },
  });
  const repeatTimes = () => Math.max(1, Math.floor(Number(timesInput.value) || 1));
  const repeatButton = h(
    "button",
    {
      type: "button",
      id: "repeat-selected",
      "aria-label": "Repeat the selected vehicles 1 times",
      onclick: () => {
        const times = repeatTimes();
        const picked = [...state.selected].sort((a, b) => a - b);
        const block = picked.map((k) => vs[k]);
        insertVehicles(picked[picked.length - 1] + 1, copiesOf(block, vs, times));
        toast(`Added ${block.length * times} vehicle(s)`);
      },
    },
    "Repeat",
  );
  const selectAll = h("input", {
    type: "checkbox",
    "aria-label": "select all vehicles",
    checked: vs.length > 0 && state.selected.size === vs.length,
    onchange: (e) => {
      state.selected = new Set(e.target.checked ? vs.map((_, k) => k) : []);
      for (const box of state.root.querySelectorAll("[data-select]"))
        box.checked = e.target.checked;
      updateSelectionButtons();
    },
  });
  const card = h(
    "section",
    { class: "card", id: "vehicles-card", "aria-labelledby": "vehicles-title" },
    h(
      "div",
      { class: "card-head" },
      h("h2", { id: "vehicles-title" }, "Vehicles"),
      h("span", { class: "hint" }, "numbered from the front; coupling i joins vehicle i and i+1"),
    ),
    h(
      "div",
      { class: "table-scroll tall", dataset: { path: "vehicles" } },
      h(
        "table",
        { class: "grid", id: "vehicles-table" },
        h(
          "thead",
          {},
          h(
            "tr",
            {},
            h("th", {}, selectAll),
            h("th", {}, "#"),
            h("th", {}, "Name"),
            h("th", {}, "Kind"),
            headerFor("Mass", "vehicles[0].mass_t"),
            headerFor("Length", "vehicles[0].length_m"),
            h("th", {}, "Brake"),
            h("th", {}, "Brake force from"),
            h("th", {}, `μ / ${unitOf(parsePath("vehicles[0].brake.max_force_kn"))}`),
            h("th", {}, "Fill curve"),
            state.showResistance
              ? [
                  headerFor("a", "vehicles[0].resistance.a_n"),
                  headerFor("b", "vehicles[0].resistance.b_n_per_m_s"),
                  headerFor("c", "vehicles[0].resistance.c_n_per_m2_s2"),
                ]
              : null,
            h("th", {}, ""),
          ),
        ),
        h(
          "tbody",
          {},
          vs.map((v, k) => vehicleRow(v, k)),
        ),
      ),
    ),
    h(
      "div",
      { class: "toolbar" },
      h(
        "button",
        {
          type: "button",
          id: "add-vehicle",
          onclick: () => {
            const last = vs[vs.length - 1];
            const add = last ? copiesOf([last], vs, 1) : [newVehicle(1, "locomotive")];
            if (last && last.kind === "locomotive") add[0] = newVehicle(vs.length, "coach");
            insertVehicles(vs.length, add, { keepFocus: true }); // Enter again adds another
          },
        },
        "Add vehicle",
      ),
      h("span", { class: "sep" }),
      h("span", { id: "selection-count", class: "hint" }),
      h("label", { class: "inline", for: "repeat-times" }, "Repeat selected"),
      timesInput,
      h("span", { class: "inline" }, "times"),
      repeatButton,
      h(
        "button",
        {
          type: "button",
          id: "remove-selected",
          onclick: () => removeVehicles([...state.selected]),
        },
        "Remove selected",
      ),
      h("span", { class: "spacer" }),
      h(
        "label",
        { class: "inline" },
        h("input", {
          type: "checkbox",
          id: "show-resistance",
          checked: state.showResistance,
          onchange: (e) => {
            state.showResistance = e.target.checked;
            render();
          },
        }),
        " running resistance columns (Davis a + b·v + c·v²)",
      ),
    ),
  );
  return card;
}

// a device's fields; their units are the schema's (withUnit)
const DEVICE_FIELDS = [
  ["elastic_n_per_m", "elastic k", "num"],
  ["friction_n_per_m", "friction k_f", "num"],
  ["stroke_limit_mm", "stroke limit", "num?"],
  ["solid_stiffness_n_per_m", "solid stiffness", "num?"],
];

/** "elastic k" -> "elastic k [N/m]" for the device field `key` of the default coupling. */
function deviceLabel(key, label) {
  return labelFor(label, `couplings.default.buffer.${key}`);
}

function couplingsCard() {
  const c = state.consist.couplings;
  const d = c.default || {};
  const deviceRows = ["buffer", "draw_gear"].map((dev) =>
    h(
      "tr",
      {},
      h(
        "th",
        { scope: "row", dataset: { path: `couplings.default.${dev}` } },
        dev === "buffer" ? "Buffers (compression)" : "Draw gear (tension)",
      ),
      DEVICE_FIELDS.map(([key, label, kind]) =>
        h(
          "td",
          {},
          field(`couplings.default.${dev}.${key}`, kind, {
            label: `default ${dev} ${deviceLabel(key, label)}`,
            class: "w-big",
            placeholder: kind === "num?" ? "none" : undefined,
          }),
        ),
      ),
    ),
  );
  const overrideKeys = [
    ...["buffer", "draw_gear"].flatMap((dev) =>
      DEVICE_FIELDS.map(([key, label]) => [
        `${dev}.${key}`,
        `${dev === "buffer" ? "buf" : "draw"} ${label}`,
      ]),
    ),
    ["friction_scale_s_per_m", "u"],
    ["slack_mm", "slack"],
  ];
  const overridePath = (key) => `couplings.overrides[0].${key}`;
  const overrides = c.overrides || [];
  const n = state.consist.vehicles.length;
  const overrideTable = h(
    "div",
    { class: "table-scroll", dataset: { path: "couplings.overrides" } },
    h(
      "table",
      { class: "grid compact", id: "overrides-table" },
      h(
        "thead",
        {},
        h(
          "tr",
          {},
          h("th", {}, "Coupling #"),
          overrideKeys.map(([key, label]) => headerFor(label, overridePath(key))),
          h("th", {}, ""),
        ),
      ),
      h(
        "tbody",
        {},
        overrides.map((ov, k) =>
          h(
            "tr",
            {},
            h(
              "td",
              { dataset: { path: `couplings.overrides[${k}]` } },
              field(`couplings.overrides[${k}].index`, "int", {
                label: `override ${k + 1} coupling number`,
                class: "w-int",
              }),
            ),
            overrideKeys.map(([key, label]) =>
              h(
                "td",
                {},
                field(`couplings.overrides[${k}].${key}`, "inherit", {
                  label: labelFor(`override ${k + 1} ${label}`, overridePath(key)),
                  class: "w-big",
                  placeholder: showValue(getPath(d, parsePath(key))) || "—",
                }),
              ),
            ),
            h(
              "td",
              {},
              removeButton(`remove override ${k + 1}`, () => {
                overrides.splice(k, 1);
                state.errors = [];
                const next = `couplings.overrides[${Math.min(k, overrides.length - 1)}].index`;
                changed({
                  structural: true,
                  focus: (root) => inputAt(root, next) || root.querySelector("#add-override"),
                });
              }),
            ),
          ),
        ),
      ),
    ),
  );
  return h(
    "section",
    { class: "card", id: "couplings-card", "aria-labelledby": "couplings-title" },
    h(
      "div",
      { class: "card-head" },
      h("h2", { id: "couplings-title" }, "Couplings"),
      h(
        "span",
        { class: "hint" },
        "F = k·Δ + k_f·|Δ|·tanh(u·Δ̇) on each side (paper eq. 3, MODEL.md §2)",
      ),
    ),
    h("h3", { dataset: { path: "couplings.default" } }, "Default device (every coupling)"),
    h(
      "table",
      { class: "grid compact", id: "coupling-default" },
      h(
        "thead",
        {},
        h(
          "tr",
          {},
          h("th", {}, ""),
          DEVICE_FIELDS.map(([key, label]) => headerFor(label, `couplings.default.buffer.${key}`)),
        ),
      ),
      h("tbody", {}, deviceRows),
    ),
    h(
      "div",
      { class: "form-row" },
      labelled(
        labelFor("Friction scale u", "couplings.default.friction_scale_s_per_m"),
        field("couplings.default.friction_scale_s_per_m", "num", { class: "w-big" }),
      ),
      labelled(
        labelFor("Slack", "couplings.default.slack_mm"),
        field("couplings.default.slack_mm", "num", { class: "w-num" }),
        "0 = tightened couplers (paper)",
      ),
    ),
    h(
      "h3",
      {},
      "Per-coupling overrides ",
      h("span", { class: "hint" }, `empty = as default; coupling numbers 1…${Math.max(n - 1, 1)}`),
    ),
    overrides.length
      ? overrideTable
      : h(
          "p",
          { class: "hint", dataset: { path: "couplings.overrides" } },
          "No overrides: every coupling uses the default device.",
        ),
    h(
      "div",
      { class: "toolbar" },
      h(
        "button",
        {
          type: "button",
          id: "add-override",
          onclick: () => {
            const used = new Set(overrides.map((o) => o.index));
            let index = 1;
            while (used.has(index) && index < n - 1) index += 1;
            overrides.push({ index });
            changed({ structural: true });
          },
        },
        "Add override",
      ),
    ),
  );
}

function renameCurve(oldName, newName) {
  const bs = state.consist.brake_system;
  if (!newName || newName === oldName) return;
  if (bs.fill_curves[newName]) {
    toast(`There is already a curve named ${newName}`, "error");
    render();
    return;
  }
  const curves = {};
  for (const [name, curve] of Object.entries(bs.fill_curves))
    curves[name === oldName ? newName : name] = curve;
  bs.fill_curves = curves;
  if (bs.default_fill_curve === oldName) bs.default_fill_curve = newName;
  for (const v of state.consist.vehicles)
    if (v.brake && v.brake.fill_curve === oldName) v.brake.fill_curve = newName;
  state.csvNotes[newName] = state.csvNotes[oldName];
  state.csvText[newName] = state.csvText[oldName];
  changed({ structural: true, focus: (root) => inputAt(root, curvePath(newName)) });
}

/** The path of a fill curve; a name such as "UIC.P" is quoted: fill_curves["UIC.P"]. */
function curvePath(name) {
  return formatPath(["brake_system", "fill_curves", name]);
}

/** Read CSV into curve `name`; a failed read keeps the text in the box, to be corrected. */
function applyCsv(name, text, source, focus = null) {
  const parsed = parseFillCurveCsv(text);
  state.csvNotes[name] = { notes: parsed.notes, errors: parsed.errors, source };
  if (!parsed.errors.length) {
    const base = curvePath(name);
    state.consist.brake_system.fill_curves[name] = { points: parsed.points };
    state.errors = state.errors.filter((e) => e.path !== base && !e.path.startsWith(`${base}.`));
    delete state.csvText[name];
    toast(`Fill curve ${name}: ${parsed.points.length} points from ${source}`);
  } else if (source === "pasted text") {
    state.csvText[name] = text;
  }
  changed({ structural: true, focus });
}

function curveCard(name, position) {
  const base = curvePath(name);
  const curve = state.consist.brake_system.fill_curves[name] || {};
  const points = Array.isArray(curve.points) ? curve.points : [];
  const note = state.csvNotes[name];
  const nameInput = h("input", {
    type: "text",
    value: name,
    size: 10,
    "aria-label": `name of fill curve ${name}`,
    dataset: { path: base, curveName: name },
  });
  nameInput.addEventListener("change", () => renameCurve(name, nameInput.value.trim()));
  const paste = h("textarea", {
    rows: 3,
    cols: 22,
    placeholder: "paste CSV: seconds, p/p_max",
    "aria-label": `CSV for fill curve ${name}`,
    dataset: { csvPaste: name },
    oninput: () => {
      state.csvText[name] = paste.value;
    },
  });
  paste.value = state.csvText[name] || "";
  const inCard = (selector) => (root) =>
    [...root.querySelectorAll("[data-curve]")]
      .find((el) => el.dataset.curve === name)
      ?.querySelector(selector);
  const pointInput = (j) => (root) =>
    inputAt(root, `${base}.points[${j}][0]`) || inCard("[data-add-point]")(root);
  const upload = h("input", {
    type: "file",
    accept: ".csv,.tsv,.txt,text/csv,text/plain",
    id: `csv-upload-${position}`,
    class: "visually-hidden",
    tabindex: "-1", // the "Upload CSV…" label is the Tab stop
    dataset: { csvUpload: name },
    onchange: async (e) => {
      const file = e.target.files[0];
      if (file) applyCsv(name, await file.text(), file.name, inCard("label[for]"));
    },
  });
  return h(
    "div",
    { class: "curve", dataset: { curve: name } },
    h(
      "div",
      { class: "toolbar" },
      h("label", { class: "inline" }, "Curve ", nameInput),
      h("span", { class: "hint" }, `${points.length} points`),
      h("span", { class: "spacer" }),
      removeButton(`remove fill curve ${name}`, () => {
        delete state.consist.brake_system.fill_curves[name];
        const bs = state.consist.brake_system;
        if (bs.default_fill_curve === name) bs.default_fill_curve = curveNames()[0] ?? null;
        changed({ structural: true, focus: (root) => root.querySelector("#add-curve") });
      }),
    ),
    h(
      "div",
      { class: "curve-body" },
      h(
        "div",
        { class: "table-scroll points", dataset: { path: `${base}.points` } },
        h(
          "table",
          { class: "grid compact" },
          h(
            "thead",
            {},
            h(
              "tr",
              {},
              headerFor("t", `${base}.points[0][0]`),
              headerFor("p/p_max", `${base}.points[0][1]`),
              h("th", {}, ""),
            ),
          ),
          h(
            "tbody",
            {},
            points.map((pt, j) =>
              h(
                "tr",
                { dataset: { path: `${base}.points[${j}]` } },
                h(
                  "td",
                  {},
                  field(`${base}.points[${j}][0]`, "num", {
                    label: labelFor(`${name} point ${j + 1} time`, `${base}.points[${j}][0]`),
                    class: "w-num",
                    after: refreshFillPreview,
                  }),
                ),
                h(
                  "td",
                  {},
                  field(`${base}.points[${j}][1]`, "num", {
                    label: `${name} point ${j + 1} fraction`,
                    class: "w-num",
                    after: refreshFillPreview,
                  }),
                ),
                h(
                  "td",
                  {},
                  removeButton(`remove point ${j + 1} of ${name}`, () => {
                    points.splice(j, 1);
                    changed({
                      structural: true,
                      focus: pointInput(Math.min(j, points.length - 1)),
                    });
                  }),
                ),
              ),
            ),
          ),
        ),
      ),
      h(
        "div",
        { class: "csv-box" },
        paste,
        h(
          "div",
          { class: "row-actions" },
          h(
            "button",
            {
              type: "button",
              dataset: { usePaste: name },
              // a failed read leaves the keyboard in the box to correct it, else on the button
              onclick: () =>
                applyCsv(name, paste.value, "pasted text", (root) =>
                  state.csvNotes[name].errors.length
                    ? inCard("[data-csv-paste]")(root)
                    : inCard("[data-use-paste]")(root),
                ),
            },
            "Use pasted CSV",
          ),
          h(
            "label",
            { class: "button", for: upload.id, tabindex: "0", onkeydown: keyClick },
            "Upload CSV…",
          ),
          upload,
          h(
            "button",
            {
              type: "button",
              dataset: { addPoint: name },
              onclick: () => {
                points.push(points.length ? [Number(points[points.length - 1][0]) + 1, 1] : [0, 0]);
                changed({ structural: true, focus: pointInput(points.length - 1) });
              },
            },
            "Add point",
          ),
          h(
            "button",
            {
              type: "button",
              class: "ghost",
              onclick: () => {
                paste.value = fillCurveToCsv(points);
                state.csvText[name] = paste.value;
              },
            },
            "Copy to box",
          ),
        ),
        note
          ? h(
              "div",
              { class: note.errors.length ? "error-text" : "hint", dataset: { csvNote: name } },
              note.errors.length
                ? note.errors.join("; ")
                : `${note.source}: ${note.notes.join("; ") || "read"}`,
            )
          : null,
      ),
    ),
  );
}

/** "paper: 250": the field's value in the schema's example, the seed paper's train. */
function paperHint(path) {
  const value = getPath(example(), parsePath(path));
  return value === undefined || value === null ? "" : `paper: ${value}`;
}

function refreshFillPreview() {
  const el = state.root && state.root.querySelector("#plot-fill-preview");
  if (el) plotFillCurves(el, state.consist.brake_system.fill_curves || {});
}

function brakeCard() {
  const bs = state.consist.brake_system;
  const names = curveNames();
  return h(
    "section",
    { class: "card", id: "brakes-card", "aria-labelledby": "brakes-title" },
    h(
      "div",
      { class: "card-head" },
      h("h2", { id: "brakes-title" }, "Brake system"),
      h(
        "span",
        { class: "hint" },
        "vehicle i starts at t_i = brake start + d_i / wave speed; B_i = B_max · φ(t − t_i) (MODEL.md §3)",
      ),
    ),
    h(
      "div",
      { class: "form-row" },
      labelled(
        labelFor("Wave speed", "brake_system.wave_speed_m_s"),
        field("brake_system.wave_speed_m_s", "num", { class: "w-num", id: "wave-speed" }),
        paperHint("brake_system.wave_speed_m_s"),
      ),
      labelled(
        "Brake valve vehicle #",
        field("brake_system.valve_vehicle", "int", { class: "w-int" }),
      ),
      labelled(
        "Default fill curve",
        field("brake_system.default_fill_curve", "select-null", {
          options: [["", "(none)"], ...names.map((n) => [n, n])],
          structural: true,
        }),
      ),
    ),
    h(
      "div",
      { class: "split" },
      h(
        "div",
        { dataset: { path: "brake_system.fill_curves" } },
        h(
          "h3",
          {},
          "Fill curves ",
          h(
            "span",
            { class: "hint" },
            "cylinder pressure p/p_max vs seconds since the distributor started",
          ),
        ),
        names.map((name, k) => curveCard(name, k)),
        h(
          "div",
          { class: "toolbar" },
          h(
            "button",
            {
              type: "button",
              id: "add-curve",
              onclick: () => {
                let k = names.length + 1;
                while (state.consist.brake_system.fill_curves[`curve ${k}`]) k += 1;
                state.consist.brake_system.fill_curves[`curve ${k}`] = newFillCurve();
                if (!bs.default_fill_curve) bs.default_fill_curve = `curve ${k}`;
                changed({ structural: true });
              },
            },
            "Add curve",
          ),
        ),
      ),
      h("div", {
        class: "plot small",
        id: "plot-fill-preview",
        role: "img",
        "aria-label": "fill curve preview",
      }),
    ),
  );
}

// how the scenario's end choices read; the choices themselves are the schema's
const END_NAMES = { standstill: "at standstill", duration: "after a duration" };

function scenarioCard() {
  const s = state.consist.scenario;
  const gradient = s.track.gradient;
  return h(
    "section",
    { class: "card", id: "scenario-card", "aria-labelledby": "scenario-title" },
    h("div", { class: "card-head" }, h("h2", { id: "scenario-title" }, "Scenario and solver")),
    h(
      "div",
      { class: "form-row" },
      labelled(
        labelFor("Initial speed", "scenario.initial_speed_kmh"),
        field("scenario.initial_speed_kmh", "num", { class: "w-num", id: "initial-speed" }),
      ),
      labelled(
        labelFor("Brake start", "scenario.brake_start_s"),
        field("scenario.brake_start_s", "num", { class: "w-num" }),
      ),
      labelled(
        "End",
        field("scenario.end", "select", {
          options: choices("scenario.end", END_NAMES),
          structural: true,
          id: "scenario-end",
        }),
      ),
      labelled(
        labelFor("Duration", "scenario.duration_s"),
        field("scenario.duration_s", "num?", {
          class: "w-num",
          id: "duration",
          disabled: s.end !== "duration",
          placeholder: s.end === "duration" ? "" : "n/a",
        }),
      ),
      labelled(
        labelFor("Max duration", "scenario.max_duration_s"),
        field("scenario.max_duration_s", "num", { class: "w-num" }),
      ),
      labelled(
        labelFor("Output every", "scenario.output_interval_s"),
        field("scenario.output_interval_s", "num", { class: "w-num" }),
      ),
      labelled("Solver", field("solver.method", "select", { options: choices("solver.method") })),
      labelled("rtol", field("solver.rtol", "num", { class: "w-num" })),
    ),
    h(
      "div",
      { class: "split" },
      h(
        "div",
        {},
        h(
          "h3",
          {},
          "Gradient profile ",
          h(
            "span",
            { class: "hint" },
            "positive uphill; from_m is measured from the train's front at t = 0, ahead positive",
          ),
        ),
        h(
          "div",
          { class: "table-scroll", dataset: { path: "scenario.track.gradient" } },
          h(
            "table",
            { class: "grid compact", id: "gradient-table" },
            h(
              "thead",
              {},
              h(
                "tr",
                {},
                headerFor("from", "scenario.track.gradient[0].from_m"),
                headerFor("gradient", "scenario.track.gradient[0].permille"),
                h("th", {}, ""),
              ),
            ),
            h(
              "tbody",
              {},
              gradient.map((seg, j) =>
                h(
                  "tr",
                  { dataset: { path: `scenario.track.gradient[${j}]` } },
                  h(
                    "td",
                    {},
                    field(`scenario.track.gradient[${j}].from_m`, "num", {
                      label: labelFor(`segment ${j + 1} from`, "scenario.track.gradient[0].from_m"),
                      class: "w-num",
                      after: refreshGradientPreview,
                    }),
                  ),
                  h(
                    "td",
                    {},
                    field(`scenario.track.gradient[${j}].permille`, "num", {
                      label: labelFor(
                        `segment ${j + 1} gradient`,
                        "scenario.track.gradient[0].permille",
                      ),
                      class: "w-num",
                      after: refreshGradientPreview,
                    }),
                  ),
                  h(
                    "td",
                    {},
                    removeButton(
                      `remove gradient segment ${j + 1}`,
                      () => {
                        gradient.splice(j, 1);
                        const next = `scenario.track.gradient[${Math.min(j, gradient.length - 1)}].from_m`;
                        changed({ structural: true, focus: (root) => inputAt(root, next) });
                      },
                      gradient.length <= 1,
                    ),
                  ),
                ),
              ),
            ),
          ),
        ),
        h(
          "div",
          { class: "toolbar" },
          h(
            "button",
            {
              type: "button",
              id: "add-gradient",
              onclick: () => {
                // a new segment (the schema's sample) starts 1 km past the last one
                const last = gradient[gradient.length - 1];
                const from = (Number(last && last.from_m) || 0) + 1000;
                gradient.push({ ...newGradientSegment(), from_m: from });
                changed({ structural: true });
              },
            },
            "Add segment",
          ),
        ),
      ),
      h("div", {
        class: "plot small",
        id: "plot-gradient-preview",
        role: "img",
        "aria-label": "gradient profile preview",
      }),
    ),
  );
}

function refreshGradientPreview() {
  const el = state.root && state.root.querySelector("#plot-gradient-preview");
  if (el) plotGradient(el, state.consist.scenario.track.gradient || []);
}

// ------------------------------------------------------------------ actions

async function loadPreset(name) {
  try {
    setConsist(await api.preset(name));
    toast(`Loaded preset ${name}`);
  } catch (err) {
    toast(`Could not load preset ${name}: ${err.message}`, "error");
  }
}

let onSubmitted = null;

async function runConsist() {
  const button = state.root.querySelector("#run-button");
  button.disabled = true;
  try {
    // Checked first (POST /validate answers 200 either way), so that a train with
    // mistakes is shown its problems without a rejected request in the browser's console.
    const consist = clone(state.consist);
    const report = await api.validate(consist);
    checkSeq += 1; // this answer is the newest: a check still on its way is dropped
    applyReport(report);
    if (!report.valid) {
      notifyRejected(report.detail.length);
      return;
    }
    const run = await api.submit(consist); // the check above cleared the errors shown
    markLoaded();
    const count = report.warnings.length;
    const warned = count ? ` (${count} warning(s): see its result)` : "";
    toast(
      (run.cached ? "Same train already computed: reusing the stored result" : "Run submitted") +
        warned,
    );
    if (onSubmitted) onSubmitted(run);
  } catch (err) {
    if (err instanceof ApiError && err.status === 422 && Array.isArray(err.detail)) {
      showErrors(err.detail); // the limits changed between the check and the submit
      notifyRejected(err.detail.length);
    } else {
      toast(`Could not submit: ${err.message}`, "error");
    }
  } finally {
    button.disabled = false;
  }
}

function notifyRejected(count) {
  state.root.querySelector("#editor-errors").scrollIntoView({ block: "nearest" });
  toast(`The service rejected the train: ${count} problem(s), shown next to the fields`, "error");
}

// ------------------------------------------------------------------ rendering

/** Draw the editor anew; the focus stays on the same field, or moves where `focus(root)` says
 * (the row that replaced a removed one, say), so that the keyboard never falls to <body>. */
function render({ focus = null } = {}) {
  const root = state.root;
  const focused = document.activeElement;
  const focusPath = focused && focused.dataset ? focused.dataset.path : null;
  const focusId = focused && focused.id;
  const scroll = window.scrollY;
  clear(root);
  root.append(toolbar(), vehiclesCard(), couplingsCard(), brakeCard(), scenarioCard());
  updateStats();
  updateSelectionButtons();
  applyErrors();
  renderErrorSummary();
  renderWarnings();
  refreshFillPreview();
  refreshGradientPreview();
  const again =
    (focus && focus(root)) ||
    (focusPath && inputAt(root, focusPath)) ||
    (focusId && root.querySelector(`#${CSS.escape(focusId)}`));
  if (again && again.focus) again.focus({ preventScroll: true });
  window.scrollTo(0, scroll);
}

/** Mount the editor into `root`; `submitted(run)` is called after a successful POST. */
export async function mountEditor(root, { submitted }) {
  state.root = root;
  onSubmitted = submitted;
  try {
    const listed = await api.presets();
    state.presets = normalisePresetList(listed);
  } catch (err) {
    state.presets = [];
    toast(`Could not list presets: ${err.message}`, "error");
  }
  if (!state.consist) {
    const draft = loadDraft();
    if (draft) {
      // a reload keeps the draft's edits: they still ask before they are replaced
      const loaded = storedLoaded();
      setConsist(draft);
      if (loaded) {
        state.loaded = loaded;
        localStorage.setItem(LOADED_KEY, loaded);
      }
    } else if (state.presets.some((p) => p.name === "paper")) {
      try {
        setConsist(await api.preset("paper"));
      } catch {
        setConsist(emptyConsist());
      }
    } else setConsist(emptyConsist());
  }
  render();
  scheduleCheck();
}

export function rerender() {
  if (state.root) render();
}

/** GET /presets may list names, or objects with a name (and a title/description). */
function normalisePresetList(listed) {
  const items = Array.isArray(listed)
    ? listed
    : listed.items || listed.presets || Object.keys(listed);
  return items.map((p) =>
    typeof p === "string"
      ? { name: p, title: "" }
      : { name: p.name, title: p.title || p.description || p.consist_name || "" },
  );
}
