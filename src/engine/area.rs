//! A task area that is not the whole rectangle (model spec 1): a polygon
//! or multipolygon with holes, in local metres, inside the grid's
//! rectangle (which is its bounding box).
//!
//! The outline is rasterised once per run onto the grid by cell centre:
//! a cell is **searched** when its centre is inside a shell and in no
//! hole (even-odd scanlines, so a centre exactly on an edge follows the
//! half-open rule of the scan and lands on one side only). Searched cells
//! are the only ones a map counts (uncertainty, residual probability,
//! coverage, POS) and the only ones a footprint observes; the others
//! start certain with `p = 0` (`belief`), so the objective earns nothing
//! from them.
//!
//! Where a vehicle may be is a separate question: a cell is **flyable** at
//! an altitude when it is searched, or in a hole whose `ceiling` the
//! altitude is above (a lake is flown over, a town's no-fly zone is not).
//! For each altitude the run keeps the Chebyshev distance, in cells, from
//! every cell to the nearest cell that is not flyable (the grid's outside
//! counts as not flyable): [`Clearance`]. The boundary constraint, the
//! terminal constraint and the fallback's clearance read it
//! (`objective`); on a rectangle they keep their own arithmetic, so a
//! mission without an outline runs exactly as before.

use super::grid::Grid;

/// A ring of vertices `[x, y]`, metres; closed implicitly (a repeated
/// first vertex at the end is allowed and ignored).
pub type Ring = Vec<[f64; 2]>;

/// A hole of a part, and whether it may be flown over.
#[derive(Clone, Debug, PartialEq)]
pub struct Hole {
    pub ring: Ring,
    /// Vehicles flying higher than this may cross it, metres; `None`: no
    /// vehicle may.
    pub ceiling: Option<f64>,
}

/// One polygon of the area: its shell and its holes.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub shell: Ring,
    pub holes: Vec<Hole>,
}

/// The area's outline: the union of its parts (which do not overlap).
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    pub parts: Vec<Part>,
}

impl Outline {
    /// True when the cell that holds `(x, y)` is searched: its centre is
    /// in a shell and in no hole, by the same half-open rule as
    /// [`AreaMask::new`].
    pub fn searches(&self, grid: &Grid, x: f64, y: f64) -> bool {
        let (cx, cy) = grid.cell_of(x, y);
        if !grid.contains(cx, cy) {
            return false;
        }
        let c = grid.centre(cx, cy);
        self.parts
            .iter()
            .any(|p| encloses(&p.shell, c) && !p.holes.iter().any(|h| encloses(&h.ring, c)))
    }

    /// True when a vehicle at `altitude` may be in the cell that holds
    /// `(x, y)` ([`AreaMask::flyable`] of that cell).
    pub fn flies(&self, grid: &Grid, x: f64, y: f64, altitude: f64) -> bool {
        let (cx, cy) = grid.cell_of(x, y);
        if !grid.contains(cx, cy) {
            return false;
        }
        let c = grid.centre(cx, cy);
        self.parts.iter().any(|p| {
            encloses(&p.shell, c)
                && !p
                    .holes
                    .iter()
                    .any(|h| encloses(&h.ring, c) && h.ceiling.is_none_or(|k| altitude <= k))
        })
    }
}

/// Even-odd: an odd number of the ring's crossings of the point's row lie
/// at or left of it.
fn encloses(ring: &Ring, (x, y): (f64, f64)) -> bool {
    let n = ring.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (ring[k], ring[(k + 1) % n]);
        if (a[1] <= y) != (b[1] <= y) && a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) <= x {
            inside = !inside;
        }
    }
    inside
}

/// Most holes an outline may have (a cell's region is one byte).
pub const MAX_HOLES: usize = 250;

/// Region codes of a cell.
const OUTSIDE: u8 = 0;
const SEARCHED: u8 = 1;
/// `HOLE + k` is hole `k` (over every part, in order).
const HOLE: u8 = 2;

