//! Stage 1: tokens → [`ast::Model`]. Only syntax is checked here; names and shapes are the
//! checker's business.

pub mod ast;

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

/// The visibility and name of a model whose body may not parse (for the fallback type emitted
/// with its errors); `None` when even the header `<path>; <attrs> <vis> model Name` does not.
pub fn parse_header(input: TokenStream) -> Option<(Visibility, Ident)> {
    let header = |input: ParseStream| -> syn::Result<(Visibility, Ident)> {
        while !input.peek(Token![;]) {
            input.parse::<TokenTree>()?;
        }
        input.parse::<Token![;]>()?;
        input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input.parse::<kw::model>()?;
        let name: Ident = input.parse()?;
        input.step(|cursor| {
            let mut rest = *cursor;
            while let Some((_, next)) = rest.token_tree() {
                rest = next;
            }
            Ok(((), rest))
        })?;
        Ok((vis, name))
    };
    syn::parse::Parser::parse2(header, input).ok()
}

/// True when `tokens` is a path `(::)? name (:: name)*` (a name may be `$crate`), which the
/// emitted code prefixes to the runtime's items.
fn is_path(tokens: &TokenStream) -> bool {
    let tts: Vec<TokenTree> = tokens.clone().into_iter().collect();
    let colons = |i: usize| {
        matches!((tts.get(i), tts.get(i + 1)),
            (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b)))
                if a.as_char() == ':' && a.spacing() == proc_macro2::Spacing::Joint && b.as_char() == ':')
    };
    let mut i = if colons(0) { 2 } else { 0 };
    loop {
        if !matches!(tts.get(i), Some(TokenTree::Ident(_))) {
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
        // The runtime path arrives first, ended by `;` (inserted by `furuta_core::pendulum!`).
        let mut krate = TokenStream::new();
        loop {
            if input.is_empty() {
                return Err(input.error("expected the runtime path followed by `;`"));
            }
            if input.peek(Token![;]) {
                input.parse::<Token![;]>()?;
                break;
            }
            let tt: TokenTree = input.parse()?;
            krate.extend(std::iter::once(tt));
        }
        if !is_path(&krate) {
            return Err(syn::Error::new_spanned(
                &krate,
                "expected the runtime path (such as `::furuta_core`) before `;`",
            ));
        }
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input
            .parse::<kw::model>()
            .map_err(|e| syn::Error::new(e.span(), "expected `model Name { … }`"))?;
        let name: Ident = input.parse()?;
        let body;
        braced!(body in input);
        let mut sections = Vec::new();
        while !body.is_empty() {
            let span = body.span();
            sections.push((span, body.parse()?));
        }
        if !input.is_empty() {
            return Err(input.error("unexpected tokens after the model; one model per `pendulum!`"));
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

fn braced_list<T: Parse>(input: ParseStream) -> syn::Result<Vec<T>> {
    let content;
    braced!(content in input);
    let items = Punctuated::<T, Token![,]>::parse_terminated(&content)?;
    Ok(items.into_iter().collect())
}

impl Parse for Section {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let look = input.lookahead1();
        if look.peek(kw::parameters) {
            input.parse::<kw::parameters>()?;
            Ok(Section::Parameters(braced_list(input)?))
        } else if look.peek(kw::links) {
            input.parse::<kw::links>()?;
            Ok(Section::Links(braced_list(input)?))
        } else if look.peek(kw::masses) {
            input.parse::<kw::masses>()?;
            Ok(Section::Masses(braced_list(input)?))
        } else if look.peek(kw::torques) {
            input.parse::<kw::torques>()?;
            Ok(Section::Torques(braced_list(input)?))
        } else if look.peek(kw::bodies) {
            input.parse::<kw::bodies>()?;
            Ok(Section::Bodies(braced_list(input)?))
        } else if look.peek(kw::friction) {
            input.parse::<kw::friction>()?;
            Ok(Section::Friction(braced_list(input)?))
        } else if look.peek(kw::motors) {
            input.parse::<kw::motors>()?;
            Ok(Section::Motors(braced_list(input)?))
        } else if look.peek(kw::definitions) {
            input.parse::<kw::definitions>()?;
            Ok(Section::Definitions(braced_list(input)?))
        } else if look.peek(kw::gravity) {
            input.parse::<kw::gravity>()?;
            let e = parse_expr(input)?;
            input.parse::<Token![;]>()?;
            Ok(Section::Gravity(e))
        } else {
            Err(look.error())
        }
    }
}

impl Parse for Parameter {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let kind: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        let neg = input.parse::<Option<Token![-]>>()?;
        let lit: syn::Lit = input.parse()?;
        let (value, span) = match &lit {
            syn::Lit::Float(f) => (f.base10_parse::<f64>()?, f.span()),
            syn::Lit::Int(i) => (i.base10_parse::<f64>()?, i.span()),
            other => {
                return Err(syn::Error::new(
                    other.span(),
                    "a parameter's default must be a number",
                ))
            }
        };
        Ok(Parameter {
            attrs,
            name,
            kind,
            default: if neg.is_some() { -value } else { value },
            default_span: span,
        })
    }
}

impl Parse for Link {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let manifold: Ident = input.parse()?;
        Ok(Link { name, manifold })
    }
}

