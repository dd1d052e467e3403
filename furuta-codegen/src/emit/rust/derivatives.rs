//! The variables the Jacobians differentiate by and the derivatives of the solved system by
//! each: shared by the unrolled Jacobians (jacobians.rs) and the looped ones (looped.rs).

use super::solve::Solved;
use super::EmitCtx;
use crate::mechanics::Mechanics;
use crate::symbolic::poly::{Poly, Sym};
use proc_macro2::TokenStream;

/// One variable the Jacobians differentiate by: a symbol, the tag of its locals, and where its
/// column is (`Q`/`Qd`: ambient index; `Input`: input index).
pub(super) struct Var {
    pub(super) sym: Sym,
    pub(super) tag: String,
    pub(super) col: usize,
}

impl Var {
    /// The tag without its trailing `_`, for the names of single locals.
    pub(super) fn short(&self) -> &str {
        self.tag.trim_end_matches('_')
    }
}

/// The variables in column order: every `q`, every `q̇`, every input.
pub(super) fn variables(ctx: &EmitCtx, mech: &Mechanics, nu: usize) -> Vec<Var> {
    let mut vars: Vec<Var> = Vec::new();
    for (prefix, velocity) in [("q", false), ("qd", true)] {
        for (l, link) in mech.links.iter().enumerate() {
            let syms = if velocity { &link.qd } else { &link.q };
            for (k, &s) in syms.iter().enumerate() {
                let col = ctx.offsets[l] + k;
                vars.push(Var {
                    sym: s,
                    tag: format!("{prefix}{col}_"),
                    col,
                });
            }
        }
    }
    for k in 0..nu {
        vars.push(Var {
            sym: Sym::Input(k as u16),
            tag: format!("u{k}_"),
            col: k,
        });
    }
    vars
}

/// The tangential rates `ω_l` the reduced system is written in, as variables of their own
/// (no column: their responses enter the columns of `q_l` and `q̇_l` by the chain rule).
pub(super) fn rate_variables(mech: &Mechanics) -> Vec<Var> {
    (0..mech.links.len())
        .filter(|&l| mech.omega[l])
        .map(|l| Var {
            sym: Sym::W(l as u16),
            tag: format!("om{l}_"),
            col: l,
        })
        .collect()
}

/// Per variable, the nonzero `∂ĉ_i/∂x` and `∂â_ij/∂x` (`j ≤ i`) of the solved system, and
/// those of the back substitution, as indices into `polys`.
pub(super) struct Derivatives {
    pub(super) polys: Vec<Poly>,
    /// `dc[v][i]`: `∂ĉ_i/∂x_v`, `None` when zero.
    pub(super) dc: Vec<Vec<Option<usize>>>,
    /// `da[v]`: the nonzero `(i, j, ∂â_ij/∂x_v)`.
    pub(super) da: Vec<Vec<(usize, usize, usize)>>,
    /// `bc[v][b][t]`: `∂c_k/∂x_v` of row `t` of eliminated block `b`.
    pub(super) bc: Vec<Vec<Vec<Option<usize>>>>,
    /// `ba[v]`: the nonzero `(b, t, r, ∂A_k,r/∂x_v)` of the eliminated blocks.
    pub(super) ba: Vec<Vec<(usize, usize, usize, usize)>>,
}

impl Derivatives {
    pub(super) fn new(sol: &Solved, vars: &[Var]) -> Self {
        let r = sol;
        let n = r.a.rows;
        let mut d = Derivatives {
            polys: Vec::new(),
            dc: Vec::new(),
            da: Vec::new(),
            bc: Vec::new(),
            ba: Vec::new(),
        };
        for v in vars {
            let mut bc = Vec::new();
            let mut ba = Vec::new();
            for (bi, (_, rows, cs)) in sol.back.iter().enumerate() {
                let mut bct = Vec::new();
                for (t, (row, ct)) in rows.iter().zip(cs).enumerate() {
                    let p = ct.diff(v.sym);
                    bct.push((!p.is_zero()).then(|| {
                        d.polys.push(p);
                        d.polys.len() - 1
                    }));
                    for (k, a) in row.iter().enumerate() {
                        let p = a.diff(v.sym);
                        if !p.is_zero() {
                            d.polys.push(p);
                            ba.push((bi, t, k, d.polys.len() - 1));
                        }
                    }
                }
                bc.push(bct);
            }
            d.bc.push(bc);
            d.ba.push(ba);
            let mut dci = Vec::with_capacity(n);
            for i in 0..n {
                // Explicit: the part through ω_l is added by the chain rule (`Jac::chain`).
                let p = r.c.at(i, 0).diff(v.sym);
                dci.push((!p.is_zero()).then(|| {
                    d.polys.push(p);
                    d.polys.len() - 1
                }));
            }
            let mut dai = Vec::new();
            for i in 0..n {
                for j in 0..=i {
                    let p = r.a.at(i, j).diff(v.sym);
                    if !p.is_zero() {
                        d.polys.push(p);
                        dai.push((i, j, d.polys.len() - 1));
                    }
                }
            }
            d.dc.push(dci);
            d.da.push(dai);
        }
        d
    }

    /// Whether variable `v` enters the back substitution of an eliminated block directly.
    pub(super) fn in_back(&self, v: usize) -> bool {
        !self.ba[v].is_empty() || self.bc[v].iter().flatten().any(Option::is_some)
    }

    /// For each `j`, how many variables have a right-hand side whose single structural nonzero
    /// is entry `j` (given which entries of the solution `w` are nonzero) and do not enter the
    /// back substitution.
    pub(super) fn single_patterns(&self, w: &[Option<TokenStream>]) -> Vec<usize> {
        let n = w.len();
        let mut single = vec![0usize; n];
        for (v, (dc, da)) in self.dc.iter().zip(&self.da).enumerate() {
            if self.in_back(v) {
                continue;
            }
            let mut nz: Vec<bool> = dc.iter().map(Option::is_some).collect();
            for &(i, j, _) in da {
                nz[i] |= w[j].is_some();
                if i != j {
                    nz[j] |= w[i].is_some();
                }
            }
            if let [j] = (0..n).filter(|&i| nz[i]).collect::<Vec<_>>().as_slice() {
                single[*j] += 1;
            }
        }
        single
    }
}
