//! The regressor form of the equations of motion: `(I − q_i q_iᵀ) E_i = Y(q, q̇, q̈, u) · π(p)`.
//!
//! Every term of the Euler–Lagrange expressions `E_i = Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i` is a
//! rational coefficient times a monomial in the parameters (and the derived parameters such as
//! `1/Rm`) times a monomial in the state and the inputs. Grouping the terms by their parameter
//! monomial splits each `E_i` exactly into `Σ_k e_ik(q, q̇, q̈, u) π_k(p)`: the products `π_k` are
//! the distinct parameter monomials the derivation produced (`1` for a torque input, whose term
//! carries no parameter), and column `k` of `Y` is `e_k` projected link by link as `residual`
//! projects `E`. Nothing is fitted or approximated: `Y · π` is the tangential part of
//! `residual`, to round-off, at every `(q, q̇, q̈, u)`.

use super::body::Body;
use super::{from_entries, mat_ty, vec_ty, EmitCtx, Method};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::poly::{int, Monomial, PMat, Poly, Sym};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::collections::BTreeMap;

/// The split `E = Σ_k e_k π_k` of the stacked Euler–Lagrange expressions.
pub struct Split {
    /// The parameter monomials `π_k`, in the order of `Monomial`'s ordering (parameters in
    /// declaration order, then the derived parameters).
    pub products: Vec<Monomial>,
    /// `e_k` for each product: the stacked coefficients (NQ × 1), polynomials in the state and
    /// the inputs only.
    pub columns: Vec<PMat>,
}

/// Whether a symbol is a parameter or a derived parameter.
fn is_parameter(s: Sym) -> bool {
    matches!(s, Sym::Param(_) | Sym::Derived(_))
}

/// A symbol and its power in a monomial.
type Factor = (Sym, u32);

/// Splits the stacked `E_i` by parameter monomial.
pub fn split(mech: &Mechanics) -> Split {
    let stacked: Vec<&Poly> = mech.equations.iter().flat_map(|e| e.data.iter()).collect();
    let nq = stacked.len();
    let mut by_product: BTreeMap<Monomial, Vec<Poly>> = BTreeMap::new();
    for (row, p) in stacked.iter().enumerate() {
        for (m, c) in p.terms() {
            let (params, state): (Vec<Factor>, Vec<Factor>) =
                m.factors().iter().partition(|(s, _)| is_parameter(*s));
            let col = by_product
                .entry(Monomial::from_factors(params))
                .or_insert_with(|| vec![Poly::zero(); nq]);
            col[row].add_term(Monomial::from_factors(state), c.clone());
        }
    }
    by_product.retain(|_, col| col.iter().any(|p| !p.is_zero()));
    let (products, columns) = by_product
        .into_iter()
        .map(|(m, col)| (m, PMat::column(col)))
        .unzip();
    Split { products, columns }
}

/// The name of a product: its parameters joined by `*` (powers as `^n`), a derived reciprocal
/// as a division (`kt*km/Rm`, `1/Rm`), the empty product as `1`.
pub fn product_name(names: &Names, m: &Monomial) -> String {
    let mut num = Vec::new();
    let mut den = Vec::new();
    for &(s, e) in m.factors() {
        let (list, name) = match s {
            Sym::Param(i) => (&mut num, names.params[i as usize].clone()),
            Sym::Derived(i) => match names.derived[i as usize] {
                crate::check::Derived::Reciprocal(p) => (&mut den, names.params[p].clone()),
            },
            _ => unreachable!("a product holds parameters only"),
        };
        list.push(if e == 1 { name } else { format!("{name}^{e}") });
    }
    let head = if num.is_empty() {
        "1".to_string()
    } else {
        num.join("*")
    };
    den.iter().fold(head, |acc, d| format!("{acc}/{d}"))
}

