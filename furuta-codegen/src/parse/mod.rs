//! Stage 1: tokens → [`ast::Model`]. Only syntax is checked here; names and shapes are the
//! checker's business.

pub mod ast;
pub mod number;

use crate::errors::msg;
use ast::*;
use proc_macro2::{Span, TokenStream, TokenTree};
use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::{braced, parenthesized, Attribute, Ident, Token, Visibility};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(parameters);
    syn::custom_keyword!(links);
    syn::custom_keyword!(masses);
    syn::custom_keyword!(gravity);
    syn::custom_keyword!(torques);
    syn::custom_keyword!(bodies);
    syn::custom_keyword!(friction);
    syn::custom_keyword!(motors);
    syn::custom_keyword!(definitions);
    syn::custom_keyword!(axes);
    syn::custom_keyword!(axis);
    syn::custom_keyword!(inertia);
    syn::custom_keyword!(at);
    syn::custom_keyword!(on);
    syn::custom_keyword!(T);
}

/// Parses the macro input: `<runtime path> ; <model>`.
pub fn parse_model(input: TokenStream) -> syn::Result<Model> {
    syn::parse2::<Model>(input)
}

/// The runtime path, visibility and name of a model whose body may not parse (for the fallback
/// type emitted with its errors); `None` when even the header `<path>; <attrs> <vis> model Name`
/// does not, or the runtime path is not a path (the fallback names the runtime's items through
/// it).
pub fn parse_header(input: TokenStream) -> Option<(TokenStream, Visibility, Ident)> {
    let header = |input: ParseStream| -> syn::Result<Header> {
        let head = Header::parse(input)?;
        input.step(|cursor| {
            let mut rest = *cursor;
            while let Some((_, next)) = rest.token_tree() {
                rest = next;
            }
            Ok(((), rest))
        })?;
        Ok(head)
    };
    let head = syn::parse::Parser::parse2(header, input).ok()?;
    Some((head.krate, head.vis, head.name))
}

/// The header of the macro input, `<runtime path> ; <attrs> <vis> model Name`: parsed alike for
/// the model and for the fallback emitted when the model's body does not parse.
struct Header {
    krate: TokenStream,
    attrs: Vec<Attribute>,
    vis: Visibility,
    name: Ident,
}

impl Parse for Header {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        // The runtime path arrives first, ended by `;` (inserted by `furuta_core::pendulum!`).
        let mut krate = TokenStream::new();
        while !input.peek(Token![;]) {
            if input.is_empty() {
                return Err(input.error(msg::expected_runtime_path()));
            }
            krate.extend([input.parse::<TokenTree>()?]);
        }
        if !is_path(&krate) {
            return Err(syn::Error::new_spanned(
                &krate,
                msg::expected_runtime_path(),
            ));
        }
        input.parse::<Token![;]>()?;
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        expect::<kw::model>(input, msg::expected_model())?;
        let name: Ident = input.parse()?;
        Ok(Header {
            krate,
            attrs,
            vis,
            name,
        })
    }
}

/// True when `tokens` is a path `(::)? name (:: name)*` (a name may be `$crate`, `crate`,
/// `self` or `super`, but no other keyword), which the emitted code prefixes to the runtime's
/// items.
fn is_path(tokens: &TokenStream) -> bool {
    let segment = |t: Option<&TokenTree>| match t {
        Some(TokenTree::Ident(id)) => {
            let s = id.to_string();
            matches!(s.as_str(), "$crate" | "crate" | "self" | "super")
                || syn::parse2::<Ident>(quote::quote!(#id)).is_ok()
        }
        _ => false,
    };
    let tts: Vec<TokenTree> = tokens.clone().into_iter().collect();
    let colons = |i: usize| {
        matches!((tts.get(i), tts.get(i + 1)),
            (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b)))
                if a.as_char() == ':' && a.spacing() == proc_macro2::Spacing::Joint && b.as_char() == ':')
    };
    let mut i = if colons(0) { 2 } else { 0 };
    loop {
        if !segment(tts.get(i)) {
            return false;
        }
        i += 1;
        if i == tts.len() {
            return true;
        }
        if !colons(i) {
            return false;
        }
        i += 2;
    }
}

impl Parse for Model {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let Header {
            krate,
            attrs,
            vis,
            name,
        } = input.parse()?;
        let body;
        braced!(body in input);
        let mut sections = Vec::new();
        while !body.is_empty() {
            let span = body.span();
            sections.push((span, body.parse()?));
        }
        if !input.is_empty() {
            return Err(input.error(msg::tokens_after_model()));
        }
        Ok(Model {
            krate,
            attrs,
            vis,
            name,
            sections,
        })
    }
}

/// Parses a `T` (a keyword or token), or fails with `message` at the token found instead.
fn expect<T: Parse>(input: ParseStream, message: &str) -> syn::Result<T> {
    input
        .parse::<T>()
        .map_err(|e| syn::Error::new(e.span(), message))
}

