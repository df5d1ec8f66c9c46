//! A smooth rest-to-rest path for the payload, for the `adaptive-plus` controller.
//!
//! In the paper's coordinates `eta1 = x - x_d + mu(theta)` is, to first order, the
//! payload's horizontal position error (`mu(theta) ≈ l sin theta`), and
//! `x3 = -g tan theta` is the payload's horizontal acceleration: the payload obeys
//! `p'' = -g tan theta`. A bound on the swing angle is therefore a bound on the payload
//! acceleration, and the fastest rest-to-rest move of a distance `D` with
//! `|theta| <= theta_max` takes `2 sqrt(D / (g tan theta_max))` (bang-bang).
//!
//! [`PayloadPath`] is that move made smooth enough to be tracked: the payload
//! acceleration rises to `A` along a raised cosine of duration `T_j`, holds, falls back
//! to zero the same way, and the deceleration mirrors it. The jerk is continuous and the
//! snap bounded, so the chain of eq. (14) can follow it with bounded `x4` and `u`.

/// The rest-to-rest path of the payload: position, velocity, acceleration and jerk at
/// any time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadPath {
    start_m: f64,
    /// Signed direction and size of the move.
    distance_m: f64,
    /// Peak acceleration magnitude.
    accel: f64,
    /// Raised-cosine ramp duration.
    ramp_s: f64,
    /// Constant-acceleration hold duration.
    hold_s: f64,
}

/// Position and its first three derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// Position.
    pub p: f64,
    /// Velocity.
    pub v: f64,
    /// Acceleration.
    pub a: f64,
    /// Jerk.
    pub j: f64,
}

impl PayloadPath {
    /// The path from `start_m` to `end_m` with peak acceleration `max_accel > 0` and ramp
    /// time `ramp_s > 0`. A short move never reaches `max_accel`: its peak is lowered so
    /// the move is two ramps per phase with no hold.
    pub fn new(start_m: f64, end_m: f64, max_accel: f64, ramp_s: f64) -> PayloadPath {
        let d = (end_m - start_m).abs();
        // Distance of the symmetric profile: D = A (T_j + T_h)(2 T_j + T_h).
        let (accel, hold_s) = if d <= 2.0 * max_accel * ramp_s * ramp_s {
            (d / (2.0 * ramp_s * ramp_s), 0.0)
        } else {
            // T_h² + 3 T_j T_h + 2 T_j² - D/A = 0.
            let b = 3.0 * ramp_s;
            let c = 2.0 * ramp_s * ramp_s - d / max_accel;
            (max_accel, 0.5 * (-b + (b * b - 4.0 * c).sqrt()))
        };
        PayloadPath {
            start_m,
            distance_m: end_m - start_m,
            accel,
            ramp_s,
            hold_s,
        }
    }

    /// Total duration of the move.
    pub fn duration_s(&self) -> f64 {
        2.0 * self.phase_s()
    }

    /// Peak payload acceleration actually used.
    pub fn peak_accel(&self) -> f64 {
        self.accel
    }

    fn phase_s(&self) -> f64 {
        2.0 * self.ramp_s + self.hold_s
    }

    /// The acceleration profile of one phase (`0 <= s <= phase`), magnitude 1 at the
    /// hold: raised-cosine up, hold, raised-cosine down. Returns (shape, shape-dot,
    /// integral of shape from 0, double integral).
    fn phase_shape(&self, s: f64) -> (f64, f64, f64, f64) {
        let tj = self.ramp_s;
        let th = self.hold_s;
        let w = core::f64::consts::PI / tj;
        // Up-ramp: a = (1 - cos(w s))/2, its integrals in closed form.
        let up = |s: f64| {
            let (sn, cs) = (w * s).sin_cos();
            (
                0.5 * (1.0 - cs),
                0.5 * w * sn,
                0.5 * (s - sn / w),
                0.5 * (0.5 * s * s + (cs - 1.0) / (w * w)),
            )
        };
        if s <= tj {
            return up(s);
        }
        let (_, _, v1, p1) = up(tj); // v1 = tj/2, p1 = tj²/4 - 1/w²
        if s <= tj + th {
            let h = s - tj;
            return (1.0, 0.0, v1 + h, p1 + v1 * h + 0.5 * h * h);
        }
        let v2 = v1 + th;
        let p2 = p1 + v1 * th + 0.5 * th * th;
        // Down-ramp: shape 1 - up(h), by symmetry.
        let h = (s - tj - th).min(tj);
        let (a, j, vi, pi) = up(h);
        (1.0 - a, -j, v2 + h - vi, p2 + v2 * h + 0.5 * h * h - pi)
    }

    /// The path at time `t_s` from its start (before 0: the start; after the end: the
    /// end, at rest).
    pub fn at(&self, t_s: f64) -> PathPoint {
        let sign = self.distance_m.signum();
        let a = self.accel * sign;
        let ta = self.phase_s();
        let t = t_s.clamp(0.0, 2.0 * ta);
        let (vmax, p_half) = {
            let (_, _, v, p) = self.phase_shape(ta);
            (v, p)
        };
        if t <= ta {
            let (s, sd, v, p) = self.phase_shape(t);
            PathPoint {
                p: self.start_m + a * p,
                v: a * v,
                a: a * s,
                j: a * sd,
            }
        } else {
            let h = t - ta;
            let (s, sd, v, p) = self.phase_shape(h);
            PathPoint {
                p: self.start_m + a * (p_half + vmax * h - p),
                v: a * (vmax - v),
                a: -a * s,
                j: -a * sd,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::PayloadPath;

    #[test]
    fn path_arrives_at_rest_and_derivatives_are_consistent() {
        for (d, amax, tj) in [(0.4, 0.28, 0.3), (-0.25, 0.2, 0.25), (0.01, 0.3, 0.3)] {
            let path = PayloadPath::new(0.1, 0.1 + d, amax, tj);
            let end = path.at(path.duration_s());
            assert!((end.p - (0.1 + d)).abs() < 1e-12, "end {end:?}");
            assert!(end.v.abs() < 1e-12 && end.a.abs() < 1e-12 && end.j.abs() < 1e-9);
            let h = 1e-6;
            let mut t = 0.013;
            while t < path.duration_s() {
                let (lo, mid, hi) = (path.at(t - h), path.at(t), path.at(t + h));
                assert!(((hi.p - lo.p) / (2.0 * h) - mid.v).abs() < 1e-7, "v at {t}");
                assert!(((hi.v - lo.v) / (2.0 * h) - mid.a).abs() < 1e-7, "a at {t}");
                assert!(((hi.a - lo.a) / (2.0 * h) - mid.j).abs() < 1e-6, "j at {t}");
                assert!(mid.a.abs() <= amax + 1e-12);
                t += 0.0371;
            }
        }
    }

    #[test]
    fn long_moves_use_the_full_acceleration() {
        let path = PayloadPath::new(0.0, 0.4, 0.28, 0.3);
        assert_eq!(path.peak_accel(), 0.28);
        // D = A (Tj + Th)(2 Tj + Th).
        let th = path.duration_s() / 2.0 - 0.6;
        assert!((0.28 * (0.3 + th) * (0.6 + th) - 0.4).abs() < 1e-12);
    }
}
