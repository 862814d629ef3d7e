// Compare: two or more finished runs on the same axes.

import { api } from "./api.js";
import { clear, fmt, h, toast } from "./dom.js";
import { describePath, parsePath } from "./model.js";
import { plotCompareBars, plotCompareLines } from "./plots.js";
import { servedWorst } from "./runs.js";

const MAX_POINTS = 1500;

/** Flatten JSON to {"brake_system.wave_speed_m_s": 250, ...} for the "what differs" list. */
function flatten(value, prefix = "", out = {}) {
  if (Array.isArray(value)) {
    // a list of numbers, or of number pairs (a fill curve's points), is one value
    const scalar = (v) => typeof v !== "object" || v === null;
    if (value.every((v) => scalar(v) || (Array.isArray(v) && v.every(scalar))))
      out[prefix] = JSON.stringify(value);
    else value.forEach((v, k) => flatten(v, `${prefix}[${k}]`, out));
  } else if (value && typeof value === "object") {
    for (const [k, v] of Object.entries(value)) flatten(v, prefix ? `${prefix}.${k}` : k, out);
  } else out[prefix] = value;
  return out;
}

const SECTION_ORDER = ["scenario", "brake_system", "solver", "couplings"];
const MAX_FIELD_ROWS = 12;
const MAX_VEHICLE_ROWS = 10;

function sectionRank(key) {
  const k = SECTION_ORDER.indexOf(key.split(/[.[]/)[0]);
  return k >= 0 ? k : SECTION_ORDER.length;
}

function differing(flat, keys) {
  const diffs = [];
  for (const key of keys) {
    const values = flat.map((f) => (key in f ? f[key] : undefined));
    if (new Set(values.map((v) => JSON.stringify(v))).size > 1) diffs.push({ key, values });
  }
  return diffs;
}

/**
 * What differs between the trains, summarised: `fields` outside the vehicle list (scenario
 * and brake system first), `vehicleCounts` when the trains differ in length, and
 * `vehicles`: per-vehicle fields that differ among the vehicles all trains have.
 */
export function differences(consists) {
  const flat = consists.map((c) => flatten(c || {}));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))].filter((k) => k !== "name");
  const fields = differing(
    flat,
    keys.filter((k) => !k.startsWith("vehicles")),
  );
  fields.sort((a, b) => sectionRank(a.key) - sectionRank(b.key));
  const counts = consists.map((c) => ((c && c.vehicles) || []).length);
  const common = Math.min(...counts);
  const vehicles = differing(
    flat,
    keys.filter((k) => {
      const m = /^vehicles\[(\d+)\]/.exec(k);
      return m && Number(m[1]) < common;
    }),
  );
  return { fields, vehicleCounts: new Set(counts).size > 1 ? counts : null, vehicles };
}

function short(value, max = 14) {
  const text = value === undefined ? "—" : String(value);
  return text.length > max ? `${text.slice(0, max - 1)}…` : text;
}

/** Legend and column labels: the name, shortened, and what sets the run apart (the train's
 * length, then the first differing fields) while the label stays short. */
function labels(runs, diffs) {
  const names = runs.map((r) => short(r.run.name || r.run.id, 24));
  const unique = new Set(names).size === names.length;
  return runs.map((r, k) => {
    const parts = [];
    const candidates = [
      ...(diffs.vehicleCounts ? [`${diffs.vehicleCounts[k]} vehicles`] : []),
      ...diffs.fields.map((d) => `${d.key.split(".").pop()}=${short(d.values[k], 10)}`),
    ];
    for (const part of candidates.slice(0, 2)) {
      if (parts.length && [...parts, part].join(", ").length > 28) break;
      parts.push(part);
    }
    if (unique && !parts.length) return names[k];
    if (unique) return `${names[k]} (${parts.join(", ")})`;
    return parts.length ? parts.join(", ") : `${names[k]} #${String(r.run.id).slice(0, 6)}`;
  });
}

function moreNote(diffs) {
  const fields = Math.max(0, diffs.fields.length - MAX_FIELD_ROWS);
  const vehicles = Math.max(0, diffs.vehicles.length - MAX_VEHICLE_ROWS);
  const parts = [
    fields ? `${fields} more differing fields` : "",
    vehicles ? `${vehicles} more per-vehicle differences` : "",
    diffs.vehicleCounts ? "vehicles only one train has are not listed" : "",
  ].filter(Boolean);
  return parts.length
    ? h("p", { class: "hint", id: "compare-more" }, `… ${parts.join("; ")}`)
    : null;
}

let generation = 0;

