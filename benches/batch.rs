//! Batches on SIMD lanes against the scalar call, timed interleaved in the same run.
//!
//! `cargo bench --bench batch` evaluates, for each shipped model, the forward dynamics, the
//! energy and the forward dynamics with its Jacobians of `STATES` random tangent states three
//! ways in every round: a loop of scalar calls, `furuta::batch` on the detected path, and
//! `furuta::batch` on each other path this CPU has (the forward dynamics also through the
//! prepared form, `model.prepare()`, scalar and batched). Each round times every contender once, in
//! turn; the table gives the median over rounds of ns per state and the median over rounds of
//! the per-round ratio to the scalar loop. `cargo bench --bench batch -- ROUNDS` sets the number
//! of rounds (default 200).

use furuta::batch::{self, BatchModel, Path};
use furuta::models::{Conventional, Lab, Modified2Dof, Modified3Dof};
use furuta::nalgebra::SVector;
use furuta::{Jacobians, Manifold, Model};
use std::hint::black_box;
use std::time::Instant;

/// States per batch: large enough to amortise the dispatch, small enough to stay in L1/L2.
const STATES: usize = 1024;

/// xorshift64*, for reproducible states.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
}

/// A random tangent state of a model: unit link vectors, velocities tangent to them.
fn state<M: Model<NQ, NU>, const NQ: usize, const NU: usize>(
    rng: &mut Rng,
) -> (SVector<f64, NQ>, SVector<f64, NQ>, SVector<f64, NU>) {
    let mut q = SVector::zeros();
    let mut qd = SVector::zeros();
    let mut o = 0;
    for m in M::MANIFOLDS {
        let n = m.ambient();
        let mut v: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-3);
        v.iter_mut().for_each(|x| *x /= norm);
        let mut w: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let dot: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
        w.iter_mut().zip(&v).for_each(|(x, a)| *x -= dot * a);
        debug_assert!(matches!(m, Manifold::S1 | Manifold::S2));
        for k in 0..n {
            q[o + k] = v[k];
            qd[o + k] = w[k];
        }
        o += n;
    }
    let u = SVector::from_fn(|_, _| rng.range(-0.5, 0.5));
    (q, qd, u)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `f` once, in ns per state.
fn time(mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_nanos() as f64 / STATES as f64
}

/// Interleaved rounds of the contenders; prints one table row per contender.
fn race(title: &str, rounds: usize, contenders: &mut [(&str, &mut dyn FnMut())]) {
    let mut ns: Vec<Vec<f64>> = vec![Vec::new(); contenders.len()];
    let mut ratio: Vec<Vec<f64>> = vec![Vec::new(); contenders.len()];
    for (_, f) in contenders.iter_mut() {
        f(); // warm-up
    }
    for _ in 0..rounds {
        let t: Vec<f64> = contenders.iter_mut().map(|(_, f)| time(f)).collect();
        for (i, x) in t.iter().enumerate() {
            ns[i].push(*x);
            ratio[i].push(x / t[0]);
        }
    }
    for (i, (name, _)) in contenders.iter().enumerate() {
        println!(
            "| {title} | {name} | {:.2} | {:.3} |",
            median(ns[i].clone()),
            median(ratio[i].clone())
        );
    }
}

