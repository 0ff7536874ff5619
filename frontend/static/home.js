// Designs and jobs: the list, starting a plan, live progress of the running jobs, cancel.
import {
  api, bar, elapsed, fmtDate, fmtSeconds, h, header, jobBadge, paramsText, problemText, remaining,
  streamEvents,
} from "/assets/app.js";

header("/");
const main = document.getElementById("app");
main.append(
  h("h1", {}, "Designs and jobs"),
  h("div", { class: "row" },
    h("a", { class: "button", href: "/upload" }, "Upload a design"),
    h("span", { class: "muted small" }, "Plan a design, follow it live, then review the plan in 3D.")),
  h("h2", {}, "Designs"),
  h("div", { id: "designs" }, h("p", { class: "muted" }, "Loading…")),
  h("h2", {}, "Jobs"),
  h("div", { id: "jobs" }, h("p", { class: "muted" }, "Loading…")),
);

const designNames = new Map();
const streams = new Map(); // job id → {stop}
const rows = new Map(); // job id → {tr, job, estimate}

function startForm(design) {
  const form = h("form", { class: "inline", "data-design": design.id },
    h("label", {}, "Stability ψ", h("select", { name: "stability" },
      h("option", { value: "neighbors" }, "neighbors (fast)"), h("option", { value: "statics" }, "statics"))),
    h("label", {}, "n_max", h("input", { name: "n_max", type: "number", min: 1, max: 4, value: 1, style: "width:4.5em" })),
    h("label", {}, "Budget per subgoal (s)", h("input", { name: "t_subgoal", type: "number", min: 1, max: 3600, value: 60, style: "width:6em" })),
    h("label", {}, "Seed", h("input", { name: "seed", type: "number", min: 0, value: 0, style: "width:5em" })),
    h("label", { style: "flex-direction:row;align-items:center;gap:0.4rem" },
      h("input", { name: "paths", type: "checkbox", checked: true }), "plan the motions (P_full / RRT)",
      h("span", { class: "muted small" }, "— off: switching configurations only, much faster")),
    h("button", { type: "submit" }, "Start planning"),
    h("span", { class: "error small", "data-role": "error" }));
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const f = e.target;
    const params = {
      stability: f.stability.value,
      n_max: parseInt(f.n_max.value, 10),
      t_subgoal: parseFloat(f.t_subgoal.value),
      seed: parseInt(f.seed.value, 10),
      paths: f.paths.checked,
    };
    try {
      const job = await api("/api/jobs", { method: "POST", json: { design_id: design.id, params } });
      location.href = `/jobs/${job.id}`;
    } catch (err) {
      f.querySelector("[data-role=error]").textContent = problemText(err);
    }
  });
  return form;
}

async function loadDesigns() {
  const el = document.getElementById("designs");
  try {
    const page = await api("/api/designs?limit=100");
    el.replaceChildren();
    if (!page.data.length) {
      el.append(h("p", { class: "muted" }, "No designs yet. ", h("a", { href: "/upload" }, "Upload one"), "."));
      return;
    }
    const tbody = h("tbody");
    for (const d of page.data) {
      designNames.set(d.id, d.name);
      const formRow = h("tr", { class: "hidden" }, h("td", { colspan: 6 }, startForm(d)));
      tbody.append(
        h("tr", { "data-design": d.id },
          h("td", {}, h("img", { src: `/designs/${d.id}/preview.svg`, alt: "", loading: "lazy", style: "width:90px;height:60px;object-fit:contain" })),
          h("td", {}, h("strong", {}, d.name), h("div", { class: "muted small" }, d.filename)),
          h("td", { class: "num" }, d.elements),
          h("td", { class: "num" }, d.summary ? d.summary.supports : "–"),
          h("td", {}, fmtDate(d.created_at)),
          h("td", { class: "actions" },
            h("button", { onclick: () => formRow.classList.toggle("hidden") }, "Plan…"),
            h("a", { href: `/viser/designs/${d.id}/` }, "3D"),
            h("a", { href: `/api/designs/${d.id}/file` }, "file"))),
        formRow);
    }
    el.append(h("table", {},
      h("thead", {}, h("tr", {}, ["", "Design", "Elements", "Supports", "Uploaded", ""].map((t, i) => h("th", { class: i === 2 || i === 3 ? "num" : "" }, t)))),
      tbody));
  } catch (err) {
    el.replaceChildren(h("div", { class: "problem" }, problemText(err)));
  }
}

