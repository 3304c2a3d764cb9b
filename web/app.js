// Waddington dashboard: plain JavaScript, no build step. Hash routes:
//   #/sweeps      every sweep with live progress (server-sent events)
//   #/new         a new sweep from a preset and the factors, validated by the server
//   #/sweep/ID    one sweep: the curriculum ranking (one ordering per metric, as far as the
//                 statistics go), its variants compared, figures, its trials with filters
//   #/trial/ID    one trial: its learning curves and its checkpoints' replays, animated
//   #/workers     the workers the coordinator has heard from, and the trials they hold
// Everything shown comes from the coordinator's JSON API (api.yaml) and its SVG figures.
// Each navigation is a generation (see route()): a view checks it after every await, so an
// answer that arrives after the user has moved on never draws over the newer page.
"use strict";

// ---------------------------------------------------------------------------------------------
// Small helpers

const app = document.getElementById("app");

/** Builds an element: h("a", {href: "#"}, "text", child…). Strings become text nodes. */
function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") el.className = v;
    else if (k === "style") el.style.cssText = v;
    else if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else el.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

const SVG_NS = "http://www.w3.org/2000/svg";
function s(tag, attrs, ...children) {
  const el = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v !== null && v !== undefined) el.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

class ApiError extends Error {
  constructor(status, body) {
    super((body && body.message) || `HTTP ${status}`);
    this.status = status;
    this.code = body && body.code;
    this.fields = (body && body.fields) || [];
  }
}

// A coordinator started with a read token (WADDINGTON_READ_TOKEN) answers reads 401 without
// it: the page asks once, keeps it in the `waddington_read` cookie (sent with every request,
// images, downloads and the event stream included), and tries again.
let askingForToken = null;
function askReadToken() {
  if (!askingForToken) {
    askingForToken = Promise.resolve().then(() => {
      const token = window.prompt("This coordinator needs its read token (WADDINGTON_READ_TOKEN) to show sweeps:");
      if (!token || !token.trim()) return false;
      document.cookie = `waddington_read=${token.trim()}; path=/; max-age=31536000; SameSite=Strict`;
      if (live.source && live.source.readyState !== EventSource.OPEN) { live.source.close(); connectEvents(); }
      return true;
    }).finally(() => { setTimeout(() => { askingForToken = null; }, 0); });
  }
  return askingForToken;
}

async function api(path, options, retried) {
  const res = await fetch(path, options);
  const reading = !options || !options.method || options.method === "GET";
  if (res.status === 401 && reading && !retried && await askReadToken()) return api(path, options, true);
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (_) { body = { message: text }; }
  if (!res.ok) throw new ApiError(res.status, body);
  return body;
}

function fmt(x, digits = 1) {
  if (x === null || x === undefined || Number.isNaN(x)) return "–";
  return Number(x).toFixed(digits);
}

function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  const hrs = Math.floor(s / 3600);
  if (hrs < 48) return `${hrs} h ${Math.floor((s % 3600) / 60)} min`;
  return `${Math.floor(hrs / 24)} d ${hrs % 24} h`;
}

// ---------------------------------------------------------------------------------------------
// The study's vocabulary: curricula, tactile modes, objects, schedules and presets with the
// figures' names and colours, read once from GET /api/vocabulary (server/src/vocabulary.rs).
// Nothing of it is written here, so the dashboard and the SVG figures share one source.

let vocab = null;

/** A curriculum's colour: the figures' for C1–C5, else one of the extra colours chosen by the
 *  FNV-1a 64-bit hash of the id's UTF-8 bytes, as figures/ does (api.yaml, Vocabulary). */
function curriculumColour(id) {
  const known = vocab.curricula.find((c) => c.id === String(id).toUpperCase());
  if (known) return known.colour;
  let hash = 0xcbf29ce484222325n;
  for (const b of new TextEncoder().encode(String(id))) {
    hash = ((hash ^ BigInt(b)) * 0x100000001b3n) & 0xffffffffffffffffn;
  }
  return vocab.extra_colours[Number(hash % BigInt(vocab.extra_colours.length))];
}

function curriculumLabel(id) {
  const known = vocab.curricula.find((c) => c.id === String(id).toUpperCase());
  return known ? known.label : String(id);
}

function tactileLabel(t) {
  const known = vocab.tactile.find((m) => m.id === t);
  return known ? known.label : t;
}

function swatch(id) {
  return h("span", { class: "swatch", style: `background:${curriculumColour(id)}` });
}

// ---------------------------------------------------------------------------------------------
// Live updates: one EventSource for the whole page; views subscribe while they are shown.

const live = { sweeps: new Map(), listeners: new Set(), source: null, retryMs: 1000 };

function connectEvents() {
  const badge = document.getElementById("live");
  const source = new EventSource("/api/events");
  live.source = source;
  source.addEventListener("open", () => { live.retryMs = 1000; badge.textContent = "live"; badge.className = "live on"; });
  source.addEventListener("error", () => {
    badge.textContent = "reconnecting…"; badge.className = "live off";
    // The browser retries a dropped stream itself; one the coordinator refused (401 before the
    // read token was given, 429 or 503 when streams are capped) stays closed: retry it later.
    if (source.readyState === EventSource.CLOSED && live.source === source) {
      setTimeout(() => { if (live.source === source) connectEvents(); }, live.retryMs);
      live.retryMs = Math.min(2 * live.retryMs, 30000);
    }
  });
  source.addEventListener("sweep", (ev) => {
    let status;
    try { status = JSON.parse(ev.data); } catch (_) { return; }
    // An update carries the definition only when it changed: keep the one already known.
    const known = live.sweeps.get(status.id);
    if (!status.definition && known && known.definition) status.definition = known.definition;
    live.sweeps.set(status.id, status);
    for (const fn of live.listeners) fn({ type: "sweep", data: status });
  });
  source.addEventListener("trial", (ev) => {
    let t;
    try { t = JSON.parse(ev.data); } catch (_) { return; }
    for (const fn of live.listeners) fn({ type: "trial", data: t });
  });
  source.addEventListener("deleted", (ev) => {
    let d;
    try { d = JSON.parse(ev.data); } catch (_) { return; }
    live.sweeps.delete(d.sweep_id);
    for (const fn of live.listeners) fn({ type: "deleted", data: d });
  });
}

/** Subscribes `fn` to live events until the route changes. */
function onLive(fn) {
  live.listeners.add(fn);
  cleanups.push(() => live.listeners.delete(fn));
}

let cleanups = [];
function every(ms, fn) {
  const id = setInterval(fn, ms);
  cleanups.push(() => clearInterval(id));
}

// ---------------------------------------------------------------------------------------------
// Progress of a sweep (the list and the sweep page share it)

const TRIAL_STATES = ["done", "running", "failed", "cancelled", "queued"];

function progress(status) {
  const t = status.trials || {};
  const total = t.total || 0;
  const bar = h("div", { class: "bar trials", role: "img",
    "aria-label": `trials: ${t.done || 0} done, ${t.running || 0} running, ${t.failed || 0} failed, ${t.queued || 0} queued of ${total}` });
  for (const state of TRIAL_STATES) {
    const n = t[state] || 0;
    if (n > 0 && total > 0) bar.append(h("span", { class: state, style: `width:${(100 * n) / total}%`, title: `${n} ${state}` }));
  }
  const epDone = status.episodes_done || 0;
  const epTotal = status.episodes_total || 0;
  const epPct = epTotal > 0 ? (100 * epDone) / epTotal : 0;
  const episodes = h("div", { class: "bar episodes", title: `${epDone} of ${epTotal} episodes` },
    h("span", { class: "done", style: `width:${epPct}%` }));
  const legend = h("div", { class: "legend-row trial-counts" },
    TRIAL_STATES.filter((st) => st !== "cancelled" || (t.cancelled || 0) > 0).map((st) =>
      h("span", { "data-state": st }, h("i", { style: `background:var(--state-${st})` }), `${t[st] || 0} ${st}`)),
    h("span", {}, `of ${total} trials`));
  const stats = h("div", { class: "stats" },
    h("span", { class: "episodes-done" }, "episodes ", h("b", {}, `${epDone.toLocaleString()} / ${epTotal.toLocaleString()}`), ` (${fmt(epPct, 1)} %)`),
    h("span", {}, "throughput ", h("b", {}, `${fmt(status.throughput_episodes_per_s, 2)} episodes/s`)),
    h("span", {}, "ETA ", h("b", {}, status.state === "done" ? "finished" : duration(status.eta_s))),
    h("span", { title: "workers running this sweep's trials, of those connected to the coordinator" }, "workers ",
      h("b", { class: "workers" }, `${status.workers_running ?? status.workers_connected ?? 0} of ${status.workers_connected ?? 0}`)));
  return h("div", { class: "progress", "data-sweep": status.id }, bar, legend, episodes, stats);
}

function stateBadge(state) {
  return h("span", { class: `badge ${state}` }, state);
}

// ---------------------------------------------------------------------------------------------
// #/sweeps

async function viewSweeps(gen) {
  app.replaceChildren(h("h1", {}, "Sweeps"), h("p", { class: "muted" }, "Loading…"));
  const { sweeps } = await api("/api/sweeps");
  current(gen);
  const list = h("div", { id: "sweep-list" });
  const cards = new Map();
  const card = (st) => h("article", { class: "card sweep-card", "data-sweep-id": st.id },
    h("header", {},
      h("a", { class: "name", href: `#/sweep/${st.id}` }, st.name),
      stateBadge(st.state),
      h("span", { class: "muted" }, `#${st.id}`),
      st.created_at ? h("span", { class: "muted" }, new Date(st.created_at * 1000).toLocaleString()) : null),
    progress(st));
  for (const st of sweeps) {
    const c = card(st);
    cards.set(st.id, c);
    list.append(c);
  }
  const empty = h("p", { class: "muted empty" }, "No sweeps yet. ", h("a", { href: "#/new" }, "Start one."));
  app.replaceChildren(h("h1", {}, "Sweeps"), sweeps.length ? list : empty);
  onLive((ev) => {
    if (ev.type === "deleted") {
      const gone = cards.get(ev.data.sweep_id);
      if (gone) { gone.remove(); cards.delete(ev.data.sweep_id); }
      if (!cards.size && list.isConnected) list.replaceWith(empty);
      return;
    }
    if (ev.type !== "sweep") return;
    const st = ev.data;
    const fresh = card(st);
    const old = cards.get(st.id);
    if (old) old.replaceWith(fresh);
    else {
      if (!list.isConnected) empty.replaceWith(list);
      list.prepend(fresh);
    }
    cards.set(st.id, fresh);
  });
}

