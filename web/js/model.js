// The consist JSON (MODEL.md §6) as the editor sees it: paths, defaults, helpers.

export const VEHICLE_KINDS = ["locomotive", "coach", "wagon", "other"];
export const SOLVER_METHODS = ["auto", "compiled", "scipy-radau", "scipy-bdf"];

/** "vehicles[3].brake.mass_t" -> ["vehicles", 3, "brake", "mass_t"] (engine format_path inverse). */
export function parsePath(path) {
  const parts = [];
  const re = /([^.[\]]+)|\[(\d+)\]/g;
  let m;
  while ((m = re.exec(path)) !== null) {
    if (m[2] !== undefined) parts.push(Number(m[2]));
    else parts.push(m[1]);
  }
  return parts;
}

export function formatPath(parts) {
  let text = "";
  for (const part of parts) {
    if (typeof part === "number") text += `[${part}]`;
    else text += text ? `.${part}` : String(part);
  }
  return text;
}

/** The path of a 422 detail item, without FastAPI's "body" prefix. */
export function detailPath(item) {
  if (typeof item.path === "string" && item.path) return item.path.replace(/^body\.?/, "");
  const loc = Array.isArray(item.loc) ? item.loc : [];
  return formatPath(loc[0] === "body" ? loc.slice(1) : loc);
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

export function defaultCouplings() {
  return {
    default: {
      buffer: {
        elastic_n_per_m: 2.8e6,
        friction_n_per_m: 1.4e6,
        stroke_limit_mm: null,
        solid_stiffness_n_per_m: null,
      },
      draw_gear: {
        elastic_n_per_m: 5.46e6,
        friction_n_per_m: 2.43e6,
        stroke_limit_mm: null,
        solid_stiffness_n_per_m: null,
      },
      friction_scale_s_per_m: 1e4,
      slack_mm: 0,
    },
    overrides: [],
  };
}

export function newVehicle(number, kind = "coach") {
  return {
    name: kind === "locomotive" ? "engine" : `${kind} ${number}`,
    kind,
    mass_t: kind === "locomotive" ? 120 : 47,
    length_m: kind === "locomotive" ? 19.5 : 26.4,
    brake: { enabled: true, adhesion_coefficient: 0.12 },
  };
}

/** A train that validates: one locomotive, default devices, the P fill curve, level track. */
export function emptyConsist() {
  return {
    schema_version: 1,
    name: "new train",
    vehicles: [newVehicle(1, "locomotive")],
    couplings: defaultCouplings(),
    brake_system: {
      wave_speed_m_s: 250,
      valve_vehicle: 1,
      default_fill_curve: "P",
      fill_curves: {
        P: {
          points: [
            [0, 0],
            [0.5, 0.2],
            [4.5, 1.0],
          ],
        },
      },
    },
    scenario: {
      initial_speed_kmh: 160,
      brake_start_s: 0,
      end: "standstill",
      duration_s: null,
      max_duration_s: 300,
      output_interval_s: 0.01,
      track: { gradient: [{ from_m: 0, permille: 0 }] },
    },
    solver: { method: "auto", rtol: 1e-6 },
  };
}

/** Fill in the sections the editor shows, keeping every field that is already there. */
export function normalise(consist) {
  const base = emptyConsist();
  const c = clone(consist || {});
  c.schema_version ??= 1;
  c.name ??= "unnamed train";
  if (!Array.isArray(c.vehicles)) c.vehicles = [];
  for (const v of c.vehicles) {
    if (v && typeof v === "object") {
      v.brake ??= { enabled: false };
    }
  }
  c.couplings ??= base.couplings;
  c.couplings.default ??= base.couplings.default;
  c.couplings.overrides ??= [];
  c.brake_system ??= base.brake_system;
  c.brake_system.fill_curves ??= {};
  c.scenario ??= base.scenario;
  c.scenario.track ??= { gradient: [{ from_m: 0, permille: 0 }] };
  c.scenario.track.gradient ??= [{ from_m: 0, permille: 0 }];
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
  return { vehicles: vs.length, couplings: Math.max(vs.length - 1, 0), mass_t: mass, length_m: length };
}
