//! The survey patterns teams fly today, as planners to compare the MPC
//! against: QGroundControl's lawnmower survey and the IAMSAR expanding
//! square (mission field `planner`).
//!
//! A baseline gives every searching rotor a route of waypoints. The rotor
//! flies it with the engine's own decision machinery, so the comparison is
//! fair: the same jump grid (its speed and turn limits), the same
//! constraints (area border, known denied areas with their margin, the
//! terminal constraint), the same repulsion from other UAVs and the same
//! sensing, message packages and map fusion. Only the reward differs:
//! instead of eq. 13 a predicted state earns minus its distance to the next
//! waypoint, so the solver finds the fastest feasible way there, around
//! known denied areas. The fixed-wing keeps its own objective (relay or
//! loiter).
//!
//! **Lawnmower.** The area's longer side is split into one strip per rotor;
//! each strip is swept in parallel tracks along the other side, spaced by
//! at most the sensor footprint's width less one cell
//! ([`track_spacing`]; the strip's width divided evenly),
//! boustrophedon, from the strip corner nearest the rotor's start. Tracks
//! end 1.5 cells inside the border margin, so the footprint reaches over
//! the area's edge. Rotors
//! take strips in the order of their start positions along the split axis.
//!
//! **Expanding square.** A square spiral about the highest prior peak (the
//! area's centre without priors) whose tracks are [`track_spacing`] apart.
//! With `n` rotors the spiral has `n` interleaved arms: arm `k` turns at
//! Chebyshev radii `w (k + 1/2) + q n w / 4` (corner `q`), so one arm's
//! successive sides are `n w` apart and the arms fill the gaps between them.
//! Corners outside the area are clamped onto it; the spiral ends once it
//! encloses the whole area.
//!
//! **Flying a route.** A waypoint counts as reached within a quarter of the
//! track spacing (at least two cells), or when it lies behind the rotor
//! within three times that. A waypoint inside a known denied area (with
//! the safety margin) is skipped, and so is one the rotor has not come
//! closer to for [`STUCK_STEPS`] steps (a concave area it cannot get
//! around). Speed: the largest `j` whose steps keep the footprint
//! contiguous along the track, slowing as the waypoint nears
//! (`j <= d / 2r`) and to the largest `j` that turns within one track
//! spacing when the waypoint is more than 30 degrees off the heading. A
//! rotor that finishes its route flies its own pattern again, from the end
//! nearest to it.
//!
//! **Losses.** The ground station knows which vehicles are lost (it stops
//! hearing them). The waypoints a lost rotor had not reached, after the
//! start of the leg it was flying, are appended to the route of the active
//! rotor nearest to it in strip (or arm) order, the lower one on a tie: the
//! neighbours take over the lost strip.

use serde::{Deserialize, Serialize};

/// Decisions without getting closer to the waypoint before it is skipped.
pub const STUCK_STEPS: u32 = 60;

/// Prediction horizon of the route follower.
pub const TRACK_HORIZON: usize = 6;

/// Which planner decides where the searching rotors fly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Planner {
    /// The distributed MPC of the paper.
    Mpc,
    /// Parallel tracks, one strip per rotor.
    Lawnmower,
    /// A square spiral from the highest prior peak.
    ExpandingSquare,
    /// Heat-equation-driven area coverage: up the gradient of a screened
    /// Poisson potential of the map's unexplained mass
    /// (`engine::potential`).
    Hedac,
    /// The paper's MPC with a long-range term: every predicted state is
    /// also worth the potential of the map's undetected probability there.
    /// The default of a document without `planner`: it found all targets
    /// sooner than the MPC, HEDAC and the surveys on every scenario of
    /// issue 13's evidence (README, "Results"); the paper's scenarios name
    /// `mpc`.
    #[default]
    GuidedMpc,
}

impl Planner {
    /// True for the survey patterns, which fly routes of waypoints.
    pub fn is_survey(&self) -> bool {
        matches!(self, Planner::Lawnmower | Planner::ExpandingSquare)
    }
}

/// A point in the local frame, metres.
pub type Point = (f64, f64);

