//! The generated Jacobians of the forward dynamics against three independent sources: exact
//! forward-mode dual numbers through the generated `forward_dynamics`, central differences of
//! it (in ambient coordinates), and, along directions tangent to TQ, an angle-coordinate model
//! of the conventional pendulum differentiated with dual numbers.

mod common;

use common::Rng;
use furuta::models::{Conventional, Lab, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SMatrix, SVector, Vector1, Vector4};
use furuta::{Jacobians, Manifold, Model, ParameterKind};
use num_dual::Dual64;

const TRIALS: usize = 120;

furuta::pendulum! {
    /// An arm with two spherical links; the first swings in the arm's rotating frame, so the
    /// mass blocks coupling it to the arm depend on both links.
    pub model ArmTwoSpheres {
        parameters {
            m1: mass = 0.2, m2: mass = 0.1, m3: mass = 0.15,
            L1: length = 0.3, L2: length = 0.25, L3: length = 0.2, g: real = 9.81,
        }
        links { q1: S1, q2: S2, q3: S2 }
        masses {
            arm: m1 at L1 * C * q1,
            middle: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * q1 + (e2^T * q2) * C * S * q1 + (e3^T * q2) * e3),
            tip: m3 at L1 * C * q1 + L2 * ((e1^T * q2) * C * q1 + (e2^T * q2) * C * S * q1 + (e3^T * q2) * e3) + L3 * q3,
        }
        gravity g;
        torques { u on q1 }
    }
}

furuta::pendulum! {
    /// A double spherical pendulum: no inputs, so `∂q̈/∂u` has no columns.
    pub model DoubleSpherical {
        parameters { m1: mass = 0.9, m2: mass = 0.6, l1: length = 0.5, l2: length = 0.8, g: real = 9.81 }
        links { q1: S2, q2: S2 }
        masses {
            first: m1 at l1 * q1,
            second: m2 at l1 * q1 + l2 * q2,
        }
        gravity g;
    }
}

furuta::pendulum! {
    /// A unit mass on the unit circle: no parameters, no inputs, no forces (`c` vanishes).
    pub model FreeCircle {
        links { q1: S1 }
        masses { tip: 1 at C * q1 }
    }
}

/// Random valid parameters by kind.
fn randomize<M: Model<NQ, NU, Scalar = f64>, const NQ: usize, const NU: usize>(
    m: &mut M,
    rng: &mut Rng,
) {
    for (i, p) in M::PARAMETERS.iter().enumerate() {
        let v = match p.kind {
            ParameterKind::Mass => rng.range(0.05, 2.0),
            ParameterKind::Length => rng.range(0.1, 1.5),
            ParameterKind::Real => rng.range(1.0, 20.0),
            ParameterKind::Inertia => rng.range(1e-5, 1e-2),
            ParameterKind::Damping => rng.range(0.0, 0.05),
            ParameterKind::Resistance => rng.range(1.0, 20.0),
            ParameterKind::MotorConstant => rng.range(0.01, 0.1),
        };
        assert!(m.set_parameter(i, v));
    }
}

/// A random point of TQ for the model's manifolds.
fn state<const NQ: usize>(
    manifolds: &[Manifold],
    rng: &mut Rng,
) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
    let mut q = SVector::<f64, NQ>::zeros();
    let mut v = SVector::<f64, NQ>::zeros();
    let mut o = 0;
    for m in manifolds {
        match m {
            Manifold::S1 => {
                let (a, b) = rng.s1(3.0);
                q.fixed_rows_mut::<2>(o).copy_from(&a);
                v.fixed_rows_mut::<2>(o).copy_from(&b);
            }
            Manifold::S2 => {
                let (a, b) = rng.s2(3.0);
                q.fixed_rows_mut::<3>(o).copy_from(&a);
                v.fixed_rows_mut::<3>(o).copy_from(&b);
            }
        }
        o += m.ambient();
    }
    (q, v)
}

/// The same parameters in dual numbers (zero derivative part).
fn dual_model<M, MD, const NQ: usize, const NU: usize>(m: &M) -> MD
where
    M: Model<NQ, NU, Scalar = f64>,
    MD: Model<NQ, NU, Scalar = Dual64> + Default,
{
    let mut md = MD::default();
    for i in 0..M::PARAMETERS.len() {
        let p = m.parameter(i).expect("parameter");
        assert!(md.set_parameter(i, Dual64::from_re(p)));
    }
    md
}

