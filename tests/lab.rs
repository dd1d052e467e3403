//! The lab pendulum (rigid links, joint friction, DC motor) against an independent
//! angle-coordinate rigid-body model, its point-mass limit, its power balance and its
//! simulation with friction.

mod common;

use common::lab::{accelerations, ambient, ambient_acceleration, energies, LabParams};
use common::{rel, Rng};
use furuta::integrate::{zero_input, DormandPrince, FixedStep, Integrator, Lgvi, Rk4};
use furuta::models::{Conventional, Lab};
use furuta::nalgebra::{SVector, Vector1, Vector4};
use furuta::state::State;
use num_dual::Dual64;
use std::io::Write;
use std::process::{Command, Stdio};

/// Random physical parameters: principal moments from non-negative second moments of the mass
/// distribution (`J_x = s_y + s_z`, …), so they satisfy the triangle inequality as every rigid body
/// does.
fn random_params(rng: &mut Rng) -> LabParams {
    let (sx, sy, sz) = (
        rng.range(0.0, 0.02),
        rng.range(0.0, 0.02),
        rng.range(0.0, 0.02),
    );
    let j1 = rng.range(0.0, 0.05);
    LabParams {
        m1: rng.range(0.05, 2.0),
        l1: rng.range(0.02, 1.0),
        ja_x: rng.range(0.0, 0.05),
        ja_y: rng.range(0.0, 0.05),
        j1,
        big_l1: rng.range(0.05, 1.5),
        m2: rng.range(0.05, 2.0),
        l2: rng.range(0.02, 1.0),
        j2a: sy + sz,
        j2p: sx + sz,
        j2n: sx + sy,
        b1: rng.range(0.0, 0.1),
        b2: rng.range(0.0, 0.1),
        kt: rng.range(0.01, 0.2),
        km: rng.range(0.01, 0.2),
        rm: rng.range(1.0, 20.0),
        g: rng.range(1.0, 20.0),
    }
}

fn lab(p: &LabParams) -> Lab {
    Lab {
        m1: p.m1,
        l1: p.l1,
        J1: p.j1,
        L1: p.big_l1,
        m2: p.m2,
        l2: p.l2,
        J2a: p.j2a,
        J2p: p.j2p,
        J2n: p.j2n,
        b1: p.b1,
        b2: p.b2,
        kt: p.kt,
        km: p.km,
        Rm: p.rm,
        g: p.g,
    }
}

/// The DSL's rigid-body derivation equals the angle model written from rotation matrices, on
/// random states, voltages and parameters.
#[test]
fn lab_matches_an_angle_coordinate_rigid_body_model() {
    let mut rng = Rng::new(111);
    let (mut worst_a, mut worst_e) = (0.0f64, 0.0f64);
    for _ in 0..300 {
        let p = random_params(&mut rng);
        let m = lab(&p);
        let th = rng.range(-3.2, 3.2);
        let ph = rng.range(-3.2, 3.2);
        let (thd, phd) = (rng.range(-6.0, 6.0), rng.range(-6.0, 6.0));
        let v = rng.range(-10.0, 10.0);
        let (q, qd) = ambient(th, ph, thd, phd);
        let expect = ambient_acceleration(th, ph, thd, phd, accelerations(&p, th, ph, thd, phd, v));
        let got = m.forward_dynamics(&q, &qd, &Vector1::new(v));
        worst_a = worst_a.max(rel(&got, &expect));
        // The residual of the generated equations vanishes at the angle model's accelerations.
        let r = m.residual(&q, &qd, &expect, &Vector1::new(v));
        assert!(r.norm() < 1e-9 * (1.0 + expect.norm()), "residual {r}");
        let (t, u) = energies(&p, th, ph, thd, phd);
        let e = m.energy(&q, &qd);
        worst_e = worst_e.max((e - (t + u)).abs() / (t.abs() + u.abs()).max(1e-3));
        assert!((m.kinetic_energy(&q, &qd) - t).abs() < 1e-12 * t.abs().max(1e-3));
    }
    eprintln!("angle model vs lab: worst relative q̈ {worst_a:.1e}, energy {worst_e:.1e}");
    assert!(worst_a < 1e-10, "{worst_a:e}");
    assert!(worst_e < 1e-12, "{worst_e:e}");
}

