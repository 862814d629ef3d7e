// The Studies page, building a study (issue #12): the current train as the base, the
// parameters picked from the consist's schema (units, bounds), values / a range / a
// distribution for each, the design and its size, the outputs and limits, the number of runs
// before starting, and the service's 422s next to the fields they name.

import { api } from "./api.js";
import { clear, h, toast } from "./dom.js";
import { describePath, detailPath, formatPath, normalise } from "./model.js";
import {
  clean,
  fieldInfo,
  fromShown,
  nodeAt,
  rangeText,
  shownBounds,
  shownUnitOf,
  toShown,
} from "./schema.js";

const DRAFT_KEY = "ltdsim.draft"; // the editor's draft (web/js/editor.js): the current train
const BUILD_KEY = "ltdsim.studyDraft"; // this form, kept over a reload

export const DESIGNS = [
  ["grid", "full grid (every combination of the values)"],
  ["random", "random (seeded)"],
  ["lhs", "Latin hypercube"],
  ["sobol", "Sobol' (sensitivity: first and total order)"],
  ["morris", "Morris (sensitivity: μ*, σ)"],
];
const DISTRIBUTIONS = {
  uniform: ["low", "high"],
  normal: ["mean", "sd"],
  truncnormal: ["mean", "sd", "low", "high"],
  lognormal: ["mean_log", "sd_log"],
  choice: ["values", "weights"],
};
// the parameters of a distribution that are not in the field's unit
const UNITLESS = new Set(["mean_log", "sd_log", "weights"]);

/** A run's scalar outputs (engine.studies.run_row) with their units. */
export const OUTPUTS = [
  ["max_compression_kn", "max compression", "kN"],
  ["max_tension_kn", "max tension", "kN"],
  ["max_deceleration_m_s2", "max deceleration", "m/s²"],
  ["stopping_distance_m", "stopping distance", "m"],
  ["max_stroke_mm", "max stroke", "mm"],
  ["stopping_time_s", "stopping time", "s"],
  ["energy_balance_residual", "energy balance residual", "-"],
];
const DEFAULT_OUTPUTS = OUTPUTS.slice(0, 4).map(([key]) => key);

/** The study's limits: [key, label, unit, the consist's `limits` field it is prefilled from].
 * Jerk is in the contract but not computed without series (engine.studies: must be null). */
export const LIMITS = [
  ["compression_kn", "admissible compression", "kN", "compression_kn"],
  ["tension_kn", "coupler tension strength", "kN", "tension_kn"],
  ["stroke_mm", "buffer stroke", "mm", null],
  ["deceleration_m_s2", "deceleration", "m/s²", null],
];

export function outputLabel(key) {
  const found = OUTPUTS.find(([k]) => k === key);
  return found ? `${found[1]} [${found[2]}]` : key;
}
export function outputUnit(key) {
  const found = OUTPUTS.find(([k]) => k === key);
  return found ? found[2] : "";
}

// ------------------------------------------------------------------ the fields one can vary

/** The numeric fields under `parts` of the schema, each as its path parts. */
function numericLeaves(parts, depth = 0) {
  const node = nodeAt(parts);
  if (!node) return [];
  if ((node.type === "number" || node.type === "integer") && !node.enum) return [parts];
  if (!node.properties || depth > 4) return [];
  return Object.keys(node.properties).flatMap((key) =>
    key === "schema_version" ? [] : numericLeaves([...parts, key], depth + 1),
  );
}

let fieldCache = null;

/**
 * What a study can vary: every numeric field of a vehicle (addressed over a range of
 * vehicles) and of the default coupling, the brake system, the scenario and the solver,
 * with the schema's unit and bounds, and the points of the train's fill curves (time and
 * p/p_max). {id, parts (the schema's), vehicle, label}.
 */
export function variableFields() {
  fieldCache ??= schemaFields();
  return [...fieldCache, ...curvePoints()];
}

