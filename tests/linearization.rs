//! The paper's §5 analysis through `furuta::analysis`: linearizations at the inverted and
//! hanging equilibria in the paper's local coordinates, checked against mass and stiffness
//! matrices derived by hand (docs/errata.md); the exact linearization at arbitrary states
//! against dual numbers of the composed map `ξ ↦ q(ξ) → f → ξ̈`; controllability verdicts over
//! random parameters; Lie brackets against independent formulas; and stabilization of the
//! inverted conventional pendulum by state feedback designed on the linearization.

mod common;

use common::Rng;
use furuta::analysis::{
    accessibility, controllability, linearize, AnalysisError, Chart, Equilibrium, Linearization,
};
use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{DMatrix, DVector, SVector};
use furuta::{Model, WithScalar};
use num_dual::{Dual64, HyperDual64};

type Params = (f64, f64, f64, f64, f64);

/// §5.1: `M = [[(m1+m2) L1², m2 L1 L2], [m2 L1 L2, m2 L2²]]`, `K = diag(0, ∓m2 g L2)` in
/// `(ξ12, ξ21)` (upper sign inverted).
fn conventional_mk((m1, m2, l1, l2, g): Params, up: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let c = m2 * l1 * l2;
    (
        DMatrix::from_row_slice(2, 2, &[(m1 + m2) * l1 * l1, c, c, m2 * l2 * l2]),
        DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -up * m2 * g * l2]),
    )
}

/// §5.2: `M = diag((m1+m2) L1², m2 L2²)`, `K = diag(0, ∓m2 g L2)`.
fn modified_2dof_mk((m1, m2, l1, l2, g): Params, up: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    (
        DMatrix::from_row_slice(2, 2, &[(m1 + m2) * l1 * l1, 0.0, 0.0, m2 * l2 * l2]),
        DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, -up * m2 * g * l2]),
    )
}

