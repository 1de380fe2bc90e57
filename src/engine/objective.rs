//! What an action sequence is worth to one UAV: the decision problem of
//! eqs. 11-13 with the constraints of section V.B (model spec 5.1, 5.2).
//!
//! A [`Problem`] is built from one UAV's own knowledge at one decision and
//! says what a sequence `U = (u_0 .. u_{m-1})` is worth; solvers (in
//! `solver/`) only search. Two ways in:
//!
//! - [`Problem::advance`] / [`Problem::retreat`]: one predicted step at a
//!   time, adding and removing that step's coverage, for depth-first search;
//! - [`Problem::evaluate`]: a whole sequence (the genetic algorithm).
//!
//! **In-sequence overlap.** A cell that an earlier predicted step of the
//! same sequence — or the current position's footprint, which has just been
//! sensed — already covers counts once, not again (the authors' published
//! rule, spec 11). That makes a step's revenue the sum over the cells it
//! *adds*, which [`JumpTable::added`] lists as row spans, checked against a
//! per-cell coverage counter. Hovering is thereby paid nothing.
//!
//! Per predicted state `J = a J_P + b J_E + c J_C` with `a = w1 kw1`,
//! `b = w2 kw2`, `c = w3 kw3` (eqs. 13, 26): `J_P`, `J_E` over the added
//! cells of `(1 - zeta) p` and `chi` (eqs. 2, 6), `J_C = 1 - |F_i|` (eq. 7)
//! against the other UAVs' positions predicted for that step.
//!
//! A sequence is infeasible when a predicted cell leaves the area less the
//! border margin, or a predicted cell or the segment to it comes within the
//! safety margin of a known denied area at that time. Infeasible sequences
//! rank below every feasible one (the paper's `J^ < 0`).

use super::area::Clearance;
use super::belief::Revenue;
use super::grid::Grid;
use super::motion::Pose;
use super::potential::Field;
use super::sensor::{JumpTable, Span, slot};
use super::threat::Obstacle;

/// Eq. 7's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repulsion {
    pub k: f64,
    pub mu: f64,
    pub d_max: f64,
}

impl Repulsion {
    /// `J_C = 1 - |F_i|` at `p` against the others at `others` (eq. 7).
    pub fn revenue(&self, p: (f64, f64), others: &[(f64, f64)]) -> f64 {
        let (mut fx, mut fy) = (0.0, 0.0);
        for &o in others {
            let (dx, dy) = (p.0 - o.0, p.1 - o.1);
            let d = crate::engine::threat::hypot(dx, dy);
            if d <= self.d_max {
                let f = self.k * (-self.mu * d).exp();
                if d > 0.0 {
                    fx += f * dx / d;
                    fy += f * dy / d;
                } else {
                    // Same spot: the direction is undefined; the magnitude
                    // still repels.
                    fx += f;
                }
            }
        }
        1.0 - crate::engine::threat::hypot(fx, fy)
    }
}

/// What a predicted state earns besides repulsion.
pub enum Reward<'a> {
    /// Eqs. 2 and 6 over a footprint (rotor search, fixed-wing loiter).
    Search {
        /// `(1 - zeta) p` and `chi` per grid cell.
        revenue: Revenue<'a>,
        /// Footprints of the scored footprint at the decision's `j`.
        table: &'a JumpTable,
        /// Cells the current footprint covers (offsets from the UAV's cell).
        current: &'a [(i32, i32)],
    },
    /// Age-of-information relay (spec 8): for each rotor `(position at
    /// each predicted step, weight, link range)`.
    Relay { rotors: &'a [RelayPeer] },
    /// A baseline route's leg (`engine::baseline`): a state earns minus
    /// its distance to `goal` and minus its distance from the line from
    /// `from` to `goal`, in cells.
    Track {
        goal: (f64, f64),
        from: Option<(f64, f64)>,
    },
    /// HEDAC (`engine::potential`): a state earns `scale` times the
    /// potential at its cell.
    Potential { field: &'a Field, scale: f64 },
    /// Nothing to gain (a searcher without a footprint).
    Nothing,
}

/// The guided MPC's long-range term: every predicted state earns
/// `weight` times the potential at its cell, on top of eq. 13.
#[derive(Clone, Copy)]
pub struct Guide<'a> {
    pub field: &'a Field,
    pub weight: f64,
}

