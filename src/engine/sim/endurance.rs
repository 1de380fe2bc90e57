//! Batteries: a vehicle type with an endurance burns a second of flight
//! for every second in the air, turns home while what remains still covers
//! the time home around the denied areas it knows plus its reserve, flies
//! home under the same limits (sensing on the way), lands, and takes off
//! again `turnaround` seconds later when its fleet entry says so.
//!
//! Home is the vehicle's launch point or one of the mission's landing
//! sites, whichever is quickest ([`homing::choose_home`]: a place an area
//! stands over counts as blocked while it does, and a returning vehicle
//! keeps the place it flies to unless another becomes much quicker); it
//! lands at any of them it reaches and takes off from where it landed.
//! The time home is [`homing::Cruise::time_home`] of the shortest way
//! around the known areas ([`homing::way_home`]), or on an outlined area
//! of the way around the outline when that takes longer
//! ([`geodesic::Fields`]). A vehicle keeps
//! searching one more step only if, after that step, what remains would
//! still cover the time home from wherever the step can take it plus the
//! reserve: the way's length grows by at most
//! [`homing::Cruise::growth_per_step`] a step, so the way is computed
//! again only when that bound no longer proves there is time, when the
//! vehicle learned of another area or knows a moving one, and every
//! [`REESTIMATE_STEPS`] steps (for the corners the way may gain).
//!
//! The way home skirts moving areas by their reach over a plan's horizon
//! and the terminal circle, and a returning vehicle aims a few steps along
//! it (pure pursuit). When that is not enough (a moving area parked over
//! home) the failsafe lands it where it is once another step would empty
//! its battery in the air: an emergency landing, counted in the summary,
//! after which it stays down. A vehicle in the air with less than nothing
//! left would be a constraint violation, and lost.

use super::*;
use crate::engine::config::{Endurance, FleetEntry};
use crate::engine::geodesic::{self, Fields};
use crate::engine::homing::{self, Cruise, Way};
use crate::engine::metrics::{FlightState, FlightStep, FlightTotals};

/// How far along its way home a returning vehicle aims, in steps at its
/// largest `j`.
const LOOKAHEAD_STEPS: f64 = 3.0;

/// Steps of a moving area's motion the way home keeps clear of, beyond
/// the terminal circle's: about a plan's horizon.
const MOVING_STEPS: f64 = 6.0;

/// The most places to land routed for one vehicle's time home: the
/// nearest by straight line (and the one it flies to).
const MAX_ROUTED: usize = 6;

/// Steps after which the way home is computed again even when the bound
/// says there is time: the bound covers the way's length, not corners it
/// may gain.
const REESTIMATE_STEPS: u32 = 8;

/// A vehicle's battery and where it lands.
#[derive(Clone, Debug)]
pub(super) struct Battery {
    spec: Endurance,
    launch: (f64, f64),
    relaunch: bool,
    turnaround: f64,
    pub(super) state: FlightState,
    /// Seconds in the air on the battery in use.
    airtime: f64,
    totals: FlightTotals,
    /// When a landed vehicle takes off again, s.
    relaunch_at: Option<f64>,
    /// The last time home computed: step, seconds, known areas then.
    estimate: Option<(u32, f64, usize)>,
    /// Where a returning vehicle is heading: 0 its launch point, `k + 1`
    /// the mission's landing site `k`.
    aim: Option<usize>,
}

impl Battery {
    pub(super) fn new(spec: Endurance, e: &FleetEntry, id: u32) -> Battery {
        Battery {
            spec,
            launch: e.launch,
            relaunch: e.relaunch,
            turnaround: e.turnaround,
            state: FlightState::Flying,
            airtime: 0.0,
            totals: FlightTotals {
                uav: id,
                flight_time: 0.0,
                returns: 0,
                landings: 0,
                emergency_landings: 0,
                relaunches: 0,
                least_endurance_landed: None,
            },
            relaunch_at: None,
            estimate: None,
            aim: None,
        }
    }

    /// Seconds of flight left.
    pub(super) fn left(&self) -> f64 {
        self.spec.seconds - self.airtime
    }

    /// A reported battery level (a share of a full one, at the end of
    /// the step's flight) replaces the count.
    pub(super) fn report(&mut self, level: f64) {
        self.airtime = (1.0 - level.clamp(0.0, 1.0)) * self.spec.seconds;
    }

