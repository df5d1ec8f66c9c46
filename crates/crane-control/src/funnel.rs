//! The bounded transformation `S_i` of the paper's eq. (19)-(21).

/// `S(x) = (b e^(x+v) - a e^-(x+v)) / (e^(x+v) + e^-(x+v))`, eq. (19), with
/// `v = ½ ln(a / b)`: a strictly increasing map of the real line onto `(-a, b)` with
/// `S(0) = 0`. Closed form: `S(x) = ½ [(b - a) + (b + a) tanh(x + v)]`.
///
/// Its inverse maps a constrained quantity `y` in `(-a, b)` to an unconstrained
/// error `e = S^-1(y)`; keeping `e` bounded keeps `y` strictly inside its funnel. The
/// paper's `a_i`, `b_i` are these bounds (the printed eq. 22 reuses the letters of the
/// virtual controls `alpha_i`, `beta_i` for them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Funnel {
    a: f64,
    b: f64,
    v: f64,
}

/// Below this `|e|`, `S(e) / e` is taken from its Taylor series (the quotient loses
/// digits to cancellation there).
const SERIES_BELOW: f64 = 1e-4;

impl Funnel {
    /// A funnel from `-a` to `b`; the caller guarantees `a > 0`, `b > 0`, finite.
    pub fn new(a: f64, b: f64) -> Self {
        Funnel {
            a,
            b,
            v: 0.5 * (a / b).ln(),
        }
    }

    /// Lower bound magnitude `a` (the funnel is `(-a, b)`).
    pub fn lower(&self) -> f64 {
        self.a
    }

    /// Upper bound `b`.
    pub fn upper(&self) -> f64 {
        self.b
    }

    /// `true` when `y` lies strictly inside `(-a, b)` (false for NaN).
    #[inline]
    pub fn contains(&self, y: f64) -> bool {
        y > -self.a && y < self.b
    }

    /// `S(x)`.
    #[inline]
    pub fn s(&self, x: f64) -> f64 {
        0.5 * ((self.b - self.a) + (self.b + self.a) * (x + self.v).tanh())
    }

    /// `S^-1(y) = atanh((2y - (b - a)) / (b + a)) - v`, or `None` when `y` is not
    /// strictly inside the funnel.
    #[inline]
    pub fn inverse(&self, y: f64) -> Option<f64> {
        if !self.contains(y) {
            return None;
        }
        let r = (2.0 * y - (self.b - self.a)) / (self.b + self.a);
        let e = r.atanh() - self.v;
        e.is_finite().then_some(e)
    }

    /// `S'(x) = 2 (b - S)(a + S) / (a + b)`.
    #[inline]
    pub fn derivative(&self, x: f64) -> f64 {
        let s = self.s(x);
        2.0 * (self.b - s) * (self.a + s) / (self.a + self.b)
    }

    /// `1 / S'(S^-1(y)) = ½ [1/(y + a) - 1/(y - b)]`: the factor by which a rate of
    /// change of `y` becomes a rate of change of `e`. The `gamma_1`, `gamma_3` and
    /// `lambda_3` of eq. (22) are this factor (divided by `kappa` for the scaled
    /// funnels).
    #[inline]
    pub fn inverse_slope(&self, y: f64) -> f64 {
        0.5 * (1.0 / (y + self.a) - 1.0 / (y - self.b))
    }

    /// `S(e) / e`, with its limit `S'(0) = 2ab/(a + b)` at `e = 0` (from the series
    /// `S'(0) + S''(0) e / 2`, `S''(0) = -4ab(a - b)/(a + b)²`, for `|e| < 1e-4`).
    /// Always positive.
    #[inline]
    pub fn s_over_x(&self, e: f64) -> f64 {
        let (a, b) = (self.a, self.b);
        if e.abs() < SERIES_BELOW {
            let d1 = 2.0 * a * b / (a + b);
            let d2 = -4.0 * a * b * (a - b) / ((a + b) * (a + b));
            d1 + 0.5 * d2 * e
        } else {
            self.s(e) / e
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Funnel;

    #[test]
    fn printed_form_and_closed_form_agree() {
        let f = Funnel::new(0.7, 1.9);
        for i in -40..=40 {
            let x = i as f64 * 0.25;
            let (a, b, v) = (0.7_f64, 1.9_f64, 0.5 * (0.7_f64 / 1.9).ln());
            let printed =
                (b * (x + v).exp() - a * (-(x + v)).exp()) / ((x + v).exp() + (-(x + v)).exp());
            assert!((f.s(x) - printed).abs() < 1e-12, "x = {x}");
        }
        assert!(f.s(0.0).abs() < 1e-14);
        // Strictly inside while tanh is below 1 in floating point; at the limits equal.
        assert!(f.s(5.0) < 1.9 && f.s(-5.0) > -0.7);
        assert!(f.s(50.0) <= 1.9 && f.s(-50.0) >= -0.7);
    }

    #[test]
    fn inverse_round_trip_and_refusal_outside() {
        let f = Funnel::new(0.3, 2.0);
        for i in -29..200 {
            let y = i as f64 * 0.01;
            let e = f.inverse(y).expect("inside");
            assert!((f.s(e) - y).abs() < 1e-12, "y = {y}");
        }
        assert_eq!(f.inverse(2.0), None);
        assert_eq!(f.inverse(-0.3), None);
        assert_eq!(f.inverse(f64::NAN), None);
    }

    #[test]
    fn derivative_and_inverse_slope_match_finite_differences() {
        let f = Funnel::new(1.2, 0.4);
        for i in -30..30 {
            let x = i as f64 * 0.1;
            let h = 1e-6;
            let fd = (f.s(x + h) - f.s(x - h)) / (2.0 * h);
            assert!((f.derivative(x) - fd).abs() < 1e-8);
            assert!((f.inverse_slope(f.s(x)) - 1.0 / fd).abs() < 1e-6 * (1.0 + 1.0 / fd));
        }
    }

    #[test]
    fn s_over_x_is_continuous_through_zero() {
        let f = Funnel::new(0.5, 3.0);
        for e in [
            1e-3, 2e-4, 1.0001e-4, 0.9999e-4, 1e-6, 0.0, -1e-6, -0.9999e-4, -1.0001e-4, -1e-3_f64,
        ] {
            let exact = if e == 0.0 {
                f.derivative(0.0)
            } else {
                f.s(e) / e
            };
            assert!((f.s_over_x(e) - exact).abs() < 1e-7, "e = {e}");
        }
    }
}
