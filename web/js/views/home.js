// The home page (/): start a run, the runs, experiments (start one), the
// stored missions and the mission editor.
import { api, errorText } from '../api.js';
import { h, main, navigate } from '../dom.js';
import { deleteButton } from './delete.js';

export class Home {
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
    this.runsMsg = h('div', { class: 'msg', role: 'status', id: 'runs-msg' });
    this.missionsMsg = h('div', { class: 'msg', role: 'status', id: 'missions-msg' });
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
          h('table', {}, h('thead', {}, h('tr', {}, ...['Run', 'Source', 'Variant', 'Seed', 'Mode', 'Status', 'Progress', ''].map((t) => h('th', {}, t)))), this.runsBody),
          this.runsMsg),
        h('div', {},
          h('section', { class: 'card' }, h('h2', {}, 'Experiments'),
            h('form', { class: 'row', onsubmit: (e) => { e.preventDefault(); this.startExperiment(); } },
              h('label', {}, 'Scenario', this.expScenario),
              h('fieldset', { style: 'border:0;padding:0;margin:0' }, h('legend', { style: 'font-size:.85rem;color:var(--muted)' }, 'Variants'), this.expVariants),
              h('label', {}, 'Runs per variant', this.expRuns),
              h('label', {}, 'Duration (s)', this.expDuration),
              h('button', { type: 'submit' }, 'Start experiment')),
            this.expMsg,
            h('table', {}, h('thead', {}, h('tr', {}, ...['Experiment', 'Request', 'Status', ''].map((t) => h('th', {}, t)))), this.experimentsBody)),
          h('section', { class: 'card' }, h('h2', {}, 'Stored missions'),
            h('table', {}, h('thead', {}, h('tr', {}, ...['Mission', 'Name', 'Created', ''].map((t) => h('th', {}, t)))), this.missionsBody),
            this.missionsMsg))),
      h('section', { class: 'card' }, h('h2', {}, 'New mission'),
        h('div', { class: 'row' },
          h('label', {}, 'From scenario', this.editorScenario),
          h('button', { type: 'button', class: 'secondary', onclick: () => this.loadScenario() }, 'Load into editor'),
          h('button', { type: 'button', id: 'save-mission', onclick: () => this.saveMission() }, 'Validate and save'),
          h('a', { href: '/editor', 'data-link': true, id: 'open-editor' }, 'Draw it on the map instead (mission editor)')),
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
        h('span', { style: `width:${(100 * r.steps_done / Math.max(1, r.steps_total)).toFixed(1)}%` }))),
      h('td', {}, deleteButton({
        what: `run #${r.id}`, path: `/api/runs/${r.id}`, msg: this.runsMsg, small: true,
        onDeleted: () => this.loadRuns(),
      })))));
  }

  async loadMissions() {
    try { this.missions = await api('GET', '/api/missions?limit=1000'); } catch (_) { this.missions = []; }
    this.missionsBody.replaceChildren(...this.missions.slice().reverse().slice(0, 15).map((m) =>
      h('tr', {}, h('td', {}, `#${m.id}`), h('td', {}, m.name), h('td', {}, m.created_at.replace('T', ' ').slice(0, 19)),
        h('td', {}, h('a', { href: `/editor?from=mission:${m.id}`, 'data-link': true, class: 'small' }, 'map'), ' ', deleteButton({
          what: `mission #${m.id}`, path: `/api/missions/${m.id}`, msg: this.missionsMsg, small: true, cascade: true,
          onDeleted: async () => { await this.loadMissions(); this.fillSources(); this.loadRuns(); },
        })))));
  }

  async loadExperiments() {
    let rows;
    try { rows = await api('GET', '/api/experiments?limit=15'); } catch (_) { return; }
    this.experimentsBody.replaceChildren(...rows.map((x) => h('tr', {},
      h('td', {}, h('a', { href: `/experiments/${x.id}`, 'data-link': true }, `#${x.id}`)),
      h('td', {}, `${x.request.scenario || 'mission'} ${(x.request.variants || []).join(', ')} x ${x.request.runs}`),
      h('td', { class: `status-${x.status}` }, x.status),
      h('td', {}, deleteButton({
        what: `experiment #${x.id}`, path: `/api/experiments/${x.id}`, msg: this.expMsg, small: true,
        onDeleted: () => this.loadExperiments(),
      })))));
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
