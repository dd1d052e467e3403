//! `furuta simulate`'s reading of user text: the comma-separated flags (`--q0`, `--qdot0`, `--u`,
//! `--params NAME=VALUE,...`, `--plot-size WxH`, the LQR weights `--q`, `--r`) and the checks
//! that need the model (parameter names and kinds, lengths, the initial state's projection onto
//! the manifold), on arbitrary text.
//!
//! The input is lines: the first byte of the first picks a shipped model, then one line per flag
//! in the order above. Properties: no panic; every refusal is a usage error with a message naming
//! the flag; an accepted initial state is on the manifold (unit links, tangent velocities) with
//! finite components.

#![no_main]

#[allow(dead_code, unused_imports)]
#[path = "../../src/bin/furuta/main.rs"]
mod cli;

use cli::values::{numbers, parameter_list};
use cli::simulate::args::plot_size;
use cli::simulate::start;
use cli::Failure;
use furuta::models::Visitor;
use furuta::Model;
use libfuzzer_sys::fuzz_target;

fn usage<T>(r: Result<T, Failure>) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(Failure::Usage(msg)) => {
            assert!(msg.starts_with("--"), "a usage error names its flag: {msg}");
            None
        }
        Err(other) => panic!("not a usage error: {other:?}"),
    }
}

struct Start {
    q0: Vec<f64>,
    qd0: Vec<f64>,
    u: Option<Vec<f64>>,
    params: Vec<(String, f64)>,
}

impl Visitor for Start {
    type Output = ();
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, base: M)
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut model = base;
        let mut notes = Vec::new();
        let r = start(
            &mut model,
            name,
            &self.params,
            &self.q0,
            &self.qd0,
            self.u,
            &mut notes,
        );
        let Some((u, s)) = usage(r) else { return };
        assert!(u.iter().all(|x| x.is_finite()));
        let (q, qd) = (s.q(), s.qd());
        assert!(q.iter().chain(qd.iter()).all(|x| x.is_finite()));
        let mut off = 0;
        for m in M::MANIFOLDS {
            let n = m.ambient();
            let qi = q.rows(off, n);
            let qdi = qd.rows(off, n);
            assert!((qi.norm() - 1.0).abs() < 1e-9, "{q}");
            assert!(qi.dot(&qdi).abs() <= 1e-9 * qdi.norm().max(1.0), "{q} {qd}");
            off += n;
        }
        for note in notes {
            assert!(
                note.starts_with("q0 ") || note.starts_with("qdot0 "),
                "{note}"
            );
        }
    }
}

/// An optional flag: absent when its line is empty.
fn opt(s: &str) -> Option<&str> {
    (!s.is_empty()).then_some(s)
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut lines = text.split('\n');
    let models = furuta::models::MODELS;
    let pick = lines.next().and_then(|l| l.bytes().next()).unwrap_or(0);
    let entry = &models[pick as usize % models.len()];
    let mut field = || lines.next().unwrap_or("");
    let (q0, qd0, params, u, size, wq, wr) = (
        field(),
        field(),
        field(),
        field(),
        field(),
        field(),
        field(),
    );
    let q0 = usage(numbers("q0", q0));
    let qd0 = usage(numbers("qdot0", qd0));
    let params = if params.is_empty() {
        Some(Vec::new())
    } else {
        usage(parameter_list(params))
    };
    let u = if u.is_empty() {
        Some(None)
    } else {
        usage(numbers("u", u)).map(Some)
    };
    if let Some((w, h)) = usage(plot_size(size)) {
        assert!((100..=10_000).contains(&w) && (100..=10_000).contains(&h));
    }
    let _ = usage(cli::control::Weights::parse(opt(wq), opt(wr)));
    if let (Some(q0), Some(qd0), Some(params), Some(u)) = (q0, qd0, params, u) {
        furuta::models::visit(entry.name, Start { q0, qd0, u, params }).expect("a shipped model");
    }
});
