//! Geometry of denied areas: circles and polygons, static or moving with a
//! constant velocity that bounces off the task area's boundary (model spec
//! sections 5.2 and 6).
//!
//! Motion is analytic: the position at any time is a folded (triangle-wave)
//! function of the reference position, velocity and elapsed time, so the
//! world and a UAV predicting a denied area it has seen compute the same
//! position without stepping.

use serde::{Deserialize, Serialize};

/// `sqrt(x^2 + y^2)` without libm's overflow care (4x faster than
/// `f64::hypot`); distances here are far from overflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// A shape in the local frame, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Geometry {
    Circle { x: f64, y: f64, radius: f64 },
    Polygon { points: Vec<[f64; 2]> },
}

/// Signed area of a polygon (positive counter-clockwise).
pub fn polygon_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

fn point_segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 {
        0.0
    } else {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    };
    hypot(p.0 - a.0 - t * dx, p.1 - a.1 - t * dy)
}

fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

fn segments_intersect(p1: (f64, f64), p2: (f64, f64), q1: (f64, f64), q2: (f64, f64)) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0))
}

impl Geometry {
    fn edges(points: &[[f64; 2]]) -> impl Iterator<Item = ((f64, f64), (f64, f64))> + '_ {
        let n = points.len();
        (0..n).map(move |i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            ((a[0], a[1]), (b[0], b[1]))
        })
    }

    fn contains_polygon(points: &[[f64; 2]], p: (f64, f64)) -> bool {
        // Even-odd rule.
        let mut inside = false;
        for (a, b) in Self::edges(points) {
            if (a.1 > p.1) != (b.1 > p.1) {
                let x = a.0 + (p.1 - a.1) / (b.1 - a.1) * (b.0 - a.0);
                if p.0 < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Signed distance from a point: negative inside.
    pub fn distance(&self, p: (f64, f64)) -> f64 {
        match self {
            Geometry::Circle { x, y, radius } => hypot(p.0 - x, p.1 - y) - radius,
            Geometry::Polygon { points } => {
                let d = Self::edges(points)
                    .map(|(a, b)| point_segment_distance(p, a, b))
                    .fold(f64::INFINITY, f64::min);
                if Self::contains_polygon(points, p) {
                    -d
                } else {
                    d
                }
            }
        }
    }

    /// Distance from the segment `a-b` to the shape; `<= 0` when the segment
    /// touches or enters it.
    pub fn segment_distance(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        match self {
            Geometry::Circle { x, y, radius } => point_segment_distance((*x, *y), a, b) - radius,
            Geometry::Polygon { points } => {
                let da = self.distance(a);
                let db = self.distance(b);
                if da <= 0.0 || db <= 0.0 {
                    return da.min(db);
                }
                if Self::edges(points).any(|(p, q)| segments_intersect(a, b, p, q)) {
                    return 0.0;
                }
                points
                    .iter()
                    .map(|v| point_segment_distance((v[0], v[1]), a, b))
                    .fold(da.min(db), f64::min)
            }
        }
    }

    /// The shape moved by `(dx, dy)`.
    pub fn translated(&self, dx: f64, dy: f64) -> Geometry {
        match self {
            Geometry::Circle { x, y, radius } => Geometry::Circle {
                x: x + dx,
                y: y + dy,
                radius: *radius,
            },
            Geometry::Polygon { points } => Geometry::Polygon {
                points: points.iter().map(|p| [p[0] + dx, p[1] + dy]).collect(),
            },
        }
    }

    /// Reference point (circle centre, polygon bounding-box centre) and the
    /// extents `(min_x, max_x, min_y, max_y)` relative to it.
    pub fn anchor(&self) -> ((f64, f64), (f64, f64, f64, f64)) {
        match self {
            Geometry::Circle { x, y, radius } => ((*x, *y), (-radius, *radius, -radius, *radius)),
            Geometry::Polygon { points } => {
                let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for p in points {
                    x0 = x0.min(p[0]);
                    x1 = x1.max(p[0]);
                    y0 = y0.min(p[1]);
                    y1 = y1.max(p[1]);
                }
                let c = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
                (c, (x0 - c.0, x1 - c.0, y0 - c.1, y1 - c.1))
            }
        }
    }

    /// Radius of a circle around the anchor that holds the shape.
    pub fn bounding_radius(&self) -> f64 {
        let (_, (x0, x1, y0, y1)) = self.anchor();
        hypot(x0.abs().max(x1), y0.abs().max(y1))
    }
}

/// A shape with its bounding circle, for fast clearance tests in the
/// planner's inner loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub shape: Geometry,
    /// How fast it moves, m/s.
    pub speed: f64,
    centre: (f64, f64),
    radius: f64,
}

impl Obstacle {
    pub fn new(shape: Geometry) -> Self {
        Self::moving(shape, 0.0)
    }

    /// An obstacle moving at `speed`.
    pub fn moving(shape: Geometry, speed: f64) -> Self {
        let (centre, _) = shape.anchor();
        let radius = shape.bounding_radius();
        Obstacle {
            shape,
            speed,
            centre,
            radius,
        }
    }

    /// True when the segment `a-b` keeps more than `margin` from the shape.
    #[inline]
    pub fn segment_clear(&self, a: (f64, f64), b: (f64, f64), margin: f64) -> bool {
        point_segment_distance(self.centre, a, b) > self.radius + margin
            || self.shape.segment_distance(a, b) > margin
    }

    /// True when the point keeps more than `margin` from the shape.
    #[inline]
    pub fn point_clear(&self, p: (f64, f64), margin: f64) -> bool {
        hypot(p.0 - self.centre.0, p.1 - self.centre.1) > self.radius + margin
            || self.shape.distance(p) > margin
    }

    /// A lower bound of the distance from `p` to the shape, exact when the
    /// point is near it.
    #[inline]
    pub fn distance(&self, p: (f64, f64)) -> f64 {
        self.shape.distance(p)
    }

    /// Bounding circle.
    pub fn bounds(&self) -> ((f64, f64), f64) {
        (self.centre, self.radius)
    }
}

/// A denied area's motion law: its shape at a reference time, and a
/// constant velocity folded into the area (it bounces off the boundary).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MovingArea {
    pub id: u32,
    /// The shape at `t_ref`.
    pub shape: Geometry,
    pub t_ref: f64,
    /// Velocity at `t_ref`, m/s.
    pub velocity: (f64, f64),
    /// Vehicles flying higher than this are not affected, metres.
    pub ceiling: f64,
    /// The anchor's admissible box, from the area size and the extents.
    lo: (f64, f64),
    hi: (f64, f64),
}

