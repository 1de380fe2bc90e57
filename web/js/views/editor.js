// The mission editor on the map (/editor?from=scenario:NAME|mission:ID):
// the mission's features (`GET .../features.geojson`) drawn and edited
// on a map, saved through the import with the source as base (so what
// the features do not say, the vehicle types, sensing, comms, planner,
// stays the source's), and a run started from them. A GeoJSON, `.plan`,
// KML or raster file dropped onto the page is imported onto the source
// and its features loaded. A refusal that names a feature
// (`features[3].geometry`) selects that feature and shows the message
// at it. The JSON editor of the home page stays as the advanced view.
import { api, errorText } from '../api.js';
import { h, main, navigate } from '../dom.js';
import { EditorMap } from '../editor-map.js';

const TOOLS = [
  ['select', 'Select / move', 'Click a feature to select it; drag it or its vertices; drag an edge dot to add a vertex; double-click a vertex to remove it; Delete removes the feature.'],
  ['area', 'Area', 'Click the area polygon\'s vertices; click the first one (or press Enter, or double-click) to close it.'],
  ['hole', 'Hole', 'Click a hole\'s vertices inside the area; close it on its first vertex.'],
  ['denied', 'No-fly polygon', 'Click a denied area\'s vertices; close it on its first vertex.'],
  ['circle', 'No-fly circle', 'Drag from the centre of a denied circle to its radius.'],
  ['blob', 'Prior point', 'Click where a target is believed to be (a blob of peak c and width v).'],
  ['segment', 'Segment', 'Click a search segment\'s vertices; close it, then give its POA.'],
  ['start', 'Start', 'Click where a vehicle starts; set its type and heading.'],
  ['landing', 'Landing site', 'Click a place where vehicles on batteries may land (a pad, a ship, a shore base).'],
  ['target', 'Target', 'Click a true target position (simulation only).'],
];

// The fields of each kind of feature: [key, label, kind, required];
// `batteries`: the names of the vehicle types with an endurance.
function fieldsOf(f, batteries = new Set()) {
  if (f.role === 'hole') return [['ceiling', 'Ceiling (m; blank: never flown over)', 'number']];
  if (f.role === 'denied') {
    const motion = [['ceiling', 'Ceiling (m)', 'number'], ['speed', 'Speed (m/s)', 'number'], ['heading', 'Heading (deg)', 'number']];
    return f.kind === 'point' ? [['radius', 'Radius (m)', 'number', true], ...motion] : motion;
  }
  if (f.role === 'prior') return f.kind === 'point' ? [['c', 'Peak c', 'number', true], ['v', 'Width v (m)', 'number', true]] : [['poa', 'POA', 'number', true]];
  if (f.role === 'start') {
    const own = [['type', 'Vehicle type', 'type'], ['heading', 'Heading (deg, from east)', 'number']];
    return batteries.has(f.props.type)
      ? [...own, ['launch', 'Lands at (lat, lon; blank: its start)', 'place'],
        ['relaunch', 'Relaunch after landing', 'bool'], ['turnaround', 'Turnaround (s; blank: 60)', 'number']]
      : own;
  }
  return [];
}

function label(f) {
  if (f.role === 'prior') return f.kind === 'point' ? 'prior point' : 'segment';
  if (f.role === 'denied') return f.kind === 'point' ? 'no-fly circle' : 'no-fly polygon';
  if (f.role === 'landing') return 'landing site';
  return f.role;
}

// GeoJSON features to the editor's (open rings; an area's inner rings
// become holes, a MultiPolygon's polygons areas).
export function fromCollection(fc) {
  const out = [];
  const open = (ring) => {
    const r = ring.map((p) => [p[0], p[1]]);
    if (r.length > 1 && r[0][0] === r[r.length - 1][0] && r[0][1] === r[r.length - 1][1]) r.pop();
    return r;
  };
  // `src`: the index of the file's feature each came from.
  for (const [src, g] of (fc.features || []).entries()) {
    const { role, ...props } = g.properties || {};
    const geo = g.geometry || {};
    if (geo.type === 'Point') out.push({ role, kind: 'point', at: [geo.coordinates[0], geo.coordinates[1]], props, src });
    else if (geo.type === 'Polygon' || geo.type === 'MultiPolygon') {
      const polys = geo.type === 'Polygon' ? [geo.coordinates] : geo.coordinates;
      for (const rings of polys) {
        out.push({ role, kind: 'polygon', ring: open(rings[0]), props: { ...props }, src });
        if (role === 'area') for (const inner of rings.slice(1)) out.push({ role: 'hole', kind: 'polygon', ring: open(inner), props: {}, src });
      }
    }
  }
  return out;
}

