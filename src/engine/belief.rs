//! What a UAV believes: target existence probability and environmental
//! uncertainty maps (paper eqs. 3-6, model spec section 2).
//!
//! A map keeps, per cell, how often the cell was looked at and how often a
//! look detected something. The existence probability is a function of those
//! two counts and the prior (eq. 5 applied `hits` times with `z = 1` and
//! `looks - hits` times with `z = 0` — in log-odds, one addition per look),
//! and the uncertainty is `chi = 0.5^looks` (eq. 6 text). Because a map is a
//! function of counts, observations commute *exactly*: replaying another
//! UAV's looks later, in any order, gives bit-identical maps (spec 3, tested).
//!
//! Confirmation (eq. 3): `zeta = 1` where `p >= delta_P`. A single false
//! alarm lifts a cell at the background 0.01 to about 0.99, so the engine
//! also asks for `confirm_detections` detections (default 2) before a cell
//! counts as a discovered target. A cell above `delta_P` on one detection is
//! *tentative*: it keeps its full revenue `p` in the objective, which pays
//! the planner for the second look that either confirms the target or, by
//! two misses, brings it back under the threshold. One cell's `p` is small
//! beside a footprint's worth of prior probability, so the planner counts a
//! tentative cell `tentative_weight` times (default 10, about one
//! footprint of background revenue): the fleet goes back for the second
//! look instead of leaving a detected target unconfirmed. The metrics use
//! the plain `(1 - zeta) p`. Setting `confirm_detections = 1` gives the
//! paper's eq. 3 unchanged.
//!
//! Also kept incrementally, so that metrics never rescan a map: the sums of
//! `(1 - zeta) p` and `chi`, and how many cells were ever observed.
//!
//! **Drift** (`engine::drift`). A map that predicts a drift is no longer a
//! function of its counts: [`Belief::predict`] carries `p` and `chi` with
//! the water. It then keeps, per cell, `p` and `chi` at the last
//! prediction and the counts then; between predictions a cell is that `p`
//! updated by the looks since (eq. 5 in odds form, `odds * ((1 - P_D) /
//! (1 - P_F))^misses * (P_D / P_F)^hits`) and that `chi` halved by them.
//! Looks within one step still commute exactly (they are counts), so two
//! maps that saw the same looks at the same steps are bit-identical; a look
//! replayed at a later step than it was made is not the same map (the
//! simulation carries it forward, `sim::phases`). A cell's detections stay
//! with the cell (they are not carried). A drifting target's looks fall in
//! neighbouring cells, so when targets drift a map (predicting or not,
//! [`Belief::confirm_near`]) confirms a cell whose `p` is at `delta_P`
//! on `confirm_detections` detections in the cell and its eight
//! neighbours. For the planner such a map holds tentative (weighted by
//! `tentative_weight`, looked at again) not only a cell at `delta_P` but
//! every cell with a detection in it or a neighbour whose neighbourhood
//! (the cell and its eight neighbours) holds `delta_P` of probability: a
//! predicting map spreads a detection's mass over the neighbours below
//! `delta_P` within a step or two, and without this the planner would
//! leave the target it has just seen. Looks that explain the detection
//! drain that mass and end it.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::drift::Transport;

/// One Gaussian blob of prior knowledge (eq. 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prior {
    /// Peak position, metres.
    pub x: f64,
    pub y: f64,
    /// Peak height `c_n`.
    pub c: f64,
    /// Peak width `v_n`, metres.
    pub v: f64,
}

/// Largest probability a prior may give a cell (spec 2).
pub const P_CEILING: f64 = 1.0 - 1e-6;

/// Eq. 4, clamped into `[floor, 1 - 1e-6]`.
pub fn prior_probability(priors: &[Prior], x: f64, y: f64, floor: f64) -> f64 {
    let p: f64 = priors
        .iter()
        .map(|b| {
            let d2 = (x - b.x).powi(2) + (y - b.y).powi(2);
            b.c * (-d2 / (b.v * b.v)).exp()
        })
        .sum();
    p.clamp(floor, P_CEILING)
}

/// The probability search segments and a raster prior add to each cell
/// (model spec 2, issue 12), `None` when they add nothing.
///
/// Segment `k`'s probability of area `POA_k` is spread uniformly over its
/// searched cells (those whose centre it encloses, `searched` true), a
/// density `POA_k / N_k` per cell; overlapping segments add their
/// densities. A raster gives its mass by cell (resampled by the
/// mission). Each map is relative, as eq. 4's blobs are: scaled so that
/// its densest searched cell gets its `peak` (so POAs need not sum to 1,
/// only their ratios to the segments' sizes matter; a raster's total
/// does not matter either). The two are added, then added to the blobs'
/// `p` and clamped as eq. 4 is.
pub fn added_map(
    grid: &super::grid::Grid,
    segments: &super::config::Segments,
    raster: Option<&super::config::RasterPrior>,
    searched: impl Fn(usize) -> bool,
) -> Option<Vec<f64>> {
    let scaled = |mut density: Vec<f64>, peak: f64| -> Option<Vec<f64>> {
        let max = density
            .iter()
            .enumerate()
            .filter(|&(i, _)| searched(i))
            .fold(0.0, |m, (_, &d)| f64::max(m, d));
        if max <= 0.0 {
            return None;
        }
        let scale = peak / max;
        density.iter_mut().for_each(|d| *d *= scale);
        Some(density)
    };
    let mut density = vec![0.0; grid.len()];
    for (ring, poa) in &segments.segments {
        let cells: Vec<usize> = super::area::cells_in(grid, ring)
            .into_iter()
            .filter(|&i| searched(i))
            .collect();
        if cells.is_empty() {
            continue;
        }
        let d = poa / cells.len() as f64;
        for i in cells {
            density[i] += d;
        }
    }
    let segments = scaled(density, segments.peak);
    let raster = raster.and_then(|r| scaled(r.mass.to_vec(), r.peak));
    match (segments, raster) {
        (Some(mut s), Some(r)) => {
            s.iter_mut().zip(r).for_each(|(s, r)| *s += r);
            Some(s)
        }
        (s, r) => s.or(r),
    }
}

/// The sensor's detection model and the confirmation rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    pub p_d: f64,
    pub p_f: f64,
    pub delta_p: f64,
    pub confirm_detections: u16,
    /// How many times the planner counts a tentative cell's `p`.
    pub tentative_weight: f64,
    /// `ln(P_D / P_F)`: log-odds added by a detection (`+inf` when `P_F = 0`).
    hit: f64,
    /// `ln((1 - P_D) / (1 - P_F))`: log-odds added by a miss.
    miss: f64,
}

impl SensorModel {
    /// Requires `0 <= P_F < P_D < 1` (checked by the mission validator).
    pub fn new(p_d: f64, p_f: f64, delta_p: f64, confirm_detections: u16) -> Self {
        SensorModel {
            p_d,
            p_f,
            delta_p,
            confirm_detections,
            tentative_weight: 1.0,
            hit: (p_d / p_f).ln(),
            miss: ((1.0 - p_d) / (1.0 - p_f)).ln(),
        }
    }

