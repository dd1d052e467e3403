//! The shipped models as the compiler's tests see them: the registry of `models/lib.rs` (its
//! `for_each_model!` list), read from that file's source, so that a model added there is tested
//! here with no edit. (The compiler cannot depend on `furuta-models`, which is built with it.)

#![allow(dead_code)]

use proc_macro2::{Delimiter, TokenStream, TokenTree};
use std::path::{Path, PathBuf};

/// One registered model.
pub struct Shipped {
    /// The name users type (`conventional`, …).
    pub name: String,
    /// The module, which is also the file's stem.
    pub module: String,
    /// The type the file declares.
    pub type_name: String,
    /// The file's path.
    pub path: PathBuf,
}

impl Shipped {
    /// The file's source text.
    pub fn source(&self) -> String {
        std::fs::read_to_string(&self.path)
            .unwrap_or_else(|e| panic!("{}: {e}", self.path.display()))
    }

    /// The macro input of the file: the `pendulum! { … }` body after the runtime path, as the
    /// macro receives it (`::furuta_core; <model>`).
    pub fn input(&self) -> TokenStream {
        let ts: TokenStream = self.source().parse().expect("the model file lexes");
        let body = ts
            .into_iter()
            .find_map(|t| match t {
                TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => Some(g.stream()),
                _ => None,
            })
            .expect("a pendulum! invocation");
        let mut input: TokenStream = "::furuta_core;".parse().unwrap();
        input.extend(body);
        input
    }
}

/// The folder of the shipped models.
pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// Every model of the registry, in listing order.
pub fn shipped() -> Vec<Shipped> {
    let dir = models_dir();
    let lib = std::fs::read_to_string(dir.join("lib.rs")).expect("models/lib.rs");
    let tokens: Vec<TokenTree> = lib
        .parse::<TokenStream>()
        .expect("models/lib.rs lexes")
        .into_iter()
        .collect();
    // `macro_rules! for_each_model { … }`
    let body = tokens
        .windows(4)
        .find_map(|w| match w {
            [TokenTree::Ident(m), TokenTree::Punct(bang), TokenTree::Ident(name), TokenTree::Group(g)]
                if m == "macro_rules" && bang.as_char() == '!' && name == "for_each_model" =>
            {
                Some(g.stream())
            }
            _ => None,
        })
        .expect("models/lib.rs defines macro_rules! for_each_model");
    let mut flat = Vec::new();
    flatten(body, &mut flat);
    // Entries `"name" => module :: Type`.
    let mut out = Vec::new();
    for w in flat.windows(7) {
        let [TokenTree::Literal(name), TokenTree::Punct(eq), TokenTree::Punct(gt), TokenTree::Ident(module), TokenTree::Punct(c1), TokenTree::Punct(c2), TokenTree::Ident(ty)] =
            w
        else {
            continue;
        };
        if eq.as_char() != '=' || gt.as_char() != '>' || c1.as_char() != ':' || c2.as_char() != ':'
        {
            continue;
        }
        let name = name.to_string();
        let Some(name) = name.strip_prefix('"').and_then(|n| n.strip_suffix('"')) else {
            continue;
        };
        out.push(Shipped {
            name: name.to_string(),
            module: module.to_string(),
            type_name: ty.to_string(),
            path: dir.join(format!("{module}.rs")),
        });
    }
    assert!(!out.is_empty(), "no entries in for_each_model!");
    out
}

/// The tokens of `ts` with the groups opened, at any depth.
fn flatten(ts: TokenStream, out: &mut Vec<TokenTree>) {
    for t in ts {
        match t {
            TokenTree::Group(g) => flatten(g.stream(), out),
            other => out.push(other),
        }
    }
}
