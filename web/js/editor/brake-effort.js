// A vehicle's brake effort in % of its weight and in kN: the form the JSON does not hold
// beside the one it does. B_max = μ·m·g (paper eq. 4) is the engine's: the service converts
// (POST /api/v1/previews/brake-effort); the page only scales μ to % and back, a unit.

import { api } from "../core/api.js";
import { fmt, h, toast } from "../core/dom.js";
import { brakeMode, getPath, parsePath, setVehicleField } from "../core/model.js";
import { clean, fieldInfo } from "../core/schema.js";
import { checkNumber, shownUnitOf, toShown } from "../core/units.js";
import { inputAt } from "./checking.js";
import { clearError, showOwnError } from "./errors.js";
import { showNumber } from "./fields.js";
import { changed, state } from "./state.js";

// ------------------------------------------------------------------ the service's conversions

export const BRAKE_EFFORT_TITLE =
  "The vehicle's full brake force B_max as a share of its weight m·g (%), and in kN. The " +
  "engine computes B_max = μ·m·g (paper eq. 4), so B/(m·g) = 100·μ % exactly; typing a % " +
  "writes μ (or, for a vehicle given a max force, that force at its mass). Not the UIC " +
  "braked-weight percentage λ, which the model does not compute (see the dashboard guide).";

/**
 * @typedef {{mass_t: number, adhesion_coefficient?: number, max_force_kn?: number,
 *   percent_of_weight?: number}} EffortGiven
 * @typedef {{adhesion_coefficient: number, max_force_kn: number, percent_of_weight: number}}
 *   Effort
 */

/** @type {Map<string, Effort>} the service's answers, by the form given (JSON) */
const known = new Map();
/** @type {Set<number>} rows waiting for the next request */
const waiting = new Set();
let flushing = false;

/** Whether `value` (the JSON's unit) is within the consist schema's bounds of `path`: the
 * editor's own range check (core/units.js checkNumber). */
function withinSchema(value, path) {
  const parts = parsePath(path);
  return checkNumber(toShown(value, parts), parts) === null;
}

/**
 * The form vehicle `v`'s JSON gives, with its mass; null for a rigging, a missing value or
 * one outside the consist schema's bounds (the field shows its error; an imported file may
 * hold one), so that one such vehicle does not fail the whole table's request.
 */
function givenOf(v) {
  const mass = Number(v && v.mass_t);
  const brake = (v && v.brake) || {};
  const mode = brakeMode(v);
  const key = mode === "force" ? "max_force_kn" : "adhesion_coefficient";
  const value = brake[key];
  if (
    mode === "rigging" ||
    !withinSchema(mass, "vehicles[0].mass_t") ||
    typeof value !== "number" ||
    !withinSchema(value, `vehicles[0].brake.${key}`)
  ) {
    return null;
  }
  return mode === "force"
    ? { mass_t: mass, max_force_kn: value }
    : { mass_t: mass, adhesion_coefficient: value };
}

/** The service's conversion of `given`, if it has answered it. */
function knownEffort(given) {
  return given ? known.get(JSON.stringify(given)) || null : null;
}

/**
 * Vehicles' efforts from the service, one request for all those not known: `givens` in
 * order, answered in order. Throws what the request throws.
 * @param {EffortGiven[]} givens
 * @returns {Promise<Effort[]>}
 */
export async function brakeEfforts(givens) {
  const keys = givens.map((g) => JSON.stringify(g));
  const missing = [...new Set(keys.filter((key) => !known.has(key)))];
  // in batches of 500 (the service answers up to 1000 a request)
  for (let start = 0; start < missing.length; start += 500) {
    const batch = missing.slice(start, start + 500);
    const answer = await api.brakeEffort(batch.map((key) => JSON.parse(key)));
    batch.forEach((key, i) => known.set(key, answer.vehicles[i]));
  }
  return keys.map((key) => /** @type {Effort} */ (known.get(key)));
}

/** Ask for row `k`'s effort (batched with the rows asked for meanwhile); shown on answer. */
function askFor(k) {
  waiting.add(k);
  if (!flushing) {
    flushing = true;
    queueMicrotask(flush);
  }
}

