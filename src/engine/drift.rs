//! Drift: targets carried by a current and a random walk, and the maps
//! that predict it (issue "targets that drift").
//!
//! **The truth.** A target at `x` moves each step by `v(x) dt` plus a
//! normal step of variance `2 D dt` on each axis (`D` the diffusion),
//! drawn from the stream (seed, drift, target, step), and is reflected at
//! the area's edges.
//!
//! **The maps.** A map's existence probability is transported by the same
//! velocity and diffusion with a conservative donor-cell (first-order
//! upwind) scheme on the cell faces: each face moves
//! `c+ p_left - c- p_right + k (p_left - p_right)` from left to right, `c`
//! the face's Courant number and `k = D_eff dt / r^2`. Every flux leaves one cell and enters another,
//! so the total is conserved to rounding. The edges are closed or open.
//! Closed edges carry nothing, which reflects mass as the truth is
//! reflected: POS's undetected mass of the true target moves so. The UAVs'
//! maps have open edges: mass leaves with the water, and water from
//! outside brings the background `p_floor` (and `chi = 1`) in. Closed, a
//! current would pile the whole area's background into the downstream
//! corner and the planner would chase it. The step is split into substeps
//! so that no cell sends away more than 90 % of what it holds: every value
//! stays a convex mix of its neighbours'.
//!
//! Upwinding diffuses by itself: a blob carried at speed `u` spreads as by
//! a diffusion `D_num = |u| r (1 - c) / 2` (each substep moves mass a cell
//! with probability `c`). The scheme subtracts it from the explicit
//! diffusion, face by face (`D_eff = max(D - D_num, 0)`), so that a blob's
//! variance grows as `2 D t` whenever `D >= D_num`; below that the map is
//! wider than the truth by `D_num - D` (stated, not hidden).
//!
//! The uncertainty `chi` is not a mass but a property of the water: it is
//! carried as a concentration, each cell's new `chi` the flux-weighted
//! mean of the `chi` its water came from (`T chi / T 1`, the same operator
//! normalised). Unobserved water flowing into a searched cell brings its
//! uncertainty back.

use super::grid::Grid;
use super::rng::{Purpose, normal, stream};

/// A gridded velocity field: nodes `spacing` metres apart from the area's
/// south-west corner, row-major from there, read bilinearly (clamped to
/// the edge nodes outside).
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityField {
    pub spacing: f64,
    pub nx: usize,
    pub ny: usize,
    /// `(east, north)` m/s per node.
    pub velocities: Vec<(f64, f64)>,
}

impl VelocityField {
    /// The field's velocity at `(x, y)`.
    pub fn at(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = (x / self.spacing).clamp(0.0, (self.nx - 1) as f64);
        let fy = (y / self.spacing).clamp(0.0, (self.ny - 1) as f64);
        let (i, j) = (
            (fx.floor() as usize).min(self.nx.saturating_sub(2)),
            (fy.floor() as usize).min(self.ny.saturating_sub(2)),
        );
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let node =
            |a: usize, b: usize| self.velocities[b.min(self.ny - 1) * self.nx + a.min(self.nx - 1)];
        let lerp =
            |a: (f64, f64), b: (f64, f64), t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        let south = lerp(node(i, j), node(i + 1, j), tx);
        let north = lerp(node(i, j + 1), node(i + 1, j + 1), tx);
        lerp(south, north, ty)
    }
}

/// A mission's drift.
#[derive(Clone, Debug, PartialEq)]
pub struct Drift {
    /// Uniform current `(east, north)`, m/s.
    pub current: (f64, f64),
    /// Added to the current where given.
    pub field: Option<VelocityField>,
    /// Random walk on top, m^2/s.
    pub diffusion: f64,
    /// The maps predict the drift (`false`: they stay frozen while the
    /// truth drifts, the baseline that shows what prediction is worth).
    pub believed: bool,
    /// How long before the start the priors (and the truth drawn from
    /// them) describe the target, s: both are drifted by that long before
    /// the first step.
    pub prior_age: f64,
}

