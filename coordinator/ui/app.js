// relief farm dashboard: the coordinator's JSON API (docs/http-api.md) polled
// once a second, with the client token from sessionStorage sent as an
// Authorization: Bearer header. No token in URLs or cookies; no inline
// script or style (the Content-Security-Policy forbids them). The page also
// writes what it shows into <body data-*> attributes, which the browser test
// (tests/e2e/dashboard_e2e.py) reads.
"use strict";

const TOKEN_KEY = "relief.client_token";
const POLL_MS = 1000;

const $ = (id) => document.getElementById(id);
let token = sessionStorage.getItem(TOKEN_KEY);
let timer = null;
let polling = false;
// The job page's preview: the object URL shown and what it was fetched at.
let preview = { key: "", url: "" };
// The job page's tile list, fetched again every max(1 s, 10 x its last
// fetch time): a job of 10^5 tiles must not keep the coordinator busy.
let tileCache = { key: "", at: 0, every: POLL_MS, tiles: [] };
// Worker ids to their names, for the tile map's titles (refreshed with the tiles).
let workerNames = {};

class Unauthorized extends Error {}

async function api(method, path) {
  const post = method === "POST";
  const r = await fetch(path, {
    method,
    headers: post ? { Authorization: "Bearer " + token, "Content-Type": "application/json" }
      : { Authorization: "Bearer " + token },
    body: post ? "{}" : undefined,
    cache: "no-store",
    credentials: "omit",
    referrerPolicy: "no-referrer",
  });
  if (r.status === 401) throw new Unauthorized("the coordinator refused the token");
  return r;
}

async function apiJson(method, path) {
  const r = await api(method, path);
  const body = await r.json().catch(() => ({}));
  if (!r.ok) {
    const e = body.error || {};
    throw new Error((e.code || r.status) + ": " + (e.message || r.statusText));
  }
  return body;
}

// ---------------------------------------------------------------- helpers

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v;
    else if (k === "data") Object.assign(e.dataset, v);
    else if (k === "title") e.title = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function duration(s) {
  if (s === undefined || s === null || s < 0) return "-";
  if (s < 60) return s.toFixed(s < 10 ? 1 : 0) + " s";
  if (s < 3600) return Math.floor(s / 60) + " min " + Math.round(s % 60) + " s";
  return Math.floor(s / 3600) + " h " + Math.round((s % 3600) / 60) + " min";
}

function stateBadge(state) {
  return el("span", { class: "state " + state }, state);
}

function progressBar(p) {
  const bar = el("span", { class: "bar" }, el("div"));
  bar.firstChild.style.width = Math.round(p * 100) + "%";  // CSSOM: allowed by the CSP
  return el("span", {}, bar, (p * 100).toFixed(0) + "%");
}

function setView(view) {
  document.body.dataset.view = view;
  for (const id of ["login", "jobs", "job", "workers"]) $(id).hidden = id !== view;
  $("nav").hidden = view === "login";
  $("nav-jobs").classList.toggle("current", view === "jobs" || view === "job");
  $("nav-workers").classList.toggle("current", view === "workers");
}

function showLogin(message) {
  stopPolling();
  setView("login");
  $("login-error").hidden = !message;
  $("login-error").textContent = message || "";
  document.body.dataset.loginError = message ? "refused" : "";
}

// ---------------------------------------------------------------- views

