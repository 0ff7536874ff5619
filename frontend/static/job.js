// One job: live progress from its event stream, time per subgoal, cancel, links.
import {
  api, bar, diagnosisBox, elapsed, fmtSeconds, h, header, jobBadge, paramsText, pathId, problemText, remaining,
  streamEvents,
} from "/assets/app.js";
import { drawSubgoalChart } from "/assets/chart.js";

header("");
const id = pathId();
const main = document.getElementById("app");
let job = await api(`/api/jobs/${id}`).catch((err) => {
  main.append(h("div", { class: "problem" }, problemText(err)));
  throw err;
});
const design = await api(`/api/designs/${job.design_id}`).catch(() => ({ name: `design ${job.design_id}` }));
document.title = `Job ${id} · Montage`;

const state = {
  placed: job.progress.placed || 0,
  total: job.progress.total || design.elements || 0,
  n_h: job.progress.n_h,
  subgoal: job.progress.subgoal,
  estimate: null,
  bars: [],
  log: [],
};

const stat = (label, role) => h("div", { class: "stat" }, h("div", { class: "label" }, label), h("div", { class: "value", "data-role": role }, "–"));
const cancelButton = h("button", { class: "danger", onclick: cancel }, "Cancel job");
main.append(
  h("h1", {}, `Job ${id} `, h("span", { "data-role": "status" })),
  h("p", { class: "muted" }, h("a", { href: "/" }, "Designs & jobs"), " · ", design.name, " · ", paramsText(job.params)),
  h("div", { class: "row" },
    h("a", { class: "button", href: `/viser/jobs/${id}/`, "data-role": "review" }, "Open the 3D review"),
    h("a", { class: "button secondary", href: `/plans/${id}` }, "Plan and steps"),
    cancelButton),
  h("h2", {}, "Progress"),
  h("div", { class: "card" },
    h("div", { "data-role": "bar" }),
    h("div", { class: "grid", style: "margin-top:0.8rem" },
      stat("Parts placed", "placed"), stat("Current n_h", "nh"), stat("Subgoal", "subgoal"),
      stat("Elapsed", "elapsed"), stat("Remaining", "remaining"))),
  h("div", { "data-role": "error" }),
  h("div", { "data-role": "diagnoses" }),
  h("h2", {}, "Time per subgoal"),
  h("canvas", { class: "chart", id: "chart" }),
  h("h2", {}, "Events"),
  h("div", { class: "log", id: "log" }),
);

function set(role, value) {
  const el = main.querySelector(`[data-role=${role}]`);
  if (el) el.replaceChildren(value instanceof Node ? value : document.createTextNode(value));
}

function render() {
  set("status", jobBadge(job));
  set("bar", bar(state.total ? state.placed / state.total : 0, true));
  set("placed", `${state.placed} / ${state.total}`);
  set("nh", state.n_h ?? "–");
  set("subgoal", state.subgoal ?? "–");
  set("elapsed", fmtSeconds(elapsed(job)));
  set("remaining", fmtSeconds(remaining({ ...job, progress: { placed: state.placed, total: state.total } }, state.estimate)));
  cancelButton.disabled = !(job.status === "queued" || job.status === "running") || job.cancel_requested;
  const err = main.querySelector("[data-role=error]");
  // A run that placed no part says why at each part below (showDiagnoses); other errors here.
  err.replaceChildren(job.error && job.error.code !== "planning-failed" ? problemBox(job.error) : "");
  drawSubgoalChart(document.getElementById("chart"), state.bars);
}

// A failed run's message lists every part it gave up on: show its start, the rest on demand.
function problemBox(error) {
  const detail = String(error.detail || "");
  const head = `${error.code || "error"}: ${detail.slice(0, 300)}${detail.length > 300 ? " …" : ""}`;
  if (detail.length <= 300) return h("div", { class: "problem" }, head);
  return h("div", { class: "problem" }, head,
    h("details", {}, h("summary", {}, "the whole message"), h("div", { class: "small" }, detail)),
    h("div", { class: "small" }, "The plan page lists the parts not placed with the reason for each."));
}

function logLine(seq, type, data) {
  const bits = [];
  // Subgoals from 1, as everywhere people read them; the job's own state at its end is not
  // its outcome (the badge says that), so job_finished does not print it.
  for (const k of ["subgoal", "n_h", "parts_placed", "status"]) {
    if (data[k] === undefined || data[k] === null || (type === "job_finished" && k === "status")) continue;
    bits.push(`${k}=${k === "subgoal" ? data[k] + 1 : data[k]}`);
  }
  if (data.seconds !== undefined) bits.push(fmtSeconds(data.seconds));
  if (data.steps) bits.push(data.steps.map((s) => s.element).join(", "));
  if (data.reason) bits.push(String(data.reason).slice(0, 160));
  if (data.why) bits.push(data.why);
  const log = document.getElementById("log");
  log.prepend(h("div", { "data-type": type, title: JSON.stringify(data) }, `[${seq}] ${type} ${bits.join(" · ")}`));
  while (log.childNodes.length > 200) log.lastChild.remove();
}

function onEvent(seq, type, data) {
  logLine(seq, type, data);
  switch (type) {
    case "job_started": job.status = "running"; if (!job.started_at) job.started_at = new Date().toISOString(); break;
    case "started": state.total = data.parts_total ?? state.total; break;
    case "subgoal_started": state.subgoal = data.subgoal; state.n_h = data.n_h; break;
    case "horizon": state.n_h = data.n_h; break;
    case "subgoal_solved":
      state.placed = data.parts_placed ?? state.placed;
      state.estimate = data.estimate_left ?? null;
      state.bars.push({ subgoal: data.subgoal, seconds: data.seconds || 0, solved: true, n_h: data.n_h });
      break;
    case "subgoal_failed":
      state.bars.push({ subgoal: data.subgoal, seconds: data.seconds || 0, solved: false, n_h: data.n_h });
      break;
    case "job_finished":
      api(`/api/jobs/${id}`).then((j) => { job = j; render(); showDiagnoses(); });
      break;
    default: break;
  }
  render();
}

async function cancel() {
  try {
    job = await api(`/api/jobs/${id}/cancel`, { method: "POST" });
    render();
  } catch (err) {
    alert(problemText(err));
  }
}

// A run that ended without every part: why, at each part, grouped by cause (the plan's own
// diagnoses, planner/diagnosis.py).
async function showDiagnoses() {
  const o = job.outcome;
  if (!o || o.kind === "complete" || o.kind === "complete_with_supports") return;
  const plan = await api(`/api/jobs/${id}/plan`).catch(() => null);
  const groups = (plan && plan.summary && plan.summary.diagnoses) || [];
  if (!groups.length) return;
  main.querySelector("[data-role=diagnoses]").replaceChildren(
    h("h2", {}, `Not placed (${o.total - o.placed})`), ...groups.slice(0, 50).map(diagnosisBox));
}

render();
showDiagnoses();
streamEvents(id, onEvent);
setInterval(() => { if (job.status === "running") render(); }, 1000);
window.addEventListener("resize", () => drawSubgoalChart(document.getElementById("chart"), state.bars));
