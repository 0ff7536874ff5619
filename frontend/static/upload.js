// Upload a design: drag and drop, the file's elements listed before upload, the server's
// validation message placed next to the element it names, then the stored design's preview.
import { api, fmtSeconds, h, header, problemText, upload } from "/assets/app.js";

header("/upload");
const main = document.getElementById("app");
const input = h("input", { type: "file", accept: ".zip,.glb,.gltf,.3dm,.ifc,.json", class: "hidden", id: "file" });
const zone = h("div", { class: "dropzone", id: "dropzone", tabindex: 0 },
  h("strong", {}, "Drop a design here"),
  h("div", { class: "muted" }, "a bundle (.zip), glTF (.glb/.gltf), Rhino (.3dm), IFC (.ifc) or COMPAS assembly (.json) file — or click to choose one"),
  input);
// The design parameters, one set with the CLI and the API: tests/frontend/test_upload_form.py
// checks that these names are exactly planner/formats/params.py's DesignParams fields.
const CHOICES = {
  overlaps: [["file", "as the file says"], ["error", "refuse"], ["joints", "joints"]],
  up_axis: [["auto", "auto"], ["z", "z"], ["y", "y"]],
  contacts: [["geometry", "the meshes"], ["file", "the file's own list"]],
};
const PARAMS = [
  ["supports", "Mark as supports (ids, comma-separated)", "text"],
  ["friction", "Friction μ", "number"],
  ["material", "Material", "text"],
  ["density", "Density (kg/m³)", "number"],
  ["ground_z", "Ground height (m)", "number"],
  ["overlaps", "Overlapping elements", "choice"],
  ["up_axis", "Up axis", "choice"],
  ["contacts", "Contacts from", "choice"],
];
const TOLERANCES = [
  ["plane_tolerance", "Plane gap (m)"],
  ["angle_tolerance", "Angle (rad)"],
  ["min_area", "Smallest area (m²)"],
  ["min_width", "Smallest width (m)"],
  ["min_cover", "Smallest cover (share)"],
  ["overlap_tolerance", "Overlap (m)"],
  ["patch_distance", "Patch flatness (m)"],
  ["patch_angle", "Patch angle (rad)"],
  ["listed_loosening", "Listed-pair loosening (factor)"],
];

function field([name, label, kind]) {
  const control = kind === "choice"
    ? h("select", { name }, CHOICES[name].map(([v, t]) => h("option", { value: v }, t)))
    : h("input", kind === "number" ? { name, type: "number", step: "any", size: 8 } : { name, size: name === "supports" ? 30 : 12 });
  return h("label", {}, label, control);
}

const options = h("form", { class: "inline", id: "options" },
  h("label", {}, "Name", h("input", { name: "name", placeholder: "from the file" })),
  ...PARAMS.map(field),
  h("details", { id: "tolerances" }, h("summary", {}, "Contact tolerances"),
    ...TOLERANCES.map(([n, l]) => field([n, l, "number"]))));
const status = h("div", { id: "status" });
const elementsBox = h("div", { id: "elements" });
const result = h("div", { id: "result" });
main.append(h("h1", {}, "Upload a design"), zone, options, status, result, elementsBox);

zone.addEventListener("click", () => input.click());
zone.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") input.click(); });
zone.addEventListener("dragover", (e) => { e.preventDefault(); zone.classList.add("over"); });
zone.addEventListener("dragleave", () => zone.classList.remove("over"));
zone.addEventListener("drop", (e) => {
  e.preventDefault();
  zone.classList.remove("over");
  if (e.dataTransfer.files.length) send(e.dataTransfer.files[0]);
});
input.addEventListener("change", () => { if (input.files.length) send(input.files[0]); });

// --- reading the file's element list in the browser ------------------------------------------

