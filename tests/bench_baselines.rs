//! The benchmark's baselines compute the same accelerations as the generated code.
//!
//! Random angle states are mapped to ambient states through the charts of
//! `benches/baselines.rs` (`q1 = (cos θ, sin θ)`, `q2 = (sin φ, cos φ)` on S¹,
//! `q2 = (sin φ cos ψ, sin φ sin ψ, cos φ)` on S²); the generated forward dynamics must agree with
//! the hand-reduced global equations, with the angle-coordinate closed form mapped through the
//! chart, and with the run-time automatic-differentiation route. The chains of the scaling
//! benchmark are checked against the automatic-differentiation route too.

#[allow(dead_code)]
#[path = "../benches/baselines.rs"]
mod baselines;
#[allow(dead_code)]
#[path = "../benches/chains.rs"]
mod chains;

use baselines::states::{self, Rng, Uniform};
use baselines::{ad, angles, charts, hand};
use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SVector, Vector1};
use furuta::Model;

fn close<const N: usize>(what: &str, a: &SVector<f64, N>, b: &SVector<f64, N>) {
    let err = (a - b).norm();
    assert!(
        err <= 1e-9 * (1.0 + a.norm()),
        "{what}: {a:?} vs {b:?} (error {err:e})"
    );
}

const TRIALS: usize = 200;

/// Parameters away from the defaults, so that no coefficient is tested at one value only.
fn params<M, const NQ: usize, const NU: usize>(rng: &mut Rng) -> M
where
    M: Model<NQ, NU, Scalar = f64> + Default,
{
    let mut m = M::default();
    for i in 0..M::PARAMETERS.len() {
        let v = m.parameter(i).unwrap_or(1.0) * rng.uniform(0.5, 2.0);
        assert!(m.set_parameter(i, v));
    }
    m
}

#[test]
fn conventional_baselines_agree_with_generated() {
    let mut rng = states::rng(1);
    for _ in 0..TRIALS {
        let p: Conventional = params(&mut rng);
        let x = [rng.uniform(-3.2, 3.2), rng.uniform(-3.2, 3.2)];
        let xd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let u = Vector1::new(rng.uniform(-1.0, 1.0));
        let xdd = angles::conventional(&p, &x, &xd, u[0]);
        let (q, qd, qdd_chart) = charts::s1s1(&x, &xd, &xdd);
        let qdd = p.forward_dynamics(&q, &qd, &u);
        close("hand", &qdd, &hand::conventional(&p, &q, &qd, &u));
        close("angles", &qdd, &qdd_chart);
        let qdd_ad = ad::forward_dynamics::<_, 4, 8, 2>(&p, &q, &qd, u.as_slice());
        close("ad", &qdd, &qdd_ad.expect("regular"));
    }
}

#[test]
fn modified_2dof_baselines_agree_with_generated() {
    let mut rng = states::rng(2);
    for _ in 0..TRIALS {
        let p: Modified2Dof = params(&mut rng);
        let x = [rng.uniform(-3.2, 3.2), rng.uniform(-3.2, 3.2)];
        let xd = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
        let u = Vector1::new(rng.uniform(-1.0, 1.0));
        let xdd = angles::modified_2dof(&p, &x, &xd, u[0]);
        let (q, qd, qdd_chart) = charts::s1s1(&x, &xd, &xdd);
        let qdd = p.forward_dynamics(&q, &qd, &u);
        close("hand", &qdd, &hand::modified_2dof(&p, &q, &qd, &u));
        close("angles", &qdd, &qdd_chart);
        let qdd_ad = ad::forward_dynamics::<_, 4, 8, 2>(&p, &q, &qd, u.as_slice());
        close("ad", &qdd, &qdd_ad.expect("regular"));
    }
}

