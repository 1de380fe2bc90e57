// The WebSocket client of a run's stream (/api/runs/{id}/stream): connects
// from a step, hands each frame to its handler, and on a dropped
// connection reconnects with back-off from the step the view needs next.
import { token } from './api.js';

// The close code of a stream whose run was deleted.
const DELETED = 4404;

export class RunStream {
  // `on`: hello(frame, from), step(frame), done(frame), plan(frame),
  // lagged(frame); lost() when the connection drops before the run's
  // `done` frame; resumeFrom() the step to reconnect from; gone() when the
  // run was deleted (close code 4404: no reconnection).
  constructor(id, on) {
    this.id = id;
    this.on = on;
    this.ws = null;
    this.closed = false;
    this.sawDone = false;
    this.retries = 0;
    this.retryTimer = null;
  }

  connect(from) {
    if (this.closed) return;
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    const q = new URLSearchParams();
    if (from > 0) q.set('from_step', from);
    if (token()) q.set('token', token());
    const ws = new WebSocket(`${proto}://${location.host}/api/runs/${this.id}/stream${q.toString() ? `?${q}` : ''}`);
    this.ws = ws;
    this.sawDone = false;
    ws.onmessage = (m) => this.dispatch(JSON.parse(m.data), from);
    ws.onclose = (ev) => {
      if (this.ws !== ws || this.closed || this.sawDone) return;
      if (ev.code === DELETED) {
        this.closed = true;
        if (this.on.gone) this.on.gone();
        return;
      }
      this.on.lost();
      const wait = Math.min(5000, 500 * 2 ** this.retries++);
      this.retryTimer = setTimeout(() => this.connect(this.on.resumeFrom()), wait);
    };
  }

  dispatch(f, from) {
    if (f.type === 'step') this.on.step(f);
    else if (f.type === 'hello') { this.retries = 0; this.on.hello(f, from); }
    else if (f.type === 'done') { this.sawDone = true; this.on.done(f); }
    else if (f.type === 'plan') this.on.plan(f);
    else if (f.type === 'lagged') this.on.lagged(f);
  }

  // Drops the current connection (without reconnecting from it) and
  // connects anew from step `from`.
  restart(from) {
    this.sawDone = false;
    if (this.ws) { const old = this.ws; this.ws = null; old.close(); }
    this.connect(from);
  }

  close() {
    this.closed = true;
    clearTimeout(this.retryTimer);
    if (this.ws) this.ws.close();
  }
}
