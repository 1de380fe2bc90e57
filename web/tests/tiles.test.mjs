// The base map of `serve --tiles`: this test serves XYZ tiles itself (a
// solid red 256 px PNG for any z/x/y), starts the real uavsearch binary
// with --tiles pointing at them, imports the GeoJSON fixture, runs it, and
// checks in Chromium that the dashboard fetched the tiles over the area
// at a sensible zoom and drew them under the heat map.
//
//   UAVSEARCH_BIN=./target/debug/uavsearch node web/tests/tiles.test.mjs
import { chromium } from 'playwright-core';
import { serve, tileServer } from './serve.mjs';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const bin = process.env.UAVSEARCH_BIN || path.join(here, '../../target/debug/uavsearch');

const { port: tport, requests } = await tileServer([255, 0, 0]);
const { base, api, server } = await serve(bin, ['--tiles', `http://127.0.0.1:${tport}/{z}/{x}/{y}.png`]);

let failed = 0;
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  page.setDefaultTimeout(60_000);
  const lake = JSON.parse(fs.readFileSync(path.join(here, '../../tests/fixtures/lake.geojson'), 'utf8'));
  const m = await api('POST', '/api/missions/import?base=paper-homogeneous', lake);
  const id = (await api('POST', '/api/runs', { mission_id: m.id, seed: 1, duration: 20 })).id;
  for (;;) {
    const r = await api('GET', `/api/runs/${id}`);
    if (!['queued', 'running'].includes(r.status)) break;
    await new Promise((res) => setTimeout(res, 100));
  }
  await page.goto(`${base}/runs/${id}`);
  await page.waitForFunction(() => window.uavsearch.view.done && window.uavsearch.view.map.tilesDrawn);
  // Tiles of the area (10.0-10.03 E, 46.0-46.02 N) at a zoom whose
  // pixels are near the map's: about 3.4 m a pixel here, zoom 15.
  assert.ok(requests.length > 0 && requests.length <= 64, `${requests.length} tiles`);
  for (const [z, x, y] of requests) {
    const n = 2 ** z;
    const lon = (x / n) * 360 - 180;
    const lat = (Math.atan(Math.sinh(Math.PI * (1 - (2 * (y + 1)) / n))) * 180) / Math.PI;
    assert.ok(z >= 13 && z <= 17, `zoom ${z}`);
    assert.ok(lon <= 10.03 && lon + 360 / n >= 10.0 && lat <= 46.02, `tile ${z}/${x}/${y}`);
  }
  // The red tiles show through the heat inside the area.
  const px = await page.evaluate(() => {
    const map = window.uavsearch.view.map;
    const [sx, sy] = map.toScreen(map.grid.width / 2, map.grid.height * 0.1);
    const dpr = window.devicePixelRatio || 1;
    return Array.from(map.canvas.getContext('2d').getImageData(Math.round(sx * dpr), Math.round(sy * dpr), 1, 1).data);
  });
  assert.ok(px[0] > 120 && px[0] > px[2], `pixel ${px}`);
  console.log('- the base map is drawn from the tiles --tiles names ... ok');
} catch (e) {
  failed++;
  console.log('- the base map is drawn from the tiles --tiles names ... FAILED');
  console.log(e);
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
process.exit(failed ? 1 : 0);