async function renderJobs() {
  const { jobs } = await apiJson("GET", "/v1/jobs");
  const tbody = $("jobs-table").tBodies[0];
  tbody.replaceChildren();
  const now = Date.now();
  for (const j of jobs.slice().reverse()) {
    const tr = el("tr", { class: "clickable", data: { job: j.id, state: j.state } },
      el("td", {}, el("a", { href: "#/job/" + j.id }, j.name || j.id)),
      el("td", {}, stateBadge(j.state)),
      el("td", {}, progressBar(j.progress || 0), " ", j.tiles_done + "/" + j.tiles_total),
      el("td", {}, duration(j.eta_s)),
      el("td", {}, j.priority),
      el("td", {}, j.frame_step > 0 ? j.frame_start + "-" + j.frame_end +
        (j.frame_step > 1 ? " step " + j.frame_step : "") : "-"),
      el("td", {}, j.owner || "-"),
      el("td", {}, duration((now - j.created_unix_ms) / 1000)));
    tr.addEventListener("click", (ev) => {
      if (ev.target.tagName !== "A") location.hash = "#/job/" + j.id;
    });
    tbody.append(tr);
  }
  $("jobs-empty").hidden = jobs.length > 0;
  document.body.dataset.jobs = jobs.length;
  document.body.dataset.jobStates = jobs.map((j) => j.id + ":" + j.state).join(" ");
}

function frameOf(job) {
  if (!(job.frame_step > 0)) return null;
  const sel = $("frame");
  const want = sel.value === "" ? job.frame_start : Number(sel.value);
  if (sel.dataset.job !== job.id) {
    sel.dataset.job = job.id;
    sel.replaceChildren();
    for (let f = job.frame_start; f <= job.frame_end; f += job.frame_step)
      sel.append(el("option", { value: f }, f));
    sel.value = String(job.frame_start);
    return job.frame_start;
  }
  return want;
}

async function renderPreview(job, frame, framesDone) {
  // Fetched again only when the tiles done (of the frame shown) change.
  const key = job.id + "/" + frame + "/" + framesDone + "/" + job.state;
  if (key === preview.key) return;
  const path = frame === null ? "/v1/jobs/" + job.id + "/image.png"
    : "/v1/jobs/" + job.id + "/frames/" + frame + "/image.png";
  const r = await api("GET", path);
  if (!r.ok) return;  // 503 busy: the next poll tries again
  const blob = await r.blob();
  const url = URL.createObjectURL(blob);
  const img = $("preview");
  img.src = url;
  if (preview.url) URL.revokeObjectURL(preview.url);
  preview = { key, url };
  $("preview-caption").textContent = (frame === null ? "image.png" : "frame " + frame) +
    ": " + framesDone + " tiles" + (r.headers.get("X-Relief-Complete") === "true" ? " (complete)" : "");
  document.body.dataset.previewTiles = framesDone;
  document.body.dataset.previewBytes = blob.size;
  document.body.dataset.previewLoads = Number(document.body.dataset.previewLoads || 0) + 1;
}

function renderTileMap(job, tiles, frame) {
  const map = $("tilemap");
  const scale = 384 / job.width;
  map.style.height = Math.round(job.height * scale) + "px";
  map.replaceChildren();
  for (const t of tiles) {
    let title = "tile " + t.index + (frame !== null ? " frame " + t.frame : "") + ": " + t.state;
    const who = (id) => (workerNames[id] ? workerNames[id] + " (" + id + ")" : id);
    if (t.state === "leased" && t.leased_to) title += " on " + who(t.leased_to);
    if (t.state === "done") title += " by " + who(t.done_by) + (t.time_s !== undefined ?
      ", " + t.time_s.toFixed(3) + " s, " + (t.range_evals || 0) + " range evaluations" : "");
    if (t.last_error) title += "; last failure: " + t.last_error;
    const d = el("div", { class: "tile " + t.state, title, data: { tile: t.index } });
    d.style.left = t.x0 * scale + "px";
    d.style.top = t.y0 * scale + "px";
    d.style.width = (t.x1 - t.x0) * scale + "px";
    d.style.height = (t.y1 - t.y0) * scale + "px";
    map.append(d);
  }
}

