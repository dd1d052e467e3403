//! The identification workflow on the command line: `furuta excite` writes an input signal,
//! `furuta simulate --u-file` replays it on the lab model, and `furuta identify` fits the
//! recording back to the parameters it was made with; and the bad input of each.

#[path = "common/cli.rs"]
mod cli;

use std::path::{Path, PathBuf};

use cli::{assert_usage, columns, furuta, scratch, stderr};

/// The lab model's parameters that a lab measures with a ruler, a scale and a datasheet.
const KNOWN: &str =
    "m1=0.095,l1=0.0425,L1=0.085,m2=0.024,l2=0.0645,kt=0.042,km=0.042,Rm=8.4,g=9.81";

/// `furuta excite` then `furuta simulate --u-file` of the lab model from hanging at rest: the
/// input file and the recording.
fn recording(dir: &Path) -> (PathBuf, PathBuf) {
    let (u, run) = (dir.join("u.csv"), dir.join("run.csv"));
    let o = furuta(&[
        "excite",
        "lab",
        "--u-max",
        "5",
        "--t-end",
        "6",
        "--out",
        u.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = furuta(&[
        "simulate",
        "lab",
        "--q0",
        "1,0,0,-1",
        "--qdot0",
        "0,0,0,0",
        "--integrator",
        "rk4",
        "--dt",
        "2e-4",
        "--t-end",
        "6",
        "--u-file",
        u.to_str().unwrap(),
        "--every",
        "10",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    (u, run)
}

#[test]
fn excite_replay_and_identify_recover_the_parameters_of_the_run() {
    let dir = scratch("identify-fit");
    let (u, run) = recording(&dir);
    let (u, run) = (columns(&u), columns(&run));
    // The excitation respects its limit and samples at the default 500 Hz.
    assert!(u["V"].iter().all(|v| v.abs() <= 5.0 + 1e-12));
    assert!(u["V"].iter().any(|v| v.abs() > 2.5), "it excites");
    assert!((u["t"][1] - u["t"][0] - 2e-3).abs() < 1e-12);
    // The replay holds each sample to the next: the recording's input at a sample instant is
    // the file's value there.
    for (k, t) in run["t"].iter().enumerate().take(2000) {
        let j = (t / 2e-3).round() as usize;
        assert!((t - u["t"][j]).abs() < 1e-9);
        assert_eq!(run["V"][k], u["V"][j], "t = {t}");
    }

    let o = furuta(&[
        "identify",
        "lab",
        "--data",
        dir.join("run.csv").to_str().unwrap(),
        "--known",
        KNOWN,
        "--fit",
        "J1,J2p,J2n,b1,b2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("identify writes JSON");
    // The lab model's defaults, which the run was made with.
    for (name, truth, tol) in [
        ("J1", 5.719791666666667e-5, 0.01),
        ("J2p", 3.3282e-5, 0.01),
        ("J2n", 3.3282e-5, 0.02),
        ("b1", 1.5e-3, 0.01),
        ("b2", 5.0e-4, 0.01),
    ] {
        let got = json["estimates"][name]["value"].as_f64().unwrap();
        let err = (got - truth).abs() / truth;
        assert!(err < tol, "{name}: {got} against {truth} ({err})");
        assert!(json["estimates"][name]["std_error"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(json["samples"].as_u64(), Some(3001));
    assert!(json["condition"].as_f64().unwrap() >= 1.0);
    // The known parameters are held, and the fitted model's parameters are all given.
    assert_eq!(json["params"]["m1"].as_f64(), Some(0.095));
    assert_eq!(json["params"].as_object().unwrap().len(), 15);
}

#[test]
fn bad_recordings_names_and_input_files_are_refused() {
    let dir = scratch("identify-errors");
    let (u, run) = recording(&dir);
    let (u, run) = (u.to_str().unwrap(), run.to_str().unwrap());
    let identify = |data: &str, extra: &[&str]| {
        let mut args = vec!["identify", "lab", "--data", data];
        args.extend(extra);
        furuta(&args)
    };
    assert_usage(&identify(run, &["--fit", "J9"]), "'J9' is not a parameter");
    assert_usage(
        &identify(run, &["--known", "x=1"]),
        "'x' is not a parameter",
    );
    assert_usage(&identify(run, &["--known", "J1=1", "--fit", "J1"]), "J1");
    assert_usage(
        &identify(&dir.join("missing.csv").to_string_lossy(), &[]),
        "missing.csv",
    );

    // Time going backwards, in a recording and in an input file.
    let text = std::fs::read_to_string(run).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(5, 6);
    let back = dir.join("back.csv");
    std::fs::write(&back, lines.join("\n")).unwrap();
    assert_usage(&identify(back.to_str().unwrap(), &[]), "backwards");
    let text = std::fs::read_to_string(u).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(5, 6);
    let u_back = dir.join("u-back.csv");
    std::fs::write(&u_back, lines.join("\n")).unwrap();
    let simulate = |extra: &[&str]| {
        let mut args = vec![
            "simulate", "lab", "--q0", "1,0,0,-1", "--qdot0", "0,0,0,0", "--dt", "1e-3", "--steps",
            "10",
        ];
        args.extend(extra);
        furuta(&args)
    };
    assert_usage(
        &simulate(&["--u-file", u_back.to_str().unwrap()]),
        "time goes backwards",
    );
    // A file without the model's input column, a non-number, and a file with a controller.
    let wrong = dir.join("wrong.csv");
    std::fs::write(&wrong, "t,W\n0,1\n").unwrap();
    assert_usage(
        &simulate(&["--u-file", wrong.to_str().unwrap()]),
        "no column 'V'",
    );
    let nan = dir.join("nan.csv");
    std::fs::write(&nan, "t,V\n0,1\n0.1,x\n").unwrap();
    assert_usage(
        &simulate(&["--u-file", nan.to_str().unwrap()]),
        "'x' in column 'V' is not a finite number",
    );
    assert_usage(
        &simulate(&["--u-file", u, "--controller", "lqr"]),
        "--u-file sets the inputs",
    );
    // The excitation's own limits.
    assert_usage(
        &furuta(&["excite", "lab", "--u-max", "0", "--t-end", "1"]),
        "--u-max",
    );
}
