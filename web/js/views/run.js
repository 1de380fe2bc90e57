// A run (/runs/{id}): the map, the time slider and playback, the curves
// and panels, and a live run's controls. Frames from the stream are queued
// and applied per animation frame (all that arrived when following, as
// many as the playback rate allows when playing), then drawn once.
import { api } from '../api.js';
import { applyCells, decodeCells } from '../cells.js';
import { LUT_P, LUT_U } from '../colors.js';
import { conn, h, main, navigate } from '../dom.js';
import { MapView, ramp } from '../map.js';
import { RunStream } from '../stream.js';
import { deleteButton } from './delete.js';
import { RunControls } from './run-controls.js';
import { RunPanels } from './run-panels.js';

const PLAYBACK_STEPS_PER_SECOND = 30;
// Milliseconds of queued frames one animation frame applies at most.
const DRAIN_MS = 12;
// The panels beside the map are redrawn at most this often (ms).
const PANELS_MS = 250;

export class RunView {
  constructor(id) {
    this.id = id;
    this.hello = null;
    this.records = [];          // per step: the record (t, metrics, uavs)
    this.queue = [];            // frames received, not yet applied
    this.step = -1;             // last applied step
    this.target = null;         // when seeking: the step to stop at
    this.playing = false;
    this.done = null;
    this.mode = 'follow';       // follow | paused | play
    this.found = new Map();     // target index -> {x, y, t}
    this.events = [];
    this.layer = 'p';
    this.plan = null;           // the latest `plan` frame of an external session
    this.dirty = true;
    this.closed = false;
    this.build();
    this.stream = new RunStream(id, this.streamHandlers());
    this.stream.connect(0);
    this.raf = requestAnimationFrame(() => this.tick());
    this.poll = setInterval(() => this.refreshRow(), 1500);
    this.refreshRow();
  }

  // The stream's socket and the map's viewport ({s, ox, oy}), which the
  // browser tests reach through window.uavsearch.view.
  get ws() { return this.stream.ws; }
  get view() { return this.map.view; }

  dispose() {
    this.closed = true;
    cancelAnimationFrame(this.raf);
    clearInterval(this.poll);
    this.stream.close();
  }

  build() {
    this.title = h('h1', {}, `Run #${this.id}`);
    this.banner = h('div', { class: 'banner', role: 'status', 'aria-live': 'polite' });
    this.deleteMsg = h('div', { class: 'msg', role: 'status', id: 'delete-msg' });
    const remove = deleteButton({
      what: `run #${this.id}`, path: `/api/runs/${this.id}`, msg: this.deleteMsg, id: 'delete-run',
      onDeleted: () => navigate('/'),
    });
    this.canvas = h('canvas', { id: 'map', tabindex: 0, 'aria-label': 'Map: probability heat map, denied areas, targets and UAVs. Drag to pan, wheel to zoom.' });
    this.panels = new RunPanels();
    this.controls = new RunControls(this.id, this.canvas, () => this.refreshRow());
    this.slider = h('input', { type: 'range', id: 'seek', min: 0, max: 0, value: 0, 'aria-label': 'Step', oninput: () => { this.sliderLabel.textContent = `step ${this.slider.value}`; }, onchange: () => this.seek(Number(this.slider.value)) });
    this.sliderLabel = h('span', { id: 'step-label' }, 'step 0');
    this.playBtn = h('button', { type: 'button', id: 'play', onclick: () => this.togglePlay() }, 'Play');
    const p = this.panels;
    main.append(this.title, h('div', { class: 'row' }, remove, this.deleteMsg), this.banner,
      h('div', { class: 'run' },
        h('div', {},
          h('div', { class: 'mapwrap' }, this.canvas, this.buildLegend()),
          h('div', { class: 'timeline' }, this.playBtn, this.slider, this.sliderLabel),
          this.controls.box, this.controls.msg, p.sessionBox, p.eventsCard),
        h('div', { class: 'charts' }, p.chartU, p.chartR, p.chartT, p.uavCard)));
    this.map = new MapView(this.canvas, {
      changed: () => { this.dirty = true; },
      tool: () => this.controls.tool,
      prior: (x, y) => this.controls.prior(x, y),
      area: (x, y, r) => this.controls.area(x, y, r),
    });
  }

  buildLegend() {
    this.layerBtn = h('button', { type: 'button', class: 'secondary', id: 'layer', onclick: () => this.toggleLayer() }, 'Show uncertainty');
    this.legendRamp = h('span', {}, ramp(LUT_P), ' existence probability 0-1');
    this.legendHomes = h('span', { hidden: true }, 'H landing place');
    return h('div', { class: 'legend' }, this.legendRamp,
      h('span', {}, h('i', { style: 'background:rgba(213,94,0,.35);border:1px solid #d55e00' }), 'denied area'),
      h('span', {}, '◯ true target'), h('span', {}, '★ confirmed'),
      h('span', {}, '▲ UAV (track, footprint, dashed: comm range)'),
      h('span', {}, '— link up'), h('span', {}, '✕ lost'), this.legendHomes, this.layerBtn,
      h('button', { type: 'button', class: 'secondary', onclick: () => { this.map.view = null; this.dirty = true; } }, 'Fit'));
  }