impl Drift {
    /// The velocity at `(x, y)`, m/s.
    pub fn velocity(&self, x: f64, y: f64) -> (f64, f64) {
        let (mut u, mut v) = self.current;
        if let Some(f) = &self.field {
            let (a, b) = f.at(x, y);
            u += a;
            v += b;
        }
        (u, v)
    }

    /// Where the water at `(x, y)` is `seconds` later, traced through the
    /// velocity in steps of at most `dt` (no diffusion, no edges).
    pub fn carry(&self, (mut x, mut y): (f64, f64), seconds: f64, dt: f64) -> (f64, f64) {
        if self.field.is_none() {
            return (x + self.current.0 * seconds, y + self.current.1 * seconds);
        }
        let steps = (seconds / dt).ceil().max(1.0);
        let h = seconds / steps;
        for _ in 0..steps as u64 {
            let (u, v) = self.velocity(x, y);
            x += u * h;
            y += v * h;
        }
        (x, y)
    }

    /// Target `k`'s position one step of `dt` after `(x, y)`, drawing from
    /// the stream (seed, drift, `k`, `step`); reflected into `[0, w] x [0,
    /// h]`. A move that would end where nothing is searched (`searched(x,
    /// y)` false: outside an outline, in a hole) is not made; the target
    /// waits for the next step's draw (the same draws are taken either
    /// way).
    #[allow(clippy::too_many_arguments)]
    pub fn move_target(
        &self,
        (x, y): (f64, f64),
        dt: f64,
        (w, h): (f64, f64),
        seed: u64,
        k: usize,
        step: u64,
        searched: &dyn Fn(f64, f64) -> bool,
    ) -> (f64, f64) {
        let (u, v) = self.velocity(x, y);
        let (mut nx, mut ny) = (x + u * dt, y + v * dt);
        if self.diffusion > 0.0 {
            let mut rng = stream(seed, Purpose::Drift, k as u64, step);
            let s = (2.0 * self.diffusion * dt).sqrt();
            nx += s * normal(&mut rng);
            ny += s * normal(&mut rng);
        }
        let to = (reflect(nx, w), reflect(ny, h));
        if searched(to.0, to.1) { to } else { (x, y) }
    }
}

/// `x` folded into `[0, len)` by reflection at both ends.
fn reflect(x: f64, len: f64) -> f64 {
    let period = 2.0 * len;
    let m = x.rem_euclid(period);
    let r = if m > len { period - m } else { m };
    r.min(len - 1e-9 * len.max(1.0)).max(0.0)
}

/// Faces' shares per substep, as two arrays: a face moves `a p_left -
/// b p_right` from its left (south) cell to its right (north) one, with
/// `a = c+ + k` and `b = c- + k` (`c+`, `c-` the Courant number of the flow
/// forward and backward, `k` the diffusion's share).
#[derive(Clone, Debug, Default, PartialEq)]
struct Faces {
    a: Vec<f64>,
    b: Vec<f64>,
}

/// The transport of one step of `dt` on a grid, precomputed (the field
/// does not change in time).
#[derive(Clone, Debug)]
pub struct Transport {
    nx: usize,
    ny: usize,
    substeps: u32,
    /// Edges: closed (`None`, mass reflects) or open to water outside at
    /// this value (mass leaves with the flow, and the outside's comes in).
    outside: Option<f64>,
    /// Edge faces of an open transport: west and east by row, south and
    /// north by column (each as a face from the outside or towards it).
    edges: [Faces; 4],
    /// Face between cells `(cx - 1, cy)` and `(cx, cy)` for `cx` in
    /// `1..nx`, row-major (`cy * (nx - 1) + cx - 1`).
    east: Faces,
    /// Face between cells `(cx, cy - 1)` and `(cx, cy)` for `cy` in `1..ny`
    /// (`(cy - 1) * nx + cx`).
    north: Faces,
    /// `1 / (T 1)` per cell: the normaliser of concentrations.
    norm: Vec<f64>,
}

/// Largest share of its content a cell may send away in one substep.
const MAX_OUTFLOW: f64 = 0.9;