/// The lawnmower route of strip `k` of `n` over a `width x height` area:
/// lane ends in flying order, starting at the lower-left end of the
/// strip's first lane (see [`oriented`] for the other corners). Tracks are
/// at most `spacing` apart and `inset` from the area's edges.
pub fn lawnmower(
    width: f64,
    height: f64,
    n: usize,
    k: usize,
    spacing: f64,
    inset: f64,
) -> Vec<Point> {
    // Strips split the longer side; lanes run along the shorter one.
    let along_x = width >= height;
    let (long, short) = if along_x {
        (width, height)
    } else {
        (height, width)
    };
    let (s0, s1) = (long * k as f64 / n as f64, long * (k + 1) as f64 / n as f64);
    let lanes = ((s1 - s0) / spacing).ceil().max(1.0) as usize;
    let step = (s1 - s0) / lanes as f64;
    let (lo, hi) = (inset.min(short / 2.0), (short - inset).max(short / 2.0));
    let mut out = Vec::with_capacity(2 * lanes);
    for lane in 0..lanes {
        // Keep every track inside the area's inset too.
        let c = (s0 + step * (lane as f64 + 0.5))
            .clamp(inset.min(long / 2.0), (long - inset).max(long / 2.0));
        let (a, b) = if lane % 2 == 0 { (lo, hi) } else { (hi, lo) };
        for s in [a, b] {
            out.push(if along_x { (c, s) } else { (s, c) });
        }
    }
    out
}

/// Of the four ways to fly a lawnmower route (each end first, mirrored
/// across the lanes), the one that starts nearest `from`.
pub fn oriented(route: &[Point], width: f64, height: f64, from: Point) -> Vec<Point> {
    let along_x = width >= height;
    let mirror = |p: &Point| {
        if along_x {
            (p.0, height - p.1)
        } else {
            (width - p.0, p.1)
        }
    };
    let forward: Vec<Point> = route.to_vec();
    let backward: Vec<Point> = route.iter().rev().copied().collect();
    let candidates = [
        forward.clone(),
        backward.clone(),
        forward.iter().map(mirror).collect(),
        backward.iter().map(mirror).collect(),
    ];
    let d = |r: &Vec<Point>| r.first().map_or(f64::INFINITY, |p| dist(*p, from));
    candidates
        .into_iter()
        .min_by(|a, b| d(a).total_cmp(&d(b)))
        .unwrap_or_default()
}

/// Arm `k` of an `n`-armed expanding square about `centre` with tracks
/// `spacing` apart, clamped into `[inset, width - inset] x [inset, height -
/// inset]`, ending once it encloses the area.
pub fn expanding_square(
    width: f64,
    height: f64,
    centre: Point,
    n: usize,
    k: usize,
    spacing: f64,
    inset: f64,
) -> Vec<Point> {
    let reach = [centre.0, width - centre.0, centre.1, height - centre.1]
        .into_iter()
        .fold(0.0f64, f64::max);
    let clamp = |p: Point| {
        (
            p.0.clamp(inset.min(width / 2.0), (width - inset).max(width / 2.0)),
            p.1.clamp(inset.min(height / 2.0), (height - inset).max(height / 2.0)),
        )
    };
    // Corners turn counter-clockwise: north-east, north-west, south-west,
    // south-east.
    const SIGNS: [(f64, f64); 4] = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    let mut out: Vec<Point> = Vec::new();
    let mut q = 0usize;
    loop {
        let rho = spacing * (k as f64 + 0.5) + q as f64 * n as f64 * spacing / 4.0;
        let (sx, sy) = SIGNS[q % 4];
        let p = clamp((centre.0 + sx * rho, centre.1 + sy * rho));
        if out.last().is_none_or(|l| dist(*l, p) > 1e-9) {
            out.push(p);
        }
        // Done once a whole turn lies beyond every edge.
        if rho - n as f64 * spacing > reach {
            break;
        }
        q += 1;
    }
    out
}

/// The direction (radians, counter-clockwise from east) of the tracks
/// that cross a region in the fewest: parallel to the edge of the convex
/// hull of `points` at which the hull is narrowest (rotating calipers).
/// East (0) for fewer than three distinct points.
pub fn min_width_angle(points: &[Point]) -> f64 {
    let hull = super::homing::convex_hull(points);
    let h = hull.len();
    if h < 3 {
        return 0.0;
    }
    let (mut best, mut angle) = (f64::INFINITY, 0.0);
    let mut far = 1;
    for i in 0..h {
        let (a, b) = (hull[i], hull[(i + 1) % h]);
        let len = dist(a, b);
        if len < 1e-12 {
            continue;
        }
        let height = |p: Point| ((b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)) / len;
        // The farthest vertex from edge i moves forward with i.
        while height(hull[(far + 1) % h]) > height(hull[far]) + 1e-12 {
            far = (far + 1) % h;
        }
        let w = height(hull[far]);
        if w < best - 1e-9 {
            best = w;
            angle = (b.1 - a.1).atan2(b.0 - a.0);
        }
    }
    angle
}

/// One lane's stretch of a region: `(lane, u0, u1)` along the lane
/// direction, `u0 < u1`.
pub type Stretch = (usize, f64, f64);

/// A boustrophedon cell: stretches on consecutive lanes, each overlapping
/// the next, with no split or merge between them, so one rotor sweeps it
/// lane by lane with short turns.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    pub stretches: Vec<Stretch>,
}

