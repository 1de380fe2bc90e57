// Browser tests of the dashboard: Playwright (core) driving Debian's
// Chromium against a real uavsearch server.
//
//   UAVSEARCH_URL=http://127.0.0.1:8080 node web/tests/dashboard.test.mjs
//
// Screenshots go to target/screenshots/.
import { chromium } from 'playwright-core';
import { client } from './client.mjs';
import { checks } from './serve.mjs';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const base = process.env.UAVSEARCH_URL || 'http://127.0.0.1:8080';
const shots = process.env.SCREENSHOTS || path.join(here, '../../target/screenshots');
fs.mkdirSync(shots, { recursive: true });

const api = client(base);

async function waitRun(id) {
  for (;;) {
    const r = await api('GET', `/api/runs/${id}`);
    if (!['queued', 'running'].includes(r.status)) return r;
    await new Promise((res) => setTimeout(res, 100));
  }
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
page.setDefaultTimeout(60_000);
const errors = [];
page.on('console', (m) => { if (m.type() === 'error') errors.push(`${m.text()} (${m.location().url})`); });
page.on('pageerror', (e) => errors.push(String(e)));

const { check, failed } = checks(page, shots, '');

// A digest of the map canvas's pixels.
const mapDigest = () => page.evaluate(() => {
  const c = document.getElementById('map');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let h = 0;
  for (let i = 0; i < d.length; i += 4) h = (h * 31 + d[i] + 3 * d[i + 1] + 7 * d[i + 2]) >>> 0;
  return h;
});
// Dark pixels of a chart canvas (its curves and labels).
const ink = (id) => page.evaluate((id) => {
  const c = document.getElementById(id);
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && d[i] < 90 && d[i + 1] < 90 && d[i + 2] < 90) n++;
  return n;
}, id);
const view = (f) => page.evaluate(f);

let liveId;
await check('the home page lists scenarios and starts a live run', async () => {
  await page.goto(`${base}/`);
  await page.waitForSelector('#run-source option[value="scenario:paper-homogeneous"]', { state: 'attached' });
  await page.waitForSelector('#run-variant option[value="S3"]', { state: 'attached' });
  await page.screenshot({ path: path.join(shots, 'home.png'), fullPage: true });
  await page.selectOption('#run-source', 'scenario:paper-homogeneous');
  await page.selectOption('#run-mode', 'live');
  await page.fill('#run-speed', '12');
  await page.fill('#run-seed', '3');
  await page.click('#start-run button[type=submit]');
  await page.waitForURL(/\/runs\/\d+$/);
  liveId = Number(page.url().match(/\/runs\/(\d+)$/)[1]);
});

await check('the map and the curves are drawn and change as steps arrive', async () => {
  await page.waitForFunction(() => window.uavsearch.view.step >= 5);
  const before = await mapDigest();
  const inkBefore = await ink('chart-u');
  await page.waitForFunction(() => window.uavsearch.view.step >= 30);
  const after = await mapDigest();
  assert.notEqual(before, after, 'the map did not change');
  assert.ok((await ink('chart-u')) > inkBefore, 'the uncertainty curve did not grow');
  const [u0, un, found] = await view(() => {
    const v = window.uavsearch.view;
    return [v.records[0].uncertainty, v.records[v.step].uncertainty, v.p.reduce((a, b) => a + b, 0)];
  });
  assert.ok(un < u0, `uncertainty ${u0} -> ${un}`);
  assert.ok(found > 0, 'the probability map is empty');
  assert.equal(await page.locator('#uavs tbody tr').count(), 4);
  await page.screenshot({ path: path.join(shots, 'run-live.png') });
});

