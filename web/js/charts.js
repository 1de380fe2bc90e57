// Line charts on a canvas: a time axis from 0 to `tmax` seconds, values
// from 0 to `ymax`; each series a line, with an optional band
// (points [t, v, lo, hi]).

export function drawChart(canvas, { title, tmax, ymax, series, ylabel }) {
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