function renderStats(job, tiles, frame) {
  const done = tiles.filter((t) => t.state === "done");
  const sum = (k) => done.reduce((a, t) => a + (t[k] || 0), 0);
  const times = done.filter((t) => t.time_s !== undefined).map((t) => t.time_s);
  const hits = sum("cache_hits"), misses = sum("cache_misses");
  const rows = [
    ["State", job.state + (job.error ? ": " + job.error : "")],
    ["Tiles", job.tiles_done + " done, " + job.tiles_running + " running, " + job.tiles_queued +
      " queued, " + job.tiles_failed + " failed, of " + job.tiles_total],
    ["Frames", job.frame_step > 0 ? job.frames + " (" + job.frame_start + " to " + job.frame_end +
      ", step " + job.frame_step + ")" : "1"],
    ["Image", job.width + " x " + job.height],
    ["Workers on it", job.workers],
    ["ETA", duration(job.eta_s)],
    ["Range evaluations" + (frame === null ? "" : " (frame " + frame + ")"),
      sum("range_evals").toLocaleString("en")],
    ["Box cache hits / misses", hits.toLocaleString("en") + " / " + misses.toLocaleString("en") +
      (hits + misses > 0 ? " (" + (100 * hits / (hits + misses)).toFixed(1) + "% hits)" : "")],
    ["Tile render time (mean / max)", times.length ? (times.reduce((a, b) => a + b, 0) /
      times.length).toFixed(3) + " s / " + Math.max(...times).toFixed(3) + " s" : "-"],
    ["Spec shipped to each worker", job.spec_bytes + " bytes"],
    ["Submitted by", job.owner || "-"],
  ];
  $("stats").tBodies[0].replaceChildren(...rows.map(([k, v]) =>
    el("tr", {}, el("th", {}, k), el("td", {}, v))));
  const failed = tiles.filter((t) => t.last_error);
  $("failures-title").hidden = failed.length === 0;
  $("failures").replaceChildren(...failed.map((t) => el("li", {},
    "tile " + t.index + (job.frame_step > 0 ? " (frame " + t.frame + ")" : "") + ", " + t.state +
    ", " + t.failures + " failures: " + t.last_error)));
}

async function jobTiles(job, frame) {
  const key = job.id + "/" + frame;
  const now = performance.now();
  if (key === tileCache.key && now - tileCache.at < tileCache.every) return tileCache.tiles;
  const { tiles } = await apiJson("GET", "/v1/jobs/" + encodeURIComponent(job.id) + "/tiles" +
    (frame === null ? "" : "?frame=" + frame));
  const took = performance.now() - now;
  tileCache = { key, at: performance.now(), every: Math.max(POLL_MS, 10 * took), tiles };
  try {
    const { workers } = await apiJson("GET", "/v1/workers");
    workerNames = Object.fromEntries(workers.map((w) => [w.id, w.name]));
  } catch (e) {
    if (e instanceof Unauthorized) throw e;
  }
  return tiles;
}

async function renderJob(id) {
  const job = await apiJson("GET", "/v1/jobs/" + encodeURIComponent(id));
  $("job-title").textContent = "Job " + (job.name ? job.name + " (" + job.id + ")" : job.id);
  $("job-summary").replaceChildren(stateBadge(job.state), " ", progressBar(job.progress || 0),
    " ETA " + duration(job.eta_s));
  const active = job.state === "queued" || job.state === "running";
  $("cancel").hidden = !active;
  $("cancel").dataset.job = job.id;
  $("retry").hidden = !(job.state === "failed" || job.state === "cancelled");
  $("retry").dataset.job = job.id;
  $("frame-label").hidden = !(job.frame_step > 0);
  const frame = frameOf(job);
  const tiles = await jobTiles(job, frame);
  const frameDone = tiles.filter((t) => t.state === "done").length;
  renderTileMap(job, tiles, frame);
  renderStats(job, tiles, frame);
  document.body.dataset.jobId = job.id;
  document.body.dataset.jobState = job.state;
  document.body.dataset.tilesDone = job.tiles_done;
  document.body.dataset.tilesRunning = tiles.filter((t) => t.state === "leased").length;
  await renderPreview(job, frame, frameDone);
}

