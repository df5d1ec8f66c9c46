//! The swing-constrained move planner of `planned-tracking`: at every set-point, also
//! mid-move, a smooth reference for the payload as short as the swing, speed and force
//! limits allow.
//!
//! # Why a payload path, and why it is near the time-optimal limit
//!
//! The payload hangs from the trolley at `p = x + l sin theta` and obeys
//! `p'' = -g tan theta` (to first order in the payload's vertical motion): a bound on the
//! swing angle is a bound `A = g tan theta_max` on the payload's acceleration, and a
//! rest-to-rest move of `D` takes at least `2 sqrt(D / A)`, the bang-bang profile. That
//! profile needs an instant change of the swing angle, which no force can make.
//!
//! The planner therefore plans a *raw* bang-coast-bang profile for a double integrator —
//! acceleration `+A` for `tau`, `0` for a coast of at least `t_r`, `-A` for `tau` — and
//! passes it through a smoothing filter: a convolution with a kernel of duration `t_r`,
//! `k(s) = 30 sigma² (1 - sigma)² / t_r`, `sigma = s / t_r` (the derivative of the
//! quintic smooth step `S = 10 sigma³ - 15 sigma⁴ + 6 sigma⁵`). Each step of the raw
//! acceleration becomes a ramp `S` of duration `t_r`:
//!
//! - the kernel is positive with unit area, so `|p''| <= A` (the swing bound) and the
//!   payload speed bound hold for the filtered path whenever they hold for the raw one;
//! - `S` has continuous first and second derivatives, so the swing angle, its rate and
//!   its acceleration — and with them the force — are continuous, and the snap
//!   `p''''` is at most `A S''_max / t_r²` with `S''_max = 10/sqrt(3)`;
//! - the filtered path ends at rest at the raw path's end, `t_r` later.
//!
//! A move of `D` from rest takes `sqrt(t_r² + 4 D / A) + t_r`, that is the bang-bang
//! bound plus about `t_r` (plus `t_r² / (2 T_bb)`, the cost of the coast that keeps one
//! ramp at a time). Short moves, whose acceleration phase would be shorter than `t_r`,
//! use a lower level so that every ramp lasts `t_r`.
//!
//! # Re-planning without a jump
//!
//! The filter output at time `t` depends on the raw profile over `[t - t_r, t]`. A new
//! set-point at `t0` replaces only the raw profile *after* `t0`, so the filtered path and
//! all its derivatives up to the snap are continuous through the re-plan: no jump in the
//! reference and none in the force. The new raw profile is the shortest of a small
//! family (accelerate to a peak speed, coast, brake; or coast and brake; or brake through
//! zero and come back), computed in closed form from the raw state at `t0`, honouring
//! the speed limit. After a disturbance that took the payload away from its reference
//! (a kick), [`SwingPlanner::restart_from`] starts a new filter history that reproduces
//! the estimated payload state (position, velocity, acceleration and jerk) exactly.
//!
//! Everything is closed form or a bounded loop (at most [`STEPS`] steps, a 60-step
//! bisection for short moves); nothing allocates.

/// Capacity of the step list: the raw steps still inside the filter window plus the
/// planned ones. A plan adds at most four; the steps of at most two plans lie in any
/// window of `t_r` (a plan's first step comes at least `t_r` after the last one).
pub const STEPS: usize = 16;

/// `max |S''|` of the quintic smooth step, `10 / sqrt(3)`.
pub const RAMP_SNAP_FACTOR: f64 = 5.773_502_691_896_258;

/// Limits of a planned path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLimits {
    /// The largest payload acceleration, `g tan theta_max`, m/s².
    pub max_accel_m_per_s2: f64,
    /// The largest payload speed, m/s.
    pub max_speed_m_per_s: f64,
    /// Duration of every ramp of the acceleration, s (the filter kernel's length).
    pub ramp_s: f64,
}