function schemaFields() {
  const out = [];
  for (const parts of numericLeaves(["vehicles", 0])) {
    const rest = parts.slice(2);
    out.push({
      id: `vehicles.${formatPath(rest)}`,
      parts,
      rest,
      vehicle: true,
      label: `Vehicles · ${describePath(rest, null, { shown: true })}`,
    });
  }
  for (const root of [["couplings", "default"], ["brake_system"], ["scenario"], ["solver"]]) {
    out.push(...numericLeaves(root).map(trainField));
  }
  return out;
}

/** A field of the train as a whole (not per vehicle), addressed by its JSON path. */
function trainField(parts) {
  return {
    id: formatPath(parts),
    parts,
    vehicle: false,
    label: describePath(parts, null, { shown: true }),
  };
}

/** The base train's fill-curve points, each coordinate a field (names that are plain
 * identifiers: the engine's paths do not quote a key). */
function curvePoints() {
  const curves = (base && base.brake_system && base.brake_system.fill_curves) || {};
  const out = [];
  for (const [name, curve] of Object.entries(curves)) {
    if (!/^[A-Za-z_][A-Za-z0-9_]*$/.test(name) || !curve || !Array.isArray(curve.points)) continue;
    curve.points.forEach((_, i) => {
      for (const axis of [0, 1]) {
        out.push(trainField(["brake_system", "fill_curves", name, "points", i, axis]));
      }
    });
  }
  return out;
}

function fieldById(id) {
  return variableFields().find((f) => f.id === id) || null;
}

// ------------------------------------------------------------------ the form's state

function currentTrain() {
  try {
    const text = localStorage.getItem(DRAFT_KEY);
    return text ? JSON.parse(text) : null;
  } catch {
    return null;
  }
}

function newParameter() {
  return {
    field: "brake_system.wave_speed_m_s",
    vehicles: "all", // "all" or "range"
    from: 1,
    to: 1,
    perVehicle: false,
    spec: "values", // "values", "range" or "distribution"
    values: "",
    low: "",
    high: "",
    dist: { kind: "normal", mean: "", sd: "", low: "", high: "", mean_log: "", sd_log: "" },
  };
}

function defaultLimits(consist) {
  const limits = {};
  const sources = {};
  for (const [key, , , from] of LIMITS) {
    if (!from) {
      limits[key] = "";
      sources[key] = "";
      continue;
    }
    const given = consist && consist.limits && consist.limits[from];
    const info = fieldInfo(["limits", from]);
    const value = given ?? (info ? info.default : undefined);
    limits[key] = value === undefined || value === null ? "" : String(value);
    // worded as engine.studies words a limit it takes from the base consist
    const why = info && info.description ? info.description : "";
    sources[key] = `base consist limits.${from}: ${why}`;
  }
  return { limits, sources };
}

function freshForm(consist) {
  const { limits, sources } = defaultLimits(consist);
  return {
    name: consist && consist.name ? `study of ${consist.name}`.slice(0, 200) : "study",
    parameters: [],
    design: "grid",
    samples: "64",
    seed: "1",
    outputs: [...DEFAULT_OUTPUTS],
    limits,
    sources,
    makeup: newMakeup(consist),
  };
}

/** The train make-up variation: none, a shuffle of vehicles a..b, locomotive positions. */
function newMakeup(consist) {
  const n = consist && Array.isArray(consist.vehicles) ? consist.vehicles.length : 1;
  return { kind: "none", from: Math.min(2, n), to: n, positions: `1, ${n}` };
}

function makeupJson(m) {
  if (!m || m.kind === "none") return null;
  if (m.kind === "shuffle") return { shuffle: { vehicles: `${m.from}..${m.to}` } };
  return { locomotive_position: numberList(m.positions) };
}

let form = null;
let base = null; // the consist the study varies

function saveForm() {
  try {
    localStorage.setItem(BUILD_KEY, JSON.stringify(form));
  } catch {
    /* storage full or disabled: the form still works */
  }
}

function loadForm() {
  try {
    const saved = JSON.parse(localStorage.getItem(BUILD_KEY) || "null");
    return saved && Array.isArray(saved.parameters) ? saved : null;
  } catch {
    return null;
  }
}

// ------------------------------------------------------------------ from the form to JSON