/// The lawnmower of a region of any shape: lanes in direction `angle`
/// (radians) `<= spacing` apart across the hull of `corners`, each
/// sampled every `step` metres and cut where `allowed(x, y)` is false
/// (outside, a hole, a margin), the stretches grouped into boustrophedon
/// cells ([`Piece`]) in sweep order. Returns the pieces and the frame:
/// `to_xy(lane, u)`.
pub fn sweep(
    corners: &[Point],
    angle: f64,
    spacing: f64,
    step: f64,
    allowed: &dyn Fn(f64, f64) -> bool,
) -> (Vec<Piece>, Sweep) {
    let (s, c) = angle.sin_cos();
    // u along the lanes, v across.
    let uv = |p: Point| (p.0 * c + p.1 * s, -p.0 * s + p.1 * c);
    let (mut u_lo, mut u_hi, mut v_lo, mut v_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &p in corners {
        let (u, v) = uv(p);
        (u_lo, u_hi, v_lo, v_hi) = (u_lo.min(u), u_hi.max(u), v_lo.min(v), v_hi.max(v));
    }
    let lanes = (((v_hi - v_lo) / spacing).ceil().max(1.0)) as usize;
    let frame = Sweep {
        sin: s,
        cos: c,
        v0: v_lo,
        lane_step: (v_hi - v_lo) / lanes as f64,
    };
    let samples = (((u_hi - u_lo) / step).ceil() as usize).max(1);
    let mut by_lane: Vec<Vec<(f64, f64)>> = vec![Vec::new(); lanes];
    for (lane, out) in by_lane.iter_mut().enumerate() {
        let mut open: Option<(f64, f64)> = None;
        for k in 0..=samples {
            let u = u_lo + (u_hi - u_lo) * k as f64 / samples as f64;
            let (x, y) = frame.to_xy(lane, u);
            if allowed(x, y) {
                open = Some(open.map_or((u, u), |(a, _)| (a, u)));
            } else if let Some(st) = open.take() {
                out.push(st);
            }
        }
        out.extend(open);
    }
    // Cells: a stretch continues the piece of the one stretch of the
    // previous lane it overlaps when that one overlaps only it.
    let overlaps = |a: (f64, f64), b: (f64, f64)| a.0 <= b.1 && b.0 <= a.1;
    let mut pieces: Vec<Piece> = Vec::new();
    let mut prev: Vec<usize> = Vec::new();
    for lane in 0..lanes {
        let here = &by_lane[lane];
        let mut now = Vec::with_capacity(here.len());
        for &st in here {
            let above: Vec<usize> = (0..prev.len())
                .filter(|&k| overlaps(by_lane[lane - 1][k], st))
                .collect();
            let joins = above.len() == 1 && {
                let a = by_lane[lane - 1][above[0]];
                here.iter().filter(|&&b| overlaps(a, b)).count() == 1
            };
            let id = if joins {
                prev[above[0]]
            } else {
                pieces.push(Piece {
                    stretches: Vec::new(),
                });
                pieces.len() - 1
            };
            pieces[id].stretches.push((lane, st.0, st.1));
            now.push(id);
        }
        prev = now;
    }
    (pieces, frame)
}

/// The lanes' frame of a [`sweep`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    sin: f64,
    cos: f64,
    v0: f64,
    lane_step: f64,
}

impl Sweep {
    /// The point at `u` along lane `lane`.
    pub fn to_xy(&self, lane: usize, u: f64) -> Point {
        let v = self.v0 + self.lane_step * (lane as f64 + 0.5);
        (u * self.cos - v * self.sin, u * self.sin + v * self.cos)
    }

    /// The across-lane coordinate of a point (to rank rotors by).
    pub fn across(&self, p: Point) -> f64 {
        -p.0 * self.sin + p.1 * self.cos
    }
}

/// Shares the pieces among `n` rotors by length (lane length stands for
/// area: the lanes are equally spaced): the pieces' stretches in sweep
/// order are cut into `n` runs of about equal length, each stretch going
/// whole to the run its middle falls in. Run `k`'s parts, each the
/// stretches of one piece (consecutive lanes, so connected).
pub fn share(pieces: &[Piece], n: usize) -> Vec<Vec<Vec<Stretch>>> {
    let total: f64 = pieces
        .iter()
        .flat_map(|p| &p.stretches)
        .map(|s| s.2 - s.1)
        .sum();
    let mut runs: Vec<Vec<Vec<Stretch>>> = vec![Vec::new(); n.max(1)];
    let mut done = 0.0;
    for p in pieces {
        let mut last: Option<usize> = None;
        for &st in &p.stretches {
            let len = st.2 - st.1;
            let mid = done + len / 2.0;
            let k = if total > 0.0 {
                ((mid / total * n as f64).floor() as usize).min(n.max(1) - 1)
            } else {
                0
            };
            if last != Some(k) {
                runs[k].push(Vec::new());
                last = Some(k);
            }
            runs[k].last_mut().expect("pushed").push(st);
            done += len;
        }
    }
    runs
}

