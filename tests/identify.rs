//! `furuta::identify` on recordings of the lab model made with furuta's own integrator (the
//! independent plant is MuJoCo's, in python/tests/test_identify_mujoco.py): the fit recovers
//! the parameters of the run, refuses what the data cannot determine, and checks its input.

use furuta::identify::excite::{Excitation, Kind};
use furuta::identify::{identify, IdentifyError, Options, Recording};
use furuta::integrate::{FixedStep, Rk4};
use furuta::models::Lab;
use furuta::nalgebra::{SVector, Vector4};
use furuta::state::State;

/// A run of `truth` at `rate` Hz with the inputs `v` held between samples, read by encoders of
/// `counts` counts per revolution (floor of the angle), or exactly (`counts == 0`).
fn record(truth: &Lab, v: &[f64], rate: f64, counts: usize) -> Recording<4, 1> {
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

fn truth() -> Lab {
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

fn known(p: &Lab) -> Vec<(String, f64)> {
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

fn excitation(t_end: f64) -> Vec<f64> {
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

fn fit_list() -> Option<Vec<String>> {
    Some(
        ["J1", "J2p", "J2n", "b1", "b2"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    )
}

#[test]
fn quantized_recording_of_the_lab_model_is_fitted_to_the_quantization_floor() {
    let p = truth();
    let rec = record(&p, &excitation(6.0), 500.0, 2048);
    let options = Options {
        known: known(&p),
        fit: fit_list(),
        ..Options::default()
    };
    let fit = identify(&Lab::default(), &rec, &options).unwrap();
    let m = fit.model;
    for (name, got, want, tol) in [
        ("J1", m.J1, p.J1, 0.01),
        ("J2p", m.J2p, p.J2p, 0.01),
        ("J2n", m.J2n, p.J2n, 0.05),
        ("b1", m.b1, p.b1, 0.02),
        ("b2", m.b2, p.b2, 0.02),
    ] {
        let err = (got - want).abs() / want;
        println!("{name}: {got:e} (truth {want:e}, {:.3} %)", 100.0 * err);
        assert!(err < tol, "{name}: {got} vs {want}");
    }
    let delta = std::f64::consts::TAU / 2048.0;
    println!(
        "rms {:e} (Δ/√12 = {:e}), equation {:e}, condition {:e}, {} iterations",
        fit.rms,
        delta / 12f64.sqrt(),
        fit.rms_equation,
        fit.condition,
        fit.iterations
    );
    assert!(fit.rms < 1.5 * delta / 12f64.sqrt());
}

#[test]
fn a_recording_at_rest_is_refused_with_the_undetermined_combinations() {
    let p = Lab::default();
    let rec = record(&p, &vec![0.0; 500], 500.0, 0);
    let options = Options {
        known: known(&p),
        fit: fit_list(),
        ..Options::default()
    };
    match identify(&Lab::default(), &rec, &options) {
        Err(IdentifyError::Undetermined(c)) => {
            assert!(c.iter().any(|s| s.contains("J1")), "{c:?}");
        }
        other => panic!("{:?}", other.map(|f| f.estimates)),
    }
}

#[test]
fn every_parameter_free_is_the_scale_ambiguity() {
    let p = truth();
    let rec = record(&p, &excitation(2.0), 500.0, 0);
    let e = identify(&Lab::default(), &rec, &Options::default()).unwrap_err();
    assert_eq!(e, IdentifyError::Scale);
    assert!(e.to_string().contains("scale together"));
}

#[test]
fn bad_names_and_bad_data_are_refused() {
    let p = Lab::default();
    let mut rec = record(&p, &vec![0.0; 100], 500.0, 0);
    let named = |fit: &[&str], known: &[(&str, f64)]| Options {
        fit: Some(fit.iter().map(|s| s.to_string()).collect()),
        known: known.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        ..Options::default()
    };
    let e = identify(&p, &rec, &named(&["J9"], &[])).unwrap_err();
    assert!(e.to_string().contains("'J9' is not a parameter"), "{e}");
    let e = identify(&p, &rec, &named(&["J1"], &[("J1", 1.0)])).unwrap_err();
    assert_eq!(e, IdentifyError::Conflict("J1".into()));
    rec.t[40] = rec.t[39];
    let e = identify(&p, &rec, &named(&["J1"], &[])).unwrap_err();
    assert!(
        e.to_string().contains("time goes backwards at sample 40"),
        "{e}"
    );
}
