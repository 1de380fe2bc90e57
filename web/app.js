// uavsearch dashboard: plain JavaScript, no build step. The page routes in
// the browser (/, /runs/{id}, /experiments/{id}); the server answers those
// URLs with this app. The map and the charts are drawn with canvas code of
// our own: the map is a heat image at grid resolution updated from the
// changed cells of each frame, with vector layers drawn over it.
'use strict';

const OKABE_ITO = ['#0072B2', '#E69F00', '#009E73', '#CC79A7', '#56B4E9', '#D55E00', '#F0E442', '#000000'];
const main = document.getElementById('main');
const conn = document.getElementById('conn');
const tokenInput = document.getElementById('token');
tokenInput.value = localStorage.getItem('uavsearch.token') || '';
tokenInput.addEventListener('change', () => {
  localStorage.setItem('uavsearch.token', tokenInput.value.trim());
  route();
});

// What the browser tests read (the app's state, beside the canvas pixels).
window.uavsearch = { view: null, errors: [] };
window.addEventListener('error', (e) => window.uavsearch.errors.push(String(e.message)));

function token() { return tokenInput.value.trim(); }

class ApiError extends Error {
  constructor(status, body) {
    super((body && body.error) || `HTTP ${status}`);
    this.status = status;
    this.field = body && body.field;
  }
}

async function api(method, path, body) {
  const headers = {};
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const r = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : (typeof body === 'string' ? body : JSON.stringify(body)),
  });
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
  if (!r.ok) {
    if (r.status === 401) conn.textContent = 'This server needs an API token (top right).';
    throw new ApiError(r.status, data);
  }
  return data;
}

function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== false && v !== null && v !== undefined) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c !== null && c !== undefined) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

function errorText(e) { return e.field ? `${e.field}: ${e.message}` : e.message; }

function navigate(path) {
  history.pushState({}, '', path);
  route();
}

document.addEventListener('click', (e) => {
  const a = e.target.closest('a[data-link]');
  if (a && a.origin === location.origin && !e.ctrlKey && !e.metaKey) {
    e.preventDefault();
    navigate(a.pathname);
  }
});
window.addEventListener('popstate', route);

let current = null;
function route() {
  if (current && current.dispose) current.dispose();
  current = null;
  main.replaceChildren();
  conn.textContent = '';
  conn.className = 'conn';
  let m;
  if ((m = location.pathname.match(/^\/runs\/(\d+)$/))) current = new RunView(Number(m[1]));
  else if ((m = location.pathname.match(/^\/experiments\/(\d+)$/))) current = new ExperimentView(Number(m[1]));
  else current = new Home();
  window.uavsearch.view = current;
  main.focus();
}

// ---------------------------------------------------------------- colours

function viridis(t) {
  const c = [
    [0.2777273272234177, 0.005407344544966578, 0.3340998053353061],
    [0.1050930431085774, 1.404613529898575, 1.384590162594685],
    [-0.3308618287255563, 0.214847559468213, 0.09509516302823659],
    [-4.634230498983486, -5.799100973351585, -19.33244095627987],
    [6.228269936347081, 14.17993336680509, 56.69055260068105],
    [4.776384997670288, -13.74514537774601, -65.35303263337234],
    [-5.435455855934631, 4.645852612178535, 26.3124352495832],
  ];
  return [0, 1, 2].map((i) => {
    let v = c[6][i];
    for (let k = 5; k >= 0; k--) v = c[k][i] + t * v;
    return Math.round(255 * Math.min(1, Math.max(0, v)));
  });
}
// Probability: viridis on a square-root scale (priors are faint). Uncertainty: light to dark grey-blue.
const LUT_P = Array.from({ length: 256 }, (_, i) => viridis(Math.sqrt(i / 255)));
const LUT_U = Array.from({ length: 256 }, (_, i) => {
  const t = i / 255;
  return [Math.round(245 - 200 * t), Math.round(247 - 180 * t), Math.round(250 - 130 * t)];
});

function ramp(lut) {
  const c = h('canvas', { class: 'ramp', width: 90, height: 10, 'aria-hidden': 'true' });
  const x = c.getContext('2d');
  for (let i = 0; i < 90; i++) {
    const [r, g, b] = lut[Math.round((i / 89) * 255)];
    x.fillStyle = `rgb(${r},${g},${b})`;
    x.fillRect(i, 0, 1, 10);
  }
  return c;
}

// ---------------------------------------------------------------- home

class Home {
  constructor() {
    this.timer = null;
    this.scenarios = [];
    this.build();
    this.load();
  }

  dispose() { clearInterval(this.timer); }

