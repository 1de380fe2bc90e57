// The mission editor on the map, in Chromium against the real binary
// (started here with its own base-map tiles): draw a concave area with a
// hole, a segment, a prior and starts by clicking; see a start outside the
// area refused at that start; edit the polygon's vertices; save; start a
// run and check on the streamed positions that every vehicle stays in the
// area and out of the hole; drop a KML file and a bad GeoJSON file onto
// the page.
//
//   UAVSEARCH_BIN=./target/debug/uavsearch node web/tests/editor.test.mjs
import { chromium } from 'playwright-core';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { checks, serve, tileServer } from './serve.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const bin = process.env.UAVSEARCH_BIN || path.join(here, '../../target/debug/uavsearch');
const shots = process.env.SCREENSHOTS || path.join(here, '../../target/screenshots');
fs.mkdirSync(shots, { recursive: true });

const { port: tport, requests } = await tileServer([200, 230, 200]);
const { base, api, server } = await serve(bin, ['--tiles', `http://127.0.0.1:${tport}/{z}/{x}/{y}.png`]);

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'],
});
const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
page.setDefaultTimeout(60_000);
const errors = [];
page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
page.on('pageerror', (e) => errors.push(String(e)));

const { check, failed } = checks(page, shots, 'editor-');
const view = (f, arg) => page.evaluate(f, arg);
const features = () => view(() => window.uavsearch.view.features.map((f) => ({ role: f.role, kind: f.kind, n: f.ring ? f.ring.length : 1, props: f.props })));

let box;
// A click at fractions of the map canvas.
const at = (fx, fy) => [box.x + box.width * fx, box.y + box.height * fy];
const click = async (fx, fy) => { await page.mouse.click(...at(fx, fy)); };
async function polygon(tool, pts) {
  await page.click(`#tool-${tool}`);
  for (const [fx, fy] of pts) await click(fx, fy);
  await click(...pts[0]);
}

// The concave area (a U), its hole (in the left arm), a segment (in the
// right arm), a prior point and three starts.
const U = [[0.15, 0.15], [0.85, 0.15], [0.85, 0.85], [0.62, 0.85], [0.62, 0.45], [0.38, 0.45], [0.38, 0.85], [0.15, 0.85]];
const HOLE = [[0.2, 0.5], [0.32, 0.5], [0.32, 0.62], [0.2, 0.62]];
let missionId;

await check('the editor opens on a scenario\'s features over the base map', async () => {
  await page.goto(`${base}/editor?from=scenario:lake-search`);
  await page.waitForFunction(() => window.uavsearch.view.features && window.uavsearch.view.features.length > 0);
  const roles = (await features()).map((f) => f.role);
  assert.deepEqual(roles.filter((r) => r === 'area' || r === 'hole'), ['area', 'hole']);
  assert.equal(roles.filter((r) => r === 'start').length, 5);
  assert.equal(await page.inputValue('#editor-drawn'), '3');
  await page.waitForFunction(() => window.uavsearch.view.map.tilesDrawn === true);
  assert.ok(requests.length > 0 && requests.every(([z]) => z >= 12 && z <= 16), JSON.stringify(requests.slice(0, 5)));
  // The cursor's lon/lat: over the lake's area, near 46.36 N, 14.09 E.
  box = await page.locator('#editor-map').boundingBox();
  await page.mouse.move(...at(0.5, 0.5));
  const text = await view(() => { window.uavsearch.view.map.render(); return window.uavsearch.view.map.cursorText; });
  assert.ok(/^46\.3\d+° N, 14\.\d+° E$/.test(text), text);
  await page.screenshot({ path: path.join(shots, 'editor-lake-search.png') });
});

await check('a concave area with a hole, a segment, a prior and starts are drawn by clicking', async () => {
  await page.selectOption('#editor-source', 'scenario:paper-homogeneous');
  await page.click('#editor-load');
  await page.waitForFunction(() => document.getElementById('editor-map-msg').textContent.includes('paper-homogeneous'));
  await page.click('#editor-clear');
  assert.equal((await features()).length, 0);
  await polygon('area', U);
  await polygon('hole', HOLE);
  await polygon('segment', [[0.66, 0.55], [0.8, 0.55], [0.8, 0.8], [0.66, 0.8]]);
  await page.fill('#prop-poa', '0.6');
  await page.click('#tool-blob');
  await click(0.27, 0.75);
  await page.click('#tool-start');
  for (const [fx, fy] of [[0.45, 0.25], [0.55, 0.25], [0.7, 0.35]]) await click(fx, fy);
  const f = await features();
  assert.deepEqual(f.map((x) => `${x.role}:${x.kind}:${x.n}`),
    ['area:polygon:8', 'hole:polygon:4', 'prior:polygon:4', 'prior:point:1', 'start:point:1', 'start:point:1', 'start:point:1']);
  assert.equal(f[2].props.poa, 0.6);
  assert.deepEqual(f[3].props, { c: 0.3, v: 50 });
  assert.deepEqual(f.slice(4).map((x) => x.props.type), ['rotor', 'rotor', 'rotor']);
  await page.fill('#editor-name', 'drawn U');
  await page.fill('#editor-drawn', '2');
});

