//! The calculus of the mechanics on matrices of polynomials: gradients and time derivatives.

use crate::symbolic::passes::manifold::LinkSyms;
use crate::symbolic::poly::{PMat, Poly, Sym};

pub(super) fn column(syms: &[Sym]) -> PMat {
    PMat::column(syms.iter().map(|&s| Poly::sym(s)).collect())
}

pub(super) fn gradient(p: &Poly, syms: &[Sym]) -> PMat {
    PMat::column(syms.iter().map(|&s| p.diff(s)).collect())
}

/// Time derivative along the motion of a function of `q` and `q̇` (`q̈` not allowed).
pub(super) fn time_derivative(p: &Poly, links: &[LinkSyms]) -> Poly {
    let mut out = Poly::zero();
    for l in links {
        for (k, &s) in l.q.iter().enumerate() {
            let d = p.diff(s);
            if !d.is_zero() {
                out = out.add(&d.mul(&Poly::sym(l.qd[k])));
            }
        }
    }
    out
}
