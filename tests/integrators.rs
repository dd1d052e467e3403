//! The integrators on the three shipped models, checked against independent references: a
//! Dormand–Prince solution at tight tolerance (itself checked by tolerance scaling and energy
//! conservation), conservation laws (energy; angular momentum about the vertical, a symmetry of
//! every model), time reversal, unit norm, and finite differences.

use furuta::integrate::{
    zero_input, DormandPrince, FixedStep, IntegrateError, Integrator, Lgvi, Rk4, Run,
};
use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SVector, Vector2, Vector3, Vector4, Vector5};
use furuta::state::{
    checked_forward_dynamics, Config, LinkPoint, PointError, S1Point, S1Tangent, S2Point,
    S2Tangent, State, StateError,
};
use furuta::{Manifold, Model};

// ---------------------------------------------------------------------------------------------
// Fixtures.

/// A link on S¹ at angle `a` turning at rate `w`: `(q, q̇)`.
fn s1(a: f64, w: f64) -> (Vector2<f64>, Vector2<f64>) {
    let q = Vector2::new(a.cos(), a.sin());
    (q, Vector2::new(-q.y, q.x) * w)
}

/// Arm at 0 rad turning at 2 rad/s, pendulum 1.2 rad below horizontal turning at 3 rad/s.
fn state_2dof<M: Model<4, 1, Scalar = f64>>(m: &M) -> State<4> {
    let (q1, v1) = s1(0.0, 2.0);
    let (q2, v2) = s1(-1.2, 3.0);
    State::for_model(
        m,
        Vector4::new(q1.x, q1.y, q2.x, q2.y),
        Vector4::new(v1.x, v1.y, v2.x, v2.y),
    )
    .unwrap()
}

/// Arm at 0.2 rad turning at 1.5 rad/s, pendulum below the arm's plane moving sideways.
fn state_3dof(m: &Modified3Dof) -> State<5> {
    let (q1, v1) = s1(0.2, 1.5);
    let q2 = Vector3::new(0.5, 0.3, -0.8).normalize();
    let v2 = Vector3::new(1.0, -2.0, 0.7);
    let v2 = v2 - q2 * q2.dot(&v2);
    State::for_model(
        m,
        Vector5::new(q1.x, q1.y, q2.x, q2.y, q2.z),
        Vector5::new(v1.x, v1.y, v2.x, v2.y, v2.z),
    )
    .unwrap()
}

/// Arm turning at 1 rad/s, pendulum released from horizontal: large swings through the bottom.
fn swinging_conventional(m: &Conventional) -> State<4> {
    State::for_model(
        m,
        Vector4::new(1.0, 0.0, 1.0, 0.0),
        Vector4::new(0.0, 1.0, 0.0, 0.0),
    )
    .unwrap()
}

/// A smooth input that depends on time and on the state: a sinusoidal torque on the arm plus
/// viscous damping of the arm's rate `(S q1)ᵀ q̇1`.
fn control<const NQ: usize>(
    t: f64,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> SVector<f64, 1> {
    let arm_rate = q[0] * qd[1] - q[1] * qd[0];
    SVector::<f64, 1>::new(0.05 * (3.0 * t).sin() - 0.02 * arm_rate)
}

fn distance<const NQ: usize>(a: &State<NQ>, b: &State<NQ>) -> f64 {
    (a.q() - b.q()).amax().max((a.qd() - b.qd()).amax())
}

fn reference<M, C, const NQ: usize>(m: &M, s0: &State<NQ>, t_end: f64, c: C, tol: f64) -> Run<NQ>
where
    M: Model<NQ, 1, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, 1>,
{
    DormandPrince::new(tol, tol)
        .integrate_until(m, s0, 0.0, t_end, c, |_, _| {})
        .unwrap()
}

/// Generator of the rotations about the vertical axis on the configuration: the arm (link 0,
/// on S¹ in the horizontal plane) turns as `S q1`; a link on S² turns as `e3 × q`; the second
/// link of the 2-DOF models is measured relative to the arm and does not move.
fn vertical_generator<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut xi = SVector::<f64, NQ>::zeros();
    xi[0] = -q[1];
    xi[1] = q[0];
    if manifolds[1] == Manifold::S2 {
        let q2 = Vector3::new(q[2], q[3], q[4]);
        let g = Vector3::z().cross(&q2);
        xi.fixed_rows_mut::<3>(2).copy_from(&g);
    }
    xi
}

/// Angular momentum about the vertical: `ξ_Q(q)ᵀ M(q) q̇`.
fn vertical_momentum<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s: &State<NQ>) -> f64 {
    vertical_generator(M::MANIFOLDS, s.q()).dot(&(m.mass_matrix(s.q()) * s.qd()))
}

// ---------------------------------------------------------------------------------------------
// The reference.