impl Transport {
    /// The transport of `drift` over `dt` seconds on `grid`, with edges
    /// closed (`outside: None`) or open to water at that value.
    pub fn new(grid: &Grid, drift: &Drift, dt: f64, outside: Option<f64>) -> Transport {
        let (nx, ny, r) = (grid.nx as usize, grid.ny as usize, grid.cell);
        let d = drift.diffusion;
        let mut east_u = Vec::with_capacity(ny * nx.saturating_sub(1));
        for cy in 0..ny {
            for cx in 1..nx {
                east_u.push(drift.velocity(cx as f64 * r, (cy as f64 + 0.5) * r).0);
            }
        }
        let mut north_v = Vec::with_capacity(nx * ny.saturating_sub(1));
        for cy in 1..ny {
            for cx in 0..nx {
                north_v.push(drift.velocity((cx as f64 + 0.5) * r, cy as f64 * r).1);
            }
        }
        // Substeps: the most any cell sends away over one whole step (its
        // outflowing faces' Courant numbers and their diffusion), split so
        // that no substep sends more than MAX_OUTFLOW.
        let mut out = vec![0.0f64; nx * ny];
        let k = d * dt / (r * r);
        for cy in 0..ny {
            for cx in 1..nx {
                let c = east_u[cy * (nx - 1) + cx - 1] * dt / r;
                out[cy * nx + cx - 1] += c.max(0.0) + k;
                out[cy * nx + cx] += (-c).max(0.0) + k;
            }
        }
        for cy in 1..ny {
            for cx in 0..nx {
                let c = north_v[(cy - 1) * nx + cx] * dt / r;
                out[(cy - 1) * nx + cx] += c.max(0.0) + k;
                out[cy * nx + cx] += (-c).max(0.0) + k;
            }
        }
        if outside.is_some() {
            // Open edges add a face to every edge cell.
            let umax = east_u
                .iter()
                .chain(&north_v)
                .fold(drift.current.0.hypot(drift.current.1), |m, u| {
                    m.max(u.abs())
                });
            for o in out.iter_mut() {
                *o += umax * dt / r + k;
            }
        }
        let worst = out.iter().fold(0.0f64, |m, &o| m.max(o));
        let substeps = (worst / MAX_OUTFLOW).ceil().max(1.0) as u32;
        let h = dt / substeps as f64;
        let faces = |u: &[f64]| {
            let mut f = Faces::default();
            for &u in u {
                let c = u.abs() * h / r;
                let numerical = u.abs() * r * (1.0 - c) / 2.0;
                let k = (d - numerical).max(0.0) * h / (r * r);
                f.a.push((u * h / r).max(0.0) + k);
                f.b.push((-u * h / r).max(0.0) + k);
            }
            f
        };
        let edges = if outside.is_some() {
            let (w, hgt) = (nx as f64 * r, ny as f64 * r);
            let rows = |x: f64| {
                (0..ny)
                    .map(|cy| drift.velocity(x, (cy as f64 + 0.5) * r).0)
                    .collect::<Vec<_>>()
            };
            let cols = |y: f64| {
                (0..nx)
                    .map(|cx| drift.velocity((cx as f64 + 0.5) * r, y).1)
                    .collect::<Vec<_>>()
            };
            [
                faces(&rows(0.0)),
                faces(&rows(w)),
                faces(&cols(0.0)),
                faces(&cols(hgt)),
            ]
        } else {
            Default::default()
        };
        let mut t = Transport {
            nx,
            ny,
            substeps,
            outside,
            edges,
            east: faces(&east_u),
            north: faces(&north_v),
            norm: Vec::new(),
        };
        let mut ones = vec![1.0; nx * ny];
        let mut scratch = Vec::new();
        t.substep(&mut ones, &mut scratch, 1.0);
        t.norm = ones.iter().map(|w| 1.0 / w).collect();
        t
    }

