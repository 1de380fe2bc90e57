//! The jump grid (paper section IV, model spec section 4).
//!
//! A UAV sits at a cell centre and moves, once per decision interval, to one
//! of the `8j` cells of the ring at Chebyshev distance `j` (the jump grid
//! value). Ring cells are numbered `n in (-4j, 4j]`, `n = 0` straight ahead
//! of heading 0 (east), growing counter-clockwise (eq. 23). An action
//! `u in {-1, 0, +1}` changes `n` by `u` (eq. 22), so one step turns at most
//! `45 / j` degrees. The new heading is the direction of the move.
//!
//! Which `j` a vehicle may use follows from its speeds and acceleration by
//! eqs. 15-20 ([`usable_jumps`]).

use serde::Serialize;

/// Largest jump grid value the engine supports (ring of 8 * 32 cells).
pub const MAX_JUMP: i32 = 32;

/// Cell offset `(dx, dy)` of ring number `n` at jump value `j` (eq. 23).
///
/// `n` must already lie in `(-4j, 4j]` (see [`wrap_ring`]).
pub fn ring_offset(j: i32, n: i32) -> (i32, i32) {
    debug_assert!(j >= 1 && n > -4 * j && n <= 4 * j, "n={n} j={j}");
    if (-j..=j).contains(&n) {
        (j, n)
    } else if n > j && n <= 3 * j {
        (2 * j - n, j)
    } else if n > 3 * j {
        (-j, 4 * j - n)
    } else if n >= -3 * j {
        // -3j <= n < -j
        (2 * j + n, -j)
    } else {
        // -4j < n < -3j
        (-j, -n - 4 * j)
    }
}

/// `n` wrapped into `(-4j, 4j]`: the ring is closed (eq. 22 wraps around).
pub fn wrap_ring(j: i32, n: i32) -> i32 {
    let period = 8 * j;
    let mut w = (n + 4 * j).rem_euclid(period) - 4 * j; // in [-4j, 4j)
    if w == -4 * j {
        w = 4 * j;
    }
    w
}

/// Heading in degrees brought into `(-180, 180]`.
pub fn normalize_heading(deg: f64) -> f64 {
    let mut h = deg.rem_euclid(360.0); // [0, 360)
    if h > 180.0 {
        h -= 360.0;
    }
    h
}

/// Ring number for a continuous heading (eq. 21): the `n` whose interval
/// `[45(2n-1)/2j, 45(2n+1)/2j]` holds it, rounding to nearest (ties away
/// from zero).
pub fn ring_from_heading(j: i32, heading_deg: f64) -> i32 {
    let h = normalize_heading(heading_deg);
    let n = (h * j as f64 / 45.0).round() as i32;
    wrap_ring(j, n)
}

/// Direction of a cell offset, degrees in `(-180, 180]`.
pub fn heading_of(dx: i32, dy: i32) -> f64 {
    normalize_heading((dy as f64).atan2(dx as f64).to_degrees())
}

/// Where a UAV is on the jump grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pose {
    /// Cell column.
    pub cx: i32,
    /// Cell row.
    pub cy: i32,
    /// Heading, degrees in `(-180, 180]`.
    pub heading: f64,
    /// Jump grid value.
    pub j: i32,
    /// Ring number of the heading at `j` (eq. 21).
    pub n: i32,
}

impl Pose {
    /// A pose at a cell with a heading, at jump value `j`.
    pub fn new(cx: i32, cy: i32, heading: f64, j: i32) -> Self {
        let heading = normalize_heading(heading);
        Pose {
            cx,
            cy,
            heading,
            j,
            n: ring_from_heading(j, heading),
        }
    }

    /// The same place and heading on another ring: `n` is recomputed from
    /// the heading (spec 4.1, "when j changes, keep the heading").
    pub fn with_jump(self, j: i32) -> Self {
        Pose::new(self.cx, self.cy, self.heading, j)
    }

    /// This pose flown at jump value `j`: unchanged when `j` is its own
    /// (the ring number then stays as the last move left it), else
    /// [`Pose::with_jump`].
    pub fn at_jump(self, j: i32) -> Self {
        if j == self.j { self } else { self.with_jump(j) }
    }

