//! The estimator's goals, measured: velocity RMSE of the EKF against the best first-order
//! filtered difference (cutoff swept) on swing-up-and-balance runs of the conventional and lab
//! models at 500 Hz with 2048-count encoders; the NEES over 50 Monte Carlo runs against the 95 %
//! χ² band; and the plot of true, estimated and filtered-difference velocity (docs/estimation.md).
//!
//! `cargo run --release --example estimation -- docs/estimation.png` (`NEES_ONLY=1` runs the
//! consistency part alone).
//!
//! The runs: the supervisor of `furuta::control` (energy swing-up, then the LQR) sampled at the
//! rig's rate with a zero-order hold, the truth integrated by RK4 at a tenth of the period, the
//! encoders reading `⌊θ/Δ⌋ Δ` of the unwrapped link angles. The lab model's swing-up needs more
//! voltage than its default limit (see the docs), so its run uses four times the default.

use furuta::analysis::Equilibrium;
use furuta::control::{default_input_limit, Controller, EnergySwingUp, LocalLqr, Supervisor};
use furuta::estimate::{link_angle, Ekf, Encoder, FilteredDifference, Sensors, Unwrap};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::{Conventional, Lab};
use furuta::nalgebra::{DMatrix, SMatrix, SVector, Vector4};
use furuta::state::State;
use furuta::Model;
use plotters::prelude::*;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

const RATE: f64 = 500.0;
const COUNTS: u32 = 2048;
/// The lab run's length and its voltage limit as a multiple of the default: the supervisor of
/// `furuta::control` does not catch the lab pendulum at three times the default limit within
/// 25 s (the lab swing-up is the subject of its own issue); at four times it balances within
/// 10 s.
const LAB_SECONDS: f64 = 10.0;
const LAB_LIMIT: f64 = 4.0;

/// A sampled run: true states at the sample instants, encoder readings, applied inputs.
struct Recording {
    states: Vec<State<4>>,
    ys: Vec<SVector<f64, 2>>,
    us: Vec<SVector<f64, 1>>,
}

/// The tangent rates `ω_i = (S q_i)ᵀ q̇_i` of both links.
fn rates(s: &State<4>) -> [f64; 2] {
    rates_of(s.q(), s.qd())
}

fn rates_of(q: &SVector<f64, 4>, v: &SVector<f64, 4>) -> [f64; 2] {
    [q[0] * v[1] - q[1] * v[0], q[2] * v[3] - q[3] * v[2]]
}

/// Swing-up from `tilt` rad off hanging for `seconds`, the supervisor limited to `u_max`; with
/// `noise`, white generalized-acceleration noise of that density on both links of the truth
/// (velocity kicks per integrator step) and random encoder zeros.
fn swing_up<M: Model<4, 1, Scalar = f64>>(
    m: &M,
    u_max: f64,
    tilt: f64,
    seconds: f64,
    mut noise: Option<(f64, &mut ChaCha8Rng)>,
) -> Recording {
    let limit = SVector::<f64, 1>::new(u_max);
    let up = Equilibrium::inverted(m).unwrap();
    let lqr = LocalLqr::design(m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1))
        .unwrap()
        .with_free_link(m, 0)
        .unwrap();
    let sup = Supervisor::new(
        EnergySwingUp::new(m, &up.q, limit).unwrap(),
        lqr,
        limit,
        1.0 / RATE,
    );
    let q0 = Vector4::new(1.0, 0.0, tilt.sin(), -tilt.cos());
    let mut s = State::for_model(m, q0, Vector4::zeros()).unwrap();
    let enc = Encoder::new(COUNTS).unwrap();
    let zero: Vec<f64> = match &mut noise {
        Some((_, rng)) => (0..2)
            .map(|_| rng.random::<f64>() * enc.resolution())
            .collect(),
        None => vec![0.0, 0.0],
    };
    let mut unwrap = [Unwrap::new(), Unwrap::new()];
    let mut rec = Recording {
        states: Vec::new(),
        ys: Vec::new(),
        us: Vec::new(),
    };
    let h = 1.0 / RATE / 10.0;
    for k in 0..(seconds * RATE) as usize {
        let t = k as f64 / RATE;
        let u = sup.control(t, s.q(), s.qd());
        let angle = |i: usize, s: &State<4>, un: &mut Unwrap| {
            un.next(link_angle(&s.q().as_slice()[2 * i..2 * i + 2]))
        };
        let y = SVector::from([
            enc.read(angle(0, &s, &mut unwrap[0]) + zero[0]) - zero[0],
            enc.read(angle(1, &s, &mut unwrap[1]) + zero[1]) - zero[1],
        ]);
        rec.states.push(s);
        rec.ys.push(y);
        rec.us.push(u);
        for _ in 0..10 {
            s = Rk4::new(h)
                .integrate_steps(m, &s, t, 1, move |_, _, _| u, |_, _| {})
                .unwrap()
                .state;
            if let Some((q, rng)) = &mut noise {
                let (mut qv, mut v) = (*s.q(), *s.qd());
                for i in 0..2 {
                    let kick = gaussian(rng) * (*q * h).sqrt();
                    v[2 * i] -= kick * qv[2 * i + 1];
                    v[2 * i + 1] += kick * qv[2 * i];
                }
                qv = *s.q();
                s = State::new_projected(M::MANIFOLDS, qv, v).unwrap();
            }
        }
    }
    rec
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let (a, b): (f64, f64) = (rng.random(), rng.random());
    (-2.0 * (1.0 - a).ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// The filter of `m` started at the first reading, at rest.
fn filter<M: Model<4, 1, Scalar = f64>>(
    m: &M,
    y0: &SVector<f64, 2>,
    q_noise: f64,
) -> Ekf<M, 4, 1, 4, 2> {
    let sensors = Sensors::<2>::per_link(M::MANIFOLDS, 4, COUNTS, 0.0).unwrap();
    let q0 = sensors.configuration::<4>(M::MANIFOLDS, y0).unwrap();
    let start = State::new_projected(M::MANIFOLDS, q0, Vector4::zeros()).unwrap();
    let var = Encoder::new(COUNTS).unwrap().variance();
    let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([var, var, 1.0, 1.0]));
    Ekf::new(m.clone(), sensors, RATE, &start, p0)
        .unwrap()
        .with_process_noise(&[q_noise, q_noise])
        .unwrap()
}

