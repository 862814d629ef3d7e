// Runs: the list of past runs, and one run (progress, cancel, results).

import { api, links, wireDownload } from "./api.js";
import { clear, fmt, fmtDate, h, slug, toast } from "./dom.js";
import { getPath, parsePath } from "./model.js";
import { plotLines, plotLoop, plotMaxBars, setTimeRange, syncTimeAxes } from "./plots.js";
import { ensureSchema, unitOf } from "./schema.js";

const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);
const POLL_MS = 600;
const MAX_POLL_FAILURES = 60; // about two minutes of retries
const MAX_POINTS = 2000;
const LOOP_POINTS = 8000;

/** Points per line: fewer for long trains, so that four plots of n lines stay responsive. */
function plotPoints(n) {
  return n > 20 ? Math.max(400, Math.floor((MAX_POINTS * 20) / n)) : MAX_POINTS;
}

// Each mount bumps the generation; a poll loop of an older view stops by itself.
let generation = 0;

function sleep(ms) {
  return new Promise((resolve) => {
    setTimeout(resolve, ms);
  });
}

function statusBadge(status) {
  return h("span", { class: `badge status-${status}` }, status);
}

/**
 * The worst compression and tension of a result as the service chose them (its `worst`, by
 * engine.result.worst_couplings, the one home of that rule): {compression: {kn, index,
 * time_s}, tension: ...}, each null for a train without couplings.
 */
export function servedWorst(result) {
  return (result && result.worst) || { compression: null, tension: null };
}

// ------------------------------------------------------------------ the list of runs

/** A "worst compression/tension" cell: "812.3 kN · device 5", from the list item's `worst`. */
function worstCell(run, which) {
  const cell = h("td", { class: "num", dataset: { worst: which } });
  if (run.status !== "succeeded") return cell;
  const c = run.worst ? run.worst[which] : null;
  cell.textContent = c ? `${fmt(c.kn, 1, "kN")} · device ${c.index}` : "no couplings";
  if (c && c.time_s !== null) cell.title = `device ${c.index}, at ${fmt(c.time_s, 2, "s")}`;
  return cell;
}

