// A Rerun recording opens ready to review (issue 13, item 3), seen as a clinician would see it:
// `wheelchair sim --rrd` records the collaborative demo, the `rerun` tool of the Python package
// at the crate's version serves its own web viewer on loopback (`rerun FILE --web-viewer`, no
// internet needed), and headless Chromium draws it with SwiftShader (WebGL on the CPU). The
// viewer is one canvas, so the test reads the screenshot's pixels: it waits until the map is
// drawn and the picture stops changing (polling, with a deadline), checks the map is drawn
// north up (the demo office has more furniture and wall in its north half than in its south
// half: a desk, a pillar and the longer half of the middle wall), and keeps the screenshot as
// tests/browser/artefacts/rerun-viewer.png. That the layout holds the right views is checked
// from the file itself (agent/src/record/rerun/tests.rs); this is what it looks like.
// Not yet in `npm test`: run it with `node --test rerun-viewer.test.mjs` (unverified end to end).
//
//   WHEELCHAIR_BIN  the binary (default: $CARGO_TARGET_DIR or ../../target, /debug/wheelchair)
//   RERUN_CLI       the `rerun` tool (default: `rerun` on PATH; pip install rerun-sdk==0.36.3)
//   CHROMIUM        the browser (default /usr/bin/chromium)

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn, execFileSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import net from "node:net";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { decodePng, pixelIs } from "./png.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "../..");
const target = process.env.CARGO_TARGET_DIR || path.join(root, "target");
const WHEELCHAIR = process.env.WHEELCHAIR_BIN || path.join(target, "debug/wheelchair");
const RERUN = process.env.RERUN_CLI || "rerun";
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const ARTEFACTS = path.join(here, "artefacts");
const SCENARIO = "config/scenarios/demo_collaborative.toml";
const VIEWPORT = { width: 1600, height: 900 };

// the map's colours (agent/src/record/rerun.rs, as the dashboard draws them)
const MAP_FREE = [250, 251, 252];
const MAP_OCCUPIED = [45, 54, 64];

const procs = [];
let tmp, browser, viewerUrl;

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer(); s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => resolve(p)); }); s.on("error", reject);
  });
}

/** Starts a process; resolves with the match once a line of its output matches `ready`. */
function start(name, file, args, ready, secs = 30) {
  return new Promise((resolve, reject) => {
    const p = spawn(file, args, { cwd: root, stdio: ["ignore", "pipe", "pipe"] });
    procs.push(p);
    let out = "";
    const timer = setTimeout(() => reject(new Error(`${name} did not become ready within ${secs} s; output:\n${out}`)), secs * 1000);
    const onData = (d) => {
      out += d.toString();
      const m = out.match(ready);
      if (m) { clearTimeout(timer); p.stdout.off("data", onData); p.stderr.off("data", onData); p.stdout.resume(); p.stderr.resume(); resolve(m); }
    };
    p.stdout.on("data", onData); p.stderr.on("data", onData);
    p.on("error", (e) => { clearTimeout(timer); reject(new Error(`${name} did not start: ${e.message} (pip install rerun-sdk==0.36.3, or set RERUN_CLI)`)); });
    p.on("exit", (code) => { clearTimeout(timer); reject(new Error(`${name} exited with ${code}:\n${out}`)); });
  });
}

before(async () => {
  fs.mkdirSync(ARTEFACTS, { recursive: true });
  tmp = fs.mkdtempSync(path.join(os.tmpdir(), "rerun-viewer-"));
  const rrd = path.join(tmp, "demo.rrd");
  execFileSync(WHEELCHAIR, ["sim", "--scenario", SCENARIO, "--record", path.join(tmp, "demo.jsonl"), "--rrd", rrd], { cwd: root, stdio: "ignore", timeout: 60000 });
  const grpc = await freePort();
  // the viewer's web server on a port of its own choosing; the recording through its gRPC proxy
  const m = await start("rerun --web-viewer", RERUN, [rrd, "--web-viewer", "--web-viewer-port", "0", "--port", String(grpc), "--bind", "127.0.0.1"],
    /Hosting a web-viewer at http:\/\/127\.0\.0\.1:(\d+)/);
  const source = encodeURIComponent(`rerun+http://127.0.0.1:${grpc}/proxy`);
  viewerUrl = `http://127.0.0.1:${m[1]}/?url=${source}&renderer=webgl`;
  browser = await chromium.launch({
    executablePath: CHROMIUM, headless: true, timeout: 60000,
    args: ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
});

after(async () => {
  if (browser) await browser.close();
  for (const p of procs) if (p.exitCode === null) p.kill("SIGKILL");
  if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
});

/** The map as drawn in the screenshot: the bounding box of its pixels in the left half of the
 *  page (where the layout puts the map view) and its occupied pixels. */
function mapIn(png) {
  let x0 = Infinity, y0 = Infinity, x1 = -1, y1 = -1;
  const occupied = [];
  for (let y = 0; y < png.height; y++) {
    for (let x = 0; x < png.width / 2; x++) {
      const isOccupied = pixelIs(png, x, y, MAP_OCCUPIED);
      if (isOccupied || pixelIs(png, x, y, MAP_FREE, 1)) {
        x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
        if (isOccupied) occupied.push([x, y]);
      }
    }
  }
  return { x0, y0, x1, y1, occupied };
}

test("the recording opens on its review layout, the map north up", { timeout: 90000 }, async () => {
  const page = await browser.newPage({ viewport: VIEWPORT });
  await page.goto(viewerUrl);
  // ready: the map is drawn (thousands of occupied pixels) and two screenshots a second apart
  // are the same picture (the whole file is in, nothing moves)
  const deadline = Date.now() + 60000;
  let shot, previous, map;
  for (;;) {
    shot = await page.screenshot();
    map = mapIn(decodePng(shot));
    if (map.occupied.length > 2000 && previous && shot.equals(previous)) break;
    if (Date.now() > deadline) {
      fs.writeFileSync(path.join(ARTEFACTS, "rerun-viewer-timeout.png"), shot);
      assert.fail(`the viewer did not settle on a drawn map within 60 s (${map.occupied.length} occupied pixels; see artefacts/rerun-viewer-timeout.png)`);
    }
    previous = shot;
    await new Promise((r) => setTimeout(r, 1000)); // polling interval, not synchronisation
  }
  fs.writeFileSync(path.join(ARTEFACTS, "rerun-viewer.png"), shot);
  // north up: more occupied pixels in the upper half of the drawn map than in its lower half
  const middle = (map.y0 + map.y1) / 2;
  const upper = map.occupied.filter(([, y]) => y < middle).length;
  const lower = map.occupied.length - upper;
  assert.ok(upper > 1.2 * lower, `the map looks upside down: ${upper} occupied pixels in its upper half, ${lower} in its lower half (box ${JSON.stringify([map.x0, map.y0, map.x1, map.y1])})`);
  // top-down and flat: the map fills its view as a rectangle wider than tall (12 m × 8 m), not
  // a small tilted plane
  const w = map.x1 - map.x0, h = map.y1 - map.y0;
  assert.ok(w > VIEWPORT.width * 0.3 && w / h > 1.2 && w / h < 1.8, `the map is drawn ${w} × ${h} px`);
  await page.close();
});
