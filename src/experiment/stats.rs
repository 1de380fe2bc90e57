//! Statistics of Monte Carlo runs: means with seeded percentile-bootstrap
//! 95% intervals (and Student-t ones), shares with Wilson 95% intervals.
//!
//! The bootstrap resamples the runs [`RESAMPLES`] times with replacement
//! from a ChaCha stream named by a caller-given key, so an interval is a
//! pure function of the data and the key: experiments give the same
//! intervals on every machine and any number of threads.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 2_000;

/// A mean (or share) with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

/// Two-sided 97.5% quantile of Student's t with `df` degrees of freedom.
pub fn t_quantile(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        31..=60 => 2.042 - (df - 30) as f64 * (2.042 - 2.000) / 30.0,
        61..=120 => 2.000 - (df - 60) as f64 * (2.000 - 1.980) / 60.0,
        _ => 1.960,
    }
}

/// Mean of `xs` with a Student-t 95% interval (a point for one sample).
pub fn mean_interval(xs: &[f64]) -> Estimate {
    let n = xs.len();
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Estimate {
            mean,
            lo: mean,
            hi: mean,
        };
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile(n - 1) * (var / n as f64).sqrt();
    Estimate {
        mean,
        lo: mean - half,
        hi: mean + half,
    }
}

/// Mean of `xs` with a percentile-bootstrap 95% interval from the stream
/// `key` (a point for one sample).
pub fn bootstrap_mean(xs: &[f64], key: u64) -> Estimate {
    bootstrap(xs.len(), key, |idx| {
        idx.iter().map(|&i| xs[i]).sum::<f64>() / idx.len() as f64
    })
}

/// The statistic `f` of resampled index sets of `0..n` with its
/// percentile-bootstrap 95% interval; `f(0..n)` is the estimate.
pub fn bootstrap(n: usize, key: u64, f: impl Fn(&[usize]) -> f64) -> Estimate {
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let all: Vec<usize> = (0..n).collect();
    let mean = f(&all);
    if n == 1 {
        return Estimate {
            mean,
            lo: mean,
            hi: mean,
        };
    }
    let mut rng = ChaCha8Rng::seed_from_u64(key);
    let mut idx = vec![0usize; n];
    let mut stats: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            for k in idx.iter_mut() {
                *k = rng.random_range(0..n);
            }
            f(&idx)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[((q * (RESAMPLES - 1) as f64).round() as usize).min(RESAMPLES - 1)];
    Estimate {
        mean,
        lo: at(0.025),
        hi: at(0.975),
    }
}

/// A stream key from parts (experiment seed, variant, metric, step).
pub fn key(parts: &[u64]) -> u64 {
    // SplitMix64 over the parts: distinct parts give unrelated streams.
    parts.iter().fold(0x853C_49E6_748F_EA9B, |h, &p| {
        let mut z = (h ^ p).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    })
}

/// Share of `hits` in `n` with the Wilson 95% interval.
pub fn share_interval(hits: usize, n: usize) -> Estimate {
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        };
    }
    let z = 1.959_964f64;
    let (p, nf) = (hits as f64 / n as f64, n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    Estimate {
        mean: p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_interval_by_hand() {
        // mean 2, s = 1, n = 3: half width = 4.303 / sqrt 3 = 2.48434
        let e = mean_interval(&[1.0, 2.0, 3.0]);
        assert_eq!(e.mean, 2.0);
        assert!((e.hi - 2.0 - 4.303 / 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_is_seeded_and_brackets_the_mean() {
        let xs: Vec<f64> = (0..20).map(|i| (i * 7 % 11) as f64).collect();
        let a = bootstrap_mean(&xs, 42);
        let b = bootstrap_mean(&xs, 42);
        assert_eq!(a, b);
        assert_eq!(a.mean, xs.iter().sum::<f64>() / 20.0);
        assert!(a.lo < a.mean && a.mean < a.hi, "{a:?}");
        // Close to the t interval for a sample like this one.
        let t = mean_interval(&xs);
        assert!((a.hi - a.lo) / (t.hi - t.lo) > 0.8 && (a.hi - a.lo) / (t.hi - t.lo) < 1.2);
        assert_ne!(bootstrap_mean(&xs, 43), a);
        // Constant data: a point.
        let c = bootstrap_mean(&[3.0; 5], 1);
        assert_eq!((c.lo, c.mean, c.hi), (3.0, 3.0, 3.0));
        // By hand for two samples: resample means are 1, 1.5 or 2 with
        // probabilities 1/4, 1/2, 1/4, so the 2.5% and 97.5% points are 1 and 2.
        let two = bootstrap_mean(&[1.0, 2.0], 7);
        assert_eq!((two.lo, two.mean, two.hi), (1.0, 1.5, 2.0));
    }

    #[test]
    fn wilson_by_hand() {
        // 8 of 10: centre (0.8 + 0.19207)/1.38415 = 0.71674, half 0.22698
        let e = share_interval(8, 10);
        assert!(
            (e.lo - 0.4902).abs() < 1e-3 && (e.hi - 0.9433).abs() < 1e-3,
            "{e:?}"
        );
        let all = share_interval(10, 10);
        assert!(all.hi > 1.0 - 1e-12 && all.hi <= 1.0);
        assert!(all.lo > 0.69 && all.lo < 0.73);
    }
}
