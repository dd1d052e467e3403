//! Pass: a polynomial into the graph in factored form (greedy multivariate Horner scheme).
//!
//! The common content (rational gcd of the coefficients and the common monomial) is pulled out;
//! then the symbol occurring in the most terms is factored out of those terms, recursively
//! (ties broken by the cheaper factored form).
//! Hash-consing in the graph then shares every repeated factor across all outputs.

use crate::symbolic::graph::{Graph, Id};
use crate::symbolic::poly::{fits_f64, Coeff, Monomial, Poly, Sym};
use num_bigint::BigInt;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::BTreeMap;

fn gcd(a: &BigInt, b: &BigInt) -> BigInt {
    // Coefficients are mostly small: Euclid on machine words, without allocating.
    if let (Some(mut x), Some(mut y)) = (a.magnitude().to_u64(), b.magnitude().to_u64()) {
        while y != 0 {
            (x, y) = (y, x % y);
        }
        return BigInt::from(x);
    }
    let (mut a, mut b) = (a.abs(), b.abs());
    while !b.is_zero() {
        let r = &a % &b;
        a = b;
        b = r;
    }
    a
}

/// The content of `p`: a coefficient (positive unless every coefficient is negative) and the
/// common monomial, such that `p / (c · m)` has integer coprime coefficients and no common factor.
pub fn content(p: &Poly) -> (Coeff, Monomial) {
    let mut num = BigInt::zero();
    let mut den = BigInt::one();
    // The factors common to every term so far (monomials keep theirs sorted by symbol).
    let mut common: Option<Vec<(Sym, u32)>> = None;
    for (m, c) in p.terms() {
        num = gcd(&num, c.numer());
        let d = c.denom();
        if !d.is_one() {
            den = &den / gcd(&den, d) * d;
        }
        let here = m.factors();
        match &mut common {
            None => common = Some(here.to_vec()),
            Some(prev) => prev.retain_mut(|(s, e)| match here.binary_search_by_key(s, |f| f.0) {
                Ok(k) => {
                    *e = (*e).min(here[k].1);
                    true
                }
                Err(_) => false,
            }),
        }
    }
    if num.is_zero() {
        return (Coeff::one(), Monomial::one());
    }
    let mut c = Coeff::new(num, den);
    if p.all_negative() {
        c = -c;
    }
    let m = Monomial::from_factors(common.unwrap_or_default());
    // Pulling the coefficient out must not create constants the generated `f64` code cannot
    // hold (coefficients 10⁻²⁰⁰ and 10²⁰⁰ would leave 10⁴⁰⁰ inside).
    let fits = |k: &Coeff| {
        if c.is_one() {
            fits_f64(k)
        } else {
            fits_f64(&(k / &c))
        }
    };
    if !fits_f64(&c) || p.terms().any(|(_, k)| !fits(k)) {
        return (Coeff::one(), m);
    }
    (c, m)
}

fn divide(p: &Poly, c: &Coeff, m: &Monomial) -> Poly {
    if c.is_one() && m.factors().is_empty() {
        return p.clone();
    }
    let mut out = Poly::zero();
    for (t, k) in p.terms() {
        let f: Vec<(Sym, u32)> = t
            .factors()
            .iter()
            .map(|&(s, e)| (s, e - m.degree(s)))
            .collect();
        let k = if c.is_one() { k.clone() } else { k / c };
        out.add_term(Monomial::from_factors(f), k);
    }
    out
}

/// Polynomials up to this many terms break ties of the greedy choice by the cost of the
/// factored forms (beyond it the first symbol in order is taken: the look-ahead costs
/// `O(ties · terms · depth)` per level).
const LOOKAHEAD_TERMS: usize = 24;

/// The symbols in the most terms of `rest` (at least two), in symbol order.
fn most_frequent(rest: &Poly) -> Vec<Sym> {
    let mut counts: BTreeMap<Sym, usize> = BTreeMap::new();
    for (t, _) in rest.terms() {
        for &(s, _) in t.factors() {
            *counts.entry(s).or_default() += 1;
        }
    }
    let best = counts.values().copied().max().unwrap_or(0);
    if best < 2 {
        return Vec::new();
    }
    counts
        .into_iter()
        .filter(|&(_, n)| n == best)
        .map(|(s, _)| s)
        .collect()
}

/// The symbol to factor out of `rest` (its content removed): one in the most terms; among
/// several, the one whose factored form is cheapest (`L1 t + L2 x t` and `x (L2 t + g) + L1 t`
/// tie on counts, but `t (L1 + L2 x) + g x` is shorter), then the first in symbol order.
fn pick(rest: &Poly) -> Option<Sym> {
    let ties = most_frequent(rest);
    if ties.len() < 2 || rest.len() > LOOKAHEAD_TERMS {
        return ties.first().copied();
    }
    ties.into_iter().min_by_key(|&s| split_cost(rest, s))
}

/// The terms of `rest` with `s`, divided by it, and those without.
fn split(rest: &Poly, s: Sym) -> (Poly, Poly) {
    let mut with = Poly::zero();
    let mut without = Poly::zero();
    for (t, k) in rest.terms() {
        let e = t.degree(s);
        if e > 0 {
            with.add_term(t.with_degree(s, e - 1), k.clone());
        } else {
            without.add_term(t.clone(), k.clone());
        }
    }
    (with, without)
}