/// The outline rasterised on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaMask {
    /// Per cell: `OUTSIDE`, `SEARCHED`, or `HOLE + k`.
    region: Vec<u8>,
    /// Per hole, in order.
    ceilings: Vec<Option<f64>>,
    searched: usize,
}

/// Per cell, the Chebyshev distance in cells to the nearest cell a
/// vehicle at one altitude may not be in (0 on such a cell; 1 on a
/// flyable cell next to one or on the grid's edge), saturating at
/// `u16::MAX`.
#[derive(Clone, Debug, PartialEq)]
pub struct Clearance {
    pub cells: Vec<u16>,
}

impl Clearance {
    /// The distance of cell `(cx, cy)`; 0 outside the grid.
    #[inline]
    pub fn at(&self, grid: &Grid, cx: i32, cy: i32) -> u16 {
        if grid.contains(cx, cy) {
            self.cells[grid.index(cx, cy)]
        } else {
            0
        }
    }

    /// True when a vehicle may be at `(cx, cy)` keeping `border` cells
    /// from where it may not be: today's `b <= cx < nx - b` on a
    /// rectangle.
    #[inline]
    pub fn allows(&self, grid: &Grid, cx: i32, cy: i32, border: i32) -> bool {
        self.at(grid, cx, cy) as i32 > border
    }

    /// True when a vehicle may fly from cell `from` to cell `to` (`to` in
    /// the grid) keeping `border` cells from where it may not be: `to` is
    /// [`Clearance::allows`]ed and so is every cell the straight flight
    /// between their centres passes, sampled every half cell, so a jump
    /// cannot cut a concave corner or clip a hole.
    #[inline]
    pub fn allows_move(&self, grid: &Grid, from: (i32, i32), to: (i32, i32), border: i32) -> bool {
        let nx = grid.nx as usize;
        let at = |c: (i32, i32)| self.cells[c.1 as usize * nx + c.0 as usize] as i32;
        let end = at(to);
        if end <= border {
            return false;
        }
        // Every sampled cell of the way is within half the jump's
        // Chebyshev length (rounded up) of one end: when both ends are
        // that far from any edge, nothing to sample.
        let reach = (to.0 - from.0).abs().max((to.1 - from.1).abs());
        // `from` is where the vehicle is: outside the grid only after a
        // violation took it there (0, as every cell off the grid).
        end.min(self.at(grid, from.0, from.1) as i32) > (reach + 1) / 2 + border
            || self.sampled(grid, from, to, reach, border)
    }

    #[inline(never)]
    fn sampled(
        &self,
        grid: &Grid,
        from: (i32, i32),
        to: (i32, i32),
        reach: i32,
        border: i32,
    ) -> bool {
        let (dx, dy) = ((to.0 - from.0) as f64, (to.1 - from.1) as f64);
        let n = 2 * reach;
        (1..n).all(|k| {
            let t = k as f64 / n as f64;
            // `from` may lie off the grid (after a violation): the floor,
            // not truncation, names the cell.
            let x = from.0 as f64 + 0.5 + t * dx;
            let y = from.1 as f64 + 0.5 + t * dy;
            self.allows(grid, x.floor() as i32, y.floor() as i32, border)
        })
    }
}

impl Clearance {
    /// The parts of where a vehicle may be keeping `border` cells: per
    /// cell 0 where it may not be, else the label (1, 2, ...) of its part,
    /// the cells it can reach by steps to any of the eight neighbours
    /// (a jump between diagonal neighbours samples only their two cells),
    /// labelled in the row-major order of each part's first cell.
    pub fn parts(&self, grid: &Grid, border: i32) -> Vec<u32> {
        let (nx, ny) = (grid.nx, grid.ny);
        let mut label = vec![0u32; grid.len()];
        let mut next = 0;
        let mut stack = Vec::new();
        for start in 0..grid.len() {
            let (sx, sy) = ((start % nx as usize) as i32, (start / nx as usize) as i32);
            if label[start] != 0 || !self.allows(grid, sx, sy, border) {
                continue;
            }
            next += 1;
            label[start] = next;
            stack.push((sx, sy));
            while let Some((x, y)) = stack.pop() {
                for (dx, dy) in [
                    (-1, -1),
                    (0, -1),
                    (1, -1),
                    (-1, 0),
                    (1, 0),
                    (-1, 1),
                    (0, 1),
                    (1, 1),
                ] {
                    let (qx, qy) = (x + dx, y + dy);
                    if qx < 0 || qy < 0 || qx >= nx || qy >= ny {
                        continue;
                    }
                    let q = grid.index(qx, qy);
                    if label[q] == 0 && self.allows(grid, qx, qy, border) {
                        label[q] = next;
                        stack.push((qx, qy));
                    }
                }
            }
        }
        label
    }
}

