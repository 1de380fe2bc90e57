//! The way home around the area's outline: distances to each place to
//! land over the cells a vehicle may fly in (its clearance on an outlined
//! area, the border margin kept), so that a lake, a town left out of the
//! area or a bay of its shore is flown around in the time home, not
//! crossed.
//!
//! [`homing::way_home`](super::homing::way_home) knows the denied areas,
//! not the outline: across a hole its way is the straight line. Here each
//! place has a distance field, computed on first use by Dijkstra over the
//! grid's nodes (a node is a cell, or a block of `b x b` cells on grids of
//! more than [`MAX_NODES`] cells or with many places, [`MAX_ENTRIES`]
//! over all their fields; free when a vehicle may be in any of its cells,
//! and standing at the free cell nearest its centre) with steps to the 16 neighbours of the 5 x 5 ring's lattice
//! directions (the 8 neighbours and the knight's moves, a knight's move
//! only when both nodes it passes are free), each costing the distance
//! between the nodes' centres. A path on those 16 directions is at most
//! `1 / cos(13.3 deg)`, 2.75 %, longer than the straight line it follows
//! ([`FIELD_SLACK`] covers it). A diagonal step needs only its two ends,
//! as a jump between diagonal cells does (and as
//! [`Clearance::parts`] joins them), so on a grid of one-cell nodes a
//! place no path reaches is in another part (with larger nodes a wall
//! thinner than a node may leak: the distance is then short, and the way
//! around the denied areas stands).
//!
//! The way itself follows the field down from the vehicle (any neighbour
//! on a shortest path), and keeps a corner only where the straight line
//! from the last corner would leave the clearance (sampled every half
//! cell, as a jump is): string pulling, which leaves a way whose length is
//! close to the shortest flight around the outline.
//!
//! Cost: a field is `4` bytes a node and one Dijkstra over the nodes
//! (the 250,000 nodes of a 1,000,000-cell grid: the unit test that builds
//! the grid's mask and one field takes 0.11 s in a release build), once
//! per place per altitude in a run; the way is built only when the field shows the outline lengthens
//! the way around the denied areas (see the stepper's `way_to`).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::OnceLock;

use super::area::Clearance;
use super::baseline::{Point, dist};
use super::grid::Grid;

/// The most nodes of a field: larger grids are blocked into `b x b` cells
/// a node.
pub const MAX_NODES: usize = 1 << 18;

/// The most entries of all of a clearance's fields together (4 bytes
/// each: 64 MiB): with many places, nodes are larger blocks.
pub const MAX_ENTRIES: usize = 1 << 24;

/// The share by which a path on the field's 16 directions may exceed the
/// straight line it stands for (2.75 %), rounded up.
pub const FIELD_SLACK: f64 = 0.03;

/// The 16 steps, and for a knight's move the two nodes it passes.
const STEPS: [(i32, i32); 16] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
    (2, 1),
    (2, -1),
    (-2, 1),
    (-2, -1),
    (1, 2),
    (1, -2),
    (-1, 2),
    (-1, -2),
];

/// The distance fields of one clearance, one per place to land, each
/// computed on first use.
#[derive(Debug)]
pub struct Fields {
    grid: Grid,
    clearance: std::sync::Arc<Clearance>,
    border: i32,
    /// Cells a node's side.
    block: i32,
    /// Nodes per row and per column.
    bx: i32,
    by: i32,
    /// Per node: a vehicle may be in one of its cells.
    free: Vec<bool>,
    /// Per free node, the cell that stands for it: of its free cells the
    /// one nearest the block's centre (the first on a tie), so that a way
    /// through nodes runs through cells a vehicle may be in.
    rep: Vec<u32>,
    /// Within how far of a place its nearest free nodes start the field.
    reach: f64,
    places: Vec<Point>,
    fields: Vec<OnceLock<Vec<f32>>>,
}

