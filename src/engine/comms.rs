//! Communication: message packages, directed range-limited links, replay
//! and store-and-forward (paper section VI, model spec section 7).
//!
//! Every UAV keeps, for every UAV `c` it knows of (itself included), the
//! state records `(t, x, y, heading, detections)` it has of `c`, `c`'s
//! latest announced plan, the confirmed targets it knows and the denied
//! areas it has seen or been told of. Each step every active UAV broadcasts
//! one [`Package`]: the last `H` records of each `c` it forwards, the plans,
//! the targets and the denied areas. A receiver keeps only records newer
//! than its newest of `c` and replays them through `c`'s footprint (done by
//! the simulator, which knows every type's sensor), so information travels
//! hop by hop; records older than a sender's window are gone.
//!
//! Packages are built from the senders' knowledge *before* any delivery of
//! the step, so delivery order cannot change what anyone learns.
//!
//! Sizes are counted with 4-byte values as in the paper: a record is 4
//! values (16 bytes) plus 2 values (8 bytes) per detection cell; a target
//! 3 values; a plan 2 + m values; a denied area its shape's values plus 3
//! (velocity and time).

use std::sync::Arc;

use serde::Serialize;

use super::motion::Pose;
use super::threat::{Geometry, MovingArea};

/// Bytes of one value in a package (the paper's 4-byte floats).
pub const VALUE_BYTES: u64 = 4;

/// One UAV's state at one step, as shared.
#[derive(Clone, Debug, PartialEq)]
pub struct StateRecord {
    pub step: u32,
    pub pose: Pose,
    /// Grid cells where this look detected something (`z = 1`), sorted.
    pub detections: Box<[u32]>,
}

impl StateRecord {
    pub fn bytes(&self) -> u64 {
        VALUE_BYTES * (4 + 2 * self.detections.len() as u64)
    }
}

/// An announced plan: the pose it starts from and the action sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub step: u32,
    pub pose: Pose,
    pub actions: Vec<i8>,
}

impl Plan {
    pub fn bytes(&self) -> u64 {
        VALUE_BYTES * (2 + self.actions.len() as u64)
    }
}

/// A confirmed target as shared: its cell and when it was confirmed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct KnownTarget {
    pub cell: u32,
    pub step: u32,
}

/// A denied area as last seen.
#[derive(Clone, Debug, PartialEq)]
pub struct KnownArea {
    /// Its motion law, re-anchored at the sighting.
    pub area: MovingArea,
    pub seen_step: u32,
}

impl KnownArea {
    pub fn bytes(&self) -> u64 {
        let shape = match &self.area.shape {
            Geometry::Circle { .. } => 3,
            Geometry::Polygon { points } => 2 * points.len() as u64,
        };
        VALUE_BYTES * (shape + 3)
    }
}

/// What one UAV knows of one UAV.
#[derive(Clone, Debug, Default)]
pub struct PeerLog {
    /// Records in increasing step order.
    records: Vec<Arc<StateRecord>>,
    /// `before[i]`: the bytes of every record appended before
    /// `records[i]`, since the log began, modulo 2^32 (a package's size
    /// is a difference of two of them, not a sum over its window; a
    /// window is far below 4 GiB, so the wrapping difference is exact).
    before: Vec<u32>,
    /// The bytes of every record appended, modulo 2^32.
    total: u32,
    pub plan: Option<Arc<Plan>>,
}

impl PeerLog {
    pub fn latest_step(&self) -> Option<u32> {
        self.records.last().map(|r| r.step)
    }

    /// The records, in increasing step order.
    pub fn records(&self) -> &[Arc<StateRecord>] {
        &self.records
    }

    /// Appends a record newer than every one held.
    pub fn push(&mut self, record: Arc<StateRecord>) {
        self.before.push(self.total);
        self.total = self.total.wrapping_add(record.bytes() as u32);
        self.records.push(record);
    }

    /// Appends records in increasing step order (the tests' logs).
    #[cfg(test)]
    fn extend(&mut self, records: impl IntoIterator<Item = Arc<StateRecord>>) {
        for r in records {
            self.push(r);
        }
    }

    /// The bytes of `records[from..]`.
    fn bytes_from(&self, from: usize) -> u64 {
        self.before
            .get(from)
            .map_or(0, |&b| self.total.wrapping_sub(b) as u64)
    }