await check('pause holds the run and resume continues it', async () => {
  await page.click('#pause');
  await page.waitForSelector('#command-msg.okmsg');
  await page.waitForTimeout(300);
  const s1 = await view(() => window.uavsearch.view.step);
  await page.waitForTimeout(1500);
  const s2 = await view(() => window.uavsearch.view.step);
  assert.ok(s2 - s1 <= 1, `stepped from ${s1} to ${s2} while paused`);
  assert.equal((await api('GET', `/api/runs/${liveId}`)).paused, true);
  await page.click('#resume');
  await page.waitForFunction((s) => window.uavsearch.view.step > s + 5, s2);
});

await check('a lost UAV is marked', async () => {
  await page.selectOption('#lose-uav', '2');
  await page.click('#lose');
  await page.waitForSelector('#uavs tr.lost[data-uav="2"]');
  const active = await view(() => window.uavsearch.view.records[window.uavsearch.view.step].uavs[1].active);
  assert.equal(active, false);
  await page.screenshot({ path: path.join(shots, 'run-lost-uav.png') });
});

await check('a denied area drawn with the mouse and a prior added by a click', async () => {
  const n = await view(() => window.uavsearch.view.areas.length);
  const box = await page.locator('#map').boundingBox();
  await page.click('#tool-area');
  await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.45);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.54, box.y + box.height * 0.45, { steps: 6 });
  await page.mouse.up();
  await page.waitForFunction((n) => window.uavsearch.view.areas.length === n + 1, n);
  await page.click('#tool-prior');
  await page.mouse.click(box.x + box.width * 0.3, box.y + box.height * 0.3);
  await page.waitForFunction(() => document.getElementById('command-msg').textContent.startsWith('add prior: applied'));
  // Stored with the run's next batch (at least every second of a live run).
  let kinds = [];
  for (let i = 0; i < 100 && kinds.length < 5; i++) {
    const events = await api('GET', `/api/runs/${liveId}/events`);
    kinds = events.filter((e) => e.kind === 'command').map((e) => e.command.kind);
    await new Promise((res) => setTimeout(res, 100));
  }
  assert.deepEqual(kinds, ['pause', 'resume', 'lose_uav', 'add_denied_area', 'add_prior']);
});

await check('a dropped connection reconnects and resumes from the last step', async () => {
  const s = await view(() => window.uavsearch.view.step);
  await view(() => window.uavsearch.view.ws.close());
  await page.waitForFunction(() => document.querySelector('.banner').textContent.startsWith('Reconnected'));
  await page.waitForFunction((s) => window.uavsearch.view.step > s + 3, s);
  // No step lost or repeated across the reconnection.
  const gaps = await view(() => {
    const v = window.uavsearch.view;
    let missing = 0;
    for (let k = 0; k <= v.step; k++) if (!v.records[k]) missing++;
    return missing;
  });
  assert.equal(gaps, 0);
  await api('POST', `/api/runs/${liveId}/cancel`);
});