/**
 * A typed list of numbers: "200, 250 300" -> [200, 250, 300]; with a semicolon anywhere the
 * semicolons separate and a comma is a decimal comma ("0,09; 0,11" -> [0.09, 0.11]), as a
 * spreadsheet in a comma-decimal locale copies. What is not a number stays NaN (posted as
 * null), so the service names the item.
 */
function numberList(text) {
  const raw = String(text);
  const items = raw.includes(";")
    ? raw.split(";").map((item) => item.trim().replace(",", "."))
    : raw.split(/[\s,]+/);
  return items.filter(Boolean).map(Number);
}

/** A typed number; blank is NaN (posted as null, which the service names), not Number's 0. */
function typed(text) {
  const t = String(text ?? "").trim();
  return t === "" ? NaN : Number(t);
}

function vehicleCount() {
  return base && Array.isArray(base.vehicles) ? base.vehicles.length : 0;
}

/** The study path of a parameter row: vehicles[*].mass_t, vehicles[2..11].brake.delay_s. */
export function parameterPath(p) {
  const field = fieldById(p.field);
  if (!field) return p.field;
  if (!field.vehicle) return formatPath(field.parts);
  const range = p.vehicles === "all" ? "*" : `${p.from}..${p.to}`;
  return `vehicles[${range}].${formatPath(field.rest)}`;
}

function toJson(value, field) {
  return Number.isFinite(value) ? fromShown(value, field.parts) : value;
}

function parameterJson(p) {
  const field = fieldById(p.field);
  const out = { path: parameterPath(p) };
  if (!field) return out;
  if (p.spec === "values") out.values = numberList(p.values).map((v) => toJson(v, field));
  else if (p.spec === "range") {
    out.range = [toJson(typed(p.low), field), toJson(typed(p.high), field)];
  } else {
    const dist = { kind: p.dist.kind };
    for (const key of DISTRIBUTIONS[p.dist.kind]) {
      const text = p.dist[key] ?? "";
      if (key === "values") dist.values = numberList(text).map((v) => toJson(v, field));
      else if (key === "weights") {
        if (String(text).trim()) dist.weights = numberList(text);
      } else if (UNITLESS.has(key)) dist[key] = typed(text);
      else dist[key] = toJson(typed(text), field); // sd too: the unit's factor is linear
    }
    out.distribution = dist;
  }
  if (field.vehicle && p.perVehicle) out.per_vehicle = true;
  return out;
}

/** The study JSON of the form (study-contract.md): what Start posts. */
export function studyJson() {
  const limits = {};
  const sources = {};
  for (const [key] of LIMITS) {
    const text = String(form.limits[key] ?? "").trim();
    limits[key] = text === "" ? null : typed(text);
    if (text !== "" && String(form.sources[key] || "").trim()) sources[key] = form.sources[key];
  }
  limits.sources = sources;
  // a blank seed: the service draws one and stores it with the study
  const seed = typed(form.seed);
  const design = { kind: form.design, seed: Number.isFinite(seed) ? seed : null };
  design.samples = form.design === "grid" ? null : typed(form.samples);
  return {
    schema_version: 1,
    name: form.name,
    kind: "sample",
    base,
    parameters: form.parameters.map(parameterJson),
    makeup: makeupJson(form.makeup),
    design,
    outputs: form.outputs,
    limits,
  };
}

/**
 * The number of runs the design makes (as engine.studies counts them): grid = the product
 * of the value counts; sobol = N·(2D+2); morris = r·(D+1); random and lhs = N. {runs, note}.
 */
