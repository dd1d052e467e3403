//! The identification tests' and benchmark's rig: recordings of the lab model made with
//! furuta's own RK4, read by encoders, from parameters off nominal as in the MuJoCo test.

use furuta::identify::excite::{Excitation, Kind};
use furuta::identify::Recording;
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{SVector, Vector4};
use furuta::state::State;

/// A run of `truth` at `rate` Hz with the inputs `v` held between samples, read by encoders of
/// `counts` counts per revolution (floor of the angle), or exactly (`counts == 0`).
pub fn record(truth: &Lab, v: &[f64], rate: f64, counts: usize) -> Recording<4, 1> {
    let mut s =
        State::for_model(truth, Vector4::new(1.0, 0.0, 0.0, -1.0), Vector4::zeros()).unwrap();
    let mut rec = Recording::default();
    let sub = 20;
    let h = 1.0 / (rate * sub as f64);
    for (k, &vk) in v.iter().enumerate() {
        let t = k as f64 / rate;
        let q = *s.q();
        let read = |c: f64, si: f64, offset: f64| {
            if counts == 0 {
                return (c, si);
            }
            let d = std::f64::consts::TAU / counts as f64;
            let a = (si.atan2(c) - offset).rem_euclid(std::f64::consts::TAU);
            let a = d * (a / d).floor() + offset;
            (a.cos(), a.sin())
        };
        let (a1, a2) = read(q[0], q[1], 0.0);
        let (b1, b2) = read(q[2], q[3], -std::f64::consts::FRAC_PI_2);
        let u = SVector::<f64, 1>::new(vk);
        rec.push(t, Vector4::new(a1, a2, b1, b2), u);
        let run = Rk4::new(h)
            .integrate_steps(truth, &s, t, sub, |_, _, _| u, |_, _| {})
            .unwrap();
        s = run.state;
    }
    rec
}

pub fn truth() -> Lab {
    let n = Lab::default();
    Lab {
        J1: n.J1 * 1.25,
        J2p: n.J2p * 0.8,
        J2n: n.J2n * 0.8,
        b1: n.b1 * 1.3,
        b2: n.b2 * 0.75,
        ..n
    }
}

pub fn known(p: &Lab) -> Vec<(String, f64)> {
    [
        ("m1", p.m1),
        ("l1", p.l1),
        ("L1", p.L1),
        ("m2", p.m2),
        ("l2", p.l2),
        ("kt", p.kt),
        ("km", p.km),
        ("Rm", p.Rm),
        ("g", p.g),
    ]
    .iter()
    .map(|(n, v)| (n.to_string(), *v))
    .collect()
}

pub fn excitation(t_end: f64) -> Vec<f64> {
    let e = Excitation {
        kind: Kind::Multisine,
        u_max: 5.0,
        t_end,
        rate: 500.0,
        f_low: 0.2,
        f_high: 5.0,
    };
    e.samples(1).1.into_iter().map(|u| u[0]).collect()
}

pub fn fit_list() -> Option<Vec<String>> {
    Some(
        ["J1", "J2p", "J2n", "b1", "b2"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    )
}