await check('a start outside the area is refused at that start, on the map', async () => {
  await click(0.5, 0.7); // in the U's notch: outside the area
  await page.click('#editor-save');
  await page.waitForSelector('#editor-map-msg.error');
  const msg = await page.textContent('#editor-map-msg');
  assert.ok(msg.startsWith('Feature #7 (start):'), msg);
  assert.equal(await view(() => window.uavsearch.view.errorIndex), 7);
  assert.equal(await view(() => window.uavsearch.view.map.selected), 7);
  await page.waitForSelector('#feature-list tr.refused[data-feature="7"]');
  await page.screenshot({ path: path.join(shots, 'editor-refused.png') });
  // Removed with the Delete key (the map has the focus).
  await page.click('#tool-select');
  await page.focus('#editor-map');
  await page.keyboard.press('Delete');
  assert.equal((await features()).length, 7);
});

await check('the area\'s vertices are dragged, added and removed', async () => {
  await page.click('#tool-select');
  // The page's layout does not move the map between tools.
  assert.deepEqual(await page.locator('#editor-map').boundingBox(), box);
  await click(0.5, 0.3); // inside the area, in no other feature
  assert.equal(await view(() => window.uavsearch.view.map.selected), 0);
  const before = await view(() => window.uavsearch.view.features[0].ring.map((p) => p.slice()));
  // Drag the north-east corner a little further out.
  await page.mouse.move(...at(0.85, 0.15));
  await page.mouse.down();
  await page.mouse.move(...at(0.88, 0.12), { steps: 5 });
  await page.mouse.up();
  let ring = await view(() => window.uavsearch.view.features[0].ring);
  assert.equal(ring.length, 8);
  assert.ok(ring[1][0] > before[1][0] && ring[1][1] > before[1][1], JSON.stringify([before[1], ring[1]]));
  // The midpoint of the west edge adds a vertex; a double click removes it.
  await page.mouse.move(...at(0.15, 0.5));
  await page.mouse.down();
  await page.mouse.move(...at(0.12, 0.5), { steps: 4 });
  await page.mouse.up();
  ring = await view(() => window.uavsearch.view.features[0].ring);
  assert.equal(ring.length, 9);
  await page.mouse.dblclick(...at(0.12, 0.5));
  ring = await view(() => window.uavsearch.view.features[0].ring);
  assert.equal(ring.length, 8);
});

await check('the drawn mission saves, and its run keeps every vehicle in the area and out of the hole', async () => {
  await page.click('#editor-save');
  await page.waitForSelector('#editor-map-msg.okmsg');
  missionId = await view(() => window.uavsearch.view.savedId);
  const fc = await api('GET', `/api/missions/${missionId}/features.geojson`);
  const roles = fc.features.map((f) => f.properties.role);
  assert.deepEqual(roles, ['area', 'hole', 'prior', 'prior', 'start', 'start', 'start']);
  assert.equal(fc.features[0].geometry.coordinates[0].length, 9); // 8 vertices, closed
  assert.deepEqual(fc.targets, { kind: 'drawn', count: 2 });
  assert.equal(fc.name, 'drawn U');
  await page.selectOption('#editor-mode', 'batch');
  await page.click('#editor-run');
  await page.waitForURL(/\/runs\/\d+$/);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.records.length > 100, null, { timeout: 120_000 });
  const result = await view(() => {
    const v = window.uavsearch.view;
    const { cell } = v.hello.grid || v.map.grid;
    const inside = (ring, [x, y]) => {
      let c = false;
      for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
        const [xi, yi] = ring[i]; const [xj, yj] = ring[j];
        if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) c = !c;
      }
      return c;
    };
    const [shell, hole] = v.hello.outline[0];
    let positions = 0; const bad = []; const strict = [];
    for (const r of v.records) {
      if (!r) continue;
      for (const u of r.uavs) {
        if (!u.active) continue;
        positions++;
        // The engine's rule: a vehicle is in the cell whose centre is in
        // the shell and in no hole.
        const c = [(Math.floor(u.x / cell) + 0.5) * cell, (Math.floor(u.y / cell) + 0.5) * cell];
        if (!inside(shell, c) || inside(hole, c)) bad.push([r.t, u.id, u.x, u.y]);
        if (!inside(shell, [u.x, u.y]) || inside(hole, [u.x, u.y])) strict.push([r.t, u.id, u.x, u.y]);
      }
    }
    return { positions, bad: bad.slice(0, 5), strictFirst: strict.slice(0, 3), parts: v.hello.outline.length, rings: v.hello.outline[0].length, shell: shell.length };
  });
  assert.deepEqual(result.bad, []);
  // And the positions themselves (after the start, cell centres).
  assert.deepEqual(result.strictFirst, []);
  assert.ok(result.positions > 300, JSON.stringify(result));
  assert.equal(result.parts, 1);
  assert.equal(result.rings, 2);
  await page.screenshot({ path: path.join(shots, 'editor-run.png') });
});

