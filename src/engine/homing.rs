//! The way home: the shortest path from a vehicle to where it lands,
//! around the denied areas it knows, and the time it needs to fly it.
//!
//! The path is the shortest one in the visibility graph of the areas'
//! corners: a circle stands as the regular [`CIRCLE_SIDES`]-gon around it,
//! a polygon as its convex hull, and every corner is pushed out along its
//! outward bisector so that the hull's edges, shifted, keep `clearance`
//! from it. An edge of the graph is usable when its segment keeps more
//! than `margin` (the planning margin, below `clearance`) from every area
//! and stays in the search area. A shortest path around obstacles bends
//! only at their hulls' corners, so the graph holds the true shortest path
//! around the grown hulls; hulls never let a path into a pocket, which can
//! only lengthen it (the estimate errs on the safe side).
//!
//! Ends inside an area's margin (a vehicle that has just skirted one, a
//! launch point beside one) keep to their own clearance: a segment from an
//! end may come as close to an area as that end already is. A vehicle
//! inside the distance a moving area is kept at (its reach beyond the
//! margin) has that reach shrunk to where the vehicle is, for the whole
//! way: kept at the full reach, the area's corners lie outside a ring the
//! vehicle is deep inside, few of them can be seen from it without
//! passing closer to the area, and the way led back to one behind it or
//! the long way round, flipping between the two as the area moved.
//!
//! Cost: Dijkstra over `V` corners with each edge tested when its first end
//! is settled, `V^2` segment tests over the areas at most. The stepper
//! computes a vehicle's way only when its endurance could be running short
//! ([`needed_after`] bounds how fast the need can grow), so missions with
//! long endurance and many areas pay for it rarely.

pub use super::baseline::Point;
use super::baseline::dist;
use super::threat::{Geometry, Obstacle};

/// Sides of the polygon that stands for a circular area.
pub const CIRCLE_SIDES: usize = 12;

/// A path home.
#[derive(Clone, Debug, PartialEq)]
pub struct Way {
    /// From the start to home, both included.
    pub points: Vec<Point>,
    /// Metres along `points`.
    pub length: f64,
    /// True when no path keeps clear of the areas: `points` is then the
    /// straight line.
    pub blocked: bool,
    /// How many corners' turn and climb [`Cruise::time_home`] charges:
    /// `None`, one at every inner point (a way around the denied areas,
    /// bending at few corners); a way around the outline, whose many
    /// small bends round a shore are flown as a curve, says how many
    /// ([`bends`]).
    pub corners: Option<f64>,
}

impl Way {
    /// The first point of the way after the start (home for a straight
    /// way).
    pub fn next(&self) -> Point {
        self.points[1.min(self.points.len() - 1)]
    }
}

