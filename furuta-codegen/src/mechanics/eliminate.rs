//! Elimination at expansion of the diagonal blocks of `A w = c` that are a constant
//! (parameter-only) multiple of the identity, `A_kk = μ_k I`: the S² block of a link carrying
//! point masses only.
//!
//! With the kept unknowns `r` and the eliminated blocks `k` (never coupled to each other),
//! `w_k = (c_k − A_kr w_r) / μ_k`, and multiplying the kept rows by `M = Π_k μ_k`,
//!
//! ```text
//! (M A_rr − Σ_k (M/μ_k) A_rk A_kr) w_r = M c_r − Σ_k (M/μ_k) A_rk c_k.
//! ```
//!
//! `A_rk A_ks` and `A_rk c_k` are formed through the tangent projector rather than as products
//! of the reduced entries: `A_rk = B_iᵀ m_ik B_k` and `B_k B_kᵀ = |q_k|² I − q_k q_kᵀ`, so on the
//! sphere `A_rk A_ks = B_iᵀ m_ik (I − q_k q_kᵀ) m_kj B_j` and `A_rk c_k = B_iᵀ m_ik (I − q_k
//! q_kᵀ) h_k` (`h_k` the ambient right-hand side of link `k`). This is where short forms such
//! as `1 − σ²` of the 3-DOF pendulum come from (`|a_12|²` would need the sphere identities of
//! two links at once). The kept system is then simplified on the manifold and divided by the
//! common parameter-monomial content of its entries; it stays symmetric. Whether the elimination
//! is used is decided by the emitter, by operation count (`emit::rust::solve::Plan::choose`).

use super::lower::column;
use super::{Links, Reduced};
use crate::check::Manifold;
use crate::symbolic::poly::{Monomial, PMat, Poly, Sym};
use std::collections::BTreeMap;

/// Reduced systems larger than this keep the plain solve: the symbolic Schur complement grows
/// with the square of the coupling, and the candidate is emitted once more to be compared.
const MAX_UNKNOWNS: usize = 9;

/// A diagonal block `μ I` of `A` eliminated at expansion.
#[derive(Clone, Debug)]
pub struct Eliminated {
    /// The first unknown of the block in `w`.
    pub offset: usize,
    /// The block's size.
    pub size: usize,
    /// `μ`, a polynomial in the parameters.
    pub mu: Poly,
}

/// The reduced system with some `μ I` blocks eliminated: `a w_kept = c`, then
/// `w_k = (c_k − A_k,kept w_kept) / μ_k` with the entries of the full [`Reduced`] system.
#[derive(Clone, Debug)]
pub struct Elimination {
    /// The unknowns of `w` that are solved for, in order.
    pub kept: Vec<usize>,
    /// The eliminated blocks, in order.
    pub blocks: Vec<Eliminated>,
    /// The kept system's matrix (symmetric, `kept.len()` square).
    pub a: PMat,
    /// Its right-hand side.
    pub c: PMat,
}

/// Whether a polynomial is a nonzero function of the parameters only.
fn parameter_only(p: &Poly) -> bool {
    !p.is_zero()
        && p.terms().all(|(m, _)| {
            m.factors()
                .iter()
                .all(|(s, _)| matches!(s, Sym::Param(_) | Sym::Derived(_)))
        })
}

/// The largest parameter monomial dividing every term of every polynomial.
fn common_content<'a>(ps: impl Iterator<Item = &'a Poly>) -> Monomial {
    let mut content: Option<BTreeMap<Sym, u32>> = None;
    for p in ps {
        for (m, _) in p.terms() {
            let here: BTreeMap<Sym, u32> = m
                .factors()
                .iter()
                .filter(|(s, _)| matches!(s, Sym::Param(_)))
                .copied()
                .collect();
            content = Some(match content {
                None => here,
                Some(c) => c
                    .into_iter()
                    .filter_map(|(s, e)| here.get(&s).map(|&f| (s, e.min(f))))
                    .collect(),
            });
        }
    }
    Monomial::from_factors(content.unwrap_or_default().into_iter().collect())
}

/// `p / m` for a monomial `m` dividing every term of `p`.
fn divide(p: &Poly, m: &Monomial) -> Poly {
    let mut out = Poly::zero();
    for (t, k) in p.terms() {
        let f: Vec<(Sym, u32)> = t
            .factors()
            .iter()
            .map(|&(s, e)| (s, e - m.degree(s)))
            .collect();
        out.add_term(Monomial::from_factors(f), k.clone());
    }
    out
}