// ---------------------------------------------------------------------------------------------
// #/new

// The presets' values (vocab.presets: the coordinator's presets, resolved), shown in the form
// when a preset is picked. With a preset, the request names it and carries only the fields the
// user changed, so the server's preset decides the rest (including what the form does not
// show, e.g. the quick preset's PPO settings). The advanced editor's JSON object is laid over
// the request key by key (variants, custom curricula, world and ppo overrides), and every
// change is checked by POST /api/sweeps/validate, which answers with the cost or the errors.

/** The study profiles (experiment::Profile), lift-wide first: the one that holds the ball most
 *  often. GET /api/vocabulary does not list them; the coordinator refuses an
 *  unknown one. */
const PROFILES = [
  ["lift-wide", "lift-kl with a wider start and a looser late limit: holds the ball on most seeds (37 of 40 fresh No-tactile seeds)"],
  ["lift-kl", "lift-batch with a limit on each update's step"],
  ["lift-norm", "lift with observation and reward normalisation"],
  ["lift-batch", "lift-norm with four episodes per PPO update"],
  ["lift", "the paper's world with the authors' link masses and a standard PPO"],
  ["paper", "the paper's text (Table 3's PPO)"],
  ["authors", "the authors' released code as it ran"],
];

/** Waits this long after the last keystroke before asking the coordinator to validate. */
const VALIDATE_DEBOUNCE_MS = 400;

const ADVANCED_EXAMPLE = `{
  "variants": [
    {"name": "lr-3e-4", "ppo": {"learning_rate": 0.0003}},
    {"name": "lr-1e-3", "ppo": {"learning_rate": 0.001}}
  ]
}`;

function viewNew(gen) {
  const form = h("form", { class: "sweep-form", id: "new-sweep", novalidate: true });
  const summary = h("div", { class: "form-error", role: "alert", hidden: true, id: "form-error" });
  const row = (key, label, control, hint) => [
    h("label", { class: "field", for: `f-${key}` }, label),
    h("div", { "data-field": key }, control, hint ? h("div", { class: "hint" }, hint) : null, h("div", { class: "field-error", hidden: true })),
  ];
  const choices = (key, values, labelOf) => h("div", { class: "choices", id: `f-${key}` },
    values.map((v) => h("label", {}, h("input", { type: "checkbox", name: key, value: v }), " ", labelOf(v))));
  const presetSelect = h("select", { id: "f-preset", name: "preset" },
    vocab.presets.map((p) => h("option", { value: p.id }, `${p.id} — ${p.summary}`)),
    h("option", { value: "" }, "none — every factor from this form"));
  const formStatus = h("span", { class: "muted", id: "form-status" });
  const objectsHint = vocab.objects.map((o) => `${o.id}: ${fmt(o.mass_g, 0)} g, ${fmt(o.radius_mm, 0)} mm`).join(" · ");
  form.append(
    summary,
    ...row("preset", "Preset", presetSelect, "Fills the fields below; fields you change override the preset."),
    ...row("name", "Name", h("input", { type: "text", id: "f-name", name: "name" })),
    ...row("curricula", "Curricula", choices("curricula", vocab.curricula.map((c) => c.id), curriculumLabel),
      "Lift (L) and rotation (R) rewards [first half | second half]."),
    ...row("tactile", "Tactile", choices("tactile", vocab.tactile.map((m) => m.id), tactileLabel)),
    ...row("objects", "Objects", choices("objects", vocab.objects.map((o) => o.id), (o) => o), objectsHint),
    ...row("seeds", "Seeds", h("input", { type: "number", id: "f-seeds", name: "seeds", step: 1 }), "n: seeds 1…n, paired across the other factors."),
    ...row("episodes", "Episodes per trial", h("input", { type: "number", id: "f-episodes", name: "episodes", step: 1 }), "The curriculum switches half way."),
    ...row("steps_per_episode", "Steps per episode", h("input", { type: "number", id: "f-steps_per_episode", name: "steps_per_episode", step: 1 }), "1,000 steps of 10 ms = 10 s."),
    ...row("lr_schedule", "LR schedules", choices("lr_schedule", vocab.lr_schedules.map((x) => x.id), (x) => x), "More than one adds the scheduler comparison figure."),
    ...row("checkpoint_every", "Checkpoint every", h("input", { type: "number", id: "f-checkpoint_every", name: "checkpoint_every", step: 1 }), "episodes"),
    ...row("profile", "Profile", h("select", { id: "f-profile", name: "profile" },
      PROFILES.map(([id, what]) => h("option", { value: id, selected: id === "lift-wide" }, `${id} — ${what}`))),
      "The world and learner every trial starts from (docs/profiles.md); with a preset, the preset's own until you change it."),
    ...row("advanced", "Advanced (JSON)", h("textarea", { id: "f-advanced", name: "advanced", spellcheck: "false", placeholder: `for example:\n${ADVANCED_EXAMPLE}` }),
      "An object laid over the request, key by key: variants, custom curricula, world and ppo overrides (api.yaml, SweepDefinition)."),
    h("div", { class: "estimate", id: "estimate", "aria-live": "polite" }, "Checking…"),
    ...row("token", "Admin token", h("input", { type: "password", id: "f-token", name: "token", autocomplete: "off" }), "Only if the coordinator was started with one."),
    h("div", { class: "form-actions" }, h("button", { type: "submit", id: "create-sweep" }, "Create sweep"), formStatus),
  );

  const fill = (preset) => {
    for (const box of form.querySelectorAll("[data-field]")) delete box.dataset.dirty;
    const p = vocab.presets.find((x) => x.id === preset);
    if (!p) return;
    form.elements.name.value = p.name;
    for (const key of ["curricula", "tactile", "objects", "lr_schedule"]) {
      for (const box of form.querySelectorAll(`input[name=${key}]`)) box.checked = p[key].includes(box.value);
    }
    for (const key of ["seeds", "episodes", "steps_per_episode", "checkpoint_every"]) form.elements[key].value = p[key];
  };
  presetSelect.addEventListener("change", () => fill(presetSelect.value));

  // Live validation: the latest answer wins; an older one arriving late is dropped.
  const estimate = form.querySelector("#estimate");
  let asked = 0, timer = null;
  const validate = async () => {
    const n = ++asked;
    clearErrors(form, summary);
    let body;
    try { body = formBody(form); } catch (err) {
      estimate.className = "estimate refused";
      estimate.replaceChildren(err.message);
      markFields(form, err.fields || []);
      return;
    }
    try {
      const answer = await api("/api/sweeps/validate", { method: "POST", headers: adminHeaders(form), body: JSON.stringify(body) });
      if (n !== asked || gen !== generation) return;
      estimate.className = "estimate valid";
      estimate.dataset.trials = answer.trials;
      const profiles = [...new Set(answer.definition.variants.map((v) => v.profile))];
      const variants = answer.definition.variants.map((v) => v.name).filter(Boolean);
      estimate.replaceChildren(h("strong", {}, "Valid: "),
        `${answer.trials.toLocaleString()} trials`, variants.length ? ` (${variants.length} variants: ${variants.join(", ")})` : "",
        `, ${answer.episodes_simulated.toLocaleString()} episodes and ${answer.samples_simulated.toLocaleString()} samples to simulate`,
        answer.episodes_simulated < answer.episodes_total ? ` (of ${answer.episodes_total.toLocaleString()}: forked trials share their first phases)` : "",
        `, ≈ ${fmt(answer.core_hours, answer.core_hours < 10 ? 2 : 0)} core-hours at ${fmt(answer.samples_per_core_s, 0)} samples per core-second; profile ${profiles.join(", ")}.`);
      // A preset's own profile, shown until the user picks another.
      const profileBox = form.querySelector('[data-field="profile"]');
      if (!profileBox.dataset.dirty && profiles.length === 1) form.elements.profile.value = profiles[0];
    } catch (err) {
      if (n !== asked || gen !== generation) return;
      estimate.className = "estimate refused";
      delete estimate.dataset.trials;
      const unplaced = markFields(form, err.fields || []);
      estimate.replaceChildren(h("strong", {}, err.status === 422 ? "Not valid: " : `Could not check (${err.status || "network"}): `), err.message,
        unplaced.length ? h("ul", {}, unplaced.map((f) => h("li", {}, `${f.field}: ${f.message}`))) : null);
    }
  };
  const schedule = () => { clearTimeout(timer); timer = setTimeout(() => validate().catch(ignoreSuperseded), VALIDATE_DEBOUNCE_MS); };
  form.addEventListener("input", schedule);
  form.addEventListener("change", schedule);
  cleanups.push(() => clearTimeout(timer));
  // A field the user touches overrides the preset.
  const touched = (ev) => {
    const box = ev.target.closest("[data-field]");
    if (box && box.dataset.field !== "preset") box.dataset.dirty = "true";
  };
  form.addEventListener("input", touched);
  form.addEventListener("change", touched);
  fill("quick");
  form.elements.token.value = localStorage.getItem("waddington-admin-token") || "";
  schedule();

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    clearErrors(form, summary);
    clearTimeout(timer);
    asked += 1; // an answer to a check still under way no longer applies
    let body;
    try { body = formBody(form); } catch (err) { showErrors(form, summary, err); return; }
    const headers = adminHeaders(form);
    if (headers.Authorization) localStorage.setItem("waddington-admin-token", form.elements.token.value.trim());
    const button = form.querySelector("button");
    button.disabled = true;
    formStatus.textContent = "Creating…";
    try {
      const created = await api("/api/sweeps", { method: "POST", headers, body: JSON.stringify(body) });
      // Only the form still shown moves to its sweep; one the user left stays left.
      if (gen === generation) location.hash = `#/sweep/${created.id}`;
    } catch (err) {
      if (gen === generation) showErrors(form, summary, err);
    } finally {
      button.disabled = false;
      formStatus.textContent = "";
    }
  });
  app.replaceChildren(h("h1", {}, "New sweep"), form);
}

