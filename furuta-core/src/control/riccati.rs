//! The continuous algebraic Riccati equation and the linear–quadratic regulator.
//!
//! `AᵀS + SA − SBR⁻¹BᵀS + Q = 0` is solved for its stabilizing solution by the matrix sign
//! function of the Hamiltonian (Newton's iteration with determinant scaling, the method Drake
//! uses), on a symplectically balanced copy of the problem, followed by Newton–Kleinman
//! refinement steps until the residual is at round-off. Before any of that the pair `(A, B)` is
//! checked by the PBH test on every eigenvalue with `Re λ ≥ 0`, so an unstabilizable system is an
//! error that names its modes, never a gain.

use core::fmt;

use nalgebra::{Complex, DMatrix};

/// Relative tolerance of the symmetry checks of `Q` and `R`.
const SYMMETRY_TOL: f64 = 1e-10;
/// Relative tolerance of the PBH rank test and of the sign of eigenvalues.
const PBH_TOL: f64 = 1e-8;
/// Backward error the solution must reach: `‖Res(S)‖ / (‖AᵀS‖ + ‖SA‖ + ‖SBR⁻¹BᵀS‖ + ‖Q‖)`
/// (Frobenius), `Res(S) = AᵀS + SA − SBR⁻¹BᵀS + Q`. Rounding the exact `S` to `f64` alone can
/// leave a few 10⁻¹¹ on nearly uncontrollable systems (see docs/control.md).
pub const RESIDUAL_TOL: f64 = 1e-10;
/// Iterations of the sign function at most.
const SIGN_ITERATIONS: usize = 100;
/// Newton–Kleinman refinement steps at most.
const REFINEMENTS: usize = 6;

/// Why no gain was computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlError {
    /// A matrix has the wrong shape.
    Dimensions {
        /// Which matrix.
        what: &'static str,
        /// The shape it must have.
        expected: (usize, usize),
        /// The shape it has.
        got: (usize, usize),
    },
    /// A matrix has a NaN or infinite entry.
    NonFinite {
        /// Which matrix.
        what: &'static str,
    },
    /// `Q` or `R` is not symmetric.
    NotSymmetric {
        /// Which matrix.
        what: &'static str,
        /// `‖M − Mᵀ‖ / ‖M‖`.
        asymmetry: f64,
    },
    /// `Q` has a negative eigenvalue.
    NotPositiveSemidefinite {
        /// Which matrix.
        what: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// `R` is not positive definite.
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// Modes of `A` with `Re λ ≥ 0` that the input does not reach (`rank [A − λI, B] < n`): no
    /// feedback stabilizes them.
    Unstabilizable {
        /// The uncontrollable modes with `Re λ ≥ 0`.
        modes: Vec<Complex<f64>>,
    },
    /// The Hamiltonian has eigenvalues on the imaginary axis: `(Q, A)` has unobservable modes
    /// there, and no stabilizing solution exists.
    ImaginaryAxis {
        /// The Hamiltonian's eigenvalues closest to the imaginary axis.
        eigenvalues: Vec<Complex<f64>>,
    },
    /// The model has no input, or an input that moves no link.
    NoInput,
    /// The linearization or the chart failed.
    Analysis(crate::analysis::AnalysisError),
    /// A link asked to be free is not an S¹ link whose direction the model ignores.
    NotFreeLink {
        /// The link (0-based).
        link: usize,
        /// Why not.
        reason: String,
    },
    /// The iteration did not reach a solution accurate to round-off.
    NoConvergence {
        /// The backward error reached ([`RESIDUAL_TOL`]).
        relative_residual: f64,
    },
}

/// `1.5`, `-0.3 ± 2.1i`.
#[allow(dead_code)]
pub(crate) fn complex_text(z: &Complex<f64>) -> String {
    if z.im.abs() <= 1e-12 * z.re.abs().max(1.0) {
        format!("{:.6}", z.re)
    } else {
        format!(
            "{:.6} {} {:.6}i",
            z.re,
            if z.im < 0.0 { "-" } else { "+" },
            z.im.abs()
        )
    }
}

