// gridmap explorer: the page of `gridmap serve`. Every number shown comes from the server's
// JSON endpoints (the reports of `gridmap ... --json`); this script only draws them.
"use strict";

const MAX_MODE = 20;
const COLOURS = {
  interior: "rgb(46,160,67)", outside: "rgb(214,39,40)", degenerate: "rgb(40,70,160)",
};
const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------------------------------
// State, and the URL that holds it.

const state = {
  modes: [1, 2, 3, 4, 5],
  modeText: "1-5",
  hull: "strict",
  spacing: "5um",
  radii: "1um,2um",
  contrast: "",
  field: null,
  fieldUnits: "",
  at: null,        // [x1_um, x2_um] of the inspected cell
  hullModes: "",   // compare N, as `gridmap hull --modes`
  from: null, to: null,
};

// What the page has drawn, for tests and for a notebook poking at it.
const view = { cells: null, summary: null, hull: null, steer: null, modes: null, sweep: null,
  mapSeq: 0, mapDone: 0, busy: 0, pending: false, mapMs: null };

/// "1-3,5" for [1,2,3,5].
function describe(modes) {
  const out = [];
  for (let i = 0; i < modes.length;) {
    let j = i;
    while (j + 1 < modes.length && modes[j + 1] === modes[j] + 1) j++;
    out.push(j > i ? `${modes[i]}-${modes[j]}` : `${modes[i]}`);
    i = j + 1;
  }
  return out.join(",");
}

/// The modes of "1,3,5-9", or null where the text is not such a list (the server then says why).
function parseModes(text) {
  const set = new Set();
  for (const part of text.split(",")) {
    const m = part.trim().match(/^(\d+)(?:\s*-\s*(\d+))?$/);
    if (!m) return null;
    const a = Number(m[1]), b = m[2] === undefined ? a : Number(m[2]);
    if (a < 1 || b > MAX_MODE || a > b) return null;
    for (let u = a; u <= b; u++) set.add(u);
  }
  return set.size ? [...set].sort((x, y) => x - y) : null;
}

/// Modes 1..N exactly: N, else null.
function prefixN(modes) {
  return modes.every((u, i) => u === i + 1) ? modes.length : null;
}

function writeUrl() {
  const q = new URLSearchParams();
  q.set("modes", state.modeText);
  q.set("hull", state.hull);
  q.set("spacing", state.spacing);
  q.set("radii", state.radii);
  if (state.contrast) q.set("contrast", state.contrast);
  if (state.field) q.set("field", state.field);
  if (state.fieldUnits) q.set("field-units", state.fieldUnits);
  if (state.at) q.set("at", state.at.join(","));
  if (state.hullModes) q.set("hull-modes", state.hullModes);
  if (state.from && state.to) { q.set("from", state.from.join(",")); q.set("to", state.to.join(",")); }
  history.replaceState(null, "", "?" + q.toString());
}

function readUrl() {
  const q = new URLSearchParams(location.search);
  const pair = (t) => {
    if (!t) return null;
    const v = t.split(",").map(Number);
    return v.length === 2 && v.every(Number.isFinite) ? v : null;
  };
  if (q.has("modes")) {
    state.modeText = q.get("modes");
    state.modes = parseModes(state.modeText) || state.modes;
  }
  for (const [key, name] of [["hull", "hull"], ["spacing", "spacing"], ["radii", "radii"],
    ["contrast", "contrast"], ["field-units", "fieldUnits"], ["hull-modes", "hullModes"]]) {
    if (q.has(key)) state[name] = q.get(key);
  }
  state.field = q.get("field");
  state.at = pair(q.get("at"));
  state.from = pair(q.get("from"));
  state.to = pair(q.get("to"));
}

function showState() {
  $("mode-set").value = state.modeText;
  const n = prefixN(state.modes);
  $("n").value = n === null ? "" : n;
  document.querySelectorAll("#mode-toggles button").forEach((b) => {
    b.classList.toggle("on", state.modes.includes(Number(b.dataset.mode)));
  });
  $("hull").value = state.hull;
  $("spacing").value = state.spacing;
  $("radii").value = state.radii;
  $("contrast").value = state.contrast;
  $("field-units").value = state.fieldUnits;
  $("hull-modes").value = state.hullModes;
}

// ---------------------------------------------------------------------------------------
// The API.