export function runCount(f = form) {
  const params = f.parameters;
  const makeup = (f.makeup && f.makeup.kind) || "none";
  // the locomotive's positions are one more column of the design (a factor of its own)
  const positions = makeup === "locomotive_position" ? numberList(f.makeup.positions).length : 0;
  if (!params.length && makeup === "none")
    return { runs: null, note: "add a parameter to vary (or a make-up)" };
  if (makeup === "shuffle" && ["grid", "sobol", "morris"].includes(f.design))
    return { runs: null, note: "a shuffle is random: use the random or LHS design" };
  if (f.design === "grid") {
    if (params.some((p) => p.spec !== "values"))
      return { runs: null, note: "a grid needs a list of values for every parameter" };
    if (params.some((p) => p.perVehicle && (fieldById(p.field) || {}).vehicle))
      return { runs: null, note: "a grid takes one value for all vehicles: untick per vehicle" };
    const counts = params.map((p) => numberList(p.values).length);
    if (positions) counts.push(positions);
    return { runs: counts.reduce((n, c) => n * c, 1), note: counts.join(" × ") };
  }
  const n = Number(f.samples);
  if (!Number.isInteger(n) || n < 1) return { runs: null, note: "enter the design's size N" };
  // D counts parameters: a per-vehicle parameter's columns are one factor (SALib groups)
  const d = params.length + (positions ? 1 : 0);
  if (f.design === "sobol") return { runs: n * (2 * d + 2), note: `N·(2D+2), D = ${d}` };
  if (f.design === "morris") return { runs: n * (d + 1), note: `r·(D+1), D = ${d}` };
  return { runs: n, note: "N" };
}

// ------------------------------------------------------------------ the form

const ids = { count: "study-run-count" };
let root = null;
let onStarted = null;

function input(attrs) {
  return h("input", { autocomplete: "off", ...attrs });
}

function numberInput(parts, value, attrs) {
  const b = parts ? shownBounds(parts) : {};
  return input({
    type: "number",
    step: b.integer ? 1 : "any",
    min: b.min,
    max: b.max,
    value,
    class: "w-num",
    ...attrs,
  });
}

function changed({ redraw = false } = {}) {
  saveForm();
  if (redraw) render();
  else updateCount();
}

function fieldSelect(p, k) {
  const fields = variableFields();
  return h(
    "select",
    {
      "aria-label": `parameter ${k + 1}: field`,
      dataset: { path: `parameters[${k}].path` },
      class: "study-field",
      onchange: (e) => {
        p.field = e.target.value;
        changed({ redraw: true });
      },
    },
    fields.map((f) => h("option", { value: f.id, selected: f.id === p.field }, f.label)),
  );
}

/** The first or last vehicle (1-based) a vehicle parameter addresses. */
function vehicleNumber(p, k, key, word) {
  return numberInput(null, p[key], {
    "aria-label": `parameter ${k + 1}: ${word}`,
    min: 1,
    max: vehicleCount(),
    step: 1,
    class: `w-int study-${key}`,
    oninput: (e) => {
      p[key] = Number(e.target.value);
      changed();
    },
  });
}

function vehicleControls(p, k) {
  const n = vehicleCount();
  const range = h(
    "span",
    { class: "study-range", hidden: p.vehicles === "all" },
    " ",
    vehicleNumber(p, k, "from", "first vehicle"),
    " .. ",
    vehicleNumber(p, k, "to", "last vehicle"),
  );
  return h(
    "span",
    { class: "study-vehicles" },
    h(
      "select",
      {
        "aria-label": `parameter ${k + 1}: vehicles`,
        class: "study-vehicle-select",
        onchange: (e) => {
          p.vehicles = e.target.value;
          if (p.vehicles === "range" && p.to < p.from) p.to = n;
          changed({ redraw: true });
        },
      },
      h("option", { value: "all", selected: p.vehicles === "all" }, `all ${n} vehicles`),
      h("option", { value: "range", selected: p.vehicles === "range" }, "vehicles a..b"),
    ),
    range,
    h(
      "label",
      { class: "inline", title: "each vehicle draws its own value instead of one for all" },
      input({
        type: "checkbox",
        class: "study-per-vehicle",
        dataset: { path: `parameters[${k}].per_vehicle` },
        checked: p.perVehicle,
        onchange: (e) => {
          p.perVehicle = e.target.checked;
          changed();
        },
      }),
      " per vehicle",
    ),
  );
}

function textValue(p, key, k, path, label, unitParts) {
  return input({
    type: "text",
    class: "study-values",
    "aria-label": `parameter ${k + 1}: ${label}`,
    dataset: { path },
    value: p[key],
    placeholder: unitParts ? `e.g. 1, 2, 3 ${shownUnitOf(unitParts)}` : "",
    oninput: (e) => {
      p[key] = e.target.value;
      changed();
    },
  });
}

