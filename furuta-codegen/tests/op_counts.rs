//! The operation counts published as `Model::OPS` against the operators of the emitted code.
//!
//! The emitter counts each operation where it builds it; this test counts them again, from the
//! other side, in the token stream of every generated method: a binary `+`, `-`, `*`, `/`, and a
//! `sqrt` call. A count that is not incremented where its operation is emitted fails here.

use furuta_codegen::emit::rust::OpCount;
use proc_macro2::{TokenStream, TokenTree};
use std::path::PathBuf;

/// The macro input of a model file: its `pendulum! { … }` body after the runtime path.
fn model_input(file: &str) -> TokenStream {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(file);
    let src = std::fs::read_to_string(&path).expect("model file");
    let start = src.find('{').expect("opening brace") + 1;
    let end = src.rfind('}').expect("closing brace");
    format!("::furuta_core; {}", &src[start..end])
        .parse()
        .expect("tokens")
}

/// The operators of a token stream. A `-` is binary when it follows an operand (a name, a
/// literal or a bracketed group), unary otherwise (a sign change, not counted).
fn count(ts: TokenStream, acc: &mut OpCount) {
    let mut after_operand = false;
    let mut prev_sqrt = false;
    for tt in ts {
        match &tt {
            TokenTree::Punct(p) => {
                match p.as_char() {
                    '+' => acc.add += 1,
                    '-' if after_operand => acc.add += 1,
                    '*' => acc.mul += 1,
                    '/' => acc.div += 1,
                    _ => {}
                }
                after_operand = false;
                prev_sqrt = false;
            }
            TokenTree::Group(g) => {
                if prev_sqrt {
                    acc.sqrt += 1;
                }
                count(g.stream(), acc);
                after_operand = true;
                prev_sqrt = false;
            }
            TokenTree::Ident(i) => {
                prev_sqrt = i == "sqrt";
                after_operand = true;
            }
            TokenTree::Literal(_) => {
                after_operand = true;
                prev_sqrt = false;
            }
        }
    }
}

/// The name of an impl's self type.
fn self_name(imp: &syn::ItemImpl) -> String {
    match &*imp.self_ty {
        syn::Type::Path(p) => p
            .path
            .segments
            .last()
            .map(|s| s.ident.to_string())
            .unwrap_or_default(),
        _ => String::new(),
    }
}

/// The bodies of the inherent methods of the types whose name ends with `suffix` (and does
/// not end with `Prepared` unless `suffix` does), from the expansion.
fn method_bodies(file: &syn::File, suffix: &str) -> Vec<(String, TokenStream)> {
    let mut out = Vec::new();
    for item in &file.items {
        if let syn::Item::Impl(imp) = item {
            let ty = self_name(imp);
            if imp.trait_.is_some()
                || !ty.ends_with(suffix)
                || (suffix.is_empty() && ty.ends_with("Prepared"))
            {
                continue;
            }
            for it in &imp.items {
                if let syn::ImplItem::Fn(f) = it {
                    let block = &f.block;
                    out.push((f.sig.ident.to_string(), quote::quote!(#block)));
                }
            }
        }
    }
    out
}

#[test]
fn published_counts_match_the_emitted_operators() {
    for file in [
        "conventional.rs",
        "modified_2dof.rs",
        "modified_3dof.rs",
        "lab.rs",
    ] {
        let d = furuta_codegen::derive(model_input(file)).expect("the shipped models are valid");
        let parsed: syn::File = syn::parse2(d.tokens).expect("the expansion parses as Rust");
        let bodies = method_bodies(&parsed, "");
        assert!(!d.ops.is_empty());
        for (name, ops) in &d.ops {
            let body = bodies
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("{file}: no method {name}"));
            let mut seen = OpCount::default();
            count(body.1.clone(), &mut seen);
            assert_eq!(*ops, seen, "{file}: {name}");
        }
        // The prepared form's published count, against its body.
        let prepared = method_bodies(&parsed, "Prepared");
        let (_, body) = prepared
            .iter()
            .find(|(n, _)| n == "forward_dynamics")
            .expect("a prepared forward_dynamics");
        let mut seen = OpCount::default();
        count(body.clone(), &mut seen);
        assert_eq!(published_prepared(&parsed), seen, "{file}: prepared");
    }
}

/// The value of `PREPARED_FORWARD_OPS` in the expansion.
fn published_prepared(file: &syn::File) -> OpCount {
    for item in &file.items {
        let syn::Item::Impl(imp) = item else { continue };
        for it in &imp.items {
            let syn::ImplItem::Const(c) = it else {
                continue;
            };
            if c.ident != "PREPARED_FORWARD_OPS" {
                continue;
            }
            let syn::Expr::Struct(e) = &c.expr else {
                panic!("PREPARED_FORWARD_OPS is a struct literal")
            };
            let mut ops = OpCount::default();
            for f in &e.fields {
                let syn::Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Int(v),
                    ..
                }) = &f.expr
                else {
                    panic!("an integer count")
                };
                let v: u32 = v.base10_parse().expect("a count");
                let syn::Member::Named(n) = &f.member else {
                    panic!("a named field")
                };
                match n.to_string().as_str() {
                    "add" => ops.add = v,
                    "mul" => ops.mul = v,
                    "div" => ops.div = v,
                    "sqrt" => ops.sqrt = v,
                    other => panic!("unknown field {other}"),
                }
            }
            return ops;
        }
    }
    panic!("no PREPARED_FORWARD_OPS")
}

#[test]
fn the_token_count_sees_every_kind_of_operation() {
    // The counter itself, on a known expression: a unary minus is free, a binary one is not.
    let ts: TokenStream = "{ let a = -(x * y) - z / w + v.sqrt(); [a - b, -c] }"
        .parse()
        .expect("tokens");
    let mut seen = OpCount::default();
    count(ts, &mut seen);
    assert_eq!(
        seen,
        OpCount {
            add: 3,
            mul: 1,
            div: 1,
            sqrt: 1
        }
    );
}