function adminHeaders(form) {
  const token = form.elements.token.value.trim();
  const headers = { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  return headers;
}

/** The advanced editor's object, or {} when it is empty; throws an error with a field error
 *  for the editor when it is not a JSON object. */
function advancedOverrides(form) {
  const text = form.elements.advanced.value.trim();
  if (!text) return {};
  let value;
  try { value = JSON.parse(text); } catch (err) {
    throw Object.assign(new Error(`The advanced field is not JSON: ${err.message}`), { fields: [{ field: "advanced", message: `not JSON: ${err.message}` }] });
  }
  if (value === null || typeof value !== "object" || Array.isArray(value)) {
    throw Object.assign(new Error("The advanced field must be a JSON object"), { fields: [{ field: "advanced", message: "must be a JSON object, e.g. {\"variants\": […]}" }] });
  }
  return value;
}

/** The request as the API takes it (SweepDefinition): with a preset, the preset and the fields
 *  the user changed; without one, every field; then the advanced editor's keys over it. */
function formBody(form) {
  const advanced = advancedOverrides(form);
  const checked = (key) => [...form.querySelectorAll(`input[name=${key}]:checked`)].map((b) => b.value);
  const number = (key) => {
    const raw = form.elements[key].value.trim();
    return raw === "" ? undefined : Number(raw);
  };
  const body = {
    name: form.elements.name.value.trim(),
    curricula: checked("curricula"),
    tactile: checked("tactile"),
    objects: checked("objects"),
    seeds: number("seeds"),
    episodes: number("episodes"),
    steps_per_episode: number("steps_per_episode"),
    lr_schedule: checked("lr_schedule"),
    checkpoint_every: number("checkpoint_every"),
    profile: form.elements.profile.value,
  };
  const preset = form.elements.preset.value;
  if (!preset) return { ...body, ...advanced };
  const changed = { preset };
  for (const [key, value] of Object.entries(body)) {
    if (form.querySelector(`[data-field="${key}"][data-dirty]`)) changed[key] = value;
  }
  return { ...changed, ...advanced };
}

function clearErrors(form, summary) {
  summary.hidden = true;
  summary.replaceChildren();
  for (const box of form.querySelectorAll("[data-field]")) {
    box.classList.remove("invalid");
    const e = box.querySelector(".field-error");
    e.hidden = true;
    e.textContent = "";
  }
}

/** Marks each field error next to its field (by the first segment of its JSON path, e.g.
 *  `curricula[1].phases[0].c_r` → curricula; a key the advanced editor sets, there); returns
 *  those with no field in the form. */
function markFields(form, fields) {
  const unplaced = [];
  let advanced = {};
  try { advanced = advancedOverrides(form); } catch (_) { /* marked by its own error */ }
  for (const f of fields) {
    let key = String(f.field || "").split(/[.[]/)[0];
    if (key in advanced) key = "advanced";
    const box = form.querySelector(`[data-field="${CSS.escape(key)}"]`);
    if (!box) { unplaced.push(f); continue; }
    box.classList.add("invalid");
    const e = box.querySelector(".field-error");
    e.hidden = false;
    e.textContent = e.textContent ? `${e.textContent} · ${f.message}` : (f.field === key ? f.message : `${f.field}: ${f.message}`);
  }
  return unplaced;
}

/** Shows the server's refusal: each field error next to its field, and a summary on top. */
function showErrors(form, summary, err) {
  const unplaced = markFields(form, err.fields || []);
  const title = err.status === 422 ? "The coordinator refused this sweep:"
    : err instanceof ApiError || err instanceof TypeError ? `The sweep could not be created (${err.status || "network"}):` : "This sweep cannot be sent:";
  summary.replaceChildren(h("strong", {}, title), " ", err.message);
  if (unplaced.length) summary.append(h("ul", {}, unplaced.map((f) => h("li", {}, `${f.field}: ${f.message}`))));
  summary.hidden = false;
  summary.scrollIntoView({ block: "nearest" });
}

// ---------------------------------------------------------------------------------------------
// #/workers: every worker the coordinator has heard from, re-read every few seconds (workers
// have no event of their own on the stream).

const WORKERS_EVERY_MS = 3000;

async function viewWorkers(gen) {
  app.replaceChildren(h("h1", {}, "Workers"), h("p", { class: "muted" }, "Loading…"));
  const head = h("p", { class: "muted", id: "workers-summary" });
  const holder = h("div", { id: "workers" });
  const draw = (answer) => {
    head.textContent = `${answer.connected} connected (heard from within the last ${fmt(answer.window_s, 0)} s), ${answer.workers.length} seen since the coordinator started · refreshed every ${WORKERS_EVERY_MS / 1000} s`;
    if (answer.workers.length === 0) {
      holder.replaceChildren(h("p", { class: "muted empty" }, "No worker has contacted this coordinator yet: start one with ", h("code", {}, "waddington work --server URL"), "."));
      return;
    }
    holder.replaceChildren(h("div", { class: "table-wrap" }, h("table", { id: "workers-table" },
      h("thead", {}, h("tr", {}, ["worker", "connected", "state", "slots", "trials held", "build", "protocol", "last contact"].map((c) => h("th", {}, c)))),
      h("tbody", {}, answer.workers.map((w) => h("tr", { "data-worker": w.name, "data-connected": String(w.connected) },
        h("td", { class: "w-name" }, w.name),
        h("td", {}, w.connected ? "yes" : "no"),
        h("td", { class: "w-state" }, h("span", { class: `badge ${w.state === "busy" ? "running" : "queued"}` }, w.state)),
        h("td", { class: "num w-slots" }, String((w.slots || []).length)),
        h("td", { class: "w-trials" }, (w.trials || []).length === 0 ? "–"
          : w.trials.flatMap((t, i) => [i ? ", " : "", h("a", { href: `#/trial/${t.trial_id}` }, `#${t.trial_id}`), ` (sweep ${t.sweep_id}${t.slot === null || t.slot === undefined ? "" : `, slot ${t.slot}`})`])),
        h("td", {}, w.build || "–"),
        h("td", { class: "num" }, w.protocol === null || w.protocol === undefined ? "–" : String(w.protocol)),
        h("td", { class: "w-contact" }, `${duration(w.last_contact_s_ago)} ago`)))))));
  };
  draw(await api("/api/workers"));
  current(gen);
  app.replaceChildren(h("h1", {}, "Workers"), head, holder);
  let busy = false;
  every(WORKERS_EVERY_MS, async () => {
    if (busy) return;
    busy = true;
    try {
      const answer = await api("/api/workers");
      if (gen === generation) draw(answer);
    } catch (err) {
      if (gen === generation) head.textContent = `Could not read the workers: ${err.message}`;
    } finally { busy = false; }
  });
}

// ---------------------------------------------------------------------------------------------
// #/sweep/ID

const FIGURES = [
  { name: "waddington", title: "Waddington trajectories (Fig. 2)",
    caption: "Mean over trials of lift success vs completed rotations at each checkpoint episode, one arrowed path per curriculum, one panel per tactile condition. Negative rotations are set to zero." },
  { name: "joint", title: "Final joint distribution (Fig. 3)",
    caption: "Each trial at its last episode: mean lift vs rotations, coloured by cumulative reward; the green box is the desired lift ± 4 mm." },
  { name: "reward-boxplots", title: "Cumulative reward at each checkpoint (Fig. 4)",
    caption: "Boxplots over trials (median, quartiles, whiskers at 1.5 × IQR) per curriculum and tactile condition." },
  { name: "violins", title: "Final lift and rotation per object (Fig. 5)",
    caption: "Distribution over trials of the final lift distance from the desired lift and of completed rotations." },
  { name: "scheduler", title: "Learning-rate scheduler comparison (Fig. 7)",
    caption: "Mean lift ± 1 s.d. over episodes for each learning-rate schedule, and the episodes after the switch needed to reach the band." },
  { name: "hold", title: "Hold or juggle? Lift success vs grasp per trial",
    caption: "Each trial at its last episode: lift success vs grasp (steps in the band with two fingers on the ball), one panel per tactile condition. A held ball sits top right; one batted or juggled through the band sits high on the left. Guides at grasp 50 % and lift success 85 %, the screens' thresholds. Trials whose rows did not measure the grasp are left out, and the figure says how many.",
    noData: "No trial of this sweep has a measured grasp yet (rows of workers older than the measure have none)." },
  { name: "reliable", title: "Reliable aggregates: interquartile mean per curriculum",
    caption: "Per curriculum, the interquartile mean of the finished trials' final lift success and rotations (clipped at 0), with a 95 % bootstrap interval (rliable's aggregate: the best and worst quarter of the trials dropped, so one seed moves it little). The summary adds the probability of improvement between curricula.",
    noData: "No trial of this sweep has finished yet." },
];

async function viewSweep(id, gen) {
  app.replaceChildren(h("p", { class: "muted" }, "Loading…"));
  let status = await api(`/api/sweeps/${id}`);
  current(gen);
  const head = h("div", { class: "card", id: "sweep-status" });
  const drawHead = () => head.replaceChildren(
    h("h1", {}, status.name, " ", stateBadge(status.state)),
    progress(status),
    h("p", { class: "muted downloads" }, "Download: ",
      h("a", { href: `/api/sweeps/${id}/episodes.csv` }, "episodes.csv"), " · ",
      h("a", { href: `/api/sweeps/${id}/summary` }, "summary.json"), " · ",
      FIGURES.filter((f) => f.name !== "scheduler" || schedulesOf(status).length > 1)
        .flatMap((f, i) => [i ? ", " : "", h("a", { href: figureUrl(id, f.name), download: `${status.name}-${f.name}.svg` }, `${f.name}.svg`)])));
  drawHead();

  const running = h("div", { class: "notice running-note", hidden: status.state !== "running" && status.state !== "queued" },
    "This sweep is still running: the figures and the ranking show the data so far and refresh as results arrive.");
  const ranking = h("section", { class: "ranking", id: "ranking" });
  const figures = h("section", { id: "figures" });
  // A sweep with variants is drawn one variant at a time, chosen here.
  const variantNames = variantsOf(status);
  const variantSelect = h("select", { id: "variant-select" }, ...variantNames.map((v) => h("option", { value: v }, v)));
  const figureVariant = () => (variantNames.length > 1 ? variantSelect.value : null);
  const trials = h("section", { id: "trials" });
  let trialRows = new Map();
  const filters = trialFilters(status, () => applyTrialFilters(trialRows, filters));
  // With two or more variants, the variants side by side per curriculum × tactile mode.
  const comparison = variantNames.length > 1 ? h("section", { class: "comparison", id: "variant-comparison" }) : null;
  // A sweep that registers hypotheses: what the coordinator has decided of them.
  const hasClaims = ((status.definition && status.definition.hypotheses) || []).length > 0;
  const claimsBox = h("section", { class: "claims", id: "claims" });
  app.replaceChildren(head, running, ...(hasClaims ? [h("h2", {}, "What does it show?"), claimsBox] : []), h("h2", {}, "Which curriculum?"), ranking,
    ...(comparison ? [h("h2", {}, "Which variant?"), comparison] : []),
    h("h2", {}, "Figures"), figures, h("h2", {}, "Trials"), filters.bar, trials);

  const figureBoxes = new Map();
  for (const f of FIGURES) {
    if (f.name === "scheduler" && schedulesOf(status).length < 2) continue;
    const box = h("div", { class: "figure", id: `figure-${f.name}` },
      h("h3", {}, f.title), h("div", { class: "figure-body" }, h("div", { class: "placeholder" }, "Loading…")),
      h("p", { class: "caption" }, f.caption));
    figureBoxes.set(f.name, box);
  }
  if (variantNames.length > 1) {
    figures.append(h("p", { class: "variant-pick" }, h("label", { for: "variant-select" }, "Variant drawn: "), variantSelect));
    variantSelect.addEventListener("change", () => { lastFigures = 0; refresh(); });
  }
  figures.append(figureBoxes.get("waddington"), ...[...figureBoxes.entries()].filter(([n]) => n !== "waddington").map(([, b]) => b));

  let busy = false;
  let stale = false;
  let lastFigures = 0;
  // Figures are drawn by the server from every trial's checkpoints: re-read them less often
  // than the table and the ranking.
  const FIGURE_EVERY_MS = 12000;
  const refresh = async () => {
    if (busy) { stale = true; return; }
    busy = true;
    try {
      const [summary, list] = await Promise.all([api(`/api/sweeps/${id}/summary`), api(`/api/sweeps/${id}/trials`)]);
      current(gen);
      drawRanking(ranking, summary, status);
      if (comparison) drawComparison(comparison, summary, status);
      trialRows = drawTrials(trials, list.trials, status);
      applyTrialFilters(trialRows, filters);
      if (Date.now() - lastFigures >= FIGURE_EVERY_MS || status.state !== "running") {
        lastFigures = Date.now();
        // The claims read every finished trial's windows: as seldom as the figures.
        if (hasClaims) drawClaims(claimsBox, await api(`/api/sweeps/${id}/claims`), id);
        await drawFigures(id, figureBoxes, summary, figureVariant(), gen);
      }
    } catch (err) {
      if (err instanceof Superseded) return;
      ranking.replaceChildren(h("div", { class: "error-box" }, `Could not load the results: ${err.message}`));
    } finally {
      busy = false;
      if (stale && gen === generation) { stale = false; refresh(); }
    }
  };
  await refresh();
  current(gen);

  // Live: the header follows every sweep event; results are re-read when episodes arrive,
  // at most every few seconds, and once more when the sweep ends.
  let lastEpisodes = status.episodes_done;
  let lastState = status.state;
  let lastRefresh = Date.now();
  onLive((ev) => {
    if (ev.type === "deleted" && ev.data.sweep_id === Number(id)) {
      running.hidden = true;
      if (!document.getElementById("sweep-deleted")) {
        app.prepend(h("div", { class: "error-box", id: "sweep-deleted" },
          "This sweep has been deleted: its trials, episodes and figures are gone. ", h("a", { href: "#/sweeps" }, "All sweeps")));
      }
    } else if (ev.type === "sweep" && ev.data.id === Number(id)) {
      status = { ...status, ...ev.data };
      drawHead();
      running.hidden = status.state !== "running" && status.state !== "queued";
    } else if (ev.type === "trial" && ev.data.sweep_id === Number(id)) {
      const row = trialRows.get(ev.data.trial_id);
      if (row) {
        row.querySelector(".t-state").replaceChildren(stateBadge(ev.data.state));
        row.dataset.state = ev.data.state;
        applyTrialFilters(trialRows, filters);
        row.querySelector(".t-attempts").textContent = ev.data.attempts;
        row.querySelector(".t-worker").textContent = ev.data.worker || "–";
      }
    }
  });
  every(2000, () => {
    const ended = status.state !== lastState && status.state !== "running" && status.state !== "queued";
    if (ended || (status.episodes_done !== lastEpisodes && Date.now() - lastRefresh > 4000)) {
      lastEpisodes = status.episodes_done;
      lastState = status.state;
      lastRefresh = Date.now();
      refresh();
    }
  });
}

const VERDICTS = {
  holds: "holds", opposite: "the other way", equivalent: "equivalent", not_equivalent: "not equivalent",
  futile: "cannot be decided", undecided: "open",
};

/** The registered hypotheses' claims: registration, looks, and one row per hypothesis. */
function drawClaims(section, c, id) {
  const num = (x) => (x === null || x === undefined || !Number.isFinite(x) ? "–" : Math.abs(x) < 1e-3 && x !== 0 ? x.toExponential(1) : x.toFixed(3));
  const reg = c.registration;
  const looks = c.looks.map((l) => `${l.seeds_per_cell} seeds (z ${num(l.boundary_z)})${l.reached ? " ✓" : ""}`).join(", ");
  const rows = c.claims.map((k) => h("tr", { "data-verdict": k.verdict, "data-id": k.id },
    h("td", {}, h("code", {}, k.id)),
    h("td", {}, k.says),
    h("td", { class: `verdict verdict-${k.verdict}` }, VERDICTS[k.verdict] || k.verdict, k.interim ? " (interim figures)" : ""),
    h("td", {}, k.decided_at_look ? String(k.decided_at_look) : "–"),
    h("td", {}, k.n === undefined ? "0" : String(k.n)),
    h("td", {}, num(k.effect), k.interval ? ` [${num(k.interval[0])}, ${num(k.interval[1])}]` : ""),
    h("td", {}, num(k.p)),
    h("td", {}, num(k.p_adjusted)),
    h("td", {}, k.boundary_z === null || k.boundary_z === undefined ? `${num(k.z)} / –` : `${num(k.z)} / ${num(k.boundary_z)}`),
    h("td", {}, k.seeds_for_80pct_power === null || k.seeds_for_80pct_power === undefined ? "–" : String(k.seeds_for_80pct_power))));
  section.replaceChildren(
    h("p", { class: "muted" },
      reg ? `Registered ${new Date(reg.registered_at * 1000).toISOString().slice(0, 16).replace("T", " ")} UTC, SHA-256 ${reg.sha256.slice(0, 12)}…. ` : "",
      `Looks: ${looks}. ${c.open} of ${c.claims.length} open; ${c.trials_done} trials used. `,
      h("a", { href: `/api/sweeps/${id}/claims.md` }, "claims.md"), " · ", h("a", { href: `/api/sweeps/${id}/claims` }, "claims.json")),
    h("table", { class: "claims-table" },
      h("thead", {}, h("tr", {}, ...["id", "says", "verdict", "look", "n", "effect [interval]", "p", "p (Holm)", "z / boundary", "seeds for 80 %"].map((t) => h("th", {}, t)))),
      h("tbody", {}, ...rows)));
}

function schedulesOf(status) {
  return (status.definition && status.definition.lr_schedules) || [];
}

/** The variants' names, in the sweep's order ("" alone when it lists none). */
function variantsOf(status) {
  return ((status.definition && status.definition.variants) || []).map((v) => v.name);
}

function figureUrl(id, name, variant) {
  return `/api/sweeps/${id}/figures/${name}.svg` + (variant ? `?variant=${encodeURIComponent(variant)}` : "");
}

/** Fetches each figure's SVG and puts it inline (so it scales and can be inspected); a figure
 *  with nothing to draw yet is not requested. */
async function drawFigures(id, boxes, summary, variant, gen) {
  const hasCheckpoints = (summary.groups || []).some((g) => (g.points || []).length > 0);
  const hasFinals = (summary.finals || []).length > 0;
  await Promise.all([...boxes.entries()].map(async ([name, box]) => {
    const body = box.querySelector(".figure-body");
    if (!hasCheckpoints || !hasFinals) {
      body.replaceChildren(h("div", { class: "placeholder" }, "No results yet: the figure appears with the first episodes."));
      return;
    }
    try {
      const res = await fetch(figureUrl(id, name, variant), { cache: "no-store" });
      current(gen);
      if (res.status === 409) {
        const figure = FIGURES.find((f) => f.name === name);
        body.replaceChildren(h("div", { class: "placeholder" }, (figure && figure.noData) || "No data for this figure yet."));
        return;
      }
      if (!res.ok) throw new Error(`HTTP ${res.status}`);
      const text = await res.text();
      current(gen);
      const doc = new DOMParser().parseFromString(text, "image/svg+xml");
      const svg = doc.documentElement;
      if (svg.nodeName !== "svg") throw new Error("not an SVG document");
      body.replaceChildren(document.importNode(svg, true));
    } catch (err) {
      if (err instanceof Superseded) throw err;
      body.replaceChildren(h("div", { class: "error-box" }, `The figure could not be drawn: ${err.message}`));
    }
  }));
}

/** The two metrics the study ranks curricula by, each with its own ordering: the page never
 *  states one metric's order next to a table sorted by the other. `digits` is the precision
 *  shown, and the precision at which two means count as tied (they read the same). */
const RANKED_METRICS = [
  { key: "lift_success_pct", name: "lift success", head: "lift success (%)", unit: " %", digits: 1 },
  { key: "rotations", name: "rotations", head: "rotations (turns)", unit: " turns", digits: 2 },
];

/** Below this a paired test counts as a detected difference (Holm-corrected where given). */
const ALPHA = 0.05;

/** "42.0 ± 5.1"; with one trial there is no interval (Describe's ci95 is 0 then), and the
 *  text says so rather than show "± 0.0". */
function interval(d, digits) {
  return d.count > 1 ? `${fmt(d.mean, digits)} ± ${fmt(d.ci95, digits)}` : `${fmt(d.mean, digits)} (n = 1, no interval)`;
}

/** "42.0 ± 5.1 %, n = 4", or "42.0 %, n = 1, no interval". */
function describe(d, metric) {
  if (!d || !d.count) return "no trials";
  return d.count > 1 ? `${interval(d, metric.digits)}${metric.unit}, n = ${d.count}` : `${fmt(d.mean, metric.digits)}${metric.unit}, n = 1, no interval`;
}

function pText(p) {
  if (!Number.isFinite(p)) return "p not computed";
  return p < 0.001 ? "p < 0.001" : `p = ${fmt(p, 3)}`;
}

/** Rows ordered by `pick(row).mean`, highest first, each with its competition rank: means equal
 *  at the shown precision share a rank ("1=") and stay in the sweep's order. */
function rankRows(rows, pick, digits) {
  const shown = (r) => Number(fmt(pick(r).mean, digits));
  const sorted = [...rows].sort((a, b) => shown(b) - shown(a));
  return sorted.map((r) => {
    const rank = 1 + sorted.filter((o) => shown(o) > shown(r)).length;
    const tied = sorted.filter((o) => shown(o) === shown(r)).length > 1;
    return { ...r, rank, tied, rankText: tied ? `${rank}=` : String(rank) };
  });
}

/** The summary's paired-by-seed test of curricula `a` and `b` in `cell` on `metric`. */
function pairedTest(summary, cell, metric, a, b) {
  return (summary.paired || []).find((p) => (p.variant || "") === cell.variant && p.object === cell.object && p.tactile === cell.tactile
    && p.lr_schedule === cell.lr && p.metric === metric && ((p.a === a && p.b === b) || (p.a === b && p.b === a))) || null;
}

/** One metric's ordering in words, from the same ranks as its table. Tied means are said to be
 *  tied; the first two are put in order only when the paired test between them (Holm-corrected
 *  over the cell's pairs) is below ALPHA, otherwise "no difference detected". Returns the text
 *  and its verdict ("tied", "ordered", "no-difference" or "single"). */
function sentence(metric, ranked, test) {
  const label = (r) => curriculumLabel(r.curriculum);
  const value = (r) => describe(r.d, metric);
  const by = `By final ${metric.name}`;
  if (ranked.length === 0) return { text: "", verdict: "none" };
  if (ranked.length === 1) return { text: `${by}: ${label(ranked[0])} alone (${value(ranked[0])}).`, verdict: "single" };
  const top = ranked.filter((r) => r.rank === 1);
  const rest = ranked.filter((r) => r.rank !== 1);
  const then = rest.length ? `; then ${rest.map((r) => `${label(r)} (${r.rankText}, ${value(r)})`).join(", ")}` : "";
  if (top.length > 1) {
    const names = top.map(label);
    const counts = [...new Set(top.map((r) => r.d.count))];
    const n = counts.length === 1 ? `n = ${counts[0]} each` : `n = ${top.map((r) => r.d.count).join(", ")}`;
    return { text: `${by}, ${names.slice(0, -1).join(", ")} and ${names[names.length - 1]} are tied at ${fmt(top[0].d.mean, metric.digits)}${metric.unit} (${n})${then}.`, verdict: "tied" };
  }
  const [first, second] = ranked;
  const p = test ? (Number.isFinite(test.p_holm) ? test.p_holm : test.p) : null;
  const n = test ? test.difference.count : Math.min(first.d.count, second.d.count);
  const stat = test ? `paired by seed, n = ${n}: ${pText(p)}${Number.isFinite(test.p_holm) ? " after Holm's correction" : ""}` : `no paired test yet: ${pText(p)}, n = ${n}`;
  if (Number.isFinite(p) && p < ALPHA) {
    const after = ranked.slice(2);
    return { text: `${by}, ${label(first)} ranks first (${value(first)}), ahead of ${label(second)} (${value(second)}; ${stat})`
      + (after.length ? `; then ${after.map((r) => `${label(r)} (${r.rankText}, ${value(r)})`).join(", ")}` : "") + ".", verdict: "ordered" };
  }
  return { text: `${by}, no difference detected between ${label(first)} (${value(first)}) and ${label(second)} (${value(second)}) (${stat}).`,
    verdict: "no-difference" };
}

/** The last checkpoint of each summary group, keyed by where curricula are compared. */
function cellsOf(summary) {
  const cells = new Map();
  for (const g of summary.groups || []) {
    const last = (g.points || [])[g.points.length - 1];
    if (!last) continue;
    const variant = g.variant || "";
    const key = `${variant}|${g.object}|${g.tactile}|${g.lr_schedule}`;
    if (!cells.has(key)) cells.set(key, { variant, object: g.object, tactile: g.tactile, lr: g.lr_schedule, rows: [] });
    cells.get(key).rows.push({ curriculum: g.curriculum, episode: last.episode, point: last });
  }
  return [...cells.values()];
}

/** The comparison the study is about: per variant × object × tactile × schedule, curricula
 *  ranked by final lift success and, separately, by final rotations, each ordering stated in
 *  words beside its own table. */
function drawRanking(section, summary, status) {
  const cells = cellsOf(summary);
  if (cells.length === 0) {
    section.replaceChildren(h("p", { class: "muted" }, "No results yet."));
    return;
  }
  const objects = new Set(cells.map((c) => c.object));
  const schedules = new Set(cells.map((c) => c.lr));
  const variants = new Set(cells.map((c) => c.variant));
  const out = [factorSentences(summary, variants.size > 1, objects.size > 1, schedules.size > 1)].filter(Boolean);
  const finalEpisode = summary.episodes_total || status.episodes_per_trial;
  for (const cell of cells) {
    const where = [variants.size > 1 ? `variant ${cell.variant}` : null, tactileLabel(cell.tactile), objects.size > 1 ? cell.object : null, schedules.size > 1 ? `${cell.lr} LR` : null].filter(Boolean).join(" · ");
    const partial = cell.rows.some((r) => r.episode < finalEpisode);
    const episodes = [...new Set(cell.rows.map((r) => r.episode))].join(", ");
    const halves = RANKED_METRICS.map((m) => {
      const ranked = rankRows(cell.rows.map((r) => ({ ...r, d: r.point[m.key] })), (r) => r.d, m.digits);
      const test = ranked.length > 1 ? pairedTest(summary, cell, m.key, ranked[0].curriculum, ranked[1].curriculum) : null;
      const said = sentence(m, ranked, test);
      return h("div", { class: "ranking-metric", "data-metric": m.key },
        h("p", { class: "ranking-text", "data-metric": m.key, "data-verdict": said.verdict }, said.text),
        h("table", { class: "ranking-table", "data-metric": m.key },
          h("thead", {}, h("tr", {}, h("th", {}, "rank"), h("th", {}, "curriculum"), h("th", { class: "num" }, `${m.head}, mean ± 95% CI`), h("th", { class: "num" }, "trials"))),
          h("tbody", {}, ranked.map((r) => h("tr", { "data-curriculum": r.curriculum, "data-rank": r.rankText },
            h("td", { class: "rank" }, r.rankText),
            h("td", {}, swatch(r.curriculum), curriculumLabel(r.curriculum)),
            h("td", { class: "num" }, interval(r.d, m.digits)),
            h("td", { class: "num" }, String(r.d.count)))))));
    });
    out.push(h("div", { class: "card ranking-cell", "data-variant": cell.variant, "data-tactile": cell.tactile, "data-object": cell.object },
      h("h3", {}, where, h("span", { class: "muted" }, ` — at episode ${episodes}`), partial ? h("span", { class: "muted" }, " (so far: not every trial has finished)") : null),
      h("div", { class: "ranking-halves" }, halves)));
  }
  section.replaceChildren(...out);
}

/** The paper's title as a statistic: from the two-way ANOVA (curriculum × tactile) of the final
 *  lift success and rotations, which factor explains more, said only when that factor's effect
 *  is detected (p < ALPHA); otherwise "no difference detected". */
function factorSentences(summary, showVariant, showObject, showSchedule) {
  const rows = summary.anova2 || [];
  if (rows.length === 0) return null;
  const keyed = new Map();
  for (const r of rows) {
    if (r.metric !== "lift_success_pct" && r.metric !== "rotations") continue;
    const key = `${r.variant}|${r.object}|${r.lr_schedule}|${r.metric}`;
    if (!keyed.has(key)) keyed.set(key, { r, effects: {} });
    keyed.get(key).effects[r.effect] = r;
  }
  const lines = [];
  for (const { r, effects } of keyed.values()) {
    const c = effects.curriculum, t = effects.tactile, i = effects.interaction;
    if (!c || !t) continue;
    const where = [showVariant ? `variant ${r.variant}` : null, showObject ? r.object : null, showSchedule ? `${r.lr_schedule} LR` : null].filter(Boolean).join(", ");
    const metric = r.metric === "rotations" ? "final rotations" : "final lift success";
    // Cells of the design (curricula × tactile modes) times the seeds each used.
    const n = (c.df + 1) * (t.df + 1) * c.seeds;
    const detected = (e) => Number.isFinite(e.p) && e.p < ALPHA;
    const [larger, smaller] = (c.partial_eta_sq ?? -1) >= (t.partial_eta_sq ?? -1) ? [c, t] : [t, c];
    const name = (e) => (e === c ? "the curriculum" : "touch");
    let verdict, said;
    if (detected(larger)) { verdict = larger === c ? "curriculum" : "touch"; said = `${name(larger)} explains more`; }
    else if (detected(smaller)) { verdict = smaller === c ? "curriculum-only" : "touch-only"; said = `only ${name(smaller)}'s effect is detected (${pText(smaller.p)}, n = ${n})`; }
    else { verdict = "no-difference"; said = `no difference detected (${pText(larger.p)}, n = ${n})`; }
    lines.push(h("li", { "data-variant": r.variant, "data-object": r.object, "data-lr": r.lr_schedule, "data-metric": r.metric, "data-verdict": verdict },
      `${where ? where + ": " : ""}${metric}: curriculum partial η² ${fmt(c.partial_eta_sq, 2)} (F(${c.df}, ${c.df_error}) = ${fmt(c.f, 1)}, ${pText(c.p)}), `
      + `touch ${fmt(t.partial_eta_sq, 2)} (${pText(t.p)})`
      + (i ? `, interaction ${fmt(i.partial_eta_sq, 2)} (${pText(i.p)})` : "")
      + ` — ${said} (${c.seeds} seeds per cell).`));
  }
  if (lines.length === 0) return null;
  return h("div", { class: "card factor-effects", id: "factor-effects" },
    h("h3", {}, "Curriculum or touch? (two-way ANOVA at the last episode)"), h("ul", {}, ...lines));
}

/** A variant's colour: the figures' extra colours in the sweep's variant order. */
function variantColour(names, name) {
  const i = Math.max(0, names.indexOf(name));
  return vocab.extra_colours[i % vocab.extra_colours.length];
}

/** With two or more variants: per curriculum × tactile mode (× object × schedule), the
 *  variants side by side at the last checkpoint (means, 95% CIs, n) and their curves overlaid. */
function drawComparison(section, summary, status) {
  const names = variantsOf(status);
  const byPlace = new Map();
  for (const g of summary.groups || []) {
    const key = `${g.object}|${g.lr_schedule}|${g.curriculum}|${g.tactile}`;
    if (!byPlace.has(key)) byPlace.set(key, { object: g.object, lr: g.lr_schedule, curriculum: g.curriculum, tactile: g.tactile, groups: [] });
    byPlace.get(key).groups.push(g);
  }
  const places = [...byPlace.values()];
  if (places.every((p) => p.groups.every((g) => (g.points || []).length === 0))) {
    section.replaceChildren(h("p", { class: "muted" }, "No results yet."));
    return;
  }
  const objects = new Set(places.map((p) => p.object)), schedules = new Set(places.map((p) => p.lr));
  const switches = summary.switch_after_episodes || [];
  const total = summary.episodes_total || status.episodes_per_trial || 1;
  section.replaceChildren(h("p", { class: "muted" },
    "Each variant's mean over its trials at the last checkpoint, with the 95% interval of the mean; the summary has no test between variants, so read overlapping intervals as no clear difference."),
  ...places.map((place) => {
    const groups = [...place.groups].sort((a, b) => names.indexOf(a.variant) - names.indexOf(b.variant));
    const where = [curriculumLabel(place.curriculum), tactileLabel(place.tactile), objects.size > 1 ? place.object : null, schedules.size > 1 ? `${place.lr} LR` : null].filter(Boolean).join(" · ");
    const last = (g) => (g.points || [])[g.points.length - 1];
    const chart = (m) => h("div", { class: "curve", "data-metric": m.key },
      h("h4", {}, `${m.head} vs episode`),
      lineChart(groups.map((g) => ({ label: g.variant, colour: variantColour(names, g.variant),
        points: (g.points || []).map((pt) => [pt.episode, pt[m.key].mean]) })), { switches, total, unit: m.head }));
    return h("div", { class: "card variant-compare", "data-curriculum": place.curriculum, "data-tactile": place.tactile, "data-object": place.object },
      h("h3", {}, swatch(place.curriculum), where),
      h("table", { class: "variant-table" },
        h("thead", {}, h("tr", {}, h("th", {}, "variant"), ...RANKED_METRICS.map((m) => h("th", { class: "num" }, `${m.head}, mean ± 95% CI, n`)), h("th", { class: "num" }, "episode"))),
        h("tbody", {}, groups.map((g) => {
          const pt = last(g);
          return h("tr", { "data-variant": g.variant },
            h("td", {}, h("span", { class: "swatch", style: `background:${variantColour(names, g.variant)}` }), g.variant),
            ...RANKED_METRICS.map((m) => h("td", { class: "num", "data-metric": m.key }, pt ? describe(pt[m.key], m) : "–")),
            h("td", { class: "num" }, pt ? String(pt.episode) : "–"));
        }))),
      h("div", { class: "curves compare-curves" }, RANKED_METRICS.map(chart)));
  }));
}

/** The trials table, with a row per trial carrying its factors (data-variant, -curriculum,
 *  -tactile, -state) for the filters above it (applyTrialFilters). */
function drawTrials(section, trials, status) {
  const perTrial = status.episodes_per_trial || (status.definition && status.definition.episodes) || 0;
  const withVariants = variantsOf(status).some(Boolean);
  const rows = new Map();
  const body = h("tbody", {}, trials.map((t) => {
    const m = t.latest || {};
    const row = h("tr", { "data-trial-id": t.id, "data-variant": t.variant || "", "data-curriculum": t.curriculum, "data-tactile": t.tactile, "data-state": t.state },
      h("td", {}, h("a", { href: `#/trial/${t.id}` }, `#${t.id}`)),
      withVariants ? h("td", { class: "t-variant" }, t.variant || "–") : null,
      h("td", {}, swatch(t.curriculum), curriculumLabel(t.curriculum)),
      h("td", {}, tactileLabel(t.tactile)),
      h("td", {}, t.object),
      h("td", { class: "num" }, String(t.seed)),
      h("td", {}, t.lr_schedule),
      h("td", { class: "t-state" }, stateBadge(t.state)),
      h("td", { class: "num t-attempts" }, String(t.attempts ?? 0)),
      h("td", { class: "t-worker" }, t.worker || "–"),
      h("td", { class: "num" }, perTrial ? `${t.last_episode} / ${perTrial}` : String(t.last_episode)),
      h("td", { class: "num" }, fmt(m.cumulative_reward, 1)),
      h("td", { class: "num" }, fmt(m.lift_success_pct, 1)),
      h("td", { class: "num" }, fmt(m.rotations, 2)),
      h("td", { class: "num" }, fmt(m.mean_lift_mm, 1)));
    rows.set(t.id, row);
    return row;
  }));
  const columns = ["trial", withVariants ? "variant" : null, "curriculum", "tactile", "object", "seed", "LR", "state", "attempts", "worker", "last episode",
    "reward", "lift success (%)", "rotations (turns)", "mean lift (mm)"].filter(Boolean);
  section.replaceChildren(h("div", { class: "table-wrap" }, h("table", { id: "trials-table" },
    h("thead", {}, h("tr", {}, columns.map((c) => h("th", {}, c)))),
    body)));
  return rows;
}

/** The filters above the trials table: one select per factor (variant, curriculum, tactile,
 *  state), "" for all. `onChange` runs after any of them changes. */
function trialFilters(status, onChange) {
  const def = status.definition || {};
  const factors = [
    { key: "variant", label: "variant", values: variantsOf(status).filter(Boolean).map((v) => [v, v]) },
    { key: "curriculum", label: "curriculum", values: (def.curricula || []).map((c) => [c.id, curriculumLabel(c.id)]) },
    { key: "tactile", label: "tactile", values: (def.tactile || []).map((t) => [t, tactileLabel(t)]) },
    { key: "state", label: "state", values: TRIAL_STATES.map((st) => [st, st]) },
  ].filter((f) => f.values.length > 1);
  const selects = factors.map((f) => h("select", { id: `filter-${f.key}`, "data-filter": f.key, "aria-label": `${f.label} filter`, onchange: onChange },
    h("option", { value: "" }, `every ${f.label}`), f.values.map(([v, text]) => h("option", { value: v }, text))));
  const count = h("span", { class: "muted filter-count", id: "trials-shown" });
  const bar = h("div", { class: "filters", id: "trial-filters" }, "Show: ", selects, count);
  const chosen = () => Object.fromEntries(selects.map((sel) => [sel.dataset.filter, sel.value]));
  return { bar, chosen, count };
}

/** Hides the rows of `rows` (a drawTrials map) that do not match every chosen filter. */
function applyTrialFilters(rows, filters) {
  const chosen = filters.chosen();
  let shown = 0;
  for (const row of rows.values()) {
    const keep = Object.entries(chosen).every(([k, v]) => !v || row.dataset[k] === v);
    row.hidden = !keep;
    if (keep) shown += 1;
  }
  filters.count.textContent = `${shown} of ${rows.size} trials shown`;
}

// ---------------------------------------------------------------------------------------------
// #/trial/ID: learning curves drawn here as inline SVG

const CURVES = [
  { key: "cumulative_reward", title: "Cumulative reward", unit: "reward per episode" },
  { key: "lift_success_pct", title: "Lift success", unit: "% of steps in band" },
  { key: "rotations", title: "Completed rotations", unit: "turns per episode" },
  { key: "mean_lift_mm", title: "Mean lift", unit: "mm", band: true },
];

async function viewTrial(id, gen) {
  app.replaceChildren(h("p", { class: "muted" }, "Loading…"));
  // Kept across redraws, so a replay playing is not interrupted by the refresh.
  const replay = replayPlayer(id, gen);
  // The metric the free chart shows, kept across redraws.
  let chosenMetric = null;
  const draw = async () => {
    const [trial, eps] = await Promise.all([api(`/api/trials/${id}`), api(`/api/trials/${id}/episodes`)]);
    current(gen);
    const spec = trial.spec || {};
    const phases = (spec.curriculum && spec.curriculum.phases) || [];
    // A fixed curriculum's planned switches; an adaptive one's, those the trial made so far
    // (its phase ends on its criterion; the coordinator replays the rule over the rows).
    const planned = [];
    let end = 0;
    for (const p of phases.slice(0, -1)) { end += p.episodes; planned.push(end); }
    const adaptive = phases.some((p) => p.until);
    const switches = adaptive && Array.isArray(trial.switch_episodes) ? trial.switch_episodes : planned;
    const radius = spec.object && spec.object.radius_m;
    // specification §2: the ball centre's target height is 0.060 m; lift is centre height minus radius.
    const desired = radius ? (0.060 - radius) * 1000 : null;
    const colour = curriculumColour(trial.curriculum);
    const total = spec.episodes || trial.last_episode || 1;
    // Every numeric column of the episode rows (entropy, approx_kl, value_loss, …).
    const numeric = [...new Set(eps.episodes.flatMap((e) => Object.keys(e)))]
      .filter((k) => k !== "episode" && eps.episodes.some((e) => typeof e[k] === "number"));
    if (!numeric.includes(chosenMetric)) chosenMetric = numeric.includes("entropy") ? "entropy" : numeric[0] || null;
    const metricSelect = h("select", { id: "curve-metric", "aria-label": "metric" },
      numeric.map((k) => h("option", { value: k, selected: k === chosenMetric }, k)));
    const chosenChart = h("div", { class: "curve", id: "chosen-curve" });
    const drawChosen = () => {
      chosenMetric = metricSelect.value;
      chosenChart.dataset.metric = chosenMetric;
      chosenChart.replaceChildren(h("h3", {}, chosenMetric),
        lineChart([{ points: eps.episodes.map((e) => [e.episode, e[chosenMetric]]), colour }], { switches, total, unit: chosenMetric }));
    };
    metricSelect.addEventListener("change", drawChosen);
    if (chosenMetric) drawChosen();
    app.replaceChildren(
      h("h1", {}, `Trial #${trial.id} `, trial.variant ? h("span", { class: "trial-variant" }, `variant ${trial.variant} `) : null, stateBadge(trial.state)),
      h("div", { class: "card" },
        h("div", { class: "stats" },
          h("span", {}, "sweep ", h("a", { href: `#/sweep/${trial.sweep_id}` }, `#${trial.sweep_id}`)),
          trial.variant ? h("span", {}, "variant ", h("b", { class: "t-variant" }, trial.variant)) : null,
          h("span", {}, "curriculum ", h("b", {}, swatch(trial.curriculum), curriculumLabel(trial.curriculum))),
          h("span", {}, "tactile ", h("b", {}, tactileLabel(trial.tactile))),
          h("span", {}, "object ", h("b", {}, trial.object)),
          h("span", {}, "seed ", h("b", {}, String(trial.seed))),
          h("span", {}, "LR ", h("b", {}, trial.lr_schedule)),
          adaptive ? h("span", {}, "switched after episode ", h("b", { id: "trial-switches" }, switches.length ? switches.join(", ") : "– (not yet)")) : null,
          h("span", {}, "episodes ", h("b", {}, `${trial.last_episode} / ${total}`)),
          h("span", {}, "attempts ", h("b", {}, String(trial.attempts ?? 0))),
          h("span", {}, "worker ", h("b", {}, trial.worker || "–"))),
        h("p", { class: "muted downloads" }, "Download: ",
          h("a", { id: "trial-csv", href: `/api/sweeps/${trial.sweep_id}/episodes.csv?trial=${trial.id}` }, "its episodes (CSV)"), " · ",
          h("a", { id: "trial-policy", href: `/api/trials/${trial.id}/policy.safetensors`, download: `trial-${trial.id}-policy.safetensors` }, "its final policy (safetensors)"),
          trial.state === "done" ? null : h("span", {}, " (uploaded at the trial's end)")),
        trial.train_command ? h("p", { class: "muted run-locally" }, "Run it again locally (the same rows on the same build): ",
          h("code", { id: "trial-command" }, trial.train_command)) : null,
        (trial.builds || []).length ? h("p", { class: "muted builds" }, "Its rows were written by the build of commit ",
          h("code", { id: "trial-builds" }, trial.builds.map((b) => b.commit || (b.version ? `unknown (version ${b.version})` : "unknown")).join(", then "))) : null,
        trial.fail_reason ? h("div", { class: "error-box" }, `Failed: ${trial.fail_reason}`) : null),
      eps.episodes.length === 0
        ? h("p", { class: "muted" }, "No episodes stored yet.")
        : h("div", { class: "curves", id: "trial-curves" }, CURVES.map((c) => h("div", { class: "curve", "data-metric": c.key },
          h("h3", {}, `${c.title} (${c.unit})`),
          lineChart([{ points: eps.episodes.map((e) => [e.episode, e[c.key]]), colour }], { switches, total, unit: c.unit,
            band: c.band && desired !== null ? [desired - 4, desired + 4] : null })))),
      numeric.length ? h("section", { id: "any-metric" }, h("h2", {}, "Any metric"),
        h("p", {}, h("label", {}, "column of the episode rows ", metricSelect)), h("div", { class: "curves" }, chosenChart)) : null,
      replay.section,
    );
    await replay.refresh();
    return trial.state;
  };
  const state = await draw();
  current(gen);
  if (state === "running" || state === "queued") {
    let busy = false;
    every(4000, async () => {
      if (busy) return;
      busy = true;
      try { await draw().catch(ignoreSuperseded); } finally { busy = false; }
    });
  }
}

// ---------------------------------------------------------------------------------------------
// A trial's replays: each checkpoint's evaluation episode (the policy's mean action, the same
// world and reset every time) drawn in the x–z plane and animated.

const REPLAY_SPEEDS = [0.25, 0.5, 1, 2, 4];
/** Drawing scale: SVG units per metre, and pad-force arrows in metres per newton. */
const PX_PER_M = 2000, ARROW_M_PER_N = 0.02;

function replayPlayer(trialId, gen) {
  const select = h("select", { id: "replay-episode", "aria-label": "checkpoint" });
  const play = h("button", { id: "replay-play", type: "button" }, "Pause");
  const speed = h("select", { id: "replay-speed", "aria-label": "speed" },
    REPLAY_SPEEDS.map((v) => h("option", { value: v, selected: v === 1 }, `${v}×`)));
  const scrubber = h("input", { id: "replay-scrubber", type: "range", min: 0, max: 0, value: 0, step: 1, "aria-label": "time" });
  const clock = h("span", { class: "replay-clock muted" });
  const stats = h("div", { class: "replay-stats muted" });
  const svg = s("svg", { id: "replay-svg", viewBox: "0 0 480 560", role: "img", "aria-label": "replay of the evaluation episode in the x–z plane" });
  const holder = h("div", { id: "replay", "data-frame": 0, "data-playing": "true" },
    h("div", { class: "replay-controls" },
      h("label", {}, "checkpoint ", select), play, h("label", {}, "speed ", speed), scrubber, clock),
    svg, stats);
  const empty = h("p", { class: "muted" }, "No replays yet: one is recorded at each checkpoint.");
  const section = h("section", { id: "replays" }, h("h2", {}, "Replays"),
    h("p", { class: "muted" }, "The policy after each checkpoint, run deterministically (its mean action) from the same start. ",
      "Floor, palm, the two links of each finger (the pad in green), the ball with a mark that turns with it, the lift band, and each pad's force as an arrow."),
    empty);

  let replay = null, parts = null, frame = 0, playing = true, clockS = 0, last = null, raf = null, known = "";
  const loaded = new Map();

  const frameDt = () => replay.every * replay.control_dt_s;
  const show = (k) => {
    frame = Math.max(0, Math.min(k, replay.frames.length - 1));
    holder.dataset.frame = frame;
    scrubber.value = frame;
    const step = Math.min(replay.steps, (frame + 1) * replay.every);
    clock.textContent = `t = ${(step * replay.control_dt_s).toFixed(2)} s`;
    drawReplayFrame(parts, replay, replay.frames[frame]);
  };
  const tick = (now) => {
    raf = requestAnimationFrame(tick);
    if (!replay || !playing) { last = now; return; }
    if (last !== null) clockS += ((now - last) / 1000) * Number(speed.value);
    last = now;
    const k = Math.floor(clockS / frameDt());
    if (k >= replay.frames.length) clockS = 0; // loop
    const next = Math.floor(clockS / frameDt()) % replay.frames.length;
    if (next !== frame) show(next);
  };
  const setPlaying = (on) => {
    playing = on;
    play.textContent = on ? "Pause" : "Play";
    holder.dataset.playing = String(on);
  };
  play.addEventListener("click", () => setPlaying(!playing));
  scrubber.addEventListener("input", () => {
    setPlaying(false);
    clockS = Number(scrubber.value) * frameDt();
    show(Number(scrubber.value));
  });
  const load = async (episode) => {
    if (!loaded.has(episode)) {
      const fetched = await api(`/api/trials/${trialId}/replays/${episode}`);
      current(gen);
      loaded.set(episode, fetched);
    }
    replay = loaded.get(episode);
    parts = buildReplayScene(svg, replay);
    scrubber.max = replay.frames.length - 1;
    stats.textContent = `after ${replay.episode} training episodes: lift success ${fmt(replay.lift_success_pct)}%, ` +
      `rotations ${fmt(replay.rotations, 2)}, mean lift ${fmt(replay.mean_lift_mm)} mm (${replay.frames.length} frames, one every ${replay.every} control steps)`;
    clockS = Math.min(clockS, (replay.frames.length - 1) * frameDt());
    show(Math.floor(clockS / frameDt()));
  };
  select.addEventListener("change", () => load(Number(select.value)).catch(ignoreSuperseded));
  cleanups.push(() => cancelAnimationFrame(raf));
  raf = requestAnimationFrame(tick);

  const refresh = async () => {
    const list = (await api(`/api/trials/${trialId}/replays`)).replays;
    current(gen);
    const key = list.map((r) => r.episode).join(",");
    if (key === known) return;
    known = key;
    const chosen = select.value;
    select.replaceChildren(...list.map((r) => h("option", { value: r.episode },
      `episode ${r.episode}: ${fmt(r.lift_success_pct)}% lift, ${fmt(r.rotations, 2)} turns`)));
    if (list.length === 0) return;
    section.replaceChildren(section.firstChild, section.children[1], holder);
    // Stay on the checkpoint being watched; otherwise start with the newest.
    select.value = list.some((r) => String(r.episode) === chosen) ? chosen : String(list[list.length - 1].episode);
    if (!replay || String(replay.episode) !== select.value) await load(Number(select.value));
  };
  return { section, refresh };
}

/** The static parts (floor, lift band) and the moving elements of a replay's picture. */
function buildReplayScene(svg, replay) {
  const g = replay.geometry;
  const W = 480, H = 560, floorY = H - 30;
  const X = (x) => W / 2 + x * PX_PER_M, Y = (z) => floorY - z * PX_PER_M;
  const band = g.lift_band_z_m;
  svg.replaceChildren(
    s("rect", { class: "replay-band", x: 0, width: W, y: Y(band[1]), height: (band[1] - band[0]) * PX_PER_M, fill: vocab.band_colour, "fill-opacity": 0.18 }),
    s("text", { x: W - 6, y: Y(band[1]) - 4, "text-anchor": "end", fill: "#2e7d4f", "font-size": 12 }, "lift band (ball centre)"),
    s("rect", { class: "replay-floor", x: 0, y: floorY, width: W, height: H - floorY, fill: "#d8d2c4" }),
    s("line", { x1: 0, x2: W, y1: floorY, y2: floorY, stroke: "#6b6252", "stroke-width": 2 }),
  );
  const add = (el) => { svg.append(el); return el; };
  const linkW = Math.max(3, 2 * g.link_radius_m * PX_PER_M);
  const parts = {
    X, Y,
    palm: add(s("rect", { class: "replay-palm", fill: "#7a8797" })),
    fingers: [0, 1, 2].map((i) => ({
      proximal: add(s("line", { class: "replay-link", stroke: i === 2 ? "#4b5563" : "#6b7280", "stroke-width": linkW, "stroke-linecap": "round", "stroke-opacity": i === 1 ? 0.6 : 1 })),
      distal: add(s("line", { class: "replay-link", stroke: i === 2 ? "#4b5563" : "#6b7280", "stroke-width": linkW, "stroke-linecap": "round", "stroke-opacity": i === 1 ? 0.6 : 1 })),
      pad: add(s("line", { class: "replay-pad", stroke: vocab.band_colour, "stroke-width": linkW + 1, "stroke-linecap": "round" })),
    })),
    ball: add(s("circle", { class: "replay-ball", r: g.ball_radius_m * PX_PER_M, fill: "#f2b134", stroke: "#a8741a", "stroke-width": 1.5 })),
    mark: add(s("line", { class: "replay-mark", stroke: "#5a3b00", "stroke-width": 3, "stroke-linecap": "round" })),
    arrows: [0, 1, 2].map(() => add(s("path", { class: "replay-force", fill: "none", stroke: "#c0392b", "stroke-width": 2.5, "stroke-linejoin": "round" }))),
  };
  return parts;
}

/** Moves the scene to one frame. Links hang from their hinge along −z rotated by the hinge
 *  angle about +y: direction (−sin q, −cos q) in (x, z). A pad's force is t1 along its link
 *  toward the tip plus n along the inward normal (the direction closing moves the tip). */
function drawReplayFrame(p, replay, values) {
  const g = replay.geometry;
  const v = Object.fromEntries(replay.columns.map((c, i) => [c, values[i]]));
  const { X, Y } = p;
  const palmZ = v.palm_z;
  const th = Math.max(4 / PX_PER_M, g.palm_thickness_m);
  Object.entries({ x: X(-g.palm_radius_m), y: Y(palmZ + th / 2), width: 2 * g.palm_radius_m * PX_PER_M, height: th * PX_PER_M })
    .forEach(([k, val]) => p.palm.setAttribute(k, val));
  const line = (el, a, b) => { el.setAttribute("x1", X(a[0])); el.setAttribute("y1", Y(a[1])); el.setAttribute("x2", X(b[0])); el.setAttribute("y2", Y(b[1])); };
  const L = g.link_length_m;
  ["index", "middle", "thumb"].forEach((name, i) => {
    const q1 = v[`q1_${name}`], q2 = v[`q2_${name}`];
    const base = [g.finger_bases_m[i][0], palmZ + g.finger_bases_m[i][1]];
    const d1 = [-Math.sin(q1), -Math.cos(q1)], d2 = [-Math.sin(q1 + q2), -Math.cos(q1 + q2)];
    const knuckle = [base[0] + L * d1[0], base[1] + L * d1[1]];
    const tip = [knuckle[0] + L * d2[0], knuckle[1] + L * d2[1]];
    const padStart = [knuckle[0] + g.pad_start_m * d2[0], knuckle[1] + g.pad_start_m * d2[1]];
    const f = p.fingers[i];
    line(f.proximal, base, knuckle);
    line(f.distal, knuckle, tip);
    line(f.pad, padStart, tip);
    const inward = [g.closing_sign[i] * -Math.cos(q1 + q2), g.closing_sign[i] * Math.sin(q1 + q2)];
    const t1 = v[`pad_${name}_t1`], n = v[`pad_${name}_n`];
    const F = [t1 * d2[0] + n * inward[0], t1 * d2[1] + n * inward[1]];
    const mid = [(padStart[0] + tip[0]) / 2, (padStart[1] + tip[1]) / 2];
    const len = Math.hypot(F[0], F[1]) * ARROW_M_PER_N;
    const arrow = p.arrows[i];
    if (len * PX_PER_M < 1) { arrow.setAttribute("d", ""); return; }
    const clip = Math.min(1, 0.08 / len); // at most 8 cm long
    const end = [mid[0] + F[0] * ARROW_M_PER_N * clip, mid[1] + F[1] * ARROW_M_PER_N * clip];
    const [x0, y0, x1, y1] = [X(mid[0]), Y(mid[1]), X(end[0]), Y(end[1])];
    const a = Math.atan2(y1 - y0, x1 - x0), hd = 7;
    arrow.setAttribute("d", `M${x0},${y0}L${x1},${y1}M${x1 - hd * Math.cos(a - 0.4)},${y1 - hd * Math.sin(a - 0.4)}L${x1},${y1}L${x1 - hd * Math.cos(a + 0.4)},${y1 - hd * Math.sin(a + 0.4)}`);
  });
  // The ball turns about +y: its local x axis points along (cos θ, −sin θ) in (x, z).
  const r = g.ball_radius_m;
  p.ball.setAttribute("cx", X(v.ball_x));
  p.ball.setAttribute("cy", Y(v.ball_z));
  line(p.mark, [v.ball_x, v.ball_z], [v.ball_x + r * Math.cos(v.ball_theta), v.ball_z - r * Math.sin(v.ball_theta)]);
}

/** Dash patterns of a chart's second, third … series, so lines that coincide stay visible. */
const SERIES_DASHES = [null, "7 4", "2 3", "9 3 2 3"];

/** A line chart of one or more series of (episode, value) pairs ({points, colour, label}: a
 *  label draws a legend) with axes, the curriculum switch as a dashed line and an optional
 *  band (the desired lift ± 4 mm). */
function lineChart(series, { switches, total, unit, band }) {
  const W = 520, H = 260, L = 56, R = 14, T = 12, B = 40;
  const lines = series.map((sr) => ({ ...sr, pts: sr.points.filter(([, y]) => Number.isFinite(y)) }));
  const all = lines.flatMap((sr) => sr.pts);
  let lo = Math.min(...all.map((p) => p[1]), band ? band[0] : Infinity);
  let hi = Math.max(...all.map((p) => p[1]), band ? band[1] : -Infinity);
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) { lo = 0; hi = 1; }
  if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
  const pad = (hi - lo) * 0.06;
  lo -= pad; hi += pad;
  const x0 = 1, x1 = Math.max(total, 2);
  const X = (e) => L + ((e - x0) / (x1 - x0)) * (W - L - R);
  const Y = (v) => T + (1 - (v - lo) / (hi - lo)) * (H - T - B);
  const svg = s("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": unit });
  const grid = s("g", { class: "grid" });
  const axis = s("g", { class: "axis" });
  const yTicks = ticks(lo, hi, 5);
  for (const v of yTicks) {
    grid.append(s("line", { x1: L, x2: W - R, y1: Y(v), y2: Y(v) }));
    axis.append(s("text", { x: L - 6, y: Y(v) + 4, "text-anchor": "end" }, tickText(v, yTicks[1] - yTicks[0])));
  }
  for (const e of ticks(x0, x1, 6)) {
    axis.append(s("text", { x: X(e), y: H - B + 16, "text-anchor": "middle" }, tickText(e)));
  }
  axis.append(s("line", { x1: L, x2: W - R, y1: H - B, y2: H - B }), s("line", { x1: L, x2: L, y1: T, y2: H - B }));
  axis.append(s("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle" }, "episode"));
  axis.append(s("text", { x: 12, y: (T + H - B) / 2, "text-anchor": "middle", transform: `rotate(-90 12 ${(T + H - B) / 2})` }, unit));
  svg.append(grid);
  if (band) {
    svg.append(s("rect", { class: "band", x: L, width: W - L - R, y: Y(band[1]), height: Math.max(0, Y(band[0]) - Y(band[1])),
      fill: vocab.band_colour, "fill-opacity": 0.18, stroke: vocab.band_colour }),
      s("text", { x: W - R - 4, y: Y(band[0]) - 4, "text-anchor": "end", fill: "#2e7d4f" }, "desired lift ± 4 mm"));
  }
  for (const sw of switches) {
    const x = X(sw + 0.5);
    svg.append(s("line", { class: "switch", x1: x, x2: x, y1: T, y2: H - B, stroke: "#555", "stroke-dasharray": "5 4" }),
      s("text", { x: x + 4, y: T + 10, fill: "#555" }, "curriculum switch"));
  }
  svg.append(axis);
  lines.forEach(({ pts, colour, label }, k) => {
    const d = pts.map(([e, v], i) => `${i ? "L" : "M"}${X(e).toFixed(1)},${Y(v).toFixed(1)}`).join("");
    svg.append(s("path", { class: "curve-line", "data-series": label, d, fill: "none", stroke: colour, "stroke-width": 1.6,
      "stroke-dasharray": SERIES_DASHES[k % SERIES_DASHES.length] }));
    if (pts.length === 1) svg.append(s("circle", { cx: X(pts[0][0]), cy: Y(pts[0][1]), r: 3, fill: colour }));
  });
  const labelled = lines.filter((sr) => sr.label !== undefined);
  if (labelled.length) {
    const legend = s("g", { class: "legend" });
    labelled.forEach(({ colour, label }, k) => {
      const y = T + 26 + 14 * k;
      legend.append(s("line", { x1: L + 10, x2: L + 34, y1: y - 4, y2: y - 4, stroke: colour, "stroke-width": 2,
        "stroke-dasharray": SERIES_DASHES[lines.indexOf(labelled[k]) % SERIES_DASHES.length] }),
      s("text", { x: L + 40, y }, label || "(unnamed)"));
    });
    svg.append(legend);
  }
  return svg;
}

