// endoctl live monitor: reads /events (server-sent events, 20 Hz) and /geometry, draws on
// canvas, posts the operator's commands with the token from the page's address.
"use strict";

const WINDOW_S = 30;
const STATES = ["Idle", "Insertion", "CleaningShaping", "Reverse", "Disengage", "Troubleshooting", "Halted"];
const HUMAN = {
  Idle: "hands-on: the dentist guides the handpiece",
  Insertion: "pushing the file into the canal",
  CleaningShaping: "cleaning and shaping, file rotating",
  Reverse: "torque relief, reverse rotation",
  Disengage: "withdrawing the file",
  Troubleshooting: "waiting for the dentist",
  Halted: "halted: no motion, no rotation",
};
const token = new URLSearchParams(location.search).get("token");
const byId = (id) => document.getElementById(id);
const history = [];
let geometry = null;
let latest = null;

function fmt(v, digits) {
  return typeof v === "number" && isFinite(v) ? v.toFixed(digits) : "–";
}

function stateClass(s) {
  return s === "Halted" ? "halted" : s === "Troubleshooting" ? "trouble" : "";
}

function buildWorkflow() {
  const ol = byId("workflow");
  STATES.forEach((s, i) => {
    if (i > 0 && i < 5) {
      const a = document.createElement("li");
      a.className = "arrow";
      a.textContent = "→";
      ol.appendChild(a);
    }
    const li = document.createElement("li");
    li.dataset.state = s;
    li.textContent = s;
    ol.appendChild(li);
  });
}

function setConnection(live) {
  const c = byId("connection");
  c.textContent = live ? "live" : "lost";
  c.className = "pill " + (live ? "live" : "lost");
}

// Controls: read-only without the token; Stop is always enabled.
function setupControls() {
  const buttons = document.querySelectorAll("button[data-command]");
  if (!token) {
    byId("mode").textContent = "(view only: open the address with the token the host printed)";
  }
  buttons.forEach((b) => {
    if (!token && b.dataset.command !== "stop") b.disabled = true;
    b.addEventListener("click", () => send(b.dataset.command));
  });
}

function send(command) {
  const reply = byId("reply");
  const url = "/command/" + encodeURIComponent(command) + (token ? "?token=" + encodeURIComponent(token) : "");
  fetch(url, { method: "POST" })
    .then((r) => r.text().then((t) => { reply.textContent = (r.ok ? "sent: " : "refused: ") + t.trim(); }))
    .catch((e) => { reply.textContent = "not sent: " + e; });
}

function update(u) {
  (u.audit || []).forEach((line) => {
    const li = document.createElement("li");
    const b = document.createElement("b");
    b.textContent = fmt(line.t_s, 2) + " s";
    li.appendChild(b);
    li.appendChild(document.createTextNode(" " + line.text));
    const ol = byId("audit");
    ol.insertBefore(li, ol.firstChild);
    while (ol.childElementCount > 500) ol.removeChild(ol.lastChild);
  });
  const s = u.status;
  if (!s) return;
  if (latest && s.t_s < latest.t_s) history.length = 0;
  latest = s;
  history.push(s);
  while (history.length && history[0].t_s < s.t_s - WINDOW_S) history.shift();
  const st = byId("state");
  st.textContent = s.state;
  st.className = "state " + stateClass(s.state);
  byId("state-human").textContent = HUMAN[s.state] || "";
  document.querySelectorAll("#workflow li[data-state]").forEach((li) => {
    li.className = li.dataset.state === s.state ? "on " + stateClass(s.state) : "";
  });
  const f = byId("faults");
  f.textContent = s.faults;
  f.className = s.faults === "none" ? "" : "active";
  byId("t-s").textContent = fmt(s.t_s, 1);
  byId("depth-mm").textContent = fmt(s.depth_mm, 2);
  byId("r-fz").textContent = fmt(s.force_z_n, 2);
  byId("r-lat").textContent = fmt(s.lateral_force_n, 2);
  byId("r-tz").textContent = fmt(s.torque_z_mnm, 2);
  byId("r-rpm").textContent = fmt(s.rpm, 0);
  if (geometry && geometry.working_length_mm > 0) {
    const frac = Math.max(0, Math.min(1, (s.depth_mm || 0) / geometry.working_length_mm));
    const fill = byId("depth-fill");
    fill.style.width = (100 * frac).toFixed(1) + "%";
    fill.className = frac >= 0.999 ? "fill done" : "fill";
  }
  drawCanal();
  scheduleDraw();
}

