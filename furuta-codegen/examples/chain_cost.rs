//! Cost of expanding the chains (S¹)ⁿ and (S²)ⁿ: derive time and the size of the generated Rust,
//! in total and per method (the largest first).
//!
//! ```text
//! cargo run --release -p furuta-codegen --example chain_cost -- [s1|s2] N...
//! cargo run --release -p furuta-codegen --example chain_cost -- source [s1|s2] N
//! ```
//!
//! The second form prints the chain's `furuta_core::pendulum!` invocation instead (what
//! `benches/build_cost.sh chain` compiles in a downstream crate).
//!
//! The chain is that of `tests/chains_file.rs`, `x_a = Σ_{k≤a} L_k r(q_k)` with a point mass at
//! each joint end and gravity, but with `m_k = 0.1 k`, `L_k = 0.9 − 0.05 k` so that n may exceed 8.
use std::fmt::Write as _;
use std::time::Instant;

/// The `furuta::pendulum!` body of the chain of `n` links (S² when `s2`).
fn chain(s2: bool, n: usize) -> String {
    let m = if s2 { "S2" } else { "S1" };
    let r = |k: usize| {
        if s2 {
            format!("L{k} * q{k}")
        } else {
            format!("L{k} * ((e1^T * q{k}) * e1 + (e2^T * q{k}) * e3)")
        }
    };
    let mut s = String::new();
    let _ = writeln!(s, "/// A chain.\npub model Chain{m}x{n} {{ parameters {{");
    for k in 1..=n {
        let _ = writeln!(s, "m{k}: mass = {},", 0.1 * k as f64);
    }
    for k in 1..=n {
        let _ = writeln!(s, "L{k}: length = {},", 0.9 - 0.05 * k as f64);
    }
    let _ = writeln!(s, "g: real = 9.81, }}");
    let links: Vec<String> = (1..=n).map(|k| format!("q{k}: {m}")).collect();
    let _ = writeln!(s, "links {{ {} }} masses {{", links.join(", "));
    for a in 1..=n {
        let x: Vec<String> = (1..=a).map(r).collect();
        let _ = writeln!(s, "b{a}: m{a} at {},", x.join(" + "));
    }
    let _ = writeln!(s, "}} gravity g; }}");
    s
}

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    if args.peek().map(String::as_str) == Some("source") {
        args.next();
        let s2 = args.next().as_deref() != Some("s1");
        let n: usize = args
            .next()
            .and_then(|a| a.parse().ok())
            .expect("usage: chain_cost source s1|s2 N");
        println!("furuta_core::pendulum! {{\n{}}}", chain(s2, n));
        return;
    }
    let s2 = args.next().as_deref() != Some("s1");
    for n in args.map(|a| a.parse::<usize>().expect("N is a number")) {
        let src: proc_macro2::TokenStream = format!("::furuta; {}", chain(s2, n))
            .parse()
            .expect("the chain tokenizes");
        let t0 = Instant::now();
        let d = furuta_codegen::derive(src).expect("the chain derives");
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let rust = &d.rust;
        // Split at each `fn` to attribute bytes to methods.
        let mut sizes: Vec<(String, usize)> = Vec::new();
        let starts: Vec<usize> = rust.match_indices(" fn ").map(|(i, _)| i).collect();
        for (j, &i) in starts.iter().enumerate() {
            let end = starts.get(j + 1).copied().unwrap_or(rust.len());
            let name: String = rust[i + 4..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            sizes.push((name, end - i));
        }
        sizes.sort_by_key(|b| std::cmp::Reverse(b.1));
        let top: Vec<String> = sizes
            .iter()
            .take(6)
            .map(|(n, b)| format!("{n} {} kB", b / 1000))
            .collect();
        println!(
            "{} n={n}: derive {ms:.0} ms, {} kB, {} lines; {}",
            if s2 { "S2" } else { "S1" },
            rust.len() / 1000,
            rust.lines().count(),
            top.join(", ")
        );
    }
}
