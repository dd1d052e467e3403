use std::time::Instant;
#[test]
fn calibrate_blowup() {
    for (np, deg) in [(10, 4), (20, 3), (12, 5), (30, 3), (15, 5)] {
        let params: Vec<String> = (1..=np).map(|k| format!("p{k}: real = 1.0")).collect();
        let sum: Vec<String> = (1..=np).map(|k| format!("p{k}")).collect();
        let prod = vec!["d1"; deg].join(" * ");
        let text = format!(
            "::furuta_core; model Big {{ parameters {{ {}, m: mass = 1.0 }} links {{ q: S1 }}
             definitions {{ d1 = {}, d = {prod} }}
             masses {{ a: m at d * C * q }} }}",
            params.join(", "),
            sum.join(" + ")
        );
        let t = Instant::now();
        let tokens: proc_macro2::TokenStream = text.parse().unwrap();
        let e = furuta_codegen::expand(tokens.clone());
        let te = t.elapsed();
        let d = furuta_codegen::derive(tokens);
        match d {
            Ok(d) => eprintln!("np={np} deg={deg} work={} expand={te:?} derive={:?} rust={}", d.work, t.elapsed(), d.rust.len()),
            Err(e) => eprintln!("np={np} deg={deg} err={e} t={:?}", t.elapsed()),
        }
        drop(e);
    }
}
