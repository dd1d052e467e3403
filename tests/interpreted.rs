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
use furuta::{Manifold, Model, ParameterInfo, ParameterKind, State, WithScalar};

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

/// Random parameters of each kind around the defaults (the file's, so the same for both sides).
fn parameters(rng: &mut Rng, info: &[ParameterInfo]) -> Vec<f64> {
    info.iter()
        .map(|p| match p.kind {
            ParameterKind::Real => p.default * rng.range(-2.0, 2.0),
            _ => p.default.max(1e-3) * rng.range(0.5, 2.0),
        })
        .collect()
}

/// The manifolds of a file's links, as the runtime names them.
fn manifolds(p: &Program) -> Vec<Manifold> {
    p.manifolds()
        .iter()
        .map(|m| match m {
            furuta_codegen::check::Manifold::S1 => Manifold::S1,
            furuta_codegen::check::Manifold::S2 => Manifold::S2,
        })
        .collect()
}

/// Every method's value at random states and parameters, then the end states of short runs of
/// the three integrators: `(what, trial, values)`. Recorded by the same generic code for the
/// compiled and for the interpreted model, then compared; so this body is instantiated once per
/// shape rather than once per pair of shapes.
type Record = Vec<(&'static str, usize, Vec<f64>)>;

/// The record of `model` (see [`Record`]); `info` and `links` come from the model's file.
fn record<M, const NQ: usize, const NU: usize>(
    model: &M,
    info: &[ParameterInfo],
    links: &[Manifold],
) -> Record
where
    M: Model<NQ, NU, Scalar = f64>,
{
    assert_eq!(M::MANIFOLDS, links);
    let mut out: Record = Vec::new();
    let mut rng = Rng::new(0x1e7e_5eed);
    for trial in 0..60 {
        let mut m = model.clone();
        if trial > 0 {
            for (k, v) in parameters(&mut rng, info).into_iter().enumerate() {
                assert!(m.set_parameter(k, v));
            }
        }
        let (q, qd) = state(&mut rng, links);
        let q = SVector::<f64, NQ>::from_column_slice(&q);
        let qd = SVector::<f64, NQ>::from_column_slice(&qd);
        let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let qdd = SVector::<f64, NQ>::from_fn(|_, _| rng.range(-5.0, 5.0));
        let mut put = |what: &'static str, v: &[f64]| out.push((what, trial, v.to_vec()));
        let positions: Vec<f64> = m
            .mass_positions(&q)
            .iter()
            .flat_map(|x| x.iter().copied())
            .collect();
        put("positions", &positions);
        put("T", &[m.kinetic_energy(&q, &qd)]);
        put("U", &[m.potential_energy(&q)]);
        put("E", &[m.energy(&q, &qd)]);
        put("L", &[m.lagrangian(&q, &qd)]);
        put("M", m.mass_matrix(&q).as_slice());
        put("dT/dq", m.kinetic_gradient(&q, &qd).as_slice());
        put("dU/dq", m.potential_gradient(&q).as_slice());
        put("d(M qd)/dq", m.momentum_jacobian(&q, &qd).as_slice());
        let (a, b) = m.kinetic_gradient_jacobians(&q, &qd);
        put("dK/dq", a.as_slice());
        put("dK/dqd", b.as_slice());
        put("tau", m.generalized_force(&q, &qd, &u).as_slice());
        put(
            "dtau/dqd",
            m.generalized_force_velocity_jacobian(&q, &qd, &u)
                .as_slice(),
        );
        let g = m.input_matrix(&q);
        put("G", g.as_slice());
        // τ is affine in u: τ(q, q̇, u) = τ(q, q̇, 0) + G(q) u (an independent check of `G`).
        let tau0 = m.generalized_force(&q, &qd, &SVector::zeros());
        let affine = tau0 + g * u - m.generalized_force(&q, &qd, &u);
        assert!(
            affine.norm() <= 1e-12 * (1.0 + tau0.norm() + (g * u).norm()),
            "{} trial {trial}: τ − τ₀ − G u = {affine}",
            M::NAME
        );
        put("residual", m.residual(&q, &qd, &qdd, &u).as_slice());
        let fd = m.forward_dynamics(&q, &qd, &u);
        put("qdd", fd.as_slice());
        // The accelerations solve the model's own equations of motion (the residuals of both
        // sides agree at random accelerations above, so this holds across the two).
        let mm = DMatrix::from_column_slice(NQ, NQ, m.mass_matrix(&q).as_slice());
        let scale = (mm.norm() * fd.norm()).max(1.0);
        let r = m.residual(&q, &qd, &fd, &u).norm();
        assert!(
            r <= 1e-11 * scale,
            "{} trial {trial}: residual {r:e}",
            M::NAME
        );
        let j = m.forward_dynamics_jacobians(&q, &qd, &u);
        put("jacobian qdd", j.qdd.as_slice());
        put("jacobian q", j.q.as_slice());
        put("jacobian qd", j.qd.as_slice());
        put("jacobian u", j.u.as_slice());
    }
    out.extend(integrator_runs(model, links));
    out
}

/// RK4 with projection, Dormand–Prince and the variational integrator from one random state: the
/// end states (a short run, so that the motion's sensitivity has not amplified round-off beyond
/// 1e-10).
fn integrator_runs<M, const NQ: usize, const NU: usize>(m: &M, links: &[Manifold]) -> Record
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut rng = Rng::new(7);
    let (q, qd) = state(&mut rng, links);
    let s = State::<NQ>::new(
        M::MANIFOLDS,
        SVector::from_column_slice(&q),
        SVector::from_column_slice(&qd),
    )
    .expect("a state on the manifold");
    let u = |t: f64, _: &SVector<f64, NQ>, _: &SVector<f64, NQ>| {
        SVector::<f64, NU>::from_element(0.1 * t.cos())
    };
    let end = |s: &State<NQ>| -> Vec<f64> { s.q().iter().chain(s.qd().iter()).copied().collect() };
    let rk4 = Rk4::new(1e-3)
        .integrate_steps(m, &s, 0.0, 200, u, |_, _| {})
        .expect("runs");
    let lgvi = Lgvi::new(1e-3)
        .integrate_steps(m, &s, 0.0, 100, u, |_, _| {})
        .expect("runs");
    let dopri = DormandPrince::new(1e-10, 1e-10)
        .integrate_until(m, &s, 0.0, 0.2, u, |_, _| {})
        .expect("runs");
    vec![
        ("rk4", 0, end(&rk4.state)),
        ("lgvi", 0, end(&lgvi.state)),
        ("dopri", 0, end(&dopri.state)),
    ]
}

