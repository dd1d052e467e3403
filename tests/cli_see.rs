//! Drives the built `furuta` binary: `animate`, `simulate --animate`.

use std::path::PathBuf;
use std::process::{Command, Output};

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

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-see-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the scratch directory is created");
    dir
}

/// A usage error: exit status 2 and one `error:` line mentioning `needle`.
fn assert_usage(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
}

/// Writes a short run of the conventional pendulum; returns (dir, csv path).
fn run(name: &str, extra: &[&str]) -> (PathBuf, String) {
    let dir = scratch(name);
    let csv = dir.join("run.csv").display().to_string();
    let mut args = vec![
        "simulate",
        "conventional",
        "--q0",
        "1,0,0.6,-0.8",
        "--qdot0",
        "0,2,0,0",
        "--dt",
        "0.01",
        "--steps",
        "50",
        "--out",
        &csv,
    ];
    args.extend_from_slice(extra);
    let o = furuta(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    (dir, csv)
}

/// `animate` on the CSV writes the same page as `simulate --animate` during the run: the
/// positions come from the model, whichever way the states arrive.
#[test]
fn animate_from_csv_equals_simulate_animate() {
    let dir = scratch("same");
    let during = dir.join("during.html").display().to_string();
    let (dir2, csv) = run("same-run", &["--animate", &during]);
    let after = dir2.join("after.html").display().to_string();
    let o = furuta(&["animate", &csv, "--model", "conventional", "--out", &after]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = std::fs::read_to_string(&during).unwrap();
    let b = std::fs::read_to_string(&after).unwrap();
    assert_eq!(a, b);
    assert!(a.starts_with("<!DOCTYPE html>") && a.contains("\"pendulum_tip\""));
    // 51 states: the data holds 51 times.
    let t = a
        .split("\"t\":[")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap();
    assert_eq!(t.split(',').count(), 51);
}

#[test]
fn animate_with_other_parameters_notes_the_energy_mismatch() {
    let (dir, csv) = run("params", &[]);
    let out = dir.join("p.html").display().to_string();
    let o = furuta(&[
        "animate",
        &csv,
        "--model",
        "conventional",
        "--params",
        "L2=0.4",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("were --params those of the run?"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn animate_usage_errors() {
    let (dir, csv) = run("errors", &[]);
    let out = dir.join("x.html").display().to_string();
    assert_usage(
        &furuta(&["animate", &csv, "--model", "nope", "--out", &out]),
        "unknown model 'nope'",
    );
    assert_usage(
        &furuta(&["animate", &csv, "--model", "conventional", "--out", "x.png"]),
        "must end in .html",
    );
    // A conventional-pendulum CSV lacks the S² link's third component.
    assert_usage(
        &furuta(&["animate", &csv, "--model", "modified-3dof", "--out", &out]),
        "no column 'q2_3'",
    );
    assert_usage(
        &furuta(&[
            "animate",
            "/nonexistent/run.csv",
            "--model",
            "conventional",
            "--out",
            &out,
        ]),
        "cannot read it",
    );
    let bad = dir.join("bad.csv");
    std::fs::write(
        &bad,
        "t,q1_1,q1_2,q2_1,q2_2,qdot1_1,qdot1_2,qdot2_1,qdot2_2\n0,1,0,2,0,0,0,0,0\n",
    )
    .unwrap();
    let bad = bad.display().to_string();
    assert_usage(
        &furuta(&["animate", &bad, "--model", "conventional", "--out", &out]),
        "has length 2",
    );
    assert_usage(
        &furuta(&[
            "animate",
            &csv,
            "--model",
            "conventional",
            "--u",
            "1,2",
            "--out",
            &out,
        ]),
        "--u has 2 values",
    );
}

/// `--plot-kind`: each view has its captions and axes with units (when a font was found), and a
/// line per series.
#[test]
fn plot_kinds_label_their_axes() {
    let cases: [(&str, &[&str], usize); 3] = [
        (
            "joints",
            &[
                "joint angles",
                "angle [rad]",
                "rate [rad/s]",
                "E(t) - E(0) [J]",
            ],
            5,
        ),
        (
            "ambient",
            &["link directions (ambient components)", "E(t) - E(0) [J]"],
            5,
        ),
        (
            "phase",
            &[
                "phase portrait of θ2",
                "θ2 from hanging [rad]",
                "dθ2/dt [rad/s]",
            ],
            1,
        ),
    ];
    for (kind, texts, lines) in cases {
        let dir = scratch(&format!("plot-{kind}"));
        let svg = dir.join("p.svg").display().to_string();
        let (_, _) = run(
            &format!("plot-{kind}-run"),
            &["--plot", &svg, "--plot-kind", kind],
        );
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.matches("<polyline").count() >= lines, "{kind}");
        if !text.contains("<text") {
            continue; // no font on this machine: the plot carries no text (and says so)
        }
        for t in texts {
            assert!(text.contains(t), "{kind}: no '{t}' in the plot");
        }
    }
}

/// `(message, line, column)` of each `error: …` with its location line after it, in rustc's
/// (` --> FILE:L:C`) or codespan's (`┌─ FILE:L:C`) layout.
fn diagnostics(text: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let Some(msg) = l.strip_prefix("error: ") else {
            continue;
        };
        let Some(at) = lines.get(i + 1) else { continue };
        let at = at
            .trim_start()
            .trim_start_matches("-->")
            .trim_start_matches("┌─")
            .trim();
        // FILE:L:C → L:C
        let mut parts = at.rsplitn(3, ':');
        let (c, l) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
        out.push((msg.to_string(), format!("{l}:{c}")));
    }
    out
}

/// Every compile-fail case of `tests/ui` whose errors come from the model compiler gives the same
/// messages at the same lines and columns through `furuta check` (exit status 1).
#[test]
fn check_reports_the_compile_fail_cases_as_the_macro_does() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/ui");
    let mut cases = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for stderr_file in entries
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "stderr"))
    {
        let rs = stderr_file.with_extension("rs");
        let expected_text = std::fs::read_to_string(stderr_file).unwrap();
        // A model file holds one model; a case with several `pendulum!` invocations is the
        // macro's business only.
        let source = std::fs::read_to_string(&rs).unwrap();
        if source.matches("pendulum!").count() > 1 {
            continue;
        }
        // Errors with a rustc code (E0…) come from code using the model, not from the compiler.
        if expected_text.contains("error[E") {
            continue;
        }
        let expected = diagnostics(&expected_text);
        // `check` runs the compiler; `eval` the interpreter, which must refuse the same way.
        for command in ["check", "eval"] {
            let o = furuta_with_input(&[command, rs.to_str().unwrap()], "");
            let got = diagnostics(&stderr(&o));
            assert_eq!(o.status.code(), Some(1), "{}: {}", rs.display(), stderr(&o));
            for e in &expected {
                assert!(
                    got.contains(e),
                    "{command} {}: {e:?} not among {got:?}",
                    rs.display()
                );
            }
        }
        cases += 1;
    }
    assert!(cases >= 20, "only {cases} compile-fail cases checked");
}

/// `furuta new` writes files `furuta check` accepts, for several chains.
#[test]
fn new_skeletons_pass_check() {
    let dir = scratch("new");
    for (i, links) in [
        "S1,S1", "S1", "S2", "S1,S2", "S2,S1", "S1,S1,S1", "S1,S2,S1",
    ]
    .iter()
    .enumerate()
    {
        let file = dir.join(format!("m{i}.rs"));
        let f = file.to_str().unwrap();
        let o = furuta(&["new", &format!("rig-{i}"), "--links", links, "--out", f]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = furuta(&["check", f]);
        assert!(o.status.success(), "{links}: {}", stderr(&o));
        let text = String::from_utf8(o.stdout).unwrap();
        let manifold = links.replace(',', " x ");
        assert!(
            text.contains(&format!("model Rig{i} on {manifold}")),
            "{text}"
        );
    }
    // It does not overwrite a file.
    let f = dir.join("m0.rs");
    assert_usage(
        &furuta(&["new", "x", "--out", f.to_str().unwrap()]),
        "cannot create it",
    );
    assert_usage(&furuta(&["new", "2x"]), "is not a model name");
    assert_usage(
        &furuta(&["new", "x", "--links", "S1,S3"]),
        "'S3' is not S1 or S2",
    );
}

/// `show FILE.rs` derives at run time exactly what the compiled shipped model carries.
#[test]
fn show_file_matches_the_compiled_model() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/modified_3dof.rs");
    for format in ["text", "latex"] {
        let from_file = furuta(&["show", file.to_str().unwrap(), "--format", format]);
        let compiled = furuta(&["show", "modified-3dof", "--format", format]);
        assert!(from_file.status.success(), "{}", stderr(&from_file));
        assert!(from_file.stdout == compiled.stdout, "{format} differs");
    }
    // From a file, `--format rust` is every generated item (the type, its impls).
    let rust = furuta(&["show", file.to_str().unwrap(), "--format", "rust"]);
    let rust = String::from_utf8(rust.stdout).unwrap();
    assert!(rust.contains("pub struct Modified3Dof") && rust.contains("pub fn forward_dynamics"));
    assert_usage(&furuta(&["check", "/nonexistent/m.rs"]), "cannot read it");
    let dir = scratch("nomodel");
    let f = dir.join("empty.rs");
    std::fs::write(&f, "fn main() {}\n").unwrap();
    assert_usage(
        &furuta(&["check", f.to_str().unwrap()]),
        "no `pendulum! { … }` in it",
    );
}

/// `--out run.gif`: an animated GIF in real time, every frame showing the tip.
#[test]
fn animate_writes_a_gif() {
    let (dir, csv) = run("gif", &[]);
    let out = dir.join("run.gif");
    let o = furuta(&[
        "animate",
        &csv,
        "--model",
        "conventional",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(&out).unwrap())
        .unwrap();
    let (mut frames, mut delay) = (0, 0u32);
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (480, 400));
        // The tip's colour (the GIF's palette holds it exactly).
        let tip = frame
            .buffer
            .chunks(4)
            .filter(|p| p[..3] == [214, 39, 40])
            .count();
        assert!(tip > 50, "frame {frames}: {tip} tip pixels");
        delay += u32::from(frame.delay);
        frames += 1;
    }
    // 0.5 s of simulated time at 40 ms a frame, played in real time (delays in 10 ms units).
    assert_eq!(frames, 13);
    assert!((48..=54).contains(&delay), "{delay}");
}