/// The EKF's rates at every sample, and their NEES against the truth.
fn run_filter<M: Model<4, 1, Scalar = f64>>(
    m: &M,
    rec: &Recording,
    q_noise: f64,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut ekf = filter(m, &rec.ys[0], q_noise);
    let mut out = Vec::with_capacity(rec.ys.len());
    let mut nees = Vec::with_capacity(rec.ys.len());
    for k in 0..rec.ys.len() {
        if k > 0 {
            ekf.predict(&rec.us[k - 1]).unwrap();
        }
        ekf.correct(&rec.ys[k]).unwrap();
        let w = rates_of(ekf.q(), ekf.qd());
        out.push(w);
        // The error in the filter's coordinates: on S¹ the basis is ±S q̂ (the sign of the axis
        // basis at q̂ = ±e_k does not change the NEES), the angle and rate differences.
        let (q, t) = (ekf.q(), rec.states[k].q());
        let tr = rates(&rec.states[k]);
        let e = SVector::<f64, 4>::from([
            (q[0] * t[1] - q[1] * t[0]).atan2(q[0] * t[0] + q[1] * t[1]),
            (q[2] * t[3] - q[3] * t[2]).atan2(q[2] * t[2] + q[3] * t[3]),
            tr[0] - w[0],
            tr[1] - w[1],
        ]);
        let p = ekf.covariance();
        nees.push(e.dot(&p.cholesky().unwrap().solve(&e)));
    }
    (out, nees)
}

fn rmse(est: &[[f64; 2]], rec: &Recording) -> f64 {
    let sq: f64 = est
        .iter()
        .zip(&rec.states)
        .map(|(w, s)| {
            let t = rates(s);
            (w[0] - t[0]).powi(2) + (w[1] - t[1]).powi(2)
        })
        .sum();
    (sq / (2 * est.len()) as f64).sqrt()
}

fn difference(rec: &Recording, fc: f64) -> Vec<[f64; 2]> {
    let mut f = FilteredDifference::<2>::new(RATE, fc).unwrap();
    rec.ys
        .iter()
        .map(|y| {
            let w = f.update(y);
            [w[0], w[1]]
        })
        .collect()
}

