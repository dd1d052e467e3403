//! `furuta::batch` against the scalar methods, for every shipped model, on every code path this
//! CPU has, with lengths that leave a scalar remainder; and its length checks.

mod common;

use common::Rng;
use furuta::batch::{self, BatchError, BatchModel, Path};
use furuta::models::{Conventional, Lab, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SMatrix, SVector};
use furuta::{Manifold, Model};

/// Lengths around the lane counts 4 and 8: empty, remainders only, full packs, packs and a
/// remainder.
const LENGTHS: [usize; 9] = [0, 1, 3, 4, 7, 8, 9, 13, 37];

/// Configurations, velocities and inputs.
type States<const NQ: usize, const NU: usize> = (
    Vec<SVector<f64, NQ>>,
    Vec<SVector<f64, NQ>>,
    Vec<SVector<f64, NU>>,
);

fn states<M: Model<NQ, NU>, const NQ: usize, const NU: usize>(
    rng: &mut Rng,
    n: usize,
) -> States<NQ, NU> {
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let mut q = SVector::<f64, NQ>::zeros();
        let mut qd = SVector::<f64, NQ>::zeros();
        let mut o = 0;
        for m in M::MANIFOLDS {
            match m {
                Manifold::S1 => {
                    let (a, b) = rng.s1(3.0);
                    q.fixed_rows_mut::<2>(o).copy_from(&a);
                    qd.fixed_rows_mut::<2>(o).copy_from(&b);
                }
                Manifold::S2 => {
                    let (a, b) = rng.s2(3.0);
                    q.fixed_rows_mut::<3>(o).copy_from(&a);
                    qd.fixed_rows_mut::<3>(o).copy_from(&b);
                }
            }
            o += m.ambient();
        }
        out.0.push(q);
        out.1.push(qd);
        out.2.push(SVector::from_fn(|_, _| rng.range(-1.0, 1.0)));
    }
    out
}

/// `|a − b| ≤ 1e-14 max(1, |b|)`: the same operations in the same order round alike.
fn close<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> bool {
    (a - b).amax() <= 1e-14 * b.amax().max(1.0)
}

fn check<M: BatchModel<NQ, NU> + Default, const NQ: usize, const NU: usize>(seed: u64) {
    let p = M::default();
    let mut rng = Rng::new(seed);
    let paths: Vec<Path> = Path::ALL.into_iter().filter(|p| p.is_supported()).collect();
    assert!(paths.contains(&Path::Baseline) && paths.contains(&Path::detect()));
    for n in LENGTHS {
        let (q, qd, u) = states::<M, NQ, NU>(&mut rng, n);
        for &path in &paths {
            let what = format!("{} on {}, {n} states", M::NAME, path.name());

            let mut qdd = vec![SVector::repeat(f64::NAN); n];
            batch::forward_dynamics_on(path, &p, &q, &qd, &u, &mut qdd).unwrap();
            for i in 0..n {
                let want = p.forward_dynamics(&q[i], &qd[i], &u[i]);
                assert!(close(&qdd[i], &want), "{what}: q̈[{i}] {qdd:?} vs {want:?}");
                // Independently of the scalar call: the accelerations satisfy the equations.
                let r = p.residual(&q[i], &qd[i], &qdd[i], &u[i]);
                assert!(
                    r.amax() < 1e-10 * (1.0 + qdd[i].amax()),
                    "{what}: residual {r}"
                );
            }

            let mut e = vec![f64::NAN; n];
            let mut t = vec![f64::NAN; n];
            let mut v = vec![f64::NAN; n];
            batch::energy_on(path, &p, &q, &qd, &mut e).unwrap();
            batch::kinetic_energy_on(path, &p, &q, &qd, &mut t).unwrap();
            batch::potential_energy_on(path, &p, &q, &mut v).unwrap();
            for i in 0..n {
                let (tw, vw) = (p.kinetic_energy(&q[i], &qd[i]), p.potential_energy(&q[i]));
                let scale = 1e-14 * (1.0 + tw.abs() + vw.abs());
                assert!((t[i] - tw).abs() <= scale, "{what}: T[{i}]");
                assert!((v[i] - vw).abs() <= scale, "{what}: U[{i}]");
                assert!(
                    (e[i] - p.energy(&q[i], &qd[i])).abs() <= scale,
                    "{what}: E[{i}]"
                );
                assert!((e[i] - t[i] - v[i]).abs() <= scale, "{what}: E ≠ T + U");
            }

            let j0 = p.forward_dynamics_jacobians(
                &q.first().copied().unwrap_or_else(SVector::zeros),
                &SVector::zeros(),
                &SVector::zeros(),
            );
            let mut js = vec![j0; n];
            batch::forward_dynamics_jacobians_on(path, &p, &q, &qd, &u, &mut js).unwrap();
            for i in 0..n {
                let want = p.forward_dynamics_jacobians(&q[i], &qd[i], &u[i]);
                assert!(close(&js[i].qdd, &want.qdd), "{what}: Jacobians' q̈[{i}]");
                assert!(close(&js[i].q, &want.q), "{what}: ∂q̈/∂q [{i}]");
                assert!(close(&js[i].qd, &want.qd), "{what}: ∂q̈/∂q̇ [{i}]");
                assert!(close(&js[i].u, &want.u), "{what}: ∂q̈/∂u [{i}]");
                assert!(
                    close(&js[i].qdd, &qdd[i]),
                    "{what}: Jacobians' q̈ vs forward_dynamics"
                );
            }
        }
    }
}