/// GET (or POST) an endpoint; its JSON, or an Error with the server's one line.
async function api(path, params, init) {
  const q = new URLSearchParams(params || {});
  const r = await fetch(q.toString() ? `${path}?${q}` : path, init);
  let body = null;
  try { body = await r.json(); } catch (_) { body = null; }
  if (!r.ok) {
    const why = body && body.error ? body.error
      : r.status === 413 ? "the file is larger than the server takes (gridmap serve --max-upload)"
        : `${r.status} ${r.statusText}`;
    throw new Error(why);
  }
  return body;
}

/// The parameters every map-like request shares.
function deviceParams() {
  const p = { radii: state.radii, spacing: state.spacing };
  if (state.contrast) p.contrast = state.contrast;
  if (state.field) p.field = state.field;
  if (state.field && state.fieldUnits) p["field-units"] = state.fieldUnits;
  return p;
}

function modeParams() {
  const n = prefixN(state.modes);
  return n !== null ? { modes: String(n) } : { "mode-set": state.modeText };
}

/// N for the commands that play modes 1..N (hull, steer): the set's N, or its largest mode.
function playedN() {
  return prefixN(state.modes) ?? state.modes[state.modes.length - 1];
}

function status(text) { $("status").textContent = text; }

function busy(delta) {
  view.busy += delta;
  document.body.dataset.busy = String(view.busy);
}

// ---------------------------------------------------------------------------------------
// The map.

const map = { canvas: null, left: 44, top: 10, size: 420, image: null };

function heightUm() { return view.cells ? view.cells.height_um : 800; }

function umToPx(x1, x2) {
  const h = heightUm();
  return [map.left + (x1 / h) * map.size, map.top + (1 - x2 / h) * map.size];
}

function pxToUm(px, py) {
  const h = heightUm();
  return [((px - map.left) / map.size) * h, (1 - (py - map.top) / map.size) * h];
}

/// Client coordinates of the point (x1, x2) um on the map (what a test clicks).
function umToClient(x1, x2) {
  const r = map.canvas.getBoundingClientRect();
  const [px, py] = umToPx(x1, x2);
  return { x: r.left + (px * r.width) / map.canvas.width, y: r.top + (py * r.height) / map.canvas.height };
}

function eventUm(ev) {
  const r = map.canvas.getBoundingClientRect();
  const px = ((ev.clientX - r.left) * map.canvas.width) / r.width;
  const py = ((ev.clientY - r.top) * map.canvas.height) / r.height;
  return pxToUm(px, py);
}

/// The grid point nearest (x1, x2) um: its indices k1, k2 in 1..points.
function nearestPoint(x1, x2) {
  const c = view.cells;
  const k = (x) => Math.min(c.points, Math.max(1, Math.round(x / c.spacing_um)));
  return [k(x1), k(x2)];
}

function um(v) { return `${Number(v.toFixed(6))}um`; }

function cellClass(k1, k2) {
  const c = view.cells;
  return c.classes[Number(c.codes[(k1 - 1) * c.points + (k2 - 1)])];
}

function colourOf(name) {
  if (name === "degenerate") return COLOURS.degenerate;
  const counts = name === "interior" || (name === "boundary" && state.hull === "closed");
  return counts ? COLOURS.interior : COLOURS.outside;
}

let mapTimer = null;
function refreshSoon(delay) {
  clearTimeout(mapTimer);
  view.pending = true;
  mapTimer = setTimeout(refresh, delay ?? 120);
}

/// Redraws everything that depends on the modes and the device.
function refresh() {
  view.pending = false;
  writeUrl();
  refreshMap();
  refreshModes();
  if (state.at) inspect(state.at);
}

async function refreshMap() {
  const seq = ++view.mapSeq;
  const params = { ...modeParams(), hull: state.hull, ...deviceParams() };
  busy(1);
  const t0 = performance.now();
  try {
    const cells = await api("/api/map/cells", params);
    if (seq !== view.mapSeq) return;
    view.cells = cells;
    view.summary = cells.summary;
    view.mapDone = seq;
    $("map-error").textContent = "";
    buildImage();
    drawMap();
    view.mapMs = performance.now() - t0;
    showSummary(cells.summary, view.mapMs);
  } catch (e) {
    if (seq !== view.mapSeq) return;
    $("map-error").textContent = e.message;
    $("percent").textContent = "–";
    view.mapDone = seq;
  } finally {
    busy(-1);
  }
}

