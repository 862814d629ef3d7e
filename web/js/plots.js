// Plotly figures of a run, after the seed paper's figures (see docs/dashboard.md).
// plotly.js is the copy the app serves at /vendor/plotly.min.js (window.Plotly).

import PLOT_STYLE from "../plot-style.json" with { type: "json" };

const FONT = {
  family: "system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif",
  size: 12,
  color: "#1f2933",
};
const CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

// Colours, the train ramp and the phase marks are shared with the HTML report (app/report.py
// reads the same file), so a run's figures look alike in both.
export const STYLE = PLOT_STYLE;
export const RUN_COLORS = STYLE.run_colors;
const RAMP = STYLE.train_ramp.stops;

export function trainColor(k, n) {
  const x = n <= 1 ? 0 : (k / (n - 1)) * STYLE.train_ramp.end;
  const pos = x * (RAMP.length - 1);
  const i = Math.min(Math.floor(pos), RAMP.length - 2);
  const f = pos - i;
  const c = RAMP[i].map((v, j) => Math.round(v + (RAMP[i + 1][j] - v) * f));
  return `rgb(${c.join(",")})`;
}

function plotly() {
  return window.Plotly || null;
}

function missingPlotly(el) {
  el.textContent = "plotly.js did not load (vendor/plotly.min.js): plots are unavailable.";
  el.classList.add("plot-missing");
}

function baseLayout(title, xtitle, ytitle, extra = {}) {
  return {
    title: { text: title, font: { size: 14 }, x: 0.01, xanchor: "left" },
    font: FONT,
    margin: { l: 62, r: 12, t: 36, b: 44 },
    xaxis: { title: { text: xtitle }, zeroline: false, gridcolor: STYLE.grid },
    yaxis: {
      title: { text: ytitle },
      zeroline: true,
      zerolinecolor: STYLE.zero_line,
      gridcolor: STYLE.grid,
    },
    hovermode: "closest",
    legend: { font: { size: 10 }, tracegroupgap: 0 },
    paper_bgcolor: "#fff",
    plot_bgcolor: "#fff",
    ...extra,
  };
}

function draw(el, traces, layout) {
  const P = plotly();
  if (!P) return missingPlotly(el);
  return P.react(el, traces, layout, CONFIG);
}

/** Vertical lines at the braking phases (summary.phases; paper: 0.9 s, 4.5 s, 5.4 s). */
export function phaseMarks(phases) {
  const marks = STYLE.phase_marks.marks.filter(([key]) => phases && Number.isFinite(phases[key]));
  return {
    shapes: marks.map(([key]) => ({
      type: "line",
      xref: "x",
      yref: "paper",
      x0: phases[key],
      x1: phases[key],
      y0: 0,
      y1: 1,
      line: STYLE.phase_marks.line,
    })),
    annotations: marks.map(([key, label], j) => ({
      xref: "x",
      yref: "paper",
      x: phases[key],
      y: 1 - j * 0.07,
      text: `${label} ${phases[key].toFixed(2)} s`,
      showarrow: false,
      xanchor: "left",
      yanchor: "top",
      font: { size: 10, color: STYLE.phase_marks.label_color },
      bgcolor: "rgba(255,255,255,0.75)",
    })),
  };
}

/**
 * One line per coupling or vehicle over time.
 * names: legend names; unit: for the hover; kind: "device" or "vehicle".
 */
export function plotLines(
  el,
  {
    t,
    rows,
    names,
    legendNames,
    legendTitle,
    title,
    ytitle,
    unit,
    digits = 1,
    phases,
    xrange,
    legendOnly,
  },
) {
  const n = rows.length;
  const traces = rows.map((y, k) => ({
    type: "scatter",
    mode: "lines",
    x: t,
    y,
    name: (legendNames || names)[k],
    line: { width: 1.4, color: trainColor(k, n) },
    visible: legendOnly && legendOnly(k) ? "legendonly" : true,
    hovertemplate: `<b>${names[k]}</b><br>t = %{x:.3f} s<br>%{y:.${digits}f} ${unit}<extra></extra>`,
  }));
  const marks = phaseMarks(phases);
  const layout = baseLayout(title, "time [s]", ytitle, marks);
  if (legendTitle) layout.legend.title = { text: legendTitle, font: { size: 10 } };
  if (xrange) layout.xaxis.range = xrange;
  return draw(el, traces, layout);
}