/// Position and velocity along one axis of a point that starts at `start`,
/// moves at `v` and reflects off `lo` and `hi` (a triangle wave).
fn fold(start: f64, v: f64, tau: f64, lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if v == 0.0 || span <= 0.0 {
        return (start, 0.0);
    }
    let m = ((start - lo) + v * tau).rem_euclid(2.0 * span);
    if m <= span {
        (lo + m, v)
    } else {
        (lo + 2.0 * span - m, -v)
    }
}

impl MovingArea {
    /// A denied area of a `width x height` task area.
    pub fn new(
        id: u32,
        shape: Geometry,
        t_ref: f64,
        velocity: (f64, f64),
        width: f64,
        height: f64,
    ) -> Self {
        let (c, (x0, x1, y0, y1)) = shape.anchor();
        let lo = (-x0, -y0);
        let hi = (width - x1, height - y1);
        // An area wider than the task area, or starting outside its box,
        // stays where the fold puts it; keep the box non-empty.
        let lo = (lo.0.min(c.0).min(hi.0), lo.1.min(c.1).min(hi.1));
        let hi = (hi.0.max(c.0).max(lo.0), hi.1.max(c.1).max(lo.1));
        MovingArea {
            id,
            shape,
            t_ref,
            velocity,
            ceiling: f64::INFINITY,
            lo,
            hi,
        }
    }

    /// The same area with a ceiling.
    pub fn with_ceiling(mut self, ceiling: Option<f64>) -> Self {
        self.ceiling = ceiling.unwrap_or(f64::INFINITY);
        self
    }