/// The candidate elimination of a reduced system, `None` when no block qualifies.
///
/// `basis[i]` is `B_i`, `blocks[i][j]` the mass block `m_ij`, `rhs[i]` the ambient right-hand
/// side `h_i` of link `i` (so that `c_i = B_iᵀ h_i`).
pub(super) fn eliminate(
    links: &Links,
    basis: &[PMat],
    blocks: &[Vec<PMat>],
    rhs: &[PMat],
    reduced: &Reduced,
) -> Option<Elimination> {
    let n = reduced.a.rows;
    if n > MAX_UNKNOWNS {
        return None;
    }
    let offs: Vec<usize> = reduced
        .sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect();
    let block_of = |i: usize, j: usize| -> PMat {
        let (si, sj) = (reduced.sizes[i], reduced.sizes[j]);
        let mut m = PMat::zeros(si, sj);
        for r in 0..si {
            for s in 0..sj {
                *m.at_mut(r, s) = reduced.a.at(offs[i] + r, offs[j] + s).clone();
            }
        }
        m
    };
    // Candidates in link order; a block coupled to one already taken is skipped.
    let mut chosen: Vec<(usize, Poly)> = Vec::new();
    for k in 0..reduced.sizes.len() {
        if links.manifolds[k] != Manifold::S2 {
            continue;
        }
        let Some(mu) = block_of(k, k).as_scaled_identity() else {
            continue;
        };
        if !parameter_only(&mu) || chosen.iter().any(|&(t, _)| !block_of(k, t).is_zero()) {
            continue;
        }
        chosen.push((k, mu));
    }
    if chosen.is_empty() {
        return None;
    }
    let kept_links: Vec<usize> = (0..reduced.sizes.len())
        .filter(|l| chosen.iter().all(|(k, _)| k != l))
        .collect();
    let kept: Vec<usize> = kept_links
        .iter()
        .flat_map(|&l| offs[l]..offs[l] + reduced.sizes[l])
        .collect();
    // M and M / μ_k.
    let others: Vec<Poly> = (0..chosen.len())
        .map(|t| {
            chosen
                .iter()
                .enumerate()
                .filter(|&(s, _)| s != t)
                .fold(Poly::int(1), |acc, (_, (_, mu))| acc.mul(mu))
        })
        .collect();
    let big_m = others[0].mul(&chosen[0].1);
    // The projectors I − q_k q_kᵀ.
    let projectors: Vec<PMat> = chosen
        .iter()
        .map(|&(k, _)| {
            let q = column(&links.syms[k].q);
            PMat::identity(3).sub(&q.mul(&q.transpose()))
        })
        .collect();
    let nk = kept.len();
    let mut a = PMat::zeros(nk, nk);
    let mut c = PMat::zeros(nk, 1);
    let kept_offs: Vec<usize> = kept_links
        .iter()
        .scan(0, |acc, &l| {
            let o = *acc;
            *acc += reduced.sizes[l];
            Some(o)
        })
        .collect();
    for (x, &i) in kept_links.iter().enumerate() {
        for (y, &j) in kept_links.iter().enumerate().skip(x) {
            let mut blk = block_of(i, j).scale(&big_m);
            for (t, &(k, _)) in chosen.iter().enumerate() {
                let term = basis[i]
                    .transpose()
                    .mul(&blocks[i][k])
                    .mul(&projectors[t])
                    .mul(&blocks[k][j])
                    .mul(&basis[j]);
                blk = blk.sub(&term.scale(&others[t]));
            }
            for r in 0..reduced.sizes[i] {
                for s in 0..reduced.sizes[j] {
                    let p = links.sphere(blk.at(r, s));
                    *a.at_mut(kept_offs[y] + s, kept_offs[x] + r) = p.clone();
                    *a.at_mut(kept_offs[x] + r, kept_offs[y] + s) = p;
                }
            }
        }
        let mut ci = PMat::zeros(reduced.sizes[i], 1);
        for r in 0..reduced.sizes[i] {
            *ci.at_mut(r, 0) = reduced.c.at(offs[i] + r, 0).clone();
        }
        let mut ci = ci.scale(&big_m);
        for (t, &(k, _)) in chosen.iter().enumerate() {
            let term = basis[i]
                .transpose()
                .mul(&blocks[i][k])
                .mul(&projectors[t])
                .mul(&rhs[k]);
            ci = ci.sub(&term.scale(&others[t]));
        }
        for r in 0..reduced.sizes[i] {
            *c.at_mut(kept_offs[x] + r, 0) = links.tangent(ci.at(r, 0));
        }
    }
    let content = common_content(a.data.iter().chain(&c.data));
    let a = a.map(|p| divide(p, &content));
    let c = c.map(|p| divide(p, &content));
    Some(Elimination {
        kept,
        blocks: chosen
            .into_iter()
            .map(|(k, mu)| Eliminated {
                offset: offs[k],
                size: reduced.sizes[k],
                mu,
            })
            .collect(),
        a,
        c,
    })
}
