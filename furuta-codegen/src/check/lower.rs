//! Lowering typed expressions to matrices of polynomials: the checker's proofs (rotation.rs)
//! and every later stage read the checked model's expressions through these functions.

use super::{FixedMatrix, Manifold, TExpr};
use crate::parse::ast::BinOp;
use crate::symbolic::passes::manifold::LinkSyms;
use crate::symbolic::poly::{PMat, Poly, Sym};

/// The entries of a fixed matrix.
pub fn fixed(f: FixedMatrix) -> PMat {
    let (r, c) = f.shape();
    match f {
        FixedMatrix::C => PMat::from_ints(r, c, &[1, 0, 0, 1, 0, 0]),
        FixedMatrix::D => PMat::from_ints(r, c, &[0, 0, 0, 0, 0, 1]),
        FixedMatrix::S => PMat::from_ints(r, c, &[0, -1, 1, 0]),
    }
}

/// The hat map `S(v)` of a 3-vector of polynomials.
pub fn hat(v: &PMat) -> PMat {
    let z = Poly::zero();
    let (a, b, c) = (v.at(0, 0), v.at(1, 0), v.at(2, 0));
    PMat {
        rows: 3,
        cols: 3,
        data: vec![
            z.clone(),
            c.neg(),
            b.clone(),
            c.clone(),
            z.clone(),
            a.neg(),
            b.neg(),
            a.clone(),
            z,
        ],
    }
}

/// Lowers a typed expression to a matrix of polynomials.
pub fn lower(e: &TExpr, links: &[LinkSyms]) -> PMat {
    match e {
        TExpr::Num(c) => PMat::scalar(Poly::constant(c.clone())),
        TExpr::Param(i) => PMat::scalar(Poly::sym(Sym::Param(*i as u16))),
        TExpr::Link(i) => PMat::column(links[*i].q.iter().map(|&s| Poly::sym(s)).collect()),
        TExpr::Fixed(f) => fixed(*f),
        TExpr::Basis { index, dim } => {
            let mut v = PMat::zeros(*dim, 1);
            *v.at_mut(index - 1, 0) = Poly::int(1);
            v
        }
        TExpr::Identity(n) => PMat::identity(*n),
        TExpr::Hat(a) => hat(&lower(a, links)),
        TExpr::Neg(a) => lower(a, links).map(Poly::neg),
        TExpr::Transpose(a) => lower(a, links).transpose(),
        TExpr::Bin(op, a, b) => {
            let (a, b) = (lower(a, links), lower(b, links));
            match op {
                BinOp::Add => a.add(&b),
                BinOp::Sub => a.sub(&b),
                BinOp::Mul => {
                    if a.cols == b.rows {
                        a.mul(&b)
                    } else if a.rows == 1 && a.cols == 1 {
                        b.scale(a.at(0, 0))
                    } else {
                        a.scale(b.at(0, 0))
                    }
                }
            }
        }
    }
}

/// The symbols of each link's components and velocities, for links on these manifolds.
pub fn link_symbols(manifolds: &[Manifold]) -> Vec<LinkSyms> {
    manifolds
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let n = m.ambient();
            LinkSyms {
                q: (0..n).map(|k| Sym::Q(i as u16, k as u8)).collect(),
                qd: (0..n).map(|k| Sym::Qd(i as u16, k as u8)).collect(),
            }
        })
        .collect()
}