async function inflate(bytes, method) {
  if (method === 0) return bytes;
  if (method !== 8) throw new Error(`zip method ${method}`);
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate-raw"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/** Entries of a ZIP's central directory: name → {method, offset, size}. */
function zipEntries(buf) {
  const dv = new DataView(buf);
  let eocd = -1;
  for (let i = buf.byteLength - 22; i >= Math.max(0, buf.byteLength - 65557); i--) {
    if (dv.getUint32(i, true) === 0x06054b50) { eocd = i; break; }
  }
  if (eocd < 0) return new Map();
  const count = dv.getUint16(eocd + 10, true);
  let p = dv.getUint32(eocd + 16, true);
  const out = new Map();
  const dec = new TextDecoder();
  for (let i = 0; i < count && p + 46 <= buf.byteLength; i++) {
    if (dv.getUint32(p, true) !== 0x02014b50) break;
    const method = dv.getUint16(p + 10, true);
    const size = dv.getUint32(p + 20, true);
    const nameLen = dv.getUint16(p + 28, true), extraLen = dv.getUint16(p + 30, true), commentLen = dv.getUint16(p + 32, true);
    const offset = dv.getUint32(p + 42, true);
    const name = dec.decode(new Uint8Array(buf, p + 46, nameLen));
    out.set(name, { method, offset, size });
    p += 46 + nameLen + extraLen + commentLen;
  }
  return out;
}

async function zipRead(buf, entry) {
  const dv = new DataView(buf);
  const nameLen = dv.getUint16(entry.offset + 26, true), extraLen = dv.getUint16(entry.offset + 28, true);
  const start = entry.offset + 30 + nameLen + extraLen;
  return inflate(new Uint8Array(buf, start, entry.size), entry.method);
}

/** The element ids a file declares, as far as the browser can tell (null: it cannot). */
async function fileElements(file) {
  const name = file.name.toLowerCase();
  const buf = await file.arrayBuffer();
  try {
    if (name.endsWith(".zip")) {
      const entries = zipEntries(buf);
      const key = [...entries.keys()].filter((k) => /(^|\/)design\.json$/.test(k)).sort((a, b) => a.length - b.length)[0];
      if (!key) return null;
      const doc = JSON.parse(new TextDecoder().decode(await zipRead(buf, entries.get(key))));
      return (doc.elements || []).map((e, i) => ({ id: String(e.id ?? `#${i}`), detail: e.mesh || "" }));
    }
    if (name.endsWith(".glb")) {
      const dv = new DataView(buf);
      if (dv.getUint32(0, true) !== 0x46546c67) return null;
      const len = dv.getUint32(12, true);
      const doc = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 20, len)));
      return (doc.nodes || []).filter((n) => n.mesh !== undefined).map((n, i) => ({ id: n.name || `node ${i}`, detail: "node" }));
    }
    if (name.endsWith(".gltf")) {
      const doc = JSON.parse(new TextDecoder().decode(buf));
      return (doc.nodes || []).filter((n) => n.mesh !== undefined).map((n, i) => ({ id: n.name || `node ${i}`, detail: "node" }));
    }
  } catch (_) {
    return null;
  }
  return null;
}

function showElements(list, problem) {
  if (!list) { elementsBox.replaceChildren(); return; }
  let bad = problem && problem.element !== undefined ? String(problem.element) : null;
  // A field like elements[3].pose points at an element by its position.
  const m = problem && problem.field ? /elements\[(\d+)\]/.exec(problem.field) : null;
  if (bad === null && m && list[parseInt(m[1], 10)]) bad = list[parseInt(m[1], 10)].id;
  const others = new Set((problem && problem.others) || []);
  const rows = list.map((e, i) => {
    const isBad = bad !== null && e.id === bad;
    const isOther = others.has(e.id);
    return h("tr", { class: isBad || isOther ? "bad" : "", "data-element": e.id },
      h("td", { class: "num" }, i + 1), h("td", {}, h("code", {}, e.id)), h("td", { class: "muted small" }, e.detail),
      h("td", { class: "msg", "data-role": "message" }, isBad ? problem.detail : isOther ? `involved: see ${bad}` : ""));
  });
  elementsBox.replaceChildren(h("h2", {}, `Elements in the file (${list.length})`),
    h("div", { class: "elements" }, h("table", {}, h("thead", {}, h("tr", {}, ["#", "Element", "Mesh", ""].map((t) => h("th", {}, t)))), h("tbody", {}, rows))));
  const row = elementsBox.querySelector("tr.bad");
  if (row) row.scrollIntoView({ block: "nearest" });
}

// --- upload -------------------------------------------------------------------------------

/** The parameter fields the user filled in, as the API names them. */
function formValues() {
  const out = {};
  for (const [name] of [...PARAMS, ...TOLERANCES]) {
    const v = options.elements[name].value.trim();
    if (v) out[name] = v;
  }
  return out;
}

let shown = null; // the design on show, whose stored file a changed parameter re-checks
let fileList = null;

