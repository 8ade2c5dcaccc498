// How long the dashboard takes to open a long session in headless Chromium: from the click on
// the session's Replay button to the first frame of the replay drawn with its timeline ready
// (not part of `npm test`; see README.md, "Time to open a session").
//
//   node open-hour.mjs STORE [--full]
//
// STORE is a session store holding the session to open (scripts/one-hour-session makes one: the
// newest session of driver P-900 is opened). A Zenoh router, a simulated chair serving STORE
// (`wheelchair agent --sim … --sessions STORE`) and the dashboard run on loopback, as in
// sessions.test.mjs. `--full` opens the whole JSONL instead (the replay route without
// `?compact=1`, as the page did before the compact replay), for comparison. Prints one line of
// JSON: the session, its JSONL bytes, the bytes the page loaded, the ticks it holds, the
// milliseconds from the click to the first frame (`ms`) and of the loading alone (`load_ms`).
//
//   WHEELCHAIR_BIN, DASHBOARD_BIN, CHROMIUM  as in sessions.test.mjs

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
const store = process.argv[2];
const full = process.argv.includes("--full");
if (!store || !fs.existsSync(store)) { console.error("usage: node open-hour.mjs STORE [--full] (scripts/one-hour-session makes a STORE)"); process.exit(2); }
for (const [what, file] of [["wheelchair", WHEELCHAIR], ["wheelchair-dashboard", DASHBOARD], ["chromium", CHROMIUM]]) {
  if (!fs.existsSync(file)) { console.error(`error: ${what} not found at ${file}`); process.exit(1); }
}

const { start, stopAll } = processes(root, 120);
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "open-hour-"));
const zenoh = (name, config) => {
  const file = path.join(tmp, `zenoh-${name}.json5`);
  fs.writeFileSync(file, JSON.stringify({ scouting: { multicast: { enabled: false } }, ...config }));
  return file;
};

let browser;
try {
  const pw = "measure-" + Math.random().toString(36).slice(2);
  const hash = execFileSync(DASHBOARD, ["hash-password"], { input: pw + "\n" }).toString().trim();
  fs.writeFileSync(path.join(tmp, "dashboard.toml"), `audit_log = ${JSON.stringify(path.join(tmp, "audit.jsonl"))}\n[[users]]\nname = "vera"\nrole = "viewer"\npassword_hash = "${hash}"\n`);
  const endpoint = `tcp/127.0.0.1:${await freePort()}`;
  await start("router", WHEELCHAIR, ["router", "--zenoh-config", zenoh("router", { mode: "router", listen: { endpoints: [endpoint] } })], /running/);
  const client = (n) => zenoh(n, { mode: "client", connect: { endpoints: [endpoint] } });
  await start("agent", WHEELCHAIR, ["agent", "--sim", "config/scenarios/demo_collaborative.toml", "--chair-id", "chair-1", "--zenoh-config", client("agent"), "--sessions", store], /running/);
  const d = await start("dashboard", DASHBOARD, ["--bind", "127.0.0.1:0", "--config", path.join(tmp, "dashboard.toml"), "--zenoh-config", client("dashboard")], /dashboard listening on (http:\/\/\S+)/);
  browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: ["--no-sandbox", "--disable-gpu", "--no-first-run"] });
  const page = await (await browser.newContext({ viewport: { width: 1024, height: 600 } })).newPage();
  page.setDefaultTimeout(300000);
  await page.goto(d.match[1]);
  await page.fill("#login-user", "vera"); await page.fill("#login-password", pw); await page.click("#login-submit");
  await page.waitForFunction(() => window.__dash.data && window.__dash.data.map && window.__dash.data.state);
  if (full) await page.evaluate(() => { window.__dash.fullReplay = true; });
  await page.click("#tab-sessions");
  await page.selectOption("#sess-driver", "P-900").catch(() => {});
  const card = await page.waitForSelector(".sess:has(h3:has-text('P-900'))");
  const id = await card.getAttribute("data-session");
  const bytes = fs.statSync(path.join(store, id, "session.jsonl")).size;
  const t0 = await page.evaluate(() => { window.__dash.stats.frames = 0; return performance.now(); });
  await card.$eval("button.replay", (b) => b.click());
  await page.waitForFunction(() => { const S = window.__dash; return S.replay && S.stats.frames > 0 && !document.getElementById("replay-bar").hidden; }, null, { polling: 50 });
  const r = await page.evaluate((t0) => {
    const S = window.__dash, R = S.replay;
    return { ms: Math.round(performance.now() - t0), loaded_bytes: R.loadedBytes, ticks: R.ticks.length, duration_s: R.ticks[R.ticks.length - 1].t - R.ticks[0].t, load_ms: Math.round(R.loadMs) };
  }, t0);
  // the timeline is usable: scrubbing to the middle moves the chair
  await page.evaluate(() => { const s = document.getElementById("replay-scrub"); s.value = String(Math.floor(Number(s.max) / 2)); s.dispatchEvent(new Event("input")); });
  const mid = await page.evaluate(() => window.__dash.replay.i);
  console.log(JSON.stringify({ session: id, form: full ? "full" : "compact", jsonl_bytes: bytes, ...r, scrubbed_to: mid }));
} finally {
  if (browser) await browser.close();
  stopAll();
  fs.rmSync(tmp, { recursive: true, force: true });
}