impl Parse for Mass {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let mass = parse_expr(input)?;
        input
            .parse::<kw::at>()
            .map_err(|e| syn::Error::new(e.span(), "expected `at` and the mass's position"))?;
        let position = parse_expr(input)?;
        Ok(Mass {
            name,
            mass,
            position,
        })
    }
}

impl Parse for Torque {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input
            .parse::<kw::on>()
            .map_err(|e| syn::Error::new(e.span(), "expected `on` and a link name"))?;
        let link: Ident = input.parse()?;
        Ok(Torque { name, link })
    }
}

/// `[e, e, …]`: the expressions and the bracket's span.
fn bracketed_exprs(input: ParseStream, what: &str) -> syn::Result<(Vec<Expr>, Span)> {
    if !input.peek(syn::token::Bracket) {
        return Err(input.error(format!("expected `[` and the {what}")));
    }
    let content;
    let bracket = syn::bracketed!(content in input);
    let items = Punctuated::<Expr, Token![,]>::parse_terminated_with(&content, parse_expr)?;
    Ok((items.into_iter().collect(), bracket.span.join()))
}

impl Parse for Body {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![:]>()?;
        let mass = parse_expr(input)?;
        input.parse::<kw::at>().map_err(|e| {
            syn::Error::new(e.span(), "expected `at` and the body's centre of mass")
        })?;
        let position = parse_expr(input)?;
        let rotation = if input.peek(kw::axes) {
            let keyword = input.parse::<kw::axes>()?.span;
            let (axes, axes_span) = bracketed_exprs(input, "three axes of the body")?;
            input.parse::<kw::inertia>().map_err(|e| {
                syn::Error::new(e.span(), "expected `inertia [Ja, Jb, Jc]` after the axes")
            })?;
            let (moments, moments_span) =
                bracketed_exprs(input, "three principal moments of inertia")?;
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
            input.parse::<kw::inertia>().map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "expected `inertia J` (the transverse moment) after the axis",
                )
            })?;
            let moment = parse_expr(input)?;
            BodyRotation::Axis {
                keyword,
                axis,
                moment,
            }
        } else {
            return Err(input.error(
                "expected `axes [a, b, c] inertia [Ja, Jb, Jc]` or `axis u inertia J` after the centre of mass (a body without rotational inertia is a point mass: declare it in `masses`)",
            ));
        };
        Ok(Body {
            name,
            mass,
            position,
            rotation,
        })
    }
}

impl Parse for Definition {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input.parse::<Token![=]>().map_err(|e| {
            syn::Error::new(e.span(), "expected `=` and the definition's expression")
        })?;
        let value = parse_expr(input)?;
        Ok(Definition { name, value })
    }
}

impl Parse for Friction {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let coefficient = parse_expr(input)?;
        input.parse::<kw::on>().map_err(|e| {
            syn::Error::new(e.span(), "expected `on` and the link whose joint is damped")
        })?;
        let link: Ident = input.parse()?;
        Ok(Friction { coefficient, link })
    }
}

impl Parse for Motor {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        input.call(Attribute::parse_outer)?;
        let name: Ident = input.parse()?;
        input
            .parse::<kw::on>()
            .map_err(|e| syn::Error::new(e.span(), "expected `on` and a link name"))?;
        let link: Ident = input.parse()?;
        if !input.peek(syn::token::Paren) {
            return Err(input.error(
                "expected the motor's constants `(kt = …, km = …, Rm = …)` after the link",
            ));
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
            name,
            link,
            constants: items.into_iter().collect(),
            paren: paren.span.join(),
        })
    }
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
        return Err(input.error(
            "division is not part of the position language; write the factor as a product (e.g. `0.5 * L2`)",
        ));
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
        let t = input
            .parse::<kw::T>()
            .map_err(|e| syn::Error::new(e.span(), "expected `T` after `^` (transpose)"))?;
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
            return Err(content.error("expected `)`"));
        }
        return Ok(Expr::Paren {
            span: paren.span.join(),
            arg: Box::new(e),
        });
    }
    if input.peek(syn::Lit) {
        let lit: syn::Lit = input.parse()?;
        return match lit {
            syn::Lit::Float(f) => {
                if !f.suffix().is_empty() {
                    return Err(syn::Error::new(f.span(), "number suffixes are not allowed"));
                }
                Ok(Expr::Number {
                    text: f.base10_digits().to_string(),
                    span: f.span(),
                })
            }
            syn::Lit::Int(i) => {
                if !i.suffix().is_empty() {
                    return Err(syn::Error::new(i.span(), "number suffixes are not allowed"));
                }
                Ok(Expr::Number {
                    text: i.base10_digits().to_string(),
                    span: i.span(),
                })
            }
            other => Err(syn::Error::new(other.span(), "expected a number")),
        };
    }
    if input.peek(Ident) {
        let name: Ident = input.parse()?;
        if input.peek(syn::token::Paren) {
            let content;
            let paren = parenthesized!(content in input);
            let arg = parse_expr(&content)?;
            if !content.is_empty() {
                return Err(content.error("expected `)`"));
            }
            return Ok(Expr::Hat {
                name,
                paren: paren.span.join(),
                arg: Box::new(arg),
            });
        }
        return Ok(Expr::Name(name));
    }
    Err(input.error("expected a number, a name or `(`"))
}
