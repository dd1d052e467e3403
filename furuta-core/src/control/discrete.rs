//! Sampled-data design: the zero-order-hold discretization of a linear system and the discrete
//! algebraic Riccati equation.
//!
//! `x_{k+1} = A_d x_k + B_d u_k` with `A_d = e^{Ah}`, `B_d = ∫₀ʰ e^{As} ds B` is the exact
//! sampled model of `ẋ = Ax + Bu` under a zero-order hold of period `h`. The regulator of the
//! sampled model minimises `Σ x_kᵀQx_k + u_kᵀRu_k` through the stabilizing solution of
//!
//! `AᵀSA − S − AᵀSB (R + BᵀSB)⁻¹ BᵀSA + Q = 0`,
//!
//! solved by the structure-preserving doubling algorithm (quadratically convergent, no
//! eigenvalue problem), then refined by Hewer's Newton steps (a discrete Lyapunov equation per
//! step) until the backward error is at round-off, with the same checks and acceptance as
//! [`care`](super::care).

use nalgebra::{Complex, DMatrix};

use super::riccati::{
    check_problem, pbh_defect, sort_eigenvalues, spd_inverse, symmetrize, ControlError, Lqr,
    RESIDUAL_TOL,
};

/// Doubling steps at most.
const DOUBLINGS: usize = 80;
/// Hewer refinement steps at most.
const REFINEMENTS: usize = 6;
/// The weight `ε (1 + ‖Q‖) I` added to `Q` for a stabilizing start when the doubling on `Q`
/// leaves a mode outside the unit circle alone.
const REGULARIZATION: f64 = 1e-6;
/// Relative tolerance of the PBH rank test (as for the continuous equation).
const PBH_TOL: f64 = 1e-8;

/// The zero-order-hold discretization `(A_d, B_d)` of `ẋ = Ax + Bu` with period `h`, from the
/// exponential of `[[A, B], [0, 0]] h` (whose top blocks are `A_d` and `B_d`).
///
/// ```
/// use furuta_core::control::discretize;
/// use furuta_core::nalgebra::DMatrix;
/// // The double integrator: A_d = [[1, h], [0, 1]], B_d = [h²/2, h].
/// let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
/// let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
/// let (ad, bd) = discretize(&a, &b, 0.1).unwrap();
/// assert!((ad - DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0])).norm() < 1e-15);
/// assert!((bd - DMatrix::from_row_slice(2, 1, &[0.005, 0.1])).norm() < 1e-15);
/// ```
///
/// # Errors
/// [`ControlError::Dimensions`] for shapes, [`ControlError::NonFinite`] for non-finite entries or
/// a period that is not positive and finite.
pub fn discretize(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    h: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let (n, m) = (a.nrows(), b.ncols());
    if a.shape() != (n, n) || b.nrows() != n {
        return Err(ControlError::Dimensions {
            what: "B",
            expected: (n, m),
            got: b.shape(),
        });
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(ControlError::NonFinite {
            what: "the sample period (it must be positive and finite)",
        });
    }
    if a.iter().chain(b.iter()).any(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite { what: "A or B" });
    }
    let mut big = DMatrix::<f64>::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * h));
    big.view_mut((0, n), (n, m)).copy_from(&(b * h));
    let e = big.exp();
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// The regulator of the sampled system `x_{k+1} = A x_k + B u_k`, cost `Σ xᵀQx + uᵀRu`:
/// `u_k = −K x_k` with `K = (R + BᵀSB)⁻¹BᵀSA`. The returned [`Lqr`] holds `K`, `S`, the
/// eigenvalues of `A − BK` (inside the unit circle) and the backward error of the discrete
/// equation (see [`dare`]).
///
/// ```
/// use furuta_core::control::dlqr;
/// use furuta_core::nalgebra::DMatrix;
/// // Scalar a = 2, b = 1, q = 1, r = 1: s² − 4s − 1 = 0, s = 2 + √5, k = 2s/(1 + s).
/// let one = DMatrix::from_element(1, 1, 1.0);
/// let l = dlqr(&DMatrix::from_element(1, 1, 2.0), &one, &one, &one).unwrap();
/// let s = 2.0 + 5f64.sqrt();
/// assert!((l.s[(0, 0)] - s).abs() < 1e-12);
/// assert!((l.k[(0, 0)] - 2.0 * s / (1.0 + s)).abs() < 1e-12);
/// assert!(l.closed_loop_eigenvalues[0].norm() < 1.0);
/// ```
///
/// # Errors
/// As [`dare`].
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, ControlError> {
    let s = dare(a, b, q, r)?;
    let k = gain(a, b, r, &s);
    let mut eig: Vec<Complex<f64>> = (a - b * &k).complex_eigenvalues().iter().copied().collect();
    sort_eigenvalues(&mut eig);
    let relative_residual = residual(a, b, q, r, &s).1;
    Ok(Lqr {
        k,
        s,
        closed_loop_eigenvalues: eig,
        relative_residual,
    })
}