/// The modes as `λ = a, b ± ci`, one entry per complex pair.
fn modes_text(modes: &[Complex<f64>]) -> String {
    let mut parts = Vec::new();
    for z in modes {
        if z.im < -1e-12 * z.re.abs().max(1.0)
            && modes
                .iter()
                .any(|w| (w - z.conj()).norm() <= 1e-9 * z.norm().max(1.0))
        {
            continue;
        }
        if z.im.abs() <= 1e-12 * z.re.abs().max(1.0) {
            parts.push(format!("{:.6}", z.re));
        } else {
            parts.push(format!("{:.6} ± {:.6}i", z.re, z.im.abs()));
        }
    }
    parts.join(", ")
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::Dimensions {
                what,
                expected,
                got,
            } => write!(
                f,
                "{what} is {}×{}, expected {}×{}",
                got.0, got.1, expected.0, expected.1
            ),
            ControlError::NonFinite { what } => write!(f, "{what} has a non-finite entry"),
            ControlError::NotSymmetric { what, asymmetry } => write!(
                f,
                "{what} is not symmetric (‖{what} − {what}ᵀ‖ / ‖{what}‖ = {asymmetry:.3e})"
            ),
            ControlError::NotPositiveSemidefinite {
                what,
                min_eigenvalue,
            } => write!(
                f,
                "{what} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:.6e})"
            ),
            ControlError::NotPositiveDefinite {
                what,
                min_eigenvalue,
            } => write!(
                f,
                "{what} is not positive definite (smallest eigenvalue {min_eigenvalue:.6e})"
            ),
            ControlError::Unstabilizable { modes } => write!(
                f,
                "the system is not stabilizable: the modes λ = {} (Re λ ≥ 0) are not reached \
                 by the input (PBH test: rank [A − λI, B] < n), so no gain stabilizes them",
                modes_text(modes)
            ),
            ControlError::ImaginaryAxis { eigenvalues } => write!(
                f,
                "the Hamiltonian has eigenvalues on the imaginary axis (λ = {}): (Q, A) has \
                 unobservable modes there; weight them in Q",
                modes_text(eigenvalues)
            ),
            ControlError::NoInput => write!(f, "the model has no input that moves a link"),
            ControlError::Analysis(e) => write!(f, "{e}"),
            ControlError::NotFreeLink { link, reason } => {
                write!(f, "link {} cannot be left free: {reason}", link + 1)
            }
            ControlError::NoConvergence { relative_residual } => write!(
                f,
                "the Riccati iteration did not converge (relative residual {relative_residual:.3e})"
            ),
        }
    }
}

impl std::error::Error for ControlError {}

/// A linear–quadratic regulator: the gain of `u = −K x` minimizing `∫ xᵀQx + uᵀRu dt` for
/// `ẋ = Ax + Bu`, with python-control's conventions (`control.lqr(A, B, Q, R)` returns
/// `(K, S, E)`).
///
/// ```
/// use furuta_core::control::lqr;
/// use furuta_core::nalgebra::DMatrix;
/// // The double integrator with Q = I, R = 1: K = [1, √3], S = [[√3, 1], [1, √3]].
/// let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
/// let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
/// let l = lqr(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap();
/// let s3 = 3f64.sqrt();
/// assert!((&l.k - DMatrix::from_row_slice(1, 2, &[1.0, s3])).norm() < 1e-12);
/// assert!((&l.s - DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3])).norm() < 1e-12);
/// assert!(l.closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Lqr {
    /// The gain `K = R⁻¹BᵀS` (`m × n`): `u = −K x`.
    pub k: DMatrix<f64>,
    /// The stabilizing solution `S` of the Riccati equation (`n × n`, symmetric, positive
    /// semidefinite); the cost from `x0` is `x0ᵀ S x0`.
    pub s: DMatrix<f64>,
    /// Eigenvalues of `A − BK`, sorted by real part then imaginary part.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// The backward error of the returned `S`: `‖AᵀS + SA − SBR⁻¹BᵀS + Q‖` relative to
    /// `‖AᵀS‖ + ‖SA‖ + ‖SBR⁻¹BᵀS‖ + ‖Q‖` (Frobenius; at most [`RESIDUAL_TOL`]).
    pub relative_residual: f64,
}

/// Solves the LQR problem `ẋ = Ax + Bu`, cost `∫ xᵀQx + uᵀRu dt`: the gain of `u = −Kx`.
///
/// `Q` must be symmetric positive semidefinite, `R` symmetric positive definite, `(A, B)`
/// stabilizable and `(Q, A)` without unobservable modes on the imaginary axis.
///
/// # Errors
/// A [`ControlError`] for shapes, non-finite entries, non-symmetric or indefinite weights, an
/// unstabilizable pair (naming its modes), eigenvalues of the Hamiltonian on the imaginary axis,
/// or an iteration that does not reach round-off.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, ControlError> {
    let s = care(a, b, q, r)?;
    let r_inv = spd_inverse(r);
    let k = &r_inv * b.transpose() * &s;
    let closed = a - b * &k;
    let mut eig: Vec<Complex<f64>> = closed.complex_eigenvalues().iter().copied().collect();
    sort_eigenvalues(&mut eig);
    let relative_residual = residual(a, b, q, &r_inv, &s).1;
    Ok(Lqr {
        k,
        s,
        closed_loop_eigenvalues: eig,
        relative_residual,
    })
}