    pub(super) fn step_record(&self) -> FlightStep {
        FlightStep {
            state: self.state,
            endurance: self.left(),
            flight_time: self.totals.flight_time,
            returns: self.totals.returns,
        }
    }

    pub(super) fn totals(&self) -> FlightTotals {
        self.totals
    }

    /// True when on the ground.
    pub(super) fn landed(&self) -> bool {
        self.state == FlightState::Landed
    }

    /// True when it takes off again after a landing.
    pub(super) fn relaunches(&self) -> bool {
        self.relaunch
    }
}

/// The way home from `at` to `home` on an outlined area: `way` (around
/// the denied areas) unless the outline makes the flight longer, then the
/// way around the outline ([`Fields::way`]; it does not know the denied
/// areas, the planner keeps clear of them on the way), whichever of the
/// two takes longer by [`Cruise::time_home`]. The field's distance tells
/// first, without building that way: when it is within
/// [`geodesic::FIELD_SLACK`] and a node's diagonal of `way`'s length, the
/// outline does not stand in the way.
fn around_outline(fields: &Fields, cruise: &Cruise, at: Point, home: Point, way: Way) -> Way {
    let Some(k) = fields.place(home) else {
        return way;
    };
    let Some(d) = fields.distance(k, at) else {
        return way;
    };
    if d <= way.length * (1.0 + geodesic::FIELD_SLACK)
        + fields.node_side() * std::f64::consts::SQRT_2
    {
        return way;
    }
    let Some(points) = fields.way(k, at) else {
        return way;
    };
    let round = Way {
        length: geodesic::length(&points),
        corners: Some(homing::bends(&points)),
        points,
        blocked: way.blocked,
    };
    if cruise.time_home(&round) > cruise.time_home(&way) {
        round
    } else {
        way
    }
}

impl Simulation {
    /// True when UAV `i` is on the ground (a landed vehicle neither flies,
    /// senses nor plans; its radio stays on).
    pub(super) fn landed(&self, i: usize) -> bool {
        self.uavs[i].battery.as_ref().is_some_and(Battery::landed)
    }

    /// True when UAV `i` is flying home.
    pub(super) fn returning(&self, i: usize) -> bool {
        self.uavs[i]
            .battery
            .as_ref()
            .is_some_and(|b| b.state == FlightState::Returning)
    }

    fn cruise(&self, i: usize) -> Cruise {
        self.types[self.uavs[i].kind].cruise(self.grid.cell, self.config.dt)
    }

    /// The denied areas UAV `i` knows of that affect its altitude, where
    /// they are now with how much farther they are kept (a moving area's
    /// reach over [`MOVING_STEPS`] plus the terminal circle's steps, as
    /// the planner's terminal constraint keeps it), and whether one of
    /// them moves.
    fn known_areas(&self, i: usize) -> (Vec<(crate::engine::threat::Geometry, f64)>, bool) {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let now = self.time();
        let ahead = (MOVING_STEPS + 8.0 * t.orbit_jump(t.jumps.0) as f64) * self.config.dt;
        let mut moving = false;
        let areas = u
            .know
            .areas
            .iter()
            .flatten()
            .filter(|k| k.area.affects(t.spec.altitude))
            .map(|k| {
                moving |= !k.area.is_static();
                let (vx, vy) = k.area.velocity;
                (k.area.geometry_at(now), vx.hypot(vy) * ahead)
            })
            .collect();
        (areas, moving)
    }

    /// True when no denied area UAV `i` knows of is within the planning
    /// margin plus two steps at its largest `j` of where it is: a landed
    /// vehicle waits for a passing area to clear before it takes off.
    fn launch_clear(&self, i: usize) -> bool {
        let u = &self.uavs[i];
        let c = self.cruise(i);
        let room = self.config.safety.denied_margin
            + 2.0 * c.hi as f64 * c.cell * std::f64::consts::SQRT_2;
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let (areas, _) = self.known_areas(i);
        areas.iter().all(|(g, extra)| g.distance(at) > room + extra) && self.sky_clear(i)
    }