/// A product as `(parameter index, exponent)` pairs, a derived reciprocal `1/p` as exponent −1
/// of `p` (merged with `p`'s own, in parameter order).
pub fn exponents(names: &Names, m: &Monomial) -> Vec<(usize, i32)> {
    let mut out: BTreeMap<usize, i32> = BTreeMap::new();
    for &(s, e) in m.factors() {
        let (i, e) = match s {
            Sym::Param(i) => (i as usize, e as i32),
            Sym::Derived(i) => match names.derived[i as usize] {
                crate::check::Derived::Reciprocal(p) => (p, -(e as i32)),
            },
            _ => unreachable!("a product holds parameters only"),
        };
        *out.entry(i).or_default() += e;
    }
    out.into_iter().filter(|&(_, e)| e != 0).collect()
}

/// The names of all products, in order.
pub fn product_names(names: &Names, split: &Split) -> Vec<String> {
    split
        .products
        .iter()
        .map(|m| product_name(names, m))
        .collect()
}

/// `regressor` and `products`, for the generated `impl`.
pub fn methods(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let s = split(mech);
    vec![regressor(ctx, names, mech, &s), products(ctx, names, &s)]
}

/// `regressor(q, q̇, q̈, u)`: column `k` is `e_k` projected link by link, `(I − q_i q_iᵀ) e_ik`.
fn regressor(ctx: &EmitCtx, names: &Names, mech: &Mechanics, s: &Split) -> Method {
    let (nq, np) = (ctx.nq, s.products.len());
    let vq = vec_ty(ctx, nq);
    let vu = vec_ty(ctx, names.inputs.len());
    let ty = mat_ty(ctx, nq, np);
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = s.columns.iter().flat_map(|c| c.data.iter()).collect();
    let roots = b.roots(&refs);
    let mut locals: Vec<Option<Ident>> = Vec::with_capacity(roots.len());
    for (i, (r, p)) in roots.into_iter().zip(&refs).enumerate() {
        if p.is_zero() {
            locals.push(None);
            continue;
        }
        let e = b.expr(r);
        let n = format_ident!("_e{}", i);
        b.bind_named(&n, e);
        locals.push(Some(n));
    }
    // Entries in column order: entry (row, k) of column k.
    let mut cols: Vec<Vec<TokenStream>> = Vec::with_capacity(np);
    for k in 0..np {
        let mut col = Vec::with_capacity(nq);
        for (l, link) in mech.links.iter().enumerate() {
            let off = ctx.offsets[l];
            let e: Vec<&Option<Ident>> = (0..link.q.len())
                .map(|c| &locals[k * nq + off + c])
                .collect();
            if e.iter().all(|x| x.is_none()) {
                let zero = b.konst(&int(0));
                col.extend((0..link.q.len()).map(|_| zero.clone()));
                continue;
            }
            let q: Vec<TokenStream> = link
                .q
                .iter()
                .map(|&sym| {
                    b.use_sym(sym);
                    let n = names.rust(sym);
                    quote!(#n)
                })
                .collect();
            // `q_iᵀ e_ik` over the nonzero components only.
            let terms: Vec<TokenStream> = e
                .iter()
                .zip(&q)
                .filter_map(|(x, qc)| x.as_ref().map(|n| b.mul(qc, &quote!(#n))))
                .collect();
            let normal = b.sum_of(terms).unwrap_or_default();
            let nn = b.bind(normal);
            for (x, qc) in e.iter().zip(&q) {
                let qn = b.mul(qc, &quote!(#nn));
                col.push(match x {
                    Some(n) => b.sub(&quote!(#n), &qn),
                    None => b.neg(&qn),
                });
            }
        }
        cols.push(col);
    }
    let entries: Vec<TokenStream> = (0..nq)
        .flat_map(|r| cols.iter().map(move |c| c[r].clone()))
        .collect();
    let ret = from_entries(ctx, nq, np, entries);
    let (body, ops) = b.finish(ctx);
    let doc = format!(
        " The regressor `Y(q, q̇, q̈, u)` (NQ × {np}): `Y · products()` is the tangential part of \
         `residual`, `(I − q_i q_iᵀ) E_i` link by link, exactly (the products are named by \
         `REGRESSOR_PRODUCTS`). Linear in the products, so parameters enter a fit through \
         `products()` only."
    );
    Method {
        name: "regressor".into(),
        tokens: quote! {
            #[doc = #doc]
            #[inline]
            #[must_use]
            pub fn regressor(&self, q: &#vq, qd: &#vq, qdd: &#vq, input: &#vu) -> #ty {
                #body
                #ret
            }
        },
        ops,
    }
}

/// `products()`: the parameter products `π_k(p)`, in the order of `REGRESSOR_PRODUCTS`.
fn products(ctx: &EmitCtx, names: &Names, s: &Split) -> Method {
    let np = s.products.len();
    let ty = vec_ty(ctx, np);
    let mut b = Body::new(names);
    let polys: Vec<Poly> = s
        .products
        .iter()
        .map(|m| {
            let mut p = Poly::zero();
            p.add_term(m.clone(), int(1));
            p
        })
        .collect();
    let refs: Vec<&Poly> = polys.iter().collect();
    let roots = b.roots(&refs);
    let entries: Vec<TokenStream> = roots.into_iter().map(|r| b.expr(r)).collect();
    let ret = from_entries(ctx, np, 1, entries);
    let (body, ops) = b.finish(ctx);
    Method {
        name: "products".into(),
        tokens: quote! {
            /// The parameter products `π(p)` of the regressor form, in the order of
            /// `REGRESSOR_PRODUCTS`: `regressor(q, q̇, q̈, u) * products()` is the tangential part
            /// of `residual`.
            #[inline]
            #[must_use]
            pub fn products(&self) -> #ty {
                #body
                #ret
            }
        },
        ops,
    }
}

/// The constant `REGRESSOR_PRODUCTS` (inherent, beside the other constants).
pub fn constants(name: &syn::Ident, names: &Names, mech: &Mechanics) -> TokenStream {
    let s = split(mech);
    let list = product_names(names, &s);
    let exps = s.products.iter().map(|m| {
        let fs = exponents(names, m)
            .into_iter()
            .map(|(i, e)| quote!((#i, #e)));
        quote!(&[#(#fs),*])
    });
    quote! {
        #[allow(non_snake_case)]
        impl<Scalar> #name<Scalar> {
            /// Names of the parameter products `π` of the regressor form, in the order of
            /// `products()` and of the columns of `regressor` (`1` is the product of a torque
            /// input's term, which carries no parameter).
            pub const REGRESSOR_PRODUCTS: &'static [&'static str] = &[#(#list),*];
            /// Each product of `REGRESSOR_PRODUCTS` as `(parameter index, exponent)` pairs: the
            /// product is `Π p_i^e` (a reciprocal such as `1/Rm` has exponent −1), so its
            /// derivatives in the parameters are exact.
            pub const REGRESSOR_EXPONENTS: &'static [&'static [(usize, i32)]] = &[#(#exps),*];
        }
    }
}

/// The `Regressor` implementation, forwarding to the inherent methods.
pub fn trait_impl(ctx: &EmitCtx, name: &syn::Ident, nu: usize, mech: &Mechanics) -> TokenStream {
    let krate = &ctx.krate;
    let nq = ctx.nq;
    let np = split(mech).products.len();
    let na = quote!(#krate::__private::nalgebra);
    let v = |n: usize| quote!(&#na::SVector<Scalar, #n>);
    let (vq, vu) = (v(nq), v(nu));
    quote! {
        impl<Scalar: #na::RealField + Copy> #krate::Regressor<#nq, #nu> for #name<Scalar> {
            const PRODUCTS: &'static [&'static str] = Self::REGRESSOR_PRODUCTS;
            const EXPONENTS: &'static [&'static [(usize, i32)]] = Self::REGRESSOR_EXPONENTS;
            #[inline]
            fn regressor_into(&self, q: #vq, qd: #vq, qdd: #vq, input: #vu, out: &mut [Scalar]) {
                let y: #na::SMatrix<Scalar, #nq, #np> = Self::regressor(self, q, qd, qdd, input);
                out.copy_from_slice(y.as_slice());
            }
            #[inline]
            fn products_into(&self, out: &mut [Scalar]) {
                out.copy_from_slice(Self::products(self).as_slice());
            }
        }
    }
}
