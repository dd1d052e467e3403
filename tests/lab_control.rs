//! The lab rig (a DC motor driven by a voltage, back-EMF, friction) swung up and balanced by the
//! digital controller of `furuta::control::digital_swing_up`: 500 Hz zero-order hold,
//! 2048-count encoders and the extended Kalman filter of `furuta::estimate` in the loop, on
//! furuta's own simulation. The MuJoCo plant's
//! version of the same runs is `python/tests/test_lab_control.py`.

use std::cell::Cell;

use furuta::control::{
    catch_region, digital_swing_up, feasibility, smallest_limit, tilted_hanging, Controller,
    DigitalDesign, Mode, Observer, Sensing,
};
use furuta::estimate::DEFAULT_Q_NOISE;
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{SVector, Vector1, Vector4};
use furuta::state::State;
use furuta::Model;

const RATE: f64 = 500.0;
const COUNTS: u32 = 2048;

fn light() -> Lab {
    Lab {
        b1: 2.7e-4,
        b2: 5e-5,
        ..Lab::new()
    }
}

const KALMAN: Observer = Observer::Kalman {
    q_noise: DEFAULT_Q_NOISE,
};

fn design(u_max: f64, delay: bool, observer: Observer) -> DigitalDesign<1> {
    DigitalDesign {
        u_max: Vector1::new(u_max),
        period: 1.0 / RATE,
        delay,
        sensing: Sensing::Encoders {
            counts: COUNTS,
            observer,
        },
        q: None,
        r: None,
    }
}

/// The pendulum's tilt from upright [rad] (`q2 = e2` is upright).
fn tilt(q: &SVector<f64, 4>) -> f64 {
    q[2].atan2(q[3]).abs()
}

/// A run of the digital swing-up from 0.05 rad off hanging at rest.
struct Swing {
    /// The time from which `|tilt| ≤ 0.01` held to the end.
    balanced_from: Option<f64>,
    /// The supervisor's switches.
    switches: usize,
    /// The largest input applied.
    largest: f64,
    /// The RMSE of the pendulum's rate the controller was given, against the truth, over the
    /// samples [rad/s].
    rate_rmse: f64,
}

fn swing(m: &Lab, u_max: f64, delay: bool, observer: Observer, t_end: f64) -> Swing {
    let (c, _) = digital_swing_up(m, &design(u_max, delay, observer)).unwrap();
    let a: f64 = 0.05;
    let s0 = State::for_model(
        m,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )
    .unwrap();
    let from = Cell::new(None::<f64>);
    let largest = Cell::new(0.0f64);
    let (sq, samples, next) = (Cell::new(0.0), Cell::new(0usize), Cell::new(0usize));
    let rate = |q: &SVector<f64, 4>, qd: &SVector<f64, 4>| q[2] * qd[3] - q[3] * qd[2];
    let law = |t: f64, q: &SVector<f64, 4>, qd: &SVector<f64, 4>| {
        let u = c.control(t, q, qd);
        largest.set(largest.get().max(u[0].abs()));
        // The first call at or after a sample instant is the sample.
        if t >= next.get() as f64 / RATE - 1e-9 {
            next.set(next.get() + 1);
            if let Some((qe, qde)) = c.estimate() {
                sq.set(sq.get() + (rate(&qe, &qde) - rate(q, qd)).powi(2));
                samples.set(samples.get() + 1);
            }
        }
        u
    };
    let h = 0.25 / RATE;
    Rk4::new(h)
        .integrate_steps(m, &s0, 0.0, (t_end / h).round() as usize, law, |t, s| {
            if tilt(s.q()) <= 0.01 {
                if from.get().is_none() {
                    from.set(Some(t));
                }
            } else {
                from.set(None);
            }
        })
        .unwrap();
    assert_eq!(c.inner.mode(), Mode::Balance);
    Swing {
        balanced_from: from.get(),
        switches: c.inner.switches(),
        largest: largest.get(),
        rate_rmse: (sq.get() / samples.get() as f64).sqrt(),
    }
}

#[test]
fn light_damping_at_10_volts_is_balanced_within_6_s_and_held() {
    let r = swing(&light(), 10.0, false, KALMAN, 20.0);
    let from = r.balanced_from.expect("balanced at the end");
    eprintln!(
        "light damping, 10 V, EKF: balanced from {from:.3} s, {} switches, pendulum rate RMSE {:.4} rad/s",
        r.switches, r.rate_rmse
    );
    assert!(from <= 6.0, "{from}");
    assert!(r.switches <= 3, "{}", r.switches);
    assert!(r.largest <= 10.0 && r.largest > 9.0, "{}", r.largest);
}

