//! The Riccati solver against closed forms, the Riccati residual and the closed-loop spectrum on
//! random stabilizable systems, and its errors on systems that have no stabilizing solution.

use furuta_core::control::{care, lqr, ControlError, RESIDUAL_TOL};
use furuta_core::nalgebra::DMatrix;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// The seeded generator of the tests and benchmarks (`rand`'s ChaCha8, as in `tests/common`).
struct Rng(ChaCha8Rng);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(ChaCha8Rng::seed_from_u64(seed))
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.0.random::<f64>()
    }
    fn matrix(&mut self, r: usize, c: usize, s: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.range(-s, s))
    }
}

fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

/// The backward error of `S`, computed here apart from the solver:
/// `‖AᵀS + SA − SBR⁻¹BᵀS + Q‖ / (‖AᵀS‖ + ‖SA‖ + ‖SBR⁻¹BᵀS‖ + ‖Q‖)`.
fn backward_error(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> f64 {
    let r_inv = r.clone().try_inverse().unwrap();
    let (ats, sa, sgs) = (a.transpose() * s, s * a, s * b * r_inv * b.transpose() * s);
    (&ats + &sa - &sgs + q).norm() / (ats.norm() + sa.norm() + sgs.norm() + q.norm())
}

#[test]
fn scalar_closed_form() {
    // s = r (a + √(a² + b² q / r)) / b², closed loop −√(a² + b² q / r).
    for &(a, b, q, r) in &[
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.1),
        (10.0, 2.0, 0.0, 4.0),
        (0.0, 1.0, 1e-4, 1e4),
    ] {
        let l = lqr(
            &m(1, 1, &[a]),
            &m(1, 1, &[b]),
            &m(1, 1, &[q]),
            &m(1, 1, &[r]),
        )
        .unwrap();
        let root = (a * a + b * b * q / r).sqrt();
        let s = r * (a + root) / (b * b);
        assert!(
            (l.s[(0, 0)] - s).abs() <= 1e-12 * s.abs().max(1.0),
            "{a} {b} {q} {r}"
        );
        assert!((l.k[(0, 0)] - b * s / r).abs() <= 1e-12 * (b * s / r).abs().max(1.0));
        let e = l.closed_loop_eigenvalues[0];
        assert!((e.re + root).abs() <= 1e-12 * root && e.im == 0.0);
    }
}

#[test]
fn double_integrator_closed_form() {
    // A = [[0,1],[0,0]], B = [0;1], Q = diag(q1, q2), R = r:
    // K = [√(q1/r), √(q2/r + 2√(q1/r))].
    let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = m(2, 1, &[0.0, 1.0]);
    for &(q1, q2, r) in &[(1.0, 1.0, 1.0), (100.0, 0.0, 0.01), (2.0, 5.0, 3.0)] {
        let q = m(2, 2, &[q1, 0.0, 0.0, q2]);
        let l = lqr(&a, &b, &q, &m(1, 1, &[r])).unwrap();
        let k1 = (q1 / r).sqrt();
        let k2 = (q2 / r + 2.0 * k1).sqrt();
        assert!(
            (l.k[(0, 0)] - k1).abs() < 1e-11 * k1.max(1.0),
            "{q1} {q2} {r}: {}",
            l.k
        );
        assert!((l.k[(0, 1)] - k2).abs() < 1e-11 * k2.max(1.0));
        // S = r [[k1 k2, k1], [k1, k2]].
        let s = m(2, 2, &[r * k1 * k2, r * k1, r * k1, r * k2]);
        assert!((&l.s - &s).norm() < 1e-11 * s.norm());
        // Closed loop s² + k2 s + k1.
        for z in &l.closed_loop_eigenvalues {
            assert!((z * z + z * k2 + k1).norm() < 1e-10 * k1.max(1.0));
        }
    }
}