    /// The transport on an area of any shape: faces between a searched
    /// cell and one that is not (outside the outline, in a hole) are
    /// closed, as are open edges of cells that are not searched, so mass
    /// stays on the searched cells (it reflects off the outline's edges
    /// and holes as off a closed rectangle's) and none reaches the others.
    /// Faces between searched cells are untouched: an outline equal to the
    /// rectangle transports exactly as the rectangle does.
    pub fn with_mask(mut self, searched: impl Fn(usize) -> bool) -> Transport {
        let (nx, ny) = (self.nx, self.ny);
        let close = |f: &mut Faces, k: usize| {
            f.a[k] = 0.0;
            f.b[k] = 0.0;
        };
        for cy in 0..ny {
            for cx in 1..nx {
                if !(searched(cy * nx + cx - 1) && searched(cy * nx + cx)) {
                    close(&mut self.east, cy * (nx - 1) + cx - 1);
                }
            }
        }
        for cy in 1..ny {
            for cx in 0..nx {
                if !(searched((cy - 1) * nx + cx) && searched(cy * nx + cx)) {
                    close(&mut self.north, (cy - 1) * nx + cx);
                }
            }
        }
        if self.outside.is_some() {
            let [west, east, south, north] = &mut self.edges;
            for cy in 0..ny {
                if !searched(cy * nx) {
                    close(west, cy);
                }
                if !searched(cy * nx + nx - 1) {
                    close(east, cy);
                }
            }
            for cx in 0..nx {
                if !searched(cx) {
                    close(south, cx);
                }
                if !searched((ny - 1) * nx + cx) {
                    close(north, cx);
                }
            }
        }
        let mut ones = vec![1.0; nx * ny];
        let mut scratch = Vec::new();
        self.substep(&mut ones, &mut scratch, 1.0);
        self.norm = ones.iter().map(|w| 1.0 / w).collect();
        self
    }

    /// Substeps per step.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// One substep of the mass operator: `p` becomes its image (`next`
    /// holds the old values after).
    fn substep(&self, p: &mut Vec<f64>, next: &mut Vec<f64>, outside: f64) {
        let nx = self.nx;
        next.resize(p.len(), 0.0);
        let mut flux = vec![0.0; nx.saturating_sub(1)];
        // East faces, row by row: each cell gains its west face's flux and
        // loses its east face's.
        for cy in 0..self.ny {
            let row = &p[cy * nx..(cy + 1) * nx];
            let out = &mut next[cy * nx..(cy + 1) * nx];
            let fa = &self.east.a[cy * (nx - 1)..(cy + 1) * (nx - 1)];
            let fb = &self.east.b[cy * (nx - 1)..(cy + 1) * (nx - 1)];
            for i in 0..nx - 1 {
                flux[i] = fa[i] * row[i] - fb[i] * row[i + 1];
            }
            out.copy_from_slice(row);
            for i in 0..nx - 1 {
                out[i] -= flux[i];
                out[i + 1] += flux[i];
            }
        }
        // North faces, a pair of rows at a time.
        for cy in 1..self.ny {
            let (south, north) = (&p[(cy - 1) * nx..cy * nx], &p[cy * nx..(cy + 1) * nx]);
            let fa = &self.north.a[(cy - 1) * nx..cy * nx];
            let fb = &self.north.b[(cy - 1) * nx..cy * nx];
            let (lower, upper) = next.split_at_mut(cy * nx);
            let (out_s, out_n) = (&mut lower[(cy - 1) * nx..], &mut upper[..nx]);
            for i in 0..nx {
                let f = fa[i] * south[i] - fb[i] * north[i];
                out_s[i] -= f;
                out_n[i] += f;
            }
        }
        if self.outside.is_some() {
            // A face from outside into the cell (west, south), or from the
            // cell out (east, north): the flux convention of the inner faces.
            let [west, east, south, north] = &self.edges;
            let ny = self.ny;
            for cy in 0..ny {
                let (a, b) = (cy * nx, cy * nx + nx - 1);
                next[a] += west.a[cy] * outside - west.b[cy] * p[a];
                next[b] -= east.a[cy] * p[b] - east.b[cy] * outside;
            }
            for cx in 0..nx {
                let (a, b) = (cx, (ny - 1) * nx + cx);
                next[a] += south.a[cx] * outside - south.b[cx] * p[a];
                next[b] -= north.a[cx] * p[b] - north.b[cx] * outside;
            }
        }
        std::mem::swap(p, next);
    }