  toggleLayer() {
    this.layer = this.layer === 'p' ? 'u' : 'p';
    this.paintAll();
    this.layerBtn.textContent = this.layer === 'p' ? 'Show uncertainty' : 'Show probability';
    this.legendRamp.replaceChildren(ramp(this.layer === 'p' ? LUT_P : LUT_U), this.layer === 'p' ? ' existence probability 0-1' : ' uncertainty 0-1');
  }

  async refreshRow() {
    try { this.row = await api('GET', `/api/runs/${this.id}`); } catch (e) {
      if (e.status === 404) { this.title.textContent = `Run #${this.id} does not exist`; }
      return;
    }
    const r = this.row;
    const live = r.mode === 'live' && (r.status === 'running' || r.status === 'queued');
    const world = r.world === 'external' ? ' (external world)' : '';
    this.title.textContent = `Run #${this.id} — ${r.scenario || 'mission'}${r.variant ? ` ${r.variant}` : ''}, seed ${r.seed}, ${r.mode}${world}${r.paused ? ', paused' : ''}: ${r.status}`;
    this.panels.showSession(r);
    if (live && this.controls.hidden) { this.controls.show(r.speed); this.fillLose(); }
    if (!live && !this.controls.hidden) this.controls.hide();
  }

  fillLose() {
    if (this.hello) this.controls.fillLose(this.records[this.step]);
  }

  // ------------------------------------------------------------ the stream

  streamHandlers() {
    return {
      hello: (f, from) => this.onHello(f, from),
      step: (f) => this.queue.push(f),
      done: (f) => this.queue.push(f),
      plan: (f) => { this.plan = f; this.dirty = true; },
      lagged: (f) => { this.banner.textContent = `Fell ${f.missed} frames behind; catching up from storage at step ${f.next_step}.`; },
      lost: () => {
        conn.textContent = 'connection lost; reconnecting…';
        conn.className = 'conn bad';
        this.banner.textContent = `Connection lost at step ${this.step}; reconnecting…`;
      },
      resumeFrom: () => this.lastNeeded(),
      gone: () => {
        conn.textContent = '';
        this.banner.textContent = `Run #${this.id} was deleted.`;
      },
    };
  }

  lastNeeded() {
    const last = this.queue.length ? this.queue[this.queue.length - 1].step : this.step;
    return (last === undefined ? this.step : last) + 1;
  }

  onHello(f, from) {
    const first = !this.hello;
    this.hello = f;
    conn.textContent = 'connected';
    conn.className = 'conn';
    if (this.seeking) {
      this.banner.textContent = '';
      this.seeking = false;
    } else if (!first) this.banner.textContent = `Reconnected; resuming from step ${from}.`;
    if (first) {
      const n = f.grid.nx * f.grid.ny;
      this.p = new Uint8Array(n);
      this.u = new Uint8Array(n);
      this.map.setGrid(f.grid);
      this.map.setOutline(f.outline);
      this.map.setLonLat(f.lon_lat);
      this.map.setTiles(f.tiles);
      this.types = f.mission.vehicle_types;
      this.fleet = f.mission.fleet;
      this.homes = landingPlaces(f.mission);
      this.legendHomes.hidden = this.homes.length === 0;
      this.duration = f.mission.duration || f.steps_total;
      this.slider.max = f.steps_total;
    }
    if (first && f.status === 'done') { this.mode = 'follow'; }
  }

  seek(k) {
    this.seeking = true;
    this.queue = [];
    this.target = k;
    this.mode = 'paused';
    this.playing = false;
    this.playBtn.textContent = 'Play';
    this.stream.restart(k);
  }

  togglePlay() {
    if (this.mode === 'play') {
      this.mode = 'paused';
      this.playBtn.textContent = 'Play';
      return;
    }
    if (this.done && this.step >= this.doneStep) this.seek(0);
    this.mode = 'play';
    this.target = null;
    this.playBtn.textContent = 'Pause playback';
    this.lastPlay = performance.now();
  }

  // ------------------------------------------------------------ frames