impl PathLimits {
    /// The time a move of `distance_m` from rest to rest takes with these limits:
    /// `sqrt(t_r² + 4 D / A) + t_r` when the speed limit is not reached (exact for the
    /// planner's profile; see the module docs).
    pub fn move_duration_s(&self, distance_m: f64) -> f64 {
        match solve_raw(distance_m, 0.0, self) {
            Some(seg) => seg.t1 + seg.t2 + seg.t3 + self.ramp_s,
            None => 0.0,
        }
    }
}

/// The payload path at one instant: position and its first five derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// Position, m.
    pub p: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Acceleration, m/s².
    pub a: f64,
    /// Jerk, m/s³.
    pub j: f64,
    /// Snap, m/s⁴.
    pub s: f64,
    /// Crackle, m/s⁵.
    pub c: f64,
}

/// A quadratic in time: what the folded (long past) steps contribute.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Poly {
    t: f64,
    p: f64,
    v: f64,
    a: f64,
}

impl Poly {
    fn at(&self, t: f64) -> (f64, f64, f64) {
        let h = t - self.t;
        (
            self.p + self.v * h + 0.5 * self.a * h * h,
            self.v + self.a * h,
            self.a,
        )
    }

    fn rebase(&mut self, t: f64) {
        let (p, v, a) = self.at(t);
        *self = Poly { t, p, v, a };
    }
}

/// One step of the raw acceleration: `da` from time `t` on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Step {
    t: f64,
    da: f64,
}

/// The ramp `S` of a unit step and what the filter needs of it, at `sigma` ramp times
/// after the step: `[I2, I1, S, S', S'', S''']` with `I1 = int S`, `I2 = int I1` (all
/// zero before the step; `S = 1` after the ramp).
fn ramp(sigma: f64) -> [f64; 6] {
    if sigma <= 0.0 {
        return [0.0; 6];
    }
    if sigma >= 1.0 {
        return [
            1.0 / 7.0 + sigma * (sigma - 1.0) / 2.0,
            sigma - 0.5,
            1.0,
            0.0,
            0.0,
            0.0,
        ];
    }
    let s = sigma;
    let s2 = s * s;
    let s3 = s2 * s;
    let s4 = s3 * s;
    let s5 = s4 * s;
    [
        s5 * (0.5 - 0.5 * s + s2 / 7.0),
        s4 * (2.5 - 3.0 * s + s2),
        s3 * (10.0 - 15.0 * s + 6.0 * s2),
        s2 * (30.0 - 60.0 * s + 30.0 * s2),
        s * (60.0 - 180.0 * s + 120.0 * s2),
        60.0 - 360.0 * s + 360.0 * s2,
    ]
}

/// The raw profile from the raw state: level `sign * accel` for `t1`, `0` for `t2`,
/// `-sign * accel` for `t3`, then rest.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segments {
    sign: f64,
    accel: f64,
    t1: f64,
    t2: f64,
    t3: f64,
}

