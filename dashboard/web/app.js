// The clinician dashboard page: plain JS, one canvas. Telemetry arrives over the WebSocket as
// {"type":"msg","chair","topic","msg"}; actions go to /api/chairs/<id>/{goals,mode,stop} with the
// session's CSRF token, and the agent's reply (accepted, or why not) is shown to whoever asked.
// The Sessions view lists the sessions of driving each chair keeps (/api/chairs/<id>/sessions)
// and replays one on the same map: `S.live` is the watched chair as it is now, `S.data` what
// the map and the panels show (the live chair, or the replay's frame at the timeline's time).
"use strict";

const $ = (id) => document.getElementById(id);
const S = {
  me: null, ws: null, chairs: [], watched: null, data: null,
  view: { cx: 0, cy: 0, scale: 40, fitted: false }, placing: false, selected: null,
  dirty: true, stats: { frames: 0, drawMs: 0, msgs: 0 }, pointers: new Map(), gesture: null,
  goalSeq: 1, lastReply: null, live: null, replay: null, view_: "live", showBelief: true,
};
window.__dash = S;

function fresh() {
  return { map: null, mapImg: null, costImg: null, costGeom: null, state: null, footprints: null,
    goals: [], belief: null, cmdUser: null, cmdSafe: null, scan: null, events: [], path: null,
    cost: null, lastIntervention: null, search: null, searchImg: null };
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
  if (S.watched !== id || !again) {
    if (S.replay) closeReplay(false);
    S.watched = id; S.live = S.data = fresh(); S.view.fitted = false; S.selected = null; renderGoals(); $("events").textContent = "";
    delete canvas.dataset.mapVersion; delete canvas.dataset.mapGeometry;
  }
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
  // while a replay is shown, the live chair is still followed, but only the map, the costmap
  // and the goal set reach the screen (the replay draws on them)
  const d = S.live, msg = m.msg, shown = !S.replay;
  switch (m.topic) {
    case "state": d.state = msg; if (shown) { updateMode(); if (d.search) renderSearch(); } break;
    case "map": d.map = msg; d.mapImg = gridImage(msg, mapColour); showMapVersion(msg); if (!shown) Object.assign(S.data, { map: d.map, mapImg: d.mapImg }); break;
    case "costmap": d.costGeom = msg.geometry; d.cost = b64(msg.cells_base64); d.costImg = gridImage(msg, costColour, d.cost); break;
    case "footprints": d.footprints = msg; break;
    case "goals": setGoals(msg); break;
    case "belief": d.belief = msg; if (shown) renderGoals(); break;
    case "cmd/user": d.cmdUser = msg; break;
    case "cmd/safe": d.cmdSafe = msg; if (shown) renderCmds(); break;
    case "scan": d.scan = scanPoints(msg); break;
    case "events": d.events.push(msg); if (d.events.length > 80) d.events.shift(); if (shown) addEvent(msg); break;
    case "path": d.path = msg; if (shown) renderPathLegend(); break;
    case "search": d.search = msg; d.searchImg = gridImage(msg, heatColour, b64(msg.heat_base64)); if (shown) renderSearch(); break;
  }
  S.dirty = true;
}

