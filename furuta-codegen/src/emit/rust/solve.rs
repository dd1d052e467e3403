//! The solve of the reduced system `A w = c`: one [`Plan`] (the eliminated `μ I` blocks, the
//! fill-reducing order, Cramer's rule or an unrolled LDLᵀ), computed once from the structure,
//! and one routine for each step, written over an [`Arith`] so that the emitter (tokens, counted
//! by the body's builders) and the interpreter (`f64`) perform the same operations in the same
//! order.

use super::body::{const_name, Body};
use crate::mechanics::{Entry, Reduced};
use crate::symbolic::poly::{Coeff, PMat, Poly};
use num_traits::One;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use std::collections::BTreeSet;

/// The arithmetic the solve is written in.
pub(crate) trait Arith {
    /// A value: an expression, or a number.
    type V: Clone;
    /// `a b`.
    fn mul(&mut self, a: &Self::V, b: &Self::V) -> Self::V;
    /// `a + b`.
    fn add(&mut self, a: &Self::V, b: &Self::V) -> Self::V;
    /// `a − b`.
    fn sub(&mut self, a: &Self::V, b: &Self::V) -> Self::V;
    /// `−a`.
    fn neg(&mut self, a: &Self::V) -> Self::V;
    /// `1 / a`.
    fn recip(&mut self, a: &Self::V) -> Self::V;
    /// `a / b`.
    fn div(&mut self, a: &Self::V, b: &Self::V) -> Self::V;
    /// `0`.
    fn zero(&mut self) -> Self::V;
    /// Whether `a` is the constant one (a product by it is skipped: exact either way).
    fn is_one(&self, a: &Self::V) -> bool;
    /// `a`, kept under a name (a `let` in emitted code).
    fn name(&mut self, name: &str, a: Self::V) -> Self::V;
    /// `a`, kept under a name unless it is already a single name or number.
    fn name_compound(&mut self, name: &str, a: Self::V) -> Self::V;
    /// `a` grouped as one factor (parentheses in emitted code).
    fn group(&self, a: Self::V) -> Self::V;
    /// `a` as a factor of a product: grouped unless it is a single name or number.
    fn factor(&self, a: Self::V) -> Self::V;
}

