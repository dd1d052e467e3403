//! The interpreted path (`furuta::interpreted`, tapes of the derived polynomials) against the
//! compiled one (`furuta_models`, the code `pendulum!` generated from the same files): every
//! shipped model's file read from `models/`, every method, random states on the manifold and
//! random parameters, to round-off; then the runtime's integrators on both.

mod common;

use std::sync::Arc;

use common::Rng;
use furuta::integrate::{DormandPrince, FixedStep, Integrator, Lgvi, Rk4};
use furuta::interpreted::{self, Info, Program};
use furuta::models::{Visitor, MODELS};
use furuta::nalgebra::{DMatrix, SVector};
use furuta::{Manifold, Model, ParameterKind, State, WithScalar};

/// `|a − b| / max(1, |b|)` over whole vectors or matrices (column-major slices).
fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n.max(1.0)
}

const TOL: f64 = 1e-12;

fn program(file: &str) -> Arc<Program> {
    let path = format!("{}/models/{file}", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("the model file is read");
    Arc::new(Program::from_source(&source).unwrap_or_else(|e| panic!("{path}: {e}")))
}

/// A random state on the manifold, link by link.
fn state(rng: &mut Rng, manifolds: &[Manifold]) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for m in manifolds {
        match m {
            Manifold::S1 => {
                let (a, b) = rng.s1(3.0);
                q.extend(a.iter());
                qd.extend(b.iter());
            }
            Manifold::S2 => {
                let (a, b) = rng.s2(3.0);
                q.extend(a.iter());
                qd.extend(b.iter());
            }
        }
    }
    (q, qd)
}

/// Random parameters of each kind around the defaults.
fn parameters(rng: &mut Rng, info: &[furuta::ParameterInfo]) -> Vec<f64> {
    info.iter()
        .map(|p| match p.kind {
            ParameterKind::Real => p.default * rng.range(-2.0, 2.0),
            _ => p.default.max(1e-3) * rng.range(0.5, 2.0),
        })
        .collect()
}

/// Compares the compiled model with the interpreted one of the same file.
struct Compare {
    program: Arc<Program>,
}

struct Against<C, const NQ: usize, const NU: usize> {
    compiled: C,
}

impl Visitor for Compare {
    type Output = ();
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, model: M)
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU> + Send + Sync,
    {
        // The metadata the compiled type has as constants.
        let info = Info::leak(&self.program);
        assert_eq!(info.name, M::NAME, "{name}");
        assert_eq!(info.description, M::DESCRIPTION, "{name}");
        assert_eq!(info.manifolds, M::MANIFOLDS, "{name}");
        assert_eq!(info.parameters, M::PARAMETERS, "{name}");
        assert_eq!(info.torques, M::TORQUES, "{name}");
        assert_eq!(info.masses, M::MASSES, "{name}");
        assert_eq!(info.derived_text, M::DERIVED_TEXT, "{name}");
        assert_eq!(info.derived_latex, M::DERIVED_LATEX, "{name}");
        interpreted::visit(
            self.program.clone(),
            Against::<M, NQ, NU> { compiled: model },
        )
        .expect("every shipped model has a shape the interpreter dispatches");
    }
}