/// Sorts eigenvalues by real part, then imaginary part.
pub(crate) fn sort_eigenvalues(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// The stabilizing solution `S` of `AᵀS + SA − SBR⁻¹BᵀS + Q = 0`.
///
/// ```
/// use furuta_core::control::care;
/// use furuta_core::nalgebra::DMatrix;
/// // Scalar: a = 1, b = 1, q = 1, r = 1 gives s = 1 + √2.
/// let one = DMatrix::from_element(1, 1, 1.0);
/// let s = care(&one, &one, &one, &one).unwrap();
/// assert!((s[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-13);
/// ```
///
/// # Errors
/// See [`lqr`].
pub fn care(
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

    // Solve on a balanced copy: x = D x̃ gives Ã = D⁻¹AD, B̃ = D⁻¹B, Q̃ = DQD, S = D⁻¹S̃D⁻¹.
    let d = balance(a, b, q, r);
    let (at, bt, qt) = scaled(a, b, q, &d);
    let r_inv = spd_inverse(r);
    let mut st = sign_solution(&at, &bt, &qt, &r_inv)?;

    // Newton–Kleinman on the balanced copy: (Ã − B̃K̃)ᵀ ΔS + ΔS (Ã − B̃K̃) = −Res(S̃),
    // K̃ = R⁻¹B̃ᵀS̃, while the backward error shrinks.
    let mut err = residual(&at, &bt, &qt, &r_inv, &st).1;
    for _ in 0..REFINEMENTS {
        if err <= 4.0 * f64::EPSILON {
            break;
        }
        let k = &r_inv * bt.transpose() * &st;
        let closed = &at - &bt * &k;
        let rhs = -residual(&at, &bt, &qt, &r_inv, &st).0;
        let Some(delta) = lyapunov(&closed, &rhs) else {
            break;
        };
        let mut next = &st + delta;
        symmetrize(&mut next);
        let next_err = residual(&at, &bt, &qt, &r_inv, &next).1;
        if next_err.is_finite() && next_err < err {
            st = next;
            err = next_err;
        } else {
            break;
        }
    }
    let mut s = DMatrix::from_fn(n, n, |i, j| st[(i, j)] / (d[i] * d[j]));
    symmetrize(&mut s);
    let relative = residual(a, b, q, &r_inv, &s).1;
    let k = &r_inv * b.transpose() * &s;
    let stable = (a - b * &k)
        .complex_eigenvalues()
        .iter()
        .all(|z| z.re < 0.0);
    if !(relative <= RESIDUAL_TOL && stable) {
        return Err(ControlError::NoConvergence {
            relative_residual: relative,
        });
    }
    Ok(s)
}

/// The checks both Riccati equations make of their data: shapes, finite entries, `Q` symmetric
/// positive semidefinite, `R` symmetric positive definite.
pub(super) fn check_problem(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), ControlError> {
    let n = a.nrows();
    let m = b.ncols();
    check_shape("A", a, (n, n))?;
    check_shape("B", b, (n, m))?;
    check_shape("Q", q, (n, n))?;
    check_shape("R", r, (m, m))?;
    for (what, x) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite { what });
        }
    }
    check_symmetric("Q", q)?;
    check_symmetric("R", r)?;
    let q_min = min_eigenvalue(q);
    if q_min < -SYMMETRY_TOL * q.norm().max(f64::MIN_POSITIVE) {
        return Err(ControlError::NotPositiveSemidefinite {
            what: "Q",
            min_eigenvalue: q_min,
        });
    }
    let r_min = min_eigenvalue(r);
    if m == 0 || r_min <= SYMMETRY_TOL * r.norm() || r.clone().cholesky().is_none() {
        return Err(ControlError::NotPositiveDefinite {
            what: "R",
            min_eigenvalue: r_min,
        });
    }
    Ok(())
}

fn check_shape(
    what: &'static str,
    x: &DMatrix<f64>,
    expected: (usize, usize),
) -> Result<(), ControlError> {
    if x.shape() == expected {
        Ok(())
    } else {
        Err(ControlError::Dimensions {
            what,
            expected,
            got: x.shape(),
        })
    }
}