/// Emitted arithmetic: the body's counted builders.
impl Arith for Body<'_> {
    type V = TokenStream;

    fn mul(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        Body::mul(self, a, b)
    }

    fn add(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        Body::add(self, a, b)
    }

    fn sub(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        Body::sub(self, a, b)
    }

    fn neg(&mut self, a: &TokenStream) -> TokenStream {
        Body::neg(self, a)
    }

    fn recip(&mut self, a: &TokenStream) -> TokenStream {
        let one = self.konst(&Coeff::one());
        self.div(&one, a)
    }

    fn div(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        Body::div(self, a, b)
    }

    fn zero(&mut self) -> TokenStream {
        self.konst(&Coeff::from_integer(0.into()))
    }

    fn is_one(&self, a: &TokenStream) -> bool {
        const_name(&Coeff::one()) == a.to_string()
    }

    fn name(&mut self, name: &str, a: TokenStream) -> TokenStream {
        let nm = format_ident!("{}", name);
        self.bind_named(&nm, a);
        quote!(#nm)
    }

    fn name_compound(&mut self, name: &str, a: TokenStream) -> TokenStream {
        if a.clone().into_iter().count() == 1 {
            return a;
        }
        Arith::name(self, name, a)
    }

    fn group(&self, a: TokenStream) -> TokenStream {
        quote!((#a))
    }

    fn factor(&self, a: TokenStream) -> TokenStream {
        if a.clone().into_iter().count() == 1 {
            a
        } else {
            quote!((#a))
        }
    }
}

/// Numeric arithmetic in `f64`, for the interpreter.
pub(crate) struct F64;

impl Arith for F64 {
    type V = f64;

    fn mul(&mut self, a: &f64, b: &f64) -> f64 {
        a * b
    }

    fn add(&mut self, a: &f64, b: &f64) -> f64 {
        a + b
    }

    fn sub(&mut self, a: &f64, b: &f64) -> f64 {
        a - b
    }

    fn neg(&mut self, a: &f64) -> f64 {
        -a
    }

    fn recip(&mut self, a: &f64) -> f64 {
        1.0 / a
    }

    fn div(&mut self, a: &f64, b: &f64) -> f64 {
        a / b
    }

    fn zero(&mut self) -> f64 {
        0.0
    }

    fn is_one(&self, _: &f64) -> bool {
        false
    }

    fn name(&mut self, _: &str, a: f64) -> f64 {
        a
    }

    fn name_compound(&mut self, _: &str, a: f64) -> f64 {
        a
    }

    fn group(&self, a: f64) -> f64 {
        a
    }

    fn factor(&self, a: f64) -> f64 {
        a
    }
}

/// `base − s₁ − s₂ − …` (or `−s₁ − …` without a base); `None` when there is nothing.
pub(crate) fn sum_into<A: Arith>(ar: &mut A, base: Option<A::V>, subs: Vec<A::V>) -> Option<A::V> {
    let mut acc = base;
    for s in subs {
        acc = Some(match acc {
            Some(a) => ar.sub(&a, &s),
            None => ar.neg(&s),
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

/// A fill-reducing elimination order for the LDLᵀ factorisation of a symmetric matrix whose
/// structural nonzeros are known (`nonzero[i][j]` for `j ≤ i`): greedy minimum degree on the
/// graph of its nonzeros, with ties broken by the lower index, so a dense matrix keeps its
/// natural order. Eliminating a node joins its remaining neighbours (the fill); nodes whose
/// neighbours are few go first, e.g. the diagonal block of a spherical link coupled only to
/// one other link.
fn elimination_order(nonzero: &[Vec<bool>]) -> Vec<usize> {
    let n = nonzero.len();
    let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for i in 0..n {
        for j in 0..i {
            if nonzero[i][j] {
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

/// A block of unknowns eliminated at expansion: `w_k = (c_k − A_kr w_r) / μ`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Block {
    /// Its first unknown in `w`.
    pub(crate) offset: usize,
    /// Its size.
    pub(crate) size: usize,
}

/// How `A w = c` is solved, from its structure only: which blocks are eliminated at expansion,
/// which unknowns are solved for, the fill-reducing order, and Cramer's rule or LDLᵀ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Plan {
    /// Size of `w`.
    pub(crate) n: usize,
    /// The unknowns solved for (indices into `w`).
    pub(crate) kept: Vec<usize>,
    /// The eliminated blocks (empty: the full system is solved).
    pub(crate) blocks: Vec<Block>,
    /// The elimination order of the solved system (indices into `kept`).
    order: Vec<usize>,
    /// Cramer's rule (a 2 × 2 system with both diagonal entries nonzero).
    cramer: bool,
    /// A diagonal matrix (every diagonal entry a structural nonzero, every other entry a
    /// structural zero, as in a decoupled system): the first right-hand side is divided by the
    /// diagonal, one division per unknown where a pivot's reciprocal would cost one operation
    /// more ([`Plan::solve_first`]).
    diagonal: bool,
}

/// One eliminated block's `μ`, `A_k,kept` (rows of the block, kept columns) and `c_k`.
pub(crate) type BackParts<'m> = (&'m Poly, Vec<Vec<&'m Poly>>, Vec<&'m Poly>);

/// The polynomials of the system a [`Plan`] solves, in kept indices, and those of its back
/// substitution.
pub(crate) struct Solved<'m> {
    /// The solved matrix (`kept` square), multiplied out.
    pub(crate) a: &'m PMat,
    /// Its right-hand side, multiplied out.
    pub(crate) c: &'m PMat,
    /// The entries as emitted, when they are not the plain polynomials.
    parts: Option<(&'m [Vec<Entry>], &'m [Entry])>,
    /// Per eliminated block: `μ`, `A_k,kept` (rows of the block, kept columns) and `c_k`.
    pub(crate) back: Vec<BackParts<'m>>,
}

impl<'m> Solved<'m> {
    /// The parts of an entry as emitted: `[base, κ₁, f₁, g₁, …]` (see [`combine`]).
    fn parts_of(e: &'m Entry) -> Vec<&'m Poly> {
        let mut v = vec![&e.base];
        for (k, f, g) in &e.products {
            v.extend([k, f, g]);
        }
        v
    }

    /// The parts of entry `(i, j)` of the solved matrix.
    pub(crate) fn a_parts(&self, i: usize, j: usize) -> Vec<&'m Poly> {
        match self.parts {
            Some((a, _)) => Solved::parts_of(&a[i][j]),
            None => vec![self.a.at(i, j)],
        }
    }

    /// The parts of entry `i` of the right-hand side.
    pub(crate) fn c_parts(&self, i: usize) -> Vec<&'m Poly> {
        match self.parts {
            Some((_, c)) => Solved::parts_of(&c[i]),
            None => vec![self.c.at(i, 0)],
        }
    }
}

/// An entry from the values of its parts, `base + κ₁ f₁ g₁ + …` (`None` for a zero part).
pub(crate) fn combine<A: Arith>(ar: &mut A, parts: &[Option<A::V>]) -> Option<A::V> {
    let mut acc = parts[0].clone();
    for t in parts[1..].chunks(3) {
        let (Some(k), Some(f), Some(g)) = (&t[0], &t[1], &t[2]) else {
            continue;
        };
        let (k, f, g) = (
            ar.factor(k.clone()),
            ar.factor(f.clone()),
            ar.factor(g.clone()),
        );
        let kf = times(ar, &f, &k);
        let p = ar.mul(&kf, &g);
        acc = Some(match acc {
            Some(a) => ar.add(&a, &p),
            None => p,
        });
    }
    acc
}

/// A factorisation of the solved matrix.
pub(crate) enum Factors<V> {
    /// `A⁻¹ = adj(A) / det A`: `a00`, `a10`, `a11`, `1 / det`.
    Cramer(V, Option<V>, V, V),
    /// `P A Pᵀ = L D Lᵀ`: `l[i][j]` (`i > j`, permuted indices, `None` at structural zeros)
    /// and `1 / d_j`.
    Ldl(Vec<Vec<Option<V>>>, Vec<V>),
}

impl Plan {
    /// The plan of a matrix with the given structural nonzeros (`nonzero[i][j]`, `j ≤ i`, in
    /// kept indices).
    pub(crate) fn from_pattern(
        n: usize,
        kept: Vec<usize>,
        blocks: Vec<Block>,
        nonzero: &[Vec<bool>],
    ) -> Plan {
        let diagonal = nonzero
            .iter()
            .enumerate()
            .all(|(i, row)| row[i] && row[..i].iter().all(|&z| !z));
        let cramer = !diagonal && nonzero.len() == 2 && nonzero[0][0] && nonzero[1][1];
        Plan {
            n,
            kept,
            blocks,
            order: elimination_order(nonzero),
            cramer,
            diagonal,
        }
    }

    /// The plan solving the full system.
    pub(crate) fn full(r: &Reduced) -> Plan {
        let n = r.a.rows;
        Plan::from_pattern(n, (0..n).collect(), Vec::new(), &pattern(&r.a))
    }

    /// The plan eliminating the blocks of the model's candidate elimination, if it has one.
    pub(crate) fn eliminated(r: &Reduced) -> Option<Plan> {
        let e = r.elimination.as_ref()?;
        let blocks = e
            .blocks
            .iter()
            .map(|b| Block {
                offset: b.offset,
                size: b.size,
            })
            .collect();
        Some(Plan::from_pattern(
            r.a.rows,
            e.kept.clone(),
            blocks,
            &pattern(&e.a),
        ))
    }

    /// Whether blocks are eliminated.
    pub(crate) fn eliminates(&self) -> bool {
        !self.blocks.is_empty()
    }

    /// The polynomials of the solved system and of the back substitution.
    pub(crate) fn system<'m>(&self, r: &'m Reduced) -> Solved<'m> {
        let Some(e) = r.elimination.as_ref().filter(|_| self.eliminates()) else {
            return Solved {
                a: &r.a,
                c: &r.c,
                parts: None,
                back: Vec::new(),
            };
        };
        let back = e
            .blocks
            .iter()
            .map(|b| {
                let rows = b.offset..b.offset + b.size;
                let a = rows
                    .clone()
                    .map(|t| self.kept.iter().map(|&k| r.a.at(t, k)).collect())
                    .collect();
                let c = rows.map(|t| r.c.at(t, 0)).collect();
                (&b.mu, a, c)
            })
            .collect();
        Solved {
            a: &e.a,
            c: &e.c,
            parts: Some((&e.a_parts, &e.c_parts)),
            back,
        }
    }

    /// Factorises the solved matrix whose lower triangle is `a` (`a[i][j]`, `j ≤ i`, kept
    /// indices).
    pub(crate) fn factorise<A: Arith>(&self, ar: &mut A, a: &[Vec<Option<A::V>>]) -> Factors<A::V> {
        if self.cramer {
            if let (Some(a00), Some(a11)) = (&a[0][0], &a[1][1]) {
                let (a00, a10, a11) = (a00.clone(), a[1][0].clone(), a11.clone());
                // det = a00 a11 − a10², bound with its reciprocal.
                let diag = ar.mul(&a00, &a11);
                let det = match &a10 {
                    Some(a10) => {
                        let off = ar.mul(a10, a10);
                        ar.sub(&diag, &off)
                    }
                    None => diag,
                };
                let det = ar.name("_det", det);
                let inv = ar.recip(&det);
                let inv = ar.name("_inv_det", inv);
                return Factors::Cramer(a00, a10, a11, inv);
            }
        }
        let n = a.len();
        let order = &self.order;
        let at = |i: usize, j: usize| a[order[i].max(order[j])][order[i].min(order[j])].clone();
        // l[i][j] (i > j), e[i][j] = l[i][j] d[j], inv_d[j].
        let mut l: Vec<Vec<Option<A::V>>> = vec![vec![None; n]; n];
        let mut e: Vec<Vec<Option<A::V>>> = vec![vec![None; n]; n];
        let mut inv_d: Vec<A::V> = Vec::with_capacity(n);
        for j in 0..n {
            // d_j = a_jj − Σ_k l_jk e_jk
            let mut subs = Vec::new();
            for k in 0..j {
                if let (Some(ljk), Some(ejk)) = (&l[j][k], &e[j][k]) {
                    subs.push(ar.mul(ljk, ejk));
                }
            }
            let dj = sum_into(ar, at(j, j), subs).unwrap_or_else(|| ar.zero());
            let dj = ar.name(&format!("_d{j}"), dj);
            let inv = ar.recip(&dj);
            inv_d.push(ar.name(&format!("_inv_d{j}"), inv));
            for i in j + 1..n {
                // e_ij = a_ij − Σ_k l_ik e_jk, l_ij = e_ij / d_j
                let mut subs = Vec::new();
                for k in 0..j {
                    if let (Some(lik), Some(ejk)) = (&l[i][k], &e[j][k]) {
                        subs.push(ar.mul(lik, ejk));
                    }
                }
                let plain = subs.is_empty();
                if let Some(num) = sum_into(ar, at(i, j), subs) {
                    let eij = if plain {
                        num
                    } else {
                        ar.name(&format!("_e{i}_{j}"), num)
                    };
                    let lij = ar.mul(&eij, &inv_d[j]);
                    l[i][j] = Some(ar.name(&format!("_l{i}_{j}"), lij));
                    e[i][j] = Some(eij);
                }
            }
        }
        Factors::Ldl(l, inv_d)
    }

    /// Solves the system for its first right-hand side `rhs` (the `c` of `forward_dynamics`,
    /// which the Jacobians solve alike so that their `q̈` is the same to the bit): a diagonal
    /// matrix `a` divides it, without the factorisation (`None` then: it is not formed, and
    /// the Jacobians' other right-hand sides use [`Plan::factorise`]'s reciprocals); otherwise
    /// the factorisation `f` (formed by the caller when `None` is not enough) solves it.
    pub(crate) fn solve_first<A: Arith>(
        &self,
        ar: &mut A,
        a: &[Vec<Option<A::V>>],
        f: Option<&Factors<A::V>>,
        rhs: &[Option<A::V>],
        (y_name, x_name): (&str, &str),
    ) -> Vec<Option<A::V>> {
        if self.diagonal {
            return rhs
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let (r, d) = (r.as_ref()?, a[i][i].as_ref()?);
                    let e = ar.div(r, d);
                    Some(ar.name(&format!("_{x_name}{}", self.kept[i]), e))
                })
                .collect();
        }
        match f {
            Some(f) => self.solve(ar, f, rhs, (y_name, x_name)),
            None => {
                let f = self.factorise(ar, a);
                self.solve(ar, &f, rhs, (y_name, x_name))
            }
        }
    }

    /// Solves the factorised system for `rhs` (kept indices, `None` at structural zeros); the
    /// result is in kept indices, `None` where it is structurally zero. Intermediates are named
    /// `_<y>i`, results `_<x>j` with `j` the unknown's index in `w`.
    pub(crate) fn solve<A: Arith>(
        &self,
        ar: &mut A,
        f: &Factors<A::V>,
        rhs: &[Option<A::V>],
        (y_name, x_name): (&str, &str),
    ) -> Vec<Option<A::V>> {
        match f {
            Factors::Cramer(a00, a10, a11, inv_det) => {
                // x0 = (a11 r0 − a10 r1) / det, x1 = (a00 r1 − a10 r0) / det; an entry of `rhs`
                // is named first unless it is a name, as both rows use it.
                let rhs: Vec<Option<A::V>> = rhs
                    .iter()
                    .enumerate()
                    .map(|(i, r)| Some(ar.name_compound(&format!("_{y_name}{i}"), r.clone()?)))
                    .collect();
                let rows = [(a11, &rhs[0], &rhs[1]), (a00, &rhs[1], &rhs[0])];
                let mut x = Vec::with_capacity(2);
                for (i, (diag, own, other)) in rows.into_iter().enumerate() {
                    let mut pos = None;
                    let mut subs = Vec::new();
                    if let Some(r) = own {
                        pos = Some(times(ar, diag, r));
                    }
                    if let (Some(a10), Some(r)) = (a10, other) {
                        subs.push(times(ar, a10, r));
                    }
                    let grouped = pos.is_some() && !subs.is_empty();
                    x.push(sum_into(ar, pos, subs).map(|num| {
                        let num = if grouped { ar.group(num) } else { num };
                        let e = ar.mul(&num, inv_det);
                        ar.name(&format!("_{x_name}{}", self.kept[i]), e)
                    }));
                }
                x
            }
            Factors::Ldl(l, inv_d) => {
                // L y = P rhs, z = y / d, Lᵀ v = z, x = Pᵀ v.
                let n = rhs.len();
                let order = &self.order;
                let mut y: Vec<Option<A::V>> = Vec::with_capacity(n);
                for i in 0..n {
                    let mut subs = Vec::new();
                    for (k, yk) in y.iter().enumerate().take(i) {
                        if let (Some(lik), Some(yk)) = (&l[i][k], yk) {
                            subs.push(ar.mul(lik, yk));
                        }
                    }
                    let v = sum_into(ar, rhs[order[i]].clone(), subs)
                        .map(|e| ar.name(&format!("_{y_name}{i}"), e));
                    y.push(v);
                }
                let mut x: Vec<Option<A::V>> = vec![None; n];
                let mut v: Vec<Option<A::V>> = vec![None; n];
                for i in (0..n).rev() {
                    let mut subs = Vec::new();
                    for k in i + 1..n {
                        if let (Some(lki), Some(vk)) = (&l[k][i], &v[k]) {
                            subs.push(ar.mul(lki, vk));
                        }
                    }
                    let z = y[i].clone().map(|yi| ar.mul(&yi, &inv_d[i]));
                    v[i] = sum_into(ar, z, subs)
                        .map(|e| ar.name(&format!("_{x_name}{}", self.kept[order[i]]), e));
                    x[order[i]] = v[i].clone();
                }
                x
            }
        }
    }

    /// The back substitution of the eliminated blocks, `w_k = (base_k − A_k,kept x) / μ_k`
    /// (`base[b][t]` for row `t` of block `b`, `a[b][t][r]` the entries of `A_k,kept`, `inv_mu[b]`
    /// the reciprocals), and `x` (the solution in kept indices) put together as one vector of
    /// `w`'s size; the block's unknowns are named `_<x>j`, `j` their index in `w`.
    #[allow(clippy::type_complexity)]
    pub(crate) fn back_substitute<A: Arith>(
        &self,
        ar: &mut A,
        base: &[Vec<Option<A::V>>],
        a: &[Vec<Vec<Option<A::V>>>],
        inv_mu: &[A::V],
        x: &[Option<A::V>],
        x_name: &str,
    ) -> Vec<Option<A::V>> {
        let mut w: Vec<Option<A::V>> = vec![None; self.n];
        for (i, &k) in self.kept.iter().enumerate() {
            w[k] = x[i].clone();
        }
        for (bi, blk) in self.blocks.iter().enumerate() {
            for t in 0..blk.size {
                let mut subs = Vec::new();
                for (r, xr) in x.iter().enumerate() {
                    if let (Some(akr), Some(xr)) = (&a[bi][t][r], xr) {
                        subs.push(ar.mul(akr, xr));
                    }
                }
                w[blk.offset + t] = sum_into(ar, base[bi][t].clone(), subs).map(|num| {
                    let num = ar.factor(num);
                    let e = ar.mul(&num, &inv_mu[bi]);
                    ar.name(&format!("_{x_name}{}", blk.offset + t), e)
                });
            }
        }
        w
    }
}

/// The structural nonzeros of a symmetric matrix's lower triangle.
pub(crate) fn pattern(a: &PMat) -> Vec<Vec<bool>> {
    (0..a.rows)
        .map(|i| (0..=i).map(|j| !a.at(i, j).is_zero()).collect())
        .collect()
}

/// `a r`, or `a` when `r` is the constant one (a unit right-hand side).
fn times<A: Arith>(ar: &mut A, a: &A::V, r: &A::V) -> A::V {
    if ar.is_one(r) {
        a.clone()
    } else {
        ar.mul(a, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The values of a numeric solve, zeros for structural zeros.
    fn dense(x: Vec<Option<f64>>) -> Vec<f64> {
        x.into_iter().map(|v| v.unwrap_or(0.0)).collect()
    }

    #[test]
    fn solves_a_sparse_symmetric_system() {
        // A = [[4, 1, 0], [1, 3, 0], [0, 0, 2]]; the third unknown decouples.
        let nz = vec![vec![true], vec![true, true], vec![false, false, true]];
        let p = Plan::from_pattern(3, vec![0, 1, 2], Vec::new(), &nz);
        let a = vec![
            vec![Some(4.0)],
            vec![Some(1.0), Some(3.0)],
            vec![None, None, Some(2.0)],
        ];
        let f = p.factorise(&mut F64, &a);
        let x = dense(p.solve(&mut F64, &f, &[Some(1.0), Some(2.0), Some(4.0)], ("y", "w")));
        // By Cramer's rule: det = 11, x0 = (3 − 2)/11, x1 = (8 − 1)/11, x2 = 2.
        assert!((x[0] - 1.0 / 11.0).abs() < 1e-15);
        assert!((x[1] - 7.0 / 11.0).abs() < 1e-15);
        assert!((x[2] - 2.0).abs() < 1e-15);
        // The decoupled unknown goes first (degree 0).
        assert_eq!(p.order, vec![2, 0, 1]);
    }

    #[test]
    fn a_two_by_two_system_is_solved_by_cramers_rule() {
        // A = [[4, 1], [1, 3]]: the residual of the solution vanishes, with and without A₁₀.
        let p = Plan::from_pattern(2, vec![0, 1], Vec::new(), &[vec![true], vec![true, true]]);
        assert!(p.cramer);
        let a = vec![vec![Some(4.0)], vec![Some(1.0), Some(3.0)]];
        let f = p.factorise(&mut F64, &a);
        assert!(matches!(f, Factors::Cramer(..)));
        let x = dense(p.solve(&mut F64, &f, &[Some(1.0), Some(2.0)], ("y", "w")));
        assert!((4.0 * x[0] + x[1] - 1.0).abs() < 1e-15 && (x[0] + 3.0 * x[1] - 2.0).abs() < 1e-15);
        // A structurally zero right-hand side entry and a diagonal matrix.
        let p = Plan::from_pattern(2, vec![0, 1], Vec::new(), &[vec![true], vec![false, true]]);
        let f = p.factorise(&mut F64, &[vec![Some(2.0)], vec![None, Some(5.0)]]);
        assert_eq!(
            p.solve(&mut F64, &f, &[None, Some(10.0)], ("y", "w")),
            vec![None, Some(2.0)]
        );
    }

    #[test]
    fn back_substitution_completes_the_solution_of_an_arrowhead_system() {
        // A = [[5, 1, 2], [1, 2, 0], [2, 0, 2]] with the block {1, 2} = 2 I eliminated:
        // (2·5 − 1 − 4) w0 = 2 c0 − c1 − 2 c2, then w_k = (c_k − A_k0 w0) / 2.
        let c = [3.0, 1.0, 2.0];
        let p = Plan::from_pattern(
            3,
            vec![0],
            vec![Block { offset: 1, size: 2 }],
            &[vec![true]],
        );
        let f = p.factorise(&mut F64, &[vec![Some(5.0)]]);
        let x = p.solve(
            &mut F64,
            &f,
            &[Some(2.0 * c[0] - c[1] - 2.0 * c[2])],
            ("y", "w"),
        );
        let w = dense(p.back_substitute(
            &mut F64,
            &[vec![Some(c[1]), Some(c[2])]],
            &[vec![vec![Some(1.0)], vec![Some(2.0)]]],
            &[0.5],
            &x,
            "w",
        ));
        let a = [[5.0, 1.0, 2.0], [1.0, 2.0, 0.0], [2.0, 0.0, 2.0]];
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| a[i][j] * w[j]).sum();
            assert!((r - c[i]).abs() < 1e-14, "row {i}: {r} vs {}", c[i]);
        }
    }
}