/// The point `distance` metres along `way` from its start (its end when
/// the way is shorter).
pub fn along(way: &Way, distance: f64) -> Point {
    let mut left = distance;
    for w in way.points.windows(2) {
        let d = dist(w[0], w[1]);
        if d >= left && d > 0.0 {
            let f = left / d;
            return (
                w[0].0 + f * (w[1].0 - w[0].0),
                w[0].1 + f * (w[1].1 - w[0].1),
            );
        }
        left -= d;
    }
    *way.points.last().expect("a way has two points")
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone
/// chain); collinear points dropped.
pub fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut p: Vec<Point> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross =
        |o: Point, a: Point, b: Point| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<Point> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The corners of `shape`'s hull pushed out so that the hull's edges,
/// moved out with them, keep `clearance` from it.
pub fn corners(shape: &Geometry, clearance: f64) -> Vec<Point> {
    match shape {
        Geometry::Circle { x, y, radius } => {
            // The regular polygon whose edges touch the circle grown by
            // the clearance.
            let k = CIRCLE_SIDES as f64;
            let r = (radius + clearance) / (std::f64::consts::PI / k).cos();
            (0..CIRCLE_SIDES)
                .map(|i| {
                    let a = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / k;
                    (x + r * a.cos(), y + r * a.sin())
                })
                .collect()
        }
        Geometry::Polygon { points } => {
            let pts: Vec<Point> = points.iter().map(|p| (p[0], p[1])).collect();
            let hull = convex_hull(&pts);
            let n = hull.len();
            if n < 3 {
                // A degenerate polygon (a segment or a point): a square
                // around each point.
                let c = clearance * std::f64::consts::SQRT_2;
                return hull
                    .iter()
                    .flat_map(|&(x, y)| {
                        [
                            (x + c, y + c),
                            (x - c, y + c),
                            (x - c, y - c),
                            (x + c, y - c),
                        ]
                    })
                    .collect();
            }
            (0..n)
                .map(|i| {
                    let (a, v, b) = (hull[(i + n - 1) % n], hull[i], hull[(i + 1) % n]);
                    // Outward normals of the edges a-v and v-b of a
                    // counter-clockwise hull.
                    let normal = |p: Point, q: Point| {
                        let l = dist(p, q);
                        ((q.1 - p.1) / l, (p.0 - q.0) / l)
                    };
                    let (n1, n2) = (normal(a, v), normal(v, b));
                    let (sx, sy) = (n1.0 + n2.0, n1.1 + n2.1);
                    let s = sx.hypot(sy);
                    // cos of half the turn between the normals; a hull's
                    // turn is below 180 degrees, so this is positive.
                    let cos_half = (s / 2.0).max(0.05);
                    let d = clearance / cos_half;
                    (v.0 + d * sx / s, v.1 + d * sy / s)
                })
                .collect()
        }
    }
}

/// The shortest way from `from` to `home` around `areas`, its corners
/// within the rectangle from `bounds.0` (south-west) to `bounds.1`
/// (module docs). Each area comes with the distance it is kept at beyond
/// `margin` (and its corners pushed out beyond `clearance`): a moving
/// area's reach over the time a plan looks ahead. When that reach leaves
/// no way, the way around the areas as they are now; when there is none
/// either, the straight line, `blocked`.
pub fn way_home(
    from: Point,
    home: Point,
    areas: &[(Geometry, f64)],
    margin: f64,
    clearance: f64,
    bounds: (Point, Point),
) -> Way {
    struct Kept {
        o: Obstacle,
        /// The margin kept from it, and from each end what a segment
        /// from that end may come to: the margin, or as close as the end
        /// already is.
        margin: f64,
        from: f64,
        home: f64,
    }
    let kept: Vec<Kept> = areas
        .iter()
        .map(|(g, extra)| {
            let o = Obstacle::new(g.clone());
            let d = o.distance(from);
            // A reach the vehicle is inside shrinks to a metre short of
            // where it is (module docs): it then stands just outside what
            // is kept.
            let m = margin + extra.min((d - margin - 1.0).max(0.0));
            Kept {
                margin: m,
                from: m.min(d - 1e-6),
                home: m.min(o.distance(home) - 1e-6),
                o,
            }
        })
        .collect();
    let ((x0, y0), (x1, y1)) = bounds;
    let inside = |p: Point| p.0 >= x0 && p.1 >= y0 && p.0 <= x1 && p.1 <= y1;
    let mut nodes = vec![from, home];
    for (k, (a, _)) in kept.iter().zip(areas) {
        nodes.extend(
            corners(a, clearance + k.margin - margin)
                .into_iter()
                .filter(|&p| inside(p) && kept.iter().all(|k| k.o.point_clear(p, k.margin))),
        );
    }
    let clear = |i: usize, j: usize| {
        kept.iter().all(|k| {
            let t = |e: usize| match e {
                0 => k.from,
                1 => k.home,
                _ => k.margin,
            };
            k.o.segment_clear(nodes[i], nodes[j], t(i).min(t(j)))
        })
    };
    let n = nodes.len();
    let mut best = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut done = vec![false; n];
    best[0] = 0.0;
    while let Some(u) = (0..n)
        .filter(|&k| !done[k] && best[k].is_finite())
        .min_by(|&a, &b| best[a].total_cmp(&best[b]).then(a.cmp(&b)))
    {
        done[u] = true;
        if u == 1 {
            break;
        }
        for v in 0..n {
            if done[v] {
                continue;
            }
            let d = best[u] + dist(nodes[u], nodes[v]);
            // The test is the costly part: only for edges that would help.
            if d < best[v] && clear(u, v) {
                best[v] = d;
                prev[v] = u;
            }
        }
    }
    if !best[1].is_finite() {
        // The moving areas' reach leaves no way (a vehicle inside the reach
        // of one moving its way, or two closing a gap): the way around the
        // areas where they are now. Aiming straight at home, a returning
        // vehicle would be led through the area and pushed along its edge
        // as it moves; the planner still keeps it clear of where the areas
        // move at every predicted step.
        if areas.iter().any(|(_, extra)| *extra != 0.0) {
            let now: Vec<(Geometry, f64)> = areas.iter().map(|(g, _)| (g.clone(), 0.0)).collect();
            let around = way_home(from, home, &now, margin, clearance, bounds);
            if !around.blocked {
                return around;
            }
        }
        return Way {
            points: vec![from, home],
            length: dist(from, home),
            blocked: true,
            corners: None,
        };
    }
    let mut points = vec![home];
    let mut k = 1;
    while k != 0 {
        k = prev[k];
        points.push(nodes[k]);
    }
    points.reverse();
    Way {
        points,
        length: best[1],
        blocked: false,
        corners: None,
    }
}

/// How much quicker another place to land must be before a returning
/// vehicle turns to it from the one it is flying to: without it, two
/// places about as far could take turns as a moving area shifts the ways.
pub const SWITCH_SHARE: f64 = 0.2;

/// Which of the places to land a vehicle heads for, given each one's way
/// as `(blocked, seconds)` and the seconds of flight it has `left`: the
/// quickest of those whose way keeps clear (of all when none does), the
/// first on a tie; a vehicle already heading for `aim` keeps it unless
/// that way became blocked while another is clear, another is more than
/// [`SWITCH_SHARE`] quicker, or what is left no longer covers the way
/// kept and does cover the quickest.
pub fn choose_home(ways: &[(bool, f64)], aim: Option<usize>, left: f64) -> usize {
    let best = (0..ways.len())
        .min_by(|&a, &b| {
            let ((ba, ta), (bb, tb)) = (ways[a], ways[b]);
            ba.cmp(&bb).then(ta.total_cmp(&tb)).then(a.cmp(&b))
        })
        .expect("a vehicle has somewhere to land");
    match aim {
        Some(k) if k < ways.len() => {
            let (kept, best_way) = (ways[k], ways[best]);
            let lost_its_way = kept.0 && !best_way.0;
            let much_quicker = best_way.0 == kept.0 && best_way.1 < (1.0 - SWITCH_SHARE) * kept.1;
            let out_of_reach = best_way.0 == kept.0 && kept.1 > left && best_way.1 <= left;
            if lost_its_way || much_quicker || out_of_reach {
                best
            } else {
                k
            }
        }
        _ => best,
    }
}

/// A vehicle's limits on the jump grid, for the time home.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cruise {
    /// Smallest and largest usable `j`.
    pub lo: i32,
    pub hi: i32,
    /// Cell side, metres, and decision interval, seconds.
    pub cell: f64,
    pub dt: f64,
}