#[test]
fn conventional_batches_equal_scalar_calls() {
    check::<Conventional, 4, 1>(1);
}

#[test]
fn modified_2dof_batches_equal_scalar_calls() {
    check::<Modified2Dof, 4, 1>(2);
}

#[test]
fn modified_3dof_batches_equal_scalar_calls() {
    check::<Modified3Dof, 5, 1>(3);
}

#[test]
fn lab_batches_equal_scalar_calls() {
    check::<Lab, 4, 1>(4);
}

furuta::pendulum! {
    /// A spherical pendulum: three ambient coordinates (an odd count below four) and no input.
    pub model Spherical {
        parameters { m: mass = 2.0, l: length = 1.5, g: real = 9.81 }
        links { q: S2 }
        masses { bob: m at l * q }
        gravity g;
    }
}

furuta::pendulum! {
    /// An arm with two spherical links: eight ambient coordinates (four pairs).
    pub model ArmTwoSpherical {
        parameters {
            m1: mass = 0.3, m2: mass = 0.2, m3: mass = 0.1,
            L1: length = 0.3, L2: length = 0.25, L3: length = 0.2, g: real = 9.81,
        }
        links { q1: S1, q2: S2, q3: S2 }
        masses {
            a: m1 at L1 * C * q1,
            b: m2 at L1 * C * q1 + L2 * q2,
            c: m3 at L1 * C * q1 + L2 * q2 + L3 * q3,
        }
        gravity g;
        torques { u on q1 }
    }
}

#[test]
fn other_vector_lengths_batch_as_scalar_calls() {
    // The transpositions move pairs of components: an odd count (3, and 5 above), no input
    // (`NU = 0`) and several pairs (8) against the scalar calls.
    check::<Spherical, 3, 0>(11);
    check::<ArmTwoSpherical, 8, 1>(12);
}

#[test]
fn mismatched_lengths_are_errors() {
    let p = Conventional::default();
    let mut rng = Rng::new(5);
    let (q, qd, u) = states::<Conventional, 4, 1>(&mut rng, 9);
    let mut out = vec![SVector::zeros(); 9];
    let err = batch::forward_dynamics(&p, &q, &qd[..8], &u, &mut out).unwrap_err();
    assert_eq!(
        err,
        BatchError::LengthMismatch {
            argument: "qd",
            expected: 9,
            found: 8
        }
    );
    assert_eq!(
        err.to_string(),
        "batch length mismatch: `qd` has 8 entries, `q` has 9"
    );
    let err = batch::forward_dynamics(&p, &q, &qd, &u[..3], &mut out).unwrap_err();
    assert!(matches!(
        err,
        BatchError::LengthMismatch {
            argument: "u",
            found: 3,
            ..
        }
    ));
    // Nothing was written.
    assert!(out.iter().all(|x| *x == SVector::<f64, 4>::zeros()));
    let err = batch::forward_dynamics(&p, &q, &qd, &u, &mut out[..1]).unwrap_err();
    assert!(matches!(
        err,
        BatchError::LengthMismatch {
            argument: "out",
            found: 1,
            ..
        }
    ));
    let mut e = vec![0.0; 10];
    assert!(matches!(
        batch::energy(&p, &q, &qd, &mut e),
        Err(BatchError::LengthMismatch {
            argument: "out",
            expected: 9,
            found: 10
        })
    ));
    assert!(batch::kinetic_energy(&p, &q[..2], &qd, &mut e[..2]).is_err());
    assert!(batch::potential_energy(&p, &q, &mut e[..9]).is_ok());
    let mut js = vec![p.forward_dynamics_jacobians(&q[0], &qd[0], &u[0]); 2];
    assert!(batch::forward_dynamics_jacobians(&p, &q, &qd, &u, &mut js).is_err());
}

