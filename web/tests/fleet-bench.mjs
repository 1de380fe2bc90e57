// The service and the dashboard with a large fleet (issue 14): a
// measurement, not a test (it prints figures and asserts only that the
// run and its stream complete). For the hundred-vehicle hour's mission:
//
//   uavsearch bench-scale --sizes 100x1000000 --duration 300 --missions /tmp/fm
//   uavsearch serve --addr 127.0.0.1:18800 --db /tmp/fm/fleet.db
//   UAVSEARCH_URL=http://127.0.0.1:18800 UAVSEARCH_DB=/tmp/fm/fleet.db \
//     node web/tests/fleet-bench.mjs /tmp/fm/scale-100x1000000.json
//
// It runs the mission as a batch run (seed 0), then reports: the stored
// bytes per step (growth of the database file and its WAL over the run),
// the metrics endpoint's median time (whole series, without the UAVs'
// rows, CSV), the stream's frame sizes (read by a WebSocket in the page),
// and the longest and 99th-percentile gaps between animation frames while
// the dashboard plays the stored run at full speed in headless Chromium.
import { chromium } from 'playwright-core';
import { client } from './client.mjs';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const base = process.env.UAVSEARCH_URL || 'http://127.0.0.1:8080';
const db = process.env.UAVSEARCH_DB;
const file = process.argv[2];
assert.ok(file, 'give the mission file');
const mission = JSON.parse(fs.readFileSync(file, 'utf8'));

const dbBytes = () => (db ? [db, `${db}-wal`].reduce((s, f) => s + (fs.existsSync(f) ? fs.statSync(f).size : 0), 0) : NaN);
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const kb = (b) => `${(b / 1024).toFixed(1)} KiB`;

const api = client(base);

const before = dbBytes();
const t0 = performance.now();
const { id } = await api('POST', '/api/runs', { mission, seed: 0, mode: 'batch' });
let row;
for (;;) {
  row = await api('GET', `/api/runs/${id}`);
  if (!['queued', 'running'].includes(row.status)) break;
  await new Promise((res) => setTimeout(res, 200));
}
assert.equal(row.status, 'done', JSON.stringify(row));
const steps = Math.round(mission.duration / (mission.dt || 1)) + 1;
console.log(`run ${id}: ${mission.fleet.length} UAVs, ${steps} steps, ${((performance.now() - t0) / 1000).toFixed(1)} s wall`);
if (db) {
  console.log(`stored: ${kb((dbBytes() - before) / steps)} per step (database and WAL growth over the run)`);
  // The tables' own pages, by SQLite's dbstat (Python's sqlite3 has it).
  const q = `import sqlite3, sys\nc = sqlite3.connect(sys.argv[1])\nfor n, b in c.execute("SELECT name, SUM(pgsize) FROM dbstat WHERE name IN ('frames', 'uav_steps', 'steps', 'events') GROUP BY name ORDER BY 2 DESC"): print(n, b)`;
  const r = spawnSync('python3', ['-c', q, db], { encoding: 'utf8' });
  if (r.status === 0) {
    const parts = r.stdout.trim().split('\n').map((l) => l.split(' ')).map(([n, b]) => `${n} ${kb(Number(b) / steps)}`);
    console.log(`stored by table (all runs in the file), per step of this run: ${parts.join(', ')}`);
  }
}

for (const q of ['', '?uavs=false', '?format=csv', '?uavs=false&from=100&to=200']) {
  const times = [];
  let bytes = 0;
  for (let k = 0; k < 5; k++) {
    const s = performance.now();
    const r = await fetch(`${base}/api/runs/${id}/metrics${q}`);
    bytes = (await r.arrayBuffer()).byteLength;
    assert.ok(r.ok);
    times.push(performance.now() - s);
  }
  console.log(`GET /api/runs/${id}/metrics${q}: median ${median(times).toFixed(0)} ms of 5, ${kb(bytes)}`);
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
page.setDefaultTimeout(600_000);
await page.goto(`${base}/`);
const frames = await page.evaluate((rid) => new Promise((resolve, reject) => {
  const ws = new WebSocket(`ws://${location.host}/api/runs/${rid}/stream`);
  const sizes = [];
  ws.onmessage = (m) => {
    const f = JSON.parse(m.data);
    if (f.type === 'step') sizes.push(m.data.length);
    if (f.type === 'hello') sizes.hello = m.data.length;
    if (f.type === 'done') { ws.close(); resolve({ hello: sizes.hello, sizes }); }
  };
  ws.onerror = () => reject(new Error('stream failed'));
}), id);
const rest = frames.sizes.slice(1);
console.log(`frames: hello ${kb(frames.hello)}, step 0 ${kb(frames.sizes[0])}, later steps median ${kb(median(rest))}, largest ${kb(Math.max(...rest))}, all ${(frames.sizes.reduce((a, b) => a + b, 0) / 2 ** 20).toFixed(1)} MiB`);

const s = performance.now();
await page.goto(`${base}/runs/${id}`);
const gaps = await page.evaluate(() => new Promise((resolve) => {
  let last = performance.now();
  const all = [];
  const f = () => {
    const now = performance.now();
    all.push(now - last);
    last = now;
    if (window.uavsearch.view && window.uavsearch.view.done) resolve(all); else requestAnimationFrame(f);
  };
  requestAnimationFrame(f);
}));
const wall = performance.now() - s;
assert.equal(await page.evaluate(() => window.uavsearch.view.step), steps - 1);
const sorted = [...gaps].sort((a, b) => a - b);
console.log(`dashboard: played ${steps} steps in ${(wall / 1000).toFixed(1)} s; ${gaps.length} animation frames, longest gap ${sorted[sorted.length - 1].toFixed(0)} ms, 99th percentile ${sorted[Math.floor(0.99 * (sorted.length - 1))].toFixed(0)} ms, median ${median(gaps).toFixed(0)} ms`);
const shots = process.env.SCREENSHOTS || path.join(path.dirname(fileURLToPath(import.meta.url)), '../../target/screenshots');
fs.mkdirSync(shots, { recursive: true });
await page.screenshot({ path: path.join(shots, `fleet-${mission.fleet.length}.png`) });
const heap = await page.evaluate(() => (performance.memory ? performance.memory.usedJSHeapSize : NaN));
console.log(`page heap after the run: ${(heap / 2 ** 20).toFixed(0)} MiB`);
await browser.close();