let batchId;
await check('a finished run opens at its URL and seeks to a step', async () => {
  batchId = (await api('POST', '/api/runs', { scenario: 'paper-dynamic', seed: 1, duration: 300 })).id;
  await waitRun(batchId);
  await page.goto(`${base}/runs/${batchId}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.step === 300);
  const end = await mapDigest();
  await page.$eval('#seek', (el) => { el.value = '120'; el.dispatchEvent(new Event('change')); });
  await page.waitForFunction(() => window.uavsearch.view.step === 120);
  await page.waitForTimeout(200);
  assert.notEqual(await mapDigest(), end);
  const t = await view(() => window.uavsearch.view.records[120].t);
  assert.equal(t, 120);
  await page.screenshot({ path: path.join(shots, 'run-seek.png') });
  await page.click('#play');
  await page.waitForFunction(() => window.uavsearch.view.step > 130);
  await page.click('#play');
});

await check('a mission imported from GeoJSON shows its boundary: outside and in the lake is veiled', async () => {
  const lake = JSON.parse(fs.readFileSync(path.join(here, '../../tests/fixtures/lake.geojson'), 'utf8'));
  const m = await api('POST', '/api/missions/import?base=paper-homogeneous', lake);
  const id = (await api('POST', '/api/runs', { mission_id: m.id, seed: 1, duration: 60 })).id;
  await waitRun(id);
  await page.goto(`${base}/runs/${id}`);
  await page.waitForFunction(() => window.uavsearch.view.done);
  await page.waitForTimeout(300);
  const shape = await view(() => window.uavsearch.view.map.outline.map((p) => p.length));
  assert.deepEqual(shape, [2]);
  // The notch of the area (300 m above its inner vertex) is veiled, light
  // grey over whatever the map holds; the inner vertex itself is drawn.
  const px = await view(() => {
    const map = window.uavsearch.view.map;
    const [vx, vy] = map.outline[0][0][3];
    const [sx, sy] = map.toScreen(vx, vy + 300);
    const dpr = window.devicePixelRatio || 1;
    return Array.from(map.canvas.getContext('2d').getImageData(Math.round(sx * dpr), Math.round(sy * dpr), 1, 1).data);
  });
  assert.ok(px[0] >= 200 && px[1] >= 200 && px[2] >= 200, `notch pixel ${px}`);
  // Lon/lat under the cursor: the lattice gives the file's own vertices
  // back (10.03 E, 46.0 N is the shell's second vertex) to 1e-7 degrees,
  // and the readout follows the mouse.
  const back = await view(() => {
    const map = window.uavsearch.view.map;
    const [vx, vy] = map.outline[0][0][1];
    return map.lonLatOf(vx, vy);
  });
  assert.ok(Math.abs(back[0] - 10.03) < 1e-7 && Math.abs(back[1] - 46.0) < 1e-7, `vertex ${back}`);
  const box = await page.locator('#map').boundingBox();
  const at = await view(() => {
    const map = window.uavsearch.view.map;
    return map.toScreen(map.grid.width / 2, map.grid.height / 2);
  });
  await page.mouse.move(box.x + at[0], box.y + at[1]);
  await page.waitForFunction(() => window.uavsearch.view.map.cursorText);
  const cursor = await view(() => ({ ...window.uavsearch.view.map.cursor, text: window.uavsearch.view.map.cursorText }));
  assert.ok(Math.abs(cursor.lat - 46.01) < 0.002 && Math.abs(cursor.lon - 10.015) < 0.002, JSON.stringify(cursor));
  assert.match(cursor.text, /^46\.0\d{4}° N, 10\.0\d{4}° E/);
  // The scale bar is a round length.
  const metres = await view(() => window.uavsearch.view.map.scaleMetres);
  assert.ok([100, 200, 500, 1000].includes(metres), `scale ${metres}`);
  await page.screenshot({ path: path.join(shots, 'run-boundary.png') });
});

await check('a vehicle on a battery shows its state, endurance and returns', async () => {
  const id = (await api('POST', '/api/runs', { scenario: 'paper-dynamic', variant: 'endurance', seed: 1, duration: 320 })).id;
  await waitRun(id);
  await page.goto(`${base}/runs/${id}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.step === 320);
  // The first step at which UAV 1 is no longer on its mission.
  const k = await view(() => window.uavsearch.view.records.findIndex((r) => r && r.uavs[0].flight && r.uavs[0].flight.state !== 'flying'));
  assert.ok(k > 0, 'UAV 1 never turned home');
  await page.$eval('#seek', (el, k) => { el.value = String(k + 1); el.dispatchEvent(new Event('change')); }, k);
  await page.waitForFunction((k) => window.uavsearch.view.step === k + 1, k);
  const cell = await page.locator('#uavs tr[data-uav="1"] td.battery').textContent();
  assert.match(cell, /^(returning|landed), \d+ s$/);
  // The relay has no battery.
  assert.equal(await page.locator('#uavs tr[data-uav="6"] td.battery').textContent(), '—');
  assert.ok((await page.locator('div.events').textContent()).includes('UAV 1 turns home with'));
  await page.screenshot({ path: path.join(shots, 'run-battery.png') });
});