fn check_symmetric(what: &'static str, x: &DMatrix<f64>) -> Result<(), ControlError> {
    let scale = x.norm();
    let asym = (x - x.transpose()).norm();
    if asym <= SYMMETRY_TOL * scale {
        Ok(())
    } else {
        Err(ControlError::NotSymmetric {
            what,
            asymmetry: asym / scale,
        })
    }
}

fn min_eigenvalue(x: &DMatrix<f64>) -> f64 {
    let mut sym = x.clone();
    symmetrize(&mut sym);
    sym.symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

pub(super) fn symmetrize(x: &mut DMatrix<f64>) {
    let t = x.transpose();
    *x += t;
    *x *= 0.5;
}

/// The inverse of a symmetric positive definite matrix (checked beforehand).
pub(super) fn spd_inverse(r: &DMatrix<f64>) -> DMatrix<f64> {
    let mut inv = match r.clone().cholesky() {
        Some(c) => c.inverse(),
        None => DMatrix::from_element(r.nrows(), r.ncols(), f64::NAN),
    };
    symmetrize(&mut inv);
    inv
}

/// `Res(S) = AᵀS + SA − SBR⁻¹BᵀS + Q` and the backward error of `S`,
/// `‖Res(S)‖ / (‖AᵀS‖ + ‖SA‖ + ‖SBR⁻¹BᵀS‖ + ‖Q‖)` (Frobenius; zero when all four vanish).
fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r_inv: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let sb = s * b;
    let ats = a.transpose() * s;
    let sa = s * a;
    let sgs = &sb * r_inv * sb.transpose();
    let scale = ats.norm() + sa.norm() + sgs.norm() + q.norm();
    let res = ats + sa - sgs + q;
    let error = if scale == 0.0 {
        0.0
    } else {
        res.norm() / scale
    };
    (res, error)
}

