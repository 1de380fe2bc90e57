// The run's map on a canvas: the global map as a heat image at grid
// resolution (repainted only where cells change, scaled when drawn), with
// vector layers over it — denied areas, targets, tracks, an external
// session's plans, links and the UAVs — and pan and zoom.
import { OKABE_ITO } from './colors.js';
import { h } from './dom.js';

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
  }

  // Repaints the cells `indices` of the heat image from the bytes `src`
  // through the lookup table `lut`.
  paint(indices, src, lut) {
    const { nx, ny } = this.grid;
    const d = this.img.data;
    for (const k of indices) {
      const cx = k % nx; const cy = (k - cx) / nx;
      const o = ((ny - 1 - cy) * nx + cx) * 4;
      const c = lut[src[k]];
      d[o] = c[0]; d[o + 1] = c[1]; d[o + 2] = c[2]; d[o + 3] = 255;
    }
    this.offCtx.putImageData(this.img, 0, 0);
  }

  paintAll(src, lut) {
    const all = new Array(src.length);
    for (let i = 0; i < all.length; i++) all[i] = i;
    this.paint(all, src, lut);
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
    this.drawTargets(x, scene.targets, scene.found);
    const rec = scene.records[scene.step];
    if (!rec) return;
    this.drawTracks(x, rec, scene.records, scene.step);
    if (scene.plan && scene.plan.step === scene.step) this.drawPlans(x, rec, scene.plan);
    this.drawLinks(x, rec, scene.links);
    for (const [i, u] of rec.uavs.entries()) this.drawUav(x, u, OKABE_ITO[i % 8], scene.types[u.type] || {});
    x.textAlign = 'start'; x.textBaseline = 'alphabetic';
    this.drawScale(x, hgt);
  }

  drawHeat(x, w, hgt) {
    const g = this.grid;
    x.fillStyle = '#eef1f4';
    x.fillRect(0, 0, w, hgt);
    const [ax, ay] = this.toScreen(0, g.height);
    x.imageSmoothingEnabled = false;
    x.drawImage(this.off, ax, ay, g.nx * g.cell * this.view.s, g.ny * g.cell * this.view.s);
    x.strokeStyle = '#1d232b'; x.lineWidth = 1;
    x.strokeRect(ax, ay, g.width * this.view.s, g.height * this.view.s);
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

  // Each UAV's track up to `step` (at most about 600 points).
  drawTracks(x, rec, records, step) {
    for (const [i, u] of rec.uavs.entries()) {
      x.strokeStyle = OKABE_ITO[i % 8]; x.lineWidth = 1.5; x.globalAlpha = 0.8;
      x.beginPath();
      let started = false;
      for (let s = 0; s <= step; s += Math.max(1, Math.floor(step / 600))) {
        const r = records[s];
        const v = r && r.uavs[i];
        if (!v || !v.active) continue;
        const [px, py] = this.toScreen(v.x, v.y);
        if (started) x.lineTo(px, py); else { x.moveTo(px, py); started = true; }
      }
      if (u.active) { const [px, py] = this.toScreen(u.x, u.y); x.lineTo(px, py); }
      x.stroke(); x.globalAlpha = 1;
    }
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

  // A UAV with its communication range, footprint and heading, or
  // crossed out when lost.
  drawUav(x, u, col, type) {
    const S = this.view.s;
    const [px, py] = this.toScreen(u.x, u.y);
    if (!u.active) {
      x.strokeStyle = '#555'; x.lineWidth = 3;
      x.beginPath(); x.moveTo(px - 7, py - 7); x.lineTo(px + 7, py + 7); x.moveTo(px + 7, py - 7); x.lineTo(px - 7, py + 7); x.stroke();
      x.fillStyle = '#333'; x.font = '11px system-ui'; x.fillText(`${u.id} lost`, px, py - 14);
      return;
    }
    const th = (u.heading * Math.PI) / 180;
    const state = u.flight ? u.flight.state : 'flying';
    if (state === 'landed') {
      // On the ground: a hollow square, no footprint.
      x.strokeStyle = col; x.lineWidth = 2; x.strokeRect(px - 6, py - 6, 12, 12);
      x.fillStyle = '#1d232b'; x.font = '600 11px system-ui'; x.fillText(`${u.id} landed`, px, py - 13);
      return;
    }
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
    const label = state === 'returning' ? `${u.id} home` : String(u.id);
    x.fillStyle = '#1d232b'; x.font = '600 11px system-ui'; x.fillText(label, px, py - 13);
  }

  drawScale(x, hgt) {
    const bar = 100 * this.view.s;
    x.fillStyle = '#1d232b'; x.fillRect(10, hgt - 14, bar, 3);
    x.font = '11px system-ui'; x.fillText('100 m', 10, hgt - 18);
  }
}
