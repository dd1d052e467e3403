//! The cost of a whole fit (`furuta::identify::identify`, stage one and stage two) of a 10 s
//! recording of the `lab` rig at 500 Hz with 2048-count encoders (5000 samples), the size of the
//! MuJoCo recording of docs/identification.md, against two baselines in the same run: stage one
//! alone (`refine: false`) and one `f64` simulation of the recording by RK4 at stage two's step
//! (the unit stage two's Jacobians are made of).
//!
//! `cargo bench --bench identify`. The recording is made here by furuta's RK4 from parameters off
//! nominal as in the MuJoCo test (`J1` +25 %, `J2p` and `J2n` −20 %, `b1` +30 %, `b2` −25 %),
//! driven by `furuta excite`'s multisine at 5 V; known: `m1 l1 L1 m2 l2 kt km Rm g`; fitted:
//! `J1 J2p J2n b1 b2`. Medians over `ROUNDS` rounds, interleaved.

use std::hint::black_box;
use std::time::Instant;

use furuta::identify::excite::{Excitation, Kind};
use furuta::identify::{identify, Options, Recording};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{SVector, Vector4};
use furuta::state::State;

const ROUNDS: usize = 3;
const RATE: f64 = 500.0;
const COUNTS: f64 = 2048.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The rig's run under the held inputs `v`, read by encoders (floor of the angle; the
/// pendulum's zero a quarter turn from the arm's).
fn record(truth: &Lab, v: &[f64]) -> Recording<4, 1> {
    let mut s =
        State::for_model(truth, Vector4::new(1.0, 0.0, 0.0, -1.0), Vector4::zeros()).unwrap();
    let mut rec = Recording::default();
    let sub = 20;
    let h = 1.0 / (RATE * sub as f64);
    let d = std::f64::consts::TAU / COUNTS;
    let read = |c: f64, si: f64, offset: f64| {
        let a = (si.atan2(c) - offset).rem_euclid(std::f64::consts::TAU);
        let a = d * (a / d).floor() + offset;
        (a.cos(), a.sin())
    };
    for (k, &vk) in v.iter().enumerate() {
        let t = k as f64 / RATE;
        let q = *s.q();
        let (a1, a2) = read(q[0], q[1], 0.0);
        let (b1, b2) = read(q[2], q[3], -std::f64::consts::FRAC_PI_2);
        let u = SVector::<f64, 1>::new(vk);
        rec.push(t, Vector4::new(a1, a2, b1, b2), u);
        s = Rk4::new(h)
            .integrate_steps(truth, &s, t, sub, |_, _, _| u, |_, _| {})
            .unwrap()
            .state;
    }
    rec
}

fn main() {
    let n = Lab::default();
    let truth = Lab {
        J1: n.J1 * 1.25,
        J2p: n.J2p * 0.8,
        J2n: n.J2n * 0.8,
        b1: n.b1 * 1.3,
        b2: n.b2 * 0.75,
        ..n
    };
    let excitation = Excitation {
        kind: Kind::Multisine,
        u_max: 5.0,
        t_end: 10.0,
        rate: RATE,
        f_low: 0.2,
        f_high: 5.0,
    };
    let v: Vec<f64> = excitation.samples(1).1.into_iter().map(|u| u[0]).collect();
    let rec = record(&truth, &v);
    let known: Vec<(String, f64)> = [
        ("m1", truth.m1),
        ("l1", truth.l1),
        ("L1", truth.L1),
        ("m2", truth.m2),
        ("l2", truth.l2),
        ("kt", truth.kt),
        ("km", truth.km),
        ("Rm", truth.Rm),
        ("g", truth.g),
    ]
    .iter()
    .map(|(k, x)| (k.to_string(), *x))
    .collect();
    let fit = Some(
        ["J1", "J2p", "J2n", "b1", "b2"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    );
    let whole = Options {
        known: known.clone(),
        fit: fit.clone(),
        ..Options::default()
    };
    let stage_one = Options {
        known,
        fit,
        refine: false,
        ..Options::default()
    };
    // Stage two's step: each sample interval in equal steps no longer than `max_step`.
    let steps = (1.0 / (RATE * whole.max_step)).ceil() as usize;
    let h = 1.0 / (RATE * steps as f64);
    let s0 = State::for_model(&n, Vector4::new(1.0, 0.0, 0.0, -1.0), Vector4::zeros()).unwrap();

    let (mut t_whole, mut t_one, mut t_sim) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..ROUNDS {
        let start = Instant::now();
        let f = identify(&n, &rec, &whole).unwrap();
        t_whole.push(start.elapsed().as_secs_f64());
        last = Some(f);

        let start = Instant::now();
        black_box(identify(&n, &rec, &stage_one).unwrap());
        t_one.push(start.elapsed().as_secs_f64());

        let start = Instant::now();
        let mut s = s0;
        for (k, &vk) in v.iter().enumerate() {
            let u = SVector::<f64, 1>::new(vk);
            s = Rk4::new(h)
                .integrate_steps(&n, &s, k as f64 / RATE, steps, |_, _, _| u, |_, _| {})
                .unwrap()
                .state;
        }
        black_box(s);
        t_sim.push(start.elapsed().as_secs_f64());
    }
    let (whole_s, one_s, sim_s) = (median(t_whole), median(t_one), median(t_sim));
    let f = last.unwrap();
    println!(
        "identify lab, 10 s at 500 Hz, 2048 counts ({} samples), 5 parameters fitted:",
        rec.t.len()
    );
    println!(
        "  whole fit (stage one + stage two, {} iterations): {whole_s:.3} s (goal <= 10 s)",
        f.iterations
    );
    println!(
        "  stage one alone: {one_s:.4} s; whole / stage one = {:.1}",
        whole_s / one_s
    );
    println!(
        "  one f64 RK4 simulation of the recording ({steps} steps per sample): {sim_s:.4} s; whole / simulation = {:.1}",
        whole_s / sim_s
    );
    for e in &f.estimates {
        println!("  {}: {:e}", e.name, e.value);
    }
}
