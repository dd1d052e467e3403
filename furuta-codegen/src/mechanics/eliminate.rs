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
//! of the reduced entries: with `u_r = (B_iᵀ m_ik)_r` (`A_rk = u_r B_k`) and `B_k B_kᵀ =
//! |q_k|² I − q_k q_kᵀ`, on the sphere `A_rk A_ks = u_r u_sᵀ − s_r s_s` and `A_rk c_k = u_r h_k −
//! s_r t_k`, with `s_r = u_r q_k`, `t_k = q_kᵀ h_k` (`h_k` the ambient right-hand side of link
//! `k`). The parts `M A_rs − (M/μ_k) u_r u_sᵀ` simplify on the manifold (for the 3-DOF pendulum
//! `|u|² = m2² L1² L2²`: this is where `1 − σ²` comes from), and the products `s_r s_s`, `s_r t_k`
//! are kept as products of their content-free factors ([`Entry`]), so that `σ = q2ᵀ C S q1` is
//! computed once. Every part is divided by the common parameter monomial (`m2 L2²`); the system
//! stays symmetric. The entries multiplied out ([`Elimination::a`], `c`) are the same functions
//! of the ambient variables as the emitted ones, so the Jacobians differentiate them. Whether the
//! elimination is used is decided by the emitter, by operation count
//! (`emit::rust::choose_plan`).

use super::calculus::column;
use super::{Links, Reduced};
use crate::check::Manifold;
use crate::symbolic::poly::{fits_f64, Monomial, PMat, Poly, Sym};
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

/// An entry of the kept system as it is emitted: `base + Σ κ f g`, with `κ` parameter-only
/// and `f`, `g` the content-free `ŝ = (B_iᵀ m_ik q_k)_r / content` and `t̂ = q_kᵀ h_k / content`
/// (so that `σ` of the 3-DOF model is computed once, not expanded into every entry).
#[derive(Clone, Debug, Default)]
pub struct Entry {
    /// The polynomial part.
    pub base: Poly,
    /// The products `(κ, f, g)`.
    pub products: Vec<(Poly, Poly, Poly)>,
}

impl Entry {
    /// `base + Σ κ f g` multiplied out exactly: the same function of the ambient variables as
    /// the emitted entry, so that its derivatives are those of the emitted code.
    fn expanded(&self) -> Poly {
        self.products
            .iter()
            .fold(self.base.clone(), |acc, (k, f, g)| {
                acc.add(&k.mul(f).mul(g))
            })
    }
}

/// The reduced system with some `μ I` blocks eliminated: `a w_kept = c`, then
/// `w_k = (c_k − A_k,kept w_kept) / μ_k` with the entries of the full [`Reduced`] system.
#[derive(Clone, Debug)]
pub struct Elimination {
    /// The unknowns of `w` that are solved for, in order.
    pub kept: Vec<usize>,
    /// The eliminated blocks, in order.
    pub blocks: Vec<Eliminated>,
    /// The kept system's matrix (symmetric, `kept.len()` square), multiplied out.
    pub a: PMat,
    /// Its right-hand side, multiplied out.
    pub c: PMat,
    /// The entries of `a` as emitted (row-major, all of them).
    pub a_parts: Vec<Vec<Entry>>,
    /// The entries of `c` as emitted.
    pub c_parts: Vec<Entry>,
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
    if reduced.a.rows > MAX_UNKNOWNS {
        return None;
    }
    let offs = offsets(reduced);
    let chosen = choose_blocks(links, reduced, &offs);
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
    let couplings = Couplings::new(links, basis, blocks, rhs, reduced, &chosen, &kept_links);
    let (a_parts, c_parts) = couplings.kept_parts(links, rhs, reduced, &chosen, &kept);
    let (a_parts, c_parts) = without_common_content(a_parts, c_parts);
    // A coefficient that `f64` cannot hold keeps the plain solve (whose entries are checked).
    let parts = a_parts.iter().flatten().chain(&c_parts).flat_map(|e| {
        std::iter::once(&e.base).chain(e.products.iter().flat_map(|(k, f, g)| [k, f, g]))
    });
    let fits = |p: &Poly| p.terms().all(|(_, k)| fits_f64(k));
    if !parts.chain(chosen.iter().map(|(_, mu)| mu)).all(fits) {
        return None;
    }
    let nk = kept.len();
    let mut a = PMat::zeros(nk, nk);
    let mut c = PMat::zeros(nk, 1);
    for (x, row) in a_parts.iter().enumerate() {
        for (y, e) in row.iter().enumerate() {
            *a.at_mut(x, y) = e.expanded();
        }
        *c.at_mut(x, 0) = c_parts[x].expanded();
    }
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
        a_parts,
        c_parts,
    })
}

/// The offset of each link's unknowns in the reduced system.
fn offsets(reduced: &Reduced) -> Vec<usize> {
    reduced
        .sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect()
}

/// The blocks to eliminate, with their `μ`: S² links whose diagonal block is `μ I` with `μ` a
/// function of the parameters only, in link order; a block coupled to one already taken is
/// skipped.
fn choose_blocks(links: &Links, reduced: &Reduced, offs: &[usize]) -> Vec<(usize, Poly)> {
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
    chosen
}

