//! The pipeline: parse → check → mechanics → emit, stopping at the first stage with errors.

use crate::errors::{msg, Diagnostics};
use crate::{check, emit, limits, mechanics, parse};
use proc_macro2::TokenStream;

/// Expands macro input into the generated items (or the errors and a fallback type).
pub fn expand(input: TokenStream) -> TokenStream {
    match run(input, limits::MAX_TERM_OPS) {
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
    /// Polynomial term operations the expansion used, out of
    /// [`limits::MAX_TERM_OPS`].
    pub work: u64,
}

/// Runs the whole pipeline on macro input (`<runtime path>; <model>`).
pub fn derive(input: TokenStream) -> Result<Derived, syn::Error> {
    derive_within(input, limits::MAX_TERM_OPS)
}

/// [`derive()`] with a budget of `ops` polynomial term operations instead of
/// [`limits::MAX_TERM_OPS`] (the other limits of [`limits`] are fixed).
///
/// ```
/// let input = |text: &str| -> proc_macro2::TokenStream { text.parse().unwrap() };
/// let model = "::furuta_core; model P { parameters { m: mass = 1.0 } links { q: S1 }
///     masses { bob: m at C * q } gravity 9.81; }";
/// let work = furuta_codegen::derive(input(model)).unwrap().work;
/// assert!(furuta_codegen::expand::derive_within(input(model), work).is_ok());
/// let e = furuta_codegen::expand::derive_within(input(model), work - 1).err().unwrap();
/// assert!(e.to_string().contains("polynomial term operations"));
/// ```
pub fn derive_within(input: TokenStream, ops: u64) -> Result<Derived, syn::Error> {
    let (forms, tokens) = run(input, ops).map_err(|(_, e)| e)?;
    Ok(Derived {
        text: forms.text,
        latex: forms.latex,
        rust: emit::pretty(&tokens),
        tokens,
        ops: forms.ops,
        work: forms.work,
    })
}

/// What a successful run derived besides the tokens.
struct Forms {
    /// The derived forms as plain text.
    text: String,
    /// The derived forms as LaTeX.
    latex: String,
    /// The operation count of every emitted method, by name.
    ops: Vec<(String, emit::rust::OpCount)>,
    /// The symbolic work the expansion spent (polynomial term operations).
    work: u64,
}
type Failure = (Option<emit::Fallback>, syn::Error);

// `syn::Error` is larger when proc-macro2 records line and column (the `furuta check` build).
#[allow(clippy::result_large_err)]
fn run(input: TokenStream, limit: u64) -> Result<(Forms, TokenStream), Failure> {
    let header = |input: TokenStream| {
        parse::parse_header(input).map(|(krate, vis, name)| emit::Fallback {
            krate,
            vis,
            name,
            params: Vec::new(),
            dims: None,
        })
    };
    limits::check_tokens(&input).map_err(|e| (header(input.clone()), e))?;
    let model = parse::parse_model(input.clone()).map_err(|e| (header(input), e))?;
    let fallback = emit::Fallback::of_model(&model);
    let name = Some(fallback);
    limits::check_model(&model).map_err(|e| (name.clone(), e))?;
    let model_name = model.name.clone();
    let budget = limits::Budget::start(limit);
    let spent = |budget: &limits::Budget| {
        let e = syn::Error::new(model_name.span(), msg::limit_work(&model_name, limit));
        budget.spent().then(|| (name.clone(), e))
    };
    let mut cx = Diagnostics::new();
    let checked = check::check(model, &mut cx);
    if let Some(e) = spent(&budget) {
        return Err(e);
    }
    cx.check().map_err(|e| (name.clone(), e))?;
    let checked = checked.ok_or_else(|| {
        (
            name.clone(),
            syn::Error::new(proc_macro2::Span::call_site(), msg::not_checked()),
        )
    })?;
    let mech = mechanics::build(&checked, &mut cx);
    if let Some(e) = spent(&budget) {
        return Err(e);
    }
    cx.check().map_err(|e| (name.clone(), e))?;
    let mech = mech.ok_or_else(|| {
        (
            name.clone(),
            syn::Error::new(checked.name.span(), msg::not_derived()),
        )
    })?;
    let names = emit::names::Names::new(&checked);
    let text = emit::text::render(&checked, &mech, &names, emit::text::Style::Text);
    let latex = emit::text::render(&checked, &mech, &names, emit::text::Style::Latex);
    let (tokens, ops) = emit::emit(&checked, &mech, &text, &latex);
    if let Some(e) = spent(&budget) {
        return Err(e);
    }
    let work = budget.used(limit);
    let forms = Forms {
        text,
        latex,
        ops,
        work,
    };
    Ok((forms, tokens))
}
