//! The estimator against independent references: its prediction against `integrate::Rk4`, its
//! transition matrix and measurement Jacobians against central differences through
//! `analysis::Chart`, its accuracy against the filtered difference on a swing-up, its
//! consistency (NEES against the χ² band) on noisy swing-ups, its bad inputs.

#![allow(clippy::needless_range_loop)]

use furuta::analysis::{Chart, Equilibrium};
use furuta::control::{default_torque_limit, Controller, EnergySwingUp, LocalLqr, Supervisor};
use furuta::estimate::{
    link_angle, wrap_angle, Ekf, Encoder, EstimateError, FilteredDifference, Sensor, Sensors,
    Unwrap,
};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::{Conventional, Lab, Modified3Dof};
use furuta::nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector4};
use furuta::state::State;
use furuta::Model;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// One step of `integrate::Rk4` with the input held.
fn rk4_step<M: Model<NQ, NU, Scalar = f64>, const NQ: usize, const NU: usize>(
    m: &M,
    s: &State<NQ>,
    h: f64,
    u: SVector<f64, NU>,
) -> State<NQ> {
    Rk4::new(h)
        .integrate_steps(m, s, 0.0, 1, move |_, _, _| u, |_, _| {})
        .unwrap()
        .state
}

fn s3_state() -> State<5> {
    let q = SVector::<f64, 5>::from([0.6, 0.8, 0.48, -0.36, 0.8]);
    let w = [0.3, -0.2, 0.5];
    // q̇2 = w × q2.
    let (a, b) = (&q.as_slice()[2..5], w);
    let v2 = [
        b[1] * a[2] - b[2] * a[1],
        b[2] * a[0] - b[0] * a[2],
        b[0] * a[1] - b[1] * a[0],
    ];
    let qd = SVector::<f64, 5>::from([-0.8 * 1.3, 0.6 * 1.3, v2[0], v2[1], v2[2]]);
    State::new_projected(Modified3Dof::<f64>::MANIFOLDS, q, qd).unwrap()
}

fn conv_state() -> State<4> {
    let (a, b): (f64, f64) = (0.4, 2.1);
    let q = Vector4::new(a.cos(), a.sin(), b.cos(), b.sin());
    let qd = Vector4::new(
        -a.sin() * 1.5,
        a.cos() * 1.5,
        -b.sin() * -3.0,
        b.cos() * -3.0,
    );
    State::for_model(&Conventional::new(), q, qd).unwrap()
}

#[test]
fn prediction_is_the_rk4_step_to_round_off() {
    let m = Conventional::new();
    let s = conv_state();
    let u = SVector::<f64, 1>::new(0.07);
    let sensors = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
    let mut ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &s, SMatrix::identity()).unwrap();
    ekf.predict(&u).unwrap();
    let r = rk4_step(&m, &s, 1.0 / 500.0, u);
    assert!((ekf.q() - r.q()).norm() < 1e-15 && (ekf.qd() - r.qd()).norm() < 1e-14);
    let m3 = Modified3Dof::new();
    let s3 = s3_state();
    let sensors = Sensors::<4>::per_link(Modified3Dof::<f64>::MANIFOLDS, 5, 2048, 0.01).unwrap();
    let mut ekf = Ekf::<_, 5, 1, 6, 4>::new(m3, sensors, 200.0, &s3, SMatrix::identity())
        .unwrap()
        .with_substeps(3)
        .unwrap();
    ekf.predict(&u).unwrap();
    let mut r = s3;
    for _ in 0..3 {
        r = rk4_step(&m3, &r, 1.0 / 600.0, u);
    }
    assert!((ekf.q() - r.q()).norm() < 1e-15 && (ekf.qd() - r.qd()).norm() < 1e-14);
}