export async function mountRunList(root, { openEditorWith, compare }) {
  const gen = ++generation;
  const selected = new Set();
  let offset = 0;
  const limit = 25;
  clear(root);
  const tbody = h("tbody");
  const pager = h("div", { class: "toolbar" });
  const compareBtn = h(
    "button",
    {
      type: "button",
      id: "compare-selected",
      class: "primary",
      disabled: true,
      onclick: () => compare([...selected]),
    },
    "Compare selected",
  );
  root.append(
    h(
      "section",
      { class: "card" },
      h(
        "div",
        { class: "card-head" },
        h("h2", {}, "Runs"),
        h(
          "span",
          { class: "hint" },
          "newest first; tick two or more finished runs to compare them",
        ),
        h("span", { class: "spacer" }),
        compareBtn,
      ),
      h(
        "div",
        { class: "table-scroll" },
        h(
          "table",
          { class: "grid runs", id: "runs-table" },
          h(
            "thead",
            {},
            h(
              "tr",
              {},
              h("th", {}, ""),
              h("th", {}, "Name"),
              h("th", {}, "Submitted"),
              h("th", {}, "Status"),
              h("th", { class: "num" }, "Stopping distance"),
              h("th", { class: "num" }, "Stopping time"),
              h("th", { class: "num" }, "Max deceleration"),
              h(
                "th",
                { class: "num", title: "largest buffer force of any device" },
                "Worst compression",
              ),
              h(
                "th",
                { class: "num", title: "largest draw-gear force of any device" },
                "Worst tension",
              ),
              h("th", { class: "num" }, "Energy residual"),
              h("th", {}, ""),
            ),
          ),
          tbody,
        ),
      ),
      pager,
    ),
  );

  const refreshCompare = () => {
    compareBtn.disabled = selected.size < 2;
    compareBtn.textContent = selected.size
      ? `Compare selected (${selected.size})`
      : "Compare selected";
  };

  const row = (run) => {
    const s = run.summary || {};
    const done = run.status === "succeeded";
    return h(
      "tr",
      { dataset: { runId: run.id } },
      h(
        "td",
        {},
        h("input", {
          type: "checkbox",
          "aria-label": `select run ${run.name || run.id} for comparison`,
          disabled: !done,
          checked: selected.has(run.id),
          onchange: (e) => {
            if (e.target.checked) selected.add(run.id);
            else selected.delete(run.id);
            refreshCompare();
          },
        }),
      ),
      h(
        "td",
        {},
        h("a", { href: `#/runs/${encodeURIComponent(run.id)}` }, run.name || run.id),
        run.cached
          ? h(
              "span",
              {
                class: "badge",
                title: "an identical train had been computed: its stored result is reused",
              },
              "cached",
            )
          : null,
      ),
      h("td", {}, fmtDate(run.created_at)),
      h(
        "td",
        {},
        statusBadge(run.status),
        run.status === "running" || run.status === "queued"
          ? h("progress", { max: 1, value: run.progress || 0, class: "mini" })
          : null,
        run.status === "failed" && run.error
          ? h("div", { class: "error-text small" }, String(run.error).slice(0, 140))
          : null,
      ),
      h("td", { class: "num" }, done ? fmt(s.stopping_distance_m, 1, "m") : ""),
      h("td", { class: "num" }, done ? fmt(s.stopping_time_s, 2, "s") : ""),
      h("td", { class: "num" }, done ? fmt(s.max_deceleration_m_s2, 2, "m/s²") : ""),
      worstCell(run, "compression"),
      worstCell(run, "tension"),
      h(
        "td",
        { class: "num" },
        done && s.energy_balance_residual !== undefined
          ? Number(s.energy_balance_residual).toExponential(1)
          : "",
      ),
      h(
        "td",
        { class: "actions" },
        h(
          "button",
          {
            type: "button",
            class: "ghost",
            onclick: async () => openEditorWith(await api.consist(run.id)),
          },
          "Edit train",
        ),
        h(
          "button",
          {
            type: "button",
            class: "ghost",
            "aria-label": `${TERMINAL.has(run.status) ? "delete" : "cancel"} run ${run.name || run.id}`,
            onclick: async () => {
              if (
                TERMINAL.has(run.status) &&
                !window.confirm(`Delete run "${run.name || run.id}" and its results?`)
              )
                return;
              try {
                await api.remove(run.id);
                selected.delete(run.id);
                load();
              } catch (err) {
                toast(err.message, "error");
              }
            },
          },
          TERMINAL.has(run.status) ? "Delete" : "Cancel",
        ),
      ),
    );
  };

  let timer = null;
  const load = async () => {
    clearTimeout(timer);
    if (gen !== generation) return;
    let page;
    try {
      page = await api.runs(limit, offset);
    } catch (err) {
      clear(tbody).append(
        h(
          "tr",
          {},
          h("td", { colspan: 11, class: "error-text" }, `Could not list runs: ${err.message}`),
        ),
      );
      return;
    }
    if (gen !== generation) return;
    const items = page.items || [];
    clear(tbody);
    if (!items.length)
      tbody.append(
        h(
          "tr",
          {},
          h("td", { colspan: 11, class: "hint" }, "No runs yet: build a train and press Run."),
        ),
      );
    for (const run of items) tbody.append(row(run));
    clear(pager);
    const total = page.total ?? items.length;
    pager.append(
      h(
        "span",
        { class: "hint" },
        total ? `${offset + 1}–${offset + items.length} of ${total}` : "",
      ),
      h(
        "button",
        {
          type: "button",
          disabled: offset === 0,
          onclick: () => {
            offset = Math.max(0, offset - limit);
            load();
          },
        },
        "← Newer",
      ),
      h(
        "button",
        {
          type: "button",
          disabled: offset + items.length >= total,
          onclick: () => {
            offset += limit;
            load();
          },
        },
        "Older →",
      ),
    );
    refreshCompare();
    if (items.some((r) => !TERMINAL.has(r.status))) timer = setTimeout(load, 1500);
  };
  await load();
}

// ------------------------------------------------------------------ one run