    /// The pose after action `u` (eqs. 22, 24): `n + u` on the ring, the
    /// cell plus that ring offset, heading along the move.
    pub fn step(self, u: i8) -> Self {
        let n = wrap_ring(self.j, self.n + u as i32);
        let (dx, dy) = ring_offset(self.j, n);
        Pose {
            cx: self.cx + dx,
            cy: self.cy + dy,
            heading: heading_of(dx, dy),
            j: self.j,
            n,
        }
    }
}

/// Why a vehicle type has no usable jump value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JumpRangeError {
    /// Eq. 20 leaves no integer `j >= 1`.
    #[error(
        "eq. 20 allows no jump value: speeds {v_min}..{v_max} m/s with cell {cell} m and interval {dt} s need {lo:.3} <= j <= {hi:.3}"
    )]
    Speed {
        v_min: f64,
        v_max: f64,
        cell: f64,
        dt: f64,
        lo: f64,
        hi: f64,
    },
    /// Every `j` of eq. 20 turns tighter than eq. 17 allows.
    #[error(
        "eq. 17 allows no jump value: with a_max {a_max} m/s^2 the turning radius R_min = V^2/a_max exceeds the jump grid's (eq. 15) for every j in {lo}..={hi}"
    )]
    Turn { a_max: f64, lo: i32, hi: i32 },
}

/// Turning radius of the jump grid at `j` in cells (eq. 15 divided by `r`).
pub fn grid_turn_radius_cells(j: i32) -> f64 {
    let j = j as f64;
    0.5 * (j + 1.0) * (j + 1.0) + j * (j - 1.0)
}

/// Speed range implied by `j` (eq. 18), m/s.
pub fn speed_range(j: i32, cell: f64, dt: f64) -> (f64, f64) {
    let j = j as f64;
    (j * cell / dt, (j * j + 1.0).sqrt() * cell / dt)
}

