//! The pipeline: parse → check → derive → emit, stopping at the first stage with errors.

use crate::errors::Ctxt;
use crate::{check, emit, mechanics, parse};
use proc_macro2::TokenStream;

/// Expands macro input into the generated items (or the errors and a fallback type).
pub fn expand(input: TokenStream) -> TokenStream {
    match run(input) {
        Ok((_, tokens)) => tokens,
        Err((fallback, e)) => emit::fallback(fallback.as_ref(), e),
    }
}

/// A derived model, for tools: the derived forms and the generated source.
pub struct Derived {
    /// The derived forms as plain text.
    pub text: String,
    /// The derived forms as LaTeX.
    pub latex: String,
    /// The generated Rust (all items), pretty-printed.
    pub rust: String,
    /// The generated items as tokens.
    pub tokens: TokenStream,
    /// Operation counts of each generated method.
    pub ops: Vec<(String, emit::rust::OpCount)>,
}

/// Runs the whole pipeline on macro input (`<runtime path>; <model>`).
pub fn derive(input: TokenStream) -> Result<Derived, syn::Error> {
    let (forms, tokens) = run(input).map_err(|(_, e)| e)?;
    Ok(Derived {
        text: forms.0,
        latex: forms.1,
        rust: emit::pretty(&tokens),
        tokens,
        ops: forms.2,
    })
}

type Forms = (String, String, Vec<(String, emit::rust::OpCount)>);
type Failure = (Option<emit::Fallback>, syn::Error);

// `syn::Error` is larger when proc-macro2 records line and column (the `furuta check` build).
#[allow(clippy::result_large_err)]
fn run(input: TokenStream) -> Result<(Forms, TokenStream), Failure> {
    let model = parse::parse_model(input.clone()).map_err(|e| {
        let fallback = parse::parse_header(input).map(|(vis, name)| emit::Fallback {
            vis,
            name,
            params: Vec::new(),
        });
        (fallback, e)
    })?;
    let mut params: Vec<syn::Ident> = Vec::new();
    for (_, s) in &model.sections {
        if let parse::ast::Section::Parameters(ps) = s {
            for p in ps {
                if !params.contains(&p.name) {
                    params.push(p.name.clone());
                }
            }
        }
    }
    let fallback = emit::Fallback {
        vis: model.vis.clone(),
        name: model.name.clone(),
        params,
    };
    let name = Some(fallback);
    let mut cx = Ctxt::new();
    let checked = check::check(model, &mut cx);
    cx.check().map_err(|e| (name.clone(), e))?;
    let checked = checked.ok_or_else(|| {
        (
            name.clone(),
            syn::Error::new(
                proc_macro2::Span::call_site(),
                "the model could not be checked",
            ),
        )
    })?;
    let mech = mechanics::derive(&checked, &mut cx);
    cx.check().map_err(|e| (name.clone(), e))?;
    let mech = mech.ok_or_else(|| {
        (
            name.clone(),
            syn::Error::new(checked.name.span(), "the mechanics could not be derived"),
        )
    })?;
    let names = emit::names::Names::new(&checked);
    let text = emit::text::render(&checked, &mech, &names, emit::text::Style::Text);
    let latex = emit::text::render(&checked, &mech, &names, emit::text::Style::Latex);
    let (tokens, ops) = emit::emit(&checked, &mech, &text, &latex);
    Ok(((text, latex, ops), tokens))
}