function ticks(lo, hi, n) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((st) => span / st <= n) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) out.push(Math.abs(v) < 1e-12 ? 0 : v);
  return out;
}

/** A tick's label, with as many decimals as the ticks' spacing `step` needs (when given), so
 *  close ticks (9.941, 9.943) do not read the same. */
function tickText(v, step) {
  if (Number.isFinite(step) && step > 0 && step < 1) return v.toFixed(Math.min(8, Math.ceil(-Math.log10(step) - 1e-9)));
  return Math.abs(v - Math.round(v)) < 1e-9 ? String(Math.round(v)) : String(Number(v.toPrecision(3)));
}

// ---------------------------------------------------------------------------------------------
// Router

// The route's generation: route() counts every navigation, and a view that awaited anything
// calls current(gen) before it draws or subscribes, so a stale view stops there.
let generation = 0;

class Superseded extends Error {
  constructor() { super("the user navigated away"); }
}

/** Throws Superseded unless generation `gen` is still the one shown. */
function current(gen) {
  if (gen !== generation) throw new Superseded();
}

/** For a promise nobody awaits: a view that stopped because the user moved on is no error. */
function ignoreSuperseded(err) {
  if (!(err instanceof Superseded)) throw err;
}

async function route() {
  const gen = ++generation;
  for (const fn of cleanups) fn();
  cleanups = [];
  const hash = location.hash || "#/sweeps";
  const [, page, id] = hash.match(/^#\/([a-z]+)(?:\/(\d+))?/) || [];
  for (const a of document.querySelectorAll("[data-nav]")) a.classList.toggle("active", a.dataset.nav === page);
  try {
    if (!vocab) {
      const loaded = await api("/api/vocabulary");
      vocab = vocab || loaded;
      current(gen);
    }
    if (page === "new") viewNew(gen);
    else if (page === "sweep" && id) await viewSweep(id, gen);
    else if (page === "trial" && id) await viewTrial(id, gen);
    else if (page === "workers") await viewWorkers(gen);
    else await viewSweeps(gen);
  } catch (err) {
    if (err instanceof Superseded || gen !== generation) return;
    app.replaceChildren(h("h1", {}, "Something went wrong"),
      h("div", { class: "error-box" }, err.status === 404 ? "Not found." : `The coordinator answered: ${err.message}`),
      h("p", {}, h("a", { href: "#/sweeps" }, "Back to the sweeps")));
  }
}

window.addEventListener("hashchange", route);
connectEvents();
route();