/// `Φ` against central differences of `x ↦ chart'⁻¹(step(chart(x)))`, the charts of
/// `analysis::Chart` at the old and the predicted estimate, the step `integrate::Rk4`'s.
fn check_transition<M, const NQ: usize, const NU: usize, const NX: usize, const NY: usize>(
    m: M,
    s: &State<NQ>,
    rate: f64,
    substeps: u32,
    u: SVector<f64, NU>,
    sensors: Sensors<NY>,
) where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut ekf = Ekf::<_, NQ, NU, NX, NY>::new(m.clone(), sensors, rate, s, SMatrix::identity())
        .unwrap()
        .with_substeps(substeps)
        .unwrap();
    let phi = ekf.predict(&u).unwrap();
    let chart = Chart::new(M::MANIFOLDS, s.q()).unwrap();
    let chart_new = Chart::new(M::MANIFOLDS, ekf.q()).unwrap();
    let x0 = chart.to_local(s.q(), s.qd()).unwrap();
    let h = 1.0 / rate / f64::from(substeps);
    let map = |x: &DVector<f64>| -> DVector<f64> {
        let (q, qd) = chart.from_local(x);
        let mut st = State::new_projected(M::MANIFOLDS, q, qd).unwrap();
        for _ in 0..substeps {
            st = rk4_step(&m, &st, h, u);
        }
        chart_new.to_local(st.q(), st.qd()).unwrap()
    };
    let eps = 1e-6;
    let mut fd = DMatrix::zeros(NX, NX);
    for j in 0..NX {
        let mut xp = x0.clone();
        let mut xm = x0.clone();
        xp[j] += eps;
        xm[j] -= eps;
        fd.set_column(j, &((map(&xp) - map(&xm)) / (2.0 * eps)));
    }
    let phi = DMatrix::from_column_slice(NX, NX, phi.as_slice());
    let err = (&phi - &fd).abs().max();
    assert!(
        err < 1e-7 * phi.abs().max(),
        "{}: Φ off by {err}\n{phi}{fd}",
        M::NAME
    );
}