export function toCollection(features, name, drawn) {
  const fc = {
    type: 'FeatureCollection',
    name,
    features: features.map((f) => ({
      type: 'Feature',
      properties: { role: f.role, ...f.props },
      geometry: f.kind === 'point' ? { type: 'Point', coordinates: f.at }
        : { type: 'Polygon', coordinates: [[...f.ring, f.ring[0]]] },
    })),
  };
  if (drawn) fc.targets = { kind: 'drawn', count: drawn };
  return fc;
}

const FORMATS = { geojson: 'geojson', json: 'geojson', plan: 'plan', kml: 'kml', tif: 'geotiff', tiff: 'geotiff', asc: 'ascii' };

export class EditorView {
  constructor() {
    this.tool = 'select';
    this.picking = null;        // a field waiting for a click on the map
    this.features = [];
    this.types = [];
    this.batteries = new Set();
    this.savedId = null;
    this.errorIndex = -1;
    this.build();
    this.load();
  }

  dispose() {
    window.removeEventListener('resize', this.onResize);
    for (const [kind, f] of Object.entries(this.pageHandlers)) main.removeEventListener(kind, f);
  }

  build() {
    this.source = h('select', { id: 'editor-source', 'aria-label': 'Source mission (the base of what is saved)' });
    this.name = h('input', { id: 'editor-name', type: 'text', value: 'new mission', size: 24 });
    this.drawn = h('input', { id: 'editor-drawn', type: 'number', min: 1, max: 1000, placeholder: '(features)' });
    this.mode = h('select', { id: 'editor-mode' }, h('option', { value: 'live' }, 'live'), h('option', { value: 'batch' }, 'batch'));
    this.runButton = h('button', { type: 'button', id: 'editor-run', disabled: true, onclick: () => this.startRun() }, 'Start a run');
    this.msg = h('div', { class: 'msg', role: 'status', id: 'editor-map-msg' });
    this.hint = h('div', { class: 'msg', id: 'editor-hint' });
    this.toolButtons = TOOLS.map(([id, text]) => h('button', {
      type: 'button', id: `tool-${id}`, class: 'secondary', 'aria-pressed': String(id === 'select'), onclick: () => this.setTool(id),
    }, text));
    this.canvas = h('canvas', { id: 'editor-map', tabindex: 0, 'aria-label': 'Mission map: draw and edit the features' });
    this.props = h('div', { id: 'feature-props' });
    this.list = h('tbody', { id: 'feature-list' });
    this.map = new EditorMap(this.canvas, {
      changed: () => { this.savedId = null; this.runButton.disabled = true; this.fillList(); },
      selected: () => { this.picking = null; this.fillProps(); this.fillList(); },
      tool: () => this.tool,
      pick: (ll) => {
        if (!this.picking) return false;
        const take = this.picking;
        this.picking = null;
        take(ll);
        return true;
      },
      // (A pick waits for the selected feature only: selecting another,
      // loading, clearing or changing its type drops it.)
      placed: (f) => this.withDefaults(f),
      done: () => { if (!['blob', 'start', 'landing', 'target'].includes(this.tool)) this.setTool('select'); },
    });
    const drop = h('div', { class: 'drop', id: 'editor-drop' }, 'Drop a GeoJSON, QGroundControl .plan, KML or raster (GeoTIFF, .asc) file anywhere on this page to import it onto the source.');
    main.append(
      h('h1', {}, 'Mission editor'),
      h('section', { class: 'card' },
        h('div', { class: 'row' },
          h('label', {}, 'Source (the base: vehicle types, sensing, comms)', this.source),
          h('button', { type: 'button', class: 'secondary', id: 'editor-load', onclick: () => this.loadFeatures() }, 'Load its features'),
          h('button', { type: 'button', class: 'secondary', id: 'editor-clear', onclick: () => this.clear() }, 'Clear the map'),
          h('label', {}, 'Name', this.name),
          h('label', {}, 'Targets drawn from the prior', this.drawn),
          h('button', { type: 'button', id: 'editor-save', onclick: () => this.save() }, 'Validate and save'),
          h('label', {}, 'Mode', this.mode),
          this.runButton),
        this.msg),
      h('div', { class: 'run' },
        h('div', {},
          h('div', { class: 'row toolbar', role: 'toolbar', 'aria-label': 'Drawing tools' }, ...this.toolButtons),
          this.hint,
          h('div', { class: 'mapwrap' }, this.canvas),
          drop),
        h('div', {},
          h('section', { class: 'card' }, h('h2', {}, 'Selected feature'), this.props),
          h('section', { class: 'card' }, h('h2', {}, 'Features'),
            h('table', {}, h('thead', {}, h('tr', {}, ...['#', 'Feature', ''].map((t) => h('th', {}, t)))), this.list)))));
    // On the page's <main>, which outlives the view: removed by dispose().
    this.pageHandlers = {
      dragover: (e) => { e.preventDefault(); drop.classList.add('over'); },
      dragleave: () => drop.classList.remove('over'),
      drop: (e) => { e.preventDefault(); drop.classList.remove('over'); this.dropped(e.dataTransfer.files[0]); },
    };
    for (const [kind, f] of Object.entries(this.pageHandlers)) main.addEventListener(kind, f);
    this.onResize = () => this.map.redraw();
    window.addEventListener('resize', this.onResize);
    this.setTool('select');
    this.fillProps();
  }