/// `∂q̈/∂(q, q̇, u)` column by column, each by one forward-mode dual evaluation of the
/// generated `forward_dynamics`.
fn dual_jacobians<MD, const NQ: usize, const NU: usize>(
    md: &MD,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Triple<NQ, NU>
where
    MD: Model<NQ, NU, Scalar = Dual64>,
{
    let lift = |x: &SVector<f64, NQ>, k: Option<usize>| {
        SVector::<Dual64, NQ>::from_fn(|i, _| Dual64::new(x[i], f64::from(k == Some(i))))
    };
    let lift_u = |k: Option<usize>| {
        SVector::<Dual64, NU>::from_fn(|i, _| Dual64::new(u[i], f64::from(k == Some(i))))
    };
    let mut jq = SMatrix::<f64, NQ, NQ>::zeros();
    let mut jqd = SMatrix::<f64, NQ, NQ>::zeros();
    let mut ju = SMatrix::<f64, NQ, NU>::zeros();
    for k in 0..NQ {
        let a = md.forward_dynamics(&lift(q, Some(k)), &lift(qd, None), &lift_u(None));
        jq.set_column(k, &a.map(|x| x.eps));
        let a = md.forward_dynamics(&lift(q, None), &lift(qd, Some(k)), &lift_u(None));
        jqd.set_column(k, &a.map(|x| x.eps));
    }
    for k in 0..NU {
        let a = md.forward_dynamics(&lift(q, None), &lift(qd, None), &lift_u(Some(k)));
        ju.set_column(k, &a.map(|x| x.eps));
    }
    (jq, jqd, ju)
}

type Triple<const NQ: usize, const NU: usize> = (
    SMatrix<f64, NQ, NQ>,
    SMatrix<f64, NQ, NQ>,
    SMatrix<f64, NQ, NU>,
);

/// Central differences of `forward_dynamics` in the ambient coordinates with step `h`.
fn central<M, const NQ: usize, const NU: usize>(
    m: &M,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    h: f64,
) -> Triple<NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut jq = SMatrix::<f64, NQ, NQ>::zeros();
    let mut jqd = SMatrix::<f64, NQ, NQ>::zeros();
    let mut ju = SMatrix::<f64, NQ, NU>::zeros();
    for k in 0..NQ {
        let mut e = SVector::<f64, NQ>::zeros();
        e[k] = h;
        let d = m.forward_dynamics(&(q + e), qd, u) - m.forward_dynamics(&(q - e), qd, u);
        jq.set_column(k, &(d / (2.0 * h)));
        let d = m.forward_dynamics(q, &(qd + e), u) - m.forward_dynamics(q, &(qd - e), u);
        jqd.set_column(k, &(d / (2.0 * h)));
    }
    for k in 0..NU {
        let mut e = SVector::<f64, NU>::zeros();
        e[k] = h;
        let d = m.forward_dynamics(q, qd, &(u + e)) - m.forward_dynamics(q, qd, &(u - e));
        ju.set_column(k, &(d / (2.0 * h)));
    }
    (jq, jqd, ju)
}

/// Central differences with one Richardson step, `(4 D(h/2) − D(h)) / 3` (error O(h⁴)).
fn fd_jacobians<M, const NQ: usize, const NU: usize>(
    m: &M,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Triple<NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let h = 1e-5;
    let (a, b, c) = central(m, q, qd, u, h);
    let (x, y, z) = central(m, q, qd, u, h / 2.0);
    (
        (x * 4.0 - a) / 3.0,
        (y * 4.0 - b) / 3.0,
        (z * 4.0 - c) / 3.0,
    )
}

/// `|a − b| / max(|b|, 1)` in the Frobenius norm.
fn rel_m<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

/// Worst relative differences (against duals, against differences) over random states and
/// parameters; also checks that `qdd` is `forward_dynamics` bit for bit.
fn check<M, MD, const NQ: usize, const NU: usize>(seed: u64) -> (f64, f64)
where
    M: Model<NQ, NU, Scalar = f64> + Default,
    MD: Model<NQ, NU, Scalar = Dual64> + Default,
{
    let mut rng = Rng::new(seed);
    let (mut worst_dual, mut worst_fd) = (0.0f64, 0.0f64);
    for _ in 0..TRIALS {
        let mut m = M::default();
        randomize(&mut m, &mut rng);
        let md: MD = dual_model(&m);
        let (q, qd) = state::<NQ>(M::MANIFOLDS, &mut rng);
        let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-2.0, 2.0));
        let j: Jacobians<f64, NQ, NU> = m.forward_dynamics_jacobians(&q, &qd, &u);
        assert_eq!(j.qdd, m.forward_dynamics(&q, &qd, &u), "{}: q̈", M::NAME);
        let (dq, dqd, du) = dual_jacobians(&md, &q, &qd, &u);
        let (fq, fqd, fu) = fd_jacobians(&m, &q, &qd, &u);
        let e_dual = rel_m(&j.q, &dq)
            .max(rel_m(&j.qd, &dqd))
            .max(rel_m(&j.u, &du));
        let e_fd = rel_m(&j.q, &fq)
            .max(rel_m(&j.qd, &fqd))
            .max(rel_m(&j.u, &fu));
        assert!(
            e_dual < 1e-12,
            "{}: against duals {e_dual:e}\n{}{}",
            M::NAME,
            j.q,
            dq
        );
        assert!(e_fd < 1e-7, "{}: against differences {e_fd:e}", M::NAME);
        worst_dual = worst_dual.max(e_dual);
        worst_fd = worst_fd.max(e_fd);
    }
    eprintln!(
        "{}: worst relative difference against duals {worst_dual:.1e}, against central differences {worst_fd:.1e}",
        M::NAME
    );
    (worst_dual, worst_fd)
}

