// The consist JSON (docs/model.md §6) as the editor sees it: paths, labels, new trains and rows.
// Defaults, bounds, units and choices are the served schema's (schema.js), never copied here.

import { example, instance, schemaLoaded } from "./schema.js";
import { withShownUnit, withUnit } from "./units.js";

// Paths name a field of the consist JSON: `vehicles[3].brake.mass_t`. Keys that are plain
// identifiers are written as the engine's format_path writes them (so a 422 "path" matches
// data-path as is); any other key (a fill curve named "UIC.P" or "curve 2") is quoted in
// brackets, `brake_system.fill_curves["UIC.P"].points[0][1]`, which format_path leaves
// ambiguous: such paths are rebuilt from the 422 item's "loc" list (detailPath).
const IDENTIFIER = /^[A-Za-z_][A-Za-z0-9_]*$/;
const PATH_PART = /\[(\d+)\]|\[("(?:[^"\\]|\\.)*")\]|([^.[\]]+)/g;

/** 'vehicles[3].brake.mass_t' -> ["vehicles", 3, "brake", "mass_t"]; ["UIC.P"] -> "UIC.P". */
export function parsePath(path) {
  const parts = [];
  for (const m of String(path).matchAll(PATH_PART)) {
    if (m[1] !== undefined) parts.push(Number(m[1]));
    else if (m[2] !== undefined) parts.push(JSON.parse(m[2]));
    else parts.push(m[3]);
  }
  return parts;
}

export function formatPath(parts) {
  let text = "";
  for (const part of parts) {
    if (typeof part === "number") text += `[${part}]`;
    else if (!IDENTIFIER.test(part)) text += `[${JSON.stringify(String(part))}]`;
    else text += text ? `.${part}` : part;
  }
  return text;
}

/** The path of a 422 detail item, without FastAPI's "body" prefix: from "loc" when given
 * (it keeps a dotted key whole), else from the engine's "path" text. */
export function detailPath(item) {
  if (Array.isArray(item.loc) && item.loc.length) {
    return formatPath(item.loc[0] === "body" ? item.loc.slice(1) : item.loc);
  }
  if (typeof item.path === "string" && item.path) return item.path.replace(/^body\.?/, "");
  return "";
}

// The pneumatic brake block's fields (brake_system.pneumatic, web/js/editor/air-brake.js) as
// an engineer reads them; a field the schema has and this list does not is shown by its key.
export const AIR_BRAKE_LABELS = {
  pipe_inner_diameter_mm: "pipe inner diameter",
  pipe_length_factor: "pipe length factor",
  friction_factor: "friction factor",
  temperature_c: "air temperature",
  regime_kpa: "regime pressure",
  leak_kpa_per_min: "leakage",
  cell_length_m: "pipe cell length",
  main_reservoir_kpa: "main reservoir",
  valve_area_mm2: "relay valve area",
  valve_band_kpa: "relay valve band",
  emergency_valve_area_mm2: "emergency valve area",
  application: "application",
  reduction_kpa: "reduction",
  reduction_rate_kpa_s: "reduction rate",
  release_after_s: "release after",
  duration_s: "pipe simulated for",
  knot_interval_s: "knot interval",
  mode: "mode",
  sensitivity_kpa: "sensitivity",
  gain: "gain",
  full_kpa: "full cylinder pressure",
  inshot_kpa: "inshot",
  inshot_time_constant_s: "inshot time constant",
  fill_time_constant_s: "fill time constant",
  release_time_constant_s: "release time constant",
  max_fill_rate_kpa_s: "max fill rate",
  control_time_constant_s: "control choke time constant",
  cylinder_volume_l: "cylinder volume",
  auxiliary_reservoir_l: "auxiliary reservoir",
  control_reservoir_l: "control reservoir",
  recharge_time_constant_s: "recharge time constant",
  quick_service_volume_l: "quick-service bulb",
  quick_service_area_mm2: "quick-service orifice",
  emergency_rate_kpa_s: "emergency trip rate",
  emergency_rate_filter_s: "emergency rate averaging time",
  emergency_vent_area_mm2: "emergency vent area",
  empty_full_kpa: "empty full pressure",
  changeover_mass_t: "changeover mass",
  empty_mass_t: "empty mass",
  loaded_mass_t: "loaded mass",
  delay_s: "delay",
  area_mm2: "area",
};