/** Re-check the stored design with the parameters as they are now: no new drop. */
async function recheck() {
  if (!shown) return;
  const body = {};
  for (const [k, v] of Object.entries(formValues())) {
    body[k] = k === "supports" ? v.split(",").map((x) => x.trim()).filter(Boolean)
      : options.elements[k].type === "number" ? Number(v) : v;
  }
  status.replaceChildren(h("p", {}, "Checking the design again with these parameters…"));
  try {
    const design = await api(`/api/designs/${shown}/options`, { method: "PUT", json: body });
    status.replaceChildren(h("p", {}, "Checked again: the figures below are for these parameters."));
    showElements(fileList, null);
    showDesign(design);
  } catch (err) {
    const p = err.problem || {};
    status.replaceChildren(h("div", { class: "problem", id: "problem", "data-code": p.code || "" },
      h("strong", {}, "These parameters were not accepted; the design keeps its own. "), problemText(err)));
    showElements(fileList, p);
  }
}
options.addEventListener("change", (e) => { if (e.target.name !== "name") recheck(); });
options.addEventListener("submit", (e) => { e.preventDefault(); recheck(); });

async function send(file) {
  result.replaceChildren();
  shown = null;
  status.replaceChildren(h("p", {}, `Reading ${file.name}…`));
  const list = await fileElements(file);
  fileList = list;
  showElements(list, null);
  const form = new FormData();
  form.append("file", file, file.name);
  for (const [k, v] of Object.entries(formValues())) form.append(k, v);
  const name = options.elements.name.value.trim();
  if (name) form.append("name", name);
  const started = performance.now();
  try {
    const design = await upload("/api/designs", form, (f) => {
      status.replaceChildren(h("p", {}, `Uploading ${file.name}: ${Math.round(f * 100)} %`, f >= 1 ? " — checking the design…" : ""));
    });
    status.replaceChildren(h("p", {}, `Stored in ${fmtSeconds((performance.now() - started) / 1000)}.`));
    showDesign(design);
  } catch (err) {
    const p = err.problem || {};
    const named = p.element !== undefined && list && list.some((e) => e.id === String(p.element));
    status.replaceChildren(h("div", { class: "problem", id: "problem", "data-code": p.code || "" },
      h("strong", {}, "The design was not accepted. "), problemText(err),
      named ? h("div", { class: "small" }, "The element is marked in the list below.") : null));
    showElements(list, p);
  }
}

function showDesign(d) {
  shown = d.id;
  const s = d.summary || {};
  const warnings = (s.warnings || []).map((w) => h("li", {}, w));
  const assumed = (s.assumed || []).map((a) => h("li", { "data-parameter": a.parameter },
    h("strong", {}, `${a.parameter} = ${a.value}`), `: ${a.why}`));
  for (const a of s.assumed || []) {
    const el = options.elements[a.parameter];
    if (el && el.tagName === "INPUT") el.placeholder = `${a.value} (assumed)`;
  }
  result.replaceChildren(h("div", { class: "card", id: "design", "data-design": d.id },
    h("h2", { style: "margin-top:0" }, d.name),
    h("div", { class: "grid" },
      ...[["Elements", d.elements], ["Supports", s.supports], ["Contacts", s.contacts], ["Mass", s.total_mass_kg !== undefined ? `${Math.round(s.total_mass_kg).toLocaleString()} kg` : "–"],
        ["Components", s.components], ["Format", d.format]].map(([k, v]) => h("div", { class: "stat" }, h("div", { class: "label" }, k), h("div", { class: "value" }, v ?? "–")))),
    assumed.length ? h("div", { class: "warning", id: "assumed", style: "margin-top:0.8rem" }, h("strong", {}, "Assumed (the file does not say; set them above): "), h("ul", {}, assumed)) : null,
    warnings.length ? h("div", { class: "warning", style: "margin-top:0.8rem" }, h("strong", {}, "The loader assumed or repaired: "), h("ul", {}, warnings)) : null,
    h("h2", {}, "Preview"),
    h("img", { class: "preview", src: `/designs/${d.id}/preview.svg`, alt: `${d.name}: ${d.elements} elements`, id: "preview" }),
    h("div", { class: "row", style: "margin-top:0.8rem" },
      h("a", { class: "button", href: `/?plan=${d.id}` }, "Plan it…"),
      h("a", { class: "button secondary", href: `/viser/designs/${d.id}/` }, "Open in 3D"),
      h("a", { class: "button secondary", href: "/" }, "All designs"))));
}
