//! Drives the built `furuta` binary: every subcommand and every class of error.

use std::io::{Read, Write};
use std::process::{Command, Output, Stdio};

use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::SVector;
use furuta::Model;
use serde_json::{json, Value};

const BIN: &str = env!("CARGO_BIN_EXE_furuta");

/// Runs the binary with `args`, feeding `stdin`.
fn furuta(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the furuta binary starts");
    let mut input = child.stdin.take().expect("stdin is piped");
    let text = stdin.to_string();
    let writer = std::thread::spawn(move || {
        // The binary may stop reading early (usage errors); a broken pipe here is fine.
        let _ = input.write_all(text.as_bytes());
    });
    let out = child.wait_with_output().expect("the furuta binary runs");
    writer.join().expect("the stdin writer finishes");
    out
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// Asserts a human mistake: exit status 2 and exactly one line on stderr, naming `needle`.
fn assert_usage_error(args: &[&str], needle: &str) {
    let o = furuta(args, "");
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?}: status {:?}, stderr {err}",
        o.status
    );
    assert_eq!(
        err.lines().count(),
        1,
        "{args:?}: stderr is not one line: {err:?}"
    );
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: {err:?} does not name {needle:?}"
    );
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

// ----------------------------------------------------------------------------------------------
// list, show, demo

#[test]
fn list_prints_one_line_per_model_with_dof_matching_the_manifold() {
    let o = furuta(&["list"], "");
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 4, "{out}");
    let mut names = Vec::new();
    for line in &lines {
        let fields: Vec<&str> = line.split('\t').collect();
        assert_eq!(fields.len(), 4, "{line:?}");
        let dof: usize = fields[1].parse().expect("dof is a number");
        // S1 has dimension 1, S2 dimension 2.
        let from_manifold: usize = fields[2]
            .split('x')
            .map(|m| match m {
                "S1" => 1,
                "S2" => 2,
                other => panic!("unknown manifold {other:?} in {line:?}"),
            })
            .sum();
        assert_eq!(dof, from_manifold, "{line:?}");
        assert!(!fields[3].trim().is_empty(), "{line:?}");
        names.push(fields[0]);
    }
    // One line per model of the registry, in its order.
    let registry: Vec<&str> = furuta::models::MODELS.iter().map(|e| e.name).collect();
    assert_eq!(names, registry);
    assert_eq!(
        &names[..4],
        ["conventional", "modified-2dof", "modified-3dof", "lab"]
    );
    assert!(lines[2].contains("S1xS2"));
}

/// Checks `show` in every format for one model.
fn check_show<M: Model<NQ, NU>, const NQ: usize, const NU: usize>(name: &str, type_name: &str) {
    let text = stdout(&furuta(&["show", name], ""));
    assert!(
        text.starts_with(&format!("model {type_name} on")),
        "{name}: {}",
        &text[..80.min(text.len())]
    );
    for heading in [
        "T = ", "U = ", "m_1_1 = ", "EL_1:", "EL_2:", "q1'' = ", "A w = c",
    ] {
        assert!(text.contains(heading), "{name} text lacks {heading:?}");
    }
    assert_eq!(text.trim_end(), M::DERIVED_TEXT.trim_end());
    assert_eq!(
        stdout(&furuta(&["show", name, "--format", "text"], "")),
        text
    );

    let latex = stdout(&furuta(&["show", name, "--format", "latex"], ""));
    assert!(latex.starts_with("\\begin{aligned}"), "{name}: {latex}");
    assert!(latex.trim_end().ends_with("\\end{aligned}"), "{name}");
    for heading in ["T &=", "U &=", "m_{11} &=", "\\ddot{q}_{1} &="] {
        assert!(latex.contains(heading), "{name} latex lacks {heading:?}");
    }
    assert_eq!(latex.trim_end(), M::DERIVED_LATEX.trim_end());

    let rust = stdout(&furuta(&["show", name, "--format", "rust"], ""));
    for heading in [
        "impl<Scalar",
        &format!("{type_name}<Scalar>"),
        "pub fn forward_dynamics(",
        "pub fn residual(",
        "pub fn mass_matrix(",
    ] {
        assert!(rust.contains(heading), "{name} rust lacks {heading:?}");
    }
    assert_eq!(
        rust.trim_end(),
        furuta_codegen::emit::pretty_source(M::GENERATED_RUST).trim_end()
    );
}