/// The waypoints of one rotor's run from `from`: each part flown
/// boustrophedon (lanes in order or reverse, alternating direction), the
/// part's first lane and end chosen nearest where the rotor is; parts in
/// run order, or reversed when its last part is nearer the start.
pub fn run_route(parts: &[Vec<Stretch>], frame: &Sweep, from: Point) -> Vec<Point> {
    let ends = |part: &[Stretch]| -> [Point; 4] {
        let (a, b) = (part[0], part[part.len() - 1]);
        [
            frame.to_xy(a.0, a.1),
            frame.to_xy(a.0, a.2),
            frame.to_xy(b.0, b.1),
            frame.to_xy(b.0, b.2),
        ]
    };
    let nearest = |part: &[Stretch], p: Point| {
        ends(part)
            .iter()
            .map(|&q| dist(q, p))
            .fold(f64::INFINITY, f64::min)
    };
    let mut order: Vec<&Vec<Stretch>> = parts.iter().filter(|p| !p.is_empty()).collect();
    if let (Some(f), Some(l)) = (order.first(), order.last())
        && nearest(l, from) < nearest(f, from)
    {
        order.reverse();
    }
    let mut out = Vec::new();
    let mut at = from;
    for part in order {
        let e = ends(part);
        let k = (0..4)
            .min_by(|&a, &b| dist(e[a], at).total_cmp(&dist(e[b], at)))
            .expect("four ends");
        let lanes: Vec<Stretch> = if k < 2 {
            part.clone()
        } else {
            part.iter().rev().copied().collect()
        };
        let mut forward = k % 2 == 0;
        for (lane, u0, u1) in lanes {
            let (a, b) = if forward { (u0, u1) } else { (u1, u0) };
            out.push(frame.to_xy(lane, a));
            out.push(frame.to_xy(lane, b));
            forward = !forward;
        }
        at = *out.last().expect("a part has a lane");
    }
    out
}

/// A route cut to where `allowed`: each leg sampled every `step` metres,
/// the allowed stretches' ends kept in order (the expanding square on an
/// area of any shape).
pub fn clip(route: &[Point], step: f64, allowed: &dyn Fn(f64, f64) -> bool) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::new();
    let push = |p: Point, out: &mut Vec<Point>| {
        if out.last().is_none_or(|l| dist(*l, p) > 1e-9) {
            out.push(p);
        }
    };
    for w in route.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((dist(a, b) / step).ceil() as usize).max(1);
        let mut inside = false;
        let mut last = a;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            let ok = allowed(p.0, p.1);
            if ok && !inside {
                push(p, &mut out);
            } else if !ok && inside {
                push(last, &mut out);
            }
            inside = ok;
            last = p;
        }
        if inside {
            push(b, &mut out);
        }
    }
    if route.len() == 1 && allowed(route[0].0, route[0].1) {
        out.push(route[0]);
    }
    out
}

/// Tracks are one footprint width apart less one cell: a rotor flies
/// through cell centres, up to half a cell off its track on either side,
/// and a cell counts as seen only when its centre is in the footprint.
pub fn track_spacing(width: f64, cell: f64) -> f64 {
    (width - cell).max(cell)
}

pub fn dist(a: Point, b: Point) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// One rotor's route and its progress along it.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    /// Strip or arm number, for takeovers.
    pub rank: usize,
    /// Its own pattern.
    pub own: Vec<Point>,
    /// Waypoints still to fly, in order (its own pattern, then any taken
    /// over from lost rotors).
    pub ahead: Vec<Point>,
    /// Waypoints reached or skipped so far.
    pub reached: u32,
    pub skipped: u32,
    /// Closest approach to the current waypoint, and decisions since it.
    best: f64,
    since: u32,
    /// Whether its remaining waypoints went to a neighbour.
    pub handed_over: bool,
    /// Tentative detections to look at again (grid cell indices), and
    /// decisions spent on the first.
    pub contacts: Vec<u32>,
    contact_steps: u32,
    /// The waypoint last reached or skipped: the current leg starts there.
    pub last: Option<Point>,
}

impl Route {
    pub fn new(rank: usize, own: Vec<Point>) -> Route {
        Route {
            rank,
            ahead: own.clone(),
            own,
            reached: 0,
            skipped: 0,
            best: f64::INFINITY,
            since: 0,
            handed_over: false,
            contacts: Vec::new(),
            contact_steps: 0,
            last: None,
        }
    }

    /// Notes a tentative detection at `cell` to look at again.
    pub fn contact(&mut self, cell: u32) {
        if !self.contacts.contains(&cell) {
            self.contacts.push(cell);
        }
    }