/// §5.3 in `(ξ12, ξ21, ξ22)`: `M = [[(m1+m2) L1², 0, m2 L1 L2], [0, m2 L2², 0], [m2 L1 L2, 0,
/// m2 L2²]]`, `K = diag(0, ∓m2 g L2, ∓m2 g L2)`.
fn modified_3dof_mk((m1, m2, l1, l2, g): Params, up: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let c = m2 * l1 * l2;
    let p = m2 * l2 * l2;
    (
        DMatrix::from_row_slice(3, 3, &[(m1 + m2) * l1 * l1, 0.0, c, 0.0, p, 0.0, c, 0.0, p]),
        DMatrix::from_diagonal(&DVector::from_vec(vec![
            0.0,
            -up * m2 * g * l2,
            -up * m2 * g * l2,
        ])),
    )
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

/// Linearizes `model` at its inverted or hanging equilibrium and checks the configuration, the
/// coordinate names, M, K and B (input on `ξ12`) against the hand derivation.
fn check_paper<M, const NQ: usize>(
    model: &M,
    p: Params,
    mk: fn(Params, f64) -> (DMatrix<f64>, DMatrix<f64>),
    inverted: bool,
    q_expected: &[f64],
    coords: &[&str],
) -> Linearization<NQ, 1>
where
    M: Model<NQ, 1, Scalar = f64>,
{
    let eq = if inverted {
        Equilibrium::inverted(model)
    } else {
        Equilibrium::hanging(model)
    }
    .expect("an equilibrium");
    assert_eq!(eq.q.as_slice(), q_expected, "equilibrium configuration");
    let lin = eq.linearize(model).expect("a linearization");
    assert_eq!(lin.coords, coords);
    let so = lin.second_order().expect("a rest equilibrium");
    let (m, k) = mk(p, if inverted { 1.0 } else { -1.0 });
    assert!(rel(&so.mass, &m) < 1e-12, "M = {} vs {m}", so.mass);
    assert!(
        (&so.stiffness - &k).norm() < 1e-12 * k.norm(),
        "K = {} vs {k}",
        so.stiffness
    );
    assert!(so.damping.norm() < 1e-12 * k.norm());
    let mut b = DMatrix::zeros(coords.len(), 1);
    b[(0, 0)] = 1.0;
    assert!(rel(&so.input, &b) < 1e-12, "B = {}", so.input);
    lin
}

fn max_re<const NQ: usize>(lin: &Linearization<NQ, 1>) -> f64 {
    lin.a
        .complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn conventional_linearizations_reproduce_section_5_1() {
    let mut rng = Rng::new(51);
    for i in 0..20 {
        let p = if i == 0 {
            let d = Conventional::new();
            (d.m1, d.m2, d.L1, d.L2, d.g)
        } else {
            common::params(&mut rng)
        };
        let m = Conventional {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let coords = ["xi12", "xi21"];
        let up = check_paper(&m, p, conventional_mk, true, &[1.0, 0.0, 0.0, 1.0], &coords);
        assert!(max_re(&up) > 0.1, "the inverted pendulum is unstable");
        let c = controllability(&up.a, &up.b);
        assert!(c.controllable && c.rank == 4, "{c:?}");
        let down = check_paper(
            &m,
            p,
            conventional_mk,
            false,
            &[1.0, 0.0, 0.0, -1.0],
            &coords,
        );
        assert!(max_re(&down) < 1e-6, "the hanging pendulum is not unstable");
    }
}

#[test]
fn modified_2dof_linearizations_reproduce_section_5_2() {
    let mut rng = Rng::new(52);
    for _ in 0..20 {
        let p = common::params(&mut rng);
        let m = Modified2Dof {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let coords = ["xi12", "xi21"];
        let up = check_paper(
            &m,
            p,
            modified_2dof_mk,
            true,
            &[1.0, 0.0, 0.0, 1.0],
            &coords,
        );
        assert!(max_re(&up) > 0.1);
        check_paper(
            &m,
            p,
            modified_2dof_mk,
            false,
            &[1.0, 0.0, 0.0, -1.0],
            &coords,
        );
    }
}

#[test]
fn modified_3dof_linearizations_reproduce_section_5_3() {
    let mut rng = Rng::new(53);
    for _ in 0..20 {
        let p = common::params(&mut rng);
        let m = Modified3Dof {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let coords = ["xi12", "xi21", "xi22"];
        let up = check_paper(
            &m,
            p,
            modified_3dof_mk,
            true,
            &[1.0, 0.0, 0.0, 0.0, 1.0],
            &coords,
        );
        assert!(max_re(&up) > 0.1);
        check_paper(
            &m,
            p,
            modified_3dof_mk,
            false,
            &[1.0, 0.0, 0.0, 0.0, -1.0],
            &coords,
        );
    }
}

/// The paper's verdicts over 100 random parameter sets: the conventional pendulum is
/// controllable at its inverted equilibrium; the modified ones are not, and exactly the
/// pendulum's own modes `±√(g/L2)` are unreachable.
#[test]
fn controllability_verdicts_hold_for_random_parameters() {
    let mut rng = Rng::new(54);
    for _ in 0..100 {
        let p = common::params(&mut rng);
        let w = (p.4 / p.3).sqrt();
        let modes_are_pendulum = |modes: &[furuta::nalgebra::Complex<f64>]| {
            let mut re: Vec<f64> = modes.iter().map(|z| z.re).collect();
            re.sort_by(f64::total_cmp);
            modes.len() == 2
                && modes.iter().all(|z| z.im.abs() < 1e-8 * w)
                && (re[0] + w).abs() < 1e-8 * w
                && (re[1] - w).abs() < 1e-8 * w
        };

        let m = Conventional {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let lin = Equilibrium::inverted(&m).unwrap().linearize(&m).unwrap();
        let c = controllability(&lin.a, &lin.b);
        assert!(c.controllable, "conventional {p:?}: {c:?}");
        assert_eq!((c.rank, c.uncontrollable_modes.len()), (4, 0));

        let m = Modified2Dof {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let lin = Equilibrium::inverted(&m).unwrap().linearize(&m).unwrap();
        let c = controllability(&lin.a, &lin.b);
        assert!(!c.controllable, "modified 2-DOF {p:?}");
        assert_eq!(c.rank, 2, "{c:?}");
        assert!(modes_are_pendulum(&c.uncontrollable_modes), "{c:?}");

        let m = Modified3Dof {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let lin = Equilibrium::inverted(&m).unwrap().linearize(&m).unwrap();
        let c = controllability(&lin.a, &lin.b);
        assert!(!c.controllable, "modified 3-DOF {p:?}");
        assert_eq!(c.rank, 4, "{c:?}");
        assert!(modes_are_pendulum(&c.uncontrollable_modes), "{c:?}");
    }
}

/// `ξ̈(x, u)` of the chart centred at `q0`, over dual numbers: the composed map
/// `ξ ↦ q(ξ) → f → Tᵀ q̈`, independent of the generated Jacobians.
fn local_accel<M, const NQ: usize, const NU: usize>(
    model: &M,
    chart: &Chart<NQ>,
    x: &[Dual64],
    u: &[Dual64],
) -> Vec<Dual64>
where
    M: WithScalar<NQ, NU>,
{
    let d = chart.dim();
    let (q, qd) = chart.from_local_in(&x[..d], &x[d..]);
    let md = model.with_scalar::<Dual64>();
    let qdd = md.forward_dynamics(&q, &qd, &SVector::<Dual64, NU>::from_column_slice(u));
    let t = chart.tangent_matrix();
    (0..d)
        .map(|r| (0..NQ).fold(Dual64::from(0.0), |s, k| s + qdd[k] * t[(k, r)]))
        .collect()
}

/// `(A, B)` by forward-mode dual numbers of the composed map, and central differences of it.
fn reference<M, const NQ: usize, const NU: usize>(
    model: &M,
    lin: &Linearization<NQ, NU>,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)
where
    M: WithScalar<NQ, NU>,
{
    let d = lin.dim();
    let n = 2 * d;
    let x0: Vec<f64> = lin.x.iter().copied().collect();
    let u0: Vec<f64> = lin.u.iter().copied().collect();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, NU);
    let mut fd = DMatrix::zeros(n, n);
    for k in 0..d {
        a[(k, d + k)] = 1.0;
        fd[(k, d + k)] = 1.0;
    }
    for j in 0..n + NU {
        let x: Vec<Dual64> = (0..n)
            .map(|i| Dual64::new(x0[i], f64::from(i == j)))
            .collect();
        let u: Vec<Dual64> = (0..NU)
            .map(|i| Dual64::new(u0[i], f64::from(n + i == j)))
            .collect();
        let acc = local_accel(model, &lin.chart, &x, &u);
        for r in 0..d {
            if j < n {
                a[(d + r, j)] = acc[r].eps;
            } else {
                b[(d + r, j - n)] = acc[r].eps;
            }
        }
        if j < n {
            let h = 1e-6;
            let at = |s: f64| {
                let x: Vec<Dual64> = (0..n)
                    .map(|i| Dual64::from(x0[i] + if i == j { s } else { 0.0 }))
                    .collect();
                let u: Vec<Dual64> = u0.iter().map(|&v| Dual64::from(v)).collect();
                local_accel(model, &lin.chart, &x, &u)
            };
            let (p, m) = (at(h), at(-h));
            for r in 0..d {
                fd[(d + r, j)] = (p[r].re - m[r].re) / (2.0 * h);
            }
        }
    }
    (a, b, fd)
}

fn check_random_states<M, const NQ: usize>(
    model: &M,
    seed: u64,
    curvature_matters: bool,
    sample: impl Fn(&mut Rng) -> (SVector<f64, NQ>, SVector<f64, NQ>),
) where
    M: WithScalar<NQ, 1>,
{
    let mut rng = Rng::new(seed);
    let mut curvature_seen = 0.0f64;
    for _ in 0..50 {
        let (q, qd) = sample(&mut rng);
        let u = SVector::<f64, 1>::new(rng.range(-1.0, 1.0));
        let lin = linearize(model, &q, &qd, &u).expect("a linearization");
        let (a, b, fd) = reference(model, &lin);
        assert!(rel(&lin.a, &a) < 1e-12, "A = {} vs {a}", lin.a);
        assert!(rel(&lin.b, &b) < 1e-12, "B = {} vs {b}", lin.b);
        assert!(
            rel(&lin.a, &fd) < 1e-6,
            "A = {} vs central differences {fd}",
            lin.a
        );
        // Without the chart's curvature term −q ξ̇ᵀ the position block would differ.
        let d = lin.dim();
        let jac = model.forward_dynamics_jacobians(&lin.q, &lin.qd, &u);
        let t = lin.chart.tangent_matrix();
        let fq = DMatrix::from_column_slice(NQ, NQ, jac.q.as_slice());
        let naive = t.transpose() * fq * &t;
        curvature_seen = curvature_seen.max(rel(&naive, &lin.a21()));
        // The drift is the state's own (ξ̇, ξ̈).
        let x = lin.chart.to_local(&lin.q, &lin.qd).unwrap();
        assert!((lin.drift.rows(0, d) - x.rows(d, d)).norm() < 1e-14 * (1.0 + x.norm()));
    }
    // The term is `∂f/∂q̇ · (−q_i ξ̇_iᵀ)`: it vanishes when the generated `∂f/∂q̇` has no part
    // along `q_i`. That holds for the (S¹)² models, whose velocities enter only through
    // `ω_i = (S q_i)ᵀ q̇_i` (`∂ω_i/∂q̇_i = S q_i ⊥ q_i`, and `|q̇_i|² = ω_i²`), and for the 3-DOF
    // model (constant mass blocks); with the componentwise form it changed `∂ξ̈/∂ξ` of the
    // (S¹)² models by about 20 %. Either way `A` matches the chart's dual numbers above.
    if curvature_matters {
        assert!(
            curvature_seen > 1e-2,
            "the curvature term matters: {curvature_seen}"
        );
    } else {
        assert!(curvature_seen < 1e-12, "{curvature_seen}");
    }
}

#[test]
fn linearization_at_arbitrary_states_matches_dual_numbers_of_the_chart() {
    let m = Conventional::new();
    check_random_states(&m, 61, false, |r| {
        let (q1, v1) = r.s1(3.0);
        let (q2, v2) = r.s1(3.0);
        (
            common::stack(&[q1.as_slice(), q2.as_slice()]),
            common::stack(&[v1.as_slice(), v2.as_slice()]),
        )
    });
    let m = Modified2Dof::new();
    check_random_states(&m, 62, false, |r| {
        let (q1, v1) = r.s1(3.0);
        let (q2, v2) = r.s1(3.0);
        (
            common::stack(&[q1.as_slice(), q2.as_slice()]),
            common::stack(&[v1.as_slice(), v2.as_slice()]),
        )
    });
    let m = Modified3Dof::new();
    check_random_states(&m, 63, false, |r| {
        let (q1, v1) = r.s1(3.0);
        let (q2, v2) = r.s2(3.0);
        (
            common::stack(&[q1.as_slice(), q2.as_slice()]),
            common::stack(&[v1.as_slice(), v2.as_slice()]),
        )
    });
}

#[test]
fn given_configurations_are_checked() {
    let m = Modified3Dof::new();
    let q = SVector::<f64, 5>::new(0.0, 1.0, 0.0, 0.0, -1.0);
    let eq = Equilibrium::given(&m, &q).expect("hanging with the arm along e2");
    assert_eq!(eq.q, q);
    let lin = eq.linearize(&m).unwrap();
    // At q1 = e2 the arm's coordinate is its first component, ξ11.
    assert_eq!(lin.coords, ["xi11", "xi21", "xi22"]);
    let tilt = SVector::<f64, 5>::new(1.0, 0.0, 0.6, 0.0, 0.8);
    match Equilibrium::given(&m, &tilt) {
        Err(e @ AnalysisError::NotAnEquilibrium { accel, .. }) => {
            assert!(e.to_string().starts_with("not an equilibrium: |q̈| = "));
            let a = m
                .forward_dynamics(&tilt, &SVector::zeros(), &SVector::zeros())
                .norm();
            assert!((accel - a).abs() < 1e-12 * a);
        }
        other => panic!("{other:?}"),
    }
    // A linearization off equilibrium has no second-order form.
    let lin = linearize(&m, &tilt, &SVector::zeros(), &SVector::zeros()).unwrap();
    assert!(matches!(
        lin.second_order(),
        Err(AnalysisError::NotAtRest { .. })
    ));
    // Not unit, and outside a chart.
    let bad = SVector::<f64, 5>::new(1.0, 0.1, 0.0, 0.0, 1.0);
    assert!(matches!(
        Equilibrium::given(&m, &bad),
        Err(AnalysisError::NotUnit { link: 0, .. })
    ));
    let chart = Chart::for_model::<Modified3Dof, 1>(&eq.q).unwrap();
    let err = chart.to_local(&(-q), &SVector::zeros()).unwrap_err();
    assert!(
        matches!(err, AnalysisError::OutsideChart { link: 0, .. }),
        "{err}"
    );
}

/// At an equilibrium `ad_f^k g = (−A)^k B` (the linearization, from the generated Jacobians);
/// the symmetric product `[g,[f,g]] = (0, 2 DY·Y − ∂²ξ̈/∂ξ̇²(Y, Y))` with `g = (0, Y(ξ))`,
/// computed here by hyper-dual numbers of the composed map.
fn check_brackets<M, const NQ: usize>(model: &M) -> furuta::analysis::Accessibility
where
    M: WithScalar<NQ, 1>,
{
    let eq = Equilibrium::inverted(model).unwrap();
    let lin = eq.linearize(model).unwrap();
    let acc = accessibility(model, &eq.q, &SVector::zeros(), 3).unwrap();
    let d = lin.dim();
    let find = |w: &str| {
        acc.brackets
            .iter()
            .find(|b| b.word == w)
            .expect(w)
            .value
            .clone()
    };
    let mut ad = lin.b.column(0).into_owned();
    for w in ["g1", "[f,g1]", "[f,[f,g1]]", "[f,[f,[f,g1]]]"] {
        let v = find(w);
        assert!(
            (&v - &ad).norm() < 1e-10 * ad.norm().max(1e-300),
            "{w}: {v} vs {ad}"
        );
        ad = -(&lin.a * ad);
    }
    // Y(ξ) = Tᵀ ∂f/∂u along the chart, and the symmetric product by hyper-dual numbers.
    let y = lin.b.rows(d, d).into_owned();
    let md = model.with_scalar::<HyperDual64>();
    let t = lin.chart.tangent_matrix();
    let accel = |xi: &[HyperDual64], xid: &[HyperDual64], u: f64| -> Vec<HyperDual64> {
        let (q, qd) = lin.chart.from_local_in(xi, xid);
        let qdd = md.forward_dynamics(
            &q,
            &qd,
            &SVector::<HyperDual64, 1>::new(HyperDual64::from(u)),
        );
        (0..d)
            .map(|r| (0..NQ).fold(HyperDual64::from(0.0), |s, k| s + qdd[k] * t[(k, r)]))
            .collect()
    };
    // ∂²ξ̈/∂ξ̇² (Y, Y): both hyper-dual directions along Y in the velocities.
    let zero: Vec<HyperDual64> = vec![HyperDual64::from(0.0); d];
    let vel: Vec<HyperDual64> = (0..d)
        .map(|i| HyperDual64::new(0.0, y[i], y[i], 0.0))
        .collect();
    let phi_vv: Vec<f64> = accel(&zero, &vel, 0.0).iter().map(|h| h.eps1eps2).collect();
    // DY·Y: Y(ξ) = ξ̈(ξ, 0, 1) − ξ̈(ξ, 0, 0), differentiated along Y in the positions.
    let pos: Vec<HyperDual64> = (0..d)
        .map(|i| HyperDual64::new(0.0, y[i], 0.0, 0.0))
        .collect();
    let (a1, a0) = (accel(&pos, &zero, 1.0), accel(&pos, &zero, 0.0));
    let mut expected = DVector::zeros(2 * d);
    for r in 0..d {
        expected[d + r] = 2.0 * (a1[r].eps1 - a0[r].eps1) - phi_vv[r];
    }
    let v = find("[g1,[f,g1]]");
    assert!(
        (&v - &expected).norm() <= 1e-10 * expected.norm() + 1e-12 * y.norm_squared(),
        "{v} vs {expected}"
    );
    acc
}

#[test]
fn lie_brackets_match_independent_formulas_and_reach_full_rank() {
    // Conventional: controllable, so the brackets ad_f^k g alone span R⁴ at depth 3.
    let acc = check_brackets(&Conventional::new());
    assert_eq!(acc.rank_by_depth, [1, 2, 3, 4]);
    assert!(acc.accessible);
    // Modified 2-DOF: the symmetric product [g,[f,g]] (depth 2) reaches the pendulum's velocity
    // and [f,[g,[f,g]]] (depth 3) its angle: accessible, although not linearly controllable.
    let acc = check_brackets(&Modified2Dof::new());
    assert_eq!(acc.rank_by_depth, [1, 2, 3, 4]);
    assert!(acc.accessible);
    let sym = acc
        .brackets
        .iter()
        .find(|b| b.word == "[g1,[f,g1]]")
        .unwrap();
    assert!(sym.value[3].abs() > 1.0 && sym.value.rows(0, 3).norm() == 0.0);
    // By hand: the centrifugal force of the arm on the pendulum in the arm's plane,
    // [g,[f,g]] = (0, 0, 0, −2 / (L2 L1³ (m1 + m2)²)), for any parameters.
    let mut rng = Rng::new(55);
    for _ in 0..20 {
        let p = common::params(&mut rng);
        let m = Modified2Dof {
            m1: p.0,
            m2: p.1,
            L1: p.2,
            L2: p.3,
            g: p.4,
        };
        let eq = Equilibrium::inverted(&m).unwrap();
        let acc = accessibility(&m, &eq.q, &SVector::zeros(), 2).unwrap();
        let sym = acc
            .brackets
            .iter()
            .find(|b| b.word == "[g1,[f,g1]]")
            .unwrap();
        let want = -2.0 / (p.3 * p.2.powi(3) * (p.0 + p.1).powi(2));
        assert!(
            (sym.value[3] - want).abs() < 1e-10 * want.abs(),
            "{} vs {want}",
            sym.value
        );
    }
    // Modified 3-DOF: the input leaves the bob at rest to first order (the rod is massless and
    // the joint spherical), the symmetric product vanishes, and through depth 3 the brackets
    // span only the linearly controllable subspace; depth 4 reaches the bob's radial velocity
    // and depth 5 its radial position: accessible, at depth 5.
    let m = Modified3Dof::new();
    let acc = check_brackets(&m);
    assert_eq!(acc.rank_by_depth, [1, 2, 3, 4]);
    assert!(!acc.accessible);
    let eq = Equilibrium::inverted(&m).unwrap();
    let deep = accessibility(&m, &eq.q, &SVector::zeros(), 5).unwrap();
    assert_eq!(deep.rank_by_depth, [1, 2, 3, 4, 5, 6]);
    assert!(deep.accessible);
    // The brackets of depth ≤ 3 are the same at any computed depth.
    for b in acc.brackets.iter() {
        let again = deep
            .brackets
            .iter()
            .find(|c| c.word == b.word)
            .expect("computed again");
        assert!((&again.value - &b.value).norm() <= 1e-12 * b.value.norm().max(1.0));
    }
    // The new direction of depth 4 is the radial velocity ξ̇21 alone.
    let new4: Vec<_> = deep.at_depth(4).filter(|b| b.value[4] != 0.0).collect();
    assert!(!new4.is_empty());
    assert!(matches!(
        accessibility(&m, &eq.q, &SVector::zeros(), 6),
        Err(AnalysisError::DepthTooLarge { depth: 6, max: 5 })
    ));
}

/// Ackermann's formula: the state feedback `u = −k x` that places the closed-loop poles at the
/// roots of `p(s) = Π (s − p_i)`.
fn ackermann(a: &DMatrix<f64>, b: &DVector<f64>, poles: &[f64]) -> DVector<f64> {
    let n = a.nrows();
    let mut c = DMatrix::<f64>::zeros(n, n);
    let mut col = b.clone();
    for k in 0..n {
        c.set_column(k, &col);
        col = a * &col;
    }
    let mut p = DMatrix::<f64>::identity(n, n);
    for &r in poles {
        p = &p * (a - DMatrix::<f64>::identity(n, n) * r);
    }
    let mut last = DVector::<f64>::zeros(n);
    last[n - 1] = 1.0;
    let row = c.transpose().lu().solve(&last).expect("controllable");
    p.transpose() * row
}

#[test]
fn the_inverted_conventional_pendulum_is_stabilized_by_state_feedback() {
    use furuta::integrate::{zero_input, FixedStep, Lgvi};
    use furuta::state::State;

    let m = Conventional::new();
    let lin = Equilibrium::inverted(&m).unwrap().linearize(&m).unwrap();
    let b = lin.b.column(0).into_owned();
    let k = ackermann(&lin.a, &b, &[-3.0, -4.0, -5.0, -6.0]);
    // The closed loop of the linearization has the requested poles.
    let closed = &lin.a - &b * k.transpose();
    let mut re: Vec<f64> = closed.complex_eigenvalues().iter().map(|z| z.re).collect();
    re.sort_by(f64::total_cmp);
    for (got, want) in re.iter().zip([-6.0, -5.0, -4.0, -3.0]) {
        assert!((got - want).abs() < 1e-4, "closed-loop poles {re:?}");
    }
    // The nonlinear model under that feedback, from the pendulum tilted by 0.2 rad, returns to
    // the inverted equilibrium (q1 = e1, q2 = e2); without it the pendulum falls.
    let tilt = 0.2f64;
    let s0 = State::for_model(
        &m,
        SVector::<f64, 4>::new(1.0, 0.0, tilt.sin(), tilt.cos()),
        SVector::<f64, 4>::zeros(),
    )
    .expect("a valid state");
    let chart = lin.chart.clone();
    let feedback = |_t: f64, q: &SVector<f64, 4>, qd: &SVector<f64, 4>| {
        let x = chart.to_local(q, qd).expect("inside the chart");
        SVector::<f64, 1>::new(-k.dot(&x))
    };
    let lowest = std::cell::Cell::new(f64::INFINITY);
    let run = Lgvi::new(1e-3)
        .integrate_steps(&m, &s0, 0.0, 10_000, feedback, |_, s| {
            lowest.set(lowest.get().min(s.q()[3]));
        })
        .expect("the run completes");
    let q = run.state.q();
    assert!(
        (q - SVector::<f64, 4>::new(1.0, 0.0, 0.0, 1.0)).norm() < 1e-4,
        "final q = {q}"
    );
    assert!(run.state.qd().norm() < 1e-3);
    assert!(
        lowest.get() > 0.9,
        "the pendulum stayed up (lowest q22 = {})",
        lowest.get()
    );
    let lowest_free = std::cell::Cell::new(f64::INFINITY);
    Lgvi::new(1e-3)
        .integrate_steps(&m, &s0, 0.0, 3_000, zero_input, |_, s| {
            lowest_free.set(lowest_free.get().min(s.q()[3]));
        })
        .expect("the run completes");
    assert!(
        lowest_free.get() < 0.0,
        "without feedback the pendulum falls below the horizontal"
    );
}

furuta::pendulum! {
    /// A pendulum whose bob's height is `l (q1 + q2)`: its rest equilibria are off the axes.
    pub model Tilted {
        parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
        links { q: S1 }
        masses { bob: m at l * (e1^T * q) * e1 + l * (e1^T * q) * e3 + l * (e2^T * q) * e3 }
        gravity g;
    }
}

/// The equilibrium search is not a table of axis configurations: here no axis point is an
/// equilibrium, and the extremes of `U = m g l (q1 + q2)` are at `±(1, 1)/√2`.
#[test]
fn equilibria_off_the_coordinate_axes_are_found() {
    let p = Tilted::default();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let down = Equilibrium::hanging(&p).unwrap();
    assert!(
        (down.q - SVector::<f64, 2>::new(-s, -s)).norm() < 1e-12,
        "{}",
        down.q
    );
    let up = Equilibrium::inverted(&p).unwrap();
    assert!(
        (up.q - SVector::<f64, 2>::new(s, s)).norm() < 1e-12,
        "{}",
        up.q
    );
    assert!((up.potential - p.m * p.g * p.l * 2.0f64.sqrt()).abs() < 1e-12);
    // Off the axes the coordinate is along S q and named after the link alone.
    let lin = up.linearize(&p).unwrap();
    assert_eq!(lin.coords, ["xi1"]);
    // Along the tangent S q = (−s, s) the bob moves by l (−s, 0, −s + s) per unit ξ̇: M = m l² s²;
    // the potential m g l √2 cos(ξ) gives K = −m g l √2.
    let so = lin.second_order().unwrap();
    let t = [-s, s];
    let xdot = [t[0], t[0] + t[1]];
    let mass = p.m * p.l * p.l * (xdot[0] * xdot[0] + xdot[1] * xdot[1]);
    assert!((so.mass[(0, 0)] - mass).abs() < 1e-12 * mass);
    let k = -p.m * p.g * p.l * 2.0f64.sqrt();
    assert!(
        (so.stiffness[(0, 0)] - k).abs() < 1e-12 * k.abs(),
        "{}",
        so.stiffness
    );
}
