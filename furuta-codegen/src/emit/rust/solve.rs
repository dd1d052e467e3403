//! The unrolled LDLᵀ factorisation of the reduced system and its substitutions, in a
//! fill-reducing order, with structural zeros skipped.

use super::body::{const_name, Body};
use crate::symbolic::poly::Coeff;
use num_traits::One;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::BTreeSet;

/// A fill-reducing elimination order for the LDLᵀ factorisation of a symmetric matrix whose
/// structural zeros are known (`a[i][j]` for `j ≤ i`, `None` when zero): greedy minimum degree
/// on the graph of its nonzeros, with ties broken by the lower index, so a dense matrix keeps
/// its natural order. Eliminating a node joins its remaining neighbours (the fill); nodes whose
/// neighbours are few go first, e.g. the diagonal block of a spherical link coupled only to
/// one other link.
fn elimination_order(a: &[Vec<Option<TokenStream>>]) -> Vec<usize> {
    let n = a.len();
    let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for i in 0..n {
        for j in 0..i {
            if a[i][j].is_some() {
                adj[i].insert(j);
                adj[j].insert(i);
            }
        }
    }
    let mut left: BTreeSet<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(&p) = left.iter().min_by_key(|&&i| (adj[i].len(), i)) {
        left.remove(&p);
        order.push(p);
        let nb: Vec<usize> = adj[p].iter().copied().collect();
        for &x in &nb {
            adj[x].remove(&p);
            for &y in &nb {
                if x != y {
                    adj[x].insert(y);
                }
            }
        }
    }
    order
}

/// `base − s₁ − s₂ − …` (or `−(s₁) − …` without a base); `None` when there is nothing.
pub(super) fn sum_into(
    b: &mut Body,
    base: Option<TokenStream>,
    subs: Vec<TokenStream>,
) -> Option<TokenStream> {
    let mut acc = base;
    for s in subs {
        acc = Some(match acc {
            Some(a) => b.sub(&a, &s),
            None => b.neg(&s),
        });
    }
    acc
}

/// A signed sum of terms (`true` = subtracted); `None` when there are none.
pub(super) fn signed_sum(b: &mut Body, terms: Vec<(bool, TokenStream)>) -> Option<TokenStream> {
    let (pos, neg): (Vec<_>, Vec<_>) = terms.into_iter().partition(|(n, _)| !n);
    let mut it = pos.into_iter().map(|(_, t)| t);
    let base = it.next();
    let mut acc = base;
    for p in it {
        acc = acc.map(|a| b.add(&a, &p));
    }
    sum_into(b, acc, neg.into_iter().map(|(_, t)| t).collect())
}