export async function mountRun(root, id, { openEditorWith }) {
  const gen = ++generation;
  clear(root);
  const head = h("div", { class: "card run-head" });
  const body = h("div", { id: "run-body" });
  root.append(head, body);

  const progress = h("progress", { id: "run-progress", max: 1, value: 0 });
  const progressText = h("span", { id: "run-progress-text", class: "hint" });
  const status = h("span", { id: "run-status" });
  const cancel = h(
    "button",
    {
      type: "button",
      id: "cancel-run",
      onclick: async () => {
        cancel.disabled = true;
        try {
          await api.remove(id);
          toast("Run cancelled");
        } catch (err) {
          toast(`Could not cancel: ${err.message}`, "error");
          cancel.disabled = false;
        }
      },
    },
    "Cancel run",
  );
  const title = h("h2", { id: "run-title" }, "Run");
  head.append(
    h(
      "div",
      { class: "card-head" },
      title,
      status,
      h("span", { class: "spacer" }),
      h("a", { href: "#/runs" }, "← all runs"),
    ),
    h("div", { class: "toolbar", id: "run-progress-row" }, progress, progressText, cancel),
  );

  let run;
  let failures = 0;
  for (;;) {
    try {
      run = await api.run(id);
      failures = 0;
    } catch (err) {
      if (gen !== generation) return;
      // a run survives a restart of the service: keep asking for a while (not for a 4xx)
      failures += 1;
      if (err.status && err.status < 500) failures = MAX_POLL_FAILURES;
      if (!run || failures >= MAX_POLL_FAILURES) {
        clear(body).append(
          h("div", { class: "card error-text" }, `Could not load run ${id}: ${err.message}`),
        );
        return;
      }
      progressText.textContent = `service unreachable (${err.message}), retrying…`;
      await sleep(POLL_MS * 3);
      continue;
    }
    if (gen !== generation) return;
    title.textContent = run.name || `Run ${id}`;
    document.title = `${run.name || id} — ltdsim`;
    clear(status).append(statusBadge(run.status));
    if (run.cached) status.append(h("span", { class: "badge" }, "cached result"));
    progress.value = run.status === "succeeded" ? 1 : run.progress || 0;
    progressText.textContent =
      run.status === "queued"
        ? "waiting for a free worker… (you may leave this page: the run goes on and stays in the list)"
        : run.status === "running"
          ? `${Math.round((run.progress || 0) * 100)} %`
          : run.status === "succeeded"
            ? `finished ${fmtDate(run.finished_at)}`
            : `${run.status} ${fmtDate(run.finished_at)}`;
    cancel.hidden = TERMINAL.has(run.status);
    if (TERMINAL.has(run.status)) break;
    await sleep(POLL_MS);
    if (gen !== generation) return;
  }

  if (run.status !== "succeeded") {
    head.querySelector("#run-progress-row").hidden =
      run.status !== "failed" && run.status !== "cancelled";
    clear(body).append(
      h(
        "div",
        { class: "card" },
        run.status === "failed"
          ? h(
              "p",
              { class: "error-text", id: "run-error" },
              `The run failed: ${run.error || "no reason given"}`,
            )
          : h("p", {}, "The run was cancelled."),
        h(
          "button",
          { type: "button", onclick: async () => openEditorWith(await api.consist(id)) },
          "Open its train in the editor",
        ),
      ),
    );
    return;
  }
  head.querySelector("#run-progress-row").hidden = true;

  clear(body).append(h("p", { class: "hint" }, "Loading results…"));
  let result, series, consist, paper;
  try {
    [result, consist, paper] = await Promise.all([
      api.result(id),
      api.consist(id),
      loadPaperPreset(),
      ensureSchema(), // the units of the train's fields in the summary
    ]);
    series = await api.series(id, {
      quantities: "stroke_mm,force_kn,speed_kmh,brake_force_kn",
      max_points: plotPoints((consist.vehicles || []).length),
    });
  } catch (err) {
    if (gen !== generation) return;
    clear(body).append(
      h("div", { class: "card error-text" }, `Could not load the results: ${err.message}`),
    );
    return;
  }
  if (gen !== generation) return;
  renderResults(body, { id, run, result, series, consist, paper, openEditorWith });
}

function vehicleNames(consist, series) {
  const vs = (consist && consist.vehicles) || [];
  const numbers = series.vehicles || vs.map((_, k) => k + 1);
  return numbers.map(
    (n) => `vehicle ${n}${vs[n - 1] && vs[n - 1].name ? ` (${vs[n - 1].name})` : ""}`,
  );
}

function couplingNames(result, series) {
  const byIndex = new Map((result.couplings || []).map((c) => [c.index, c]));
  const numbers = series.couplings || (result.couplings || []).map((c) => c.index);
  return numbers.map((n) => {
    const c = byIndex.get(n);
    return `device ${n}${c && c.between ? ` (${c.between.join("–")})` : ""}`;
  });
}

/** Short legend entries: "1 engine–coach 1" (the hover names the device in full). */
function shortNames(names) {
  return names.map((n) => n.replace(/^(device|vehicle) (\d+) \((.*)\)$/, "$2 $3"));
}

