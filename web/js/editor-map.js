// The mission editor's map: the mission's features in WGS84 lon/lat on a
// canvas, drawn and edited with the mouse (issue 12, item 8).
//
// The picture is a local equirectangular view about a reference point
// (metres east = dlon * cos(lat0) * 111319.49, north = dlat * 111319.49):
// a view only, under 0.1 % of scale error over a 10 km area. What is
// edited is lon/lat, and the server projects it (transverse Mercator)
// when the features are saved, so the view's approximation never reaches
// a mission.
//
// A feature: { role, kind: 'polygon' | 'point', ring: [[lon, lat], ...]
// (open: the first vertex is not repeated) or at: [lon, lat], props }.
// Roles are the import's (area, hole, denied, prior, start, landing,
// target); a prior polygon is a segment, a prior point a blob; a denied
// point is a circle with `props.radius` metres.
import { OKABE_ITO } from './colors.js';
import { cursorLabel, scaleBar } from './map.js';
import { Tiles } from './tiles.js';

const M_PER_DEG = 111319.49079327357;

// The style of each role: fill and edge.
const STYLE = {
  area: ['rgba(0,114,178,.10)', '#0072b2'],
  hole: ['rgba(238,241,244,.92)', '#5b6570'],
  denied: ['rgba(213,94,0,.30)', '#d55e00'],
  prior: ['rgba(0,158,115,.18)', '#009e73'],
  start: ['#cc79a7', '#1d232b'],
  target: ['#ffffff', '#000000'],
  landing: ['#ffffff', '#1d232b'],
};

// Twice the signed area of a ring (any planar coordinates).
function area2(ring) {
  let a = 0;
  for (let i = 0; i < ring.length; i++) {
    const p = ring[i]; const q = ring[(i + 1) % ring.length];
    a += p[0] * q[1] - q[0] * p[1];
  }
  return a;
}

// A feature's vertices ([lon, lat] each; a point's one).
const vertices = (f) => (f.kind === 'polygon' ? f.ring : [f.at]);