fn model<M, P, const NQ: usize, const NU: usize>(rounds: usize, prepare: fn(&M) -> P)
where
    M: BatchModel<NQ, NU> + Default,
    P: BatchModel<NQ, NU>,
{
    let p = M::default();
    let pp = prepare(&p);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (q, qd, u): (Vec<_>, Vec<_>, Vec<_>) = {
        let mut a = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..STATES {
            let (x, y, z) = state::<M, NQ, NU>(&mut rng);
            a.0.push(x);
            a.1.push(y);
            a.2.push(z);
        }
        a
    };
    let paths: Vec<Path> = Path::ALL.into_iter().filter(|p| p.is_supported()).collect();
    let name = M::NAME;

    let mut out = vec![SVector::<f64, NQ>::zeros(); STATES];
    let outs: Vec<std::cell::RefCell<Vec<SVector<f64, NQ>>>> = paths
        .iter()
        .map(|_| std::cell::RefCell::new(out.clone()))
        .collect();
    // The prepared form (`model.prepare()`), scalar and on the detected path.
    let mut pout = out.clone();
    let mut pbatch = out.clone();
    {
        let mut scalar = || {
            for i in 0..STATES {
                out[i] = black_box(&p).forward_dynamics(&q[i], &qd[i], &u[i]);
            }
            black_box(&out);
        };
        let mut prepared_scalar = || {
            for i in 0..STATES {
                pout[i] = black_box(&pp).forward_dynamics(&q[i], &qd[i], &u[i]);
            }
            black_box(&pout);
        };
        let mut prepared_batch = || {
            batch::forward_dynamics(black_box(&pp), &q, &qd, &u, &mut pbatch).unwrap();
        };
        let mut fs: Vec<Box<dyn FnMut()>> = paths
            .iter()
            .zip(&outs)
            .map(|(&path, o)| {
                let (p, q, qd, u) = (&p, &q, &qd, &u);
                Box::new(move || {
                    batch::forward_dynamics_on(path, black_box(p), q, qd, u, &mut o.borrow_mut())
                        .unwrap();
                }) as Box<dyn FnMut()>
            })
            .collect();
        let mut cs: Vec<(&str, &mut dyn FnMut())> = vec![("scalar", &mut scalar)];
        for (path, f) in paths.iter().zip(fs.iter_mut()) {
            cs.push((path.name(), f.as_mut()));
        }
        let detected = format!("prepared, {}", Path::detect().name());
        cs.push(("prepared, scalar", &mut prepared_scalar));
        cs.push((detected.as_str(), &mut prepared_batch));
        race(&format!("{name} forward_dynamics"), rounds, &mut cs);
    }
    for o in &outs {
        assert_eq!(*o.borrow(), out, "batch and scalar forward dynamics differ");
    }
    assert_eq!(
        pbatch, pout,
        "prepared batch and scalar forward dynamics differ"
    );

    let mut e = vec![0.0; STATES];
    let es: Vec<std::cell::RefCell<Vec<f64>>> = paths
        .iter()
        .map(|_| std::cell::RefCell::new(e.clone()))
        .collect();
    {
        let mut scalar = || {
            for i in 0..STATES {
                e[i] = black_box(&p).energy(&q[i], &qd[i]);
            }
            black_box(&e);
        };
        let mut fs: Vec<Box<dyn FnMut()>> = paths
            .iter()
            .zip(&es)
            .map(|(&path, o)| {
                let (p, q, qd) = (&p, &q, &qd);
                Box::new(move || {
                    batch::energy_on(path, black_box(p), q, qd, &mut o.borrow_mut()).unwrap();
                }) as Box<dyn FnMut()>
            })
            .collect();
        let mut cs: Vec<(&str, &mut dyn FnMut())> = vec![("scalar", &mut scalar)];
        for (path, f) in paths.iter().zip(fs.iter_mut()) {
            cs.push((path.name(), f.as_mut()));
        }
        race(&format!("{name} energy"), rounds, &mut cs);
    }
    for o in &es {
        assert_eq!(*o.borrow(), e, "batch and scalar energies differ");
    }

    let j0 = p.forward_dynamics_jacobians(&q[0], &qd[0], &u[0]);
    let mut js: Vec<Jacobians<f64, NQ, NU>> = vec![j0; STATES];
    let jo: Vec<std::cell::RefCell<Vec<Jacobians<f64, NQ, NU>>>> = paths
        .iter()
        .map(|_| std::cell::RefCell::new(js.clone()))
        .collect();
    {
        let mut scalar = || {
            for i in 0..STATES {
                js[i] = black_box(&p).forward_dynamics_jacobians(&q[i], &qd[i], &u[i]);
            }
            black_box(&js);
        };
        let mut fs: Vec<Box<dyn FnMut()>> = paths
            .iter()
            .zip(&jo)
            .map(|(&path, o)| {
                let (p, q, qd, u) = (&p, &q, &qd, &u);
                Box::new(move || {
                    batch::forward_dynamics_jacobians_on(
                        path,
                        black_box(p),
                        q,
                        qd,
                        u,
                        &mut o.borrow_mut(),
                    )
                    .unwrap();
                }) as Box<dyn FnMut()>
            })
            .collect();
        let mut cs: Vec<(&str, &mut dyn FnMut())> = vec![("scalar", &mut scalar)];
        for (path, f) in paths.iter().zip(fs.iter_mut()) {
            cs.push((path.name(), f.as_mut()));
        }
        race(
            &format!("{name} forward_dynamics_jacobians"),
            rounds / 4 + 1,
            &mut cs,
        );
    }
    for o in &jo {
        assert_eq!(*o.borrow(), js, "batch and scalar Jacobians differ");
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a bare number is the number of rounds.
    let rounds = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(200);
    println!(
        "{STATES} states per batch, {rounds} interleaved rounds; detected path: {}",
        Path::detect().name()
    );
    println!();
    println!("| model, method | contender | ns per state | ratio to scalar |");
    println!("|---|---|---:|---:|");
    model::<Conventional, _, 4, 1>(rounds, Conventional::prepare);
    model::<Modified2Dof, _, 4, 1>(rounds, Modified2Dof::prepare);
    model::<Modified3Dof, _, 5, 1>(rounds, Modified3Dof::prepare);
    model::<Lab, _, 4, 1>(rounds, Lab::prepare);
}
