// The clinician dashboard page: plain JS, one canvas. Telemetry arrives over the WebSocket as
// {"type":"msg","chair","topic","msg"}; actions go to /api/chairs/<id>/{goals,mode,stop} with the
// session's CSRF token, and the agent's reply (accepted, or why not) is shown to whoever asked.
"use strict";

const $ = (id) => document.getElementById(id);
const S = {
  me: null, ws: null, chairs: [], watched: null, data: null,
  view: { cx: 0, cy: 0, scale: 40, fitted: false }, placing: false, selected: null,
  dirty: true, stats: { frames: 0, drawMs: 0, msgs: 0 }, pointers: new Map(), gesture: null,
  goalSeq: 1, lastReply: null,
};
window.__dash = S;

function fresh() {
  return { map: null, mapImg: null, costImg: null, costGeom: null, state: null, footprints: null,
    goals: [], belief: null, cmdUser: null, cmdSafe: null, scan: null, events: [], path: null,
    cost: null, lastIntervention: null };
}

// ---------------------------------------------------------------- API
async function api(path, body) {
  const opts = { method: body === undefined ? "GET" : "POST", credentials: "same-origin", headers: {} };
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    if (S.me) opts.headers["X-CSRF-Token"] = S.me.csrf;
    opts.body = JSON.stringify(body);
  }
  let res, data;
  try { res = await fetch(path, opts); data = await res.json(); }
  catch (e) { return { status: 0, data: { ok: false, error: "the dashboard cannot be reached" } }; }
  return { status: res.status, data };
}

async function control(what, body, describe) {
  if (!S.watched) return;
  const r = await api(`/api/chairs/${encodeURIComponent(S.watched)}/${what}`, body);
  S.lastReply = r;
  if (r.data.ok) toast(describe + ": accepted", false);
  else toast(`${describe}: refused — ${r.data.error}`, true);
  if (r.data.ok && r.data.goals && S.data) setGoals(r.data.goals);
  return r;
}

let toastTimer = 0;
function toast(text, bad) {
  const t = $("toast");
  t.textContent = text; t.className = "toast" + (bad ? " bad" : ""); t.hidden = false;
  t.dataset.kind = bad ? "refused" : "accepted";
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { t.hidden = true; }, bad ? 9000 : 4000);
}

// ---------------------------------------------------------------- sign-in
async function boot() {
  const r = await api("/api/me");
  if (r.data.ok) { S.me = r.data; start(); } else showLogin();
}
function showLogin() { $("login").hidden = false; $("app").hidden = true; $("login-user").focus(); }
function signedOut(why) {
  S.me = null; S.ws = null; S.watched = null;
  showLogin(); $("login-error").textContent = why;
}
$("login-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  $("login-error").textContent = "";
  const r = await api("/api/login", { user: $("login-user").value, password: $("login-password").value });
  if (!r.data.ok) { $("login-error").textContent = r.data.error; return; }
  S.me = r.data; $("login-password").value = ""; start();
});
$("logout").addEventListener("click", async () => {
  await api("/api/logout", {});
  S.me = null; if (S.ws) { S.ws.onclose = null; S.ws.close(); } location.reload();
});

function start() {
  $("login").hidden = true; $("app").hidden = false;
  $("who-name").textContent = S.me.user; $("who-role").textContent = S.me.role;
  document.body.classList.toggle("viewer", S.me.role !== "clinician");
  $("mode-note").textContent = S.me.role === "clinician" ? "" : "You are signed in as a viewer: you can watch, not change.";
  resize(); connect(); requestAnimationFrame(frame);
}