/// The estimate's allowance on the path's length for headings quantised
/// on the jump grid and avoidance manoeuvres.
pub const PATH_ALLOWANCE: f64 = 0.1;

impl Cruise {
    /// Speed at the largest `j` along a grid axis (the slowest heading at
    /// that `j`), m/s.
    pub fn speed(&self) -> f64 {
        self.hi as f64 * self.cell / self.dt
    }

    /// Seconds to fly `way` home: every leg at the largest `j` in its own
    /// direction (a step at `j` reaches the square ring of `j` cells, so a
    /// leg at angle `a` from an axis flies `j r / cos a` a step, up to
    /// `sqrt 2` times the axis speed on a diagonal) with
    /// [`PATH_ALLOWANCE`], plus a turn about (half a circle at the
    /// smallest `j`: `4 lo` steps), the climb of `j` to the top (one a
    /// step), the slowing approach (`j` halved with the distance: `log2 hi`
    /// steps) and two steps more; and at every corner of the way another
    /// turn and climb (`4 lo + hi - lo` steps).
    pub fn time_home(&self, way: &Way) -> f64 {
        let (lo, hi) = (self.lo as f64, self.hi as f64);
        let corners = way
            .corners
            .unwrap_or(way.points.len().saturating_sub(2) as f64);
        let steps =
            4.0 * lo + (hi - lo) + hi.max(1.0).log2().ceil() + 2.0 + corners * (4.0 * lo + hi - lo);
        // Along a leg (dx, dy), a step covers the ring's `j r` on the
        // larger of the two axes.
        let axis: f64 = way
            .points
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).abs().max((w[1].1 - w[0].1).abs()))
            .sum();
        let axis = if way.blocked { way.length } else { axis };
        axis * (1.0 + PATH_ALLOWANCE) / self.speed() + steps * self.dt
    }

    /// The most one step can add to the time home: the time home grows
    /// with the distance flown at most (a shortest path is 1-Lipschitz in
    /// its start), and one step flies at most `hi sqrt(2)` cells.
    pub fn growth_per_step(&self) -> f64 {
        self.hi as f64 * self.cell * std::f64::consts::SQRT_2 * (1.0 + PATH_ALLOWANCE)
            / self.speed()
    }

    /// The radius around home within which a returning vehicle lands:
    /// a step at the smallest `j` and one cell more, diagonally.
    pub fn landing_radius(&self) -> f64 {
        (self.lo as f64 + 1.0) * self.cell * std::f64::consts::SQRT_2
    }
}