impl<C, const NQ: usize, const NU: usize> interpreted::Visitor for Against<C, NQ, NU>
where
    C: Model<NQ, NU, Scalar = f64>,
{
    type Output = ();
    fn visit<M, const NQ2: usize, const NU2: usize>(self, interp: M)
    where
        M: Model<NQ2, NU2, Scalar = f64> + Send + Sync,
    {
        assert_eq!((NQ, NU), (NQ2, NU2));
        assert_eq!(M::MANIFOLDS, C::MANIFOLDS);
        let mut rng = Rng::new(0x1e7e_5eed);
        for trial in 0..60 {
            let (mut c, mut i) = (self.compiled.clone(), interp.clone());
            if trial > 0 {
                for (k, v) in parameters(&mut rng, C::PARAMETERS).into_iter().enumerate() {
                    assert!(c.set_parameter(k, v) && i.set_parameter(k, v));
                }
            }
            let (q, qd) = state(&mut rng, C::MANIFOLDS);
            let u: Vec<f64> = (0..NU).map(|_| rng.range(-1.0, 1.0)).collect();
            let qdd: Vec<f64> = (0..NQ).map(|_| rng.range(-5.0, 5.0)).collect();
            let (cq, cqd, cu) = (
                SVector::<f64, NQ>::from_column_slice(&q),
                SVector::<f64, NQ>::from_column_slice(&qd),
                SVector::<f64, NU>::from_column_slice(&u),
            );
            let cqdd = SVector::<f64, NQ>::from_column_slice(&qdd);
            let (iq, iqd, iu) = (
                SVector::<f64, NQ2>::from_column_slice(&q),
                SVector::<f64, NQ2>::from_column_slice(&qd),
                SVector::<f64, NU2>::from_column_slice(&u),
            );
            let iqdd = SVector::<f64, NQ2>::from_column_slice(&qdd);
            let check = |what: &str, a: &[f64], b: &[f64]| {
                let r = rel(a, b);
                assert!(
                    r <= TOL,
                    "{} {what}, trial {trial}: {r:e}\n{a:?}\n{b:?}",
                    C::NAME
                );
            };
            let flat = |v: Vec<furuta::nalgebra::Vector3<f64>>| -> Vec<f64> {
                v.iter().flat_map(|x| x.iter().copied()).collect()
            };
            check(
                "positions",
                &flat(i.mass_positions(&iq)),
                &flat(c.mass_positions(&cq)),
            );
            check(
                "T",
                &[i.kinetic_energy(&iq, &iqd)],
                &[c.kinetic_energy(&cq, &cqd)],
            );
            check("U", &[i.potential_energy(&iq)], &[c.potential_energy(&cq)]);
            check("E", &[i.energy(&iq, &iqd)], &[c.energy(&cq, &cqd)]);
            check("L", &[i.lagrangian(&iq, &iqd)], &[c.lagrangian(&cq, &cqd)]);
            check(
                "M",
                i.mass_matrix(&iq).as_slice(),
                c.mass_matrix(&cq).as_slice(),
            );
            check(
                "dT/dq",
                i.kinetic_gradient(&iq, &iqd).as_slice(),
                c.kinetic_gradient(&cq, &cqd).as_slice(),
            );
            check(
                "dU/dq",
                i.potential_gradient(&iq).as_slice(),
                c.potential_gradient(&cq).as_slice(),
            );
            check(
                "d(M qd)/dq",
                i.momentum_jacobian(&iq, &iqd).as_slice(),
                c.momentum_jacobian(&cq, &cqd).as_slice(),
            );
            let (ia, ib) = i.kinetic_gradient_jacobians(&iq, &iqd);
            let (ca, cb) = c.kinetic_gradient_jacobians(&cq, &cqd);
            check("dK/dq", ia.as_slice(), ca.as_slice());
            check("dK/dqd", ib.as_slice(), cb.as_slice());
            check(
                "tau",
                i.generalized_force(&iq, &iqd, &iu).as_slice(),
                c.generalized_force(&cq, &cqd, &cu).as_slice(),
            );
            check(
                "dtau/dqd",
                i.generalized_force_velocity_jacobian(&iq, &iqd, &iu)
                    .as_slice(),
                c.generalized_force_velocity_jacobian(&cq, &cqd, &cu)
                    .as_slice(),
            );
            check(
                "residual",
                i.residual(&iq, &iqd, &iqdd, &iu).as_slice(),
                c.residual(&cq, &cqd, &cqdd, &cu).as_slice(),
            );
            let ifd = i.forward_dynamics(&iq, &iqd, &iu);
            check(
                "qdd",
                ifd.as_slice(),
                c.forward_dynamics(&cq, &cqd, &cu).as_slice(),
            );
            // The interpreted accelerations solve the compiled equations of motion.
            let ifd_c = SVector::<f64, NQ>::from_column_slice(ifd.as_slice());
            let m = DMatrix::from_column_slice(NQ, NQ, c.mass_matrix(&cq).as_slice());
            let scale = (m.norm() * ifd.norm()).max(1.0);
            assert!(c.residual(&cq, &cqd, &ifd_c, &cu).norm() <= 1e-11 * scale);
            let ij = i.forward_dynamics_jacobians(&iq, &iqd, &iu);
            let cj = c.forward_dynamics_jacobians(&cq, &cqd, &cu);
            check("jacobian qdd", ij.qdd.as_slice(), cj.qdd.as_slice());
            check("jacobian q", ij.q.as_slice(), cj.q.as_slice());
            check("jacobian qd", ij.qd.as_slice(), cj.qd.as_slice());
            check("jacobian u", ij.u.as_slice(), cj.u.as_slice());
        }
        integrators_agree(&self.compiled, &interp);
    }
}