await check('the uncertainty layer toggles and the map pans and zooms', async () => {
  const a = await mapDigest();
  await page.click('#layer');
  await page.waitForTimeout(100);
  const b = await mapDigest();
  assert.notEqual(a, b);
  const box = await page.locator('#map').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, -600);
  await page.waitForTimeout(100);
  const s = await view(() => window.uavsearch.view.view.s);
  assert.ok(s > 0.5, `zoom scale ${s}`);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 - 120, box.y + box.height / 2, { steps: 4 });
  await page.mouse.up();
  assert.notEqual(await mapDigest(), b);
  await page.screenshot({ path: path.join(shots, 'run-zoomed-uncertainty.png') });
});

await check('a batch run streamed at full speed keeps the page responsive', async () => {
  const id = (await api('POST', '/api/runs', { scenario: 'paper-dynamic', seed: 2 })).id;
  await page.goto(`${base}/runs/${id}`);
  const gap = await page.evaluate(() => new Promise((resolve) => {
    let last = performance.now();
    let worst = 0;
    const f = () => {
      const now = performance.now();
      worst = Math.max(worst, now - last);
      last = now;
      if (window.uavsearch.view.done) resolve(worst); else requestAnimationFrame(f);
    };
    requestAnimationFrame(f);
  }));
  assert.equal(await view(() => window.uavsearch.view.step), 900);
  console.log(`(longest gap between animation frames: ${gap.toFixed(0)} ms) `);
});

