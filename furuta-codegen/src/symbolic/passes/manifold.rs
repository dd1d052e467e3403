//! Pass: the identities of the tangent bundle of a product of spheres, `|q_i|² = 1` and
//! `q_iᵀ q̇_i = 0`, applied only where they shorten a polynomial.
//!
//! Both identities hold at every point where the generated code is evaluated, so a rewrite
//! never changes a value there. The rewrites are exact substitutions of a leading monomial
//! (`q_ik² → 1 − Σ_{j≠k} q_ij²`, `q_ik q̇_ik → −Σ_{j≠k} q_ij q̇_ij`); every choice of `k` is tried
//! and the shortest result kept, repeated until nothing shortens.

use crate::symbolic::poly::{Poly, Sym};

/// The coordinate symbols of one link.
#[derive(Clone, Debug)]
pub struct LinkSyms {
    /// Components of `q_i`.
    pub q: Vec<Sym>,
    /// Components of `q̇_i`.
    pub qd: Vec<Sym>,
}

/// Which identities a polynomial may be simplified with.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Identities {
    /// Only `|q_i| = 1` (functions of the configuration).
    Sphere,
    /// `|q_i| = 1` and `q_iᵀ q̇_i = 0` (functions on the tangent bundle).
    TangentBundle,
}

fn power_cache(base: &Poly, n: u32, cache: &mut Vec<Poly>) -> Poly {
    if cache.is_empty() {
        cache.push(Poly::int(1));
    }
    while cache.len() <= n as usize {
        let next = cache
            .last()
            .map(|p| p.mul(base))
            .unwrap_or_else(|| Poly::int(1));
        cache.push(next);
    }
    cache[n as usize].clone()
}

/// Rewrites `x² → 1 − Σ others²` everywhere, `x = link.q[lead]`.
pub fn reduce_sphere(p: &Poly, link: &LinkSyms, lead: usize) -> Poly {
    let x = link.q[lead];
    let mut rest = Poly::int(1);
    for (j, &s) in link.q.iter().enumerate() {
        if j != lead {
            rest = rest.sub(&Poly::sym(s).pow(2));
        }
    }
    let mut cache = Vec::new();
    let mut out = Poly::zero();
    for (m, c) in p.terms() {
        let e = m.degree(x);
        if e < 2 {
            out.add_term(m.clone(), c.clone());
            continue;
        }
        let base = m.with_degree(x, e % 2);
        let r = power_cache(&rest, e / 2, &mut cache);
        // Accumulated in place: `out = out.add(…)` would copy `out` per term (quadratic).
        for (m2, c2) in r.mul_term(&base, c).terms() {
            out.add_term(m2.clone(), c2.clone());
        }
    }
    out
}

/// Rewrites `x ẋ → −Σ_{j≠lead} q_j q̇_j` everywhere, `x = link.q[lead]`, `ẋ = link.qd[lead]`.
pub fn reduce_tangent(p: &Poly, link: &LinkSyms, lead: usize) -> Poly {
    let (x, xd) = (link.q[lead], link.qd[lead]);
    let mut rest = Poly::zero();
    for j in 0..link.q.len() {
        if j != lead {
            rest = rest.sub(&Poly::sym(link.q[j]).mul(&Poly::sym(link.qd[j])));
        }
    }
    let mut cache = Vec::new();
    let mut out = Poly::zero();
    for (m, c) in p.terms() {
        let (ex, ed) = (m.degree(x), m.degree(xd));
        let k = ex.min(ed);
        if k == 0 {
            out.add_term(m.clone(), c.clone());
            continue;
        }
        let base = m.with_degree(x, ex - k).with_degree(xd, ed - k);
        let r = power_cache(&rest, k, &mut cache);
        // Accumulated in place: `out = out.add(…)` would copy `out` per term (quadratic).
        for (m2, c2) in r.mul_term(&base, c).terms() {
            out.add_term(m2.clone(), c2.clone());
        }
    }
    out
}

/// Simplifies `p` with the chosen identities, greedily, keeping only rewrites that shorten it.
pub fn simplify(p: &Poly, links: &[LinkSyms], which: Identities) -> Poly {
    let mut best = p.clone();
    loop {
        let mut improved = false;
        for link in links {
            if !link.q.iter().any(|&s| best.contains(s)) {
                continue;
            }
            for lead in 0..link.q.len() {
                let cand = reduce_sphere(&best, link, lead);
                if cand.cost() < best.cost() {
                    best = cand;
                    improved = true;
                }
                if which == Identities::TangentBundle {
                    let cand = reduce_tangent(&best, link, lead);
                    if cand.cost() < best.cost() {
                        best = cand;
                        improved = true;
                    }
                }
            }
        }
        if !improved {
            return best;
        }
    }
}

