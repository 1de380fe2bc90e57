// The run's map on a canvas: the global map as a heat image at grid
// resolution (repainted only where cells change, scaled when drawn), with
// vector layers over it — denied areas, targets, tracks, an external
// session's plans, links and the UAVs — and pan and zoom.
import { OKABE_ITO } from './colors.js';
import { h } from './dom.js';
import { Tiles } from './tiles.js';

// A scale bar of a round length (1, 2 or 5 x 10^k m) near 100 px, at
// the bottom left; its length in metres.
export function scaleBar(x, hgt, pxPerMetre) {
  const want = 100 / pxPerMetre;
  const p = 10 ** Math.floor(Math.log10(want));
  const metres = [1, 2, 5, 10].map((m) => m * p).filter((m) => m <= want * 1.5).pop() || p;
  x.fillStyle = '#1d232b'; x.fillRect(10, hgt - 14, metres * pxPerMetre, 3);
  x.font = '11px system-ui'; x.textAlign = 'start';
  x.fillText(metres >= 1000 ? `${metres / 1000} km` : `${metres} m`, 10, hgt - 18);
  return metres;
}

// Where the cursor is, at the bottom right: lon/lat when known, and the
// local metres when given; the text drawn.
export function cursorLabel(x, w, hgt, { lon, lat, mx, my }) {
  const deg = (v, pos, neg) => `${Math.abs(v).toFixed(5)}° ${v >= 0 ? pos : neg}`;
  const metres = mx === undefined ? '' : `${mx.toFixed(0)} m, ${my.toFixed(0)} m`;
  const text = lat === null || lat === undefined ? metres
    : `${deg(lat, 'N', 'S')}, ${deg(lon, 'E', 'W')}${metres ? `  (${metres})` : ''}`;
  x.font = '11px system-ui'; x.textAlign = 'right';
  const tw = x.measureText(text).width;
  x.fillStyle = 'rgba(255,255,255,0.85)'; x.fillRect(w - tw - 14, hgt - 20, tw + 10, 16);
  x.fillStyle = '#1d232b'; x.fillText(text, w - 9, hgt - 8);
  x.textAlign = 'start';
  return text;
}

// A colour ramp of a lookup table, for the legend.
export function ramp(lut) {
  const c = h('canvas', { class: 'ramp', width: 90, height: 10, 'aria-hidden': 'true' });
  const x = c.getContext('2d');
  for (let i = 0; i < 90; i++) {
    const [r, g, b] = lut[Math.round((i / 89) * 255)];
    x.fillStyle = `rgb(${r},${g},${b})`;
    x.fillRect(i, 0, 1, 10);
  }
  return c;
}

// A lookup table's colours as opaque RGBA pixels (the image's byte order
// read as one little-endian u32), once per table.
const PACKED = new WeakMap();
function packed(lut) {
  let p = PACKED.get(lut);
  if (!p) {
    p = new Uint32Array(lut.length);
    const b = new Uint8Array(p.buffer);
    lut.forEach(([r, g, bl], i) => b.set([r, g, bl, 255], 4 * i));
    PACKED.set(lut, p);
  }
  return p;
}

export class MapView {
  // `hooks`: changed() when the picture must be redrawn; tool() the active
  // tool ('area' | 'prior' | null); prior(x, y) on a click with the prior
  // tool; area(x, y, r) when a circle drag with the area tool ends.
  constructor(canvas, hooks) {
    this.canvas = canvas;
    this.hooks = hooks;
    this.grid = null;
    this.view = null;           // {s, ox, oy}: pixels per metre, offset
    this.draw = null;           // pending denied-area drag
    this.bind();
  }

  // The heat image for a grid ({nx, ny, cell, width, height}).
  setGrid(grid) {
    this.grid = grid;
    this.off = document.createElement('canvas');
    this.off.width = grid.nx;
    this.off.height = grid.ny;
    this.offCtx = this.off.getContext('2d');
    this.img = this.offCtx.createImageData(grid.nx, grid.ny);
    this.pixels = null;
    this.dirty = null;
    this.tracks = null;
    this.outline = [];
  }

  // An outlined area's rings (local metres; by polygon, shell then holes):
  // what lies outside it or in a hole is veiled and the rings drawn.
  setOutline(parts) {
    this.outline = parts || [];
  }