    /// True when it constrains a vehicle flying at `altitude`.
    pub fn affects(&self, altitude: f64) -> bool {
        altitude <= self.ceiling
    }

    /// True when it never moves.
    pub fn is_static(&self) -> bool {
        self.velocity == (0.0, 0.0)
    }

    /// Anchor position and velocity at time `t`.
    pub fn state_at(&self, t: f64) -> ((f64, f64), (f64, f64)) {
        let (c, _) = self.shape.anchor();
        if self.is_static() {
            return (c, (0.0, 0.0));
        }
        let tau = t - self.t_ref;
        let (x, vx) = fold(c.0, self.velocity.0, tau, self.lo.0, self.hi.0);
        let (y, vy) = fold(c.1, self.velocity.1, tau, self.lo.1, self.hi.1);
        ((x, y), (vx, vy))
    }

    /// The shape at time `t`.
    pub fn geometry_at(&self, t: f64) -> Geometry {
        if self.is_static() {
            return self.shape.clone();
        }
        let (c, _) = self.shape.anchor();
        let ((x, y), _) = self.state_at(t);
        self.shape.translated(x - c.0, y - c.1)
    }

    /// The same law re-anchored at time `t` (what an observer records).
    pub fn snapshot(&self, t: f64) -> MovingArea {
        let (_, v) = self.state_at(t);
        MovingArea {
            shape: self.geometry_at(t),
            t_ref: t,
            velocity: v,
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Geometry {
        Geometry::Polygon {
            points: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
        }
    }

    #[test]
    fn distances_by_hand() {
        let c = Geometry::Circle {
            x: 0.0,
            y: 0.0,
            radius: 5.0,
        };
        assert_eq!(c.distance((3.0, 4.0)), 0.0);
        assert_eq!(c.distance((6.0, 8.0)), 5.0);
        assert_eq!(c.segment_distance((-10.0, 6.0), (10.0, 6.0)), 1.0);
        let s = square();
        assert_eq!(s.distance((5.0, 5.0)), -5.0);
        assert_eq!(s.distance((13.0, 14.0)), 5.0);
        // A segment through the square but with both ends outside.
        assert_eq!(s.segment_distance((-5.0, 5.0), (15.0, 5.0)), 0.0);
        assert_eq!(s.segment_distance((-5.0, 12.0), (15.0, 12.0)), 2.0);
        assert_eq!(
            polygon_area(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]),
            100.0
        );
    }

    #[test]
    fn moving_area_bounces_off_the_boundary() {
        let c = Geometry::Circle {
            x: 50.0,
            y: 50.0,
            radius: 10.0,
        };
        let a = MovingArea::new(0, c, 0.0, (4.0, 0.0), 100.0, 100.0);
        // x runs 50 -> 90 (10 s), back to 10 (30 s), to 50 (40 s).
        assert_eq!(a.state_at(5.0).0, (70.0, 50.0));
        assert_eq!(a.state_at(10.0).0.0, 90.0);
        let ((x, _), (vx, _)) = a.state_at(15.0);
        assert_eq!((x, vx), (70.0, -4.0));
        assert_eq!(a.state_at(30.0).0.0, 10.0);
        assert_eq!(a.state_at(40.0).0.0, 50.0);
        // A snapshot predicts the same future.
        let s = a.snapshot(15.0);
        for t in [15.0, 22.0, 37.5, 80.0] {
            assert!(
                (s.state_at(t).0.0 - a.state_at(t).0.0).abs() < 1e-9,
                "t={t}"
            );
        }
        let neg = MovingArea::new(
            0,
            Geometry::Circle {
                x: 50.0,
                y: 50.0,
                radius: 10.0,
            },
            0.0,
            (-4.0, 0.0),
            100.0,
            100.0,
        );
        assert_eq!(neg.state_at(5.0), ((30.0, 50.0), (-4.0, 0.0)));
        assert_eq!(neg.state_at(15.0), ((30.0, 50.0), (4.0, 0.0)));
    }
}