/// A rotor as the relay objective sees it.
pub struct RelayPeer {
    /// Predicted position for steps `1..=m`.
    pub path: Vec<(f64, f64)>,
    /// Seconds of information waiting to move to or from it.
    pub staleness: f64,
    /// Distance within which a link exists either way.
    pub range: f64,
}

/// Distance over which the relay reward fades beyond link range, metres.
pub const RELAY_FADE: f64 = 300.0;

/// How far a move keeps from the constraints, metres, negative when
/// violated ([`Problem::clearance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Room {
    /// From a violation: leaving the area (a cell centre's distance to its
    /// edge) or entering a denied area as it is.
    pub hard: f64,
    /// From what planning keeps clear: the border cells and the denied
    /// areas grown by the safety margin.
    pub soft: f64,
}

/// A node of the decision tree: where the UAV is after some steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Node {
    pub cx: i32,
    pub cy: i32,
    pub n: i32,
}

/// One UAV's decision problem.
pub struct Problem<'a> {
    pub grid: &'a Grid,
    pub start: Pose,
    /// Horizon `m`.
    pub m: usize,
    /// `[a, b, c]`: effective weights of `J_P`, `J_E`, `J_C`.
    pub weights: [f64; 3],
    pub reward: Reward<'a>,
    /// Ring offsets at the decision's `j`, by slot.
    pub offsets: &'a [(i32, i32)],
    /// Unit heading vectors of the ring cells, by slot.
    pub directions: &'a [(f64, f64)],
    pub repulsion: Repulsion,
    /// Other UAVs' predicted positions for steps `1..=m` (index `q - 1`).
    pub others: &'a [Vec<(f64, f64)>],
    /// Right of way: the predicted cells, at steps `1..=m` (index `q -
    /// 1`), of lower-numbered UAVs in its altitude band last seen in this
    /// vehicle's own cell, which it may not enter at that step. Without it
    /// two UAVs in one cell with one heading and one map plan alike and
    /// fly as one for good (eq. 7's repulsion is nearly flat over a cell);
    /// with it the higher-numbered one gives way. Empty: none.
    pub yields: &'a [Vec<(i32, i32)>],
    /// Known denied areas at steps `1..=m` (index `q - 1`).
    pub threats: &'a [Vec<Obstacle>],
    /// Safety margin around denied areas, metres.
    pub margin: f64,
    /// Cells kept clear of the area's edge.
    pub border: i32,
    /// Where the vehicle may fly on an outlined area (`engine::area`):
    /// the border is then kept from the outline's edges and holes too.
    /// `None`: the rectangle.
    pub area: Option<&'a Clearance>,
    /// The terminal constraint's circles; `None` leaves it out.
    pub orbit: Option<Orbit<'a>>,
    /// The long-range term of the guided MPC; `None` is the paper's MPC.
    pub guide: Option<Guide<'a>>,
}

/// Full circles at the vehicle's smallest `j`, for the terminal constraint.
pub struct Orbit<'a> {
    /// For each ring slot at the decision's `j`, the slot at `j_min` of the
    /// same heading (eq. 21).
    pub start: Vec<usize>,
    /// For each slot at `j_min`, the full circle turning one way and the
    /// other.
    pub paths: &'a [[OrbitPath; 2]],
    /// How long flying a circle takes, s: a moving denied area must stay
    /// clear by what it can cover meanwhile.
    pub seconds: f64,
}

/// A full circle on the jump grid, as offsets from its first cell.
#[derive(Clone, Debug)]
pub struct OrbitPath {
    pub cells: Vec<(i32, i32)>,
    /// `(min dx, max dx, min dy, max dy)`.
    pub bbox: (i32, i32, i32, i32),
    /// Largest distance of a cell from the first, metres.
    pub extent: f64,
}

/// The circles flown at jump value `j` from every ring heading: `8 j`
/// steps of `u = +1` and of `u = -1`, as cumulative cell offsets.
pub fn orbits(j: i32, cell: f64) -> Vec<[OrbitPath; 2]> {
    use super::motion::{ring_offset, wrap_ring};
    ((-4 * j + 1)..=(4 * j))
        .map(|n0| {
            [1, -1].map(|u| {
                let (mut n, mut x, mut y) = (n0, 0, 0);
                let cells: Vec<(i32, i32)> = (0..8 * j)
                    .map(|_| {
                        n = wrap_ring(j, n + u);
                        let (dx, dy) = ring_offset(j, n);
                        x += dx;
                        y += dy;
                        (x, y)
                    })
                    .collect();
                let bbox = cells.iter().fold((0, 0, 0, 0), |b, &(x, y)| {
                    (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y))
                });
                let extent = cells
                    .iter()
                    .map(|&(x, y)| crate::engine::threat::hypot(x as f64, y as f64) * cell)
                    .fold(0.0, f64::max);
                OrbitPath {
                    cells,
                    bbox,
                    extent,
                }
            })
        })
        .collect()
}