#[test]
fn paths_the_cpu_lacks_are_errors() {
    let p = Conventional::default();
    for path in Path::ALL {
        let r = batch::forward_dynamics_on(path, &p, &[], &[], &[], &mut []);
        if path.is_supported() {
            assert_eq!(r, Ok(()));
        } else {
            assert_eq!(r, Err(BatchError::Unsupported(path)));
        }
    }
}

#[test]
fn lane_methods_of_the_model_run_on_simba_types() {
    // The blanket `LaneField` impl reaches simba's SIMD types: the generated code runs on
    // `WideF64x4` too, lane by lane equal to `f64`.
    use simba::simd::{SimdValue, WideF64x4};
    let p = Conventional::default();
    let mut rng = Rng::new(6);
    let (q, qd, u) = states::<Conventional, 4, 1>(&mut rng, 4);
    let lanes: Conventional<WideF64x4> = p.splat();
    let pack = |xs: &[SVector<f64, 4>]| {
        SVector::<WideF64x4, 4>::from_fn(|i, _| {
            WideF64x4::from([xs[0][i], xs[1][i], xs[2][i], xs[3][i]])
        })
    };
    let uu = SVector::<WideF64x4, 1>::new(WideF64x4::from([u[0][0], u[1][0], u[2][0], u[3][0]]));
    let r = lanes.forward_dynamics(&pack(&q), &pack(&qd), &uu);
    for k in 0..4 {
        let want = p.forward_dynamics(&q[k], &qd[k], &u[k]);
        let got = SVector::<f64, 4>::from_fn(|i, _| r[i].extract(k));
        assert!(close(&got, &want));
    }
}

/// The prepared form in a batch: equal to the prepared model's scalar calls (the same
/// operations; they differ from the plain model's by round-off) on every path, remainders
/// included, and a solution of the plain model's equations.
fn check_prepared<M, P, const NQ: usize, const NU: usize>(prepare: fn(&M) -> P, seed: u64)
where
    M: BatchModel<NQ, NU> + Default,
    P: BatchModel<NQ, NU>,
{
    let m = M::default();
    let p = prepare(&m);
    let mut rng = Rng::new(seed);
    let paths: Vec<Path> = Path::ALL.into_iter().filter(|p| p.is_supported()).collect();
    for n in LENGTHS {
        let (q, qd, u) = states::<M, NQ, NU>(&mut rng, n);
        for &path in &paths {
            let what = format!("{} prepared on {}, {n} states", M::NAME, path.name());
            let mut qdd = vec![SVector::repeat(f64::NAN); n];
            batch::forward_dynamics_on(path, &p, &q, &qd, &u, &mut qdd).unwrap();
            for i in 0..n {
                let want = p.forward_dynamics(&q[i], &qd[i], &u[i]);
                assert!(close(&qdd[i], &want), "{what}: q̈[{i}] {qdd:?} vs {want:?}");
                let plain = m.forward_dynamics(&q[i], &qd[i], &u[i]);
                assert!(
                    (qdd[i] - plain).amax() <= 1e-12 * plain.amax().max(1.0),
                    "{what}: prepared vs plain q̈[{i}]"
                );
                let r = m.residual(&q[i], &qd[i], &qdd[i], &u[i]);
                assert!(
                    r.amax() < 1e-10 * (1.0 + qdd[i].amax()),
                    "{what}: residual {r}"
                );
            }
            let mut e = vec![f64::NAN; n];
            batch::energy_on(path, &p, &q, &qd, &mut e).unwrap();
            for i in 0..n {
                let want = m.energy(&q[i], &qd[i]);
                assert!(
                    (e[i] - want).abs() <= 1e-14 * (1.0 + want.abs()),
                    "{what}: E[{i}]"
                );
            }
        }
    }
    let mut short = vec![SVector::zeros(); 2];
    let (q, qd, u) = states::<M, NQ, NU>(&mut rng, 3);
    assert!(matches!(
        batch::forward_dynamics(&p, &q, &qd, &u, &mut short),
        Err(BatchError::LengthMismatch {
            argument: "out",
            expected: 3,
            found: 2
        })
    ));
}

#[test]
fn prepared_batches_equal_prepared_scalar_calls() {
    check_prepared::<Conventional, _, 4, 1>(Conventional::prepare, 7);
    check_prepared::<Modified2Dof, _, 4, 1>(Modified2Dof::prepare, 8);
    check_prepared::<Modified3Dof, _, 5, 1>(Modified3Dof::prepare, 9);
    check_prepared::<Lab, _, 4, 1>(Lab::prepare, 10);
}