/// The operations of `s · build(with) + build(without)` (see [`cost`]).
fn split_cost(rest: &Poly, s: Sym) -> usize {
    let (with, without) = split(rest, s);
    let w = 1 + cost(&with);
    if without.is_zero() {
        w
    } else {
        w + 1 + cost(&without)
    }
}

/// The multiplications and additions of the form [`build`] makes of `p`, without sharing and
/// without look-ahead (ties go to the first symbol): an estimate to compare choices by.
fn cost(p: &Poly) -> usize {
    let term = |m: &Monomial, c: &Coeff| -> usize {
        let factors: usize = m.factors().iter().map(|&(_, e)| e as usize).sum();
        let coefficient = usize::from(!(c.is_one() || (-c).is_one()));
        (factors + coefficient).saturating_sub(1)
    };
    if p.is_zero() {
        return 0;
    }
    if p.len() == 1 {
        let (m, c) = p.terms().next().expect("one term");
        return term(m, c);
    }
    let (c, m) = content(p);
    let rest = divide(p, &c, &m);
    let outer = if c.is_one() && m.factors().is_empty() {
        0
    } else {
        term(&m, &c) + 1
    };
    let inner = match most_frequent(&rest).first() {
        None => rest.terms().map(|(t, k)| term(t, k)).sum::<usize>() + rest.len() - 1,
        Some(&s) => split_cost(&rest, s),
    };
    outer + inner
}

/// Builds `p` into `g`, factored; returns its id.
pub fn build(g: &mut Graph, p: &Poly) -> Id {
    // The expansion's work budget (`crate::limits`): each level visits the terms once.
    if p.is_zero() || !crate::limits::charge(p.len() as u64) {
        return g.num(Coeff::zero());
    }
    if p.len() == 1 {
        let (m, c) = p.terms().next().expect("one term");
        return g.term(m, c);
    }
    let (c, m) = content(p);
    let rest = divide(p, &c, &m);
    let inner = match pick(&rest) {
        None => {
            let ids: Vec<Id> = rest.terms().map(|(t, k)| g.term(t, k)).collect();
            g.add(ids)
        }
        Some(s) => {
            let (with, without) = split(&rest, s);
            let sid = g.sym(s);
            let q = build(g, &with);
            let sq = g.mul(vec![sid, q]);
            let r = build(g, &without);
            g.add(vec![sq, r])
        }
    };
    let outer = g.term(&m, &c);
    g.mul(vec![outer, inner])
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::symbolic::graph::Node;
    use crate::symbolic::poly::int;

    #[test]
    fn factoring_round_trips() {
        let x = Poly::sym(Sym::Q(0, 0));
        let y = Poly::sym(Sym::Q(0, 1));
        let m = Poly::sym(Sym::Param(0));
        let l = Poly::sym(Sym::Param(1));
        let p = m
            .mul(&l.pow(2))
            .mul(&x.pow(2).add(&x.mul(&y).scale(&int(3))).sub(&y))
            .add(&m.scale(&Coeff::new(1.into(), 2.into())));
        let mut g = Graph::new();
        let id = build(&mut g, &p);
        assert_eq!(g.to_poly(id), p);
    }

    #[test]
    fn content_is_pulled_out() {
        let x = Poly::sym(Sym::Q(0, 0));
        let m = Poly::sym(Sym::Param(0));
        let p = m
            .mul(&x)
            .scale(&int(-4))
            .add(&m.mul(&x.pow(2)).scale(&int(-6)));
        let (c, mono) = content(&p);
        assert_eq!(c, int(-2));
        assert_eq!(
            mono,
            Monomial::from_factors(vec![(Sym::Param(0), 1), (Sym::Q(0, 0), 1)])
        );
    }

    fn constants(g: &Graph, id: Id, out: &mut Vec<Coeff>) {
        if let Node::Num(c) = g.node(id) {
            out.push(c.clone());
        }
        for &c in g.node(id).children() {
            constants(g, c, out);
        }
    }

    #[test]
    fn content_never_leaves_constants_outside_f64() {
        // Found by the never-panic fuzzing: 10⁻²⁰⁰ x + 10²⁰⁰ y had content 10⁻²⁰⁰ and left
        // 10⁴⁰⁰ inside, whose `f64` literal is infinite (a panic in the emitter).
        let ten = |e: usize| Coeff::from_integer(num_traits::pow(BigInt::from(10), e));
        let x = Poly::sym(Sym::Q(0, 0));
        let y = Poly::sym(Sym::Q(0, 1));
        let p = x.scale(&ten(200).recip()).add(&y.scale(&ten(200)));
        assert_eq!(content(&p), (Coeff::one(), Monomial::one()));
        let mut g = Graph::new();
        let id = build(&mut g, &p);
        assert_eq!(g.to_poly(id), p);
        let mut cs = Vec::new();
        constants(&g, id, &mut cs);
        assert!(!cs.is_empty());
        assert!(cs.iter().all(fits_f64), "{cs:?}");
        // A content that fits is still pulled out: 3x + 6y = 3 (x + 2y).
        let q = x.scale(&int(3)).add(&y.scale(&int(6)));
        assert_eq!(content(&q).0, int(3));
    }
}
