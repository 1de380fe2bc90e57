//! The phases of a step that observe and talk (model spec 1): near
//! misses, perception of denied areas, sensing (drawn from the truth or
//! reported), replay of others' records, the exchange of message packages,
//! and the step's record.

use rand::Rng;

use super::*;

impl Simulation {
    pub(super) fn near_misses(&mut self, events: &mut Vec<Event>) {
        let n = self.uavs.len();
        let band = self.mission.collision.altitude_band;
        let limit = self.mission.safety.near_miss;
        for a in 0..n {
            for b in (a + 1)..n {
                let (ua, ub) = (&self.uavs[a], &self.uavs[b]);
                let alt = |u: &Uav| self.types[u.kind].spec.altitude;
                let close = ua.active && ub.active && (alt(ua) - alt(ub)).abs() <= band && {
                    let (pa, pb) = (
                        self.grid.centre(ua.pose.cx, ua.pose.cy),
                        self.grid.centre(ub.pose.cx, ub.pose.cy),
                    );
                    (pa.0 - pb.0).hypot(pa.1 - pb.1) < limit
                };
                let was = std::mem::replace(&mut self.near[a * n + b], close);
                if close && !was {
                    let (pa, pb) = (
                        self.grid.centre(ua.pose.cx, ua.pose.cy),
                        self.grid.centre(ub.pose.cx, ub.pose.cy),
                    );
                    let (ia, ib) = (ua.id, ub.id);
                    self.event(
                        events,
                        EventKind::NearMiss {
                            a: ia,
                            b: ib,
                            distance: (pa.0 - pb.0).hypot(pa.1 - pb.1),
                        },
                    );
                }
            }
        }
    }

    /// Every active UAV sees the denied areas within its perception range.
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

    pub(super) fn note_global(&mut self, index: usize, c: Confirmation) {
        if !self.changed_mark[index] {
            self.changed_mark[index] = true;
            self.changed.push(index as u32);
        }
        if c == Confirmation::Confirmed && self.external.is_none() && !self.near_true_target(index)
        {
            self.false_confirmations += 1;
        }
    }