    /// True when no other vehicle of UAV `i`'s altitude band is in the air
    /// within the near-miss distance plus one step at full speed of where
    /// `i` stands (those that took off earlier in this step included):
    /// vehicles sharing a pad take off one after another, and none lifts
    /// off under one coming in.
    fn sky_clear(&self, i: usize) -> bool {
        let c = self.cruise(i);
        let room = self.config.safety.near_miss + c.hi as f64 * c.cell * std::f64::consts::SQRT_2;
        let band = self.config.collision.altitude_band;
        let alt = |k: usize| self.types[self.uavs[k].kind].spec.altitude;
        let at = self.grid.centre(self.uavs[i].pose.cx, self.uavs[i].pose.cy);
        (0..self.uavs.len()).all(|k| {
            let u = &self.uavs[k];
            k == i || !u.active || self.landed(k) || (alt(k) - alt(i)).abs() > band || {
                let p = self.grid.centre(u.pose.cx, u.pose.cy);
                (p.0 - at.0).hypot(p.1 - at.1) > room
            }
        })
    }

    /// Where UAV `i` may land: its launch point, then the mission's
    /// landing sites.
    fn homes(&self, i: usize) -> impl Iterator<Item = (f64, f64)> + '_ {
        let b = self.uavs[i].battery.as_ref().expect("a battery");
        std::iter::once(b.launch).chain(self.config.landing_sites.iter().copied())
    }

    /// UAV `i`'s way home from where it is, to the place
    /// [`homing::choose_home`] picks (staying with `aim`), and the time it
    /// needs: the place's index in [`Self::homes`], the way, the seconds.
    /// Places are tried nearest first, and one whose straight line alone
    /// takes longer than a clear way already found is not routed: no way
    /// there can be quicker than its straight line.
    fn way_home(
        &self,
        i: usize,
        areas: &[(crate::engine::threat::Geometry, f64)],
        aim: Option<usize>,
    ) -> (usize, Way, f64) {
        let cruise = self.cruise(i);
        let homes: Vec<(f64, f64)> = self.homes(i).collect();
        if homes.len() == 1 {
            let way = self.way_to(i, homes[0], areas);
            let need = cruise.time_home(&way);
            return (0, way, need);
        }
        let u = &self.uavs[i];
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let straight: Vec<f64> = homes
            .iter()
            .map(|&h| {
                cruise.time_home(&Way {
                    points: vec![at, h],
                    length: baseline::dist(at, h),
                    blocked: false,
                    corners: None,
                })
            })
            .collect();
        // On an outlined area a place in another part than the vehicle's
        // is out of its reach whatever the way says (the way knows the
        // denied areas, not the outline).
        let parts = self.types[u.kind].parts.as_deref();
        let part_of = |p: (f64, f64), within: f64| {
            parts.and_then(|l| crate::engine::area::part_near(l, &self.grid, p.0, p.1, within))
        };
        let own = part_of(at, cruise.landing_radius());
        let beyond = |k: usize| {
            parts.is_some() && own.is_some() && part_of(homes[k], cruise.landing_radius()) != own
        };
        let mut order: Vec<usize> = (0..homes.len()).filter(|&k| !beyond(k)).collect();
        order.sort_by(|&a, &b| straight[a].total_cmp(&straight[b]).then(a.cmp(&b)));
        // Routed at most: the nearest few by straight line, and the aim.
        order.truncate(MAX_ROUTED);
        if let Some(k) = aim.filter(|k| *k < homes.len() && !order.contains(k) && !beyond(*k)) {
            order.push(k);
        }
        // A place an area stands over (within the margin and its reach, as
        // the way keeps it) is as good as blocked while it does; one not
        // routed can never be chosen.
        let margin = self.config.safety.denied_margin;
        let mut ways: Vec<Option<(Way, f64)>> = vec![None; homes.len()];
        let mut ranked = vec![(true, f64::INFINITY); homes.len()];
        let mut best_clear = f64::INFINITY;
        for k in order {
            if aim != Some(k) && straight[k] > best_clear {
                continue;
            }
            let way = self.way_to(i, homes[k], areas);
            let need = cruise.time_home(&way);
            let occupied = areas
                .iter()
                .any(|(g, extra)| g.distance(homes[k]) <= margin + extra);
            ranked[k] = (way.blocked || occupied, need);
            if !ranked[k].0 {
                best_clear = best_clear.min(need);
            }
            ways[k] = Some((way, need));
        }
        let left = self.uavs[i]
            .battery
            .as_ref()
            .map_or(f64::INFINITY, |b| b.left());
        let k = homing::choose_home(&ranked, aim, left);
        match ways[k].take() {
            Some((way, need)) => (k, way, need),
            // Nothing routed (every place out of reach): the launch point,
            // which validation put in the vehicle's part at the start.
            None => {
                let way = self.way_to(i, homes[0], areas);
                let need = cruise.time_home(&way);
                (0, way, need)
            }
        }
    }

    /// UAV `i`'s way to `home` from where it is.
    fn way_to(
        &self,
        i: usize,
        home: (f64, f64),
        areas: &[(crate::engine::threat::Geometry, f64)],
    ) -> Way {
        let u = &self.uavs[i];
        let r = self.grid.cell;
        let margin = self.config.safety.denied_margin;
        let inset = (self.config.safety.border_cells as f64 + 0.5) * r;
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let way = homing::way_home(
            at,
            home,
            areas,
            margin,
            margin + r,
            (
                (inset, inset),
                (self.config.width - inset, self.config.height - inset),
            ),
        );
        match self.types[u.kind].fields.as_deref() {
            Some(fields) => around_outline(fields, &self.cruise(i), at, home, way),
            None => way,
        }
    }

    /// After the flight: every vehicle in the air burns `dt`; one with
    /// less than nothing left is lost (a violation); a returning vehicle
    /// within its landing radius of home lands; a landed one whose
    /// turnaround is over takes off again.
    pub(super) fn burn(&mut self, t: f64, events: &mut Vec<Event>) {
        let dt = self.config.dt;
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active || self.uavs[i].battery.is_none() {
                continue;
            }
            let id = self.uavs[i].id;
            let cruise = self.cruise(i);
            let reported = self.reported_battery(i);
            // Only a landed vehicle whose turnaround is over looks.
            let due = self.uavs[i]
                .battery
                .as_ref()
                .is_some_and(|b| b.landed() && b.relaunch_at.is_some_and(|when| t + 1e-9 >= when));
            let clear = due && self.launch_clear(i);
            let at = self.grid.centre(self.uavs[i].pose.cx, self.uavs[i].pose.cy);
            // A returning vehicle lands at any place to land it reaches.
            let at_home = self.returning(i)
                && self
                    .homes(i)
                    .any(|home| (at.0 - home.0).hypot(at.1 - home.1) <= cruise.landing_radius());
            let b = self.uavs[i].battery.as_mut().expect("checked");
            match b.state {
                FlightState::Landed => {
                    if clear {
                        b.state = FlightState::Flying;
                        b.airtime = 0.0;
                        b.relaunch_at = None;
                        b.estimate = None;
                        b.totals.relaunches += 1;
                        self.event(events, EventKind::Relaunched { uav: id });
                    }
                    continue;
                }
                FlightState::Flying | FlightState::Returning => {
                    match reported {
                        Some(level) => b.report(level),
                        None => b.airtime += dt,
                    }
                    b.totals.flight_time += dt;
                }
            }
            let left = b.left();
            if left < 0.0 {
                self.uavs[i].active = false;
                self.event(
                    events,
                    EventKind::ConstraintViolation {
                        uav: id,
                        what: format!("ran out of endurance ({left:.1} s) in the air"),
                    },
                );
                self.event(
                    events,
                    EventKind::UavLost {
                        uav: id,
                        reason: "endurance".into(),
                    },
                );
                continue;
            }
            // The failsafe: another step would empty the battery in the
            // air, so it lands where it is and stays down.
            let emergency = !at_home && left < dt;
            if at_home || emergency {
                b.state = FlightState::Landed;
                b.aim = None;
                b.totals.landings += 1;
                b.totals.emergency_landings += emergency as u32;
                b.totals.least_endurance_landed = Some(
                    b.totals
                        .least_endurance_landed
                        .map_or(left, |least| least.min(left)),
                );
                b.relaunch_at = (b.relaunch && !emergency).then_some(t + b.turnaround);
                let u = &mut self.uavs[i];
                u.next = u.pose;
                u.plan.clear();
                self.event(
                    events,
                    EventKind::Landed {
                        uav: id,
                        x: at.0,
                        y: at.1,
                        endurance: left,
                        emergency,
                    },
                );
            }
        }
    }

    /// Before UAV `i` decides: it turns home when one more step of its
    /// mission would leave too little to come home with its reserve.
    pub(super) fn check_return(&mut self, i: usize, events: &mut Vec<Event>) {
        let Some(b) = self.uavs[i].battery.as_ref() else {
            return;
        };
        if b.state != FlightState::Flying {
            return;
        }
        let cruise = self.cruise(i);
        let dt = self.config.dt;
        let (left, reserve) = (b.left(), b.spec.reserve);
        // What the next step may cost: its own time and the way it adds.
        let after = |need: f64| left - dt - cruise.growth_per_step() - need;
        let (areas, moving) = self.known_areas(i);
        if let Some((at, need, known)) = b.estimate {
            let since = self.step - at;
            let bound = homing::needed_after(need, since, &cruise);
            if since < REESTIMATE_STEPS
                && known == areas.len()
                && !moving
                && after(bound) >= reserve
            {
                return;
            }
        }
        let (k, _, need) = self.way_home(i, &areas, None);
        let step = self.step;
        let id = self.uavs[i].id;
        let b = self.uavs[i].battery.as_mut().expect("checked");
        b.estimate = Some((step, need, areas.len()));
        if after(need) < reserve {
            b.state = FlightState::Returning;
            b.aim = Some(k);
            b.totals.returns += 1;
            self.event(
                events,
                EventKind::ReturnStarted {
                    uav: id,
                    endurance: left,
                    needed: need,
                },
            );
        }
    }

    /// A returning vehicle's waypoint, `j` and horizon: the point
    /// [`LOOKAHEAD_STEPS`] steps at its largest `j` along its way home
    /// (pure pursuit: corners are rounded rather than crept up to, and a
    /// corner of a moving area does not run away from it) when the
    /// straight line to it keeps the margin from every area it knows, else
    /// the next corner; at the largest `j`, slowing only for the landing,
    /// turning at the smallest `j` when more than 30 degrees off (beyond
    /// what the grid's headings at its `j` can fly). With a moving area
    /// over home or near it, the same: the planner keeps it clear of the
    /// area at every predicted step, and it lands as soon as home is clear
    /// (waiting away from home until an area had moved off cost more
    /// landings away from home than it saved: the README's "Endurance").
    pub(super) fn return_goal(&mut self, i: usize) -> Track {
        let (areas, _) = self.known_areas(i);
        let aim = self.uavs[i].battery.as_ref().and_then(|b| b.aim);
        let (k, way, _) = self.way_home(i, &areas, aim);
        if let Some(b) = self.uavs[i].battery.as_mut() {
            b.aim = Some(k);
        }
        let u = &self.uavs[i];
        let (lo, hi) = self.types[u.kind].jumps;
        let r = self.grid.cell;
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let ahead = homing::along(&way, LOOKAHEAD_STEPS * hi as f64 * r);
        let margin = self.config.safety.denied_margin;
        let visible = areas
            .iter()
            .all(|(g, extra)| g.segment_distance(at, ahead) > margin + extra);
        let goal = if visible { ahead } else { way.next() };
        let bearing = (goal.1 - at.1).atan2(goal.0 - at.0).to_degrees();
        let off = crate::engine::motion::normalize_heading(bearing - u.pose.heading);
        // Off by less than half the headings' spacing at the `j` flown
        // (45 / j degrees) is as straight as the grid flies: counted as
        // more, a rotor at its smallest `j` (45 degree headings) could
        // never line up well enough to speed up again.
        let off = (off.abs() - 22.5 / u.j_flown.max(1) as f64).max(0.0);
        let j = baseline::cruise_jump(way.length, off, r, lo, hi, false);
        let d = baseline::dist(at, goal);
        (goal, None, j, baseline::horizon(d, j, r))
    }

    /// Every battery's flights, in fleet order.
    pub(super) fn flights(&self) -> Vec<FlightTotals> {
        self.uavs
            .iter()
            .filter_map(|u| u.battery.as_ref().map(Battery::totals))
            .collect()
    }
}