fn check_reference<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s0: &State<NQ>) {
    let tight = reference(m, s0, 2.0, zero_input, 1e-14);
    let loose = reference(m, s0, 2.0, zero_input, 1e-12);
    let looser = reference(m, s0, 2.0, zero_input, 1e-10);
    let d12 = distance(&tight.state, &loose.state);
    let d10 = distance(&tight.state, &looser.state);
    let e = tight.diagnostics.energy;
    let j0 = vertical_momentum(m, s0);
    let dj = (vertical_momentum(m, &tight.state) - j0).abs();
    println!(
        "{}: DOPRI steps {} (tol 1e-14), |1e-12 − 1e-14| = {d12:.2e}, |1e-10 − 1e-14| = {d10:.2e}, \
         energy error {:.2e} (rel {:.2e}), momentum error {dj:.2e}",
        M::NAME,
        tight.diagnostics.steps,
        e.max_abs,
        e.max_rel
    );
    // The global error follows the tolerance: two decades of tolerance, about two of error.
    assert!(d12 < 1e-9 && d10 < 1e-7, "{d12:e} {d10:e}");
    assert!(d10 > 10.0 * d12, "{d10:e} vs {d12:e}");
    // Conservation laws of the exact flow hold to the tolerance.
    assert!(e.max_rel < 1e-11, "{e:?}");
    assert!(dj < 1e-11 * j0.abs().max(1.0), "{dj:e}");
}