    /// The same model with a planner weight for tentative cells.
    pub fn with_tentative_weight(mut self, w: f64) -> Self {
        self.tentative_weight = w;
        self
    }

    /// Eq. 5 as the paper writes it: one update of `p` by observation `z`.
    pub fn eq5(&self, p: f64, z: bool) -> f64 {
        let (pd, pf) = (self.p_d, self.p_f);
        if z {
            pd * p / (pf + (pd - pf) * p)
        } else {
            (1.0 - pd) * p / (1.0 - pd * p - pf * (1.0 - p))
        }
    }

    /// `p` after `hits` detections and `looks - hits` misses from a prior
    /// with log-odds `prior` (eq. 5 in log-odds form).
    pub fn posterior(&self, prior: f64, looks: u32, hits: u32) -> f64 {
        let mut l = prior + (looks - hits) as f64 * self.miss;
        if hits > 0 {
            l += hits as f64 * self.hit;
        }
        1.0 / (1.0 + (-l).exp())
    }

    /// `p` after `looks` looks of which `hits` detected, from `p0` (eq. 5
    /// in odds form: no logarithm, one power per outcome).
    pub fn updated(&self, p0: f64, looks: u32, hits: u32) -> f64 {
        if hits > 0 && self.p_f == 0.0 {
            return if p0 > 0.0 { 1.0 } else { 0.0 };
        }
        let power = |r: f64, k: u32| r.powi(k.min(i32::MAX as u32) as i32);
        let odds = p0 / (1.0 - p0)
            * power((1.0 - self.p_d) / (1.0 - self.p_f), looks - hits)
            * power(self.p_d / self.p_f, hits);
        if odds.is_infinite() {
            1.0
        } else {
            odds / (1.0 + odds)
        }
    }

    /// Eq. 3 with the detection-count rule (module docs).
    pub fn confirmed(&self, p: f64, hits: u32) -> bool {
        p >= self.delta_p && hits >= self.confirm_detections as u32
    }
}

/// Log-odds of a probability.
pub fn log_odds(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// `chi = 0.5^looks`, exact (powers of two).
pub fn uncertainty_after(looks: u32) -> f64 {
    halves()[(looks as usize).min(HALVES_LEN - 1)]
}

/// What an observation did to a cell's confirmation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Confirmation {
    Unchanged,
    Confirmed,
    Unconfirmed,
}

/// Probability of success as search theory defines it: the expected share
/// of the prior's target mass that the looks so far have detected,
/// `POS = sum_c p0(c) (1 - (1 - P_D)^looks(c)) / sum_c p0(c)`, with `p0`
/// the prior map (eq. 4 with its floor) and `looks` the fleet's looks at
/// each cell. Kept incrementally: a look at a cell looked at `k` times
/// before adds `p0 P_D (1 - P_D)^k`.
///
/// **Moving targets** ([`Pos::moving`]). The target's undetected mass `q`
/// (from `p0`) moves by the true drift between steps; a look at a cell
/// adds `P_D q(c)` to the detected mass and leaves `(1 - P_D) q(c)` there.
/// `POS = detected / sum p0`. Without drift it is the formula above (the
/// engine keeps that form for drift-free runs: same values, same bits).
#[derive(Clone, Debug)]
pub struct Pos {
    prior: Vec<f64>,
    total: f64,
    detected: f64,
    p_d: f64,
    /// The undetected mass by cell when targets move.
    moving: Option<Vec<f64>>,
    /// With moving targets: the mass detected at each cell.
    found: Vec<f64>,
}

impl Pos {
    /// From the prior's log-odds and no looks.
    pub fn new(prior_log_odds: &[f64], p_d: f64) -> Pos {
        let prior: Vec<f64> = prior_log_odds
            .iter()
            .map(|&l| 1.0 / (1.0 + (-l).exp()))
            .collect();
        Pos {
            total: prior.iter().sum(),
            prior,
            detected: 0.0,
            p_d,
            moving: None,
            found: Vec::new(),
        }
    }

    /// From a prior map `p0` whose mass moves ([`Pos::drift`]).
    pub fn moving(p0: Vec<f64>, p_d: f64) -> Pos {
        Pos {
            total: p0.iter().sum(),
            prior: Vec::new(),
            detected: 0.0,
            p_d,
            found: vec![0.0; p0.len()],
            moving: Some(p0),
        }
    }

    /// The undetected mass moves one step.
    pub fn drift(&mut self, transport: &Transport, scratch: &mut Vec<f64>) {
        if let Some(q) = &mut self.moving {
            transport.mass(q, scratch);
        }
    }

    /// A look at cell `index`, looked at `before` times already.
    pub fn look(&mut self, index: usize, before: u32) {
        if let Some(q) = &mut self.moving {
            self.detected += self.p_d * q[index];
            self.found[index] += self.p_d * q[index];
            q[index] *= 1.0 - self.p_d;
            return;
        }
        self.detected += self.prior[index]
            * self.p_d
            * (1.0 - self.p_d).powi(before.min(i32::MAX as u32) as i32);
    }

    /// A new prior (an operator's command): recomputed from the looks.
    pub fn reset(&mut self, prior_log_odds: &[f64], looks: impl IntoIterator<Item = u32>) {
        *self = Pos::new(prior_log_odds, self.p_d);
        self.detected = self
            .prior
            .iter()
            .zip(looks)
            .map(|(p, k)| p * (1.0 - (1.0 - self.p_d).powi(k.min(i32::MAX as u32) as i32)))
            .sum();
    }

    /// New mass `extra` by cell for moving targets (an operator's new
    /// prior knowledge, where the target is now): the looks so far do not
    /// apply to it.
    pub fn add(&mut self, extra: &[f64]) {
        if let Some(q) = &mut self.moving {
            q.iter_mut().zip(extra).for_each(|(q, e)| *q += e);
            self.total += extra.iter().sum::<f64>();
        }
    }

    /// Each cell's share of [`Pos::value`] (they sum to it): the prior
    /// mass detected there over the prior's total, `p0 (1 - (1 -
    /// P_D)^looks) / sum p0` (moving targets: the mass detected at the
    /// cell). `looks` is the fleet's looks by cell.
    pub fn by_cell(&self, looks: impl IntoIterator<Item = u32>) -> Vec<f64> {
        let total = if self.total > 0.0 { self.total } else { 1.0 };
        if self.moving.is_some() {
            return self.found.iter().map(|f| f / total).collect();
        }
        self.prior
            .iter()
            .zip(looks)
            .map(|(p, k)| p * (1.0 - (1.0 - self.p_d).powi(k.min(i32::MAX as u32) as i32)) / total)
            .collect()
    }

    pub fn value(&self) -> f64 {
        if self.total > 0.0 {
            self.detected / self.total
        } else {
            0.0
        }
    }
}

/// Largest number of looks (and detections) a map counts per cell: the
/// counts are 16-bit (issue 14, compact maps). A cell looked at more often
/// than this keeps its values (`chi` is exactly 0 long before, at 1,075
/// looks, and `p` has long stopped moving); later looks are not counted.
pub const MAX_CELL_LOOKS: u16 = u16::MAX;

