//! Planning: the expert systems and the solver decide a UAV's next plan
//! from what it knows (its maps, its peers' records and plans, the denied
//! areas it has perceived), or a baseline route's next waypoint. Everything
//! here reads the state; [`Simulation::decide`] alone writes the decision.

use std::time::Instant;

use crate::engine::objective::Room;

use super::*;

impl Simulation {
    /// Hands lost rotors' routes over, then every active UAV decides.
    pub(super) fn decide_all(&mut self, events: &mut Vec<Event>) {
        self.hand_over();
        for i in 0..self.uavs.len() {
            if !self.uavs[i].active || self.landed(i) {
                continue;
            }
            self.check_return(i, events);
            if self.decide(i) {
                let id = self.uavs[i].id;
                self.event(events, EventKind::NoFeasiblePlan { uav: id });
            }
        }
    }

    /// Expert systems and solver for UAV `i`; returns true when no sequence
    /// was feasible even at the smallest `j`.
    pub(super) fn decide(&mut self, i: usize) -> bool {
        let started = Instant::now();
        self.track[i] = if self.returning(i) {
            Some(self.return_goal(i))
        } else {
            self.route_goal(i)
        };
        self.refresh_field(i);
        let mut cov = std::mem::take(&mut self.cov);
        let d = self.plan_for(i, &mut cov);
        self.cov = cov;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        self.observer.tally.decision(ms);
        if let Some(gap) = d.gap {
            self.observer.tally.gap_sum += gap;
            self.observer.tally.gap_count += 1;
        }
        let step = self.step;
        let u = &mut self.uavs[i];
        u.decision_ms = ms;
        u.expert = d.expert;
        u.pose = d.pose;
        u.next = d.pose.step(d.actions[0]);
        u.plan_value = d.value;
        u.know.peers[i].plan = Some(Arc::new(Plan {
            step,
            pose: d.pose,
            actions: d.actions.clone(),
        }));
        u.plan = d.actions;
        d.infeasible
    }

    /// True when UAV `i` reads a potential: a searcher under `hedac` or
    /// `guided_mpc` (the relay and the loiterer keep their objectives).
    fn reads_potential(&self, i: usize) -> bool {
        self.potential.is_some() && self.searches(i)
    }

    /// True when UAV `i` searches with a footprint (not a relay, not a
    /// loiterer).
    fn searches(&self, i: usize) -> bool {
        let t = &self.types[self.uavs[i].kind];
        t.objective == Objective::Search && t.scored.is_some()
    }

    /// Solves UAV `i`'s potential again from its own map when it is
    /// `every` seconds old (or has none), of the undetected probability
    /// `(1 - zeta) p` (HEDAC's and the guided MPC's alike).
    fn refresh_field(&mut self, i: usize) {
        if !self.reads_potential(i) {
            return;
        }
        let p = self.potential.as_ref().expect("reads_potential");
        let every = ((p.params.every / self.config.dt).round() as u32).max(1);
        if let Some(s) = &self.fields[i]
            && self.step >= s.at
            && self.step - s.at < every
        {
            return;
        }
        // The map's block means, again only where it changed since the
        // last solve (the same values as from the whole map).
        let changed = self.uavs[i].belief.take_changed();
        let revenue = self.uavs[i].belief.revenue();
        let (source, warm) = match (changed, self.fields[i].take()) {
            (
                Some(bits),
                Some(Solved {
                    field, mut source, ..
                }),
            ) => {
                p.recoarsen(|k| revenue.p(k), &bits, &mut source);
                (source, Some(field))
            }
            (_, previous) => (p.coarsen(|k| revenue.p(k)), previous.map(|s| s.field)),
        };
        let field = p.solve_from(&source, warm.as_deref());
        self.fields[i] = Some(Solved {
            at: self.step,
            field: Arc::new(field),
            source,
        });
    }

