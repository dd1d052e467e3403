//! The sampled-data design: the zero-order-hold discretization against closed forms and a fine
//! integration, the discrete Riccati solver against its closed form, the cost it predicts
//! against the summed cost of the closed loop, and the continuous design as the limit of fast
//! sampling.

use furuta_core::control::{dare, discretize, dlqr, lqr, ControlError, RESIDUAL_TOL};
use furuta_core::nalgebra::DMatrix;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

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

/// The backward error of `S` for the discrete equation, computed here apart from the solver.
fn backward_error(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> f64 {
    let asa = a.transpose() * s * a;
    let w = (r + b.transpose() * s * b).try_inverse().unwrap();
    let corr = a.transpose() * s * b * w * b.transpose() * s * a;
    (&asa - s - &corr + q).norm() / (asa.norm() + s.norm() + corr.norm() + q.norm())
}

#[test]
fn scalar_discretization_and_riccati_closed_forms() {
    for &(a, b, q, r, h) in &[
        (1.0, 1.0, 1.0, 1.0, 0.1),
        (-2.0, 0.5, 3.0, 0.1, 0.01),
        (5.0, 2.0, 0.0, 4.0, 0.002),
    ] {
        let (ad, bd) = discretize(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            h,
        )
        .unwrap();
        let e: f64 = (a * h).exp();
        assert!((ad[(0, 0)] - e).abs() < 1e-14 * e);
        let bd_exact = (e - 1.0) / a * b;
        assert!((bd[(0, 0)] - bd_exact).abs() < 1e-13 * bd_exact.abs());
        // s = a²s − a²b²s²/(r + b²s) + q: b²s² + (r − a²r − b²q)s − qr = 0.
        let (ad, bd) = (ad[(0, 0)], bd[(0, 0)]);
        let (qa, qb, qc) = (bd * bd, r - ad * ad * r - bd * bd * q, -q * r);
        let s_exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let l = dlqr(
            &DMatrix::from_element(1, 1, ad),
            &DMatrix::from_element(1, 1, bd),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, r),
        )
        .unwrap();
        assert!(
            (l.s[(0, 0)] - s_exact).abs() <= 1e-10 * s_exact,
            "{} vs {s_exact}",
            l.s[(0, 0)]
        );
        let k = bd * s_exact * ad / (r + bd * bd * s_exact);
        assert!((l.k[(0, 0)] - k).abs() <= 1e-10 * k.abs());
    }
}

/// `B_d` is the state a unit input held for one period gives from rest: a fine RK4 integration.
#[test]
fn discretization_matches_a_fine_integration() {
    let mut rng = Rng::new(7);
    for _ in 0..20 {
        let n = 4;
        let a = rng.matrix(n, n, 3.0);
        let b = rng.matrix(n, 2, 1.0);
        let h = 0.05;
        let (ad, bd) = discretize(&a, &b, h).unwrap();
        let steps = 2000;
        let dt = h / steps as f64;
        // Columns of [A_d, B_d]: from x = e_i with u = 0, and from x = 0 with u = e_j.
        let f = |x: &DMatrix<f64>, u: &DMatrix<f64>| &a * x + &b * u;
        let run = |mut x: DMatrix<f64>, u: DMatrix<f64>| {
            for _ in 0..steps {
                let k1 = f(&x, &u);
                let k2 = f(&(&x + &k1 * (dt / 2.0)), &u);
                let k3 = f(&(&x + &k2 * (dt / 2.0)), &u);
                let k4 = f(&(&x + &k3 * dt), &u);
                x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            }
            x
        };
        for i in 0..n {
            let mut x = DMatrix::zeros(n, 1);
            x[(i, 0)] = 1.0;
            let got = run(x, DMatrix::zeros(2, 1));
            assert!((got - ad.column(i)).norm() < 1e-11 * ad.norm());
        }
        for j in 0..2 {
            let mut u = DMatrix::zeros(2, 1);
            u[(j, 0)] = 1.0;
            let got = run(DMatrix::zeros(n, 1), u);
            assert!((got - bd.column(j)).norm() < 1e-11 * bd.norm().max(1e-3));
        }
    }
}

