// The vehicle table: a row per vehicle, inserting, moving and removing rows, its card.

import { fmt, h, toast } from "../core/dom.js";
import {
  RESISTANCE_KEYS,
  brakeMode,
  copiesOf,
  newVehicle,
  parsePath,
  trainStats,
  useRigging,
} from "../core/model.js";
import { fieldInfo } from "../core/schema.js";
import { shownUnitOf } from "../core/units.js";
import {
  BRAKE_EFFORT_TITLE,
  brakeEffortCell,
  brakeWrite,
  convertedBrake,
  refreshBrakeEffort,
} from "./brake-effort.js";
import { bulkTools, pasteIntoCell } from "./bulk.js";
import { vehicleNameInput } from "./checking.js";
import { dropErrors } from "./errors.js";
import { choices, field, headerFor, labelFor, showNumber } from "./fields.js";
import { redrawRows, render } from "./index.js";
import { hasRigging, openRigging, riggingBox } from "./rigging.js";
import { clickMode, pickRows, showSelection } from "./selection.js";
import { changed, state } from "./state.js";

export function updateStats() {
  const el = state.root && state.root.querySelector("#train-stats");
  if (!el) return;
  const s = trainStats(state.consist);
  el.textContent = `${s.vehicles} vehicles · ${s.couplings} couplings · ${fmt(s.mass_t, 1)} t · ${fmt(s.length_m, 1)} m over buffers`;
}

export function curveNames() {
  return Object.keys(state.consist.brake_system.fill_curves || {});
}

/**
 * The select of where a vehicle's brake force comes from (adhesion μ, a maximum force, a
 * rigging and friction); a change converts the value at hand (B_max = μ·m·g).
 */
function brakeModeSelect(v, k) {
  const p = `vehicles[${k}]`;
  const form = brakeMode(v);
  const byForce = form === "force";
  const byRigging = form === "rigging";
  const mode = h(
    "select",
    { "aria-label": `vehicle ${k + 1} brake force from`, dataset: { path: `${p}.brake` } },
    h("option", { value: "mu", selected: form === "mu" }, "adhesion μ"),
    h(
      "option",
      { value: "force", selected: byForce },
      labelFor("max force", `${p}.brake.max_force_kn`),
    ),
    hasRigging() || byRigging
      ? h("option", { value: "rigging", selected: byRigging }, "rigging and friction")
      : null,
  );
  mode.addEventListener("change", async () => {
    // B_max = μ·m·g (paper eq. 4) is the engine's: the service converts; a new vehicle's μ
    // where there is none
    const sampleMu = (newVehicle(k + 1, v.kind || "coach").brake || {}).adhesion_coefficient;
    const to = mode.value;
    v.brake ??= { enabled: false };
    const write = brakeWrite(v, k); // supersedes a switch or a % of this row still waiting
    if (to === brakeMode(v) || to === "rigging") {
      write.done();
      if (to === "rigging") {
        useRigging(v.brake);
        openRigging.add(k);
      }
      changed({ rows: [k] });
      return;
    }
    const from = brakeMode(v) === "rigging" ? { enabled: v.brake.enabled } : v.brake;
    const converted = await convertedBrake({ ...v, brake: from }, to, sampleMu);
    if (converted === null || !write.current()) {
      // the service failed, or the row was edited or switched again meanwhile: the JSON
      // stands as it is; the row is drawn again from it unless a later switch will
      if (write.done() || converted === null) redrawRows([k]);
      return;
    }
    write.done();
    delete v.brake.rigging;
    delete v.brake.friction;
    delete v.brake.adhesion_coefficient;
    delete v.brake.max_force_kn;
    Object.assign(v.brake, converted);
    changed({ rows: [k] });
  });
  return mode;
}

/** The row's tick box and its number (a click selects it), as the selection reads them. */
function selectionCells(k) {
  const p = `vehicles[${k}]`;
  const selectBox = h("input", {
    type: "checkbox",
    checked: state.selected.has(k),
    "aria-label": `select vehicle ${k + 1}`,
    dataset: { select: k },
    // the tick box toggles its vehicle; with Shift, every vehicle from the one clicked last
    // to this one takes its new state
    onclick: (e) => pickRows(k, e.shiftKey ? "range-set" : "toggle", e.target.checked),
  });
  const rowHead = h(
    "button",
    {
      type: "button",
      class: "row-head",
      title:
        "Click: select this vehicle alone · Shift+click: the vehicles from the one clicked last " +
        "to this one · Ctrl+click or ⌘+click: add it to the selection or take it out",
      "aria-label": `vehicle ${k + 1}: select it alone`,
      dataset: { rowHead: k },
      // a Shift+click would also select the page's text since the last click
      onmousedown: (e) => e.shiftKey && e.preventDefault(),
      onclick: (e) => pickRows(k, clickMode(e)),
    },
    String(k + 1),
  );
  return [h("td", {}, selectBox), h("td", { class: "num", dataset: { path: p } }, rowHead)];
}

/** The vehicle itself: name, kind, mass, length over buffers. */
function vehicleCells(k) {
  const p = `vehicles[${k}]`;
  return [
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
        after: () => refreshBrakeEffort(k), // B_max = μ·m·g: the kN (or the %) follows, served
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
  ];
}

/** Its brake: on or off, where its force comes from and its value (or its rigging), the
 * effort that gives, its fill curve. */