function jobRow(job) {
  const p = job.progress || {};
  const active = job.status === "queued" || job.status === "running";
  const entry = rows.get(job.id) || { estimate: null };
  const tr = h("tr", { "data-job": job.id, "data-status": job.status },
    h("td", {}, h("a", { href: `/jobs/${job.id}` }, `#${job.id}`)),
    h("td", {}, designNames.get(job.design_id) || `design ${job.design_id}`),
    h("td", { class: "small" }, paramsText(job.params)),
    h("td", {}, jobBadge(job)),
    h("td", {}, bar(p.fraction), h("div", { class: "small", "data-role": "placed" }, `${p.placed ?? 0} / ${p.total ?? "?"} parts`)),
    h("td", { class: "num", "data-role": "nh" }, p.n_h ?? "–"),
    h("td", { class: "num", "data-role": "elapsed" }, fmtSeconds(elapsed(job))),
    h("td", { class: "num", "data-role": "remaining" }, fmtSeconds(remaining(job, entry.estimate))),
    h("td", { class: "actions" },
      h("a", { href: `/jobs/${job.id}` }, "progress"),
      h("a", { href: `/plans/${job.id}` }, "plan"),
      h("a", { href: `/viser/jobs/${job.id}/` }, "3D"),
      active ? h("button", { class: "danger", onclick: () => cancel(job.id) }, "Cancel") : null));
  rows.set(job.id, { ...entry, tr, job });
  return tr;
}

async function cancel(id) {
  try {
    const job = await api(`/api/jobs/${id}/cancel`, { method: "POST" });
    replaceRow(job);
  } catch (err) {
    alert(problemText(err));
  }
}

function replaceRow(job) {
  const old = rows.get(job.id);
  const tr = jobRow(job);
  if (old && old.tr.parentNode) old.tr.replaceWith(tr);
}

function follow(job) {
  if (streams.has(job.id)) return;
  const s = streamEvents(job.id, async (seq, type, data) => {
    const entry = rows.get(job.id);
    if (!entry) return;
    const j = entry.job;
    const p = { ...(j.progress || {}) };
    if (type === "subgoal_started" || type === "horizon") p.n_h = data.n_h ?? p.n_h;
    if (type === "job_started") j.status = "running";
    if (type === "subgoal_solved") {
      p.placed = data.parts_placed ?? p.placed;
      if (p.total) p.fraction = p.placed / p.total;
      entry.estimate = data.estimate_left ?? null;
    }
    if (type === "job_finished") {
      replaceRow(await api(`/api/jobs/${job.id}`));
      return;
    }
    if (["subgoal_started", "horizon", "subgoal_solved", "job_started"].includes(type)) {
      replaceRow({ ...j, progress: p });
    }
  }, { onEnd: () => streams.delete(job.id) });
  streams.set(job.id, s);
}

async function loadJobs() {
  const el = document.getElementById("jobs");
  try {
    const page = await api("/api/jobs?limit=50");
    if (!page.data.length) {
      el.replaceChildren(h("p", { class: "muted" }, "No jobs yet: press “Plan…” beside a design."));
      return;
    }
    const tbody = h("tbody");
    for (const job of page.data) {
      tbody.append(jobRow(job));
      if (job.status === "queued" || job.status === "running") follow(job);
    }
    el.replaceChildren(h("table", { id: "jobs-table" },
      h("thead", {}, h("tr", {}, ["Job", "Design", "Parameters", "Status", "Progress", "n_h", "Elapsed", "Remaining", ""].map((t) => h("th", {}, t)))),
      tbody));
  } catch (err) {
    el.replaceChildren(h("div", { class: "problem" }, problemText(err)));
  }
}

// Elapsed and remaining tick every second for the running jobs.
setInterval(() => {
  for (const { tr, job, estimate } of rows.values()) {
    if (job.status !== "running") continue;
    const e = tr.querySelector("[data-role=elapsed]");
    if (e) e.textContent = fmtSeconds(elapsed(job));
    const r = tr.querySelector("[data-role=remaining]");
    if (r) r.textContent = fmtSeconds(remaining(job, estimate));
  }
}, 1000);

await loadDesigns();
await loadJobs();
// /?plan=ID (from the upload page) opens that design's planning form.
const wanted = new URLSearchParams(location.search).get("plan");
if (wanted) {
  const form = document.querySelector(`form[data-design="${CSS.escape(wanted)}"]`);
  if (form) {
    form.closest("tr").classList.remove("hidden");
    form.scrollIntoView({ block: "center" });
  }
}
// New jobs (from other tabs or scripts) show up within a few seconds.
setInterval(async () => {
  try {
    const page = await api("/api/jobs?limit=50");
    if (page.data.some((j) => !rows.has(j.id))) loadJobs();
  } catch (_) { /* keep the last view */ }
}, 5000);