/// The eigenvalues of `A` with `Re λ ≥ 0` at which `[A − λI, B]` loses rank.
pub(crate) fn unstabilizable_modes(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let scale = a.norm().max(b.norm()).max(f64::MIN_POSITIVE);
    let mut out: Vec<Complex<f64>> = Vec::new();
    for lambda in a.complex_eigenvalues().iter().copied() {
        if lambda.re < -PBH_TOL * scale {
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

/// The smallest singular value of `[A − λI, B]` (zero when λ is an uncontrollable mode).
pub(crate) fn pbh_defect(a: &DMatrix<f64>, b: &DMatrix<f64>, lambda: Complex<f64>) -> f64 {
    let n = a.nrows();
    let m = b.ncols();
    let pbh = DMatrix::<Complex<f64>>::from_fn(n, n + m, |i, j| {
        if j < n {
            Complex::new(a[(i, j)], 0.0)
                - if i == j {
                    lambda
                } else {
                    Complex::new(0.0, 0.0)
                }
        } else {
            Complex::new(b[(i, j - n)], 0.0)
        }
    });
    pbh.svd(false, false)
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// Power-of-two scalings `d` of the state that balance the Hamiltonian `T⁻¹HT`,
/// `T = diag(D, D⁻¹)`, which keeps it Hamiltonian.
fn balance(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let g = b * spd_inverse(r) * b.transpose();
    let mut d = vec![1.0; n];
    for _sweep in 0..30 {
        let mut changed = false;
        for i in 0..n {
            // Entries of the scaled H = [[Ã, −G̃], [−Q̃, −Ãᵀ]] in row/column i and n+i.
            let (mut row, mut col) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    let aij = (a[(i, j)] * d[j] / d[i]).abs();
                    let aji = (a[(j, i)] * d[i] / d[j]).abs();
                    // Row i of Ã and column n+i (= −Ã row i, transposed) scale by 1/dᵢ.
                    row += 2.0 * aij;
                    col += 2.0 * aji;
                }
                // Row i of −G̃ (scales 1/(dᵢdⱼ)) and column n+i of −G̃: both by 1/dᵢ.
                row += 2.0 * (g[(i, j)] / (d[i] * d[j])).abs();
                // Column i of −Q̃ (dᵢdⱼ) and row n+i of −Q̃: both by dᵢ.
                col += 2.0 * (q[(i, j)] * d[i] * d[j]).abs();
            }
            if row == 0.0 || col == 0.0 {
                continue;
            }
            // Scaling dᵢ by f multiplies `row` by 1/f and `col` by f: balance them.
            let f = (row / col).sqrt();
            let f = 2f64.powi(f.log2().round() as i32);
            if f != 1.0 && (row / f + col * f) < 0.95 * (row + col) {
                d[i] *= f;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d
}

fn scaled(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    d: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let at = DMatrix::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let bt = DMatrix::from_fn(n, b.ncols(), |i, j| b[(i, j)] / d[i]);
    let qt = DMatrix::from_fn(n, n, |i, j| q[(i, j)] * d[i] * d[j]);
    (at, bt, qt)
}

/// The stabilizing solution from the sign of the Hamiltonian `H = [[A, −G], [−Q, −Aᵀ]]`:
/// the stable invariant subspace is the kernel of `sign(H) + I`, so
/// `[W12; W22 + I] S = −[W11 + I; W21]`.
fn sign_solution(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r_inv: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    let g = b * r_inv * b.transpose();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let imaginary_axis = |h: &DMatrix<f64>| {
        let scale = h.norm().max(f64::MIN_POSITIVE);
        let mut e: Vec<Complex<f64>> = h
            .complex_eigenvalues()
            .iter()
            .copied()
            .filter(|z| z.re.abs() <= 1e-6 * scale)
            .collect();
        sort_eigenvalues(&mut e);
        ControlError::ImaginaryAxis { eigenvalues: e }
    };

    let dim = 2 * n;
    let mut z = h.clone();
    let mut scaling = true;
    let mut converged = false;
    for _ in 0..SIGN_ITERATIONS {
        let lu = z.clone().lu();
        let Some(inv) = lu.try_inverse() else {
            return Err(imaginary_axis(&h));
        };
        let log_det: f64 = z
            .clone()
            .lu()
            .u()
            .diagonal()
            .iter()
            .map(|x| x.abs().ln())
            .sum();
        let mu = if scaling {
            (-log_det / dim as f64).exp()
        } else {
            1.0
        };
        if !mu.is_finite() || mu == 0.0 {
            return Err(imaginary_axis(&h));
        }
        let next = (&z * mu + inv / mu) * 0.5;
        let change = (&next - &z).norm();
        let size = next.norm();
        z = next;
        if !size.is_finite() {
            return Err(imaginary_axis(&h));
        }
        if change <= 1e-2 * size {
            scaling = false;
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(imaginary_axis(&h));
    }
    let w = z;
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + DMatrix::<f64>::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::<f64>::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    // Least squares through the QR factorization of the full-column-rank stack.
    let qr = lhs.clone().qr();
    let qt_rhs = qr.q().transpose() * &rhs;
    let r = qr.r();
    let Some(s) = r.solve_upper_triangular(&qt_rhs) else {
        return Err(imaginary_axis(&h));
    };
    if s.iter().any(|x| !x.is_finite()) {
        return Err(imaginary_axis(&h));
    }
    let mut s = s;
    symmetrize(&mut s);
    Ok(s)
}

/// Solves `AᵀX + XA = C` (Kronecker form, `n² × n²` LU); `None` when singular.
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let nn = n * n;
    // vec(AᵀX + XA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(X), column-major vec.
    let mut big = DMatrix::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for k in 0..n {
                // (AᵀX)_{ij} = Σ_k A_{ki} X_{kj}
                big[(row, k + n * j)] += a[(k, i)];
                // (XA)_{ij} = Σ_k X_{ik} A_{kj}
                big[(row, i + n * k)] += a[(k, j)];
            }
        }
    }
    let rhs = DMatrix::from_column_slice(nn, 1, c.as_slice());
    let x = big.lu().solve(&rhs)?;
    let mut x = DMatrix::from_column_slice(n, n, x.as_slice());
    symmetrize(&mut x);
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    #[test]
    fn lyapunov_solves_its_equation() {
        let a = m(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
        let c = m(2, 2, &[1.0, 0.5, 0.5, 2.0]);
        let x = lyapunov(&a, &c).unwrap();
        assert!((a.transpose() * &x + &x * &a - &c).norm() < 1e-13);
    }

    #[test]
    fn balancing_keeps_the_solution() {
        // States in very different units: the solution must not care.
        let a = m(2, 2, &[0.0, 1e4, -1e-4, -1.0]);
        let b = m(2, 1, &[0.0, 1e-3]);
        let q = m(2, 2, &[1e6, 0.0, 0.0, 1e-6]);
        let r = m(1, 1, &[1.0]);
        let d = balance(&a, &b, &q, &r);
        assert!(d.iter().any(|&x| x != 1.0));
        let s = care(&a, &b, &q, &r).unwrap();
        let err = residual(&a, &b, &q, &spd_inverse(&r), &s).1;
        assert!(err <= RESIDUAL_TOL, "{err:e}");
    }
}