  build() {
    this.runMsg = h('div', { class: 'msg', role: 'status' });
    this.source = h('select', { id: 'run-source', onchange: () => this.fillVariants() });
    this.variant = h('select', { id: 'run-variant' });
    this.seed = h('input', { id: 'run-seed', type: 'number', min: 0, value: 0 });
    this.mode = h('select', { id: 'run-mode' }, h('option', { value: 'live' }, 'live'), h('option', { value: 'batch' }, 'batch'));
    this.speed = h('input', { id: 'run-speed', type: 'number', min: 0.01, max: 1000, step: 'any', value: 10 });
    this.duration = h('input', { id: 'run-duration', type: 'number', min: 1, step: 'any', placeholder: 'mission' });
    const runForm = h('form', { class: 'row', id: 'start-run', onsubmit: (e) => { e.preventDefault(); this.startRun(); } },
      h('label', {}, 'Scenario or mission', this.source),
      h('label', {}, 'Variant', this.variant),
      h('label', {}, 'Seed', this.seed),
      h('label', {}, 'Mode', this.mode),
      h('label', {}, 'Speed (x real time)', this.speed),
      h('label', {}, 'Duration (s)', this.duration),
      h('button', { type: 'submit' }, 'Start run'));

    this.statusFilter = h('select', { id: 'runs-status', 'aria-label': 'Filter runs by status', onchange: () => this.loadRuns() },
      ...['', 'queued', 'running', 'done', 'failed', 'cancelled', 'interrupted'].map((s) => h('option', { value: s }, s || 'all')));
    this.runsBody = h('tbody');
    this.missionsBody = h('tbody');
    this.experimentsBody = h('tbody');

    this.editorScenario = h('select', { id: 'editor-scenario', 'aria-label': 'Scenario to start from' });
    this.editor = h('textarea', { id: 'editor', spellcheck: 'false', 'aria-label': 'Mission document (JSON)' });
    this.editorMsg = h('div', { class: 'msg', role: 'status', id: 'editor-msg' });

    this.expScenario = h('select', { id: 'exp-scenario', onchange: () => this.fillExpVariants() });
    this.expVariants = h('span', { class: 'row', id: 'exp-variants' });
    this.expRuns = h('input', { id: 'exp-runs', type: 'number', min: 1, max: 100, value: 5 });
    this.expDuration = h('input', { id: 'exp-duration', type: 'number', min: 1, step: 'any', value: 300 });
    this.expMsg = h('div', { class: 'msg', role: 'status' });

    main.append(
      h('h1', {}, 'Missions and runs'),
      h('section', { class: 'card' }, h('h2', {}, 'Start a run'), runForm, this.runMsg),
      h('div', { class: 'grid2' },
        h('section', { class: 'card' },
          h('div', { class: 'row' }, h('h2', { style: 'flex:1' }, 'Runs'), this.statusFilter),
          h('table', {}, h('thead', {}, h('tr', {}, ...['Run', 'Source', 'Variant', 'Seed', 'Mode', 'Status', 'Progress'].map((t) => h('th', {}, t)))), this.runsBody)),
        h('div', {},
          h('section', { class: 'card' }, h('h2', {}, 'Experiments'),
            h('form', { class: 'row', onsubmit: (e) => { e.preventDefault(); this.startExperiment(); } },
              h('label', {}, 'Scenario', this.expScenario),
              h('fieldset', { style: 'border:0;padding:0;margin:0' }, h('legend', { style: 'font-size:.85rem;color:var(--muted)' }, 'Variants'), this.expVariants),
              h('label', {}, 'Runs per variant', this.expRuns),
              h('label', {}, 'Duration (s)', this.expDuration),
              h('button', { type: 'submit' }, 'Start experiment')),
            this.expMsg,
            h('table', {}, h('thead', {}, h('tr', {}, ...['Experiment', 'Request', 'Status'].map((t) => h('th', {}, t)))), this.experimentsBody)),
          h('section', { class: 'card' }, h('h2', {}, 'Stored missions'),
            h('table', {}, h('thead', {}, h('tr', {}, ...['Mission', 'Name', 'Created'].map((t) => h('th', {}, t)))), this.missionsBody)))),
      h('section', { class: 'card' }, h('h2', {}, 'New mission'),
        h('div', { class: 'row' },
          h('label', {}, 'From scenario', this.editorScenario),
          h('button', { type: 'button', class: 'secondary', onclick: () => this.loadScenario() }, 'Load into editor'),
          h('button', { type: 'button', id: 'save-mission', onclick: () => this.saveMission() }, 'Validate and save')),
        this.editorMsg, this.editor));
  }

  async load() {
    try {
      this.scenarios = await api('GET', '/api/scenarios');
    } catch (e) {
      this.runMsg.textContent = errorText(e);
      this.runMsg.className = 'msg error';
      return;
    }
    for (const sel of [this.editorScenario, this.expScenario]) {
      sel.replaceChildren(...this.scenarios.map((s) => h('option', { value: s.name }, s.name)));
    }
    this.fillExpVariants();
    await this.loadMissions();
    this.fillSources();
    this.loadRuns();
    this.loadExperiments();
    this.timer = setInterval(() => { this.loadRuns(); this.loadExperiments(); }, 2000);
  }

  fillSources() {
    const keep = this.source.value;
    this.source.replaceChildren(
      h('optgroup', { label: 'Scenarios' }, ...this.scenarios.map((s) => h('option', { value: `scenario:${s.name}` }, s.name))),
      h('optgroup', { label: 'Stored missions' }, ...this.missions.map((m) => h('option', { value: `mission:${m.id}` }, `#${m.id} ${m.name}`))));
    if (keep) this.source.value = keep;
    this.fillVariants();
  }

  async fillVariants() {
    const [kind, name] = this.source.value.split(':');
    let variants = [];
    if (kind === 'scenario') variants = (this.scenarios.find((s) => s.name === name) || {}).variants || [];
    else if (kind === 'mission') {
      try {
        const m = await api('GET', `/api/missions/${name}`);
        variants = Object.keys(m.mission.variants || {});
      } catch (_) { variants = []; }
    }
    this.variant.replaceChildren(h('option', { value: '' }, '(base)'), ...variants.map((v) => h('option', { value: v }, v)));
  }

  fillExpVariants() {
    const s = this.scenarios.find((x) => x.name === this.expScenario.value);
    this.expVariants.replaceChildren(...((s && s.variants) || []).map((v) =>
      h('label', { style: 'flex-direction:row;gap:.2rem' }, h('input', { type: 'checkbox', value: v, checked: ['S1', 'S2', 'S3'].includes(v) }), v)));
  }

  async startRun() {
    const [kind, name] = this.source.value.split(':');
    const body = { seed: Number(this.seed.value) || 0, mode: this.mode.value, speed: Number(this.speed.value) || 1 };
    if (kind === 'scenario') body.scenario = name; else body.mission_id = Number(name);
    if (this.variant.value) body.variant = this.variant.value;
    if (this.duration.value) body.duration = Number(this.duration.value);
    try {
      const r = await api('POST', '/api/runs', body);
      navigate(`/runs/${r.id}`);
    } catch (e) {
      this.runMsg.textContent = errorText(e);
      this.runMsg.className = 'msg error';
    }
  }

  async loadRuns() {
    const st = this.statusFilter.value;
    let rows;
    try { rows = await api('GET', `/api/runs?limit=1000${st ? `&status=${st}` : ''}`); } catch (_) { return; }
    rows.reverse();
    this.runsBody.replaceChildren(...rows.slice(0, 25).map((r) => h('tr', {},
      h('td', {}, h('a', { href: `/runs/${r.id}`, 'data-link': true }, `#${r.id}`)),
      h('td', {}, r.scenario || (r.mission_id ? `mission #${r.mission_id}` : 'document')),
      h('td', {}, r.variant || ''),
      h('td', {}, r.seed),
      h('td', {}, r.mode),
      h('td', { class: `status-${r.status}` }, r.status),
      h('td', {}, h('div', { class: 'bar', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100, 'aria-valuenow': Math.round(100 * r.steps_done / Math.max(1, r.steps_total)) },
        h('span', { style: `width:${(100 * r.steps_done / Math.max(1, r.steps_total)).toFixed(1)}%` }))))));
  }

  async loadMissions() {
    try { this.missions = await api('GET', '/api/missions?limit=1000'); } catch (_) { this.missions = []; }
    this.missionsBody.replaceChildren(...this.missions.slice().reverse().slice(0, 15).map((m) =>
      h('tr', {}, h('td', {}, `#${m.id}`), h('td', {}, m.name), h('td', {}, m.created_at.replace('T', ' ').slice(0, 19)))));
  }