  // The hello frame's lon/lat lattice ((n + 1)^2 nodes over the area,
  // rows from the south), for positions under the cursor; none without an
  // origin.
  setLonLat(nodes) {
    this.lonLat = nodes && nodes.length ? nodes : null;
  }

  // A base map from XYZ tiles (`serve --tiles`), drawn on geographic
  // missions under the heat map.
  setTiles(template) {
    this.tiles = template ? new Tiles(template, () => this.hooks.changed()) : null;
  }

  // The local point of [lon, lat]: the lattice's map inverted by Newton's
  // method (three steps from the corners' affine guess: under a millimetre).
  localOf(lon, lat) {
    const g = this.grid;
    let p = [g.width / 2, g.height / 2];
    for (let k = 0; k < 4; k++) {
      const f = this.lonLatOf(p[0], p[1]);
      const fx = this.lonLatOf(p[0] + 1, p[1]); const fy = this.lonLatOf(p[0], p[1] + 1);
      const a = fx[0] - f[0]; const b = fy[0] - f[0]; const c = fx[1] - f[1]; const d = fy[1] - f[1];
      const det = a * d - b * c;
      const r0 = lon - f[0]; const r1 = lat - f[1];
      p = [p[0] + (d * r0 - b * r1) / det, p[1] + (a * r1 - c * r0) / det];
    }
    return p;
  }

  // Draws the tiles over the area (clipped to it); true when any was
  // drawn.
  drawTiles(x) {
    if (!this.tiles || !this.lonLat) return false;
    const g = this.grid;
    const corners = [[0, 0], [g.width, 0], [0, g.height], [g.width, g.height]].map(([a, b]) => this.lonLatOf(a, b));
    const lons = corners.map((c) => c[0]); const lats = corners.map((c) => c[1]);
    const box = [Math.min(...lons), Math.min(...lats), Math.max(...lons), Math.max(...lats)];
    const [ax, ay] = this.toScreen(0, g.height);
    x.save();
    x.beginPath(); x.rect(ax, ay, g.width * this.view.s, g.height * this.view.s); x.clip();
    const drawn = this.tiles.draw(x, box, this.view.s, (lo, la) => this.toScreen(...this.localOf(lo, la)));
    x.restore();
    this.tilesDrawn = drawn;
    return drawn;
  }

  // [lon, lat] of a local point, bilinear between the lattice's nodes.
  lonLatOf(x, y) {
    const L = this.lonLat;
    if (!L) return null;
    const n = Math.round(Math.sqrt(L.length)) - 1;
    // Beyond the area, the edge cells' bilinear map carries on.
    const u = (x / this.grid.width) * n;
    const v = (y / this.grid.height) * n;
    const i = Math.min(Math.max(Math.floor(u), 0), n - 1); const j = Math.min(Math.max(Math.floor(v), 0), n - 1);
    const a = u - i; const b = v - j;
    const at = (p, q) => L[q * (n + 1) + p];
    return [0, 1].map((k) => (1 - a) * (1 - b) * at(i, j)[k] + a * (1 - b) * at(i + 1, j)[k]
      + (1 - a) * b * at(i, j + 1)[k] + a * b * at(i + 1, j + 1)[k]);
  }

  // Repaints the runs of cells `runs` ([start, length] each) of the heat
  // image from the bytes `src` through the lookup table `lut`. The image
  // reaches the canvas at the next render, once, and only the rectangle
  // that changed: a large map takes many steps between two animation
  // frames.
  paint(runs, src, lut) {
    const { nx, ny } = this.grid;
    const px = this.pixels || (this.pixels = new Uint32Array(this.img.data.buffer));
    const colours = packed(lut);
    let { x0, y0, x1, y1 } = this.dirty || { x0: nx, y0: ny, x1: -1, y1: -1 };
    for (const [start, len] of runs) {
      // Grid rows grow northwards, image rows downwards.
      const cs = start % nx; const rs = (start - cs) / nx;
      const last = start + len - 1;
      const ce = last % nx; const re = (last - ce) / nx;
      if (re > rs) { x0 = 0; x1 = nx - 1; } else { x0 = Math.min(x0, cs); x1 = Math.max(x1, ce); }
      y0 = Math.min(y0, ny - 1 - re); y1 = Math.max(y1, ny - 1 - rs);
      let cx = cs; let o = (ny - 1 - rs) * nx;
      for (let k = start; k <= last; k++) {
        px[o + cx] = colours[src[k]];
        if (++cx === nx) { cx = 0; o -= nx; }
      }
    }
    if (x1 >= x0) this.dirty = { x0, y0, x1, y1 };
  }

