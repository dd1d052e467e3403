//! The DSL compiler on arbitrary text: the bytes, read as UTF-8, are the `pendulum!` macro's
//! input (`<runtime path>; <model>`, as `furuta_core::pendulum!` passes it).
//!
//! Properties: the compiler never panics; a model that derives yields items that parse as a Rust
//! file; a model that does not derive yields a non-empty message, and the macro's output (the
//! errors and the fallback type) still parses as a Rust file. Hangs and memory exhaustion are
//! caught by libFuzzer's `-timeout` and `-rss_limit_mb`.

#![no_main]

use libfuzzer_sys::fuzz_target;
use std::str::FromStr;

/// The first 2000 characters, for messages.
fn head(s: &str) -> String {
    s.chars().take(2000).collect()
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(tokens) = proc_macro2::TokenStream::from_str(text) else {
        return;
    };
    match furuta_codegen::derive(tokens.clone()) {
        Ok(d) => {
            if let Err(e) = syn::parse2::<syn::File>(d.tokens.clone()) {
                panic!(
                    "the generated items do not parse as Rust: {e}\n{}",
                    head(&d.rust)
                );
            }
            assert!(
                d.rust.contains("pub fn forward_dynamics"),
                "{}",
                head(&d.rust)
            );
        }
        Err(e) => {
            assert!(!e.to_string().is_empty(), "an error without a message");
            let out = furuta_codegen::expand(tokens);
            if let Err(e) = syn::parse2::<syn::File>(out.clone()) {
                panic!(
                    "the macro's error output does not parse as Rust: {e}\n{}",
                    head(&out.to_string())
                );
            }
        }
    }
});