/// The best filtered difference over cutoffs 1–249 Hz: `(rmse, cutoff)`.
fn best_difference(rec: &Recording) -> (f64, f64) {
    (0..60)
        .map(|i| 1.0 * 1.1f64.powi(i))
        .filter(|fc| *fc < RATE / 2.0)
        .map(|fc| (rmse(&difference(rec, fc), rec), fc))
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

fn accuracy<M: Model<4, 1, Scalar = f64>>(name: &str, m: &M, rec: &Recording) -> (f64, f64) {
    let (best, fc) = best_difference(rec);
    let balanced = rec.states.last().unwrap().q()[3];
    println!(
        "{name}: {} samples, pendulum height at the end {balanced:.4} (1 = upright)",
        rec.ys.len()
    );
    println!("  best filtered difference: cutoff {fc:.1} Hz, velocity RMSE {best:.5} rad/s");
    for q in [1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0] {
        let (est, _) = run_filter(m, rec, q);
        let r = rmse(&est, rec);
        println!(
            "  EKF q_noise {q:e} rad²/s³: velocity RMSE {r:.5} rad/s, ratio {:.4}",
            r / best
        );
    }
    (best, fc)
}

/// Wilson–Hilferty: the `p` quantile of χ² with `k` degrees of freedom (`z` its normal quantile).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

fn consistency() {
    let m = Conventional::new();
    let u_max = furuta::control::default_torque_limit(&m).unwrap();
    let q = 1e-2;
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let runs = 50;
    let mut sum: Vec<f64> = Vec::new();
    for _ in 0..runs {
        let tilt = 0.02 + 0.1 * rng.random::<f64>();
        let rec = swing_up(&m, u_max, tilt, 8.0, Some((q, &mut rng)));
        let (_, nees) = run_filter(&m, &rec, q);
        if sum.is_empty() {
            sum = vec![0.0; nees.len()];
        }
        for (s, n) in sum.iter_mut().zip(nees) {
            *s += n;
        }
    }
    let avg: Vec<f64> = sum.iter().map(|s| s / runs as f64).collect();
    let k = 4.0 * runs as f64;
    let (lo, hi) = (
        chi2_quantile(k, -1.959964) / runs as f64,
        chi2_quantile(k, 1.959964) / runs as f64,
    );
    for (w, chunk) in avg.chunks(RATE as usize).enumerate() {
        println!(
            "  t in [{w}, {}) s: NEES {:.3}",
            w + 1,
            chunk.iter().sum::<f64>() / chunk.len() as f64
        );
    }
    let inside = avg.iter().filter(|a| **a >= lo && **a <= hi).count();
    let mean = avg.iter().sum::<f64>() / avg.len() as f64;
    println!(
        "NEES, {runs} runs of the conventional swing-up with acceleration noise {q} rad²/s³ in the truth and the filter, random encoder zeros: \
         average over runs and samples {mean:.3} (4 expected); 95 % band of the run average [{lo:.3}, {hi:.3}]; \
         samples inside it {:.1} %",
        100.0 * inside as f64 / avg.len() as f64
    );
}

fn plot(
    path: &str,
    rec: &Recording,
    ekf: &[[f64; 2]],
    diff: &[[f64; 2]],
    fc: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let font = std::env::var("FURUTA_FONT")
        .unwrap_or_else(|_| "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into());
    let bytes: &'static [u8] = Box::leak(std::fs::read(&font)?.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{font} is not a usable font"))?;
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let windows = [(0.0, 8.0, "whole run"), (2.0, 2.4, "detail")];
    for (area, (t0, t1, what)) in panels.iter().zip(windows) {
        let ks: Vec<usize> = (0..rec.ys.len())
            .filter(|k| {
                let t = *k as f64 / RATE;
                t >= t0 && t <= t1
            })
            .collect();
        let vals = ks
            .iter()
            .flat_map(|&k| [rates(&rec.states[k])[1], ekf[k][1], diff[k][1]]);
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .caption(
                format!(
                    "conventional swing-up, pendulum rate [rad/s], {what}: 500 Hz, 2048 counts"
                ),
                ("sans-serif", 18),
            )
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .x_desc("t [s]")
            .draw()?;
        let series = [
            ("true", RGBColor(0, 0, 0), 0usize),
            ("EKF", RGBColor(214, 39, 40), 1),
            ("filtered difference", RGBColor(31, 119, 180), 2),
        ];
        for (label, color, which) in series {
            let pts = ks.iter().map(|&k| {
                let v = match which {
                    0 => rates(&rec.states[k])[1],
                    1 => ekf[k][1],
                    _ => diff[k][1],
                };
                (k as f64 / RATE, v)
            });
            let label = if which == 2 {
                format!("{label}, best cutoff {fc:.0} Hz")
            } else {
                label.to_string()
            };
            chart
                .draw_series(LineSeries::new(pts, color))?
                .label(label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    println!("wrote {path}");
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if std::env::var_os("NEES_ONLY").is_some() {
        consistency();
        return Ok(());
    }
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "estimation.png".into());
    let conv = Conventional::new();
    let rec = swing_up(
        &conv,
        furuta::control::default_torque_limit(&conv)?,
        0.05,
        8.0,
        None,
    );
    let (_, fc) = accuracy("conventional", &conv, &rec);
    let lab = Lab::new();
    let v_max = LAB_LIMIT * default_input_limit(&lab)?[0];
    println!("lab: swing-up limited to {v_max:.3} V ({LAB_LIMIT} times the default)");
    let lab_rec = swing_up(&lab, v_max, 0.05, LAB_SECONDS, None);
    accuracy("lab", &lab, &lab_rec);
    consistency();
    let (ekf, _) = run_filter(&conv, &rec, furuta::estimate::DEFAULT_Q_NOISE);
    plot(&path, &rec, &ekf, &difference(&rec, fc), fc)
}