    /// Carries a mass (a probability map) one step: the total is kept, but
    /// for what open edges let out and in.
    pub fn mass(&self, p: &mut Vec<f64>, scratch: &mut Vec<f64>) {
        for _ in 0..self.substeps {
            self.substep(p, scratch, self.outside.unwrap_or(0.0));
        }
    }

    /// Carries a concentration (the uncertainty) one step: each cell's new
    /// value is the flux-weighted mean of where its water came from (water
    /// from beyond open edges has never been looked at: 1).
    pub fn concentration(&self, c: &mut Vec<f64>, scratch: &mut Vec<f64>) {
        for _ in 0..self.substeps {
            self.substep(c, scratch, 1.0);
            for (v, n) in c.iter_mut().zip(&self.norm) {
                *v *= n;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drift(current: (f64, f64), diffusion: f64) -> Drift {
        Drift {
            current,
            field: None,
            diffusion,
            believed: true,
            prior_age: 0.0,
        }
    }

    /// A blob of mass 1 centred at `(x, y)` with standard deviation `s`.
    fn blob(g: &Grid, (x, y): (f64, f64), s: f64) -> Vec<f64> {
        let mut p: Vec<f64> = (0..g.len())
            .map(|i| {
                let (cx, cy) = g.centre_of_index(i);
                (-((cx - x).powi(2) + (cy - y).powi(2)) / (2.0 * s * s)).exp()
            })
            .collect();
        let total: f64 = p.iter().sum();
        p.iter_mut().for_each(|v| *v /= total);
        p
    }

    fn moments(g: &Grid, p: &[f64]) -> (f64, f64, f64, f64) {
        let m: f64 = p.iter().sum();
        let (mut x, mut y) = (0.0, 0.0);
        for (i, v) in p.iter().enumerate() {
            let c = g.centre_of_index(i);
            x += v * c.0;
            y += v * c.1;
        }
        let (x, y) = (x / m, y / m);
        let (mut vx, mut vy) = (0.0, 0.0);
        for (i, v) in p.iter().enumerate() {
            let c = g.centre_of_index(i);
            vx += v * (c.0 - x).powi(2);
            vy += v * (c.1 - y).powi(2);
        }
        (x, y, vx / m, vy / m)
    }

    /// A hole (a square island) and an outline: the mass stays on the
    /// searched cells to 1e-12, none reaches the island or the outside,
    /// and the uncertainty there is left as it was; with every cell
    /// searched the mask changes nothing, bit for bit.
    #[test]
    fn a_masked_transport_keeps_mass_on_the_searched_cells() {
        let g = Grid::new(600.0, 300.0, 10.0);
        let searched = |i: usize| {
            let (x, y) = g.centre_of_index(i);
            x < 550.0 && !((250.0..350.0).contains(&x) && (100.0..200.0).contains(&y))
        };
        let d = drift((0.8, 0.3), 6.0);
        let t = Transport::new(&g, &d, 2.0, None).with_mask(searched);
        let mut p = blob(&g, (150.0, 150.0), 40.0);
        p.iter_mut().enumerate().for_each(|(i, v)| {
            if !searched(i) {
                *v = 0.0
            }
        });
        let total: f64 = p.iter().sum();
        let mut c: Vec<f64> = (0..g.len())
            .map(|i| if searched(i) { 0.3 } else { 0.0 })
            .collect();
        let mut scratch = Vec::new();
        for _ in 0..200 {
            t.mass(&mut p, &mut scratch);
            t.concentration(&mut c, &mut scratch);
        }
        assert!((p.iter().sum::<f64>() - total).abs() < 1e-12);
        for i in 0..g.len() {
            if !searched(i) {
                assert_eq!((p[i], c[i]), (0.0, 0.0), "cell {i}");
            }
        }
        // The flow carried mass east, against the island and the edge.
        assert!(p.iter().all(|&v| v >= -1e-15));
        let open = Transport::new(&g, &d, 2.0, Some(0.01));
        let all = open.clone().with_mask(|_| true);
        let (mut a, mut b) = (blob(&g, (300.0, 50.0), 30.0), blob(&g, (300.0, 50.0), 30.0));
        for _ in 0..20 {
            open.mass(&mut a, &mut scratch);
            all.mass(&mut b, &mut scratch);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn advection_and_diffusion_conserve_mass() {
        let g = Grid::new(800.0, 400.0, 10.0);
        let field = VelocityField {
            spacing: 200.0,
            nx: 5,
            ny: 3,
            // Converging and shearing: not divergence-free.
            velocities: (0..15)
                .map(|i| (((i % 5) as f64 - 2.0) * -0.4, ((i / 5) as f64 - 1.0) * 0.3))
                .collect(),
        };
        let d = Drift {
            field: Some(field),
            ..drift((0.3, -0.2), 4.0)
        };
        let t = Transport::new(&g, &d, 2.0, None);
        let mut p = blob(&g, (300.0, 150.0), 60.0);
        let mut scratch = Vec::new();
        for _ in 0..500 {
            t.mass(&mut p, &mut scratch);
        }
        let total: f64 = p.iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        assert!(p.iter().all(|&v| v >= 0.0));
    }

    #[test]
    fn a_uniform_current_moves_a_blob_by_v_t() {
        let g = Grid::new(2000.0, 1000.0, 10.0);
        let d = drift((0.5, 0.2), 0.0);
        let t = Transport::new(&g, &d, 2.0, None);
        let mut p = blob(&g, (500.0, 400.0), 50.0);
        let mut scratch = Vec::new();
        for _ in 0..600 {
            t.mass(&mut p, &mut scratch); // 1200 s
        }
        let (x, y, _, _) = moments(&g, &p);
        assert!((x - 1100.0).abs() < 5.0, "{x}");
        assert!((y - 640.0).abs() < 5.0, "{y}");
    }

    #[test]
    fn the_map_spreads_as_2_d_t_once_upwinding_is_compensated() {
        // D = 10 m^2/s against the scheme's own |u| r (1 - c) / 2 = 2.4.
        let g = Grid::new(3000.0, 1500.0, 10.0);
        let d = drift((0.5, 0.0), 10.0);
        let t = Transport::new(&g, &d, 2.0, None);
        let s0 = 40.0;
        let mut p = blob(&g, (800.0, 750.0), s0);
        let (_, _, vx0, vy0) = moments(&g, &p);
        let mut scratch = Vec::new();
        for _ in 0..500 {
            t.mass(&mut p, &mut scratch); // 1000 s
        }
        let (_, _, vx, vy) = moments(&g, &p);
        let expected = 2.0 * 10.0 * 1000.0;
        assert!(((vx - vx0) / expected - 1.0).abs() < 0.02, "{vx} {vx0}");
        assert!(((vy - vy0) / expected - 1.0).abs() < 0.02, "{vy} {vy0}");
    }

    #[test]
    fn concentrations_stay_within_their_range_and_unseen_water_flows_back() {
        let g = Grid::new(200.0, 100.0, 10.0);
        let d = drift((1.0, 0.0), 1.0);
        let t = Transport::new(&g, &d, 1.0, None);
        // A searched strip (chi 0.25) west of unsearched water (chi 1).
        let mut chi: Vec<f64> = (0..g.len())
            .map(|i| {
                if g.cell_at(i).0 >= 5 && g.cell_at(i).0 < 10 {
                    0.25
                } else {
                    1.0
                }
            })
            .collect();
        let mut scratch = Vec::new();
        for _ in 0..30 {
            t.concentration(&mut chi, &mut scratch);
        }
        assert!(
            chi.iter()
                .all(|&c| (0.25 - 1e-12..=1.0 + 1e-12).contains(&c))
        );
        // The strip moved 3 cells east; unsearched water took its place.
        assert!(chi[g.index(5, 5)] > 0.9, "{}", chi[g.index(5, 5)]);
        assert!(chi[g.index(11, 5)] < 0.5, "{}", chi[g.index(11, 5)]);
    }

    #[test]
    fn the_truths_random_walk_has_variance_2_d_t_and_stays_inside() {
        let d = drift((0.0, 0.0), 5.0);
        let (w, h) = (1e6, 1e6);
        let n = 4000;
        let steps = 50;
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for k in 0..n {
            let mut p = (5e5, 5e5);
            for s in 0..steps {
                p = d.move_target(p, 2.0, (w, h), 11, k, s, &|_, _| true);
            }
            sum += p.0 - 5e5;
            sum2 += (p.0 - 5e5).powi(2);
        }
        let var = sum2 / n as f64 - (sum / n as f64).powi(2);
        let expected = 2.0 * 5.0 * 2.0 * steps as f64;
        assert!((var / expected - 1.0).abs() < 0.08, "{var} vs {expected}");
        // Reflection keeps a target inside a small area.
        let mut p = (5.0, 5.0);
        for s in 0..500 {
            p = d.move_target(p, 2.0, (40.0, 30.0), 3, 0, s, &|_, _| true);
            assert!(
                (0.0..40.0).contains(&p.0) && (0.0..30.0).contains(&p.1),
                "{p:?}"
            );
        }
    }

    #[test]
    fn open_edges_let_the_background_flow_through() {
        let g = Grid::new(200.0, 100.0, 10.0);
        let d = drift((1.5, -0.7), 3.0);
        let t = Transport::new(&g, &d, 1.0, Some(0.01));
        // A uniform background stays uniform: what leaves, comes in.
        let mut p = vec![0.01; g.len()];
        let mut c = vec![1.0; g.len()];
        let mut scratch = Vec::new();
        for _ in 0..100 {
            t.mass(&mut p, &mut scratch);
            t.concentration(&mut c, &mut scratch);
        }
        assert!(p.iter().all(|v| (v - 0.01).abs() < 1e-15), "{:?}", &p[..5]);
        assert!(c.iter().all(|v| (v - 1.0).abs() < 1e-12));
        // An empty area fills from upstream (the west and north edges).
        let mut e = vec![0.0; g.len()];
        for _ in 0..10 {
            t.mass(&mut e, &mut scratch);
        }
        assert!(e[g.index(0, 5)] > 0.005 && e[g.index(10, 9)] > 0.003);
        assert!(e[g.index(19, 0)] < 1e-4, "{}", e[g.index(19, 0)]);
    }

    #[test]
    fn reflection_folds_both_ends() {
        assert_eq!(reflect(-3.0, 10.0), 3.0);
        assert_eq!(reflect(12.0, 10.0), 8.0);
        assert_eq!(reflect(23.0, 10.0), 3.0);
        assert_eq!(reflect(4.0, 10.0), 4.0);
    }

    #[test]
    fn the_field_is_bilinear_and_clamped() {
        let f = VelocityField {
            spacing: 100.0,
            nx: 2,
            ny: 2,
            velocities: vec![(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (1.0, 2.0)],
        };
        assert_eq!(f.at(50.0, 50.0), (0.5, 1.0));
        assert_eq!(f.at(-10.0, 500.0), (0.0, 2.0));
        let d = Drift {
            field: Some(f),
            ..drift((0.1, 0.0), 0.0)
        };
        assert_eq!(d.velocity(100.0, 0.0), (1.1, 0.0));
        // Traced through the field (Euler steps of 1 s): north at 2y/100
        // m/s, east at 0.1 + x/100, both growing as it goes.
        let (x, y) = d.carry((0.0, 50.0), 10.0, 1.0);
        let (mut ex, mut ey) = (0.0f64, 50.0f64);
        for _ in 0..10 {
            (ex, ey) = (ex + 0.1 + ex / 100.0, ey + 2.0 * ey / 100.0);
        }
        assert!(
            (x - ex).abs() < 1e-9 && (y - ey).abs() < 1e-9,
            "{x} {y} {ex} {ey}"
        );
    }
}