  async load() {
    try {
      const [scenarios, missions, health] = await Promise.all([
        api('GET', '/api/scenarios'), api('GET', '/api/missions?limit=1000'), api('GET', '/api/health')]);
      this.map.setTiles(health.tiles);
      this.fillSources(scenarios, missions);
    } catch (e) {
      this.say(errorText(e), 'error');
      return;
    }
    const from = new URLSearchParams(location.search).get('from');
    if (from && [...this.source.options].some((o) => o.value === from)) this.source.value = from;
    await this.loadFeatures();
  }

  fillSources(scenarios, missions) {
    this.source.replaceChildren(
      h('optgroup', { label: 'Scenarios' }, ...scenarios.map((s) => h('option', { value: `scenario:${s.name}` }, s.name))),
      h('optgroup', { label: 'Stored missions' }, ...missions.slice().reverse().map((m) => h('option', { value: `mission:${m.id}` }, `#${m.id} ${m.name}`))));
  }

  // The source's base: `?base=` of the import.
  base() {
    const [kind, name] = this.source.value.split(':');
    return { kind, name };
  }

  // The source's features and vehicle types into the editor.
  async loadFeatures() {
    const { kind, name } = this.base();
    try {
      const [fc, doc] = kind === 'scenario'
        ? await Promise.all([api('GET', `/api/scenarios/${name}/features.geojson`), api('GET', `/api/scenarios/${name}`)])
        : await Promise.all([api('GET', `/api/missions/${name}/features.geojson`), api('GET', `/api/missions/${name}`).then((r) => r.mission)]);
      this.types = Object.keys(doc.vehicle_types || {});
      this.batteries = new Set(this.types.filter((t) => doc.vehicle_types[t].endurance));
      this.defaultType = (doc.fleet && doc.fleet[0] && doc.fleet[0].type) || this.types[0];
      this.name.value = kind === 'scenario' ? `${fc.name} (edited)` : fc.name;
      this.drawn.value = fc.targets ? fc.targets.count : '';
      this.setFeatures(fromCollection(fc));
      this.say(`Loaded the features of ${kind} ${name}.`);
    } catch (e) {
      this.say(errorText(e), 'error');
    }
  }

  setFeatures(features) {
    this.picking = null;
    this.features = features;
    this.errorIndex = -1;
    this.map.setFeatures(features);
    this.fillList();
    this.fillProps();
  }

  clear() {
    this.features.length = 0;
    this.map.select(-1);
    this.map.error = null;
    this.errorIndex = -1;
    this.map.edited();
    this.say('The map is empty: draw the area, its holes, the priors and the starts.');
  }

