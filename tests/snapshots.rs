//! Locked derived forms and generated source of each shipped model.
//!
//! Each snapshot was checked against the paper (with the errata of docs/errata.md) before it
//! was accepted; a change to the derivation or the emitter shows up here as a diff to review.
//! The models are those of the registry (`furuta::models::for_each_model!`), so a new model
//! file gets its snapshots (to review and accept) with no edit here.

macro_rules! model_snapshots {
    ($($name:literal => $test:ident :: $ty:ident),* $(,)?) => {
        $(
            mod $test {
                type Model = furuta::models::$ty<f64>;

                #[test]
                fn derived_text() {
                    insta::assert_snapshot!(<Model>::DERIVED_TEXT);
                }

                #[test]
                fn derived_latex() {
                    insta::assert_snapshot!(<Model>::DERIVED_LATEX);
                }

                #[test]
                fn generated_rust() {
                    // `GENERATED_RUST` is the tokens' text; formatted, it is what
                    // `furuta show --format rust` prints and what the snapshot locks.
                    let src = &furuta_codegen::emit::pretty_source(<Model>::GENERATED_RUST);
                    // The generated source is valid Rust and straight-line: no loops, no
                    // allocation, no trigonometry.
                    // A loop is a code line (not a doc comment) that begins with `for ` or
                    // holds `for … in`; `impl … for Model` is not one.
                    let mut code = src
                        .lines()
                        .map(str::trim_start)
                        .filter(|l| !l.starts_with("//"));
                    assert!(
                        !code.any(|l| l.starts_with("for ") || (l.contains(" for ") && l.contains(" in "))),
                        "generated code contains a `for` loop"
                    );
                    for banned in ["while ", "loop {", "Vec<", "vec!", "Box<", ".sin()", ".cos()", "atan", ".sqrt()"] {
                        assert!(!src.contains(banned), "generated code contains `{banned}`");
                    }
                    insta::assert_snapshot!(src);
                }
            }
        )*
    };
}

furuta::models::for_each_model!(model_snapshots);