/// Dijkstra's queue entry: the smallest distance first, then the lowest
/// node (so ties settle in one order).
#[derive(PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Fields {
    /// The fields over where `clearance` allows a vehicle keeping `border`
    /// cells, to each of `places` (a field starts from the free nodes
    /// within `reach` metres of its place, plus a node's diagonal).
    pub fn new(
        grid: &Grid,
        clearance: std::sync::Arc<Clearance>,
        border: i32,
        places: Vec<Point>,
        reach: f64,
    ) -> Fields {
        let most = MAX_NODES.min(MAX_ENTRIES / places.len().max(1)).max(1);
        let block = ((grid.len() as f64 / most as f64).sqrt().ceil() as i32).max(1);
        let (bx, by) = ((grid.nx + block - 1) / block, (grid.ny + block - 1) / block);
        let mut free = vec![false; bx as usize * by as usize];
        let mut rep = vec![0u32; free.len()];
        let mut near = vec![i64::MAX; free.len()];
        // Twice a cell's offset from its block's centre, in cells.
        let off = |c: i32, count: i32| {
            let first = (c / block) * block;
            let last = (first + block).min(count) - 1;
            (2 * c - first - last) as i64
        };
        for cy in 0..grid.ny {
            for cx in 0..grid.nx {
                if clearance.allows(grid, cx, cy, border) {
                    let n = (cy / block) as usize * bx as usize + (cx / block) as usize;
                    free[n] = true;
                    let d = off(cx, grid.nx).pow(2) + off(cy, grid.ny).pow(2);
                    if d < near[n] {
                        near[n] = d;
                        rep[n] = grid.index(cx, cy) as u32;
                    }
                }
            }
        }
        let fields = places.iter().map(|_| OnceLock::new()).collect();
        Fields {
            grid: grid.clone(),
            clearance,
            border,
            block,
            bx,
            by,
            free,
            rep,
            reach: reach + block as f64 * grid.cell * std::f64::consts::SQRT_2,
            places,
            fields,
        }
    }

    /// The index of `place` among the fields' places.
    pub fn place(&self, place: Point) -> Option<usize> {
        self.places
            .iter()
            .position(|p| p.0.to_bits() == place.0.to_bits() && p.1.to_bits() == place.1.to_bits())
    }

    /// A node's side, metres.
    pub fn node_side(&self) -> f64 {
        self.block as f64 * self.grid.cell
    }

    fn node_of(&self, p: Point) -> Option<usize> {
        let (cx, cy) = self.grid.cell_of(p.0, p.1);
        if !self.grid.contains(cx, cy) {
            return None;
        }
        let n = (cy / self.block) as usize * self.bx as usize + (cx / self.block) as usize;
        self.free[n].then_some(n)
    }

    /// The centre of the cell that stands for free node `n`.
    fn centre(&self, n: usize) -> Point {
        self.grid.centre_of_index(self.rep[n] as usize)
    }

    /// The nodes one step from `n`, each with the step's length.
    fn neighbours(&self, n: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (x, y) = ((n % self.bx as usize) as i32, (n / self.bx as usize) as i32);
        let at = move |dx: i32, dy: i32| {
            let (qx, qy) = (x + dx, y + dy);
            (qx >= 0 && qy >= 0 && qx < self.bx && qy < self.by)
                .then(|| qy as usize * self.bx as usize + qx as usize)
                .filter(|&q| self.free[q])
        };
        let from = self.centre(n);
        STEPS.iter().filter_map(move |&(dx, dy)| {
            let q = at(dx, dy)?;
            if dx.abs() + dy.abs() == 3 {
                // A knight's move passes the orthogonal and the diagonal
                // node on its side.
                let (ox, oy) = if dx.abs() == 2 {
                    (dx / 2, 0)
                } else {
                    (0, dy / 2)
                };
                at(ox, oy)?;
                at(dx.signum(), dy.signum())?;
            }
            Some((q, dist(from, self.centre(q))))
        })
    }

    fn field(&self, k: usize) -> &[f32] {
        self.fields[k].get_or_init(|| {
            let mut d = vec![f64::INFINITY; self.free.len()];
            let mut queue = BinaryHeap::new();
            let place = self.places[k];
            // The free nodes near the place start the field at their
            // distance from it.
            let r = (self.reach / self.node_side()).ceil() as i32;
            let (cx, cy) = self.grid.cell_of(place.0, place.1);
            let (px, py) = (cx.div_euclid(self.block), cy.div_euclid(self.block));
            for qy in (py - r).max(0)..=(py + r).min(self.by - 1) {
                for qx in (px - r).max(0)..=(px + r).min(self.bx - 1) {
                    let q = qy as usize * self.bx as usize + qx as usize;
                    if !self.free[q] {
                        continue;
                    }
                    let s = dist(place, self.centre(q));
                    if s <= self.reach && s < d[q] {
                        d[q] = s;
                        queue.push(Entry(s, q));
                    }
                }
            }
            while let Some(Entry(s, n)) = queue.pop() {
                if s > d[n] {
                    continue;
                }
                for (q, step) in self.neighbours(n) {
                    let t = s + step;
                    if t < d[q] {
                        d[q] = t;
                        queue.push(Entry(t, q));
                    }
                }
            }
            // Summed in f64, kept in f32 (a millimetre in 10 km).
            d.into_iter().map(|v| v as f32).collect()
        })
    }

    /// The distance from `p` to place `k` over where the vehicle may fly
    /// (from `p`'s node), `None` when no path reaches it.
    pub fn distance(&self, k: usize, p: Point) -> Option<f64> {
        let n = self.node_of(p)?;
        Some(self.field(k)[n] as f64).filter(|d| d.is_finite())
    }

    /// True when the straight flight from `a` to `b` keeps to the cells
    /// the vehicle may be in, sampled every half cell.
    pub fn sight(&self, a: Point, b: Point) -> bool {
        let n = (2.0 * dist(a, b) / self.grid.cell).ceil().max(1.0) as usize;
        let mut k = 0;
        while k <= n {
            let t = k as f64 / n as f64;
            let (cx, cy) = self
                .grid
                .cell_of(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            let c = self.clearance.at(&self.grid, cx, cy) as i32;
            if c <= self.border {
                return false;
            }
            // Every cell within `c - border - 1` (Chebyshev) of this one
            // is allowed too, and `s` samples on lie within `s / 2 + 1`
            // cells of it (half a cell a sample, and one for where the
            // point sits in its cell): those need no look.
            k += 1 + 2 * (c - self.border - 2).max(0) as usize;
        }
        true
    }

    /// The way from `p` to place `k` around the outline: `p`, the corners,
    /// the place; `None` when no path reaches it.
    pub fn way(&self, k: usize, p: Point) -> Option<Vec<Point>> {
        let field = self.field(k);
        let mut n = self.node_of(p)?;
        if !field[n].is_finite() {
            return None;
        }
        // Down the field to a node it started from.
        let mut chain = vec![p];
        loop {
            let best = self
                .neighbours(n)
                .map(|(q, step)| (field[q] as f64 + step, q))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            // The minimum is the node's parent on a shortest path (no
            // neighbour gives less than the node's own distance); near
            // the place, where the field started, the walk goes on while
            // the distance falls.
            match best {
                Some((_, q)) if field[q] < field[n] => {
                    n = q;
                    chain.push(self.centre(q));
                }
                _ => break,
            }
        }
        chain.push(self.places[k]);
        // String pulling: a corner where the line from the last corner
        // would leave the clearance. The place itself may lie in the
        // border margin, within the field's reach of the last node: the
        // line to it is not tested.
        let last = chain.len() - 1;
        let mut points = vec![chain[0]];
        let mut anchor = 0;
        for k in 2..last {
            if !self.sight(chain[anchor], chain[k]) {
                anchor = k - 1;
                points.push(chain[anchor]);
            }
        }
        points.push(chain[last]);
        Some(points)
    }
}