/// Largest `looks` whose `chi = 0.5^looks` is kept by [`uncertainty_after`]
/// (beyond it `chi` is 0 anyway).
const HALVES_LEN: usize = 2_001;

/// `0.5^k` for `k = 0..=2000` (exact: powers of two, 0 past 1,074).
fn halves() -> &'static [f64; HALVES_LEN] {
    static HALVES: std::sync::LazyLock<[f64; HALVES_LEN]> = std::sync::LazyLock::new(|| {
        let mut h = [0.0; HALVES_LEN];
        for (k, v) in h.iter_mut().enumerate() {
            *v = 0.5f64.powi(k as i32);
        }
        h
    });
    &HALVES
}

/// `0.5^looks`: built from its bits while it is a normal number (the
/// exponent field is `1023 - looks`), from the table past that; the same
/// value as [`uncertainty_after`] either way.
#[inline(always)]
fn half_power(looks: u16, halves: &[f64; HALVES_LEN]) -> f64 {
    let k = looks as u64;
    if k <= 1022 {
        f64::from_bits((1023 - k) << 52)
    } else {
        halves[(k as usize).min(HALVES_LEN - 1)]
    }
}

/// A cell's confirmation state (eq. 3 with the detection-count rule).
const PLAIN: u8 = 0;
/// At `delta_P` on too few detections: the planner weights its `p`.
const TENTATIVE: u8 = 1;
const CONFIRMED: u8 = 2;
/// The bits of the state above that hold it.
const CONFIRMATION: u8 = 3;
/// Set on a cell whose prior is the memoised one ([`Memo`]): its `p`
/// after misses is read without reading the prior.
const COMMON: u8 = 4;

/// One cell of a map, 13 bytes packed: the planner's `(1 - zeta) p` (a
/// tentative cell's weighted), the counts and the state. One array of
/// them is one stream of memory for a look and for the objective alike.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, packed)]
pub struct Cell {
    planned: f64,
    looks: u16,
    hits: u16,
    /// `PLAIN`, `TENTATIVE` or `CONFIRMED`, and `COMMON`.
    state: u8,
}

impl Cell {
    fn counts(&self) -> (u16, u16) {
        (self.looks, self.hits)
    }
}

/// A map's per-cell values as the objective reads them: the planner's
/// `(1 - zeta) p` and `chi`. A drift-free map's `chi` is `0.5^looks`, made
/// from the cell's count, so it is not stored; a predicting map keeps it
/// per cell.
#[derive(Clone, Copy, Debug)]
pub struct Revenue<'a> {
    cells: &'a [Cell],
    /// A predicting map's `chi` per cell.
    chi: Option<&'a [f64]>,
    halves: &'static [f64; HALVES_LEN],
}

impl<'a> Revenue<'a> {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True for a map without cells.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// [`Belief::prefetch`] of cell `i`.
    #[inline]
    pub fn prefetch(&self, i: usize) {
        prefetch_cell(self.cells, i);
    }

    /// The planner's `(1 - zeta) p` of cell `i`.
    pub fn p(&self, i: usize) -> f64 {
        self.cells[i].planned
    }

    /// `chi` of cell `i`.
    pub fn chi(&self, i: usize) -> f64 {
        match self.chi {
            None => half_power(self.cells[i].looks, self.halves),
            Some(v) => v[i],
        }
    }

    /// Calls `f(k, p, chi)` for the cells `start + k`, `k = 0..len`, in
    /// order: the objective's inner loop.
    #[inline(always)]
    pub fn each(&self, start: usize, len: usize, mut f: impl FnMut(usize, f64, f64)) {
        let cells = &self.cells[start..start + len];
        match self.chi {
            None => {
                for (k, c) in cells.iter().enumerate() {
                    f(k, c.planned, half_power(c.looks, self.halves));
                }
            }
            Some(v) => {
                for (k, (c, chi)) in cells.iter().zip(&v[start..start + len]).enumerate() {
                    f(k, c.planned, *chi);
                }
            }
        }
    }
}

/// [`prefetch`] of cell `i` when there is one.
#[inline(always)]
fn prefetch_cell(cells: &[Cell], i: usize) {
    if let Some(cell) = cells.get(i) {
        prefetch(cell);
    }
}

/// Asks the CPU to bring the cache line holding `value` in (x86-64; a
/// no-op elsewhere).
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it never faults, reads nothing into the
    // program and writes nothing; its address is a live reference's. SSE,
    // which provides it, is part of every x86-64 CPU.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// Cell `index` and its (up to eight) neighbours on a grid of `len`
/// cells in rows `nx` wide, row by row.
fn around(index: usize, nx: usize, len: usize) -> impl Iterator<Item = usize> {
    let ny = len / nx;
    let (cx, cy) = (index % nx, index / nx);
    (cy.saturating_sub(1)..(cy + 2).min(ny))
        .flat_map(move |y| (cx.saturating_sub(1)..(cx + 2).min(nx)).map(move |x| y * nx + x))
}

/// One UAV's (or the global observer's) maps.
///
/// Per cell it keeps 13 bytes (issue 14, compact maps, [`Cell`]): the two
/// 16-bit counts, the planner's `(1 - zeta) p` and the state; `chi`
/// follows from the looks, the metrics' `(1 - zeta) p` from the planner's
/// (they differ only on tentative cells, recomputed from the counts when
/// one changes). A predicting map adds `chi` and its state at the last
/// prediction.
#[derive(Clone, Debug)]
pub struct Belief {
    /// Prior log-odds per cell, shared by every map of a run.
    prior: Arc<Vec<f64>>,
    /// The common cells' `p` after misses, shared by every map of a run.
    memo: Option<Arc<Memo>>,
    /// Per cell: `(1 - zeta) p` as the planner values it, the counts, the
    /// state.
    cells: Vec<Cell>,
    /// `chi` per cell once the map predicts a drift (empty before).
    chi: Vec<f64>,
    sum_p: f64,
    sum_chi: f64,
    /// Cells the area searches (all of them on a rectangle): what
    /// uncertainty and coverage are shares of.
    searched: u32,
    initial_p: f64,
    observed: u32,
    repeated_looks: u64,
    /// Set once the map has predicted a drift.
    predicted: Option<Box<Predicted>>,
    /// Row length of the grid when targets drift (a detection's
    /// neighbourhood counts towards confirmation); 0 otherwise.
    near: usize,
    /// The cells whose planner value may have changed since the last
    /// [`Belief::take_changed`].
    changed: Changed,
}

/// One bit a cell (cell `i` is bit `i % 64` of word `i / 64`): the cells
/// whose planner value `(1 - zeta) p` may have changed since the map's
/// last [`Belief::take_changed`]. Empty (nothing recorded) until the first
/// take, and in every copy of a map: the changes recorded are this map's
/// since its own last take, so a copy, whose consumer has no sums of it,
/// starts from the whole map.
#[derive(Debug, Default)]
struct Changed(Vec<u64>);

impl Clone for Changed {
    fn clone(&self) -> Self {
        Changed::default()
    }
}