  setTool(id) {
    this.tool = id;
    this.picking = null;
    if (this.map.drawing && !['area', 'hole', 'denied', 'segment'].includes(id)) this.map.drawing = null;
    for (const b of this.toolButtons) b.setAttribute('aria-pressed', String(b.id === `tool-${id}`));
    this.canvas.classList.toggle('drawing', id !== 'select');
    this.hint.textContent = TOOLS.find((t) => t[0] === id)[2];
    this.map.redraw();
  }

  withDefaults(f) {
    if (f.role === 'prior' && f.kind === 'point') Object.assign(f.props, { c: 0.3, v: 50 });
    if (f.role === 'prior' && f.kind === 'polygon') f.props.poa = 0.25;
    if (f.role === 'start') Object.assign(f.props, { type: this.defaultType, heading: 0 });
    return f;
  }

  fillList() {
    this.list.replaceChildren(...this.features.map((f, i) => h('tr', {
      'data-feature': i,
      class: [i === this.map.selected ? 'chosen' : '', i === this.errorIndex ? 'refused' : ''].join(' ').trim(),
    },
    h('td', {}, i),
    h('td', {}, h('a', { href: '#', onclick: (e) => { e.preventDefault(); this.map.select(i); this.map.reveal(i); } },
      `${label(f)}${f.kind === 'polygon' ? ` (${f.ring.length} vertices)` : ''}`)),
    h('td', {}, h('button', { type: 'button', class: 'small danger', 'aria-label': `Remove feature ${i}`, onclick: () => this.map.remove(i) }, 'remove')))));
  }

  fillProps() {
    const f = this.features && this.features[this.map.selected];
    if (!f) {
      this.props.replaceChildren(h('p', { class: 'msg' }, 'Nothing selected: pick a tool to draw, or click a feature.'));
      return;
    }
    const inputs = fieldsOf(f, this.batteries).map(([key, text, kind, required]) => {
      const id = `prop-${key}`;
      let input;
      if (kind === 'type') {
        input = h('select', { id }, ...this.types.map((t) => h('option', { value: t }, t)));
        input.value = f.props.type;
      } else if (kind === 'bool') {
        input = h('input', { id, type: 'checkbox' });
        input.checked = f.props[key] === true;
      } else if (kind === 'place') {
        return this.placeField(f, key, text);
      } else {
        input = h('input', { id, type: 'number', step: 'any', required, value: f.props[key] === undefined ? '' : f.props[key] });
      }
      input.addEventListener('input', () => {
        if (kind === 'type') {
          this.picking = null;
          f.props.type = input.value;
          // A type without a battery never lands: what it had of one goes.
          if (!this.batteries.has(input.value)) for (const k of ['launch', 'relaunch', 'turnaround']) delete f.props[k];
          this.map.edited();
          this.fillProps();
          return;
        }
        if (kind === 'bool') {
          if (input.checked) f.props[key] = true; else delete f.props[key];
        } else if (input.value === '') delete f.props[key];
        else f.props[key] = Number(input.value);
        this.map.edited();
      });
      return h('label', {}, text, input);
    });
    const where = f.kind === 'point' ? `${f.at[1].toFixed(6)}°, ${f.at[0].toFixed(6)}°` : `${f.ring.length} vertices`;
    this.props.replaceChildren(
      h('p', {}, h('strong', {}, `#${this.map.selected} ${label(f)}`), ` — ${where}`),
      h('div', { class: 'row' }, ...inputs));
  }

  // A point of a feature's properties (`[lon, lat]`) as "lat, lon" text,
  // or picked by the next click on the map.
  placeField(f, key, text) {
    const id = `prop-${key}`;
    const shown = (p) => (Array.isArray(p) ? `${p[1].toFixed(6)}, ${p[0].toFixed(6)}` : '');
    const input = h('input', { id, type: 'text', size: 22, placeholder: 'lat, lon', value: shown(f.props[key]) });
    input.addEventListener('input', () => {
      const t = input.value.trim();
      const m = /^(-?\d+(?:\.\d+)?)\s*[,; ]\s*(-?\d+(?:\.\d+)?)$/.exec(t);
      const lat = m && Number(m[1]); const lon = m && Number(m[2]);
      if (t === '') {
        delete f.props[key];
      } else if (!m || Math.abs(lat) > 90 || Math.abs(lon) > 180) {
        input.setCustomValidity('latitude, longitude in degrees, e.g. 46.3512, 14.0703');
        return;
      } else {
        f.props[key] = [lon, lat];
      }
      input.setCustomValidity('');
      this.map.edited();
    });
    input.addEventListener('change', () => input.reportValidity());
    const pick = h('button', {
      type: 'button', class: 'small secondary', id: `${id}-pick`,
      onclick: () => {
        this.picking = (ll) => {
          if (this.features[this.map.selected] !== f) return;
          f.props[key] = [ll[0], ll[1]];
          this.say('');
          this.fillProps();
        };
        this.say('Click the map where this vehicle lands.');
      },
    }, 'pick on the map');
    return h('label', {}, text, input, pick);
  }