#[test]
fn random_stabilizable_systems() {
    let mut rng = Rng::new(7);
    let mut unstable_open_loop = 0;
    let mut worst: f64 = 0.0;
    let mut ill_conditioned = 0;
    for trial in 0..200 {
        let n = 1 + trial % 8;
        let mi = 1 + (trial / 8) % 3;
        let a = rng.matrix(n, n, 2.0);
        let b = rng.matrix(n, mi, 1.0);
        let c = rng.matrix(n, n, 1.0);
        let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
        let rr = rng.matrix(mi, mi, 1.0);
        let r = rr.transpose() * &rr + DMatrix::identity(mi, mi) * 0.1;
        let l = lqr(&a, &b, &q, &r).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        let err = backward_error(&a, &b, &q, &r, &l.s);
        assert!(err <= RESIDUAL_TOL, "trial {trial}: {err:e}");
        // The reported backward error is this one (both are round-off at the last few ulps).
        assert!(
            (err - l.relative_residual).abs()
                <= 0.5 * err.max(l.relative_residual) + 8.0 * f64::EPSILON,
            "trial {trial}: {err:e} vs {:e}",
            l.relative_residual
        );
        worst = worst.max(err);
        if err > 1e-13 {
            // An ill-conditioned system: the error must be that of rounding the exact S to f64,
            // i.e. no larger than what a one-ulp change of each entry of S gives.
            let mut ulp = Rng::new(trial as u64);
            let mut p = l.s.clone();
            for i in 0..n {
                for j in 0..=i {
                    p[(i, j)] *= 1.0 + f64::EPSILON * ulp.range(-1.0, 1.0);
                    p[(j, i)] = p[(i, j)];
                }
            }
            let floor = backward_error(&a, &b, &q, &r, &p);
            assert!(
                err <= 2.0 * floor,
                "trial {trial}: {err:e}, rounding S gives {floor:e}"
            );
            ill_conditioned += 1;
        }
        // Stabilizing: A − BK, formed here, is Hurwitz.
        let k = r.clone().try_inverse().unwrap() * b.transpose() * &l.s;
        assert!(
            (&a - &b * &k)
                .complex_eigenvalues()
                .iter()
                .all(|z| z.re < 0.0),
            "trial {trial}"
        );
        assert!(l.closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
        assert!((&l.s - l.s.transpose()).norm() <= 1e-14 * l.s.norm());
        let min = l.s.clone().symmetric_eigen().eigenvalues.min();
        assert!(min > 0.0, "trial {trial}: S has eigenvalue {min}");
        // K = R⁻¹BᵀS.
        assert!((&k - &l.k).norm() <= 1e-10 * k.norm().max(1.0));
        if a.complex_eigenvalues().iter().any(|z| z.re > 0.0) {
            unstable_open_loop += 1;
        }
    }
    assert!(unstable_open_loop > 100, "{unstable_open_loop}");
    // Most systems are well conditioned: the worst one is the nearly uncontrollable one
    // (docs/control.md), the rest reach a few ulps.
    eprintln!("worst backward error {worst:e}, {ill_conditioned} systems above 1e-13");
    assert!(ill_conditioned >= 1);
}

#[test]
fn stabilizable_but_not_controllable() {
    // The second state is stable and untouched by the input: fine.
    let a = m(2, 2, &[1.0, 0.0, 0.0, -2.0]);
    let b = m(2, 1, &[1.0, 0.0]);
    let q = DMatrix::identity(2, 2);
    let l = lqr(&a, &b, &q, &m(1, 1, &[1.0])).unwrap();
    // Decoupled: s11 = 1 + √2, s22 = 1/4 (from −4 s22 + 1 = 0).
    assert!((l.s[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-12);
    assert!((l.s[(1, 1)] - 0.25).abs() < 1e-12);
    assert!(l.s[(0, 1)].abs() < 1e-12);
}

#[test]
fn unstabilizable_modes_are_named() {
    // An unstable mode at 3 that the input never reaches, beside a controllable one.
    let a = m(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0]);
    let b = m(3, 1, &[0.0, 1.0, 0.0]);
    let e = lqr(&a, &b, &DMatrix::identity(3, 3), &m(1, 1, &[1.0])).unwrap_err();
    match &e {
        ControlError::Unstabilizable { modes } => {
            assert_eq!(modes.len(), 1);
            assert!((modes[0].re - 3.0).abs() < 1e-12 && modes[0].im == 0.0);
        }
        other => panic!("{other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("3.000000") && text.contains("not stabilizable"),
        "{text}"
    );

    // An undamped oscillator the input does not reach: modes ±2i.
    let a = m(3, 3, &[0.0, 1.0, 0.0, -4.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
    let b = m(3, 1, &[0.0, 0.0, 1.0]);
    let e = lqr(&a, &b, &DMatrix::identity(3, 3), &m(1, 1, &[1.0])).unwrap_err();
    let ControlError::Unstabilizable { modes } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(modes.len(), 2);
    assert!(modes
        .iter()
        .all(|z| z.re.abs() < 1e-12 && (z.im.abs() - 2.0).abs() < 1e-12));
    assert!(e.to_string().contains("± 2.000000i"), "{e}");
}

#[test]
fn bad_weights_are_refused() {
    let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = m(2, 1, &[0.0, 1.0]);
    let r = m(1, 1, &[1.0]);
    let e = lqr(&a, &b, &m(2, 2, &[1.0, 0.5, 0.0, 1.0]), &r).unwrap_err();
    assert!(
        matches!(e, ControlError::NotSymmetric { what: "Q", .. }),
        "{e:?}"
    );
    let e = lqr(&a, &b, &m(2, 2, &[1.0, 0.0, 0.0, -0.1]), &r).unwrap_err();
    assert!(
        matches!(e, ControlError::NotPositiveSemidefinite { what: "Q", min_eigenvalue } if (min_eigenvalue + 0.1).abs() < 1e-12),
        "{e:?}"
    );
    let q = DMatrix::identity(2, 2);
    let e = lqr(&a, &b, &q, &m(1, 1, &[0.0])).unwrap_err();
    assert!(
        matches!(e, ControlError::NotPositiveDefinite { what: "R", .. }),
        "{e:?}"
    );
    let e = lqr(&a, &b, &q, &m(1, 1, &[-1.0])).unwrap_err();
    assert!(
        matches!(e, ControlError::NotPositiveDefinite { what: "R", .. }),
        "{e:?}"
    );
    let e = lqr(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap_err();
    assert!(
        matches!(e, ControlError::Dimensions { what: "R", .. }),
        "{e:?}"
    );
    let e = lqr(&a, &m(2, 1, &[0.0, f64::NAN]), &q, &r).unwrap_err();
    assert!(matches!(e, ControlError::NonFinite { what: "B" }), "{e:?}");
}

#[test]
fn unobservable_imaginary_axis_modes_are_refused() {
    // A harmonic oscillator, controllable, with Q = 0: the Hamiltonian has eigenvalues ±i and
    // no stabilizing solution exists (the infimum cost 0 is not attained by a stabilizing gain).
    let a = m(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let b = m(2, 1, &[0.0, 1.0]);
    let e = care(&a, &b, &DMatrix::zeros(2, 2), &m(1, 1, &[1.0])).unwrap_err();
    assert!(matches!(e, ControlError::ImaginaryAxis { .. }), "{e:?}");
    assert!(e.to_string().contains("imaginary axis"), "{e}");
}

#[test]
fn stable_system_with_zero_weight_needs_no_control() {
    let a = m(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
    let b = m(2, 1, &[0.0, 1.0]);
    let l = lqr(&a, &b, &DMatrix::zeros(2, 2), &m(1, 1, &[1.0])).unwrap();
    assert!(l.s.norm() < 1e-14 && l.k.norm() < 1e-14);
}