// A file dropped onto the page, as a browser's drop event carries it.
async function drop(name, text) {
  await page.evaluate(([n, t]) => {
    const dt = new DataTransfer();
    dt.items.add(new File([t], n));
    document.getElementById('main').dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, [name, text]);
}

await check('a KML file dropped onto the page is imported and its features loaded', async () => {
  await page.goto(`${base}/editor?from=scenario:paper-homogeneous`);
  await page.waitForFunction(() => window.uavsearch.view.features && window.uavsearch.view.features.length > 0);
  // Away and back in the app: the earlier view's page handlers are gone,
  // so one drop is one import.
  await page.click('nav a[href="/"]');
  await page.waitForSelector('#start-run');
  await page.click('nav a[href="/editor"]');
  await page.waitForFunction(() => window.uavsearch.view.features && window.uavsearch.view.features.length > 0);
  const before = (await api('GET', '/api/missions?limit=1000')).length;
  await drop('lake.kml', fs.readFileSync(path.join(here, '../../tests/fixtures/lake.kml'), 'utf8'));
  await page.waitForFunction(() => document.getElementById('editor-map-msg').textContent.startsWith('Imported lake.kml'));
  await page.waitForTimeout(300);
  assert.equal((await api('GET', '/api/missions?limit=1000')).length, before + 1);
  const roles = (await features()).map((f) => f.role);
  assert.ok(roles.includes('area') && roles.includes('hole') && roles.includes('start'), roles.join());
  const id = await view(() => window.uavsearch.view.savedId);
  assert.ok(id > missionId);
  assert.equal(await page.inputValue('#editor-source'), `mission:${id}`);
});

await check('a GeoJSON file refused at a feature is shown with that feature marked', async () => {
  const doc = JSON.parse(fs.readFileSync(path.join(here, '../../tests/fixtures/lake.geojson'), 'utf8'));
  // The lake as the area's inner ring: the file's feature k is the
  // editor's k + 1 (the inner ring becomes a hole feature of its own).
  const hole = doc.features.findIndex((f) => f.properties.role === 'hole');
  doc.features[0].geometry.coordinates.push(doc.features[hole].geometry.coordinates[0]);
  doc.features.splice(hole, 1);
  const k = doc.features.findIndex((f) => f.properties.role === 'start');
  doc.features[k].properties.type = 'submarine';
  await drop('bad.geojson', JSON.stringify(doc));
  await page.waitForSelector('#editor-map-msg.error');
  const msg = await page.textContent('#editor-map-msg');
  assert.ok(msg.includes('bad.geojson') && msg.includes('submarine'), msg);
  assert.equal(await view(() => window.uavsearch.view.errorIndex), k + 1);
  assert.deepEqual(await view(() => window.uavsearch.view.features.slice(0, 2).map((f) => f.role)), ['area', 'hole']);
  assert.equal(await page.evaluate(() => document.activeElement.id), 'prop-type');
});

// An RFC 7396 merge patch, as the server applies a variant.
const merged = (doc, patch) => {
  if (patch === null || typeof patch !== 'object' || Array.isArray(patch)) return patch;
  const out = doc && typeof doc === 'object' && !Array.isArray(doc) ? { ...doc } : {};
  for (const [k, v] of Object.entries(patch)) {
    if (v === null) delete out[k]; else out[k] = merged(out[k], v);
  }
  return out;
};

await check('a fleet on batteries keeps its landing sites and relaunches; a landing site is added by a click', async () => {
  const doc = await api('GET', '/api/scenarios/paper-dynamic');
  const sites = merged(doc, doc.variants['endurance-sites']);
  delete sites.variants;
  sites.name = 'pads';
  const { id } = await api('POST', '/api/missions', sites);
  await page.goto(`${base}/editor?from=mission:${id}`);
  await page.waitForFunction(() => window.uavsearch.view.features && window.uavsearch.view.features.length > 0);
  let f = await features();
  assert.equal(f.filter((x) => x.role === 'landing').length, 2);
  const rotors = f.filter((x) => x.role === 'start' && x.props.type === 'rotor');
  assert.ok(rotors.length === 5 && rotors.every((x) => x.props.relaunch === true), JSON.stringify(rotors));
  // A rotor's start shows its battery's fields; turned into the relay
  // (no battery) it loses them, and the save is not refused for them.
  const k = f.findIndex((x) => x.role === 'start' && x.props.type === 'rotor');
  await view((i) => window.uavsearch.view.map.select(i), k);
  assert.ok(await page.isChecked('#prop-relaunch'));
  assert.equal(await page.inputValue('#prop-turnaround'), '60');
  await page.selectOption('#prop-type', 'fixed_wing');
  assert.equal(await page.locator('#prop-relaunch').count(), 0);
  assert.deepEqual(Object.keys((await features())[k].props).sort(), ['heading', 'type']);
  // Another rotor's landing place: typed as "lat, lon", refused when it
  // is not one (the feature keeps what it had), then picked on the map.
  const k2 = (await features()).findIndex((x, i) => i !== k && x.role === 'start' && x.props.type === 'rotor');
  await view((i) => window.uavsearch.view.map.select(i), k2);
  assert.equal(await page.inputValue('#prop-launch'), '');
  const [lon0, lat0] = await view((i) => window.uavsearch.view.features[i].at, k2);
  await page.fill('#prop-launch', `${(lat0 + 0.001).toFixed(6)}, ${lon0.toFixed(6)}`);
  let launch = (await features())[k2].props.launch;
  assert.ok(Math.abs(launch[0] - lon0) < 1e-6 && Math.abs(launch[1] - lat0 - 0.001) < 1e-6, JSON.stringify(launch));
  await page.fill('#prop-launch', 'north of the road');
  assert.equal(await page.evaluate(() => document.getElementById('prop-launch').validity.valid), false);
  assert.deepEqual((await features())[k2].props.launch, launch);
  await page.click('#prop-launch-pick');
  await click(0.15, 0.5);
  const picked = await view(([fx, fy]) => {
    const m = window.uavsearch.view.map;
    const r = m.canvas.getBoundingClientRect();
    return m.toLonLat(r.width * fx, r.height * fy);
  }, [0.15, 0.5]);
  launch = (await features())[k2].props.launch;
  assert.ok(Math.abs(launch[0] - picked[0]) < 1e-4 && Math.abs(launch[1] - picked[1]) < 1e-4, `${launch} ${picked}`);
  assert.equal(await page.inputValue('#prop-launch'), `${launch[1].toFixed(6)}, ${launch[0].toFixed(6)}`);
  // The pick took the click: no feature was placed or selected by it.
  assert.equal((await features()).length, f.length);
  // A pick waits for its own start: another selected first, the click
  // sets nothing.
  await page.click('#prop-launch-pick');
  await view((i) => window.uavsearch.view.map.select(i), k);
  await click(0.6, 0.52);
  assert.deepEqual((await features())[k2].props.launch, launch);
  assert.equal((await features())[k].props.launch, undefined);
  assert.equal(await view(() => window.uavsearch.view.picking), null);
  await page.click('#tool-landing');
  await click(0.3, 0.5);
  f = await features();
  assert.equal(f.filter((x) => x.role === 'landing').length, 3);
  await page.click('#editor-save');
  await page.waitForSelector('#editor-map-msg.okmsg');
  const saved = await view(() => window.uavsearch.view.savedId);
  const m = await api('GET', `/api/missions/${saved}`);
  const { mission } = m;
  assert.equal(mission.landing_sites.length, 3, JSON.stringify(mission.landing_sites));
  assert.equal(mission.fleet.filter((e) => e.relaunch === true).length, 4);
  // The picked landing place is the rotor's launch point, in the mission's metres.
  const rotorsSaved = mission.fleet.filter((e) => e.type === 'rotor');
  assert.equal(rotorsSaved.filter((e) => e.launch && Math.hypot(e.launch.x - e.x, e.launch.y - e.y) > 50).length, 1, JSON.stringify(rotorsSaved));
  assert.equal(mission.fleet.filter((e) => e.type === 'fixed_wing').length, 2);
  await page.screenshot({ path: path.join(shots, 'editor-landing-sites.png') });
});

await check('no console errors', async () => {
  // Chromium logs the 422 answers under test as console errors.
  assert.deepEqual(errors.filter((e) => !e.includes('status of 422')), []);
  assert.deepEqual(await view(() => window.uavsearch.errors), []);
});

await browser.close();
server.kill('SIGTERM');
if (failed()) {
  console.log(`${failed()} editor check(s) failed`);
  process.exit(1);
}
console.log('all editor checks passed');
process.exit(0);