#[test]
fn transition_matrix_is_the_derivative_of_the_step_through_the_charts() {
    let conv = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
    check_transition::<_, 4, 1, 4, 2>(
        Conventional::new(),
        &conv_state(),
        500.0,
        1,
        SVector::from([0.07]),
        conv,
    );
    let lab = Sensors::<2>::per_link(Lab::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
    check_transition::<_, 4, 1, 4, 2>(
        Lab::new(),
        &conv_state(),
        100.0,
        2,
        SVector::from([1.5]),
        lab,
    );
    let s3 = Sensors::<4>::per_link(Modified3Dof::<f64>::MANIFOLDS, 5, 2048, 0.01).unwrap();
    check_transition::<_, 5, 1, 6, 4>(
        Modified3Dof::new(),
        &s3_state(),
        200.0,
        2,
        SVector::from([0.1]),
        s3,
    );
}

/// Every kind of sensor on S¹ × S²: the residual of a state `δ` away (through the chart) falls by
/// `H δ` to second order in `δ`.
#[test]
fn measurement_jacobians_match_the_chart() {
    let m = Modified3Dof::new();
    let s = s3_state();
    let list = [
        Sensor::encoder(0, 4096).unwrap(),
        Sensor::Direction { link: 1, std: 0.01 },
        Sensor::Position {
            index: 3,
            std: 0.01,
        },
        Sensor::Velocity {
            index: 4,
            std: 0.01,
        },
        Sensor::Velocity {
            index: 0,
            std: 0.01,
        },
        Sensor::Direction { link: 0, std: 0.01 },
    ];
    let sensors = Sensors::<9>::new(Modified3Dof::<f64>::MANIFOLDS, 5, &list).unwrap();
    let ekf = Ekf::<_, 5, 1, 6, 9>::new(m, sensors, 500.0, &s, SMatrix::identity()).unwrap();
    let chart = Chart::new(Modified3Dof::<f64>::MANIFOLDS, s.q()).unwrap();
    let x0 = chart.to_local(s.q(), s.qd()).unwrap();
    let read = |q: &SVector<f64, 5>, qd: &SVector<f64, 5>| {
        SVector::<f64, 9>::from([
            // The lower edge of the count's interval (the model adds Δ/2), four turns on.
            link_angle(&q.as_slice()[0..2]) + 4.0 * std::f64::consts::PI
                - std::f64::consts::PI / 4096.0,
            q[2],
            q[3],
            q[4],
            q[3],
            qd[4],
            qd[0],
            q[0],
            q[1],
        ])
    };
    let y0 = read(s.q(), s.qd());
    let (r0, h) = ekf.innovation(&y0);
    assert!(r0.norm() < 1e-14, "{r0}");
    let delta = DVector::from_vec(vec![2e-5, -1e-5, 3e-5, 1e-5, 2e-5, -3e-5]);
    let (q, qd) = chart.from_local(&(&x0 + &delta));
    let (r, _) = ekf.innovation(&read(&q, &qd));
    let dx = SVector::<f64, 6>::from_column_slice(delta.as_slice());
    let pred = h * dx;
    // The padding row of the S² direction (row 3) and of the S¹ direction (row 8) stay zero.
    assert_eq!(
        (r[3], r[8], h.row(3).norm(), h.row(8).norm()),
        (0.0, 0.0, 0.0, 0.0)
    );
    assert!((r - pred).norm() < 1e-8, "residual {r}, H δ {pred}");
}

/// The conventional pendulum swung up and balanced by the supervisor at 500 Hz (zero-order
/// hold), sampled by 2048-count encoders: the true states, the readings and the applied inputs.
fn conventional_swing_up(
    seconds: f64,
) -> (Vec<State<4>>, Vec<SVector<f64, 2>>, Vec<SVector<f64, 1>>) {
    noisy_swing_up(seconds, 0.05, None)
}

/// The swing-up from `tilt` rad; with `noise = (q, rng)`, white generalized-acceleration noise
/// of density `q` rad²/s³ kicks both links' rates at every integrator step, and the encoders'
/// zeros are random within a cell.
fn noisy_swing_up(
    seconds: f64,
    tilt: f64,
    mut noise: Option<(f64, &mut ChaCha8Rng)>,
) -> (Vec<State<4>>, Vec<SVector<f64, 2>>, Vec<SVector<f64, 1>>) {
    let m = Conventional::new();
    let rate = 500.0;
    let u_max = SVector::<f64, 1>::new(default_torque_limit(&m).unwrap());
    let up = Equilibrium::inverted(&m).unwrap();
    let lqr = LocalLqr::design(&m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1))
        .unwrap()
        .with_free_link(&m, 0)
        .unwrap();
    let sup = Supervisor::new(
        EnergySwingUp::new(&m, &up.q, u_max).unwrap(),
        lqr,
        u_max,
        1.0 / rate,
    );
    let mut s = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, tilt.sin(), -tilt.cos()),
        Vector4::zeros(),
    )
    .unwrap();
    let enc = Encoder::new(2048).unwrap();
    let zero = match &mut noise {
        Some((_, rng)) => [
            rng.random::<f64>() * enc.resolution(),
            rng.random::<f64>() * enc.resolution(),
        ],
        None => [0.0, 0.0],
    };
    let mut unwrap = [Unwrap::new(), Unwrap::new()];
    let (mut states, mut ys, mut us) = (Vec::new(), Vec::new(), Vec::new());
    let n = (seconds * rate) as usize;
    for k in 0..n {
        let t = k as f64 / rate;
        let u = sup.control(t, s.q(), s.qd());
        let y = SVector::<f64, 2>::from([
            enc.read(unwrap[0].next(link_angle(&s.q().as_slice()[0..2])) + zero[0]) - zero[0],
            enc.read(unwrap[1].next(link_angle(&s.q().as_slice()[2..4])) + zero[1]) - zero[1],
        ]);
        states.push(s);
        ys.push(y);
        us.push(u);
        let h = 1.0 / rate / 10.0;
        for _ in 0..10 {
            s = Rk4::new(h)
                .integrate_steps(&m, &s, t, 1, move |_, _, _| u, |_, _| {})
                .unwrap()
                .state;
            if let Some((q, rng)) = &mut noise {
                // A rate kick along each link's tangent `S q_i`.
                let (qv, mut v) = (*s.q(), *s.qd());
                for i in 0..2 {
                    let kick = gaussian(rng) * (*q * h).sqrt();
                    v[2 * i] -= kick * qv[2 * i + 1];
                    v[2 * i + 1] += kick * qv[2 * i];
                }
                s = State::for_model(&m, qv, v).unwrap();
            }
        }
    }
    (states, ys, us)
}