/// The jump values a vehicle may use, `lo..=hi` (eqs. 17 and 20).
///
/// Eq. 20 bounds `j` by the speed range; eq. 17 asks that the jump grid's
/// turning radius exceed `R_min = V^2 / a_max`. `V` there is the fastest
/// speed `j` implies (eq. 18's upper end), so the turn is flyable whatever
/// ring cell is chosen. The result is the longest run of consecutive values
/// that satisfy both, starting from the smallest.
pub fn usable_jumps(
    v_min: f64,
    v_max: f64,
    a_max: f64,
    cell: f64,
    dt: f64,
) -> Result<(i32, i32), JumpRangeError> {
    let lo_f = v_min * dt / cell;
    let ratio = v_max * dt / cell;
    let hi_f = if ratio > 1.0 {
        (ratio * ratio - 1.0).sqrt()
    } else {
        0.0
    };
    let lo = (lo_f - 1e-9).ceil().max(1.0) as i32;
    let hi = ((hi_f + 1e-9).floor() as i32).min(MAX_JUMP);
    if lo > hi {
        return Err(JumpRangeError::Speed {
            v_min,
            v_max,
            cell,
            dt,
            lo: lo_f,
            hi: hi_f,
        });
    }
    let turns = |j: i32| {
        let (_, v) = speed_range(j, cell, dt);
        (v * v / a_max) / cell < grid_turn_radius_cells(j)
    };
    let first = (lo..=hi)
        .find(|&j| turns(j))
        .ok_or(JumpRangeError::Turn { a_max, lo, hi })?;
    let mut last = first;
    while last < hi && turns(last + 1) {
        last += 1;
    }
    Ok((first, last))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq23_table_for_j2_matches_the_paper_figure() {
        // Fig. 5 numbering for j = 2, walked counter-clockwise from ahead.
        let expect = [
            (-7, (-2, -1)),
            (-6, (-2, -2)),
            (-5, (-1, -2)),
            (-4, (0, -2)),
            (-3, (1, -2)),
            (-2, (2, -2)),
            (-1, (2, -1)),
            (0, (2, 0)),
            (1, (2, 1)),
            (2, (2, 2)),
            (3, (1, 2)),
            (4, (0, 2)),
            (5, (-1, 2)),
            (6, (-2, 2)),
            (7, (-2, 1)),
            (8, (-2, 0)),
        ];
        for (n, off) in expect {
            assert_eq!(ring_offset(2, n), off, "n = {n}");
        }
    }

    #[test]
    fn ring_is_the_chebyshev_ring_walked_once_for_j_1_to_14() {
        for j in 1..=14 {
            let mut seen = std::collections::HashSet::new();
            for n in (-4 * j + 1)..=(4 * j) {
                let (dx, dy) = ring_offset(j, n);
                assert_eq!(dx.abs().max(dy.abs()), j, "j={j} n={n}");
                assert!(seen.insert((dx, dy)));
                // Neighbouring numbers are neighbouring cells (a walk).
                let (nx, ny) = ring_offset(j, wrap_ring(j, n + 1));
                assert_eq!((nx - dx).abs().max((ny - dy).abs()), 1);
            }
            assert_eq!(seen.len() as i32, 8 * j);
            // Wrap-around: one past straight behind is the first cell.
            assert_eq!(wrap_ring(j, 4 * j + 1), -4 * j + 1);
            assert_eq!(wrap_ring(j, -4 * j), 4 * j);
            assert_eq!(ring_offset(j, 4 * j), (-j, 0));
        }
    }

    #[test]
    fn eq21_rounds_headings_to_the_nearest_ring_cell() {
        assert_eq!(ring_from_heading(2, 0.0), 0);
        assert_eq!(ring_from_heading(2, 22.4), 1);
        assert_eq!(ring_from_heading(2, 10.0), 0);
        assert_eq!(ring_from_heading(2, 180.0), 8);
        assert_eq!(ring_from_heading(2, -180.0), 8);
        assert_eq!(ring_from_heading(2, -90.0), -4);
        assert_eq!(ring_from_heading(8, 45.0), 8);
        assert_eq!(ring_from_heading(12, 190.0), wrap_ring(12, -45));
    }

    #[test]
    fn a_step_turns_by_at_most_45_over_j() {
        let p = Pose::new(100, 100, 0.0, 2).step(1);
        assert_eq!((p.cx, p.cy, p.n), (102, 101, 1));
        assert!((p.heading - 26.565_051_177_077_99).abs() < 1e-9);
        let q = p.step(0);
        assert_eq!((q.cx, q.cy), (104, 102));
        let back = Pose::new(0, 0, 180.0, 3).step(-1);
        assert_eq!(back.n, wrap_ring(3, 11));
    }

    #[test]
    fn eq20_and_eq17_ranges_for_the_paper_vehicles() {
        // Rotor: 0-35 m/s; sqrt((35/4)^2 - 1) = 8.69 -> j <= 8.
        assert_eq!(usable_jumps(0.0, 35.0, 10.0, 4.0, 1.0), Ok((1, 8)));
        // Fixed-wing: 20-60 m/s: 5 <= j <= sqrt(15^2 - 1) = 14.97.
        assert_eq!(usable_jumps(20.0, 60.0, 6.0, 4.0, 1.0), Ok((5, 14)));
        // eq. 17 by hand, j = 8: V = sqrt(65) * 4 = 32.25 m/s,
        // R_min = 1040 / a; grid radius (0.5 * 81 + 56) * 4 = 386 m.
        assert_eq!(grid_turn_radius_cells(8), 96.5);
        // (j^2 + 1) r / a < 1.5 j^2 + 0.5 holds at a = 2.7 for j = 8 only
        // (65 * 4 / 2.7 = 96.3 < 96.5) and for no j <= 8 at a = 2.69.
        assert_eq!(usable_jumps(0.0, 35.0, 2.7, 4.0, 1.0), Ok((8, 8)));
        assert!(matches!(
            usable_jumps(0.0, 35.0, 2.69, 4.0, 1.0),
            Err(JumpRangeError::Turn { .. })
        ));
        // Slow turns rule out the small rings first: at a = 3.5, j = 1 gives
        // 2 * 4 / 3.5 = 2.29 > 2 while j = 2 gives 5 * 4 / 3.5 = 5.71 < 6.5.
        assert_eq!(usable_jumps(0.0, 35.0, 3.5, 4.0, 1.0), Ok((2, 8)));
        assert!(matches!(
            usable_jumps(45.0, 46.0, 10.0, 4.0, 1.0),
            Err(JumpRangeError::Speed { .. })
        ));
    }

    #[test]
    fn eq18_speeds() {
        assert_eq!(speed_range(8, 4.0, 1.0).0, 32.0);
        assert!((speed_range(12, 4.0, 1.0).1 - 145f64.sqrt() * 4.0).abs() < 1e-12);
    }
}
