//! The chain models (S¹)ⁿ and (S²)ⁿ as DSL source: `tests/chains_file.rs` writes
//! `benches/chains.rs` from them, `benches/expansion.rs` times their expansion.

use std::fmt::Write as _;

/// The position of joint end `a` (1-based) of a chain: `x_a = Σ_{k≤a} L_k r(q_k)` with
/// `r(q) = (e1ᵀq) e1 + (e2ᵀq) e3` for the planar vertical S¹ chain and `r(q) = q` on S².
fn position(s2: bool, a: usize) -> String {
    (1..=a)
        .map(|k| {
            if s2 {
                format!("L{k} * q{k}")
            } else {
                format!("L{k} * ((e1^T * q{k}) * e1 + (e2^T * q{k}) * e3)")
            }
        })
        .collect::<Vec<_>>()
        .join(" + ")
}

/// One `furuta::pendulum!` invocation.
pub fn chain(s2: bool, n: usize) -> String {
    let m = if s2 { "S2" } else { "S1" };
    let mut s = String::new();
    let what = if s2 {
        "spatial chain"
    } else {
        "planar chain in the vertical x–z plane"
    };
    let _ = writeln!(s, "furuta::pendulum! {{");
    let _ = writeln!(
        s,
        "    /// A {what} of {n} {m} link{}, a point mass at each link's end.",
        if n == 1 { "" } else { "s" }
    );
    let _ = writeln!(s, "    pub model Chain{m}x{n} {{");
    let _ = writeln!(s, "        parameters {{");
    for k in 1..=n {
        let _ = writeln!(s, "            m{k}: mass = 0.{k},");
    }
    for k in 1..=n {
        // 0.8 m down to 0.1 m along the first eight links (the benchmark's chains), 0.05 m on.
        let length = if k < 9 {
            format!("0.{}", 9 - k)
        } else {
            "0.05".to_string()
        };
        let _ = writeln!(s, "            L{k}: length = {length},");
    }
    let _ = writeln!(s, "            g: real = 9.81,");
    let _ = writeln!(s, "        }}");
    let links: Vec<String> = (1..=n).map(|k| format!("q{k}: {m}")).collect();
    let _ = writeln!(s, "        links {{ {} }}", links.join(", "));
    let _ = writeln!(s, "        masses {{");
    for a in 1..=n {
        let _ = writeln!(s, "            b{a}: m{a} at {},", position(s2, a));
    }
    let _ = writeln!(s, "        }}");
    let _ = writeln!(s, "        gravity g;");
    let _ = writeln!(s, "    }}");
    let _ = writeln!(s, "}}");
    s
}
