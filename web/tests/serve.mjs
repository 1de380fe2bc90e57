// What the browser tests share: named checks with a screenshot on
// failure, the real uavsearch binary on a free port with a fresh
// database, and solid PNG tiles for a base map.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { client } from './client.mjs';

// A solid-colour RGB PNG (signature, IHDR, IDAT, IEND with CRCs).
export function png(size, [r, g, b]) {
  const crcTable = Array.from({ length: 256 }, (_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c >>> 0;
  });
  const crc = (buf) => {
    let c = 0xffffffff;
    for (const x of buf) c = crcTable[(c ^ x) & 0xff] ^ (c >>> 8);
    return (c ^ 0xffffffff) >>> 0;
  };
  const chunk = (type, data) => {
    const t = Buffer.from(type, 'ascii');
    const len = Buffer.alloc(4); len.writeUInt32BE(data.length);
    const c = Buffer.alloc(4); c.writeUInt32BE(crc(Buffer.concat([t, data])));
    return Buffer.concat([len, t, data, c]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(size, 0); ihdr.writeUInt32BE(size, 4);
  ihdr[8] = 8; ihdr[9] = 2; // 8-bit RGB
  const row = Buffer.concat([Buffer.from([0]), Buffer.from(Array(size).fill([r, g, b]).flat())]);
  const raw = Buffer.concat(Array(size).fill(row));
  return Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]), chunk('IHDR', ihdr),
    chunk('IDAT', zlib.deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}


// `uavsearch serve` with `args` on a fresh database, once it answers:
// { base, api, server, dir }.
export async function serve(bin, args = []) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'uavsearch-browser-'));
  const port = 18000 + Math.floor(Math.random() * 1000);
  const server = spawn(bin, ['serve', '--addr', `127.0.0.1:${port}`, '--db', path.join(dir, 't.db'), ...args],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  const base = `http://127.0.0.1:${port}`;
  const api = client(base);
  for (let k = 0; ; k++) {
    try { await api('GET', '/api/health'); break; } catch (e) {
      if (k > 300) throw e;
      await new Promise((r) => setTimeout(r, 100));
    }
  }
  return { base, api, server, dir };
}

// An XYZ tile server on a free port answering a solid `rgb` tile for any
// /z/x/y.png (CORS allowed): { port, requests ([z, x, y] each) }.
export async function tileServer(rgb) {
  const tile = png(256, rgb);
  const requests = [];
  const tiles = http.createServer((req, res) => {
    const m = req.url.match(/^\/(\d+)\/(\d+)\/(\d+)\.png$/);
    if (!m) { res.writeHead(404); res.end(); return; }
    requests.push(m.slice(1).map(Number));
    res.writeHead(200, { 'Content-Type': 'image/png', 'Access-Control-Allow-Origin': '*' });
    res.end(tile);
  });
  await new Promise((r) => tiles.listen(0, '127.0.0.1', r));
  tiles.unref();
  return { port: tiles.address().port, requests };
}

// A named check of a browser test: prints ok or FAILED with the error and
// a screenshot of the page (`shots/failed-PREFIX-NAME.png`); `failed()`
// counts the failures so far.
export function checks(page, shots, prefix) {
  let failed = 0;
  async function check(name, fn) {
    process.stdout.write(`- ${name} ... `);
    try {
      await fn();
      console.log('ok');
    } catch (e) {
      failed++;
      console.log('FAILED');
      console.log(e);
      await page.screenshot({ path: path.join(shots, `failed-${prefix}${name.replace(/\W+/g, '-')}.png`) }).catch(() => {});
    }
  }
  return { check, failed: () => failed };
}
