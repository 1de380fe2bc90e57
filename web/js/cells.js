// The cell codec of the stream's step frames: pure functions, no DOM (node
// imports it in web/tests/cells.test.mjs).
//
// A frame's `cells` is base64 of packed runs of consecutive cell indices,
// as `Cells::encode` (src/server/frame.rs) writes them: per run a
// little-endian u32 first index and u16 length, then that many `p` bytes,
// then as many `chi` bytes. A longer stretch of consecutive cells is split
// into runs of at most 65535. Values are bytes: round(v * 255).

// The bytes of a base64 string (throws on a character outside base64).
export function decodeCells(b64) {
  // The built-in decoder where there is one (Chromium 140 on): a million
  // cells' frame is 2.7 MB of base64.
  if (typeof Uint8Array.fromBase64 === 'function') return Uint8Array.fromBase64(b64);
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}

// Calls visit(start, len, at) for each run in order, `at` the offset of
// its `p` bytes (its `chi` bytes start at `at + len`). Returns true when
// the runs fill `bytes` exactly; false at the first malformed run (a header
// or body cut short, or indices past 2^32 - 1: what the Rust decoder
// refuses), after visiting the runs before it.
export function forEachRun(bytes, visit) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let at = 0;
  while (at < bytes.length) {
    if (at + 6 > bytes.length) return false;
    const start = dv.getUint32(at, true);
    const len = dv.getUint16(at + 4, true);
    at += 6;
    if (at + 2 * len > bytes.length || start + len - 1 > 0xffffffff) return false;
    visit(start, len, at);
    at += 2 * len;
  }
  return true;
}

// Applies packed runs to the maps `p` and `u` (Uint8Arrays; indices beyond
// them are ignored) and pushes each run written, as [start, length]
// clipped to the maps, to `runs`; returns false when the bytes were
// malformed (the whole runs before the fault are applied).
export function applyCells(bytes, p, u, runs) {
  return forEachRun(bytes, (start, len, at) => {
    const n = Math.min(len, p.length - start);
    if (n <= 0) return;
    p.set(bytes.subarray(at, at + n), start);
    u.set(bytes.subarray(at + len, at + len + n), start);
    runs.push([start, n]);
  });
}

// The runs as parallel arrays { index, p, u } (the Rust `Cells`), or null
// for malformed bytes.
export function readCells(bytes) {
  const c = { index: [], p: [], u: [] };
  const ok = forEachRun(bytes, (start, len, at) => {
    for (let i = 0; i < len; i++) {
      c.index.push(start + i);
      c.p.push(bytes[at + i]);
      c.u.push(bytes[at + len + i]);
    }
  });
  return ok ? c : null;
}