#[test]
fn reference_follows_its_tolerance_and_conserves_energy_and_momentum() {
    check_reference(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_reference(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_reference(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}

#[test]
fn dopri_recovers_from_rejected_steps() {
    let m = Conventional::default();
    let s0 = state_2dof(&m);
    let r = reference(&m, &s0, 1.0, control, 1e-14);
    let mut dp = DormandPrince::new(1e-9, 1e-9);
    dp.h_initial = Some(0.5);
    let run = dp
        .integrate_until(&m, &s0, 0.0, 1.0, control, |_, _| {})
        .unwrap();
    println!(
        "DOPRI 1e-9 from h0 = 0.5: {} steps, {} rejected, error {:.2e}",
        run.diagnostics.steps,
        run.diagnostics.rejected_steps,
        distance(&run.state, &r.state)
    );
    assert!(run.diagnostics.rejected_steps > 0);
    assert_eq!(run.t, 1.0);
    assert!(distance(&run.state, &r.state) < 1e-7);
}

// ---------------------------------------------------------------------------------------------
// Convergence orders.

/// Orders `log2(e(h)/e(h/2))` of a fixed-step method against the DOPRI reference at t = 1.
fn orders<M, I, const NQ: usize>(
    m: &M,
    s0: &State<NQ>,
    make: impl Fn(f64) -> I,
    n0: usize,
    forced: bool,
) -> Vec<(f64, f64)>
where
    M: Model<NQ, 1, Scalar = f64>,
    I: FixedStep,
{
    let c = move |t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>| {
        if forced {
            control(t, q, qd)
        } else {
            SVector::zeros()
        }
    };
    let r = reference(m, s0, 1.0, c, 1e-14);
    let r13 = reference(m, s0, 1.0, c, 1e-13);
    let ref_err = distance(&r.state, &r13.state);
    let errs: Vec<(f64, f64)> = (0..4)
        .map(|k| {
            let n = n0 << k;
            let h = 1.0 / n as f64;
            let run = make(h)
                .integrate_steps(m, s0, 0.0, n, c, |_, _| {})
                .unwrap();
            (h, distance(&run.state, &r.state))
        })
        .collect();
    // The reference is far more accurate than the finest run.
    assert!(
        errs[3].1 > 30.0 * ref_err,
        "{errs:?} vs reference {ref_err:e}"
    );
    errs
}

fn print_orders(name: &str, method: &str, forced: bool, errs: &[(f64, f64)]) -> Vec<f64> {
    let ord: Vec<f64> = errs.windows(2).map(|w| (w[0].1 / w[1].1).log2()).collect();
    println!(
        "{name} {method} (u {}): errors {} orders {}",
        if forced { "on" } else { "= 0" },
        errs.iter()
            .map(|(h, e)| format!("h=1/{:.0}: {e:.3e}", 1.0 / h))
            .collect::<Vec<_>>()
            .join(", "),
        ord.iter()
            .map(|o| format!("{o:.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    ord
}

#[test]
fn rk4_converges_at_order_4() {
    for forced in [false, true] {
        let m = Conventional::default();
        let e = orders(&m, &state_2dof(&m), Rk4::new, 50, forced);
        for o in print_orders(Conventional::<f64>::NAME, "RK4", forced, &e) {
            assert!((3.85..4.25).contains(&o), "{o}");
        }
        let m = Modified2Dof::default();
        let e = orders(&m, &state_2dof(&m), Rk4::new, 50, forced);
        for o in print_orders(Modified2Dof::<f64>::NAME, "RK4", forced, &e) {
            assert!((3.85..4.25).contains(&o), "{o}");
        }
        let m = Modified3Dof::default();
        let e = orders(&m, &state_3dof(&m), Rk4::new, 50, forced);
        for o in print_orders(Modified3Dof::<f64>::NAME, "RK4", forced, &e) {
            assert!((3.85..4.25).contains(&o), "{o}");
        }
    }
}

#[test]
fn lgvi_converges_at_order_2() {
    for forced in [false, true] {
        let m = Conventional::default();
        let e = orders(&m, &state_2dof(&m), Lgvi::new, 100, forced);
        for o in print_orders(Conventional::<f64>::NAME, "LGVI", forced, &e) {
            assert!((1.95..2.06).contains(&o), "{o}");
        }
        let m = Modified2Dof::default();
        let e = orders(&m, &state_2dof(&m), Lgvi::new, 100, forced);
        for o in print_orders(Modified2Dof::<f64>::NAME, "LGVI", forced, &e) {
            assert!((1.95..2.06).contains(&o), "{o}");
        }
        let m = Modified3Dof::default();
        let e = orders(&m, &state_3dof(&m), Lgvi::new, 100, forced);
        for o in print_orders(Modified3Dof::<f64>::NAME, "LGVI", forced, &e) {
            assert!((1.95..2.06).contains(&o), "{o}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Long runs: energy.

/// Max `|E − E0|` over the first and the second half of `n` steps of `h`, and the run.
fn energy_halves<I: FixedStep>(integrator: I, n: usize) -> ([f64; 2], Run<4>) {
    let m = Conventional::default();
    let s0 = swinging_conventional(&m);
    let e0 = m.energy(s0.q(), s0.qd());
    let mut halves = [0.0f64; 2];
    let mut k = 0usize;
    let run = integrator
        .integrate_steps(&m, &s0, 0.0, n, zero_input, |_, s| {
            let e = (m.energy(s.q(), s.qd()) - e0).abs();
            halves[usize::from(k > n / 2)] = halves[usize::from(k > n / 2)].max(e);
            k += 1;
        })
        .unwrap();
    assert_eq!(k, n + 1);
    (halves, run)
}

fn check_long_run(n: usize) {
    let h = 0.01;
    let (lg, lrun) = energy_halves(Lgvi::new(h), n);
    let (rk, rrun) = energy_halves(Rk4::new(h), n);
    let d = lrun.diagnostics;
    let nw = d.newton.unwrap();
    println!(
        "conventional, u = 0, {n} steps of {h} s: LGVI max |E − E0| {:.4e} / {:.4e} (halves; ratio {:.4}, \
         relative to max T {:.2e}), |q|−1 {:.1e}, qᵀq̇ {:.1e}, Newton mean {:.3} max {} residual {:.1e}; \
         RK4 {:.4e} / {:.4e} (ratio {:.3})",
        lg[0],
        lg[1],
        lg[1] / lg[0],
        d.energy.max_rel,
        d.constraints.norm,
        d.constraints.tangency,
        nw.mean(d.steps),
        nw.max,
        nw.max_relative_residual,
        rk[0],
        rk[1],
        rk[1] / rk[0]
    );
    // The variational integrator's energy error is bounded: no drift from one half to the next.
    assert!((0.9..1.1).contains(&(lg[1] / lg[0])), "{lg:?}");
    // RK4's grows (linearly: the second half's maximum is about twice the first's).
    assert!(rk[1] / rk[0] > 1.6, "{rk:?}");
    assert_eq!(d.steps, n);
    assert!(d.constraints.norm <= 1e-13 && rrun.diagnostics.constraints.norm <= 1e-13);
}

#[test]
fn lgvi_energy_error_stays_bounded_over_1e5_steps_while_rk4_drifts() {
    check_long_run(100_000);
}

/// About 2.5 s at the test profile's opt-level 1.
#[test]
fn lgvi_energy_error_stays_bounded_over_1e6_steps_while_rk4_drifts() {
    check_long_run(1_000_000);
    // And the LGVI's bound does not grow with the length of the run.
    let (short, _) = energy_halves(Lgvi::new(0.01), 100_000);
    let (long, _) = energy_halves(Lgvi::new(0.01), 1_000_000);
    let (rk_short, _) = energy_halves(Rk4::new(0.01), 100_000);
    let (rk_long, _) = energy_halves(Rk4::new(0.01), 1_000_000);
    println!(
        "max |E − E0|: LGVI {:.4e} (1e5) {:.4e} (1e6); RK4 {:.4e} (1e5) {:.4e} (1e6)",
        short[0].max(short[1]),
        long[0].max(long[1]),
        rk_short[0].max(rk_short[1]),
        rk_long[0].max(rk_long[1])
    );
    assert!(long[1] <= 1.05 * short[0].max(short[1]));
    assert!(rk_long[1] > 5.0 * rk_short[1]);
}

// ---------------------------------------------------------------------------------------------
// Geometry: unit norm, momentum, reversibility.

fn check_unit_norm<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s0: &State<NQ>) {
    let mut obs = [(0.0f64, 0.0f64); 3];
    let r = [
        Rk4::new(1e-3)
            .integrate_steps(m, s0, 0.0, 20_000, control, |_, s| {
                obs[0].0 = obs[0].0.max(s.norm_error());
                obs[0].1 = obs[0].1.max(s.tangency_error());
            })
            .unwrap()
            .diagnostics,
        Lgvi::new(1e-3)
            .integrate_steps(m, s0, 0.0, 20_000, control, |_, s| {
                obs[1].0 = obs[1].0.max(s.norm_error());
                obs[1].1 = obs[1].1.max(s.tangency_error());
            })
            .unwrap()
            .diagnostics,
        DormandPrince::new(1e-9, 1e-9)
            .integrate_until(m, s0, 0.0, 20.0, control, |_, s| {
                obs[2].0 = obs[2].0.max(s.norm_error());
                obs[2].1 = obs[2].1.max(s.tangency_error());
            })
            .unwrap()
            .diagnostics,
    ];
    for (name, (w, d)) in ["RK4", "LGVI", "DOPRI"].iter().zip(obs.iter().zip(&r)) {
        println!(
            "{} {name}: ||q|−1| {:.1e}, |qᵀq̇| {:.1e} (before projection {:.1e}, {:.1e}), {} steps",
            M::NAME,
            w.0,
            w.1,
            d.unprojected.norm,
            d.unprojected.tangency,
            d.steps
        );
        assert!(w.0 <= 1e-13 && w.1 <= 1e-13, "{name}: {w:?}");
        assert_eq!((w.0, w.1), (d.constraints.norm, d.constraints.tangency));
    }
    // The LGVI's rotations keep unit length by construction: renormalisation only removes
    // round-off of one step.
    assert!(r[1].unprojected.norm <= 1e-15);
}

#[test]
fn every_integrator_keeps_unit_norm_within_1e_13() {
    check_unit_norm(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_unit_norm(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_unit_norm(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}

fn check_momentum<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s0: &State<NQ>) {
    let j0 = vertical_momentum(m, s0);
    let drift = |run: Run<NQ>| (vertical_momentum(m, &run.state) - j0).abs() / j0.abs();
    let lg = drift(
        Lgvi::new(0.01)
            .integrate_steps(m, s0, 0.0, 10_000, zero_input, |_, _| {})
            .unwrap(),
    );
    let rk = drift(
        Rk4::new(0.01)
            .integrate_steps(m, s0, 0.0, 10_000, zero_input, |_, _| {})
            .unwrap(),
    );
    println!(
        "{}: relative drift of the vertical angular momentum over 10⁴ steps of 0.01: LGVI {lg:.1e}, RK4 {rk:.1e}",
        M::NAME
    );
    // Round-off: 10⁴ steps, each solved to a few ε (at most 10 ε per step).
    assert!(lg < 1e4 * 10.0 * f64::EPSILON, "{lg:e}");
    assert!(rk > 1e3 * lg, "{rk:e} vs {lg:e}");
}

#[test]
fn lgvi_conserves_the_vertical_angular_momentum_to_round_off() {
    check_momentum(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_momentum(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_momentum(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}

fn check_reversible<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s0: &State<NQ>) {
    let lgvi = Lgvi::new(1e-3);
    let n = 1000;
    let fwd = lgvi
        .integrate_steps(m, s0, 0.0, n, zero_input, |_, _| {})
        .unwrap();
    let back = lgvi
        .integrate_steps(m, &fwd.state.reversed(), 0.0, n, zero_input, |_, _| {})
        .unwrap();
    let err = distance(&back.state.reversed(), s0);
    let moved = distance(&fwd.state, s0);
    println!(
        "{}: LGVI {n} steps forward and back: error {err:.1e} (moved {moved:.2})",
        M::NAME
    );
    assert!(moved > 0.1);
    assert!(err < 2e-12, "{err:e}");
}

#[test]
fn lgvi_is_time_reversible() {
    check_reversible(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_reversible(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_reversible(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
    // Through the bottom pole of S², where the tangent frame changes its reference axis.
    let m = Modified3Dof::default();
    let through_pole = State::for_model(
        &m,
        Vector5::new(1.0, 0.0, 0.0, 0.0, -1.0),
        Vector5::new(0.0, 0.5, 1.0, 2.0, 0.0),
    )
    .unwrap();
    check_reversible(&m, &through_pole);
}

// ---------------------------------------------------------------------------------------------
// Agreement with the reference at practical step sizes.

/// With the input on, over 2 s: RK4 with h = 1e-3 within 1e-9 of the reference, the LGVI with
/// h = 1e-3 within 2e-4, DOPRI at 1e-10 within 1e-8.
fn check_agreement<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s0: &State<NQ>) {
    let r = reference(m, s0, 2.0, control, 1e-14);
    let rk = Rk4::new(1e-3)
        .integrate_until(m, s0, 0.0, 2.0, control, |_, _| {})
        .unwrap();
    let lg = Lgvi::new(1e-3)
        .integrate_until(m, s0, 0.0, 2.0, control, |_, _| {})
        .unwrap();
    let dp = DormandPrince::new(1e-10, 1e-10)
        .integrate_until(m, s0, 0.0, 2.0, control, |_, _| {})
        .unwrap();
    let (erk, elg, edp) = (
        distance(&rk.state, &r.state),
        distance(&lg.state, &r.state),
        distance(&dp.state, &r.state),
    );
    println!(
        "{}: at t = 2 with input, RK4 h=1e-3 {erk:.2e}, LGVI h=1e-3 {elg:.2e}, DOPRI 1e-10 {edp:.2e} ({} steps, {} rejected)",
        M::NAME,
        dp.diagnostics.steps,
        dp.diagnostics.rejected_steps
    );
    assert!(erk < 1e-9, "{erk:e}");
    assert!(elg < 2e-4, "{elg:e}");
    assert!(edp < 1e-8, "{edp:e}");
    assert_eq!((rk.t, lg.t, dp.t), (2.0, 2.0, 2.0));
}

#[test]
fn fixed_step_results_agree_with_the_adaptive_reference() {
    check_agreement(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_agreement(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_agreement(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}

fn check_until<I: FixedStep>(integrator: I) {
    let m = Modified3Dof::default();
    let s0 = state_3dof(&m);
    let a = integrator
        .integrate_steps(&m, &s0, 0.5, 100, control, |_, _| {})
        .unwrap();
    let b = integrator
        .integrate_until(&m, &s0, 0.5, 1.5, control, |_, _| {})
        .unwrap();
    assert!(distance(&a.state, &b.state) < 1e-13);
    let mut times = Vec::new();
    let c = integrator
        .integrate_until(&m, &s0, 0.0, 0.995, control, |t, _| times.push(t))
        .unwrap();
    // ⌈0.995 / 0.01⌉ = 100 steps of 0.00995, the last ending at t_end exactly.
    assert_eq!(c.diagnostics.steps, 100);
    assert_eq!(times.len(), 101);
    assert!((times[1] - 0.00995).abs() < 1e-15);
    assert_eq!((c.t, times[100]), (0.995, 0.995));
}

#[test]
fn until_time_takes_equal_steps_that_end_at_t_end() {
    check_until(Lgvi::new(0.01));
    check_until(Rk4::new(0.01));
}

// ---------------------------------------------------------------------------------------------
// Assumptions of the LGVI, checked by finite differences.

/// `kinetic_gradient` is the gradient of `½ vᵀ M(q) v` along the manifold (what the discrete
/// Lagrangian differentiates), checked by central differences along geodesics.
fn check_kinetic_gradient<M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(m: &M, s: &State<NQ>) {
    let v = *s.qd();
    let t = |q: &SVector<f64, NQ>| 0.5 * v.dot(&(m.mass_matrix(q) * v));
    let k = m.kinetic_gradient(s.q(), &v);
    // A tangent direction per link, and the geodesic through q along it.
    let mut dir = SVector::<f64, NQ>::zeros();
    for (i, x) in dir.iter_mut().enumerate() {
        *x = ((i * 7 + 3) % 5) as f64 - 2.0;
    }
    let s_dir = State::new_projected(M::MANIFOLDS, *s.q(), dir).unwrap();
    let d = *s_dir.qd();
    let geodesic = |eps: f64| {
        let mut q = *s.q();
        let mut o = 0;
        for man in M::MANIFOLDS {
            let n = man.ambient();
            let di = d.rows(o, n).clone_owned();
            let phi = di.norm();
            let qi = q.rows(o, n).clone_owned();
            let moved = qi * (eps * phi).cos() + di * ((eps * phi).sin() / phi);
            q.rows_mut(o, n).copy_from(&moved);
            o += n;
        }
        q
    };
    let eps = 1e-5;
    let fd = (t(&geodesic(eps)) - t(&geodesic(-eps))) / (2.0 * eps);
    let exact = k.dot(&d);
    println!(
        "{}: dT/ds along a geodesic {exact:.12} vs central differences {fd:.12}",
        M::NAME
    );
    assert!(
        (fd - exact).abs() < 1e-8 * exact.abs().max(1.0),
        "{fd} vs {exact}"
    );
}

#[test]
fn kinetic_gradient_is_the_derivative_of_the_mass_matrix_form_on_the_manifold() {
    check_kinetic_gradient(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    check_kinetic_gradient(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    check_kinetic_gradient(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}

// ---------------------------------------------------------------------------------------------
// Bad input: clear errors, never a panic.

#[test]
fn point_and_tangent_constructors_reject_bad_input() {
    assert!(S1Point::new(Vector2::new(0.6, 0.8)).is_ok());
    assert!(S1Point::new(Vector2::new(1.0 + 2e-9, 0.0)).is_err());
    assert!(S1Point::new(Vector2::new(1.0 + 5e-10, 0.0)).is_ok());
    assert_eq!(
        S1Point::new(Vector2::new(3.0, 4.0)),
        Err(PointError::NotUnit { norm: 5.0 })
    );
    assert_eq!(
        S1Point::new(Vector2::new(f64::NAN, 1.0)),
        Err(PointError::NonFinite)
    );
    assert_eq!(
        S2Point::new_normalize(Vector3::new(0.0, f64::INFINITY, 0.0)),
        Err(PointError::NonFinite)
    );
    assert_eq!(
        S2Point::new_normalize(Vector3::zeros()),
        Err(PointError::Zero)
    );
    let p = S2Point::new_normalize(Vector3::new(1.0, 2.0, 2.0)).unwrap();
    assert!((p.as_vector() - Vector3::new(1.0, 2.0, 2.0) / 3.0).norm() < 1e-16);
    assert!(matches!(
        S2Tangent::new(p, Vector3::new(1.0, 0.0, 0.0)),
        Err(PointError::NotTangent { .. })
    ));
    let t = S2Tangent::new_projected(p, Vector3::new(1.0, 0.0, 0.0)).unwrap();
    assert!(t.vector().dot(p.as_vector()).abs() < 1e-16);
    // ω = q × v and v = ω × q.
    assert!((t.angular_velocity().cross(p.as_vector()) - t.vector()).norm() < 1e-15);
    assert_eq!(S1Point::from_angle(f64::NAN), Err(PointError::NonFinite));
    let q = S1Point::from_angle(0.0).unwrap();
    assert_eq!(
        S1Tangent::new(q, Vector2::new(0.0, f64::NAN)),
        Err(PointError::NonFinite)
    );
    let msg = S1Point::new(Vector2::new(3.0, 4.0))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("norm is 5"), "{msg}");
}

static S2_S1: [Manifold; 2] = [Manifold::S2, Manifold::S1];

#[test]
fn config_and_state_constructors_reject_bad_input() {
    let m3 = Modified3Dof::<f64>::default();
    let lay = Modified3Dof::<f64>::MANIFOLDS;
    let q = Vector5::new(1.0, 0.0, 0.0, 0.0, -1.0);
    assert!(Config::new(lay, q).is_ok());
    assert_eq!(
        Config::<4>::new(lay, Vector4::new(1.0, 0.0, 0.0, 1.0)),
        Err(StateError::Dimension {
            expected: 5,
            found: 4
        })
    );
    assert!(matches!(
        Config::new(lay, Vector5::new(1.0, 0.0, 0.0, 0.0, -1.1)),
        Err(StateError::Link {
            link: 1,
            error: PointError::NotUnit { .. }
        })
    ));
    assert!(matches!(
        Config::new(lay, Vector5::new(1.0, f64::NAN, 0.0, 0.0, -1.0)),
        Err(StateError::Link {
            link: 0,
            error: PointError::NonFinite
        })
    ));
    assert!(matches!(
        Config::new_normalize(lay, Vector5::new(2.0, 0.0, 0.0, 0.0, 0.0)),
        Err(StateError::Link {
            link: 1,
            error: PointError::Zero
        })
    ));
    let c = Config::new_normalize(lay, Vector5::new(2.0, 0.0, 0.0, 3.0, 4.0)).unwrap();
    assert_eq!(c.as_vector(), &Vector5::new(1.0, 0.0, 0.0, 0.6, 0.8));
    assert_eq!(
        Config::<5>::from_links(lay, &[LinkPoint::S1(S1Point::from_angle(0.0).unwrap())]),
        Err(StateError::LinkCount {
            expected: 2,
            found: 1
        })
    );
    let s1p = LinkPoint::S1(S1Point::from_angle(0.0).unwrap());
    assert_eq!(
        Config::<5>::from_links(lay, &[s1p, s1p]),
        Err(StateError::ManifoldMismatch {
            link: 1,
            expected: Manifold::S2,
            found: Manifold::S1
        })
    );
    // Velocities: tangency per link, finiteness.
    let qd = Vector5::new(0.0, 1.0, 0.5, 0.0, 0.0);
    assert!(State::for_model(&m3, q, qd).is_ok());
    assert!(matches!(
        State::for_model(&m3, q, Vector5::new(0.0, 1.0, 0.5, 0.0, 0.1)),
        Err(StateError::Link {
            link: 1,
            error: PointError::NotTangent { .. }
        })
    ));
    assert_eq!(
        State::for_model(&m3, q, Vector5::new(0.0, 1.0, f64::NAN, 0.0, 0.0)),
        Err(StateError::NonFiniteVelocity { index: 2 })
    );
    // Projection removes exactly the normal parts.
    let s = State::new_projected(lay, q * 2.0, Vector5::new(0.3, 1.0, 0.5, 0.0, 0.7)).unwrap();
    assert_eq!(s.qd(), &qd);
    assert_eq!(s.q(), &q);
    let msg = State::for_model(&m3, q, Vector5::new(0.0, 1.0, 0.5, 0.0, 0.1))
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("link 1: the velocity is not tangent"),
        "{msg}"
    );
}

#[test]
fn checked_forward_dynamics_rejects_bad_input_and_matches_the_fast_path() {
    let mut m = Modified3Dof::default();
    let s = state_3dof(&m);
    let u = SVector::<f64, 1>::new(0.1);
    assert_eq!(
        checked_forward_dynamics(&m, &s, &u).unwrap(),
        m.forward_dynamics(s.q(), s.qd(), &u)
    );
    assert_eq!(
        checked_forward_dynamics(&m, &s, &SVector::<f64, 1>::new(f64::NAN)),
        Err(StateError::NonFiniteInput { index: 0 })
    );
    // Same ambient size, different manifolds.
    let wrong = State::new(
        &S2_S1,
        Vector5::new(0.0, 0.0, 1.0, 1.0, 0.0),
        Vector5::zeros(),
    )
    .unwrap();
    assert_eq!(
        checked_forward_dynamics(&m, &wrong, &u),
        Err(StateError::Manifolds {
            model: "Modified3Dof"
        })
    );
    m.m2 = -0.1;
    assert!(matches!(
        checked_forward_dynamics(&m, &s, &u),
        Err(StateError::InvalidParameter { name: "m2", .. })
    ));
    m.m2 = 0.1;
    m.g = f64::NAN;
    assert!(matches!(
        checked_forward_dynamics(&m, &s, &u),
        Err(StateError::InvalidParameter { name: "g", .. })
    ));
    m.g = -9.81; // any finite real is a valid gravity
    assert!(checked_forward_dynamics(&m, &s, &u).is_ok());
    m.L1 = 0.0;
    let e = checked_forward_dynamics(&m, &s, &u).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter L1 = 0 is not a positive, finite length"
    );
}

#[test]
fn integrators_reject_bad_arguments() {
    let mut m = Conventional::default();
    let s0 = state_2dof(&m);
    let none = |_: f64, _: &State<4>| {};
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Rk4::new(h).integrate_steps(&m, &s0, 0.0, 10, zero_input, none),
            Err(IntegrateError::StepSize { .. })
        ));
        assert!(matches!(
            Lgvi::new(h).integrate_until(&m, &s0, 0.0, 1.0, zero_input, none),
            Err(IntegrateError::StepSize { .. })
        ));
    }
    assert!(matches!(
        Lgvi::new(0.01).integrate_until(&m, &s0, 1.0, 0.5, zero_input, none),
        Err(IntegrateError::TimeSpan { .. })
    ));
    assert!(matches!(
        DormandPrince::new(1e-8, 1e-8).integrate_until(&m, &s0, 0.0, f64::NAN, zero_input, none),
        Err(IntegrateError::TimeSpan { .. })
    ));
    for (rtol, atol) in [(-1e-8, 1e-8), (0.0, 0.0), (f64::NAN, 1e-8)] {
        assert!(matches!(
            DormandPrince::new(rtol, atol).integrate_until(&m, &s0, 0.0, 1.0, zero_input, none),
            Err(IntegrateError::Tolerance { .. })
        ));
    }
    // A control that returns NaN is reported with the time it happened.
    let bad = |t: f64, _: &SVector<f64, 4>, _: &SVector<f64, 4>| {
        SVector::<f64, 1>::new(if t > 0.5 { f64::NAN } else { 0.0 })
    };
    for e in [
        Rk4::new(0.01)
            .integrate_until(&m, &s0, 0.0, 1.0, bad, none)
            .unwrap_err(),
        Lgvi::new(0.01)
            .integrate_until(&m, &s0, 0.0, 1.0, bad, none)
            .unwrap_err(),
        DormandPrince::new(1e-8, 1e-8)
            .integrate_until(&m, &s0, 0.0, 1.0, bad, none)
            .unwrap_err(),
    ] {
        match e {
            IntegrateError::NonFiniteInput { t, index: 0 } => assert!(t > 0.5 && t < 0.52, "{t}"),
            other => panic!("{other:?}"),
        }
    }
    // Invalid parameters and a state of another layout.
    m.m1 = f64::NAN;
    assert!(matches!(
        Lgvi::new(0.01).integrate_steps(&m, &s0, 0.0, 10, zero_input, none),
        Err(IntegrateError::State(StateError::InvalidParameter {
            name: "m1",
            ..
        }))
    ));
    let m3 = Modified3Dof::<f64>::default();
    let wrong = State::new(
        &S2_S1,
        Vector5::new(0.0, 0.0, 1.0, 1.0, 0.0),
        Vector5::zeros(),
    )
    .unwrap();
    assert!(matches!(
        Rk4::new(0.01).integrate_steps(&m3, &wrong, 0.0, 10, zero_input, |_, _| {}),
        Err(IntegrateError::State(StateError::Manifolds { .. }))
    ));
    // A step too large for the implicit solve fails with an error, not a panic.
    let m = Conventional::default();
    let r = Lgvi::new(5.0)
        .with_max_iterations(5)
        .integrate_steps(&m, &s0, 0.0, 3, zero_input, none);
    println!("LGVI with h = 5 s: {r:?}");
    assert!(matches!(
        r,
        Err(IntegrateError::NewtonFailed { t, iterations: 5, .. }) if t == 0.0
    ));
}

/// Regression: the reference integrator continues from the projected state, so it does not
/// drift off the manifold over long runs (where the generated equations no longer hold).
#[test]
fn dormand_prince_stays_on_the_manifold_over_long_runs() {
    let m = Conventional::default();
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, 0.6, 0.8),
        Vector4::new(0.0, 1.0, 0.0, 0.0),
    )
    .unwrap();
    let run = DormandPrince::new(1e-9, 1e-9)
        .integrate_until(&m, &s0, 0.0, 100.0, zero_input, |_, _| {})
        .unwrap();
    let d = run.diagnostics;
    assert!(
        d.unprojected.norm < 1e-8,
        "drift per step {:e}",
        d.unprojected.norm
    );
    assert!(
        d.energy.max_rel < 1e-6,
        "energy error {:e} over 100 s",
        d.energy.max_rel
    );
}

/// The LGVI's Newton matrix is the exact Jacobian of its discrete Euler–Lagrange residual
/// (analytic, from the generated derivatives of the mass matrix and the kinetic gradient), so
/// the iteration converges quadratically: from the O(h³) warm start at h = 1 ms, most steps
/// reach round-off after one iteration. An approximate Jacobian converges linearly at a rate of
/// its relative error; with a finite-difference Jacobian (relative error ≈ 10⁻⁸) every one of
/// these steps needed a second iteration (mean 1.97), so a mean below 1.5 fails for any
/// Jacobian much less accurate than the exact one.
#[test]
fn lgvi_newton_iteration_converges_quadratically() {
    let m = Conventional::default();
    let a = -1.2f64;
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, a.cos(), a.sin()),
        Vector4::new(0.0, 4.0, -6.0 * a.sin(), 6.0 * a.cos()),
    )
    .unwrap();
    let run = Lgvi::new(1e-3)
        .integrate_steps(&m, &s0, 0.0, 200, zero_input, |_, _| {})
        .unwrap();
    let d = run.diagnostics;
    let n = d.newton.unwrap();
    println!(
        "LGVI, h = 1 ms: Newton mean {:.2}, max {}, Jacobians per step {:.2}, residual {:.1e}",
        n.mean(d.steps),
        n.max,
        n.jacobians as f64 / d.steps as f64,
        n.max_relative_residual
    );
    assert!(n.mean(d.steps) < 1.5, "{n:?}");
    assert!(n.max <= 2 && n.max_relative_residual <= 16.0 * f64::EPSILON);
}

#[test]
fn lgvi_newton_iteration_stays_quadratic_with_friction_and_back_emf() {
    // The forcing depends on the step through the midpoint velocity; the Newton matrix carries
    // ½ ∂τ/∂q̇, so strong damping does not slow the iteration down to linear convergence.
    let m = furuta::models::Lab {
        b1: 0.05,
        b2: 0.02,
        ..Default::default()
    };
    let a = -1.2f64;
    let s0 = State::for_model(
        &m,
        Vector4::new(1.0, 0.0, a.cos(), a.sin()),
        Vector4::new(0.0, 4.0, -6.0 * a.sin(), 6.0 * a.cos()),
    )
    .unwrap();
    let volts = |_t: f64, _q: &SVector<f64, 4>, _qd: &SVector<f64, 4>| SVector::<f64, 1>::new(3.0);
    let run = Lgvi::new(1e-3)
        .integrate_steps(&m, &s0, 0.0, 200, volts, |_, _| {})
        .unwrap();
    let d = run.diagnostics;
    let n = d.newton.unwrap();
    println!(
        "LGVI with friction, h = 1 ms: Newton mean {:.2}, max {}, residual {:.1e}",
        n.mean(d.steps),
        n.max,
        n.max_relative_residual
    );
    // Without the ½ ∂τ/∂q̇ term this run takes 11 iterations a step (linear convergence); with
    // it, 2 (the same as with the friction set to zero).
    assert!(n.mean(d.steps) < 2.5, "{n:?}");
    assert!(n.max <= 3 && n.max_relative_residual <= 16.0 * f64::EPSILON);
}

// ---------------------------------------------------------------------------------------------
// Energy diagnostics.

/// The energy diagnostics against the energy recomputed from the states the observer sees, for
/// every method: with `EnergyCheck::EveryStep` the largest error over all of them, by default
/// (`EnergyCheck::Ends`) the error of the returned state; the trajectory is the same either way.
#[test]
fn energy_diagnostics_match_the_energy_recomputed_from_the_states() {
    use furuta::integrate::{EnergyCheck, Method, Plan, Span};
    assert_eq!(Rk4::new(0.01).energy, EnergyCheck::Ends);
    assert_eq!(Lgvi::new(0.01).energy, EnergyCheck::Ends);
    assert_eq!(DormandPrince::new(1e-8, 1e-8).energy, EnergyCheck::Ends);
    let m = Modified3Dof::default();
    let s0 = state_3dof(&m);
    let e0 = m.energy(s0.q(), s0.qd());
    for method in Method::ALL {
        let run = |energy| {
            let plan = Plan {
                method,
                dt: 0.01,
                span: Span::Steps(300),
                tol: 1e-7,
                energy,
            };
            let mut seen = Vec::new();
            let run = plan
                .integrate(&m, &s0, zero_input, |_, s| seen.push(*s))
                .unwrap();
            (run, seen)
        };
        let (each, seen_each) = run(EnergyCheck::EveryStep);
        let (ends, seen_ends) = run(EnergyCheck::Ends);
        assert_eq!(seen_each, seen_ends, "{method:?}");
        assert_eq!(each.state, ends.state, "{method:?}");
        assert!(seen_each.len() > 100, "{method:?}");
        // Every state, recomputed.
        let err = |s: &State<5>| (m.energy(s.q(), s.qd()) - e0).abs();
        let kinetic = |s: &State<5>| m.kinetic_energy(s.q(), s.qd());
        let max_err = seen_each.iter().map(err).fold(0.0, f64::max);
        let max_t = seen_each.iter().map(kinetic).fold(0.0, f64::max);
        let d = each.diagnostics.energy;
        assert_eq!(d.initial, e0);
        assert_eq!(d.max_abs, max_err, "{method:?}");
        assert_eq!(d.scale, max_t, "{method:?}");
        assert_eq!(d.max_rel, max_err / max_t, "{method:?}");
        assert_eq!(d.final_abs, err(seen_each.last().unwrap()), "{method:?}");
        // The two ends, recomputed: the final error is also the largest.
        let d = ends.diagnostics.energy;
        let last = err(&ends.state);
        assert_eq!(d.initial, e0);
        assert_eq!(d.final_abs, last, "{method:?}");
        assert_eq!(d.max_abs, last, "{method:?}");
        assert_eq!(
            d.scale,
            kinetic(&s0).max(kinetic(&ends.state)),
            "{method:?}"
        );
        assert_eq!(d.max_rel, last / d.scale, "{method:?}");
        assert!(
            last > 0.0 && last <= max_err,
            "{method:?}: {last:e} vs {max_err:e}"
        );
        // The rest of the diagnostics does not depend on the choice.
        let (a, b) = (each.diagnostics, ends.diagnostics);
        assert_eq!(
            (
                a.steps,
                a.evaluations,
                a.constraints,
                a.unprojected,
                a.newton
            ),
            (
                b.steps,
                b.evaluations,
                b.constraints,
                b.unprojected,
                b.newton
            ),
            "{method:?}"
        );
    }
}