async function flush() {
  const rows = [...waiting];
  waiting.clear();
  const givens = rows
    .map((k) => givenOf(state.consist.vehicles[k]))
    .filter((g) => g !== null && !knownEffort(g));
  try {
    if (givens.length) await brakeEfforts(/** @type {EffortGiven[]} */ (givens));
  } catch (err) {
    // the hint stays empty; the run itself is the engine's and does not need it
    console.warn("brake effort preview failed:", err);
  } finally {
    flushing = false;
  }
  for (const k of rows) refreshBrakeEffort(k, { ask: false });
  if (waiting.size) askFor([...waiting][0]);
}

/** Vehicle `v`'s effort if the service has converted it, else null (row `k` asks for it). */
function effortAt(v, k, ask = true) {
  const given = givenOf(v);
  const effort = knownEffort(given);
  if (given && !effort && ask) askFor(k);
  return effort;
}

// ------------------------------------------------------------------ brake effort in % and kN

/** "124.6 kN" (μ given) or "μ = 0.11" (force given): the form the JSON does not hold. */
function otherEffortText(v, k, ask = true) {
  const effort = effortAt(v, k, ask);
  if (!effort) return "";
  if (brakeMode(v) === "force") return `μ = ${Number(effort.adhesion_coefficient.toPrecision(4))}`;
  const unit = shownUnitOf(parsePath("vehicles[0].brake.max_force_kn"));
  return `${fmt(effort.max_force_kn, 1)} ${unit}`;
}

/** The % shown, to six significant digits: 100·μ (a unit) or the service's of a force. */
function percentText(v, k, ask = true) {
  const brake = (v && v.brake) || {};
  let percent = null;
  if (brakeMode(v) === "mu" && typeof brake.adhesion_coefficient === "number") {
    percent = 100 * brake.adhesion_coefficient;
  } else if (brakeMode(v) === "force") {
    const effort = effortAt(v, k, ask);
    percent = effort && effort.percent_of_weight;
  }
  return percent === null ? "" : String(Number(clean(percent).toPrecision(6)));
}

// ------------------------------------------------------------------ writes that wait for the service

/** The last async brake write asked for, per row: only its answer may be written. */
const pending = new Map();
let writes = 0;

/** The vehicle's mass and brake as JSON: an answer is written only if they did not move. */
function brakeSnapshot(v) {
  return JSON.stringify([v.mass_t, v.brake]);
}

/**
 * A write into row `k`'s brake that waits for the service: a ticket whose `current()` says
 * whether the answer may still be written (no later write of this row was asked for, the
 * train is the same, and the vehicle's mass and brake are as they were when it was asked).
 * Any edit of the row in between (a value, a mass, the mode, a bulk edit, a paste, another
 * train loaded) thus drops the answer instead of overwriting the edit.
 */
export function brakeWrite(v, k) {
  const ticket = ++writes; // never reused: a cleared entry does not revive an old answer
  pending.set(k, ticket);
  const snapshot = brakeSnapshot(v);
  return {
    current: () =>
      pending.get(k) === ticket && state.consist.vehicles[k] === v && brakeSnapshot(v) === snapshot,
    /** The write is over; true if it was still the row's last one. */
    done: () => pending.get(k) === ticket && pending.delete(k),
  };
}

/** Drop row `k`'s pending async write, if any (a new, synchronous edit of its brake). */
function dropWrite(k) {
  pending.delete(k);
}

/** A % typed for row `k` whose brake is a max force: the force at its mass, from the service. */
async function writeForceOfPercent(v, k, percent, valuePath) {
  const mass = Number(v.mass_t);
  if (!(mass > 0)) {
    dropWrite(k);
    showOwnError(valuePath, "enter the vehicle's mass first: the force is % of its weight");
    return;
  }
  const write = brakeWrite(v, k);
  let effort;
  try {
    [effort] = await brakeEfforts([{ mass_t: mass, percent_of_weight: percent }]);
  } catch (err) {
    if (write.current())
      showOwnError(valuePath, `the service did not convert the %: ${err.message}`);
    write.done();
    return;
  }
  if (!write.current()) return; // a later edit of this row: it stands
  write.done();
  setVehicleField(v, "brake.max_force_kn", clean(effort.max_force_kn));
  clearError(valuePath);
  refreshBrakeEffort(k, { keepPercent: true });
  changed();
}

/**
 * The brake effort of vehicle `k` as B/(m·g) in % (an input) and in the form its JSON does
 * not hold (kN for μ, μ for a force). A % typed is written into the JSON's own form: μ =
 * %/100 at once, or B_max at the vehicle's mass as the service computes it.
 */
