// End-to-end tests of the clinician dashboard in headless Chromium (Debian's /usr/bin/chromium,
// driven by playwright-core). The whole system runs on loopback and on TLS, as in a clinic: a
// test CA and host certificates made with `wheelchair certs`, a Zenoh router on TLS with mutual
// authentication, simulated chairs (`wheelchair agent --sim`) and `wheelchair-dashboard`
// serving HTTPS, all started here from the binaries of the cargo target folder; Chromium trusts
// the test CA through an NSS database of its own (`certutil`, Debian's libnss3-tools), so no
// certificate error is ignored. Every wait polls with a deadline; nothing sleeps to
// synchronise. Screenshots go to tests/browser/artefacts/ (gitignored).
//
//   WHEELCHAIR_BIN, DASHBOARD_BIN  the binaries (default: $CARGO_TARGET_DIR or ../../target, /debug/)
//   CHROMIUM                       the browser (default /usr/bin/chromium)

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { freePort, processes } from "./procs.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "../..");
const target = process.env.CARGO_TARGET_DIR || path.join(root, "target");
const WHEELCHAIR = process.env.WHEELCHAIR_BIN || path.join(target, "debug/wheelchair");
const DASHBOARD = process.env.DASHBOARD_BIN || path.join(target, "debug/wheelchair-dashboard");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const ARTEFACTS = path.join(here, "artefacts");
const SCENARIO = "config/scenarios/demo_collaborative.toml";

for (const [what, file] of [["wheelchair", WHEELCHAIR], ["wheelchair-dashboard", DASHBOARD], ["chromium", CHROMIUM]]) {
  if (!fs.existsSync(file)) throw new Error(`${what} not found at ${file} (build it, or install chromium: apt-get install -y chromium chromium-driver)`);
}

const { start, stopAll } = processes(root);
let tmp, router, dashUrl, browser, zenohPort;
const creds = { clinician: ["clara", "clinician-" + Math.random().toString(36).slice(2)], viewer: ["victor", "viewer-" + Math.random().toString(36).slice(2)] };

/** Polls `fn` until it returns a truthy value; fails naming `what` after `secs`. */
async function until(what, secs, fn) {
  const deadline = Date.now() + secs * 1000;
  let last;
  for (;;) {
    try { last = await fn(); if (last) return last; } catch (e) { last = e; }
    if (Date.now() > deadline) throw new Error(`timed out after ${secs} s waiting for ${what} (last: ${last})`);
    await new Promise((r) => setTimeout(r, 100)); // polling interval, not synchronisation
  }
}


/** Starts a process; resolves with it once a line of its output matches `ready`. */

/** A Zenoh configuration (JSON5 is a superset of JSON) for `host` on the test CA. */
function zenohConfig(host, mode, extra) {
  const tls = path.join(tmp, "tls");
  const file = path.join(tmp, `zenoh-${host}.json5`);
  const link = mode === "router"
    ? { root_ca_certificate: path.join(tls, "ca.pem"), listen_certificate: path.join(tls, `${host}.pem`), listen_private_key: path.join(tls, `${host}-key.pem`), enable_mtls: true }
    : { root_ca_certificate: path.join(tls, "ca.pem"), connect_certificate: path.join(tls, `${host}.pem`), connect_private_key: path.join(tls, `${host}-key.pem`), enable_mtls: true };
  fs.writeFileSync(file, JSON.stringify({ mode, scouting: { multicast: { enabled: false } }, transport: { link: { tls: link } }, ...extra }));
  return file;
}

function agent(id, scenario = SCENARIO) {
  const config = zenohConfig(id, "client", { connect: { endpoints: [`tls/localhost:${zenohPort}`] } });
  return start(`agent ${id}`, WHEELCHAIR, ["agent", "--sim", scenario, "--chair-id", id, "--zenoh-config", config], /running/);
}