  paintAll(src, lut) {
    this.paint([[0, src.length]], src, lut);
  }

  // Uploads the changed rectangle of the heat image.
  flush() {
    const r = this.dirty;
    if (!r) return;
    this.dirty = null;
    this.offCtx.putImageData(this.img, 0, 0, r.x0, r.y0, r.x1 - r.x0 + 1, r.y1 - r.y0 + 1);
  }

  fit(w, hgt) {
    const g = this.grid;
    const s = Math.min((w - 20) / g.width, (hgt - 20) / g.height);
    this.view = { s, ox: (w - s * g.width) / 2, oy: (hgt - s * g.height) / 2 };
  }

  // World (x east, y north, metres) to canvas pixels.
  toScreen(x, y) {
    return [this.view.ox + x * this.view.s, this.view.oy + (this.grid.height - y) * this.view.s];
  }

  toWorld(px, py) {
    return [(px - this.view.ox) / this.view.s, this.grid.height - (py - this.view.oy) / this.view.s];
  }

  // ------------------------------------------------------------ input

  bind() {
    const c = this.canvas;
    let drag = null;
    const pos = (e) => { const r = c.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
    c.addEventListener('pointerdown', (e) => {
      if (!this.view) return;
      c.setPointerCapture(e.pointerId);
      const [px, py] = pos(e);
      const tool = this.hooks.tool();
      if (tool === 'area') { this.draw = { c: this.toWorld(px, py), r: 0 }; return; }
      if (tool === 'prior') { this.hooks.prior(...this.toWorld(px, py)); return; }
      drag = { px, py, ox: this.view.ox, oy: this.view.oy };
      c.style.cursor = 'grabbing';
    });
    c.addEventListener('pointermove', (e) => {
      const [px, py] = pos(e);
      if (this.view && this.grid) {
        const [wx, wy] = this.toWorld(px, py);
        const ll = this.lonLatOf(wx, wy);
        this.cursor = { x: wx, y: wy, lon: ll ? ll[0] : null, lat: ll ? ll[1] : null };
        if (!drag && !this.draw) this.hooks.changed();
      }
      if (this.draw) {
        const [x, y] = this.toWorld(px, py);
        this.draw.r = Math.hypot(x - this.draw.c[0], y - this.draw.c[1]);
        this.hooks.changed();
      } else if (drag) {
        this.view.ox = drag.ox + px - drag.px;
        this.view.oy = drag.oy + py - drag.py;
        this.hooks.changed();
      }
    });
    c.addEventListener('pointerleave', () => { this.cursor = null; this.hooks.changed(); });
    c.addEventListener('pointerup', () => {
      if (this.draw) {
        const { c: [x, y], r } = this.draw;
        this.draw = null;
        this.hooks.changed();
        this.hooks.area(x, y, r);
      }
      drag = null;
      c.style.cursor = '';
    });
    c.addEventListener('wheel', (e) => this.wheel(e, pos(e)), { passive: false });
    c.addEventListener('keydown', (e) => this.key(e));
  }

  wheel(e, [px, py]) {
    if (!this.view) return;
    e.preventDefault();
    const f = Math.exp(-e.deltaY * 0.0015);
    const s = Math.min(200, Math.max(0.05, this.view.s * f));
    const k = s / this.view.s;
    this.view.ox = px - (px - this.view.ox) * k;
    this.view.oy = py - (py - this.view.oy) * k;
    this.view.s = s;
    this.hooks.changed();
  }

  key(e) {
    if (!this.view) return;
    const step = 40;
    if (e.key === 'ArrowLeft') this.view.ox += step; else if (e.key === 'ArrowRight') this.view.ox -= step;
    else if (e.key === 'ArrowUp') this.view.oy += step; else if (e.key === 'ArrowDown') this.view.oy -= step;
    else if (e.key === '+' || e.key === '=') { this.view.s *= 1.2; } else if (e.key === '-') { this.view.s /= 1.2; } else return;
    e.preventDefault();
    this.hooks.changed();
  }

  // ------------------------------------------------------------ drawing

  // `scene`: { targets, found (Map of {x, y}), records, step, areas,
  // links, plan, types }. The layers share the context's state in this
  // order (each sets what it needs over what the previous left).
  render(scene) {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth; const hgt = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(hgt * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(hgt * dpr); }
    if (!this.view) this.fit(w, hgt);
    const x = c.getContext('2d');
    x.setTransform(dpr, 0, 0, dpr, 0, 0);
    this.drawHeat(x, w, hgt);
    this.drawAreas(x, scene.areas);
    this.drawHomes(x, scene.homes);
    this.drawTargets(x, scene.targets, scene.found);
    const rec = scene.records[scene.step];
    if (!rec) return;
    this.drawTracks(x, rec, scene.records, scene.step);
    if (scene.plan && scene.plan.step === scene.step) this.drawPlans(x, rec, scene.plan);
    this.drawLinks(x, rec, scene.links);
    this.drawUavs(x, rec.uavs, scene.types);
    x.textAlign = 'start'; x.textBaseline = 'alphabetic';
    this.drawScale(x, hgt);
    this.drawCursor(x, w, hgt);
  }

  // Where the cursor is: local metres, and lon/lat on a geographic area.
  drawCursor(x, w, hgt) {
    const k = this.cursor;
    if (!k) return;
    this.cursorText = cursorLabel(x, w, hgt, { lon: k.lon, lat: k.lat, mx: k.x, my: k.y });
  }

  drawHeat(x, w, hgt) {
    const g = this.grid;
    this.flush();
    x.fillStyle = '#eef1f4';
    x.fillRect(0, 0, w, hgt);
    const tiles = this.drawTiles(x);
    const [ax, ay] = this.toScreen(0, g.height);
    x.imageSmoothingEnabled = false;
    // Over a base map the heat lets it show through.
    x.globalAlpha = tiles ? 0.6 : 1;
    x.drawImage(this.off, ax, ay, g.nx * g.cell * this.view.s, g.ny * g.cell * this.view.s);
    x.globalAlpha = 1;
    x.strokeStyle = '#1d232b'; x.lineWidth = 1;
    if (!this.outline.length) {
      x.strokeRect(ax, ay, g.width * this.view.s, g.height * this.view.s);
      return;
    }
    const rings = new Path2D();
    for (const part of this.outline) {
      for (const ring of part) {
        ring.forEach(([wx, wy], i) => { const [px, py] = this.toScreen(wx, wy); if (i) rings.lineTo(px, py); else rings.moveTo(px, py); });
        rings.closePath();
      }
    }
    const veil = new Path2D();
    veil.rect(ax, ay, g.width * this.view.s, g.height * this.view.s);
    veil.addPath(rings);
    x.fillStyle = 'rgba(238,241,244,.88)';
    x.fill(veil, 'evenodd');
    x.lineWidth = 1.5;
    x.stroke(rings);
  }

  // Denied areas where they are, and the one being drawn.
  drawAreas(x, areas) {
    const S = this.view.s;
    x.fillStyle = 'rgba(213,94,0,.30)'; x.strokeStyle = '#d55e00'; x.lineWidth = 1.5;
    for (const a of areas || []) {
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
  }

  // Where vehicles on batteries land: a white square with an H.
  drawHomes(x, homes) {
    if (!homes || !homes.length) return;
    x.font = 'bold 11px system-ui'; x.textAlign = 'center'; x.textBaseline = 'middle';
    for (const p of homes) {
      const [px, py] = this.toScreen(p.x, p.y);
      x.fillStyle = '#ffffff'; x.strokeStyle = '#000'; x.lineWidth = 1;
      x.fillRect(px - 7, py - 7, 14, 14); x.strokeRect(px - 7, py - 7, 14, 14);
      x.fillStyle = '#000'; x.fillText('H', px, py + 0.5);
    }
    this.homesDrawn = homes.length;
  }

  // True targets (rings), then confirmed ones (stars). Leaves the text
  // centred for the labels that follow.
  drawTargets(x, targets, found) {
    x.lineWidth = 2; x.strokeStyle = '#ffffff';
    for (const t of targets) {
      const [px, py] = this.toScreen(t.x, t.y);
      x.beginPath(); x.arc(px, py, 7, 0, 2 * Math.PI); x.stroke();
      x.strokeStyle = '#000'; x.lineWidth = 1; x.beginPath(); x.arc(px, py, 8.5, 0, 2 * Math.PI); x.stroke();
      x.strokeStyle = '#ffffff'; x.lineWidth = 2;
    }
    x.font = '16px system-ui'; x.textAlign = 'center'; x.textBaseline = 'middle';
    for (const f of found.values()) {
      const [px, py] = this.toScreen(f.x, f.y);
      x.fillStyle = '#000'; x.fillText('★', px + 1, py + 1);
      x.fillStyle = '#F0E442'; x.fillText('★', px, py);
    }
  }

  // Each UAV's track up to `step`, kept on a layer of its own at screen
  // resolution: a new step draws only its new segments, a change of view
  // or a step back redraws the layer (about 600 points a track, fewer in
  // a large fleet: some 20,000 in all, one path per colour).
  drawTracks(x, rec, records, step) {
    const c = this.canvas;
    const key = `${c.width}x${c.height} ${this.view.s} ${this.view.ox} ${this.view.oy}`;
    let t = this.tracks;
    if (!t || t.key !== key || step < t.step || t.n !== rec.uavs.length) {
      if (!t || t.canvas.width !== c.width || t.canvas.height !== c.height) {
        const canvas = document.createElement('canvas');
        canvas.width = c.width; canvas.height = c.height;
        t = { canvas, ctx: canvas.getContext('2d') };
      }
      t.ctx.setTransform(1, 0, 0, 1, 0, 0);
      t.ctx.clearRect(0, 0, c.width, c.height);
      const dpr = c.width / Math.max(1, c.clientWidth);
      t.ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      Object.assign(t, { key, step: -1, n: rec.uavs.length, last: rec.uavs.map(() => null) });
      this.tracks = t;
      const points = Math.max(60, Math.min(600, Math.floor(20000 / Math.max(1, t.n))));
      this.extendTracks(records, step, Math.max(1, Math.floor(step / points)));
    } else {
      this.extendTracks(records, step, 1);
    }
    x.save();
    x.setTransform(1, 0, 0, 1, 0, 0);
    x.globalAlpha = 0.8;
    x.drawImage(t.canvas, 0, 0);
    x.restore();
  }

  // Draws the tracks' segments from the layer's last step to `step` (every
  // `stride`-th record, and `step` itself).
  extendTracks(records, step, stride) {
    const t = this.tracks;
    const from = t.step + 1;
    const steps = [];
    for (let s = from; s <= step; s += stride) steps.push(s);
    if (steps[steps.length - 1] !== step && step >= from) steps.push(step);
    const x = t.ctx;
    x.lineWidth = 1.5; x.lineJoin = 'round';
    for (let c = 0; c < Math.min(t.n, OKABE_ITO.length); c++) {
      x.strokeStyle = OKABE_ITO[c];
      x.beginPath();
      for (let i = c; i < t.n; i += OKABE_ITO.length) {
        let last = t.last[i];
        for (const s of steps) {
          const r = records[s];
          const v = r && r.uavs[i];
          if (!r) continue;
          if (!v || !v.active) { last = null; continue; }
          const p = this.toScreen(v.x, v.y);
          if (last) { x.moveTo(last[0], last[1]); x.lineTo(p[0], p[1]); }
          last = p;
        }
        t.last[i] = last;
      }
      x.stroke();
    }
    t.step = Math.max(t.step, step);
  }

  // An external session's plans: dashed to each vehicle's next search
  // points, a square at the next one.
  drawPlans(x, rec, plan) {
    for (const [i, p] of plan.uavs.entries()) {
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
  drawLinks(x, rec, links) {
    const byId = new Map(rec.uavs.map((u) => [u.id, u]));
    x.strokeStyle = 'rgba(0,0,0,.55)'; x.lineWidth = 1;
    for (const [a, b] of links || []) {
      const ua = byId.get(a); const ub = byId.get(b);
      if (!ua || !ub) continue;
      const [x1, y1] = this.toScreen(ua.x, ua.y); const [x2, y2] = this.toScreen(ub.x, ub.y);
      x.beginPath(); x.moveTo(x1, y1); x.lineTo(x2, y2); x.stroke();
    }
  }

  // The UAVs: lost ones crossed out, landed ones as hollow squares, the
  // flying ones with their communication range, footprint, heading and
  // label, each layer in one path per colour (a hundred vehicles are a
  // few dozen strokes, not hundreds).
  drawUavs(x, uavs, types) {
    const S = this.view.s;
    const flying = [];
    for (const [i, u] of uavs.entries()) {
      const col = OKABE_ITO[i % 8];
      const [px, py] = this.toScreen(u.x, u.y);
      const state = u.flight ? u.flight.state : 'flying';
      if (!u.active) {
        x.strokeStyle = '#555'; x.lineWidth = 3;
        x.beginPath(); x.moveTo(px - 7, py - 7); x.lineTo(px + 7, py + 7); x.moveTo(px + 7, py - 7); x.lineTo(px - 7, py + 7); x.stroke();
        x.fillStyle = '#333'; x.font = '11px system-ui'; x.fillText(`${u.id} lost`, px, py - 14);
      } else if (state === 'landed') {
        x.strokeStyle = col; x.lineWidth = 2; x.strokeRect(px - 6, py - 6, 12, 12);
        x.fillStyle = '#1d232b'; x.font = '600 11px system-ui'; x.fillText(`${u.id} landed`, px, py - 13);
      } else {
        flying.push({ u, c: i % 8, px, py, th: (u.heading * Math.PI) / 180, type: types[u.type] || {}, state });
      }
    }
    const byColour = (draw) => {
      for (let c = 0; c < OKABE_ITO.length; c++) {
        x.beginPath();
        let any = false;
        for (const f of flying) if (f.c === c) any = draw(f) || any;
        if (any) { x.strokeStyle = OKABE_ITO[c]; x.fillStyle = OKABE_ITO[c]; x.stroke(); }
      }
    };
    // Communication ranges, dashed.
    x.globalAlpha = 0.45; x.setLineDash([4, 4]); x.lineWidth = 1;
    byColour(({ px, py, type }) => {
      if (!type.comm_range) return false;
      x.moveTo(px + type.comm_range * S, py);
      x.arc(px, py, type.comm_range * S, 0, 2 * Math.PI);
      return true;
    });
    x.setLineDash([]); x.globalAlpha = 1;
    // Footprints.
    x.lineWidth = 1.5;
    byColour(({ u, th, type }) => {
      const f = type.sensor;
      if (!f) return false;
      const fw = f.forward || 0;
      const cxw = u.x + fw * Math.cos(th); const cyw = u.y + fw * Math.sin(th);
      const hl = f.length / 2; const hw = f.width / 2;
      [[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]].forEach(([a, b], k) => {
        const [qx, qy] = this.toScreen(cxw + a * Math.cos(th) - b * Math.sin(th), cyw + a * Math.sin(th) + b * Math.cos(th));
        if (k) x.lineTo(qx, qy); else x.moveTo(qx, qy);
      });
      x.closePath();
      return true;
    });
    // Headings: an arrow each (screen y grows downwards), filled in its
    // colour and edged in white.
    for (let c = 0; c < OKABE_ITO.length; c++) {
      x.beginPath();
      let any = false;
      for (const f of flying) {
        if (f.c !== c) continue;
        any = true;
        const cs = Math.cos(f.th); const sn = Math.sin(f.th);
        [[10, 0], [-6, 6], [-3, 0], [-6, -6]].forEach(([a, b], k) => {
          const qx = f.px + a * cs + b * sn; const qy = f.py - a * sn + b * cs;
          if (k) x.lineTo(qx, qy); else x.moveTo(qx, qy);
        });
        x.closePath();
      }
      if (any) { x.fillStyle = OKABE_ITO[c]; x.fill(); x.strokeStyle = '#fff'; x.lineWidth = 1.5; x.stroke(); }
    }
    x.fillStyle = '#1d232b'; x.font = '600 11px system-ui';
    for (const { u, px, py, state } of flying) x.fillText(state === 'returning' ? `${u.id} home` : String(u.id), px, py - 13);
  }

  drawScale(x, hgt) {
    this.scaleMetres = scaleBar(x, hgt, this.view.s);
  }
}