#[test]
fn conventional_jacobians_are_exact() {
    check::<Conventional, Conventional<Dual64>, 4, 1>(1);
}

#[test]
fn modified_2dof_jacobians_are_exact() {
    check::<Modified2Dof, Modified2Dof<Dual64>, 4, 1>(2);
}

#[test]
fn lab_jacobians_with_friction_and_motor_are_exact() {
    check::<Lab, Lab<Dual64>, 4, 1>(4);
}

#[test]
fn modified_3dof_jacobians_are_exact() {
    check::<Modified3Dof, Modified3Dof<Dual64>, 5, 1>(3);
}

#[test]
fn chain_with_spherical_links_jacobians_are_exact() {
    check::<ArmTwoSpheres, ArmTwoSpheres<Dual64>, 8, 1>(4);
}

#[test]
fn model_without_inputs_jacobians_are_exact() {
    check::<DoubleSpherical, DoubleSpherical<Dual64>, 6, 0>(5);
}

#[test]
fn model_without_parameters_or_forces_jacobians_are_exact() {
    check::<FreeCircle, FreeCircle<Dual64>, 2, 0>(8);
}

/// The conventional pendulum's chart `(θ, β) ↦ q`, with velocities and accelerations.
fn chart<D: num_dual::DualNum<Primitive = f64> + Copy>(
    th: D,
    b: D,
    thd: D,
    bd: D,
    thdd: D,
    bdd: D,
) -> [[D; 4]; 3] {
    let (st, ct) = th.sin_cos();
    let (sb, cb) = b.sin_cos();
    [
        [ct, st, cb, sb],
        [-st * thd, ct * thd, -sb * bd, cb * bd],
        // d²/dt² (cos θ, sin θ) = θ̈ S q − θ̇² q.
        [
            -st * thdd - ct * thd * thd,
            ct * thdd - st * thd * thd,
            -sb * bdd - cb * bd * bd,
            cb * bdd - sb * bd * bd,
        ],
    ]
}

/// Along every direction tangent to TQ (and the input), the generated Jacobians predict the
/// change of q̈ that the angle-coordinate model gives: with angles `a = (θ, β, θ̇, β̇, u)` and
/// a direction `δa`, `d/dε q̈(a + ε δa) = J_q δq + J_q̇ δq̇ + J_u δu` with `(δq, δq̇)` the chart's
/// derivative, which is tangent to TQ (`q_iᵀ δq_i = 0`, `q_iᵀ δq̇_i + δq_iᵀ q̇_i = 0`).
#[test]
fn conventional_jacobians_match_an_angle_coordinate_model_along_tangent_directions() {
    let mut rng = Rng::new(6);
    let mut worst = 0.0f64;
    for _ in 0..TRIALS {
        let p = common::params(&mut rng);
        let (m1, m2, l1, l2, g) = p;
        let c = Conventional {
            m1,
            m2,
            L1: l1,
            L2: l2,
            g,
        };
        let a: [f64; 5] = [
            rng.range(-3.2, 3.2),
            rng.range(-3.2, 3.2),
            rng.range(-4.0, 4.0),
            rng.range(-4.0, 4.0),
            rng.range(-1.0, 1.0),
        ];
        // The five coordinate directions and one random combination.
        let mut dirs: Vec<[f64; 5]> = (0..5)
            .map(|k| std::array::from_fn(|i| f64::from(i == k)))
            .collect();
        dirs.push(std::array::from_fn(|_| rng.range(-1.0, 1.0)));
        for d in dirs {
            let x: [Dual64; 5] = std::array::from_fn(|i| Dual64::new(a[i], d[i]));
            let (thdd, bdd) = common::conventional_angles(p, x[1], x[2], x[3], x[4]);
            let [q, qd, qdd] = chart(x[0], x[1], x[2], x[3], thdd, bdd);
            let re = |v: [Dual64; 4]| Vector4::from_fn(|i, _| v[i].re);
            let eps = |v: [Dual64; 4]| Vector4::from_fn(|i, _| v[i].eps);
            let (q0, qd0) = (re(q), re(qd));
            let (dq, dqd) = (eps(q), eps(qd));
            // The direction is tangent to TQ.
            for o in [0, 2] {
                let qi = q0.fixed_rows::<2>(o);
                assert!(qi.dot(&dq.fixed_rows::<2>(o)).abs() < 1e-14);
                let t = qi.dot(&dqd.fixed_rows::<2>(o))
                    + dq.fixed_rows::<2>(o).dot(&qd0.fixed_rows::<2>(o));
                assert!(t.abs() < 1e-12);
            }
            let j = c.forward_dynamics_jacobians(&q0, &qd0, &Vector1::new(a[4]));
            let predicted = j.q * dq + j.qd * dqd + j.u * Vector1::new(d[4]);
            let expect = eps(qdd);
            let e = (predicted - expect).norm() / expect.norm().max(1.0);
            worst = worst.max(e);
            assert!(e < 1e-10, "{predicted} vs {expect}: {e:e}");
            assert!((j.qdd - re(qdd)).norm() / re(qdd).norm().max(1.0) < 1e-10);
        }
    }
    eprintln!(
        "angle model vs generated Jacobians along TQ, worst relative difference: {worst:.1e}"
    );
}