    pub(super) fn near_true_target(&self, index: usize) -> bool {
        let (cx, cy) = self.grid.cell_at(index);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (x, y) = (cx + dx, cy + dy);
                self.grid.contains(x, y) && self.target_cell[self.grid.index(x, y)]
            })
        })
    }

    /// UAV `i` senses its footprint: `z = 1` with `P_D` on a target's cell,
    /// `P_F` elsewhere (spec 3), drawn from the truth, or as the vehicle
    /// reported it when the world is external.
    pub(super) fn sense(&mut self, i: usize) {
        let pose = self.uavs[i].pose;
        let cells = self.footprint(i, pose);
        let detections = match self.reported_detections(i) {
            Some(d) => d,
            None => self.draw(i, pose, self.step, &cells),
        };
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let z = detections.binary_search(&(idx as u32)).is_ok();
            let c = self.uavs[i].belief.observe(&self.model, idx, z);
            note_target(&mut self.uavs[i].know, &self.grid, idx, c, self.step);
            if z {
                self.note_contact(i, idx);
            }
            self.pos.look(idx, self.global.looks()[idx]);
            let g = self.global.observe(&self.model, idx, z);
            self.note_global(idx, g);
        }
        let record = StateRecord {
            step: self.step,
            pose,
            detections: detections.into_boxed_slice(),
        };
        self.uavs[i].know.peers[i].records.push(Arc::new(record));
    }

    /// The footprint cells of UAV `i` at `pose`, as offsets, in the order
    /// sensing draws them.
    pub(super) fn footprint(&self, i: usize, pose: Pose) -> Vec<(i32, i32)> {
        let t = &self.types[self.uavs[i].kind];
        let Some(sensor) = t.sensor else {
            return Vec::new();
        };
        t.sensor_table(pose.j, self.grid.cell)
            .cells_for(&sensor, self.grid.cell, pose.n, pose.heading)
            .into_owned()
    }

    /// The truth's detections of UAV `i` at `pose` at `step` (sorted cell
    /// indices): one draw per footprint cell inside the grid, in footprint
    /// order, from the stream (seed, sensing, UAV, step).
    pub(super) fn draw(&self, i: usize, pose: Pose, step: u32, cells: &[(i32, i32)]) -> Vec<u32> {
        let mut rng = stream(self.seed, Purpose::Sensing, i as u64, step as u64);
        let mut detections = Vec::new();
        for &(dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let draw: f64 = rng.random();
            let p = if self.target_cell[idx] {
                self.model.p_d
            } else {
                self.model.p_f
            };
            if draw < p {
                detections.push(idx as u32);
            }
        }
        detections.sort_unstable();
        detections
    }

    /// Replays another UAV's record on UAV `r`'s maps (spec 7).
    pub(super) fn replay(&mut self, r: usize, c: usize, rec: &StateRecord) {
        let t = &self.types[self.uavs[c].kind];
        let Some(sensor) = t.sensor else { return };
        let pose = rec.pose;
        let cells = t
            .sensor_table(pose.j, self.grid.cell)
            .cells_for(&sensor, self.grid.cell, pose.n, pose.heading)
            .into_owned();
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.grid.contains(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let z = rec.detections.binary_search(&(idx as u32)).is_ok();
            let conf = self.uavs[r].belief.observe(&self.model, idx, z);
            note_target(&mut self.uavs[r].know, &self.grid, idx, conf, self.step);
            if z {
                self.note_contact(r, idx);
            }
        }
    }

    /// Builds every package, delivers it over the links that are up, and
    /// replays what is new. Returns the links that delivered.
    pub(super) fn exchange(&mut self) -> Vec<(u32, u32)> {
        let n = self.uavs.len();
        let comms = self.mission.comms;
        let ideal = comms.mode == CommsMode::Ideal;
        let pos: Vec<(f64, f64)> = self
            .uavs
            .iter()
            .map(|u| self.grid.centre(u.pose.cx, u.pose.cy))
            .collect();
        let mut rng = stream(self.seed, Purpose::Comms, 0, self.step as u64);
        let mut links = Vec::new();
        for r in 0..n {
            for s in 0..n {
                if r == s || !self.uavs[r].active || !self.uavs[s].active {
                    continue;
                }
                let range = self.types[self.uavs[s].kind].spec.comm_range;
                let up = ideal || (pos[r].0 - pos[s].0).hypot(pos[r].1 - pos[s].1) <= range;
                if !up {
                    continue;
                }
                if !ideal && comms.packet_loss > 0.0 && rng.random::<f64>() < comms.packet_loss {
                    continue;
                }
                links.push((s, r));
            }
        }
        let packages: Vec<Option<Package>> = (0..n)
            .map(|s| {
                if !self.uavs[s].active {
                    return None;
                }
                let all = comms.forward == Forward::All
                    || self.types[self.uavs[s].kind].spec.role == Role::FixedWing;
                Some(package(s, &self.uavs[s].know, comms.history, |c| {
                    all || c == s
                }))
            })
            .collect();
        for (s, p) in packages.iter().enumerate() {
            if let Some(p) = p {
                self.uavs[s].messages_sent += 1;
                self.uavs[s].bytes_sent += p.bytes;
                self.bytes_sent += p.bytes;
            }
        }
        for &(s, r) in &links {
            let pkg = packages[s].as_ref().expect("links join active UAVs");
            let fresh = receive(&mut self.uavs[r].know, r, pkg);
            for (c, rec) in fresh {
                self.replay(r, c, &rec);
            }
            // Targets the sender reports, unless the receiver's own map says
            // otherwise: it has looked at the cell and does not confirm it
            // (a retracted false alarm must not come back by gossip).
            let me = &mut self.uavs[r];
            for t in &pkg.targets {
                let cell = t.cell as usize;
                let contradicted = me.belief.looks()[cell] > 0 && !me.belief.is_confirmed(cell);
                if !contradicted {
                    note_target(
                        &mut me.know,
                        &self.grid,
                        cell,
                        Confirmation::Confirmed,
                        t.step,
                    );
                }
            }
            self.uavs[r].messages_received += 1;
            self.uavs[r].bytes_received += pkg.bytes;
            self.uavs[s].last_contact[r] = self.step;
            self.messages += 1;
        }
        links
            .into_iter()
            .map(|(s, r)| (self.uavs[s].id, self.uavs[r].id))
            .collect()
    }

    pub(super) fn record(&self) -> StepRecord {
        let uavs = self
            .uavs
            .iter()
            .map(|u| {
                let (x, y) = self.grid.centre(u.pose.cx, u.pose.cy);
                UavStep {
                    id: u.id,
                    vehicle_type: self.types[u.kind].name.clone(),
                    x,
                    y,
                    heading: u.pose.heading,
                    j: u.pose.j,
                    m: u.expert.m,
                    kw: u.expert.kw,
                    active: u.active,
                    uncertainty: u.belief.uncertainty(),
                    residual_probability: u.belief.residual_probability(),
                    messages_sent: u.messages_sent,
                    messages_received: u.messages_received,
                    bytes_sent: u.bytes_sent,
                    bytes_received: u.bytes_received,
                    plan_value: u.plan_value.is_finite().then_some(u.plan_value),
                }
            })
            .collect();
        StepRecord {
            step: self.step,
            t: self.time(),
            uncertainty: self.global.uncertainty(),
            residual_probability: self.global.residual_probability(),
            pos: self.pos.value(),
            targets_found: self.found.iter().filter(|f| f.is_some()).count() as u32,
            false_confirmations: self.false_confirmations,
            coverage: self.global.coverage(),
            repeated_looks: self.global.repeated_looks(),
            messages: self.messages,
            bytes_sent: self.bytes_sent,
            uavs,
        }
    }
}

/// Records a confirmation change of a UAV's own map in its target list.
pub(super) fn note_target(
    know: &mut Knowledge,
    grid: &Grid,
    index: usize,
    c: Confirmation,
    step: u32,
) {
    match c {
        Confirmation::Confirmed => {
            let (x, y) = grid.cell_at(index);
            let adjacent = know.targets.iter().any(|k| {
                let (kx, ky) = grid.cell_at(k.cell as usize);
                (kx - x).abs() <= 1 && (ky - y).abs() <= 1
            });
            if !adjacent {
                know.targets.push(KnownTarget {
                    cell: index as u32,
                    step,
                });
            }
        }
        Confirmation::Unconfirmed => know.targets.retain(|k| k.cell as usize != index),
        Confirmation::Unchanged => {}
    }
}

pub(super) fn empty_record() -> StepRecord {
    StepRecord {
        step: 0,
        t: 0.0,
        uncertainty: 1.0,
        residual_probability: 1.0,
        pos: 0.0,
        targets_found: 0,
        false_confirmations: 0,
        coverage: 0.0,
        repeated_looks: 0,
        messages: 0,
        bytes_sent: 0,
        uavs: Vec::new(),
    }
}
