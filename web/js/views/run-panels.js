// A run's panels beside and below the map: the curves (uncertainty,
// residual probability and POS, targets found), the UAV table, the events
// and an external session's state.
import { drawChart } from '../charts.js';
import { OKABE_ITO } from '../colors.js';
import { h } from '../dom.js';

export function describe(e) {
  switch (e.kind) {
    case 'target_found': return `UAV ${e.uav} confirmed target ${e.target} at (${e.x.toFixed(0)}, ${e.y.toFixed(0)})`;
    case 'uav_lost': return `UAV ${e.uav} lost (${e.reason})`;
    case 'constraint_violation': return `UAV ${e.uav}: ${e.what}`;
    case 'near_miss': return `near miss between UAVs ${e.a} and ${e.b} (${e.distance.toFixed(1)} m)`;
    case 'false_confirmation': return `false confirmation at (${e.x.toFixed(0)}, ${e.y.toFixed(0)})`;
    case 'no_feasible_plan': return `UAV ${e.uav}: no feasible plan`;
    case 'command': return `operator: ${e.command.kind.replace(/_/g, ' ')}`;
    case 'return_started': return `UAV ${e.uav} turns home with ${e.endurance.toFixed(0)} s left (needs about ${e.needed.toFixed(0)} s)`;
    case 'landed': return `UAV ${e.uav} landed with ${e.endurance.toFixed(0)} s left`;
    case 'relaunched': return `UAV ${e.uav} took off on a fresh battery`;
    default: return e.kind;
  }
}

// A vehicle's battery: its state and the seconds of flight left ('—'
// for a vehicle that flies as long as the mission lasts).
export function battery(u) {
  if (!u.flight) return '—';
  const f = u.flight;
  return f.state === 'flying' ? `${f.endurance.toFixed(0)} s` : `${f.state}, ${f.endurance.toFixed(0)} s`;
}

// What an external-world session's row says (null for a simulated world).
export function sessionText(r) {
  if (r.session) {
    const c = r.session.telemetry;
    const refused = ['late', 'ahead', 'duplicate', 'out_of_order', 'outside_area', 'unknown_uav', 'lost_uav', 'invalid']
      .filter((k) => c[k] > 0).map((k) => `${c[k]} ${k.replace(/_/g, ' ')}`);
    const vehicles = r.session.vehicles.map((v) => `${v.uav} ${v.status}`).join(', ');
    return `External world: reports for step ${r.session.pending_step}; ${c.accepted} accepted${refused.length ? `, refused: ${refused.join(', ')}` : ''}. Vehicles: ${vehicles}.`;
  }
  if (r.world === 'external') return 'External world: no truth; the vehicles reported what the map shows.';
  return null;
}

// Fleets larger than this show a band (lowest to highest UAV, with the
// median) on the curves instead of a line per UAV.
export const BAND_FLEET = 12;

export class RunPanels {
  constructor() {
    this.chartU = h('canvas', { id: 'chart-u', role: 'img', 'aria-label': 'Uncertainty over time' });
    this.chartR = h('canvas', { id: 'chart-r', role: 'img', 'aria-label': 'Residual probability over time' });
    this.chartT = h('canvas', { id: 'chart-t', role: 'img', 'aria-label': 'Targets found over time' });
    this.uavBody = h('tbody');
    this.uavCard = h('section', { class: 'card' }, h('h2', {}, 'UAVs'),
      h('table', { id: 'uavs' }, h('thead', {}, h('tr', {}, ...['UAV', 'Type', 'Battery', 'j', 'm', 'kw', 'Msgs out/in', 'kB out/in', 'Decide ms'].map((t) => h('th', {}, t)))), this.uavBody));
    this.eventsBox = h('div', { class: 'events', 'aria-label': 'Events' });
    this.eventsCard = h('section', { class: 'card' }, h('h2', {}, 'Events'), this.eventsBox);
    // External-world sessions: what the vehicles reported, and their state.
    this.sessionBox = h('div', { class: 'msg', id: 'session', role: 'status', hidden: true });
  }

  showSession(row) {
    const text = sessionText(row);
    if (text === null) return;
    this.sessionBox.textContent = text;
    this.sessionBox.hidden = false;
  }