fn rates(s: &State<4>) -> [f64; 2] {
    let (q, v) = (s.q(), s.qd());
    [q[0] * v[1] - q[1] * v[0], q[2] * v[3] - q[3] * v[2]]
}

#[test]
fn beats_the_best_filtered_difference_on_a_conventional_swing_up() {
    let (states, ys, us) = conventional_swing_up(8.0);
    let end = states.last().unwrap().q()[3];
    assert!(end > 0.99, "the swing-up did not balance: q2_2 = {end}");
    let m = Conventional::new();
    let sensors = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
    let q0 = sensors
        .configuration::<4>(Conventional::<f64>::MANIFOLDS, &ys[0])
        .unwrap();
    let start = State::for_model(&m, q0, Vector4::zeros()).unwrap();
    let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([1e-6, 1e-6, 1e-2, 1e-2]));
    let mut ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &start, p0)
        .unwrap()
        .with_process_noise(&[1e-3, 1e-3])
        .unwrap();
    let mut sq = 0.0;
    for k in 0..states.len() {
        if k > 0 {
            ekf.predict(&us[k - 1]).unwrap();
        }
        ekf.correct(&ys[k]).unwrap();
        let (w, t) = (rates(&ekf.state()), rates(&states[k]));
        sq += (w[0] - t[0]).powi(2) + (w[1] - t[1]).powi(2);
    }
    let ekf_rmse = (sq / (2 * states.len()) as f64).sqrt();
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..40 {
        let fc = 2.0 * 1.15f64.powi(i);
        if fc >= 250.0 {
            break;
        }
        let mut f = FilteredDifference::<2>::new(500.0, fc).unwrap();
        let sq: f64 = ys
            .iter()
            .zip(&states)
            .map(|(y, s)| {
                let (w, t) = (f.update(y), rates(s));
                (w[0] - t[0]).powi(2) + (w[1] - t[1]).powi(2)
            })
            .sum();
        best = best.min_by_rmse((sq / (2 * states.len()) as f64).sqrt(), fc);
    }
    println!("EKF velocity RMSE {ekf_rmse:.5} rad/s, best filtered difference {:.5} rad/s at {} Hz, ratio {:.4}", best.0, best.1, ekf_rmse / best.0);
    assert!(ekf_rmse < 0.15 * best.0);
}

trait MinBy {
    fn min_by_rmse(self, rmse: f64, fc: f64) -> Self;
}
impl MinBy for (f64, f64) {
    fn min_by_rmse(self, rmse: f64, fc: f64) -> Self {
        if rmse < self.0 {
            (rmse, fc)
        } else {
            self
        }
    }
}