// ---------------------------------------------------------------- grids
// A chair that builds its map as it drives sends `map` again as it grows (the dashboard keeps
// the newest version): the static layer is redrawn from it at its own size and origin, the
// view (world coordinates) stays, so goals placed by touch keep their place. The canvas tells
// the map it shows (tests, and anyone inspecting the page).
function showMapVersion(m) {
  const g = m.geometry;
  canvas.dataset.mapVersion = String(m.version || 0);
  canvas.dataset.mapGeometry = `${g.width}x${g.height}@${g.origin[0]},${g.origin[1]}/${g.resolution_m}`;
}
function b64(s) { const bin = atob(s); const a = new Uint8Array(bin.length); for (let i = 0; i < bin.length; i++) a[i] = bin.charCodeAt(i); return a; }
function mapColour(v) { return v === 255 ? [201, 206, 212, 255] : v >= 65 ? [45, 54, 64, 255] : [250, 251, 252, 255]; }
function costColour(v) {
  if (v === 0 || v === 255) return [0, 0, 0, 0];
  if (v >= 253) return [207, 34, 46, 110];
  return [31, 111, 235, Math.round(20 + 90 * v / 252)];
}
// the object search's belief (`search`: 0..=254 linear in p / p_max, 255 outside its support):
// dark purple, red, orange, yellow, more opaque where likelier, as the Rerun recording draws it
const HEAT_STOPS = [[40, 11, 84], [120, 28, 109], [200, 60, 70], [245, 140, 30], [250, 230, 90]];
function heatColour(v) {
  if (v === 255) return [0, 0, 0, 0];
  const x = v / 254 * (HEAT_STOPS.length - 1), i = Math.min(Math.floor(x), HEAT_STOPS.length - 2), f = x - i;
  const c = (k) => Math.round(HEAT_STOPS[i][k] + f * (HEAT_STOPS[i + 1][k] - HEAT_STOPS[i][k]));
  return [c(0), c(1), c(2), Math.round(70 + 150 * v / 254)];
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
  drawSearch(d);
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
  const [wx, wy] = S2W(px, py), g = S.replay ? null : goalAt(px, py);
  if (S.placing && !S.replay) S.gesture = { kind: "place", start: [px, py], pose: [wx, wy, 0] };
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
function setGoals(msg) {
  const d = S.live; if (!d) return; if (d.goalsVersion != null && msg.version < d.goalsVersion) return;
  d.goalsVersion = msg.version; d.goals = msg.goals;
  if (S.replay) S.data.goals = msg.goals; renderGoals();
}
// explore mode's search: shown while the chair explores, and once it ended (found, exhausted)
function searchShown(d) {
  return !!(d && d.search && (d.search.state !== "searching" || (d.state && d.state.mode === "explore")));
}
// the belief as a semi-transparent heat map over the map (the toggle hides it), the next pose
// (a magenta diamond with its heading and a label), the poses given up and the object found;
// `S.drawnSearch` and the canvas's data-search-* attributes say what was drawn
function drawSearch(d) {
  const s = searchShown(d) ? d.search : null, sc = S.view.scale;
  S.drawnSearch = s && { tick: s.tick, heat: !!(S.showBelief && d.searchImg), nextPose: s.next_pose, state: s.state };
  canvas.dataset.searchHeat = s && S.showBelief && d.searchImg ? String(s.tick) : "";
  canvas.dataset.searchNext = s && s.next_pose ? s.next_pose.slice(0, 2).join(",") : "";
  if (!s) return;
  if (S.showBelief && d.searchImg) {
    const g = s.geometry, [x0, y1] = W2S(g.origin[0], g.origin[1] + g.height * g.resolution_m);
    ctx.save(); ctx.imageSmoothingEnabled = false; ctx.globalAlpha = 0.75;
    ctx.drawImage(d.searchImg, x0, y1, g.width * g.resolution_m * sc, g.height * g.resolution_m * sc);
    ctx.restore();
  }
  ctx.fillStyle = "#8c959f";
  for (const [x, y] of s.given_up) { const [px, py] = W2S(x, y); ctx.fillRect(px - 3, py - 3, 6, 6); }
  if (s.next_pose) {
    const [x, y, th] = s.next_pose, [px, py] = W2S(x, y), R = 9;
    ctx.fillStyle = "#d63384"; ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(px, py - R); ctx.lineTo(px + R, py); ctx.lineTo(px, py + R); ctx.lineTo(px - R, py); ctx.closePath(); ctx.fill(); ctx.stroke();
    ctx.strokeStyle = "#d63384"; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(px, py);
    ctx.lineTo(px + 2.4 * R * Math.cos(th), py - 2.4 * R * Math.sin(th)); ctx.stroke();
    ctx.font = "600 13px system-ui, sans-serif"; const label = "next pose", tw = ctx.measureText(label).width;
    ctx.fillStyle = "#ffffffd0"; ctx.fillRect(px + R + 4, py - 20, tw + 8, 18); ctx.fillStyle = "#99205e"; ctx.fillText(label, px + R + 8, py - 6);
  }
  if (s.estimate) {
    const [px, py] = W2S(s.estimate[0], s.estimate[1]);
    ctx.strokeStyle = "#1a7f37"; ctx.lineWidth = 3; ctx.beginPath(); ctx.arc(px, py, 12, 0, 7); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(px - 7, py); ctx.lineTo(px + 7, py); ctx.moveTo(px, py - 7); ctx.lineTo(px, py + 7); ctx.stroke();
  }
}
function renderSearch() {
  const d = S.data, s = searchShown(d) ? d.search : null, el = $("search-state");
  $("belief-layer").hidden = !s; $("search-legend").hidden = !s; el.hidden = !s;
  if (!s) return;
  const at = (p) => `(${p[0].toFixed(1)}, ${p[1].toFixed(1)})`;
  const text = s.state === "found" ? `Object found${s.estimate ? " at " + at(s.estimate) : ""}, belief ${Math.round((s.found_belief || 0) * 100)} %`
    : s.state === "exhausted" ? "Search over: nothing left to see, object not found"
    : `Searching (${s.strategy})${s.next_pose ? " · next pose " + at(s.next_pose) : " · choosing the next pose"}`;
  el.dataset.state = s.state;
  if (el.textContent !== text) el.textContent = text;
}
$("belief-layer").onclick = () => {
  S.showBelief = !S.showBelief; $("belief-layer").setAttribute("aria-pressed", String(S.showBelief)); S.dirty = true;
};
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

// ---------------------------------------------------------------- the Sessions view
// The sessions of driving a chair keeps (docs/sessions.md): listed per chair, filtered per
// driver; a clinician starts, ends, pins and annotates them and downloads their files.
const SV = { list: null, chair: null, open: null };
S.sessions = SV;
function showView(which) {
  S.view_ = which;
  $("tab-live").classList.toggle("on", which === "live"); $("tab-sessions").classList.toggle("on", which === "sessions");
  document.querySelector(".main").hidden = which !== "live"; $("sessions-view").hidden = which !== "sessions";
  if (which === "live") resize(); else loadSessions();
}
$("tab-live").onclick = () => showView("live");
$("tab-sessions").onclick = () => showView("sessions");
$("sess-refresh").onclick = () => loadSessions();
$("sess-chair").onchange = () => { SV.chair = $("sess-chair").value; loadSessions(); };
$("sess-driver").onchange = () => renderSessions();
const chairPath = (c) => `/api/chairs/${encodeURIComponent(c)}`;
function sessError(text) { $("sess-error").textContent = text || ""; }
async function loadSessions() {
  const sel = $("sess-chair"), ids = S.chairs.map((c) => c.id);
  if (!SV.chair || !ids.includes(SV.chair)) SV.chair = S.watched || ids[0] || null;
  sel.textContent = "";
  for (const id of ids) { const o = document.createElement("option"); o.value = id; o.textContent = id; sel.append(o); }
  if (SV.chair) sel.value = SV.chair;
  if (!SV.chair) { SV.list = null; sessError("No chair is online: the sessions are kept on the chairs."); renderSessions(); return; }
  const r = await api(`${chairPath(SV.chair)}/sessions`);
  if (!r.data.ok) { SV.list = null; sessError(r.data.error); renderSessions(); return; }
  sessError(""); SV.list = r.data.list; renderSessions();
}
const fmtS = (s) => s == null ? "—" : s >= 3600 ? `${Math.floor(s / 3600)} h ${Math.round(s % 3600 / 60)} min` : s >= 60 ? `${Math.floor(s / 60)} min ${Math.round(s % 60)} s` : `${s.toFixed(1)} s`;
const fmtN = (v, d = 2) => v == null ? "—" : Number(v).toFixed(d);
const when = (ms) => new Date(ms).toLocaleString(undefined, { dateStyle: "medium", timeStyle: "short" });
function interventionsPer100m(sum) {
  const n = Object.entries(sum.interventions_by_reason).reduce((a, [, v]) => a + v, 0);
  return sum.distance_m > 0.5 ? (100 * n / sum.distance_m).toFixed(1) : "—";
}
function renderSessions() {
  const list = SV.list, box = $("sess-list"), dsel = $("sess-driver"), keep = dsel.value;
  box.textContent = "";
  const drivers = [...new Set((list ? list.sessions : []).map((e) => e.meta.driver || ""))].sort();
  dsel.textContent = "";
  for (const [v, t] of [["*", "every driver"], ...drivers.map((d) => [d, d || "no driver"])]) {
    const o = document.createElement("option"); o.value = v; o.textContent = t; dsel.append(o);
  }
  dsel.value = [...dsel.options].some((o) => o.value === keep) ? keep : "*";
  if (!list) { $("sess-current").textContent = ""; $("sess-usage").textContent = ""; return; }
  const cur = list.sessions.find((e) => e.meta.id === list.current);
  $("sess-current").textContent = cur ? `Recording now: ${cur.meta.id} · ${cur.meta.driver || "no driver"} · ${cur.meta.purpose}` : "Not recording";
  $("sess-usage").textContent = `${(list.used_bytes / 1e6).toFixed(1)} of ${(list.budget_bytes / 1e6).toFixed(0)} MB kept on ${list.chair}`;
  const shown = list.sessions.filter((e) => dsel.value === "*" || (e.meta.driver || "") === dsel.value).reverse();
  if (!shown.length) { const p = document.createElement("p"); p.className = "muted"; p.textContent = "No sessions."; box.append(p); }
  const clin = S.me && S.me.role === "clinician";
  for (const e of shown) {
    const m = e.meta, sum = m.summary, card = document.createElement("article");
    card.className = "sess"; card.dataset.session = m.id;
    const h = document.createElement("h3");
    const title = document.createElement("span"); title.textContent = `${when(m.started_unix_ms)} · ${m.driver || "no driver"}`;
    const st = document.createElement("span"); st.className = "st " + m.state; st.textContent = m.state + (m.pinned ? " · pinned" : "");
    h.append(title, st);
    const dl = document.createElement("dl");
    const row = (k, v) => { const dt = document.createElement("dt"), dd = document.createElement("dd"); dt.textContent = k; dd.textContent = v; dd.dataset.k = k; dl.append(dt, dd); };
    row("purpose", m.purpose); row("id", m.id);
    row("duration", fmtS(sum ? sum.duration_s : e.wall_duration_s));
    if (sum) {
      const mt = sum.metrics;
      row("distance", `${sum.distance_m.toFixed(1)} m`);
      row("time per mode", Object.entries(sum.time_in_mode_s).filter(([, v]) => v > 0).map(([k, v]) => `${k} ${fmtS(v)}`).join(" · ") || "—");
      const iv = Object.entries(sum.interventions_by_reason);
      row("interventions", iv.length ? iv.map(([k, v]) => `${k.replace(/_/g, " ")} ${v}`).join(" · ") : "none");
      row("per 100 m", interventionsPer100m(sum));
      row("collisions", String(sum.collisions)); row("hard stops", String(sum.hard_stops));
      if (mt) {
        row("time ratio", fmtN(mt.time_ratio)); row("inputs / min", fmtN(mt.inputs_per_min, 1));
        row("entropy", mt.entropy_pct == null ? "—" : `${mt.entropy_pct.toFixed(0)} %`);
        row("fights · stalls", `${mt.fights == null ? "—" : mt.fights} · ${mt.stalls == null ? "—" : mt.stalls}`);
        row("prediction", mt.prediction_accuracy == null ? "—" : `${(mt.prediction_accuracy * 100).toFixed(0)} %`);
      }
    } else row("summary", m.state === "open" ? "when it ends" : "being computed");
    if (m.notes) row("notes", m.notes);
    const acts = document.createElement("div"); acts.className = "acts";
    const btn = (text, cls, f) => { const b = document.createElement("button"); b.textContent = text; b.className = cls; b.onclick = f; acts.append(b); return b; };
    btn("▶ Replay", "primary replay", () => openReplay(SV.chair, e));
    btn("Print summary", "print", () => openPrint(SV.chair, e));
    if (clin) {
      btn(m.pinned ? "Unpin" : "Pin", "pin", () => sessionOp({ op: m.pinned ? "unpin" : "pin", id: m.id }));
      btn("Notes…", "notes", () => {
        if (card.querySelector("textarea")) return;
        const ta = document.createElement("textarea"); ta.value = m.notes; ta.maxLength = 2000; ta.setAttribute("aria-label", "Notes");
        const save = document.createElement("button"); save.textContent = "Save notes"; save.className = "primary";
        save.onclick = () => sessionOp({ op: "annotate", id: m.id, notes: ta.value });
        card.append(ta, save); ta.focus();
      });
      for (const f of ["rrd", "jsonl"]) {
        if (f === "rrd" && e.rrd_bytes == null) continue;
        const a = document.createElement("a"); a.className = "download " + f; a.textContent = `⤓ .${f}`;
        a.href = `${chairPath(SV.chair)}/sessions/${encodeURIComponent(m.id)}/download/${f}`; a.setAttribute("download", "");
        acts.append(a);
      }
    }
    card.append(h, dl, acts); box.append(card);
  }
  renderProgress(list, dsel.value);
}

// ---------------------------------------------------------------- progress over weeks
// Per driver, one small plot per metric over the driver's sessions: x the session's start on a
// real time axis, one point per session (its purpose on hover, and on tap below the title),
// lines between them; a session without the metric is skipped, never drawn as zero.
const PROGRESS = [
  ["time_ratio", "time ratio", (s) => s.metrics ? s.metrics.time_ratio : null, 2],
  ["per_100m", "interventions / 100 m", (s) => s.distance_m > 0.5 ? 100 * Object.values(s.interventions_by_reason).reduce((a, v) => a + v, 0) / s.distance_m : null, 1],
  ["hard_stops", "hard stops", (s) => s.hard_stops, 0],
  ["inputs_per_min", "inputs / min", (s) => s.metrics ? s.metrics.inputs_per_min : null, 1],
  ["entropy_pct", "entropy %", (s) => s.metrics ? s.metrics.entropy_pct : null, 0],
];
const SVGNS = "http://www.w3.org/2000/svg";
function svgEl(tag, attrs, text) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  if (text != null) e.textContent = text;
  return e;
}
const shortDate = (ms, withTime) => new Date(ms).toLocaleString(undefined, withTime ? { month: "short", day: "numeric", hour: "2-digit", minute: "2-digit" } : { month: "short", day: "numeric" });
function timeTicks(t0, t1) { // a few round instants between t0 and t1 (ms): days or weeks, else hours
  const H = 3600e3, D = 24 * H, span = t1 - t0;
  const step = [H, 3 * H, 6 * H, 12 * H, D, 2 * D, 7 * D, 14 * D, 28 * D].find((s) => span / s <= 4) || 28 * D;
  const ticks = [], off = new Date(t0).getTimezoneOffset() * 60e3; // local midnights for days
  for (let t = Math.ceil((t0 - off) / step) * step + off; t <= t1; t += step) ticks.push(t);
  return { ticks, withTime: step < D };
}
function renderProgress(list, driver) {
  const panel = $("sess-progress"), box = $("prog-plots");
  const mine = driver !== "*" && driver !== "" && list ? list.sessions.filter((e) => e.meta.driver === driver && e.meta.summary) : null;
  panel.hidden = !mine; if (!mine) return;
  $("prog-driver").textContent = driver; $("prog-info").textContent = mine.length ? "" : "No session of this driver has a summary yet.";
  box.textContent = "";
  const sessions = mine.slice().sort((a, b) => a.meta.started_unix_ms - b.meta.started_unix_ms);
  let t0 = sessions.length ? sessions[0].meta.started_unix_ms : 0, t1 = sessions.length ? sessions[sessions.length - 1].meta.started_unix_ms : 0;
  if (t1 - t0 < 3600e3) { const mid = (t0 + t1) / 2; t0 = mid - 1800e3; t1 = mid + 1800e3; } // one session, or one afternoon: an hour's width
  const W = 360, H = 92, L = 40, R = 10, T = 8, B = 18, pw = W - L - R, ph = H - T - B;
  const X = (ms) => L + (ms - t0) / (t1 - t0) * pw;
  const { ticks, withTime } = timeTicks(t0, t1);
  for (const [key, label, val, digits] of PROGRESS) {
    const pts = sessions.map((e) => ({ e, v: val(e.meta.summary) })).filter((p) => p.v != null && Number.isFinite(p.v));
    const fig = document.createElement("figure"); fig.className = "prog"; fig.dataset.metric = key;
    const cap = document.createElement("figcaption"); cap.textContent = `${label}${pts.length ? ` · last ${pts[pts.length - 1].v.toFixed(digits)}` : " · no session has it"}`;
    const svg = svgEl("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": `${label} per session over time` });
    let lo = Math.min(...pts.map((p) => p.v)), hi = Math.max(...pts.map((p) => p.v));
    if (!pts.length) { lo = 0; hi = 1; } else if (hi - lo < 1e-9) { const pad = Math.max(Math.abs(hi) * 0.1, 10 ** -digits); lo -= pad; hi += pad; }
    const Y = (v) => T + ph - (v - lo) / (hi - lo) * ph;
    svg.append(svgEl("rect", { x: L, y: T, width: pw, height: ph, fill: "#f6f8fa" }));
    for (const t of ticks) {
      svg.append(svgEl("line", { x1: X(t), x2: X(t), y1: T, y2: T + ph, stroke: "#d9dee4" }));
      svg.append(svgEl("text", { x: X(t), y: H - 4, "text-anchor": "middle", "font-size": 10, fill: "#66707c" }, shortDate(t, withTime)));
    }
    for (const [v, y] of [[hi, T + 9], [lo, T + ph]]) svg.append(svgEl("text", { x: L - 4, y, "text-anchor": "end", "font-size": 10, fill: "#66707c" }, v.toFixed(digits)));
    if (pts.length > 1) svg.append(svgEl("polyline", { points: pts.map((p) => `${X(p.e.meta.started_unix_ms).toFixed(1)},${Y(p.v).toFixed(1)}`).join(" "), fill: "none", stroke: "#1f6feb", "stroke-width": 2 }));
    for (const p of pts) {
      const m = p.e.meta, x = X(m.started_unix_ms), y = Y(p.v), text = `${when(m.started_unix_ms)} · ${m.purpose}: ${label} ${p.v.toFixed(digits)}`;
      const g = svgEl("g", { class: "pt", "data-session": m.id, "data-value": p.v, tabindex: 0 });
      g.append(svgEl("title", {}, text), svgEl("circle", { cx: x.toFixed(1), cy: y.toFixed(1), r: 4, fill: "#1f6feb" }),
        svgEl("circle", { cx: x.toFixed(1), cy: y.toFixed(1), r: 14, fill: "transparent" })); // a finger-sized target
      const show = () => { $("prog-info").textContent = text; for (const o of panel.querySelectorAll(".pt.on")) o.classList.remove("on"); g.classList.add("on"); };
      g.addEventListener("click", show); g.addEventListener("focus", show);
      svg.append(g);
    }
    fig.append(cap, svg); box.append(fig);
  }
}
async function sessionOp(body) {
  if (!SV.chair) return null;
  const r = await api(`${chairPath(SV.chair)}/session`, body);
  await loadSessions();
  if (r.data.ok) toast(`Session ${body.op}: accepted`, false); else sessError(`${body.op}: ${r.data.error}`);
  return r;
}
$("sess-start").addEventListener("submit", async (e) => {
  e.preventDefault();
  const body = { op: "start" }, drv = $("sess-driver-in").value.trim(), pur = $("sess-purpose").value.trim(), notes = $("sess-notes").value.trim();
  if (drv) body.driver = drv; if (pur) body.purpose = pur; if (notes) body.notes = notes;
  const r = await sessionOp(body);
  if (r && r.data.ok) for (const id of ["sess-driver-in", "sess-purpose", "sess-notes"]) $(id).value = "";
});
$("sess-end-btn").onclick = () => sessionOp({ op: "end" });

