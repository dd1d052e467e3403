use std::time::Instant;
fn chain(n: usize, s2: bool) -> String {
    let params: Vec<String> = (1..=n).map(|k| format!("m{k}: mass = 1.0, L{k}: length = 1.0")).collect();
    let links: Vec<String> = (1..=n).map(|k| format!("q{k}: {}", if s2 { "S2" } else { "S1" })).collect();
    let masses: Vec<String> = (1..=n).map(|a| {
        let terms: Vec<String> = (1..=a).map(|k| if s2 { format!("L{k} * q{k}") } else { format!("L{k} * ((e1^T * q{k}) * e1 + (e2^T * q{k}) * e3)") }).collect();
        format!("p{a}: m{a} at {}", terms.join(" + "))
    }).collect();
    format!("::furuta_core; pub model Chain {{ parameters {{ {}, g: real = 9.81 }} links {{ {} }} masses {{ {} }} gravity g; }}", params.join(", "), links.join(", "), masses.join(", "))
}
#[test]
fn calibrate() {
    for (n, s2) in [(4, true), (8, false), (8, true), (12, false), (12, true), (16, true)] {
        let t = Instant::now();
        let d = furuta_codegen::derive(chain(n, s2).parse().unwrap());
        match d {
            Ok(d) => eprintln!("n={n} s2={s2} work={} t={:?} rust={}", d.work, t.elapsed(), d.rust.len()),
            Err(e) => eprintln!("n={n} s2={s2} err={e} t={:?}", t.elapsed()),
        }
    }
    for f in ["conventional", "lab", "modified_2dof", "modified_3dof"] {
        let s = std::fs::read_to_string(format!("../models/{f}.rs")).unwrap();
        let i = s.find("pendulum! {").unwrap() + 11;
        let j = s.rfind('}').unwrap();
        let t = Instant::now();
        let d = furuta_codegen::derive(format!("::furuta_core; {}", &s[i..j]).parse().unwrap()).unwrap();
        eprintln!("{f} work={} t={:?}", d.work, t.elapsed());
    }
}
