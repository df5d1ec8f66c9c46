//! LQR design: the plant linearised at the target, and the continuous algebraic Riccati
//! equation (CARE).
//!
//! Design time only (when a controller is built), never on the control path. Everything
//! lives in fixed-size nalgebra matrices, so even the design allocates nothing.
//!
//! The CARE `A'P + PA - P B R^-1 B' P + Q = 0` is solved through the matrix sign function
//! of its Hamiltonian (Roberts, Byers): with `W = sign(H)`, the stabilising solution `P`
//! spans the stable invariant subspace `[I; P]` of `H`, which is the null space of
//! `W + I`. One or two Newton–Kleinman steps then polish `P` to working precision, and
//! the result is checked (finite, residual, closed loop Hurwitz) before it is returned.

use crane_plant::CraneParams;
use nalgebra::{Matrix4, SMatrix, SVector, Vector4};

/// 8x8 matrices of the Hamiltonian.
type Matrix8 = SMatrix<f64, 8, 8>;
/// The Kronecker form of the 4x4 Lyapunov operator.
type Matrix16 = SMatrix<f64, 16, 16>;

/// Why no stabilising Riccati solution was returned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CareError {
    /// The input weight must be finite and strictly positive.
    #[error("input weight r must be finite and > 0, got {0}")]
    InvalidInputWeight(f64),
    /// A matrix or vector entry is NaN or infinite.
    #[error("non-finite entry in {0}")]
    NonFinite(&'static str),
    /// `Q` must be symmetric positive semi-definite.
    #[error("state weight Q is not symmetric positive semi-definite ({0})")]
    InvalidStateWeight(&'static str),
    /// The matrix sign iteration did not settle: typically the Hamiltonian has
    /// eigenvalues on (or very near) the imaginary axis, i.e. `(A, B)` is not
    /// stabilisable or `(A, Q)` has an undamped unobservable mode.
    #[error(
        "matrix sign iteration did not converge in {iterations} iterations \
         (last relative change {last_change:e}); (A, B) not stabilisable or (A, Q) not detectable?"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Relative change of the last iterate (1-norm).
        last_change: f64,
    },
    /// A matrix that had to be inverted was singular.
    #[error("singular matrix in {0}")]
    Singular(&'static str),
    /// The candidate solution leaves a closed-loop eigenvalue in the closed right
    /// half plane.
    #[error("solution is not stabilising: closed-loop eigenvalue {re} {im:+}i")]
    NotStabilising {
        /// Real part of the offending eigenvalue of `A - B K`.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// The candidate solution does not satisfy the equation to working accuracy.
    #[error("Riccati residual too large: {0:e} (relative)")]
    Residual(f64),
}

/// The crane of eq. (1)-(2), without friction and disturbance, linearised at rest at the
/// target: `X-dot = A X + B u` with `X = [x - x_d, x-dot, theta, theta-dot]`.
///
/// At `theta = 0`, `D = M + m_p sin² theta` is `M` to first order and the centripetal
/// term `m_p l theta-dot² sin theta` is of second order, so
///
/// ```text
/// x-ddot     =  (u + m_p g theta) / M
/// theta-ddot = -(x-ddot + g theta) / l = -(u + (M + m_p) g theta) / (M l)
/// ```
pub fn linearise(model: &CraneParams) -> (Matrix4<f64>, Vector4<f64>) {
    let big_m = model.trolley_mass_kg;
    let m = model.payload_mass_kg;
    let l = model.rope_length_m;
    let g = model.gravity_m_per_s2;
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 1.0, 0.0,                       0.0,
        0.0, 0.0, m * g / big_m,             0.0,
        0.0, 0.0, 0.0,                       1.0,
        0.0, 0.0, -(big_m + m) * g / (big_m * l), 0.0,
    );
    let b = Vector4::new(0.0, 1.0 / big_m, 0.0, -1.0 / (big_m * l));
    (a, b)
}

/// The Riccati residual `A'P + PA - P B r^-1 B' P + Q`.
pub fn residual(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> Matrix4<f64> {
    let pb = p * b;
    a.transpose() * p + p * a - pb * pb.transpose() / r + q
}

/// The residual relative to the size of the terms that make it up (Frobenius norms), so
/// that it measures the solution's accuracy whatever the scaling of the problem.
pub fn relative_residual(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> f64 {
    let pb = p * b;
    let scale = 2.0 * (a.transpose() * p).norm() + (pb * pb.transpose() / r).norm() + q.norm();
    let res = residual(a, b, q, r, p).norm();
    if scale > 0.0 { res / scale } else { res }
}

/// The LQR gain `K = r^-1 B' P` for a Riccati solution `P` (the law is `u = -K X`).
pub fn gain(b: &Vector4<f64>, r: f64, p: &Matrix4<f64>) -> Vector4<f64> {
    (p * b) / r
}

/// The stabilising solution `P` of `A'P + PA - P B r^-1 B' P + Q = 0`.
///
/// Contract: `Q` symmetric positive semi-definite, `r > 0`, all entries finite, `(A, B)`
/// stabilisable and `(A, Q)` detectable. The returned `P` is symmetric, satisfies the
/// equation to a relative residual below `1e-8` (see [`relative_residual`]; in practice
/// near `1e-15`) and makes `A - B K`, `K = r^-1 B' P`, Hurwitz. Anything else is an
/// error, never a wrong `P`.
pub fn solve_care(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
) -> Result<Matrix4<f64>, CareError> {
    validate(a, b, q, r)?;
    let g = b * b.transpose() / r;

    // H = [[A, -G], [-Q, -A']].
    let mut h = Matrix8::zeros();
    h.fixed_view_mut::<4, 4>(0, 0).copy_from(a);
    h.fixed_view_mut::<4, 4>(0, 4).copy_from(&(-g));
    h.fixed_view_mut::<4, 4>(4, 0).copy_from(&(-q));
    h.fixed_view_mut::<4, 4>(4, 4).copy_from(&(-a.transpose()));

    let w = matrix_sign(h)?;

    // [W12; W22 + I] P = -[W11 + I; W21], overdetermined (8x4) but consistent: solve it in
    // the least-squares sense, which is robust when the stacked matrix is ill-conditioned.
    let i4 = Matrix4::<f64>::identity();
    let mut lhs = SMatrix::<f64, 8, 4>::zeros();
    lhs.fixed_view_mut::<4, 4>(0, 0)
        .copy_from(&w.fixed_view::<4, 4>(0, 4));
    lhs.fixed_view_mut::<4, 4>(4, 0)
        .copy_from(&(w.fixed_view::<4, 4>(4, 4) + i4));
    let mut rhs = SMatrix::<f64, 8, 4>::zeros();
    rhs.fixed_view_mut::<4, 4>(0, 0)
        .copy_from(&(-(w.fixed_view::<4, 4>(0, 0) + i4)));
    rhs.fixed_view_mut::<4, 4>(4, 0)
        .copy_from(&(-w.fixed_view::<4, 4>(4, 0)));
    let svd = lhs.svd(true, true);
    // Singular values below this are numerically zero: the stable subspace is not a graph
    // [I; P] (no stabilising solution).
    let eps = 1e-12 * svd.singular_values.max();
    if svd.singular_values.min() <= eps {
        return Err(CareError::Singular(
            "stable invariant subspace of H, which is not of the form [I; P]: (A, B) not stabilisable?",
        ));
    }
    let p = svd
        .solve(&rhs, eps)
        .map_err(|_| CareError::Singular("least-squares solve of [I; P]"))?;
    let mut p = symmetrise(&p);

    // Newton–Kleinman polishing: each step solves a Lyapunov equation for the current
    // closed loop and converges quadratically from a stabilising start. Keep a step only if
    // it improves the residual, so polishing can never make a good answer worse.
    let mut best = relative_residual(a, b, q, r, &p);
    for _ in 0..2 {
        let Ok(candidate) = newton_kleinman_step(a, b, q, r, &p) else {
            break;
        };
        let res = relative_residual(a, b, q, r, &candidate);
        if res.is_finite() && res < best {
            p = candidate;
            best = res;
        } else {
            break;
        }
    }

    check_solution(a, b, r, &p, best)?;
    Ok(p)
}

/// Maximum Newton iterations for the sign function; with determinant scaling it needs
/// about 10 for well-posed problems.
const SIGN_MAX_ITERATIONS: usize = 100;
/// Relative change (1-norm) below which the sign iteration has converged.
const SIGN_TOLERANCE: f64 = 1e-13;
/// Relative change below which the scaling is switched off: near convergence the scale
/// factor is ~1 and only perturbs the quadratic convergence.
const SIGN_UNSCALED_BELOW: f64 = 1e-2;
/// Accepted relative Riccati residual.
const RESIDUAL_TOLERANCE: f64 = 1e-8;

fn validate(a: &Matrix4<f64>, b: &Vector4<f64>, q: &Matrix4<f64>, r: f64) -> Result<(), CareError> {
    if !(r.is_finite() && r > 0.0) {
        return Err(CareError::InvalidInputWeight(r));
    }
    if !a.iter().all(|v| v.is_finite()) {
        return Err(CareError::NonFinite("A"));
    }
    if !b.iter().all(|v| v.is_finite()) {
        return Err(CareError::NonFinite("B"));
    }
    if !q.iter().all(|v| v.is_finite()) {
        return Err(CareError::NonFinite("Q"));
    }
    let qn = q.norm();
    if (q - q.transpose()).norm() > 1e-12 * qn {
        return Err(CareError::InvalidStateWeight("not symmetric"));
    }
    let min_eig = symmetrise(q).symmetric_eigenvalues().min();
    if min_eig < -1e-12 * qn {
        return Err(CareError::InvalidStateWeight("negative eigenvalue"));
    }
    Ok(())
}

/// `sign(H)` by the Newton iteration `Z <- (c Z + (c Z)^-1) / 2` with determinant scaling
/// `c = |det Z|^(-1/n)`, which balances the eigenvalue magnitudes around 1 and so cuts the
/// number of iterations when they are spread far apart.
fn matrix_sign(h: Matrix8) -> Result<Matrix8, CareError> {
    let mut z = h;
    let mut scaled = true;
    let mut change = f64::INFINITY;
    for _ in 0..SIGN_MAX_ITERATIONS {
        let lu = z.lu();
        let det = lu.determinant();
        if !(det.is_finite() && det != 0.0) {
            return Err(CareError::Singular("matrix sign iteration"));
        }
        let z_inv = lu
            .try_inverse()
            .ok_or(CareError::Singular("matrix sign iteration"))?;
        let c = if scaled {
            det.abs().powf(-1.0 / 8.0)
        } else {
            1.0
        };
        let next = (z * c + z_inv / c) * 0.5;
        if !next.iter().all(|v| v.is_finite()) {
            return Err(CareError::Singular("matrix sign iteration"));
        }
        change = norm1(&(next - z)) / norm1(&next);
        z = next;
        if change < SIGN_UNSCALED_BELOW {
            scaled = false;
        }
        if change <= SIGN_TOLERANCE {
            return Ok(z);
        }
    }
    // The quadratic phase may stall a little above the tolerance from rounding; that is
    // still an excellent sign function (the polishing and residual check follow).
    if change <= 1e-10 {
        return Ok(z);
    }
    Err(CareError::NotConverged {
        iterations: SIGN_MAX_ITERATIONS,
        last_change: change,
    })
}

/// One Newton–Kleinman step: with `K = r^-1 B' P` and `Ac = A - B K`, the `P+` solving
/// the Lyapunov equation `Ac' P+ + P+ Ac + Q + K' r K = 0`.
fn newton_kleinman_step(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> Result<Matrix4<f64>, CareError> {
    let k = gain(b, r, p);
    let ac = a - b * k.transpose();
    let rhs = -(q + k * k.transpose() * r);
    lyapunov(&ac, &rhs).map(|x| symmetrise(&x))
}

/// The `X` solving `Ac' X + X Ac = C`, through the 16x16 Kronecker form
/// `(I ⊗ Ac' + Ac' ⊗ I) vec(X) = vec(C)` (column-major `vec`).
fn lyapunov(ac: &Matrix4<f64>, c: &Matrix4<f64>) -> Result<Matrix4<f64>, CareError> {
    let act = ac.transpose();
    let mut op = Matrix16::zeros();
    // Row 4 i + j of the operator is the equation for entry (j, i) of the result.
    for i in 0..4 {
        for j in 0..4 {
            // I ⊗ Ac': block (i, i) is Ac'.
            for jj in 0..4 {
                op[(4 * i + j, 4 * i + jj)] += act[(j, jj)];
            }
            // Ac' ⊗ I: block (i, jj) is Ac'[(i, jj)] I.
            for ii in 0..4 {
                op[(4 * i + j, 4 * ii + j)] += act[(i, ii)];
            }
        }
    }
    let mut v = SVector::<f64, 16>::zeros();
    for (dst, src) in v.iter_mut().zip(c.iter()) {
        *dst = *src;
    }
    let x = op.lu().solve(&v).ok_or(CareError::Singular(
        "Lyapunov equation of the Newton–Kleinman step",
    ))?;
    Ok(Matrix4::from_iterator(x.iter().copied()))
}

fn check_solution(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    r: f64,
    p: &Matrix4<f64>,
    relative_residual: f64,
) -> Result<(), CareError> {
    if !p.iter().all(|v| v.is_finite()) {
        return Err(CareError::NonFinite("solution P"));
    }
    // Written so that a NaN residual is rejected too.
    if relative_residual.is_nan() || relative_residual > RESIDUAL_TOLERANCE {
        return Err(CareError::Residual(relative_residual));
    }
    let k = gain(b, r, p);
    let ac = a - b * k.transpose();
    // A closed-loop eigenvalue within rounding of the imaginary axis is not stabilising
    // in any useful sense.
    let margin = 1e-9 * (1.0 + ac.norm());
    for e in ac.complex_eigenvalues().iter() {
        if e.re.is_nan() || e.re >= -margin {
            return Err(CareError::NotStabilising { re: e.re, im: e.im });
        }
    }
    Ok(())
}

fn symmetrise(m: &Matrix4<f64>) -> Matrix4<f64> {
    (m + m.transpose()) * 0.5
}

/// Induced 1-norm (maximum absolute column sum).
fn norm1(m: &Matrix8) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_solves_a_known_case() {
        // Ac = diag(-1, -2, -3, -4): X_ij = C_ij / (lambda_i + lambda_j).
        let ac = Matrix4::from_diagonal(&Vector4::new(-1.0, -2.0, -3.0, -4.0));
        let c = Matrix4::from_fn(|i, j| (i + 2 * j) as f64 + 1.0);
        let x = lyapunov(&ac, &c).unwrap();
        let d = [-1.0, -2.0, -3.0, -4.0];
        for i in 0..4 {
            for j in 0..4 {
                assert!((x[(i, j)] - c[(i, j)] / (d[i] + d[j])).abs() < 1e-14);
            }
        }
        // And a non-normal one, through its residual.
        let ac = Matrix4::new(
            -1.0, 2.0, 0.0, 0.5, 0.0, -2.0, 1.0, 0.0, 0.3, 0.0, -3.0, 1.0, 0.0, 0.0, -0.2, -1.0,
        );
        let x = lyapunov(&ac, &c).unwrap();
        assert!((ac.transpose() * x + x * ac - c).norm() < 1e-12);
    }

    #[test]
    fn sign_of_a_diagonal_matrix() {
        let h = Matrix8::from_diagonal(&SVector::<f64, 8>::from_column_slice(&[
            -3.0, 2.0, 1e-3, -1e3, 5.0, -0.5, 7.0, -7.0,
        ]));
        let w = matrix_sign(h).unwrap();
        let expect = [-1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
        for (i, e) in expect.iter().enumerate() {
            assert!((w[(i, i)] - e).abs() < 1e-12);
        }
    }
}
