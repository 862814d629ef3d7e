// The public REST API (/api/v1), the only thing this page talks to.
// URLs are relative so the page works behind any host, port or path prefix.

const BASE = "api/v1";
const KEY_STORAGE = "ltdsim.apiKey";

export class ApiError extends Error {
  constructor(status, message, detail) {
    super(message);
    this.status = status;
    this.detail = detail; // the 422 "detail" list, or null
  }
}

export function apiKey() {
  return localStorage.getItem(KEY_STORAGE) || "";
}

export function setApiKey(key) {
  if (key) localStorage.setItem(KEY_STORAGE, key);
  else localStorage.removeItem(KEY_STORAGE);
}

/** Absolute-path URL of an API route, relative to the page's own location. */
export function url(path, params) {
  const u = new URL(`${BASE}${path}`, document.baseURI);
  for (const [k, v] of Object.entries(params || {})) {
    if (v !== undefined && v !== null && v !== "") u.searchParams.set(k, v);
  }
  return u.pathname + u.search;
}

function headers(extra) {
  const h = { Accept: "application/json", ...extra };
  const key = apiKey();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

// Listeners told about 401/403 (the page then asks for a key).
const authListeners = [];
export function onAuthProblem(fn) {
  authListeners.push(fn);
}

async function errorFrom(response) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  let detail = null;
  let message = `${response.status} ${response.statusText}`;
  if (body && Array.isArray(body.detail)) {
    detail = body.detail;
    message = detail.map((d) => `${d.path || (d.loc || []).join(".")}: ${d.msg}`).join("; ");
  } else if (body && typeof body.detail === "string") {
    message = body.detail;
  } else if (body && body.detail && typeof body.detail === "object") {
    message = body.detail.message || body.detail.msg || JSON.stringify(body.detail);
  }
  if (response.status === 401 || response.status === 403) {
    for (const fn of authListeners) fn(response.status, message);
  }
  return new ApiError(response.status, message, detail);
}

/**
 * A request to the service's API; the answer's JSON (or text), null for 204.
 * @param {string} method
 * @param {string} path below the API prefix
 * @param {{params?: Record<string, any>, body?: unknown, signal?: AbortSignal}} [options]
 * @returns {Promise<any>}
 */
export async function request(method, path, { params, body, signal } = {}) {
  const init = { method, headers: headers(), signal };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const response = await fetch(url(path, params), init);
  if (!response.ok) throw await errorFrom(response);
  if (response.status === 204) return null;
  const type = response.headers.get("Content-Type") || "";
  return type.includes("json") ? response.json() : response.text();
}

export const api = {
  health: () => request("GET", "/health"),
  consistSchema: () => request("GET", "/schemas/consist"),
  presets: () => request("GET", "/presets"),
  preset: (name) => request("GET", `/presets/${encodeURIComponent(name)}`),
  validate: (consist) => request("POST", "/validate", { body: consist }),
  // the trip card's effort curves, the driver's schedule and the facts of a consist
  previewTrip: (consist) => request("POST", "/previews/trip", { body: consist }),
  // vehicles' B_max = μ·m·g in its three forms (μ, kN, % of weight), from the one given
  brakeEffort: (vehicles) => request("POST", "/previews/brake-effort", { body: { vehicles } }),
  submit: (consist) => request("POST", "/simulations", { body: consist }),
  runs: (limit = 50, offset = 0) => request("GET", "/simulations", { params: { limit, offset } }),
  // a page of the runs list: {limit, offset, q, tag, status}, the empty ones left out
  runList: (params) => request("GET", "/simulations", { params }),
  patchRun: (id, body) => request("PATCH", `/simulations/${encodeURIComponent(id)}`, { body }),
  run: (id) => request("GET", `/simulations/${encodeURIComponent(id)}`),
  remove: (id) => request("DELETE", `/simulations/${encodeURIComponent(id)}`),
  consist: (id) => request("GET", `/simulations/${encodeURIComponent(id)}/consist`),
  result: (id) => request("GET", `/simulations/${encodeURIComponent(id)}/result`),
  series: (id, params) =>
    request("GET", `/simulations/${encodeURIComponent(id)}/series`, { params }),
  // the train library: saved trains with their history of versions
  trains: (params) => request("GET", "/trains", { params }),
  train: (id) => request("GET", `/trains/${encodeURIComponent(id)}`),
  createTrain: (body) => request("POST", "/trains", { body }),
  saveVersion: (id, body) =>
    request("POST", `/trains/${encodeURIComponent(id)}/versions`, { body }),
  versions: (id, params) =>
    request("GET", `/trains/${encodeURIComponent(id)}/versions`, { params }),
  version: (id, number) =>
    request("GET", `/trains/${encodeURIComponent(id)}/versions/${encodeURIComponent(number)}`),
  patchTrain: (id, body) => request("PATCH", `/trains/${encodeURIComponent(id)}`, { body }),
  removeTrain: (id) => request("DELETE", `/trains/${encodeURIComponent(id)}`),
};