/// The compiled model of a file: its metadata against the file's, and its record.
struct Compiled {
    program: Arc<Program>,
}

impl Visitor for Compiled {
    type Output = Record;
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, model: M) -> Record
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
        record(&model, info.parameters, info.manifolds)
    }
}

/// The interpreted model of a file: its dimensions, and its record.
struct Interpreted {
    info: Info,
    links: Vec<Manifold>,
}

impl interpreted::Visitor for Interpreted {
    type Output = Record;
    fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Record
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync,
    {
        assert_eq!(NU, self.info.torques.len());
        record(&model, self.info.parameters, &self.links)
    }
}

#[test]
fn interpreted_and_compiled_agree_on_every_shipped_model() {
    assert!(!MODELS.is_empty());
    for entry in MODELS {
        let program = program(entry.file);
        let compiled = furuta::models::visit(
            entry.name,
            Compiled {
                program: program.clone(),
            },
        )
        .expect("a shipped model");
        let links = manifolds(&program);
        let info = Info::leak(&program);
        let interp = interpreted::visit(program, Interpreted { info, links })
            .expect("every shipped model has a shape the interpreter dispatches");
        assert_eq!(compiled.len(), interp.len(), "{}", entry.name);
        for ((what, trial, c), (what_i, _, i)) in compiled.iter().zip(&interp) {
            assert_eq!(what, what_i);
            let tol = match *what {
                "rk4" | "lgvi" | "dopri" => 1e-10,
                _ => TOL,
            };
            let r = rel(i, c);
            assert!(
                r <= tol,
                "{} {what}, trial {trial}: {r:e}\n{i:?}\n{c:?}",
                entry.name
            );
        }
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