function specControls(p, k, field) {
  const parts = field ? field.parts : null;
  const kind = h(
    "select",
    {
      "aria-label": `parameter ${k + 1}: how it varies`,
      class: "study-spec",
      dataset: { path: `parameters[${k}]` },
      onchange: (e) => {
        p.spec = e.target.value;
        changed({ redraw: true });
      },
    },
    h("option", { value: "values", selected: p.spec === "values" }, "values"),
    h("option", { value: "range", selected: p.spec === "range" }, "range"),
    h("option", { value: "distribution", selected: p.spec === "distribution" }, "distribution"),
  );
  const body = [];
  if (p.spec === "values") {
    body.push(textValue(p, "values", k, `parameters[${k}].values`, "values", parts));
  } else if (p.spec === "range") {
    for (const [key, word] of [
      ["low", "from"],
      ["high", "to"],
    ]) {
      body.push(
        h(
          "label",
          { class: "inline" },
          `${word} `,
          numberInput(parts, p[key], {
            "aria-label": `parameter ${k + 1}: range ${word}`,
            dataset: { path: `parameters[${k}].range` },
            oninput: (e) => {
              p[key] = e.target.value;
              changed();
            },
          }),
        ),
      );
    }
  } else {
    body.push(
      h(
        "select",
        {
          "aria-label": `parameter ${k + 1}: distribution`,
          class: "study-dist",
          dataset: { path: `parameters[${k}].distribution.kind` },
          onchange: (e) => {
            p.dist.kind = e.target.value;
            changed({ redraw: true });
          },
        },
        Object.keys(DISTRIBUTIONS).map((d) =>
          h("option", { value: d, selected: p.dist.kind === d }, d),
        ),
      ),
    );
    for (const key of DISTRIBUTIONS[p.dist.kind]) {
      const path = `parameters[${k}].distribution.${key}`;
      const control =
        key === "values" || key === "weights"
          ? input({
              type: "text",
              class: "study-values",
              dataset: { path },
              "aria-label": `parameter ${k + 1}: ${key}`,
              value: p.dist[key] || "",
              placeholder: key === "weights" ? "optional, e.g. 1, 2" : "e.g. 1, 2, 3",
              oninput: (e) => {
                p.dist[key] = e.target.value;
                changed();
              },
            })
          : numberInput(UNITLESS.has(key) || key === "sd" ? null : parts, p.dist[key] ?? "", {
              dataset: { path },
              "aria-label": `parameter ${k + 1}: ${key}`,
              oninput: (e) => {
                p.dist[key] = e.target.value;
                changed();
              },
            });
      body.push(h("label", { class: "inline" }, `${key.replace("_", " ")} `, control));
    }
  }
  return [kind, " ", body];
}

function parameterRow(p, k) {
  const field = fieldById(p.field);
  const unit = field ? shownUnitOf(field.parts) : "";
  const range = field ? rangeText(field.parts) : "";
  const current = field ? currentValues(field, p) : null;
  return h(
    "tr",
    { class: "study-parameter", dataset: { index: k } },
    h("td", { class: "num" }, String(k + 1)),
    h(
      "td",
      {},
      fieldSelect(p, k),
      h(
        "div",
        { class: "hint" },
        [
          unit ? `in ${unit}` : "",
          range ? `accepts ${range}` : "",
          current !== null ? `the train has ${current}` : "",
        ]
          .filter(Boolean)
          .join(" · "),
      ),
    ),
    h("td", {}, field && field.vehicle ? vehicleControls(p, k) : h("span", { class: "hint" }, "—")),
    h("td", { class: "study-spec-cell" }, specControls(p, k, field)),
    h(
      "td",
      { class: "actions" },
      h(
        "button",
        {
          type: "button",
          class: "icon",
          title: "remove this parameter",
          "aria-label": `remove parameter ${k + 1}`,
          onclick: () => {
            form.parameters.splice(k, 1);
            changed({ redraw: true });
          },
        },
        "✕",
      ),
    ),
  );
}

