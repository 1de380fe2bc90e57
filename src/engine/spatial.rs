//! Neighbour search: a uniform grid of buckets over the vehicles'
//! positions, so that the pairs within a distance (radio links, near
//! misses) are found without looking at every pair (issue 14, fleets of a
//! hundred).
//!
//! Buckets are `side` metres square; every pair closer than `side` lies in
//! the same or adjacent buckets, so [`Buckets::near`] returns a superset
//! of the points within `side` of a point, in increasing index order (the
//! caller checks the distance, and loops that draw random numbers per pair
//! keep the order of the all-pairs loop they replace). The bucket grid
//! never has more than about four buckets per point: on a sparse spread
//! buckets grow, which only adds candidates.

/// Points bucketed by position.
#[derive(Clone, Debug)]
pub struct Buckets {
    origin: (f64, f64),
    side: f64,
    nx: usize,
    ny: usize,
    /// `start[b]..start[b + 1]` indexes `items` for bucket `b`.
    start: Vec<u32>,
    /// Point indices by bucket, increasing within a bucket.
    items: Vec<u32>,
}

impl Buckets {
    /// Buckets `side` metres square over the points `include` admits.
    pub fn new(points: &[(f64, f64)], side: f64, include: impl Fn(usize) -> bool) -> Buckets {
        let chosen: Vec<usize> = (0..points.len())
            .filter(|&k| include(k) && points[k].0.is_finite() && points[k].1.is_finite())
            .collect();
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for &k in &chosen {
            let (x, y) = points[k];
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        if chosen.is_empty() {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        let most = 4 * chosen.len() + 16;
        let mut side = if side.is_finite() && side > 0.0 {
            side
        } else {
            f64::MAX
        };
        let cells = |s: f64, span: f64| ((span / s).floor() as usize).saturating_add(1);
        while cells(side, x1 - x0).saturating_mul(cells(side, y1 - y0)) > most {
            side *= 2.0;
        }
        let (nx, ny) = (cells(side, x1 - x0), cells(side, y1 - y0));
        let mut b = Buckets {
            origin: (x0, y0),
            side,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::with_capacity(chosen.len()),
        };
        let ids: Vec<usize> = chosen.iter().map(|&k| b.bucket(points[k])).collect();
        for &id in &ids {
            b.start[id + 1] += 1;
        }
        for i in 0..nx * ny {
            b.start[i + 1] += b.start[i];
        }
        let mut fill = b.start.clone();
        b.items = vec![0; chosen.len()];
        for (&k, &id) in chosen.iter().zip(&ids) {
            b.items[fill[id] as usize] = k as u32;
            fill[id] += 1;
        }
        b
    }

    /// Bucket coordinates of a point, clamped into the grid.
    fn cell(&self, p: (f64, f64)) -> (usize, usize) {
        let c = |v: f64, o: f64, n: usize| {
            let k = ((v - o) / self.side).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(n - 1)
            }
        };
        (
            c(p.0, self.origin.0, self.nx),
            c(p.1, self.origin.1, self.ny),
        )
    }

    fn bucket(&self, p: (f64, f64)) -> usize {
        let (bx, by) = self.cell(p);
        by * self.nx + bx
    }

    /// Every bucketed point that may lie within `side` of `p` (a superset),
    /// into `out` in increasing order.
    pub fn near(&self, p: (f64, f64), out: &mut Vec<usize>) {
        out.clear();
        let (bx, by) = self.cell(p);
        for y in by.saturating_sub(1)..(by + 2).min(self.ny) {
            for x in bx.saturating_sub(1)..(bx + 2).min(self.nx) {
                let b = y * self.nx + x;
                let (s, e) = (self.start[b] as usize, self.start[b + 1] as usize);
                out.extend(self.items[s..e].iter().map(|&k| k as usize));
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(points: &[(f64, f64)], p: (f64, f64), r: f64) -> Vec<usize> {
        (0..points.len())
            .filter(|&k| (points[k].0 - p.0).hypot(points[k].1 - p.1) <= r)
            .collect()
    }

    #[test]
    fn finds_every_point_within_the_side_in_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (n, span, r) in [(100, 4_000.0, 160.0), (7, 50.0, 300.0), (128, 1e6, 1.0)] {
            let points: Vec<(f64, f64)> = (0..n)
                .map(|_| (rng.random_range(0.0..span), rng.random_range(0.0..span)))
                .collect();
            let b = Buckets::new(&points, r, |_| true);
            assert!(b.nx * b.ny <= 4 * n + 16);
            let mut out = Vec::new();
            for &p in &points {
                b.near(p, &mut out);
                assert!(out.windows(2).all(|w| w[0] < w[1]));
                let within: Vec<usize> = out
                    .iter()
                    .copied()
                    .filter(|&k| (points[k].0 - p.0).hypot(points[k].1 - p.1) <= r)
                    .collect();
                assert_eq!(within, brute(&points, p, r));
            }
        }
    }

    #[test]
    fn leaves_out_what_it_is_told_to_and_survives_odd_input() {
        let points = [(0.0, 0.0), (1.0, 0.0), (f64::NAN, 2.0), (2.0, 0.0)];
        let b = Buckets::new(&points, 10.0, |k| k != 1);
        let mut out = Vec::new();
        b.near((0.5, 0.0), &mut out);
        assert_eq!(out, vec![0, 3]);
        // Nothing bucketed, a zero or infinite side: no panic.
        Buckets::new(&points, 0.0, |_| false).near((0.0, 0.0), &mut out);
        assert!(out.is_empty());
        Buckets::new(&points, f64::INFINITY, |_| true).near((1e9, -1e9), &mut out);
        assert_eq!(out, vec![0, 1, 3]);
    }
}