/// The couplings of the kept unknowns to the eliminated blocks: per chosen block `k` and kept
/// unknown `r` (of link `i`, row `ρ`), `u = (B_iᵀ m_ik)_ρ` (a row of three polynomials) and
/// `s = u q_k` split as content × `ŝ`; per block, `t_k = q_kᵀ h_k` split likewise; and
/// `M / μ_k` with `M = Π μ`.
struct Couplings {
    us: Vec<Vec<PMat>>,
    ss: Vec<Vec<(Monomial, Poly)>>,
    ts: Vec<(Monomial, Poly)>,
    others: Vec<Poly>,
    big_m: Poly,
}

impl Couplings {
    fn new(
        links: &Links,
        basis: &[PMat],
        blocks: &[Vec<PMat>],
        rhs: &[PMat],
        reduced: &Reduced,
        chosen: &[(usize, Poly)],
        kept_links: &[usize],
    ) -> Couplings {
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
        let mut us: Vec<Vec<PMat>> = Vec::new();
        let mut ss: Vec<Vec<(Monomial, Poly)>> = Vec::new();
        let mut ts: Vec<(Monomial, Poly)> = Vec::new();
        for &(k, _) in chosen {
            let q = column(&links.syms[k].q);
            let (mut ur, mut sr) = (Vec::new(), Vec::new());
            for &i in kept_links {
                let bm = basis[i].transpose().mul(&blocks[i][k]);
                for row in 0..reduced.sizes[i] {
                    let mut u = PMat::zeros(1, 3);
                    for t in 0..3 {
                        *u.at_mut(0, t) = bm.at(row, t).clone();
                    }
                    let sv = links.sphere(&u.mul(&q).data[0]);
                    let ct = common_content(std::iter::once(&sv));
                    sr.push((ct.clone(), divide(&sv, &ct)));
                    ur.push(u);
                }
            }
            let tv = links.tangent(&q.transpose().mul(&rhs[k]).data[0]);
            let ct = common_content(std::iter::once(&tv));
            ts.push((ct.clone(), divide(&tv, &ct)));
            us.push(ur);
            ss.push(sr);
        }
        Couplings {
            us,
            ss,
            ts,
            others,
            big_m,
        }
    }

    /// The kept system's entries as parts: `A_rk A_ks = u_r u_sᵀ − s_r s_s` and
    /// `A_rk c_k = u_r h_k − s_r t_k` on the sphere.
    fn kept_parts(
        &self,
        links: &Links,
        rhs: &[PMat],
        reduced: &Reduced,
        chosen: &[(usize, Poly)],
        kept: &[usize],
    ) -> (Vec<Vec<Entry>>, Vec<Entry>) {
        let (us, ss, ts, others) = (&self.us, &self.ss, &self.ts, &self.others);
        let mono = |m: &Monomial| {
            let mut p = Poly::zero();
            p.add_term(m.clone(), crate::symbolic::poly::int(1));
            p
        };
        let nk = kept.len();
        let mut a_parts: Vec<Vec<Entry>> = vec![vec![Entry::default(); nk]; nk];
        let mut c_parts: Vec<Entry> = vec![Entry::default(); nk];
        for x in 0..nk {
            for y in 0..=x {
                let mut base = reduced.a.at(kept[x], kept[y]).mul(&self.big_m);
                let mut products = Vec::new();
                for t in 0..chosen.len() {
                    let uu = us[t][x].mul(&us[t][y].transpose()).data.remove(0);
                    base = base.sub(&uu.mul(&others[t]));
                    let ((cx, fx), (cy, fy)) = (&ss[t][x], &ss[t][y]);
                    if !fx.is_zero() && !fy.is_zero() {
                        let kappa = others[t].mul(&mono(cx)).mul(&mono(cy));
                        products.push((kappa, fx.clone(), fy.clone()));
                    }
                }
                let e = Entry {
                    base: links.sphere(&base),
                    products,
                };
                a_parts[y][x] = e.clone();
                a_parts[x][y] = e;
            }
            let mut base = reduced.c.at(kept[x], 0).mul(&self.big_m);
            let mut products = Vec::new();
            for (t, &(k, _)) in chosen.iter().enumerate() {
                let uh = us[t][x].mul(&rhs[k]).data.remove(0);
                base = base.sub(&uh.mul(&others[t]));
                let ((cx, fx), (ct, ft)) = (&ss[t][x], &ts[t]);
                if !fx.is_zero() && !ft.is_zero() {
                    let kappa = others[t].mul(&mono(cx)).mul(&mono(ct));
                    products.push((kappa, fx.clone(), ft.clone()));
                }
            }
            c_parts[x] = Entry {
                base: links.tangent(&base),
                products,
            };
        }
        (a_parts, c_parts)
    }
}

/// The parts divided by the common parameter monomial of every base and every `κ`.
fn without_common_content(
    a_parts: Vec<Vec<Entry>>,
    c_parts: Vec<Entry>,
) -> (Vec<Vec<Entry>>, Vec<Entry>) {
    let all = a_parts
        .iter()
        .flatten()
        .chain(&c_parts)
        .flat_map(|e| std::iter::once(&e.base).chain(e.products.iter().map(|p| &p.0)));
    let content = common_content(all);
    let scaled = |e: &Entry| Entry {
        base: divide(&e.base, &content),
        products: e
            .products
            .iter()
            .map(|(k, f, g)| (divide(k, &content), f.clone(), g.clone()))
            .collect(),
    };
    let a_parts: Vec<Vec<Entry>> = a_parts
        .iter()
        .map(|row| row.iter().map(scaled).collect())
        .collect();
    let c_parts: Vec<Entry> = c_parts.iter().map(scaled).collect();
    (a_parts, c_parts)
}