/// `furuta` with `input` on standard input.
fn furuta_with_input(args: &[&str], input: &str) -> Output {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the furuta binary runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("the input is written");
    child.wait_with_output().expect("furuta finishes")
}

/// Every number of a text, in order (JSON lines or CSV rows).
fn numbers_in(text: &str) -> Vec<f64> {
    text.split(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
        .filter_map(|t| t.parse::<f64>().ok())
        .collect()
}

/// Largest `|a − b| / max(1, |b|)`.
fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(1.0))
        .fold(0.0, f64::max)
}

/// `eval FILE.rs` interprets the file and answers as the compiled model does, to round-off,
/// with the file's parameters and its Jacobians; a bad line names the file's own parameters.
#[test]
fn eval_file_answers_like_the_compiled_model() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/lab.rs");
    let f = file.to_str().unwrap();
    let lines = "{\"q\":[1,0,0.6,-0.8],\"qdot\":[0,2,1.6,1.2],\"u\":[3]}\n\
                 {\"q\":[0.6,0.8,0,1],\"qdot\":[-0.8,0.6,-0.5,0],\"u\":[-1],\"params\":{\"b1\":0.01}}\n";
    for extra in [&[][..], &["--jacobian"][..]] {
        let interpreted = furuta_with_input(&[&["eval", f], extra].concat(), lines);
        let compiled = furuta_with_input(&[&["eval", "lab"], extra].concat(), lines);
        assert!(interpreted.status.success(), "{}", stderr(&interpreted));
        assert!(compiled.status.success(), "{}", stderr(&compiled));
        let (a, b) = (
            String::from_utf8(interpreted.stdout).unwrap(),
            String::from_utf8(compiled.stdout).unwrap(),
        );
        assert_eq!(a.lines().count(), 2);
        let (x, y) = (numbers_in(&a), numbers_in(&b));
        assert!(x.len() >= 10, "{a}");
        assert!(largest_difference(&x, &y) <= 1e-12, "{a}\n{b}");
    }
    let bad = furuta_with_input(
        &["eval", f],
        "{\"q\":[1,0,0,-1],\"qdot\":[0,0,0,0],\"u\":[0],\"params\":{\"m9\":1}}\n",
    );
    assert_eq!(bad.status.code(), Some(1));
    let out = String::from_utf8(bad.stdout).unwrap();
    assert!(
        out.contains("unknown parameter 'm9'") && out.contains("Rm"),
        "{out}"
    );
}

