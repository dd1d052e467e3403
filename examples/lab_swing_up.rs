//! The lab rig (a DC motor driven by a voltage) swung up and balanced by a 500 Hz digital
//! controller that reads 2048-count encoders: prints the feasibility of the swing-up at the
//! limit, the catch region, and what happened.
//!
//! `cargo run --release --example lab_swing_up -- [b1 b2 u_max rate counts t_end]`
//! (defaults: the light damping 2.7e-4 5e-5, 10 V, 500 Hz, 2048 counts, 20 s).

use std::cell::Cell;

use furuta::analysis::Equilibrium;
use furuta::control::{
    catch_region, feasibility, smallest_limit, Controller, EnergySwingUp, LocalLqr, SampledLoop,
    Sensing, Supervisor, CUTOFF_FRACTION,
};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{DMatrix, SVector, Vector4};
use furuta::state::State;
use furuta::Model;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if std::env::args().nth(1).as_deref() == Some("conventional") {
        let m = furuta::models::Conventional::new();
        let u = furuta::control::default_torque_limit(&m)?;
        for rate in [1000.0, 500.0] {
            println!(
                "conventional at {rate} Hz: {:?}",
                digital_run(&m, u, rate, Sensing::Exact, 20.0)
            );
        }
        return Ok(());
    }
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers"))
        .collect();
    let get = |i: usize, d: f64| args.get(i).copied().unwrap_or(d);
    let mut m = Lab::new();
    m.b1 = get(0, 2.7e-4);
    m.b2 = get(1, 5e-5);
    let u_max = get(2, 10.0);
    let rate = get(3, 500.0);
    let counts = get(4, 2048.0) as u32;
    let t_end = get(5, 20.0);
    let period = 1.0 / rate;
    let limit = SVector::<f64, 1>::new(u_max);
    let up = Equilibrium::inverted(&m)?;
    let lin = up.linearize(&m)?;
    let q_w = DMatrix::from_diagonal(&furuta::nalgebra::DVector::from_vec(
        std::env::var("LAB_Q")
            .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
            .unwrap_or(vec![1.0, 1.0, 1.0, 1.0]),
    ));
    let r_w = DMatrix::from_element(
        1,
        1,
        std::env::var("LAB_R").map_or(1.0, |s| s.parse().unwrap()),
    );
    let lqr = LocalLqr::from_linearization_sampled(
        <Lab as Model<4, 1>>::MANIFOLDS,
        &lin,
        &q_w,
        &r_w,
        period,
    )?
    .with_free_link(&m, 0)?;
    println!("K = {}", lqr.gain());
    let a: f64 = 0.05;
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )?;
    let f = feasibility(&m, &up.q, &s0, limit)?;
    println!(
        "feasibility at {u_max} V: peak E_p − E* = {:.3e} J, reached at {:?}",
        f.peak - f.target,
        f.reached_at
    );
    let smallest = smallest_limit(&m, &up.q, &s0, SVector::<f64, 1>::new(1.0), (0.0, 40.0))?;
    println!("smallest limit: {smallest:?} V");
    let region = catch_region(&m, &lqr, &limit, period);
    println!("catch region: {region:?}");
    let swing = EnergySwingUp::new(&m, &up.q, limit)?;
    let release = std::env::var("LAB_RELEASE").map_or(4.0, |s| s.parse().unwrap());
    let sup = Supervisor::new(swing, lqr, limit, period).with_catch_region(&region, release);
    let sensing = if counts == 0 {
        Sensing::Exact
    } else {
        Sensing::Encoders {
            counts,
            cutoff: std::env::var("LAB_CUT")
                .map_or(CUTOFF_FRACTION * std::f64::consts::PI / period, |s| {
                    s.parse().unwrap()
                }),
        }
    };
    let delay = std::env::var("LAB_DELAY").is_ok();
    let mut c = SampledLoop::new(sup, <Lab as Model<4, 1>>::MANIFOLDS, period, delay, sensing);
    if std::env::var("LAB_PREDICT").is_ok() {
        c = c.with_prediction(m.clone());
    }
    let trace = std::env::var("LAB_TRACE").is_ok();
    let balanced_from = Cell::new(None::<f64>);
    let worst_late = Cell::new(0.0f64);
    let steps = (t_end / period * 4.0).round() as usize;
    Rk4::new(period / 4.0).integrate_steps(&m, &s0, 0.0, steps, c.law(), |t, s| {
        let q = s.q();
        let tilt = q[2].atan2(q[3]).abs();
        if tilt <= 0.01 {
            if balanced_from.get().is_none() {
                balanced_from.set(Some(t));
            }
        } else {
            balanced_from.set(None);
        }
        if trace && (t * 10.0).fract() < 1e-9 {
            println!(
                "t {t:.2} tilt {tilt:.4} arm rate {:.3} est {:?}",
                q[0] * s.qd()[1] - q[1] * s.qd()[0],
                c.estimate().map(|(a, b)| (a[2].atan2(a[3]), b[2], b[3]))
            );
        }
        if t > t_end - 3.0 {
            worst_late.set(worst_late.get().max(tilt));
        }
    })?;
    println!(
        "balanced (|tilt| <= 0.01 rad to the end) from {:?} s; switches {}; mode {:?}; \
         largest tilt over the last 3 s {:.2e} rad",
        balanced_from.get(),
        c.inner.switches(),
        c.inner.mode(),
        worst_late.get()
    );
    Ok(())
}

/// The digital swing-up of `digital_swing_up` on any model with two S¹ links (the pendulum the
/// second, upright at `q2 = e2`), from 0.05 rad off hanging: the time from which the tilt stayed
/// within 0.01 rad and the switches.
#[allow(dead_code)]
pub fn digital_run<M>(
    m: &M,
    u_max: f64,
    rate: f64,
    sensing: Sensing,
    t_end: f64,
) -> (Option<f64>, usize)
where
    M: Model<4, 1, Scalar = f64> + Send + Sync + 'static,
{
    let design = furuta::control::DigitalDesign {
        u_max: SVector::<f64, 1>::new(u_max),
        period: 1.0 / rate,
        delay: false,
        sensing,
        q: None,
        r: None,
    };
    let (c, region) = furuta::control::digital_swing_up(m, &design).unwrap();
    println!("catch region {region:?}");
    let a: f64 = 0.05;
    let s0 = State::new(
        M::MANIFOLDS,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )
    .unwrap();
    let from = Cell::new(None::<f64>);
    let h = 0.25 / rate;
    Rk4::new(h)
        .integrate_steps(
            m,
            &s0,
            0.0,
            (t_end / h).round() as usize,
            c.law(),
            |t, s| {
                let q = s.q();
                if q[2].atan2(q[3]).abs() <= 0.01 {
                    if from.get().is_none() {
                        from.set(Some(t));
                    }
                } else {
                    from.set(None);
                }
            },
        )
        .unwrap();
    (from.get(), c.inner.switches())
}
