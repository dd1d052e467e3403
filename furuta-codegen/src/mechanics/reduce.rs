//! The reduced system of the forward dynamics: `A w = c` with `q̈_i = B_i w_i − |q̇_i|² q_i`
//! (see the module documentation of [`super`]).

use super::calculus::column;
use super::{fixed, hat, Links, Reduced};
use crate::check::{FixedMatrix, Manifold};
use crate::symbolic::poly::{Coeff, PMat, Poly};

/// `B_i`, whose columns span the tangent space of link `i` everywhere: `S q_i` on S¹, `−S(q_i)`
/// on S².
fn tangent_basis(links: &Links, i: usize) -> PMat {
    let q = column(&links.syms[i].q);
    match links.manifolds[i] {
        Manifold::S1 => fixed(FixedMatrix::S).mul(&q),
        Manifold::S2 => hat(&q).map(Poly::neg),
    }
}

/// The diagonal block `B_iᵀ m_ii B_i + λ_i q_i q_iᵀ` of an S² link, `λ_i = tr(m_ii) / 3`: for
/// the usual isotropic `m_ii = μ I` the block becomes `μ (I − q qᵀ) + μ q qᵀ = μ I`, diagonal.
fn with_normal_term(links: &Links, i: usize, block: PMat, m_ii: &PMat) -> PMat {
    let q = column(&links.syms[i].q);
    let third = Poly::constant(Coeff::new(1.into(), 3.into()));
    let lambda = m_ii
        .at(0, 0)
        .add(m_ii.at(1, 1))
        .add(m_ii.at(2, 2))
        .mul(&third);
    block.add(&q.mul(&q.transpose()).scale(&lambda))
}

/// Builds `A` (symmetric) and `c` from the mass blocks, F terms, potential gradients and
/// generalised inputs.
pub(super) fn reduce(
    links: &Links,
    blocks: &[Vec<PMat>],
    f_terms: &[PMat],
    grad_u: &[PMat],
    tau: &[PMat],
) -> Reduced {
    let nl = links.syms.len();
    let basis: Vec<PMat> = (0..nl).map(|i| tangent_basis(links, i)).collect();
    let sizes: Vec<usize> = basis.iter().map(|b| b.cols).collect();
    let n: usize = sizes.iter().sum();
    let offs: Vec<usize> = sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect();
    let mut a = PMat::zeros(n, n);
    let mut c = PMat::zeros(n, 1);
    let mut ambient = Vec::with_capacity(nl);
    for i in 0..nl {
        for j in i..nl {
            let mut blk = basis[i].transpose().mul(&blocks[i][j]).mul(&basis[j]);
            if i == j && links.manifolds[i] == Manifold::S2 {
                blk = with_normal_term(links, i, blk, &blocks[i][i]);
            }
            for r in 0..sizes[i] {
                for s in 0..sizes[j] {
                    let p = links.sphere(blk.at(r, s));
                    *a.at_mut(offs[j] + s, offs[i] + r) = p.clone();
                    *a.at_mut(offs[i] + r, offs[j] + s) = p;
                }
            }
        }
        let mut rhs = tau[i].sub(&f_terms[i]).sub(&grad_u[i]);
        for (j, block) in blocks[i].iter().enumerate() {
            let qd = links.qd(j);
            let v2 = qd.dot(&qd);
            rhs = rhs.add(&block.mul(&column(&links.syms[j].q)).scale(&v2));
        }
        let ci = basis[i].transpose().mul(&rhs);
        for r in 0..sizes[i] {
            *c.at_mut(offs[i] + r, 0) = links.tangent(ci.at(r, 0));
        }
        ambient.push(rhs);
    }
    let mut reduced = Reduced {
        sizes,
        a,
        c,
        elimination: None,
    };
    reduced.elimination = super::eliminate::eliminate(links, &basis, blocks, &ambient, &reduced);
    reduced
}
