//! The documented defaults of the mission document's fields.

use super::{CommsMode, Forward};

pub fn dt() -> f64 {
    1.0
}
pub fn duration() -> f64 {
    900.0
}
pub fn cell() -> f64 {
    4.0
}
pub fn p_floor() -> f64 {
    0.01
}
pub fn p_d() -> f64 {
    0.8
}
pub fn p_f() -> f64 {
    1e-4
}
/// The published threshold (spec 11).
pub fn delta_p() -> f64 {
    0.8
}
pub fn confirm_detections() -> u16 {
    2
}
/// From experiments: with 1, S1 on paper-homogeneous left a target
/// detected once unconfirmed for minutes (mean time to find all 180 s
/// over seeds 0-9); with 10, 145 s, and S3 134 s.
pub fn tentative_weight() -> f64 {
    10.0
}
pub fn comms_mode() -> CommsMode {
    CommsMode::Range
}
pub fn history() -> usize {
    100
}
pub fn forward() -> Forward {
    Forward::All
}
pub fn w1() -> f64 {
    0.8
}
pub fn w2() -> f64 {
    0.04
}
/// The published code uses 3; with eq. 7's k = 10 that makes one
/// neighbour within 200 m cost more than a whole footprint of prior
/// probability, and UAVs that know each other's positions (ideal
/// communication) push each other away from the last targets: over
/// seeds 0-9 of paper-homogeneous S1, all five targets were found
/// within 300 s in 1 run of 10 at w3 = 3 and in 10 of 10 at w3 = 0.3.
pub fn w3() -> f64 {
    0.3
}
pub fn k() -> f64 {
    10.0
}
pub fn mu() -> f64 {
    6e-3
}
pub fn d_max() -> f64 {
    200.0
}
pub fn altitude_band() -> f64 {
    50.0
}
pub fn border_cells() -> i32 {
    2
}
pub fn denied_margin() -> f64 {
    20.0
}
pub fn near_miss() -> f64 {
    10.0
}
/// HEDAC's length scale of 75 m (with `beta = 1`), the scale of the
/// issue's reference implementation and of a footprint's few widths.
pub fn hedac_alpha() -> f64 {
    75.0 * 75.0
}
pub fn potential_beta() -> f64 {
    1.0
}
/// Four 4 m cells a block: the potential varies over tens of metres.
pub fn potential_cell() -> f64 {
    16.0
}
pub fn potential_every() -> f64 {
    5.0
}
/// The guided term looks further than HEDAC: 150 m, about the MPC's
/// horizon again beyond it. Tuned with the weight on seeds 500-519 of
/// `paper-homogeneous` `S1-offset` and `S2-offset` and `paper-dynamic`
/// `S1` (75 and 150 m; weights 0.5, 1, 2 and 8), never on the report's
/// seeds.
pub fn guided_alpha() -> f64 {
    150.0 * 150.0
}
/// Blocks of 32 m: a fifth of the guided length scale.
pub fn guided_cell() -> f64 {
    32.0
}
/// Eight steps of search at the potential per predicted state, with an
/// eighth of eq. 13's environment weight (`guided_environment`). Tuned
/// together (session 18) on seeds 500-539 of `paper-homogeneous` `S1`,
/// `S2`, `S1-offset`, `S2-offset` and `paper-dynamic` `S1` and `S3`,
/// never on the report's seeds: weights 2, 4, 8, 16 against `w2` of
/// 0.04, 0.02, 0.01, 0.005, 0.0025 and 0. Either change alone stayed
/// within noise of the MPC (why the first tuning, one at a time, kept
/// weight 2 and the whole `w2`); together they find all targets in
/// 0.38-0.75 of the MPC's time on every one of those six.
pub fn guided_weight() -> f64 {
    8.0
}
/// An eighth of `w2` (0.005 of the default 0.04): unexplored ground's
/// uncertainty `chi` is nearly uniform and at the full weight pulls the
/// rotors off the prior's peaks before their ground has been looked at
/// again; the potential slopes towards what is left to find instead.
pub fn guided_environment() -> f64 {
    0.125
}

/// The `p` a segment prior gives its densest cell: the paper's blob peak.
pub fn segment_peak() -> f64 {
    0.3
}

pub fn is_segment_peak(v: &f64) -> bool {
    *v == segment_peak()
}