    /// The contact to investigate: drops those no longer tentative
    /// (`tentative(cell)` false) and the first once it has taken
    /// [`STUCK_STEPS`] decisions; then the nearest to `at` of the rest.
    pub fn investigate(
        &mut self,
        at: Point,
        tentative: &dyn Fn(u32) -> bool,
        centre: &dyn Fn(u32) -> Point,
    ) -> Option<Point> {
        let before = self.contacts.first().copied();
        self.contacts.retain(|&c| tentative(c));
        if self.contacts.first().copied() != before {
            self.contact_steps = 0;
        }
        if self.contact_steps >= STUCK_STEPS && !self.contacts.is_empty() {
            self.contacts.remove(0);
            self.contact_steps = 0;
        }
        let (k, _) = self
            .contacts
            .iter()
            .enumerate()
            .min_by(|a, b| dist(centre(*a.1), at).total_cmp(&dist(centre(*b.1), at)))?;
        // The nearest goes first, so that the step count follows it.
        if k != 0 {
            self.contacts.swap(0, k);
            self.contact_steps = 0;
        }
        self.contact_steps += 1;
        Some(centre(self.contacts[0]))
    }

    /// The waypoint to fly to from `at` with heading `heading` (degrees),
    /// after dropping the ones reached, passed, blocked (`blocked(p)`) or
    /// given up on. `accept` is the reach radius. Refills from its own
    /// pattern (nearest end first) when the route is done.
    pub fn goal(
        &mut self,
        at: Point,
        heading: f64,
        accept: f64,
        blocked: &dyn Fn(Point) -> bool,
    ) -> Option<Point> {
        // At most two refills: a pattern whose every point is blocked
        // leaves the rotor without a goal rather than looping.
        for _ in 0..2 {
            while let Some(&p) = self.ahead.first() {
                let d = dist(p, at);
                let (hx, hy) = (heading.to_radians().cos(), heading.to_radians().sin());
                let behind = (p.0 - at.0) * hx + (p.1 - at.1) * hy < 0.0;
                if d <= accept || (behind && d <= 3.0 * accept) {
                    self.reached += 1;
                } else if blocked(p) || self.since >= STUCK_STEPS {
                    self.skipped += 1;
                } else {
                    if d < self.best - 1e-9 {
                        self.best = d;
                        self.since = 0;
                    } else {
                        self.since += 1;
                    }
                    return Some(p);
                }
                self.last = Some(self.ahead.remove(0));
                self.best = f64::INFINITY;
                self.since = 0;
            }
            if self.own.is_empty() {
                return None;
            }
            let (first, last) = (self.own[0], self.own[self.own.len() - 1]);
            self.ahead = self.own.clone();
            if dist(last, at) < dist(first, at) {
                self.ahead.reverse();
            }
        }
        None
    }
}

/// Hands the unflown waypoints of every inactive rotor's route to the
/// active rotor nearest in rank (the lower rank on a tie), once.
/// `active[i]` says whether rotor `i` is active; `routes[i]` is `None` for
/// vehicles that fly no route.
pub fn hand_over(routes: &mut [Option<Route>], active: &[bool]) {
    for lost in 0..routes.len() {
        let Some(r) = &routes[lost] else { continue };
        if active[lost] || r.handed_over {
            continue;
        }
        let rank = r.rank;
        let taker = (0..routes.len())
            .filter(|&i| active[i] && routes[i].is_some())
            .min_by_key(|&i| {
                let other = routes[i].as_ref().map_or(0, |r| r.rank);
                (other.abs_diff(rank), other)
            });
        let r = routes[lost].as_mut().expect("checked above");
        r.handed_over = true;
        // The leg it was flying is flown again from its start.
        let mut rest: Vec<Point> = r.last.into_iter().collect();
        rest.extend(std::mem::take(&mut r.ahead));
        if let Some(t) = taker {
            routes[t].as_mut().expect("filtered").ahead.extend(rest);
        }
    }
}

/// The largest `j` in `lo..=hi` whose turn (the jump grid's radius, eq. 17)
/// fits within `spacing` metres across; `lo` if none does.
pub fn turning_jump(lo: i32, hi: i32, cell: f64, spacing: f64) -> i32 {
    (lo..=hi)
        .rev()
        .find(|&j| 2.0 * super::motion::grid_turn_radius_cells(j) * cell <= spacing)
        .unwrap_or(lo)
}