/// Without inertia about the centres of mass, friction or motor dynamics beyond a torque, the
/// lab model is the conventional point-mass model with the masses at `l1`, `L1 + l2 r2`.
#[test]
fn point_mass_limit_is_the_conventional_model() {
    let mut rng = Rng::new(112);
    for _ in 0..200 {
        let (m1, m2) = (rng.range(0.05, 2.0), rng.range(0.05, 2.0));
        let (l1, l2) = (rng.range(0.05, 1.5), rng.range(0.05, 1.5));
        let g = rng.range(1.0, 20.0);
        let (kt, km, rm) = (
            rng.range(0.01, 0.2),
            rng.range(0.01, 0.2),
            rng.range(1.0, 20.0),
        );
        let m = Lab {
            m1,
            l1,
            J1: 0.0,
            L1: l1,
            m2,
            l2,
            J2a: 0.0,
            J2p: 0.0,
            J2n: 0.0,
            b1: 0.0,
            b2: 0.0,
            kt,
            km,
            Rm: rm,
            g,
        };
        let c = Conventional {
            m1,
            m2,
            L1: l1,
            L2: l2,
            g,
        };
        let (q1, v1) = rng.s1(5.0);
        let (q2, v2) = rng.s1(5.0);
        let q = Vector4::new(q1.x, q1.y, q2.x, q2.y);
        let qd = Vector4::new(v1.x, v1.y, v2.x, v2.y);
        let v = rng.range(-10.0, 10.0);
        // The motor's torque at this arm rate.
        let w1 = q1.x * v1.y - q1.y * v1.x;
        let u = kt * (v - km * w1) / rm;
        let a = m.forward_dynamics(&q, &qd, &Vector1::new(v));
        let b = c.forward_dynamics(&q, &qd, &Vector1::new(u));
        assert!(rel(&a, &b) < 1e-12, "{a} vs {b}");
        assert!((m.energy(&q, &qd) - c.energy(&q, &qd)).abs() < 1e-12);
        let (ma, mc) = (m.mass_matrix(&q), c.mass_matrix(&q));
        assert!((ma - mc).norm() < 1e-13 * mc.norm(), "{ma} vs {mc}");
    }
}

fn dual<const N: usize>(re: &SVector<f64, N>, eps: &SVector<f64, N>) -> SVector<Dual64, N> {
    SVector::<Dual64, N>::from_fn(|i, _| Dual64::new(re[i], eps[i]))
}

/// Power balance, exactly: `dE/dt = (kt/Rm) V ω1 − (kt km/Rm + b1) ω1² − b2 ω2²` along the motion,
/// with `dE/dt` from the energy on dual numbers at `(q + ε q̇, q̇ + ε q̈)`.
#[test]
fn energy_rate_is_motor_power_minus_friction_losses() {
    let mut rng = Rng::new(113);
    for _ in 0..200 {
        let p = random_params(&mut rng);
        let m = lab(&p);
        let md = Lab::<Dual64> {
            m1: Dual64::from_re(p.m1),
            l1: Dual64::from_re(p.l1),
            J1: Dual64::from_re(p.j1),
            L1: Dual64::from_re(p.big_l1),
            m2: Dual64::from_re(p.m2),
            l2: Dual64::from_re(p.l2),
            J2a: Dual64::from_re(p.j2a),
            J2p: Dual64::from_re(p.j2p),
            J2n: Dual64::from_re(p.j2n),
            b1: Dual64::from_re(p.b1),
            b2: Dual64::from_re(p.b2),
            kt: Dual64::from_re(p.kt),
            km: Dual64::from_re(p.km),
            Rm: Dual64::from_re(p.rm),
            g: Dual64::from_re(p.g),
        };
        let (q1, v1) = rng.s1(5.0);
        let (q2, v2) = rng.s1(5.0);
        let q = Vector4::new(q1.x, q1.y, q2.x, q2.y);
        let qd = Vector4::new(v1.x, v1.y, v2.x, v2.y);
        let v = rng.range(-10.0, 10.0);
        let a = m.forward_dynamics(&q, &qd, &Vector1::new(v));
        let rate = md.energy(&dual(&q, &qd), &dual(&qd, &a)).eps;
        let (w1, w2) = (q1.x * v1.y - q1.y * v1.x, q2.x * v2.y - q2.y * v2.x);
        let power = p.kt / p.rm * v * w1 - (p.kt * p.km / p.rm + p.b1) * w1 * w1 - p.b2 * w2 * w2;
        let scale = 1.0 + power.abs() + m.kinetic_energy(&q, &qd);
        assert!((rate - power).abs() < 1e-11 * scale, "{rate} vs {power}");
        // The generalized force's power is the same.
        let f = m.generalized_force(&q, &qd, &Vector1::new(v));
        assert!((f.dot(&qd) - power).abs() < 1e-12 * scale);
    }
}