/// A standard normal deviate (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let (a, b): (f64, f64) = (rng.random(), rng.random());
    (-2.0 * (1.0 - a).ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// Wilson–Hilferty: the quantile of χ² with `k` degrees of freedom at the normal quantile `z`.
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The filter told the truth's process noise must be consistent: the error in its own tangent
/// coordinates, weighted by its covariance, is χ² with 4 degrees of freedom. Averaged over runs
/// and over the swing and the balance, it must lie in the 95 % band of the run average, and so
/// must the balanced phase alone (where quantization alone used to make it 16).
#[test]
fn the_filter_is_consistent_on_noisy_swing_ups() {
    let m = Conventional::new();
    let q = 1e-2;
    let mut rng = ChaCha8Rng::seed_from_u64(2207);
    let runs = 12;
    let (mut all, mut balanced, mut n_all, mut n_bal) = (0.0, 0.0, 0usize, 0usize);
    for _ in 0..runs {
        let tilt = 0.02 + 0.1 * rng.random::<f64>();
        let (states, ys, us) = noisy_swing_up(6.0, tilt, Some((q, &mut rng)));
        let sensors = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
        let q0 = sensors
            .configuration::<4>(Conventional::<f64>::MANIFOLDS, &ys[0])
            .unwrap();
        let start = State::for_model(&m, q0, Vector4::zeros()).unwrap();
        let var = Encoder::new(2048).unwrap().variance();
        let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([var, var, 1.0, 1.0]));
        let mut ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &start, p0)
            .unwrap()
            .with_process_noise(&[q, q])
            .unwrap();
        for k in 0..states.len() {
            if k > 0 {
                ekf.predict(&us[k - 1]).unwrap();
            }
            ekf.correct(&ys[k]).unwrap();
            // On S¹ the filter's basis is ±S q̂; the sign does not change the NEES.
            let (e, t) = (ekf.q(), states[k].q());
            let (w, tw) = (rates(&ekf.state()), rates(&states[k]));
            let err = SVector::<f64, 4>::from([
                (e[0] * t[1] - e[1] * t[0]).atan2(e[0] * t[0] + e[1] * t[1]),
                (e[2] * t[3] - e[3] * t[2]).atan2(e[2] * t[2] + e[3] * t[3]),
                tw[0] - w[0],
                tw[1] - w[1],
            ]);
            let nees = err.dot(&ekf.covariance().cholesky().unwrap().solve(&err));
            all += nees;
            n_all += 1;
            if t[3] > 0.99 {
                balanced += nees;
                n_bal += 1;
            }
        }
    }
    let k = 4.0 * runs as f64;
    let (lo, hi) = (
        chi2_quantile(k, -1.959964) / runs as f64,
        chi2_quantile(k, 1.959964) / runs as f64,
    );
    let (all, balanced) = (all / n_all as f64, balanced / n_bal as f64);
    println!(
        "NEES {all:.3} overall, {balanced:.3} balanced ({n_bal} samples), band [{lo:.3}, {hi:.3}]"
    );
    assert!(
        n_bal > n_all / 4,
        "too few balanced samples: {n_bal} of {n_all}"
    );
    assert!(lo < all && all < hi, "NEES {all} outside [{lo}, {hi}]");
    assert!(
        lo < balanced && balanced < hi,
        "balanced NEES {balanced} outside [{lo}, {hi}]"
    );
}

#[test]
fn wrapped_and_unwrapped_readings_give_the_same_estimate() {
    let (states, ys, us) = conventional_swing_up(3.0);
    let run = |wrap: bool| {
        let m = Conventional::new();
        let sensors = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, 2048, 0.0).unwrap();
        let start = State::for_model(&m, *states[0].q(), Vector4::zeros()).unwrap();
        let mut ekf =
            Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &start, SMatrix::identity() * 1e-4)
                .unwrap()
                .with_process_noise(&[1e-3, 1e-3])
                .unwrap();
        for k in 0..ys.len() {
            let y = if wrap {
                ys[k].map(wrap_angle)
            } else {
                ys[k] + SVector::from([6.0 * std::f64::consts::PI, -2.0 * std::f64::consts::PI])
            };
            ekf.step(&y, &us[k.saturating_sub(1)]).unwrap();
        }
        *ekf.qd()
    };
    assert!((run(true) - run(false)).norm() < 1e-9);
}

