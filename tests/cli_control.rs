//! Drives `furuta lqr`, `furuta simulate --controller` and `furuta basin`: results against the
//! library and the closed loop's behaviour, identical basins on 1 and 2 threads, and every class
//! of error.

use std::process::{Command, Output};

use furuta::analysis::Equilibrium;
use furuta::control::{default_torque_limit, lqr, LocalLqr};
use furuta::models::Conventional;
use furuta::nalgebra::DMatrix;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_furuta");

fn furuta(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the furuta binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// Asserts exit status `code` and one `error:` line on stderr naming `needle`.
fn assert_error(args: &[&str], code: i32, needle: &str) {
    let o = furuta(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err:?}");
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("furuta-cli-control-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn lqr_prints_the_library_design_as_json() {
    let o = furuta(&[
        "lqr",
        "conventional",
        "--at",
        "inverted",
        "--q",
        "10,100,1,1",
        "--r",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["coords"], serde_json::json!(["xi12", "xi21"]));
    assert_eq!(
        v["state"],
        serde_json::json!(["xi12", "xi21", "xi12_dot", "xi21_dot"])
    );
    let m = Conventional::new();
    let up = Equilibrium::inverted(&m).unwrap();
    let lin = up.linearize(&m).unwrap();
    let q = DMatrix::from_diagonal(&furuta::nalgebra::DVector::from_vec(vec![
        10.0, 100.0, 1.0, 1.0,
    ]));
    let r = DMatrix::from_element(1, 1, 2.0);
    let l = lqr(&lin.a, &lin.b, &q, &r).unwrap();
    let k = matrix(&v["K"]);
    assert!((&k - &l.k).norm() <= 1e-12 * l.k.norm(), "{k} vs {}", l.k);
    assert!((matrix(&v["S"]) - &l.s).norm() <= 1e-12 * l.s.norm());
    assert_eq!(matrix(&v["Q"]), q);
    assert_eq!(matrix(&v["R"]), r);
    // Closed loop: the eigenvalues of A − BK, in the open left half-plane.
    let eig = v["closed_loop_eigenvalues"].as_array().unwrap();
    assert_eq!(eig.len(), 4);
    let closed = &lin.a - &lin.b * &k;
    for z in eig {
        let (re, im) = (z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
        assert!(re < 0.0);
        let lambda = furuta::nalgebra::Complex::new(re, im);
        let det = (closed.map(|x| furuta::nalgebra::Complex::new(x, 0.0))
            - DMatrix::<furuta::nalgebra::Complex<f64>>::identity(4, 4) * lambda)
            .determinant();
        assert!(det.norm() < 1e-6 * closed.norm().powi(4), "{lambda}: {det}");
    }
    // Defaults: identities.
    let o = furuta(&["lqr", "conventional"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(matrix(&v["Q"]), DMatrix::identity(4, 4));
    let design =
        LocalLqr::design(&m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1)).unwrap();
    assert!((matrix(&v["K"]) - design.gain()).norm() < 1e-12);
}

#[test]
fn lqr_at_hanging_and_at_a_given_equilibrium() {
    let o = furuta(&["lqr", "conventional", "--at", "hanging"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["equilibrium"], "hanging");
    assert_eq!(v["at"], serde_json::json!([1.0, 0.0, 0.0, -1.0]));
    // Any arm direction is an equilibrium: the same gain there, in that chart's coordinates.
    // At q1 = e2 the arm's coordinate is ξ11 along +e1, clockwise where ξ12 at e1 is
    // counter-clockwise, so the arm's two gains change sign and the pendulum's do not.
    let o = furuta(&["lqr", "conventional", "--at", "q=0,1,0,1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(w["equilibrium"], "given");
    assert_eq!(w["coords"], serde_json::json!(["xi11", "xi21"]));
    let up: Value = serde_json::from_slice(&furuta(&["lqr", "conventional"]).stdout).unwrap();
    let flip = DMatrix::from_diagonal(&furuta::nalgebra::DVector::from_vec(vec![
        -1.0, 1.0, -1.0, 1.0,
    ]));
    assert!((matrix(&w["K"]) - matrix(&up["K"]) * flip).norm() < 1e-9);
}

#[test]
fn lqr_errors() {
    // Not stabilizable: exit 1, naming the unreached mode √(g/L2).
    assert_error(
        &["lqr", "modified-2dof"],
        1,
        "not stabilizable: the modes λ = 6.26",
    );
    assert_error(
        &["lqr", "modified-3dof", "--at", "hanging"],
        1,
        "not stabilizable",
    );
    assert_error(
        &["lqr", "conventional", "--q", "1,1,1"],
        2,
        "--q has 3 values",
    );
    assert_error(
        &["lqr", "conventional", "--q", "1,-1,1,1"],
        2,
        "non-negative",
    );
    assert_error(&["lqr", "conventional", "--r", "0"], 2, "positive");
    assert_error(
        &["lqr", "conventional", "--r", "1,1"],
        2,
        "--r has 2 values",
    );
    assert_error(
        &["lqr", "conventional", "--at", "sideways"],
        2,
        "--at sideways",
    );
    assert_error(
        &["lqr", "conventional", "--at", "q=1,0,0.6,0.8"],
        2,
        "not an equilibrium",
    );
    assert_error(&["lqr", "conventional", "--at", "q=1,0,0"], 2, "needs 4");
    assert_error(&["lqr", "conventional", "--params", "m2=-1"], 2, "m2");
    assert_error(&["lqr", "pendulum"], 2, "unknown model");
    // Q = 0 on everything but the pendulum angle leaves the arm's modes on the imaginary axis.
    assert_error(
        &["lqr", "conventional", "--q", "0,1,0,0"],
        1,
        "imaginary axis",
    );
}

/// The CSV's rows as numbers.
fn rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn simulate_with_the_lqr_balances_from_0_3_rad() {
    let out = temp("lqr.csv");
    let t: f64 = 0.3;
    let q0 = format!("1,0,{},{}", t.sin(), t.cos());
    let o = furuta(&[
        "simulate",
        "conventional",
        "--q0",
        &q0,
        "--qdot0",
        "0,0,0,0",
        "--dt",
        "1e-3",
        "--t-end",
        "10",
        "--controller",
        "lqr",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    // The summary names the controller and the default torque limit.
    let limit = default_torque_limit(&Conventional::new()).unwrap();
    assert!(err.contains("controller: lqr"), "{err}");
    assert!(
        err.contains(&format!(
            "torque limit {limit:.6} (N·m for a torque, V for a motor voltage) (default"
        )),
        "{err}"
    );
    let rows = rows(&out);
    // Tilt from upright: q2 = (sin θ, cos θ) in the arm's frame.
    let tilt = |r: &Vec<f64>| r[4].clamp(-1.0, 1.0).acos();
    let settled = rows
        .iter()
        .rposition(|r| tilt(r) >= 1e-3)
        .map_or(0.0, |k| rows[k + 1][0]);
    assert!(
        settled <= 10.0 && tilt(rows.last().unwrap()) < 1e-3,
        "settled at {settled}"
    );
    assert!(rows.iter().all(|r| tilt(r) < 0.5), "it fell");
}

#[test]
fn simulate_swing_up_ends_balanced_within_the_default_limit() {
    let out = temp("swing.csv");
    let a: f64 = 0.05;
    let q0 = format!("1,0,{},{}", a.sin(), -a.cos());
    let o = furuta(&[
        "simulate",
        "conventional",
        "--q0",
        &q0,
        "--qdot0",
        "0,0,0,0",
        "--dt",
        "1e-3",
        "--t-end",
        "30",
        "--controller",
        "swing-up",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("balancing since t = "), "{err}");
    let limit = default_torque_limit(&Conventional::new()).unwrap();
    let line = err
        .lines()
        .find(|l| l.starts_with("largest |u| applied: "))
        .expect("the summary reports the largest input");
    let largest: f64 = line["largest |u| applied: ".len()..]
        .trim_end_matches(" (N·m or V)")
        .parse()
        .unwrap();
    assert!(largest <= limit + 5e-7, "{largest} > {limit}");
    let rows = rows(&out);
    let worst = rows
        .iter()
        .filter(|r| r[0] >= 27.0)
        .map(|r| r[4].clamp(-1.0, 1.0).acos())
        .fold(0.0, f64::max);
    assert!(worst < 8f64.to_radians(), "tilt {worst} over the last 3 s");
    assert!(rows[0][4] < -0.99, "it started hanging");
}

#[test]
fn simulate_controller_errors() {
    let base = [
        "simulate",
        "conventional",
        "--q0",
        "1,0,0,1",
        "--qdot0",
        "0,0,0,0",
        "--dt",
        "1e-3",
        "--steps",
        "10",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let run = |extra: &[&str], code: i32, needle: &str| {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_error(&args, code, needle);
    };
    run(&["--u-max", "1"], 2, "--u-max needs --controller");
    run(&["--q", "1,1,1,1"], 2, "--q needs --controller");
    run(
        &["--controller", "lqr", "--u", "0.1"],
        2,
        "--u gives constant torques",
    );
    run(
        &["--controller", "lqr", "--u-max", "0"],
        2,
        "must be positive",
    );
    run(
        &["--controller", "lqr", "--u-max", "1,2"],
        2,
        "--u-max has 2 values",
    );
    run(&["--controller", "pid"], 2, "pid");
    // Hanging is outside the LQR's chart: the run stops at once, saying why.
    let o = furuta(&[
        "simulate",
        "conventional",
        "--q0",
        "1,0,0,-1",
        "--qdot0",
        "0,0,0,0",
        "--dt",
        "1e-3",
        "--steps",
        "10",
        "--controller",
        "lqr",
        "--out",
        temp("x.csv").to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("outside the chart"), "{err}");
    assert_error(
        &[
            "simulate",
            "modified-2dof",
            "--q0",
            "1,0,0,1",
            "--qdot0",
            "0,0,0,0",
            "--dt",
            "1e-3",
            "--steps",
            "10",
            "--controller",
            "swing-up",
        ],
        1,
        "not stabilizable",
    );
}

#[test]
fn basin_is_the_same_on_one_and_two_threads() {
    let (one, two) = (temp("b1.csv"), temp("b2.csv"));
    let png = temp("basin.png");
    for (threads, out) in [("1", &one), ("2", &two)] {
        let mut args = vec![
            "basin",
            "conventional",
            "--controller",
            "lqr",
            "--grid",
            "8",
            "--t-end",
            "4",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ];
        if threads == "1" {
            args.extend(["--plot", png.to_str().unwrap()]);
        }
        let o = furuta(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let a = std::fs::read_to_string(&one).unwrap();
    assert_eq!(a, std::fs::read_to_string(&two).unwrap());
    let lines: Vec<&str> = a.lines().collect();
    assert_eq!(lines[0], "xi21,xi21_dot,caught,t_settle");
    assert_eq!(lines.len(), 65);
    // The grid spans the default ranges; the upright state at rest is caught at once, the
    // corners (fast and far) are not.
    let cells: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    assert_eq!((cells[0][0], cells[0][1]), ("-0.9", "-5.0"));
    assert_eq!((cells[63][0], cells[63][1]), ("0.9", "5.0"));
    assert_eq!(cells[0][2], "0");
    assert!(cells.iter().any(|c| c[2] == "1"));
    for c in &cells {
        assert_eq!(c[3].is_empty(), c[2] == "0");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn basin_errors() {
    let b = [
        "basin",
        "conventional",
        "--controller",
        "lqr",
        "--grid",
        "3",
    ];
    let run = |extra: &[&str], code: i32, needle: &str| {
        let args: Vec<&str> = b.iter().chain(extra).copied().collect();
        assert_error(&args, code, needle);
    };
    run(&["--over", "xi21"], 2, "--over xi21");
    run(&["--over", "xi99,xi21"], 2, "no entry 'xi99'");
    run(&["--range", "1,0,0,1"], 2, "--range");
    run(&["--range", "-1.5,1.5,-1,1"], 2, "sine of an angle");
    run(&["--threads", "0"], 2, "--threads 0");
    run(&["--settle", "0"], 2, "--settle 0");
    run(&["--settle", "nan"], 2, "--settle NaN");
    run(&["--t-end", "-1"], 2, "--t-end");
    run(&["--plot", "basin.jpg"], 2, ".png or .svg");
    assert_error(&["basin", "conventional", "--grid", "3"], 2, "--controller");
    assert_error(
        &[
            "basin",
            "modified-2dof",
            "--controller",
            "lqr",
            "--grid",
            "3",
        ],
        1,
        "not stabilizable",
    );
}

#[test]
fn the_default_limit_of_a_motor_input_is_a_voltage() {
    // The lab pendulum's input is a voltage: its default limit is the voltage whose stall torque
    // kt V / Rm is the potential-energy gap, not that gap read as volts.
    let m = furuta::models::Lab::default();
    let torque = default_torque_limit(&m).unwrap();
    let volts = torque * m.Rm / m.kt;
    let o = furuta(&[
        "simulate",
        "lab",
        "--q0",
        "1,0,0.0998334,0.9950042",
        "--qdot0",
        "0,0,0,0",
        "--dt",
        "0.001",
        "--steps",
        "2000",
        "--controller",
        "lqr",
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!("torque limit {volts:.6} (N·m")),
        "{err}"
    );
}

/// The rows of a run's CSV with its header.
fn table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let header = text.lines().next().unwrap().split(',').map(String::from);
    (header.collect(), rows(path))
}

/// `balancing since t = T s (N mode switches)` of a swing-up summary.
fn balancing_since(err: &str) -> (f64, usize) {
    let line = err
        .lines()
        .find(|l| l.starts_with("balancing since t = "))
        .unwrap_or_else(|| panic!("not balancing: {err}"));
    let rest = &line["balancing since t = ".len()..];
    let (t, rest) = rest.split_once(" s (").unwrap();
    let switches = rest.split_once(' ').unwrap().0;
    (t.parse().unwrap(), switches.parse().unwrap())
}

#[test]
fn the_lab_rig_is_swung_up_from_encoders_at_500_hz() {
    // The issue's light-damping goal through the command line: 10 V, 500 Hz, 2048-count encoders,
    // the state from the extended Kalman filter (the default observer).
    let out = temp("lab-digital.csv");
    let a: f64 = 0.05;
    let q0 = format!("1,0,{},{}", a.sin(), -a.cos());
    let o = furuta(&[
        "simulate",
        "lab",
        "--params",
        "b1=2.7e-4,b2=5e-5",
        "--q0",
        &q0,
        "--qdot0",
        "0,0,0,0",
        "--integrator",
        "rk4",
        "--dt",
        "5e-4",
        "--t-end",
        "8",
        "--controller",
        "swing-up",
        "--u-max",
        "10",
        "--rate",
        "500",
        "--encoder-counts",
        "2048",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("sampled at 500 Hz (zero-order hold), reading 2048-count encoders"),
        "{err}"
    );
    assert!(err.contains("Kalman"), "{err}");
    let (since, switches) = balancing_since(&err);
    assert!(
        since <= 6.0 && switches <= 3,
        "{since} s, {switches} switches"
    );
    let (header, rows) = table(&out);
    let vertical = header.iter().position(|h| h == "q2_2").unwrap();
    let volts = header
        .iter()
        .position(|h| h == "V")
        .expect("an input column V");
    let tilt = |r: &Vec<f64>| (r[vertical].clamp(-1.0, 1.0)).acos();
    let worst = rows
        .iter()
        .filter(|r| r[0] >= 6.0)
        .map(tilt)
        .fold(0.0, f64::max);
    assert!(worst <= 0.01, "tilt {worst} after 6 s");
    let largest = rows.iter().map(|r| r[volts].abs()).fold(0.0, f64::max);
    assert!(
        largest <= 10.0 + 1e-12 && largest > 9.0,
        "largest |V| {largest}"
    );
    // Held between samples: the input changes only at multiples of 2 ms.
    for w in rows.windows(2) {
        if w[1][volts] != w[0][volts] {
            let k = w[1][0] / 2e-3;
            assert!(
                (k - k.round()).abs() < 1e-6,
                "the input changed at t = {}",
                w[1][0]
            );
        }
    }
}

#[test]
fn a_sampled_lqr_with_a_delay_balances_from_encoders() {
    // The LQR designed in discrete time for 200 Hz, one sample of delay, 4096-count encoders
    // through the filtered difference; from a 0.3 rad tilt.
    let out = temp("dlqr.csv");
    let t: f64 = 0.3;
    let q0 = format!("1,0,{},{}", t.sin(), t.cos());
    for observer in ["kalman", "difference"] {
        let o = furuta(&[
            "simulate",
            "conventional",
            "--q0",
            &q0,
            "--qdot0",
            "0,0,0,0",
            "--integrator",
            "rk4",
            "--dt",
            "1e-3",
            "--t-end",
            "10",
            "--controller",
            "lqr",
            "--rate",
            "200",
            "--delay",
            "--encoder-counts",
            "4096",
            "--observer",
            observer,
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = stderr(&o);
        assert!(o.status.success(), "{err}");
        assert!(err.contains("discrete"), "{err}");
        assert!(
            err.contains("sampled at 200 Hz (zero-order hold, one-sample delay)"),
            "{err}"
        );
        let rows = rows(&out);
        let tilt = |r: &Vec<f64>| r[4].clamp(-1.0, 1.0).acos();
        let last = rows
            .iter()
            .filter(|r| r[0] >= 8.0)
            .map(tilt)
            .fold(0.0, f64::max);
        assert!(last < 5e-3, "{observer}: tilt {last} over the last 2 s");
        assert!(rows.iter().all(|r| tilt(r) < 0.6), "{observer}: it fell");
    }
}

#[test]
fn digital_loop_flag_errors() {
    let base = [
        "simulate",
        "conventional",
        "--q0",
        "1,0,0,1",
        "--qdot0",
        "0,0,0,0",
        "--integrator",
        "rk4",
        "--dt",
        "1e-3",
        "--steps",
        "10",
    ];
    let run = |extra: &[&str], needle: &str| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        assert_error(&args, 2, needle);
    };
    let lqr = ["--controller", "lqr"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        lqr.iter().chain(extra).copied().collect()
    };
    run(
        &with(&["--rate", "0"]),
        "--rate 0: the sample rate must be positive",
    );
    run(&with(&["--rate", "-500"]), "--rate -500");
    run(&with(&["--rate", "inf"]), "positive and finite");
    run(&with(&["--rate", "300"]), "whole number of steps of --dt");
    run(
        &with(&["--rate", "500", "--encoder-counts", "3"]),
        "--encoder-counts 3: an encoder needs at least 4 counts",
    );
    run(
        &with(&["--rate", "500", "--encoder-counts", "-2048"]),
        "--encoder-counts -2048",
    );
    run(
        &with(&["--encoder-counts", "2048"]),
        "--encoder-counts needs --rate",
    );
    run(&with(&["--delay"]), "--delay needs --rate");
    run(&["--rate", "500", "--delay"], "--delay needs --controller");
    run(&["--rate", "500"], "--rate needs --controller");
    run(
        &with(&["--rate", "500", "--observer", "kalman"]),
        "--observer needs --encoder-counts",
    );
    run(
        &with(&[
            "--rate",
            "500",
            "--encoder-counts",
            "2048",
            "--q-noise",
            "-1",
        ]),
        "--q-noise -1: the process noise density must be finite and >= 0",
    );
    run(
        &with(&[
            "--rate",
            "500",
            "--encoder-counts",
            "2048",
            "--observer",
            "difference",
            "--q-noise",
            "1",
        ]),
        "--observer difference takes none",
    );
    run(
        &with(&[
            "--rate",
            "500",
            "--encoder-counts",
            "2048",
            "--observer",
            "luenberger",
        ]),
        "luenberger",
    );
    // An adaptive integrator has no fixed sample instants.
    let adaptive: Vec<&str> = [
        "simulate",
        "conventional",
        "--q0",
        "1,0,0,1",
        "--qdot0",
        "0,0,0,0",
        "--integrator",
        "dopri",
        "--dt",
        "1e-3",
        "--steps",
        "10",
        "--controller",
        "lqr",
        "--rate",
        "500",
    ]
    .to_vec();
    assert_error(&adaptive, 2, "fixed-step integrator");
    // The same checks in basin.
    let basin = ["basin", "lab", "--controller", "lqr", "--grid", "3"];
    let run = |extra: &[&str], needle: &str| {
        let args: Vec<&str> = basin.iter().chain(extra).copied().collect();
        assert_error(&args, 2, needle);
    };
    run(&["--rate", "0"], "--rate 0");
    run(&["--rate", "300"], "whole number of steps of --dt");
    run(
        &["--rate", "500", "--encoder-counts", "2"],
        "--encoder-counts 2",
    );
    run(
        &["--encoder-counts", "2048"],
        "--encoder-counts needs --rate",
    );
}

#[test]
fn the_basin_of_the_sampled_lab_loop() {
    // The lab rig's LQR at 500 Hz from 2048-count encoders, against the continuous one from exact
    // states: the sampled loop catches the upright state and a neighbourhood, and the continuous
    // loop catches at least every cell the sampled one does on this small grid minus a few on the
    // edge (sampling and quantization shrink the basin; they do not grow it much).
    let (sampled, exact) = (temp("lab-basin-digital.csv"), temp("lab-basin-exact.csv"));
    let common = [
        "basin",
        "lab",
        "--controller",
        "lqr",
        "--params",
        "b1=2.7e-4,b2=5e-5",
        "--u-max",
        "10",
        "--grid",
        "5",
        "--range",
        "-0.3,0.3,-3,3",
        "--t-end",
        "10",
        "--dt",
        "5e-4",
        // The encoder loop settles to a quantization limit cycle (arm rate up to about 0.05 rad/s),
        // not to zero.
        "--settle",
        "0.05",
    ];
    let digital = ["--rate", "500", "--encoder-counts", "2048"];
    for (out, extra) in [(&sampled, &digital[..]), (&exact, &[][..])] {
        let mut args: Vec<&str> = common.to_vec();
        args.extend(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        let o = furuta(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        if !extra.is_empty() {
            assert!(stderr(&o).contains("500 Hz"), "{}", stderr(&o));
        }
    }
    let caught = |p: &std::path::Path| -> Vec<bool> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap() == "1")
            .collect()
    };
    let (s, e) = (caught(&sampled), caught(&exact));
    assert_eq!(s.len(), 25);
    assert!(s[12], "the centre (upright at rest) is caught");
    let only_sampled = s.iter().zip(&e).filter(|(s, e)| **s && !**e).count();
    assert!(
        only_sampled <= 2,
        "{only_sampled} cells caught only sampled"
    );
    assert!(s.iter().filter(|c| **c).count() >= 3, "{s:?}");
}
