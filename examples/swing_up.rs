//! The swing-up of the conventional Furuta pendulum from 0.05 rad off hanging, with the default
//! torque limit: prints what happened and draws the pendulum's tilt, the arm angle, the torque and
//! the pendulum energy against time (the plot of `docs/control.md`).
//!
//! `cargo run --release --example swing_up -- docs/swing-up.png`

use std::cell::RefCell;

use furuta::analysis::Equilibrium;
use furuta::control::{
    default_torque_limit, Controller, EnergySwingUp, LocalLqr, Mode, Supervisor, ZeroOrderHold,
};
use furuta::integrate::{FixedStep, Lgvi};
use furuta::models::{Conventional, Modified2Dof};
use furuta::nalgebra::{DMatrix, SVector, Vector4};
use furuta::state::State;
use plotters::prelude::*;

/// One sample: time, tilt from upright [deg], arm angle [rad, unwrapped], torque, `E_p − E*`,
/// balancing.
type Row = (f64, f64, f64, f64, f64, bool);
/// A panel of the plot: its title, what it shows of a sample, its colour.
type Panel = (&'static str, fn(&Row) -> f64, RGBColor);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "swing-up.png".into());
    let m = Conventional::new();
    let u_max = default_torque_limit(&m)?;
    let (sup, s0) = design(&m, u_max)?;
    let swing = sup.swing_up.clone();
    let rows = RefCell::new(Vec::<Row>::new());
    let mut arm = 0.0f64;
    let mut last = 0.0f64;
    Lgvi::new(1e-3).integrate_steps(&m, &s0, 0.0, 20_000, sup.law(), |t, s| {
        let (q, qd) = (s.q(), s.qd());
        let angle = q[1].atan2(q[0]);
        let mut d = angle - last;
        d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        arm += d;
        last = angle;
        let u = sup.control(t, q, qd)[0];
        rows.borrow_mut().push((
            t,
            q[2].atan2(q[3]).abs().to_degrees(),
            arm,
            u,
            -swing.energy_gap(q, qd),
            sup.mode() == Mode::Balance,
        ));
    })?;
    let rows = rows.into_inner();
    let caught = rows.iter().position(|r| r.5).map(|k| rows[k].0);
    let largest = rows.iter().map(|r| r.3.abs()).fold(0.0, f64::max);
    let last3 = rows
        .iter()
        .filter(|r| r.0 >= 17.0)
        .map(|r| r.1)
        .fold(0.0, f64::max);
    println!(
        "torque limit {u_max} N·m, largest |u| {largest}, caught at t = {caught:?} s ({} switches), \
         largest tilt over the last 3 s {last3:.2e}°, arm turned {:.2} rad in all",
        sup.switches(),
        rows.last().map_or(0.0, |r| r.2)
    );

    // plotters draws text with a font registered at run time (as `furuta simulate --plot`).
    let font = std::env::var("FURUTA_FONT")
        .unwrap_or_else(|_| "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into());
    let bytes: &'static [u8] = Box::leak(std::fs::read(&font)?.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{font} is not a usable font"))?;
    let root = BitMapBackend::new(&path, (800, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((4, 1));
    let t1 = rows.last().map_or(1.0, |r| r.0);
    let series: [Panel; 4] = [
        (
            "pendulum tilt from upright [deg]",
            |r| r.1,
            RGBColor(31, 119, 180),
        ),
        ("arm angle [rad]", |r| r.2, RGBColor(44, 160, 44)),
        ("torque u [N m]", |r| r.3, RGBColor(214, 39, 40)),
        (
            "pendulum energy E_p - E* [J]",
            |r| r.4,
            RGBColor(148, 103, 189),
        ),
    ];
    for (area, (title, f, color)) in panels.iter().zip(series) {
        let lo = rows.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = rows.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .caption(title, ("sans-serif", 16))
            .x_label_area_size(25)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t1, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .x_desc("t [s]")
            .draw()?;
        chart.draw_series(LineSeries::new(rows.iter().map(|r| (r.0, f(r))), color))?;
        if let Some(tc) = caught {
            chart.draw_series(LineSeries::new(
                [(tc, lo - pad), (tc, hi + pad)],
                BLACK.mix(0.4),
            ))?;
        }
    }
    root.present()?;
    println!("wrote {path}");
    robustness()?;
    modified()?;
    Ok(())
}

/// The shipped pendulum's design on `m` at `limit` (LQR of identity weights with the arm free,
/// the default energy swing-up, the supervisor at 1 kHz), and the start 0.05 rad off hanging at
/// rest.
#[allow(clippy::type_complexity)]
fn design(
    m: &Conventional,
    limit: f64,
) -> Result<
    (
        Supervisor<EnergySwingUp<Conventional, 4, 1>, 4, 1>,
        State<4>,
    ),
    Box<dyn std::error::Error>,
> {
    let up = Equilibrium::inverted(m)?;
    let lqr = LocalLqr::design(m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1))?
        .with_free_link(m, 0)?;
    let limit = SVector::<f64, 1>::new(limit);
    let sup = Supervisor::new(EnergySwingUp::new(m, &up.q, limit)?, lqr, limit, 1e-3);
    let a: f64 = 0.05;
    let s0 = State::for_model(
        m,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )?;
    Ok((sup, s0))
}

/// [`design`] on `m` at `limit`, 30 s of LGVI: whether the tilt stays within 8° over the last
/// 3 s.
fn balanced(m: &Conventional, limit: f64) -> Result<bool, Box<dyn std::error::Error>> {
    let (sup, s0) = design(m, limit)?;
    let mut late = 0.0f64;
    Lgvi::new(1e-3).integrate_steps(m, &s0, 0.0, 30_000, sup.law(), |t, s| {
        if t >= 27.0 {
            late = late.max(s.q()[2].atan2(s.q()[3]).abs().to_degrees());
        }
    })?;
    Ok(late <= 8.0)
}

/// The defaults on 30 seeded random conventional pendulums (`m1 ∈ [0.1, 0.5]`,
/// `m2 ∈ [0.05, 0.3]`, `L1 ∈ [0.15, 0.5]`, `L2 ∈ [0.1, 0.5]`), at each one's default limit and
/// half of it.
fn robustness() -> Result<(), Box<dyn std::error::Error>> {
    // SplitMix64, seeded: the same pendulums every run.
    let mut state = 2026u64;
    let mut unit = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut full, mut half, mut failed) = (0, 0, Vec::new());
    for _ in 0..30 {
        let m = Conventional {
            m1: 0.1 + 0.4 * unit(),
            m2: 0.05 + 0.25 * unit(),
            L1: 0.15 + 0.35 * unit(),
            L2: 0.1 + 0.4 * unit(),
            ..Conventional::new()
        };
        let u_max = default_torque_limit(&m)?;
        if balanced(&m, u_max)? {
            full += 1;
        } else {
            failed.push(format!("m2 = {:.3}, L2 = {:.3}", m.m2, m.L2));
        }
        if balanced(&m, 0.5 * u_max)? {
            half += 1;
        }
    }
    println!(
        "30 random conventional pendulums: balanced over the last 3 s of 30 s in {full} at the \
         default limit, {half} at half of it; failed at the default limit: {failed:?}"
    );
    Ok(())
}

/// The modified pendulums have no LQR (not stabilizable at either equilibrium); the energy law
/// alone shows how little the input reaches their pendulum.
fn modified() -> Result<(), Box<dyn std::error::Error>> {
    let m = Modified2Dof::new();
    let u_max = default_torque_limit(&m)?;
    let up = Equilibrium::inverted(&m)?;
    let swing = EnergySwingUp::new(&m, &up.q, SVector::<f64, 1>::new(u_max))?;
    let law = ZeroOrderHold::new(swing.clone(), 1e-3);
    let a: f64 = 0.05;
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, a.sin(), -a.cos()),
        Vector4::zeros(),
    )?;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut tilt_min = f64::INFINITY;
    Lgvi::new(1e-3).integrate_steps(&m, &s0, 0.0, 30_000, law.law(), |_, s| {
        let gap = swing.energy_gap(s.q(), s.qd());
        lo = lo.min(gap);
        hi = hi.max(gap);
        tilt_min = tilt_min.min(s.q()[3].clamp(-1.0, 1.0).acos().to_degrees());
    })?;
    println!(
        "modified-2dof, energy swing-up alone, 30 s, |u| <= {u_max}: E* - E_p between {lo:.4} and \
         {hi:.4} J (E* - E_p = {:.4} J hanging at rest), closest to upright {tilt_min:.1}°",
        2.0 * m.m2 * m.g * m.L2
    );
    Ok(())
}
