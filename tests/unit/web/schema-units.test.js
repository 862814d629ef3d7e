// Reading the served consist schema (web/js/core/schema.js) and its units
// (web/js/core/units.js), on a small schema of the served shape: $defs and $ref, anyOf with
// null, x-unit and x-display, and the example.
import assert from "node:assert/strict";
import { test } from "node:test";

import { example, fieldInfo, instance, useSchema } from "../../../web/js/core/schema.js";
import {
  checkNumber,
  fromShown,
  numberPrompt,
  rangeText,
  toShown,
  withShownUnit,
  withUnit,
} from "../../../web/js/core/units.js";

const SCHEMA = {
  type: "object",
  properties: {
    vehicles: { type: "array", items: { $ref: "#/$defs/Vehicle" } },
    couplings: { $ref: "#/$defs/Couplings" },
  },
  $defs: {
    Vehicle: {
      type: "object",
      properties: {
        mass_t: { type: "number", "x-unit": "t", exclusiveMinimum: 0, maximum: 1000 },
        axles: { type: "integer", minimum: 1, default: 4 },
        kind: { type: "string", enum: ["locomotive", "wagon"] },
      },
    },
    Couplings: {
      type: "object",
      properties: {
        k_n_per_m: {
          anyOf: [{ type: "number", minimum: 0 }, { type: "null" }],
          "x-unit": "N/m",
          "x-display": { unit: "kN/mm", factor: 1e-6 },
          description: "spring rate",
        },
      },
    },
  },
  examples: [{ name: "paper", vehicles: [{ mass_t: 80 }] }],
};

useSchema(SCHEMA);

test("a field's facts through $ref and anyOf: type, unit, bounds, default, choices", () => {
  const mass = fieldInfo(["vehicles", 3, "mass_t"]);
  assert.equal(mass.type, "number");
  assert.equal(mass.unit, "t");
  assert.equal(mass.min, 0);
  assert.equal(mass.minExclusive, true);
  assert.equal(mass.max, 1000);
  assert.equal(fieldInfo(["vehicles", 0, "axles"]).default, 4);
  assert.deepEqual(fieldInfo(["vehicles", 0, "kind"]).choices, ["locomotive", "wagon"]);
  const k = fieldInfo(["couplings", "k_n_per_m"]);
  assert.equal(k.nullable, true);
  assert.deepEqual(k.display, { unit: "kN/mm", factor: 1e-6 });
  assert.equal(fieldInfo(["vehicles", 0, "no_such_field"]), null);
});

test("the example is the schema's", () => {
  assert.equal(example().name, "paper");
  // a new vehicle: every field with a default takes it, the others the sample's value
  assert.deepEqual(instance(["vehicles", 0], { mass_t: 80 }), { mass_t: 80, axles: 4 });
});

test("shown units: a value in kN/mm is the JSON's N/m times 1e-6, without float noise", () => {
  const k = ["couplings", "k_n_per_m"];
  assert.equal(toShown(2.8e6, k), 2.8);
  assert.equal(fromShown(2.8, k), 2.8e6);
  assert.equal(withShownUnit("elastic k", k), "elastic k [kN/mm]");
  assert.equal(withUnit("elastic k", k), "elastic k [N/m]");
  assert.equal(toShown(80, ["vehicles", 0, "mass_t"]), 80); // no x-display: factor 1
});

test("the words of a number out of its bounds", () => {
  const mass = ["vehicles", 0, "mass_t"];
  assert.equal(rangeText(mass), "> 0, ≤ 1000 t");
  assert.equal(numberPrompt(mass), "enter a number above 0 and at most 1000 t");
  assert.equal(checkNumber(80, mass), null);
  assert.equal(checkNumber(0, mass), numberPrompt(mass));
  assert.equal(checkNumber(1001, mass), numberPrompt(mass));
  const axles = ["vehicles", 0, "axles"];
  assert.equal(checkNumber(2.5, axles), "enter a whole number of at least 1");
  assert.equal(checkNumber(null, axles, { empty: true, optional: true }), null);
});