// the pneumatic block's lists, an item of which a message names as "Action 2"
const AIR_BRAKE_LISTS = { actions: "Action", remote_valves: "Remote valve", vents: "Vent" };

// Field names as a person reads them; the unit is appended from the schema ("mass [t]").
const FIELD_LABELS = {
  ...AIR_BRAKE_LABELS,
  name: "name",
  kind: "kind",
  mass_t: "mass",
  length_m: "length",
  brake: "brake",
  enabled: "brake on",
  adhesion_coefficient: "adhesion μ",
  max_force_kn: "max brake force",
  fill_curve: "fill curve",
  resistance: "running resistance",
  a_n: "a",
  b_n_per_m_s: "b",
  c_n_per_m2_s2: "c",
  default: "default device",
  buffer: "buffers",
  draw_gear: "draw gear",
  elastic_n_per_m: "elastic k",
  friction_n_per_m: "friction k_f",
  stroke_limit_mm: "stroke limit",
  solid_stiffness_n_per_m: "solid stiffness",
  friction_scale_s_per_m: "friction scale u",
  slack_mm: "slack",
  index: "coupling number",
  brake_system: "Brake system",
  wave_speed_m_s: "wave speed",
  valve_vehicle: "brake valve vehicle",
  default_fill_curve: "default fill curve",
  model: "brake model",
  pneumatic: "pneumatic brake",
  distributor: "distributor",
  actions: "driver's actions",
  remote_valves: "remote valves",
  vents: "vents",
  at_s: "at",
  rate_kpa_s: "rate",
  vehicle: "vehicle #",
  fill_curves: "fill curves",
  points: "points",
  scenario: "Scenario",
  initial_speed_kmh: "initial speed",
  brake_start_s: "brake start",
  end: "end",
  duration_s: "duration",
  max_duration_s: "max duration",
  output_interval_s: "output interval",
  track: "track",
  gradient: "gradient",
  from_m: "from",
  permille: "gradient",
  solver: "Solver",
  method: "method",
  rtol: "rtol",
  vehicles: "Vehicles",
  couplings: "Couplings",
};

/**
 * A path as a person reads it, numbered as the tables are (from 1):
 * vehicles[3].mass_t -> "Vehicle 4 (coach 3) · mass [t]". With `shown` the unit is the one
 * the editor shows the field in ("elastic k [kN/mm]"), else the JSON's ("[N/m]").
 */
export function describePath(parts, consist, { shown = false } = {}) {
  const words = [];
  let k = 0;
  const at = (j) => parts[j];
  // the unit of the field at parts[0..end), from the schema ("" for a path it does not know)
  const labelled = (label, end) => {
    if (!schemaLoaded()) return label;
    return (shown ? withShownUnit : withUnit)(label, parts.slice(0, end));
  };
  while (k < parts.length) {
    const part = at(k);
    const next = at(k + 1);
    if (part === "vehicles" && typeof next === "number") {
      const v = consist && consist.vehicles && consist.vehicles[next];
      const name = v && typeof v.name === "string" ? v.name.trim() : "";
      words.push(`Vehicle ${next + 1}${name ? ` (${name})` : ""}`);
      k += 2;
    } else if (part === "couplings" && at(k + 1) === "overrides" && typeof at(k + 2) === "number") {
      const ov = consist && consist.couplings && (consist.couplings.overrides || [])[at(k + 2)];
      const index = ov && Number.isInteger(ov.index) ? ` (coupling ${ov.index})` : "";
      words.push(`Coupling override ${at(k + 2) + 1}${index}`);
      k += 3;
    } else if (part === "couplings" && next === "default") {
      words.push("Default coupling");
      k += 2;
    } else if (part === "brake_system" && next === "fill_curves" && at(k + 2) !== undefined) {
      words.push(`Fill curve ${at(k + 2)}`);
      k += 3;
    } else if (part === "points" && typeof next === "number") {
      const axis = at(k + 2);
      words.push(`point ${next + 1}`);
      if (axis === 0 || axis === 1) words.push(labelled(axis === 0 ? "time" : "p/p_max", k + 3));
      k += axis === 0 || axis === 1 ? 3 : 2;
    } else if (part === "scenario" && next === "track" && at(k + 2) === "gradient") {
      const j = at(k + 3);
      words.push(typeof j === "number" ? `Gradient segment ${j + 1}` : "Gradient profile");
      k += typeof j === "number" ? 4 : 3;
    } else if (AIR_BRAKE_LISTS[part] && typeof next === "number") {
      words.push(`${AIR_BRAKE_LISTS[part]} ${next + 1}`);
      k += 2;
    } else if (typeof part === "number") {
      words.push(`item ${part + 1}`);
      k += 1;
    } else {
      words.push(labelled(FIELD_LABELS[part] || String(part), k + 1));
      k += 1;
    }
  }
  return words.join(" · ") || "the train";
}