    /// HEDAC's speed and horizon: the surveys' speed rule
    /// ([`baseline::cruise_jump`]) towards the potential's gradient, the
    /// largest `j` whose steps keep the footprint contiguous while the
    /// gradient lies ahead, slowing to line up with it, and to a turn
    /// within one track spacing when it is more than 30 degrees off; the
    /// horizon [`HEDAC_HORIZON`].
    fn hedac_output(&self, i: usize) -> ExpertOutput {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let sensor = t.sensor.unwrap_or(NO_FOOTPRINT);
        let r = self.grid.cell;
        let (lo, hi) = t.jumps;
        let cruise = ((sensor.length / r).floor() as i32).clamp(lo, hi);
        let turn =
            baseline::turning_jump(lo, hi, r, baseline::track_spacing(sensor.width, r)).min(cruise);
        let (x, y) = self.grid.centre(u.pose.cx, u.pose.cy);
        let off = self.fields[i].as_ref().map_or(0.0, |s| {
            let f = &s.field;
            let (gx, gy) = f.gradient(x, y);
            if gx == 0.0 && gy == 0.0 {
                0.0
            } else {
                let bearing = gy.atan2(gx).to_degrees();
                crate::engine::motion::normalize_heading(bearing - u.pose.heading)
            }
        });
        ExpertOutput {
            j: baseline::cruise_jump(f64::INFINITY, off, r, turn, cruise, false),
            m: HEDAC_HORIZON,
            kw: [1.0; 3],
        }
    }

    /// Gives the unflown waypoints of lost rotors to their neighbours.
    pub(super) fn hand_over(&mut self) {
        if self.routes.iter().all(Option::is_none) {
            return;
        }
        // A vehicle landed for good hands its route over as a lost one.
        let active: Vec<bool> = self
            .uavs
            .iter()
            .map(|u| {
                u.active
                    && !u
                        .battery
                        .as_ref()
                        .is_some_and(|b| b.landed() && !b.relaunches())
            })
            .collect();
        baseline::hand_over(&mut self.routes, &active);
    }

    /// A route follower notes a detection its map holds tentative.
    pub(super) fn note_contact(&mut self, i: usize, idx: usize) {
        if let Some(route) = self.routes[i].as_mut() {
            let b = &self.uavs[i].belief;
            if !b.is_confirmed(idx) && b.probability(&self.model, idx) >= self.model.delta_p {
                route.contact(idx as u32);
            }
        }
    }

    /// A route follower's next waypoint and `j` (`engine::baseline`):
    /// a tentative detection to look at again first, else its route.
    pub(super) fn route_goal(&mut self, i: usize) -> Option<Track> {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let sensor = t.sensor?;
        let now = self.time();
        let at = self.grid.centre(u.pose.cx, u.pose.cy);
        let r = self.grid.cell;
        let spacing = baseline::track_spacing(sensor.width, r);
        // Before the first step nothing is sensed yet: a waypoint counts
        // as reached only once flown to.
        let accept = if self.step == 0 {
            0.0
        } else {
            (spacing / 4.0).max(2.0 * r)
        };
        let margin = self.config.safety.denied_margin + r;
        let altitude = t.spec.altitude;
        let areas: Vec<_> = u
            .know
            .areas
            .iter()
            .flatten()
            .filter(|k| k.area.affects(altitude))
            .map(|k| k.area.geometry_at(now))
            .collect();
        let blocked = |p: (f64, f64)| areas.iter().any(|g| g.distance(p) <= margin);
        let heading = u.pose.heading;
        let (belief, model, grid) = (&u.belief, &self.model, &self.grid);
        let tentative = |c: u32| belief.is_tentative(model, c as usize);
        let centre = |c: u32| grid.centre_of_index(c as usize);
        let route = self.routes[i].as_mut()?;
        let (goal, from) = match route.investigate(at, &tentative, &centre) {
            // Aim so that the footprint's centre, `forward` ahead along
            // the heading, comes onto it.
            Some(c) => {
                let (s, co) = heading.to_radians().sin_cos();
                ((c.0 - sensor.forward * co, c.1 - sensor.forward * s), None)
            }
            None => (route.goal(at, heading, accept, &blocked)?, route.last),
        };
        let detour = areas
            .iter()
            .any(|g| g.distance(at) <= margin + 2.0 * spacing);
        let (lo, hi) = t.jumps;
        let cruise = ((sensor.length / r).floor() as i32).clamp(lo, hi);
        let turn = baseline::turning_jump(lo, hi, r, spacing).min(cruise);
        let bearing = (goal.1 - at.1).atan2(goal.0 - at.0).to_degrees();
        let off = crate::engine::motion::normalize_heading(bearing - heading);
        let d = baseline::dist(at, goal);
        let j = baseline::cruise_jump(d, off, r, turn, cruise, detour);
        Some((goal, from, j, baseline::horizon(d, j, r)))
    }