await check('a hundred-vehicle run plays to its end with a band for the fleet and a row per UAV', async () => {
  // The mission of bench-scale's largest size on a smaller area.
  const bin = process.env.UAVSEARCH_BIN || path.join(here, '../../target/debug/uavsearch');
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'uavsearch-fleet-'));
  await new Promise((resolve, reject) => {
    const p = spawn(bin, ['bench-scale', '--sizes', '100x250000', '--duration', '30', '--missions', dir], { stdio: 'ignore' });
    p.on('exit', (code) => (code === 0 ? resolve() : reject(new Error(`bench-scale --missions exited ${code}`))));
  });
  const mission = JSON.parse(fs.readFileSync(path.join(dir, 'scale-100x250000.json'), 'utf8'));
  fs.rmSync(dir, { recursive: true });
  const id = (await api('POST', '/api/runs', { mission, seed: 1 })).id;
  await waitRun(id);
  await page.goto(`${base}/runs/${id}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.step === 30);
  assert.equal(await page.locator('#uavs tbody tr').count(), 100);
  assert.equal(await page.locator('#uavs tr[data-uav="100"] td').nth(1).textContent(), 'rotor');
  // The map shows the grid of 500 x 500 cells, painted.
  assert.deepEqual(await view(() => [window.uavsearch.view.map.grid.nx, window.uavsearch.view.map.grid.ny]), [500, 500]);
  await page.screenshot({ path: path.join(shots, 'run-fleet-100.png') });
});

await check('an experiment shows its variants\' mean curves and summary', async () => {
  const id = (await api('POST', '/api/experiments', { scenario: 'paper-homogeneous', variants: ['S1', 'lawnmower'], runs: 2, duration: 120, paired: [{ a: 'S1', b: 'lawnmower' }] })).id;
  await page.goto(`${base}/experiments/${id}`);
  await page.waitForSelector('#exp-summary tbody tr:nth-child(2)');
  const rows = await page.locator('#exp-summary tbody tr').allTextContents();
  assert.ok(rows[0].startsWith('S1') && rows[1].startsWith('lawnmower'), rows.join(' | '));
  const paired = await page.locator('#exp-paired tbody tr').allTextContents();
  assert.ok(paired.length === 1 && paired[0].startsWith('S1 − lawnmower'), paired.join(' | '));
  // The server's SVG plots load and are drawn.
  await page.waitForFunction(() => document.querySelectorAll('img[data-plot]').length === 4
    && [...document.querySelectorAll('img[data-plot]')].every((i) => i.complete && i.naturalWidth > 0));
  await page.waitForTimeout(200);
  const c = await page.evaluate(() => {
    const el = document.querySelector('canvas[data-chart=uncertainty]');
    const d = el.getContext('2d').getImageData(0, 0, el.width, el.height).data;
    let coloured = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && Math.abs(d[i] - d[i + 2]) > 60) coloured++;
    return coloured;
  });
  assert.ok(c > 100, 'no coloured curves');
  assert.ok(await page.locator('canvas[data-chart=pos]').count() === 1);
  await page.screenshot({ path: path.join(shots, 'experiment.png'), fullPage: true });
});

await check('the mission editor shows the server\'s error next to the field', async () => {
  await page.goto(`${base}/`);
  await page.waitForSelector('#editor-scenario option[value="paper-homogeneous"]', { state: 'attached' });
  await page.click('text=Load into editor');
  await page.waitForFunction(() => document.getElementById('editor').value.length > 100);
  await page.evaluate(() => {
    const e = document.getElementById('editor');
    const doc = JSON.parse(e.value);
    doc.fleet[1].x = 99999;
    e.value = JSON.stringify(doc, null, 2);
  });
  await page.click('#save-mission');
  await page.waitForSelector('#editor-msg.error');
  const msg = await page.textContent('#editor-msg');
  assert.ok(msg.startsWith('fleet[1]') && msg.includes('outside'), msg);
  await page.evaluate(() => {
    const e = document.getElementById('editor');
    const doc = JSON.parse(e.value);
    doc.fleet[1].x = 100;
    e.value = JSON.stringify(doc, null, 2);
  });
  await page.click('#save-mission');
  await page.waitForSelector('#editor-msg.okmsg');
});

await check('an external-world session shows like a live run: map, curves, plans, no true targets', async () => {
  // Vehicles that fly elsewhere: the emulator (target/debug/uavsearch),
  // which reports what a simulated world shows them. UAV 4 stays quiet
  // (but not lost: the timeout is an hour), so each step waits its
  // quarter-second interval.
  const run = await api('POST', '/api/runs', {
    scenario: 'paper-homogeneous', duration: 400, seed: 3, mode: 'live', world: 'external', speed: 4,
    heartbeat_timeout: 3600,
  });
  const bin = process.env.UAVSEARCH_BIN || path.join(here, '../../target/debug/uavsearch');
  const emulator = spawn(bin, ['emulate', '--server', base, '--run', String(run.id), '--silence', '4:1:100000'], { stdio: 'ignore' });
  try {
    await page.goto(`${base}/runs/${run.id}`);
    await page.waitForFunction(() => window.uavsearch.view.step >= 3);
    const before = await mapDigest();
    assert.equal(await view(() => window.uavsearch.view.hello.world), 'external');
    assert.equal(await view(() => window.uavsearch.view.hello.targets.length), 0);
    await page.waitForFunction(() => window.uavsearch.view.step >= 25);
    await page.waitForFunction(() => window.uavsearch.view.plan && window.uavsearch.view.plan.uavs.length === 4);
    await page.waitForTimeout(300);
    assert.notEqual(await mapDigest(), before, 'the map did not change');
    assert.ok(await ink('chart-u') > 50, 'no uncertainty curve');
    await page.waitForFunction(() => document.getElementById('session').textContent.includes('accepted'));
    const text = await page.textContent('#session');
    assert.ok(/External world: reports for step \d+; [1-9]\d* accepted/.test(text), text);
    assert.ok(await page.textContent('h1').then((t) => t.includes('external world')));
    await page.screenshot({ path: path.join(shots, 'run-external.png') });
  } finally {
    emulator.kill();
    await api('POST', `/api/runs/${run.id}/cancel`).catch(() => {});
  }
});

let deletedRun = null;
await check('a run is deleted from its page after a confirmation; a running one is refused with the API\'s error', async () => {
  const dialogs = [];
  const accept = (d) => { dialogs.push(d.message()); d.accept(); };
  page.on('dialog', accept);
  try {
    const running = await api('POST', '/api/runs', { scenario: 'paper-homogeneous', mode: 'live', speed: 1, seed: 8 });
    await page.goto(`${base}/runs/${running.id}`);
    await page.click('#delete-run');
    await page.waitForSelector('#delete-msg.error');
    const refusal = await page.textContent('#delete-msg');
    assert.ok(new RegExp(`^Not deleted: run ${running.id} is (queued|running)`).test(refusal), refusal);
    await api('POST', `/api/runs/${running.id}/cancel`);

    const done = await api('POST', '/api/runs', { scenario: 'paper-dynamic', duration: 30, seed: 8 });
    await waitRun(done.id);
    await page.goto(`${base}/runs/${done.id}`);
    await page.waitForFunction(() => window.uavsearch.view.hello !== null);
    deletedRun = done.id;
    await page.click('#delete-run');
    await page.waitForURL(`${base}/`);
    assert.equal((await fetch(`${base}/api/runs/${done.id}`)).status, 404);
    assert.deepEqual(dialogs, [`Delete run #${running.id}? This cannot be undone.`, `Delete run #${done.id}? This cannot be undone.`]);
    // Gone from the home page's list too.
    await page.waitForSelector(`#runs-msg`, { state: 'attached' });
    await page.waitForFunction((p) => document.querySelector(`button[data-delete="${p}"]`) === null
      && document.querySelector('button[data-delete^="/api/runs/"]') !== null, `/api/runs/${done.id}`);
  } finally {
    page.off('dialog', accept);
  }
});

