// One plan: the summary as in Table III of the paper, the steps, downloads, comparison.
import { api, diagnosisBox, fmtSeconds, h, header, jobBadge, paramsText, pathId, problemText } from "/assets/app.js";

header("");
const id = pathId();
const main = document.getElementById("app");
const PAGE = 50;

let job;
try {
  job = await api(`/api/jobs/${id}`);
} catch (err) {
  main.append(h("div", { class: "problem" }, problemText(err)));
  throw err;
}
const design = await api(`/api/designs/${job.design_id}`).catch(() => ({ name: `design ${job.design_id}`, elements: 0 }));
document.title = `Plan ${id} · Montage`;

// The summary from the plan document (partial while the job runs); steps come in pages.
const planText = await (await api(`/api/jobs/${id}/plan`, { raw: true })).text();
const plan = JSON.parse(planText);
const summary = plan.summary || {};
const steps = plan.steps || [];

function stat(label, value, role) {
  return h("div", { class: "stat" }, h("div", { class: "label" }, label), h("div", { class: "value", "data-role": role }, value));
}

function boundSeconds(name) {
  const b = summary.bound_seconds || {};
  if (Object.keys(b).length) return b[name] || 0;
  // A partial plan's header has no totals yet: add the steps' timings.
  let s = 0;
  for (const st of steps) for (const t of st.timings || []) if (t.bound === name) s += t.seconds;
  return s;
}

function percent(v) {
  return v === undefined || v === null ? "–" : `${v.toFixed(1)} %`;
}

function download(href, name) {
  // The session cookie (token mode) goes along with a plain link.
  return h("a", { class: "button secondary", href, download: name }, name);
}

const stab = boundSeconds("stab"), pose = boundSeconds("pose"), seq = boundSeconds("seq");
const paths = boundSeconds("full") + boundSeconds("rrt");
const total = summary.planning_seconds ?? 0;

main.append(
  h("h1", {}, `Plan of job ${id} `, h("span", { "data-role": "outcome" }, jobBadge(job))),
  h("p", { class: "muted" }, h("a", { href: "/" }, "Designs & jobs"), " · ", h("a", { href: `/jobs/${id}` }, `job ${id}`), " · ", design.name, " · ", paramsText(job.params)),
  h("div", { class: "row" },
    h("a", { class: "button", href: `/viser/jobs/${id}/` }, "Open the 3D review"),
    download(`/api/jobs/${id}/plan`, `plan-${id}.json`),
    download(`/api/jobs/${id}/plan/sequence.csv`, `plan-${id}-sequence.csv`),
    h("span", { id: "report" })),
  h("h2", {}, "Summary"),
  h("div", { class: "grid" },
    stat("Parts placed", `${summary.parts_placed ?? steps.length} / ${summary.parts_total ?? design.elements}`, "parts"),
    stat("Planning time", fmtSeconds(total), "planning"),
    stat("Construction time (estimate)", fmtSeconds(summary.construction_seconds), "construction"),
    stat("Subgoals", summary.subgoals ?? "–", "subgoals"),
    stat("Restarts", percent(summary.restarts_percent), "restarts"),
    stat("RRT", percent(summary.rrt_percent), "rrt")),
  h("h2", {}, "Time per bound (as Table III)"),
  h("table", { id: "table3" },
    h("thead", {}, h("tr", {}, ["ψ", "n_max", "Restarts [%]", "RRT [%]", "Logic & P_stab", "P_pose", "P_seq", "P_RRT & P_full", "Total"].map((t, i) => h("th", { class: i > 1 ? "num" : "" }, t)))),
    h("tbody", {}, h("tr", {},
      h("td", {}, job.params.stability), h("td", {}, job.params.n_max),
      h("td", { class: "num" }, percent(summary.restarts_percent)), h("td", { class: "num" }, percent(summary.rrt_percent)),
      [stab, pose, seq, paths, total].map((s) => h("td", { class: "num" }, fmtSeconds(s)))))),
);

if ((summary.failures || []).length) {
  const failures = summary.failures;
  // Parts failing for the same cause are said once ("28 parts: …"); an older header without
  // the grouped diagnoses falls back to one per failure.
  const groups = summary.diagnoses || failures.map((f) => ({ elements: [f.element], ...(f.diagnosis || { words: `${f.element}: ${f.reason}` }) }));
  main.append(h("h2", {}, `Not placed (${failures.length})`),
    h("div", { id: "diagnoses" }, groups.slice(0, 200).map((g) => diagnosisBox(g))));
}
if ((summary.needs_support || []).length) {
  main.append(h("h2", {}, "Needs temporary support"), h("p", {}, summary.needs_support.map((e) => h("code", {}, e)).flatMap((c) => [c, " "])));
}