    pub(super) fn expert_output(&self, i: usize) -> ExpertOutput {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        if let Some((j, m)) = t.fixed {
            return ExpertOutput { j, m, kw: [1.0; 3] };
        }
        let table = t
            .expert
            .as_ref()
            .expect("a type has a table or fixed values");
        let p = self.grid.centre(u.pose.cx, u.pose.cy);
        // Prior peaks claimed by known targets (each the nearest within 2 v).
        let mut claimed = vec![false; self.priors.len()];
        for k in &u.know.targets {
            let (x, y) = self.grid.centre_of_index(k.cell as usize);
            let best = self
                .priors
                .iter()
                .enumerate()
                .filter(|(n, pr)| !claimed[*n] && (pr.x - x).hypot(pr.y - y) <= 2.0 * pr.v)
                .min_by(|a, b| {
                    let da = (a.1.x - x).hypot(a.1.y - y);
                    let db = (b.1.x - x).hypot(b.1.y - y);
                    da.total_cmp(&db)
                });
            if let Some((n, _)) = best {
                claimed[n] = true;
            }
        }
        // Eq. 27: distance to the nearest target estimate not yet confirmed.
        let b = self
            .priors
            .iter()
            .enumerate()
            .filter(|(n, _)| !claimed[*n])
            .map(|(_, pr)| (pr.x - p.0).hypot(pr.y - p.1))
            .fold(f64::INFINITY, f64::min);
        let e1 = b / table.b_star;
        let e2 = if self.priors.is_empty() {
            0.0
        } else {
            u.know.targets.len() as f64 / self.priors.len() as f64
        };
        let near_border = table.border.is_some_and(|r| {
            let (w, h) = (self.config.width, self.config.height);
            let rectangle = p.0 < r.x_share * w
                || p.0 > (1.0 - r.x_share) * w
                || p.1 < r.y_share * h
                || p.1 > (1.0 - r.y_share) * h;
            // On an outlined area its edges and holes are borders too:
            // within the rule's narrower band of a cell this vehicle may
            // not be in (its clearance, in cells).
            rectangle
                || t.clearance.as_ref().is_some_and(|c| {
                    let (cx, cy) = self.grid.cell_of(p.0, p.1);
                    let band = (r.x_share * w).min(r.y_share * h);
                    f64::from(c.at(&self.grid, cx, cy)) * self.grid.cell <= band
                })
        });
        table.evaluate(e1, e2, near_border)
    }

    /// True when no position [`Simulation::predict_peer`] would give for
    /// `c` over `m` steps can lie within `radius` of `me`: a cheap bound
    /// (each action of a plan moves to the square ring at the plan's `j`:
    /// at most `j` cells on each axis), with room to spare for rounding.
    fn surely_beyond(&self, i: usize, c: usize, m: usize, me: (f64, f64), radius: f64) -> bool {
        let log = &self.uavs[i].know.peers[c];
        let Some(last) = log.records().last() else {
            return true;
        };
        let (from, actions) = match &log.plan {
            Some(plan) if plan.step + 1 >= last.step => {
                let want = (self.step + m as u32).saturating_sub(plan.step) as usize;
                (plan.pose, want.min(plan.actions.len()))
            }
            _ => (last.pose, 0),
        };
        let (x, y) = self.grid.centre(from.cx, from.cy);
        let travel = (actions + 1) as f64 * from.j.max(1) as f64 * self.grid.cell * 1.5;
        (x - me.0).hypot(y - me.1) > radius + travel + self.grid.cell
    }

    /// Predicted positions of peer `c` as UAV `i` knows it, for steps
    /// `step + 1 ..= step + m`.
    pub(super) fn predict_peer(&self, i: usize, c: usize, m: usize) -> Option<Vec<(f64, f64)>> {
        let log = &self.uavs[i].know.peers[c];
        let last = log.records().last()?;
        let mut out = Vec::with_capacity(m);
        match &log.plan {
            // A plan is announced after the step's record (sense, talk,
            // decide), so the newest plan is one step older than the
            // newest record.
            Some(plan) if plan.step + 1 >= last.step => {
                let mut p = plan.pose;
                let mut done = 0u32;
                for q in 1..=m as u32 {
                    let want = (self.step + q).saturating_sub(plan.step);
                    while done < want && (done as usize) < plan.actions.len() {
                        p = p.step(plan.actions[done as usize]);
                        done += 1;
                    }
                    out.push(self.grid.centre(p.cx, p.cy));
                }
            }
            _ => out.resize(m, self.grid.centre(last.pose.cx, last.pose.cy)),
        }
        Some(out)
    }