/// In the loop, the filter gives the controller a far better rate than the lab baseline does on
/// the same run, and both swing up.
#[test]
fn the_kalman_filter_in_the_loop_beats_the_filtered_difference() {
    let ekf = swing(&light(), 10.0, false, KALMAN, 8.0);
    let diff = swing(
        &light(),
        10.0,
        false,
        Observer::default_difference(1.0 / RATE),
        8.0,
    );
    eprintln!(
        "pendulum rate RMSE in the loop: EKF {:.4} rad/s, filtered difference {:.4} rad/s; balanced from {:?} and {:?} s",
        ekf.rate_rmse, diff.rate_rmse, ekf.balanced_from, diff.balanced_from
    );
    assert!(ekf.balanced_from.is_some() && diff.balanced_from.is_some());
    assert!(ekf.rate_rmse < 0.3 * diff.rate_rmse);
}

#[test]
fn a_one_sample_delay_is_compensated() {
    let r = swing(&light(), 10.0, true, KALMAN, 20.0);
    let from = r.balanced_from.expect("balanced at the end");
    eprintln!(
        "light damping, 10 V, delay: balanced from {from:.3} s, {} switches",
        r.switches
    );
    assert!(from <= 6.0 && r.switches <= 3, "{from} {}", r.switches);
}

#[test]
fn default_damping_at_18_volts_is_balanced_within_10_s() {
    let r = swing(&Lab::new(), 18.0, false, KALMAN, 20.0);
    let from = r.balanced_from.expect("balanced at the end");
    eprintln!(
        "default damping, 18 V: balanced from {from:.3} s, {} switches",
        r.switches
    );
    assert!(from <= 10.0 && r.switches <= 3, "{from} {}", r.switches);
}

/// The MuJoCo measurement: on the default damping, bang–bang pumping along
/// `sign(ω₂ cos θ₂)` peaks 3.2·10⁻³ J below the upright energy at 10 V and above it at 18 V.
#[test]
fn feasibility_matches_the_measured_shortfall() {
    let m = Lab::new();
    let up = furuta::analysis::Equilibrium::inverted(&m).unwrap();
    let s0 = tilted_hanging(&m, 0.05).unwrap();
    let at10 = feasibility(&m, &up.q, &s0, Vector1::new(10.0)).unwrap();
    assert!(!at10.reachable());
    assert!(
        (at10.shortfall() - 3.2e-3).abs() < 0.2e-3,
        "{}",
        at10.shortfall()
    );
    assert!(feasibility(&m, &up.q, &s0, Vector1::new(18.0))
        .unwrap()
        .reachable());
    let smallest = smallest_limit(&m, &up.q, &s0, Vector1::new(1.0), (0.0, 40.0))
        .unwrap()
        .unwrap();
    assert!(smallest > 10.0 && smallest < 18.0, "{smallest}");
    // The light damping needs far less (the issue: 6 V is enough).
    let l = light();
    let up = furuta::analysis::Equilibrium::inverted(&l).unwrap();
    let smallest_light = smallest_limit(&l, &up.q, &s0, Vector1::new(1.0), (0.0, 40.0))
        .unwrap()
        .unwrap();
    assert!(smallest_light < 6.0, "{smallest_light}");
}

/// Inside the catch region the saturated sampled LQR brings the state to upright: 200 points
/// drawn inside the level set (not only on it, as the region's own check), each run 3 s. The
/// LQR is the digital design's, with the arm free: the supervisor engages it (the arm's angle
/// measured from where it is) before reading the cost, so the region is the slice of the level
/// set with the arm's angle zero, and the points are drawn in that slice.
#[test]
fn the_catch_region_is_caught() {
    let m = light();
    let period = 1.0 / RATE;
    let u_max = Vector1::new(10.0);
    let (c, region) = digital_swing_up(&m, &design(10.0, false, KALMAN)).unwrap();
    let lqr = c.inner.lqr.clone();
    assert_eq!(lqr.free_coordinates(), vec![0], "the arm is free");
    // The same level from the region's own function.
    assert_eq!(catch_region(&m, &lqr, &u_max, period), region);
    assert!(region.level > 0.0);
    let s = &lqr.lqr().s;
    let kept = [1, 2, 3];
    let slice = s.select_rows(&kept).select_columns(&kept);
    let lt = slice.cholesky().unwrap().l().transpose();
    let mut seed = 17u64;
    let mut uniform = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200 {
        let z = furuta::nalgebra::DVector::from_fn(3, |_, _| uniform() - 0.5);
        let r = uniform().cbrt();
        let y = lt
            .clone()
            .solve_upper_triangular(&(z.normalize() * r))
            .unwrap()
            * region.level.sqrt();
        let x = furuta::nalgebra::DVector::from_fn(4, |i, _| if i == 0 { 0.0 } else { y[i - 1] });
        assert!((x.dot(&(s * &x)) - r * r * region.level).abs() < 1e-9 * region.level);
        let (q, qd) = lqr.from_local(&x).unwrap();
        let s0 = State::new_projected(<Lab as Model<4, 1>>::MANIFOLDS, q, qd).unwrap();
        let held = furuta::control::ZeroOrderHold::new(
            furuta::control::Saturated::new(lqr.clone(), u_max),
            period,
        );
        let run = Rk4::new(period / 4.0)
            .integrate_steps(&m, &s0, 0.0, 6000, held.law(), |_, _| {})
            .unwrap();
        assert!(tilt(run.state.q()) < 1e-3, "{x}");
    }
}