/** The base train's value of the field (its range over the addressed vehicles), shown. */
function currentValues(field, p) {
  const read = (parts) => {
    let cur = base;
    for (const part of parts) cur = cur && typeof cur === "object" ? cur[part] : undefined;
    return typeof cur === "number" ? clean(toShown(cur, field.parts)) : null;
  };
  if (!field.vehicle) return read(field.parts);
  const n = vehicleCount();
  const from = p.vehicles === "all" ? 1 : Math.max(1, Number(p.from) || 1);
  const to = p.vehicles === "all" ? n : Math.min(n, Number(p.to) || n);
  const found = [];
  for (let k = from; k <= to; k += 1) {
    const v = read(["vehicles", k - 1, ...field.rest]);
    if (v !== null) found.push(v);
  }
  if (!found.length) return null;
  const lo = Math.min(...found);
  const hi = Math.max(...found);
  return lo === hi ? String(lo) : `${lo} to ${hi}`;
}

function limitsTable() {
  return h(
    "table",
    { class: "grid compact", id: "study-limits", dataset: { path: "limits" } },
    h("thead", {}, h("tr", {}, h("th", {}, "limit"), h("th", {}, "value"), h("th", {}, "source"))),
    h(
      "tbody",
      {},
      LIMITS.map(([key, label, unit]) =>
        h(
          "tr",
          {},
          h("td", {}, `${label} [${unit}]`),
          h(
            "td",
            {},
            input({
              type: "number",
              step: "any",
              class: "w-num",
              id: `study-limit-${key}`,
              dataset: { path: `limits.${key}` },
              placeholder: "none",
              value: form.limits[key],
              oninput: (e) => {
                form.limits[key] = e.target.value;
                changed();
              },
            }),
          ),
          h(
            "td",
            {},
            input({
              type: "text",
              class: "study-source",
              id: `study-source-${key}`,
              dataset: { path: `limits.sources.${key}` },
              value: form.sources[key],
              placeholder: "where the value comes from (standard, clause)",
              oninput: (e) => {
                form.sources[key] = e.target.value;
                changed();
              },
            }),
          ),
        ),
      ),
    ),
  );
}

function makeupControls() {
  form.makeup ??= newMakeup(base);
  const m = form.makeup;
  const n = vehicleCount();
  const number = (key, label) =>
    input({
      type: "number",
      min: 1,
      max: n,
      step: 1,
      class: "w-int",
      id: `study-makeup-${key}`,
      "aria-label": label,
      value: m[key],
      oninput: (e) => {
        m[key] = Number(e.target.value);
        changed();
      },
    });
  let detail = null;
  if (m.kind === "shuffle") {
    detail = h(
      "span",
      { dataset: { path: "makeup.shuffle" } },
      "vehicles ",
      number("from", "first vehicle shuffled"),
      " .. ",
      number("to", "last vehicle shuffled"),
      h("span", { class: "hint" }, " each run a random order of these vehicles"),
    );
  } else if (m.kind === "locomotive_position") {
    detail = h(
      "span",
      {},
      "positions ",
      input({
        type: "text",
        class: "study-values",
        id: "study-makeup-positions",
        dataset: { path: "makeup.locomotive_position" },
        value: m.positions,
        placeholder: `e.g. 1, ${n}`,
        oninput: (e) => {
          m.positions = e.target.value;
          changed();
        },
      }),
      h("span", { class: "hint" }, ` the locomotive at each of these places (1 to ${n})`),
    );
  }
  return [
    h("h3", {}, "Train make-up"),
    h(
      "div",
      { class: "toolbar", dataset: { path: "makeup" } },
      h(
        "select",
        {
          id: "study-makeup",
          "aria-label": "train make-up variation",
          onchange: (e) => {
            m.kind = e.target.value;
            changed({ redraw: true });
          },
        },
        [
          ["none", "as the train is"],
          ["shuffle", "shuffle the wagon order"],
          ["locomotive_position", "move the locomotive"],
        ].map(([key, label]) => h("option", { value: key, selected: m.kind === key }, label)),
      ),
      detail,
    ),
  ];
}