/// The doc comments before an item; any other attribute is refused at its span (it would be
/// dropped, or pasted where it could remove code the generated methods read).
fn doc_comments(input: ParseStream) -> syn::Result<Vec<Attribute>> {
    let attrs = input.call(Attribute::parse_outer)?;
    for a in &attrs {
        if !a.path().is_ident("doc") {
            return Err(syn::Error::new_spanned(a, msg::attribute_not_doc()));
        }
    }
    Ok(attrs)
}

fn braced_list<T: Parse>(input: ParseStream) -> syn::Result<Vec<T>> {
    let content;
    braced!(content in input);
    let items = Punctuated::<T, Token![,]>::parse_terminated(&content)?;
    Ok(items.into_iter().collect())
}

impl Parse for Section {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let look = input.lookahead1();
        // `keyword { item, … }` sections, peeked in this order (the order the error lists).
        macro_rules! lists {
            ($($kw:ident => $variant:ident),*) => {
                $(
                    if look.peek(kw::$kw) {
                        input.parse::<kw::$kw>()?;
                        return Ok(Section::$variant(braced_list(input)?));
                    }
                )*
            };
        }
        lists!(
            parameters => Parameters,
            links => Links,
            masses => Masses,
            torques => Torques,
            bodies => Bodies,
            friction => Friction,
            motors => Motors,
            definitions => Definitions
        );
        if look.peek(kw::gravity) {
            input.parse::<kw::gravity>()?;
            let e = parse_expr(input)?;
            input.parse::<Token![;]>()?;
            return Ok(Section::Gravity(e));
        }
        Err(look.error())
    }
}

impl Parse for Parameter {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let kind: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        let neg = input.parse::<Option<Token![-]>>()?;
        let (text, span) = number(input, msg::default_not_number())?;
        // The digits of a Rust literal (suffix refused) always read as an `f64` (∞ when too
        // large, reported by the checker).
        let value: f64 = text.parse().unwrap_or(f64::NAN);
        Ok(Parameter {
            docs,
            name,
            kind,
            default: if neg.is_some() { -value } else { value },
            default_span: span,
        })
    }
}

impl Parse for Link {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let manifold: Ident = input.parse()?;
        Ok(Link {
            docs,
            name,
            manifold,
        })
    }
}

impl Parse for Mass {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let mass = parse_expr(input)?;
        expect::<kw::at>(input, msg::expected_mass_position())?;
        let position = parse_expr(input)?;
        Ok(Mass {
            docs,
            name,
            mass,
            position,
        })
    }
}

impl Parse for Torque {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        expect::<kw::on>(input, msg::expected_link_after_on())?;
        let link: Ident = input.parse()?;
        Ok(Torque { docs, name, link })
    }
}

/// `[e, e, …]`: the expressions and the bracket's span; `missing` is the message without `[`.
fn bracketed_exprs(input: ParseStream, missing: &str) -> syn::Result<(Vec<Expr>, Span)> {
    if !input.peek(syn::token::Bracket) {
        return Err(input.error(missing));
    }
    let content;
    let bracket = syn::bracketed!(content in input);
    let items = Punctuated::<Expr, Token![,]>::parse_terminated_with(&content, parse_expr)?;
    Ok((items.into_iter().collect(), bracket.span.join()))
}

impl Parse for Body {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let mass = parse_expr(input)?;
        expect::<kw::at>(input, msg::expected_body_position())?;
        let position = parse_expr(input)?;
        let rotation = if input.peek(kw::axes) {
            let keyword = input.parse::<kw::axes>()?.span;
            let (axes, axes_span) = bracketed_exprs(input, msg::expected_axes())?;
            expect::<kw::inertia>(input, msg::expected_frame_inertia())?;
            let (moments, moments_span) = bracketed_exprs(input, msg::expected_moments())?;
            BodyRotation::Frame {
                keyword,
                axes,
                axes_span,
                moments,
                moments_span,
            }
        } else if input.peek(kw::axis) {
            let keyword = input.parse::<kw::axis>()?.span;
            let axis = parse_expr(input)?;
            expect::<kw::inertia>(input, msg::expected_axis_inertia())?;
            let moment = parse_expr(input)?;
            BodyRotation::Axis {
                keyword,
                axis,
                moment,
            }
        } else {
            return Err(input.error(msg::expected_rotation()));
        };
        Ok(Body {
            docs,
            name,
            mass,
            position,
            rotation,
        })
    }
}

impl Parse for Definition {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        expect::<Token![=]>(input, msg::expected_definition())?;
        let value = parse_expr(input)?;
        Ok(Definition { docs, name, value })
    }
}

impl Parse for Friction {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let coefficient = parse_expr(input)?;
        expect::<kw::on>(input, msg::expected_damped_link())?;
        let link: Ident = input.parse()?;
        Ok(Friction {
            docs,
            coefficient,
            link,
        })
    }
}