/// The `j` to fly towards a waypoint `d` metres away, `off` degrees off
/// the heading (module docs): at most `d / 2r` so that it slows on the
/// approach, and at most `90 / off` so that it speeds up only as fast as it
/// can line up (two steps of `45 / j` correct the error); more than 30
/// degrees off, `turn` (a turn within one track spacing), or at most
/// [`DETOUR_JUMP`] while it detours around a known denied area; never below
/// `turn` nor above `cruise`.
pub fn cruise_jump(d: f64, off: f64, cell: f64, turn: i32, cruise: i32, detour: bool) -> i32 {
    let lo = turn.min(cruise);
    let near = ((d / (2.0 * cell)).floor() as i32).clamp(lo, cruise);
    match (off.abs() > 30.0, detour) {
        (false, _) if off.abs() > 1e-9 => near.min(((90.0 / off.abs()).floor() as i32).max(lo)),
        (false, _) => near,
        (true, false) => lo,
        (true, true) => near.min(DETOUR_JUMP.max(lo)),
    }
}

/// The largest `j` a route follower flies while going around a denied
/// area off its course.
pub const DETOUR_JUMP: i32 = 3;

/// Distance of `p` from the line through `a` and `b` (from `a` when they
/// coincide).
pub fn cross_track(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if len < 1e-9 {
        return dist(p, a);
    }
    ((p.0 - a.0) * dy - (p.1 - a.1) * dx).abs() / len
}

/// The horizon for a waypoint `d` metres away at `j`: the steps to reach
/// it, so that a plan does not overshoot it far, but at least
/// [`MIN_TRACK_HORIZON`], so that the constraints look a few steps ahead
/// (a moving denied area can close in on a slow rotor).
pub fn horizon(d: f64, j: i32, cell: f64) -> usize {
    ((d / (j.max(1) as f64 * cell)).ceil() as usize).clamp(MIN_TRACK_HORIZON, TRACK_HORIZON)
}