export const links = {
  csv: (id) => url(`/simulations/${encodeURIComponent(id)}/series`, { format: "csv" }),
  report: (id) => url(`/simulations/${encodeURIComponent(id)}/report`),
  result: (id) => url(`/simulations/${encodeURIComponent(id)}/result`),
  consist: (id) => url(`/simulations/${encodeURIComponent(id)}/consist`),
  parquet: (id) => url(`/simulations/${encodeURIComponent(id)}/series`, { format: "parquet" }),
  maxima: (id, format) =>
    url(`/simulations/${encodeURIComponent(id)}/maxima`, { format: format || "csv" }),
};

/**
 * The file name the service gives a download (app/exports/formats.py download_name): the run's
 * name as an ASCII slug, its short id and what it is, e.g. "paper-train-3f2a9c1b-series.csv".
 * Used where the page saves the file itself (with an API key), so the name is the same.
 */
export function downloadName(name, id, what, extension) {
  const base =
    String(name || "")
      .normalize("NFKD")
      .replace(/[\u0080-\uffff]/g, "")
      .toLowerCase()
      .replace(/[^a-z0-9]+/g, "-")
      .replace(/^-+|-+$/g, "")
      .slice(0, 60)
      .replace(/-+$/g, "") || "run";
  return `${base}-${String(id).slice(0, 8)}-${what}.${extension}`;
}

/**
 * Make a download link work when an API key is set: a plain <a href> cannot send the
 * Authorization header, so with a key the file is fetched and handed over as a blob.
 */
export function wireDownload(anchor, filename) {
  anchor.setAttribute("download", filename);
  anchor.addEventListener("click", async (event) => {
    if (!apiKey()) return; // the plain link works
    event.preventDefault();
    const response = await fetch(anchor.getAttribute("href"), {
      headers: headers({ Accept: "*/*" }),
    });
    if (!response.ok) {
      const err = await errorFrom(response);
      anchor.dispatchEvent(
        new CustomEvent("download-error", { bubbles: true, detail: err.message }),
      );
      return;
    }
    const blob = await response.blob();
    const href = URL.createObjectURL(blob);
    const a = document.createElement("a");
    a.href = href;
    a.download = filename;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(href), 10000);
  });
}

// Studies (issue #12): sweeps, Monte Carlo and sensitivity over a base consist.
const studyPath = (id) => `/studies/${encodeURIComponent(id)}`;
Object.assign(api, {
  createStudy: (body) => request("POST", "/studies", { body }),
  studies: (params) => request("GET", "/studies", { params }),
  study: (id) => request("GET", studyPath(id)),
  cancelStudy: (id) => request("POST", `${studyPath(id)}/cancel`),
  removeStudy: (id) => request("DELETE", studyPath(id)),
  studyRuns: (id, params) => request("GET", `${studyPath(id)}/runs`, { params }),
  // a normal run (with series) of run k's consist: the answer of POST /simulations
  openStudyRun: (id, k) =>
    request("POST", `${studyPath(id)}/runs/${encodeURIComponent(k)}/simulation`),
});
Object.assign(links, {
  studyRuns: (id, format) => url(`${studyPath(id)}/runs`, { format }),
});