  async loadExperiments() {
    let rows;
    try { rows = await api('GET', '/api/experiments?limit=15'); } catch (_) { return; }
    this.experimentsBody.replaceChildren(...rows.map((x) => h('tr', {},
      h('td', {}, h('a', { href: `/experiments/${x.id}`, 'data-link': true }, `#${x.id}`)),
      h('td', {}, `${x.request.scenario || 'mission'} ${(x.request.variants || []).join(', ')} x ${x.request.runs}`),
      h('td', { class: `status-${x.status}` }, x.status))));
  }

  async startExperiment() {
    const variants = [...this.expVariants.querySelectorAll('input:checked')].map((i) => i.value);
    const body = { scenario: this.expScenario.value, variants, runs: Number(this.expRuns.value) || 1 };
    if (this.expDuration.value) body.duration = Number(this.expDuration.value);
    try {
      const r = await api('POST', '/api/experiments', body);
      navigate(`/experiments/${r.id}`);
    } catch (e) {
      this.expMsg.textContent = errorText(e);
      this.expMsg.className = 'msg error';
    }
  }

  async loadScenario() {
    try {
      const doc = await api('GET', `/api/scenarios/${this.editorScenario.value}`);
      doc.name = `${doc.name} (edited)`;
      this.editor.value = JSON.stringify(doc, null, 2);
      this.editorMsg.textContent = 'Edit the document, then validate and save it.';
      this.editorMsg.className = 'msg';
    } catch (e) {
      this.editorMsg.textContent = errorText(e);
    }
  }

  async saveMission() {
    try {
      const r = await api('POST', '/api/missions', this.editor.value);
      this.editorMsg.textContent = `Saved as mission #${r.id}; it is now among the run sources.`;
      this.editorMsg.className = 'msg okmsg';
      await this.loadMissions();
      this.fillSources();
    } catch (e) {
      this.editorMsg.textContent = errorText(e);
      this.editorMsg.className = 'msg error';
      this.showField(e.field);
    }
  }

  // Selects the named field in the editor: walks the path's keys in order.
  showField(field) {
    if (!field) return;
    const keys = field.split(/[.[\]]+/).filter((k) => k && !/^\d+$/.test(k));
    const text = this.editor.value;
    let at = 0;
    let found = -1;
    for (const k of keys) {
      const i = text.indexOf(`"${k}"`, at);
      if (i < 0) break;
      found = i;
      at = i + k.length + 2;
    }
    if (found >= 0) {
      this.editor.focus();
      this.editor.setSelectionRange(found, at);
    }
  }
}

// ---------------------------------------------------------------- cells

function decodeCells(b64) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}

// Applies packed runs (u32 start, u16 length, p bytes, chi bytes) to the maps; returns the cells touched.
function applyCells(bytes, p, u, touched) {
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let at = 0;
  while (at + 6 <= bytes.length) {
    const start = dv.getUint32(at, true);
    const len = dv.getUint16(at + 4, true);
    at += 6;
    for (let i = 0; i < len; i++) {
      const k = start + i;
      if (k < p.length) {
        p[k] = bytes[at + i];
        u[k] = bytes[at + len + i];
        touched.push(k);
      }
    }
    at += 2 * len;
  }
}

// ---------------------------------------------------------------- charts

function drawChart(canvas, { title, tmax, ymax, series, ylabel }) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth; const hgt = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(hgt * dpr); }
  const x = canvas.getContext('2d');
  x.setTransform(dpr, 0, 0, dpr, 0, 0);
  x.clearRect(0, 0, w, hgt);
  const L = 40; const R = 8; const T = 18; const B = 20;
  x.strokeStyle = '#d9dee4'; x.fillStyle = '#5b6570'; x.font = '11px system-ui'; x.lineWidth = 1;
  for (let k = 0; k <= 4; k++) {
    const y = T + (hgt - T - B) * (1 - k / 4);
    x.beginPath(); x.moveTo(L, y); x.lineTo(w - R, y); x.stroke();
    x.fillText((ymax * k / 4).toFixed(ymax >= 4 ? 0 : 2), 4, y + 4);
  }
  for (let k = 0; k <= 4; k++) {
    const px = L + (w - L - R) * k / 4;
    const label = `${Math.round(tmax * k / 4)} s`;
    x.fillText(label, k === 4 ? w - R - x.measureText(label).width : px - 10, hgt - 5);
  }
  x.fillStyle = '#1d232b'; x.font = '600 12px system-ui';
  x.fillText(title, L, 12);
  if (ylabel) { x.fillStyle = '#5b6570'; x.font = '11px system-ui'; x.fillText(ylabel, w - R - x.measureText(ylabel).width, 12); }
  const sx = (t) => L + (w - L - R) * (t / Math.max(1e-9, tmax));
  const sy = (v) => T + (hgt - T - B) * (1 - Math.min(1, Math.max(0, v) / ymax));
  for (const s of series) {
    if (s.band) {
      x.fillStyle = s.band;
      x.beginPath();
      s.points.forEach(([t, , lo], i) => (i ? x.lineTo(sx(t), sy(lo)) : x.moveTo(sx(t), sy(lo))));
      for (let i = s.points.length - 1; i >= 0; i--) x.lineTo(sx(s.points[i][0]), sy(s.points[i][3]));
      x.closePath(); x.fill();
    }
    x.strokeStyle = s.color; x.lineWidth = s.width || 1.2; x.setLineDash(s.dash || []);
    x.beginPath();
    s.points.forEach(([t, v], i) => (i ? x.lineTo(sx(t), sy(v)) : x.moveTo(sx(t), sy(v))));
    x.stroke();
  }
  x.setLineDash([]);
}

// ---------------------------------------------------------------- run view

