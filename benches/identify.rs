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

#[path = "../tests/common/identify_rig.rs"]
mod rig;

use furuta::identify::{identify, Options};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{SVector, Vector4};
use furuta::state::State;

const ROUNDS: usize = 3;
const RATE: f64 = 500.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let n = Lab::default();
    let truth = rig::truth();
    let v = rig::excitation(10.0);
    let rec = rig::record(&truth, &v, RATE, 2048);
    let (known, fit) = (rig::known(&truth), rig::fit_list());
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
