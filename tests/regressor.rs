//! The regressor form: `Y(q, q̇, q̈, u) · π(p)` is the tangential part of `residual`, on every
//! shipped model, at random states, random accelerations (on and off the motion) and random
//! parameters.

mod common;

use common::Rng;
use furuta::models::{visit, Visitor};
use furuta::nalgebra::{DMatrix, DVector, SVector};
use furuta::{Manifold, Model, Regressor, WithScalar};

/// A random state of the model's manifold, with an arbitrary ambient acceleration.
fn random_state<const NQ: usize>(
    rng: &mut Rng,
    manifolds: &[Manifold],
) -> (SVector<f64, NQ>, SVector<f64, NQ>, SVector<f64, NQ>) {
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for m in manifolds {
        match m {
            Manifold::S1 => {
                let (a, b) = rng.s1(3.0);
                q.extend_from_slice(a.as_slice());
                qd.extend_from_slice(b.as_slice());
            }
            Manifold::S2 => {
                let (a, b) = rng.s2(3.0);
                q.extend_from_slice(a.as_slice());
                qd.extend_from_slice(b.as_slice());
            }
        }
    }
    let qdd = SVector::<f64, NQ>::from_fn(|_, _| rng.range(-5.0, 5.0));
    (
        SVector::from_column_slice(&q),
        SVector::from_column_slice(&qd),
        qdd,
    )
}

/// `q_i (q_iᵀ q̈_i + |q̇_i|²)` link by link: the constraint part of `residual`.
fn constraint_part<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    qdd: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut out = SVector::<f64, NQ>::zeros();
    let mut off = 0;
    for m in manifolds {
        let d = if *m == Manifold::S1 { 2 } else { 3 };
        let (qi, qdi, qddi) = (q.rows(off, d), qd.rows(off, d), qdd.rows(off, d));
        let c = qi.dot(&qddi) + qdi.dot(&qdi);
        out.rows_mut(off, d).copy_from(&(qi * c));
        off += d;
    }
    out
}

struct Check;

impl Visitor for Check {
    type Output = ();
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, model: M)
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU> + Regressor<NQ, NU> + Send + Sync,
    {
        let mut rng = Rng::new(23);
        let np = M::PRODUCTS.len();
        assert_eq!(M::EXPONENTS.len(), np, "{name}");
        let (mut y, mut pi) = (vec![0.0; NQ * np], vec![0.0; np]);
        for trial in 0..200 {
            // Parameters within ±50 % of the defaults (kinds keep their sign).
            let mut m = model.clone();
            for i in 0..M::PARAMETERS.len() {
                let v = model.parameter(i).unwrap_or(0.0);
                m.set_parameter(i, v * rng.range(0.5, 1.5));
            }
            m.products_into(&mut pi);
            // The products from their exponents, independently of the emitted `products`.
            for (k, e) in M::EXPONENTS.iter().enumerate() {
                let v: f64 = e
                    .iter()
                    .map(|&(i, x)| m.parameter(i).unwrap_or(0.0).powi(x))
                    .product();
                assert!(
                    (v - pi[k]).abs() <= 1e-14 * v.abs(),
                    "{name}: {}",
                    M::PRODUCTS[k]
                );
            }
            let (q, qd, qdd_random) = random_state::<NQ>(&mut rng, M::MANIFOLDS);
            let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-2.0, 2.0));
            let on_motion = m.forward_dynamics(&q, &qd, &u);
            for qdd in [qdd_random, on_motion] {
                m.regressor_into(&q, &qd, &qdd, &u, &mut y);
                let yp = DMatrix::from_column_slice(NQ, np, &y) * DVector::from_column_slice(&pi);
                let want =
                    m.residual(&q, &qd, &qdd, &u) - constraint_part(M::MANIFOLDS, &q, &qd, &qdd);
                let scale = 1.0 + want.norm();
                let err = (yp - DVector::from_column_slice(want.as_slice())).norm();
                assert!(
                    err < 1e-13 * scale,
                    "{name}, trial {trial}: |Yπ − r| = {err:e}"
                );
            }
        }
    }
}

#[test]
fn regressor_times_products_is_the_residual_on_every_shipped_model() {
    for e in furuta::models::MODELS {
        visit(e.name, Check).expect("a shipped model");
    }
}

/// The products are those the derivation produced: the lab model's include its friction, its
/// motor (`kt/Rm` and `kt*km/Rm`), its inertias and the coupling `L1*m2*l2`.
#[test]
fn the_lab_products_include_friction_motor_and_coupling() {
    let p = furuta::models::Lab::<f64>::REGRESSOR_PRODUCTS;
    for want in ["b1", "b2", "J1", "J2p", "kt/Rm", "kt*km/Rm", "L1*m2*l2"] {
        assert!(p.contains(&want), "{want} not in {p:?}");
    }
    let c = furuta::models::Conventional::<f64>::REGRESSOR_PRODUCTS;
    assert!(c.contains(&"1"), "the torque's product: {c:?}");
}

/// The base parameters fold the dependent products exactly: on states other than those the QR
/// saw, `Σ_j Y_bj β_j = Y π` for parameters other than those it was computed with.
struct BaseCheck;

impl Visitor for BaseCheck {
    type Output = ();
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, model: M)
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU> + Regressor<NQ, NU> + Send + Sync,
    {
        let basis = furuta::identify::base_parameters(&model);
        let params = basis.parameters(M::PRODUCTS);
        println!(
            "{name}: {} products, {} base parameters",
            M::PRODUCTS.len(),
            params.len()
        );
        for p in &params {
            println!("  {}", p.name);
        }
        let mut rng = Rng::new(99);
        let np = M::PRODUCTS.len();
        let (mut y, mut pi) = (vec![0.0; NQ * np], vec![0.0; np]);
        for _ in 0..50 {
            let mut m = model.clone();
            for i in 0..M::PARAMETERS.len() {
                let v = model.parameter(i).unwrap_or(0.0);
                m.set_parameter(i, v * rng.range(0.5, 1.5) + 0.01 * rng.unit());
            }
            m.products_into(&mut pi);
            let (q, qd, qdd) = random_state::<NQ>(&mut rng, M::MANIFOLDS);
            let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-2.0, 2.0));
            m.regressor_into(&q, &qd, &qdd, &u, &mut y);
            let y = DMatrix::from_column_slice(NQ, np, &y);
            let full = &y * DVector::from_column_slice(&pi);
            let mut folded = DVector::zeros(NQ);
            for (p, &b) in params.iter().zip(&basis.base) {
                folded += y.column(b) * p.value(&pi);
            }
            let err = (&full - &folded).norm();
            assert!(err < 1e-11 * (1.0 + full.norm()), "{name}: {err:e}");
        }
    }
}

#[test]
fn base_parameters_fold_the_dependent_products_on_every_shipped_model() {
    for e in furuta::models::MODELS {
        visit(e.name, BaseCheck).expect("a shipped model");
    }
}