/// The stabilizing solution `S` of the discrete algebraic Riccati equation
/// `AᵀSA − S − AᵀSB (R + BᵀSB)⁻¹ BᵀSA + Q = 0`.
///
/// The same checks as [`care`](super::care) (shapes, finite entries, `Q` symmetric positive
/// semidefinite, `R` symmetric positive definite), the PBH test on every eigenvalue of `A` with
/// `|λ| ≥ 1` (an unreached one is [`ControlError::Unstabilizable`]), and the same acceptance: a
/// closed loop with every eigenvalue inside the unit circle and a backward error
///
/// `‖Res(S)‖ / (‖AᵀSA‖ + ‖S‖ + ‖AᵀSB (R + BᵀSB)⁻¹ BᵀSA‖ + ‖Q‖) ≤ RESIDUAL_TOL`
///
/// (Frobenius), else [`ControlError::NoConvergence`].
///
/// # Errors
/// See above.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    check_problem(a, b, q, r)?;
    let n = a.nrows();
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let modes = unstabilizable_modes(a, b);
    if !modes.is_empty() {
        return Err(ControlError::Unstabilizable { modes });
    }
    let (mut s, mut err) = refine(a, b, q, r, doubling(a, b, q, r)?);
    if !stabilizing(a, b, r, &s) {
        // With modes of `A` outside the unit circle that `Q` does not see, the doubling finds a
        // solution that leaves them alone (e.g. `S = 0` for `Q = 0`), not the stabilizing one.
        // Its gain from a `Q` that sees every mode is stabilizing, and Newton's steps from
        // there, on the true `Q`, stay on the stabilizing branch (Hewer).
        let seen = q + DMatrix::<f64>::identity(n, n) * (REGULARIZATION * (1.0 + q.norm()));
        (s, err) = refine(a, b, q, r, doubling(a, b, &seen, r)?);
    }
    let stable = stabilizing(a, b, r, &s);
    if !(err <= RESIDUAL_TOL && stable) {
        return Err(ControlError::NoConvergence {
            relative_residual: err,
        });
    }
    Ok(s)
}

/// `K = (R + BᵀSB)⁻¹ BᵀSA`.
fn gain(a: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>, s: &DMatrix<f64>) -> DMatrix<f64> {
    let bs = b.transpose() * s;
    let w = r + &bs * b;
    let rhs = bs * a;
    match w.clone().cholesky() {
        Some(c) => c.solve(&rhs),
        None => DMatrix::from_element(rhs.nrows(), rhs.ncols(), f64::NAN),
    }
}

/// `Res(S)` and the backward error of `S` (see [`dare`]).
fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let asa = a.transpose() * s * a;
    let sb = s * b;
    let w = r + b.transpose() * &sb;
    let bsa = sb.transpose() * a;
    let corr = match w.cholesky() {
        Some(c) => bsa.transpose() * c.solve(&bsa),
        None => DMatrix::from_element(a.nrows(), a.nrows(), f64::NAN),
    };
    let scale = asa.norm() + s.norm() + corr.norm() + q.norm();
    let res = asa - s - corr + q;
    let error = if scale == 0.0 {
        0.0
    } else {
        res.norm() / scale
    };
    (res, error)
}

