// Colours: the Okabe-Ito palette for series and vehicles, viridis for the
// probability map and a grey-blue ramp for uncertainty, as lookup tables
// from a quantised byte (0-255) to [r, g, b]. Pure: no DOM.

export const OKABE_ITO = ['#0072B2', '#E69F00', '#009E73', '#CC79A7', '#56B4E9', '#D55E00', '#F0E442', '#000000'];

export function viridis(t) {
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
export const LUT_P = Array.from({ length: 256 }, (_, i) => viridis(Math.sqrt(i / 255)));
export const LUT_U = Array.from({ length: 256 }, (_, i) => {
  const t = i / 255;
  return [Math.round(245 - 200 * t), Math.round(247 - 180 * t), Math.round(250 - 130 * t)];
});