/// The shortest horizon of the route follower.
pub const MIN_TRACK_HORIZON: usize = 3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lawnmower_strips_cover_the_area_in_lanes_one_footprint_apart() {
        // 1600 x 800, 4 strips of 400 m: 10 lanes 40 m apart each.
        let r = lawnmower(1600.0, 800.0, 4, 1, 40.0, 20.0);
        assert_eq!(r.len(), 20);
        assert_eq!(r[0], (420.0, 20.0));
        assert_eq!(r[1], (420.0, 780.0));
        assert_eq!(r[2], (460.0, 780.0));
        assert_eq!(r[3], (460.0, 20.0));
        assert_eq!(r[19], (780.0, 20.0));
        // A strip that is not a whole number of footprints gets more,
        // closer lanes: 100 m in 40 m tracks is 3 lanes 33.3 m apart.
        let r = lawnmower(300.0, 200.0, 3, 0, 40.0, 10.0);
        assert_eq!(r.len(), 6);
        assert!((r[2].0 - r[0].0 - 100.0 / 3.0).abs() < 1e-9);
        // A tall area splits its height.
        let r = lawnmower(200.0, 1000.0, 2, 1, 40.0, 20.0);
        assert_eq!((r[0].0, r[1].0), (20.0, 180.0));
        assert!(r[0].1 == r[1].1 && r[0].1 > 500.0 && r[0].1 < 540.0);
    }

    #[test]
    fn oriented_starts_at_the_nearest_corner() {
        let r = lawnmower(1600.0, 800.0, 4, 3, 40.0, 20.0);
        let o = oriented(&r, 1600.0, 800.0, (1500.0, 790.0));
        assert_eq!(o[0], (1580.0, 780.0));
        assert_eq!(o[1], (1580.0, 20.0));
        let o = oriented(&r, 1600.0, 800.0, (1210.0, 750.0));
        assert_eq!(o[0], (1220.0, 780.0));
        assert_eq!(o.len(), r.len());
    }

    #[test]
    fn expanding_square_by_hand() {
        // One arm, 40 m tracks about (500, 500) in a 1000 m square: corners
        // at Chebyshev radii 20, 30, 40, 50, 60, ...
        let s = expanding_square(1000.0, 1000.0, (500.0, 500.0), 1, 0, 40.0, 20.0);
        assert_eq!(s[0], (520.0, 520.0));
        assert_eq!(s[1], (470.0, 530.0));
        assert_eq!(s[2], (460.0, 460.0));
        assert_eq!(s[3], (550.0, 450.0));
        assert_eq!(s[4], (560.0, 560.0));
        // It ends clamped at the corners of the area.
        assert_eq!(*s.last().unwrap(), (20.0, 980.0));
        // Two arms: the second starts one track further out, and each arm's
        // sides are two tracks apart.
        let b = expanding_square(1000.0, 1000.0, (500.0, 500.0), 2, 1, 40.0, 20.0);
        assert_eq!(b[0], (560.0, 560.0));
        assert_eq!(b[4], (640.0, 640.0));
        let a = expanding_square(1000.0, 1000.0, (500.0, 500.0), 2, 0, 40.0, 20.0);
        assert_eq!(a[4], (600.0, 600.0));
    }

    #[test]
    fn route_reaches_skips_and_refills() {
        let mut r = Route::new(0, vec![(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]);
        let free = |_: Point| false;
        // Reached the first; flies to the second.
        assert_eq!(r.goal((1.0, 0.0), 0.0, 5.0, &free), Some((100.0, 0.0)));
        assert_eq!(r.reached, 1);
        // A blocked waypoint is skipped.
        let wall = |p: Point| p == (100.0, 0.0);
        assert_eq!(r.goal((50.0, 0.0), 0.0, 5.0, &wall), Some((100.0, 100.0)));
        assert_eq!(r.skipped, 1);
        // Never getting closer: skipped after STUCK_STEPS decisions.
        for _ in 0..STUCK_STEPS {
            assert_eq!(r.goal((50.0, 0.0), 90.0, 5.0, &free), Some((100.0, 100.0)));
        }
        // The last waypoint given up: the route refills from the end
        // nearest the rotor.
        assert_eq!(r.goal((50.0, 0.0), 90.0, 5.0, &free), Some((0.0, 0.0)));
        assert_eq!(r.skipped, 2);
        // Passing a waypoint (behind, within 3 accept) counts as reaching it.
        let mut r = Route::new(0, vec![(10.0, 0.0), (200.0, 0.0)]);
        assert_eq!(r.goal((20.0, 0.0), 0.0, 5.0, &free), Some((200.0, 0.0)));
    }

    #[test]
    fn contacts_are_investigated_nearest_first_until_resolved() {
        let mut r = Route::new(0, vec![(500.0, 0.0)]);
        r.contact(7);
        r.contact(3);
        r.contact(7);
        assert_eq!(r.contacts, vec![7, 3]);
        let centre = |c: u32| (c as f64 * 10.0, 0.0);
        let open = |_: u32| true;
        assert_eq!(
            r.investigate((20.0, 0.0), &open, &centre),
            Some((30.0, 0.0))
        );
        // Resolved (confirmed or cleared): the next.
        let only7 = |c: u32| c == 7;
        assert_eq!(
            r.investigate((20.0, 0.0), &only7, &centre),
            Some((70.0, 0.0))
        );
        // Given up after STUCK_STEPS decisions.
        for _ in 1..STUCK_STEPS {
            assert!(r.investigate((20.0, 0.0), &open, &centre).is_some());
        }
        assert_eq!(r.investigate((20.0, 0.0), &open, &centre), None);
    }

    #[test]
    fn lost_routes_go_to_the_nearest_rank() {
        let mk = |rank, pts: Vec<Point>| Some(Route::new(rank, pts));
        let mut routes = vec![
            mk(0, vec![(0.0, 0.0)]),
            mk(1, vec![(1.0, 0.0)]),
            None,
            mk(2, vec![(2.0, 0.0), (2.0, 1.0)]),
            mk(3, vec![(3.0, 0.0)]),
        ];
        // Rank 2 lost: ranks 1 and 3 are equally near; the lower takes it.
        let active = [true, true, true, false, true];
        hand_over(&mut routes, &active);
        assert_eq!(
            routes[1].as_ref().unwrap().ahead,
            vec![(1.0, 0.0), (2.0, 0.0), (2.0, 1.0)]
        );
        assert!(routes[3].as_ref().unwrap().ahead.is_empty());
        // Only once.
        hand_over(&mut routes, &active);
        assert_eq!(routes[1].as_ref().unwrap().ahead.len(), 3);
    }

    #[test]
    fn jumps_for_turns_and_cruise() {
        // Turn radius in cells: j = 1: 2, j = 2: 6.5. At r = 4 m a 40 m
        // spacing fits a j = 1 turn (16 m across) but not j = 2 (52 m).
        assert_eq!(turning_jump(1, 8, 4.0, 40.0), 1);
        assert_eq!(turning_jump(1, 8, 4.0, 60.0), 2);
        assert_eq!(turning_jump(3, 8, 4.0, 40.0), 3);
        assert_eq!(cruise_jump(500.0, 0.0, 4.0, 1, 8, false), 8);
        assert_eq!(cruise_jump(40.0, 0.0, 4.0, 1, 8, false), 5);
        assert_eq!(cruise_jump(4.0, 0.0, 4.0, 1, 8, false), 1);
        // Off the heading: turn tightly, unless going around an area.
        assert_eq!(cruise_jump(500.0, 45.0, 4.0, 1, 8, false), 1);
        assert_eq!(cruise_jump(500.0, 45.0, 4.0, 1, 8, true), DETOUR_JUMP);
        // Lining up: 15 degrees off allows j = 6, 25 degrees j = 3.
        assert_eq!(cruise_jump(500.0, 15.0, 4.0, 1, 8, false), 6);
        assert_eq!(cruise_jump(500.0, 25.0, 4.0, 1, 8, false), 3);
        assert_eq!(cruise_jump(8.0, 45.0, 4.0, 1, 8, true), 1);
        assert_eq!(cross_track((5.0, 3.0), (0.0, 0.0), (10.0, 0.0)), 3.0);
        assert_eq!(cross_track((5.0, 3.0), (1.0, 0.0), (1.0, 0.0)), 5.0);
        assert_eq!(horizon(100.0, 8, 4.0), 4);
        assert_eq!(horizon(1000.0, 8, 4.0), TRACK_HORIZON);
        assert_eq!(horizon(1.0, 8, 4.0), MIN_TRACK_HORIZON);
    }
}

