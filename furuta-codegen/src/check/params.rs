//! Step 3 of the checker: parameters (kinds and defaults) and links (manifolds).

use super::names::Declared;
use super::{Link, Manifold, Name, Param, ParamKind};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast;

/// Checks the parameters' kinds and defaults, declaring their names.
pub(super) fn check_params(
    params: Vec<ast::Parameter>,
    names: &mut Declared,
    cx: &mut Diagnostics,
) -> Vec<Param> {
    let mut out = Vec::new();
    for (i, p) in params.into_iter().enumerate() {
        names.declare(&p.name, Name::Param(i), cx);
        let written = p.kind.to_string();
        let kind = match ParamKind::ALL.iter().find(|k| k.name() == written) {
            Some(&k) => k,
            None => {
                cx.error(p.kind.span(), msg::unknown_kind(&written));
                ParamKind::Real
            }
        };
        check_default(&p, kind, cx);
        out.push(Param {
            name: p.name,
            kind,
            default: p.default,
            docs: p.docs,
        });
    }
    out
}

/// Reports a default outside its kind's range.
fn check_default(p: &ast::Parameter, kind: ParamKind, cx: &mut Diagnostics) {
    if !p.default.is_finite() {
        cx.error(p.default_span, msg::nonfinite_default(&p.name, p.default));
    } else if kind.positive() && p.default <= 0.0 {
        cx.error(
            p.default_span,
            msg::nonpositive_default(&p.name, kind.name(), p.default),
        );
    } else if kind.non_negative() && p.default < 0.0 {
        cx.error(
            p.default_span,
            msg::negative_default(&p.name, kind.name(), p.default),
        );
    }
}

/// Checks the links' manifolds, declaring their names. A link on an unknown manifold (reported)
/// is kept as S¹ with `false` in the second vector, so that nothing else reports on it.
pub(super) fn check_links(
    links: Vec<ast::Link>,
    names: &mut Declared,
    cx: &mut Diagnostics,
) -> (Vec<Link>, Vec<bool>) {
    let mut out = Vec::new();
    let mut known = Vec::new();
    for (i, l) in links.into_iter().enumerate() {
        names.declare(&l.name, Name::Link(i), cx);
        let manifold = match l.manifold.to_string().as_str() {
            "S1" => Some(Manifold::S1),
            "S2" => Some(Manifold::S2),
            other => {
                cx.error(l.manifold.span(), msg::unknown_manifold(other));
                None
            }
        };
        known.push(manifold.is_some());
        out.push(Link {
            name: l.name,
            manifold: manifold.unwrap_or(Manifold::S1),
            docs: l.docs,
        });
    }
    (out, known)
}