/// Rows of the window [`Problem::fill_window`] asks the memory for ahead
/// of the one it reads.
const AHEAD: i32 = 4;

/// Reusable per-cell coverage counters (one per grid cell), and the
/// relaxed pass's window.
#[derive(Clone, Debug, Default)]
pub struct Coverage {
    counts: Vec<u8>,
    window: Window,
}

/// Every cell's relaxed revenue `w1 p + w2 chi` over the box of cells a
/// decision's steps after the first can add ([`Problem::fill_window`]),
/// row-major: the relaxed pass reads each cell many times (the distinct
/// states' steps overlap), and reads it here, made once, contiguous.
#[derive(Clone, Debug, Default)]
struct Window {
    x0: i32,
    y0: i32,
    width: i32,
    values: Vec<f64>,
}

impl Coverage {
    fn ensure(&mut self, len: usize) {
        if self.counts.len() != len {
            self.counts = vec![0; len];
        }
    }
}

impl<'a> Problem<'a> {
    /// The root node.
    pub fn root(&self) -> Node {
        Node {
            cx: self.start.cx,
            cy: self.start.cy,
            n: self.start.n,
        }
    }

    /// The node after action `u` (eqs. 22, 24), without feasibility.
    #[inline]
    pub fn child(&self, node: Node, u: i8) -> Node {
        let j = self.start.j;
        let mut n = node.n + u as i32;
        if n > 4 * j {
            n -= 8 * j;
        } else if n <= -4 * j {
            n += 8 * j;
        }
        let (dx, dy) = self.offsets[slot(j, n)];
        Node {
            cx: node.cx + dx,
            cy: node.cy + dy,
            n,
        }
    }

    /// True when moving from `from` to `to` at step `q` (1-based) keeps every
    /// constraint.
    pub fn feasible(&self, q: usize, from: Node, to: Node) -> bool {
        let b = self.border;
        if to.cx < b || to.cy < b || to.cx >= self.grid.nx - b || to.cy >= self.grid.ny - b {
            return false;
        }
        if self
            .yields
            .get(q - 1)
            .is_some_and(|cells| cells.contains(&(to.cx, to.cy)))
        {
            return false;
        }
        if let Some(area) = self.area
            && !area.allows_move(self.grid, (from.cx, from.cy), (to.cx, to.cy), b)
        {
            return false;
        }
        let threats = &self.threats[q - 1];
        if q == self.m && !self.terminal_safe(to) {
            return false;
        }
        if threats.is_empty() {
            return true;
        }
        let a = self.grid.centre(from.cx, from.cy);
        let c = self.grid.centre(to.cx, to.cy);
        threats.iter().all(|t| t.segment_clear(a, c, self.margin))
    }

    /// The terminal constraint: from the last predicted state the vehicle
    /// must be able to fly a full circle at its smallest `j` — the ring
    /// walked with `u = +1` (or `-1`) every step, `8 j_min` steps — without
    /// leaving the area less the border margin or coming within the margin
    /// of a known denied area. From such a state it can always keep flying
    /// safely, so a plan never ends in a trap. This matters for the
    /// fixed-wing (`j_min = 5`, a circle of about 300 m); for rotors it is
    /// the ring of cells around the last one.
    fn terminal_safe(&self, at: Node) -> bool {
        let Some(orbit) = &self.orbit else {
            return true;
        };
        let start = orbit.start[slot(self.start.j, at.n)];
        let b = self.border;
        let threats = &self.threats[self.m - 1];
        let leaf = self.grid.centre(at.cx, at.cy);
        orbit.paths[start].iter().any(|path| {
            let (x0, x1, y0, y1) = path.bbox;
            if at.cx + x0 < b
                || at.cy + y0 < b
                || at.cx + x1 >= self.grid.nx - b
                || at.cy + y1 >= self.grid.ny - b
            {
                return false;
            }
            if let Some(area) = self.area
                && !area.allows_all(self.grid, (at.cx, at.cy), &path.cells, path.bbox, b)
            {
                return false;
            }
            threats.iter().all(|t| {
                let margin = self.margin + t.speed * orbit.seconds;
                // The whole circle lies within `extent` of the last cell.
                t.point_clear(leaf, margin + path.extent)
                    || path.cells.iter().all(|&(dx, dy)| {
                        t.point_clear(self.grid.centre(at.cx + dx, at.cy + dy), margin)
                    })
            })
        })
    }