/// RK4 with projection, Dormand–Prince and the variational integrator take the interpreted
/// model like a compiled one, with the same trajectory to round-off (a short run, so that the
/// motion's sensitivity has not amplified round-off beyond 1e-10).
fn integrators_agree<C, M, const NQ: usize, const NU: usize, const NQ2: usize, const NU2: usize>(
    c: &C,
    m: &M,
) where
    C: Model<NQ, NU, Scalar = f64>,
    M: Model<NQ2, NU2, Scalar = f64>,
{
    let mut rng = Rng::new(7);
    let (q, qd) = state(&mut rng, C::MANIFOLDS);
    let s_c = State::<NQ>::new(
        C::MANIFOLDS,
        SVector::from_column_slice(&q),
        SVector::from_column_slice(&qd),
    )
    .expect("a state on the manifold");
    let s_m = State::<NQ2>::new(
        M::MANIFOLDS,
        SVector::from_column_slice(&q),
        SVector::from_column_slice(&qd),
    )
    .expect("a state on the manifold");
    let u_c = |t: f64, _: &SVector<f64, NQ>, _: &SVector<f64, NQ>| {
        SVector::<f64, NU>::from_element(0.1 * t.cos())
    };
    let u_m = |t: f64, _: &SVector<f64, NQ2>, _: &SVector<f64, NQ2>| {
        SVector::<f64, NU2>::from_element(0.1 * t.cos())
    };
    let close = |what: &str, a: &State<NQ>, b: &State<NQ2>| {
        let r =
            rel(b.q().as_slice(), a.q().as_slice()).max(rel(b.qd().as_slice(), a.qd().as_slice()));
        assert!(r <= 1e-10, "{} {what}: {r:e}", C::NAME);
    };
    let rk4 = Rk4::new(1e-3);
    let a = rk4
        .integrate_steps(c, &s_c, 0.0, 200, u_c, |_, _| {})
        .expect("runs");
    let b = rk4
        .integrate_steps(m, &s_m, 0.0, 200, u_m, |_, _| {})
        .expect("runs");
    close("rk4", &a.state, &b.state);
    let lgvi = Lgvi::new(1e-3);
    let a = lgvi
        .integrate_steps(c, &s_c, 0.0, 100, u_c, |_, _| {})
        .expect("runs");
    let b = lgvi
        .integrate_steps(m, &s_m, 0.0, 100, u_m, |_, _| {})
        .expect("runs");
    close("lgvi", &a.state, &b.state);
    let dp = DormandPrince::new(1e-10, 1e-10);
    let a = dp
        .integrate_until(c, &s_c, 0.0, 0.2, u_c, |_, _| {})
        .expect("runs");
    let b = dp
        .integrate_until(m, &s_m, 0.0, 0.2, u_m, |_, _| {})
        .expect("runs");
    close("dopri", &a.state, &b.state);
}

#[test]
fn interpreted_and_compiled_agree_on_every_shipped_model() {
    assert!(!MODELS.is_empty());
    for entry in MODELS {
        let program = program(entry.file);
        furuta::models::visit(entry.name, Compare { program }).expect("a shipped model");
    }
}

#[test]
fn f_terms_and_mass_blocks_agree_with_the_generated_methods() {
    let p = program("conventional.rs");
    let c = furuta::models::Conventional::default();
    let defaults = p.defaults();
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let (q, qd) = state(&mut rng, &[Manifold::S1, Manifold::S1]);
        let (vq, vqd) = (
            SVector::<f64, 4>::from_column_slice(&q),
            SVector::<f64, 4>::from_column_slice(&qd),
        );
        let f: Vec<f64> = c
            .f_term_1(&vq, &vqd)
            .iter()
            .chain(c.f_term_2(&vq, &vqd).iter())
            .copied()
            .collect();
        assert!(rel(&p.f_terms(&defaults, &q, &qd), &f) <= TOL);
        let m = p.mass_matrix(&defaults, &q);
        let m12 = c.mass_block_1_2(&vq);
        // Block (1, 2) sits in rows 0..2, columns 2..4 of the column-major 4 × 4 matrix.
        for r in 0..2 {
            for col in 0..2 {
                assert!((m[(2 + col) * 4 + r] - m12[(r, col)]).abs() <= TOL);
            }
        }
    }
}

#[test]
fn a_model_beyond_the_dispatched_shapes_is_refused_with_a_message() {
    let source = "furuta_core::pendulum! {
        /// Four links.
        pub model Four {
            parameters { m: mass = 1.0, l: length = 1.0 }
            links { a: S1, b: S1, c: S1, d: S1 }
            masses {
                pa: m at l * C * a,
                pb: m at l * C * a + l * C * b,
                pc: m at l * C * a + l * C * b + l * C * c,
                pd: m at l * C * a + l * C * b + l * C * c + l * C * d,
            }
        }
    }";
    let p = Arc::new(Program::from_source(source).expect("a valid model"));
    struct Never;
    impl interpreted::Visitor for Never {
        type Output = ();
        fn visit<M, const NQ: usize, const NU: usize>(self, _: M)
        where
            M: Model<NQ, NU, Scalar = f64> + Send + Sync,
        {
            panic!("a four-link model is not dispatched");
        }
    }
    let e = interpreted::visit(p, Never).expect_err("refused");
    assert!(e.contains("up to 3 links") && e.contains("4 links"), "{e}");
}
