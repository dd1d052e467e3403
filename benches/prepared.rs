//! The plain and the prepared (`model.prepare()`) forward dynamics of the paper models against
//! the hand-reduced global forms of `baselines.rs`, timed in one run.
//!
//! `cargo bench --bench prepared` prints one table: medians of ns per call over interleaved
//! rounds (each round times a batch of every implementation in turn, so a change of machine
//! load affects all alike) and the medians over rounds of the per-round ratios to the hand form.

#[allow(dead_code)]
mod baselines;

use baselines::{charts, hand};
use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::Vector1;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// The state the paper models are timed at (as in `benches/dynamics.rs`).
const ANGLES_2: ([f64; 2], [f64; 2]) = ([0.7, 0.4], [1.3, -0.8]);
/// The same for the S¹ × S² model.
const ANGLES_3: ([f64; 3], [f64; 3]) = ([0.7, 0.9, -0.4], [1.3, -0.8, 0.6]);
const TORQUE: f64 = 0.2;
const ROUNDS: usize = 400;

/// Median ns per call of each of `fs` over interleaved rounds, and the median over rounds of
/// its time divided by the first function's time in the same round.
fn interleaved(fs: &mut [&mut dyn FnMut()], rounds: usize) -> Vec<(f64, f64)> {
    let batch: Vec<u32> = fs
        .iter_mut()
        .map(|f| {
            let t = Instant::now();
            let mut n = 0u32;
            while t.elapsed() < Duration::from_micros(200) {
                f();
                n += 1;
            }
            (n / 4).max(1)
        })
        .collect();
    let mut per_call: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); fs.len()];
    for _ in 0..rounds {
        for (k, f) in fs.iter_mut().enumerate() {
            let t = Instant::now();
            for _ in 0..batch[k] {
                f();
            }
            per_call[k].push(t.elapsed().as_secs_f64() * 1e9 / f64::from(batch[k]));
        }
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let base = per_call[0].clone();
    per_call
        .iter()
        .map(|v| {
            let ratios = v.iter().zip(&base).map(|(a, b)| a / b).collect();
            (med(v.clone()), med(ratios))
        })
        .collect()
}

/// Times hand, generated and prepared for one model and prints its row.
macro_rules! row {
    ($name:literal, $ty:ident, $hand:path, $chart:expr) => {{
        let p = $ty::default();
        let pp = p.prepare();
        let (q, qd, _) = $chart;
        let u = Vector1::new(TORQUE);
        let r = interleaved(
            &mut [
                &mut || {
                    black_box($hand(
                        black_box(&p),
                        black_box(&q),
                        black_box(&qd),
                        black_box(&u),
                    ));
                },
                &mut || {
                    black_box(black_box(&p).forward_dynamics(
                        black_box(&q),
                        black_box(&qd),
                        black_box(&u),
                    ));
                },
                &mut || {
                    black_box(black_box(&pp).forward_dynamics(
                        black_box(&q),
                        black_box(&qd),
                        black_box(&u),
                    ));
                },
            ],
            ROUNDS,
        );
        let plain = $ty::<f64>::OPS
            .iter()
            .find(|(n, _)| *n == "forward_dynamics")
            .map(|(_, o)| o.total())
            .unwrap_or_default();
        println!(
            "| {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {} | {} |",
            $name,
            r[0].0,
            r[1].0,
            r[2].0,
            r[1].1,
            r[2].1,
            plain,
            $ty::<f64>::PREPARED_FORWARD_OPS.total()
        );
    }};
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // Only `cargo bench` passes `--bench`; under `cargo test --benches` there is nothing to time.
    if !args.iter().any(|a| a == "--bench") {
        return;
    }
    println!("| model | hand ns | generated ns | prepared ns | generated / hand | prepared / hand | ops generated | ops prepared |");
    println!("|---|---|---|---|---|---|---|---|");
    let (x, xd) = ANGLES_2;
    row!(
        "conventional",
        Conventional,
        hand::conventional,
        charts::s1s1(&x, &xd, &[0.0; 2])
    );
    row!(
        "modified-2dof",
        Modified2Dof,
        hand::modified_2dof,
        charts::s1s1(&x, &xd, &[0.0; 2])
    );
    let (x, xd) = ANGLES_3;
    row!(
        "modified-3dof",
        Modified3Dof,
        hand::modified_3dof,
        charts::s1s2(&x, &xd, &[0.0; 3])
    );
}