/// `∫ τ · q̇ dt` along a trajectory, by the trapezoidal rule over the observed states.
struct Work {
    last: Option<(f64, f64)>,
    total: f64,
}

impl Work {
    fn observe(&mut self, m: &Lab, t: f64, s: &State<4>, v: f64) {
        let p = m
            .generalized_force(s.q(), s.qd(), &Vector1::new(v))
            .dot(s.qd());
        if let Some((t0, p0)) = self.last {
            self.total += 0.5 * (t - t0) * (p + p0);
        }
        self.last = Some((t, p));
    }
}

/// Simulated with friction and no voltage, the energy decreases by the dissipated work: each
/// integrator to its own accuracy, the LGVI (discrete Lagrange–d'Alembert with the midpoint
/// velocity) included.
#[test]
fn simulated_energy_decreases_by_the_dissipated_work() {
    let m = Lab::new();
    let (q, qd) = ambient(0.3, 0.2, 2.0, 0.0);
    let s0 = State::for_model(&m, q, qd).unwrap();
    let e0 = m.energy(&q, &qd);
    let check = |name: &str, run: furuta::Run<4>, work: f64, tol: f64| {
        let e1 = m.energy(run.state.q(), run.state.qd());
        assert!(
            work < -1e-3 * e0.abs().max(1e-3),
            "{name}: no dissipation ({work})"
        );
        assert!(e1 < e0, "{name}: energy did not decrease");
        let gap = (e1 - e0 - work).abs() / work.abs();
        eprintln!(
            "{name}: E(T) − E(0) = {:.6e} J, dissipated work {work:.6e} J, relative gap {gap:.1e}",
            e1 - e0
        );
        assert!(
            gap < tol,
            "{name}: E(T) − E(0) = {} but the work is {work}",
            e1 - e0
        );
    };
    let mut w = Work {
        last: None,
        total: 0.0,
    };
    let run = Rk4::new(1e-4)
        .integrate_steps(&m, &s0, 0.0, 20_000, zero_input, |t, s| {
            w.observe(&m, t, s, 0.0)
        })
        .unwrap();
    check("rk4", run, w.total, 1e-6);
    let mut w = Work {
        last: None,
        total: 0.0,
    };
    let run = Lgvi::new(1e-4)
        .integrate_steps(&m, &s0, 0.0, 20_000, zero_input, |t, s| {
            w.observe(&m, t, s, 0.0)
        })
        .unwrap();
    check("lgvi", run, w.total, 1e-4);
    // The LGVI with friction converges to the accurate solution at second order.
    let reference = DormandPrince::new(1e-12, 1e-12)
        .integrate_until(&m, &s0, 0.0, 1.0, zero_input, |_, _| {})
        .unwrap();
    let err = |h: f64| {
        let r = Lgvi::new(h)
            .integrate_until(&m, &s0, 0.0, 1.0, zero_input, |_, _| {})
            .unwrap();
        (r.state.q() - reference.state.q()).norm()
    };
    let (e1, e2) = (err(2e-3), err(1e-3));
    eprintln!("lgvi with friction: error {e1:.2e} at h = 2e-3, {e2:.2e} at 1e-3");
    assert!(e1 / e2 > 3.0 && e1 / e2 < 5.0, "order {}", (e1 / e2).log2());
}

/// A constant voltage spins the arm up to the motor's no-load speed `V / km`, less friction:
/// `ω = kt V / (kt km + b1 Rm)` with the pendulum hanging still.
#[test]
fn constant_voltage_reaches_the_steady_arm_speed() {
    let m = Lab::new();
    let (q, qd) = ambient(0.0, -std::f64::consts::FRAC_PI_2, 0.0, 0.0);
    let s0 = State::for_model(&m, q, qd).unwrap();
    let v = 3.0;
    let run = DormandPrince::new(1e-10, 1e-10)
        .integrate_until(&m, &s0, 0.0, 30.0, |_, _, _| Vector1::new(v), |_, _| {})
        .unwrap();
    let (q, qd) = (run.state.q(), run.state.qd());
    let w1 = q[0] * qd[1] - q[1] * qd[0];
    let expect = m.kt * v / (m.kt * m.km + m.b1 * m.Rm);
    assert!((w1 - expect).abs() < 1e-6 * expect, "{w1} vs {expect}");
}

