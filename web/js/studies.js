// Studies (issue #12): #/studies builds a study from the current train and lists the recent
// ones; #/studies/{id} watches one (progress, cancel) and draws its results
// (studies-results.js). The builder is studies-build.js.

import { api } from "./api.js";
import { clear, fmtDate, h, toast } from "./dom.js";
import { mountBuilder } from "./studies-build.js";
import { allRuns, drawResults } from "./studies-results.js";

const POLL_MS = 1000;
const PARTIAL_MS = 4000;
const wait = (ms) =>
  new Promise((resolve) => {
    setTimeout(resolve, ms);
  });
const RUNNING = new Set(["queued", "running"]);
let generation = 0; // a newer mount stops an older one's polling

function statusCell(study) {
  if (RUNNING.has(study.status)) {
    return h(
      "span",
      {},
      h("progress", { max: 1, value: study.progress || 0, class: "mini" }),
      ` ${study.status}`,
    );
  }
  return study.status;
}

function verdictOf(study) {
  const v = study.summary && study.summary.verdict;
  return v ? h("span", { class: `verdict verdict-${v}` }, v) : "—";
}

async function studyList(el) {
  clear(el);
  const tbody = h("tbody");
  el.append(
    h(
      "section",
      { class: "card" },
      h("div", { class: "card-head" }, h("h2", {}, "Recent studies")),
      h(
        "div",
        { class: "table-scroll" },
        h(
          "table",
          { class: "grid", id: "studies-table" },
          h(
            "thead",
            {},
            h(
              "tr",
              {},
              h("th", {}, "Name"),
              h("th", {}, "Created"),
              h("th", {}, "Status"),
              h("th", { class: "num" }, "Runs"),
              h("th", {}, "Verdict"),
            ),
          ),
          tbody,
        ),
      ),
    ),
  );
  let page;
  try {
    page = await api.studies({ limit: 20, offset: 0 });
  } catch (err) {
    tbody.append(h("tr", {}, h("td", { colspan: 5, class: "error-text" }, err.message)));
    return;
  }
  if (!page.items.length) {
    tbody.append(h("tr", {}, h("td", { colspan: 5, class: "hint" }, "No study yet.")));
  }
  for (const s of page.items) {
    tbody.append(
      h(
        "tr",
        { dataset: { id: s.id } },
        h("td", {}, h("a", { href: `#/studies/${encodeURIComponent(s.id)}` }, s.name || s.id)),
        h("td", {}, fmtDate(s.created_at)),
        h("td", {}, statusCell(s)),
        h("td", { class: "num" }, `${s.done ?? "—"} / ${s.size}`),
        h("td", {}, verdictOf(s)),
      ),
    );
  }
}

/** #/studies: the builder and the recent studies. */
export async function mountStudies(root) {
  ++generation;
  clear(root);
  const builder = h("div", { id: "study-build" });
  const list = h("div", { id: "study-list" });
  root.append(builder, list);
  await mountBuilder(builder, {
    started: (made) => {
      location.hash = `#/studies/${encodeURIComponent(made.id)}`;
    },
  });
  await studyList(list);
}

/** #/studies/{id}: progress while it runs (polled), then the results. */
export async function mountStudy(root, id) {
  const gen = ++generation;
  const hash = location.hash;
  // polling stops when another study is mounted or the page went elsewhere (a run, the editor)
  const gone = () => gen !== generation || location.hash !== hash;
  clear(root);
  const progress = h("progress", { id: "study-progress", max: 1, value: 0 });
  const progressText = h("span", { id: "study-progress-text", class: "hint" });
  const title = h("h2", { id: "study-title" }, "Study");
  const status = h("span", { id: "study-status", class: "status" });
  const cancel = h(
    "button",
    {
      type: "button",
      id: "study-cancel",
      onclick: async () => {
        cancel.disabled = true;
        try {
          await api.cancelStudy(id);
          toast("Study cancelled");
        } catch (err) {
          toast(`Could not cancel: ${err.message}`, "error");
          cancel.disabled = false;
        }
      },
    },
    "Cancel",
  );
  const remove = h(
    "button",
    {
      type: "button",
      id: "study-delete",
      class: "ghost",
      title: "delete this study and its runs' table (runs opened from it stay)",
      onclick: async () => {
        if (!window.confirm("Delete this study and its runs' table?")) return;
        try {
          await api.removeStudy(id);
          toast("Study deleted");
          location.hash = "#/studies";
        } catch (err) {
          toast(`Could not delete: ${err.message}`, "error");
        }
      },
    },
    "Delete",
  );
  const error = h("p", { class: "error-text", id: "study-error", hidden: true });
  const results = h("div", { id: "study-results" });
  root.append(
    h(
      "section",
      { class: "card" },
      h(
        "div",
        { class: "card-head" },
        title,
        status,
        h("span", { class: "spacer" }),
        remove,
        h("a", { href: "#/studies", class: "button ghost" }, "All studies"),
      ),
      h("div", { class: "toolbar", id: "study-progress-row" }, progress, progressText, cancel),
      error,
    ),
    results,
  );

  let study;
  let partialAt = 0; // when the partial summary was last drawn
  let partialDone = -1;
  for (;;) {
    try {
      study = await api.study(id);
    } catch (err) {
      if (gone()) return;
      if (err.status === 404) {
        clear(results).append(h("p", { class: "error-text" }, `No study ${id}.`));
        root.querySelector("#study-progress-row").hidden = true;
        return;
      }
      progressText.textContent = `service unreachable (${err.message}), retrying…`;
      await wait(POLL_MS);
      continue;
    }
    if (gone()) return;
    title.textContent = study.name || `Study ${id}`;
    document.title = `${study.name || "Study"} — ltdsim`;
    status.textContent = study.status;
    status.dataset.status = study.status;
    progress.value = study.status === "done" ? 1 : study.progress || 0;
    progressText.textContent = `${study.done} of ${study.size} runs done${study.failed ? `, ${study.failed} failed` : ""}`;
    if (!RUNNING.has(study.status)) break;
    // the summary so far (the verdict table and the envelope), every few seconds
    const now = Date.now();
    if (study.done > 0 && study.done !== partialDone && now - partialAt >= PARTIAL_MS) {
      partialAt = now;
      partialDone = study.done;
      drawResults(results, study, null);
    }
    await wait(POLL_MS);
    if (gone()) return;
  }
  cancel.hidden = true;
  if (study.error) {
    error.hidden = false;
    error.textContent = study.error;
  }
  if (study.summary && study.summary.outputs) {
    const rows = await allRuns(id);
    if (gone()) return;
    drawResults(results, study, rows);
  }
}
