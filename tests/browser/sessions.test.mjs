// End-to-end tests of the Sessions view (issue 13) in headless Chromium (Debian's chromium,
// driven by playwright-core): a Zenoh router, a simulated chair keeping its sessions on board
// (`wheelchair agent --sim … --sessions DIR`) and `wheelchair-dashboard`, all on loopback over
// plain TCP and HTTP (the TLS set-up is dashboard.test.mjs's). A clinician starts a session on
// the page, the simulated chair drives, the session ends, is listed with its metrics, is
// replayed and scrubbed to an intervention, and its .rrd is downloaded and read back with the
// `rerun` command line; a viewer replays but cannot export. Every wait polls with a deadline.
// Screenshots go to tests/browser/artefacts/ (gitignored).
//
//   WHEELCHAIR_BIN, DASHBOARD_BIN  the binaries (default: $CARGO_TARGET_DIR or ../../target, /debug/)
//   CHROMIUM                       the browser (default /usr/bin/chromium)
//   RERUN_CLI                      the `rerun` tool (default `rerun`; pip install rerun-sdk==0.36.3)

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
const RERUN = process.env.RERUN_CLI || "rerun";
const ARTEFACTS = path.join(here, "artefacts");
// a scenario with people and narrow passages: the chair is slowed or stopped now and then
const SCENARIO = "config/scenarios/demo_collaborative.toml";

for (const [what, file] of [["wheelchair", WHEELCHAIR], ["wheelchair-dashboard", DASHBOARD], ["chromium", CHROMIUM]]) {
  if (!fs.existsSync(file)) throw new Error(`${what} not found at ${file}`);
}

const { start, stopAll } = processes(root);
let tmp, dashUrl, browser, store, clinician;
const creds = { clinician: ["clara", "clinician-" + Math.random().toString(36).slice(2)], viewer: ["victor", "viewer-" + Math.random().toString(36).slice(2)] };
const shared = {}; // what one test leaves for the next: the session's id, its JSONL

// Sessions of driver P-202 over four weeks, kept in the store before the agent starts (as the
// agent leaves them: closed, with their summary): uneven gaps, so that a plot by index and a
// plot by date differ; the second has no tick lines, so no SPEC §14 metrics and no distance.
const P202 = [
  { id: "20261102-090000", ms: Date.UTC(2026, 10, 2, 9, 0, 0), purpose: "WST task 1", ratio: 0.41, perMin: 31.5, entropy: 38, stops: 6, dist: 120, ivs: 9 },
  { id: "20261109-091500", ms: Date.UTC(2026, 10, 9, 9, 15, 0), purpose: "kitchen practice", ratio: null, perMin: null, entropy: null, stops: 0, dist: 0, ivs: 0 },
  { id: "20261130-100000", ms: Date.UTC(2026, 10, 30, 10, 0, 0), purpose: "WST task 3", ratio: 0.62, perMin: 22.0, entropy: 24, stops: 2, dist: 150, ivs: 3 },
];
function seedP202(dir) {
  for (const s of P202) {
    const metrics = s.ratio == null ? null : {
      time_spent_s: 600, time_optimal_s: 600 * s.ratio, time_ratio: s.ratio, collisions: 0, collision_ticks: 0, hard_stops: s.stops,
      fights: 1, stalls: 0, inputs: Math.round(s.perMin * 10), inputs_per_min: s.perMin, alpha_run: [0.1, 0.1], alpha: [0.1, 0.1],
      alpha_source: "run", entropy: [s.entropy / 100, s.entropy / 100], entropy_pct: s.entropy, error_bins: [Array(9).fill(0), Array(9).fill(0)],
      neglect_rate: 0.1, secondary_tasks: 2, secondary_tasks_per_min: 0.2, prediction_accuracy: 0.8, prediction_accuracy_by_decile: Array(10).fill(null),
      joystick_samples: 6000,
    };
    const summary = {
      duration_s: metrics ? 600 : 0, ticks: metrics ? 30000 : 0, distance_m: s.dist, time_in_mode_s: metrics ? { collaborative: 600 } : {},
      interventions_by_reason: s.ivs ? { narrow_passage: s.ivs - s.stops, obstacle: s.stops } : {}, collisions: 0, hard_stops: s.stops, metrics, ignored_lines: 0,
    };
    const meta = { version: 1, id: s.id, chair: "chair-1", driver: "P-202", purpose: s.purpose, notes: "", started_unix_ms: s.ms,
      ended_unix_ms: s.ms + 600e3, pinned: true, state: "ended", end_reason: "request", dropped_lines: 0, summary };
    fs.mkdirSync(path.join(dir, s.id), { recursive: true });
    fs.writeFileSync(path.join(dir, s.id, "session.json"), JSON.stringify(meta, null, 2));
    fs.writeFileSync(path.join(dir, s.id, "session.jsonl"), `{"t":0.0,"event":"start","scenario":"chair-1","seed":0,"mode":"manual","max_speed_mps":1.0,"dead_band":0.1}\n`);
  }
}

