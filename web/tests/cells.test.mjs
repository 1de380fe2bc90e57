// Unit tests of the dashboard's cell codec (web/js/cells.js) with node's
// test runner:
//
//   node --test web/tests/
//
// The byte vectors are computed by hand from the format Cells::encode
// (src/server/frame.rs) writes: per run a little-endian u32 first index
// and u16 length, then the run's p bytes, then its chi bytes; base64 on
// the wire. cells.fixture.json holds cases whose base64 a Rust test
// (src/server/web.rs) checks against the real encoder.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { applyCells, decodeCells, forEachRun, readCells } from '../js/cells.js';

const fixture = JSON.parse(fs.readFileSync(new URL('./cells.fixture.json', import.meta.url), 'utf8'));
const fixtureCase = (name) => {
  const c = fixture.cases.find((x) => x.name.startsWith(name));
  assert.ok(c, `fixture case ${name}`);
  return c;
};
const bytes = (...b) => Uint8Array.from(b);
const fnv1a = (b) => { let h = 0x811c9dc5; for (const x of b) h = Math.imul(h ^ x, 0x01000193) >>> 0; return h; };

// Maps of n cells, every byte `fill` (to see which cells were written).
const maps = (n, fill = 99) => ({ p: new Uint8Array(n).fill(fill), u: new Uint8Array(n).fill(fill) });

test('the Rust test vector of frame.rs decodes to its cells', () => {
  const b = decodeCells('BwAAAAMAAQIDBAUGLAEAAAEAgAn/////AQD/AA==');
  assert.deepEqual(b, bytes(
    7, 0, 0, 0, 3, 0, 1, 2, 3, 4, 5, 6, // run at 7: three cells
    44, 1, 0, 0, 1, 0, 128, 9, //          run at 300: one
    255, 255, 255, 255, 1, 0, 255, 0)); // run at 2^32 - 1: one
  assert.deepEqual(readCells(b), { index: [7, 8, 9, 300, 4294967295], p: [1, 2, 3, 128, 255], u: [4, 5, 6, 9, 0] });
});

test('hand-computed vectors are the fixture\'s base64', () => {
  const hand = {
    'empty': [],
    'a single cell': [0, 0, 0, 0, 1, 0, 255, 0],
    'the last cell': [19, 0, 0, 0, 1, 0, 128, 51],
    'runs of 3, 1, 2 and 1': [
      0, 0, 0, 0, 3, 0, 0, 1, 254, 255, 254, 1,
      4, 0, 0, 0, 1, 0, 255, 0,
      10, 0, 0, 0, 2, 0, 128, 51, 127, 204,
      19, 0, 0, 0, 1, 0, 7, 9],
    'descending': [5, 0, 0, 0, 1, 0, 1, 3, 4, 0, 0, 0, 1, 0, 2, 4],
    'the two highest': [254, 255, 255, 255, 2, 0, 10, 20, 30, 40],
    'indices of two and three bytes': [44, 1, 0, 0, 1, 0, 1, 4, 0x70, 0x11, 0x01, 0, 2, 0, 2, 3, 5, 6],
  };
  for (const [name, b] of Object.entries(hand)) {
    assert.deepEqual(decodeCells(fixtureCase(name).base64), bytes(...b), name);
  }
  assert.equal(Object.keys(hand).length, fixture.cases.length, 'a hand vector for every fixture case');
});

test('every fixture case decodes to its cells', () => {
  for (const c of fixture.cases) {
    assert.deepEqual(readCells(decodeCells(c.base64)), { index: c.index, p: c.p, u: c.u }, c.name);
  }
});

test('empty cells change nothing', () => {
  const m = maps(20);
  const touched = [];
  assert.equal(decodeCells('').length, 0);
  assert.equal(applyCells(decodeCells(''), m.p, m.u, touched), true);
  assert.deepEqual(touched, []);
  assert.deepEqual(m, maps(20));
});

test('cells apply to the maps of a 5 x 4 grid, the last cell included', () => {
  const m = maps(20);
  const touched = [];
  assert.equal(applyCells(decodeCells(fixtureCase('runs of 3, 1, 2 and 1').base64), m.p, m.u, touched), true);
  assert.deepEqual(touched, [[0, 3], [4, 1], [10, 2], [19, 1]]);
  const want = maps(20);
  [[0, 0, 255], [1, 1, 254], [2, 254, 1], [4, 255, 0], [10, 128, 127], [11, 51, 204], [19, 7, 9]]
    .forEach(([k, p, u]) => { want.p[k] = p; want.u[k] = u; });
  assert.deepEqual(m, want);
  // A single cell: the grid's last.
  const one = maps(20);
  const t1 = [];
  applyCells(decodeCells(fixtureCase('the last cell').base64), one.p, one.u, t1);
  assert.deepEqual(t1, [[19, 1]]);
  assert.equal(one.p[19], 128);
  assert.equal(one.u[19], 51);
  assert.equal(one.p[18], 99);
});