#[test]
fn modified_3dof_baselines_agree_with_generated() {
    let mut rng = states::rng(3);
    for _ in 0..TRIALS {
        let p: Modified3Dof = params(&mut rng);
        // Away from the poles of the spherical chart.
        let x = [
            rng.uniform(-3.2, 3.2),
            rng.uniform(0.2, 2.9),
            rng.uniform(-3.2, 3.2),
        ];
        let xd = [
            rng.uniform(-5.0, 5.0),
            rng.uniform(-5.0, 5.0),
            rng.uniform(-5.0, 5.0),
        ];
        let u = Vector1::new(rng.uniform(-1.0, 1.0));
        let xdd = angles::modified_3dof(&p, &x, &xd, u[0]);
        let (q, qd, qdd_chart) = charts::s1s2(&x, &xd, &xdd);
        let qdd = p.forward_dynamics(&q, &qd, &u);
        close("hand", &qdd, &hand::modified_3dof(&p, &q, &qd, &u));
        close("angles", &qdd, &qdd_chart);
        let qdd_ad = ad::forward_dynamics::<_, 5, 10, 2>(&p, &q, &qd, u.as_slice());
        close("ad", &qdd, &qdd_ad.expect("regular"));
    }
}

#[test]
fn hand_reduced_3dof_is_global() {
    // The ω-form and the generated code stay finite and agree at the poles of the angle chart
    // (upright and hanging), where the closed form in angles divides by sin φ.
    let p = Modified3Dof::default();
    let mut rng = states::rng(4);
    for z in [1.0, -1.0] {
        let th: f64 = rng.uniform(-3.0, 3.0);
        let q = SVector::<f64, 5>::new(th.cos(), th.sin(), 0.0, 0.0, z);
        let w = rng.uniform(-2.0, 2.0);
        let qd = SVector::<f64, 5>::new(
            -th.sin() * w,
            th.cos() * w,
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            0.0,
        );
        let u = Vector1::new(0.3);
        let qdd = p.forward_dynamics(&q, &qd, &u);
        assert!(qdd.iter().all(|v| v.is_finite()));
        close("hand at pole", &qdd, &hand::modified_3dof(&p, &q, &qd, &u));
        let qdd_ad = ad::forward_dynamics::<_, 5, 10, 2>(&p, &q, &qd, u.as_slice());
        close("ad at pole", &qdd, &qdd_ad.expect("regular"));
    }
}

#[test]
fn chains_agree_with_automatic_differentiation() {
    let mut rng = states::rng(5);
    macro_rules! check {
        ($m:ident, $n:literal, $ty:ident, $nq:literal, $n2:literal) => {{
            let model = chains::$ty::default();
            let mech = ad::Chain::<$nq, $n>::of(&model);
            for _ in 0..5 {
                let (q, qd) = states::chain::<$nq>(&mut rng, $nq / $n);
                let none = SVector::<f64, 0>::zeros();
                let qdd = model.forward_dynamics(&q, &qd, &none);
                let qdd_ad = ad::forward_dynamics::<_, $nq, $n2, $n>(&mech, &q, &qd, &[]);
                close(stringify!($ty), &qdd, &qdd_ad.expect("regular"));
                let r = model.residual(&q, &qd, &qdd, &none);
                assert!(r.norm() < 1e-9 * (1.0 + qdd.norm()), "{}", stringify!($ty));
            }
        }};
    }
    chains::for_each_chain!(check);
}

/// `ops(2n) ≤ 8 ops(n)` for n = 2, 3, 4: what a count `a n³ + b n² + c n + d` with
/// non-negative coefficients satisfies, i.e. growth no faster than n³.
#[test]
fn chain_operation_counts_grow_at_most_cubically() {
    let mut counts: Vec<(&str, usize, &str, u32)> = Vec::new();
    macro_rules! collect {
        ($m:ident, $n:literal, $ty:ident, $nq:literal, $n2:literal) => {
            for (name, ops) in chains::$ty::<f64>::OPS {
                counts.push((stringify!($m), $n, name, ops.total()));
            }
        };
    }
    chains::for_each_chain!(collect);
    let count = |m: &str, n: usize, f: &str| {
        counts
            .iter()
            .find(|c| c.0 == m && c.1 == n && c.2 == f)
            .map(|c| c.3)
            .expect("every chain has every method")
    };
    for m in ["S1", "S2"] {
        for f in [
            "forward_dynamics",
            "mass_matrix",
            "residual",
            "kinetic_energy",
        ] {
            for n in 2..=4 {
                let (a, b) = (count(m, n, f), count(m, 2 * n, f));
                assert!(
                    b <= 8 * a,
                    "{m} {f}: ops({}) = {b} > 8 ops({n}) = {}",
                    2 * n,
                    8 * a
                );
            }
        }
    }
}