// ---------------------------------------------------------------- printable summary
// One A4 page for the patient's file (docs/sessions.md): what the card says, the SPEC §14
// metrics, and the path driven drawn on the chair's map. A view of the page, not a file: who
// may replay a session may print its summary (no new route, no export); `@media print` in
// style.css prints this sheet alone.
const replayUrl = (chair, id) => `${chairPath(chair)}/sessions/${encodeURIComponent(id)}/replay`;
const el = (tag, cls, text) => { const e = document.createElement(tag); if (cls) e.className = cls; if (text != null) e.textContent = text; return e; };
function facts(rows) {
  const dl = el("dl", "facts");
  const wide = ["date", "notes", "time per mode", "interventions"]; // a row of their own on the sheet
  for (const [k, v] of rows) {
    const cls = wide.includes(k) ? "wide" : null, dd = el("dd", cls, v); dd.dataset.k = k; dl.append(el("dt", cls, k), dd);
  }
  return dl;
}
async function openPrint(chair, entry) {
  const m = entry.meta, sum = m.summary, mt = sum && sum.metrics, sheet = $("print-sheet");
  const pv = $("print-view"); pv.hidden = false; pv.dataset.session = m.id; pv.dataset.ready = "false";
  sheet.textContent = "";
  const head = el("header", "sheethead");
  head.append(el("h1", null, "Driving session summary"), el("p", "muted", `${m.chair} · session ${m.id} · ${m.state}`));
  const pct = (v) => v == null ? "—" : `${(v * 100).toFixed(0)} %`;
  const ended = m.ended_unix_ms ? new Date(m.ended_unix_ms).toLocaleTimeString(undefined, { timeStyle: "short" }) : "still recording";
  const rows = [["driver", m.driver || "no driver"], ["chair", m.chair], ["date", `${when(m.started_unix_ms)} – ${ended}`],
    ["duration", fmtS(sum ? sum.duration_s : entry.wall_duration_s)], ["purpose", m.purpose], ["notes", m.notes || "—"]];
  if (sum) {
    const iv = Object.entries(sum.interventions_by_reason), n = iv.reduce((a, [, v]) => a + v, 0);
    rows.push(["distance", `${sum.distance_m.toFixed(1)} m`],
      ["time per mode", Object.entries(sum.time_in_mode_s).filter(([, v]) => v > 0).map(([k, v]) => `${k} ${fmtS(v)}`).join(" · ") || "—"],
      ["interventions", iv.length ? `${n}: ` + iv.map(([k, v]) => `${k.replace(/_/g, " ")} ${v}`).join(" · ") : "none"],
      ["per 100 m", interventionsPer100m(sum)], ["collisions", String(sum.collisions)], ["hard stops", String(sum.hard_stops)]);
  } else rows.push(["summary", m.state === "open" ? "when the session ends" : "being computed"]);
  const metrics = mt ? facts([["time ratio", fmtN(mt.time_ratio)], ["time spent", fmtS(mt.time_spent_s)], ["time optimal", fmtS(mt.time_optimal_s)],
    ["inputs / min", fmtN(mt.inputs_per_min, 1)], ["entropy", mt.entropy_pct == null ? "—" : `${mt.entropy_pct.toFixed(0)} %`],
    ["fights · stalls", `${mt.fights == null ? "—" : mt.fights} · ${mt.stalls == null ? "—" : mt.stalls}`],
    ["prediction", pct(mt.prediction_accuracy)], ["neglect", pct(mt.neglect_rate)]]) : el("p", "muted", "No metrics: the session has no ticks.");
  const fig = el("figure", "pathfig"), img = el("img"); img.alt = "The path driven"; fig.append(img, el("figcaption", "muted", "Loading the path…"));
  sheet.append(head, facts(rows), el("h2", null, "Metrics (SPEC §14)"), metrics, el("h2", null, "Path driven"), fig,
    el("footer", "muted", `Printed ${new Date().toLocaleString()} by ${S.me ? S.me.user : "?"} · drivers are pseudonyms, never names`));
  $("print-status").textContent = "";
  const poses = [];
  try {
    const res = await fetch(replayUrl(chair, m.id) + "?compact=1", { credentials: "same-origin" });
    if (!res.ok) throw new Error((await res.json().catch(() => ({ error: res.statusText }))).error);
    for (const line of (await res.text()).split("\n")) {
      if (!line.startsWith('{"t":') || !line.includes('"tick":')) continue;
      try { const p = JSON.parse(line).pose; if (Array.isArray(p)) poses.push(p); } catch (e) { /* a last line cut by a crash */ }
    }
  } catch (e) { fig.querySelector("figcaption").textContent = "The path could not be loaded: " + e.message; pv.dataset.ready = "true"; return; }
  if (pv.dataset.session !== m.id) return; // another summary was opened meanwhile
  const map = S.watched === chair && S.live && S.live.map ? S.live : null;
  img.src = pathImage(poses, map);
  fig.querySelector("figcaption").textContent = poses.length
    ? `Blue: the path driven (${poses.length} poses), ○ start, ● end${map ? "; on the chair's map as it is now" : " (the chair's map is not loaded)"}.`
    : "No poses: the session has no ticks.";
  pv.dataset.ready = "true";
}
function pathImage(poses, live) {
  const W = 1200, H = 640, cv = document.createElement("canvas"); cv.width = W; cv.height = H;
  const c = cv.getContext("2d"); c.fillStyle = "#fff"; c.fillRect(0, 0, W, H);
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const p of poses) { x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]); y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]); }
  if (live) { const g = live.map.geometry; x0 = g.origin[0]; y0 = g.origin[1]; x1 = x0 + g.width * g.resolution_m; y1 = y0 + g.height * g.resolution_m; }
  if (!Number.isFinite(x0)) return cv.toDataURL("image/png");
  const pad = live ? 0 : 1, sc = Math.min(W / (x1 - x0 + 2 * pad || 1), H / (y1 - y0 + 2 * pad || 1));
  const ox = (W - (x1 - x0) * sc) / 2, oy = (H - (y1 - y0) * sc) / 2;
  const P = (x, y) => [ox + (x - x0) * sc, H - oy - (y - y0) * sc];
  if (live) { c.imageSmoothingEnabled = false; c.drawImage(live.mapImg, ox, oy, (x1 - x0) * sc, (y1 - y0) * sc); }
  c.strokeStyle = "#1f6feb"; c.lineWidth = 3; c.lineJoin = "round"; c.beginPath();
  poses.forEach((p, i) => { const [x, y] = P(p[0], p[1]); i ? c.lineTo(x, y) : c.moveTo(x, y); }); c.stroke();
  if (poses.length) {
    const [sx, sy] = P(poses[0][0], poses[0][1]), [ex, ey] = P(poses[poses.length - 1][0], poses[poses.length - 1][1]);
    c.lineWidth = 3; c.fillStyle = "#fff"; c.beginPath(); c.arc(sx, sy, 9, 0, 2 * Math.PI); c.fill(); c.stroke();
    c.fillStyle = "#1f6feb"; c.beginPath(); c.arc(ex, ey, 9, 0, 2 * Math.PI); c.fill();
  }
  // a scale bar of a metre
  c.fillStyle = "#1d2733"; c.fillRect(16, H - 22, sc, 5); c.font = "18px system-ui"; c.fillText("1 m", 22 + sc, H - 14);
  return cv.toDataURL("image/png");
}
$("print-go").onclick = () => window.print();
$("print-close").onclick = () => { $("print-view").hidden = true; $("print-sheet").textContent = ""; };

