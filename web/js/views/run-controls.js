// A live run's controls: pause, resume, speed, lose a UAV, and the map
// tools that draw a denied area or add a prior; each sends a command and
// shows the server's answer beneath.
import { api, errorText } from '../api.js';
import { h } from '../dom.js';

export class RunControls {
  // `onApplied()` runs after the server accepted a command.
  constructor(id, canvas, onApplied) {
    this.id = id;
    this.canvas = canvas;
    this.onApplied = onApplied;
    this.tool = null;           // 'area' | 'prior' | null
    this.loseSel = null;
    this.box = h('div', { class: 'controls', id: 'live-controls', hidden: true });
    this.msg = h('div', { class: 'msg', role: 'status', id: 'command-msg' });
  }

  get hidden() { return this.box.hidden; }

  show(speedNow) {
    const speed = h('input', { type: 'number', id: 'speed', min: 0.01, max: 1000, step: 'any', value: speedNow });
    this.loseSel = h('select', { id: 'lose-uav', 'aria-label': 'UAV to lose' });
    this.areaBtn = h('button', { type: 'button', class: 'secondary', id: 'tool-area', 'aria-pressed': 'false', onclick: () => this.setTool('area') }, 'Draw denied area');
    this.priorBtn = h('button', { type: 'button', class: 'secondary', id: 'tool-prior', 'aria-pressed': 'false', onclick: () => this.setTool('prior') }, 'Add prior');
    this.box.replaceChildren(
      h('button', { type: 'button', id: 'pause', onclick: () => this.command({ kind: 'pause' }) }, 'Pause'),
      h('button', { type: 'button', id: 'resume', onclick: () => this.command({ kind: 'resume' }) }, 'Resume'),
      h('label', {}, 'Speed', speed),
      h('button', { type: 'button', class: 'secondary', id: 'set-speed', onclick: () => this.command({ kind: 'set_speed', speed: Number(speed.value) }) }, 'Set speed'),
      h('label', {}, 'UAV', this.loseSel),
      h('button', { type: 'button', class: 'secondary', id: 'lose', onclick: () => this.command({ kind: 'lose_uav', uav: Number(this.loseSel.value) }) }, 'Lose UAV'),
      this.areaBtn, this.priorBtn);
    this.box.hidden = false;
  }

  hide() {
    this.box.hidden = true;
    this.tool = null;
    this.canvas.classList.remove('drawing');
  }

  // The UAVs that can be lost: the active ones of record `rec`.
  fillLose(rec) {
    if (!this.loseSel) return;
    const uavs = rec ? rec.uavs.filter((u) => u.active) : [];
    const keep = this.loseSel.value;
    this.loseSel.replaceChildren(...uavs.map((u) => h('option', { value: u.id }, `UAV ${u.id}`)));
    if (keep) this.loseSel.value = keep;
  }

  setTool(t) {
    this.tool = this.tool === t ? null : t;
    this.areaBtn.setAttribute('aria-pressed', String(this.tool === 'area'));
    this.priorBtn.setAttribute('aria-pressed', String(this.tool === 'prior'));
    this.canvas.classList.toggle('drawing', !!this.tool);
    this.msg.textContent = this.tool === 'area' ? 'Drag on the map from the centre outwards to draw a circle.' : this.tool === 'prior' ? 'Click the map where a target may be.' : '';
    this.msg.className = 'msg';
  }

  // The map's tools (world coordinates, metres): a click with the prior
  // tool, the end of a circle drag with the area tool.
  prior(x, y) {
    this.command({ kind: 'add_prior', prior: { x: Math.round(x), y: Math.round(y), c: 0.5, v: 50 } });
    this.setTool('prior');
  }

  area(x, y, r) {
    if (r >= 5) this.command({ kind: 'add_denied_area', area: { shape: { kind: 'circle', x: Math.round(x), y: Math.round(y), radius: Math.round(r) } } });
    this.setTool('area');
  }

  async command(body) {
    try {
      const e = await api('POST', `/api/runs/${this.id}/commands`, body);
      this.msg.textContent = `${body.kind.replace(/_/g, ' ')}: applied before step ${e.step} (t = ${e.t.toFixed(0)} s)`;
      this.msg.className = 'msg okmsg';
      this.onApplied();
    } catch (e) {
      this.msg.textContent = `${body.kind.replace(/_/g, ' ')} refused: ${errorText(e)}`;
      this.msg.className = 'msg error';
    }
  }
}