/// Runs the built `furuta` binary with `args` and `stdin`; returns (status, stdout, stderr).
fn furuta(args: &[&str], stdin: &str) -> (Option<i32>, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_furuta"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the furuta binary starts");
    let mut input = child.stdin.take().expect("stdin is piped");
    let text = stdin.to_string();
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(text.as_bytes());
    });
    let out = child.wait_with_output().expect("the furuta binary runs");
    writer.join().expect("the stdin writer finishes");
    (
        out.status.code(),
        String::from_utf8(out.stdout).expect("UTF-8"),
        String::from_utf8(out.stderr).expect("UTF-8"),
    )
}

/// `furuta eval lab` with `"u": [V]` and every parameter given answers what the angle model
/// computes, to 1e-10.
#[test]
fn eval_lab_matches_the_angle_model() {
    let mut rng = Rng::new(114);
    let mut lines = String::new();
    let mut expected = Vec::new();
    for _ in 0..50 {
        let mut p = random_params(&mut rng);
        // The lab model's arm is a thin rod about its own axis.
        (p.ja_x, p.ja_y) = (0.0, p.j1);
        let th = rng.range(-3.2, 3.2);
        let ph = rng.range(-3.2, 3.2);
        let (thd, phd) = (rng.range(-6.0, 6.0), rng.range(-6.0, 6.0));
        let v = rng.range(-10.0, 10.0);
        let (q, qd) = ambient(th, ph, thd, phd);
        let line = serde_json::json!({
            "q": q.as_slice(),
            "qdot": qd.as_slice(),
            "u": [v],
            "params": {
                "m1": p.m1, "l1": p.l1, "J1": p.j1, "L1": p.big_l1, "m2": p.m2, "l2": p.l2,
                "J2a": p.j2a, "J2p": p.j2p, "J2n": p.j2n, "b1": p.b1, "b2": p.b2,
                "kt": p.kt, "km": p.km, "Rm": p.rm, "g": p.g,
            },
        });
        lines.push_str(&format!("{line}\n"));
        let a = ambient_acceleration(th, ph, thd, phd, accelerations(&p, th, ph, thd, phd, v));
        let (t, u) = energies(&p, th, ph, thd, phd);
        expected.push((a, t + u));
    }
    let (status, out, err) = furuta(&["eval", "lab"], &lines);
    assert_eq!(status, Some(0), "{err}");
    let answers: Vec<&str> = out.lines().collect();
    assert_eq!(answers.len(), expected.len());
    for (line, (a, e)) in answers.iter().zip(&expected) {
        let v: serde_json::Value = serde_json::from_str(line).expect("JSON");
        let got: Vec<f64> = v["qddot"]
            .as_array()
            .expect("qddot")
            .iter()
            .map(|x| x.as_f64().expect("a number"))
            .collect();
        let got = Vector4::from_column_slice(&got);
        assert!(rel(&got, a) < 1e-10, "{got} vs {a}");
        let energy = v["energy"].as_f64().expect("energy");
        assert!(
            (energy - e).abs() < 1e-10 * e.abs().max(1.0),
            "{energy} vs {e}"
        );
    }
    // A resistance of zero is refused, on its line only.
    let (status, out, _) = furuta(
        &["eval", "lab"],
        "{\"q\": [1, 0, 0, -1], \"qdot\": [0, 0, 0, 0], \"u\": [1], \"params\": {\"Rm\": 0}}\n",
    );
    assert_eq!(status, Some(1));
    assert!(out.contains("Rm = 0 is not a valid resistance"), "{out}");
}

/// `furuta simulate lab` runs with friction and a voltage; the energy column decreases when the
/// voltage is zero.
#[test]
fn simulate_lab_dissipates() {
    let (status, out, err) = furuta(
        &[
            "simulate",
            "lab",
            "--q0",
            "1,0,0.6,0.8",
            "--qdot0",
            "0,3,0,0",
            "--dt",
            "1e-3",
            "--steps",
            "2000",
            "--every",
            "100",
        ],
        "",
    );
    assert_eq!(status, Some(0), "{err}");
    // The energy column by its header (the applied inputs follow it).
    let column = out
        .lines()
        .next()
        .expect("a header")
        .split(',')
        .position(|c| c == "energy")
        .expect("an energy column");
    let energies: Vec<f64> = out
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(column)
                .expect("a column")
                .parse()
                .expect("a number")
        })
        .collect();
    assert_eq!(energies.len(), 21);
    for w in energies.windows(2) {
        assert!(w[1] < w[0], "{energies:?}");
    }
    let (status, _, err) = furuta(
        &[
            "simulate",
            "lab",
            "--q0",
            "1,0,0,-1",
            "--qdot0",
            "0,0,0,0",
            "--dt",
            "1e-3",
            "--steps",
            "100",
            "--u",
            "2.5",
            "--integrator",
            "rk4",
        ],
        "",
    );
    assert_eq!(status, Some(0), "{err}");
}