/// `simulate FILE.rs` runs the interpreted model through the same integrators and outputs as
/// the compiled one: the same CSV to round-off, for every method, with `--params` and `--u`.
#[test]
fn simulate_file_runs_like_the_compiled_model() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/conventional.rs");
    let dir = scratch("simulate-file");
    for method in ["rk4", "lgvi", "dopri"] {
        let run = |model: &str, out: &str| {
            let csv = dir.join(out);
            let o = furuta(&[
                "simulate",
                model,
                "--q0",
                "1,0,0.6,-0.8",
                "--qdot0",
                "0,2,0,0",
                "--dt",
                "0.01",
                "--steps",
                "40",
                "--integrator",
                method,
                "--params",
                "m2=0.15",
                "--u",
                "0.05",
                "--out",
                csv.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{method}: {}", stderr(&o));
            (std::fs::read_to_string(csv).unwrap(), stderr(&o))
        };
        let (a, _) = run(file.to_str().unwrap(), &format!("file-{method}.csv"));
        let (b, _) = run("conventional", &format!("compiled-{method}.csv"));
        assert_eq!(a.lines().next(), b.lines().next(), "the header");
        assert_eq!(a.lines().count(), b.lines().count());
        let d = largest_difference(&numbers_in(&a), &numbers_in(&b));
        assert!(d <= 1e-10, "{method}: the runs differ by {d:e}");
    }
    // The file's own checks: an unknown parameter, the wrong number of inputs.
    let f = file.to_str().unwrap();
    let base = [
        "simulate", f, "--q0", "1,0,0,-1", "--qdot0", "0,0,0,0", "--dt", "0.01", "--steps", "2",
    ];
    assert_usage(
        &furuta(&[&base[..], &["--params", "m9=1"]].concat()),
        "unknown parameter 'm9'",
    );
    assert_usage(
        &furuta(&[&base[..], &["--u", "1,2"]].concat()),
        "1 input (u)",
    );
}
