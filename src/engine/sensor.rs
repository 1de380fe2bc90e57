//! Sensor footprints (model spec section 3) and the tables the planner
//! reads them from.
//!
//! A footprint is a `width x length` rectangle oriented along the heading,
//! its centre `forward` metres ahead of the UAV. A cell belongs to it when
//! the cell's centre does, with the rectangle taken half-open
//! (`[-l/2, l/2) x [-w/2, w/2)` in its own frame) so that a 40 x 40 m
//! footprint on 4 m cells is exactly 10 x 10 cells.
//!
//! UAVs always sit at cell centres, so a footprint is a fixed set of cell
//! offsets for each heading. On the jump grid the heading after a move is
//! the direction of ring cell `n`, so [`JumpTable`] precomputes, for every
//! `n`, the footprint and — for the planner — the cells a step *adds*
//! relative to the previous step's footprint, as row spans.

use serde::{Deserialize, Serialize};

use super::motion::{heading_of, ring_offset, wrap_ring};

/// A rectangular sensor footprint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Footprint {
    /// Across the heading, metres.
    pub width: f64,
    /// Along the heading, metres.
    pub length: f64,
    /// Distance of the rectangle's centre ahead of the UAV, metres.
    #[serde(default)]
    pub forward: f64,
}

impl Footprint {
    /// Cell offsets `(dx, dy)` of the footprint for a UAV at a cell centre
    /// flying `heading_deg`, sorted by row then column.
    pub fn offsets(&self, cell: f64, heading_deg: f64) -> Vec<(i32, i32)> {
        let (s, c) = heading_deg.to_radians().sin_cos();
        let (fx, fy) = (self.forward * c, self.forward * s);
        let (hl, hw) = (0.5 * self.length, 0.5 * self.width);
        // Scan only the rotated rectangle's bounding box.
        let ex = hl * c.abs() + hw * s.abs();
        let ey = hl * s.abs() + hw * c.abs();
        let (x0, x1) = (
            ((fx - ex) / cell).floor() as i32 - 1,
            ((fx + ex) / cell).ceil() as i32 + 1,
        );
        let (y0, y1) = (
            ((fy - ey) / cell).floor() as i32 - 1,
            ((fy + ey) / cell).ceil() as i32 + 1,
        );
        let mut out = Vec::new();
        const EPS: f64 = 1e-9;
        for dy in y0..=y1 {
            for dx in x0..=x1 {
                let (px, py) = (dx as f64 * cell - fx, dy as f64 * cell - fy);
                let along = px * c + py * s;
                let across = -px * s + py * c;
                if along >= -hl - EPS
                    && along < hl - EPS
                    && across >= -hw - EPS
                    && across < hw - EPS
                {
                    out.push((dx, dy));
                }
            }
        }
        out
    }
}

/// A run of `len` cells in row `dy`, from column `dx` on, relative to a cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    pub dy: i32,
    pub dx: i32,
    pub len: u32,
}

/// Sorted `(dx, dy)` offsets (row-major) merged into row spans.
pub fn to_spans(cells: &[(i32, i32)]) -> Vec<Span> {
    let mut sorted: Vec<(i32, i32)> = cells.iter().map(|&(x, y)| (y, x)).collect();
    sorted.sort_unstable();
    let mut out: Vec<Span> = Vec::new();
    for (dy, dx) in sorted {
        match out.last_mut() {
            Some(s) if s.dy == dy && s.dx + s.len as i32 == dx => s.len += 1,
            _ => out.push(Span { dy, dx, len: 1 }),
        }
    }
    out
}

/// Footprints of one vehicle type at one jump value, for every ring number.
#[derive(Clone, Debug)]
pub struct JumpTable {
    pub j: i32,
    /// Ring offsets (eq. 23) by slot.
    pub offsets: Vec<(i32, i32)>,
    /// Heading of ring cell `n` (the direction of its offset), by slot.
    pub headings: Vec<f64>,
    /// The same as unit vectors.
    pub directions: Vec<(f64, f64)>,
    /// Footprint cells at each ring heading, by slot.
    pub cells: Vec<Vec<(i32, i32)>>,
    /// The same as row spans.
    pub spans: Vec<Vec<Span>>,
    /// `added[slot(n_prev)][u + 1]`: cells of the footprint after moving from
    /// ring heading `n_prev` by action `u` that the footprint at `n_prev`
    /// (before the move) did not hold, relative to the new cell.
    pub added: Vec<[Vec<Span>; 3]>,
    /// The box every span of `added` lies in, relative to the new cell:
    /// `[dx_min, dx_end, dy_min, dy_end]` (`dx_end` and `dy_end` one past).
    pub added_reach: [i32; 4],
}

/// Index of ring number `n` in a [`JumpTable`]'s vectors.
pub fn slot(j: i32, n: i32) -> usize {
    (n + 4 * j - 1) as usize
}