impl Changed {
    #[inline]
    fn mark(&mut self, index: usize) {
        if let Some(w) = self.0.get_mut(index >> 6) {
            *w |= 1 << (index & 63);
        }
    }
}

/// A predicting map's state at its last prediction.
#[derive(Clone, Debug, PartialEq)]
struct Predicted {
    p: Vec<f64>,
    chi: Vec<f64>,
    counts: Vec<[u16; 2]>,
}

/// Looks up to which [`Memo`] keeps a cell's `p` after misses only.
const MEMO_LOOKS: usize = 512;

/// `p` after `k` misses and no detection, `k = 0..MEMO_LOOKS`, from the
/// prior's smallest log-odds (the background floor, which most cells of a
/// map share): the same [`SensorModel::posterior`] values, computed once
/// per run instead of an exponential per look.
#[derive(Debug)]
struct Memo {
    prior: u64,
    miss: u64,
    p: Vec<f64>,
}

impl Memo {
    fn new(prior: &[f64], model: &SensorModel) -> Option<Arc<Memo>> {
        // Cells outside an outlined area (`-inf`) are not the background.
        let lo = prior
            .iter()
            .copied()
            .filter(|l| l.is_finite())
            .reduce(f64::min)?;
        Some(Arc::new(Memo {
            prior: lo.to_bits(),
            miss: model.miss.to_bits(),
            p: (0..MEMO_LOOKS as u32)
                .map(|k| model.posterior(lo, k, 0))
                .collect(),
        }))
    }

    /// `posterior(common prior, looks, 0)` when memoised.
    #[inline]
    fn get(&self, model: &SensorModel, looks: u16) -> Option<f64> {
        if model.miss.to_bits() == self.miss {
            self.p.get(looks as usize).copied()
        } else {
            None
        }
    }

    /// Every cell's state before any look: `PLAIN`, with `COMMON` where
    /// the prior is the memoised one.
    fn states(memo: &Option<Arc<Memo>>, prior: &[f64]) -> Vec<u8> {
        match memo {
            Some(m) => prior
                .iter()
                .map(|l| {
                    if l.to_bits() == m.prior {
                        PLAIN | COMMON
                    } else {
                        PLAIN
                    }
                })
                .collect(),
            None => vec![PLAIN; prior.len()],
        }
    }
}

/// What every map of a run starts from: the prior's `p` per cell,
/// computed once and copied into each map.
#[derive(Clone, Debug)]
pub struct BeliefTemplate {
    prior: Arc<Vec<f64>>,
    cells: Vec<Cell>,
    sum_p: f64,
    searched: u32,
    memo: Option<Arc<Memo>>,
}

impl BeliefTemplate {
    pub fn new(prior: Arc<Vec<f64>>, model: &SensorModel) -> Self {
        let p: Vec<f64> = prior.iter().map(|&l| 1.0 / (1.0 + (-l).exp())).collect();
        let sum_p = p.iter().sum();
        let memo = Memo::new(&prior, model);
        // A cell an outlined area does not search (prior `p = 0`) starts
        // as one looked at so often that its `chi` is 0: it earns nothing
        // in the objective, adds nothing to the sums, and takes no look.
        let cells: Vec<Cell> = p
            .iter()
            .zip(Memo::states(&memo, &prior))
            .zip(prior.iter())
            .map(|((&planned, state), l)| Cell {
                planned,
                looks: if *l == f64::NEG_INFINITY {
                    MAX_CELL_LOOKS
                } else {
                    0
                },
                hits: 0,
                state,
            })
            .collect();
        let searched = cells.iter().filter(|c| c.looks == 0).count() as u32;
        BeliefTemplate {
            prior,
            cells,
            sum_p,
            searched,
            memo,
        }
    }

    /// A map that has seen nothing.
    pub fn belief(&self) -> Belief {
        Belief {
            memo: self.memo.clone(),
            prior: self.prior.clone(),
            cells: self.cells.clone(),
            chi: Vec::new(),
            sum_p: self.sum_p,
            sum_chi: self.searched as f64,
            searched: self.searched,
            initial_p: self.sum_p,
            observed: 0,
            repeated_looks: 0,
            predicted: None,
            near: 0,
            changed: Changed::default(),
        }
    }
}

impl Belief {
    /// A map that has seen nothing: `p` from the prior, `chi = 1`.
    pub fn new(prior: Arc<Vec<f64>>, model: &SensorModel) -> Self {
        BeliefTemplate::new(prior, model).belief()
    }

