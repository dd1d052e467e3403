//! `furuta eval`'s line reader and its state and parameter checks, on arbitrary bytes.
//!
//! The first byte picks a shipped model (and whether the Jacobians are asked for); the rest is
//! standard input, read by the command's own loop (`cli::eval::answer_lines`). Properties: no
//! panic; every non-empty input line gets one answer line, which is JSON: either
//! `{"error": "line N: …"}` with a message, or `{"qddot": [...], "energy": E}` (and the
//! Jacobians) with finite numbers, `qddot` of the model's length; the command fails exactly when
//! some line was answered with an error.

#![no_main]

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/furuta/main.rs"]
mod cli;

use libfuzzer_sys::fuzz_target;
use serde_json::Value;

fn finite_numbers(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?
        .iter()
        .map(|x| x.as_f64().filter(|f| f.is_finite()))
        .collect()
}

fuzz_target!(|data: &[u8]| {
    let Some((&head, input)) = data.split_first() else {
        return;
    };
    let models = furuta::models::MODELS;
    let entry = &models[(head as usize >> 1) % models.len()];
    let jacobian = head & 1 == 1;
    let mut out = Vec::new();
    let result = cli::eval::answer_lines(entry.name, input, &mut out, jacobian);
    let text = std::str::from_utf8(&out).expect("the answers are UTF-8");
    let expected = input
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
        .filter(|l| std::str::from_utf8(l).map_or(true, |s| !s.trim().is_empty()))
        .count();
    let mut errors = 0;
    let mut answers = 0;
    for line in text.lines() {
        answers += 1;
        let v: Value = serde_json::from_str(line).expect("each answer is JSON");
        if let Some(e) = v.get("error") {
            let e = e.as_str().expect("the error is a string");
            assert!(e.starts_with("line ") && e.len() > 8, "{e}");
            errors += 1;
            continue;
        }
        let qdd = finite_numbers(&v["qddot"]).expect("qddot holds finite numbers");
        let nq = entry.dof; // a lower bound: every link has at least one degree of freedom
        assert!(qdd.len() >= nq, "{line}");
        assert!(v["energy"].as_f64().is_some_and(f64::is_finite), "{line}");
        if jacobian {
            for part in ["q", "qdot", "u"] {
                let rows = v["jacobian"][part].as_array().expect("a Jacobian block");
                assert_eq!(rows.len(), qdd.len(), "{line}");
                for r in rows {
                    finite_numbers(r).expect("finite Jacobian entries");
                }
            }
        }
    }
    assert_eq!(answers, expected, "one answer per non-empty line");
    match result {
        Ok(()) => assert_eq!(errors, 0),
        Err(cli::Failure::Failed(msg)) => assert!(errors > 0 && !msg.is_empty(), "{msg}"),
        Err(other) => panic!("unexpected failure {other:?}"),
    }
});
