//! Drives the built `furuta` binary: `simulate --measurements` writes a recording, `estimate`
//! reads it back; the estimates are checked against the run's true states, and bad recordings
//! and flags are refused with one clear line.

#[path = "common/cli.rs"]
mod cli;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use cli::{assert_usage, columns, furuta, scratch, stderr};

/// A free swing of the conventional pendulum from 37° off hanging, its arm turning at 1 rad/s,
/// integrated at 0.4 ms and recorded at 500 Hz by 2048-count encoders: (dir, run, recording).
fn recording(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = scratch(&format!("estimate-{name}"));
    let (run, meas) = (dir.join("run.csv"), dir.join("m.csv"));
    let o = furuta(&[
        "simulate",
        "conventional",
        "--q0",
        "1,0,0.6,-0.8",
        "--qdot0",
        "0,1,0,0",
        "--dt",
        "0.0004",
        "--t-end",
        "2",
        "--rate",
        "500",
        "--encoder-counts",
        "2048",
        "--measurements",
        meas.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    (dir, run, meas)
}

fn estimate(meas: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "estimate",
        "conventional",
        "--data",
        meas.to_str().unwrap(),
        "--rate",
        "500",
        "--encoder-counts",
        "2048",
    ];
    args.extend_from_slice(extra);
    furuta(&args)
}

/// The true link rates `ω_i = (S q_i)ᵀ q̇_i` of the run at the recording's sample times.
fn true_rates(run: &HashMap<String, Vec<f64>>, times: &[f64]) -> [Vec<f64>; 2] {
    let t = &run["t"];
    let mut out = [Vec::new(), Vec::new()];
    let mut j = 0;
    for &ts in times {
        while (t[j] - ts).abs() > 1e-9 {
            j += 1;
        }
        for (i, o) in out.iter_mut().enumerate() {
            let l = i + 1;
            let (a, b) = (run[&format!("q{l}_1")][j], run[&format!("q{l}_2")][j]);
            let (va, vb) = (run[&format!("qdot{l}_1")][j], run[&format!("qdot{l}_2")][j]);
            o.push(a * vb - b * va);
        }
    }
    out
}

fn rmse(a: &[f64], b: &[f64]) -> f64 {
    let sq: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    (sq / a.len() as f64).sqrt()
}

/// The estimated rates beat the lab baseline written beside them by a wide margin, the
/// estimated configuration stays on the circles, and the reported standard deviations cover
/// the actual rate errors.
#[test]
fn estimate_reads_simulates_recording_and_beats_the_filtered_difference() {
    let (dir, run, meas) = recording("round-trip");
    let out = dir.join("est.csv");
    let o = estimate(
        &meas,
        &["--baseline-cutoff", "25", "--out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let est = columns(&out);
    let truth = true_rates(&columns(&run), &est["t"]);
    assert_eq!(est["t"].len(), 1001);
    for l in 1..=2 {
        for (a, b) in est[&format!("q{l}_1")].iter().zip(&est[&format!("q{l}_2")]) {
            assert!((a.hypot(*b) - 1.0).abs() < 1e-12);
        }
    }
    // Past the first 0.2 s, where both start from rest.
    let from = 100;
    for i in 0..2 {
        let ekf = &est[&format!("omega{}", i + 1)][from..];
        let diff = &est[&format!("diff_omega{}", i + 1)][from..];
        let t = &truth[i][from..];
        let (e, d) = (rmse(ekf, t), rmse(diff, t));
        println!(
            "link {}: EKF rate RMSE {e:.5} rad/s, filtered difference {d:.5} rad/s",
            i + 1
        );
        assert!(e < 0.1 * d, "link {}: EKF {e}, baseline {d}", i + 1);
        let std = &est[&format!("std_xidot{}", i + 1)][from..];
        let covered = ekf
            .iter()
            .zip(t)
            .zip(std)
            .filter(|((w, t), s)| (*w - *t).abs() <= 3.0 * **s)
            .count();
        assert!(
            covered as f64 > 0.95 * ekf.len() as f64,
            "link {}: {covered} within 3σ",
            i + 1
        );
    }
}

/// Recordings that do not fit the model or the flags, and flags out of range.
#[test]
fn estimate_refuses_bad_recordings_and_flags() {
    let (dir, _, meas) = recording("bad");
    let text = std::fs::read_to_string(&meas).unwrap();
    let write = |name: &str, body: String| {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let missing = write(
        "missing.csv",
        text.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                format!("{},{},{}\n", f[0], f[1], f[3])
            })
            .collect(),
    );
    assert_usage(&estimate(&missing, &[]), "no column 'theta2'");
    let extra = write(
        "extra.csv",
        text.lines()
            .enumerate()
            .map(|(i, l)| format!("{l},{}\n", if i == 0 { "w" } else { "1" }))
            .collect(),
    );
    assert_usage(&estimate(&extra, &[]), "unexpected column 'w'");
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(3, 4);
    let order = write("order.csv", lines.join("\n") + "\n");
    assert_usage(&estimate(&order, &[]), "line 4: t steps by");
    let nan = write("nan.csv", "t,theta1,theta2,u\n0,0,nan,0\n".into());
    assert_usage(&estimate(&nan, &[]), "not a finite number");
    let empty = write("empty.csv", "t,theta1,theta2,u\n".into());
    assert_usage(&estimate(&empty, &[]), "no rows");
    assert_usage(&estimate(&meas, &["--q-noise", "-1"]), "negative");
    assert_usage(
        &estimate(&meas, &["--q-noise", "1,2,3"]),
        "--q-noise: 3 values",
    );
    let o = furuta(&[
        "estimate",
        "conventional",
        "--data",
        meas.to_str().unwrap(),
        "--rate",
        "500",
        "--encoder-counts",
        "3",
    ]);
    assert_usage(&o, "at least 4 counts");
    let o = furuta(&[
        "estimate",
        "conventional",
        "--data",
        meas.to_str().unwrap(),
        "--rate",
        "400",
        "--encoder-counts",
        "2048",
    ]);
    assert_usage(&o, "--rate 400 samples every 0.0025 s");
}