/** The seed paper's train: the paper preset by name, or the same vehicle masses in order. */
function isPaperTrain(consist, paper) {
  if (!consist || !paper) return false;
  if (consist.name === paper.name) return true;
  const masses = (c) => (c.vehicles || []).map((v) => Number(v.mass_t));
  const a = masses(consist);
  const b = masses(paper);
  return a.length === b.length && a.every((m, k) => m === b[k]);
}

let paperPreset = null; // Promise of the paper preset, or of null where there is none

function loadPaperPreset() {
  paperPreset ??= api.preset("paper").catch(() => null);
  return paperPreset;
}

/** "11 vehicles, 160 km/h, wave 250 m/s": the train's fields with the schema's units. */
function trainHint(consist) {
  const withItsUnit = (path) => {
    const parts = parsePath(path);
    const unit = unitOf(parts);
    const value = getPath(consist, parts);
    return unit ? `${value} ${unit}` : String(value);
  };
  const speed = withItsUnit("scenario.initial_speed_kmh");
  const wave = withItsUnit("brake_system.wave_speed_m_s");
  return `${consist.vehicles.length} vehicles, ${speed}, wave ${wave}`;
}

function summaryPanel({ id, run, result, consist, paper }) {
  const s = result.summary || {};
  const worst = servedWorst(result);
  const between = (w) => {
    const c = (result.couplings || []).find((x) => x.index === w.index);
    return c && c.between ? ` (${c.between.join("–")})` : "";
  };
  const phases = s.phases || {};
  const solver = s.solver || {};
  const warnings = s.warnings || [];
  const residual = Number(s.energy_balance_residual);
  const fig = (label, value, sub, idName) =>
    h(
      "div",
      { class: "figure-box", id: idName },
      h("div", { class: "label" }, label),
      h("div", { class: "value" }, value),
      sub ? h("div", { class: "sub" }, sub) : null,
    );
  const downloads = h(
    "div",
    { class: "downloads" },
    h("a", { class: "button", id: "download-csv", href: links.csv(id) }, "Full data (CSV)"),
    h("a", { class: "button", id: "download-report", href: links.report(id) }, "HTML report"),
    h("a", { class: "button ghost", id: "download-result", href: links.result(id) }, "Result JSON"),
    h(
      "a",
      { class: "button ghost", id: "download-consist", href: links.consist(id) },
      "Train JSON",
    ),
  );
  const base = slug(run.name || id);
  wireDownload(downloads.querySelector("#download-csv"), `${base}-series.csv`);
  wireDownload(downloads.querySelector("#download-report"), `${base}-report.html`);
  wireDownload(downloads.querySelector("#download-result"), `${base}-result.json`);
  wireDownload(downloads.querySelector("#download-consist"), `${base}-consist.json`);
  return h(
    "section",
    { class: "card", id: "summary-panel", "aria-labelledby": "summary-title" },
    h(
      "div",
      { class: "card-head" },
      h("h2", { id: "summary-title" }, "Summary"),
      h("span", { class: "hint" }, consist ? trainHint(consist) : ""),
      h("span", { class: "spacer" }),
      downloads,
    ),
    h(
      "div",
      { class: "figures" },
      Number.isFinite(s.stopping_distance_m)
        ? fig(
            "Stopping distance",
            fmt(s.stopping_distance_m, 1, "m"),
            `lead vehicle, time ${fmt(s.stopping_time_s, 2, "s")}`,
            "fig-stopping",
          )
        : fig(
            "Stopping distance",
            "not stopped",
            `the run ended at ${fmt(s.end_time_s, 2, "s")} (scenario: end after a duration)`,
            "fig-stopping",
          ),
      fig("Max deceleration", fmt(s.max_deceleration_m_s2, 2, "m/s²")),
      ["compression", "tension"].map((which) => {
        const w = worst[which];
        if (!w) return null;
        return fig(
          `Worst ${which}`,
          fmt(w.kn, 1, "kN"),
          `device ${w.index}${between(w)} at ${fmt(w.time_s, 2, "s")}`,
          `fig-worst-${which}`,
        );
      }),
      fig(
        "Energy balance residual",
        Number.isFinite(residual) ? residual.toExponential(2) : "—",
        Number.isFinite(residual)
          ? Math.abs(residual) < 1e-3
            ? "kinetic energy accounted for"
            : "large: check the solver tolerance"
          : "",
        "fig-energy",
      ),
      fig(
        "Braking phases",
        `${fmt(phases.wave_at_last_vehicle_s, 2)} / ${fmt(phases.first_full_pressure_s, 2)} / ${fmt(phases.all_full_pressure_s, 2)} s`,
        [
          "wave at last · first full · all full",
          isPaperTrain(consist, paper)
            ? [
                " ",
                h(
                  "span",
                  {
                    id: "paper-phases",
                    class: "explained",
                    title:
                      "The seed paper's figures: 0.9 / 4.5 / 5.4 s. The paper's coaches are shorter " +
                      "than the preset's 26.4 m UIC-Z coaches, so its braking wave reaches the last " +
                      "one 0.14 s sooner (docs/paper-reproduction.md).",
                  },
                  "(paper: 0.9 / 4.5 / 5.4 s)",
                ),
              ]
            : null,
        ],
        "fig-phases",
      ),
      fig(
        "Solver",
        solver.method || "—",
        `${solver.steps ?? "?"} steps, rtol ${solver.rtol ?? "?"}, ${fmt(solver.wall_s, 3, "s")} wall`,
      ),
    ),
    h(
      "div",
      { id: "warnings", class: warnings.length ? "warnings" : "hint" },
      warnings.length
        ? [
            h("strong", {}, `Warnings (${warnings.length}):`),
            h(
              "ul",
              {},
              warnings.map((w) => h("li", {}, w)),
            ),
          ]
        : "No warnings.",
    ),
  );
}