furuta::pendulum! {
    /// An arm with a spherical pendulum whose first mass also rides up and down with the
    /// pendulum's height, so that the S² mass block `m22 = (m1 e3 e3ᵀ + m2 I) L2²` is not
    /// isotropic.
    pub model Anisotropic {
        parameters { m1: mass = 0.3, m2: mass = 0.2, L1: length = 0.4, L2: length = 0.5, g: real = 9.81 }
        links { q1: S1, q2: S2 }
        masses {
            slider: m1 at L1 * C * q1 + L2 * (e3^T * q2) * e3,
            tip: m2 at L1 * C * q1 + L2 * q2,
        }
        gravity g;
        torques { u on q1 }
    }
}

impl ad::Mechanism<5, 2> for Anisotropic {
    fn link_dims(&self) -> &[usize] {
        &[2, 3]
    }
    fn masses(&self) -> [f64; 2] {
        [self.m1, self.m2]
    }
    fn gravity(&self) -> f64 {
        self.g
    }
    fn positions<D: num_dual::DualNum<Primitive = f64> + Copy>(&self, q: &[D; 5]) -> [[D; 3]; 2] {
        let (x, y) = (q[0] * self.L1, q[1] * self.L1);
        [
            [x, y, q[4] * self.L2],
            [x + q[2] * self.L2, y + q[3] * self.L2, q[4] * self.L2],
        ]
    }
    fn generalized_force(&self, q: &SVector<f64, 5>, input: &[f64]) -> SVector<f64, 5> {
        SVector::<f64, 5>::from_column_slice(&[-input[0] * q[1], input[0] * q[0], 0.0, 0.0, 0.0])
    }
}

#[test]
fn anisotropic_sphere_block_agrees_with_automatic_differentiation() {
    // The regularisation of the S² block (λ q qᵀ, λ = tr(m22)/3) must not change q̈ when m22 is
    // not a multiple of the identity.
    let mut rng = states::rng(6);
    for _ in 0..TRIALS {
        let p: Anisotropic = params(&mut rng);
        let (th, w) = (rng.uniform(-3.2, 3.2), rng.uniform(-3.0, 3.0));
        let (s, sd) = states::chain::<3>(&mut rng, 3);
        let q = SVector::<f64, 5>::new(th.cos(), th.sin(), s[0], s[1], s[2]);
        let qd = SVector::<f64, 5>::new(-th.sin() * w, th.cos() * w, sd[0], sd[1], sd[2]);
        let u = Vector1::new(rng.uniform(-1.0, 1.0));
        let qdd = p.forward_dynamics(&q, &qd, &u);
        let qdd_ad = ad::forward_dynamics::<_, 5, 10, 2>(&p, &q, &qd, u.as_slice());
        close("anisotropic", &qdd, &qdd_ad.expect("regular"));
        assert!(p.residual(&q, &qd, &qdd, &u).norm() < 1e-9 * (1.0 + qdd.norm()));
    }
}

furuta::pendulum! {
    /// An arm on S¹ carrying six spherical links, driven at the arm: 19 reduced unknowns, so
    /// its forward dynamics and Jacobians take the looped solve (as the (S²)ⁿ chains from
    /// n = 6 on), with an S¹ link and an input (which those chains lack).
    pub model ArmSixSpheres {
        parameters {
            m1: mass = 0.3, m2: mass = 0.1, m3: mass = 0.2, m4: mass = 0.15,
            m5: mass = 0.25, m6: mass = 0.1, m7: mass = 0.05,
            L1: length = 0.4, L2: length = 0.3, L3: length = 0.25, L4: length = 0.2,
            L5: length = 0.35, L6: length = 0.15, L7: length = 0.1, g: real = 9.81,
        }
        links { q1: S1, q2: S2, q3: S2, q4: S2, q5: S2, q6: S2, q7: S2 }
        masses {
            b1: m1 at L1 * C * q1,
            b2: m2 at L1 * C * q1 + L2 * q2,
            b3: m3 at L1 * C * q1 + L2 * q2 + L3 * q3,
            b4: m4 at L1 * C * q1 + L2 * q2 + L3 * q3 + L4 * q4,
            b5: m5 at L1 * C * q1 + L2 * q2 + L3 * q3 + L4 * q4 + L5 * q5,
            b6: m6 at L1 * C * q1 + L2 * q2 + L3 * q3 + L4 * q4 + L5 * q5 + L6 * q6,
            b7: m7 at L1 * C * q1 + L2 * q2 + L3 * q3 + L4 * q4 + L5 * q5 + L6 * q6 + L7 * q7,
        }
        gravity g;
        torques { u on q1 }
    }
}