before(async () => {
  fs.mkdirSync(ARTEFACTS, { recursive: true });
  tmp = fs.mkdtempSync(path.join(os.tmpdir(), "dash-e2e-"));
  const hash = (pw) => execFileSync(DASHBOARD, ["hash-password"], { input: pw + "\n" }).toString().trim();
  const tls = path.join(tmp, "tls");
  execFileSync(WHEELCHAIR, ["certs", "--dir", tls, "--days", "2", "router=localhost,127.0.0.1", "dashboard=localhost,127.0.0.1", "chair-1", "chair-2", "chair-3", "chair-4", "chair-map", "chair-5"]);
  // Chromium's own certificate store, trusting the test CA (and nothing of this machine's)
  const home = path.join(tmp, "home"), nss = `sql:${path.join(home, ".pki/nssdb")}`;
  fs.mkdirSync(path.join(home, ".pki/nssdb"), { recursive: true });
  execFileSync("certutil", ["-d", nss, "-N", "--empty-password"]);
  execFileSync("certutil", ["-d", nss, "-A", "-t", "C,,", "-n", "wheelchair-test-ca", "-i", path.join(tls, "ca.pem")]);
  fs.writeFileSync(path.join(tmp, "dashboard.toml"), [
    `audit_log = ${JSON.stringify(path.join(tmp, "audit.jsonl"))}`,
    `tls_certificate = ${JSON.stringify(path.join(tls, "dashboard.pem"))}`,
    `tls_private_key = ${JSON.stringify(path.join(tls, "dashboard-key.pem"))}`,
    ...Object.entries(creds).map(([role, [name, pw]]) => `[[users]]\nname = "${name}"\nrole = "${role}"\npassword_hash = "${hash(pw)}"`),
  ].join("\n") + "\n");
  zenohPort = await freePort();
  router = await start("router", WHEELCHAIR, ["router", "--zenoh-config", zenohConfig("router", "router", { listen: { endpoints: [`tls/127.0.0.1:${zenohPort}`] } })], /running/);
  await agent("chair-1");
  const dashZenoh = zenohConfig("dashboard", "client", { connect: { endpoints: [`tls/localhost:${zenohPort}`] } });
  const d = await start("dashboard", DASHBOARD, ["--bind", "127.0.0.1:0", "--config", path.join(tmp, "dashboard.toml"), "--zenoh-config", dashZenoh], /dashboard listening on (https:\/\/\S+)/);
  dashUrl = d.match[1];
  browser = await chromium.launch({
    executablePath: CHROMIUM, headless: true, timeout: 60000, env: { ...process.env, HOME: home },
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
});

after(async () => {
  if (browser) await browser.close();
  stopAll();
  if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
});

/** Signs in as `role` in a new context; `page.frames` keeps every `path`, `belief` and `search`
 * frame the page's WebSocket received, as the dashboard forwarded them from the agent. */
async function signIn(role, viewport = { width: 1280, height: 800 }) {
  const context = await browser.newContext({ viewport, hasTouch: true });
  const page = await context.newPage();
  page.setDefaultTimeout(15000);
  const frames = { path: [], belief: [], search: [] };
  page.on("websocket", (ws) => ws.on("framereceived", (f) => {
    const m = JSON.parse(f.payload);
    if (m.type === "msg" && frames[m.topic]) frames[m.topic].push(m);
  }));
  page.frames = frames;
  await page.goto(dashUrl);
  await page.fill("#login-user", creds[role][0]);
  await page.fill("#login-password", creds[role][1]);
  await page.click("#login-submit");
  await page.waitForSelector("#app:not([hidden])");
  await page.waitForSelector('.chip[data-chair="chair-1"]');
  await page.waitForFunction(() => window.__dash.data && window.__dash.data.map && window.__dash.data.state && window.__dash.data.goals.length > 0);
  return page;
}

async function pressDrag(page, [x, y], dxPx, dyPx) {
  const [px, py] = await page.evaluate(([x, y]) => window.__dash.worldToScreen(x, y), [x, y]);
  await page.mouse.move(px, py);
  await page.mouse.down();
  for (let i = 1; i <= 5; i++) await page.mouse.move(px + (dxPx * i) / 5, py + (dyPx * i) / 5);
  await page.mouse.up();
}

// The belief's colour map (as record/rerun.rs's `heat_color` draws it, and the page): a value
// 0..=254 (linear in p / p_max) from dark purple through red and orange to yellow, more opaque
// where likelier; 255 (outside the belief's support) transparent.
const BELIEF_COLOURS = [[40, 11, 84], [120, 28, 109], [200, 60, 70], [245, 140, 30], [250, 230, 90]];
/** The colour of belief value `v` drawn at 75 % of its opacity over `under` ([r, g, b, …]). */
function beliefOver(v, under) {
  if (v === 255) return under.slice(0, 3);
  const x = (v / 254) * (BELIEF_COLOURS.length - 1), i = Math.min(Math.floor(x), BELIEF_COLOURS.length - 2), f = x - i;
  const a = (0.75 * Math.round(70 + (150 * v) / 254)) / 255;
  return [0, 1, 2].map((k) => a * Math.round(BELIEF_COLOURS[i][k] + f * (BELIEF_COLOURS[i + 1][k] - BELIEF_COLOURS[i][k])) + (1 - a) * under[k]);
}

const pose = (page) => page.evaluate(() => window.__dash.data.state.pose);
let clinician;

test("a wrong password is refused on the sign-in form", async () => {
  const context = await browser.newContext();
  const page = await context.newPage();
  await page.goto(dashUrl);
  await page.fill("#login-user", creds.clinician[0]);
  await page.fill("#login-password", "not-the-password");
  await page.click("#login-submit");
  await until("the sign-in error", 10, async () => (await page.textContent("#login-error")).includes("wrong user name or password"));
  assert.equal(await page.isHidden("#app"), true);
  await context.close();
});

test("the page comes over HTTPS from the test CA, with HSTS and a Secure session cookie", async () => {
  const context = await browser.newContext();
  const page = await context.newPage();
  const response = await page.goto(dashUrl);
  assert.ok(dashUrl.startsWith("https://"), dashUrl);
  assert.equal(response.status(), 200);
  const security = await response.securityDetails();
  assert.ok(security && /TLS/.test(security.protocol), JSON.stringify(security));
  assert.match(response.headers()["strict-transport-security"] || "", /max-age=\d+/);
  await page.fill("#login-user", creds.viewer[0]);
  await page.fill("#login-password", creds.viewer[1]);
  await page.click("#login-submit");
  await page.waitForSelector("#app:not([hidden])");
  const cookie = (await context.cookies()).find((c) => c.name === "wheelchair_session");
  assert.ok(cookie && cookie.secure && cookie.httpOnly && cookie.sameSite === "Strict", JSON.stringify(cookie));
  await context.close();
});

test("a clinician signs in and sees the chair move in collaborative mode", async () => {
  clinician = await signIn("clinician");
  assert.equal(await page_text(clinician, "#who-role"), "clinician");
  const start = await pose(clinician);
  await until("the chair to move 0.2 m", 30, async () => { const p = await pose(clinician); return Math.hypot(p[0] - start[0], p[1] - start[1]) > 0.2; });
  await until("the mode badge to say collaborative", 10, async () => (await page_text(clinician, "#mode-badge")) === "collaborative");
  await clinician.screenshot({ path: path.join(ARTEFACTS, "main-view.png") });
});

async function page_text(page, sel) { return (await page.textContent(sel)).trim(); }

test("the path drawn is the one the agent published, to the likeliest goal; the page plans none", async () => {
  // the page holds and draws the `path` frame of some tick as it came from the agent
  const held = await until("the page to draw the path it holds", 15, () => clinician.evaluate(() => {
    const S = window.__dash, p = S.data.path;
    return p && p.goal && p.points.length > 1 && S.drawnPath && S.drawnPath.tick === p.tick && { path: p, drawn: S.drawnPath.points };
  }));
  const frame = clinician.frames.path.find((m) => m.msg.tick === held.path.tick && m.chair === "chair-1");
  assert.ok(frame, `no path frame of tick ${held.path.tick} among ${clinician.frames.path.length}`);
  assert.deepEqual(held.path, frame.msg);
  assert.deepEqual(held.drawn, frame.msg.points);
  assert.equal(frame.msg.kind, "predicted");
  const sizes = clinician.frames.path.map((m) => JSON.stringify(m.msg).length);
  console.log(`# path: ${clinician.frames.path.length} frames, ${Math.max(...sizes)} bytes at most, ${Math.max(...clinician.frames.path.map((m) => m.msg.points.length))} points at most`);
  // published with the belief of the same tick: it leads to that belief's likeliest goal
  const belief = clinician.frames.belief.find((m) => m.msg.tick === held.path.tick && m.chair === "chair-1");
  assert.ok(belief, `no belief frame of tick ${held.path.tick}`);
  assert.equal(frame.msg.goal, belief.msg.predicted_goal);
  // the page draws what it is given: a path fed in is stroked on the canvas, solid when followed
  const purple = await clinician.evaluate(() => {
    const S = window.__dash, t = S.data.path.tick;
    window.__dashMessage({ type: "msg", chair: S.watched, topic: "path", msg: { t: 0, tick: t, goal: "window", kind: "followed", reaches_goal: true, length_m: 4, points: [[0.5, 0.5], [4.5, 0.5]] } });
    window.__dashDraw();
    const c = document.getElementById("map"), g = c.getContext("2d"), r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    let hits = 0;
    for (let x = 1; x <= 4; x += 0.25) {
      const [px, py] = S.worldToScreen(x, 0.5), [r0, g0, b0] = g.getImageData(Math.round((px - r.left) * dpr), Math.round((py - r.top) * dpr), 1, 1).data;
      hits += Math.abs(r0 - 0x82) < 30 && Math.abs(g0 - 0x50) < 30 && Math.abs(b0 - 0xdf) < 30 ? 1 : 0;
    }
    return hits;
  });
  assert.ok(purple >= 10, `the fed path is purple at ${purple} of 13 points along it`);
  // no path planning of its own left in the page
  const source = await clinician.evaluate(async () => (await fetch("/app.js")).text());
  assert.equal(await clinician.evaluate(() => typeof window.planPath), "undefined");
  assert.doesNotMatch(source, /planPath|A\*|heap/);
  await clinician.screenshot({ path: path.join(ARTEFACTS, "path.png") });
});

test("a goal placed by press-drag appears with a belief, facing the drag", async () => {
  await clinician.click("#place");
  await clinician.fill("#goal-name", "bench");
  await pressDrag(clinician, [4.5, 1.2], 0, -80); // drag up the screen: facing +y (π/2)
  await until("the reply", 10, async () => (await clinician.getAttribute("#toast", "data-kind")) === "accepted");
  await until("the goal in the list with a belief", 15, async () => {
    const pct = await clinician.$eval('#goal-list [data-goal="bench"] .pct', (e) => e.textContent).catch(() => "");
    return /\d+ %/.test(pct);
  });
  const g = await clinician.evaluate(() => window.__dash.data.goals.find((g) => g.id === "bench"));
  assert.ok(Math.abs(g.pose[0] - 4.5) < 0.1 && Math.abs(g.pose[1] - 1.2) < 0.1, JSON.stringify(g));
  assert.ok(Math.abs(g.pose[2] - Math.PI / 2) < 0.05, `heading ${g.pose[2]}, expected π/2`);
  await clinician.screenshot({ path: path.join(ARTEFACTS, "goal-placed.png") });
});

test("a goal inside a wall shows the agent's reason and changes nothing", async () => {
  const before = await clinician.evaluate(() => window.__dash.data.goals.length);
  await clinician.click("#place");
  await clinician.fill("#goal-name", "in-wall");
  await pressDrag(clinician, [6.0, 1.5], 60, 0);
  await until("the refusal", 10, async () => (await clinician.getAttribute("#toast", "data-kind")) === "refused");
  const text = await page_text(clinician, "#toast");
  assert.match(text, /refused — .*obstacle/, text);
  assert.equal(await clinician.evaluate(() => window.__dash.data.goals.length), before);
  await clinician.screenshot({ path: path.join(ARTEFACTS, "bad-goal.png") });
});

test("switching to autonomous shows the new mode on the page", async () => {
  await clinician.click('#goal-list [data-goal="bench"]');
  await clinician.click('#modes [data-mode="autonomous"]');
  await until("the mode badge to say autonomous", 10, async () => (await page_text(clinician, "#mode-badge")) === "autonomous");
  await until("the mode change in the events", 10, async () => (await page_text(clinician, "#events")).includes("→ autonomous"));
  // the path the chair follows now, to the chosen goal
  await until("a followed path to the bench", 10, () => clinician.frames.path.some((m) => m.chair === "chair-1" && m.msg.kind === "followed" && m.msg.goal === "bench" && m.msg.points.length > 1));
});

test("stop brings the chair to rest and holds it", async () => {
  await until("the chair to drive in autonomous mode", 20, async () => Math.abs(await clinician.evaluate(() => window.__dash.data.state.velocity[0])) > 0.05);
  await clinician.click("#stop");
  await until("the mode badge to say stopped", 10, async () => (await page_text(clinician, "#mode-badge")) === "stopped");
  await until("the chair to come to rest", 10, async () => {
    const v = await clinician.evaluate(() => window.__dash.data.state.velocity);
    return Math.abs(v[0]) < 0.005 && Math.abs(v[1]) < 0.005;
  });
  const rest = await clinician.evaluate(() => window.__dash.data.state);
  const later = await until("1 s more of the chair's telemetry", 10, async () => {
    const s = await clinician.evaluate(() => window.__dash.data.state);
    return s.t >= rest.t + 1.0 && s;
  });
  const moved = Math.hypot(later.pose[0] - rest.pose[0], later.pose[1] - rest.pose[1]);
  assert.ok(moved < 0.01, `the chair moved ${moved} m in the second after coming to rest`);
  assert.equal(later.mode, "stopped");
  await clinician.screenshot({ path: path.join(ARTEFACTS, "stopped.png") });
});

test("a viewer's goal is refused on the page and at the API", async () => {
  const viewer = await signIn("viewer");
  assert.equal(await page_text(viewer, "#who-role"), "viewer");
  const before = await viewer.evaluate(() => window.__dash.data.goals.map((g) => g.id).join(","));
  await viewer.click("#place");
  await pressDrag(viewer, [4.5, 2.5], 50, 0);
  await until("the refusal", 10, async () => (await viewer.getAttribute("#toast", "data-kind")) === "refused");
  assert.match(await page_text(viewer, "#toast"), /viewer: only a clinician/);
  const api = await viewer.evaluate(async () => {
    const r = await fetch("/api/chairs/chair-1/goals", { method: "POST", headers: { "Content-Type": "application/json", "X-CSRF-Token": window.__dash.me.csrf }, body: JSON.stringify({ op: "add", id: "sneaky", pose: [4.5, 2.5, 0] }) });
    return { status: r.status, body: await r.json() };
  });
  assert.equal(api.status, 403, JSON.stringify(api));
  assert.match(api.body.error, /viewer/);
  const after = await viewer.evaluate(() => window.__dash.data.goals.map((g) => g.id).join(","));
  assert.equal(after, before);
  await viewer.screenshot({ path: path.join(ARTEFACTS, "viewer-refused.png") });
  await viewer.context().close();
});

test("repeated events are one row with a count and a time span", async () => {
  const page = await signIn("viewer");
  // the same words three times in a row, then something else, then the first again: three
  // rows (read in the same task, so no live event comes between)
  const [top, second, third] = await page.evaluate(() => {
    const send = (t, msg) => window.__dashMessage({ type: "msg", chair: window.__dash.watched, topic: "events", msg: { t, ...msg } });
    send(1000.0, { event: "intervention", intervention: "slow", reason: "obstacle_ahead", message: "obstacle ahead: slowing" });
    send(1000.4, { event: "intervention", intervention: "slow", reason: "obstacle_ahead", message: "obstacle ahead: slowing", duration_s: 0.4 });
    send(1000.9, { event: "intervention", intervention: "slow", reason: "obstacle_ahead", message: "obstacle ahead: slowing" });
    send(1001.0, { event: "some_future_event", message: "a kind this page has never seen" });
    send(1002.0, { event: "intervention", intervention: "slow", reason: "obstacle_ahead", message: "obstacle ahead: slowing" });
    return [...document.querySelectorAll("#events li")].slice(0, 3).map((li) => li.textContent);
  });
  assert.match(top, /^1002\.0 sobstacle ahead: slowing$/, top);
  assert.equal(second, "1001.0 sa kind this page has never seen");
  assert.equal(third, "1000.0–1000.9 sobstacle ahead: slowing×3");
  await page.screenshot({ path: path.join(ARTEFACTS, "grouped-events.png") });
  await page.context().close();
});

test("signing out closes the session's live view in every tab at once", async () => {
  const first = await signIn("viewer");
  const second = await first.context().newPage();
  await second.goto(dashUrl);
  await second.waitForSelector("#app:not([hidden])");
  await until("the second tab's WebSocket", 10, () => second.evaluate(() => window.__dash.ws && window.__dash.ws.readyState === 1));
  await first.click("#logout");
  await until("the second tab to show the sign-in form", 5, async () => !(await second.isHidden("#login")));
  assert.match(await page_text(second, "#login-error"), /signed out/);
  await first.context().close();
});

test("frame rate with 4 live chairs", async () => {
  await Promise.all(["chair-2", "chair-3", "chair-4"].map((id) => agent(id)));
  await until("4 chairs in the list", 30, async () => (await clinician.$$(".chip")).length === 4);
  await clinician.click('.chip[data-chair="chair-2"]');
  await clinician.waitForFunction(() => window.__dash.data && window.__dash.data.map && window.__dash.data.state);
  // redraw on every animation frame (not only when a message made the view dirty), so the
  // count is what the page can draw while 4 chairs stream, not the message rate
  const m = await clinician.evaluate(async () => {
    const S = window.__dash; S.continuous = true;
    const f0 = S.stats.frames, m0 = S.stats.msgs, t0 = performance.now();
    let worst = 0, sum = 0, n = 0, last = -1;
    const probe = () => { if (S.stats.frames !== last) { last = S.stats.frames; worst = Math.max(worst, S.stats.drawMs); sum += S.stats.drawMs; n++; } };
    const id = setInterval(probe, 20);
    await new Promise((r) => setTimeout(r, 5000)); // the measurement window
    clearInterval(id); S.continuous = false;
    const s = (performance.now() - t0) / 1000;
    return { fps: (S.stats.frames - f0) / s, msgsPerS: (S.stats.msgs - m0) / s, meanDrawMs: sum / Math.max(1, n), worstDrawMs: worst };
  });
  console.log(`# fps with 4 chairs live: ${m.fps.toFixed(1)} frames/s, ${m.msgsPerS.toFixed(0)} WebSocket messages/s, draw ${m.meanDrawMs.toFixed(1)} ms mean, ${m.worstDrawMs.toFixed(1)} ms worst`);
  fs.writeFileSync(path.join(ARTEFACTS, "fps.json"), JSON.stringify(m, null, 2));
  await clinician.screenshot({ path: path.join(ARTEFACTS, "four-chairs.png") });
  assert.ok(m.fps >= 20, `page frame rate ${m.fps.toFixed(1)} fps < 20`);
});

// A 10-inch tablet (1024 × 600) and a 13-inch one (1280 × 800), both ways up, with 4 chairs
// live: everything a clinician works with is on the screen at once, the page does not scroll,
// and no chip, button or number is cut.
for (const [width, height] of [[1024, 600], [600, 1024], [1280, 800], [800, 1280]]) {
  test(`tablet layout at ${width} × ${height}: nothing scrolls, nothing is cut`, async () => {
    const page = await signIn("clinician", { width, height });
    await until("4 chairs, the goals with their belief, the commands and events", 20, () => page.evaluate(() => {
      const S = window.__dash, d = S.data;
      return document.querySelectorAll(".chip").length === 4 && d.belief && d.goals.length > 0
        && document.querySelectorAll("#goal-list li").length === d.goals.length
        && document.getElementById("num-v").textContent !== "" && document.querySelectorAll("#events li").length >= 3;
    }));
    const layout = await page.evaluate(() => {
      const box = (e) => { const r = e.getBoundingClientRect(); return { left: r.left, top: r.top, right: r.right, bottom: r.bottom, width: r.width, height: r.height }; };
      const named = (sel) => [...document.querySelectorAll(sel)].map((e, i) => ({ what: `${sel}[${i}]`, box: box(e), cut: e.scrollWidth > e.clientWidth + 1 ? `${e.scrollWidth} > ${e.clientWidth}` : "" }));
      const list = document.getElementById("goal-list").getBoundingClientRect();
      return {
        inner: [innerWidth, innerHeight],
        scroll: [document.documentElement.scrollWidth, document.documentElement.scrollHeight],
        shown: [
          ...named("#map"), ...named("#stop"), ...named("#modes button"), ...named("#goal-list li"),
          ...named("#goal-list .rm"), ...named("#bar-v"), ...named("#bar-w"), ...named("#num-v"), ...named("#num-w"),
          ...named(".panel.grow"), ...named("#events li:nth-child(-n+2)"), ...named("#place"), ...named("#zoom-fit"), ...named(".chip"),
        ],
        chips: named(".chip, .chip b, .chip span"),
        goalsInList: [...document.querySelectorAll("#goal-list li")].every((li) => { const r = li.getBoundingClientRect(); return r.top >= list.top - 1 && r.bottom <= list.bottom + 1; }),
        // the two latest events in view in their list (older ones may scroll inside it)
        latestInList: [...document.querySelectorAll("#events li:nth-child(-n+2)")].every((li) => { const r = li.getBoundingClientRect(), l = document.getElementById("events").getBoundingClientRect(); return r.top >= l.top - 1 && r.bottom <= l.bottom + 1; }),
      };
    });
    // the most the panel is made for, whatever the run's events were: the two latest of two
    // lines each (their words made longer until each wraps once, then put back)
    const twoLinesInList = await page.evaluate(() => {
      const list = document.getElementById("events"), rows = [...list.querySelectorAll("li:nth-child(-n+2)")];
      // the lines a row's words take: their line boxes (the span's own box stretches to the row)
      const lines = (m) => { const r = document.createRange(); r.selectNodeContents(m); return new Set([...r.getClientRects()].map((b) => Math.round(b.top))).size; };
      const was = rows.map((li) => li.querySelector(".m").textContent);
      for (const li of rows) {
        const m = li.querySelector(".m");
        while (lines(m) < 2 && m.textContent.length < 400) m.textContent += " and then";
      }
      const l = list.getBoundingClientRect();
      const fit = rows.every((li) => { const r = li.getBoundingClientRect(); return r.top >= l.top - 1 && r.bottom <= l.bottom + 1; });
      rows.forEach((li, i) => { li.querySelector(".m").textContent = was[i]; });
      return fit;
    });
    await page.screenshot({ path: path.join(ARTEFACTS, `tablet-${width}x${height}.png`) });
    const [w, h] = layout.inner;
    assert.ok(layout.scroll[0] <= w && layout.scroll[1] <= h, `the document scrolls: ${layout.scroll} in ${layout.inner}`);
    const outside = layout.shown.filter(({ box: b }) => b.left < 0 || b.top < 0 || b.right > w + 0.5 || b.bottom > h + 0.5 || b.width < 1 || b.height < 1);
    assert.deepEqual(outside.map((o) => `${o.what} ${JSON.stringify(o.box)}`), [], "elements outside the viewport");
    const cut = [...layout.shown, ...layout.chips].filter((o) => o.cut);
    assert.deepEqual(cut.map((o) => `${o.what}: ${o.cut}`), [], "elements whose text is cut");
    assert.ok(layout.goalsInList, "every goal is in view in its list, none scrolled away");
    assert.ok(layout.latestInList, "the two latest events are in view in their list");
    assert.ok(twoLinesInList, "the two latest events, of two lines each, are in view in their list");
    const map = layout.shown.find((o) => o.what === "#map[0]").box, events = layout.shown.find((o) => o.what === ".panel.grow[0]").box;
    assert.ok(map.width >= 300 && map.height >= 250, `the map is ${map.width} × ${map.height}`);
    assert.ok(events.height >= 100, `the events panel is ${events.height} px high`);
    await page.context().close();
  });
}

// Issue 14: a chair that does not know the office builds its map as it drives; the agent sends
// `map` again as it grows and the page redraws the static layer from each new version, at its
// own size and origin, while the view's world coordinates stay (a goal placed by touch lands
// where it was pressed). Runs last: a fifth chair would change the tablet tests' four chips.
test("a chair building its map: the drawn map grows and touch still places goals in the world", async () => {
  await agent("chair-map", "config/scenarios/mapping_1_unknown_office.toml");
  await until("the mapping chair in the list", 30, async () => (await clinician.$$('.chip[data-chair="chair-map"]')).length === 1);
  await clinician.click('.chip[data-chair="chair-map"]');
  // what the page drew: the version and geometry it marks on the canvas, and the known cells
  // of the static layer's image (pixels that are not the unknown grey)
  const drawn = () => clinician.evaluate(() => {
    const S = window.__dash, c = document.getElementById("map"), img = S.data && S.data.mapImg;
    if (!img || !c.dataset.mapVersion) return null;
    const px = img.getContext("2d").getImageData(0, 0, img.width, img.height).data;
    let known = 0;
    for (let i = 0; i < px.length; i += 4) if (!(px[i] === 201 && px[i + 1] === 206 && px[i + 2] === 212)) known++;
    return { version: +c.dataset.mapVersion, geometry: c.dataset.mapGeometry, known };
  });
  const first = await until("a map drawn for the mapping chair", 20, drawn);
  const later = await until("a newer, larger map drawn", 30, async () => { const d = await drawn(); return d && d.version > first.version && d.known > first.known && d; });
  console.log(`# built map on the page: v${first.version} ${first.geometry} ${first.known} known cells → v${later.version} ${later.geometry} ${later.known} known cells`);
  await clinician.screenshot({ path: path.join(ARTEFACTS, "built-map.png") });
  // the page's own drawing of the map: the built map's wall cells are dark on the canvas
  // (most of them: the laser's points and the chair are drawn over some)
  const walls = await clinician.evaluate(() => {
    const S = window.__dash, m = S.data.map, g = m.geometry, cells = atob(m.cells_base64);
    const c = document.getElementById("map"), ctx = c.getContext("2d"), r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    window.__dashDraw();
    let seen = 0, dark = 0;
    for (let iy = 0; iy < g.height && seen < 200; iy++) for (let ix = 0; ix < g.width && seen < 200; ix++) {
      const v = cells.charCodeAt(iy * g.width + ix);
      if (v === 255 || v < 65) continue;
      const x = g.origin[0] + (ix + 0.5) * g.resolution_m, y = g.origin[1] + (iy + 0.5) * g.resolution_m;
      const [px, py] = S.worldToScreen(x, y), sx = Math.round((px - r.left) * dpr), sy = Math.round((py - r.top) * dpr);
      if (sx < 0 || sy < 0 || sx >= c.width || sy >= c.height) continue;
      const [r0, g0, b0] = ctx.getImageData(sx, sy, 1, 1).data;
      seen++; dark += g0 < 150 ? 1 : 0; // dark, or red with the costmap or a laser point over it
    }
    return { seen, dark };
  });
  assert.ok(walls.seen >= 20 && walls.dark >= 0.8 * walls.seen, `dark wall cells on the canvas: ${JSON.stringify(walls)}`);
  // a goal placed by touch after the map changed lands where it was pressed, in the map frame
  await clinician.click("#place");
  await clinician.fill("#goal-name", "built");
  await pressDrag(clinician, [3.0, 3.0], 60, 0);
  await until("the reply", 10, async () => (await clinician.getAttribute("#toast", "data-kind")) === "accepted");
  const g = await until("the goal in the set", 10, () => clinician.evaluate(() => window.__dash.data.goals.find((g) => g.id === "built")));
  assert.ok(Math.abs(g.pose[0] - 3.0) < 0.1 && Math.abs(g.pose[1] - 3.0) < 0.1 && Math.abs(g.pose[2]) < 0.05, JSON.stringify(g));
});

// Also after the layouts above (their 4 chairs): a chair searching for an object
// (explore mode, issue 14) draws its belief as a heat map over the map, the next pose it drives
// to and its search's state beside the mode, from the `search` frames the agent published.
test("a chair in explore mode: the belief heat map over the map, the next pose and the search's state", async () => {
  await agent("chair-5", "config/scenarios/explore_1_find_in_rooms.toml");
  await until("chair-5 in the list", 30, async () => (await clinician.$$('.chip[data-chair="chair-5"]')).length === 1);
  await clinician.click('.chip[data-chair="chair-5"]');
  await clinician.waitForFunction(() => window.__dash.watched === "chair-5" && window.__dash.data.map && window.__dash.data.state);
  // the heat map and the next pose of the newest `search` frame, drawn
  const held = await until("the heat map and the next pose drawn", 30, () => clinician.evaluate(() => {
    const S = window.__dash, s = S.data.search, c = document.getElementById("map");
    return s && s.next_pose && S.drawnSearch && S.drawnSearch.tick === s.tick && S.drawnSearch.heat
      && c.dataset.searchHeat === String(s.tick) && c.dataset.searchNext === s.next_pose.slice(0, 2).join(",") && { search: s };
  }));
  const frame = clinician.frames.search.find((m) => m.chair === "chair-5" && m.msg.tick === held.search.tick);
  assert.ok(frame, `no search frame of tick ${held.search.tick} among ${clinician.frames.search.length}`);
  assert.deepEqual(held.search, frame.msg);
  const ticks = clinician.frames.search.filter((m) => m.chair === "chair-5").map((m) => m.msg.t);
  for (let i = 1; i < ticks.length; i++) assert.ok(ticks[i] - ticks[i - 1] >= 1 - 1e-6, `search frames at ${ticks}`);
  // the search's state beside the mode
  await until("the mode badge to say explore", 10, async () => (await page_text(clinician, "#mode-badge")) === "explore");
  await until("the search's state", 10, async () => /^Searching \(pomdp\) · next pose \(/.test(await page_text(clinician, "#search-state")));
  assert.equal(await clinician.isVisible("#belief-layer"), true);
  await clinician.screenshot({ path: path.join(ARTEFACTS, "explore.png") });
  // the heat map drawn is the belief of the frame drawn, whatever that belief is by the time
  // it is read: the right-hand room, not yet seen, is the likeliest only until the detector
  // reports something from the left room (a false alarm, at about 6 s of this chair's seeded
  // run, makes the cells it saw the likeliest for a while). So each point of the right-hand
  // room (free cells, in the belief's support; at the centre of the belief's cell) is read in
  // the same task as the frame drawn, with the frame's value there. Without the heat map (the
  // Belief toggle) it is the map's white; with it, the belief's colour of that value
  // (BELIEF_COLOURS) at 75 % over that white, and warm where the frame has it among the likeliest
  const sample = () => clinician.evaluate(() => {
    const S = window.__dash, c = document.getElementById("map"), g = c.getContext("2d"), r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    window.__dashDraw();
    const s = S.data.search, geo = s.geometry, heat = atob(s.heat_base64), points = [];
    for (let x = 8; x <= 11; x += 0.5) for (let y = 1.5; y <= 5.5; y += 0.5) {
      const ix = Math.floor((x - geo.origin[0]) / geo.resolution_m + 1e-6), iy = Math.floor((y - geo.origin[1]) / geo.resolution_m + 1e-6);
      const [px, py] = S.worldToScreen(geo.origin[0] + (ix + 0.5) * geo.resolution_m, geo.origin[1] + (iy + 0.5) * geo.resolution_m);
      points.push({ at: [x, y], value: heat.charCodeAt(iy * geo.width + ix), px: [...g.getImageData(Math.round((px - r.left) * dpr), Math.round((py - r.top) * dpr), 1, 1).data] });
    }
    return { search: s, drawn: S.drawnSearch, points };
  });
  const shown = await sample();
  const drawnFrame = clinician.frames.search.find((m) => m.chair === "chair-5" && m.msg.tick === shown.search.tick);
  assert.ok(drawnFrame, `no search frame of tick ${shown.search.tick} among ${clinician.frames.search.length}`);
  assert.deepEqual(shown.search, drawnFrame.msg);
  assert.ok(shown.drawn && shown.drawn.tick === shown.search.tick && shown.drawn.heat, `drawn: ${JSON.stringify(shown.drawn)}`);
  await clinician.click("#belief-layer");
  assert.equal(await clinician.getAttribute("#belief-layer", "aria-pressed"), "false");
  const hidden = await sample();
  assert.equal(await clinician.evaluate(() => document.getElementById("map").dataset.searchHeat), "");
  const what = (list) => `tick ${shown.search.tick}, values ${[...new Set(shown.points.map((p) => p.value))].join(" ")}: ${JSON.stringify(list.slice(0, 4))}`;
  assert.deepEqual(shown.points.filter((p) => p.value === 255), [], "points of the right-hand room outside the belief's support");
  const white = hidden.points.filter((p) => p.px[0] > 240 && p.px[1] > 240 && p.px[2] > 240).length;
  assert.ok(white >= hidden.points.length * 0.8, `map alone at ${white} of ${hidden.points.length} points: ${JSON.stringify(hidden.points.slice(0, 4))}`);
  const expected = shown.points.map((p, i) => beliefOver(p.value, hidden.points[i].px));
  const off = shown.points.filter((p, i) => p.px.slice(0, 3).some((v, k) => Math.abs(v - expected[i][k]) > 10));
  assert.ok(off.length <= shown.points.length * 0.2, `heat map as its values at ${shown.points.length - off.length} of ${shown.points.length} points (${what(off.map((p) => ({ ...p, expected: expected[shown.points.indexOf(p)].map(Math.round) })))})`);
  const likeliest = shown.points.filter((p) => p.value >= 200), warm = likeliest.filter(({ px: [r, , b] }) => r > 200 && b < 170).length;
  assert.ok(warm >= likeliest.length * 0.8, `warm at ${warm} of the ${likeliest.length} likeliest points (${what(likeliest)})`);
  console.log(`# heat map of tick ${shown.search.tick} as its values at ${shown.points.length - off.length} of ${shown.points.length} points, ${likeliest.length} of them among the likeliest`);
  await clinician.click("#belief-layer");
  // the next pose marker: a search fed in with a pose in the empty right-hand room is a magenta
  // diamond there
  const magenta = await clinician.evaluate((s) => {
    const S = window.__dash;
    window.__dashMessage({ type: "msg", chair: S.watched, topic: "search", msg: { ...s, next_pose: [9.5, 3.5, 0] } });
    window.__dashDraw();
    const c = document.getElementById("map"), g = c.getContext("2d"), r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const [px, py] = S.worldToScreen(9.5, 3.5);
    return [...g.getImageData(Math.round((px - r.left) * dpr), Math.round((py - r.top) * dpr), 1, 1).data];
  }, held.search);
  assert.ok(Math.abs(magenta[0] - 0xd6) < 30 && Math.abs(magenta[1] - 0x33) < 30 && Math.abs(magenta[2] - 0x84) < 30, `next pose pixel ${magenta}`);
});