function couplingTable(result) {
  return h(
    "details",
    { class: "card", id: "coupling-table" },
    h("summary", {}, h("strong", {}, "Per-device maxima (table)")),
    h(
      "div",
      { class: "table-scroll" },
      h(
        "table",
        { class: "grid compact" },
        h(
          "thead",
          {},
          h(
            "tr",
            {},
            [
              "#",
              "between",
              "max compression [kN]",
              "at [s]",
              "max tension [kN]",
              "at [s]",
              "min stroke [mm]",
              "max stroke [mm]",
              "friction energy [kJ]",
            ].map((t) => h("th", {}, t)),
          ),
        ),
        h(
          "tbody",
          {},
          (result.couplings || []).map((c) =>
            h(
              "tr",
              {},
              h("td", { class: "num" }, String(c.index)),
              h("td", {}, (c.between || []).join(" – ")),
              h("td", { class: "num" }, fmt(c.max_compression_kn, 2)),
              h("td", { class: "num" }, fmt(c.max_compression_time_s, 3)),
              h("td", { class: "num" }, fmt(c.max_tension_kn, 2)),
              h("td", { class: "num" }, fmt(c.max_tension_time_s, 3)),
              h("td", { class: "num" }, fmt(c.min_stroke_mm, 2)),
              h("td", { class: "num" }, fmt(c.max_stroke_mm, 2)),
              h("td", { class: "num" }, fmt(c.friction_energy_kj, 3)),
            ),
          ),
        ),
      ),
    ),
  );
}