/// The length of a polyline, metres.
pub fn length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| dist(w[0], w[1])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A clearance with `blocked` cells at 0 and every other cell at its
    /// Chebyshev distance to the nearest blocked cell or the grid's
    /// outside (as `AreaMask::clearance` keeps it): a breadth-first
    /// search over the 8 neighbours.
    fn clearance(grid: &Grid, blocked: impl Fn(i32, i32) -> bool) -> Arc<Clearance> {
        let mut cells = vec![u16::MAX; grid.len()];
        let mut queue = std::collections::VecDeque::new();
        for cy in 0..grid.ny {
            for cx in 0..grid.nx {
                let edge = cx == 0 || cy == 0 || cx == grid.nx - 1 || cy == grid.ny - 1;
                let k = grid.index(cx, cy);
                if blocked(cx, cy) {
                    cells[k] = 0;
                    queue.push_back((cx, cy));
                } else if edge {
                    cells[k] = 1;
                }
            }
        }
        for cy in 0..grid.ny {
            for cx in 0..grid.nx {
                if cells[grid.index(cx, cy)] == 1 {
                    queue.push_back((cx, cy));
                }
            }
        }
        while let Some((x, y)) = queue.pop_front() {
            let d = cells[grid.index(x, y)];
            for (dx, dy) in STEPS[..8].iter() {
                let (qx, qy) = (x + dx, y + dy);
                if grid.contains(qx, qy) && cells[grid.index(qx, qy)] > d + 1 {
                    cells[grid.index(qx, qy)] = d + 1;
                    queue.push_back((qx, qy));
                }
            }
        }
        Arc::new(Clearance { cells })
    }

    #[test]
    fn in_the_open_the_distance_is_the_straight_line_within_the_slack() {
        let grid = Grid::new(400.0, 400.0, 10.0);
        let home = (15.0, 15.0);
        let f = Fields::new(&grid, clearance(&grid, |_, _| false), 0, vec![home], 14.2);
        for p in [(395.0, 15.0), (395.0, 395.0), (205.0, 345.0), (105.0, 65.0)] {
            let d = f.distance(0, p).unwrap();
            let straight = dist(p, home);
            assert!(
                d >= straight - 1e-9 && d <= straight * (1.0 + FIELD_SLACK),
                "{p:?}: {d} against {straight}"
            );
            // In sight: the way is the straight line.
            assert_eq!(f.way(0, p).unwrap(), vec![p, home]);
        }
    }

    #[test]
    fn the_way_round_a_wall_bends_at_its_end() {
        // A wall of cells x = 20 for y >= 5 across a 400 x 400 m area of
        // 10 m cells: the only way from the east to the west is round its
        // foot, the cells below y = 50 m. By hand, from (305, 305) to
        // (105, 305) round the corner at about (205, 45): sqrt(100^2 +
        // 260^2) twice, 557.1 m, against 200 m straight.
        let grid = Grid::new(400.0, 400.0, 10.0);
        let f = Fields::new(
            &grid,
            clearance(&grid, |cx, cy| cx == 20 && cy >= 5),
            0,
            vec![(105.0, 305.0)],
            14.2,
        );
        let from = (305.0, 305.0);
        let d = f.distance(0, from).unwrap();
        let by_hand = 2.0 * 100f64.hypot(260.0);
        assert!(
            d >= by_hand - 15.0 && d <= by_hand * (1.0 + FIELD_SLACK),
            "{d}"
        );
        let way = f.way(0, from).unwrap();
        // Every leg in sight, every corner by the wall's foot.
        for w in way.windows(2) {
            assert!(f.sight(w[0], w[1]), "{way:?}");
        }
        for c in &way[1..way.len() - 1] {
            assert!(c.1 <= 65.0 && (c.0 - 205.0).abs() <= 20.0, "{way:?}");
        }
        let l = length(&way);
        assert!(l >= by_hand - 15.0 && l <= by_hand + 15.0, "{l} {way:?}");
    }

    #[test]
    fn a_place_in_another_part_has_no_distance() {
        let grid = Grid::new(400.0, 400.0, 10.0);
        let f = Fields::new(
            &grid,
            clearance(&grid, |cx, _| cx == 20),
            0,
            vec![(105.0, 305.0)],
            14.2,
        );
        assert_eq!(f.distance(0, (305.0, 305.0)), None);
        assert_eq!(f.way(0, (305.0, 305.0)), None);
        assert!(f.distance(0, (105.0, 105.0)).is_some());
        // A point in a blocked cell has none either.
        assert_eq!(f.distance(0, (205.0, 105.0)), None);
    }

    #[test]
    fn a_knights_move_does_not_jump_a_thin_wall() {
        // A wall one cell thick with no gap, in a grid of 8 cells by 3:
        // across it only a knight's move would pass.
        let grid = Grid::new(80.0, 30.0, 10.0);
        let f = Fields::new(
            &grid,
            clearance(&grid, |cx, _| cx == 4),
            0,
            vec![(5.0, 15.0)],
            7.1,
        );
        assert_eq!(f.distance(0, (55.0, 15.0)), None);
        assert!(f.distance(0, (35.0, 5.0)).is_some());
    }

    #[test]
    fn on_blocked_nodes_the_way_round_a_wall_keeps_to_free_cells() {
        // 1,000,000 cells of 4 m (nodes of 2 x 2 cells), a wall 3 cells
        // thick at x in [2000, 2012) m from y = 400 m up: from (3002,
        // 3002) to (1002, 3002) round its foot, by hand sqrt(1000^2 +
        // 2600^2) twice, 5,571 m.
        let grid = Grid::new(4000.0, 4000.0, 4.0);
        let f = Fields::new(
            &grid,
            clearance(&grid, |cx, cy| (500..503).contains(&cx) && cy >= 100),
            0,
            vec![(1002.0, 3002.0)],
            11.3,
        );
        assert_eq!(f.block, 2);
        let from = (3002.0, 3002.0);
        let by_hand = 2.0 * 1000f64.hypot(2600.0);
        let d = f.distance(0, from).unwrap();
        assert!(
            d >= by_hand - 20.0 && d <= by_hand * (1.0 + FIELD_SLACK),
            "{d}"
        );
        let way = f.way(0, from).unwrap();
        // Few corners, all at the wall's foot, every leg in sight but a
        // step between neighbouring nodes (their cells may be a knight's
        // move and more apart, and the step is not looked along: it may
        // clip a corner's cell).
        assert!(way.len() <= 5, "{way:?}");
        for w in way.windows(2) {
            assert!(
                dist(w[0], w[1]) < 3.0 * f.node_side() || f.sight(w[0], w[1]),
                "{w:?} of {way:?}"
            );
        }
        for c in &way[1..way.len() - 1] {
            assert!(c.1 <= 460.0 && (c.0 - 2006.0).abs() <= 30.0, "{way:?}");
        }
        let l = length(&way);
        assert!(l >= by_hand - 20.0 && l <= by_hand + 20.0, "{l} {way:?}");
    }

    #[test]
    fn sight_skips_only_what_is_clear() {
        // Against sampling every half cell, on random segments over a
        // grid with scattered walls of a cell, at borders 0 to 2.
        let grid = Grid::new(200.0, 200.0, 2.0);
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as f64 / (1u64 << 31) as f64
        };
        let walls: Vec<(i32, i32)> = (0..60)
            .map(|_| ((next() * 100.0) as i32, (next() * 100.0) as i32))
            .collect();
        let c = clearance(&grid, |x, y| walls.contains(&(x, y)));
        for border in 0..3 {
            let f = Fields::new(&grid, c.clone(), border, vec![(100.0, 100.0)], 3.0);
            for _ in 0..400 {
                let a = (next() * 200.0, next() * 200.0);
                let b = (next() * 200.0, next() * 200.0);
                let n = (2.0 * dist(a, b) / grid.cell).ceil().max(1.0) as usize;
                let every = (0..=n).all(|k| {
                    let t = k as f64 / n as f64;
                    let (cx, cy) = grid.cell_of(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                    c.allows(&grid, cx, cy, border)
                });
                assert_eq!(f.sight(a, b), every, "{a:?} {b:?} border {border}");
            }
        }
    }

    #[test]
    fn large_grids_are_blocked_into_nodes() {
        let grid = Grid::new(4000.0, 4000.0, 4.0);
        let f = Fields::new(
            &grid,
            clearance(&grid, |_, _| false),
            0,
            vec![(2.0, 2.0)],
            11.3,
        );
        assert_eq!(f.block, 2);
        assert!(f.free.len() <= MAX_NODES);
        let d = f.distance(0, (3998.0, 2.0)).unwrap();
        assert!((d - 3996.0).abs() <= 2.0 * f.node_side(), "{d}");
    }
}