#[test]
fn show_prints_text_latex_and_rust_of_each_model() {
    check_show::<Conventional, 4, 1>("conventional", "Conventional");
    check_show::<Modified2Dof, 4, 1>("modified-2dof", "Modified2Dof");
    check_show::<Modified3Dof, 5, 1>("modified-3dof", "Modified3Dof");
}

#[test]
fn demo_and_no_subcommand_print_the_conventional_equations() {
    let demo = furuta(&["demo"], "");
    assert!(demo.status.success(), "{}", stderr(&demo));
    let bare = furuta(&[], "");
    assert!(bare.status.success(), "{}", stderr(&bare));
    // Equal but for the line that reports the wall-clock time of the simulation.
    let untimed = |o: &Output| -> String {
        stdout(o)
            .lines()
            .filter(|l| !l.contains("steps/s"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(untimed(&demo), untimed(&bare));
    let out = stdout(&demo);
    assert!(out.contains(Conventional::<f64>::DERIVED_TEXT.trim_end()));
    assert!(out.contains(Conventional::<f64>::DESCRIPTION));

    // The brief simulation: the pendulum released from the horizontal with the arm at rest. The
    // energy error of the variational integrator is small against the kinetic energy exchanged,
    // and the links stay unit to round-off.
    let number_after = |key: &str| -> f64 {
        let i = out
            .find(key)
            .unwrap_or_else(|| panic!("no {key:?} in {out}"))
            + key.len();
        let rest = out[i..].trim_start();
        let end = rest
            .find(|c: char| c.is_whitespace() || c == ',' || c == ')')
            .unwrap();
        rest[..end]
            .parse()
            .unwrap_or_else(|_| panic!("{:?}", &rest[..end]))
    };
    let energy_error = number_after("max |E - E(0)| =");
    let kinetic = number_after("largest kinetic energy");
    assert!(kinetic > 0.1, "{kinetic}");
    assert!(energy_error < 1e-4 * kinetic, "{energy_error} vs {kinetic}");
    assert!(number_after("max ||q_i| - 1| =") < 1e-14);
    // The printed final configuration is that of the same run made here through the library.
    let model = Conventional::default();
    let s0 = furuta::state::State::for_model(
        &model,
        SVector::from([1.0, 0.0, 1.0, 0.0]),
        SVector::zeros(),
    )
    .unwrap();
    use furuta::integrate::FixedStep;
    let run = furuta::integrate::Lgvi::new(1e-3)
        .integrate_steps(
            &model,
            &s0,
            0.0,
            5000,
            furuta::integrate::zero_input,
            |_, _| {},
        )
        .unwrap();
    let q = run.state.q();
    let printed = format!(
        "q(5) = [{:.6}, {:.6}, {:.6}, {:.6}]",
        q[0], q[1], q[2], q[3]
    );
    assert!(out.contains(&printed), "{printed} not in {out}");
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["list", "show", "eval", "demo", "simulate"] {
        let o = furuta(&[sub, "--help"], "");
        assert!(o.status.success(), "{sub} --help: {}", stderr(&o));
        let out = stdout(&o);
        assert!(
            out.contains(&format!("Usage: furuta {sub}")),
            "{sub}: {out}"
        );
    }
    let o = furuta(&["--help"], "");
    assert!(o.status.success());
    for sub in ["list", "show", "eval", "demo", "simulate"] {
        assert!(stdout(&o).contains(sub), "top-level help lacks {sub}");
    }
}

#[test]
fn human_mistakes_get_one_line_and_status_2() {
    assert_usage_error(&["show", "furutta"], "unknown model 'furutta'");
    assert_usage_error(&["eval", "pendulum"], "unknown model 'pendulum'");
    assert_usage_error(&["show"], "<MODEL>");
    assert_usage_error(&["show", "conventional", "--format", "pdf"], "'pdf'");
    assert_usage_error(&["show", "conventional", "--forma", "latex"], "--forma");
    assert_usage_error(&["list", "--verbose"], "--verbose");
    assert_usage_error(&["frobnicate"], "frobnicate");
}

#[test]
fn a_closed_stdout_is_not_a_panic() {
    for args in [
        &["show", "modified-3dof", "--format", "rust"] as &[&str],
        &["demo"],
        &["list"],
        &[
            "simulate",
            "conventional",
            "--q0",
            "1,0,0,-1",
            "--qdot0",
            "0,1,0,0",
            "--dt",
            "0.001",
            "--steps",
            "20000",
            "--integrator",
            "rk4",
        ],
    ] {
        let mut child = Command::new(BIN)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(status.success(), "{args:?}: {status:?} {err}");
    }
}

// ----------------------------------------------------------------------------------------------
// eval

/// The seeded generator of the tests and benchmarks (`rand`'s ChaCha8), drawing uniform reals.
struct Rng(rand::rngs::ChaCha8Rng);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(rand::SeedableRng::seed_from_u64(seed))
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * rand::RngExt::random::<f64>(&mut self.0)
    }
}

/// A random point of the chain's manifold and a random tangent velocity, ambient, link by link.
fn random_state(rng: &mut Rng, manifolds: &[furuta::Manifold]) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for m in manifolds {
        match m {
            furuta::Manifold::S1 => {
                let a = rng.uniform(-3.2, 3.2);
                let w = rng.uniform(-3.0, 3.0);
                q.extend([a.cos(), a.sin()]);
                qd.extend([-w * a.sin(), w * a.cos()]);
            }
            furuta::Manifold::S2 => {
                let th = rng.uniform(0.0, std::f64::consts::PI);
                let ph = rng.uniform(-3.2, 3.2);
                let p = [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()];
                let w = [
                    rng.uniform(-2.0, 2.0),
                    rng.uniform(-2.0, 2.0),
                    rng.uniform(-2.0, 2.0),
                ];
                q.extend(p);
                qd.extend([
                    w[1] * p[2] - w[2] * p[1],
                    w[2] * p[0] - w[0] * p[2],
                    w[0] * p[1] - w[1] * p[0],
                ]);
            }
        }
    }
    (q, qd)
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

/// Random states with random parameters and torques; the binary's answers must equal the
/// library's `forward_dynamics` and `energy` computed here.
fn check_eval<M, const NQ: usize, const NU: usize>(name: &str, seed: u64)
where
    M: Model<NQ, NU, Scalar = f64> + Default,
{
    let mut rng = Rng::new(seed);
    let mut lines = String::new();
    let mut expected = Vec::new();
    for k in 0..25 {
        let (q, qd) = random_state(&mut rng, M::MANIFOLDS);
        let u: Vec<f64> = (0..NU).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let mut model = M::default();
        let mut params = serde_json::Map::new();
        // Every other line changes some parameters; the rest keep the defaults.
        if k % 2 == 1 {
            for (i, p) in M::PARAMETERS.iter().enumerate() {
                if rng.uniform(0.0, 1.0) < 0.6 {
                    let v = p.default * rng.uniform(0.5, 2.0);
                    params.insert(p.name.to_string(), json!(v));
                    assert!(model.set_parameter(i, v));
                }
            }
        }
        let line = json!({"q": q, "qdot": qd, "u": u, "params": params});
        lines.push_str(&line.to_string());
        lines.push('\n');
        if k == 3 {
            lines.push_str("\n   \n"); // empty lines are skipped
        }
        let qv = SVector::<f64, NQ>::from_column_slice(&q);
        let qdv = SVector::<f64, NQ>::from_column_slice(&qd);
        let uv = SVector::<f64, NU>::from_column_slice(&u);
        expected.push((
            model.forward_dynamics(&qv, &qdv, &uv),
            model.energy(&qv, &qdv),
        ));
    }
    let o = furuta(&["eval", name], &lines);
    assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let out = stdout(&o);
    let answers: Vec<&str> = out.lines().collect();
    assert_eq!(answers.len(), expected.len(), "{name}: {out}");
    for (answer, (qdd, e)) in answers.iter().zip(&expected) {
        let v: Value = serde_json::from_str(answer).expect("an answer is JSON");
        let got = floats(&v["qddot"]);
        assert_eq!(got.len(), NQ);
        for (g, w) in got.iter().zip(qdd.iter()) {
            assert!(close(*g, *w), "{name}: qddot {got:?} vs {qdd:?}");
        }
        let ge = v["energy"].as_f64().expect("energy is a number");
        assert!(close(ge, *e), "{name}: energy {ge} vs {e}");
    }
}

#[test]
fn eval_answers_equal_the_library() {
    check_eval::<Conventional, 4, 1>("conventional", 1);
    check_eval::<Modified2Dof, 4, 1>("modified-2dof", 2);
    check_eval::<Modified3Dof, 5, 1>("modified-3dof", 3);
}

#[test]
fn eval_defaults_parameters_it_is_not_given() {
    let q = [0.6, 0.8, 0.0, 0.0, -1.0];
    let qd = [-0.8, 0.6, 0.5, -0.3, 0.0];
    let line = json!({"q": q, "qdot": qd, "u": [0.25], "params": {"L2": 0.4}}).to_string();
    let o = furuta(&["eval", "modified-3dof"], &format!("{line}\n"));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    let model = Modified3Dof {
        L2: 0.4,
        ..Modified3Dof::default()
    };
    let (q, qd) = (SVector::from(q), SVector::from(qd));
    let u = SVector::<f64, 1>::new(0.25);
    let qdd = model.forward_dynamics(&q, &qd, &u);
    for (g, w) in floats(&v["qddot"]).iter().zip(qdd.iter()) {
        assert!(close(*g, *w));
    }
    assert!(close(v["energy"].as_f64().unwrap(), model.energy(&q, &qd)));
}

/// One tangency rule: `eval` and `simulate` accept exactly the states the library accepts
/// (`State::for_model`), including fast ones whose normal component is round-off relative to
/// their speed, which an absolute bound would refuse.
#[test]
fn eval_and_simulate_accept_the_states_the_library_accepts() {
    let q = [1.0, 0.0, 0.0, -1.0];
    // (qdot, whether its normal component is within 1e-9 · max(1, |qdot link 1|))
    let cases: [([f64; 4], bool); 4] = [
        ([1e-7, 1e4, 0.0, 0.0], true),
        ([5e-6, 1e4, 0.0, 0.0], true),
        ([2e-5, 1e4, 0.0, 0.0], false),
        ([1e-7, 1.0, 0.0, 0.0], false),
    ];
    for (qd, tangent) in cases {
        let library = furuta::state::State::for_model(
            &Conventional::<f64>::default(),
            SVector::from(q),
            SVector::from(qd),
        )
        .is_ok();
        assert_eq!(library, tangent, "{qd:?}");
        let line = json!({"q": q, "qdot": qd, "u": [0.0]}).to_string();
        let o = furuta(&["eval", "conventional"], &format!("{line}\n"));
        assert_eq!(o.status.success(), library, "eval {qd:?}: {}", stdout(&o));
        if !library {
            assert!(stdout(&o).contains("is not tangent"), "{}", stdout(&o));
        }
        let qd0: Vec<String> = qd.iter().map(|x| x.to_string()).collect();
        let o = simulate(&[
            "conventional",
            "--q0",
            "1,0,0,-1",
            "--qdot0",
            &qd0.join(","),
            "--dt",
            "1e-7",
            "--steps",
            "1",
        ]);
        assert!(o.status.success(), "simulate {qd:?}: {}", stderr(&o));
        // Within the projectable band, a state the library refuses is projected with a note.
        assert_eq!(
            !stderr(&o).contains("had a normal component"),
            library,
            "simulate {qd:?}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn eval_reports_each_invalid_line_and_goes_on() {
    let valid = r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0.5]}"#;
    // (line, what the error must name)
    let bad: &[(&str, &str)] = &[
        ("{\"q\": [1, 0, 0, -1], \"qdot\": ", "invalid JSON"),
        ("not json at all", "invalid JSON"),
        ("[1, 0, 0, -1]", "expected an object"),
        (
            r#"{"q": [1, 0, 0, -1], "qd": [0, 1, 0, 0], "u": [0]}"#,
            "unknown field 'qd'",
        ),
        (r#"{"qdot": [0, 1, 0, 0], "u": [0]}"#, "q is missing"),
        (
            r#"{"q": [1, 0, 0], "qdot": [0, 1, 0, 0], "u": [0]}"#,
            "q has 3 components",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0, 0], "u": [0]}"#,
            "qdot has 5 components",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0, 1]}"#,
            "u has 2 components",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0]}"#,
            "u is missing",
        ),
        (
            r#"{"q": [1, 0, 0, -1.000001], "qdot": [0, 1, 0, 0], "u": [0]}"#,
            "q link 2 (S1) = [0, -1.000001] has length 1.000001",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0.001, 1, 0, 0], "u": [0]}"#,
            "qdot link 1 = [0.001, 1] is not tangent",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0], "params": {"m3": 1}}"#,
            "unknown parameter 'm3'",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0], "params": {"m2": 0}}"#,
            "m2 = 0 is not a valid mass",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0], "params": {"L1": -0.3}}"#,
            "L1 = -0.3 is not a valid length",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0], "params": {"g": "9.81"}}"#,
            "g = \"9.81\" is not a number",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1e999, 0, 0], "u": [0]}"#,
            "number out of range",
        ),
        (
            r#"{"q": [1, 0, 0, null], "qdot": [0, 1, 0, 0], "u": [0]}"#,
            "q[3] = null is not a number",
        ),
        (
            r#"{"q": [1, 0, 0, -1], "qdot": [0, 1e200, 0, 0], "u": [0]}"#,
            "not finite",
        ),
    ];
    let mut input = String::new();
    for (line, _) in bad {
        input.push_str(line);
        input.push('\n');
        input.push_str(valid);
        input.push('\n');
    }
    let o = furuta(&["eval", "conventional"], &input);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("{} of {} lines", bad.len(), 2 * bad.len())));
    let out = stdout(&o);
    let answers: Vec<&str> = out.lines().collect();
    assert_eq!(answers.len(), 2 * bad.len(), "{out}");

    let model = Conventional::default();
    let q = SVector::from([1.0, 0.0, 0.0, -1.0]);
    let qd = SVector::from([0.0, 1.0, 0.0, 0.0]);
    let qdd = model.forward_dynamics(&q, &qd, &SVector::from([0.5]));
    for (i, (line, needle)) in bad.iter().enumerate() {
        let err: Value = serde_json::from_str(answers[2 * i]).expect("an error line is JSON");
        let msg = err["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error for {line}"));
        assert!(msg.starts_with(&format!("line {}: ", 2 * i + 1)), "{msg}");
        assert!(
            msg.contains(needle),
            "{line}: {msg:?} does not name {needle:?}"
        );
        let ok: Value = serde_json::from_str(answers[2 * i + 1]).expect("an answer is JSON");
        assert!(
            ok.get("error").is_none(),
            "the line after {line} failed: {ok}"
        );
        for (g, w) in floats(&ok["qddot"]).iter().zip(qdd.iter()) {
            assert!(close(*g, *w));
        }
    }
}