furuta::pendulum! {
    /// A rigid arm with an axisymmetric rod on a ball joint at its tip.
    pub model SphericalRod {
        parameters {
            m1: mass = 0.095, l1: length = 0.0425, J1: inertia = 5.7e-5, L1: length = 0.085,
            m2: mass = 0.024, l2: length = 0.0645, J2: inertia = 3.3e-5,
            b2: damping = 5e-4, g: real = 9.81,
        }
        links { q1: S1, q2: S2 }
        bodies {
            arm: m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [0, J1, J1],
            rod: m2 at L1 * C * q1 + l2 * q2 axis q2 inertia J2,
        }
        gravity g;
        friction { b2 on q2 }
        torques { u on q1 }
    }
}

furuta::pendulum! {
    /// The same with the rod's inertia as two point masses `m2/2` at `l2 ± d` on its axis
    /// (transverse moment `m2 d²` about the centre, none about the axis), and the arm's as two
    /// point masses `m1/2` at `l1 ± a` along it (moment `m1 a²` about the vertical).
    pub model SphericalRodPoints {
        parameters {
            m1: mass = 0.095, l1: length = 0.0425, a: length = 0.02, L1: length = 0.085,
            m2: mass = 0.024, l2: length = 0.0645, d: length = 0.03,
            b2: damping = 5e-4, g: real = 9.81,
        }
        links { q1: S1, q2: S2 }
        masses {
            arm_out: 0.5 * m1 at (l1 + a) * C * q1,
            arm_in: 0.5 * m1 at (l1 - a) * C * q1,
            rod_out: 0.5 * m2 at L1 * C * q1 + (l2 + d) * q2,
            rod_in: 0.5 * m2 at L1 * C * q1 + (l2 - d) * q2,
        }
        gravity g;
        friction { b2 on q2 }
        torques { u on q1 }
    }
}

/// An axisymmetric body on an S² link (and a rod-like arm) equals point masses on its axis with
/// the same mass, centre of mass and moments: a second, independent route through the DSL.
#[test]
fn axisymmetric_body_equals_point_masses_on_its_axis() {
    let mut rng = Rng::new(115);
    for _ in 0..200 {
        let (m1, m2) = (rng.range(0.05, 2.0), rng.range(0.05, 2.0));
        let (l1, l2, big_l1) = (
            rng.range(0.1, 1.0),
            rng.range(0.1, 1.0),
            rng.range(0.1, 1.5),
        );
        let (a, d) = (rng.range(0.0, 0.5), rng.range(0.0, 0.5));
        let (b2, g) = (rng.range(0.0, 0.1), rng.range(1.0, 20.0));
        let body = SphericalRod {
            m1,
            l1,
            J1: m1 * a * a,
            L1: big_l1,
            m2,
            l2,
            J2: m2 * d * d,
            b2,
            g,
        };
        let points = SphericalRodPoints {
            m1,
            l1,
            a,
            L1: big_l1,
            m2,
            l2,
            d,
            b2,
            g,
        };
        let (q1, v1) = rng.s1(4.0);
        let (q2, v2) = rng.s2(4.0);
        let q = SVector::<f64, 5>::new(q1.x, q1.y, q2.x, q2.y, q2.z);
        let qd = SVector::<f64, 5>::new(v1.x, v1.y, v2.x, v2.y, v2.z);
        let u = Vector1::new(rng.range(-1.0, 1.0));
        let (x, y) = (
            body.forward_dynamics(&q, &qd, &u),
            points.forward_dynamics(&q, &qd, &u),
        );
        assert!(rel(&x, &y) < 1e-11, "{x} vs {y}");
        assert!((body.energy(&q, &qd) - points.energy(&q, &qd)).abs() < 1e-12);
    }
}
