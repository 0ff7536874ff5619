// Shared helpers of the Montage pages: API calls, event streams, formatting, the header.

// Token mode: the page sends the token once, to POST /api/session, whose answer sets an
// HttpOnly, SameSite=Strict cookie that script cannot read; every later request carries it.
// Nothing is kept in localStorage (an older version kept the token there: it is removed).
localStorage.removeItem("montage_token");
document.cookie = "montage_token=; path=/; max-age=0; SameSite=Strict";

/** Exchange a token for the session cookie (or, with null, forget the cookie). */
export async function setToken(value) {
  if (value) {
    await fetch("/api/session", { method: "POST", headers: { Authorization: `Bearer ${value}` } });
  } else {
    await fetch("/api/session", { method: "DELETE" });
  }
}

/** An API refusal: HTTP status and the problem document (code, detail, element, field). */
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}


/** Call the API; JSON in and out unless `raw` (then the Response is returned). */
export async function api(path, { method = "GET", json, form, raw = false, signal } = {}) {
  const headers = json !== undefined ? { "Content-Type": "application/json" } : {};
  const body = json !== undefined ? JSON.stringify(json) : form;
  const r = await fetch(path, { method, headers, body, signal });
  if (!r.ok) {
    let problem = {};
    try { problem = await r.json(); } catch (_) { problem = { detail: r.statusText }; }
    if (r.status === 401) askToken();
    throw new ApiError(r.status, problem);
  }
  if (raw) return r;
  if (r.status === 204) return null;
  return r.json();
}

/** Upload with progress (fetch has no upload progress): resolves with the JSON answer. */
export function upload(path, formData, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open("POST", path);
    xhr.upload.onprogress = (e) => { if (e.lengthComputable && onProgress) onProgress(e.loaded / e.total); };
    xhr.onload = () => {
      let doc = {};
      try { doc = JSON.parse(xhr.responseText); } catch (_) { doc = { detail: xhr.statusText }; }
      if (xhr.status >= 200 && xhr.status < 300) resolve(doc);
      else reject(new ApiError(xhr.status, doc));
    };
    xhr.onerror = () => reject(new ApiError(0, { detail: "the server could not be reached" }));
    xhr.send(formData);
  });
}

/**
 * Follow a job's server-sent events (fetch: the session cookie goes along). Reconnects
 * with the last event id until the job has finished or `stop()` is called.
 * onEvent(seq, type, data) is called for each event; returns {stop}.
 */
export function streamEvents(jobId, onEvent, { after = 0, onEnd } = {}) {
  let last = after;
  let stopped = false;
  let controller = null;
  async function run() {
    while (!stopped) {
      controller = new AbortController();
      let finished = false;
      try {
        const r = await fetch(`/api/jobs/${jobId}/events?after=${last}`, {
          headers: { Accept: "text/event-stream" }, signal: controller.signal,
        });
        if (!r.ok) { if (r.status === 404 || r.status === 401) break; throw new Error(r.statusText); }
        const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
        let buf = "";
        let ev = { id: 0, type: "message", data: [] };
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buf += value;
          let nl;
          while ((nl = buf.indexOf("\n")) >= 0) {
            const line = buf.slice(0, nl).replace(/\r$/, "");
            buf = buf.slice(nl + 1);
            if (line === "") {
              if (ev.data.length) {
                let data = {};
                try { data = JSON.parse(ev.data.join("\n")); } catch (_) { /* not JSON */ }
                last = Math.max(last, ev.id);
                if (ev.type === "job_finished") finished = true;
                onEvent(ev.id, ev.type, data);
              }
              ev = { id: 0, type: "message", data: [] };
            } else if (!line.startsWith(":")) {
              const i = line.indexOf(":");
              const name = i < 0 ? line : line.slice(0, i);
              let v = i < 0 ? "" : line.slice(i + 1);
              if (v.startsWith(" ")) v = v.slice(1);
              if (name === "id") ev.id = parseInt(v, 10) || 0;
              else if (name === "event") ev.type = v;
              else if (name === "data") ev.data.push(v);
            }
          }
        }
      } catch (e) {
        if (stopped) break;
      }
      if (finished) break;
      await new Promise((res) => setTimeout(res, 1000));
    }
    if (onEnd) onEnd();
  }
  run();
  return { stop() { stopped = true; if (controller) controller.abort(); } };
}

