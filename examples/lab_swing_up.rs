//! The lab rig (a DC motor driven by a voltage) swung up and balanced by a digital controller
//! that reads encoders: prints the feasibility of the swing-up at the limit, the catch region,
//! and each run — with the extended Kalman filter in the loop and, for comparison, the
//! filtered difference — from 0.05 rad off hanging at rest, RK4 at a quarter of the period.
//!
//! `cargo run --release --example lab_swing_up -- [b1 b2 u_max rate counts t_end]`
//! (defaults: the light damping 2.7e-4 5e-5, 10 V, 500 Hz, 2048 counts, 20 s).

use std::cell::Cell;

use furuta::analysis::Equilibrium;
use furuta::control::{
    digital_swing_up, feasibility, smallest_limit, tilted_hanging, Controller, DigitalDesign,
    DigitalSwingUp, Observer, Sensing,
};
use furuta::estimate::DEFAULT_Q_NOISE;
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::SVector;

/// What a run did.
struct Outcome {
    /// From when `|tilt| ≤ 0.01` rad held to the end.
    balanced_from: Option<f64>,
    switches: usize,
    /// The largest tilt over the last 3 s [rad].
    late_tilt: f64,
    /// The RMSE of the pendulum rate the controller was given [rad/s].
    rate_rmse: f64,
}

fn run(
    m: &Lab,
    c: &DigitalSwingUp<Lab, 4, 1>,
    design: &DigitalDesign<1>,
    t_end: f64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let s0 = tilted_hanging(m, 0.05)?;
    let h = design.period / 4.0;
    let (from, late) = (Cell::new(None::<f64>), Cell::new(0.0f64));
    let (sq, n, next) = (Cell::new(0.0), Cell::new(0usize), Cell::new(0usize));
    let rate = |q: &SVector<f64, 4>, v: &SVector<f64, 4>| q[2] * v[3] - q[3] * v[2];
    let law = |t: f64, q: &SVector<f64, 4>, qd: &SVector<f64, 4>| {
        let u = c.control(t, q, qd);
        if t >= next.get() as f64 * design.period - 1e-9 {
            next.set(next.get() + 1);
            if let Some((qe, qde)) = c.estimate() {
                sq.set(sq.get() + (rate(&qe, &qde) - rate(q, qd)).powi(2));
                n.set(n.get() + 1);
            }
        }
        u
    };
    Rk4::new(h).integrate_steps(m, &s0, 0.0, (t_end / h).round() as usize, law, |t, s| {
        let tilt = s.q()[2].atan2(s.q()[3]).abs();
        if tilt <= 0.01 {
            from.set(from.get().or(Some(t)));
        } else {
            from.set(None);
        }
        if t > t_end - 3.0 {
            late.set(late.get().max(tilt));
        }
    })?;
    Ok(Outcome {
        balanced_from: from.get(),
        switches: c.inner.switches(),
        late_tilt: late.get(),
        rate_rmse: (sq.get() / n.get().max(1) as f64).sqrt(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let get = |i: usize, d: f64| args.get(i).copied().unwrap_or(d);
    let m = Lab {
        b1: get(0, 2.7e-4),
        b2: get(1, 5e-5),
        ..Lab::new()
    };
    let (u_max, rate, counts, t_end) = (get(2, 10.0), get(3, 500.0), get(4, 2048.0), get(5, 20.0));
    let period = 1.0 / rate;
    let limit = SVector::<f64, 1>::new(u_max);
    let up = Equilibrium::inverted(&m)?;
    let s0 = tilted_hanging(&m, 0.05)?;
    let f = feasibility(&m, &up.q, &s0, limit)?;
    println!(
        "lab, b1 = {:e}, b2 = {:e}, {u_max} V, {rate} Hz, {counts} counts",
        m.b1, m.b2
    );
    println!(
        "feasibility: pumping {} the upright energy (peak E_p - E* = {:.3e} J); smallest limit {:?} V",
        if f.reachable() { "reaches" } else { "does not reach" },
        f.peak - f.target,
        smallest_limit(&m, &up.q, &s0, SVector::<f64, 1>::new(1.0), (0.0, 40.0))?
    );
    for (name, observer) in [
        (
            "extended Kalman filter",
            Observer::Kalman {
                q_noise: DEFAULT_Q_NOISE,
            },
        ),
        ("filtered difference", Observer::default_difference(period)),
    ] {
        for delay in [false, true] {
            let design = DigitalDesign {
                u_max: limit,
                period,
                delay,
                sensing: Sensing::Encoders {
                    counts: counts as u32,
                    observer,
                },
                q: None,
                r: None,
            };
            let (c, region) = digital_swing_up(&m, &design)?;
            if name == "extended Kalman filter" {
                println!(
                    "catch region{}: c = {:.2} (c* = {:.2}, shrunk {} times, grown {} times; {} points \
                     per level set; worst ratio {:.7}, at most {} samples, excursion {:.3})",
                    if delay { " (one-sample delay)" } else { "" },
                    region.level,
                    region.unsaturated,
                    region.shrinks,
                    region.grows,
                    region.points,
                    region.worst_ratio,
                    region.samples,
                    region.excursion
                );
            }
            let o = run(&m, &c, &design, t_end)?;
            let from = o
                .balanced_from
                .map_or("never".to_string(), |t| format!("{t:.3} s"));
            println!(
                "{name}{}: balanced from {from}, {} switches, largest tilt over the last 3 s \
                 {:.2e} rad, pendulum rate RMSE {:.4} rad/s",
                if delay { ", one-sample delay" } else { "" },
                o.switches,
                o.late_tilt,
                o.rate_rmse
            );
        }
    }
    Ok(())
}