  say(text, kind = '') {
    this.msg.textContent = text;
    this.msg.className = `msg ${kind}`;
  }

  // Shows a refusal: at its feature when it names one. `at` maps the
  // named index to the editor's feature (-1: none), for a dropped file's.
  refused(e, at = (k) => k) {
    const m = /^features\[(\d+)\](?:\.properties\.(\w+))?/.exec(e.field || '');
    this.errorIndex = m ? at(Number(m[1])) : -1;
    this.map.error = m && this.errorIndex >= 0 ? { index: this.errorIndex, message: e.message } : null;
    if (m && this.features[this.errorIndex]) {
      const f = this.features[this.errorIndex];
      this.say(`Feature #${this.errorIndex} (${label(f)}): ${e.message}`, 'error');
      this.map.select(this.errorIndex);
      this.map.reveal(this.errorIndex);
      const input = m[2] && document.getElementById(`prop-${m[2]}`);
      if (input) input.focus();
    } else {
      this.say(errorText(e), 'error');
    }
    this.fillList();
    this.map.redraw();
  }

  async save() {
    const fc = toCollection(this.features, this.name.value.trim() || 'new mission', Number(this.drawn.value) || 0);
    const { name } = this.base();
    try {
      const r = await api('POST', `/api/missions/import?format=geojson&base=${encodeURIComponent(name)}`, JSON.stringify(fc), 'application/geo+json');
      this.savedId = r.id;
      this.errorIndex = -1;
      this.map.error = null;
      this.runButton.disabled = false;
      this.say(`Saved as mission #${r.id} (${r.name}): start a run of it, or find it among the run sources.`, 'okmsg');
      this.fillList();
      this.map.redraw();
    } catch (e) {
      this.refused(e);
    }
  }

  async startRun() {
    if (!this.savedId) return;
    try {
      const r = await api('POST', '/api/runs', { mission_id: this.savedId, mode: this.mode.value, seed: 0, speed: 10 });
      navigate(`/runs/${r.id}`);
    } catch (e) {
      this.say(errorText(e), 'error');
    }
  }

  // A dropped file, imported onto the source; its features loaded. A
  // GeoJSON file refused at a feature is shown with that feature marked.
  async dropped(file) {
    if (!file) return;
    const ext = (file.name.split('.').pop() || '').toLowerCase();
    const format = FORMATS[ext];
    if (!format) {
      this.say(`${file.name}: not a file the import reads (.geojson, .json, .plan, .kml, .tif, .asc)`, 'error');
      return;
    }
    const { name } = this.base();
    const body = await file.arrayBuffer();
    try {
      const r = await api('POST', `/api/missions/import?format=${format}&base=${encodeURIComponent(name)}`, body, 'application/octet-stream');
      const missions = await api('GET', '/api/missions?limit=1000');
      const scenarios = await api('GET', '/api/scenarios');
      this.fillSources(scenarios, missions);
      this.source.value = `mission:${r.id}`;
      await this.loadFeatures();
      this.say(`Imported ${file.name} as mission #${r.id} (${r.name}); its features are on the map.`, 'okmsg');
      this.savedId = r.id;
      this.runButton.disabled = false;
    } catch (e) {
      // The file's features are shown when they parse; the refused one is
      // the first made of the feature the server names.
      let at = () => -1;
      if (format === 'geojson' && /^features\[\d+\]/.test(e.field || '')) {
        try {
          this.setFeatures(fromCollection(JSON.parse(new TextDecoder().decode(body))));
          at = (k) => this.features.findIndex((f) => f.src === k);
        } catch (_) { /* the message says what is wrong */ }
      }
      this.refused({ field: e.field, message: `${file.name}: ${e.message}` }, at);
    }
  }
}