/// The shortest raw profile from `(distance to go, velocity)` to rest, or `None` when
/// already at rest at the target. See the module docs for the family searched.
fn solve_raw(dist: f64, v: f64, lim: &PathLimits) -> Option<Segments> {
    let (amax, vmax, tr) = (lim.max_accel_m_per_s2, lim.max_speed_m_per_s, lim.ramp_s);
    if dist.abs() < 1e-12 && v.abs() < 1e-12 {
        return None;
    }
    // Accelerate at `acc` in direction `s` to the peak speed `w`, coast `t_r` (longer at
    // the speed limit), brake at `acc`: (2 w² - v²) / (2 acc) + w t_r = s dist.
    let accelerate = |s: f64, acc: f64| -> Option<Segments> {
        let c = v * v + 2.0 * acc * s * dist;
        if c <= 0.0 {
            return None;
        }
        let mut w = (-2.0 * acc * tr + (4.0 * acc * acc * tr * tr + 8.0 * c).sqrt()) / 4.0;
        let mut t2 = tr;
        if w > vmax && s * v <= vmax {
            w = vmax;
            t2 = (s * dist - (2.0 * w * w - v * v) / (2.0 * acc)) / w;
        }
        let t1 = (w - s * v) / acc;
        (w > 0.0 && t1 >= -1e-12 && t2 >= -1e-12).then_some(Segments {
            sign: s,
            accel: acc,
            t1: t1.max(0.0),
            t2: t2.max(0.0),
            t3: w / acc,
        })
    };
    let mut best: Option<Segments> = None;
    let mut consider = |c: Segments| {
        let total = c.t1 + c.t2 + c.t3;
        if best.is_none_or(|b| total < b.t1 + b.t2 + b.t3) {
            best = Some(c);
        }
    };
    for s in [1.0, -1.0] {
        let Some(full) = accelerate(s, amax) else {
            continue;
        };
        if full.t3 >= tr {
            consider(full);
            continue;
        }
        // A short move: lower the level until the braking ramp lasts a whole t_r, so no
        // two ramps overlap (their snaps would add).
        let (mut lo, mut hi) = (0.0, amax);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            match accelerate(s, mid) {
                Some(r) if r.t3 >= tr => lo = mid,
                _ => hi = mid,
            }
        }
        consider(accelerate(s, lo).filter(|_| lo > 0.0).unwrap_or(full));
    }
    // Already moving toward the target: coast, then brake.
    if v != 0.0 {
        let s = v.signum();
        let t2 = (s * dist - v * v / (2.0 * amax)) / v.abs();
        if t2 >= 0.0 {
            consider(Segments {
                sign: s,
                accel: amax,
                t1: 0.0,
                t2,
                t3: v.abs() / amax,
            });
        }
    }
    best
}

/// The planner: the raw profile, its filter history and the current target.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingPlanner {
    limits: PathLimits,
    /// The raw profile's folded part (steps older than one ramp).
    raw: Poly,
    /// The filtered path's folded part.
    filtered: Poly,
    steps: [Step; STEPS],
    len: usize,
    target_m: f64,
    /// When the filtered path comes to rest at the target.
    end_s: f64,
}

impl SwingPlanner {
    /// A planner at rest at `position_m` at time `t_s`. `limits` must be positive and
    /// finite (the configuration checks them).
    pub fn new(limits: PathLimits, t_s: f64, position_m: f64) -> Self {
        let rest = Poly {
            t: t_s,
            p: position_m,
            v: 0.0,
            a: 0.0,
        };
        SwingPlanner {
            limits,
            raw: rest,
            filtered: rest,
            steps: [Step::default(); STEPS],
            len: 0,
            target_m: position_m,
            end_s: t_s,
        }
    }

    /// The limits.
    pub fn limits(&self) -> PathLimits {
        self.limits
    }

    /// The target of the current plan.
    pub fn target_m(&self) -> f64 {
        self.target_m
    }

    /// When the path comes to rest at the target (in the past once it has).
    pub fn end_s(&self) -> f64 {
        self.end_s
    }

    fn push(&mut self, t: f64, da: f64) {
        if da != 0.0 && self.len < STEPS {
            self.steps[self.len] = Step { t, da };
            self.len += 1;
        }
    }

    /// Fold the steps whose ramp is over into the polynomials. Call once per tick
    /// before [`SwingPlanner::at`]; it keeps the step list short and the evaluation
    /// exact over long runs (the polynomials are re-based to `t_s`).
    pub fn fold(&mut self, t_s: f64) {
        let tr = self.limits.ramp_s;
        let mut i = 0;
        while i < self.len {
            let st = self.steps[i];
            if t_s >= st.t + tr {
                self.raw.rebase(t_s);
                self.filtered.rebase(t_s);
                let h = t_s - st.t;
                self.raw.p += st.da * h * h / 2.0;
                self.raw.v += st.da * h;
                self.raw.a += st.da;
                let k = ramp(h / tr);
                self.filtered.p += st.da * tr * tr * k[0];
                self.filtered.v += st.da * tr * k[1];
                self.filtered.a += st.da * k[2];
                self.len -= 1;
                self.steps[i] = self.steps[self.len];
            } else {
                i += 1;
            }
        }
        if self.len == 0 {
            self.raw.rebase(t_s);
            self.filtered.rebase(t_s);
        }
    }