function renderResults(body, ctx) {
  const { id, result, series, consist, openEditorWith } = ctx;
  const s = result.summary || {};
  const t = series.t_s || [];
  const plot = (plotId, label) =>
    h("div", { class: "plot", id: plotId, role: "img", "aria-label": label });
  const elStroke = plot("plot-strokes", "strokes of all devices over time");
  const elForce = plot("plot-forces", "forces of all devices over time");
  const elBrake = plot("plot-brake", "brake force of each vehicle over time");
  const elSpeed = plot("plot-speed", "speed over time");
  const elComp = plot("plot-max-compression", "max compression force per device");
  const elTens = plot("plot-max-tension", "max tension force per device");
  const elLoop = plot("plot-loop", "force-stroke loop of one device");
  const couplings = result.couplings || [];
  const worst = servedWorst(result).compression;
  const deviceSelect = h(
    "select",
    { id: "loop-device", "aria-label": "device for the force–stroke loop" },
    couplings.map((c) =>
      h(
        "option",
        { value: c.index, selected: worst && c.index === worst.index },
        `device ${c.index} (${(c.between || []).join("–")})`,
      ),
    ),
  );
  const end = t.length ? t[t.length - 1] : 0;
  // the figures' time window is the service's (result.figure_window, the rule the HTML
  // report uses too: app/report.py, figure_window)
  const phases = s.phases || {};
  const { window_s: window, opens_on_window: opens } = result.figure_window;
  const xrange = opens ? [0, window] : undefined;
  const windowButtons = [
    [`0–${window} s`, [0, window]],
    [`0–${2 * window} s`, [0, 2 * window]],
    ["whole run", null],
  ]
    .filter(([, r]) => !r || r[1] < end)
    .map(([label, range]) =>
      h(
        "button",
        { type: "button", class: "ghost", onclick: () => setTimeRange(timePlots, range) },
        label,
      ),
    );
  // a single vehicle has no couplings: its device plots say so instead of empty axes
  const hasDevices = couplings.length > 0;
  const timePlots = hasDevices ? [elStroke, elForce, elBrake] : [elBrake];

  clear(body).append(
    summaryPanel(ctx),
    h(
      "div",
      { class: "toolbar plot-toolbar" },
      h(
        "span",
        { class: "hint" },
        "Time axis of strokes, forces and brake forces (zooming one zooms all three):",
      ),
      windowButtons,
      h("span", { class: "spacer" }),
      h(
        "span",
        { class: "hint" },
        "Click a legend entry to hide a line, double-click to show only it.",
      ),
      h(
        "button",
        { type: "button", onclick: async () => openEditorWith(consist) },
        "Edit this train",
      ),
    ),
    h(
      "div",
      { class: "plots" },
      h("div", { class: "card plot-card" }, elStroke),
      h("div", { class: "card plot-card" }, elForce),
      h("div", { class: "card plot-card" }, elBrake),
      h("div", { class: "card plot-card" }, elSpeed),
      h("div", { class: "card plot-card" }, elComp),
      h("div", { class: "card plot-card" }, elTens),
      h(
        "div",
        { class: "card plot-card" },
        h(
          "div",
          { class: "toolbar" },
          h("label", { class: "inline", for: "loop-device" }, "Device"),
          deviceSelect,
        ),
        elLoop,
      ),
      couplingTable(result),
    ),
  );

  const cNames = couplingNames(result, series);
  const vNames = vehicleNames(consist, series);
  if (hasDevices) {
    plotLines(elStroke, {
      t,
      rows: series.stroke_mm || [],
      names: cNames,
      legendNames: shortNames(cNames),
      legendTitle: "device",
      title: "Strokes vs time — paper fig. 4",
      ytitle: "stroke [mm]  (< 0 compression)",
      unit: "mm",
      digits: 2,
      phases,
      xrange,
    });
    plotLines(elForce, {
      t,
      rows: series.force_kn || [],
      names: cNames,
      legendNames: shortNames(cNames),
      legendTitle: "device",
      title: "Forces vs time — paper fig. 5",
      ytitle: "force [kN]  (< 0 compression)",
      unit: "kN",
      phases,
      xrange,
    });
    plotMaxBars(elComp, couplings, "compression");
    plotMaxBars(elTens, couplings, "tension");
  } else {
    for (const el of [elStroke, elForce, elComp, elTens, elLoop]) {
      el.classList.add("plot-empty");
      el.textContent = "No couplings: a single vehicle has no buffers or draw gear to plot.";
    }
    deviceSelect.parentElement.hidden = true;
  }
  plotLines(elBrake, {
    t,
    rows: series.brake_force_kn || [],
    names: vNames,
    legendNames: shortNames(vNames),
    legendTitle: "vehicle",
    title: "Brake force of each vehicle — paper fig. 4 (brakes)",
    ytitle: "brake force [kN]",
    unit: "kN",
    phases,
    xrange,
  });
  const nv = (series.speed_kmh || []).length;
  plotLines(elSpeed, {
    t,
    rows: series.speed_kmh || [],
    names: vNames,
    legendNames: shortNames(vNames),
    legendTitle: "vehicle",
    title: "Speed vs time",
    ytitle: "speed [km/h]",
    unit: "km/h",
    digits: 2,
    // the vehicles' speeds differ by less than a line width: show the first and last
    legendOnly: (k) => k !== 0 && k !== nv - 1,
  });
  syncTimeAxes(timePlots);

  const drawLoop = async () => {
    const index = Number(deviceSelect.value);
    const name = couplingNames(result, { couplings: [index] })[0];
    try {
      const one = await api.series(id, {
        quantities: "stroke_mm,force_kn",
        couplings: String(index),
        max_points: LOOP_POINTS,
      });
      plotLoop(elLoop, {
        t: one.t_s,
        stroke: one.stroke_mm[0],
        force: one.force_kn[0],
        name,
        trange: xrange,
      });
    } catch (err) {
      elLoop.textContent = `Could not load the loop: ${err.message}`;
    }
  };
  deviceSelect.addEventListener("change", drawLoop);
  if (hasDevices) drawLoop();
}