#[cfg(test)]
mod shaped_tests {
    use super::*;

    /// A 100 x 20 rectangle turned by 30 degrees is narrowest across its
    /// long sides: tracks along them.
    #[test]
    fn the_narrowest_direction_by_hand() {
        let (s, c) = 30f64.to_radians().sin_cos();
        let rot = |x: f64, y: f64| (x * c - y * s, x * s + y * c);
        let pts = [
            rot(0.0, 0.0),
            rot(100.0, 0.0),
            rot(100.0, 20.0),
            rot(0.0, 20.0),
            rot(50.0, 10.0),
        ];
        let a = min_width_angle(&pts).to_degrees().rem_euclid(180.0);
        assert!((a - 30.0).abs() < 1e-9, "{a}");
        // A triangle: narrowest across its longest side's height.
        let t = [(0.0, 0.0), (10.0, 0.0), (0.0, 100.0)];
        let a = min_width_angle(&t).to_degrees().rem_euclid(180.0);
        let want = (-100f64).atan2(10.0).to_degrees().rem_euclid(180.0);
        assert!((a - want).abs() < 1e-9, "{a} vs {want}");
    }

    /// A 100 x 100 square with a hole in its middle: lanes of 10 m, the
    /// hole splits lanes 4 and 5 in two: four cells (below, left, right,
    /// above), in sweep order.
    #[test]
    fn a_hole_splits_the_sweep_into_four_cells() {
        let sq = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)];
        let allowed = |x: f64, y: f64| {
            (0.0..=100.0).contains(&x)
                && (0.0..=100.0).contains(&y)
                && !((40.0..60.0).contains(&x) && (40.0..60.0).contains(&y))
        };
        let (pieces, frame) = sweep(&sq, 0.0, 10.0, 1.0, &allowed);
        let lanes = |p: &Piece| p.stretches.iter().map(|s| s.0).collect::<Vec<_>>();
        assert_eq!(pieces.len(), 4);
        assert_eq!(lanes(&pieces[0]), vec![0, 1, 2, 3]);
        assert_eq!(lanes(&pieces[1]), vec![4, 5]);
        assert_eq!(lanes(&pieces[2]), vec![4, 5]);
        assert_eq!(lanes(&pieces[3]), vec![6, 7, 8, 9]);
        // Left of the hole up to x 39, right from 60.
        assert_eq!(
            (pieces[1].stretches[0].1, pieces[1].stretches[0].2),
            (0.0, 39.0)
        );
        assert_eq!(
            (pieces[2].stretches[0].1, pieces[2].stretches[0].2),
            (60.0, 100.0)
        );
        assert_eq!(frame.to_xy(4, 25.0), (25.0, 45.0));
        // Two rotors: the first sweeps the bottom cell and the left one
        // (and part of the right), the second the rest; each part
        // connected.
        let runs = share(&pieces, 2);
        let total: f64 = runs.iter().flatten().flatten().map(|s| s.2 - s.1).sum();
        let first: f64 = runs[0].iter().flatten().map(|s| s.2 - s.1).sum();
        assert!((first - total / 2.0).abs() <= 100.0, "{first} of {total}");
        for part in runs.iter().flatten() {
            assert!(part.windows(2).all(|w| w[1].0 == w[0].0 + 1));
        }
        // A run's route: boustrophedon from the end nearest the start.
        let r = run_route(&runs[0], &frame, (0.0, 0.0));
        assert_eq!(r[0], (0.0, 5.0));
        assert_eq!(r[1], (100.0, 5.0));
        assert_eq!(r[2], (100.0, 15.0));
        assert_eq!(r[3], (0.0, 15.0));
    }

    #[test]
    fn a_clipped_leg_keeps_its_allowed_stretches() {
        let allowed = |x: f64, _: f64| !(40.0..60.0).contains(&x);
        let r = clip(&[(0.0, 0.0), (100.0, 0.0), (100.0, 50.0)], 1.0, &allowed);
        assert_eq!(
            r,
            vec![
                (0.0, 0.0),
                (39.0, 0.0),
                (60.0, 0.0),
                (100.0, 0.0),
                (100.0, 50.0)
            ]
        );
    }
}