    /// The raw state at `t_s`: position, velocity, level and the time of the last step.
    fn raw_at(&self, t_s: f64) -> (f64, f64, f64, f64) {
        let (mut p, mut v, mut a) = self.raw.at(t_s);
        let mut last = f64::NEG_INFINITY;
        for st in &self.steps[..self.len] {
            if st.t <= t_s {
                let h = t_s - st.t;
                p += st.da * h * h / 2.0;
                v += st.da * h;
                a += st.da;
                last = last.max(st.t);
            }
        }
        (p, v, a, last)
    }

    /// The path at `t_s`.
    pub fn at(&self, t_s: f64) -> PathPoint {
        let (p, v, a) = self.filtered.at(t_s);
        let mut r = PathPoint {
            p,
            v,
            a,
            ..PathPoint::default()
        };
        let tr = self.limits.ramp_s;
        for st in &self.steps[..self.len] {
            let k = ramp((t_s - st.t) / tr);
            r.p += st.da * tr * tr * k[0];
            r.v += st.da * tr * k[1];
            r.a += st.da * k[2];
            r.j += st.da * k[3] / tr;
            r.s += st.da * k[4] / (tr * tr);
            r.c += st.da * k[5] / (tr * tr * tr);
        }
        r
    }

    /// Plan from `t_s` to rest at `target_m` with the planner's limits, replacing what
    /// was planned after `t_s`. The path stays continuous up to its snap.
    pub fn plan(&mut self, t_s: f64, target_m: f64) {
        self.plan_with(t_s, target_m, self.limits.max_accel_m_per_s2);
    }

    /// [`SwingPlanner::plan`] with another payload-acceleration bound for this plan
    /// only (a recovery after a disturbance may use a larger swing).
    pub fn plan_with(&mut self, t_s: f64, target_m: f64, max_accel_m_per_s2: f64) {
        self.target_m = target_m;
        let mut k = 0;
        while k < self.len {
            if self.steps[k].t > t_s {
                self.len -= 1;
                self.steps[k] = self.steps[self.len];
            } else {
                k += 1;
            }
        }
        let tr = self.limits.ramp_s;
        let (p0, v0, level0, last) = self.raw_at(t_s);
        // The current level holds until one ramp after the last step.
        let te = t_s.max(last + tr);
        let h = te - t_s;
        let p = p0 + v0 * h + 0.5 * level0 * h * h;
        let v = v0 + level0 * h;
        let limits = PathLimits {
            max_accel_m_per_s2,
            ..self.limits
        };
        let Some(seg) = solve_raw(target_m - p, v, &limits) else {
            self.push(te, -level0);
            self.end_s = te + tr;
            return;
        };
        let mut level = level0;
        let mut t = te;
        let mut step_to = |planner: &mut SwingPlanner, t: f64, new: f64| {
            planner.push(t, new - level);
            level = new;
        };
        if seg.t1 > 0.0 {
            step_to(self, t, seg.sign * seg.accel);
            t += seg.t1;
        }
        step_to(self, t, 0.0);
        t += seg.t2;
        step_to(self, t, -seg.sign * seg.accel);
        t += seg.t3;
        step_to(self, t, 0.0);
        self.end_s = t + tr;
    }

