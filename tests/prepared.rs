//! `model.prepare()`: the prepared forward dynamics agrees with the model's own to round-off,
//! satisfies the equations of motion (the model's residual), follows `set_parameter`, and
//! performs fewer operations.

mod common;

use common::Rng;
use furuta::models::{Conventional, Lab, Modified2Dof, Modified3Dof};
use furuta::nalgebra::SVector;
use furuta::{Manifold, Model};

const TRIALS: usize = 200;

/// A random state on the model's manifold.
fn state<const NQ: usize>(ms: &[Manifold], rng: &mut Rng) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for m in ms {
        match m {
            Manifold::S1 => {
                let (a, b) = rng.s1(8.0);
                q.extend(a.iter());
                qd.extend(b.iter());
            }
            Manifold::S2 => {
                let (a, b) = rng.s2(8.0);
                q.extend(a.iter());
                qd.extend(b.iter());
            }
        }
    }
    (
        SVector::from_column_slice(&q),
        SVector::from_column_slice(&qd),
    )
}

/// Parameters scaled away from the defaults.
fn randomize<M: Model<NQ, NU, Scalar = f64>, const NQ: usize, const NU: usize>(
    m: &mut M,
    rng: &mut Rng,
) {
    for i in 0..M::PARAMETERS.len() {
        let v = m.parameter(i).unwrap_or(1.0) * rng.range(0.5, 2.0);
        assert!(m.set_parameter(i, v));
    }
}

/// Worst relative difference of the prepared and the plain forward dynamics, and worst relative
/// residual of the prepared accelerations.
fn check<M, P, const NQ: usize, const NU: usize>(prepare: fn(&M) -> P, seed: u64) -> (f64, f64)
where
    M: Model<NQ, NU, Scalar = f64> + Default,
    P: Model<NQ, NU, Scalar = f64>,
{
    let mut rng = Rng::new(seed);
    let (mut worst, mut worst_res) = (0.0f64, 0.0f64);
    for _ in 0..TRIALS {
        let mut m = M::default();
        randomize(&mut m, &mut rng);
        let p = prepare(&m);
        let (q, qd) = state::<NQ>(M::MANIFOLDS, &mut rng);
        let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(-2.0, 2.0));
        let a = m.forward_dynamics(&q, &qd, &u);
        let b = p.forward_dynamics(&q, &qd, &u);
        worst = worst.max((a - b).norm() / a.norm().max(1.0));
        let r = m.residual(&q, &qd, &b, &u);
        let scale = m.residual(&q, &qd, &SVector::zeros(), &u).norm().max(1.0);
        worst_res = worst_res.max(r.norm() / scale);
        // Every other method is the model's own.
        assert_eq!(p.mass_matrix(&q), m.mass_matrix(&q));
        assert_eq!(p.energy(&q, &qd), m.energy(&q, &qd));
    }
    (worst, worst_res)
}

#[test]
fn prepared_forward_dynamics_agrees_with_the_model_to_round_off() {
    let results = [
        ("conventional", check(Conventional::prepare, 1)),
        ("modified-2dof", check(Modified2Dof::prepare, 2)),
        ("modified-3dof", check(Modified3Dof::prepare, 3)),
        ("lab", check(Lab::prepare, 4)),
    ];
    for (name, (diff, res)) in results {
        assert!(diff < 1e-12, "{name}: prepared vs plain {diff:e}");
        assert!(res < 1e-12, "{name}: residual {res:e}");
    }
}

#[test]
fn set_parameter_on_a_prepared_model_prepares_it_again() {
    let mut rng = Rng::new(7);
    let m = Conventional::new();
    let mut p = m.prepare();
    let (q, qd) = state::<4>(Conventional::<f64>::MANIFOLDS, &mut rng);
    let u = SVector::<f64, 1>::new(0.3);
    let before = p.forward_dynamics(&q, &qd, &u);
    for i in 0..Conventional::<f64>::PARAMETERS.len() {
        let v = p.parameter(i).unwrap_or(1.0) * 1.5;
        assert!(p.set_parameter(i, v));
    }
    let mut changed = m;
    for i in 0..Conventional::<f64>::PARAMETERS.len() {
        assert!(changed.set_parameter(i, m.parameter(i).unwrap_or(1.0) * 1.5));
    }
    assert_eq!(p, changed.prepare());
    assert_eq!(p.model(), &changed);
    assert_ne!(p.forward_dynamics(&q, &qd, &u), before);
}

#[test]
fn prepared_forward_dynamics_does_fewer_operations() {
    fn plain(ops: &[(&str, furuta::OpCount)]) -> furuta::OpCount {
        ops.iter()
            .find(|(n, _)| *n == "forward_dynamics")
            .map(|(_, o)| *o)
            .unwrap_or_default()
    }
    let pairs = [
        (
            plain(Conventional::<f64>::OPS),
            Conventional::<f64>::PREPARED_FORWARD_OPS,
        ),
        (
            plain(Modified2Dof::<f64>::OPS),
            Modified2Dof::<f64>::PREPARED_FORWARD_OPS,
        ),
        (
            plain(Modified3Dof::<f64>::OPS),
            Modified3Dof::<f64>::PREPARED_FORWARD_OPS,
        ),
        (plain(Lab::<f64>::OPS), Lab::<f64>::PREPARED_FORWARD_OPS),
    ];
    for (plain, prepared) in pairs {
        assert!(
            prepared.total() < plain.total(),
            "{prepared:?} vs {plain:?}"
        );
        assert!(prepared.div <= plain.div);
    }
}