// ---------------------------------------------------------------- replay
// A session's JSONL (ticks and events, SPEC §17) played on the live view's map with the live
// view's drawing: each frame is a `fresh()` data set filled from the tick at the timeline's time.
async function openReplay(chair, entry) {
  sessError("Loading the session…");
  const t0 = performance.now();
  // the compact form (docs/sessions.md: ticks at 10 Hz and at every change of mode or
  // intervention, numbers to 4 decimals), parsed line by line as it arrives
  const ticks = [], events = [];
  let loaded = 0;
  const take = (line) => {
    if (!line) return;
    let v; try { v = JSON.parse(line); } catch (e) { return; } // a last line cut by a crash
    if (v.event) events.push(v); else if (typeof v.tick === "number") ticks.push(v);
  };
  try {
    const res = await fetch(replayUrl(chair, entry.meta.id) + (S.fullReplay ? "" : "?compact=1"), { credentials: "same-origin" });
    if (!res.ok) { const d = await res.json().catch(() => ({ error: res.statusText })); sessError(d.error); return; }
    const reader = res.body.getReader(), dec = new TextDecoder();
    let rest = "";
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      loaded += value.length;
      const lines = (rest + dec.decode(value, { stream: true })).split("\n");
      rest = lines.pop();
      for (const line of lines) take(line);
    }
    take(rest + dec.decode());
  } catch (e) { sessError("the session could not be loaded: " + e); return; }
  if (!ticks.length) { sessError(`session ${entry.meta.id} has no ticks to replay`); return; }
  sessError("");
  if (S.watched !== chair) watch(chair);
  const goalIds = [...new Set(ticks.flatMap((k) => Object.keys(k.belief)))].sort();
  const R = { chair, entry, ticks, events, goalIds, i: 0, t: ticks[0].t, playing: false, speed: 1, last: 0,
    loadMs: performance.now() - t0, loadedBytes: loaded, data: fresh(), shownEvents: -1 };
  R.data.map = S.live.map; R.data.mapImg = S.live.mapImg; R.data.goals = S.live.goals;
  S.replay = R; S.data = R.data;
  document.body.classList.add("replaying");
  $("replay-bar").hidden = false; $("plots-panel").hidden = false;
  $("replay-title").textContent = `Replay ${entry.meta.id} · ${entry.meta.driver || "no driver"} · ${entry.meta.purpose}`;
  const sc = $("replay-scrub"); sc.max = String(ticks.length - 1); sc.value = "0";
  $("path-legend").textContent = "no path (replay)";
  showView("live");
  preparePlots(R); setReplayIndex(0);
}
function closeReplay(back) {
  const R = S.replay; if (!R) return;
  R.playing = false; S.replay = null; S.data = S.live;
  document.body.classList.remove("replaying");
  $("replay-bar").hidden = true; $("plots-panel").hidden = true;
  $("events").textContent = ""; if (S.live) { for (const e of S.live.events) addEvent(e); if (S.live.state) updateMode(); if (S.live.cmdSafe) renderCmds(); renderPathLegend(); }
  renderGoals(); S.dirty = true;
  if (back) showView("sessions");
}
$("replay-close").onclick = () => closeReplay(true);
function tickAt(R, t) { // the last tick at or before t
  let lo = 0, hi = R.ticks.length - 1;
  if (t <= R.ticks[0].t) return 0;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (R.ticks[mid].t <= t + 1e-9) lo = mid; else hi = mid - 1; }
  return lo;
}
function setReplayTime(t) { const R = S.replay; if (!R) return; R.t = t; setReplayIndex(tickAt(R, t), true); }
function setReplayIndex(i, keepT) {
  const R = S.replay, k = R.ticks[i], d = R.data; R.i = i; if (!keepT) R.t = k.t;
  const fp = S.live.footprints && S.live.footprints.footprint.length ? S.live.footprints.footprint : [];
  d.state = { t: k.t, mode: k.mode, pose: k.pose, velocity: k.velocity, intervention: k.intervention, reason: k.reason };
  d.footprints = { footprint: fp, simulated: [], safe_pose: k.safe_pose, collision_pose: k.collision_pose };
  let best = null;
  const goals = R.goalIds.map((id) => { const p = k.belief[id]; if (p != null && (!best || p > best.p)) best = { id, p }; return { id, probability: p, indeterminate: p == null }; });
  d.belief = { goals, predicted_goal: best ? best.id : null };
  d.cmdUser = { cmd: k.cmd_user }; d.cmdSafe = { cmd: k.cmd_safe };
  // the events up to now, in the events panel
  const n = R.events.filter((e) => e.t <= k.t + 1e-9).length;
  if (n !== R.shownEvents) {
    R.shownEvents = n; $("events").textContent = ""; d.lastIntervention = null;
    for (const e of R.events.slice(Math.max(0, n - 80), n)) addEvent(e);
  }
  $("replay-scrub").value = String(i);
  const rel = k.t - R.ticks[0].t, len = R.ticks[R.ticks.length - 1].t - R.ticks[0].t;
  $("replay-time").textContent = `${rel.toFixed(1)} / ${len.toFixed(1)} s`;
  updateMode(); renderGoals(); renderCmds(); drawPlots(); S.dirty = true;
}
$("replay-scrub").oninput = () => { if (S.replay) { S.replay.playing = false; playLabel(); setReplayIndex(Number($("replay-scrub").value)); } };
$("replay-speed").onchange = () => { if (S.replay) S.replay.speed = Number($("replay-speed").value); };
function playLabel() { $("replay-play").textContent = S.replay && S.replay.playing ? "❚❚ Pause" : "▶ Play"; }
$("replay-play").onclick = () => {
  const R = S.replay; if (!R) return;
  if (!R.playing && R.i >= R.ticks.length - 1) setReplayIndex(0);
  R.playing = !R.playing; R.last = performance.now(); R.speed = Number($("replay-speed").value); playLabel();
  if (R.playing) requestAnimationFrame(playStep);
};
function playStep(now) {
  const R = S.replay; if (!R || !R.playing) return;
  const t = R.t + (now - R.last) / 1000 * R.speed; R.last = now;
  const end = R.ticks[R.ticks.length - 1].t;
  if (t >= end) { setReplayIndex(R.ticks.length - 1); R.playing = false; playLabel(); return; }
  setReplayTime(t); requestAnimationFrame(playStep);
}
function jumpNext(pred) {
  const R = S.replay; if (!R) return;
  const cur = R.ticks[R.i].t, e = R.events.find((e) => e.t > cur + 1e-9 && pred(e));
  if (!e) { toast("Nothing further in this session", false); return; }
  R.playing = false; playLabel(); setReplayTime(e.t);
}
$("replay-next-int").onclick = () => jumpNext((e) => e.event === "intervention" && e.intervention !== "none");
$("replay-next-ev").onclick = () => jumpNext(() => true);