impl Parse for Motor {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let docs = doc_comments(input)?;
        let name: Ident = input.parse()?;
        expect::<kw::on>(input, msg::expected_link_after_on())?;
        let link: Ident = input.parse()?;
        if !input.peek(syn::token::Paren) {
            return Err(input.error(msg::expected_motor_constants()));
        }
        let content;
        let paren = parenthesized!(content in input);
        let pair = |input: ParseStream| -> syn::Result<(Ident, Expr)> {
            let key: Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            Ok((key, parse_expr(input)?))
        };
        let items = Punctuated::<(Ident, Expr), Token![,]>::parse_terminated_with(&content, pair)?;
        Ok(Motor {
            docs,
            name,
            link,
            constants: items.into_iter().collect(),
            paren: paren.span.join(),
        })
    }
}

/// A number literal: its decimal digits as written (underscores dropped) and its span. The
/// same rule holds wherever a number is written: a suffix (`1.0f32`, `2u8`) is refused, and
/// any other literal is refused with `not_number`.
fn number(input: ParseStream, not_number: &str) -> syn::Result<(String, Span)> {
    let lit: syn::Lit = input.parse()?;
    let (digits, suffix) = match &lit {
        syn::Lit::Float(f) => (f.base10_digits(), f.suffix()),
        syn::Lit::Int(i) => (i.base10_digits(), i.suffix()),
        other => return Err(syn::Error::new(other.span(), not_number)),
    };
    if !suffix.is_empty() {
        return Err(syn::Error::new(lit.span(), msg::number_suffix(suffix)));
    }
    Ok((digits.to_string(), lit.span()))
}

// ----- expressions -----------------------------------------------------------------------------
//
// expr    := term (('+' | '-') term)*
// term    := unary ('*' unary)*
// unary   := '-' unary | postfix
// postfix := primary ('^' 'T')*
// primary := number | name | name '(' expr ')' | '(' expr ')'

/// Parses an expression (stops at `,`, `;`, `at` or the end of the group).
pub fn parse_expr(input: ParseStream) -> syn::Result<Expr> {
    let mut lhs = parse_term(input)?;
    loop {
        let op = if input.peek(Token![+]) {
            BinOp::Add
        } else if input.peek(Token![-]) {
            BinOp::Sub
        } else {
            break;
        };
        let span = input.span();
        if op == BinOp::Add {
            input.parse::<Token![+]>()?;
        } else {
            input.parse::<Token![-]>()?;
        }
        let rhs = parse_term(input)?;
        lhs = Expr::Binary {
            op,
            span,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
        };
    }
    Ok(lhs)
}

fn parse_term(input: ParseStream) -> syn::Result<Expr> {
    let mut lhs = parse_unary(input)?;
    while input.peek(Token![*]) {
        let span = input.span();
        input.parse::<Token![*]>()?;
        let rhs = parse_unary(input)?;
        lhs = Expr::Binary {
            op: BinOp::Mul,
            span,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
        };
    }
    if input.peek(Token![/]) {
        return Err(input.error(msg::division()));
    }
    Ok(lhs)
}

fn parse_unary(input: ParseStream) -> syn::Result<Expr> {
    if input.peek(Token![-]) {
        let span = input.span();
        input.parse::<Token![-]>()?;
        let arg = parse_unary(input)?;
        return Ok(Expr::Neg {
            span,
            arg: Box::new(arg),
        });
    }
    let mut e = parse_primary(input)?;
    while input.peek(Token![^]) {
        let span = input.span();
        input.parse::<Token![^]>()?;
        let t = expect::<kw::T>(input, msg::expected_transpose())?;
        e = Expr::Transpose {
            span,
            t: t.span,
            arg: Box::new(e),
        };
    }
    Ok(e)
}

fn parse_primary(input: ParseStream) -> syn::Result<Expr> {
    if input.peek(syn::token::Paren) {
        let content;
        let paren = parenthesized!(content in input);
        let e = parse_expr(&content)?;
        if !content.is_empty() {
            return Err(content.error(msg::expected_close_paren()));
        }
        return Ok(Expr::Paren {
            span: paren.span.join(),
            arg: Box::new(e),
        });
    }
    if input.peek(syn::Lit) {
        let (text, span) = number(input, msg::expected_number())?;
        return Ok(Expr::Number { text, span });
    }
    if input.peek(Ident) {
        let name: Ident = input.parse()?;
        if input.peek(syn::token::Paren) {
            let content;
            let paren = parenthesized!(content in input);
            let arg = parse_expr(&content)?;
            if !content.is_empty() {
                return Err(content.error(msg::expected_close_paren()));
            }
            return Ok(Expr::Hat {
                name,
                paren: paren.span.join(),
                arg: Box::new(arg),
            });
        }
        return Ok(Expr::Name(name));
    }
    Err(input.error(msg::expected_primary()))
}