// Compare with another plan of the same design, side by side in 3D.
const others = (await api(`/api/jobs?design_id=${job.design_id}&limit=50`)).data.filter((j) => j.id !== id);
if (others.length) {
  const select = h("select", { id: "compare" }, others.map((j) => h("option", { value: j.id }, `job ${j.id} · ${paramsText(j.params)} · ${j.outcome ? j.outcome.words : j.status}`)));
  main.append(h("h2", {}, "Compare"), h("div", { class: "row" }, "Show this plan beside", select,
    h("button", { onclick: () => { location.href = `/viser/jobs/${id},${select.value}/`; } }, "Side by side in 3D")));
}

// The steps, a page at a time.
main.append(h("h2", {}, "Steps"), h("div", { id: "steps" }));
let offset = 0;
async function showSteps() {
  const el = document.getElementById("steps");
  const page = await api(`/api/jobs/${id}/plan/steps?offset=${offset}&limit=${PAGE}&trajectories=false`);
  const rows = page.data.map((s) => {
    const secs = {};
    for (const t of s.timings || []) secs[t.bound] = (secs[t.bound] || 0) + t.seconds;
    const agents = [...new Set((s.actions || []).map((a) => a.agent))].join(", ");
    return h("tr", { "data-order": s.order, class: s.needs_support ? "bad" : "" },
      h("td", { class: "num" }, s.order + 1), h("td", {}, h("code", {}, s.element)), h("td", { class: "num" }, s.subgoal + 1),
      h("td", {}, agents), h("td", { class: "small", title: (s.actions || []).map((a) => `${a.action} (${a.agent}) ${a.t_start.toFixed(1)}–${a.t_end.toFixed(1)} s`).join("\n") }, (s.actions || []).length),
      h("td", { class: "num" }, fmtSeconds(s.duration)), h("td", { class: "num" }, s.psi === null ? "–" : s.psi.toPrecision(3)),
      h("td", { title: s.support_note || "" }, s.needs_support ? `needs support (${(s.support_parts || []).length || 1})` : (s.stable === false ? "does not stand" : "")),
      h("td", { class: "num" }, s.restarts || ""), h("td", {}, s.used_rrt ? "RRT" : ""),
      ["stab", "pose", "seq", "full", "rrt"].map((b) => h("td", { class: "num small" }, secs[b] !== undefined ? fmtSeconds(secs[b]) : "")));
  });
  const pages = Math.max(1, Math.ceil(page.count / PAGE));
  el.replaceChildren(
    h("div", { class: "pager" },
      h("button", { class: "secondary", disabled: offset === 0, onclick: () => { offset -= PAGE; showSteps(); } }, "‹ previous"),
      h("span", { "data-role": "page" }, `steps ${page.count ? offset + 1 : 0}–${offset + page.data.length} of ${page.count} · page ${offset / PAGE + 1} / ${pages}`),
      h("button", { class: "secondary", disabled: offset + PAGE >= page.count, onclick: () => { offset += PAGE; showSteps(); } }, "next ›")),
    h("table", { id: "steps-table" },
      h("thead", {}, h("tr", {}, ["#", "Element", "Subgoal", "Agents", "Actions", "Motion", "ψ", "Stability", "Restarts", "Path", "P_stab", "P_pose", "P_seq", "P_full", "P_RRT"].map((t) => h("th", {}, t)))),
      h("tbody", {}, rows)));
}
await showSteps();

// Reports and exports come from other parts of the service: link the ones this server offers
// (asked of its OpenAPI document, so that no report is rendered just to find out).
api("/api/openapi.json").then((spec) => {
  const paths = spec.paths || {};
  const offers = [
    ["/api/jobs/{job_id}/report.pdf", `plan-${id}-report.pdf`, "report (PDF)"],
    ["/api/jobs/{job_id}/report.html", `plan-${id}-report.html`, "report (HTML)"],
    ["/api/jobs/{job_id}/plan.gltf", `plan-${id}.gltf`, "animated glTF"],
  ].filter(([path]) => paths[path] && paths[path].get);
  document.getElementById("report").replaceChildren(
    ...offers.map(([path, name, text]) => {
      const a = download(path.replace("{job_id}", id), name);
      a.textContent = text;
      return a;
    }));
}).catch(() => {});