    /// Start a new path at `t_s` whose position, velocity, acceleration and jerk are
    /// the given ones (a payload that was knocked off its path), holding that state's
    /// trend until the next [`SwingPlanner::plan`]. The filter history that produces
    /// it is synthesised: a completed step to `a - x/2` and a step of
    /// `x = j t_r / S'(1/2)` half a ramp ago.
    pub fn restart_from(&mut self, t_s: f64, p: f64, v: f64, a: f64, j: f64) {
        let tr = self.limits.ramp_s;
        let half = 0.5 * tr;
        let x1 = j * tr / 1.875; // S'(1/2) = 30/16
        let x2 = a - 0.5 * x1; // S(1/2) = 1/2
        let k = ramp(0.5);
        let pb = p - x1 * tr * tr * k[0];
        let vb = v - x1 * tr * k[1];
        self.filtered = Poly {
            t: t_s,
            p: pb,
            v: vb,
            a: x2,
        };
        // The raw polynomial that this filtered one comes from: delayed by half a ramp,
        // offset by the kernel's variance t_r²/28 times a/2.
        let (p_half, v_half, _) = self.filtered.at(t_s + half);
        self.raw = Poly {
            t: t_s,
            p: p_half - x2 * tr * tr / 56.0,
            v: v_half,
            a: x2,
        };
        self.len = 0;
        self.push(t_s - half, x1);
        self.end_s = t_s + tr;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: PathLimits = PathLimits {
        max_accel_m_per_s2: 0.2822,
        max_speed_m_per_s: 1.0,
        ramp_s: 0.15,
    };

    /// A small deterministic generator (xorshift), so the test needs no crate.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 % 1_000_000) as f64 / 1_000_000.0
        }
    }

    fn continuity(a: &PathPoint, b: &PathPoint) -> f64 {
        (a.p - b.p).abs()
            + (a.v - b.v).abs()
            + (a.a - b.a).abs()
            + (a.j - b.j).abs()
            + (a.s - b.s).abs()
    }

    #[test]
    fn ramp_integrals_and_derivatives_are_consistent() {
        let h = 1e-6;
        for i in 1..100 {
            let s = i as f64 / 100.0;
            let (lo, mid, hi) = (ramp(s - h), ramp(s), ramp(s + h));
            for k in 0..5 {
                let d = (hi[k] - lo[k]) / (2.0 * h);
                assert!(
                    (d - mid[k + 1]).abs() < 1e-6,
                    "component {k} at {s}: {d} vs {}",
                    mid[k + 1]
                );
            }
        }
        // Continuous at both ends.
        assert_eq!(ramp(0.0), [0.0; 6]);
        let end = ramp(1.0 - 1e-12);
        assert!((end[0] - 1.0 / 7.0).abs() < 1e-9 && (end[1] - 0.5).abs() < 1e-9);
        assert!((end[2] - 1.0).abs() < 1e-9 && end[3].abs() < 1e-9 && end[4].abs() < 1e-9);
    }

    #[test]
    fn a_move_from_rest_is_the_bound_plus_one_ramp_and_respects_every_limit() {
        for d in [0.4, -0.3, 0.05, 0.01, 0.0005] {
            let mut pl = SwingPlanner::new(LIMITS, 0.0, 0.1);
            pl.plan(0.0, 0.1 + d);
            let duration = pl.end_s();
            assert!((duration - LIMITS.move_duration_s(d)).abs() < 1e-12);
            if d.abs() > 2.0 * LIMITS.max_accel_m_per_s2 * 0.15 * 0.15 {
                let bb = 2.0 * (d.abs() / LIMITS.max_accel_m_per_s2).sqrt();
                let expected =
                    (0.15f64 * 0.15 + 4.0 * d.abs() / LIMITS.max_accel_m_per_s2).sqrt() + 0.15;
                assert!(
                    (duration - expected).abs() < 1e-9,
                    "{d}: {duration} vs {expected}"
                );
                assert!(duration > bb && duration < bb + 0.15 + 0.15 * 0.15 / bb + 1e-9);
            }
            let snap = LIMITS.max_accel_m_per_s2 * RAMP_SNAP_FACTOR / (0.15 * 0.15);
            let mut t = 0.0;
            while t < duration + 0.5 {
                pl.fold(t);
                let r = pl.at(t);
                assert!(
                    r.a.abs() <= LIMITS.max_accel_m_per_s2 + 1e-12,
                    "{d} at {t}: {r:?}"
                );
                assert!(r.s.abs() <= snap * (1.0 + 1e-9), "{d} at {t}: snap {}", r.s);
                assert!(r.v * d.signum() >= -1e-12, "{d} at {t}: backwards {r:?}");
                t += 0.001;
            }
            let end = pl.at(duration + 0.5);
            assert!((end.p - 0.1 - d).abs() < 1e-12 && end.v.abs() < 1e-12 && end.a.abs() < 1e-12);
        }
    }

    #[test]
    fn the_path_derivatives_are_those_of_its_position() {
        let mut pl = SwingPlanner::new(LIMITS, 0.0, 0.0);
        pl.plan(0.0, 0.4);
        pl.plan(0.9, 0.1); // a re-plan mid-move
        let h = 1e-5;
        let mut t = 0.0137;
        while t < pl.end_s() {
            let (lo, mid, hi) = (pl.at(t - h), pl.at(t), pl.at(t + h));
            let d = |f: fn(&PathPoint) -> f64| (f(&hi) - f(&lo)) / (2.0 * h);
            assert!((d(|r| r.p) - mid.v).abs() < 1e-8, "v at {t}");
            assert!((d(|r| r.v) - mid.a).abs() < 1e-7, "a at {t}");
            assert!((d(|r| r.a) - mid.j).abs() < 1e-6, "j at {t}");
            assert!((d(|r| r.j) - mid.s).abs() < 1e-4, "s at {t}");
            assert!((d(|r| r.s) - mid.c).abs() < 2e-2, "c at {t}");
            t += 0.0173;
        }
    }

    #[test]
    fn the_speed_limit_holds() {
        let limits = PathLimits {
            max_speed_m_per_s: 0.2,
            ..LIMITS
        };
        let mut pl = SwingPlanner::new(limits, 0.0, 0.0);
        pl.plan(0.0, 0.6);
        let mut t = 0.0;
        let mut peak: f64 = 0.0;
        while t < pl.end_s() + 0.1 {
            pl.fold(t);
            peak = peak.max(pl.at(t).v.abs());
            t += 0.001;
        }
        assert!(peak <= 0.2 + 1e-12 && peak > 0.199, "peak speed {peak}");
        assert!((pl.at(pl.end_s()).p - 0.6).abs() < 1e-12);
    }

    #[test]
    fn any_replan_from_any_state_is_continuous_and_ends_at_rest_at_its_target() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..5000 {
            let limits = PathLimits {
                max_accel_m_per_s2: 0.05 + rng.next(),
                max_speed_m_per_s: 0.1 + rng.next(),
                ramp_s: 0.02 + 0.3 * rng.next(),
            };
            let mut pl = SwingPlanner::new(limits, 0.0, 0.0);
            pl.plan(0.0, rng.next() - 0.5);
            let mut t = 0.0;
            // A storm of re-plans, some after a restart from an arbitrary state.
            for _ in 0..4 {
                t += rng.next() * 1.5;
                pl.fold(t);
                if rng.next() < 0.3 {
                    let (p, v) = (rng.next() - 0.5, rng.next() - 0.5);
                    let a = (rng.next() - 0.5) * limits.max_accel_m_per_s2;
                    let j = (rng.next() - 0.5) * 3.0;
                    pl.restart_from(t, p, v, a, j);
                    let r = pl.at(t);
                    let err = continuity(
                        &r,
                        &PathPoint {
                            p,
                            v,
                            a,
                            j,
                            s: r.s,
                            c: r.c,
                        },
                    );
                    assert!(
                        err < 1e-9,
                        "case {case}: restart gives {r:?}, wanted {p} {v} {a} {j}"
                    );
                }
                let before = pl.at(t);
                pl.plan(t, rng.next() - 0.5);
                let after = pl.at(t);
                assert!(
                    continuity(&before, &after) < 1e-9,
                    "case {case}: jump at the re-plan {before:?} -> {after:?}"
                );
                assert!(pl.len <= STEPS - 4, "case {case}: {} steps", pl.len);
            }
            let end = pl.end_s() + 1.0;
            pl.fold(end);
            let r = pl.at(end);
            let err = (r.p - pl.target_m()).abs() + r.v.abs() + r.a.abs() + r.j.abs();
            assert!(
                err < 1e-7,
                "case {case}: at rest? {r:?} target {}",
                pl.target_m()
            );
        }
    }
}