    pub(super) fn plan_for(&self, i: usize, cov: &mut Coverage) -> Decision {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let expert = match self.track[i] {
            Some((_, _, j, m)) => ExpertOutput { j, m, kw: [1.0; 3] },
            None if self.config.planner == Planner::Hedac && self.reads_potential(i) => {
                self.hedac_output(i)
            }
            None => self.expert_output(i),
        };
        let (lo, hi) = t.jumps;
        let want = expert.j.clamp(lo, hi);
        // Speed recovers gradually: j rises by at most one per step.
        let j_top = want.min(u.j_flown + 1).max(lo);
        let m = expert.m;
        // Fig. 8: lower j until a feasible plan exists, with the terminal
        // constraint (room for a safe circle at the end); failing that, the
        // slowest j without it; failing that, the largest clearance.
        for terminal in [true, false] {
            // Without the terminal constraint, a vehicle that cannot hover
            // tries only its slowest j (faster, it would fly into the trap
            // the constraint is there to avoid).
            let top = if terminal || t.spec.speed_min == 0.0 {
                j_top
            } else {
                lo
            };
            for j in (lo..=top).rev() {
                let pose = u.pose.at_jump(j);
                let mut ctx = self.context(i, pose, m, expert);
                ctx.terminal = terminal;
                let problem = ctx.problem(t, &self.grid, pose, u);
                let warm = warm_starts(&u.plan, m);
                if let Some((sol, gap)) = self.solve(&problem, cov, &warm, i) {
                    return Decision {
                        pose,
                        actions: sol.actions,
                        value: sol.value,
                        expert: ExpertOutput { j, ..expert },
                        infeasible: false,
                        gap,
                    };
                }
            }
        }
        // Nothing feasible at any j: of the sequences at every j it may use
        // now, the safest ([`Safety`]: no violation if it can, then the
        // largest smallest clearance over the horizon; a moving denied
        // area can only be outrun, not waited out). A rotor searches every
        // sequence, since the way out of a corner is a turn and then
        // straight on; a fixed-wing, as in the paper, its steady turns and
        // straight flight.
        let every = t.spec.speed_min == 0.0;
        let mut best: Option<(Safety, Pose, Vec<i8>)> = None;
        // It looks further ahead than the planner (a short horizon cannot
        // see the way out of a closing corner) and tries the fastest j
        // first (of equally safe sequences, the faster gets away); the plan
        // it keeps is the planner's `m` actions.
        let look = m.max(FALLBACK_HORIZON);
        for j in (lo..=(u.pose.j + 1).clamp(lo, hi)).rev() {
            let pose = u.pose.at_jump(j);
            let ctx = self.context(i, pose, look, expert);
            let problem = ctx.problem(t, &self.grid, pose, u);
            let floor = best.as_ref().map(|b| b.0);
            if let Some((safety, actions)) = safest(&problem, look, every, floor) {
                best = Some((safety, pose, actions));
            }
        }
        let (_, pose, mut actions) = best.expect("the j range is never empty");
        actions.truncate(m);
        Decision {
            pose,
            actions,
            value: f64::NEG_INFINITY,
            expert: ExpertOutput {
                j: pose.j,
                ..expert
            },
            infeasible: true,
            gap: None,
        }
    }

    /// The decision-time study (paper Fig. 23): UAV `i`'s decision with the
    /// expert systems off at fixed `j` and `m` (weight corrections 1), with
    /// the `j`-reduction loop down to 1, solved by `solver`. `j` may exceed
    /// what the vehicle type flies: the study covers the paper's grid.
    pub fn study_decision(&self, i: usize, j: i32, m: usize, solver: &Solver) -> StudyDecision {
        let started = Instant::now();
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let expert = ExpertOutput { j, m, kw: [1.0; 3] };
        let mut cov = Coverage::default();
        for jj in (1..=j.clamp(1, MAX_JUMP)).rev() {
            let pose = u.pose.at_jump(jj);
            let ctx = self.context(i, pose, m, expert);
            let problem = ctx.problem(t, &self.grid, pose, u);
            let sol = match solver {
                Solver::Exact => exact::solve(&problem, &mut cov, &warm_starts(&u.plan, m)),
                Solver::Ga(p) => {
                    let mut rng = stream(
                        self.seed,
                        Purpose::Solver,
                        i as u64,
                        1_000_000 + self.step as u64,
                    );
                    ga::solve(&problem, &mut cov, p, &mut rng)
                }
            };
            if let Some(sol) = sol {
                return StudyDecision {
                    ms: started.elapsed().as_secs_f64() * 1e3,
                    value: Some(sol.value),
                    j: jj,
                    work: sol.work,
                };
            }
        }
        StudyDecision {
            ms: started.elapsed().as_secs_f64() * 1e3,
            value: None,
            j: 1,
            work: 0,
        }
    }

