//! The simulated world: true targets and denied areas (model spec 6).
//!
//! Only the simulator reads it; UAVs learn of it through their sensors
//! (targets) and perception (denied areas within range).

use serde::Serialize;

use super::area::{AreaMask, Outline};
use super::config::{Config, Targets};
use super::grid::Grid;
use super::rng::{Purpose, normal, stream};
use super::threat::MovingArea;

/// A true target: a point; it occupies the cell containing it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrueTarget {
    pub x: f64,
    pub y: f64,
    /// Grid index of its cell.
    pub cell: usize,
}

impl TrueTarget {
    /// The target at `(x, y)`, in the cell that contains it (clamped into
    /// the grid).
    pub fn at(grid: &Grid, (x, y): (f64, f64)) -> TrueTarget {
        let (cx, cy) = grid.cell_of(x, y);
        TrueTarget {
            x,
            y,
            cell: grid.index(cx.clamp(0, grid.nx - 1), cy.clamp(0, grid.ny - 1)),
        }
    }
}

/// The centre of the searched cell nearest to `p` (`p` itself when the
/// area has none, which validation rules out).
fn nearest_searched(grid: &Grid, outline: &Outline, p: (f64, f64)) -> (f64, f64) {
    let mask = AreaMask::new(grid, outline);
    (0..grid.len())
        .filter(|&i| mask.searched(i))
        .map(|i| grid.centre_of_index(i))
        .min_by(|a, b| {
            let d = |q: &(f64, f64)| (q.0 - p.0).powi(2) + (q.1 - p.1).powi(2);
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(p)
}

/// The world of one run.
#[derive(Clone, Debug)]
pub struct World {
    pub targets: Vec<TrueTarget>,
    pub areas: Vec<MovingArea>,
}

impl World {
    /// The world of `config` for `seed`: denied areas with their (possibly
    /// drawn) headings, targets given or drawn from the priors.
    /// [`Targets::Drawn`] needs the prior map: [`World::with_prior`].
    pub fn new(config: &Config, grid: &Grid, seed: u64) -> World {
        World::with_prior(config, grid, seed, None)
    }

    /// [`World::new`], drawing [`Targets::Drawn`] from `prior` (the prior
    /// probability by cell, 0 where nothing is searched): cells by their
    /// `p` (a cumulative table and a uniform draw each), a point uniform
    /// in the cell; a cell already holding a target, or a point in a
    /// static denied area, is drawn again (up to 32 times).
    pub fn with_prior(config: &Config, grid: &Grid, seed: u64, prior: Option<&[f64]>) -> World {
        let (w, h) = (config.width, config.height);
        let mut rng = stream(seed, Purpose::DeniedAreas, 0, 0);
        let areas: Vec<MovingArea> = config
            .denied_areas
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let velocity = d.motion.map_or((0.0, 0.0), |m| {
                    let heading = m.heading.unwrap_or_else(|| {
                        use rand::Rng;
                        rng.random_range(-180.0..180.0)
                    });
                    let (s, c) = heading.to_radians().sin_cos();
                    (m.speed * c, m.speed * s)
                });
                MovingArea::new(i as u32, d.geometry.clone(), 0.0, velocity, w, h)
                    .with_ceiling(d.ceiling)
            })
            .collect();
        let points: Vec<(f64, f64)> = match &config.targets {
            Targets::Explicit(positions) => positions.clone(),
            Targets::Drawn(count) => {
                use rand::Rng;
                let p = prior.unwrap_or(&[]);
                let mut cumulative = Vec::with_capacity(p.len());
                let mut total = 0.0;
                for &q in p {
                    total += q.max(0.0);
                    cumulative.push(total);
                }
                let mut rng = stream(seed, Purpose::Targets, 1, 0);
                let mut taken: Vec<usize> = Vec::with_capacity(*count);
                let mut out = Vec::with_capacity(*count);
                if total > 0.0 {
                    for _ in 0..*count {
                        let mut pick = None;
                        for _ in 0..32 {
                            let r = rng.random_range(0.0..total);
                            let i = cumulative.partition_point(|&c| c <= r).min(p.len() - 1);
                            let (cx, cy) =
                                ((i % grid.nx as usize) as f64, (i / grid.nx as usize) as f64);
                            let q = (
                                (cx + rng.random_range(0.0..1.0)) * grid.cell,
                                (cy + rng.random_range(0.0..1.0)) * grid.cell,
                            );
                            let q = (q.0.min(w - 1e-6), q.1.min(h - 1e-6));
                            let free = areas
                                .iter()
                                .all(|a| !a.is_static() || a.shape.distance(q) > 0.0);
                            pick = Some((q, i));
                            if free && !taken.contains(&i) {
                                break;
                            }
                        }
                        if let Some((q, i)) = pick {
                            taken.push(i);
                            out.push(q);
                        }
                    }
                }
                out
            }
            Targets::FromPriors => {
                let mut rng = stream(seed, Purpose::Targets, 0, 0);
                config
                    .priors
                    .iter()
                    .map(|p| {
                        let sigma = p.v / std::f64::consts::SQRT_2;
                        // Redraw a few times to stay inside the area and out of
                        // static denied areas; then clamp.
                        let mut best = (p.x, p.y);
                        for _ in 0..32 {
                            let q = (
                                p.x + sigma * normal(&mut rng),
                                p.y + sigma * normal(&mut rng),
                            );
                            let inside = q.0 >= 0.0 && q.1 >= 0.0 && q.0 < w && q.1 < h;
                            let inside = inside
                                && config
                                    .outline
                                    .as_ref()
                                    .is_none_or(|o| o.searches(grid, q.0, q.1));
                            let free = areas
                                .iter()
                                .all(|a| !a.is_static() || a.shape.distance(q) > 0.0);
                            if inside && free {
                                best = q;
                                break;
                            }
                        }
                        let best = (best.0.clamp(0.0, w - 1e-6), best.1.clamp(0.0, h - 1e-6));
                        match &config.outline {
                            Some(o) if !o.searches(grid, best.0, best.1) => {
                                nearest_searched(grid, o, best)
                            }
                            _ => best,
                        }
                    })
                    .collect()
            }
        };
        let targets = points
            .into_iter()
            .map(|p| TrueTarget::at(grid, p))
            .collect();
        World { targets, areas }
    }
}