export function getPath(obj, parts) {
  let cur = obj;
  for (const part of parts) {
    if (cur === null || cur === undefined) return undefined;
    cur = cur[part];
  }
  return cur;
}

/** Set a value at a path, creating objects on the way; `undefined` deletes the key. */
export function setPath(obj, parts, value) {
  let cur = obj;
  const trail = [];
  for (let k = 0; k < parts.length - 1; k += 1) {
    const part = parts[k];
    if (cur[part] === null || typeof cur[part] !== "object") {
      if (value === undefined) return;
      cur[part] = typeof parts[k + 1] === "number" ? [] : {};
    }
    trail.push([cur, part]);
    cur = cur[part];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) {
    delete cur[last];
    // drop objects the deletion left empty (an override without fields inherits everything)
    for (let k = trail.length - 1; k >= 0; k -= 1) {
      const [parent, key] = trail[k];
      const child = parent[key];
      if (child && !Array.isArray(child) && Object.keys(child).length === 0) delete parent[key];
      else break;
    }
  } else {
    cur[last] = value;
  }
}

export const clone = (value) => JSON.parse(JSON.stringify(value));

/** The example train of the schema (the paper's): the values of fields without a default. */
function sampleTrain() {
  const train = example();
  return train && typeof train === "object" ? train : {};
}

/** The example's first vehicle of `kind` (or its first vehicle): a new row's sample. */
function sampleVehicle(kind) {
  const vs = Array.isArray(sampleTrain().vehicles) ? sampleTrain().vehicles : [];
  return vs.find((v) => v && v.kind === kind) || vs[0] || {};
}

/**
 * A new vehicle of `kind`: the schema's defaults, the example's vehicle of that kind for
 * the fields without one (mass, length, brake force).
 */
export function newVehicle(number, kind) {
  const v = instance(["vehicles", 0], sampleVehicle(kind));
  v.kind = kind;
  v.name = kind === "locomotive" ? "engine" : `${kind} ${number}`;
  return v;
}

/** A new gradient segment (schema defaults, else the example's first segment). */
export function newGradientSegment() {
  const track = (sampleTrain().scenario || {}).track || {};
  return instance(["scenario", "track", "gradient", 0], (track.gradient || [])[0]);
}

/** A new fill curve: the example's default curve (schema defaults where there are any). */
export function newFillCurve() {
  const bs = sampleTrain().brake_system || {};
  const curves = bs.fill_curves || {};
  const sample = curves[bs.default_fill_curve] || Object.values(curves)[0];
  return instance(["brake_system", "fill_curves", ""], sample);
}

/**
 * A train that validates: one locomotive, the default devices, one fill curve, the example's
 * scenario; every field with a default has it (the served schema's, see newVehicle).
 */
export function emptyConsist() {
  const sample = sampleTrain();
  const consist = instance([], sample);
  consist.vehicles = [newVehicle(1, "locomotive")];
  if (consist.couplings) consist.couplings.overrides = [];
  const bs = consist.brake_system;
  if (bs) {
    // only the curve the brakes use: a new train starts from one
    const name = bs.default_fill_curve || Object.keys(bs.fill_curves || {})[0];
    bs.fill_curves = name ? { [name]: newFillCurve() } : {};
    if (name) bs.default_fill_curve = name;
  }
  return consist;
}

