//! `furuta::identify` on recordings of the lab model made with furuta's own integrator (the
//! independent plant is MuJoCo's, in python/tests/test_identify_mujoco.py): the fit recovers
//! the parameters of the run, refuses what the data cannot determine, and checks its input.

#[path = "common/identify_rig.rs"]
mod rig;

use furuta::identify::{identify, IdentifyError, Options};
use furuta::models::Lab;
use rig::{excitation, fit_list, known, record, truth};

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