/// The part (of [`Clearance::parts`]) of the labelled cell whose centre
/// is nearest the point `(x, y)` and at most `within` metres from it, the
/// lowest index on a tie; `None` when there is none.
pub fn part_near(parts: &[u32], grid: &Grid, x: f64, y: f64, within: f64) -> Option<u32> {
    let (cx, cy) = grid.cell_of(x, y);
    let reach = (within / grid.cell).ceil() as i32 + 1;
    let mut best: Option<(f64, usize)> = None;
    for qy in cy - reach..=cy + reach {
        for qx in cx - reach..=cx + reach {
            if !grid.contains(qx, qy) {
                continue;
            }
            let q = grid.index(qx, qy);
            if parts[q] == 0 {
                continue;
            }
            let (px, py) = grid.centre(qx, qy);
            let d = (px - x).hypot(py - y);
            if d > within {
                continue;
            }
            if best.is_none_or(|(bd, bq)| d < bd || (d == bd && q < bq)) {
                best = Some((d, q));
            }
        }
    }
    best.map(|(_, q)| parts[q])
}

impl Clearance {
    /// True when every cell `at + offset` is [`Clearance::allows`]ed, the
    /// offsets lying within the box `(min dx, max dx, min dy, max dy)`.
    pub fn allows_all(
        &self,
        grid: &Grid,
        at: (i32, i32),
        offsets: &[(i32, i32)],
        bbox: (i32, i32, i32, i32),
        border: i32,
    ) -> bool {
        let reach = bbox
            .0
            .abs()
            .max(bbox.1.abs())
            .max(bbox.2.abs())
            .max(bbox.3.abs());
        self.at(grid, at.0, at.1) as i32 > reach + border
            || offsets
                .iter()
                .all(|&(dx, dy)| self.allows(grid, at.0 + dx, at.1 + dy, border))
    }
}

impl AreaMask {
    /// Rasterises `outline` on `grid` by cell centre.
    pub fn new(grid: &Grid, outline: &Outline) -> AreaMask {
        let mut region = vec![OUTSIDE; grid.len()];
        for part in &outline.parts {
            fill(grid, std::slice::from_ref(&part.shell), |i| {
                region[i] = SEARCHED
            });
        }
        let mut ceilings = Vec::new();
        for part in &outline.parts {
            for hole in &part.holes {
                let code = HOLE + ceilings.len().min(MAX_HOLES) as u8;
                ceilings.push(hole.ceiling);
                fill(grid, std::slice::from_ref(&hole.ring), |i| {
                    if region[i] == SEARCHED {
                        region[i] = code;
                    }
                });
            }
        }
        let searched = region.iter().filter(|&&r| r == SEARCHED).count();
        AreaMask {
            region,
            ceilings,
            searched,
        }
    }

    /// True when cell `index` is part of the search.
    #[inline]
    pub fn searched(&self, index: usize) -> bool {
        self.region[index] == SEARCHED
    }

    /// Number of searched cells.
    pub fn searched_cells(&self) -> usize {
        self.searched
    }

    /// True when a vehicle at `altitude` may be in cell `index`.
    pub fn flyable(&self, index: usize, altitude: f64) -> bool {
        match self.region[index] {
            OUTSIDE => false,
            SEARCHED => true,
            code => self.ceilings[(code - HOLE) as usize].is_some_and(|c| altitude > c),
        }
    }

