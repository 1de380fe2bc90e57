//! The phases of a step that observe and talk (model spec 1): near
//! misses, perception of denied areas, sensing (drawn from the truth or
//! reported), replay of others' records, the exchange of message packages,
//! and the step's record.

use rand::Rng;

use super::*;

impl Simulation {
    /// True when observations come from the simulated truth.
    fn is_truth(&self) -> bool {
        matches!(self.source, Source::Truth(_))
    }

    /// True when a true target occupies cell `idx` (never in a session).
    fn is_target(&self, idx: usize) -> bool {
        match &self.source {
            Source::Truth(t) => t.target_cell[idx],
            Source::External(_) => false,
        }
    }

    /// Every active UAV that is not silent senses (a UAV without a sensor
    /// still records where it is).
    pub(super) fn sense_all(&mut self) {
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active || self.silent(i) {
                continue;
            }
            // A landed vehicle's sensor looks at nothing it searches.
            if self.types[self.uavs[i].kind].sensor.is_some() && !self.landed(i) {
                self.sense(i);
            } else {
                let record = StateRecord {
                    step: self.step,
                    pose: self.uavs[i].pose,
                    detections: Box::new([]),
                };
                self.uavs[i].know.peers[i].push(Arc::new(record));
            }
        }
    }

    /// The true targets some active UAV's map now confirms (a simulation
    /// only: an external session has no truth).
    pub(super) fn found_targets(&mut self, t: f64, events: &mut Vec<Event>) -> Vec<u32> {
        let Source::Truth(truth) = &mut self.source else {
            return Vec::new();
        };
        let mut now = Vec::new();
        for (k, found) in truth.found.iter_mut().enumerate() {
            if found.is_some() {
                continue;
            }
            let tg = self.world.targets[k];
            // A drifting target is found where a map confirms its cell or,
            // since it moves on, a neighbour of it.
            let cells = if self.drifting.is_some() {
                neighbours(&self.grid, tg.cell)
            } else {
                vec![tg.cell]
            };
            let Some(u) = self
                .uavs
                .iter()
                .find(|u| u.active && cells.iter().any(|&c| u.belief.is_confirmed(c)))
            else {
                continue;
            };
            *found = Some(self.step);
            now.push(k as u32);
            let kind = EventKind::TargetFound {
                target: k as u32,
                uav: u.id,
                x: tg.x,
                y: tg.y,
            };
            self.observer.tally.event(&kind);
            events.push(Event {
                step: self.step,
                t,
                kind,
            });
            if self.observer.tally.time_first_found.is_none() {
                self.observer.tally.time_first_found = Some(t);
            }
        }
        if !truth.found.is_empty()
            && self.observer.tally.time_all_found.is_none()
            && truth.found.iter().all(|f| f.is_some())
        {
            self.observer.tally.time_all_found = Some(t);
        }
        now
    }

    /// Trims the message histories, writes the step's record and what the
    /// step report carries beside it.
    pub(super) fn finish_step(
        &mut self,
        t: f64,
        events: Vec<Event>,
        links: Vec<(u32, u32)>,
        found: Vec<u32>,
    ) -> StepReport {
        let history = self.config.comms.history;
        for u in &mut self.uavs {
            u.know.trim(history);
        }
        self.observer.last = self.record();
        self.observer.tally.curve(t, self.observer.last.uncertainty);
        self.observer.tally.pos_curve(t, self.observer.last.pos);
        // Cells a command changed since the last step count as this step's.
        let changed_cells = std::mem::take(&mut self.observer.changed);
        for &c in &changed_cells {
            self.observer.changed_mark[c as usize] = false;
        }
        StepReport {
            record: self.observer.last.clone(),
            decision_ms: self.decision_ms(),
            events,
            links,
            found,
            changed_cells,
        }
    }

    pub(super) fn note_global(&mut self, index: usize, c: Confirmation) {
        if !self.observer.changed_mark[index] {
            self.observer.changed_mark[index] = true;
            self.observer.changed.push(index as u32);
        }
        if c == Confirmation::Confirmed && self.is_truth() && !self.near_true_target(index) {
            self.observer.false_confirmations += 1;
        }
    }

    pub(super) fn near_true_target(&self, index: usize) -> bool {
        neighbours(&self.grid, index)
            .into_iter()
            .any(|i| self.is_target(i))
    }

    /// True when cell `(x, y)` is part of the search: in the grid and, on
    /// an outlined area, in it and in no hole. Only such cells are
    /// sensed.
    #[inline]
    pub(super) fn searchable(&self, x: i32, y: i32) -> bool {
        self.grid.contains(x, y)
            && self
                .area
                .as_ref()
                .is_none_or(|a| a.searched(self.grid.index(x, y)))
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
        for &(dx, dy) in &cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if self.grid.contains(x, y) {
                let idx = self.grid.index(x, y);
                self.uavs[i].belief.prefetch(idx);
                self.observer.global.prefetch(idx);
            }
        }
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.searchable(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let z = detections.binary_search(&(idx as u32)).is_ok();
            let c = self.uavs[i].belief.observe(&self.model, idx, z);
            note_target(&mut self.uavs[i].know, &self.grid, idx, c, self.step);
            if z {
                self.note_contact(i, idx);
            }
            self.observer
                .pos
                .look(idx, self.observer.global.looks_at(idx));
            let g = self.observer.global.observe(&self.model, idx, z);
            self.note_global(idx, g);
        }
        let record = StateRecord {
            step: self.step,
            pose,
            detections: detections.into_boxed_slice(),
        };
        self.uavs[i].know.peers[i].push(Arc::new(record));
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
            if !self.searchable(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
            let draw: f64 = rng.random();
            let p = if self.is_target(idx) {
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
        // A late record is applied where its water is now (`drifting`).
        let (sx, sy) = self.carried(rec.step, pose);
        for &(dx, dy) in &cells {
            let (x, y) = (pose.cx + dx + sx, pose.cy + dy + sy);
            if self.grid.contains(x, y) {
                self.uavs[r].belief.prefetch(self.grid.index(x, y));
            }
        }
        for (dx, dy) in cells {
            let (x, y) = (pose.cx + dx, pose.cy + dy);
            if !self.searchable(x, y) {
                continue;
            }
            let z = rec
                .detections
                .binary_search(&(self.grid.index(x, y) as u32))
                .is_ok();
            let (x, y) = (x + sx, y + sy);
            if !self.searchable(x, y) {
                continue;
            }
            let idx = self.grid.index(x, y);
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
        let comms = self.config.comms;
        let ideal = comms.ideal;
        let pos: Vec<(f64, f64)> = self
            .uavs
            .iter()
            .map(|u| self.grid.centre(u.pose.cx, u.pose.cy))
            .collect();
        let mut rng = stream(self.seed, Purpose::Comms, 0, self.step as u64);
        let mut links = Vec::new();
        // Range links: the senders within the longest range, by a bucket
        // grid, in index order (so the packet-loss draws keep the order of
        // the all-pairs loop).
        let reach = self
            .uavs
            .iter()
            .filter(|u| u.active)
            .map(|u| self.types[u.kind].spec.comm_range)
            .fold(0.0, f64::max);
        let index = (!ideal).then(|| Buckets::new(&pos, reach, |k| self.uavs[k].active));
        let mut near = Vec::new();
        for r in 0..n {
            if !self.uavs[r].active {
                continue;
            }
            match &index {
                Some(b) => b.near(pos[r], &mut near),
                None => near.extend(0..n),
            }
            for s in near.drain(..) {
                if r == s || !self.uavs[s].active {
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
                let all =
                    comms.forward_all || self.types[self.uavs[s].kind].spec.role == Role::FixedWing;
                Some(package(s, &self.uavs[s].know, comms.history, |c| {
                    all || c == s
                }))
            })
            .collect();
        for (s, p) in packages.iter().enumerate() {
            if let Some(p) = p {
                self.uavs[s].messages_sent += 1;
                self.uavs[s].bytes_sent += p.bytes;
                self.observer.bytes_sent += p.bytes;
            }
        }
        for &(s, r) in &links {
            let pkg = packages[s].as_ref().expect("links join active UAVs");
            let (receiver, sender) = pair_mut(&mut self.uavs, r, s);
            let fresh = receive(&mut receiver.know, r, pkg, &sender.know);
            for (c, rec) in fresh {
                self.replay(r, c, &rec);
            }
            // Targets the sender reports, unless the receiver's own map says
            // otherwise: it has looked at the cell and does not confirm it
            // (a retracted false alarm must not come back by gossip).
            let me = &mut self.uavs[r];
            for t in &pkg.targets {
                let cell = t.cell as usize;
                let contradicted = me.belief.looks_at(cell) > 0 && !me.belief.is_confirmed(cell);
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
            self.observer.messages += 1;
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
                    flight: u.battery.as_ref().map(|b| b.step_record()),
                }
            })
            .collect();
        StepRecord {
            step: self.step,
            t: self.time(),
            uncertainty: self.observer.global.uncertainty(),
            residual_probability: self.observer.global.residual_probability(),
            pos: self.observer.pos.value(),
            targets_found: match &self.source {
                Source::Truth(t) => t.found.iter().filter(|f| f.is_some()).count() as u32,
                Source::External(_) => 0,
            },
            false_confirmations: self.observer.false_confirmations,
            coverage: self.observer.global.coverage(),
            repeated_looks: self.observer.global.repeated_looks(),
            messages: self.observer.messages,
            bytes_sent: self.observer.bytes_sent,
            uavs,
        }
    }
}

/// Records a confirmation change of a UAV's own map in its target list.
/// A cell and its (up to eight) neighbours.
fn neighbours(grid: &Grid, index: usize) -> Vec<usize> {
    let (cx, cy) = grid.cell_at(index);
    let mut out = Vec::with_capacity(9);
    for dy in -1..=1 {
        for dx in -1..=1 {
            if grid.contains(cx + dx, cy + dy) {
                out.push(grid.index(cx + dx, cy + dy));
            }
        }
    }
    out
}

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

/// `(&mut xs[a], &xs[b])` for `a != b`.
fn pair_mut<T>(xs: &mut [T], a: usize, b: usize) -> (&mut T, &T) {
    assert_ne!(a, b, "a pair of two");
    if a < b {
        let (lo, hi) = xs.split_at_mut(b);
        (&mut lo[a], &hi[0])
    } else {
        let (lo, hi) = xs.split_at_mut(a);
        (&mut hi[0], &lo[b])
    }
}