/** Max compression or max tension per device as bars (paper figures 6 and 7). */
export function plotMaxBars(el, couplings, which) {
  const compression = which === "compression";
  const key = compression ? "max_compression_kn" : "max_tension_kn";
  const tkey = compression ? "max_compression_time_s" : "max_tension_time_s";
  const y = couplings.map((c) => c[key]);
  const trace = {
    type: "bar",
    x: couplings.map((c) => String(c.index)),
    y,
    name: compression ? "max compression" : "max tension",
    marker: { color: STYLE.bars[which] },
    // value labels as in the paper's bar charts, while they still fit
    text: y.length <= 24 ? y.map((v) => v.toFixed(1)) : undefined,
    textposition: "outside",
    cliponaxis: false,
    customdata: couplings.map((c) => [(c.between || []).join(" – "), c[tkey]]),
    hovertemplate:
      "<b>device %{x}</b> (%{customdata[0]})<br>%{y:.2f} kN at t = %{customdata[1]:.3f} s<extra></extra>",
  };
  const layout = baseLayout(
    compression
      ? "Max compression force per device (buffers) — paper fig. 6"
      : "Max tension force per device (draw gear) — paper fig. 7",
    "device (coupling) number, from the front",
    compression ? "max compression [kN]" : "max tension [kN]",
  );
  layout.xaxis.type = "category";
  layout.yaxis.rangemode = "tozero";
  // a device that never works on this side shows 0, not an axis of nano-newtons
  const top = Math.max(0, ...y);
  if (top < 1) layout.yaxis.range = [0, 1];
  layout.yaxis.exponentformat = "power";
  layout.margin.t = 44;
  return draw(el, [trace], layout);
}

/** Force–stroke loop of one device (paper figure 2); colour runs with time over `trange`
 * (the time plots' window; later points share the last colour), else over the whole run. */
export function plotLoop(el, { t, stroke, force, name, trange }) {
  const trace = {
    type: "scatter",
    mode: "lines+markers",
    x: stroke,
    y: force,
    name,
    line: { width: 1, color: STYLE.loop_line },
    marker: {
      size: 3,
      color: t,
      colorscale: "Viridis",
      showscale: true,
      colorbar: { title: { text: "t [s]" }, thickness: 10 },
      ...(trange ? { cmin: trange[0], cmax: trange[1] } : {}),
    },
    customdata: t,
    hovertemplate: `<b>${name}</b><br>stroke %{x:.2f} mm<br>force %{y:.2f} kN<br>t = %{customdata:.3f} s<extra></extra>`,
  };
  const layout = baseLayout(
    `Force–stroke loop, ${name} — paper fig. 2`,
    "stroke [mm]  (< 0 compression, > 0 extension)",
    "force [kN]  (< 0 compression)",
  );
  layout.xaxis.zeroline = true;
  layout.xaxis.zerolinecolor = STYLE.zero_line;
  return draw(el, [trace], layout);
}

export function plotFillCurves(el, curves) {
  const names = Object.keys(curves);
  const traces = names.map((name, k) => {
    const pts = (
      curves[name] && Array.isArray(curves[name].points) ? curves[name].points : []
    ).filter(
      (p) => Array.isArray(p) && Number.isFinite(Number(p[0])) && Number.isFinite(Number(p[1])),
    );
    const last = pts.length ? Number(pts[pts.length - 1][0]) : 0;
    // held at the last value after the last point (MODEL.md §3)
    const x = [...pts.map((p) => Number(p[0])), last + 1.5];
    const y = [...pts.map((p) => Number(p[1])), pts.length ? Number(pts[pts.length - 1][1]) : 0];
    return {
      type: "scatter",
      mode: pts.length > 40 ? "lines" : "lines+markers",
      x,
      y,
      name,
      line: { color: RUN_COLORS[k % RUN_COLORS.length], width: 2 },
      marker: { size: 5 },
      hovertemplate: `<b>${name}</b><br>%{x:.3f} s<br>p/p_max %{y:.3f}<extra></extra>`,
    };
  });
  const layout = baseLayout("Fill curves", "seconds since the distributor started", "p / p_max");
  layout.yaxis.range = [0, 1.08];
  // inside, bottom right: a fill curve rises to the top left, that corner stays free
  layout.legend = {
    x: 0.98,
    xanchor: "right",
    y: 0.04,
    yanchor: "bottom",
    bgcolor: "rgba(255,255,255,0.8)",
    font: { size: 10 },
  };
  layout.margin = { l: 48, r: 10, t: 32, b: 44 };
  return draw(el, traces, layout);
}