/** Build an element: h("td", {class: "num"}, "3"). */
export function h(tag, props = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(props || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") el.className = v;
    else if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(el.dataset, v);
    else el.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

/** 850 ms, 12.3 s, 4 min 05 s, 2 h 10 min. */
export function fmtSeconds(s) {
  if (s === null || s === undefined || !isFinite(s)) return "–";
  if (s < 1) return `${Math.round(s * 1000)} ms`;
  if (s < 60) return `${s.toFixed(1)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(Math.floor(s % 60)).padStart(2, "0")} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
}

export function fmtDate(iso) {
  if (!iso) return "–";
  return new Date(iso).toLocaleString();
}

/** Seconds a job has run (to now while it runs). */
export function elapsed(job) {
  if (!job.started_at) return null;
  const end = job.finished_at ? new Date(job.finished_at) : new Date();
  return Math.max(0, (end - new Date(job.started_at)) / 1000);
}

/** Seconds left: the engine's estimate when it gave one, else the pace so far. */
export function remaining(job, estimate) {
  if (["succeeded", "failed", "cancelled"].includes(job.status)) return null;
  if (estimate !== null && estimate !== undefined) return estimate;
  const p = job.progress || {};
  const t = elapsed(job);
  if (!t || !p.placed || !p.total) return null;
  return (t / p.placed) * (p.total - p.placed);
}

export function badge(status) {
  return h("span", { class: `badge ${status}`, "data-status": status }, status);
}

/** A job in the outcome's words once it has ended ("partial — 156 of 184 placed",
 * planner/outcome.py owns them), its state (queued, running) before. */
export function jobBadge(job) {
  const o = job.outcome;
  if (!o) return badge(job.status);
  return h("span", { class: `badge ${o.kind}`, "data-status": job.status, "data-outcome": o.kind, title: `job ${job.status}` }, o.words);
}

/** A diagnosis (planner/diagnosis.py): the sentence, what the user can change, and the
 * solver's detail collapsed beneath. */
export function diagnosisBox(d) {
  return h("div", { class: "diagnosis", "data-cause": d.cause || "" },
    h("div", { class: "words" }, d.words),
    d.remedy ? h("div", { class: "remedy" }, h("b", {}, "What you can change: "), d.remedy) : null,
    d.detail ? h("details", {}, h("summary", {}, "technical detail"), h("div", { class: "small detail" }, d.detail)) : null);
}

export function bar(fraction, big = false) {
  const pct = Math.round(Math.max(0, Math.min(1, fraction || 0)) * 100);
  return h("div", { class: big ? "bar big" : "bar", title: `${pct} %` }, h("span", { style: `width:${pct}%` }));
}

export function paramsText(p = {}) {
  const parts = [`ψ ${p.stability || "neighbors"}`, `n_max ${p.n_max ?? 1}`];
  if (p.paths === false) parts.push("no paths");
  if (p.time_limit_s) parts.push(`limit ${fmtSeconds(p.time_limit_s)}`);
  return parts.join(" · ");
}

/** The problem document in words, with where it points. */
export function problemText(err) {
  const p = err.problem || {};
  const detail = p.detail || err.message || "error";
  // The engine's messages name their element and field already; add them only when missing.
  const where = [
    p.element && !detail.includes(p.element) ? `element ${p.element}` : null,
    p.field && !detail.includes(p.field) ? p.field : null,
  ].filter(Boolean).join(", ");
  return (where ? `${where}: ` : "") + detail;
}

function askToken() {
  const bar = document.getElementById("token-bar");
  if (bar) bar.classList.remove("hidden");
}

/** The page header with navigation, and the token form of token mode. */
export function header(active) {
  const nav = [["/", "Designs & jobs"], ["/upload", "Upload"]];
  const el = h("header", { class: "top" },
    h("a", { class: "brand", href: "/" }, "Montage"),
    h("nav", {}, nav.map(([href, text]) => h("a", { href, class: href === active ? "active" : "" }, text))),
    h("span", { class: "spacer" }),
    h("a", { href: "/api/docs", class: "token" }, "API"),
  );
  const tokenBar = h("div", { id: "token-bar", class: "card hidden" },
    h("form", { class: "inline", onsubmit: async (e) => { e.preventDefault(); await setToken(e.target.token.value.trim()); location.reload(); } },
      h("label", {}, "API token (this server asks for one)", h("input", { name: "token", size: 40, type: "password", autocomplete: "off" })),
      h("button", { type: "submit" }, "Use token"),
      h("button", { type: "button", class: "secondary", onclick: async () => { await setToken(null); location.reload(); } }, "Forget"),
    ));
  document.body.prepend(el);
  document.querySelector("main").prepend(tokenBar);
}

/** The id at the end of the page path (/jobs/5 → 5). */
export function pathId() {
  const m = location.pathname.match(/(\d+)\/?$/);
  return m ? parseInt(m[1], 10) : null;
}