impl JumpTable {
    /// Builds the table of `footprint` on cells of side `cell` at jump `j`.
    pub fn build(footprint: &Footprint, cell: f64, j: i32) -> Self {
        let ring: Vec<i32> = ((-4 * j + 1)..=(4 * j)).collect();
        let offsets: Vec<(i32, i32)> = ring.iter().map(|&n| ring_offset(j, n)).collect();
        let headings: Vec<f64> = offsets.iter().map(|&(dx, dy)| heading_of(dx, dy)).collect();
        let cells: Vec<Vec<(i32, i32)>> = headings
            .iter()
            .map(|&h| footprint.offsets(cell, h))
            .collect();
        let spans = cells.iter().map(|c| to_spans(c)).collect();
        let mut added = Vec::with_capacity(ring.len());
        for &n in &ring {
            let prev: std::collections::HashSet<(i32, i32)> =
                cells[slot(j, n)].iter().copied().collect();
            let mut per_u: [Vec<Span>; 3] = Default::default();
            for u in -1..=1i32 {
                let next = wrap_ring(j, n + u);
                let (ox, oy) = ring_offset(j, next);
                // Old footprint relative to the new cell is prev - offset.
                let fresh: Vec<(i32, i32)> = cells[slot(j, next)]
                    .iter()
                    .copied()
                    .filter(|&(dx, dy)| !prev.contains(&(dx + ox, dy + oy)))
                    .collect();
                per_u[(u + 1) as usize] = to_spans(&fresh);
            }
            added.push(per_u);
        }
        let directions = offsets
            .iter()
            .map(|&(dx, dy)| {
                let l = (dx as f64).hypot(dy as f64);
                (dx as f64 / l, dy as f64 / l)
            })
            .collect();
        let mut added_reach = [i32::MAX, i32::MIN, i32::MAX, i32::MIN];
        for s in added.iter().flatten().flatten() {
            added_reach[0] = added_reach[0].min(s.dx);
            added_reach[1] = added_reach[1].max(s.dx + s.len as i32);
            added_reach[2] = added_reach[2].min(s.dy);
            added_reach[3] = added_reach[3].max(s.dy + 1);
        }
        JumpTable {
            j,
            offsets,
            directions,
            headings,
            cells,
            spans,
            added,
            added_reach,
        }
    }

    /// Footprint cells for a pose, from the table when the heading is the
    /// ring heading of `n` (every pose after a jump-grid move), else
    /// computed (start poses, poses whose `j` just changed).
    pub fn cells_for<'a>(
        &'a self,
        footprint: &Footprint,
        cell: f64,
        n: i32,
        heading: f64,
    ) -> std::borrow::Cow<'a, [(i32, i32)]> {
        let s = slot(self.j, n);
        if self.headings[s] == heading {
            std::borrow::Cow::Borrowed(&self.cells[s])
        } else {
            std::borrow::Cow::Owned(footprint.offsets(cell, heading))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROTOR: Footprint = Footprint {
        width: 40.0,
        length: 40.0,
        forward: 0.0,
    };

    #[test]
    fn a_40m_footprint_is_10_by_10_cells_at_every_right_angle() {
        for h in [0.0, 90.0, 180.0, -90.0] {
            let cells = ROTOR.offsets(4.0, h);
            assert_eq!(cells.len(), 100, "heading {h}");
            let xs: Vec<i32> = cells.iter().map(|c| c.0).collect();
            let ys: Vec<i32> = cells.iter().map(|c| c.1).collect();
            assert_eq!(xs.iter().max().unwrap() - xs.iter().min().unwrap(), 9);
            assert_eq!(ys.iter().max().unwrap() - ys.iter().min().unwrap(), 9);
        }
    }

    #[test]
    fn a_forward_footprint_lies_ahead() {
        let fp = Footprint {
            width: 40.0,
            length: 60.0,
            forward: 40.0,
        };
        let east = fp.offsets(4.0, 0.0);
        assert_eq!(east.len(), 150);
        // Centre 40 m ahead, 30 m long each way: x from 10 m to 70 m.
        assert!(east.iter().all(|&(dx, _)| (2..=17).contains(&dx)));
        let north = fp.offsets(4.0, 90.0);
        assert!(north.iter().all(|&(_, dy)| (2..=17).contains(&dy)));
    }

    #[test]
    fn diagonal_footprint_keeps_its_area() {
        // A rotated square does not tile the cells: how many cell centres
        // fall inside varies with the angle by about its perimeter in cells
        // (40) times a fraction; it stays near the 100 cells of the area.
        for h in [10.0, 26.565, 45.0, 63.4, 135.0] {
            let n = ROTOR.offsets(4.0, h).len();
            assert!((85..=115).contains(&n), "{h}: {n}");
        }
    }

    #[test]
    fn added_cells_are_the_new_footprint_minus_the_old() {
        for j in [1, 2, 3, 8, 12] {
            let t = JumpTable::build(&ROTOR, 4.0, j);
            for n in (-4 * j + 1)..=(4 * j) {
                for u in -1..=1 {
                    let next = wrap_ring(j, n + u);
                    let (ox, oy) = ring_offset(j, next);
                    let old: std::collections::HashSet<_> = t.cells[slot(j, n)]
                        .iter()
                        .map(|&(x, y)| (x - ox, y - oy))
                        .collect();
                    let expect: usize = t.cells[slot(j, next)]
                        .iter()
                        .filter(|c| !old.contains(c))
                        .count();
                    let got: u32 = t.added[slot(j, n)][(u + 1) as usize]
                        .iter()
                        .map(|s| s.len)
                        .sum();
                    assert_eq!(got as usize, expect);
                }
            }
            // Flying straight east at j adds j columns of 10 cells (j <= 10).
            let straight: u32 = t.added[slot(j, 0)][1].iter().map(|s| s.len).sum();
            assert_eq!(straight, 10 * j.min(10) as u32);
        }
    }

    #[test]
    fn spans_merge_runs() {
        let s = to_spans(&[(0, 0), (1, 0), (2, 0), (5, 0), (0, 1)]);
        assert_eq!(
            s,
            vec![
                Span {
                    dy: 0,
                    dx: 0,
                    len: 3
                },
                Span {
                    dy: 0,
                    dx: 5,
                    len: 1
                },
                Span {
                    dy: 1,
                    dx: 0,
                    len: 1
                }
            ]
        );
    }
}