async function renderWorkers() {
  const { workers } = await apiJson("GET", "/v1/workers");
  const tbody = $("workers-table").tBodies[0];
  tbody.replaceChildren(...workers.map((w) => el("tr", { data: { worker: w.id, state: w.state } },
    el("td", { title: w.id + (w.build ? ", " + w.build : "") }, w.name),
    el("td", {}, stateBadge(w.state)),
    el("td", {}, w.current ? "job " + w.current.job + " tile " + w.current.tile : "-"),
    el("td", {}, w.tiles_done),
    el("td", {}, w.failures),
    el("td", {}, duration(w.last_seen_s_ago) + " ago"),
    el("td", {}, w.blocklisted_jobs > 0 ? "on " + w.blocklisted_jobs + " job(s)" : "no"),
    el("td", {}, w.threads))));
  $("workers-empty").hidden = workers.length > 0;
  document.body.dataset.workers = workers.length;
  document.body.dataset.workersRendering = workers.filter((w) => w.current).length;
}

// ---------------------------------------------------------------- routing

function route() {
  const h = location.hash || "#/jobs";
  let m;
  if ((m = h.match(/^#\/job\/([A-Za-z0-9_-]{1,64})$/))) return { view: "job", id: m[1] };
  if (h === "#/workers") return { view: "workers" };
  return { view: "jobs" };
}

async function refresh() {
  if (!token) return showLogin();
  if (polling) return;
  polling = true;
  const r = route();
  try {
    if (document.body.dataset.view !== r.view) setView(r.view);
    if (r.view === "jobs") await renderJobs();
    else if (r.view === "job") await renderJob(r.id);
    else await renderWorkers();
    $("status-line").textContent = "updated " + new Date().toLocaleTimeString("en-GB");
    document.body.dataset.polls = Number(document.body.dataset.polls || 0) + 1;
  } catch (e) {
    if (e instanceof Unauthorized) {
      sessionStorage.removeItem(TOKEN_KEY);
      token = null;
      showLogin("The coordinator refused that token.");
    } else {
      $("status-line").textContent = "error: " + e.message;
      document.body.dataset.lastError = e.message;
    }
  } finally {
    polling = false;
  }
}

function startPolling() {
  stopPolling();
  refresh();
  timer = setInterval(refresh, POLL_MS);
}

function stopPolling() {
  if (timer) clearInterval(timer);
  timer = null;
}

async function action(method, path, what) {
  $("action-result").textContent = what + "...";
  try {
    await apiJson(method, path);
    $("action-result").textContent = what + ": done";
    document.body.dataset.lastAction = what + ":ok";
  } catch (e) {
    if (e instanceof Unauthorized) return showLogin("The coordinator refused that token.");
    $("action-result").textContent = what + ": " + e.message;
    document.body.dataset.lastAction = what + ":" + e.message;
  }
  preview.key = "";
  tileCache.key = "";
  refresh();
}

document.addEventListener("DOMContentLoaded", () => {
  $("login-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    token = $("token").value.trim();
    $("token").value = "";
    try {
      await apiJson("GET", "/v1/jobs");  // the token is checked before it is kept
    } catch (e) {
      token = null;
      return showLogin(e instanceof Unauthorized ? "The coordinator refused that token."
        : "error: " + e.message);
    }
    sessionStorage.setItem(TOKEN_KEY, token);
    document.body.dataset.loginError = "";
    startPolling();
  });
  $("logout").addEventListener("click", () => {
    sessionStorage.removeItem(TOKEN_KEY);
    token = null;
    showLogin();
  });
  $("cancel").addEventListener("click", () => {
    const id = $("cancel").dataset.job;
    if (id) action("DELETE", "/v1/jobs/" + encodeURIComponent(id), "cancel");
  });
  $("retry").addEventListener("click", () => {
    const id = $("retry").dataset.job;
    if (id) action("POST", "/v1/jobs/" + encodeURIComponent(id) + "/retry", "retry");
  });
  $("frame").addEventListener("change", () => { preview.key = ""; tileCache.key = ""; refresh(); });
  window.addEventListener("hashchange", () => { preview.key = ""; refresh(); });
  if (token) startPolling();
  else showLogin();
});
