//! Proofs that a body's declared orientation is a rotation wherever the links are unit vectors.
//!
//! The axes are polynomial in the link components, so `RᵀR − I` and `det R − 1` are polynomials;
//! they vanish on the whole manifold when they lie in the ideal of the link constraints
//! `|q_i|² − 1`, which their normal form decides exactly
//! ([`crate::symbolic::passes::manifold::normal_form`]). No sampling, no tolerance.

use super::lower::{hat, lower};
use super::TExpr;
use crate::errors::{msg, Diagnostics};
use crate::parse::ast::Extent;
use crate::symbolic::passes::manifold::{normal_form, LinkSyms};
use crate::symbolic::poly::{PMat, Poly, Sym};
use proc_macro2::Span;
use syn::Ident;

/// Proves that the three `axes` are the columns of a rotation matrix on the manifold
/// (orthonormal and right-handed); reports at `extent` and returns false otherwise.
pub fn prove_rotation(
    body: &Ident,
    axes: &[TExpr],
    links: &[LinkSyms],
    extent: Extent,
    cx: &mut Diagnostics,
) -> bool {
    let cols: Vec<PMat> = axes.iter().map(|a| lower(a, links)).collect();
    for i in 0..3 {
        for j in i..3 {
            let mut p = cols[i].dot(&cols[j]);
            if i == j {
                p = p.sub(&Poly::int(1));
            }
            if !normal_form(&p, links).is_zero() {
                let what = if i == j {
                    format!("|axis {}|² = 1", i + 1)
                } else {
                    format!("axis {} · axis {} = 0", i + 1, j + 1)
                };
                cx.error_at(extent, msg::axes_not_orthonormal(body, what));
                return false;
            }
        }
    }
    // Orthonormal columns have det ±1; det R = (r1 × r2) · r3.
    let cross = hat(&cols[0]).mul(&cols[1]);
    let det = cross.dot(&cols[2]);
    if !normal_form(&det.sub(&Poly::int(1)), links).is_zero() {
        cx.error_at(extent, msg::axes_left_handed(body));
        return false;
    }
    true
}

/// Proves that `axis` is a unit vector on the manifold; reports at `extent` otherwise.
pub fn prove_unit(
    body: &Ident,
    axis: &TExpr,
    links: &[LinkSyms],
    extent: Extent,
    cx: &mut Diagnostics,
) -> bool {
    let u = lower(axis, links);
    if normal_form(&u.dot(&u).sub(&Poly::int(1)), links).is_zero() {
        true
    } else {
        cx.error_at(extent, msg::axis_not_unit(body));
        false
    }
}

/// Checks the triangle inequality `J_k ≤ J_i + J_j` of principal moments with the default
/// parameters (every rigid body satisfies it; it makes `J_d = ½ tr(J) I − J` non-negative).
pub fn check_triangle(
    body: &Ident,
    moments: &[TExpr],
    defaults: &[f64],
    span: Span,
    cx: &mut Diagnostics,
) -> bool {
    let values: Vec<f64> = moments
        .iter()
        .map(|j| {
            lower(j, &[]).data[0].eval(&|s| match s {
                Sym::Param(i) => defaults.get(i as usize).copied().unwrap_or(f64::NAN),
                _ => f64::NAN,
            })
        })
        .collect();
    // A negative or non-finite moment comes from a default reported already (a negative
    // `inertia`): checking it again would only add a follow-on error.
    if values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return true;
    }
    let total: f64 = values.iter().sum();
    for (k, &v) in values.iter().enumerate() {
        // A relative tolerance for defaults such as J2a = J2p + J2n written in decimals.
        if v - (total - v) > 1e-12 * total.abs() {
            cx.error(span, msg::triangle_inequality(body, k + 1));
            return false;
        }
    }
    true
}