export async function mountCompare(root, ids) {
  const gen = ++generation;
  clear(root);
  if (ids.length < 2) {
    root.append(
      h(
        "section",
        { class: "card" },
        h("h2", {}, "Compare runs"),
        h(
          "p",
          {},
          "Tick two or more finished runs below and press “Compare selected”. They are shown on the same axes: the maxima per device, a device's force or stroke over time, and the speed.",
        ),
      ),
    );
    return;
  }
  root.append(h("p", { class: "hint" }, "Loading runs…"));
  let runs;
  try {
    runs = await Promise.all(
      ids.map(async (id) => {
        const [run, result, series, consist] = await Promise.all([
          api.run(id),
          api.result(id),
          api.series(id, { quantities: "stroke_mm,force_kn,speed_kmh", max_points: MAX_POINTS }),
          api.consist(id),
        ]);
        return { run, result, series, consist };
      }),
    );
  } catch (err) {
    if (gen !== generation) return;
    clear(root).append(
      h("div", { class: "card error-text" }, `Could not load the runs: ${err.message}`),
    );
    return;
  }
  if (gen !== generation) return;
  const diffs = differences(runs.map((r) => r.consist));
  labels(runs, diffs).forEach((label, k) => {
    runs[k].label = label;
  });
  const nDevices = Math.max(...runs.map((r) => r.result.couplings.length));
  const worst = servedWorst(runs[0].result).compression;
  const quantity = h(
    "select",
    { id: "compare-quantity", "aria-label": "quantity" },
    h("option", { value: "force_kn" }, "force [kN]"),
    h("option", { value: "stroke_mm" }, "stroke [mm]"),
  );
  const device = h(
    "select",
    { id: "compare-device", "aria-label": "device" },
    Array.from({ length: nDevices }, (_, k) =>
      h("option", { value: k + 1, selected: worst && worst.index === k + 1 }, `device ${k + 1}`),
    ),
  );
  const elSeries = h("div", { class: "plot", id: "plot-compare-series" });
  const elSpeed = h("div", { class: "plot", id: "plot-compare-speed" });
  const elComp = h("div", { class: "plot", id: "plot-compare-compression" });
  const elTens = h("div", { class: "plot", id: "plot-compare-tension" });

  const row = (label, f, { diff, title } = {}) =>
    h(
      "tr",
      { dataset: diff ? { diff } : {} },
      h("th", { scope: "row", title }, label),
      runs.map((r) => h("td", { class: "num" }, f(r))),
    );
  clear(root).append(
    h(
      "section",
      { class: "card" },
      h("div", { class: "card-head" }, h("h2", {}, `Compare ${runs.length} runs`)),
      h(
        "div",
        { class: "table-scroll" },
        h(
          "table",
          { class: "grid compact", id: "compare-table" },
          h(
            "thead",
            {},
            h(
              "tr",
              {},
              h("th", {}, ""),
              runs.map((r) =>
                h(
                  "th",
                  { title: r.run.name || r.run.id },
                  h("a", { href: `#/runs/${encodeURIComponent(r.run.id)}` }, r.label),
                ),
              ),
            ),
          ),
          h(
            "tbody",
            {},
            row("stopping distance", (r) =>
              Number.isFinite(r.result.summary.stopping_distance_m)
                ? fmt(r.result.summary.stopping_distance_m, 1, "m")
                : "not stopped",
            ),
            row("stopping time", (r) => fmt(r.result.summary.stopping_time_s, 2, "s")),
            row("simulated time", (r) => fmt(r.result.summary.end_time_s, 2, "s")),
            row("max deceleration", (r) => fmt(r.result.summary.max_deceleration_m_s2, 2, "m/s²")),
            ["compression", "tension"].map((which) =>
              row(`worst ${which}`, (r) => {
                const w = servedWorst(r.result)[which];
                return w ? `${fmt(w.kn, 1, "kN")} (device ${w.index})` : "—";
              }),
            ),
            diffs.fields
              .slice(0, MAX_FIELD_ROWS)
              .map((d) =>
                row(d.key, (r) => short(d.values[runs.indexOf(r)], 40), { diff: "field" }),
              ),
            diffs.vehicleCounts
              ? row("vehicles", (r) => `${diffs.vehicleCounts[runs.indexOf(r)]}`, { diff: "count" })
              : null,
            diffs.vehicles.slice(0, MAX_VEHICLE_ROWS).map((d) =>
              row(
                describePath(parsePath(d.key), null),
                (r) => short(d.values[runs.indexOf(r)], 40),
                {
                  diff: "vehicle",
                  title: d.key,
                },
              ),
            ),
          ),
        ),
      ),
      moreNote(diffs),
      !diffs.fields.length && !diffs.vehicleCounts && !diffs.vehicles.length
        ? h("p", { class: "hint" }, "The trains are identical.")
        : null,
    ),
    h(
      "div",
      { class: "plots" },
      h("div", { class: "card plot-card" }, elComp),
      h("div", { class: "card plot-card" }, elTens),
      h(
        "div",
        { class: "card plot-card" },
        h(
          "div",
          { class: "toolbar" },
          h("label", { class: "inline", for: "compare-quantity" }, "Show"),
          quantity,
          h("label", { class: "inline", for: "compare-device" }, "of"),
          device,
        ),
        elSeries,
      ),
      h("div", { class: "card plot-card" }, elSpeed),
    ),
  );
  plotCompareBars(elComp, runs, "compression");
  plotCompareBars(elTens, runs, "tension");
  const drawSeries = () => {
    const q = quantity.value;
    const index = Number(device.value);
    plotCompareLines(elSeries, runs, {
      title: `${q === "force_kn" ? "Force" : "Stroke"} of device ${index}`,
      ytitle: q === "force_kn" ? "force [kN]" : "stroke [mm]",
      unit: q === "force_kn" ? "kN" : "mm",
      pick: (r) => {
        const k = (r.series.couplings || r.result.couplings.map((c) => c.index)).indexOf(index);
        return k >= 0 ? r.series[q][k] : [];
      },
    });
  };
  quantity.addEventListener("change", drawSeries);
  device.addEventListener("change", drawSeries);
  drawSeries();
  plotCompareLines(elSpeed, runs, {
    title: "Speed of the lead vehicle",
    ytitle: "speed [km/h]",
    unit: "km/h",
    pick: (r) => (r.series.speed_kmh || [[]])[0],
  });
  if (runs.some((r) => r.run.status !== "succeeded"))
    toast("Some runs have not succeeded", "error");
}