    /// The clearance map of a vehicle at `altitude`: the two-pass
    /// chessboard distance transform (exact for the Chebyshev metric).
    pub fn clearance(&self, grid: &Grid, altitude: f64) -> Clearance {
        let (nx, ny) = (grid.nx as usize, grid.ny as usize);
        let mut d: Vec<u16> = (0..grid.len())
            .map(|i| {
                if self.flyable(i, altitude) {
                    u16::MAX
                } else {
                    0
                }
            })
            .collect();
        // Past the grid's edge is not flyable: a neighbour there is 0.
        let get = |d: &[u16], x: isize, y: isize| -> u16 {
            if x < 0 || y < 0 || x >= nx as isize || y >= ny as isize {
                0
            } else {
                d[y as usize * nx + x as usize]
            }
        };
        for y in 0..ny as isize {
            for x in 0..nx as isize {
                let i = y as usize * nx + x as usize;
                if d[i] == 0 {
                    continue;
                }
                let m = [(-1, 0), (-1, -1), (0, -1), (1, -1)]
                    .iter()
                    .map(|&(ox, oy)| get(&d, x + ox, y + oy))
                    .min()
                    .unwrap_or(0);
                d[i] = d[i].min(m.saturating_add(1));
            }
        }
        for y in (0..ny as isize).rev() {
            for x in (0..nx as isize).rev() {
                let i = y as usize * nx + x as usize;
                if d[i] == 0 {
                    continue;
                }
                let m = [(1, 0), (1, 1), (0, 1), (-1, 1)]
                    .iter()
                    .map(|&(ox, oy)| get(&d, x + ox, y + oy))
                    .min()
                    .unwrap_or(0);
                d[i] = d[i].min(m.saturating_add(1));
            }
        }
        Clearance { cells: d }
    }
}

/// The cells (row-major indices, ascending) whose centres `ring` encloses.
pub fn cells_in(grid: &Grid, ring: &Ring) -> Vec<usize> {
    let mut cells = Vec::new();
    fill(grid, std::slice::from_ref(ring), |i| cells.push(i));
    cells
}