  // The curves up to `step` (at most about 800 points a series) of a run of
  // `duration` seconds with `targets` true targets.
  renderCharts(records, step, duration, targets) {
    const recs = [];
    const cap = Math.max(1, Math.floor(step / 800));
    for (let s = 0; s <= step; s += cap) if (records[s]) recs.push(records[s]);
    if (records[step] && recs[recs.length - 1] !== records[step]) recs.push(records[step]);
    // The time axis grows with the run (to its whole duration once it is past a quarter).
    const now = (records[step] || {}).t || 0;
    const tmax = Math.min(duration || 1, Math.max(60, now * 1.25, (duration || 1) * (now > (duration || 1) / 4 ? 1 : 0)));
    const perUav = (key) => {
      if (!recs[0]) return [];
      if (recs[0].uavs.length <= BAND_FLEET) {
        return recs[0].uavs.map((u0, i) => ({
          color: OKABE_ITO[i % 8], width: 1, points: recs.filter((r) => r.uavs[i] && r.uavs[i].active).map((r) => [r.t, r.uavs[i][key]]),
        }));
      }
      // A large fleet: the band from the lowest to the highest UAV, and
      // its median, instead of a line each.
      const points = [];
      for (const r of recs) {
        // Once per record and series: a record does not change.
        const bands = r.bands || (r.bands = {});
        if (!bands[key]) {
          const v = r.uavs.filter((u) => u.active).map((u) => u[key]).sort((a, b) => a - b);
          bands[key] = v.length ? [r.t, v[v.length >> 1], v[0], v[v.length - 1]] : [];
        }
        if (bands[key].length) points.push(bands[key]);
      }
      return [{ color: '#0072B2', width: 1, band: 'rgba(0,114,178,.18)', points }];
    };
    drawChart(this.chartU, {
      title: `Uncertainty (global: black; per UAV: ${(recs[0] && recs[0].uavs.length > BAND_FLEET) ? 'band and median' : 'colours'})`, tmax, ymax: 1,
      series: [...perUav('uncertainty'), { color: '#000', width: 2.2, points: recs.map((r) => [r.t, r.uncertainty]) }],
    });
    drawChart(this.chartR, {
      title: 'Residual probability (global: black) and POS (thick grey)', tmax, ymax: 1,
      series: [...perUav('residual_probability'), { color: '#000', width: 2.2, points: recs.map((r) => [r.t, r.residual_probability]) },
        { color: '#888', width: 3.5, points: recs.map((r) => [r.t, r.pos || 0]) }],
    });
    const total = targets || 1;
    drawChart(this.chartT, {
      title: 'Targets found', tmax, ymax: total, ylabel: `of ${targets}`,
      series: [{ color: '#009E73', width: 2, points: recs.map((r) => [r.t, r.targets_found]) }],
    });
  }

  // The UAV table at `rec`: its rows are built once per fleet and their
  // cells rewritten only where the text changed (a hundred rows rebuilt
  // every animation frame would stall the page).
  updateUavs(rec) {
    if (!rec) return;
    if (!this.rows || this.rows.length !== rec.uavs.length) {
      this.rows = rec.uavs.map((u, i) => {
        const swatch = h('span', { class: 'swatch', style: `background:${OKABE_ITO[i % 8]}` });
        const cells = ['', '', 'battery', '', '', '', '', '', ''].map((c) => h('td', c ? { class: c } : {}));
        return { tr: h('tr', { 'data-uav': u.id }, ...cells), cells, swatch, text: [] };
      });
      this.uavBody.replaceChildren(...this.rows.map((r) => r.tr));
    }
    rec.uavs.forEach((u, i) => {
      const row = this.rows[i];
      const text = [`${u.id}${u.active ? '' : ' (lost)'}`, u.type, battery(u), String(u.j), String(u.m),
        u.kw.map((k) => k.toFixed(2)).join(' / '), `${u.messages_sent} / ${u.messages_received}`,
        `${(u.bytes_sent / 1000).toFixed(1)} / ${(u.bytes_received / 1000).toFixed(1)}`, u.decision_ms.toFixed(2)];
      if (row.tr.dataset.uav !== String(u.id)) row.tr.dataset.uav = u.id;
      row.tr.className = u.active ? '' : 'lost';
      text.forEach((t, k) => {
        if (row.text[k] === t) return;
        row.text[k] = t;
        if (k === 0) row.cells[0].replaceChildren(row.swatch, t); else row.cells[k].textContent = t;
      });
    });
  }

  // The last 40 events up to `step`, newest first.
  updateEvents(events, step) {
    const shown = events.filter((e) => e.step <= step).slice(-40).reverse();
    this.eventsBox.replaceChildren(...shown.map((e) => h('div', {}, `t = ${e.t.toFixed(0)} s (step ${e.step}): ${describe(e)}`)));
  }
}