    /// Drops all but the last `keep` records.
    fn keep_last(&mut self, keep: usize) {
        let cut = self.records.len().saturating_sub(keep);
        self.records.drain(..cut);
        self.before.drain(..cut);
    }
}

/// Everything one UAV knows besides its maps.
#[derive(Clone, Debug)]
pub struct Knowledge {
    /// By UAV index (0-based), itself included.
    pub peers: Vec<PeerLog>,
    pub targets: Vec<KnownTarget>,
    /// By denied-area id.
    pub areas: Vec<Option<KnownArea>>,
}

impl Knowledge {
    pub fn new(fleet: usize, areas: usize) -> Self {
        Knowledge {
            peers: vec![PeerLog::default(); fleet],
            targets: Vec::new(),
            areas: vec![None; areas],
        }
    }

    /// Learns of a denied area if the sighting is newer than what it has.
    pub fn learn_area(&mut self, seen: KnownArea) {
        let id = seen.area.id as usize;
        if id >= self.areas.len() {
            self.areas.resize(id + 1, None);
        }
        if self.areas[id]
            .as_ref()
            .is_none_or(|k| k.seen_step < seen.seen_step)
        {
            self.areas[id] = Some(seen);
        }
    }

    /// Keeps at most `history` records per peer (called between steps).
    pub fn trim(&mut self, history: usize) {
        for p in &mut self.peers {
            if p.records.len() > 2 * history {
                p.keep_last(history);
            }
        }
    }
}

/// One broadcast.
///
/// Its records are not copied: a package names, per peer, the range of
/// the sender's log it carries (the last `H` records when it was built).
/// Logs only grow during a step (they are trimmed between steps), so the
/// range holds the same records when the package is delivered, even after
/// the sender has itself received newer ones.
#[derive(Clone, Debug)]
pub struct Package {
    pub sender: usize,
    /// `(peer, range of the sender's records of it)`.
    pub records: Vec<(usize, std::ops::Range<usize>)>,
    pub plans: Vec<(usize, Arc<Plan>)>,
    pub targets: Vec<KnownTarget>,
    pub areas: Vec<KnownArea>,
    pub bytes: u64,
}

/// The package `sender` broadcasts: for every peer it forwards (`forward`
/// decides, per peer), the last `history` records and the plan.
pub fn package(
    sender: usize,
    know: &Knowledge,
    history: usize,
    forward: impl Fn(usize) -> bool,
) -> Package {
    let mut bytes = 0;
    let mut records = Vec::new();
    let mut plans = Vec::new();
    for (c, log) in know.peers.iter().enumerate() {
        if !forward(c) {
            continue;
        }
        let from = log.records.len().saturating_sub(history);
        bytes += log.bytes_from(from);
        if from < log.records.len() {
            records.push((c, from..log.records.len()));
        }
        if let Some(p) = &log.plan {
            bytes += p.bytes();
            plans.push((c, p.clone()));
        }
    }
    let areas: Vec<KnownArea> = know.areas.iter().flatten().cloned().collect();
    bytes += areas.iter().map(|a| a.bytes()).sum::<u64>();
    bytes += 3 * VALUE_BYTES * know.targets.len() as u64;
    Package {
        sender,
        records,
        plans,
        targets: know.targets.clone(),
        areas,
        bytes,
    }
}