export function plotGradient(el, segments) {
  const segs = segments.filter(
    (s) => Number.isFinite(Number(s.from_m)) && Number.isFinite(Number(s.permille)),
  );
  const x = [];
  const y = [];
  const end = segs.length ? Number(segs[segs.length - 1].from_m) + 1000 : 1000;
  segs.forEach((s, k) => {
    x.push(Number(s.from_m), k + 1 < segs.length ? Number(segs[k + 1].from_m) : end);
    y.push(Number(s.permille), Number(s.permille));
  });
  const layout = baseLayout(
    "Gradient profile",
    "track position from the train's front at t = 0 [m]",
    "gradient [‰]",
  );
  layout.margin = { l: 48, r: 10, t: 32, b: 44 };
  layout.showlegend = false;
  return draw(
    el,
    [
      {
        type: "scatter",
        mode: "lines",
        x,
        y,
        line: { color: STYLE.profile_line, width: 2 },
        hovertemplate: "%{x:.0f} m: %{y:.1f} ‰<extra></extra>",
      },
    ],
    layout,
  );
}

/** Grouped bars of several runs on the same axes (compare view). */
export function plotCompareBars(el, runs, which) {
  const compression = which === "compression";
  const key = compression ? "max_compression_kn" : "max_tension_kn";
  const traces = runs.map((run, k) => ({
    type: "bar",
    x: run.result.couplings.map((c) => String(c.index)),
    y: run.result.couplings.map((c) => c[key]),
    name: run.label,
    marker: { color: RUN_COLORS[k % RUN_COLORS.length] },
    hovertemplate: `<b>${run.label}</b><br>device %{x}: %{y:.2f} kN<extra></extra>`,
  }));
  const layout = baseLayout(
    compression ? "Max compression per device" : "Max tension per device",
    "device number",
    compression ? "max compression [kN]" : "max tension [kN]",
    { barmode: "group" },
  );
  layout.xaxis.type = "category";
  layout.legend = { orientation: "h", y: -0.3, font: { size: 11 } };
  layout.margin.b = 90;
  return draw(el, traces, layout);
}

/** The same quantity of several runs over time on the same axes. */
export function plotCompareLines(el, runs, { title, ytitle, unit, pick }) {
  const traces = runs.map((run, k) => ({
    type: "scatter",
    mode: "lines",
    x: run.series.t_s,
    y: pick(run),
    name: run.label,
    line: { width: 1.6, color: RUN_COLORS[k % RUN_COLORS.length] },
    hovertemplate: `<b>${run.label}</b><br>t = %{x:.3f} s<br>%{y:.2f} ${unit}<extra></extra>`,
  }));
  const layout = baseLayout(title, "time [s]", ytitle);
  layout.legend = { orientation: "h", y: -0.3, font: { size: 11 } };
  layout.margin.b = 90;
  return draw(el, traces, layout);
}

/** Keep the time axes of several plots in step when one is zoomed or panned. */
export function syncTimeAxes(elements) {
  const P = plotly();
  if (!P) return;
  let busy = false;
  for (const el of elements) {
    el.on("plotly_relayout", (ev) => {
      if (busy) return;
      const update = {};
      if ("xaxis.range[0]" in ev) {
        update["xaxis.range"] = [ev["xaxis.range[0]"], ev["xaxis.range[1]"]];
      } else if (Array.isArray(ev["xaxis.range"])) {
        update["xaxis.range"] = ev["xaxis.range"];
      } else if (ev["xaxis.autorange"]) {
        update["xaxis.autorange"] = true;
      } else return;
      busy = true;
      Promise.all(elements.filter((o) => o !== el).map((o) => P.relayout(o, update))).finally(
        () => {
          busy = false;
        },
      );
    });
  }
}

export function setTimeRange(elements, range) {
  const P = plotly();
  if (!P) return;
  const update = range ? { "xaxis.range": range } : { "xaxis.autorange": true };
  for (const el of elements) P.relayout(el, update);
}