/// `x_i = rhs_i / a_ii` (bound as `_<x>i`) when `A` is diagonal (every diagonal entry a
/// structural nonzero, every other entry a structural zero, as in a decoupled system): one
/// division per unknown, where a pivot's reciprocal would cost one more operation for a single
/// right-hand side. `None` when `A` is not diagonal.
pub(super) fn divide_diagonal(
    b: &mut Body,
    a: &[Vec<Option<TokenStream>>],
    rhs: &[Option<TokenStream>],
    x_name: &str,
) -> Option<Vec<Option<TokenStream>>> {
    let diagonal = a
        .iter()
        .enumerate()
        .all(|(i, row)| row[i].is_some() && row[..i].iter().all(Option::is_none));
    if !diagonal {
        return None;
    }
    Some(
        rhs.iter()
            .enumerate()
            .map(|(i, r)| {
                let (r, d) = (r.as_ref()?, a[i][i].as_ref()?);
                let e = b.div(r, d);
                let nm = format_ident!("_{}{}", x_name, i);
                b.bind_named(&nm, e);
                Some(quote!(#nm))
            })
            .collect(),
    )
}

/// A factorisation of the reduced matrix `A`, bound in a body, that solves `A x = rhs` for any
/// number of right-hand sides: Cramer's rule for a 2 × 2 system (one division, for the
/// determinant, and a shorter critical path than two dependent pivots), an unrolled LDLᵀ
/// otherwise.
pub(super) enum Factorisation {
    /// `A⁻¹ = adj(A) / det A`.
    Cramer(Cramer),
    /// `P A Pᵀ = L D Lᵀ`.
    Ldl(Ldl),
}

impl Factorisation {
    /// Factorises the symmetric matrix whose lower triangle is `a` (`a[i][j]`, `j ≤ i`).
    pub(super) fn new(b: &mut Body, a: &[Vec<Option<TokenStream>>]) -> Self {
        if let [r0, r1] = a {
            if let (Some(a00), Some(a11)) = (&r0[0], &r1[1]) {
                let (a00, a10, a11) = (a00.clone(), r1[0].clone(), a11.clone());
                return Factorisation::Cramer(Cramer::factorise(b, a00, a10, a11));
            }
        }
        Factorisation::Ldl(Ldl::factorise(b, a))
    }

    /// Solves `A x = rhs` (`None` entries are structural zeros); the result locals are named
    /// `_<x>i` (and the intermediates of the LDLᵀ substitutions `_<y>i`), `None` where the
    /// result is structurally zero.
    pub(super) fn solve(
        &self,
        b: &mut Body,
        rhs: &[Option<TokenStream>],
        names: (&str, &str),
    ) -> Vec<Option<TokenStream>> {
        match self {
            Factorisation::Cramer(c) => c.solve(b, rhs, names),
            Factorisation::Ldl(l) => l.solve(b, rhs, names),
        }
    }
}

/// A symmetric positive definite 2 × 2 matrix `[[a00, a10], [a10, a11]]` with the reciprocal of
/// its determinant bound.
pub(super) struct Cramer {
    a00: TokenStream,
    a10: Option<TokenStream>,
    a11: TokenStream,
    inv_det: TokenStream,
}

impl Cramer {
    /// Binds `det = a00 a11 − a10²` and `1 / det`.
    fn factorise(
        b: &mut Body,
        a00: TokenStream,
        a10: Option<TokenStream>,
        a11: TokenStream,
    ) -> Self {
        let diag = b.mul(&a00, &a11);
        let det = match &a10 {
            Some(a10) => {
                let off = b.mul(a10, a10);
                b.sub(&diag, &off)
            }
            None => diag,
        };
        b.bind_named(&format_ident!("_det"), det);
        let one = b.konst(&Coeff::one());
        let inv = b.div(&one, &quote!(_det));
        b.bind_named(&format_ident!("_inv_det"), inv);
        Cramer {
            a00,
            a10,
            a11,
            inv_det: quote!(_inv_det),
        }
    }

    /// `x0 = (a11 r0 − a10 r1) / det`, `x1 = (a00 r1 − a10 r0) / det`, bound as `_<x>0`, `_<x>1`;
    /// an entry of `rhs` is bound first (as `_<y>i`) unless it is a name, as it is a factor of
    /// a product (and used by both rows).
    fn solve(
        &self,
        b: &mut Body,
        rhs: &[Option<TokenStream>],
        (y_name, x_name): (&str, &str),
    ) -> Vec<Option<TokenStream>> {
        let rhs: Vec<Option<TokenStream>> = rhs
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let r = r.clone()?;
                if r.clone().into_iter().count() == 1 {
                    return Some(r);
                }
                let nm = format_ident!("_{}{}", y_name, i);
                b.bind_named(&nm, r);
                Some(quote!(#nm))
            })
            .collect();
        let rows = [(&self.a11, &rhs[0], &rhs[1]), (&self.a00, &rhs[1], &rhs[0])];
        let mut x = Vec::with_capacity(2);
        for (i, (diag, own, other)) in rows.into_iter().enumerate() {
            let mut terms = Vec::new();
            if let Some(r) = own {
                terms.push((false, times(b, diag, r)));
            }
            if let (Some(a10), Some(r)) = (&self.a10, other) {
                terms.push((true, times(b, a10, r)));
            }
            let grouped = terms.len() > 1;
            x.push(signed_sum(b, terms).map(|num| {
                let num = if grouped { quote!((#num)) } else { num };
                let e = b.mul(&num, &self.inv_det);
                let nm = format_ident!("_{}{}", x_name, i);
                b.bind_named(&nm, e);
                quote!(#nm)
            }));
        }
        x
    }
}

/// `a r`, or `a` when `r` is the constant one (a unit right-hand side).
fn times(b: &mut Body, a: &TokenStream, r: &TokenStream) -> TokenStream {
    if const_name(&Coeff::one()) == r.to_string() {
        a.clone()
    } else {
        b.mul(a, r)
    }
}

/// An unrolled LDLᵀ factorisation `P A Pᵀ = L D Lᵀ` bound in a body, in a fill-reducing
/// elimination order `P` (see [`elimination_order`]), whose structural zeros are skipped.
pub(super) struct Ldl {
    order: Vec<usize>,
    /// `l[i][j]` (`i > j`, permuted indices), `None` at structural zeros.
    l: Vec<Vec<Option<TokenStream>>>,
    /// `1 / d_j`.
    inv_d: Vec<TokenStream>,
}

impl Ldl {
    /// Factorises the matrix whose lower triangle is `a` (`a[i][j]`, `j ≤ i`).
    fn factorise(b: &mut Body, a: &[Vec<Option<TokenStream>>]) -> Ldl {
        let n = a.len();
        let order = elimination_order(a);
        let at = |i: usize, j: usize| {
            let (r, c) = (order[i].max(order[j]), order[i].min(order[j]));
            a[r][c].clone()
        };
        // l[i][j] (i > j), e[i][j] = l[i][j] d[j], d[j], inv_d[j].
        let mut l: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
        let mut e: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
        let mut inv_d: Vec<TokenStream> = Vec::new();
        for j in 0..n {
            // d_j = a_jj − Σ_k l_jk e_jk
            let mut subs = Vec::new();
            for k in 0..j {
                if let (Some(ljk), Some(ejk)) = (&l[j][k], &e[j][k]) {
                    subs.push(b.mul(ljk, ejk));
                }
            }
            let dj = sum_into(b, at(j, j), subs)
                .unwrap_or_else(|| b.konst(&Coeff::from_integer(0.into())));
            let dn = format_ident!("_d{}", j);
            b.bind_named(&dn, dj);
            let idn = format_ident!("_inv_d{}", j);
            let one = b.konst(&Coeff::one());
            let inv = b.div(&one, &quote!(#dn));
            b.bind_named(&idn, inv);
            inv_d.push(quote!(#idn));
            for i in j + 1..n {
                // e_ij = a_ij − Σ_k l_ik e_jk, l_ij = e_ij / d_j
                let mut subs = Vec::new();
                for k in 0..j {
                    if let (Some(lik), Some(ejk)) = (&l[i][k], &e[j][k]) {
                        subs.push(b.mul(lik, ejk));
                    }
                }
                let base = at(i, j);
                let plain = subs.is_empty();
                if let Some(num) = sum_into(b, base, subs) {
                    let eij = if plain {
                        num
                    } else {
                        let nm = format_ident!("_e{}_{}", i, j);
                        b.bind_named(&nm, num);
                        quote!(#nm)
                    };
                    let nm = format_ident!("_l{}_{}", i, j);
                    let idj = &inv_d[j];
                    let lij = b.mul(&eij, idj);
                    b.bind_named(&nm, lij);
                    l[i][j] = Some(quote!(#nm));
                    e[i][j] = Some(eij);
                }
            }
        }
        Ldl { order, l, inv_d }
    }

    /// Solves `A x = rhs` (`None` entries are structural zeros) by forward substitution
    /// `L y = P rhs`, `z = y / d`, back substitution `Lᵀ v = z`, `x = Pᵀ v`. The intermediate
    /// and result locals are named `_<y>i` and `_<x>i`; the result is in the original order,
    /// `None` where it is structurally zero.
    fn solve(
        &self,
        b: &mut Body,
        rhs: &[Option<TokenStream>],
        (y_name, x_name): (&str, &str),
    ) -> Vec<Option<TokenStream>> {
        let n = rhs.len();
        let (order, l) = (&self.order, &self.l);
        let mut y: Vec<Option<TokenStream>> = Vec::new();
        for i in 0..n {
            let mut subs = Vec::new();
            for (k, yk) in y.iter().enumerate().take(i) {
                if let (Some(lik), Some(yk)) = (&l[i][k], yk) {
                    subs.push(b.mul(lik, yk));
                }
            }
            let v = sum_into(b, rhs[order[i]].clone(), subs).map(|e| {
                let nm = format_ident!("_{}{}", y_name, i);
                b.bind_named(&nm, e);
                quote!(#nm)
            });
            y.push(v);
        }
        let mut x: Vec<Option<TokenStream>> = vec![None; n];
        let mut v: Vec<Option<TokenStream>> = vec![None; n];
        for i in (0..n).rev() {
            let mut subs = Vec::new();
            for k in i + 1..n {
                if let (Some(lki), Some(vk)) = (&l[k][i], &v[k]) {
                    subs.push(b.mul(lki, vk));
                }
            }
            let z = y[i].clone().map(|yi| b.mul(&yi, &self.inv_d[i]));
            v[i] = sum_into(b, z, subs).map(|e| {
                let nm = format_ident!("_{}{}", x_name, order[i]);
                b.bind_named(&nm, e);
                quote!(#nm)
            });
            x[order[i]] = v[i].clone();
        }
        x
    }
}