await check('the places where vehicles on batteries land are on the map', async () => {
  const id = (await api('POST', '/api/runs', { scenario: 'paper-dynamic', variant: 'endurance-sites', seed: 2, duration: 20 })).id;
  await waitRun(id);
  await page.goto(`${base}/runs/${id}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.step === 20);
  // The five rotors' launch points and the two pads, each drawn once.
  const homes = await view(() => window.uavsearch.view.homes);
  assert.equal(homes.length, 7, JSON.stringify(homes));
  assert.ok(homes.some((p) => p.x === 1000 && p.y === 740));
  await page.waitForFunction(() => window.uavsearch.view.map.homesDrawn === 7);
  assert.ok(await page.locator('div.legend span', { hasText: 'landing place' }).isVisible());
  await page.screenshot({ path: path.join(shots, 'run-landing-places.png') });
  const plain = (await api('POST', '/api/runs', { scenario: 'paper-dynamic', variant: 'S3', seed: 2, duration: 20 })).id;
  await waitRun(plain);
  await page.goto(`${base}/runs/${plain}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.step === 20);
  assert.equal(await view(() => window.uavsearch.view.homes.length), 0);
  assert.equal(await page.locator('div.legend span', { hasText: 'landing place' }).isVisible(), false);
});

await check('no console errors', async () => {
  // Chromium logs every 4xx answer as a console error; the editor's 422
  // above is the answer under test, not a fault.
  // So is the deletion's 409 refusal, and a 404 of the deleted run from a
  // request its page had in flight.
  const faults = errors.filter((e) => !e.includes('status of 422') && !e.includes('status of 409')
    && !(e.includes('status of 404') && e.includes(`/api/runs/${deletedRun}`)));
  assert.deepEqual(faults, []);
  assert.deepEqual(await view(() => window.uavsearch.errors), []);
});

await browser.close();
if (failed()) {
  console.log(`${failed()} browser check(s) failed`);
  process.exit(1);
}
console.log('all browser checks passed');