// ---------------------------------------------------------------- WebSocket
let retry = 500;
function connect() {
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/ws`);
  S.ws = ws;
  ws.onopen = () => { retry = 500; if (S.watched) watch(S.watched, true); };
  ws.onmessage = (e) => { S.stats.msgs++; onMessage(JSON.parse(e.data)); };
  ws.onclose = async (e) => {
    // the session ended (signed out elsewhere, or idle too long): back to the sign-in form
    if (e.code === 4401) { signedOut(e.reason || "Your session ended: sign in again."); return; }
    const me = await api("/api/me");
    if (me.status === 401) { signedOut("Your session ended: sign in again."); return; }
    setTimeout(connect, retry); retry = Math.min(retry * 2, 5000);
  };
}
function watch(id, again) {
  if (S.watched !== id || !again) { S.watched = id; S.data = fresh(); S.view.fitted = false; S.selected = null; renderGoals(); $("events").textContent = ""; }
  if (S.ws && S.ws.readyState === 1) S.ws.send(JSON.stringify({ watch: id }));
  renderChairs(); S.dirty = true;
}

function onMessage(m) {
  if (m.type === "chairs") { S.chairs = m.chairs; renderChairs(); if (!S.watched && m.chairs.length) watch(m.chairs[0].id); return; }
  if (m.type !== "msg") return;
  if (m.chair !== S.watched) {
    const c = S.chairs.find((c) => c.id === m.chair);
    if (c && m.topic === "state") { c.mode = m.msg.mode; c.speed_mps = m.msg.velocity[0]; c.intervention = m.msg.intervention; }
    return;
  }
  const d = S.data, msg = m.msg;
  switch (m.topic) {
    case "state": d.state = msg; updateMode(); break;
    case "map": d.map = msg; d.mapImg = gridImage(msg, mapColour); break;
    case "costmap": d.costGeom = msg.geometry; d.cost = b64(msg.cells_base64); d.costImg = gridImage(msg, costColour, d.cost); break;
    case "footprints": d.footprints = msg; break;
    case "goals": setGoals(msg); break;
    case "belief": d.belief = msg; renderGoals(); break;
    case "cmd/user": d.cmdUser = msg; break;
    case "cmd/safe": d.cmdSafe = msg; renderCmds(); break;
    case "scan": d.scan = scanPoints(msg); break;
    case "events": addEvent(msg); break;
    case "path": d.path = msg; renderPathLegend(); break;
  }
  S.dirty = true;
}

// ---------------------------------------------------------------- grids
function b64(s) { const bin = atob(s); const a = new Uint8Array(bin.length); for (let i = 0; i < bin.length; i++) a[i] = bin.charCodeAt(i); return a; }
function mapColour(v) { return v === 255 ? [201, 206, 212, 255] : v >= 65 ? [45, 54, 64, 255] : [250, 251, 252, 255]; }
function costColour(v) {
  if (v === 0 || v === 255) return [0, 0, 0, 0];
  if (v >= 253) return [207, 34, 46, 110];
  return [31, 111, 235, Math.round(20 + 90 * v / 252)];
}
function gridImage(msg, colour, cells) {
  const g = msg.geometry, c = cells || b64(msg.cells_base64);
  const cv = document.createElement("canvas"); cv.width = g.width; cv.height = g.height;
  const ctx = cv.getContext("2d"), img = ctx.createImageData(g.width, g.height);
  for (let iy = 0; iy < g.height; iy++) for (let ix = 0; ix < g.width; ix++) {
    const col = colour(c[iy * g.width + ix]), o = ((g.height - 1 - iy) * g.width + ix) * 4;
    img.data[o] = col[0]; img.data[o + 1] = col[1]; img.data[o + 2] = col[2]; img.data[o + 3] = col[3];
  }
  ctx.putImageData(img, 0, 0);
  return cv;
}

function scanPoints(m) {
  const rng = b64(m.ranges_mm_base64), sp = m.sensor_pose, pts = [];
  for (let i = 0; i < m.beams; i++) {
    const mm = rng[2 * i] | (rng[2 * i + 1] << 8); if (!mm) continue;
    const a = sp[2] + m.angle_min_rad + i * m.angle_increment_rad, r = mm / 1000;
    pts.push(sp[0] + r * Math.cos(a), sp[1] + r * Math.sin(a));
  }
  return pts;
}

// ---------------------------------------------------------------- view
const canvas = $("map"), ctx = canvas.getContext("2d"), bg = { canvas: null, key: "" };
function resize() {
  const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(r.width * dpr)); canvas.height = Math.max(1, Math.round(r.height * dpr));
  S.dirty = true;
}
window.addEventListener("resize", resize);
const W2S = (x, y) => { const r = canvas.getBoundingClientRect(), v = S.view; return [r.width / 2 + (x - v.cx) * v.scale, r.height / 2 - (y - v.cy) * v.scale]; };
const S2W = (px, py) => { const r = canvas.getBoundingClientRect(), v = S.view; return [v.cx + (px - r.width / 2) / v.scale, v.cy - (py - r.height / 2) / v.scale]; };
S.worldToScreen = (x, y) => { const [px, py] = W2S(x, y), r = canvas.getBoundingClientRect(); return [px + r.left, py + r.top]; };
function fit() {
  const m = S.data && S.data.map; if (!m) return;
  const g = m.geometry, r = canvas.getBoundingClientRect(), w = g.width * g.resolution_m, h = g.height * g.resolution_m;
  S.view.cx = g.origin[0] + w / 2; S.view.cy = g.origin[1] + h / 2;
  S.view.scale = Math.max(2, Math.min((r.width - 40) / w, (r.height - 110) / h)); S.view.fitted = true; S.dirty = true;
}
function zoomAt(px, py, f) {
  const [wx, wy] = S2W(px, py); S.view.scale = Math.min(400, Math.max(2, S.view.scale * f));
  const [nx, ny] = S2W(px, py); S.view.cx += wx - nx; S.view.cy += wy - ny; S.dirty = true;
}
$("zoom-in").onclick = () => { const r = canvas.getBoundingClientRect(); zoomAt(r.width / 2, r.height / 2, 1.3); };
$("zoom-out").onclick = () => { const r = canvas.getBoundingClientRect(); zoomAt(r.width / 2, r.height / 2, 1 / 1.3); };
$("zoom-fit").onclick = fit;
canvas.addEventListener("wheel", (e) => { e.preventDefault(); const r = canvas.getBoundingClientRect(); zoomAt(e.clientX - r.left, e.clientY - r.top, Math.exp(-e.deltaY * 0.0015)); }, { passive: false });

// ---------------------------------------------------------------- drawing
function frame() {
  requestAnimationFrame(frame);
  if (!S.dirty && !S.continuous) return; // `continuous`: redraw every frame (measurements)
  const t0 = performance.now();
  draw();
  S.stats.drawMs = performance.now() - t0; S.stats.frames++; S.dirty = false;
}
function poly(pts, pose) {
  const c = Math.cos(pose[2]), s = Math.sin(pose[2]);
  ctx.beginPath();
  pts.forEach(([x, y], i) => { const [px, py] = W2S(pose[0] + c * x - s * y, pose[1] + s * x + c * y); i ? ctx.lineTo(px, py) : ctx.moveTo(px, py); });
  ctx.closePath();
}
function draw() {
  const dpr = window.devicePixelRatio || 1, r = canvas.getBoundingClientRect();
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0); ctx.clearRect(0, 0, r.width, r.height);
  const d = S.data; $("no-chair").hidden = !!(d && d.map);
  if (!d || !d.map) return;
  if (!S.view.fitted) fit();
  // map and costmap: scaled into a cached background only when the view or the grids change
  const key = `${S.view.cx},${S.view.cy},${S.view.scale},${canvas.width},${canvas.height}`;
  if (!bg.canvas || bg.key !== key || bg.map !== d.mapImg || bg.cost !== d.costImg) {
    bg.canvas = bg.canvas || document.createElement("canvas");
    bg.canvas.width = canvas.width; bg.canvas.height = canvas.height;
    const b = bg.canvas.getContext("2d"); b.setTransform(dpr, 0, 0, dpr, 0, 0); b.imageSmoothingEnabled = false;
    for (const [img, g] of [[d.mapImg, d.map.geometry], [d.costImg, d.costGeom]]) {
      if (!img || !g) continue;
      const [x0, y1] = W2S(g.origin[0], g.origin[1] + g.height * g.resolution_m);
      b.drawImage(img, x0, y1, g.width * g.resolution_m * S.view.scale, g.height * g.resolution_m * S.view.scale);
    }
    Object.assign(bg, { key, map: d.mapImg, cost: d.costImg });
  }
  ctx.setTransform(1, 0, 0, 1, 0, 0); ctx.drawImage(bg.canvas, 0, 0); ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const sc = S.view.scale;
  // the path the chair plans (`path`, as the agent published it): dashed while it is only the
  // prediction's, solid when autonomous driving follows it
  const pts = d.path ? d.path.points : [];
  S.drawnPath = d.path && { tick: d.path.tick, points: pts };
  if (pts.length > 1) {
    ctx.strokeStyle = "#8250df"; ctx.lineWidth = 3; ctx.setLineDash(d.path.kind === "followed" ? [] : [8, 6]); ctx.beginPath();
    pts.forEach(([x, y], i) => { const [px, py] = W2S(x, y); i ? ctx.lineTo(px, py) : ctx.moveTo(px, py); });
    ctx.stroke(); ctx.setLineDash([]);
  }
  // scan
  if (d.scan) {
    ctx.fillStyle = "#e5534b";
    for (let i = 0; i < d.scan.length; i += 2) { const [px, py] = W2S(d.scan[i], d.scan[i + 1]); ctx.fillRect(px - 1.5, py - 1.5, 3, 3); }
  }
  // goals
  const bel = {}; if (d.belief) for (const b of d.belief.goals) bel[b.id] = b;
  for (const g of d.goals) {
    const pose = (S.gesture && S.gesture.kind === "move" && S.gesture.id === g.id) ? S.gesture.pose : g.pose;
    const b = bel[g.id], ind = b && b.indeterminate, pred = d.belief && d.belief.predicted_goal === g.id;
    const [px, py] = W2S(pose[0], pose[1]), rad = Math.max(10, 0.3 * sc);
    ctx.fillStyle = ind ? "#8c959f" : pred ? "#bf8700" : "#1a7f37";
    ctx.globalAlpha = 0.22; ctx.beginPath(); ctx.arc(px, py, rad, 0, 7); ctx.fill(); ctx.globalAlpha = 1;
    ctx.lineWidth = g.id === S.selected ? 4 : 2.5; ctx.strokeStyle = ctx.fillStyle; ctx.setLineDash(ind ? [4, 4] : []);
    ctx.beginPath(); ctx.arc(px, py, rad, 0, 7); ctx.stroke(); ctx.setLineDash([]);
    ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(px + rad * 1.6 * Math.cos(pose[2]), py - rad * 1.6 * Math.sin(pose[2])); ctx.stroke();
    const p = b && b.probability != null ? Math.round(b.probability * 100) + "%" : ind ? "unreachable" : "";
    const label = `${g.id}${p ? "  " + p : ""}`;
    ctx.font = "600 14px system-ui, sans-serif"; const tw = ctx.measureText(label).width;
    const lx = px + rad + tw + 16 > r.width ? px - rad - tw - 14 : px + rad + 4;
    ctx.fillStyle = "#ffffffe0"; ctx.fillRect(lx, py - 11, tw + 10, 22);
    ctx.fillStyle = ind ? "#6e7781" : "#1d2733"; ctx.fillText(label, lx + 5, py + 5);
    if (ind) { ctx.fillStyle = "#57606a"; ctx.font = "700 16px system-ui"; ctx.fillText("?", px - 4, py + 6); }
  }
  // forward-simulated footprints, safe and collision poses
  const fp = d.footprints, st = d.state;
  if (fp && fp.footprint.length) {
    ctx.lineWidth = 1; ctx.strokeStyle = "#8a96a380";
    for (const p of fp.simulated) { poly(fp.footprint, p); ctx.stroke(); }
    if (fp.safe_pose) { poly(fp.footprint, fp.safe_pose); ctx.fillStyle = "#2da44e55"; ctx.fill(); ctx.strokeStyle = "#2da44e"; ctx.lineWidth = 2; ctx.stroke(); }
    if (fp.collision_pose) { poly(fp.footprint, fp.collision_pose); ctx.fillStyle = "#cf222e55"; ctx.fill(); ctx.strokeStyle = "#cf222e"; ctx.lineWidth = 2; ctx.stroke(); }
  }
  // the chair
  if (st) {
    const shape = fp && fp.footprint.length ? fp.footprint : [[0.6, 0.35], [-0.4, 0.35], [-0.4, -0.35], [0.6, -0.35]];
    poly(shape, st.pose); ctx.fillStyle = "#1f6feb"; ctx.fill(); ctx.strokeStyle = "#0b3d91"; ctx.lineWidth = 2; ctx.stroke();
    const [px, py] = W2S(st.pose[0], st.pose[1]), L = Math.max(14, 0.5 * sc);
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(px, py);
    ctx.lineTo(px + L * Math.cos(st.pose[2]), py - L * Math.sin(st.pose[2])); ctx.stroke();
  }
  // a goal being placed
  if (S.gesture && S.gesture.kind === "place") {
    const [x, y, th] = S.gesture.pose, [px, py] = W2S(x, y);
    ctx.strokeStyle = "#1f6feb"; ctx.lineWidth = 3; ctx.beginPath(); ctx.arc(px, py, 14, 0, 7); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(px + 40 * Math.cos(th), py - 40 * Math.sin(th)); ctx.stroke();
  }
  // scale bar
  const m1 = Math.pow(10, Math.floor(Math.log10(120 / sc))), bar = m1 * sc * (120 / sc / m1 >= 5 ? 5 : 120 / sc / m1 >= 2 ? 2 : 1);
  ctx.fillStyle = "#1d2733"; ctx.fillRect(16, 16, bar, 4); ctx.font = "13px system-ui";
  ctx.fillText(`${+(bar / sc).toFixed(2)} m`, 16, 36);
}

// ---------------------------------------------------------------- touch and mouse
function goalAt(px, py) {
  if (!S.data) return null;
  for (const g of S.data.goals) { const [gx, gy] = W2S(g.pose[0], g.pose[1]); if (Math.hypot(gx - px, gy - py) < Math.max(22, 0.3 * S.view.scale + 8)) return g; }
  return null;
}
canvas.addEventListener("pointerdown", (e) => {
  canvas.setPointerCapture(e.pointerId);
  const r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
  S.pointers.set(e.pointerId, [px, py]);
  if (S.pointers.size === 2) { const [a, b] = [...S.pointers.values()]; S.gesture = { kind: "pinch", d: Math.hypot(a[0] - b[0], a[1] - b[1]) }; return; }
  const [wx, wy] = S2W(px, py), g = goalAt(px, py);
  if (S.placing) S.gesture = { kind: "place", start: [px, py], pose: [wx, wy, 0] };
  else if (g) S.gesture = { kind: "move", id: g.id, start: [px, py], pose: [...g.pose], moved: false };
  else S.gesture = { kind: "pan", last: [px, py] };
  S.dirty = true;
});
canvas.addEventListener("pointermove", (e) => {
  if (!S.pointers.has(e.pointerId) || !S.gesture) return;
  const r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
  S.pointers.set(e.pointerId, [px, py]);
  const G = S.gesture;
  if (G.kind === "pinch" && S.pointers.size === 2) {
    const [a, b] = [...S.pointers.values()], d = Math.hypot(a[0] - b[0], a[1] - b[1]);
    zoomAt((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, d / G.d); G.d = d;
  } else if (G.kind === "pan") {
    S.view.cx -= (px - G.last[0]) / S.view.scale; S.view.cy += (py - G.last[1]) / S.view.scale; G.last = [px, py];
  } else if (G.kind === "place") {
    const dx = px - G.start[0], dy = py - G.start[1]; if (Math.hypot(dx, dy) > 8) G.pose[2] = Math.atan2(-dy, dx);
  } else if (G.kind === "move") {
    if (Math.hypot(px - G.start[0], py - G.start[1]) > 8) G.moved = true;
    if (G.moved) { const [wx, wy] = S2W(px, py); G.pose[0] = wx; G.pose[1] = wy; }
  }
  S.dirty = true;
});
async function pointerEnd(e) {
  if (!S.pointers.has(e.pointerId)) return;
  S.pointers.delete(e.pointerId);
  const G = S.gesture; S.gesture = S.pointers.size ? { kind: "pan", last: [...S.pointers.values()][0] } : null; S.dirty = true;
  if (!G || e.type === "pointercancel") return;
  if (G.kind === "place") {
    const id = ($("goal-name").value || "").trim() || `goal-${S.goalSeq}`;
    setPlacing(false);
    const pose = G.pose.map((v) => Math.round(v * 1000) / 1000);
    const r = await control("goals", { op: "add", id, pose }, `Goal ${id}`);
    if (r && r.data.ok) { S.goalSeq++; $("goal-name").value = ""; }
  } else if (G.kind === "move") {
    if (G.moved) await control("goals", { op: "move", id: G.id, pose: G.pose.map((v) => Math.round(v * 1000) / 1000) }, `Move ${G.id}`);
    else { S.selected = S.selected === G.id ? null : G.id; renderGoals(); }
  }
}
canvas.addEventListener("pointerup", pointerEnd);
canvas.addEventListener("pointercancel", pointerEnd);
function setPlacing(on) { S.placing = on; $("place").setAttribute("aria-pressed", String(on)); canvas.style.cursor = on ? "crosshair" : "grab"; }
$("place").onclick = () => setPlacing(!S.placing);

// ---------------------------------------------------------------- panels
$("stop").onclick = () => control("stop", {}, "Stop");
for (const b of document.querySelectorAll("#modes button")) {
  b.onclick = () => {
    const mode = b.dataset.mode, body = { mode };
    if (mode === "autonomous" && S.selected) body.goal = S.selected;
    control("mode", body, `Switch to ${mode}${body.goal ? " (to " + body.goal + ")" : ""}`);
  };
}
function updateMode() {
  const st = S.data.state, badge = $("mode-badge");
  if (badge.textContent !== st.mode) { badge.textContent = st.mode; badge.className = "badge " + st.mode; }
  for (const b of document.querySelectorAll("#modes button")) b.classList.toggle("on", b.dataset.mode === st.mode);
  const banner = $("banner");
  if (st.intervention !== "none") {
    const why = (S.data.lastIntervention && S.data.lastIntervention.message) || st.reason || "";
    const text = (st.intervention === "stop" ? "Braking: " : "Slowing down: ") + why;
    if (banner.textContent !== text) banner.textContent = text;
    banner.className = "banner " + st.intervention; banner.hidden = false;
  } else banner.hidden = true;
}
function renderChairs() {
  const nav = $("chair-list"); nav.textContent = "";
  for (const c of S.chairs) {
    const b = document.createElement("button"); b.className = "chip" + (c.id === S.watched ? " active" : "") + (c.intervention && c.intervention !== "none" ? " " + c.intervention : "");
    b.dataset.chair = c.id;
    const name = document.createElement("b"); const dot = document.createElement("i"); dot.className = "dot"; name.append(dot, c.id);
    const sub = document.createElement("span"); sub.textContent = `${c.mode || "…"} · ${c.speed_mps != null ? c.speed_mps.toFixed(2) : "0.00"} m/s`;
    b.append(name, sub); b.onclick = () => watch(c.id); nav.append(b);
  }
}
function setGoals(msg) { if (!S.data) return; if (S.data.goalsVersion != null && msg.version < S.data.goalsVersion) return; S.data.goalsVersion = msg.version; S.data.goals = msg.goals; renderGoals(); }
function renderPathLegend() {
  const p = S.data.path, el = $("path-legend");
  const text = !p || !p.goal ? "no path" : p.kind === "followed" ? `path it follows to ${p.goal}` : `path to the likeliest goal (${p.goal})`;
  if (el.textContent !== text) el.textContent = text;
}
let goalsShape = "";
const pctText = (b) => b && b.probability != null ? (b.probability * 100).toFixed(0) + " %" : b && b.indeterminate ? "unreachable" : "";
function renderGoals() {
  const ul = $("goal-list"), d = S.data; if (!d) { ul.textContent = ""; goalsShape = ""; return; }
  const bel = {}; if (d.belief) for (const b of d.belief.goals) bel[b.id] = b;
  const shape = JSON.stringify([d.goals.map((g) => g.id), S.selected, d.belief && d.belief.predicted_goal, d.goals.map((g) => bel[g.id] && bel[g.id].indeterminate)]);
  if (shape === goalsShape) {
    for (const li of ul.children) {
      const b = bel[li.dataset.goal];
      li.querySelector(".pct").textContent = pctText(b);
      li.querySelector(".bar i").style.width = (b && b.probability != null ? b.probability * 100 : 0) + "%";
    }
    return;
  }
  goalsShape = shape; ul.textContent = "";
  for (const g of d.goals) {
    const b = bel[g.id], li = document.createElement("li");
    const pred = d.belief && d.belief.predicted_goal === g.id;
    li.className = "goal" + (b && b.indeterminate ? " ind" : "") + (pred ? " pred" : "") + (S.selected === g.id ? " sel" : "");
    li.dataset.goal = g.id;
    const name = document.createElement("span"); name.className = "name"; name.textContent = g.id;
    const pct = document.createElement("span"); pct.className = "pct";
    pct.textContent = pctText(b); if (b && b.indeterminate) pct.title = "cannot be reached from where the chair is";
    const bar = document.createElement("div"); bar.className = "bar"; const fill = document.createElement("i");
    fill.style.width = (b && b.probability != null ? b.probability * 100 : 0) + "%"; bar.append(fill);
    const rm = document.createElement("button"); rm.className = "rm"; rm.textContent = "✕"; rm.title = `Remove goal ${g.id}`; rm.setAttribute("aria-label", rm.title);
    rm.onclick = (e) => { e.stopPropagation(); control("goals", { op: "remove", id: g.id }, `Remove ${g.id}`); };
    const meter = document.createElement("div"); meter.className = "meter"; meter.append(bar, pct);
    li.append(name, rm, meter);
    li.onclick = () => { S.selected = S.selected === g.id ? null : g.id; renderGoals(); S.dirty = true; };
    ul.append(li);
  }
}
function renderCmds() {
  const u = S.data.cmdUser ? S.data.cmdUser.cmd : [0, 0], s = S.data.cmdSafe.cmd;
  for (const [k, i, max, unit] of [["v", 0, 1.2, "m/s"], ["w", 1, 1.5, "rad/s"]]) {
    const el = $("bar-" + k); let uu = el.children[0], ss = el.children[1];
    if (!uu) { uu = document.createElement("i"); uu.className = "u"; ss = document.createElement("i"); ss.className = "s"; el.append(uu, ss); }
    for (const [bar, v] of [[uu, u[i]], [ss, s[i]]]) { const f = Math.max(-1, Math.min(1, v / max)) * 50; bar.style.left = (f < 0 ? 50 + f : 50) + "%"; bar.style.width = Math.abs(f) + "%"; }
    $("num-" + k).textContent = `${u[i].toFixed(2)} → ${s[i].toFixed(2)}`;
  }
}
function describe(e) {
  switch (e.event) {
    case "intervention": return [e.intervention === "none" ? "Driving freely again" : e.message, e.intervention === "stop" ? "bad" : e.intervention === "slow" ? "warn" : ""];
    case "intervention_ended": return [`Driving freely again (${e.intervention === "stop" ? "braked" : "slowed"} for ${Number(e.duration_s).toFixed(1)} s)`, ""];
    case "mode_changed": return [`Mode ${e.from} → ${e.to}${e.goal ? " (goal " + e.goal + ")" : ""}${e.cause === "take_over" ? ": the user took over" : e.cause === "goal_lost" ? ": the goal was lost" : ""}`, ""];
    case "goals_changed": return [`Goal ${e.id} ${e.op === "add" ? "added" : e.op === "move" ? "moved" : "removed"}`, ""];
    case "goal_reached": return [`Reached ${e.id}`, ""];
    case "goal_indeterminate": return [`Goal ${e.id} cannot be reached from here`, "warn"];
    case "goal_reachable": return [`Goal ${e.id} can be reached again`, ""];
    case "request_rejected": return [`Refused ${e.request}: ${e.error}`, "bad"];
    case "collision": return [`Contact with ${e.obstacle === "pedestrian" ? "a person" : "an obstacle"}`, "bad"];
    case "watchdog": return [`Sensors: joystick ${e.joystick}, laser ${e.laser}`, "warn"];
    case "fault_start": return [`Fault: ${e.fault.replace(/_/g, " ")}`, "bad"];
    case "fault_end": return [`Fault over: ${e.fault.replace(/_/g, " ")}`, ""];
    case "control_request": return [`${e.by || "someone"}: ${e.request} ${e.ok ? "accepted" : "refused: " + (e.error || "")}`, e.ok ? "" : "bad"];
    case "start": return [`Started (${e.mode})`, ""];
    case "success": return [`Arrived at ${e.goal}`, ""];
    case "end": return [`Scenario ended (${e.reason})`, ""];
    case "goals_restored": return [`${e.goals} goal${e.goals === 1 ? "" : "s"} restored after a restart${e.refused.length ? ` (${e.refused.length} no longer possible)` : ""}`, e.refused.length ? "warn" : ""];
    case "goals_file_unusable": return [`The saved goals could not be read (${e.error}): the configured goals are used`, "bad"];
    default: return [e.message || e.event.replace(/_/g, " "), ""];
  }
}
// Identical consecutive events (same kind, same words) are one row with a count and the time
// span; only `event` and the row's text are compared, whatever other fields an event has.
function addEvent(e) {
  const d = S.data; if (e.event === "intervention") d.lastIntervention = e;
  const [text, cls] = describe(e), ol = $("events"), top = ol.firstElementChild;
  const t = typeof e.t === "number" ? e.t : 0;
  if (top && top.dataset.event === e.event && top.dataset.text === text) {
    const n = Number(top.dataset.count) + 1; top.dataset.count = String(n);
    top.querySelector(".t").textContent = `${Number(top.dataset.t0).toFixed(1)}–${t.toFixed(1)} s`;
    top.querySelector(".n").textContent = `×${n}`;
    return;
  }
  const li = document.createElement("li"); li.className = cls;
  li.dataset.event = e.event; li.dataset.text = text; li.dataset.count = "1"; li.dataset.t0 = String(t);
  const ts = document.createElement("span"); ts.className = "t"; ts.textContent = t.toFixed(1) + " s";
  const m = document.createElement("span"); m.className = "m"; m.textContent = text;
  const n = document.createElement("span"); n.className = "n";
  li.append(ts, m, n);
  ol.prepend(li); while (ol.children.length > 80) ol.lastChild.remove();
}

// for the browser tests: feed a message as if it came over the WebSocket, and draw at once
window.__dashMessage = (m) => onMessage(m);
window.__dashDraw = () => draw();

boot();
