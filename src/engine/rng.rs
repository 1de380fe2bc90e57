//! Random streams. Every random draw of a run comes from a ChaCha8 stream
//! named by (run seed, purpose, UAV, step), so no result depends on the
//! order in which anything runs or on how many threads run it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is for.
#[derive(Clone, Copy, Debug)]
#[repr(u64)]
pub enum Purpose {
    Targets = 1,
    DeniedAreas = 2,
    Sensing = 3,
    Comms = 4,
    Solver = 5,
    Drift = 6,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream for `(seed, purpose, uav, step)`.
pub fn stream(seed: u64, purpose: Purpose, uav: u64, step: u64) -> ChaCha8Rng {
    let mut h = splitmix(seed);
    for x in [purpose as u64, uav, step] {
        h = splitmix(h ^ x);
    }
    ChaCha8Rng::seed_from_u64(h)
}

/// A standard normal draw (Box-Muller).
pub fn normal<R: rand::Rng>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, Purpose::Sensing, 1, 10).random();
        let b: u64 = stream(7, Purpose::Sensing, 1, 10).random();
        let c: u64 = stream(7, Purpose::Sensing, 1, 11).random();
        let d: u64 = stream(7, Purpose::Comms, 1, 10).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut r = stream(1, Purpose::Targets, 0, 0);
        let xs: Vec<f64> = (0..20_000).map(|_| normal(&mut r)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }
}