    pub(super) fn solve(
        &self,
        problem: &Problem,
        cov: &mut Coverage,
        warm: &[Vec<i8>],
        i: usize,
    ) -> Option<(Solution, Option<f64>)> {
        match &self.config.solver {
            Solver::Exact => exact::solve(problem, cov, warm).map(|s| (s, None)),
            Solver::Ga(params) => {
                let mut rng = stream(self.seed, Purpose::Solver, i as u64, self.step as u64);
                let sol = ga::solve(problem, cov, params, &mut rng)?;
                let gap = params.measure_gap.then(|| {
                    let best = exact::solve(problem, cov, warm).map_or(sol.value, |e| e.value);
                    if best.abs() > 1e-12 {
                        (best - sol.value) / best.abs()
                    } else {
                        0.0
                    }
                });
                Some((sol, gap))
            }
        }
    }

    pub(super) fn context(
        &self,
        i: usize,
        pose: Pose,
        m: usize,
        expert: ExpertOutput,
    ) -> DecisionContext {
        let t = &self.types[self.uavs[i].kind];
        let mut w = self.config.weights;
        // The guided MPC's searchers keep a share of the environment term
        // (at any weight of the guided term, 0 included).
        if self.config.planner == Planner::GuidedMpc && self.searches(i) {
            w[1] *= self.config.guidance.environment;
        }
        let weights = [
            w[0] * expert.kw[0],
            w[1] * expert.kw[1],
            w[2] * expert.kw[2],
        ];
        let r = self.grid.cell;
        let reach = (m as f64 * pose.j as f64 * r) * std::f64::consts::SQRT_2 + r;
        let (others, yields, relay) = self.peers(i, pose, m, reach);
        let current = match t.scored {
            Some(fp) => t
                .scored_table(pose.j, r)
                .cells_for(&fp, r, pose.n, pose.heading)
                .into_owned(),
            None => Vec::new(),
        };
        // Only the searchers that read a potential have one.
        let field = self.fields[i].as_ref().map(|s| s.field.clone());
        // What a straight step adds to the footprint, in cells: the
        // potential (a mean per cell) times it stands for a step's search.
        let step_cells = || {
            t.scored_table(pose.j, r).added[slot(pose.j, pose.n)][1]
                .iter()
                .map(|s| s.len as f64)
                .sum::<f64>()
        };
        let long_range = field.map(|field| match self.config.planner {
            Planner::Hedac => LongRange::Hedac {
                field,
                scale: step_cells(),
            },
            _ => LongRange::Guide {
                field,
                weight: self.config.guidance.weight * step_cells(),
            },
        });
        DecisionContext {
            long_range,
            goal: self.track[i].map(|(g, from, _, _)| (g, from)),
            dt: self.config.dt,
            terminal: true,
            current,
            m,
            weights,
            others,
            yields,
            threats: self.threats(i, pose, m, reach),
            relay,
            margin: self.config.safety.denied_margin,
            border: self.config.safety.border_cells,
            repulsion: Repulsion {
                k: self.config.collision.k,
                mu: self.config.collision.mu,
                d_max: self.config.collision.d_max,
            },
        }
    }

    /// The denied areas UAV `i` knows of that its horizon of `m` steps from
    /// `pose` could reach (`reach` metres), where they will be at each step.
    fn threats(&self, i: usize, pose: Pose, m: usize, reach: f64) -> Vec<Vec<Obstacle>> {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let r = self.grid.cell;
        let me = self.grid.centre(pose.cx, pose.cy);
        let margin = self.config.safety.denied_margin;
        let near_areas: Vec<&MovingArea> = u
            .know
            .areas
            .iter()
            .flatten()
            .filter(|k| k.area.affects(t.spec.altitude))
            .filter(|k| {
                let g = k.area.geometry_at(self.time());
                // The terminal circle reaches beyond the horizon, and the
                // area keeps moving while it is flown.
                let jo = t.orbit_jump(pose.j);
                let circle = 2.0 * crate::engine::motion::grid_turn_radius_cells(jo) * r + 2.0 * r;
                let speed = crate::engine::threat::hypot(k.area.velocity.0, k.area.velocity.1);
                let drift = speed * (m as f64 + 8.0 * jo as f64) * self.config.dt;
                g.distance(me) <= reach + circle + margin + drift
            })
            .map(|k| &k.area)
            .collect();
        (1..=m)
            .map(|q| {
                let at = (self.step + q as u32) as f64 * self.config.dt;
                near_areas
                    .iter()
                    .map(|a| {
                        Obstacle::moving(
                            a.geometry_at(at),
                            crate::engine::threat::hypot(a.velocity.0, a.velocity.1),
                        )
                    })
                    .collect()
            })
            .collect()
    }