function brakeCells(v, k, mode) {
  const p = `vehicles[${k}]`;
  const brake = v.brake || {};
  const form = brakeMode(v);
  const byForce = form === "force";
  const byRigging = form === "rigging";
  const valuePath = byForce ? `${p}.brake.max_force_kn` : `${p}.brake.adhesion_coefficient`;
  const defaultCurve = state.consist.brake_system.default_fill_curve;
  return [
    h(
      "td",
      { class: "center" },
      field(`${p}.brake.enabled`, "bool", { label: `vehicle ${k + 1} brake on`, row: k }),
    ),
    h("td", {}, mode),
    h(
      "td",
      {},
      byRigging
        ? riggingBox(v, k)
        : field(valuePath, "num", {
            label: labelFor(
              `vehicle ${k + 1} ${byForce ? "max brake force" : "adhesion coefficient"}`,
              valuePath,
            ),
            class: "w-num",
            disabled: brake.enabled === false,
            after: () => refreshBrakeEffort(k),
          }),
    ),
    h(
      "td",
      { class: "brake-effort" },
      byRigging
        ? h("span", { class: "hint small" }, "from the cylinder pressure")
        : brakeEffortCell(v, k, valuePath),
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
  ];
}

/** Its running resistance's coefficients, when the table shows them (else its default). */
function resistanceCells(k) {
  const p = `vehicles[${k}]`;
  return RESISTANCE_KEYS.map((key) => {
    const path = `${p}.resistance.${key}`;
    return h(
      "td",
      {},
      field(path, "inherit", {
        label: labelFor(`vehicle ${k + 1} resistance ${key}`, path),
        class: "w-num",
        placeholder: showNumber((fieldInfo(parsePath(path)) || {}).default, parsePath(path)),
      }),
    );
  });
}

/** Move it up or down, duplicate it, remove it. */
function actionsCell(v, k) {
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
    "td",
    { class: "actions" },
    act("Move up", "↑", () => moveVehicle(k, -1), k === 0),
    act("Move down", "↓", () => moveVehicle(k, 1), k === state.consist.vehicles.length - 1),
    act("Duplicate", "copy", () => insertVehicles(k + 1, copiesOf([v], state.consist.vehicles, 1))),
    act("Remove", "✕", () => removeVehicles([k]), state.consist.vehicles.length <= 1),
  );
}

export function vehicleRow(v, k) {
  const mode = brakeModeSelect(v, k);
  return h(
    "tr",
    { class: state.selected.has(k) ? "selected" : undefined, dataset: { row: k } },
    selectionCells(k),
    vehicleCells(k),
    brakeCells(v, k, mode),
    state.showResistance ? resistanceCells(k) : null,
    actionsCell(v, k),
  );
}

/**
 * Insert vehicles at row `at`; the keyboard moves to the first new row unless `keepFocus`.
 * With `select`, the new rows are the selection (to set their mass next, say).
 */
export function insertVehicles(at, vehicles, { keepFocus = false, select = false } = {}) {
  state.consist.vehicles.splice(at, 0, ...vehicles);
  state.selected = new Set(select ? vehicles.map((_, j) => at + j) : []);
  state.anchor = select ? at : null;
  dropErrors();
  changed({ structural: true, focus: keepFocus ? null : vehicleNameInput(at) });
}

function moveVehicle(k, delta) {
  const vs = state.consist.vehicles;
  const j = k + delta;
  if (j < 0 || j >= vs.length) return;
  [vs[k], vs[j]] = [vs[j], vs[k]];
  state.selected.clear();
  state.anchor = null;
  dropErrors();
  changed({ structural: true });
  // keep the keyboard on the moved vehicle's button
  const btn = state.root.querySelector(
    `[data-action="${delta < 0 ? "Move up" : "Move down"}"][data-index="${j}"]`,
  );
  if (btn && !btn.disabled) btn.focus();
}

export function removeVehicles(indices) {
  const drop = new Set(indices);
  if (drop.size >= state.consist.vehicles.length) {
    toast("A train needs at least one vehicle", "error");
    return;
  }
  state.consist.vehicles = state.consist.vehicles.filter((_, k) => !drop.has(k));
  state.selected.clear();
  state.anchor = null;
  dropErrors();
  // the keyboard goes to the row that took the first removed row's place
  changed({ structural: true, focus: vehicleNameInput(Math.min(...drop)) });
}

export function vehiclesCard() {
  const vs = state.consist.vehicles;
  const selectAll = h("input", {
    type: "checkbox",
    id: "select-all",
    "aria-label": "select all vehicles",
    checked: vs.length > 0 && state.selected.size === vs.length,
    onclick: (e) => {
      state.selected = new Set(e.target.checked ? vs.map((_, k) => k) : []);
      state.anchor = null;
      showSelection();
    },
  });
  const table = h(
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
        h("th", {}, `μ / ${shownUnitOf(parsePath("vehicles[0].brake.max_force_kn"))}`),
        h(
          "th",
          { title: BRAKE_EFFORT_TITLE },
          `B/(m·g) [%] · ${shownUnitOf(parsePath("vehicles[0].brake.max_force_kn"))}`,
        ),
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
  );
  table.addEventListener("paste", pasteIntoCell);
  const card = h(
    "section",
    { class: "card", id: "vehicles-card", "aria-labelledby": "vehicles-title" },
    h(
      "div",
      { class: "card-head" },
      h("h2", { id: "vehicles-title" }, "Vehicles"),
      h("span", { class: "hint" }, "numbered from the front; coupling i joins vehicle i and i+1"),
    ),
    bulkTools(),
    // as tall as the window (less the top bar), so that a long train is read a screen at a
    // time under its sticky header; it keeps its scroll position over re-renders
    h(
      "div",
      {
        class: "table-scroll vehicles",
        id: "vehicles-scroll",
        dataset: { path: "vehicles", keepScroll: "" },
      },
      table,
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
