// The REST helper of the browser test and the fleet measurement.
import assert from 'node:assert/strict';

// api(method, path, body) against the server at `base`: the answer's JSON,
// asserting a 2xx status (the message names the call and the answer).
export function client(base) {
  return async function api(method, p, body) {
    const r = await fetch(base + p, {
      method,
      headers: body ? { 'Content-Type': 'application/json' } : {},
      body: body ? JSON.stringify(body) : undefined,
    });
    const data = await r.json();
    assert.ok(r.ok, `${method} ${p}: ${JSON.stringify(data)}`);
    return data;
  };
}
