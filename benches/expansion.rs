//! What the `pendulum!` macro costs at each expansion (an IDE re-expands it on every edit of a
//! crate with a model): the median wall time of `furuta_codegen::expand` (what the macro runs)
//! for every shipped model and for the spatial chains (S²)⁶ and (S²)¹⁰, and in the same run the
//! stages before the emitter, timed alike: the front end (parse and check) and the mechanics
//! (the symbolic derivation, `mechanics::build`). What is left of the expansion is the emitter
//! (every method's code, its simplification, sharing and printing as tokens).
//!
//! `cargo bench --bench expansion [-- ROUNDS] [NAME]` (default 15 rounds per model; the chains
//! take a few seconds each; `NAME` keeps the models whose name contains it).

use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "../tests/common/chains.rs"]
mod chains;

/// The DSL body of the `pendulum! { … }` invocation in `src`, as `expand` input.
fn invocation(src: &str) -> String {
    let part = src
        .split("pendulum! {")
        .nth(1)
        .expect("a pendulum! invocation");
    let end = part.rfind('}').expect("its closing brace");
    format!("::furuta_core; {}", &part[..end])
}

/// Median wall time of `f` over `rounds` calls.
fn median(rounds: usize, mut f: impl FnMut()) -> Duration {
    let mut times: Vec<Duration> = (0..rounds)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rounds: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(15);
    // A word that is not a number keeps the models whose name contains it.
    let only = args
        .iter()
        .find(|a| a.parse::<usize>().is_err() && !a.starts_with('-'));
    let mut cases: Vec<(String, String, usize)> = furuta::models::MODELS
        .iter()
        .map(|e| (e.name.to_string(), invocation(e.source), rounds))
        .collect();
    for n in [6, 10] {
        cases.push((
            format!("(S²)^{n} chain"),
            invocation(&chains::chain(true, n)),
            rounds.div_ceil(5).max(3),
        ));
    }
    cases.retain(|(name, _, _)| only.is_none_or(|o| name.contains(o.as_str())));
    println!("Median wall time of one expansion, ms ({rounds} rounds per model, 3+ per chain).\n");
    println!("| model | expand ms | front end ms | mechanics ms | emit ms | emit / mechanics |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, src, r) in &cases {
        let tokens: proc_macro2::TokenStream = src.parse().expect("the model lexes");
        let out = furuta_codegen::expand(tokens.clone()).to_string();
        assert!(
            !out.contains("compile_error"),
            "{name} does not expand: {out:.300}"
        );
        let checked = || {
            let model = furuta_codegen::parse::parse_model(tokens.clone()).expect("it parses");
            let mut cx = furuta_codegen::errors::Diagnostics::new();
            furuta_codegen::check::check(model, &mut cx).expect("it checks")
        };
        let front = median(*r, || {
            black_box(checked());
        });
        let mech = median(*r, || {
            let c = checked();
            let mut cx = furuta_codegen::errors::Diagnostics::new();
            black_box(furuta_codegen::mechanics::build(&c, &mut cx).is_some());
        })
        .saturating_sub(front);
        let expand = median(*r, || {
            black_box(furuta_codegen::expand(tokens.clone()));
        });
        let emit = expand.saturating_sub(front + mech);
        println!(
            "| {name} | {:.2} | {:.3} | {:.2} | {:.2} | {:.2} |",
            ms(expand),
            ms(front),
            ms(mech),
            ms(emit),
            emit.as_secs_f64() / mech.as_secs_f64()
        );
    }
}
