//! The cost of one predict + update of the estimator (`furuta::estimate::Ekf`, two encoders, one
//! Runge–Kutta step per sample) against one `forward_dynamics_jacobians` call and one
//! `forward_dynamics` call of the same model, interleaved in the same run: per round, a batch
//! of each; the medians over rounds of ns per call and of the per-round ratio are printed.
//!
//! `cargo bench --bench estimate`. The filter runs on a recorded swing of the model (encoder
//! readings at 500 Hz, 2048 counts), cycling through it, so its branches and numbers are those
//! of real use.

use std::hint::black_box;
use std::time::Instant;

use furuta::estimate::{link_angle, Ekf, Encoder, Sensors};
use furuta::integrate::{zero_input, FixedStep, Rk4};
use furuta::models::{Conventional, Lab};
use furuta::nalgebra::{SMatrix, SVector, Vector4};
use furuta::state::State;
use furuta::Model;

const ROUNDS: usize = 200;
const BATCH: usize = 500;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench<M: Model<4, 1, Scalar = f64> + Default>(name: &str) {
    let m = M::default();
    let s0 = State::for_model(&m, Vector4::new(1.0, 0.0, 1.0, 0.0), Vector4::zeros()).unwrap();
    let mut truth = Vec::new();
    Rk4::new(2e-4)
        .integrate_steps(&m, &s0, 0.0, 10 * BATCH, zero_input, |_, s| truth.push(*s))
        .unwrap();
    let enc = Encoder::new(2048).unwrap();
    let ys: Vec<SVector<f64, 2>> = truth
        .iter()
        .step_by(10)
        .map(|s| {
            SVector::from([
                enc.read(link_angle(&s.q().as_slice()[0..2])),
                enc.read(link_angle(&s.q().as_slice()[2..4])),
            ])
        })
        .collect();
    let sensors = Sensors::<2>::per_link(M::MANIFOLDS, 4, 2048, 0.0).unwrap();
    let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([1e-6, 1e-6, 1.0, 1.0]));
    let fresh = Ekf::<M, 4, 1, 4, 2>::new(m.clone(), sensors, 500.0, &s0, p0)
        .unwrap()
        .with_process_noise(&[1e-2, 1e-2])
        .unwrap();
    let u = SVector::<f64, 1>::new(0.0);
    let states: Vec<(SVector<f64, 4>, SVector<f64, 4>)> = truth
        .iter()
        .step_by(10)
        .map(|s| (*s.q(), *s.qd()))
        .collect();
    let (mut t_ekf, mut t_jac, mut t_fd, mut r_jac, mut r_fd) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        let mut ekf = fresh.clone();
        let t = Instant::now();
        for y in ys.iter().take(BATCH) {
            ekf.predict(black_box(&u)).unwrap();
            black_box(ekf.correct(black_box(y)).unwrap());
        }
        let e = t.elapsed().as_nanos() as f64 / BATCH as f64;
        let t = Instant::now();
        for (q, qd) in states.iter().take(BATCH) {
            black_box(black_box(&m).forward_dynamics_jacobians(black_box(q), black_box(qd), &u));
        }
        let j = t.elapsed().as_nanos() as f64 / BATCH as f64;
        let t = Instant::now();
        for (q, qd) in states.iter().take(BATCH) {
            black_box(black_box(&m).forward_dynamics(black_box(q), black_box(qd), &u));
        }
        let f = t.elapsed().as_nanos() as f64 / BATCH as f64;
        t_ekf.push(e);
        t_jac.push(j);
        t_fd.push(f);
        r_jac.push(e / j);
        r_fd.push(e / f);
    }
    println!(
        "| {name} | {:.0} | {:.1} | {:.1} | {:.1} | {:.0} |",
        median(t_ekf),
        median(t_jac),
        median(t_fd),
        median(r_jac),
        median(r_fd)
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument selects nothing here.
    println!("{ROUNDS} rounds of {BATCH} calls each, interleaved; medians");
    println!("| model | predict + update ns | jacobians ns | forward_dynamics ns | EKF / jacobians | EKF / forward_dynamics |");
    println!("|---|---|---|---|---|---|");
    bench::<Conventional>("conventional");
    bench::<Lab>("lab");
}
