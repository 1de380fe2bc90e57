// A base map from XYZ tiles (`serve --tiles URL_TEMPLATE`), shared by the
// run's map and the mission editor: each tile is placed by its corners as
// an affine image, at the zoom nearest the view's scale.

export class Tiles {
  // `onLoad` runs when a tile arrives (the map redraws).
  constructor(template, onLoad) {
    this.template = template;
    this.onLoad = onLoad;
    this.images = new Map();
  }

  // Draws the tiles over the lon/lat box `[lonMin, latMin, lonMax, latMax]`
  // at `pxPerMetre`; `screenOf(lon, lat)` gives a point's CSS pixels.
  // True when any tile was drawn.
  draw(x, box, pxPerMetre, screenOf) {
    const [lon0, lat0, lon1, lat1] = box;
    const latMid = (lat0 + lat1) / 2;
    const merc = (lat) => (1 - Math.log(Math.tan(Math.PI / 4 + (lat * Math.PI) / 360)) / Math.PI) / 2;
    let z = Math.round(Math.log2(156543.03392 * Math.cos((latMid * Math.PI) / 180) * pxPerMetre));
    z = Math.min(19, Math.max(0, z));
    let range;
    for (;; z--) {
      const n = 2 ** z;
      range = [Math.floor(((lon0 + 180) / 360) * n), Math.floor(((lon1 + 180) / 360) * n),
        Math.floor(merc(lat1) * n), Math.floor(merc(lat0) * n)];
      if (z === 0 || (range[1] - range[0] + 1) * (range[3] - range[2] + 1) <= 64) break;
    }
    const n = 2 ** z;
    const lonOf = (tx) => (tx / n) * 360 - 180;
    const latOf = (ty) => (Math.atan(Math.sinh(Math.PI * (1 - (2 * ty) / n))) * 180) / Math.PI;
    const dpr = window.devicePixelRatio || 1;
    let drawn = false;
    for (let tx = Math.max(0, range[0]); tx <= Math.min(n - 1, range[1]); tx++) {
      for (let ty = Math.max(0, range[2]); ty <= Math.min(n - 1, range[3]); ty++) {
        const url = this.template.replace('{z}', z).replace('{x}', tx).replace('{y}', ty);
        let img = this.images.get(url);
        if (!img) {
          img = new Image();
          // CORS (OpenStreetMap's and most tile servers allow it): the
          // canvas stays readable (no cross-origin taint).
          img.crossOrigin = 'anonymous';
          img.onload = () => this.onLoad();
          img.src = url;
          this.images.set(url, img);
        }
        if (!img.complete || !img.naturalWidth) continue;
        const [nw, ne, sw] = [[lonOf(tx), latOf(ty)], [lonOf(tx + 1), latOf(ty)], [lonOf(tx), latOf(ty + 1)]]
          .map(([lo, la]) => screenOf(lo, la));
        const k = img.naturalWidth;
        x.setTransform(dpr * (ne[0] - nw[0]) / k, dpr * (ne[1] - nw[1]) / k, dpr * (sw[0] - nw[0]) / k,
          dpr * (sw[1] - nw[1]) / k, dpr * nw[0], dpr * nw[1]);
        x.drawImage(img, 0, 0);
        x.setTransform(dpr, 0, 0, dpr, 0, 0);
        drawn = true;
      }
    }
    return drawn;
  }
}