    /// What UAV `i` predicts of its peers over `m` steps ([`Peers`]): by step, the
    /// positions of those in its altitude band with recent information
    /// near enough to repel, and (for a relay) every rotor's path with the
    /// age of what it knows of it and of what it last delivered to it.
    fn peers(&self, i: usize, pose: Pose, m: usize, reach: f64) -> Peers {
        let u = &self.uavs[i];
        let t = &self.types[u.kind];
        let me = self.grid.centre(pose.cx, pose.cy);
        let band = self.config.collision.altitude_band;
        let alt = t.spec.altitude;
        let stale = (STALE_PEER_S / self.config.dt) as u32;
        let mut others = vec![Vec::new(); m];
        let mut yields: Vec<Vec<(i32, i32)>> = vec![Vec::new(); m];
        let mut relay = Vec::new();
        let radius = self.config.collision.d_max + reach;
        for c in 0..self.uavs.len() {
            if c == i {
                continue;
            }
            let ct = &self.types[self.uavs[c].kind];
            let Some(latest) = u.know.peers[c].latest_step() else {
                continue;
            };
            // Only a relay values every rotor; a searcher skips the peers
            // that cannot repel it before predicting their paths.
            let relays = t.objective == Objective::Relay && ct.spec.role == Role::Rotor;
            // A landed peer is on the ground, below every band (its radio,
            // on, says so): it repels nothing that flies.
            let repels = (ct.spec.altitude - alt).abs() <= band
                && !self.landed(c)
                && self.step.saturating_sub(latest) <= stale
                && !self.surely_beyond(i, c, m, me, radius);
            if !relays && !repels {
                continue;
            }
            let Some(path) = self.predict_peer(i, c, m) else {
                continue;
            };
            if t.objective == Objective::Relay && ct.spec.role == Role::Rotor {
                let age = |s: u32| {
                    ((self.step.saturating_sub(s)) as f64 * self.config.dt).min(RELAY_AGE_CAP_S)
                };
                relay.push(RelayPeer {
                    path: path.clone(),
                    staleness: age(latest),
                    range: ct.spec.comm_range,
                });
                relay.push(RelayPeer {
                    path: path.clone(),
                    staleness: age(u.last_contact[c]),
                    range: t.spec.comm_range,
                });
            }
            let near = path
                .iter()
                .any(|p| (p.0 - me.0).hypot(p.1 - me.1) <= radius);
            // Right of way (`Problem::yields`): a lower-numbered peer last
            // seen in this vehicle's cell keeps its course and this one
            // keeps off it.
            let together = c < i
                && u.know.peers[c]
                    .records()
                    .last()
                    .is_some_and(|r| (r.pose.cx, r.pose.cy) == (pose.cx, pose.cy));
            if repels && near {
                for (q, p) in path.into_iter().enumerate() {
                    if together {
                        yields[q].push(self.grid.cell_of(p.0, p.1));
                    }
                    others[q].push(p);
                }
            }
        }
        (others, yields, relay)
    }
}

/// The fallback looks at least this many steps ahead (the MPC's longest
/// horizon in the paper's table).
const FALLBACK_HORIZON: usize = 8;

/// How safe a sequence is, compared lexicographically: first how deep
/// its worst violation goes (0 when none: leaving the area or entering a
/// denied area), then its smallest clearance from what planning keeps
/// clear (the border cells, the denied margin), then that clearance summed
/// over the horizon (among sequences equally close at their worst, the one
/// that gets away). Without the first key the border and the margin would
/// trade against the area's edge: a rotor pressed against the edge by a
/// denied area moving as fast as it flew would leave the area to keep the
/// margin.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct Safety {
    violation: f64,
    worst: f64,
    total: f64,
}

impl Safety {
    const START: Safety = Safety {
        violation: 0.0,
        worst: f64::INFINITY,
        total: 0.0,
    };

    fn then(self, room: Room) -> Safety {
        Safety {
            violation: self.violation.min(room.hard.min(0.0)),
            worst: self.worst.min(room.soft),
            total: self.total + room.soft,
        }
    }

    /// True when no continuation of a prefix at `self` can beat `best`:
    /// the first two keys only fall along a sequence.
    fn cut(self, best: Option<Safety>) -> bool {
        best.is_some_and(|b| (self.violation, self.worst) < (b.violation, b.worst))
    }