// Even-odd point in ring.
export function inRing(ring, [x, y]) {
  let inside = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const [xi, yi] = ring[i]; const [xj, yj] = ring[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

export class EditorMap {
  // `hooks`: changed() after any edit (the view refreshes its panels);
  // selected(i) when the selection changes; tool() the active tool;
  // pick(lonLat) true when a click goes to a field waiting for it;
  // placed(feature) for a new feature (the view adds its defaults and
  // returns it to be kept); done() when a shape is finished.
  constructor(canvas, hooks) {
    this.canvas = canvas;
    this.hooks = hooks;
    this.features = [];
    this.selected = -1;
    this.error = null;          // { index, message }: drawn on the map
    this.drawing = null;        // the ring being drawn ([lon, lat] vertices)
    this.circle = null;         // { at, radius } while a circle is dragged
    this.ref = [0, 0];
    this.view = null;           // { s, ox, oy }: px per metre, offset
    this.tiles = null;
    this.cursor = null;
    this.bind();
    this.frame = null;
  }

  setTiles(template) {
    this.tiles = template ? new Tiles(template, () => this.redraw()) : null;
  }

  setFeatures(features) {
    this.features = features;
    this.selected = -1;
    this.error = null;
    this.drawing = null;
    this.fit();
  }

  // ------------------------------------------------------------ geometry

  metres([lon, lat]) {
    const k = Math.cos((this.ref[1] * Math.PI) / 180);
    return [(lon - this.ref[0]) * M_PER_DEG * k, (lat - this.ref[1]) * M_PER_DEG];
  }

  lonLat([x, y]) {
    const k = Math.cos((this.ref[1] * Math.PI) / 180);
    return [this.ref[0] + x / (M_PER_DEG * k), this.ref[1] + y / M_PER_DEG];
  }

  screen(ll) {
    const [x, y] = this.metres(ll);
    return [this.view.ox + x * this.view.s, this.view.oy - y * this.view.s];
  }

  toLonLat(px, py) {
    return this.lonLat([(px - this.view.ox) / this.view.s, (this.view.oy - py) / this.view.s]);
  }

  // Every vertex of the features (for fitting the view).
  points() {
    return this.features.flatMap(vertices);
  }

  // Fits the view to the features (to `bounds` [lonMin, latMin, lonMax,
  // latMax] when given, else 2 km about the reference without features).
  fit(bounds) {
    const w = this.canvas.clientWidth || 800; const hgt = this.canvas.clientHeight || 500;
    const pts = this.points();
    let box = bounds;
    if (!box && pts.length) {
      box = [Math.min(...pts.map((p) => p[0])), Math.min(...pts.map((p) => p[1])),
        Math.max(...pts.map((p) => p[0])), Math.max(...pts.map((p) => p[1]))];
    }
    if (box) this.ref = [(box[0] + box[2]) / 2, (box[1] + box[3]) / 2];
    const [x0, y0] = box ? this.metres([box[0], box[1]]) : [-1000, -1000];
    const [x1, y1] = box ? this.metres([box[2], box[3]]) : [1000, 1000];
    const s = Math.min((w - 40) / Math.max(x1 - x0, 50), (hgt - 40) / Math.max(y1 - y0, 50));
    this.view = { s, ox: w / 2 - ((x0 + x1) / 2) * s, oy: hgt / 2 + ((y0 + y1) / 2) * s };
    this.redraw();
  }

  // Shows feature `i` (the view moves only when it is off the canvas).
  reveal(i) {
    const f = this.features[i];
    if (!f || !this.view) return;
    const w = this.canvas.clientWidth; const hgt = this.canvas.clientHeight;
    const pts = vertices(f).map((p) => this.screen(p));
    const off = pts.some(([x, y]) => x < 0 || y < 0 || x > w || y > hgt);
    if (off) {
      const lons = vertices(f).map((p) => p[0]);
      const lats = vertices(f).map((p) => p[1]);
      const pad = 0.002;
      this.fit([Math.min(...lons) - pad, Math.min(...lats) - pad, Math.max(...lons) + pad, Math.max(...lats) + pad]);
    }
  }

  // The feature under a screen point: points first, then the smallest
  // polygon holding it; -1 for none.
  hit(px, py) {
    let best = -1; let bestArea = Infinity;
    for (const [i, f] of this.features.entries()) {
      if (f.kind !== 'point') continue;
      const [sx, sy] = this.screen(f.at);
      const r = f.role === 'denied' ? Math.max(9, f.props.radius * this.view.s)
        : f.role === 'prior' ? Math.max(9, Math.min(f.props.v || 0, 40) * this.view.s) : 9;
      const d = Math.hypot(px - sx, py - sy);
      if (d <= r && d < bestArea) { best = i; bestArea = d; }
    }
    if (best >= 0) return best;
    for (const [i, f] of this.features.entries()) {
      if (f.kind !== 'polygon') continue;
      const ring = f.ring.map((p) => this.screen(p));
      if (!inRing(ring, [px, py])) continue;
      const a = Math.abs(area2(ring));
      if (a < bestArea) { best = i; bestArea = a; }
    }
    return best;
  }

  // A handle of the selected polygon under a screen point: { vertex } or
  // { edge } (the midpoint of the edge from vertex `edge`).
  handle(px, py) {
    const f = this.features[this.selected];
    if (!f || f.kind !== 'polygon') return null;
    const pts = f.ring.map((p) => this.screen(p));
    for (const [k, [x, y]] of pts.entries()) if (Math.hypot(px - x, py - y) <= 7) return { vertex: k };
    for (let k = 0; k < pts.length; k++) {
      const [a, b] = [pts[k], pts[(k + 1) % pts.length]];
      if (Math.hypot(px - (a[0] + b[0]) / 2, py - (a[1] + b[1]) / 2) <= 6) return { edge: k };
    }
    return null;
  }

  select(i) {
    this.selected = i;
    this.hooks.selected(i);
    this.redraw();
  }

  // ------------------------------------------------------------ input

  bind() {
    const c = this.canvas;
    let drag = null;
    const pos = (e) => { const r = c.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
    c.addEventListener('pointerdown', (e) => {
      if (!this.view || e.button !== 0) return;
      c.setPointerCapture(e.pointerId);
      c.focus();
      const [px, py] = pos(e);
      const tool = this.hooks.tool();
      const ll = this.toLonLat(px, py);
      // A field waiting for a place on the map (a start's launch point)
      // takes the click.
      if (this.hooks.pick && this.hooks.pick(ll)) { this.edited(); return; }
      if (['area', 'hole', 'denied', 'segment'].includes(tool)) { this.addVertex(tool, px, py, ll); return; }
      if (tool === 'circle') { this.circle = { at: ll, radius: 0 }; return; }
      if (['blob', 'start', 'landing', 'target'].includes(tool)) {
        const role = tool === 'blob' ? 'prior' : tool;
        this.place({ role, kind: 'point', at: ll, props: {} });
        return;
      }
      // Select: a handle of the selected polygon, a feature, or the map.
      const hd = this.handle(px, py);
      if (hd) {
        const f = this.features[this.selected];
        if (hd.edge !== undefined) { f.ring.splice(hd.edge + 1, 0, ll); drag = { vertex: hd.edge + 1 }; } else drag = { vertex: hd.vertex };
        this.edited();
        return;
      }
      const i = this.hit(px, py);
      if (i >= 0) {
        if (i !== this.selected) this.select(i);
        drag = { move: ll };
        return;
      }
      if (this.selected >= 0) this.select(-1);
      drag = { pan: [px, py, this.view.ox, this.view.oy] };
      c.style.cursor = 'grabbing';
    });
    c.addEventListener('pointermove', (e) => {
      if (!this.view) return;
      const [px, py] = pos(e);
      const ll = this.toLonLat(px, py);
      this.cursor = { px, py, ll };
      if (this.circle) {
        const [ax, ay] = this.metres(this.circle.at); const [bx, by] = this.metres(ll);
        this.circle.radius = Math.hypot(bx - ax, by - ay);
      } else if (drag && drag.pan) {
        this.view.ox = drag.pan[2] + px - drag.pan[0];
        this.view.oy = drag.pan[3] + py - drag.pan[1];
      } else if (drag && drag.vertex !== undefined) {
        this.features[this.selected].ring[drag.vertex] = ll;
        this.edited();
      } else if (drag && drag.move) {
        const f = this.features[this.selected];
        const d = [ll[0] - drag.move[0], ll[1] - drag.move[1]];
        if (f.kind === 'point') f.at = [f.at[0] + d[0], f.at[1] + d[1]];
        else f.ring = f.ring.map((p) => [p[0] + d[0], p[1] + d[1]]);
        drag.move = ll;
        this.edited();
      }
      this.redraw();
    });
    c.addEventListener('pointerleave', () => { this.cursor = null; this.redraw(); });
    c.addEventListener('pointerup', () => {
      if (this.circle) {
        const { at, radius } = this.circle;
        this.circle = null;
        if (radius > 0) this.place({ role: 'denied', kind: 'point', at, props: { radius: Math.round(radius) } });
        this.hooks.done();
      }
      drag = null;
      c.style.cursor = '';
    });
    c.addEventListener('dblclick', (e) => {
      const [px, py] = pos(e);
      if (this.drawing) {
        // The double click's two clicks added two vertices at its place.
        this.drawing.ring.splice(-2, 2);
        this.finish();
        return;
      }
      const hd = this.handle(px, py);
      const f = this.features[this.selected];
      if (hd && hd.vertex !== undefined && f.ring.length > 3) {
        f.ring.splice(hd.vertex, 1);
        this.edited();
      }
    });
    c.addEventListener('wheel', (e) => {
      if (!this.view) return;
      e.preventDefault();
      const [px, py] = pos(e);
      this.zoom(Math.exp(-e.deltaY * 0.0015), px, py);
    }, { passive: false });
    c.addEventListener('keydown', (e) => this.key(e));
  }

  // Zooms by `k` about a screen point (from 1 px per 10 km to 50 px per m).
  zoom(k, px, py) {
    const s = Math.min(50, Math.max(1e-4, this.view.s * k));
    const f = s / this.view.s;
    this.view.ox = px - (px - this.view.ox) * f;
    this.view.oy = py - (py - this.view.oy) * f;
    this.view.s = s;
    this.redraw();
  }

  // Escape ends a drawing, Enter closes it, Delete removes the selected
  // feature; arrows pan, + and - zoom.
  key(e) {
    const pan = { ArrowLeft: [40, 0], ArrowRight: [-40, 0], ArrowUp: [0, 40], ArrowDown: [0, -40] }[e.key];
    if (e.key === 'Escape' && this.drawing) { this.drawing = null; this.hooks.done(); this.redraw(); } else if (e.key === 'Enter' && this.drawing) this.finish();
    else if ((e.key === 'Delete' || e.key === 'Backspace') && this.selected >= 0) this.remove(this.selected);
    else if (pan && this.view) { this.view.ox += pan[0]; this.view.oy += pan[1]; this.redraw(); } else if ((e.key === '+' || e.key === '=') && this.view) this.zoom(1.2, this.canvas.clientWidth / 2, this.canvas.clientHeight / 2);
    else if (e.key === '-' && this.view) this.zoom(1 / 1.2, this.canvas.clientWidth / 2, this.canvas.clientHeight / 2);
    else return;
    e.preventDefault();
  }

  // A click of a polygon tool: a vertex, or the ring closed on its first.
  addVertex(tool, px, py, ll) {
    if (!this.drawing) this.drawing = { tool, ring: [] };
    const d = this.drawing;
    if (d.ring.length >= 3) {
      const [fx, fy] = this.screen(d.ring[0]);
      if (Math.hypot(px - fx, py - fy) <= 8) { this.finish(); return; }
    }
    d.ring.push(ll);
    this.redraw();
  }

  // Ends the ring being drawn (at least three vertices make a feature).
  finish() {
    const d = this.drawing;
    this.drawing = null;
    if (d && d.ring.length >= 3) {
      const role = d.tool === 'segment' ? 'prior' : d.tool;
      this.place({ role, kind: 'polygon', ring: d.ring, props: {} });
    }
    this.hooks.done();
    this.redraw();
  }

  place(feature) {
    const f = this.hooks.placed(feature);
    this.features.push(f);
    this.selected = this.features.length - 1;
    this.hooks.selected(this.selected);
    this.edited();
  }

  remove(i) {
    this.features.splice(i, 1);
    if (this.error && this.error.index === i) this.error = null;
    this.select(-1);
    this.edited();
  }

  edited() {
    this.hooks.changed();
    this.redraw();
  }

  // ------------------------------------------------------------ drawing

  redraw() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => { this.frame = null; this.render(); });
  }

  render() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth; const hgt = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(hgt * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(hgt * dpr); }
    if (!this.view) return;
    const x = c.getContext('2d');
    x.setTransform(dpr, 0, 0, dpr, 0, 0);
    x.fillStyle = '#eef1f4'; x.fillRect(0, 0, w, hgt);
    if (this.tiles) {
      const corners = [[0, 0], [w, hgt]].map(([a, b]) => this.toLonLat(a, b));
      this.tilesDrawn = this.tiles.draw(x, [corners[0][0], corners[1][1], corners[1][0], corners[0][1]], this.view.s, (lo, la) => this.screen([lo, la]));
    }
    // Areas first, then holes over them, then what lies in the area.
    const order = ['area', 'hole', 'prior', 'denied', 'landing', 'target', 'start'];
    const byRole = order.flatMap((r) => [...this.features.entries()].filter(([, f]) => f.role === r));
    for (const [i, f] of byRole) this.drawFeature(x, f, i);
    const sel = this.features[this.selected];
    if (sel && sel.kind === 'polygon') this.drawHandles(x, sel);
    this.drawInProgress(x);
    this.drawError(x);
    this.scaleMetres = scaleBar(x, hgt, this.view.s);
    if (this.cursor) this.cursorText = cursorLabel(x, w, hgt, { lon: this.cursor.ll[0], lat: this.cursor.ll[1] });
  }

  path(x, ring) {
    x.beginPath();
    ring.forEach((p, k) => { const [sx, sy] = this.screen(p); if (k) x.lineTo(sx, sy); else x.moveTo(sx, sy); });
    x.closePath();
  }

  drawFeature(x, f, i) {
    const [fill, edge] = STYLE[f.role] || STYLE.area;
    const chosen = i === this.selected;
    const wrong = this.error && this.error.index === i;
    x.lineWidth = chosen || wrong ? 3 : 1.5;
    x.strokeStyle = wrong ? '#e00000' : edge;
    x.fillStyle = fill;
    x.setLineDash(f.role === 'hole' ? [6, 4] : []);
    if (f.kind === 'polygon') {
      this.path(x, f.ring);
      x.fill(); x.stroke();
      if (f.role === 'prior') {
        const [cx, cy] = this.centre(f.ring);
        x.fillStyle = '#00573f'; x.font = '600 11px system-ui'; x.textAlign = 'center';
        x.fillText(`POA ${f.props.poa}`, cx, cy);
      }
    } else {
      const [sx, sy] = this.screen(f.at);
      if (f.role === 'denied' || f.role === 'prior') {
        const r = (f.role === 'denied' ? f.props.radius : f.props.v) * this.view.s;
        if (f.role === 'prior') x.setLineDash([4, 3]);
        x.beginPath(); x.arc(sx, sy, Math.max(r, 3), 0, 2 * Math.PI); x.fill(); x.stroke();
        x.beginPath(); x.arc(sx, sy, 2.5, 0, 2 * Math.PI); x.fillStyle = edge; x.fill();
      } else if (f.role === 'start') {
        // Where it lands when not at its start: the landing mark, tied
        // to the start by a dashed line.
        if (Array.isArray(f.props.launch)) {
          const [lx, ly] = this.screen(f.props.launch);
          x.save();
          x.setLineDash([3, 3]); x.strokeStyle = STYLE.landing[1]; x.lineWidth = 1;
          x.beginPath(); x.moveTo(sx, sy); x.lineTo(lx, ly); x.stroke();
          x.setLineDash([]); x.fillStyle = STYLE.landing[0];
          x.fillRect(lx - 6, ly - 6, 12, 12); x.strokeRect(lx - 6, ly - 6, 12, 12);
          x.fillStyle = STYLE.landing[1]; x.font = 'bold 10px system-ui'; x.textAlign = 'center'; x.textBaseline = 'middle';
          x.fillText('H', lx, ly + 0.5);
          x.restore();
        }
        const th = ((f.props.heading || 0) * Math.PI) / 180;
        const col = OKABE_ITO[this.features.slice(0, i).filter((g) => g.role === 'start').length % 8];
        x.beginPath();
        [[11, 0], [-7, 7], [-3, 0], [-7, -7]].forEach(([a, b], k) => {
          const qx = sx + a * Math.cos(th) + b * Math.sin(th); const qy = sy - a * Math.sin(th) + b * Math.cos(th);
          if (k) x.lineTo(qx, qy); else x.moveTo(qx, qy);
        });
        x.closePath(); x.fillStyle = col; x.fill(); x.lineWidth = chosen || wrong ? 2.5 : 1; x.stroke();
        // The type, unless an earlier start is too close to read it.
        const crowded = this.features.slice(0, i).some((g) => g.role === 'start'
          && Math.hypot(...this.screen(g.at).map((v, k) => v - [sx, sy][k])) < 28);
        if (!crowded || chosen) {
          x.fillStyle = '#1d232b'; x.font = '11px system-ui'; x.textAlign = 'center';
          x.fillText(f.props.type || '', sx, sy - 12);
        }
      } else if (f.role === 'landing') {
        // The run view's mark: a white square with an H.
        x.fillRect(sx - 7, sy - 7, 14, 14); x.strokeRect(sx - 7, sy - 7, 14, 14);
        x.fillStyle = edge; x.font = 'bold 11px system-ui'; x.textAlign = 'center'; x.textBaseline = 'middle';
        x.fillText('H', sx, sy + 0.5); x.textBaseline = 'alphabetic';
      } else {
        x.beginPath(); x.arc(sx, sy, 7, 0, 2 * Math.PI); x.stroke();
      }
    }
    x.setLineDash([]);
    x.textAlign = 'start';
  }

  centre(ring) {
    const pts = ring.map((p) => this.screen(p));
    return [pts.reduce((a, p) => a + p[0], 0) / pts.length, pts.reduce((a, p) => a + p[1], 0) / pts.length];
  }

  // The selected polygon's vertices (squares) and edge midpoints (dots:
  // drag one to add a vertex).
  drawHandles(x, f) {
    const pts = f.ring.map((p) => this.screen(p));
    x.lineWidth = 1; x.strokeStyle = '#1d232b';
    for (let k = 0; k < pts.length; k++) {
      const [a, b] = [pts[k], pts[(k + 1) % pts.length]];
      x.fillStyle = '#fff';
      x.beginPath(); x.arc((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, 3, 0, 2 * Math.PI); x.fill(); x.stroke();
    }
    for (const [px, py] of pts) { x.fillStyle = '#0072b2'; x.fillRect(px - 4, py - 4, 8, 8); x.strokeRect(px - 4, py - 4, 8, 8); }
  }

  drawInProgress(x) {
    x.strokeStyle = '#1d232b'; x.lineWidth = 1.5; x.setLineDash([5, 4]);
    if (this.circle) {
      const [sx, sy] = this.screen(this.circle.at);
      x.beginPath(); x.arc(sx, sy, this.circle.radius * this.view.s, 0, 2 * Math.PI); x.stroke();
    }
    const d = this.drawing;
    if (d && d.ring.length) {
      x.beginPath();
      d.ring.forEach((p, k) => { const [sx, sy] = this.screen(p); if (k) x.lineTo(sx, sy); else x.moveTo(sx, sy); });
      if (this.cursor) x.lineTo(this.cursor.px, this.cursor.py);
      x.stroke();
      for (const p of d.ring) { const [sx, sy] = this.screen(p); x.fillStyle = '#1d232b'; x.fillRect(sx - 3, sy - 3, 6, 6); }
    }
    x.setLineDash([]);
  }

  // The refused feature's message, at the feature (kept on the canvas).
  drawError(x) {
    const e = this.error;
    const f = e && this.features[e.index];
    if (!f) return;
    const w = this.canvas.clientWidth;
    const [sx, sy] = f.kind === 'polygon' ? this.centre(f.ring) : this.screen(f.at);
    x.font = '600 12px system-ui';
    // The mission's own field at the end, "(fleet[3])", is for the panel.
    let text = e.message.replace(/ \([\w.[\]]+\)$/, '');
    while (text.length > 20 && x.measureText(text).width > w - 40) text = `${text.slice(0, -4)}...`;
    const tw = x.measureText(text).width;
    const lx = Math.max(5, Math.min(sx + 10, w - tw - 15));
    const ly = Math.max(5, sy - 34);
    x.fillStyle = 'rgba(255,255,255,.94)'; x.fillRect(lx, ly, tw + 10, 18);
    x.strokeStyle = '#e00000'; x.lineWidth = 1; x.strokeRect(lx, ly, tw + 10, 18);
    x.fillStyle = '#b00000'; x.fillText(text, lx + 5, ly + 13);
  }
}