function showSummary(s, ms) {
  const t = s; // the tally is flattened into the summary, as in `gridmap --json`
  $("percent").textContent = `${t.percent.toFixed(2)} %`;
  $("percent").dataset.value = String(t.percent);
  $("percent-hull").textContent = `locally controllable (${s.hull}), modes ${describe(s.modes)}` +
    ` · strict ${t.percent_strict.toFixed(2)} %, closed ${t.percent_closed.toFixed(2)} %`;
  const counts = $("counts");
  counts.textContent = "";
  for (const name of ["interior", "boundary", "outside", "degenerate"]) {
    const span = document.createElement("span");
    span.dataset.class = name;
    const sw = document.createElement("i");
    sw.className = "swatch";
    sw.style.background = colourOf(name);
    span.append(sw, `${name} ${t[name].toLocaleString("en")}`);
    counts.append(span);
  }
  const field = s.field ? ` on ${s.field.source}` : "";
  status(`${s.grid.join(" x ")} grid${field}, ${s.backend.kind}, ${s.elapsed_ms.toFixed(1)} ms on the server, ${ms.toFixed(0)} ms round trip`);
}

function buildImage() {
  const c = view.cells;
  const p = c.points;
  const off = document.createElement("canvas");
  off.width = p; off.height = p;
  const ctx = off.getContext("2d");
  const img = ctx.createImageData(p, p);
  const rgb = {};
  for (const name of c.classes) rgb[name] = colourOf(name).match(/\d+/g).map(Number);
  for (let i1 = 0; i1 < p; i1++) {
    for (let i2 = 0; i2 < p; i2++) {
      const col = rgb[c.classes[Number(c.codes[i1 * p + i2])]];
      const o = ((p - 1 - i2) * p + i1) * 4;
      img.data[o] = col[0]; img.data[o + 1] = col[1]; img.data[o + 2] = col[2]; img.data[o + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  map.image = off;
}

/// The map, its axes, the invariant lines, the inspected cell and the steering path.
function drawMap(progress) {
  const ctx = map.canvas.getContext("2d");
  const h = heightUm();
  ctx.clearRect(0, 0, map.canvas.width, map.canvas.height);
  if (map.image && view.cells) {
    const s = view.cells.spacing_um;
    const [x0, y0] = umToPx(s / 2, h - s / 2);
    const [x1, y1] = umToPx(h - s / 2, s / 2);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(map.image, x0, y0, x1 - x0, y1 - y0);
  }
  ctx.strokeStyle = "#333";
  ctx.strokeRect(map.left, map.top, map.size, map.size);
  ctx.fillStyle = "#333";
  ctx.font = "11px system-ui, sans-serif";
  for (let k = 0; k <= 4; k++) {
    const v = (h * k) / 4;
    const [px] = umToPx(v, 0);
    const [, py] = umToPx(0, v);
    ctx.textAlign = "center";
    ctx.fillText(`${v.toFixed(0)}`, px, map.top + map.size + 13);
    ctx.textAlign = "right";
    ctx.fillText(`${v.toFixed(0)}`, map.left - 4, py + 4);
  }
  ctx.textAlign = "center";
  ctx.fillText("x1 (µm)", map.left + map.size / 2, map.top + map.size + 26);
  // x = 1/2 on either axis: a node of every mode 1..N, which no trajectory crosses.
  ctx.save();
  ctx.setLineDash([5, 4]);
  ctx.strokeStyle = "rgba(255,255,255,0.9)";
  ctx.lineWidth = 1.5;
  const [mx, my] = umToPx(h / 2, h / 2);
  ctx.beginPath();
  ctx.moveTo(mx, map.top); ctx.lineTo(mx, map.top + map.size);
  ctx.moveTo(map.left, my); ctx.lineTo(map.left + map.size, my);
  ctx.stroke();
  ctx.restore();
  if (state.at) {
    const [px, py] = umToPx(state.at[0], state.at[1]);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
    ctx.strokeRect(px - 5, py - 5, 10, 10);
  }
  drawSteer(ctx, progress);
  if (drag.active && drag.from && drag.now) {
    const [ax, ay] = umToPx(...drag.from);
    const [bx, by] = umToPx(...drag.now);
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.setLineDash([3, 3]);
    ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    ctx.setLineDash([]);
  }
}

function marker(ctx, x, y, fill, label) {
  ctx.fillStyle = fill; ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.arc(x, y, 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  ctx.fillStyle = "#000"; ctx.font = "bold 11px system-ui"; ctx.textAlign = "left";
  ctx.fillText(label, x + 8, y - 6);
}

function drawSteer(ctx, progress) {
  const r = view.steer;
  if (!state.from || !state.to) return;
  if (r && r.path && r.path.length) {
    const path = r.path;
    const tEnd = path[path.length - 1][0];
    const tShow = progress === undefined ? tEnd : progress * tEnd;
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2.5;
    ctx.beginPath();
    let last = null;
    for (const [t, x] of path) {
      if (t > tShow) break;
      const [px, py] = umToPx(x[0], x[1]);
      if (last) ctx.lineTo(px, py); else ctx.moveTo(px, py);
      last = [px, py];
    }
    ctx.stroke();
    if (last) {
      ctx.fillStyle = "#ffeb3b";
      ctx.beginPath(); ctx.arc(last[0], last[1], 4, 0, 2 * Math.PI); ctx.fill();
    }
  }
  const [sx, sy] = umToPx(...state.from);
  const [tx, ty] = umToPx(...state.to);
  marker(ctx, sx, sy, "#fff", "start");
  marker(ctx, tx, ty, "#ffeb3b", "target");
}

// ---------------------------------------------------------------------------------------
// Click: the hull at a cell. Drag: steer.

const drag = { down: null, from: null, now: null, active: false };

function snap(v) { return Math.round(v * 10) / 10; }

function inside(x) {
  const h = heightUm();
  return x[0] > 0 && x[0] < h && x[1] > 0 && x[1] < h;
}

function onDown(ev) {
  const x = eventUm(ev);
  if (!inside(x)) return;
  drag.down = [ev.clientX, ev.clientY];
  drag.from = x.map(snap);
  drag.now = drag.from;
  drag.active = false;
}

function onMove(ev) {
  const x = eventUm(ev);
  if (view.cells && inside(x)) {
    const [k1, k2] = nearestPoint(x[0], x[1]);
    const s = view.cells.spacing_um;
    $("hover").textContent = `(${(k1 * s).toFixed(1)}, ${(k2 * s).toFixed(1)}) µm: ${cellClass(k1, k2)}`;
  }
  if (!drag.down) return;
  if (Math.hypot(ev.clientX - drag.down[0], ev.clientY - drag.down[1]) > 5) drag.active = true;
  if (drag.active && inside(x)) { drag.now = x.map(snap); drawMap(); }
}

function onUp(ev) {
  if (!drag.down) return;
  const x = eventUm(ev);
  const wasDrag = drag.active;
  const from = drag.from;
  drag.down = null; drag.active = false;
  if (wasDrag && inside(x)) {
    steer(from, x.map(snap));
  } else if (!wasDrag && view.cells) {
    const [k1, k2] = nearestPoint(from[0], from[1]);
    const s = view.cells.spacing_um;
    inspect([Number((k1 * s).toFixed(6)), Number((k2 * s).toFixed(6))]);
  }
}

function hullCounts() {
  const text = state.hullModes.trim();
  return text || String(playedN());
}

async function inspect(at) {
  state.at = at;
  writeUrl();
  drawMap();
  const params = { at: `${um(at[0])},${um(at[1])}`, modes: hullCounts(), radii: state.radii };
  if (state.contrast) params.contrast = state.contrast;
  if (state.field) params.field = state.field;
  if (state.field && state.fieldUnits) params["field-units"] = state.fieldUnits;
  $("hull-at").textContent = `x = (${at[0]}, ${at[1]}) µm`;
  busy(1);
  try {
    const r = await api("/api/hull", params);
    view.hull = r;
    $("hull-error").textContent = "";
    showHull(r);
  } catch (e) {
    view.hull = null;
    $("hull-error").textContent = e.message;
    $("hull-verdicts").textContent = "";
    drawHull(null);
  } finally {
    busy(-1);
  }
}

function showHull(r) {
  const box = $("hull-verdicts");
  box.textContent = "";
  if (prefixN(state.modes) === null && !state.hullModes.trim()) {
    const note = document.createElement("div");
    note.className = "muted small";
    note.textContent = `the hull is of modes 1..N, as gridmap hull draws it: N = ${playedN()}, the set's largest mode`;
    box.append(note);
  }
  for (const p of r.panels) {
    const d = document.createElement("div");
    d.className = "verdict";
    d.dataset.modes = String(p.modes);
    d.dataset.class = p.class;
    d.dataset.authority = String(p.authority_um_per_s);
    const b = document.createElement("b");
    b.textContent = `modes 1..${p.modes}: ${p.class}`;
    const margin = p.class === "interior"
      ? `margin: 0 lies ${p.authority_um_per_s.toFixed(4)} µm/s inside the hull's border`
      : "margin: 0 is not inside the hull";
    d.append(b, ` (${p.locally_controllable ? "locally controllable" : "not locally controllable"}); ${margin}; ` +
      `authority ${p.authority_um_per_s.toFixed(4)} µm/s`);
    box.append(d);
  }
  drawHull(r);
}

/// The mode vectors as arrows from the origin, their convex hull, the origin (the paper's
/// fig:example_cvxhull), the last panel largest.
function drawHull(r) {
  const cv = $("hull-canvas");
  const ctx = cv.getContext("2d");
  ctx.clearRect(0, 0, cv.width, cv.height);
  if (!r || !r.panels.length) return;
  const panel = r.panels[r.panels.length - 1];
  const others = r.panels.slice(0, -1);
  const all = r.panels.flatMap((p) => p.vectors_um_per_s);
  const m = Math.max(1e-12, ...all.map(([a, b]) => Math.max(Math.abs(a), Math.abs(b)))) * 1.15;
  const c = cv.width / 2, s = (cv.width / 2 - 14) / m;
  const at = ([a, b]) => [c + a * s, c - b * s];
  ctx.strokeStyle = "#ccc"; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(0, c); ctx.lineTo(cv.width, c); ctx.moveTo(c, 0); ctx.lineTo(c, cv.height); ctx.stroke();
  const hullOf = (pts) => {
    const p = pts.map((v) => v.slice()).sort((a, b) => a[0] - b[0] || a[1] - b[1]);
    const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    const lower = [], upper = [];
    for (const q of p) { while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop(); lower.push(q); }
    for (const q of p.reverse()) { while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop(); upper.push(q); }
    return lower.slice(0, -1).concat(upper.slice(0, -1));
  };
  const polygon = (pts, fill, stroke, dash) => {
    const h = hullOf(pts);
    if (h.length < 2) return;
    ctx.save();
    ctx.setLineDash(dash || []);
    ctx.beginPath();
    h.forEach((q, i) => { const [x, y] = at(q); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.closePath();
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    ctx.strokeStyle = stroke; ctx.lineWidth = 1.5; ctx.stroke();
    ctx.restore();
  };
  for (const o of others) polygon(o.vectors_um_per_s, null, "#999", [4, 3]);
  const good = panel.class === "interior";
  polygon(panel.vectors_um_per_s, good ? "rgba(46,160,67,0.2)" : "rgba(214,39,40,0.15)", good ? "#1c7a30" : "#b00020");
  panel.vectors_um_per_s.forEach((v, i) => {
    const [x, y] = at(v);
    const ang = Math.atan2(c - y, x - c);
    ctx.strokeStyle = "#2a3440"; ctx.fillStyle = "#2a3440"; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(c, c); ctx.lineTo(x, y); ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(x, y);
    ctx.lineTo(x - 8 * Math.cos(ang - 0.4), y + 8 * Math.sin(ang - 0.4));
    ctx.lineTo(x - 8 * Math.cos(ang + 0.4), y + 8 * Math.sin(ang + 0.4));
    ctx.closePath(); ctx.fill();
    ctx.font = "11px system-ui"; ctx.textAlign = "center";
    ctx.fillText(`f${i + 1}`, x + 12 * Math.cos(ang), y - 12 * Math.sin(ang) + 4);
  });
  ctx.fillStyle = "#000";
  ctx.beginPath(); ctx.arc(c, c, 3.5, 0, 2 * Math.PI); ctx.fill();
  ctx.font = "11px system-ui"; ctx.textAlign = "left";
  ctx.fillText("0", c + 5, c + 14);
  ctx.fillText(`modes 1..${panel.modes}, µm/s (scale ±${m.toPrecision(3)})`, 6, 14);
}

// ---------------------------------------------------------------------------------------
// Steering.

let animation = null;

async function steer(from, to) {
  state.from = from; state.to = to;
  writeUrl();
  view.steer = null;
  drawMap();
  $("steer-status").className = "muted";
  $("steer-status").textContent = "steering…";
  $("steer-why").textContent = "";
  const n = playedN();
  const params = { from: `${um(from[0])},${um(from[1])}`, to: `${um(to[0])},${um(to[1])}`, modes: String(n), ...deviceParams() };
  busy(1);
  try {
    const r = await api("/api/steer", params);
    view.steer = r;
    const st = $("steer-status");
    st.className = r.reached ? "reached" : "not-reached";
    st.dataset.reached = String(r.reached);
    st.textContent = r.reached
      ? `reached in ${r.time_s.toFixed(2)} s (${r.control_steps} control steps, path ${r.path_length_um.toFixed(1)} µm, modes 1..${n}, policy ${r.policy})`
      : `not reached: ${r.ending} after ${r.time_s.toFixed(2)} s (modes 1..${n})`;
    if (prefixN(state.modes) === null) st.textContent += ` — steering plays modes 1..N as gridmap steer does (N = ${n})`;
    const why = [];
    for (const u of r.unreachable) why.push(`unreachable: ${u}`);
    if (r.unreachable.some((u) => u.includes(`${heightUm() / 2} um`))) {
      why.push(`x = 1/2 (H/2 = ${heightUm() / 2} µm) is a node of every mode 1..${n}: there every f_u(x) has a zero component, ` +
        "so no mix of modes moves a particle across it. The line is invariant: start and target must lie on the same side of it.");
    }
    $("steer-why").textContent = why.join("\n");
    showSchedule(r.schedule);
    animate();
  } catch (e) {
    $("steer-status").className = "error";
    $("steer-status").textContent = e.message;
  } finally {
    busy(-1);
  }
}

function showSchedule(schedule) {
  const body = document.querySelector("#schedule tbody");
  body.textContent = "";
  schedule.forEach(([mode, secs], i) => {
    const tr = document.createElement("tr");
    for (const v of [i + 1, mode, secs.toFixed(3)]) {
      const td = document.createElement("td"); td.textContent = String(v); tr.append(td);
    }
    body.append(tr);
  });
}

function animate() {
  cancelAnimationFrame(animation);
  const start = performance.now();
  const length = 1500;
  const frame = (now) => {
    const k = Math.min(1, (now - start) / length);
    drawMap(k);
    if (k < 1) animation = requestAnimationFrame(frame);
  };
  animation = requestAnimationFrame(frame);
}

// ---------------------------------------------------------------------------------------
// The percentage against N (gridmap modes).

let modesKey = null;
async function refreshModes() {
  const params = { to: String(state.field && view.fieldModes ? Math.min(MAX_MODE, view.fieldModes) : MAX_MODE),
    hull: state.hull, spacing: state.spacing };
  if (state.field) { params.field = state.field; if (state.fieldUnits) params["field-units"] = state.fieldUnits; }
  // The table does not depend on the mode set: a new set only moves the marker.
  const key = JSON.stringify(params);
  if (key === modesKey && view.modes) { drawModes(view.modes); return; }
  modesKey = key;
  try {
    const r = await api("/api/modes", params);
    view.modes = r;
    $("modes-error").textContent = "";
    drawModes(r);
  } catch (e) {
    modesKey = null;
    $("modes-error").textContent = e.message;
  }
}

function axes(ctx, box, xr, yr, xlabel, ylabel) {
  const [l, t, w, h] = box;
  ctx.strokeStyle = "#333"; ctx.lineWidth = 1; ctx.strokeRect(l, t, w, h);
  ctx.fillStyle = "#333"; ctx.font = "11px system-ui";
  const X = (v) => l + ((v - xr[0]) / (xr[1] - xr[0])) * w;
  const Y = (v) => t + h - ((v - yr[0]) / (yr[1] - yr[0])) * h;
  ctx.textAlign = "center";
  for (let v = xr[0]; v <= xr[1]; v += Math.max(1, Math.round((xr[1] - xr[0]) / 10))) ctx.fillText(String(v), X(v), t + h + 13);
  ctx.fillText(xlabel, l + w / 2, t + h + 26);
  ctx.textAlign = "right";
  for (let v = yr[0]; v <= yr[1]; v += 20) ctx.fillText(String(v), l - 4, Y(v) + 4);
  ctx.save(); ctx.translate(12, t + h / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center"; ctx.fillText(ylabel, 0, 0); ctx.restore();
  return [X, Y];
}

function drawModes(r) {
  const cv = $("modes-plot");
  const ctx = cv.getContext("2d");
  ctx.clearRect(0, 0, cv.width, cv.height);
  const rows = r.rows;
  if (!rows.length) return;
  const [X, Y] = axes(ctx, [44, 10, cv.width - 60, cv.height - 50], [rows[0].modes, rows[rows.length - 1].modes], [0, 100],
    "N (modes 1..N)", `% controllable (${r.hull})`);
  ctx.strokeStyle = "#2ea043"; ctx.lineWidth = 2;
  ctx.beginPath();
  rows.forEach((row, i) => { const x = X(row.modes), y = Y(row.percent); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
  ctx.stroke();
  const n = state.modes.length;
  const row = rows.find((q) => q.modes === n);
  for (const q of rows) {
    ctx.fillStyle = q === row ? "#b00020" : "#2ea043";
    ctx.beginPath(); ctx.arc(X(q.modes), Y(q.percent), q === row ? 5 : 2.5, 0, 2 * Math.PI); ctx.fill();
  }
  if (row) {
    ctx.fillStyle = "#b00020"; ctx.textAlign = "left"; ctx.font = "bold 11px system-ui";
    const label = prefixN(state.modes) === null ? `N = ${n} (modes 1..${n}; the map plays ${state.modeText})` : `N = ${n}: ${row.percent.toFixed(2)} %`;
    ctx.fillText(label, Math.min(X(row.modes) + 8, cv.width - 200), Y(row.percent) + 16);
  }
}

// ---------------------------------------------------------------------------------------
// Field files.

async function upload(file) {
  $("field-error").textContent = "";
  const params = { name: file.name };
  if (state.fieldUnits) params["field-units"] = state.fieldUnits;
  busy(1);
  try {
    const r = await api("/api/field", params, { method: "POST", body: await file.arrayBuffer() });
    useField(r);
    refresh();
  } catch (e) {
    $("field-error").textContent = e.message;
  } finally {
    busy(-1);
  }
}

function useField(r) {
  state.field = r.field;
  view.fieldModes = r.show.modes.length;
  $("field-name").textContent = `${r.name}: ${r.show.modes.length} modes (${r.show.quantity}), reference radius ${r.show.reference_radius_um} µm`;
  $("field-clear").hidden = false;
  drawField(r.show);
}

/// `gridmap field show`'s plot: each mode's velocity profile scaled to its peak.
function drawField(show) {
  const cv = $("field-plot");
  cv.hidden = false;
  const ctx = cv.getContext("2d");
  ctx.clearRect(0, 0, cv.width, cv.height);
  const xs = show.modes.flatMap((m) => m.x_um);
  const lo = Math.min(...xs), hi = Math.max(...xs);
  const l = 10, t = 16, w = cv.width - 20, h = cv.height - 36;
  ctx.strokeStyle = "#999"; ctx.strokeRect(l, t, w, h);
  ctx.beginPath(); ctx.moveTo(l, t + h / 2); ctx.lineTo(l + w, t + h / 2); ctx.stroke();
  show.modes.forEach((m, i) => {
    const peak = Math.max(1e-300, ...m.velocity_um_per_s.map(Math.abs));
    ctx.strokeStyle = `hsl(${(i * 67) % 360},70%,40%)`; ctx.lineWidth = 1.2;
    ctx.beginPath();
    m.x_um.forEach((x, k) => {
      const px = l + ((x - lo) / (hi - lo || 1)) * w, py = t + h / 2 - (m.velocity_um_per_s[k] / peak) * (h / 2);
      if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py);
    });
    ctx.stroke();
  });
  ctx.fillStyle = "#333"; ctx.font = "11px system-ui"; ctx.textAlign = "left";
  ctx.fillText("mode profiles, each scaled to its peak", l, 11);
  ctx.fillText(`${lo.toFixed(0)} µm`, l, t + h + 14);
  ctx.textAlign = "right"; ctx.fillText(`${hi.toFixed(0)} µm`, l + w, t + h + 14);
}

function clearField() {
  state.field = null;
  view.fieldModes = null;
  $("field-name").textContent = "ideal modes (sin 2πux)";
  $("field-clear").hidden = true;
  $("field-plot").hidden = true;
  refresh();
}

// ---------------------------------------------------------------------------------------
// The sweep (p > 2): a job with progress and cancel.

let sweepJob = null;

async function runSweep() {
  const params = { particles: $("sweep-p").value, modes: $("sweep-n").value, samples: $("sweep-samples").value, hull: state.hull };
  if (state.field) { params.field = state.field; if (state.fieldUnits) params["field-units"] = state.fieldUnits; }
  $("sweep-status").className = "muted";
  $("sweep-status").textContent = "starting…";
  try {
    const j = await api("/api/sweep", params, { method: "POST" });
    sweepJob = j.job;
    $("sweep-cancel").hidden = false;
    $("sweep-progress").hidden = false;
    $("sweep-progress").max = j.total;
    pollSweep(j.job);
  } catch (e) {
    $("sweep-status").className = "error";
    $("sweep-status").textContent = e.message;
  }
}

async function pollSweep(id) {
  try {
    const s = await api(`/api/jobs/${id}`);
    $("sweep-progress").value = s.done;
    $("sweep-status").textContent = `${s.state}: ${s.done.toLocaleString("en")} of ${s.total.toLocaleString("en")} samples`;
    if (s.state === "running") { setTimeout(() => pollSweep(id), 200); return; }
    $("sweep-cancel").hidden = true;
    if (s.state === "done") { view.sweep = s.result; drawSweep(s.result); }
    if (s.state === "failed") { $("sweep-status").className = "error"; $("sweep-status").textContent = s.error; }
  } catch (e) {
    $("sweep-status").className = "error";
    $("sweep-status").textContent = e.message;
  }
}

async function cancelSweep() {
  if (sweepJob !== null) await api(`/api/jobs/${sweepJob}`, null, { method: "DELETE" }).catch(() => {});
}

/// R against N, one line per p, with the 95 % Wilson intervals as bars.
function drawSweep(records) {
  const cv = $("sweep-plot");
  const ctx = cv.getContext("2d");
  ctx.clearRect(0, 0, cv.width, cv.height);
  if (!records.length) return;
  const ns = records.map((r) => r.modes);
  const [X, Y] = axes(ctx, [44, 10, cv.width - 60, cv.height - 50], [Math.min(...ns), Math.max(...ns)], [0, 100],
    "N (modes 1..N)", "R (% controllable)");
  const ps = [...new Set(records.map((r) => r.particles))];
  ps.forEach((p, i) => {
    const colour = `hsl(${(i * 57 + 200) % 360},65%,42%)`;
    const rows = records.filter((r) => r.particles === p);
    ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 1.5;
    ctx.beginPath();
    rows.forEach((r, k) => { const x = X(r.modes), y = Y(r.percent); if (k) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.stroke();
    ctx.lineWidth = 1;
    for (const r of rows) {
      ctx.beginPath(); ctx.moveTo(X(r.modes), Y(r.wilson_low)); ctx.lineTo(X(r.modes), Y(r.wilson_high)); ctx.stroke();
    }
    ctx.textAlign = "left"; ctx.font = "11px system-ui";
    ctx.fillText(`p = ${p}`, cv.width - 54, 22 + 13 * i);
  });
}

// ---------------------------------------------------------------------------------------
// Controls.

function setModes(modes) {
  state.modes = modes;
  state.modeText = describe(modes);
  showState();
  refreshSoon(0);
}

function setup() {
  map.canvas = $("map");
  const toggles = $("mode-toggles");
  for (let u = 1; u <= MAX_MODE; u++) {
    const b = document.createElement("button");
    b.type = "button"; b.textContent = String(u); b.dataset.mode = String(u);
    b.title = `mode ${u}`;
    b.addEventListener("click", () => {
      const set = new Set(state.modes);
      if (set.has(u)) set.delete(u); else set.add(u);
      if (set.size) setModes([...set].sort((a, c) => a - c));
    });
    toggles.append(b);
  }
  $("n").addEventListener("input", () => {
    const n = Number($("n").value);
    if (Number.isInteger(n) && n >= 1 && n <= MAX_MODE) setModes(Array.from({ length: n }, (_, i) => i + 1));
  });
  $("mode-set").addEventListener("input", () => {
    state.modeText = $("mode-set").value.trim();
    const parsed = parseModes(state.modeText);
    if (parsed) state.modes = parsed;
    const n = parsed ? prefixN(parsed) : null;
    $("n").value = n === null ? "" : n;
    document.querySelectorAll("#mode-toggles button").forEach((b) => b.classList.toggle("on", state.modes.includes(Number(b.dataset.mode))));
    refreshSoon();
  });
  for (const [id, name] of [["radii", "radii"], ["contrast", "contrast"], ["spacing", "spacing"], ["field-units", "fieldUnits"]]) {
    $(id).addEventListener("input", () => { state[name] = $(id).value.trim(); refreshSoon(250); });
  }
  $("hull").addEventListener("change", () => { state.hull = $("hull").value; refreshSoon(0); });
  $("hull-modes").addEventListener("input", () => { state.hullModes = $("hull-modes").value.trim(); writeUrl(); if (state.at) inspect(state.at); });
  map.canvas.addEventListener("mousedown", onDown);
  map.canvas.addEventListener("mousemove", onMove);
  window.addEventListener("mouseup", onUp);
  const drop = $("drop");
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault(); drop.classList.remove("over");
    if (e.dataTransfer.files.length) upload(e.dataTransfer.files[0]);
  });
  $("field-file").addEventListener("change", () => { const f = $("field-file").files[0]; if (f) upload(f); });
  $("field-clear").addEventListener("click", clearField);
  $("sweep-run").addEventListener("click", runSweep);
  $("sweep-cancel").addEventListener("click", cancelSweep);
}

async function start() {
  setup();
  readUrl();
  showState();
  if (state.field) {
    try { useField(await api(`/api/field/${state.field}`)); } catch (e) {
      $("field-error").textContent = `${e.message} (the page's URL named field ${state.field})`;
      state.field = null;
    }
  }
  refresh();
  if (state.from && state.to) steer(state.from, state.to);
}

window.gridmap = { state, view, umToClient, refresh };
start();
