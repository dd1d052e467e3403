//! Inputs found by the fuzz targets of `fuzz/` (`fuzz/README.md`), kept as regression tests of
//! the property the `dsl` target checks: `derive` either refuses with a message or yields items
//! that parse as a Rust file. Each input is a file of `tests/fuzz/`.

use proc_macro2::TokenStream;

/// The `dsl` target's property, on one input.
fn holds(text: &str) -> Result<String, syn::Error> {
    let tokens: TokenStream = text.parse().expect("the input lexes");
    match furuta_codegen::derive(tokens.clone()) {
        Ok(d) => {
            syn::parse2::<syn::File>(d.tokens.clone()).expect("the generated items parse");
            Ok(d.rust)
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            let out = furuta_codegen::expand(tokens);
            syn::parse2::<syn::File>(out).expect("the error output parses");
            Err(e)
        }
    }
}

#[test]
fn a_runtime_path_that_is_no_path_is_refused() {
    // Found by `dsl`: the tokens before `;` were pasted before every runtime item, so
    // `::furuta_core…:bbb;` derived into items that are not Rust.
    let text = include_str!("fuzz/dsl-runtime-path.txt");
    let e = holds(text).expect_err("refused");
    assert!(e.to_string().contains("expected the runtime path"), "{e}");
    // The same model with a path derives.
    let (_, body) = text.split_once(';').unwrap();
    for path in ["::furuta_core", "furuta_core", "::a::b"] {
        holds(&format!("{path};{body}")).expect("derives");
    }
    for path in [
        "",
        "::",
        "a::",
        "::a:b",
        "a b",
        "a::::b",
        "1",
        "a::(b)",
        "impl::furuta_core",
        "::a::fn",
    ] {
        let e = holds(&format!("{path};{body}")).expect_err("refused");
        assert!(
            e.to_string().contains("expected the runtime path"),
            "{path}: {e}"
        );
    }
}