/** Fill in the sections the editor shows, keeping every field that is already there. */
export function normalise(consist) {
  const base = emptyConsist();
  const c = clone(consist || {});
  c.schema_version ??= base.schema_version;
  c.name ??= base.name;
  if (!Array.isArray(c.vehicles)) c.vehicles = [];
  for (const v of c.vehicles) {
    if (v && typeof v === "object") {
      v.brake ??= { enabled: false }; // absent means no brake (docs/model.md §6)
    }
  }
  c.couplings ??= base.couplings;
  c.couplings.default ??= base.couplings.default;
  c.couplings.overrides ??= [];
  c.brake_system ??= base.brake_system;
  c.brake_system.fill_curves ??= {};
  c.scenario ??= base.scenario;
  c.scenario.track ??= clone(base.scenario.track);
  c.scenario.track.gradient ??= clone(base.scenario.track.gradient);
  c.solver ??= base.solver;
  return c;
}

/** "coach 10" -> next free "coach 11"; names without a number get " (2)", " (3)", ... */
export function nextName(name, taken) {
  const m = /^(.*?)(\d+)$/.exec(name);
  if (m) {
    let n = Number(m[2]);
    let candidate;
    do {
      n += 1;
      candidate = `${m[1]}${n}`;
    } while (taken.has(candidate));
    return candidate;
  }
  let k = 2;
  while (taken.has(`${name} (${k})`)) k += 1;
  return `${name} (${k})`;
}

/** `times` copies of one vehicle: the first keeps its name where it is free, the others (and
 * a taken one) count on from it ("wagon 1" in a train of wagons 1…100 -> "wagon 101"). */
export function namedCopies(vehicle, allVehicles, times) {
  const taken = new Set(allVehicles.map((v) => v.name));
  const out = [];
  let name = vehicle.name;
  for (let r = 0; r < times; r += 1) {
    if (taken.has(name)) name = nextName(name, taken);
    const copy = clone(vehicle);
    copy.name = name;
    taken.add(name);
    out.push(copy);
  }
  return out;
}

/** Copies of the given vehicles, renamed so that numbered names keep counting up. */
export function copiesOf(vehicles, allVehicles, times) {
  const taken = new Set(allVehicles.map((v) => v.name));
  const out = [];
  const lastName = new Map(); // original name -> its latest copy's name
  for (let r = 0; r < times; r += 1) {
    for (const v of vehicles) {
      const copy = clone(v);
      const seed = lastName.get(v.name) || v.name;
      copy.name = nextName(seed, taken);
      taken.add(copy.name);
      lastName.set(v.name, copy.name);
      out.push(copy);
    }
  }
  return out;
}

export function trainStats(consist) {
  const vs = consist.vehicles || [];
  const mass = vs.reduce((s, v) => s + (Number(v.mass_t) || 0), 0);
  const length = vs.reduce((s, v) => s + (Number(v.length_m) || 0), 0);
  return {
    vehicles: vs.length,
    couplings: Math.max(vs.length - 1, 0),
    mass_t: mass,
    length_m: length,
  };
}

// ------------------------------------------------------------------ bulk edits of vehicles

/** How a vehicle's brake force is given: "force" (max_force_kn), "mu" (adhesion μ) or
 * "rigging" (cylinder, rigging and block friction, brake.rigging and brake.friction). */
export function brakeMode(vehicle) {
  const b = (vehicle && vehicle.brake) || {};
  if (b.rigging !== undefined && b.rigging !== null) return "rigging";
  return b.max_force_kn !== undefined && b.max_force_kn !== null ? "force" : "mu";
}

// A new rigging's fields that have no default in the schema: a 16-inch (406 mm) freight
// cylinder, the 8 blocks of a four-axle wagon and a lever ratio of 8 (about μ_a 0.1 on an
// 80 t wagon at 380 kPa); starting values to edit, not facts the engine computes with.
const RIGGING_SAMPLE = { cylinder_diameter_mm: 406, rigging_ratio: 8, blocks: 8 };
// composite K blocks: μ about 0.25 (the schema's description of brake.friction.mu)
const FRICTION_SAMPLE = { law: "constant", mu: 0.25 };

/** A new brake rigging: the schema's defaults, RIGGING_SAMPLE for the fields without one. */
export function newRigging() {
  return { ...instance(["vehicles", 0, "brake", "rigging"], RIGGING_SAMPLE), ...RIGGING_SAMPLE };
}

/** A new friction law of a rigging: constant μ of composite blocks. */
export function newFriction() {
  return { ...FRICTION_SAMPLE };
}

/** Give brake `b` a rigging (and its friction), dropping the other two forms of B_max. */
export function useRigging(b) {
  delete b.adhesion_coefficient;
  delete b.max_force_kn;
  b.rigging ??= newRigging();
  b.friction ??= newFriction();
}