export function brakeEffortCell(v, k, valuePath) {
  const brake = v.brake || {};
  const muParts = parsePath(`vehicles[${k}].brake.adhesion_coefficient`);
  const muInfo = /** @type {Partial<import("../core/schema.js").FieldInfo>} */ (
    fieldInfo(muParts) || {}
  );
  const maxPercent = muInfo.max === undefined ? undefined : clean(100 * muInfo.max);
  const input = h("input", {
    type: "number",
    class: "w-num",
    step: "any",
    min: 0,
    max: maxPercent,
    value: percentText(v, k),
    title: BRAKE_EFFORT_TITLE,
    disabled: brake.enabled === false,
    "aria-label": `vehicle ${k + 1} brake force per weight [%]`,
    dataset: { brakePercent: k },
  });
  input.addEventListener("wheel", () => document.activeElement === input && input.blur());
  input.addEventListener("input", () => {
    const raw = input.value.trim();
    const percent = Number(raw);
    const bad =
      raw === "" ||
      (input.validity && input.validity.badInput) ||
      !Number.isFinite(percent) ||
      percent <= 0 ||
      (maxPercent !== undefined && percent > maxPercent);
    if (bad) {
      dropWrite(k);
      showOwnError(
        valuePath,
        `enter a brake force per weight above 0 and up to ${maxPercent ?? "…"} %`,
      );
      return;
    }
    if (brakeMode(v) === "force") {
      writeForceOfPercent(v, k, percent, valuePath);
      return;
    }
    dropWrite(k);
    setVehicleField(v, "brake.adhesion_coefficient", clean(percent / 100));
    clearError(valuePath);
    refreshBrakeEffort(k, { keepPercent: true });
    changed();
  });
  const other = otherEffortText(v, k);
  return [input, h("div", { class: "hint small", dataset: { brakeOther: k } }, other)];
}

/**
 * After vehicle `k`'s mass or brake changed: its % and other form, and its JSON input.
 * `ask`: whether to ask the service for a conversion it has not given yet.
 */
export function refreshBrakeEffort(k, { keepPercent = false, ask = true } = {}) {
  const root = state.root;
  const v = state.consist.vehicles[k];
  const row = root && v && root.querySelector(`#vehicles-table tr[data-row="${k}"]`);
  if (!row) return;
  const percent = row.querySelector(`[data-brake-percent="${k}"]`);
  if (percent && !keepPercent && document.activeElement !== percent) {
    percent.value = percentText(v, k, ask);
  }
  const other = row.querySelector(`[data-brake-other="${k}"]`);
  if (other) other.textContent = otherEffortText(v, k, ask);
  if (keepPercent) {
    const path = `vehicles[${k}].${brakeMode(v) === "force" ? "brake.max_force_kn" : "brake.adhesion_coefficient"}`;
    const input = inputAt(row, path);
    if (input) input.value = showNumber(getPath(state.consist, parsePath(path)), parsePath(path));
  }
}

/**
 * Vehicle `v`'s brake given in `to` ("force" or "mu") instead of its current form, at its
 * mass: the service's B_max of its μ, or μ of its force; `fallbackMu` where it has neither.
 * Rounded as an engineer types them (0.1 kN, 0.001). Returns null if the service fails.
 */
export async function convertedBrake(v, to, fallbackMu) {
  const mass = Number(v.mass_t) || 0;
  const brake = v.brake || {};
  if (!(mass > 0))
    return to === "force" ? { max_force_kn: 0 } : { adhesion_coefficient: fallbackMu };
  try {
    if (to === "force") {
      const mu = Number(brake.adhesion_coefficient) || fallbackMu;
      const [effort] = await brakeEfforts([{ mass_t: mass, adhesion_coefficient: mu }]);
      return { max_force_kn: Math.round(effort.max_force_kn * 10) / 10 };
    }
    const force = Number(brake.max_force_kn) || 0;
    if (!(force > 0)) return { adhesion_coefficient: fallbackMu };
    const [effort] = await brakeEfforts([{ mass_t: mass, max_force_kn: force }]);
    return { adhesion_coefficient: Math.round(effort.adhesion_coefficient * 1000) / 1000 };
  } catch (err) {
    toast(`The service did not convert the brake force: ${err.message}`, "error");
    return null;
  }
}