// The numbers and the canal follow every update; the charts are redrawn at most every 100 ms.
const DRAW_EVERY_MS = 100;
let drawPending = false, lastDraw = 0;
function scheduleDraw() {
  if (drawPending) return;
  drawPending = true;
  const wait = Math.max(0, DRAW_EVERY_MS - (Date.now() - lastDraw));
  setTimeout(() => requestAnimationFrame(() => { drawPending = false; lastDraw = Date.now(); draw(); }), wait);
}

// A canvas sized to its box in device pixels; returns the context and the box in CSS pixels.
function surface(id) {
  const c = byId(id);
  const r = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * r) || c.height !== Math.round(h * r)) {
    c.width = Math.round(w * r);
    c.height = Math.round(h * r);
  }
  const g = c.getContext("2d");
  g.setTransform(r, 0, 0, r, 0, 0);
  g.clearRect(0, 0, w, h);
  return { g, w, h };
}

const COLORS = ["#0b6bcb", "#c62828", "#1a8f4c", "#8e44ad", "#c77700", "#00838f"];

// A time chart of the last WINDOW_S seconds: `series` are functions of a status, `lines` are
// fixed values drawn dashed; `fixed` = [lo, hi] pins the scale (values beyond are clipped).
function chart(id, series, lines, floor, fixed) {
  const { g, w, h } = surface(id);
  const L = 40, R = 8, T = 8, B = 18;
  const t1 = latest ? latest.t_s : 0, t0 = t1 - WINDOW_S;
  let lo = Infinity, hi = -Infinity;
  history.forEach((s) => series.forEach((f) => { const v = f.get(s); if (isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }));
  lines.forEach((l) => { lo = Math.min(lo, l.v); hi = Math.max(hi, l.v); });
  if (floor !== undefined) { lo = Math.min(lo, floor); hi = Math.max(hi, floor); }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
  const pad = 0.08 * (hi - lo); lo -= pad; hi += pad;
  if (fixed) { lo = fixed[0]; hi = fixed[1]; }
  const x = (t) => L + ((t - t0) / WINDOW_S) * (w - L - R);
  const y = (v) => T + ((hi - Math.max(lo, Math.min(hi, v))) / (hi - lo)) * (h - T - B);
  g.font = "11px system-ui, sans-serif";
  g.fillStyle = "#5f6b7a";
  g.strokeStyle = "#e3e8ee";
  g.lineWidth = 1;
  for (let k = 0; k <= 4; k++) {
    const v = lo + (k / 4) * (hi - lo);
    g.beginPath(); g.moveTo(L, y(v)); g.lineTo(w - R, y(v)); g.stroke();
    g.fillText(v.toFixed(Math.abs(hi - lo) < 5 ? 1 : 0), 2, y(v) + 4);
  }
  for (let s = 0; s <= WINDOW_S; s += 10) g.fillText("−" + (WINDOW_S - s) + " s", x(t0 + s) - 12, h - 4);
  lines.forEach((l) => {
    g.strokeStyle = l.color || "#c62828";
    g.setLineDash([5, 4]);
    g.beginPath(); g.moveTo(L, y(l.v)); g.lineTo(w - R, y(l.v)); g.stroke();
    g.setLineDash([]);
  });
  series.forEach((f, i) => {
    g.strokeStyle = f.color || COLORS[i % COLORS.length];
    g.lineWidth = f.width || 1.6;
    g.beginPath();
    let pen = false;
    history.forEach((s) => {
      const v = f.get(s);
      if (!isFinite(v)) { pen = false; return; }
      if (pen) g.lineTo(x(s.t_s), y(v)); else g.moveTo(x(s.t_s), y(v));
      pen = true;
    });
    g.stroke();
  });
}

// The canal in one projection: walls from the centreline and the diameter (lateral scale
// exaggerated), the working length, and the file down to its tip at the current depth.
function canal(id, lateral) {
  const { g, w, h } = surface(id);
  if (!geometry) return;
  const above = 3, below = 1;
  const span = geometry.length_mm + above + below;
  const k = (h - 24) / span;
  const ex = 4;
  const cx = w / 2;
  const y = (s) => 12 + (s + above) * k;
  const x = (off) => cx + off * k * ex;
  const samples = geometry.samples;
  const centre = (s) => {
    if (!lateral) return 0;
    let prev = samples[0];
    for (const p of samples) { if (p.s_mm >= s) { const d = p.s_mm - prev.s_mm; const a = d > 0 ? (s - prev.s_mm) / d : 0; return prev.x_mm + a * (p.x_mm - prev.x_mm); } prev = p; }
    return prev.x_mm;
  };
  g.fillStyle = "#f1e7d0";
  g.fillRect(0, y(0), w, h - y(0));
  g.beginPath();
  samples.forEach((p, i) => { const px = x((lateral ? p.x_mm : 0) - p.diameter_mm / 2); if (i) g.lineTo(px, y(p.s_mm)); else g.moveTo(px, y(p.s_mm)); });
  for (let i = samples.length - 1; i >= 0; i--) { const p = samples[i]; g.lineTo(x((lateral ? p.x_mm : 0) + p.diameter_mm / 2), y(p.s_mm)); }
  g.closePath();
  g.fillStyle = "#ffffff";
  g.fill();
  g.strokeStyle = "#8d7750";
  g.lineWidth = 1.2;
  g.stroke();
  g.strokeStyle = "#0b6bcb";
  g.setLineDash([5, 4]);
  g.beginPath(); g.moveTo(8, y(geometry.working_length_mm)); g.lineTo(w - 8, y(geometry.working_length_mm)); g.stroke();
  g.setLineDash([]);
  g.fillStyle = "#0b6bcb";
  g.font = "11px system-ui, sans-serif";
  g.fillText("WL " + geometry.working_length_mm.toFixed(1) + " mm", 8, y(geometry.working_length_mm) - 4);
  g.fillStyle = "#5f6b7a";
  g.fillText("orifice", 8, y(0) - 4);
  const depth = latest && isFinite(latest.depth_mm) ? Math.max(0, latest.depth_mm) : 0;
  g.strokeStyle = "#6b7785";
  g.lineWidth = 3;
  g.beginPath();
  g.moveTo(x(0), y(-above));
  for (let s = 0; s <= depth; s += 0.25) g.lineTo(x(centre(s)), y(s));
  g.lineTo(x(centre(depth)), y(depth));
  g.stroke();
  g.fillStyle = "#c62828";
  g.beginPath(); g.arc(x(centre(depth)), y(depth), 4.5, 0, 2 * Math.PI); g.fill();
}

function draw() {
  const v = (key) => (s) => (typeof s[key] === "number" ? s[key] : NaN);
  chart("c-fz", [{ get: v("force_z_n") }, { get: v("setpoint_z_n"), color: "#c77700" }], [], 0);
  chart("c-lat", [{ get: v("lateral_force_n") }], [{ v: 3.9 }], 0);
  chart("c-tz", [{ get: v("torque_z_mnm") }], [
    { v: 8, color: "#c77700" }, { v: -8, color: "#c77700" }, { v: 12 }, { v: -12 }]);
  chart("c-speed", [{ get: (s) => Math.abs(v("patient_speed_mm_s")(s)) }], [{ v: 2.5 }], 0);
  chart("c-align", [{ get: v("alignment_mm") }], [{ v: 1.5 }], 0);
  chart("c-strokes", [0, 1, 2, 3, 4, 5].map((i) => ({ get: (s) => (s.strokes_mm && typeof s.strokes_mm[i] === "number" ? s.strokes_mm[i] : NaN), width: 1.2 })),
    [{ v: 19 }, { v: -19 }], 0, [-25, 25]);
  chart("c-late", [{ get: v("lateness_us") }], [], 0);
}

function drawCanal() {
  canal("canal-xz", true);
  canal("canal-yz", false);
}

function connect() {
  const es = new EventSource("/events");
  es.onmessage = (e) => {
    setConnection(true);
    try { update(JSON.parse(e.data)); } catch (err) { byId("reply").textContent = "bad update: " + err; }
  };
  es.onerror = () => setConnection(false);
}

buildWorkflow();
setupControls();
fetch("/geometry").then((r) => r.json()).then((g) => {
  geometry = g;
  byId("working-length-mm").textContent = fmt(g.working_length_mm, 2);
  byId("canal-kind").textContent = "· " + g.kind + ", lateral scale ×4";
  drawCanal();
  draw();
}).catch(() => {});
window.addEventListener("resize", () => { drawCanal(); draw(); });
connect();