    /// Makes this a map for targets that drift on a grid `nx` cells wide: a
    /// cell at `delta_P` is confirmed on `confirm_detections` detections
    /// in it and its eight neighbours (a drifting target's looks fall in
    /// neighbouring cells), whether or not the map predicts the drift.
    pub fn confirm_near(&mut self, nx: usize) {
        self.near = nx;
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True for a map without cells.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Bytes the map keeps per cell (its own arrays, not the shared prior).
    pub fn bytes_per_cell(&self) -> usize {
        let per = std::mem::size_of::<Cell>();
        let chi = if self.chi.is_empty() { 0 } else { 8 };
        let predicted = if self.predicted.is_some() { 20 } else { 0 };
        per + chi + predicted
    }

    /// The cells whose planner value `(1 - zeta) p` may have changed since
    /// the last call, as bits (cell `i` is bit `i % 64` of word `i / 64`;
    /// a set bit may also be a cell that kept its value), recording again
    /// from now on. `None` when nothing was recorded: on the first call
    /// and in a copy of the map (whoever keeps sums over it starts from
    /// the whole map). Every change of a cell's planner value goes through
    /// a look ([`Belief::observe`]), a detection's neighbourhood, a
    /// prediction or a new prior, each of which records it.
    pub fn take_changed(&mut self) -> Option<Vec<u64>> {
        let words = self.cells.len().div_ceil(64);
        if self.changed.0.len() != words {
            self.changed.0 = vec![0; words];
            return None;
        }
        Some(std::mem::replace(&mut self.changed.0, vec![0; words]))
    }

    /// `(1 - zeta) p` of a cell as the metrics count it.
    fn residual(&self, model: &SensorModel, index: usize) -> f64 {
        let cell = self.cells[index];
        match cell.state & CONFIRMATION {
            PLAIN => cell.planned,
            TENTATIVE => self.value(model, index).0,
            _ => 0.0,
        }
    }

    /// `chi` of a cell.
    fn chi_at(&self, index: usize) -> f64 {
        if self.chi.is_empty() {
            uncertainty_after(self.cells[index].looks as u32)
        } else {
            self.chi[index]
        }
    }

    /// Applies one look at cell `index` with result `z` (eqs. 5, 6).
    pub fn observe(&mut self, model: &SensorModel, index: usize, z: bool) -> Confirmation {
        let (looks, hits) = self.cells[index].counts();
        if looks == MAX_CELL_LOOKS {
            return Confirmation::Unchanged;
        }
        if looks == 0 {
            self.observed += 1;
        } else {
            self.repeated_looks += 1;
        }
        if !z && hits == 0 && self.fast_miss(model, index, looks) {
            return Confirmation::Unchanged;
        }
        let before = (self.residual(model, index), self.chi_at(index));
        let cell = &mut self.cells[index];
        (cell.looks, cell.hits) = (looks + 1, hits + z as u16);
        let (p, chi) = self.value(model, index);
        if z && hits == 0 && self.near > 0 {
            self.near_detection(model, index);
        }
        self.refresh_with(model, index, p, chi, before, None)
    }

    /// The first detection in a cell when targets drift makes its plain
    /// neighbours tentative where their neighbourhood's mass is at
    /// `delta_P` ([`Belief::refresh_with`]'s rule): the target may have
    /// drifted into one of them. Their `p`, sums and confirmation are
    /// unchanged.
    fn near_detection(&mut self, model: &SensorModel, index: usize) {
        for j in around(index, self.near, self.len()) {
            if self.cells[j].state & CONFIRMATION == PLAIN
                && self.near_mass(model, j, None) >= model.delta_p
            {
                self.changed.mark(j);
                let cell = &mut self.cells[j];
                cell.planned *= model.tentative_weight;
                cell.state = TENTATIVE | (cell.state & COMMON);
            }
        }
    }

    /// The probability in a cell and its eight neighbours (rows `near`
    /// wide), from `values` or the cells.
    fn near_mass(&self, model: &SensorModel, index: usize, values: Option<&[f64]>) -> f64 {
        around(index, self.near, self.len())
            .map(|j| values.map_or_else(|| self.value(model, j).0, |v| v[j]))
            .sum()
    }

    /// A look's common case, a miss on a plain common-prior cell of a
    /// drift-free map that stays plain: the general path's arithmetic
    /// (the memoised `p`, the same sums in the same order) without its
    /// branches and calls. False, with nothing changed, for any other case.
    #[inline]
    fn fast_miss(&mut self, model: &SensorModel, index: usize, looks: u16) -> bool {
        let Some(memo) = &self.memo else {
            return false;
        };
        if self.predicted.is_some() || model.miss.to_bits() != memo.miss {
            return false;
        }
        let cell = &mut self.cells[index];
        if cell.state != PLAIN | COMMON {
            return false;
        }
        let Some(&p) = memo.p.get(looks as usize + 1) else {
            return false;
        };
        if p >= model.delta_p {
            return false;
        }
        let before = cell.planned;
        (cell.looks, cell.planned) = (looks + 1, p);
        self.changed.mark(index);
        self.sum_p += p - before;
        self.sum_chi += uncertainty_after(looks as u32 + 1) - uncertainty_after(looks as u32);
        true
    }

    /// `(p, chi)` of a cell.
    fn value(&self, model: &SensorModel, index: usize) -> (f64, f64) {
        let cell = self.cells[index];
        let (looks, hits) = cell.counts();
        match &self.predicted {
            None => {
                let memo = match &self.memo {
                    Some(m) if hits == 0 && cell.state & COMMON != 0 => m.get(model, looks),
                    _ => None,
                };
                let p = memo.unwrap_or_else(|| {
                    model.posterior(self.prior[index], looks as u32, hits as u32)
                });
                (p, uncertainty_after(looks as u32))
            }
            Some(d) => {
                let [dl, dh] = d.counts[index];
                let (l, h) = ((looks - dl) as u32, (hits - dh) as u32);
                let p = if l == 0 {
                    d.p[index]
                } else {
                    model.updated(d.p[index], l, h)
                };
                (p, d.chi[index] * uncertainty_after(l))
            }
        }
    }

    /// Detections in the cell and its eight neighbours (rows `near`
    /// wide): a drifting target's looks fall in neighbouring cells.
    fn hits_near(&self, index: usize) -> u32 {
        around(index, self.near, self.len())
            .map(|j| self.cells[j].hits as u32)
            .sum()
    }

    /// Sets a cell's derived values from its `(p, chi)`; `before` is the
    /// cell's `((1 - zeta) p, chi)` before, for the sums.
    /// `values` are the map's `p` per cell when the caller holds them (a
    /// prediction), else they are read from the cells.
    fn refresh_with(
        &mut self,
        model: &SensorModel,
        index: usize,
        p: f64,
        chi: f64,
        before: (f64, f64),
        values: Option<&[f64]>,
    ) -> Confirmation {
        let near = (self.near > 0).then(|| self.hits_near(index));
        let now = match near {
            Some(h) if p >= model.delta_p => model.confirmed(p, h),
            _ => model.confirmed(p, self.cells[index].hits as u32),
        };
        let hot =
            near.is_some_and(|h| h > 0) && self.near_mass(model, index, values) >= model.delta_p;
        let was = self.cells[index].state & CONFIRMATION == CONFIRMED;
        let residual = if now { 0.0 } else { p };
        let (planned, state) = if now {
            (0.0, CONFIRMED)
        } else if p >= model.delta_p || hot {
            (model.tentative_weight * p, TENTATIVE)
        } else {
            (p, PLAIN)
        };
        self.changed.mark(index);
        let cell = &mut self.cells[index];
        cell.planned = planned;
        cell.state = state | (cell.state & COMMON);
        if !self.chi.is_empty() {
            self.chi[index] = chi;
        }
        self.sum_p += residual - before.0;
        self.sum_chi += chi - before.1;
        match (was, now) {
            (false, true) => Confirmation::Confirmed,
            (true, false) => Confirmation::Unconfirmed,
            _ => Confirmation::Unchanged,
        }
    }

    /// Every cell's sums from scratch, in cell order (after a wholesale
    /// change).
    fn resum(&mut self, model: &SensorModel) {
        self.sum_p = (0..self.len()).map(|i| self.residual(model, i)).sum();
        self.sum_chi = (0..self.len()).map(|i| self.chi_at(i)).sum();
    }

    /// Replaces the prior (an operator added prior knowledge); every cell is
    /// recomputed from its counts. The residual probability stays relative
    /// to the value at t = 0 (it may then exceed 1). Returns the cells whose confirmation
    /// changed.
    pub fn set_prior(
        &mut self,
        model: &SensorModel,
        prior: Arc<Vec<f64>>,
    ) -> Vec<(usize, Confirmation)> {
        self.memo = Memo::new(&prior, model);
        let common = Memo::states(&self.memo, &prior);
        for (cell, c) in self.cells.iter_mut().zip(common) {
            cell.state = (cell.state & CONFIRMATION) | c;
        }
        self.prior = prior;
        let mut changed = Vec::new();
        for i in 0..self.len() {
            let (p, chi) = self.value(model, i);
            let c = self.refresh_with(model, i, p, chi, (0.0, 0.0), None);
            if c != Confirmation::Unchanged {
                changed.push((i, c));
            }
        }
        self.resum(model);
        changed
    }

    /// Existence probability of a cell.
    pub fn probability(&self, model: &SensorModel, index: usize) -> f64 {
        self.value(model, index).0
    }

    /// Carries the map one step of a drift (module docs): `p` as a mass,
    /// `chi` as a concentration. Returns the cells whose confirmation
    /// changed.
    pub fn predict(
        &mut self,
        model: &SensorModel,
        transport: &Transport,
        scratch: &mut Vec<f64>,
    ) -> Vec<(usize, Confirmation)> {
        let (mut p, mut chi) = self.values(model);
        transport.mass(&mut p, scratch);
        transport.concentration(&mut chi, scratch);
        // Converging currents may pile a cell past the ceiling; it is held
        // there (what is cut is reported nowhere: at 1 - 1e-6 it is noise).
        p.iter_mut().for_each(|v| *v = v.clamp(0.0, P_CEILING));
        self.rebase(model, p, chi)
    }

    /// Every cell's `(p, chi)`, reusing a predicting map's buffers.
    fn values(&mut self, model: &SensorModel) -> (Vec<f64>, Vec<f64>) {
        let Some(d) = self.predicted.as_mut() else {
            return (0..self.len()).map(|i| self.value(model, i)).unzip();
        };
        let (mut p, mut chi) = (std::mem::take(&mut d.p), std::mem::take(&mut d.chi));
        for i in 0..p.len() {
            let ((looks, hits), [dl, dh]) = (self.cells[i].counts(), d.counts[i]);
            let l = (looks - dl) as u32;
            if l > 0 {
                p[i] = model.updated(p[i], l, (hits - dh) as u32);
                chi[i] *= uncertainty_after(l);
            }
        }
        (p, chi)
    }

    /// Makes `(p, chi)` the map's values at its present counts.
    fn rebase(
        &mut self,
        model: &SensorModel,
        p: Vec<f64>,
        chi: Vec<f64>,
    ) -> Vec<(usize, Confirmation)> {
        let mut d = match self.predicted.take() {
            Some(mut d) => {
                for (k, c) in d.counts.iter_mut().zip(&self.cells) {
                    *k = [c.looks, c.hits];
                }
                d
            }
            None => Box::new(Predicted {
                p: Vec::new(),
                chi: Vec::new(),
                counts: self.cells.iter().map(|c| [c.looks, c.hits]).collect(),
            }),
        };
        if self.chi.is_empty() {
            self.chi = vec![0.0; self.len()];
        }
        let mut changed = Vec::new();
        for i in 0..self.len() {
            let c = self.refresh_with(model, i, p[i], chi[i], (0.0, 0.0), Some(&p));
            if c != Confirmation::Unchanged {
                changed.push((i, c));
            }
        }
        (d.p, d.chi) = (p, chi);
        self.predicted = Some(d);
        self.resum(model);
        changed
    }

    /// Adds probability `extra` per cell to the map as it is now (an
    /// operator's new prior knowledge when targets drift: where the target
    /// is now); the map then keeps its values as a predicting map does.
    /// Drift-free maps take new priors through [`Belief::set_prior`].
    /// Returns the cells whose confirmation changed.
    pub fn add_probability(
        &mut self,
        model: &SensorModel,
        extra: &[f64],
    ) -> Vec<(usize, Confirmation)> {
        let (mut p, chi) = self.values(model);
        for (p, e) in p.iter_mut().zip(extra) {
            *p = (*p + e).clamp(0.0, P_CEILING);
        }
        self.rebase(model, p, chi)
    }

    /// True once the map predicts a drift.
    pub fn is_predicting(&self) -> bool {
        self.predicted.is_some()
    }

    /// `[(1 - zeta) p, chi]` per cell as the planner values them, row-major.
    pub fn revenue(&self) -> Revenue<'_> {
        Revenue {
            cells: &self.cells,
            chi: (!self.chi.is_empty()).then_some(&self.chi[..]),
            halves: halves(),
        }
    }