/// The turn beyond which a returning vehicle slows to turn
/// ([`baseline::cruise_jump`](super::baseline::cruise_jump)'s 30 degrees).
const SHARP: f64 = std::f64::consts::PI / 6.0;

/// The corners a way through `points` counts for its time home when its
/// gentle bends are flown as curves: a bend of more than 30 degrees counts
/// one corner, as every corner of a way around the denied areas does (the
/// vehicle slows to turn there, and climbs back), and a gentler one its
/// share of a right angle, so that a shore's many small bends round a
/// half circle count two corners, not one each.
pub fn bends(points: &[Point]) -> f64 {
    points
        .windows(3)
        .map(|w| {
            let a = (w[1].1 - w[0].1).atan2(w[1].0 - w[0].0);
            let b = (w[2].1 - w[1].1).atan2(w[2].0 - w[1].0);
            let turn = (b - a).rem_euclid(std::f64::consts::TAU);
            let turn = turn.min(std::f64::consts::TAU - turn);
            if turn > SHARP {
                1.0
            } else {
                turn / std::f64::consts::FRAC_PI_2
            }
        })
        .sum()
}

/// The time home `steps` steps from now at most, from `now` seconds home
/// at the last estimate (static areas: [`Cruise::growth_per_step`]).
pub fn needed_after(now: f64, steps: u32, c: &Cruise) -> f64 {
    now + steps as f64 * c.growth_per_step()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Geometry {
        Geometry::Polygon {
            points: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        }
    }

    #[test]
    fn a_clear_way_is_the_straight_line() {
        let w = way_home(
            (100.0, 100.0),
            (400.0, 500.0),
            &[],
            20.0,
            30.0,
            ((0.0, 0.0), (1000.0, 1000.0)),
        );
        assert_eq!(w.points, vec![(100.0, 100.0), (400.0, 500.0)]);
        assert_eq!(w.length, 500.0);
        assert!(!w.blocked);
        assert_eq!(w.next(), (400.0, 500.0));
    }

    #[test]
    fn the_way_around_a_square_bends_at_its_pushed_out_corners() {
        // A 200 m square between start and home; clearance 10 pushes the
        // corner (400, 400) out along the diagonal by 10 sqrt(2).
        let area = square(400.0, 400.0, 600.0, 600.0);
        let from = (300.0, 500.0);
        let home = (700.0, 500.0);
        let w = way_home(
            from,
            home,
            &[(area, 0.0)],
            5.0,
            10.0,
            ((0.0, 0.0), (1000.0, 1000.0)),
        );
        assert!(!w.blocked);
        assert_eq!(w.points.len(), 4, "{:?}", w.points);
        // Below or above: both are the same length; Dijkstra's tie-break
        // takes the first corner found, below.
        let (a, b) = (w.points[1], w.points[2]);
        assert!(
            (a.0 - 390.0).abs() < 1e-9 && (a.1 - 390.0).abs() < 1e-9,
            "{a:?}"
        );
        assert!(
            (b.0 - 610.0).abs() < 1e-9 && (b.1 - 390.0).abs() < 1e-9,
            "{b:?}"
        );
        // By hand: 2 * hypot(90, 110) + 220.
        let want = 2.0 * 90f64.hypot(110.0) + 220.0;
        assert!((w.length - want).abs() < 1e-9, "{} vs {want}", w.length);
    }

    #[test]
    fn a_reach_the_vehicle_is_inside_shrinks_to_where_it_is() {
        // A moving circle (radius 50 at (500, 300)) kept at the margin 20
        // plus a reach of 56 m; the vehicle 100 m from its centre on its
        // far side from home, 50 m from its edge: deep inside the 76 m
        // kept.
        let c = Geometry::Circle {
            x: 500.0,
            y: 300.0,
            radius: 50.0,
        };
        let a = 150f64.to_radians();
        let from = (500.0 + 100.0 * a.cos(), 300.0 + 100.0 * a.sin());
        let home = (1000.0, 300.0);
        let bounds = ((10.0, 10.0), (1990.0, 790.0));
        let way = |extra: f64| way_home(from, home, &[(c.clone(), extra)], 20.0, 24.0, bounds);
        let w = way(56.0);
        assert!(!w.blocked);
        // The reach shrinks to a metre short of the vehicle's 50 m: the
        // same way as an area kept at 49 m (to rounding).
        let shrunk = way(50.0 - 20.0 - 1.0);
        assert_eq!(w.points.len(), shrunk.points.len());
        for (p, q) in w.points.iter().zip(&shrunk.points) {
            assert!(dist(*p, *q) < 1e-9, "{p:?} {q:?}");
        }
        assert!((w.length - shrunk.length).abs() < 1e-9);
        // Kept at the full reach, the way's first corner was behind the
        // vehicle, farther from home (by hand: (405, 395), 602 m from home
        // against the vehicle's 589 m); now it is ahead, and every corner
        // keeps the vehicle's own distance from the area.
        let to_home = |p: Point| dist(p, home);
        assert!(to_home(w.next()) < to_home(from), "{:?}", w.points);
        let o = Obstacle::new(c.clone());
        for p in &w.points[1..w.points.len() - 1] {
            assert!(o.distance(*p) >= 49.0, "{p:?}");
        }
        // From outside the kept distance (140 m from the centre, 90 m
        // from the edge) the reach is whole: every corner is pushed out
        // by the clearance and the reach, 80 m from the edge.
        let outside = (500.0 + 140.0 * a.cos(), 300.0 + 140.0 * a.sin());
        let w = way_home(outside, home, &[(c, 56.0)], 20.0, 24.0, bounds);
        assert!(w.points.len() > 2, "{:?}", w.points);
        for p in &w.points[1..w.points.len() - 1] {
            assert!(o.distance(*p) >= 80.0 - 1e-9, "{p:?}");
        }
    }

    #[test]
    fn a_circle_stands_as_a_polygon_around_its_grown_circle() {
        let c = Geometry::Circle {
            x: 0.0,
            y: 0.0,
            radius: 100.0,
        };
        let k = corners(&c, 20.0);
        assert_eq!(k.len(), CIRCLE_SIDES);
        // Every edge's midpoint lies on the circle of radius 120.
        for i in 0..k.len() {
            let (a, b) = (k[i], k[(i + 1) % k.len()]);
            let mid = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
            assert!((mid.0.hypot(mid.1) - 120.0).abs() < 1e-9);
        }
        // Around the circle, the way is longer than the straight line and
        // shorter than the half circle of radius 120 plus the approach.
        let w = way_home(
            (-300.0, 0.0),
            (300.0, 0.0),
            &[(c.clone(), 0.0)],
            10.0,
            20.0,
            ((-1e9, -1e9), (1e9, 1e9)),
        );
        assert!(!w.blocked);
        assert!(w.length > 600.0 && w.length < 2.0 * 300.0 + 120.0 * std::f64::consts::PI);
        for p in &w.points {
            assert!(c.distance(*p) >= 20.0 - 1e-9, "{p:?}");
        }
    }

    #[test]
    fn a_concave_area_is_passed_around_its_hull() {
        // A U open to the west, start inside the pocket's mouth region
        // outside the polygon: the hull closes the pocket.
        let u = Geometry::Polygon {
            points: vec![
                [400.0, 300.0],
                [600.0, 300.0],
                [600.0, 700.0],
                [400.0, 700.0],
                [400.0, 600.0],
                [500.0, 600.0],
                [500.0, 400.0],
                [400.0, 400.0],
            ],
        };
        let hull = convex_hull(&[
            (400.0, 300.0),
            (600.0, 300.0),
            (600.0, 700.0),
            (400.0, 700.0),
            (500.0, 500.0),
        ]);
        assert_eq!(hull.len(), 4);
        let w = way_home(
            (300.0, 500.0),
            (700.0, 500.0),
            &[(u.clone(), 0.0)],
            5.0,
            10.0,
            ((0.0, 0.0), (1000.0, 1000.0)),
        );
        assert!(!w.blocked);
        // Around the hull's corner (400, 300) pushed out to (390, 290).
        let want = 2.0 * 90f64.hypot(210.0) + 220.0;
        assert!((w.length - want).abs() < 1e-9, "{} vs {want}", w.length);
        for k in 1..w.points.len() {
            assert!(u.segment_distance(w.points[k - 1], w.points[k]) > 5.0);
        }
    }

    #[test]
    fn a_wall_across_the_area_blocks_the_way() {
        let wall = square(480.0, -10.0, 520.0, 1010.0);
        let w = way_home(
            (100.0, 500.0),
            (900.0, 500.0),
            &[(wall, 0.0)],
            5.0,
            10.0,
            ((0.0, 0.0), (1000.0, 1000.0)),
        );
        assert!(w.blocked);
        assert_eq!(w.length, 800.0);
    }

    #[test]
    fn where_moving_areas_reach_closes_the_gap_the_way_goes_around_them_as_they_are() {
        // Two squares from the south and the north edge, 100 m apart: the
        // gap is open as they are (5 m margin each side) but closed by their
        // reach (60 m each), so no way keeps the reach: the way is the one
        // around the squares as they are, through the gap.
        let south = square(400.0, -10.0, 600.0, 560.0);
        let north = square(400.0, 660.0, 600.0, 1010.0);
        let (from, home) = ((300.0, 300.0), (800.0, 300.0));
        let bounds = ((0.0, 0.0), (1000.0, 1000.0));
        let areas = [(south.clone(), 60.0), (north.clone(), 60.0)];
        let w = way_home(from, home, &areas, 5.0, 10.0, bounds);
        assert!(!w.blocked);
        let now = [(south.clone(), 0.0), (north.clone(), 0.0)];
        assert_eq!(w, way_home(from, home, &now, 5.0, 10.0, bounds));
        let (mut closest, obstacles) = (
            f64::INFINITY,
            [Obstacle::new(south.clone()), Obstacle::new(north.clone())],
        );
        for k in 1..w.points.len() {
            for o in &obstacles {
                assert!(o.segment_clear(w.points[k - 1], w.points[k], 5.0));
                closest = closest.min(o.shape.segment_distance(w.points[k - 1], w.points[k]));
            }
        }
        // Within the reach: not a way that keeps it.
        assert!(closest < 65.0, "{closest}");
        // A wall blocked as it is now too: the straight line, blocked.
        let wall = [(square(480.0, -10.0, 520.0, 1010.0), 30.0)];
        let w = way_home((100.0, 500.0), home, &wall, 5.0, 10.0, bounds);
        assert!(w.blocked);
        assert_eq!(w.points, vec![(100.0, 500.0), home]);
        assert_eq!(w.length, 700f64.hypot(200.0));
    }

    #[test]
    fn an_end_inside_the_margin_keeps_to_its_own_clearance() {
        // Home 3 m from the square's edge, margin 20: the way still ends.
        let area = square(400.0, 400.0, 600.0, 600.0);
        let w = way_home(
            (100.0, 500.0),
            (397.0, 500.0),
            &[(area, 0.0)],
            20.0,
            30.0,
            ((0.0, 0.0), (1000.0, 1000.0)),
        );
        assert!(!w.blocked);
        assert_eq!(w.length, 297.0);
    }

    #[test]
    fn a_point_along_the_way() {
        let w = Way {
            points: vec![(0.0, 0.0), (300.0, 400.0), (300.0, 1000.0)],
            length: 1100.0,
            blocked: false,
            corners: None,
        };
        assert_eq!(along(&w, 250.0), (150.0, 200.0));
        assert_eq!(along(&w, 600.0), (300.0, 500.0));
        assert_eq!(along(&w, 5000.0), (300.0, 1000.0));
        assert_eq!(along(&w, 0.0), (0.0, 0.0));
    }

    #[test]
    fn the_quickest_clear_way_is_chosen_and_kept_within_the_switch_share() {
        // The quickest clear way, a blocked one never before a clear one.
        assert_eq!(
            choose_home(
                &[(false, 90.0), (false, 40.0), (true, 10.0)],
                None,
                f64::INFINITY
            ),
            1
        );
        assert_eq!(
            choose_home(&[(true, 30.0), (true, 20.0)], None, f64::INFINITY),
            1
        );
        // A tie: the first (the vehicle's own launch point).
        assert_eq!(
            choose_home(&[(false, 40.0), (false, 40.0)], None, f64::INFINITY),
            0
        );
        // Heading for 0 at 50 s: 41 s elsewhere is within 20 % (40 s is
        // the line), 39 s is not.
        assert_eq!(
            choose_home(&[(false, 50.0), (false, 41.0)], Some(0), f64::INFINITY),
            0
        );
        assert_eq!(
            choose_home(&[(false, 50.0), (false, 39.0)], Some(0), f64::INFINITY),
            1
        );
        // Its way blocked while another is clear: it turns, however far.
        assert_eq!(
            choose_home(&[(true, 5.0), (false, 400.0)], Some(0), f64::INFINITY),
            1
        );
        // Every way blocked: the same rule among them.
        assert_eq!(
            choose_home(&[(true, 50.0), (true, 45.0)], Some(0), f64::INFINITY),
            0
        );
        // An aim past the end (sites gone) falls back to the best.
        assert_eq!(choose_home(&[(false, 50.0)], Some(3), f64::INFINITY), 0);
        // What is left decides: 180 s do not cover the kept 200 s but do
        // the other 170 s (less than 20 % quicker), so it turns; with
        // 210 s left it keeps its place, and with 160 s, which covers
        // neither, too.
        let ways = [(false, 200.0), (false, 170.0)];
        assert_eq!(choose_home(&ways, Some(0), 180.0), 1);
        assert_eq!(choose_home(&ways, Some(0), 210.0), 0);
        assert_eq!(choose_home(&ways, Some(0), 160.0), 0);
    }

    #[test]
    fn bends_count_a_sharp_turn_one_corner_and_add_up_the_gentle_ones() {
        // Sharp bends (over 30 degrees) are a corner each, a hairpin too.
        let square = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)];
        assert_eq!(bends(&square), 2.0);
        assert_eq!(bends(&[(0.0, 0.0), (100.0, 0.0), (0.0, 0.0)]), 1.0);
        // A gentle one (20 degrees) its share of a right angle; a
        // straight line and a lone leg none.
        let a = 20f64.to_radians();
        let gentle = [
            (0.0, 0.0),
            (100.0, 0.0),
            (100.0 + a.cos() * 100.0, a.sin() * 100.0),
        ];
        assert!((bends(&gentle) - 20.0 / 90.0).abs() < 1e-12);
        assert_eq!(bends(&[(0.0, 0.0), (50.0, 0.0), (100.0, 0.0)]), 0.0);
        assert_eq!(bends(&[(0.0, 0.0), (50.0, 0.0)]), 0.0);
        // Twelve bends of 15 degrees round half a dodecagon's circle: a
        // half turn, two corners, however many points.
        let arc: Vec<Point> = (0..=13)
            .map(|k| {
                let a = (k as f64 * 15.0).to_radians();
                (a.cos() * 100.0, a.sin() * 100.0)
            })
            .collect();
        assert!((bends(&arc) - 2.0).abs() < 1e-9, "{}", bends(&arc));
    }

    #[test]
    fn time_home_by_hand() {
        // lo 1, hi 8, 10 m cells, 1 s: 80 m/s; 800 m take 11 s with the
        // allowance; steps 4 + 7 + 3 + 2 = 16.
        let c = Cruise {
            lo: 1,
            hi: 8,
            cell: 10.0,
            dt: 1.0,
        };
        assert_eq!(c.speed(), 80.0);
        let straight = Way {
            points: vec![(0.0, 0.0), (800.0, 0.0)],
            length: 800.0,
            blocked: false,
            corners: None,
        };
        assert!((c.time_home(&straight) - (11.0 + 16.0)).abs() < 1e-9);
        // A diagonal of 800 sqrt 2 m flies 800 m a side: the same time.
        let diagonal = Way {
            points: vec![(0.0, 0.0), (800.0, 800.0)],
            length: 800.0 * std::f64::consts::SQRT_2,
            blocked: false,
            corners: None,
        };
        assert!((c.time_home(&diagonal) - (11.0 + 16.0)).abs() < 1e-9);
        // One corner (legs of 400 and 400 along x): 800 m at 80 m/s with
        // the allowance, and another 4 + 7 steps.
        let bent = Way {
            points: vec![(0.0, 0.0), (400.0, 300.0), (800.0, 0.0)],
            length: 1000.0,
            blocked: false,
            corners: None,
        };
        assert!((c.time_home(&bent) - (11.0 + 16.0 + 11.0)).abs() < 1e-9);
        // The same way counted by its bends: a turn of 2 atan(3/4), 73.7
        // degrees, is one corner; given a quarter of one, the time has a
        // quarter of its steps.
        assert_eq!(bends(&bent.points), 1.0);
        let curved = Way {
            corners: Some(0.25),
            ..bent.clone()
        };
        assert!((c.time_home(&curved) - (11.0 + 16.0 + 11.0 * 0.25)).abs() < 1e-9);
        assert!((c.growth_per_step() - 1.1 * std::f64::consts::SQRT_2).abs() < 1e-12);
        assert!(
            (needed_after(27.0, 2, &c) - (27.0 + 2.2 * std::f64::consts::SQRT_2)).abs() < 1e-12
        );
        assert!((c.landing_radius() - 20.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
    }
}