  applyFrame(f) {
    if (f.type === 'done') {
      this.onDone(f);
      return;
    }
    if (f.full) { this.p.fill(0); this.u.fill(0); }
    const runs = [];
    applyCells(decodeCells(f.cells), this.p, this.u, runs);
    if (f.full) this.paintAll(); else this.paint(runs);
    this.records[f.step] = f;
    this.step = f.step;
    this.areas = f.areas;
    this.links = f.links;
    for (const e of f.events) {
      if (e.kind === 'target_found') this.found.set(e.target, { x: e.x, y: e.y, t: e.t });
      if (this.events.length < 500) this.events.push(e);
    }
    if (Number(this.slider.max) < f.step) this.slider.max = f.step;
    this.dirty = true;
  }

  onDone(f) {
    this.done = f;
    this.doneStep = this.step;
    const s = f.summary;
    this.banner.textContent = `Run ${f.status}${s && s.targets_found !== undefined ? `: ${s.targets_found} of ${s.targets_total} targets found${s.time_all_found != null ? `, all by ${s.time_all_found.toFixed(0)} s` : ''}` : ''}.`;
    if (this.mode === 'follow') this.mode = 'paused';
    this.refreshRow();
  }

  tick() {
    if (this.closed) return;
    this.raf = requestAnimationFrame(() => this.tick());
    if (!this.hello) return;
    const applied = this.drain(this.budget());
    if (applied) {
      this.slider.value = this.step;
      this.sliderLabel.textContent = `step ${this.step} · t = ${(this.records[this.step] || {}).t ?? 0} s`;
      this.panelsBehind = true;
    }
    // The table, the events and the curves follow the map at most every
    // PANELS_MS while steps stream in (a run followed live at its pace
    // updates them every step), and at once when the view stops (paused,
    // a seek's step reached, the run's end).
    const now = performance.now();
    const panels = this.panelsBehind && (this.mode === 'paused' || now - (this.panelsAt || 0) >= PANELS_MS);
    if (panels) {
      this.panelsBehind = false;
      this.panelsAt = now;
      this.panels.updateUavs(this.records[this.step]);
      this.panels.updateEvents(this.events, this.step);
      this.fillLose();
    }
    if (applied || this.dirty || panels) {
      this.render(panels);
      this.dirty = false;
    }
  }

  // How many frames this animation frame may apply: all when following or
  // paused, the playback rate's share of the time since the last when playing.
  budget() {
    if (this.mode !== 'play') return Infinity;
    const now = performance.now();
    const budget = Math.floor((now - this.lastPlay) / 1000 * PLAYBACK_STEPS_PER_SECOND);
    if (budget > 0) this.lastPlay = now;
    return budget;
  }

  // Applies queued frames, up to `budget` of them and, when paused, up to
  // the seek target; returns how many it applied.
  drain(budget) {
    let applied = 0;
    // At most some 12 ms of frames a tick: a stored run streams faster
    // than a large map can be applied, and the page must keep drawing.
    const until = performance.now() + DRAIN_MS;
    while (this.queue.length && applied < budget && (applied === 0 || performance.now() < until)) {
      const f = this.queue[0];
      if (this.mode === 'paused' && this.target !== null && f.type === 'step' && f.step > this.target) break;
      if (this.mode === 'paused' && this.target === null && this.done) break;
      this.queue.shift();
      if (f.type === 'step' && f.step <= this.step && !f.full) continue;
      this.applyFrame(f);
      applied++;
      if (this.mode === 'paused' && this.target !== null && f.type === 'step' && f.step >= this.target) break;
    }
    return applied;
  }

  // ------------------------------------------------------------ drawing

  paint(runs) {
    this.map.paint(runs, this.layer === 'p' ? this.p : this.u, this.layer === 'p' ? LUT_P : LUT_U);
  }

  paintAll() {
    if (!this.hello) return;
    this.map.paintAll(this.layer === 'p' ? this.p : this.u, this.layer === 'p' ? LUT_P : LUT_U);
    this.dirty = true;
  }

  // The map, and the curves when `charts`.
  render(charts = true) {
    this.map.render({
      targets: this.hello.targets, found: this.found, records: this.records, step: this.step,
      areas: this.areas, links: this.links, plan: this.plan, types: this.types, homes: this.homes,
    });
    if (charts) this.panels.renderCharts(this.records, this.step, this.duration, this.hello.targets.length);
  }
}

// Where the mission's vehicles on batteries land: each one's launch point
// (its start when it gives none) and the mission's landing sites, once
// each.
export function landingPlaces(mission) {
  const types = mission.vehicle_types || {};
  const places = [];
  const add = (x, y) => { if (!places.some((p) => p.x === x && p.y === y)) places.push({ x, y }); };
  for (const e of mission.fleet || []) {
    if (types[e.type] && types[e.type].endurance) add(e.launch ? e.launch.x : e.x, e.launch ? e.launch.y : e.y);
  }
  if (places.length) for (const p of mission.landing_sites || []) add(p.x, p.y);
  return places;
}