function updateCount() {
  const el = root && root.querySelector(`#${ids.count}`);
  if (!el) return;
  const { runs, note } = runCount();
  el.textContent = runs === null ? note : `${runs} runs · ${note}`;
  el.dataset.runs = runs === null ? "" : String(runs);
  const samples = root.querySelector("#study-samples-row");
  if (samples) samples.hidden = form.design === "grid";
}

function render() {
  clear(root);
  const n = vehicleCount();
  const fields = variableFields();
  root.append(
    h(
      "section",
      { class: "card", id: "study-builder" },
      h(
        "div",
        { class: "card-head" },
        h("h2", {}, "New study"),
        h(
          "span",
          { class: "hint", id: "study-base" },
          `from the current train: ${base.name || "unnamed"} (${n} vehicles)`,
        ),
        h("span", { class: "spacer" }),
        h(
          "button",
          {
            type: "button",
            id: "study-reset",
            title: "the train now in the editor, and a new form",
            onclick: () => {
              base = normalise(currentTrain() || base);
              form = freshForm(base);
              form.baseJson = JSON.stringify(base);
              changed({ redraw: true });
            },
          },
          "Start over from the editor's train",
        ),
      ),
      h("div", { class: "error-summary", id: "study-errors", hidden: true }),
      h(
        "div",
        { class: "form-row" },
        h(
          "label",
          { class: "field" },
          h("span", { class: "label" }, "Name"),
          input({
            type: "text",
            id: "study-name",
            dataset: { path: "name" },
            value: form.name,
            size: 40,
            oninput: (e) => {
              form.name = e.target.value;
              changed();
            },
          }),
        ),
      ),
      h("h3", {}, "Parameters"),
      h(
        "table",
        { class: "grid", id: "study-parameters" },
        h(
          "thead",
          {},
          h(
            "tr",
            {},
            h("th", {}, "#"),
            h("th", {}, "field"),
            h("th", {}, "vehicles"),
            h("th", {}, "values, range or distribution (in the field's unit)"),
            h("th", {}, ""),
          ),
        ),
        h("tbody", {}, form.parameters.map(parameterRow)),
      ),
      h(
        "div",
        { class: "toolbar" },
        h(
          "button",
          {
            type: "button",
            id: "study-add-parameter",
            dataset: { path: "parameters" },
            disabled: !fields.length,
            onclick: () => {
              const p = newParameter();
              p.to = n;
              form.parameters.push(p);
              changed({ redraw: true });
            },
          },
          "Add parameter",
        ),
      ),
      h("h3", {}, "Design"),
      h(
        "div",
        { class: "form-row", dataset: { path: "design" } },
        h(
          "label",
          { class: "field" },
          h("span", { class: "label" }, "design"),
          h(
            "select",
            {
              id: "study-design",
              dataset: { path: "design.kind" },
              onchange: (e) => {
                form.design = e.target.value;
                changed();
              },
            },
            DESIGNS.map(([key, label]) =>
              h("option", { value: key, selected: form.design === key }, label),
            ),
          ),
        ),
        h(
          "label",
          { class: "field", id: "study-samples-row", hidden: form.design === "grid" },
          h("span", { class: "label" }, "size N (Morris: trajectories r)"),
          input({
            type: "number",
            min: 1,
            step: 1,
            class: "w-int",
            id: "study-samples",
            dataset: { path: "design.samples" },
            value: form.samples,
            oninput: (e) => {
              form.samples = e.target.value;
              changed();
            },
          }),
        ),
        h(
          "label",
          { class: "field" },
          h("span", { class: "label" }, "seed"),
          input({
            type: "number",
            step: 1,
            class: "w-int",
            id: "study-seed",
            dataset: { path: "design.seed" },
            value: form.seed,
            oninput: (e) => {
              form.seed = e.target.value;
              changed();
            },
          }),
        ),
      ),
      makeupControls(),
      h("h3", {}, "Outputs"),
      h(
        "div",
        { class: "toolbar", id: "study-outputs", dataset: { path: "outputs" } },
        OUTPUTS.map(([key]) =>
          h(
            "label",
            { class: "inline" },
            input({
              type: "checkbox",
              value: key,
              checked: form.outputs.includes(key),
              onchange: (e) => {
                form.outputs = OUTPUTS.map(([o]) => o).filter((o) =>
                  o === key ? e.target.checked : form.outputs.includes(o),
                );
                changed();
              },
            }),
            ` ${outputLabel(key)}`,
          ),
        ),
      ),
      h("h3", {}, "Limits"),
      h(
        "p",
        { class: "hint" },
        "Prefilled from the train's limits (the consist schema's defaults where it sets none), which the service also takes for an empty compression or tension limit; an empty stroke or deceleration limit is none. The source is shown with the verdict. Jerk is not judged: a study's runs keep no series to compute it from.",
      ),
      limitsTable(),
      h(
        "div",
        { class: "toolbar study-start" },
        h("strong", {}, "Runs: "),
        h("span", { id: ids.count, "aria-live": "polite" }),
        h("span", { class: "spacer" }),
        h(
          "button",
          { type: "button", id: "study-start", class: "primary", onclick: start },
          "Start study ▶",
        ),
      ),
    ),
  );
  updateCount();
}