// plots over time: user against sent speed and turn; the belief of each goal. The curves are
// drawn once per replay into a background canvas; the cursor on top at every frame.
const PLOT_COLOURS = ["#1f6feb", "#bf8700", "#1a7f37", "#8250df", "#cf222e", "#0a7ea4", "#6e7781", "#d63384"];
function preparePlots(R) { R.plotBg = {}; drawPlots(true); }
function drawPlots(rebuild) {
  const R = S.replay; if (!R) return;
  for (const [id, kind] of [["plot-cmd", "cmd"], ["plot-belief", "belief"]]) {
    const cv = $(id), r = cv.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    let bgc = R.plotBg[kind];
    if (rebuild || !bgc || bgc.width !== w || bgc.height !== h) { bgc = R.plotBg[kind] = plotBackground(R, kind, w, h, dpr); }
    cv.width = w; cv.height = h;
    const c = cv.getContext("2d"); c.drawImage(bgc, 0, 0);
    const t0 = R.ticks[0].t, len = Math.max(1e-6, R.ticks[R.ticks.length - 1].t - t0);
    const x = (R.ticks[R.i].t - t0) / len * w;
    c.strokeStyle = "#cf222e"; c.lineWidth = 2 * dpr; c.beginPath(); c.moveTo(x, 0); c.lineTo(x, h); c.stroke();
  }
}
function plotBackground(R, kind, w, h, dpr) {
  const cv = document.createElement("canvas"); cv.width = w; cv.height = h;
  const c = cv.getContext("2d"), T = R.ticks, t0 = T[0].t, len = Math.max(1e-6, T[T.length - 1].t - t0);
  c.fillStyle = "#f6f8fa"; c.fillRect(0, 0, w, h);
  const step = Math.max(1, Math.floor(T.length / w)); // about a point per pixel
  const line = (val, lo, hi, colour, dash) => {
    c.strokeStyle = colour; c.lineWidth = 1.5 * dpr; c.setLineDash(dash ? [4 * dpr, 3 * dpr] : []); c.beginPath();
    let pen = false;
    for (let i = 0; i < T.length; i += step) {
      const v = val(T[i]); if (v == null) { pen = false; continue; }
      const x = (T[i].t - t0) / len * w, y = h - (Math.max(lo, Math.min(hi, v)) - lo) / (hi - lo) * h;
      if (pen) c.lineTo(x, y); else { c.moveTo(x, y); pen = true; }
    }
    c.stroke(); c.setLineDash([]);
  };
  c.font = `${11 * dpr}px system-ui`; c.fillStyle = "#66707c";
  if (kind === "cmd") {
    c.strokeStyle = "#c0c8d0"; c.lineWidth = dpr; c.beginPath(); c.moveTo(0, h / 2); c.lineTo(w, h / 2); c.stroke();
    line((k) => k.cmd_user[0], -1.2, 1.2, "#9aa6b2"); line((k) => k.cmd_safe[0], -1.2, 1.2, "#1f6feb");
    line((k) => k.cmd_user[1], -1.5, 1.5, "#9aa6b2", true); line((k) => k.cmd_safe[1], -1.5, 1.5, "#1f6feb", true);
    c.fillText("speed — · turn - -", 4 * dpr, 12 * dpr);
  } else {
    R.goalIds.forEach((id, n) => line((k) => k.belief[id], 0, 1, PLOT_COLOURS[n % PLOT_COLOURS.length]));
    let x = 4 * dpr;
    R.goalIds.forEach((id, n) => { c.fillStyle = PLOT_COLOURS[n % PLOT_COLOURS.length]; c.fillText(id, x, 12 * dpr); x += c.measureText(id).width + 8 * dpr; });
  }
  return cv;
}
window.addEventListener("resize", () => { if (S.replay) drawPlots(); });

// for the browser tests: feed a message as if it came over the WebSocket, and draw at once
window.__dashMessage = (m) => onMessage(m);
window.__dashDraw = () => draw();

boot();