/// On random stabilizable systems: the backward error (computed here), a stable closed loop, and
/// `x₀ᵀ S x₀` equal to the cost `Σ xᵀQx + uᵀRu` summed along the closed loop.
#[test]
fn random_systems_cost_what_s_predicts() {
    let mut rng = Rng::new(2026);
    let mut unstable = 0;
    for trial in 0..100 {
        let n = 2 + trial % 5;
        let m = 1 + trial % 2;
        let a = rng.matrix(n, n, 1.2);
        let b = rng.matrix(n, m, 1.0);
        let qf = rng.matrix(n, n, 1.0);
        let q = &qf * qf.transpose() + DMatrix::identity(n, n) * 0.1;
        let r = DMatrix::identity(m, m) * rng.range(0.1, 3.0);
        if a.complex_eigenvalues().iter().any(|z| z.norm() > 1.0) {
            unstable += 1;
        }
        let l = dlqr(&a, &b, &q, &r).unwrap();
        let err = backward_error(&a, &b, &q, &r, &l.s);
        assert!(err <= RESIDUAL_TOL, "trial {trial}: backward error {err:e}");
        assert!(l.closed_loop_eigenvalues.iter().all(|z| z.norm() < 1.0));
        let closed = &a - &b * &l.k;
        let x0 = rng.matrix(n, 1, 1.0);
        let mut x = x0.clone();
        let mut cost = 0.0;
        for _ in 0..20_000 {
            let u = -(&l.k * &x);
            cost += (x.transpose() * &q * &x)[(0, 0)] + (u.transpose() * &r * &u)[(0, 0)];
            x = &closed * x;
            if x.norm() < 1e-14 {
                break;
            }
        }
        let predicted = (x0.transpose() * &l.s * &x0)[(0, 0)];
        assert!(
            (cost - predicted).abs() <= 1e-9 * predicted,
            "trial {trial}: summed {cost} vs x0'Sx0 {predicted}"
        );
    }
    assert!(unstable > 30, "{unstable} open-loop unstable systems");
}

/// Sampled fast, the discrete design per unit time approaches the continuous one: with weights
/// `Q h`, `R h` per sample, `K_d → K` and `S_d → S` as `h → 0` (the error falls like `h`).
#[test]
fn fast_sampling_approaches_the_continuous_design() {
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0, //
            0.0, 2.0, -0.1, 0.0, //
            0.0, 60.0, -0.2, -0.5,
        ],
    );
    let b = DMatrix::from_row_slice(4, 1, &[0.0, 0.0, 3.0, 5.0]);
    let (q, r) = (DMatrix::identity(4, 4), DMatrix::identity(1, 1));
    let cont = lqr(&a, &b, &q, &r).unwrap();
    let mut last = f64::INFINITY;
    for h in [1e-2, 1e-3, 1e-4] {
        let (ad, bd) = discretize(&a, &b, h).unwrap();
        let d = dlqr(&ad, &bd, &(&q * h), &(&r * h)).unwrap();
        let ek = (&d.k - &cont.k).norm() / cont.k.norm();
        let es = (&d.s - &cont.s).norm() / cont.s.norm();
        assert!(
            ek < 60.0 * h && es < 60.0 * h,
            "h = {h}: K {ek:e}, S {es:e}"
        );
        assert!(ek < last);
        last = ek;
    }
}

#[test]
fn unreached_unstable_modes_are_named() {
    // Mode 1.5 is not reached by the input.
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.5]);
    let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
    let e = dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap_err();
    match e {
        ControlError::Unstabilizable { modes } => {
            assert_eq!(modes.len(), 1);
            assert!((modes[0].re - 1.5).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    let bad = discretize(&a, &b, 0.0).unwrap_err();
    assert!(matches!(bad, ControlError::NonFinite { .. }));
}
