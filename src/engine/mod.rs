//! The cooperative search itself: pure, synchronous, deterministic from a
//! seed. No I/O, no async runtime, no database: the server and the command
//! line drive a [`sim::Simulation`] and observe what each step returns.
//!
//! | module | paper | what |
//! |---|---|---|
//! | [`grid`] | eq. 25 | cells and coordinates |
//! | [`area`] | — | polygon areas with holes: the searched and flyable cells |
//! | [`belief`] | eqs. 3-6 | existence probability and uncertainty maps |
//! | [`sensor`] | sec. III | footprints and the planner's span tables |
//! | [`motion`] | eqs. 15-24 | the jump grid and usable `j` |
//! | [`objective`] | eqs. 2, 6, 7, 11-13 | what a sequence is worth |
//! | [`potential`] | — | the screened Poisson potential of HEDAC and the guided MPC |
//! | [`solver`] | sec. V.B | exact search and the genetic algorithm |
//! | [`expert`] | Table 2, eqs. 26-29 | online `j`, `m`, `kw` |
//! | [`threat`] | sec. V.B | denied-area geometry and motion |
//! | [`comms`] | sec. VI | message packages, replay, forwarding |
//! | [`world`] | sec. VII | true targets and denied areas |
//! | [`drift`] | — | targets that drift and the maps that predict it |
//! | [`homing`] | — | the way home around known denied areas, and its time |
//! | [`geodesic`] | — | the way home around the area's outline |
//! | [`baseline`] | — | lawnmower and expanding-square planners |
//! | [`config`] | — | what a run is made of (from `mission::Mission::compile`) |
//! | [`sim`] | — | the stepper |
//! | [`metrics`] | sec. VII | per-step records, events, summaries |

pub mod area;
pub mod baseline;
pub mod belief;
pub mod comms;
pub mod config;
pub mod drift;
pub mod expert;
pub mod geodesic;
pub mod grid;
pub mod homing;
pub mod metrics;
pub mod motion;
pub mod objective;
pub mod potential;
pub mod rng;
pub mod sensor;
pub mod sim;
pub mod solver;
pub mod spatial;
pub mod threat;
pub mod world;