/// Merges a package's records, plans and denied areas into `receiver`'s
/// knowledge (`sender` is the knowledge the package was built from);
/// returns the records it had not seen, `(peer, record)` in order, for the
/// caller to replay. Targets are merged by the caller, which can check
/// them against the receiver's maps.
pub fn receive(
    know: &mut Knowledge,
    receiver: usize,
    pkg: &Package,
    sender: &Knowledge,
) -> Vec<(usize, Arc<StateRecord>)> {
    let mut fresh = Vec::new();
    for (c, range) in &pkg.records {
        if *c == receiver {
            continue;
        }
        let window = &sender.peers[*c].records[range.clone()];
        let log = &mut know.peers[*c];
        // Records are in increasing step order: the first newer one.
        let start = match log.latest_step() {
            Some(n) => window.partition_point(|r| r.step <= n),
            None => 0,
        };
        for r in &window[start..] {
            log.push(r.clone());
            fresh.push((*c, r.clone()));
        }
    }
    for (c, plan) in &pkg.plans {
        if *c == receiver {
            continue;
        }
        let log = &mut know.peers[*c];
        if log.plan.as_ref().is_none_or(|p| p.step < plan.step) {
            log.plan = Some(plan.clone());
        }
    }
    for a in &pkg.areas {
        know.learn_area(a.clone());
    }
    fresh
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(step: u32) -> Arc<StateRecord> {
        Arc::new(StateRecord {
            step,
            pose: Pose::new(0, 0, 0.0, 2),
            detections: Box::new([]),
        })
    }

    #[test]
    fn the_papers_package_is_8120_bytes() {
        // 5 UAVs x 100 records x 4 values + 10 targets x 3 values, 4 bytes each.
        let mut k = Knowledge::new(5, 0);
        for p in &mut k.peers {
            p.extend((0..150).map(record));
        }
        k.targets = (0..10).map(|i| KnownTarget { cell: i, step: 0 }).collect();
        let pkg = package(0, &k, 100, |_| true);
        assert_eq!(pkg.bytes, 8_120);
        // Detections are extra: 2 values each.
        k.peers[0].push(Arc::new(StateRecord {
            step: 150,
            pose: Pose::new(0, 0, 0.0, 2),
            detections: Box::new([1, 2]),
        }));
        assert_eq!(package(0, &k, 100, |_| true).bytes, 8_120 + 16);
    }

    #[test]
    fn a_packages_size_is_its_windows_after_trimming() {
        // Records of 4 + 2 d values, d = step % 3 detections.
        let with = |step: u32| {
            Arc::new(StateRecord {
                step,
                pose: Pose::new(0, 0, 0.0, 2),
                detections: (0..step % 3).collect(),
            })
        };
        let mut k = Knowledge::new(1, 0);
        // A long session's running sum wraps around 2^32 on the way.
        k.peers[0].total = u32::MAX - 1_000;
        k.peers[0].extend((0..250).map(with));
        assert!(k.peers[0].total < 10_000);
        k.trim(50);
        assert_eq!(k.peers[0].records().len(), 50);
        assert_eq!(k.peers[0].records()[0].step, 200);
        for history in [0, 1, 30, 50, 80] {
            let window = &k.peers[0].records()[50usize.saturating_sub(history)..];
            let by_hand: u64 = window.iter().map(|r| 16 + 8 * (r.step % 3) as u64).sum();
            assert_eq!(
                package(0, &k, history, |_| true).bytes,
                by_hand,
                "{history}"
            );
        }
    }

    #[test]
    fn receivers_keep_only_newer_records_and_forward_them() {
        let mut a = Knowledge::new(3, 0);
        a.peers[0].extend((1..=5).map(record));
        a.peers[2].extend((1..=3).map(record));
        let mut b = Knowledge::new(3, 0);
        b.peers[2].extend((1..=2).map(record));
        let fresh = receive(&mut b, 1, &package(0, &a, 100, |_| true), &a);
        let steps: Vec<(usize, u32)> = fresh.iter().map(|(c, r)| (*c, r.step)).collect();
        assert_eq!(steps, vec![(0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (2, 3)]);
        // Again: nothing new.
        assert!(receive(&mut b, 1, &package(0, &a, 100, |_| true), &a).is_empty());
        // A short window loses the older records.
        let mut c = Knowledge::new(3, 0);
        let fresh = receive(&mut c, 1, &package(0, &a, 2, |_| true), &a);
        assert_eq!(fresh.len(), 4);
        // Forwarding only one's own records.
        let mut d = Knowledge::new(3, 0);
        let fresh = receive(&mut d, 1, &package(0, &a, 100, |c| c == 0), &a);
        assert!(fresh.iter().all(|(c, _)| *c == 0));
    }

    #[test]
    fn a_package_carries_what_its_sender_knew_when_it_was_built() {
        // 0 builds its package, then hears of newer records of 2 in the
        // same step: its package still carries only what it knew.
        let mut a = Knowledge::new(3, 0);
        a.peers[2].extend((1..=3).map(record));
        let pkg = package(0, &a, 100, |_| true);
        let mut newer = Knowledge::new(3, 0);
        newer.peers[2].extend((1..=6).map(record));
        let fresh = receive(&mut a, 0, &package(1, &newer, 100, |_| true), &newer);
        assert_eq!(fresh.len(), 3);
        let mut b = Knowledge::new(3, 0);
        let got: Vec<u32> = receive(&mut b, 1, &pkg, &a)
            .iter()
            .map(|(_, r)| r.step)
            .collect();
        assert_eq!(got, vec![1, 2, 3]);
        assert_eq!(pkg.bytes, 3 * 16);
    }
}