    fn beats(self, best: Option<Safety>) -> bool {
        best.is_none_or(|b| self > b)
    }
}

/// The action sequence of length `m` that is safest ([`Safety`]), if it
/// beats `floor`: every sequence by branch and bound (a branch is cut as
/// soon as it cannot beat the best), or with `every` false only the steady
/// ones (one action held).
fn safest(
    problem: &Problem,
    m: usize,
    every: bool,
    floor: Option<Safety>,
) -> Option<(Safety, Vec<i8>)> {
    type Best = (Option<Safety>, Option<Vec<i8>>);
    fn go(
        p: &Problem,
        m: usize,
        q: usize,
        node: Node,
        so_far: Safety,
        acts: &mut Vec<i8>,
        best: &mut Best,
    ) {
        if q > m {
            if so_far.beats(best.0) {
                *best = (Some(so_far), Some(acts.clone()));
            }
            return;
        }
        for a in [0i8, -1, 1] {
            let next = p.child(node, a);
            let s = so_far.then(p.clearance(q, node, next));
            if !s.cut(best.0) {
                acts.push(a);
                go(p, m, q + 1, next, s, acts, best);
                acts.pop();
            }
        }
    }
    let mut best: Best = (floor, None);
    if every {
        go(
            problem,
            m,
            1,
            problem.root(),
            Safety::START,
            &mut Vec::with_capacity(m),
            &mut best,
        );
    } else {
        for a in [0i8, -1, 1] {
            let (mut node, mut s) = (problem.root(), Safety::START);
            for q in 1..=m {
                let next = problem.child(node, a);
                s = s.then(problem.clearance(q, node, next));
                node = next;
            }
            if s.beats(best.0) {
                best = (Some(s), Some(vec![a; m]));
            }
        }
    }
    match best {
        (Some(s), Some(a)) => Some((s, a)),
        _ => None,
    }
}

/// Incumbents for the exact search: the previous plan shifted by a step,
/// and straight flight.
pub(super) fn warm_starts(plan: &[i8], m: usize) -> Vec<Vec<i8>> {
    let mut shifted: Vec<i8> = plan.iter().skip(1).copied().take(m).collect();
    shifted.resize(m, 0);
    vec![shifted, vec![0; m]]
}

/// One decision of the timing study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StudyDecision {
    pub ms: f64,
    /// Value of the chosen sequence; `None` when nothing was feasible.
    pub value: Option<f64>,
    /// The `j` the reduction loop ended at.
    pub j: i32,
    pub work: u64,
}

pub(super) struct Decision {
    pub(super) pose: Pose,
    pub(super) actions: Vec<i8>,
    pub(super) value: f64,
    pub(super) expert: ExpertOutput,
    pub(super) infeasible: bool,
    pub(super) gap: Option<f64>,
}

/// The potential a decision reads (`engine::potential`).
pub(super) enum LongRange {
    /// HEDAC: every predicted state earns `scale` times the potential.
    Hedac { field: Arc<Field>, scale: f64 },
    /// Guided MPC: every predicted state earns `weight` times it on top
    /// of eq. 13.
    Guide { field: Arc<Field>, weight: f64 },
}

/// What a UAV predicts of its peers: by step, the positions that repel
/// it, the cells it must leave to lower-numbered peers in its own cell
/// (`Problem::yields`), and a relay's rotors.
type Peers = (Vec<Vec<(f64, f64)>>, Vec<Vec<(i32, i32)>>, Vec<RelayPeer>);

/// The parts of a decision problem that come from the UAV's knowledge.
pub struct DecisionContext {
    pub(super) long_range: Option<LongRange>,
    /// A baseline route's waypoint and leg start: the reward is closeness
    /// to them.
    pub(super) goal: Option<(Point, Option<Point>)>,
    pub m: usize,
    pub weights: [f64; 3],
    pub others: Vec<Vec<(f64, f64)>>,
    /// Cells of lower-numbered peers by step (`Problem::yields`).
    pub yields: Vec<Vec<(i32, i32)>>,
    pub threats: Vec<Vec<Obstacle>>,
    pub(super) relay: Vec<RelayPeer>,
    /// The scored footprint at the current pose (already sensed).
    pub(super) current: Vec<(i32, i32)>,
    pub margin: f64,
    pub border: i32,
    /// Whether the terminal constraint applies.
    pub terminal: bool,
    /// Decision interval, s.
    pub(super) dt: f64,
    pub repulsion: Repulsion,
}