    /// How far the move keeps from the constraints, metres (negative when
    /// violated): what the fallback maximises when nothing is feasible.
    pub fn clearance(&self, q: usize, from: Node, to: Node) -> Room {
        let r = self.grid.cell;
        let b = self.border as f64;
        // Cells to the rectangle's edge from the cell's centre.
        let edge = [
            to.cx as f64 + 0.5,
            to.cy as f64 + 0.5,
            self.grid.nx as f64 - 0.5 - to.cx as f64,
            self.grid.ny as f64 - 0.5 - to.cy as f64,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        // On an outlined area, the distance to where it may not fly
        // (`at` counts 1 on an allowed cell beside a forbidden one).
        let edge = match self.area {
            Some(area) => edge.min(area.at(self.grid, to.cx, to.cy) as f64 - 0.5),
            None => edge,
        };
        let a = self.grid.centre(from.cx, from.cy);
        let c = self.grid.centre(to.cx, to.cy);
        let threat = self.threats[q - 1]
            .iter()
            .map(|t| t.shape.segment_distance(a, c))
            .fold(f64::INFINITY, f64::min);
        Room {
            hard: (edge * r).min(threat),
            soft: ((edge - 0.5 - b) * r).min(threat - self.margin),
        }
    }

    fn spans_for(&self, table: &'a JumpTable, q: usize, from: Node, u: i8, to: Node) -> &'a [Span] {
        if q == 1 {
            &table.spans[slot(self.start.j, to.n)]
        } else {
            &table.added[slot(self.start.j, from.n)][(u + 1) as usize]
        }
    }

    /// Prepares the coverage counters: the current footprint counts as
    /// covered. Call once per decision before `advance`.
    pub fn begin(&self, cov: &mut Coverage) {
        cov.ensure(self.grid.len());
        if let Reward::Search { current, .. } = &self.reward {
            for &(dx, dy) in current.iter() {
                let (x, y) = (self.start.cx + dx, self.start.cy + dy);
                if self.grid.contains(x, y) {
                    cov.counts[self.grid.index(x, y)] += 1;
                }
            }
        }
    }

    /// Undoes [`Problem::begin`].
    pub fn end(&self, cov: &mut Coverage) {
        if let Reward::Search { current, .. } = &self.reward {
            for &(dx, dy) in current.iter() {
                let (x, y) = (self.start.cx + dx, self.start.cy + dy);
                if self.grid.contains(x, y) {
                    cov.counts[self.grid.index(x, y)] -= 1;
                }
            }
        }
    }

    /// Walks the spans of a step clipped to the grid, calling `f` with each
    /// run's first index and length.
    #[inline]
    fn for_runs(&self, spans: &[Span], at: Node, mut f: impl FnMut(usize, usize)) {
        let nx = self.grid.nx as usize;
        self.for_rows(spans, at, |x, y, len| f(y as usize * nx + x as usize, len));
    }

    /// [`Problem::for_runs`] with each run's first cell as `(x, y)`.
    #[inline]
    fn for_rows(&self, spans: &[Span], at: Node, mut f: impl FnMut(i32, i32, usize)) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        for s in spans {
            let y = at.cy + s.dy;
            if y < 0 || y >= ny {
                continue;
            }
            let x0 = (at.cx + s.dx).max(0);
            let x1 = (at.cx + s.dx + s.len as i32).min(nx);
            if x0 < x1 {
                f(x0, y, (x1 - x0) as usize);
            }
        }
    }

    /// Makes the window the relaxed steps after the first read
    /// ([`Problem::peek_feasible`]): each cell's `w1 p + w2 chi`, the same
    /// product and sum as the step's own loop, over the grid's part of the
    /// box around `nodes` (the steps' destinations) that their added
    /// spans reach. Call after [`Problem::begin`], before those peeks.
    pub fn fill_window(&self, cov: &mut Coverage, nodes: impl Iterator<Item = Node>) {
        let Reward::Search { revenue, table, .. } = &self.reward else {
            return;
        };
        let mut bounds = [i32::MAX, i32::MIN, i32::MAX, i32::MIN];
        for n in nodes {
            bounds = [
                bounds[0].min(n.cx),
                bounds[1].max(n.cx),
                bounds[2].min(n.cy),
                bounds[3].max(n.cy),
            ];
        }
        let w = &mut cov.window;
        w.values.clear();
        let [dx0, dx1, dy0, dy1] = table.added_reach;
        let x0 = bounds[0].saturating_add(dx0).max(0);
        let x1 = bounds[1].saturating_add(dx1).min(self.grid.nx);
        let y0 = bounds[2].saturating_add(dy0).max(0);
        let y1 = bounds[3].saturating_add(dy1).min(self.grid.ny);
        // No state past the first step (or no added cell): nothing to read.
        if x0 >= x1 || y0 >= y1 {
            (w.x0, w.y0, w.width) = (0, 0, 0);
            return;
        }
        (w.x0, w.y0, w.width) = (x0, y0, x1 - x0);
        let [a, b, _] = self.weights;
        let nx = self.grid.nx as usize;
        // Each row starts a new stream of memory: ask for it rows ahead.
        for y in y0..(y0 + AHEAD).min(y1) {
            revenue.prefetch(y as usize * nx + x0 as usize);
        }
        for y in y0..y1 {
            let start = y as usize * nx + x0 as usize;
            if y + AHEAD < y1 {
                revenue.prefetch(start + AHEAD as usize * nx);
            }
            revenue.each(start, w.width as usize, |_, p, chi| {
                w.values.push(a * p + b * chi)
            });
        }
    }

    /// Revenue of a step already known to be [`Problem::feasible`], without
    /// applying it. `relaxed` ignores the coverage of steps before the
    /// previous one (every added cell counts), which can only overestimate:
    /// the search's upper bounds. Step 1 is always exact (against the
    /// current footprint).
    pub fn peek_feasible(
        &self,
        cov: &Coverage,
        q: usize,
        from: Node,
        u: i8,
        to: Node,
        relaxed: bool,
    ) -> f64 {
        let [a, b, c] = self.weights;
        let mut gain = 0.0;
        match &self.reward {
            Reward::Search { revenue, table, .. } => {
                let spans = self.spans_for(table, q, from, u, to);
                let counts = &cov.counts;
                if q == 1 || !relaxed {
                    self.for_runs(spans, to, |start, len| {
                        let seen = &counts[start..start + len];
                        revenue.each(start, len, |k, p, chi| {
                            gain += ((seen[k] == 0) as u8 as f64) * (a * p + b * chi);
                        });
                    });
                } else {
                    // The same values summed in the same order, from the
                    // window ([`Problem::fill_window`]).
                    let w = &cov.window;
                    self.for_rows(spans, to, |x, y, len| {
                        let at = ((y - w.y0) * w.width + (x - w.x0)) as usize;
                        for v in &w.values[at..at + len] {
                            gain += v;
                        }
                    });
                }
            }
            // The other rewards do not read coverage.
            _ => return self.uncovered_gain(q, to),
        }
        if c != 0.0 {
            gain += c * self.repulsion_at(q, to);
        }
        self.guided(to, gain)
    }

    /// A step's `gain` with the guided term: the potential at the
    /// predicted state, weighted. Without a guide, `gain` itself (nothing
    /// added, so the paper's MPC stays bit for bit).
    #[inline]
    fn guided(&self, to: Node, gain: f64) -> f64 {
        match &self.guide {
            Some(g) => {
                let (x, y) = self.grid.centre(to.cx, to.cy);
                gain + g.weight * g.field.at(x, y)
            }
            _ => gain,
        }
    }

    fn repulsion_at(&self, q: usize, to: Node) -> f64 {
        let others = &self.others[q - 1];
        if others.is_empty() {
            1.0
        } else {
            self.repulsion
                .revenue(self.grid.centre(to.cx, to.cy), others)
        }
    }

    /// Revenue of a step for rewards that do not read coverage.
    fn uncovered_gain(&self, q: usize, to: Node) -> f64 {
        let [a, _, c] = self.weights;
        let mut gain = 0.0;
        if let Reward::Track { goal, from } = &self.reward {
            let p = self.grid.centre(to.cx, to.cy);
            let off = from.map_or(0.0, |a| crate::engine::baseline::cross_track(p, a, *goal));
            gain -=
                (crate::engine::threat::hypot(p.0 - goal.0, p.1 - goal.1) + off) / self.grid.cell;
        }
        if let Reward::Relay { rotors } = &self.reward {
            let p = self.grid.centre(to.cx, to.cy);
            for r in rotors.iter() {
                let o = r.path[q - 1];
                let d = crate::engine::threat::hypot(p.0 - o.0, p.1 - o.1);
                let reach = if d <= r.range {
                    1.0
                } else {
                    (-(d - r.range) / RELAY_FADE).exp()
                };
                gain += a * r.staleness * reach;
            }
        }
        if let Reward::Potential { field, scale } = &self.reward {
            let (x, y) = self.grid.centre(to.cx, to.cy);
            gain += a * scale * field.at(x, y);
        }
        gain + if c != 0.0 {
            c * self.repulsion_at(q, to)
        } else {
            0.0
        }
    }

    /// Revenue of the step to `to` (step `q`, 1-based, by action `u` from
    /// `from`), applying its coverage. `None` (and nothing applied) when the
    /// step is infeasible.
    #[inline]
    pub fn advance(
        &self,
        cov: &mut Coverage,
        q: usize,
        from: Node,
        u: i8,
        to: Node,
    ) -> Option<f64> {
        if !self.feasible(q, from, to) {
            return None;
        }
        let [a, b, c] = self.weights;
        let Reward::Search { revenue, table, .. } = &self.reward else {
            return Some(self.uncovered_gain(q, to));
        };
        let mut gain = 0.0;
        let spans = self.spans_for(table, q, from, u, to);
        let counts = &mut cov.counts;
        self.for_runs(spans, to, |start, len| {
            let cnt = &mut counts[start..start + len];
            let mut s = 0.0;
            // Branch-free: whether a cell was already covered in this
            // sequence is unpredictable.
            revenue.each(start, len, |k, p, chi| {
                let fresh = (cnt[k] == 0) as u8 as f64;
                s += fresh * (a * p + b * chi);
                cnt[k] += 1;
            });
            gain += s;
        });
        if c != 0.0 {
            gain += c * self.repulsion_at(q, to);
        }
        Some(self.guided(to, gain))
    }

    /// Undoes a successful [`Problem::advance`] with the same arguments.
    #[inline]
    pub fn retreat(&self, cov: &mut Coverage, q: usize, from: Node, u: i8, to: Node) {
        if let Reward::Search { table, .. } = &self.reward {
            let spans = self.spans_for(table, q, from, u, to);
            let counts = &mut cov.counts;
            self.for_runs(spans, to, |start, len| {
                for k in &mut counts[start..start + len] {
                    *k -= 1;
                }
            });
        }
    }

    /// Value of a whole sequence, `None` when infeasible. Leaves `cov` as it
    /// found it; call between [`Problem::begin`] and [`Problem::end`].
    pub fn evaluate(&self, cov: &mut Coverage, seq: &[i8]) -> Option<f64> {
        let mut path = [self.root(); 13];
        let mut total = 0.0;
        let mut done = 0;
        let mut ok = true;
        for (i, &u) in seq.iter().enumerate() {
            let next = self.child(path[i], u);
            match self.advance(cov, i + 1, path[i], u, next) {
                Some(g) => {
                    total += g;
                    path[i + 1] = next;
                    done = i + 1;
                }
                None => {
                    ok = false;
                    break;
                }
            }
        }
        for i in (0..done).rev() {
            self.retreat(cov, i + 1, path[i], seq[i], path[i + 1]);
        }
        ok.then_some(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq7_by_hand() {
        let r = Repulsion {
            k: 10.0,
            mu: 6e-3,
            d_max: 200.0,
        };
        // Alone: J_C = 1.
        assert_eq!(r.revenue((0.0, 0.0), &[]), 1.0);
        // One UAV 100 m east: |F| = 10 e^-0.6 = 5.488116...
        let jc = r.revenue((0.0, 0.0), &[(100.0, 0.0)]);
        assert!((jc - (1.0 - 10.0 * (-0.6f64).exp())).abs() < 1e-12);
        // Two opposite UAVs at equal distance cancel.
        let jc = r.revenue((0.0, 0.0), &[(100.0, 0.0), (-100.0, 0.0)]);
        assert!((jc - 1.0).abs() < 1e-12);
        // Beyond D_max nothing.
        assert_eq!(r.revenue((0.0, 0.0), &[(201.0, 0.0)]), 1.0);
        // Two at right angles: |F| = sqrt 2 * 10 e^-0.6.
        let jc = r.revenue((0.0, 0.0), &[(100.0, 0.0), (0.0, 100.0)]);
        assert!((jc - (1.0 - 2f64.sqrt() * 10.0 * (-0.6f64).exp())).abs() < 1e-12);
    }
}