/// `forward_dynamics_jacobians` against forward-mode dual numbers through `forward_dynamics`
/// (one evaluation per column), and its `q̈` against `forward_dynamics`, at random states and
/// parameters.
fn jacobians_match_dual_numbers<M, MD, const NQ: usize, const NU: usize>(
    rng: &mut Rng,
    dims: &[usize],
    trials: usize,
) where
    M: Model<NQ, NU, Scalar = f64> + Default,
    MD: Model<NQ, NU, Scalar = num_dual::Dual64> + Default,
{
    use num_dual::Dual64;
    for _ in 0..trials {
        let m: M = params(rng);
        let mut md = MD::default();
        for i in 0..M::PARAMETERS.len() {
            let p = m.parameter(i).expect("parameter");
            assert!(md.set_parameter(i, Dual64::from_re(p)));
        }
        let (q, qd) = states::tangent::<NQ>(rng, dims);
        let u = SVector::<f64, NU>::from_fn(|_, _| rng.uniform(-1.0, 1.0));
        let j = m.forward_dynamics_jacobians(&q, &qd, &u);
        let qdd = m.forward_dynamics(&q, &qd, &u);
        close("qdd", &j.qdd, &qdd);
        let lift = |x: &SVector<f64, NQ>, k: Option<usize>| {
            SVector::<Dual64, NQ>::from_fn(|i, _| Dual64::new(x[i], f64::from(k == Some(i))))
        };
        let lift_u = |k: Option<usize>| {
            SVector::<Dual64, NU>::from_fn(|i, _| Dual64::new(u[i], f64::from(k == Some(i))))
        };
        let scale = 1.0 + qdd.norm();
        let check = |what: &str, col: SVector<f64, NQ>, dual: SVector<Dual64, NQ>| {
            let err = (col - dual.map(|x| x.eps)).norm();
            assert!(err <= 1e-9 * scale, "{what}: error {err:e}");
            close(what, &dual.map(|x| x.re), &qdd);
        };
        for k in 0..NQ {
            let d = md.forward_dynamics(&lift(&q, Some(k)), &lift(&qd, None), &lift_u(None));
            check("∂q̈/∂q", j.q.column(k).into_owned(), d);
            let d = md.forward_dynamics(&lift(&q, None), &lift(&qd, Some(k)), &lift_u(None));
            check("∂q̈/∂q̇", j.qd.column(k).into_owned(), d);
        }
        for k in 0..NU {
            let d = md.forward_dynamics(&lift(&q, None), &lift(&qd, None), &lift_u(Some(k)));
            check("∂q̈/∂u", j.u.column(k).into_owned(), d);
        }
    }
}

/// The looped solve (the (S²)⁶ … (S²)⁸ chains and a mixed S¹ × (S²)⁶ model with an input):
/// forward dynamics against the run-time route (the chains, above) or the generated residual
/// (the equations before reduction: the mixed model), and Jacobians against dual numbers.
#[test]
fn looped_solve_jacobians_agree_with_dual_numbers() {
    let mut rng = states::rng(11);
    jacobians_match_dual_numbers::<chains::ChainS2x6, chains::ChainS2x6<num_dual::Dual64>, 18, 0>(
        &mut rng, &[3; 6], 3,
    );
    jacobians_match_dual_numbers::<chains::ChainS2x8, chains::ChainS2x8<num_dual::Dual64>, 24, 0>(
        &mut rng, &[3; 8], 2,
    );
    let dims = [2, 3, 3, 3, 3, 3, 3];
    jacobians_match_dual_numbers::<ArmSixSpheres, ArmSixSpheres<num_dual::Dual64>, 20, 1>(
        &mut rng, &dims, 3,
    );
    let m = ArmSixSpheres::default();
    for _ in 0..5 {
        let (q, qd) = states::tangent::<20>(&mut rng, &dims);
        let u = Vector1::new(rng.uniform(-1.0, 1.0));
        let qdd = m.forward_dynamics(&q, &qd, &u);
        let r = m.residual(&q, &qd, &qdd, &u);
        assert!(r.norm() < 1e-9 * (1.0 + qdd.norm()), "residual {r:?}");
    }
}