impl DecisionContext {
    pub(super) fn problem<'a>(
        &'a self,
        t: &'a VehicleRuntime,
        grid: &'a Grid,
        pose: Pose,
        u: &'a Uav,
    ) -> Problem<'a> {
        let hedac = match &self.long_range {
            Some(LongRange::Hedac { field, scale }) => Some((&**field, *scale)),
            _ => None,
        };
        let reward = match (self.goal, hedac, t.objective, t.scored) {
            (Some((goal, from)), _, _, _) => Reward::Track { goal, from },
            (None, Some((field, scale)), _, _) => Reward::Potential { field, scale },
            (None, None, Objective::Relay, _) => Reward::Relay {
                rotors: &self.relay,
            },
            (None, None, _, Some(_)) => Reward::Search {
                revenue: u.belief.revenue(),
                table: t.scored_table(pose.j, grid.cell),
                current: &self.current,
            },
            (None, None, _, None) => Reward::Nothing,
        };
        Problem {
            grid,
            start: pose,
            m: self.m,
            weights: self.weights,
            reward,
            offsets: &t.sensor_table(pose.j, grid.cell).offsets,
            directions: &t.sensor_table(pose.j, grid.cell).directions,
            repulsion: self.repulsion,
            others: &self.others,
            yields: &self.yields,
            threats: &self.threats,
            margin: self.margin,
            border: self.border,
            area: t.clearance.as_deref(),
            // A goal (the way home) is the whole reward: the potential of
            // what is left to find would pull a returning rotor off it.
            guide: match (&self.long_range, self.goal) {
                (Some(LongRange::Guide { field, weight }), None) => Some(Guide {
                    field,
                    weight: *weight,
                }),
                _ => None,
            },
            orbit: self.terminal.then(|| {
                let jo = t.orbit_jump(pose.j);
                Orbit {
                    start: t
                        .sensor_table(pose.j, grid.cell)
                        .headings
                        .iter()
                        .map(|&h| slot(jo, crate::engine::motion::ring_from_heading(jo, h)))
                        .collect(),
                    paths: t.orbit(jo, grid.cell),
                    seconds: 8.0 * jo as f64 * self.dt,
                }
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room(hard: f64, soft: f64) -> Room {
        Room { hard, soft }
    }

    #[test]
    fn safety_adds_up_a_sequence_by_hand() {
        let s = Safety::START.then(room(3.0, -17.0));
        assert_eq!(
            s,
            Safety {
                violation: 0.0,
                worst: -17.0,
                total: -17.0
            }
        );
        let s = s.then(room(-1.5, -21.5)).then(room(6.0, -14.0));
        assert_eq!(
            s,
            Safety {
                violation: -1.5,
                worst: -21.5,
                total: -52.5
            }
        );
    }

    #[test]
    fn no_violation_outranks_any_margin_and_the_faster_escape_breaks_ties() {
        // Pressed against the edge (border cells): staying in beats
        // leaving the area to keep the denied margin.
        let stay = Safety::START.then(room(2.0, -8.0)).then(room(0.6, -19.4));
        let leave = Safety::START
            .then(room(-2.0, -12.0))
            .then(room(-2.0, -12.0));
        assert!(stay > leave && stay.beats(Some(leave)) && !leave.beats(Some(stay)));
        // Both in: the larger smallest clearance wins.
        let near = Safety::START.then(room(5.0, -4.0));
        let nearer = Safety::START.then(room(5.0, -8.0));
        assert!(near.beats(Some(nearer)));
        // Equally close at their worst: the one that gets away.
        let away = Safety::START.then(room(5.0, -8.0)).then(room(9.0, 2.0));
        let held = Safety::START.then(room(5.0, -8.0)).then(room(5.0, -8.0));
        assert!(away.beats(Some(held)));
        // A tie does not beat the incumbent (the faster j, tried first,
        // keeps it).
        assert!(!held.beats(Some(held)));
        assert!(Safety::START.beats(None));
    }

    #[test]
    fn a_prefix_is_cut_only_when_it_cannot_catch_up() {
        let best = Some(Safety::START.then(room(2.0, -8.0)));
        // Already worse on the first two keys: only falls further.
        assert!(Safety::START.then(room(-1.0, 5.0)).cut(best));
        assert!(Safety::START.then(room(2.0, -9.0)).cut(best));
        // Equal so far: its total may still win.
        assert!(!Safety::START.then(room(3.0, -8.0)).cut(best));
        assert!(!Safety::START.cut(best) && !Safety::START.cut(None));
    }
}