/// The goal's robustness on furuta's own plant (the MuJoCo version is
/// `python/tests/test_lab_control.py`): the controller designed on the nominal light-damping
/// model, 10 V, 500 Hz, 2048-count encoders, the EKF in the loop, holds at least 18 of 20 rigs
/// whose masses, inertias, damping and motor constants are drawn within ±20 % (seeded here,
/// independently of the Python draws): balanced within 6 s, held to 20 s, at most 3 switches.
#[test]
fn twenty_rigs_within_20_percent_are_swung_up_and_held() {
    let nominal = light();
    let (c, _) = digital_swing_up(&nominal, &design(10.0, false, KALMAN)).unwrap();
    let mut seed = 2026u64;
    let mut factor = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        0.8 + 0.4 * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut held = 0;
    for _ in 0..20 {
        let n = &nominal;
        let j2 = factor();
        let plant = Lab {
            m1: n.m1 * factor(),
            J1: n.J1 * factor(),
            m2: n.m2 * factor(),
            J2p: n.J2p * j2,
            J2n: n.J2n * j2,
            b1: n.b1 * factor(),
            b2: n.b2 * factor(),
            kt: n.kt * factor(),
            km: n.km * factor(),
            Rm: n.Rm * factor(),
            ..*n
        };
        c.reset();
        let s0 = tilted_hanging(&plant, 0.05).unwrap();
        let h = 0.25 / RATE;
        let from = Cell::new(None::<f64>);
        Rk4::new(h)
            .integrate_steps(
                &plant,
                &s0,
                0.0,
                (20.0 / h).round() as usize,
                c.law(),
                |t, s| {
                    if tilt(s.q()) <= 0.01 {
                        from.set(from.get().or(Some(t)));
                    } else {
                        from.set(None);
                    }
                },
            )
            .unwrap();
        let ok = from.get().is_some_and(|t| t <= 6.0) && c.inner.switches() <= 3;
        eprintln!(
            "rig m2 x{:.3} J2 x{j2:.3} kt x{:.3}: balanced from {:?}, {} switches",
            plant.m2 / n.m2,
            plant.kt / n.kt,
            from.get(),
            c.inner.switches()
        );
        held += usize::from(ok);
    }
    eprintln!("robustness on furuta's plant: {held} of 20 held");
    assert!(held >= 18, "{held} of 20");
}

#[test]
fn bad_designs_are_refused() {
    let m = light();
    let mut d = design(10.0, false, KALMAN);
    d.period = 0.0;
    assert!(digital_swing_up(&m, &d).is_err());
    assert!(digital_swing_up(&m, &design(-1.0, false, KALMAN)).is_err());
}

/// The conventional pendulum under the same digital controller (1 kHz, exact states, the
/// default torque limit) is still caught by 3.1 s with one switch.
#[test]
fn the_conventional_pendulum_is_still_caught_by_3_1_s() {
    let m = furuta::models::Conventional::new();
    let u = furuta::control::default_torque_limit(&m).unwrap();
    let d = DigitalDesign {
        u_max: Vector1::new(u),
        period: 1e-3,
        delay: false,
        sensing: Sensing::Exact,
        q: None,
        r: None,
    };
    let (c, _) = digital_swing_up(&m, &d).unwrap();
    let a: f64 = 0.05;
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )
    .unwrap();
    Rk4::new(2.5e-4)
        .integrate_steps(&m, &s0, 0.0, 40_000, c.law(), |_, _| {})
        .unwrap();
    let caught = c.inner.balancing_since().expect("balancing at 10 s");
    eprintln!(
        "conventional: caught at {caught:.3} s, {} switches",
        c.inner.switches()
    );
    assert!(caught <= 3.1, "{caught}");
    assert!(c.inner.switches() <= 3);
}
