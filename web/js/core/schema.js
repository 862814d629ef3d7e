// The consist's JSON Schema as the service serves it (GET /api/v1/schemas/consist, made from
// the engine's pydantic models in engine/schema/): the one home of every field's default,
// bounds, unit ("x-unit"), the unit engineers read it in ("x-display": {unit, factor}: shown
// = value × factor) and description and choices ("enum"). The page holds no copy of them: it
// asks here. (It computes no physics, so it reads no "x-constants": the service converts.)

import { api } from "./api.js";

/**
 * @typedef {{type: string | undefined, unit: string, description: string,
 *   min: number | undefined, max: number | undefined, minExclusive: boolean,
 *   maxExclusive: boolean, choices: any[] | null, default: any, hasDefault: boolean,
 *   nullable: boolean, display: {unit: string, factor: number}}} FieldInfo
 */

/** @type {Record<string, any> | null} */
let schema = null;
let loading = null;

/**
 * Use `served` as the consist schema (GET /schemas/consist's answer) without fetching it:
 * node's unit tests of the pure modules give it this way.
 * @param {Record<string, any>} served
 */
export function useSchema(served) {
  schema = served;
  loading = null;
}

/** Fetch the schema once (a failed fetch, e.g. a missing API key, is tried again). */
export function ensureSchema() {
  if (schema) return Promise.resolve(schema);
  loading ??= api.consistSchema().then(
    (served) => {
      schema = served;
      return schema;
    },
    (err) => {
      loading = null;
      throw err;
    },
  );
  return loading;
}

export function schemaLoaded() {
  return schema !== null;
}

function loaded() {
  if (!schema) throw new Error("the consist schema is not loaded yet (ensureSchema)");
  return schema;
}

/** The schema's example consist (the paper's train): the values of fields without a default. */
export function example() {
  const examples = loaded().examples;
  return Array.isArray(examples) && examples.length ? examples[0] : {};
}

/**
 * A node with its references followed: $ref, allOf merged, and of anyOf the one branch that
 * is not null (`nullable` says whether null was the other). The node's own keys (default,
 * description, x-unit) win over the referenced ones.
 */
function resolve(node) {
  if (!node || typeof node !== "object") return {};
  const { $ref: ref, allOf, anyOf, ...own } = node;
  let out = {};
  if (ref) {
    const name = ref.replace(/^#\/\$defs\//, "");
    out = { ...out, ...resolve(loaded().$defs[name]) };
  }
  for (const part of allOf || []) out = { ...out, ...resolve(part) };
  if (anyOf) {
    const branches = anyOf.filter((b) => b.type !== "null");
    if (branches.length === 1) out = { ...out, ...resolve(branches[0]) };
    if (branches.length < anyOf.length) out.nullable = true;
  }
  return { ...out, ...own };
}

/** The resolved schema of the value at `parts` of a consist (["vehicles", 3, "mass_t"]),
 * or null where the schema has no such field. Array and tuple indices and dictionary keys
 * (fill curve names) are followed; a tuple item takes its unit from the tuple's "x-unit" list. */
export function nodeAt(parts) {
  let node = resolve(loaded());
  let tupleUnits = null;
  for (const part of parts) {
    let next;
    if (typeof part === "number") {
      if (Array.isArray(node.prefixItems)) {
        next = resolve(node.prefixItems[part]);
        if (next && next["x-unit"] === undefined && tupleUnits) next["x-unit"] = tupleUnits[part];
      } else if (node.items) next = resolve(node.items);
    } else if (node.properties && part in node.properties) {
      next = resolve(node.properties[part]);
    } else if (node.additionalProperties && typeof node.additionalProperties === "object") {
      next = resolve(node.additionalProperties);
    }
    if (!next) return null;
    if (Array.isArray(next["x-unit"])) tupleUnits = next["x-unit"];
    node = next;
  }
  return node;
}

/**
 * What the editor shows of one field: {type, unit, description, min, max, minExclusive,
 * maxExclusive, choices, default, hasDefault, nullable, display}; null when the schema has no
 * such field. unit, min, max and default are the JSON's (SI); display is {unit, factor}, the
 * unit the field is shown and typed in (the schema's "x-display", else its own unit, factor 1).
 * @param {(string | number)[]} parts
 * @returns {FieldInfo | null}
 */
export function fieldInfo(parts) {
  const node = nodeAt(parts);
  if (!node) return null;
  const unit = typeof node["x-unit"] === "string" ? node["x-unit"] : "";
  const min = node.minimum ?? node.exclusiveMinimum;
  const max = node.maximum ?? node.exclusiveMaximum;
  const shown = node["x-display"];
  const display =
    shown && typeof shown.unit === "string" && Number.isFinite(shown.factor) && shown.factor > 0
      ? { unit: shown.unit, factor: shown.factor }
      : { unit, factor: 1 };
  return {
    type: node.type,
    unit,
    description: node.description || "",
    min,
    max,
    minExclusive: node.minimum === undefined && node.exclusiveMinimum !== undefined,
    maxExclusive: node.maximum === undefined && node.exclusiveMaximum !== undefined,
    choices: Array.isArray(node.enum) ? node.enum : null,
    default: node.default,
    hasDefault: "default" in node,
    nullable: !!node.nullable,
    display,
  };
}

/**
 * A number without the noise of binary floating point: 2.8000000000000003 -> 2.8. Twelve
 * significant digits keep every digit an engineer types and drop what a unit factor
 * (2.8e6 × 1e-6) or a sum adds in the last bits.
 */
export function clean(value) {
  return Number.isFinite(value) ? Number(value.toPrecision(12)) : value;
}

/** The choices of an enum field (vehicle kinds, solver methods, ...). */
export function choicesOf(parts) {
  const info = fieldInfo(parts);
  return (info && info.choices) || [];
}

const clone = (value) => JSON.parse(JSON.stringify(value));

/**
 * A new value for the field at `parts`, shaped by the schema: of an object, every field that
 * has a default (not null) takes it; any other takes `sample`'s value (the schema's example,
 * for fields such as mass that have no default), and is left out where the sample has none.
 * Lists and dictionaries follow the sample, item by item.
 */
export function instance(parts, sample) {
  return build(nodeAt(parts) || {}, sample);
}

function build(node, sample) {
  if (node.properties) {
    const out = {};
    const given = sample && typeof sample === "object" ? sample : {};
    const required = new Set(node.required || []);
    for (const [key, raw] of Object.entries(node.properties)) {
      const prop = resolve(raw);
      let value;
      if (prop.properties) {
        if (given[key] !== undefined || required.has(key)) value = build(prop, given[key]);
      } else if (prop.default !== undefined && prop.default !== null) {
        value = clone(prop.default);
      } else if (given[key] !== undefined) {
        value = build(prop, given[key]);
      }
      if (value !== undefined) out[key] = value;
    }
    return out;
  }
  if (sample === undefined || sample === null) return sample;
  if (Array.isArray(sample) && node.items && !node.prefixItems) {
    const item = resolve(node.items);
    return sample.map((s) => build(item, s));
  }
  if (
    !Array.isArray(sample) &&
    typeof sample === "object" &&
    node.additionalProperties &&
    typeof node.additionalProperties === "object"
  ) {
    const item = resolve(node.additionalProperties);
    return Object.fromEntries(Object.entries(sample).map(([k, s]) => [k, build(item, s)]));
  }
  return clone(sample);
}