/// The normal form of `p` modulo the ideal of the link constraints `|q_i|² − 1`: every power
/// `q_i1^e`, `e ≥ 2`, rewritten with `q_i1² = 1 − Σ_{k>1} q_ik²`. The constraints of different
/// links have coprime leading monomials `q_i1²`, so they form a Gröbner basis and the normal form
/// is zero exactly when `p` lies in the ideal: a proof that `p` vanishes on the whole manifold.
pub fn normal_form(p: &Poly, links: &[LinkSyms]) -> Poly {
    links
        .iter()
        .fold(p.clone(), |acc, l| reduce_sphere(&acc, l, 0))
}

/// `|q_i|²` of a link as a polynomial.
#[cfg(test)]
pub fn norm_sq(syms: &[Sym]) -> Poly {
    use crate::symbolic::poly::{Coeff, Monomial};
    use num_traits::One;
    let mut p = Poly::zero();
    for &s in syms {
        p.add_term(Monomial::from_factors(vec![(s, 2)]), Coeff::one());
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link() -> LinkSyms {
        LinkSyms {
            q: vec![Sym::Q(0, 0), Sym::Q(0, 1)],
            qd: vec![Sym::Qd(0, 0), Sym::Qd(0, 1)],
        }
    }

    #[test]
    fn unit_norm_collapses() {
        let l = link();
        let m = Poly::sym(Sym::Param(0));
        let p = norm_sq(&l.q).mul(&m); // m (x² + y²)
        assert_eq!(simplify(&p, &[l], Identities::Sphere), m);
    }

    #[test]
    fn normal_form_decides_membership_in_the_constraint_ideal() {
        let l = link();
        let (x, y) = (Poly::sym(Sym::Q(0, 0)), Poly::sym(Sym::Q(0, 1)));
        // (x² + y²)² − 1 = (|q|² − 1)(|q|² + 1) vanishes on the circle; x² − y² does not.
        let p = norm_sq(&l.q).pow(2).sub(&Poly::int(1));
        assert!(normal_form(&p, std::slice::from_ref(&l)).is_zero());
        let q = x.pow(2).sub(&y.pow(2));
        assert!(!normal_form(&q, &[l]).is_zero());
    }

    #[test]
    fn lone_square_is_kept() {
        let l = link();
        let p = Poly::sym(Sym::Q(0, 0)).pow(2);
        assert_eq!(simplify(&p, &[l], Identities::Sphere), p);
    }

    #[test]
    fn tangency_collapses() {
        let l = link();
        let t = Poly::sym(Sym::Q(0, 0))
            .mul(&Poly::sym(Sym::Qd(0, 0)))
            .add(&Poly::sym(Sym::Q(0, 1)).mul(&Poly::sym(Sym::Qd(0, 1))));
        let p = t
            .mul(&Poly::sym(Sym::Param(1)))
            .add(&Poly::sym(Sym::Param(2)));
        assert_eq!(
            simplify(&p, std::slice::from_ref(&l), Identities::TangentBundle),
            Poly::sym(Sym::Param(2))
        );
        // Sphere-only simplification must leave tangency terms alone.
        assert_eq!(simplify(&p, &[l], Identities::Sphere), p);
    }

    #[test]
    fn rewrites_preserve_values_on_the_manifold() {
        let l = link();
        let (x, y, a) = (0.6_f64, 0.8_f64, 1.7);
        let (vx, vy) = (-y * a, x * a);
        let env = |s: Sym| match s {
            Sym::Q(0, 0) => x,
            Sym::Q(0, 1) => y,
            Sym::Qd(0, 0) => vx,
            Sym::Qd(0, 1) => vy,
            _ => 2.0,
        };
        let p = Poly::sym(Sym::Q(0, 0)).pow(4).add(
            &Poly::sym(Sym::Q(0, 0))
                .mul(&Poly::sym(Sym::Qd(0, 0)))
                .pow(2),
        );
        for lead in 0..2 {
            for r in [reduce_sphere(&p, &l, lead), reduce_tangent(&p, &l, lead)] {
                assert!((r.eval(&env) - p.eval(&env)).abs() < 1e-12);
            }
        }
    }
}