// ------------------------------------------------------------------ errors and start

function clearErrors() {
  for (const el of root.querySelectorAll(".field-error")) el.remove();
  for (const el of root.querySelectorAll(".invalid")) el.classList.remove("invalid");
  const summary = root.querySelector("#study-errors");
  summary.hidden = true;
  clear(summary);
}

/** The element of the form a 422's path names: its own, else the nearest enclosing one. */
function elementFor(path) {
  const all = [...root.querySelectorAll("[data-path]")];
  let best = null;
  for (const el of all) {
    const p = el.dataset.path;
    const encloses = path === p || path.startsWith(`${p}.`) || path.startsWith(`${p}[`);
    if (encloses && (!best || p.length > best.dataset.path.length)) best = el;
  }
  return best;
}

function describeStudyPath(path) {
  if (path.startsWith("base")) {
    const parts = path
      .replace(/^base\.?/, "")
      .split(/[.[\]]+/)
      .filter(Boolean)
      .map((s) => (/^\d+$/.test(s) ? Number(s) : s));
    return `the train: ${describePath(parts, base, { shown: false })}`;
  }
  return path || "the study";
}

export function showErrors(detail, message) {
  clearErrors();
  const loose = [];
  for (const item of detail || []) {
    const path = detailPath(item);
    const el = path ? elementFor(path) : null;
    if (!el) {
      loose.push(`${describeStudyPath(path)}: ${item.msg}`);
      continue;
    }
    el.classList.add("invalid");
    const note = h(
      "div",
      { class: "field-error", role: "alert", dataset: { for: path } },
      item.msg,
    );
    el.insertAdjacentElement("afterend", note);
  }
  if (!detail || !detail.length) loose.push(message);
  if (loose.length) {
    const summary = root.querySelector("#study-errors");
    summary.hidden = false;
    summary.append(
      h("h3", {}, "The service did not accept the study"),
      h(
        "ul",
        {},
        loose.map((text) => h("li", {}, text)),
      ),
    );
  }
}

async function start() {
  const button = root.querySelector("#study-start");
  clearErrors();
  button.disabled = true;
  try {
    const made = await api.createStudy(studyJson());
    toast(`Study started: ${made.size} runs`);
    if (onStarted) onStarted(made);
  } catch (err) {
    if (err.status === 422 || err.status === 413) showErrors(err.detail, err.message);
    else toast(`Could not start the study: ${err.message}`, "error");
  } finally {
    button.disabled = false;
  }
}

/**
 * Draw the builder in `el`. The base is the editor's draft (the current train), else the
 * paper preset; the form is kept in localStorage and starts over when the train changed.
 */
export async function mountBuilder(el, { started }) {
  root = el;
  onStarted = started;
  const draft = currentTrain() || (await api.preset("paper"));
  const train = normalise(draft);
  const trainJson = JSON.stringify(train);
  form ??= loadForm() || freshForm(train);
  if (form.baseJson !== trainJson) {
    // another train in the editor: the parameters and design stay, its limits come anew
    const fresh = freshForm(train);
    form.limits = fresh.limits;
    form.sources = fresh.sources;
    form.baseJson = trainJson;
    saveForm();
  }
  base = train;
  render();
}