#[test]
fn eval_stops_quietly_when_stdout_closes() {
    let valid = r#"{"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0.5]}"#;
    let mut child = Command::new(BIN)
        .args(["eval", "conventional"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut input = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        for _ in 0..20_000 {
            if writeln!(input, "{valid}").is_err() {
                break;
            }
        }
    });
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    writer.join().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(status.success(), "{status:?} {err}");
}

// ----------------------------------------------------------------------------------------------
// simulate

/// A scratch directory for one test's files, removed when dropped.
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn join(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(test: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("furuta-cli-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// The header and rows of a CSV file.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("the CSV exists");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(String::from)
        .collect::<Vec<_>>();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| {
                    x.parse::<f64>()
                        .unwrap_or_else(|_| panic!("{x:?} in {l:?}"))
                })
                .collect::<Vec<_>>()
        })
        .collect::<Vec<_>>();
    for r in &rows {
        assert_eq!(r.len(), header.len());
    }
    (header, rows)
}

const Q0: &str = "1,0,0.6,0.8";
const QDOT0: &str = "0,1,0,0";

fn simulate(args: &[&str]) -> Output {
    let mut all = vec!["simulate"];
    all.extend_from_slice(args);
    furuta(&all, "")
}

#[test]
fn simulate_writes_the_csv_header_and_one_row_per_step() {
    let dir = scratch("rows");
    let csv = dir.join("run.csv");
    let o = simulate(&[
        "conventional",
        "--q0",
        Q0,
        "--qdot0",
        QDOT0,
        "--dt",
        "0.01",
        "--steps",
        "95",
        "--integrator",
        "rk4",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
    let (header, rows) = read_csv(&csv);
    assert_eq!(
        header.join(","),
        "t,q1_1,q1_2,q2_1,q2_2,qdot1_1,qdot1_2,qdot2_1,qdot2_2,energy,u"
    );
    assert_eq!(rows.len(), 96);
    assert_eq!(rows[0][..9], [0.0, 1.0, 0.0, 0.6, 0.8, 0.0, 1.0, 0.0, 0.0]);
    for (k, r) in rows.iter().enumerate() {
        assert!(
            (r[0] - k as f64 * 0.01).abs() < 1e-12,
            "t = {} at row {k}",
            r[0]
        );
    }
    // The summary names the run, the energy and constraint errors, and the speed.
    let err = stderr(&o);
    for needle in [
        "conventional: rk4, 95 steps",
        "max |E - E(0)|",
        "max ||q_i| - 1|",
        "steps/s",
    ] {
        assert!(err.contains(needle), "{err}");
    }

    // --every thins the rows and keeps the last; the CSV goes to stdout without --out.
    let o = simulate(&[
        "modified-3dof",
        "--q0",
        "1,0,0.6,0,0.8",
        "--qdot0",
        "0,1,0,1,0",
        "--dt",
        "0.01",
        "--steps",
        "95",
        "--integrator",
        "rk4",
        "--every",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0],
        "t,q1_1,q1_2,q2_1,q2_2,q2_3,qdot1_1,qdot1_2,qdot2_1,qdot2_2,qdot2_3,energy,u"
    );
    let times: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 11, "{times:?}");
    assert!((times[9] - 0.9).abs() < 1e-12 && (times[10] - 0.95).abs() < 1e-12);
}

/// Checks the rows of a run: links unit and velocities tangent, the energy column equal to the
/// library's energy of the row's state, and returns `max |E − E(0)|`.
fn check_rows<M: Model<NQ, NU, Scalar = f64>, const NQ: usize, const NU: usize>(
    model: &M,
    rows: &[Vec<f64>],
) -> f64 {
    let e0 = rows[0][2 * NQ + 1];
    let mut worst = 0.0f64;
    for r in rows {
        let q = SVector::<f64, NQ>::from_column_slice(&r[1..=NQ]);
        let qd = SVector::<f64, NQ>::from_column_slice(&r[NQ + 1..=2 * NQ]);
        let mut o = 0;
        for m in M::MANIFOLDS {
            let n = m.ambient();
            let (qi, qdi) = (q.rows(o, n), qd.rows(o, n));
            assert!((qi.norm() - 1.0).abs() < 1e-12, "|q_i| = {}", qi.norm());
            assert!(
                qi.dot(&qdi).abs() < 1e-12,
                "q_i . qdot_i = {}",
                qi.dot(&qdi)
            );
            o += n;
        }
        let e = r[2 * NQ + 1];
        assert!(close(e, model.energy(&q, &qd)), "energy column {e}");
        worst = worst.max((e - e0).abs());
    }
    worst
}

#[test]
fn simulate_conserves_energy_without_torque() {
    let dir = scratch("energy");
    let model = Conventional::default();
    // (integrator, dt, stated bound on max |E − E(0)| over 2 s [J]; E(0) ≈ 0.21 J)
    let cases = [
        ("lgvi", "0.001", 5e-5),
        ("rk4", "0.001", 1e-8),
        ("dopri", "0.01", 1e-7),
    ];
    let mut finals = Vec::new();
    for (integrator, dt, bound) in cases {
        let csv = dir.join(&format!("{integrator}.csv"));
        let o = simulate(&[
            "conventional",
            "--q0",
            Q0,
            "--qdot0",
            QDOT0,
            "--dt",
            dt,
            "--t-end",
            "2",
            "--integrator",
            integrator,
            "--out",
            csv.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{integrator}: {}", stderr(&o));
        let (_, rows) = read_csv(&csv);
        let last = rows.last().unwrap();
        assert_eq!(last[0], 2.0, "{integrator} ends at t_end");
        let drift = check_rows(&model, &rows);
        assert!(
            drift <= bound,
            "{integrator}: max |E - E0| = {drift:e} > {bound:e}"
        );
        finals.push(last[1..9].to_vec());
    }
    // The three integrators agree on the final state, to LGVI's second-order accuracy.
    for f in &finals[1..] {
        for (a, b) in f.iter().zip(&finals[0]) {
            assert!(
                (a - b).abs() < 1e-3 * (1.0 + b.abs()),
                "{f:?} vs {:?}",
                finals[0]
            );
        }
    }
    for (a, b) in finals[1].iter().zip(&finals[2]) {
        assert!(
            (a - b).abs() < 1e-6 * (1.0 + b.abs()),
            "rk4 {:?} vs dopri {:?}",
            finals[1],
            finals[2]
        );
    }
}

#[test]
fn simulate_with_torque_gains_the_work_it_does() {
    // A constant torque u on the arm does work u Δθ1, Δθ1 the arm's unwrapped angle change.
    let dir = scratch("work");
    let csv = dir.join("work.csv");
    let u = 0.05;
    let o = simulate(&[
        "conventional",
        "--q0",
        Q0,
        "--qdot0",
        QDOT0,
        "--u",
        "0.05",
        "--params",
        "m2=0.15,L1=0.35",
        "--dt",
        "0.01",
        "--t-end",
        "2",
        "--integrator",
        "dopri",
        "--tol",
        "1e-11",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = read_csv(&csv);
    let model = Conventional {
        m2: 0.15,
        L1: 0.35,
        ..Conventional::default()
    };
    check_rows(&model, &rows);
    let mut angle = 0.0;
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        // Signed angle from q1(a) to q1(b).
        angle += (a[1] * b[2] - a[2] * b[1]).atan2(a[1] * b[1] + a[2] * b[2]);
    }
    let de = rows.last().unwrap()[9] - rows[0][9];
    assert!(angle.abs() > 0.5, "the arm turns: {angle}");
    assert!(
        (de - u * angle).abs() < 1e-8,
        "E(T) - E(0) = {de}, u dtheta1 = {}",
        u * angle
    );
}

fn png_size(path: &std::path::Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(std::fs::File::open(path).expect("the PNG exists"));
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a PNG frame");
    let pixels = &buf[..info.buffer_size()];
    let colours: std::collections::HashSet<&[u8]> = pixels.chunks(3).collect();
    (info.width, info.height, colours.len())
}

/// The `width` and `height` attributes of an SVG's root element.
fn svg_size(text: &str) -> (u32, u32) {
    let start = text.find("<svg").expect("an svg element");
    let tag = &text[start..start + text[start..].find('>').unwrap()];
    let attr = |name: &str| -> u32 {
        let key = format!(" {name}=\"");
        let i = tag
            .find(&key)
            .unwrap_or_else(|| panic!("no {name} in {tag}"))
            + key.len();
        tag[i..i + tag[i..].find('"').unwrap()].parse().unwrap()
    };
    (attr("width"), attr("height"))
}

#[test]
fn simulate_plots_png_and_svg_of_the_requested_size() {
    let dir = scratch("plots");
    let png = dir.join("run.png");
    let svg = dir.join("run.svg");
    let o = simulate(&[
        "modified-3dof",
        "--q0",
        "1,0,0.6,0,0.8",
        "--qdot0",
        "0,1,0,1,0",
        "--dt",
        "0.01",
        "--steps",
        "300",
        "--integrator",
        "rk4",
        "--out",
        dir.join("a.csv").to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
        "--plot-size",
        "640x480",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, colours) = png_size(&png);
    assert_eq!((w, h), (640, 480));
    assert!(colours > 5, "the PNG has {colours} colours: nothing drawn?");

    let o = simulate(&[
        "conventional",
        "--q0",
        Q0,
        "--qdot0",
        QDOT0,
        "--dt",
        "0.01",
        "--steps",
        "300",
        "--integrator",
        "rk4",
        "--out",
        dir.join("b.csv").to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(svg_size(&text), (1000, 700), "the default size");
    // One line per component of q and one for the energy error.
    assert!(text.matches("<polyline").count() >= 5, "{}", &text[..200]);
    assert!(text.trim_end().ends_with("</svg>"));
}

#[test]
fn simulate_projects_a_nearly_unit_initial_state_with_a_note() {
    let dir = scratch("project");
    let csv = dir.join("p.csv");
    let o = simulate(&[
        "conventional",
        "--q0",
        "1,0,0.6,0.8001",
        "--qdot0",
        "0,1,0,0",
        "--dt",
        "0.01",
        "--steps",
        "3",
        "--integrator",
        "rk4",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("note: q0 link 2 had length"),
        "{}",
        stderr(&o)
    );
    let (_, rows) = read_csv(&csv);
    let n = (rows[0][3].powi(2) + rows[0][4].powi(2)).sqrt();
    assert!((n - 1.0).abs() < 1e-15);
    assert!((rows[0][4] / rows[0][3] - 0.8001 / 0.6).abs() < 1e-12);
}

#[test]
fn simulate_failures_exit_1() {
    // A step far too large: the implicit step cannot converge.
    let o = simulate(&[
        "conventional",
        "--q0",
        Q0,
        "--qdot0",
        "0,100,0,0",
        "--dt",
        "1",
        "--steps",
        "20",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("lgvi stopped"), "{err}");
    assert!(!err.contains("panicked"));
}

#[test]
fn simulate_human_mistakes_exit_2() {
    let dir = scratch("mistakes");
    let missing_dir = dir.join("no/such/dir/out.csv");
    let base = [
        "--q0", Q0, "--qdot0", QDOT0, "--dt", "0.01", "--steps", "10",
    ];
    let with = |model: &str, extra: &[&str]| -> Vec<String> {
        let mut v = vec!["simulate".to_string(), model.to_string()];
        v.extend(base.iter().map(|s| s.to_string()));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (with("pendulum", &[]), "unknown model 'pendulum'"),
        (with("conventional", &["--integrator", "euler"]), "'euler'"),
        (
            with("conventional", &["--params", "m1"]),
            "'m1' is not NAME=VALUE",
        ),
        (
            with("conventional", &["--params", "m1=heavy"]),
            "'heavy' (for m1) is not a number",
        ),
        (
            with("conventional", &["--params", "m9=1"]),
            "unknown parameter 'm9'",
        ),
        (
            with("conventional", &["--params", "m1=-0.2"]),
            "m1 = -0.2 is not a valid mass",
        ),
        (
            with("conventional", &["--params", "L2=0"]),
            "L2 = 0 is not a valid length",
        ),
        (
            with("conventional", &["--u", "0.1,0.2"]),
            "--u has 2 values",
        ),
        (
            with("conventional", &["--u", "x"]),
            "'x' is not a finite number",
        ),
        (
            with("conventional", &["--out", missing_dir.to_str().unwrap()]),
            "cannot create it",
        ),
        (
            with("conventional", &["--plot", "run.jpg"]),
            "must end in .png or .svg",
        ),
        (
            with("conventional", &["--plot", "run.png", "--plot-size", "big"]),
            "--plot-size big",
        ),
        (with("conventional", &["--t-end", "1"]), "--t-end"),
        (with("conventional", &["--every", "0"]), "--every 0"),
        (with("conventional", &["--stesp", "3"]), "--stesp"),
    ];
    for (args, needle) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_usage_error(&args, needle);
    }
    // Flags with bad values or missing.
    let q = ["--q0", Q0, "--qdot0", QDOT0];
    for (args, needle) in [
        (vec!["--dt", "0", "--steps", "3"], "--dt 0"),
        (vec!["--dt", "-0.1", "--steps", "3"], "--dt -0.1"),
        (vec!["--dt", "fast", "--steps", "3"], "'fast'"),
        (vec!["--dt", "0.01"], "--steps"),
        (vec!["--steps", "3"], "--dt"),
        (vec!["--dt", "0.01", "--steps", "0"], "--steps 0"),
        (vec!["--dt", "0.01", "--t-end", "-2"], "--t-end -2"),
    ] {
        let mut all = vec!["simulate", "conventional"];
        all.extend_from_slice(&q);
        all.extend_from_slice(&args);
        assert_usage_error(&all, needle);
    }
    // Initial states.
    for (q0, qd0, needle) in [
        ("1,0,0.6", QDOT0, "--q0 has 3 components"),
        (Q0, "0,1,0", "--qdot0 has 3 components"),
        ("1,0,0.6,0.9", QDOT0, "link 2 (S1) = [0.6, 0.9] has length"),
        ("1,0,0,0", QDOT0, "link 2 (S1) = [0, 0] has length 0"),
        (Q0, "0.5,1,0,0", "link 1 = [0.5, 1] is not tangent"),
        ("1,0,zero,1", QDOT0, "'zero' is not a finite number"),
        ("1,0,NaN,1", QDOT0, "'NaN' is not a finite number"),
    ] {
        assert_usage_error(
            &[
                "simulate",
                "conventional",
                "--q0",
                q0,
                "--qdot0",
                qd0,
                "--dt",
                "0.01",
                "--steps",
                "3",
            ],
            needle,
        );
    }
}
