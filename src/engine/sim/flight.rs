//! The phases of a step that move the fleet and check it against the
//! world: scheduled losses, flight with the constraint checks (the area's
//! edge, denied areas entered), near misses, and the perception of denied
//! areas within range.

use super::*;

impl Simulation {
    /// UAVs whose scheduled loss time has come stop.
    pub(super) fn scheduled_losses(&mut self, t: f64, events: &mut Vec<Event>) {
        for i in 0..self.uavs.len() {
            let u = &self.uavs[i];
            if u.active && u.lost_at.is_some_and(|at| at <= t + 1e-9) {
                self.uavs[i].active = false;
                let id = self.uavs[i].id;
                self.event(
                    events,
                    EventKind::UavLost {
                        uav: id,
                        reason: "scheduled".into(),
                    },
                );
            }
        }
    }

    /// Every active UAV flies the first action of its plan (or where it
    /// reported it flew); leaving the area and entering a denied area are
    /// violations.
    pub(super) fn fly(&mut self, t: f64, events: &mut Vec<Event>) {
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active || self.landed(i) {
                continue;
            }
            let from = self.uavs[i].pose;
            let to = self.flown(i);
            self.uavs[i].pose = to;
            self.uavs[i].j_flown = to.j;
            let altitude = self.types[self.uavs[i].kind].spec.altitude;
            let id = self.uavs[i].id;
            let a = self.grid.centre(from.cx, from.cy);
            let b = self.grid.centre(to.cx, to.cy);
            let allowed = match &self.types[self.uavs[i].kind].clearance {
                None => self.grid.contains(to.cx, to.cy),
                Some(c) => c.at(&self.grid, to.cx, to.cy) > 0,
            };
            if !allowed {
                self.event(
                    events,
                    EventKind::ConstraintViolation {
                        uav: id,
                        what: "left the area".into(),
                    },
                );
            }
            let entered: Vec<u32> = self
                .world
                .areas
                .iter()
                .filter(|area| {
                    area.affects(altitude) && area.geometry_at(t).segment_distance(a, b) <= 0.0
                })
                .map(|area| area.id)
                .collect();
            for k in entered {
                self.event(
                    events,
                    EventKind::ConstraintViolation {
                        uav: id,
                        what: format!("entered denied area {k}"),
                    },
                );
            }
        }
    }

    /// A `near_miss` event for every pair of flying UAVs that came closer
    /// than the near-miss distance since the last check. The pairs are
    /// found by a bucket grid (`engine::spatial`) and taken in the order of
    /// an all-pairs loop.
    pub(super) fn near_misses(&mut self, events: &mut Vec<Event>) {
        let n = self.uavs.len();
        let band = self.config.collision.altitude_band;
        let limit = self.config.safety.near_miss;
        let pos: Vec<(f64, f64)> = self
            .uavs
            .iter()
            .map(|u| self.grid.centre(u.pose.cx, u.pose.cy))
            .collect();
        let up = |k: usize| self.uavs[k].active && !self.landed(k);
        let index = Buckets::new(&pos, limit, up);
        let alt = |k: usize| self.types[self.uavs[k].kind].spec.altitude;
        let mut close = Vec::new();
        let mut near = Vec::new();
        for a in 0..n {
            if !up(a) {
                continue;
            }
            index.near(pos[a], &mut near);
            for &b in near.iter().filter(|&&b| b > a) {
                let d = (pos[a].0 - pos[b].0).hypot(pos[a].1 - pos[b].1);
                if (alt(a) - alt(b)).abs() <= band && d < limit {
                    close.push((a, b, d));
                }
            }
        }
        let was = std::mem::take(&mut self.observer.near);
        for &(a, b, distance) in &close {
            if was.binary_search(&(a, b)).is_err() {
                let (ia, ib) = (self.uavs[a].id, self.uavs[b].id);
                self.event(
                    events,
                    EventKind::NearMiss {
                        a: ia,
                        b: ib,
                        distance,
                    },
                );
            }
        }
        self.observer.near = close.into_iter().map(|(a, b, _)| (a, b)).collect();
    }

    /// Every active UAV sees the denied areas within its perception range
    /// (a landed one too: it looks before it takes off).
    pub(super) fn perceive(&mut self) {
        let t = self.time();
        for u in &mut self.uavs {
            if !u.active {
                continue;
            }
            let range = self.types[u.kind].spec.perception_range;
            let p = self.grid.centre(u.pose.cx, u.pose.cy);
            for area in &self.world.areas {
                if area.geometry_at(t).distance(p) <= range {
                    u.know.learn_area(KnownArea {
                        area: area.snapshot(t),
                        seen_step: self.step,
                    });
                }
            }
        }
    }
}