/// Hewer's Newton steps `(A − BK)ᵀ ΔS (A − BK) − ΔS = −Res(S)`, `K` the gain of `S`, from
/// `s` while the relative residual shrinks: the refined solution and its residual.
fn refine(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    mut s: DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let mut err = residual(a, b, q, r, &s).1;
    for _ in 0..REFINEMENTS {
        if err <= 4.0 * f64::EPSILON {
            break;
        }
        let closed = a - b * gain(a, b, r, &s);
        let rhs = -residual(a, b, q, r, &s).0;
        let Some(delta) = stein(&closed, &rhs) else {
            break;
        };
        let mut next = &s + delta;
        symmetrize(&mut next);
        let next_err = residual(a, b, q, r, &next).1;
        if next_err.is_finite() && next_err < err {
            s = next;
            err = next_err;
        } else {
            break;
        }
    }
    (s, err)
}

/// Whether the gain of `s` puts every eigenvalue of `A − BK` inside the unit circle.
fn stabilizing(a: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>, s: &DMatrix<f64>) -> bool {
    (a - b * gain(a, b, r, s))
        .complex_eigenvalues()
        .iter()
        .all(|z| z.norm() < 1.0)
}

/// The structure-preserving doubling algorithm: `A₀ = A`, `G₀ = BR⁻¹Bᵀ`, `H₀ = Q`,
/// `W = I + G H`, `A ← A W⁻¹ A`, `G ← G + A W⁻¹ G Aᵀ`, `H ← H + Aᵀ H W⁻¹ A`; `H → S`.
fn doubling(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    let mut ak = a.clone();
    let mut g = b * spd_inverse(r) * b.transpose();
    let mut h = q.clone();
    for _ in 0..DOUBLINGS {
        let w = DMatrix::<f64>::identity(n, n) + &g * &h;
        let lu = w.lu();
        let (Some(wa), Some(wg)) = (lu.solve(&ak), lu.solve(&g)) else {
            return Err(ControlError::NoConvergence {
                relative_residual: f64::INFINITY,
            });
        };
        let next_h = &h + ak.transpose() * &h * &wa;
        let next_g = &g + &ak * &wg * ak.transpose();
        let next_a = &ak * &wa;
        let step = (&next_h - &h).norm();
        h = next_h;
        symmetrize(&mut h);
        g = next_g;
        symmetrize(&mut g);
        ak = next_a;
        if !h.iter().all(|x| x.is_finite()) {
            break;
        }
        if step <= f64::EPSILON * h.norm() {
            return Ok(h);
        }
    }
    if h.iter().all(|x| x.is_finite()) {
        Ok(h)
    } else {
        Err(ControlError::NoConvergence {
            relative_residual: f64::INFINITY,
        })
    }
}

/// Solves the Stein (discrete Lyapunov) equation `AᵀXA − X = C` in Kronecker form; `None` when
/// singular.
fn stein(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let nn = n * n;
    // vec(AᵀXA) = (Aᵀ ⊗ Aᵀ) vec(X), column-major vec: (AᵀXA)_{ij} = Σ_kl A_{ki} X_{kl} A_{lj}.
    let mut big = DMatrix::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for l in 0..n {
                for k in 0..n {
                    big[(row, k + n * l)] += a[(k, i)] * a[(l, j)];
                }
            }
            big[(row, row)] -= 1.0;
        }
    }
    let rhs = DMatrix::from_column_slice(nn, 1, c.as_slice());
    let x = big.lu().solve(&rhs)?;
    let mut x = DMatrix::from_column_slice(n, n, x.as_slice());
    symmetrize(&mut x);
    Some(x)
}

/// The eigenvalues of `A` with `|λ| ≥ 1` at which `[A − λI, B]` loses rank.
fn unstabilizable_modes(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let scale = a.norm().max(b.norm()).max(f64::MIN_POSITIVE);
    let mut out: Vec<Complex<f64>> = Vec::new();
    for lambda in a.complex_eigenvalues().iter().copied() {
        if lambda.norm() < 1.0 - PBH_TOL {
            continue;
        }
        if out.iter().any(|z| (z - lambda).norm() <= PBH_TOL * scale) {
            continue;
        }
        if pbh_defect(a, b, lambda) <= PBH_TOL * scale {
            out.push(lambda);
        }
    }
    sort_eigenvalues(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stein_solves_its_equation() {
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.2, -0.1, 0.8]);
        let c = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5, 2.0]);
        let x = stein(&a, &c).unwrap();
        assert!((a.transpose() * &x * &a - &x - &c).norm() < 1e-13);
    }
}