test('cells beyond the maps are ignored', () => {
  const m = maps(20);
  const touched = [];
  // A run that starts inside the grid and ends past it.
  assert.equal(applyCells(bytes(18, 0, 0, 0, 3, 0, 1, 2, 3, 4, 5, 6), m.p, m.u, touched), true);
  assert.deepEqual(touched, [[18, 2]]);
  assert.deepEqual([m.p[18], m.p[19], m.u[18], m.u[19]], [1, 2, 4, 5]);
  for (const name of ['the two highest', 'indices of two and three bytes']) {
    const t = [];
    const before = maps(400);
    const after = maps(400);
    applyCells(decodeCells(fixtureCase(name).base64), after.p, after.u, t);
    assert.deepEqual(t, name.startsWith('indices') ? [[300, 1]] : [], name);
    if (name.startsWith('indices')) { before.p[300] = 1; before.u[300] = 4; }
    assert.deepEqual(after, before, name);
  }
});

test('a stretch longer than a u16 length is two runs', () => {
  const { start, count } = fixture.long_run;
  // 65,537 cells from 10: a run of 65,535 (0xffff) at 10, then one of 2
  // at 10 + 65,535 = 65,545 = 0x00010009.
  const b = [0x0a, 0, 0, 0, 0xff, 0xff];
  for (let k = 0; k < 65535; k++) b.push(k % 251);
  for (let k = 0; k < 65535; k++) b.push(255 - (k % 256));
  b.push(0x09, 0x00, 0x01, 0x00, 2, 0, 65535 % 251, 65536 % 251, 255 - (65535 % 256), 255 - (65536 % 256));
  const blob = Uint8Array.from(b);
  // The Rust encoder writes these very bytes (the fixture's length, headers and digest).
  assert.equal(blob.length, fixture.long_run.bytes);
  for (const { at, hex } of fixture.long_run.heads) assert.equal(Buffer.from(blob.slice(at, at + 6)).toString('hex'), hex);
  assert.equal(fnv1a(blob).toString(16).padStart(8, '0'), fixture.long_run.fnv1a32);
  const runs = [];
  assert.equal(forEachRun(blob, (s, len, at) => runs.push([s, len, at])), true);
  assert.deepEqual(runs, [[10, 65535, 6], [65545, 2, 6 + 2 * 65535 + 6]]);
  // Through base64, onto a grid whose last cell is the run's last.
  const n = start + count;
  const m = maps(n);
  const touched = [];
  assert.equal(applyCells(decodeCells(Buffer.from(blob).toString('base64')), m.p, m.u, touched), true);
  assert.deepEqual(touched, [[10, 65535], [65545, 2]]);
  assert.equal(touched[1][0] + touched[1][1], n);
  assert.equal(m.p[9], 99);
  for (const k of [0, 1, 250, 251, 65534, 65535, 65536]) {
    assert.equal(m.p[start + k], k % 251, `p of cell ${k}`);
    assert.equal(m.u[start + k], 255 - (k % 256), `chi of cell ${k}`);
  }
  const c = readCells(blob);
  assert.equal(c.index.length, count);
  assert.ok(c.index.every((i, k) => i === start + k));
});

test('a run of exactly 65,535 cells is one', () => {
  const b = new Uint8Array(6 + 2 * 65535);
  b.set([0, 0, 0, 0, 0xff, 0xff]);
  b.fill(7, 6, 6 + 65535);
  b.fill(8, 6 + 65535);
  const c = readCells(b);
  assert.equal(c.index.length, 65535);
  assert.equal(c.index[65534], 65534);
  assert.ok(c.p.every((v) => v === 7) && c.u.every((v) => v === 8));
});

test('a run of no cells is read as none (as the Rust decoder does)', () => {
  assert.deepEqual(readCells(bytes(5, 0, 0, 0, 0, 0)), { index: [], p: [], u: [] });
});

test('malformed runs are refused; the whole runs before the fault still apply', () => {
  const good = decodeCells(fixtureCase('runs of 3, 1, 2 and 1').base64);
  // Cut in a header, in a body, and right after a header.
  for (const cut of [5, 11, 12 + 3, 12 + 6, good.length - 1]) {
    const b = good.slice(0, cut);
    assert.equal(readCells(b), null, `cut at ${cut}`);
    const m = maps(20);
    const touched = [];
    assert.equal(applyCells(b, m.p, m.u, touched), false, `cut at ${cut}`);
    const whole = { 5: 0, 11: 0, 15: 1, 18: 1 }[cut] ?? 3;
    assert.deepEqual(touched, [[0, 3], [4, 1], [10, 2]].slice(0, whole), `cut at ${cut}`);
    // Nothing written past the applied runs.
    assert.equal(m.p[19], 99);
  }
  // Indices past 2^32 - 1.
  assert.equal(readCells(bytes(255, 255, 255, 255, 2, 0, 0, 0, 0, 0)), null);
  const m = maps(20);
  assert.equal(applyCells(bytes(255, 255, 255, 255, 2, 0, 0, 0, 0, 0), m.p, m.u, []), false);
  // Not base64.
  assert.throws(() => decodeCells('not base64!'));
});