async function until(what, secs, fn) {
  const deadline = Date.now() + secs * 1000;
  let last;
  for (;;) {
    try { last = await fn(); if (last) return last; } catch (e) { last = e; }
    if (Date.now() > deadline) throw new Error(`timed out after ${secs} s waiting for ${what} (last: ${last})`);
    await new Promise((r) => setTimeout(r, 100)); // polling interval, not synchronisation
  }
}



function zenohConfig(name, config) {
  const file = path.join(tmp, `zenoh-${name}.json5`);
  fs.writeFileSync(file, JSON.stringify({ scouting: { multicast: { enabled: false } }, ...config }));
  return file;
}

before(async () => {
  fs.mkdirSync(ARTEFACTS, { recursive: true });
  tmp = fs.mkdtempSync(path.join(os.tmpdir(), "sessions-e2e-"));
  store = path.join(tmp, "sessions");
  seedP202(store);
  const hash = (pw) => execFileSync(DASHBOARD, ["hash-password"], { input: pw + "\n" }).toString().trim();
  fs.writeFileSync(path.join(tmp, "dashboard.toml"), [
    `audit_log = ${JSON.stringify(path.join(tmp, "audit.jsonl"))}`,
    // chunks of 64 KiB: every file of the session takes several
    "session_chunk_bytes = 65536",
    ...Object.entries(creds).map(([role, [name, pw]]) => `[[users]]\nname = "${name}"\nrole = "${role}"\npassword_hash = "${hash(pw)}"`),
  ].join("\n") + "\n");
  const port = await freePort(), endpoint = `tcp/127.0.0.1:${port}`;
  await start("router", WHEELCHAIR, ["router", "--zenoh-config", zenohConfig("router", { mode: "router", listen: { endpoints: [endpoint] } })], /running/);
  const client = (name) => zenohConfig(name, { mode: "client", connect: { endpoints: [endpoint] } });
  await start("agent", WHEELCHAIR, ["agent", "--sim", SCENARIO, "--chair-id", "chair-1", "--zenoh-config", client("agent"), "--sessions", store], /running/);
  const d = await start("dashboard", DASHBOARD, ["--bind", "127.0.0.1:0", "--config", path.join(tmp, "dashboard.toml"), "--zenoh-config", client("dashboard")], /dashboard listening on (http:\/\/\S+)/);
  dashUrl = d.match[1];
  browser = await chromium.launch({
    executablePath: CHROMIUM, headless: true, timeout: 60000,
    args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  clinician = await signIn("clinician");
});

after(async () => {
  if (browser) await browser.close();
  stopAll();
  if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
});

async function signIn(role, viewport = { width: 1280, height: 800 }) {
  const context = await browser.newContext({ viewport, hasTouch: true, acceptDownloads: true });
  const page = await context.newPage();
  page.setDefaultTimeout(15000);
  await page.goto(dashUrl);
  await page.fill("#login-user", creds[role][0]);
  await page.fill("#login-password", creds[role][1]);
  await page.click("#login-submit");
  await page.waitForFunction(() => window.__dash.data && window.__dash.data.map && window.__dash.data.state);
  return page;
}

/** The list as the API serves it, fetched by the page (its cookie). */
const list = (page) => page.evaluate(async () => (await (await fetch("/api/chairs/chair-1/sessions")).json()).list);

async function screenshots(page, name) {
  for (const [width, height] of [[1024, 600], [1280, 800]]) {
    await page.setViewportSize({ width, height });
    if (await page.isVisible("#zoom-fit")) await page.click("#zoom-fit");
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.screenshot({ path: path.join(ARTEFACTS, `${name}-${width}x${height}.png`) });
  }
}

test("a clinician starts a session on the page, the chair drives, it ends and is listed with its metrics", async () => {
  const page = clinician;
  await page.click("#tab-sessions");
  await until("the current automatic session", 20, async () => /Recording now/.test(await page.textContent("#sess-current")));
  // a name is refused on the page, and nothing starts
  await page.fill("#sess-driver-in", "Maria");
  await page.click("#sess-start-btn");
  await until("the refusal", 10, async () => /pseudonym/.test(await page.textContent("#sess-error")));
  assert.match(await page.textContent("#sess-current"), /automatic/);
  await page.fill("#sess-driver-in", "P-101");
  await page.fill("#sess-purpose", "kitchen practice");
  await page.fill("#sess-notes", "browser test");
  await page.click("#sess-start-btn");
  const started = await until("the new session", 20, async () => {
    const l = await list(page);
    const cur = l && l.sessions.find((e) => e.meta.id === l.current);
    return cur && cur.meta.driver === "P-101" ? cur : null;
  });
  shared.id = started.meta.id;
  assert.equal(started.meta.purpose, "kitchen practice");
  // let the simulated chair drive until the session holds an intervention and a few chunks
  await until("an intervention in the session being recorded", 120, async () => {
    const l = await list(page), e = l.sessions.find((e) => e.meta.id === shared.id);
    if (e.wall_duration_s < 10 || e.jsonl_bytes < 3 * 65536) return false;
    const text = await page.evaluate(async (id) => (await fetch(`/api/chairs/chair-1/sessions/${id}/replay`)).text(), shared.id);
    return text.split("\n").some((l) => l.includes('"event":"intervention"') && !l.includes('"intervention":"none"'));
  });
  await page.click("#sess-end-btn");
  const ended = await until("the session's summary", 30, async () => {
    await page.click("#sess-refresh");
    const l = await list(page), e = l.sessions.find((e) => e.meta.id === shared.id);
    return e.meta.state === "ended" && e.meta.summary ? e : null;
  });
  const card = `.sess[data-session="${shared.id}"]`;
  await until("the card with its metrics", 10, async () => (await page.$(`${card} dd[data-k="distance"]`)) !== null);
  const shown = await page.$$eval(`${card} dd`, (dds) => Object.fromEntries(dds.map((d) => [d.dataset.k, d.textContent])));
  const sum = ended.meta.summary;
  assert.equal(shown.distance, `${sum.distance_m.toFixed(1)} m`);
  assert.ok(sum.distance_m > 0.5, `the chair drove ${sum.distance_m} m`);
  assert.notEqual(shown.interventions, "none");
  for (const k of ["duration", "time per mode", "collisions", "hard stops", "time ratio", "inputs / min", "entropy", "per 100 m"]) {
    assert.ok(shown[k] !== undefined && shown[k] !== "", `${k} is shown: ${JSON.stringify(shown)}`);
  }
  assert.match(await page.textContent(card), /P-101/);
  // per driver: the filter keeps this driver's sessions only
  await page.selectOption("#sess-driver", "P-101");
  const drivers = await page.$$eval(".sess h3 span:first-child", (s) => s.map((e) => e.textContent));
  assert.ok(drivers.length >= 1 && drivers.every((d) => d.includes("P-101")), drivers.join(" | "));
  await page.selectOption("#sess-driver", "*");
  // pin and annotate
  await page.click(`${card} button.pin`);
  await until("pinned", 10, async () => /pinned/.test(await page.textContent(`${card} .st`)));
  await page.click(`${card} button.notes`);
  await page.fill(`${card} textarea`, "went well");
  await page.click(`${card} button.primary:has-text("Save notes")`);
  await until("the notes", 10, async () => (await page.textContent(`${card} dd[data-k="notes"]`).catch(() => "")) === "went well");
  await screenshots(page, "sessions-view");
});

test("the session replays on the map: scrubbed to an intervention, the chair is where the JSONL puts it", async () => {
  const page = clinician;
  assert.ok(shared.id, "the first test made a session");
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.click(`.sess[data-session="${shared.id}"] button.replay`);
  await page.waitForFunction(() => window.__dash.replay && !document.getElementById("replay-bar").hidden);
  // the test's own reading of the JSONL
  const text = await page.evaluate(async (id) => (await fetch(`/api/chairs/chair-1/sessions/${id}/replay`)).text(), shared.id);
  const lines = text.split("\n").filter(Boolean).map((l) => JSON.parse(l));
  const ticks = lines.filter((l) => typeof l.tick === "number"), events = lines.filter((l) => l.event);
  const first = events.find((e) => e.event === "intervention" && e.intervention !== "none");
  assert.ok(first, "the session holds an intervention");
  let expected = ticks[0];
  for (const k of ticks) if (k.t <= first.t + 1e-9) expected = k;
  const loadMs = await page.evaluate(() => window.__dash.replay.loadMs);
  console.log(`# replay: ${ticks.length} ticks, ${text.length} bytes of JSONL, opened in ${loadMs.toFixed(0)} ms`);
  // play a little, pause
  await page.click("#replay-play");
  await until("the replay to advance", 10, () => page.evaluate(() => window.__dash.replay.i > 10));
  await page.click("#replay-play");
  // back to the start, then jump to the first intervention
  await page.evaluate(() => { const s = document.getElementById("replay-scrub"); s.value = "0"; s.dispatchEvent(new Event("input")); });
  await page.click("#replay-next-int");
  const at = await page.evaluate(() => { const R = window.__dash.replay; return { i: R.i, t: R.ticks[R.i].t, pose: R.ticks[R.i].pose }; });
  // the page opens the compact replay: its numbers have four decimals
  assert.ok(Math.abs(at.t - expected.t) < 1e-3, `the timeline stands at the intervention's tick: ${at.t}, not ${expected.t}`);
  assert.ok(at.pose.every((v, i) => Math.abs(v - expected.pose[i]) < 1e-3), `${at.pose} is not ${expected.pose}`);
  // the chair is drawn there: the pixel just behind its axle centre is the chair's blue
  await page.evaluate(() => window.__dashDraw());
  const px = await page.evaluate((pose) => {
    const S = window.__dash, c = document.getElementById("map"), r = c.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const x = pose[0] - 0.2 * Math.cos(pose[2]), y = pose[1] - 0.2 * Math.sin(pose[2]);
    const [sx, sy] = S.worldToScreen(x, y);
    const d = c.getContext("2d").getImageData(Math.round((sx - r.left) * dpr), Math.round((sy - r.top) * dpr), 1, 1).data;
    return [d[0], d[1], d[2]];
  }, expected.pose);
  const blue = [0x1f, 0x6f, 0xeb];
  assert.ok(px.every((v, i) => Math.abs(v - blue[i]) < 40), `pixel at the chair is ${px}, not the chair's ${blue}`);
  // the banner and the events panel say what the JSONL says
  assert.equal(await page.evaluate(() => window.__dash.data.state.intervention), expected.intervention);
  assert.match(await page.textContent("#events"), new RegExp(first.message.replace(/[.*+?^${}()|[\]\\]/g, "\\$&").slice(0, 30)));
  await page.click("#replay-next-ev");
  assert.ok(await page.evaluate((t) => window.__dash.replay.ticks[window.__dash.replay.i].t >= t - 1e-3, first.t));
  const loaded = await page.evaluate(() => window.__dash.replay.loadedBytes);
  assert.ok(loaded * 3 < text.length, `the page loaded ${loaded} bytes of the ${text.length} of the JSONL: the compact form`);
  await screenshots(page, "replay");
  await page.click("#replay-close");
  await page.waitForFunction(() => !window.__dash.replay && !document.getElementById("sessions-view").hidden);
});

test("a clinician downloads the .rrd, the rerun command line reads it, and the export is an audit line", async () => {
  const page = clinician;
  const card = `.sess[data-session="${shared.id}"]`;
  const [download] = await Promise.all([page.waitForEvent("download"), page.click(`${card} a.download.rrd`)]);
  assert.equal(download.suggestedFilename(), `chair-1-${shared.id}.rrd`);
  const file = path.join(tmp, "download.rrd");
  await download.saveAs(file);
  const onDisk = fs.readFileSync(path.join(store, shared.id, "session.rrd"));
  const got = fs.readFileSync(file);
  assert.ok(got.length > 65536, `${got.length} bytes: more than one chunk`);
  assert.ok(got.equals(onDisk.subarray(0, got.length)), "the download is the chair's file");
  const printed = execFileSync(RERUN, ["rrd", "print", file], { encoding: "utf8", maxBuffer: 64 << 20 });
  fs.writeFileSync(path.join(ARTEFACTS, "session-rrd-print.txt"), printed);
  const chunks = printed.split("\n").filter((l) => l.startsWith("Chunk("));
  assert.ok(chunks.some((l) => l.includes("/world/chair")), `rerun rrd print shows the chair's pose among ${chunks.length} chunks`);
  const audit = fs.readFileSync(path.join(tmp, "audit.jsonl"), "utf8").trim().split("\n").map((l) => JSON.parse(l));
  assert.ok(audit.some((a) => a.action === "export" && a.user === "clara" && a.outcome === "accepted" && a.request.id === shared.id && a.request.file === "rrd"), "an audit line of the export");
});

test("a viewer sees the sessions and replays them, but cannot export", async () => {
  const viewer = await signIn("viewer");
  await viewer.click("#tab-sessions");
  const card = `.sess[data-session="${shared.id}"]`;
  await viewer.waitForSelector(card);
  assert.equal(await viewer.$$eval(`${card} a.download, ${card} button.pin`, (a) => a.length), 0, "no export or pin for a viewer");
  assert.ok(!(await viewer.isVisible("#sess-start")), "no start form for a viewer");
  const r = await viewer.evaluate(async (id) => {
    const res = await fetch(`/api/chairs/chair-1/sessions/${id}/download/rrd`);
    return { status: res.status, body: await res.text(), disposition: res.headers.get("content-disposition") };
  }, shared.id);
  assert.equal(r.status, 403);
  assert.equal(r.disposition, null);
  assert.match(JSON.parse(r.body).error, /viewer/);
  // a viewer may print a session's summary: it is a replay-level view, not an export
  await viewer.click(`${card} button.print`);
  await viewer.waitForSelector('#print-view[data-ready="true"]');
  assert.equal(await viewer.textContent('#print-sheet dd[data-k="driver"]'), "P-101");
  await viewer.click("#print-close");
  await viewer.click(`${card} button.replay`);
  await viewer.waitForFunction(() => window.__dash.replay && window.__dash.replay.ticks.length > 0);
  await viewer.context().close();
});

test("per driver, the metrics of their sessions over time: a plot per metric on a time axis, usable at 1024 × 600 with touch", async () => {
  const page = await signIn("viewer", { width: 1024, height: 600 });
  await page.click("#tab-sessions");
  await page.waitForSelector(`.sess[data-session="${P202[0].id}"]`);
  assert.ok(!(await page.isVisible("#sess-progress")), "no progress panel for every driver at once");
  await page.selectOption("#sess-driver", "P-202");
  await page.waitForSelector("#sess-progress figure.prog");
  // the panel is on the screen, the page does not scroll
  const box = await page.$eval("#sess-progress", (e) => { const r = e.getBoundingClientRect(); return { top: r.top, bottom: r.bottom, left: r.left, right: r.right }; });
  assert.ok(box.top >= 0 && box.bottom <= 600 && box.right <= 1024 && box.bottom - box.top > 250, JSON.stringify(box));
  assert.ok(await page.evaluate(() => document.documentElement.scrollHeight <= window.innerHeight && document.documentElement.scrollWidth <= window.innerWidth), "the page does not scroll");
  const plots = await page.$$eval("#sess-progress figure.prog", (figs) => Object.fromEntries(figs.map((f) => [f.dataset.metric, {
    pts: [...f.querySelectorAll(".pt")].map((g) => ({ id: g.dataset.session, v: Number(g.dataset.value), cx: Number(g.querySelector("circle").getAttribute("cx")), title: g.querySelector("title").textContent })),
    line: f.querySelector("polyline") ? f.querySelector("polyline").getAttribute("points").trim().split(/\s+/).length : 0,
  }])));
  assert.deepEqual(Object.keys(plots), ["time_ratio", "per_100m", "hard_stops", "inputs_per_min", "entropy_pct"]);
  const ids = (m) => plots[m].pts.map((p) => p.id);
  // the session without metrics is skipped, not drawn as zero
  for (const m of ["time_ratio", "per_100m", "inputs_per_min", "entropy_pct"]) assert.deepEqual(ids(m), [P202[0].id, P202[2].id], m);
  assert.deepEqual(ids("hard_stops"), P202.map((s) => s.id));
  assert.deepEqual(plots.time_ratio.pts.map((p) => p.v), [0.41, 0.62]);
  assert.deepEqual(plots.per_100m.pts.map((p) => p.v), [7.5, 2]);
  assert.deepEqual(plots.hard_stops.pts.map((p) => p.v), [6, 0, 2]);
  for (const m of Object.keys(plots)) assert.equal(plots[m].line, plots[m].pts.length, `${m}: a line through every point`);
  // x is the date: the second session sits a quarter of the way (one week of four), not half
  const [a, b, c] = plots.hard_stops.pts.map((p) => p.cx);
  const expected = (P202[1].ms - P202[0].ms) / (P202[2].ms - P202[0].ms);
  assert.ok(Math.abs((b - a) / (c - a) - expected) < 0.01, `x at ${a}, ${b}, ${c}: ${(b - a) / (c - a)}, not ${expected}`);
  // the purpose on hover (the point's title) and on a tap (real touch events)
  assert.match(plots.time_ratio.pts[1].title, /WST task 3: time ratio 0\.62/);
  const pt = await page.$(`#sess-progress figure[data-metric="hard_stops"] .pt[data-session="${P202[1].id}"] circle`);
  const r = await pt.boundingBox();
  await page.touchscreen.tap(r.x + r.width / 2, r.y + r.height / 2);
  await until("the tapped session's purpose", 5, async () => /kitchen practice: hard stops 0/.test(await page.textContent("#prog-info")));
  await page.screenshot({ path: path.join(ARTEFACTS, "progress-1024x600.png") });
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.screenshot({ path: path.join(ARTEFACTS, "progress-1280x800.png") });
  await page.context().close();
});

test("a session's printable summary fits one A4 page, with its metrics and the path driven", async () => {
  const page = clinician;
  assert.ok(shared.id, "the first test made a session");
  await page.setViewportSize({ width: 1280, height: 800 });
  if (!(await page.isVisible("#sessions-view"))) await page.click("#tab-sessions");
  await page.selectOption("#sess-driver", "*");
  const card = `.sess[data-session="${shared.id}"]`;
  await page.click(`${card} button.print`);
  await page.waitForSelector('#print-view[data-ready="true"]');
  const sheet = await page.$$eval("#print-sheet dd", (dds) => Object.fromEntries(dds.map((d) => [d.dataset.k, d.textContent])));
  const l = await list(page), e = l.sessions.find((e) => e.meta.id === shared.id), sum = e.meta.summary;
  assert.equal(sheet.driver, "P-101"); assert.equal(sheet.chair, "chair-1"); assert.equal(sheet.purpose, "kitchen practice");
  assert.equal(sheet.notes, "went well");
  assert.equal(sheet.distance, `${sum.distance_m.toFixed(1)} m`);
  assert.equal(sheet["hard stops"], String(sum.hard_stops)); assert.equal(sheet.collisions, String(sum.collisions));
  const n = Object.values(sum.interventions_by_reason).reduce((a, v) => a + v, 0);
  assert.ok(sheet.interventions.startsWith(`${n}: `), sheet.interventions);
  for (const k of ["date", "duration", "time per mode", "per 100 m", "time ratio", "inputs / min", "entropy", "fights · stalls", "prediction"]) {
    assert.ok(sheet[k] && sheet[k] !== "", `${k} on the sheet: ${JSON.stringify(sheet)}`);
  }
  assert.equal(sheet["inputs / min"], sum.metrics.inputs_per_min.toFixed(1));
  // the path: drawn from the session's poses on the chair's map
  const fig = await page.evaluate(() => { const i = document.querySelector("#print-sheet .pathfig img"); return { w: i.naturalWidth, cap: i.nextElementSibling.textContent }; });
  assert.ok(fig.w > 0, "the path image is drawn");
  assert.match(fig.cap, /the path driven \((\d+) poses\).*chair's map/);
  assert.ok(Number(fig.cap.match(/\((\d+) poses\)/)[1]) > 50, fig.cap);
  await page.screenshot({ path: path.join(ARTEFACTS, "summary-screen-1280x800.png") });
  // printed: exactly one A4 page
  const pdf = await page.pdf({ format: "A4", printBackground: true });
  fs.writeFileSync(path.join(ARTEFACTS, "session-summary.pdf"), pdf);
  const pages = (pdf.toString("latin1").match(/\/Type\s*\/Page(?![s\w])/g) || []).length;
  assert.equal(pages, 1, `the summary prints on ${pages} pages`);
  await page.click("#print-close");
  assert.ok(!(await page.isVisible("#print-view")));
});