/// The generated code is generic over the scalar: in `f32` the Jacobians agree with `f64` to
/// single precision.
#[test]
fn jacobians_in_f32_agree_with_f64() {
    let mut rng = Rng::new(7);
    let c64 = Modified3Dof::<f64>::new();
    let c32 = Modified3Dof::<f32>::default();
    for _ in 0..50 {
        let (q, qd) = state::<5>(Modified3Dof::<f64>::MANIFOLDS, &mut rng);
        let u = Vector1::new(rng.range(-1.0, 1.0));
        let j64 = c64.forward_dynamics_jacobians(&q, &qd, &u);
        let j32 = c32.forward_dynamics_jacobians(&q.cast(), &qd.cast(), &u.cast());
        assert!(rel_m(&j32.q.cast(), &j64.q) < 1e-4);
        assert!(rel_m(&j32.qd.cast(), &j64.qd) < 1e-4);
        assert!(rel_m(&j32.u.cast(), &j64.u) < 1e-4);
    }
}

/// Off the tangent bundle too, the Jacobians are the exact derivatives of the emitted
/// `forward_dynamics` as an ambient function: on the S¹ links written through the tangential
/// rate `ω = (S q)ᵀ q̇`, `∂ω/∂q = (q̇₂, −q̇₁)` and `∂ω/∂q̇ = (−q₂, q₁)` (which on TS¹ are `ω q`
/// and `S q`; a chain rule that used those would pass the tests on TS¹ and fail here).
fn check_off_the_tangent_bundle<M, MD, const NQ: usize, const NU: usize>(seed: u64)
where
    M: Model<NQ, NU, Scalar = f64> + Default,
    MD: Model<NQ, NU, Scalar = Dual64> + Default,
{
    let mut rng = Rng::new(seed);
    for _ in 0..40 {
        let mut m = M::default();
        randomize(&mut m, &mut rng);
        let md: MD = dual_model(&m);
        let (q, qd) = state::<NQ>(M::MANIFOLDS, &mut rng);
        // Near the manifold (A stays regular), in no way tangent.
        let q = q + SVector::<f64, NQ>::from_fn(|_, _| rng.range(-0.1, 0.1));
        let qd = qd + SVector::<f64, NQ>::from_fn(|_, _| rng.range(-1.0, 1.0));
        let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-2.0, 2.0));
        let j: Jacobians<f64, NQ, NU> = m.forward_dynamics_jacobians(&q, &qd, &u);
        assert_eq!(j.qdd, m.forward_dynamics(&q, &qd, &u), "{}: q̈", M::NAME);
        let (dq, dqd, du) = dual_jacobians(&md, &q, &qd, &u);
        let e = rel_m(&j.q, &dq)
            .max(rel_m(&j.qd, &dqd))
            .max(rel_m(&j.u, &du));
        assert!(e < 1e-11, "{}: off TQ, against duals {e:e}", M::NAME);
    }
}

#[test]
fn jacobians_are_exact_off_the_tangent_bundle() {
    check_off_the_tangent_bundle::<Conventional, Conventional<Dual64>, 4, 1>(11);
    check_off_the_tangent_bundle::<Modified2Dof, Modified2Dof<Dual64>, 4, 1>(12);
    check_off_the_tangent_bundle::<Lab, Lab<Dual64>, 4, 1>(13);
    check_off_the_tangent_bundle::<Modified3Dof, Modified3Dof<Dual64>, 5, 1>(14);
    check_off_the_tangent_bundle::<ArmTwoSpheres, ArmTwoSpheres<Dual64>, 8, 1>(15);
    check_off_the_tangent_bundle::<FreeCircle, FreeCircle<Dual64>, 2, 0>(16);
}