#[test]
fn bad_inputs_are_refused() {
    let m = Conventional::new();
    let man = Conventional::<f64>::MANIFOLDS;
    assert_eq!(Encoder::new(3), Err(EstimateError::Counts { counts: 3 }));
    assert!(matches!(
        Sensors::<2>::per_link(man, 4, 2, 0.0),
        Err(EstimateError::Counts { .. })
    ));
    assert!(matches!(
        Sensors::<3>::per_link(man, 4, 2048, 0.0),
        Err(EstimateError::Dimension { .. })
    ));
    let neg = Sensors::<1>::new(
        man,
        4,
        &[Sensor::Position {
            index: 0,
            std: -1.0,
        }],
    );
    assert!(matches!(neg, Err(EstimateError::Noise { .. })));
    let far = Sensors::<1>::new(man, 4, &[Sensor::Velocity { index: 4, std: 1.0 }]);
    assert!(matches!(far, Err(EstimateError::NoSuchComponent { .. })));
    let link = Sensors::<1>::new(man, 4, &[Sensor::encoder(2, 64).unwrap()]);
    assert!(matches!(link, Err(EstimateError::NoSuchLink { .. })));
    let s3 = Sensors::<1>::new(
        Modified3Dof::<f64>::MANIFOLDS,
        5,
        &[Sensor::encoder(1, 64).unwrap()],
    );
    assert!(matches!(s3, Err(EstimateError::WrongManifold { .. })));
    let sensors = Sensors::<2>::per_link(man, 4, 2048, 0.0).unwrap();
    let s = conv_state();
    let p = SMatrix::<f64, 4, 4>::identity();
    assert!(matches!(
        Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 0.0, &s, p),
        Err(EstimateError::Rate { .. })
    ));
    let p6 = SMatrix::<f64, 6, 6>::identity();
    assert!(matches!(
        Ekf::<_, 4, 1, 6, 2>::new(m, sensors, 500.0, &s, p6),
        Err(EstimateError::Dimension { .. })
    ));
    let ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &s, p).unwrap();
    assert!(matches!(
        ekf.clone().with_process_noise(&[1.0, -1.0]),
        Err(EstimateError::Noise { .. })
    ));
    assert!(matches!(
        ekf.clone().with_process_noise(&[1.0]),
        Err(EstimateError::Dimension { .. })
    ));
    assert!(matches!(
        ekf.clone().with_substeps(0),
        Err(EstimateError::Substeps)
    ));
    let mut e = ekf.clone();
    assert!(matches!(
        e.correct(&SVector::from([f64::NAN, 0.0])),
        Err(EstimateError::NonFinite { .. })
    ));
    assert!(matches!(
        e.predict(&SVector::from([f64::INFINITY])),
        Err(EstimateError::NonFinite { .. })
    ));
    assert!(matches!(
        FilteredDifference::<1>::new(500.0, 0.0),
        Err(EstimateError::Cutoff { .. })
    ));
    assert!(matches!(
        FilteredDifference::<1>::new(f64::NAN, 10.0),
        Err(EstimateError::Rate { .. })
    ));
}

#[test]
fn encoder_error_is_uniform_with_variance_delta_squared_over_12() {
    let e = Encoder::new(64).unwrap();
    let n = 100_000;
    // The middle of the count's interval, as the filter takes it, against the angle.
    let errs: Vec<f64> = (0..n)
        .map(|k| {
            let a = -20.0 + 40.0 * (k as f64 + 0.5) / n as f64;
            e.read(a) + e.resolution() / 2.0 - a
        })
        .collect();
    let mean = errs.iter().sum::<f64>() / n as f64;
    let var = errs.iter().map(|x| x * x).sum::<f64>() / n as f64;
    let max = errs.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(max <= e.resolution() / 2.0 + 1e-15 && mean.abs() < 1e-3 * e.resolution());
    assert!(
        (var / e.variance() - 1.0).abs() < 1e-3,
        "{var} vs {}",
        e.variance()
    );
}
