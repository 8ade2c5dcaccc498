// What the browser tests (and open-hour.mjs) share to run the project's processes: a free
// loopback port, and processes started in the repository that are ready once their output
// matches, each with a deadline, all stopped together at the end.
import { spawn } from "node:child_process";
import net from "node:net";

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer(); s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => resolve(p)); }); s.on("error", reject);
  });
}

// `start(name, file, args, ready, secs)` runs `file` in `root` and resolves with `{ p, match }`
// once its stdout or stderr matches `ready`; it rejects when `secs` pass first or the process
// exits. `stopAll()` interrupts every process started, the last first.
export function processes(root, defaultSecs = 60) {
  const procs = [];
  function start(name, file, args, ready, secs = defaultSecs) {
    return new Promise((resolve, reject) => {
      const p = spawn(file, args, { cwd: root, stdio: ["ignore", "pipe", "pipe"] });
      procs.push(p);
      let out = "";
      const timer = setTimeout(() => reject(new Error(`${name} did not become ready within ${secs} s; output:\n${out}`)), secs * 1000);
      const onData = (d) => {
        out += d.toString();
        const m = out.match(ready);
        if (m) { clearTimeout(timer); p.stdout.off("data", onData); p.stderr.off("data", onData); p.stdout.resume(); p.stderr.resume(); resolve({ p, match: m }); }
      };
      p.stdout.on("data", onData); p.stderr.on("data", onData);
      p.on("exit", (code) => { clearTimeout(timer); reject(new Error(`${name} exited with ${code}:\n${out}`)); });
    });
  }
  function stopAll() {
    for (const p of procs.reverse()) { p.removeAllListeners("exit"); p.kill("SIGINT"); }
  }
  return { start, stopAll };
}