    /// `chi` of a cell.
    pub fn chi(&self, index: usize) -> f64 {
        self.chi_at(index)
    }

    /// Starts loading cell `index` into the cache (a hint; nothing read
    /// or written changes): a footprint's rows lie a grid row apart, so
    /// on a large map each is a cache miss, and asking for all of them
    /// before the first look overlaps the waits instead of queueing them.
    #[inline]
    pub fn prefetch(&self, index: usize) {
        prefetch_cell(&self.cells, index);
    }

    /// Looks at a cell.
    pub fn looks_at(&self, index: usize) -> u32 {
        self.cells[index].looks as u32
    }

    /// Looks per cell, row-major.
    pub fn looks(&self) -> impl ExactSizeIterator<Item = u32> + '_ {
        self.cells.iter().map(|c| c.looks as u32)
    }

    /// Detections per cell, row-major.
    pub fn hits(&self) -> impl ExactSizeIterator<Item = u32> + '_ {
        self.cells.iter().map(|c| c.hits as u32)
    }

    /// A detection to look at again: not confirmed, and at `delta_P` or,
    /// when targets drift, with a detection in the cell or a neighbour
    /// ([`Belief::confirm_near`]).
    pub fn is_tentative(&self, model: &SensorModel, index: usize) -> bool {
        !self.is_confirmed(index)
            && (self.probability(model, index) >= model.delta_p
                || (self.near > 0 && self.cells[index].state & CONFIRMATION == TENTATIVE))
    }

    /// `zeta` of a cell (eq. 3 with the detection-count rule).
    pub fn is_confirmed(&self, index: usize) -> bool {
        self.cells[index].state & CONFIRMATION == CONFIRMED
    }

    /// Mean `chi` over the area: the paper's environmental uncertainty.
    pub fn uncertainty(&self) -> f64 {
        self.sum_chi / self.searched as f64
    }

    /// `sum (1 - zeta) p` relative to its value before any look.
    pub fn residual_probability(&self) -> f64 {
        self.sum_p / self.initial_p
    }

    /// Share of cells looked at at least once.
    pub fn coverage(&self) -> f64 {
        self.observed as f64 / self.searched as f64
    }

    /// Looks at cells that had been looked at before.
    pub fn repeated_looks(&self) -> u64 {
        self.repeated_looks
    }

    /// True when both maps hold the same counts (and so the same values).
    pub fn same_maps(&self, other: &Belief) -> bool {
        self.cells == other.cells && self.chi == other.chi && self.predicted == other.predicted
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> SensorModel {
        SensorModel::new(0.8, 1e-4, 0.9, 2)
    }

    #[test]
    fn eq4_by_hand() {
        let priors = [Prior {
            x: 0.0,
            y: 0.0,
            c: 0.3,
            v: 50.0,
        }];
        // d = 50: 0.3 * e^-1 = 0.110363832351
        assert!((prior_probability(&priors, 30.0, 40.0, 0.01) - 0.110_363_832_351).abs() < 1e-12);
        assert_eq!(prior_probability(&priors, 0.0, 0.0, 0.01), 0.3);
        // Far away the background floor holds.
        assert_eq!(prior_probability(&priors, 900.0, 0.0, 0.01), 0.01);
        let stacked = [priors[0]; 5];
        assert_eq!(prior_probability(&stacked, 0.0, 0.0, 0.01), P_CEILING);
    }

    #[test]
    fn eq5_by_hand() {
        let m = model();
        // z = 1 at p = 0.3: 0.8*0.3 / (1e-4 + 0.7999*0.3) = 0.24 / 0.24007
        assert!((m.eq5(0.3, true) - 0.24 / 0.24007).abs() < 1e-15);
        // z = 0 at p = 0.3: 0.2*0.3 / (1 - 0.24 - 1e-4*0.7) = 0.06 / 0.75993
        assert!((m.eq5(0.3, false) - 0.06 / 0.75993).abs() < 1e-15);
        // A false alarm on the background: 0.8*0.01/(1e-4+0.7999*0.01) = 0.98765...
        assert!((m.eq5(0.01, true) - 0.008 / 0.008099).abs() < 1e-15);
    }

    #[test]
    fn counts_form_equals_repeated_eq5() {
        let m = model();
        let p0: f64 = 0.3;
        let seq = [true, false, false, true, false, true, false, false];
        let mut p = p0;
        let (mut looks, mut hits) = (0u32, 0u32);
        for &z in &seq {
            p = m.eq5(p, z);
            looks += 1;
            hits += z as u32;
            let q = m.posterior(log_odds(p0), looks, hits);
            assert!((p - q).abs() < 1e-12, "{p} vs {q}");
        }
    }

    #[test]
    fn one_false_alarm_is_tentative_and_two_misses_undo_it() {
        let m = model();
        let mut b = Belief::new(Arc::new(vec![log_odds(0.01)]), &m);
        assert_eq!(b.observe(&m, 0, true), Confirmation::Unchanged);
        assert!(b.probability(&m, 0) > 0.98 && !b.is_confirmed(0));
        // Tentative: full revenue stays for a second look.
        assert!(b.revenue().p(0) > 0.98);
        let w = model().with_tentative_weight(10.0);
        let mut c = Belief::new(Arc::new(vec![log_odds(0.01)]), &m);
        c.observe(&w, 0, true);
        let p = c.probability(&w, 0);
        assert_eq!(c.revenue().p(0), 10.0 * p);
        assert!((c.residual_probability() - p / 0.01).abs() < 1e-9);
        b.observe(&m, 0, false);
        b.observe(&m, 0, false);
        assert!(b.probability(&m, 0) < 0.9);
        // A real target: a second detection confirms it.
        let mut t = Belief::new(Arc::new(vec![log_odds(0.3)]), &m);
        t.observe(&m, 0, true);
        assert_eq!(t.observe(&m, 0, true), Confirmation::Confirmed);
        assert_eq!(t.revenue().p(0), 0.0);
    }

    #[test]
    fn the_memo_and_the_fast_miss_change_no_bit() {
        // The same looks on a map with the memo (and so the fast path) and
        // on one without: the same values, sums and confirmations, bit for
        // bit, past the memo's reach (600 looks of one cell) too.
        let m = model().with_tentative_weight(10.0);
        let mut prior = vec![log_odds(0.01); 64];
        prior[5] = log_odds(0.3);
        prior[6] = log_odds(0.95);
        let mut a = Belief::new(Arc::new(prior), &m);
        let mut b = a.clone();
        b.memo = None;
        b.cells.iter_mut().for_each(|c| c.state &= CONFIRMATION);
        let mut seed = 7u64;
        for k in 0..5_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let i = if k % 8 == 0 {
                3
            } else {
                (seed >> 33) as usize % 64
            };
            let z = (seed >> 20).is_multiple_of(97);
            assert_eq!(a.observe(&m, i, z), b.observe(&m, i, z), "look {k}");
        }
        assert!(a.cells[3].looks > 600);
        for (x, y) in a.cells.iter().zip(&b.cells) {
            assert_eq!(
                (x.planned.to_bits(), x.counts()),
                (y.planned.to_bits(), y.counts())
            );
            assert_eq!(x.state & CONFIRMATION, y.state & CONFIRMATION);
        }
        assert_eq!(a.sum_p.to_bits(), b.sum_p.to_bits());
        assert_eq!(a.sum_chi.to_bits(), b.sum_chi.to_bits());
    }

    #[test]
    fn chi_from_bits_equals_the_power() {
        for k in [
            0u16,
            1,
            2,
            100,
            1021,
            1022,
            1023,
            1074,
            1075,
            2000,
            2001,
            u16::MAX,
        ] {
            assert_eq!(
                half_power(k, halves()),
                0.5f64.powi((k as i32).min(2000)),
                "0.5^{k}"
            );
        }
    }

    #[test]
    fn chi_halves_per_look_and_sums_track() {
        let m = model();
        let mut b = Belief::new(Arc::new(vec![log_odds(0.01); 4]), &m);
        assert_eq!(b.uncertainty(), 1.0);
        b.observe(&m, 0, false);
        b.observe(&m, 0, false);
        b.observe(&m, 1, false);
        assert_eq!(b.chi(0), 0.25);
        assert_eq!(b.uncertainty(), (0.25 + 0.5 + 1.0 + 1.0) / 4.0);
        assert_eq!(b.coverage(), 0.5);
        assert_eq!(b.repeated_looks(), 1);
        let direct: f64 = (0..b.len()).map(|i| b.revenue().p(i)).sum();
        assert!((b.residual_probability() - direct / 0.04).abs() < 1e-12);
    }

    #[test]
    fn observations_commute_bit_for_bit() {
        let m = model();
        let prior = Arc::new(vec![log_odds(0.2); 3]);
        let looks = [
            (0, true),
            (1, false),
            (0, false),
            (2, true),
            (0, true),
            (1, false),
        ];
        let mut a = Belief::new(prior.clone(), &m);
        let mut b = Belief::new(prior, &m);
        for &(i, z) in &looks {
            a.observe(&m, i, z);
        }
        for &(i, z) in looks.iter().rev() {
            b.observe(&m, i, z);
        }
        assert!(a.same_maps(&b));
    }

    /// Three cells of 10 m, a current of 5 m/s, dt 1 s, closed edges: each
    /// step half of a cell's mass moves one cell east (the east edge keeps
    /// its own).
    fn three_cells() -> crate::engine::drift::Transport {
        use crate::engine::drift::{Drift, Transport};
        let d = Drift {
            current: (5.0, 0.0),
            field: None,
            diffusion: 0.0,
            believed: true,
            prior_age: 0.0,
        };
        Transport::new(
            &crate::engine::grid::Grid::new(30.0, 10.0, 10.0),
            &d,
            1.0,
            None,
        )
    }

    #[test]
    fn pos_of_a_target_drifting_over_three_cells_by_hand() {
        let t = three_cells();
        assert_eq!(t.substeps(), 1);
        let mut pos = Pos::moving(vec![0.2, 0.6, 0.2], 0.8);
        let mut scratch = Vec::new();
        // Step 1: q = [0.1, 0.4, 0.5]; a look at cell 1 detects 0.32.
        pos.drift(&t, &mut scratch);
        pos.look(1, 0);
        assert!((pos.value() - 0.32).abs() < 1e-12, "{}", pos.value());
        // Step 2: q = [0.05, 0.09, 0.54]; a look at cell 2 detects 0.432.
        pos.drift(&t, &mut scratch);
        pos.look(2, 0);
        assert!((pos.value() - 0.752).abs() < 1e-12, "{}", pos.value());
        // Without drift the same two looks would have found 0.48 + 0.16.
        let mut still = Pos::moving(vec![0.2, 0.6, 0.2], 0.8);
        still.look(1, 0);
        still.look(2, 0);
        assert!((still.value() - 0.64).abs() < 1e-12);
    }

    #[test]
    fn a_predicting_map_moves_its_mass_and_its_looks_still_commute() {
        let m = model();
        let t = three_cells();
        let prior = Arc::new([0.2, 0.6, 0.2].map(log_odds).to_vec());
        let mut a = Belief::new(prior.clone(), &m);
        let mut scratch = Vec::new();
        a.predict(&m, &t, &mut scratch);
        let p: Vec<f64> = (0..3).map(|i| a.probability(&m, i)).collect();
        for (x, y) in p.iter().zip([0.1, 0.4, 0.5]) {
            assert!((x - y).abs() < 1e-12, "{p:?}");
        }
        assert!((a.residual_probability() - 1.0).abs() < 1e-12);
        // chi as a concentration: the unsearched water keeps chi = 1.
        assert_eq!(a.uncertainty(), 1.0);
        // Looks after the prediction: eq. 5 from the carried p, in any
        // order, bit for bit.
        let mut b = a.clone();
        a.observe(&m, 1, false);
        a.observe(&m, 1, true);
        b.observe(&m, 1, true);
        b.observe(&m, 1, false);
        assert!(a.same_maps(&b));
        let q = m.eq5(m.eq5(0.4, false), true);
        assert!((a.probability(&m, 1) - q).abs() < 1e-12);
        assert_eq!(a.chi(1), 0.25);
        // The searched cell's chi flows east with its water.
        a.predict(&m, &t, &mut scratch);
        let chi: Vec<f64> = (0..a.len()).map(|i| a.chi(i)).collect();
        assert_eq!(chi[0], 1.0);
        assert!((chi[1] - (0.5 * 0.25 + 0.5 * 1.0)).abs() < 1e-12, "{chi:?}");
    }

    #[test]
    fn a_detection_of_a_drifting_target_holds_its_neighbours_tentative() {
        let m = model().with_tentative_weight(10.0);
        let prior = Arc::new([0.01, 0.3, 0.01].map(log_odds).to_vec());
        let hit = m.eq5(0.3, true);
        // Drift-free: a detection leaves its neighbours plain.
        let mut still = Belief::new(prior.clone(), &m);
        still.observe(&m, 1, true);
        assert_eq!(still.revenue().p(0), still.probability(&m, 0));
        assert!(!still.is_tentative(&m, 0) && still.is_tentative(&m, 1));
        // Drifting, not predicting: the neighbours (their neighbourhood
        // holds 0.01 + 0.9997 + 0.01) are weighted; p and sums unchanged.
        let mut frozen = Belief::new(prior.clone(), &m);
        frozen.confirm_near(3);
        frozen.observe(&m, 1, true);
        for i in [0, 2] {
            assert_eq!(frozen.probability(&m, i), still.probability(&m, i));
            assert_eq!(frozen.revenue().p(i), 10.0 * frozen.probability(&m, i));
            assert!(frozen.is_tentative(&m, i));
        }
        assert_eq!(frozen.residual_probability(), still.residual_probability());
        // Predicting: half of each cell's mass moves east, so the detected
        // cell keeps 0.5 * 0.9997 + 0.005 and cell 2 0.5 * 0.9997 + 0.01:
        // neither is at delta_P, but cells 1 and 2 hold the detection's
        // mass in their neighbourhoods; cell 0's holds 0.51.
        let t = three_cells();
        let mut scratch = Vec::new();
        let mut a = Belief::new(prior, &m);
        a.confirm_near(3);
        a.observe(&m, 1, true);
        a.predict(&m, &t, &mut scratch);
        let p: Vec<f64> = (0..3).map(|i| a.probability(&m, i)).collect();
        let want = [0.005, 0.5 * hit + 0.005, 0.5 * hit + 0.01];
        for (x, y) in p.iter().zip(want) {
            assert!((x - y).abs() < 1e-12, "{p:?}");
        }
        assert_eq!(a.revenue().p(0), p[0]);
        assert!(!a.is_tentative(&m, 0));
        for i in [1, 2] {
            assert!(p[i] < m.delta_p && a.is_tentative(&m, i));
            assert_eq!(a.revenue().p(i), 10.0 * p[i]);
        }
        // Misses that explain the detection drain the mass and end it.
        for i in [1, 2] {
            a.observe(&m, i, false);
            a.observe(&m, i, false);
        }
        a.predict(&m, &t, &mut scratch);
        for i in 0..3 {
            assert!(!a.is_tentative(&m, i), "cell {i}");
            assert_eq!(a.revenue().p(i), a.probability(&m, i));
        }
    }

    #[test]
    fn every_change_of_a_planner_value_is_recorded() {
        // A 6 x 4 map: the floor (the memoised common cells) and a blob;
        // misses (the fast path), detections (tentative, confirmed), a
        // detection's neighbourhood (drifting targets), a new prior.
        let m = model();
        let prior: Vec<f64> = (0..24)
            .map(|i| log_odds(if i == 9 || i == 10 { 0.3 } else { 0.01 }))
            .collect();
        let mut b = Belief::new(Arc::new(prior.clone()), &m);
        b.confirm_near(6);
        assert_eq!(
            b.take_changed(),
            None,
            "nothing recorded before the first take"
        );
        let values =
            |b: &Belief| -> Vec<u64> { (0..b.len()).map(|i| b.revenue().p(i).to_bits()).collect() };
        let check = |b: &mut Belief, before: Vec<u64>, what: &str| {
            let after = values(b);
            let bits = b.take_changed().expect("recording");
            for i in 0..b.len() {
                if before[i] != after[i] {
                    assert!(
                        bits[i / 64] >> (i % 64) & 1 == 1,
                        "{what}: cell {i} not recorded"
                    );
                }
            }
            assert!(before != after, "{what}: the case changes some value");
        };
        let before = values(&b);
        b.observe(&m, 0, false);
        b.observe(&m, 1, false);
        check(&mut b, before, "misses");
        let before = values(&b);
        b.observe(&m, 9, true);
        check(&mut b, before, "a first detection and its neighbourhood");
        let before = values(&b);
        b.observe(&m, 9, true);
        check(&mut b, before, "a confirmation");
        let before = values(&b);
        let mut other = prior;
        other[20] = log_odds(0.5);
        b.set_prior(&m, Arc::new(other));
        check(&mut b, before, "a new prior");
        // Nothing changed since: nothing recorded.
        assert!(b.take_changed().unwrap().iter().all(|&w| w == 0));
        // A copy's consumer has no sums of it: it starts from the whole map.
        let mut copy = b.clone();
        assert_eq!(copy.take_changed(), None);
    }

    #[test]
    fn zero_false_alarm_rate_is_supported() {
        let m = SensorModel::new(0.8, 0.0, 0.8, 1);
        assert_eq!(m.posterior(log_odds(0.01), 1, 1), 1.0);
        assert_eq!(m.posterior(log_odds(0.01), 3, 1), 1.0);
        assert!(m.posterior(log_odds(0.01), 3, 0) < 0.01);
    }
}