class RunView {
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
    this.view = null;           // {s, ox, oy}
    this.draw = null;           // pending denied-area drag
    this.tool = null;           // 'area' | 'prior' | null
    this.dirty = true;
    this.closed = false;
    this.retries = 0;
    this.build();
    this.connect(0);
    this.raf = requestAnimationFrame(() => this.tick());
    this.poll = setInterval(() => this.refreshRow(), 1500);
    this.refreshRow();
  }

  dispose() {
    this.closed = true;
    cancelAnimationFrame(this.raf);
    clearInterval(this.poll);
    clearTimeout(this.retryTimer);
    if (this.ws) this.ws.close();
  }

  build() {
    this.title = h('h1', {}, `Run #${this.id}`);
    this.banner = h('div', { class: 'banner', role: 'status', 'aria-live': 'polite' });
    this.canvas = h('canvas', { id: 'map', tabindex: 0, 'aria-label': 'Map: probability heat map, denied areas, targets and UAVs. Drag to pan, wheel to zoom.' });
    this.layerBtn = h('button', { type: 'button', class: 'secondary', id: 'layer', onclick: () => { this.layer = this.layer === 'p' ? 'u' : 'p'; this.paintAll(); this.layerBtn.textContent = this.layer === 'p' ? 'Show uncertainty' : 'Show probability'; this.legendRamp.replaceChildren(ramp(this.layer === 'p' ? LUT_P : LUT_U), this.layer === 'p' ? ' existence probability 0-1' : ' uncertainty 0-1'); } }, 'Show uncertainty');
    this.legendRamp = h('span', {}, ramp(LUT_P), ' existence probability 0-1');
    const legend = h('div', { class: 'legend' }, this.legendRamp,
      h('span', {}, h('i', { style: 'background:rgba(213,94,0,.35);border:1px solid #d55e00' }), 'denied area'),
      h('span', {}, '◯ true target'), h('span', {}, '★ confirmed'),
      h('span', {}, '▲ UAV (track, footprint, dashed: comm range)'),
      h('span', {}, '— link up'), h('span', {}, '✕ lost'), this.layerBtn,
      h('button', { type: 'button', class: 'secondary', onclick: () => { this.view = null; this.dirty = true; } }, 'Fit'));
    this.chartU = h('canvas', { id: 'chart-u', role: 'img', 'aria-label': 'Uncertainty over time' });
    this.chartR = h('canvas', { id: 'chart-r', role: 'img', 'aria-label': 'Residual probability over time' });
    this.chartT = h('canvas', { id: 'chart-t', role: 'img', 'aria-label': 'Targets found over time' });
    this.uavBody = h('tbody');
    this.slider = h('input', { type: 'range', id: 'seek', min: 0, max: 0, value: 0, 'aria-label': 'Step', oninput: () => { this.sliderLabel.textContent = `step ${this.slider.value}`; }, onchange: () => this.seek(Number(this.slider.value)) });
    this.sliderLabel = h('span', { id: 'step-label' }, 'step 0');
    this.playBtn = h('button', { type: 'button', id: 'play', onclick: () => this.togglePlay() }, 'Play');
    this.controls = h('div', { class: 'controls', id: 'live-controls', hidden: true });
    this.msg = h('div', { class: 'msg', role: 'status', id: 'command-msg' });
    // External-world sessions: what the vehicles reported, and their state.
    this.sessionBox = h('div', { class: 'msg', id: 'session', role: 'status', hidden: true });
    this.plan = null;           // the latest `plan` frame of an external session
    this.eventsBox = h('div', { class: 'events', 'aria-label': 'Events' });
    main.append(this.title, this.banner,
      h('div', { class: 'run' },
        h('div', {},
          h('div', { class: 'mapwrap' }, this.canvas, legend),
          h('div', { class: 'timeline' }, this.playBtn, this.slider, this.sliderLabel),
          this.controls, this.msg, this.sessionBox,
          h('section', { class: 'card' }, h('h2', {}, 'Events'), this.eventsBox)),
        h('div', { class: 'charts' }, this.chartU, this.chartR, this.chartT,
          h('section', { class: 'card' }, h('h2', {}, 'UAVs'),
            h('table', { id: 'uavs' }, h('thead', {}, h('tr', {}, ...['UAV', 'Type', 'j', 'm', 'kw', 'Msgs out/in', 'kB out/in', 'Decide ms'].map((t) => h('th', {}, t)))), this.uavBody)))));
    this.bindMap();
  }

  buildControls() {
    const speed = h('input', { type: 'number', id: 'speed', min: 0.01, max: 1000, step: 'any', value: this.row ? this.row.speed : 1 });
    this.loseSel = h('select', { id: 'lose-uav', 'aria-label': 'UAV to lose' });
    this.areaBtn = h('button', { type: 'button', class: 'secondary', id: 'tool-area', 'aria-pressed': 'false', onclick: () => this.setTool('area') }, 'Draw denied area');
    this.priorBtn = h('button', { type: 'button', class: 'secondary', id: 'tool-prior', 'aria-pressed': 'false', onclick: () => this.setTool('prior') }, 'Add prior');
    this.controls.replaceChildren(
      h('button', { type: 'button', id: 'pause', onclick: () => this.command({ kind: 'pause' }) }, 'Pause'),
      h('button', { type: 'button', id: 'resume', onclick: () => this.command({ kind: 'resume' }) }, 'Resume'),
      h('label', {}, 'Speed', speed),
      h('button', { type: 'button', class: 'secondary', id: 'set-speed', onclick: () => this.command({ kind: 'set_speed', speed: Number(speed.value) }) }, 'Set speed'),
      h('label', {}, 'UAV', this.loseSel),
      h('button', { type: 'button', class: 'secondary', id: 'lose', onclick: () => this.command({ kind: 'lose_uav', uav: Number(this.loseSel.value) }) }, 'Lose UAV'),
      this.areaBtn, this.priorBtn);
    this.controls.hidden = false;
    this.fillLose();
  }

  fillLose() {
    if (!this.loseSel || !this.hello) return;
    const rec = this.records[this.step];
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

  async command(body) {
    try {
      const e = await api('POST', `/api/runs/${this.id}/commands`, body);
      this.msg.textContent = `${body.kind.replace(/_/g, ' ')}: applied before step ${e.step} (t = ${e.t.toFixed(0)} s)`;
      this.msg.className = 'msg okmsg';
      this.refreshRow();
    } catch (e) {
      this.msg.textContent = `${body.kind.replace(/_/g, ' ')} refused: ${errorText(e)}`;
      this.msg.className = 'msg error';
    }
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
    if (r.session) {
      const c = r.session.telemetry;
      const refused = ['late', 'ahead', 'duplicate', 'out_of_order', 'outside_area', 'unknown_uav', 'lost_uav', 'invalid']
        .filter((k) => c[k] > 0).map((k) => `${c[k]} ${k.replace(/_/g, ' ')}`);
      const vehicles = r.session.vehicles.map((v) => `${v.uav} ${v.status}`).join(', ');
      this.sessionBox.textContent = `External world: reports for step ${r.session.pending_step}; ${c.accepted} accepted${refused.length ? `, refused: ${refused.join(', ')}` : ''}. Vehicles: ${vehicles}.`;
      this.sessionBox.hidden = false;
    } else if (r.world === 'external') {
      this.sessionBox.textContent = 'External world: no truth; the vehicles reported what the map shows.';
      this.sessionBox.hidden = false;
    }
    if (live && this.controls.hidden) this.buildControls();
    if (!live && !this.controls.hidden) { this.controls.hidden = true; this.tool = null; this.canvas.classList.remove('drawing'); }
  }

  // ------------------------------------------------------------ the stream

  connect(from) {
    if (this.closed) return;
    const proto = location.protocol === 'https:' ? 'wss' : 'ws';
    const q = new URLSearchParams();
    if (from > 0) q.set('from_step', from);
    if (token()) q.set('token', token());
    const ws = new WebSocket(`${proto}://${location.host}/api/runs/${this.id}/stream${q.toString() ? `?${q}` : ''}`);
    this.ws = ws;
    this.sawDone = false;
    ws.onmessage = (m) => {
      const f = JSON.parse(m.data);
      if (f.type === 'step') this.queue.push(f);
      else if (f.type === 'hello') this.onHello(f, from);
      else if (f.type === 'done') { this.sawDone = true; this.queue.push(f); }
      else if (f.type === 'plan') { this.plan = f; this.dirty = true; }
      else if (f.type === 'lagged') this.banner.textContent = `Fell ${f.missed} frames behind; catching up from storage at step ${f.next_step}.`;
    };
    ws.onclose = () => {
      if (this.ws !== ws || this.closed || this.sawDone) return;
      conn.textContent = 'connection lost; reconnecting…';
      conn.className = 'conn bad';
      this.banner.textContent = `Connection lost at step ${this.step}; reconnecting…`;
      const wait = Math.min(5000, 500 * 2 ** this.retries++);
      this.retryTimer = setTimeout(() => this.connect(this.lastNeeded()), wait);
    };
  }

  lastNeeded() {
    const last = this.queue.length ? this.queue[this.queue.length - 1].step : this.step;
    return (last === undefined ? this.step : last) + 1;
  }

  onHello(f, from) {
    const first = !this.hello;
    this.hello = f;
    this.retries = 0;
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
      this.off = document.createElement('canvas');
      this.off.width = f.grid.nx;
      this.off.height = f.grid.ny;
      this.offCtx = this.off.getContext('2d');
      this.img = this.offCtx.createImageData(f.grid.nx, f.grid.ny);
      this.types = f.mission.vehicle_types;
      this.fleet = f.mission.fleet;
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
    this.sawDone = false;
    if (this.ws) { const old = this.ws; this.ws = null; old.close(); }
    this.connect(k);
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

  applyFrame(f) {
    if (f.type === 'done') {
      this.done = f;
      this.doneStep = this.step;
      this.banner.textContent = `Run ${f.status}${f.summary && f.summary.targets_found !== undefined ? `: ${f.summary.targets_found} of ${f.summary.targets_total} targets found${f.summary.time_all_found != null ? `, all by ${f.summary.time_all_found.toFixed(0)} s` : ''}` : ''}.`;
      if (this.mode === 'follow') this.mode = 'paused';
      this.refreshRow();
      return;
    }
    if (f.full) { this.p.fill(0); this.u.fill(0); }
    const touched = [];
    applyCells(decodeCells(f.cells), this.p, this.u, touched);
    if (f.full) this.paintAll(); else this.paint(touched);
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

  tick() {
    if (this.closed) return;
    this.raf = requestAnimationFrame(() => this.tick());
    if (!this.hello) return;
    // Coalesce: apply every frame that arrived since the last paint (following), or as many as
    // the playback rate allows, then draw once.
    let budget = Infinity;
    if (this.mode === 'play') {
      const now = performance.now();
      budget = Math.floor((now - this.lastPlay) / 1000 * 30);
      if (budget > 0) this.lastPlay = now;
    }
    let applied = 0;
    while (this.queue.length && applied < budget) {
      const f = this.queue[0];
      if (this.mode === 'paused' && this.target !== null && f.type === 'step' && f.step > this.target) break;
      if (this.mode === 'paused' && this.target === null && this.done) break;
      this.queue.shift();
      if (f.type === 'step' && f.step <= this.step && !f.full) continue;
      this.applyFrame(f);
      applied++;
      if (this.mode === 'paused' && this.target !== null && f.type === 'step' && f.step >= this.target) break;
    }
    if (applied) {
      this.slider.value = this.step;
      this.sliderLabel.textContent = `step ${this.step} · t = ${(this.records[this.step] || {}).t ?? 0} s`;
      this.updatePanel();
      this.updateEvents();
      this.fillLose();
    }
    if (applied || this.dirty) {
      this.renderMap();
      this.renderCharts();
      this.dirty = false;
    }
  }

  // ------------------------------------------------------------ the map

  paint(indices) {
    const { nx, ny } = this.hello.grid;
    const lut = this.layer === 'p' ? LUT_P : LUT_U;
    const src = this.layer === 'p' ? this.p : this.u;
    const d = this.img.data;
    for (const k of indices) {
      const cx = k % nx; const cy = (k - cx) / nx;
      const o = ((ny - 1 - cy) * nx + cx) * 4;
      const c = lut[src[k]];
      d[o] = c[0]; d[o + 1] = c[1]; d[o + 2] = c[2]; d[o + 3] = 255;
    }
    this.offCtx.putImageData(this.img, 0, 0);
  }

  paintAll() {
    if (!this.hello) return;
    const all = new Array(this.p.length);
    for (let i = 0; i < all.length; i++) all[i] = i;
    this.paint(all);
    this.dirty = true;
  }

  fit(w, hgt) {
    const g = this.hello.grid;
    const s = Math.min((w - 20) / g.width, (hgt - 20) / g.height);
    this.view = { s, ox: (w - s * g.width) / 2, oy: (hgt - s * g.height) / 2 };
  }

  // World (x east, y north, metres) to canvas pixels.
  toScreen(x, y) {
    const g = this.hello.grid;
    return [this.view.ox + x * this.view.s, this.view.oy + (g.height - y) * this.view.s];
  }

  toWorld(px, py) {
    const g = this.hello.grid;
    return [(px - this.view.ox) / this.view.s, g.height - (py - this.view.oy) / this.view.s];
  }

  bindMap() {
    const c = this.canvas;
    let drag = null;
    const pos = (e) => { const r = c.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
    c.addEventListener('pointerdown', (e) => {
      if (!this.view) return;
      c.setPointerCapture(e.pointerId);
      const [px, py] = pos(e);
      if (this.tool === 'area') { this.draw = { c: this.toWorld(px, py), r: 0 }; return; }
      if (this.tool === 'prior') {
        const [x, y] = this.toWorld(px, py);
        this.command({ kind: 'add_prior', prior: { x: Math.round(x), y: Math.round(y), c: 0.5, v: 50 } });
        this.setTool('prior');
        return;
      }
      drag = { px, py, ox: this.view.ox, oy: this.view.oy };
      c.style.cursor = 'grabbing';
    });
    c.addEventListener('pointermove', (e) => {
      const [px, py] = pos(e);
      if (this.draw) {
        const [x, y] = this.toWorld(px, py);
        this.draw.r = Math.hypot(x - this.draw.c[0], y - this.draw.c[1]);
        this.dirty = true;
      } else if (drag) {
        this.view.ox = drag.ox + px - drag.px;
        this.view.oy = drag.oy + py - drag.py;
        this.dirty = true;
      }
    });
    c.addEventListener('pointerup', () => {
      if (this.draw) {
        const { c: [x, y], r } = this.draw;
        this.draw = null;
        this.dirty = true;
        if (r >= 5) this.command({ kind: 'add_denied_area', area: { shape: { kind: 'circle', x: Math.round(x), y: Math.round(y), radius: Math.round(r) } } });
        this.setTool('area');
      }
      drag = null;
      c.style.cursor = '';
    });
    c.addEventListener('wheel', (e) => {
      if (!this.view) return;
      e.preventDefault();
      const [px, py] = pos(e);
      const f = Math.exp(-e.deltaY * 0.0015);
      const s = Math.min(200, Math.max(0.05, this.view.s * f));
      const k = s / this.view.s;
      this.view.ox = px - (px - this.view.ox) * k;
      this.view.oy = py - (py - this.view.oy) * k;
      this.view.s = s;
      this.dirty = true;
    }, { passive: false });
    c.addEventListener('keydown', (e) => {
      if (!this.view) return;
      const step = 40;
      if (e.key === 'ArrowLeft') this.view.ox += step; else if (e.key === 'ArrowRight') this.view.ox -= step;
      else if (e.key === 'ArrowUp') this.view.oy += step; else if (e.key === 'ArrowDown') this.view.oy -= step;
      else if (e.key === '+' || e.key === '=') { this.view.s *= 1.2; } else if (e.key === '-') { this.view.s /= 1.2; } else return;
      e.preventDefault();
      this.dirty = true;
    });
  }

  renderMap() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth; const hgt = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(hgt * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(hgt * dpr); }
    if (!this.view) this.fit(w, hgt);
    const x = c.getContext('2d');
    x.setTransform(dpr, 0, 0, dpr, 0, 0);
    x.fillStyle = '#eef1f4';
    x.fillRect(0, 0, w, hgt);
    const g = this.hello.grid;
    const [ax, ay] = this.toScreen(0, g.height);
    x.imageSmoothingEnabled = false;
    x.drawImage(this.off, ax, ay, g.nx * g.cell * this.view.s, g.ny * g.cell * this.view.s);
    x.strokeStyle = '#1d232b'; x.lineWidth = 1;
    x.strokeRect(ax, ay, g.width * this.view.s, g.height * this.view.s);
    const S = this.view.s;
    // Denied areas.
    x.fillStyle = 'rgba(213,94,0,.30)'; x.strokeStyle = '#d55e00'; x.lineWidth = 1.5;
    for (const a of this.areas || []) {
      x.beginPath();
      if (a.shape.kind === 'circle') {
        const [px, py] = this.toScreen(a.shape.x, a.shape.y);
        x.arc(px, py, a.shape.radius * S, 0, 2 * Math.PI);
      } else {
        a.shape.points.forEach(([wx, wy], i) => { const [px, py] = this.toScreen(wx, wy); if (i) x.lineTo(px, py); else x.moveTo(px, py); });
        x.closePath();
      }
      x.fill(); x.stroke();
    }
    if (this.draw) {
      const [px, py] = this.toScreen(...this.draw.c);
      x.setLineDash([5, 4]); x.beginPath(); x.arc(px, py, this.draw.r * S, 0, 2 * Math.PI); x.stroke(); x.setLineDash([]);
    }
    // True targets, then confirmed ones.
    x.lineWidth = 2; x.strokeStyle = '#ffffff';
    for (const t of this.hello.targets) {
      const [px, py] = this.toScreen(t.x, t.y);
      x.beginPath(); x.arc(px, py, 7, 0, 2 * Math.PI); x.stroke();
      x.strokeStyle = '#000'; x.lineWidth = 1; x.beginPath(); x.arc(px, py, 8.5, 0, 2 * Math.PI); x.stroke();
      x.strokeStyle = '#ffffff'; x.lineWidth = 2;
    }
    x.font = '16px system-ui'; x.textAlign = 'center'; x.textBaseline = 'middle';
    for (const f of this.found.values()) {
      const [px, py] = this.toScreen(f.x, f.y);
      x.fillStyle = '#000'; x.fillText('★', px + 1, py + 1);
      x.fillStyle = '#F0E442'; x.fillText('★', px, py);
    }
    const rec = this.records[this.step];
    if (!rec) return;
    // Tracks.
    for (const [i, u] of rec.uavs.entries()) {
      x.strokeStyle = OKABE_ITO[i % 8]; x.lineWidth = 1.5; x.globalAlpha = 0.8;
      x.beginPath();
      let started = false;
      for (let s = 0; s <= this.step; s += Math.max(1, Math.floor(this.step / 600))) {
        const r = this.records[s];
        const v = r && r.uavs[i];
        if (!v || !v.active) continue;
        const [px, py] = this.toScreen(v.x, v.y);
        if (started) x.lineTo(px, py); else { x.moveTo(px, py); started = true; }
      }
      if (u.active) { const [px, py] = this.toScreen(u.x, u.y); x.lineTo(px, py); }
      x.stroke(); x.globalAlpha = 1;
    }
    // An external session's plans: dashed to each vehicle's next search
    // points, a square at the next one.
    if (this.plan && this.plan.step === this.step) {
      for (const [i, p] of this.plan.uavs.entries()) {
        if (!p.sequence || !p.sequence.length) continue;
        const u = rec.uavs[i];
        x.strokeStyle = OKABE_ITO[i % 8]; x.lineWidth = 1.5; x.setLineDash([3, 3]);
        x.beginPath();
        const [sx, sy] = this.toScreen(u.x, u.y); x.moveTo(sx, sy);
        for (const q of p.sequence) { const [px, py] = this.toScreen(q.x, q.y); x.lineTo(px, py); }
        x.stroke(); x.setLineDash([]);
        const [nx, ny] = this.toScreen(p.next.x, p.next.y);
        x.fillStyle = OKABE_ITO[i % 8]; x.fillRect(nx - 3, ny - 3, 6, 6);
      }
    }
    // Links up this step.
    const byId = new Map(rec.uavs.map((u) => [u.id, u]));
    x.strokeStyle = 'rgba(0,0,0,.55)'; x.lineWidth = 1;
    for (const [a, b] of this.links || []) {
      const ua = byId.get(a); const ub = byId.get(b);
      if (!ua || !ub) continue;
      const [x1, y1] = this.toScreen(ua.x, ua.y); const [x2, y2] = this.toScreen(ub.x, ub.y);
      x.beginPath(); x.moveTo(x1, y1); x.lineTo(x2, y2); x.stroke();
    }
    // UAVs with footprint and communication range.
    for (const [i, u] of rec.uavs.entries()) {
      const col = OKABE_ITO[i % 8];
      const [px, py] = this.toScreen(u.x, u.y);
      const type = this.types[u.type] || {};
      if (!u.active) {
        x.strokeStyle = '#555'; x.lineWidth = 3;
        x.beginPath(); x.moveTo(px - 7, py - 7); x.lineTo(px + 7, py + 7); x.moveTo(px + 7, py - 7); x.lineTo(px - 7, py + 7); x.stroke();
        x.fillStyle = '#333'; x.font = '11px system-ui'; x.fillText(`${u.id} lost`, px, py - 14);
        continue;
      }
      const th = (u.heading * Math.PI) / 180;
      if (type.comm_range) {
        x.strokeStyle = col; x.globalAlpha = 0.45; x.setLineDash([4, 4]); x.lineWidth = 1;
        x.beginPath(); x.arc(px, py, type.comm_range * S, 0, 2 * Math.PI); x.stroke();
        x.setLineDash([]); x.globalAlpha = 1;
      }
      if (type.sensor) {
        const f = type.sensor; const fw = f.forward || 0;
        const cxw = u.x + fw * Math.cos(th); const cyw = u.y + fw * Math.sin(th);
        const hl = f.length / 2; const hw = f.width / 2;
        x.strokeStyle = col; x.lineWidth = 1.5; x.beginPath();
        [[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]].forEach(([a, b], k) => {
          const [qx, qy] = this.toScreen(cxw + a * Math.cos(th) - b * Math.sin(th), cyw + a * Math.sin(th) + b * Math.cos(th));
          if (k) x.lineTo(qx, qy); else x.moveTo(qx, qy);
        });
        x.closePath(); x.stroke();
      }
      // The heading: screen y grows downwards.
      x.save(); x.translate(px, py); x.rotate(-th);
      x.fillStyle = col; x.strokeStyle = '#fff'; x.lineWidth = 1.5;
      x.beginPath(); x.moveTo(10, 0); x.lineTo(-6, 6); x.lineTo(-3, 0); x.lineTo(-6, -6); x.closePath(); x.fill(); x.stroke();
      x.restore();
      x.fillStyle = '#1d232b'; x.font = '600 11px system-ui'; x.fillText(String(u.id), px, py - 13);
    }
    x.textAlign = 'start'; x.textBaseline = 'alphabetic';
    // Scale bar.
    const bar = 100 * S;
    x.fillStyle = '#1d232b'; x.fillRect(10, hgt - 14, bar, 3);
    x.font = '11px system-ui'; x.fillText('100 m', 10, hgt - 18);
  }

  renderCharts() {
    const recs = [];
    const cap = Math.max(1, Math.floor(this.step / 800));
    for (let s = 0; s <= this.step; s += cap) if (this.records[s]) recs.push(this.records[s]);
    if (this.records[this.step] && recs[recs.length - 1] !== this.records[this.step]) recs.push(this.records[this.step]);
    // The time axis grows with the run (to its whole duration once it is past a quarter).
    const now = (this.records[this.step] || {}).t || 0;
    const tmax = Math.min(this.duration || 1, Math.max(60, now * 1.25, (this.duration || 1) * (now > (this.duration || 1) / 4 ? 1 : 0)));
    const perUav = (key) => (recs[0] ? recs[0].uavs.map((u0, i) => ({
      color: OKABE_ITO[i % 8], width: 1, points: recs.filter((r) => r.uavs[i] && r.uavs[i].active).map((r) => [r.t, r.uavs[i][key]]),
    })) : []);
    drawChart(this.chartU, {
      title: 'Uncertainty (global: black; per UAV: colours)', tmax, ymax: 1,
      series: [...perUav('uncertainty'), { color: '#000', width: 2.2, points: recs.map((r) => [r.t, r.uncertainty]) }],
    });
    drawChart(this.chartR, {
      title: 'Residual probability (global: black) and POS (thick grey)', tmax, ymax: 1,
      series: [...perUav('residual_probability'), { color: '#000', width: 2.2, points: recs.map((r) => [r.t, r.residual_probability]) },
        { color: '#888', width: 3.5, points: recs.map((r) => [r.t, r.pos || 0]) }],
    });
    const total = this.hello.targets.length || 1;
    drawChart(this.chartT, {
      title: 'Targets found', tmax, ymax: total, ylabel: `of ${this.hello.targets.length}`,
      series: [{ color: '#009E73', width: 2, points: recs.map((r) => [r.t, r.targets_found]) }],
    });
  }

  updatePanel() {
    const rec = this.records[this.step];
    if (!rec) return;
    this.uavBody.replaceChildren(...rec.uavs.map((u, i) => h('tr', { class: u.active ? '' : 'lost', 'data-uav': u.id },
      h('td', {}, h('span', { class: 'swatch', style: `background:${OKABE_ITO[i % 8]}` }), `${u.id}${u.active ? '' : ' (lost)'}`),
      h('td', {}, u.type), h('td', {}, u.j), h('td', {}, u.m),
      h('td', {}, u.kw.map((k) => k.toFixed(2)).join(' / ')),
      h('td', {}, `${u.messages_sent} / ${u.messages_received}`),
      h('td', {}, `${(u.bytes_sent / 1000).toFixed(1)} / ${(u.bytes_received / 1000).toFixed(1)}`),
      h('td', {}, u.decision_ms.toFixed(2)))));
  }

  updateEvents() {
    const shown = this.events.filter((e) => e.step <= this.step).slice(-40).reverse();
    this.eventsBox.replaceChildren(...shown.map((e) => h('div', {}, `t = ${e.t.toFixed(0)} s (step ${e.step}): ${describe(e)}`)));
  }
}

function describe(e) {
  switch (e.kind) {
    case 'target_found': return `UAV ${e.uav} confirmed target ${e.target} at (${e.x.toFixed(0)}, ${e.y.toFixed(0)})`;
    case 'uav_lost': return `UAV ${e.uav} lost (${e.reason})`;
    case 'constraint_violation': return `UAV ${e.uav}: ${e.what}`;
    case 'near_miss': return `near miss between UAVs ${e.a} and ${e.b} (${e.distance.toFixed(1)} m)`;
    case 'false_confirmation': return `false confirmation at (${e.x.toFixed(0)}, ${e.y.toFixed(0)})`;
    case 'no_feasible_plan': return `UAV ${e.uav}: no feasible plan`;
    case 'command': return `operator: ${e.command.kind.replace(/_/g, ' ')}`;
    default: return e.kind;
  }
}

// ---------------------------------------------------------------- experiments

class ExperimentView {
  constructor(id) {
    this.id = id;
    this.title = h('h1', {}, `Experiment #${id}`);
    this.status = h('p', { role: 'status', id: 'exp-status' }, 'Loading…');
    this.charts = h('div', { class: 'charts grid2' });
    this.table = h('div', {});
    this.plots = h('div', {});
    main.append(this.title, this.status, this.charts, this.table, this.plots);
    this.load();
  }

  dispose() {
    clearTimeout(this.timer);
    for (const u of this.urls || []) URL.revokeObjectURL(u);
  }

  // The server's SVG plots (GET /api/experiments/{id}/plot.svg), fetched
  // with the API token and shown as images.
  async showPlots() {
    const metrics = [['time_all_found', 'Time to find every target'], ['pos_auc', 'Area under the POS curve'], ['pos', 'Probability of success'], ['uncertainty', 'Uncertainty']];
    const grid = h('div', { class: 'grid2' });
    this.plots.replaceChildren(h('section', { class: 'card' }, h('h2', {}, 'Plots (SVG, as in the report)'), grid));
    this.urls = [];
    for (const [metric, title] of metrics) {
      const path = `/api/experiments/${this.id}/plot.svg?metric=${metric}`;
      const headers = token() ? { Authorization: `Bearer ${token()}` } : {};
      try {
        const r = await fetch(path, { headers });
        if (!r.ok) throw new Error(`${r.status}`);
        const url = URL.createObjectURL(await r.blob());
        this.urls.push(url);
        grid.append(h('figure', { class: 'plot' },
          h('img', { src: url, alt: title, 'data-plot': metric, style: 'max-width:100%' }),
          h('figcaption', {}, title, ' — ', h('a', { href: url, download: `experiment-${this.id}-${metric}.svg` }, 'download SVG'))));
      } catch (e) {
        grid.append(h('p', {}, `${title}: the plot could not be loaded (${e.message}).`));
      }
    }
  }

  async load() {
    let x;
    try { x = await api('GET', `/api/experiments/${this.id}`); } catch (e) { this.status.textContent = errorText(e); return; }
    const req = x.request;
    this.title.textContent = `Experiment #${this.id} — ${req.scenario || 'mission'}: ${(req.variants || []).join(', ') || 'every variant'}, ${req.runs} runs each`;
    if (x.status === 'queued' || x.status === 'running') {
      const pct = Math.round((100 * (x.runs_done || 0)) / Math.max(1, x.runs_total));
      this.status.replaceChildren(`${x.status}: ${x.runs_done || 0} of ${x.runs_total} runs `,
        h('span', { class: 'bar', style: 'display:inline-block;width:12rem;vertical-align:middle', role: 'progressbar', 'aria-valuenow': pct, 'aria-valuemin': 0, 'aria-valuemax': 100 },
          h('span', { style: `width:${pct}%` })));
      this.timer = setTimeout(() => this.load(), 1000);
      return;
    }
    if (x.status !== 'done') { this.status.textContent = `${x.status}${x.error ? `: ${x.error}` : ''}`; return; }
    this.status.textContent = `done; mean curves with 95% bands over ${req.runs} seeds from ${req.seed_base || 0}`;
    this.render(x.result);
  }

  render(res) {
    const tmax = res.duration;
    const colours = OKABE_ITO;
    const chart = (key, title, ymax) => {
      const c = h('canvas', { role: 'img', 'aria-label': title, 'data-chart': key });
      this.charts.append(c);
      requestAnimationFrame(() => drawChart(c, {
        title, tmax, ymax,
        series: res.variants.map((v, i) => ({
          color: colours[i % 8], width: 2, band: `${colours[i % 8]}33`,
          points: v.mean_series.map((m) => [m.t, m[key].mean, m[key].lo, m[key].hi]),
        })),
      }));
    };
    chart('uncertainty', 'Mean uncertainty (95% band)', 1);
    chart('residual_probability', 'Mean residual probability (95% band)', 1);
    chart('targets_found', 'Mean targets found (95% band)', Math.max(1, Math.ceil(Math.max(...res.variants.flatMap((v) => v.mean_series.map((m) => m.targets_found.mean)))) + 1));
    chart('pos', 'Mean probability of success (95% band)', 1);
    const fmt = (e, d = 2) => `${e.mean.toFixed(d)} [${e.lo.toFixed(d)}, ${e.hi.toFixed(d)}]`;
    this.table.replaceChildren(h('section', { class: 'card' }, h('h2', {}, 'Summary (mean [95% interval])'),
      h('table', { id: 'exp-summary' },
        h('thead', {}, h('tr', {}, ...['Variant', 'Runs', 'All found', 'All within 300 s', 'Time all found (s)', 'Uncertainty AUC (s)', 'POS AUC (s)', 'Violations'].map((t) => h('th', {}, t)))),
        h('tbody', {}, ...res.variants.map((v, i) => h('tr', {},
          h('td', {}, h('span', { class: 'swatch', style: `background:${colours[i % 8]}` }), v.name),
          h('td', {}, v.runs),
          h('td', {}, fmt(v.summary.all_found_share)),
          h('td', {}, fmt(v.summary.all_found_within_300s_share)),
          h('td', {}, fmt(v.summary.time_all_found_mean, 0)),
          h('td', {}, fmt(v.summary.uncertainty_auc_mean, 0)),
          h('td', {}, v.summary.pos_auc_mean ? fmt(v.summary.pos_auc_mean, 0) : '—'),
          h('td', {}, v.summary.constraint_violations_total))))),
      ...(res.paired && res.paired.length ? [h('h2', {}, 'Paired comparisons (same seeds; a − b, mean [95% bootstrap interval])'),
        h('table', { id: 'exp-paired' },
          h('thead', {}, h('tr', {}, ...['a − b', 'Time all found (s)', 'Time ratio a / b', 'POS AUC (s)', 'Uncertainty AUC (s)', 'Targets found'].map((t) => h('th', {}, t)))),
          h('tbody', {}, ...res.paired.map((p) => h('tr', {},
            h('td', {}, `${p.a} − ${p.b}`),
            h('td', {}, fmt(p.time_all_found_diff, 0)),
            h('td', {}, fmt(p.time_all_found_ratio)),
            h('td', {}, fmt(p.pos_auc_diff, 0)),
            h('td', {}, fmt(p.uncertainty_auc_diff, 0)),
            h('td', {}, fmt(p.targets_found_diff))))))] : [])));
    this.showPlots();
  }
}

route();