/// Calls `f` for every cell whose centre the rings enclose (even-odd over
/// all of them), row by row: the crossings of each row's centre line with
/// the edges, sorted, fill between pairs.
fn fill(grid: &Grid, rings: &[Ring], mut f: impl FnMut(usize)) {
    let r = grid.cell;
    let mut xs: Vec<f64> = Vec::new();
    for cy in 0..grid.ny {
        let y = r * (cy as f64 + 0.5);
        xs.clear();
        for ring in rings {
            let n = ring.len();
            for k in 0..n {
                let (a, b) = (ring[k], ring[(k + 1) % n]);
                // Half-open in y: a vertex on the line counts once.
                if (a[1] <= y) != (b[1] <= y) {
                    xs.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
                }
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Centres r (cx + 0.5) in [x0, x1).
            let lo = ((pair[0] / r - 0.5).ceil().max(0.0)) as i32;
            let hi = ((pair[1] / r - 0.5).ceil().min(grid.nx as f64)) as i32;
            for cx in lo..hi {
                f(grid.index(cx, cy));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Ring {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    #[test]
    fn a_move_from_off_the_grid_is_refused_not_a_panic() {
        // A vehicle a violation took off the grid plans from there: every
        // move is checked, none indexes outside the map. Back into the
        // square from 3 cells west of the grid: refused (the way passes
        // cells off the grid); one step back whose one sample is the
        // end's own cell: allowed.
        let grid = Grid::new(20.0, 20.0, 1.0);
        let outline = Outline {
            parts: vec![Part {
                shell: square(0.0, 0.0, 20.0, 20.0),
                holes: vec![],
            }],
        };
        let c = AreaMask::new(&grid, &outline).clearance(&grid, 40.0);
        assert!(!c.allows_move(&grid, (-3, 5), (2, 5), 1));
        assert!(!c.allows_move(&grid, (5, -1), (5, 3), 1));
        assert!(c.allows_move(&grid, (-1, -1), (0, 0), 0));
        // Inside, as before.
        assert!(c.allows_move(&grid, (5, 5), (9, 9), 1));
    }

    #[test]
    fn parts_by_hand_and_the_part_near_a_point() {
        // 20 x 6 cells of 1 m: two squares, [1, 7] and [11, 19] along x,
        // [0, 6] along y; at border 1 each keeps the cells 2..=5 and
        // 12..=17 in x, 1..=4 in y (the grid's edge is 0 away).
        let grid = Grid::new(20.0, 6.0, 1.0);
        let outline = Outline {
            parts: vec![
                Part {
                    shell: square(1.0, 0.0, 7.0, 6.0),
                    holes: vec![],
                },
                Part {
                    shell: square(11.0, 0.0, 19.0, 6.0),
                    holes: vec![],
                },
            ],
        };
        let c = AreaMask::new(&grid, &outline).clearance(&grid, 40.0);
        let parts = c.parts(&grid, 1);
        let label = |x: i32, y: i32| parts[grid.index(x, y)];
        assert_eq!(
            (label(2, 1), label(5, 4), label(12, 1), label(17, 4)),
            (1, 1, 2, 2)
        );
        assert_eq!(
            (label(1, 1), label(6, 1), label(2, 0), label(9, 3)),
            (0, 0, 0, 0)
        );
        assert_eq!(parts.iter().filter(|&&l| l == 1).count(), 4 * 4);
        assert_eq!(parts.iter().filter(|&&l| l == 2).count(), 6 * 4);
        // The part near a point: (1.2, 3.0) is 1.39 m from the centres
        // (2.5, 2.5) and (2.5, 3.5), within 1.5 m; nothing within 1 m.
        assert_eq!(part_near(&parts, &grid, 1.2, 3.0, 1.5), Some(1));
        assert_eq!(part_near(&parts, &grid, 1.2, 3.0, 1.0), None);
        // Between the squares, the nearer: from (8.5, 2.5) 3 m to (5.5,
        // 2.5) and 4 m to (12.5, 2.5); from (10, 2.5) 4.5 and 2.5 m.
        assert_eq!(part_near(&parts, &grid, 8.5, 2.5, 5.0), Some(1));
        assert_eq!(part_near(&parts, &grid, 10.0, 2.5, 5.0), Some(2));
        assert_eq!(part_near(&parts, &grid, 8.5, 2.5, 2.0), None);
        // A corner touching a corner joins two squares into one part.
        let touching = Outline {
            parts: vec![
                Part {
                    shell: square(0.0, 0.0, 4.0, 3.0),
                    holes: vec![],
                },
                Part {
                    shell: square(4.0, 3.0, 8.0, 6.0),
                    holes: vec![],
                },
            ],
        };
        let grid = Grid::new(8.0, 6.0, 1.0);
        let parts = AreaMask::new(&grid, &touching)
            .clearance(&grid, 40.0)
            .parts(&grid, 0);
        assert_eq!((parts[grid.index(3, 2)], parts[grid.index(4, 3)]), (1, 1));
        assert_eq!(parts[grid.index(4, 2)], 0);
    }

    #[test]
    fn cells_by_centre_with_a_hole_counted_by_hand() {
        // 10 x 10 cells of 1 m; shell [1, 9] x [1, 9] holds centres 1.5 to
        // 8.5: 8 x 8 = 64 cells; the hole [3, 5] x [3, 5] takes 2 x 2.
        let grid = Grid::new(10.0, 10.0, 1.0);
        let outline = Outline {
            parts: vec![Part {
                shell: square(1.0, 1.0, 9.0, 9.0),
                holes: vec![Hole {
                    ring: square(3.0, 3.0, 5.0, 5.0),
                    ceiling: Some(100.0),
                }],
            }],
        };
        let mask = AreaMask::new(&grid, &outline);
        assert_eq!(mask.searched_cells(), 60);
        assert!(mask.searched(grid.index(1, 1)) && !mask.searched(grid.index(0, 1)));
        assert!(!mask.searched(grid.index(3, 3)) && mask.searched(grid.index(5, 3)));
        // The hole is flown over above its ceiling only.
        assert!(!mask.flyable(grid.index(3, 3), 40.0));
        assert!(mask.flyable(grid.index(3, 3), 200.0));
        assert!(!mask.flyable(grid.index(0, 0), 200.0));
    }

    /// An L on 1 m cells: the square [0, 8]^2 without [4, 8] x [4, 8].
    fn l_shape() -> (Grid, AreaMask) {
        let grid = Grid::new(8.0, 8.0, 1.0);
        let l = vec![
            [0.0, 0.0],
            [8.0, 0.0],
            [8.0, 4.0],
            [4.0, 4.0],
            [4.0, 8.0],
            [0.0, 8.0],
        ];
        let outline = Outline {
            parts: vec![Part {
                shell: l,
                holes: vec![],
            }],
        };
        let mask = AreaMask::new(&grid, &outline);
        (grid, mask)
    }

    #[test]
    fn a_point_is_searched_where_its_cell_is() {
        let grid = Grid::new(10.0, 10.0, 1.0);
        let outline = Outline {
            parts: vec![Part {
                shell: vec![[0.5, 0.2], [9.7, 1.3], [6.1, 9.9], [3.0, 4.4]],
                holes: vec![Hole {
                    ring: square(5.0, 3.0, 7.0, 5.0),
                    ceiling: None,
                }],
            }],
        };
        let mask = AreaMask::new(&grid, &outline);
        for i in 0..grid.len() {
            let (x, y) = grid.centre_of_index(i);
            assert_eq!(
                outline.searches(&grid, x + 0.3, y - 0.2),
                mask.searched(i),
                "{i}"
            );
        }
    }

    #[test]
    fn a_concave_shell_leaves_its_notch_out() {
        let (grid, mask) = l_shape();
        assert_eq!(mask.searched_cells(), 64 - 16);
        assert!(!mask.searched(grid.index(6, 6)) && mask.searched(grid.index(6, 2)));
    }

    #[test]
    fn the_clearance_of_a_full_rectangle_is_the_distance_to_its_edge() {
        let grid = Grid::new(10.0, 6.0, 1.0);
        let mask = AreaMask::new(
            &grid,
            &Outline {
                parts: vec![Part {
                    shell: square(0.0, 0.0, 10.0, 6.0),
                    holes: vec![],
                }],
            },
        );
        let c = mask.clearance(&grid, 40.0);
        for cy in 0..grid.ny {
            for cx in 0..grid.nx {
                let edge = cx.min(cy).min(grid.nx - 1 - cx).min(grid.ny - 1 - cy) + 1;
                assert_eq!(c.at(&grid, cx, cy) as i32, edge, "({cx}, {cy})");
                // The rectangle's own border rule, b = 2.
                let b = 2;
                let rect = cx >= b && cy >= b && cx < grid.nx - b && cy < grid.ny - b;
                assert_eq!(c.allows(&grid, cx, cy, b), rect);
            }
        }
        assert_eq!(c.at(&grid, -1, 0), 0);
    }

    #[test]
    fn a_jump_may_not_cut_the_notch_of_an_l() {
        let (grid, mask) = l_shape();
        let c = mask.clearance(&grid, 40.0);
        // Both ends are in the L; the diagonal between them crosses the
        // notch's corner cells.
        assert!(c.allows(&grid, 2, 7, 0) && c.allows(&grid, 7, 2, 0));
        assert!(!c.allows_move(&grid, (2, 7), (7, 2), 0));
        assert!(c.allows_move(&grid, (1, 7), (1, 1), 0));
        assert!(c.allows_move(&grid, (1, 1), (7, 1), 0));
    }
}