/**
 * Set one field of a vehicle as the table does (key is a path below the vehicle: "mass_t",
 * "brake.adhesion_coefficient"); `undefined` removes it. The brake force has one of three
 * forms (the engine takes exactly one), so setting μ drops the max force and the rigging,
 * and so on.
 */
export function setVehicleField(vehicle, key, value) {
  const parts = parsePath(key);
  if (value !== undefined && parts[0] === "brake") {
    vehicle.brake ??= { enabled: false };
    const b = vehicle.brake;
    if (key === "brake.adhesion_coefficient" || key === "brake.max_force_kn") {
      delete b.rigging;
      delete b.friction;
    }
    if (key === "brake.adhesion_coefficient") delete b.max_force_kn;
    if (key === "brake.max_force_kn") delete b.adhesion_coefficient;
    // a rigging's field: the vehicle's brake is given by rigging from now on (whole: a
    // rigging of one field would be refused), and the friction law keeps its own fields
    if (parts[1] === "rigging" || parts[1] === "friction") useRigging(b);
    if (key === "brake.friction.law") {
      if (value === "karwatzki") delete b.friction.mu;
      else b.friction.mu ??= FRICTION_SAMPLE.mu;
    }
  }
  setPath(vehicle, parts, value);
}

// ------------------------------------------------------------------ vehicle templates

/** The tag of the templates the service ships (app.trains.BUILTIN_TEMPLATES). */
export const BUILTIN_TAG = "built-in";

/**
 * The vehicle templates the service keeps (GET /trains?kind=template: the built-in ones,
 * made from the presets at its start, and those saved by engineers), by name:
 * [{id, label, title, builtIn, vehicles, fillCurves}]. `service` is api.js's api. A
 * template whose consist cannot be read is left out; one without vehicles too.
 */
export async function loadTemplates(service) {
  const page = await service.trains({ kind: "template", sort: "name", limit: 500 });
  const trains = await Promise.all(page.items.map((t) => service.train(t.id).catch(() => null)));
  const out = [];
  trains.forEach((train, k) => {
    const listed = page.items[k];
    const consist = train && train.latest && train.latest.consist;
    const vehicles = ((consist && consist.vehicles) || []).filter(
      (v) => v && typeof v === "object",
    );
    if (!vehicles.length) return;
    out.push({
      id: listed.id,
      label: listed.name,
      title: listed.description || "",
      tags: listed.tags,
      builtIn: listed.tags.includes(BUILTIN_TAG),
      vehicles,
      fillCurves: (consist.brake_system || {}).fill_curves || {},
    });
  });
  return out;
}

/**
 * The consist a template of `vehicles` is stored as: the train's own devices, fill curves
 * and scenario around them (the service validates a vehicle only inside a consist), no
 * coupling overrides (they name couplings of the train), the brake valve in its first
 * vehicle. The same shape as the built-in ones (app.trains.template_consist).
 */
export function templateConsist(consist, vehicles, name) {
  const c = clone(consist);
  c.name = name;
  c.vehicles = clone(vehicles);
  c.couplings = { ...(c.couplings || {}), overrides: [] };
  c.brake_system = { ...(c.brake_system || {}), valve_vehicle: 1 };
  return c;
}

/**
 * Copies of a template to insert into `consist`: one vehicle counts its name on (wagon 1 ->
 * wagon 101), several are copied as a block. A fill curve a copy names that the train lacks
 * is added from the template (the engine refuses a brake naming an unknown curve).
 */
export function templateCopies(template, consist, times) {
  const vs = consist.vehicles;
  const add =
    template.vehicles.length === 1
      ? namedCopies(template.vehicles[0], vs, times)
      : copiesOf(template.vehicles, vs, times);
  const curves = (consist.brake_system.fill_curves ??= {});
  for (const v of add) {
    const name = v.brake && v.brake.fill_curve;
    if (name && !curves[name] && template.fillCurves[name]) {
      curves[name] = clone(template.fillCurves[name]);
    }
  }
  return add;
}

/** The fields of a vehicle's running resistance, in the order the editor shows them. */
export const RESISTANCE_KEYS = ["a_n", "b_n_per_m_s", "c_n_per_m2_s2"];
