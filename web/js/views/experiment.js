// An experiment (/experiments/{id}): progress while it runs, then each
// variant's mean curves with 95 % bands, the summary and paired tables,
// and the server's SVG plots.
import { api, errorText, token } from '../api.js';
import { drawChart } from '../charts.js';
import { OKABE_ITO } from '../colors.js';
import { h, main, navigate } from '../dom.js';
import { deleteButton } from './delete.js';

export class ExperimentView {
  constructor(id) {
    this.id = id;
    this.title = h('h1', {}, `Experiment #${id}`);
    this.status = h('p', { role: 'status', id: 'exp-status' }, 'Loading…');
    this.charts = h('div', { class: 'charts grid2' });
    this.table = h('div', {});
    this.plots = h('div', {});
    this.deleteMsg = h('div', { class: 'msg', role: 'status', id: 'delete-msg' });
    const remove = deleteButton({
      what: `experiment #${id}`, path: `/api/experiments/${id}`, msg: this.deleteMsg, id: 'delete-experiment',
      onDeleted: () => navigate('/'),
    });
    main.append(this.title, h('div', { class: 'row' }, remove, this.deleteMsg), this.status, this.charts, this.table, this.plots);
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
