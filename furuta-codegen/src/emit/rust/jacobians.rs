//! The exact Jacobians of the forward dynamics, from the same reduced system.
//!
//! With `A w = c`, `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` reuses the factorisation of `A` (one more
//! substitution per variable), and `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x − ∂(|q̇_i|² q_i)/∂x`.
//! The polynomials `∂A/∂q_k`, `∂c/∂x` are exact derivatives of the emitted `A` and `c`, built
//! into the same graph; structural zeros are skipped.

use super::body::Body;
use super::reduced::{
    accelerations, bind_system, link_idents, reduced_offsets, tangent_map, System,
};
use super::solve::{signed_sum, sum_into, Factorisation};
use super::{from_entries, vec_ty, EmitCtx, Method};
use crate::check::Manifold;
use crate::emit::names::Names;
use crate::mechanics::{Mechanics, Reduced};
use crate::symbolic::graph::Id;
use crate::symbolic::poly::{Coeff, Poly, Sym};
use num_traits::One;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// One variable the Jacobians differentiate by: a symbol, the tag of its locals, and where its
/// column is (`Q`/`Qd`: ambient index; `Input`: input index).
struct Var {
    sym: Sym,
    tag: String,
    col: usize,
}

impl Var {
    /// The tag without its trailing `_`, for the names of single locals.
    fn short(&self) -> &str {
        self.tag.trim_end_matches('_')
    }
}

/// The variables in column order: every `q`, every `q̇`, every input.
fn variables(ctx: &EmitCtx, mech: &Mechanics, nu: usize) -> Vec<Var> {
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

/// Per variable, the nonzero `∂c_i/∂x` and `∂a_ij/∂x` (`j ≤ i`), as indices into `polys`.
struct Derivatives {
    polys: Vec<Poly>,
    /// `dc[v][i]`: `∂c_i/∂x_v`, `None` when zero.
    dc: Vec<Vec<Option<usize>>>,
    /// `da[v]`: the nonzero `(i, j, ∂a_ij/∂x_v)`.
    da: Vec<Vec<(usize, usize, usize)>>,
}

impl Derivatives {
    fn new(r: &Reduced, vars: &[Var]) -> Self {
        let n = r.a.rows;
        let mut d = Derivatives {
            polys: Vec::new(),
            dc: Vec::new(),
            da: Vec::new(),
        };
        for v in vars {
            let mut dci = Vec::with_capacity(n);
            for i in 0..n {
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

    /// For each `j`, how many variables have a right-hand side whose single structural nonzero
    /// is entry `j` (given which entries of `w` are nonzero).
    fn single_patterns(&self, w: &[Option<TokenStream>]) -> Vec<usize> {
        let n = w.len();
        let mut single = vec![0usize; n];
        for (dc, da) in self.dc.iter().zip(&self.da) {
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

/// An entry of a Jacobian, `None` when structurally zero.
type Entries = Vec<Vec<Option<TokenStream>>>;

/// The state of one Jacobian emission: the body, the solved reduced system, and the three
/// Jacobians filled column by column.
struct Jac<'a, 'n> {
    ctx: &'a EmitCtx,
    mech: &'a Mechanics,
    b: Body<'n>,
    sys: System,
    ldl: Factorisation,
    w: Vec<Option<TokenStream>>,
    ids: Vec<(Vec<Ident>, Vec<Ident>)>,
    woff: Vec<usize>,
    d: Derivatives,
    droots: Vec<Id>,
    single: Vec<usize>,
    /// `B A⁻¹ e_j` in ambient rows, once computed.
    unit: Vec<Option<Vec<Option<TokenStream>>>>,
    two: TokenStream,
    jq: Entries,
    jqd: Entries,
    ju: Entries,
}

impl Jac<'_, '_> {
    /// `rhs_i = ∂c_i/∂x − Σ_j ∂a_ij/∂x w_j` for variable `vi`, and which entries are exactly 1
    /// (an input entering `c` linearly with unit coefficient).
    fn rhs(&mut self, vi: usize, v: &Var) -> (Vec<Option<TokenStream>>, Vec<bool>) {
        let n = self.w.len();
        let mut dc_names: Vec<Option<TokenStream>> = Vec::with_capacity(n);
        for (i, slot) in self.d.dc[vi].iter().enumerate() {
            dc_names.push(slot.map(|k| {
                let e = self.b.expr(self.droots[k]);
                // A constant is already a local (`_k1`); anything else gets a name.
                if self.d.polys[k].terms().all(|(m, _)| m.total_degree() == 0) {
                    return e;
                }
                let nm = format_ident!("_dc{}_{}", i, v.short());
                self.b.bind_named(&nm, e);
                quote!(#nm)
            }));
        }
        let mut subs: Vec<Vec<TokenStream>> = vec![Vec::new(); n];
        for &(i, j, k) in &self.d.da[vi] {
            let e = self.b.expr(self.droots[k]);
            let nm = format_ident!("_da{}_{}_{}", i, j, v.short());
            self.b.bind_named(&nm, e);
            let nm = quote!(#nm);
            if let Some(wj) = &self.w[j] {
                subs[i].push(self.b.mul(&nm, wj));
            }
            if i != j {
                if let Some(wi) = &self.w[i] {
                    subs[j].push(self.b.mul(&nm, wi));
                }
            }
        }
        let one: Vec<bool> = (0..n)
            .map(|i| {
                subs[i].is_empty()
                    && self.d.dc[vi][i].is_some_and(|k| self.d.polys[k] == Poly::int(1))
            })
            .collect();
        let rhs = subs
            .into_iter()
            .enumerate()
            .map(|(i, s)| sum_into(&mut self.b, dc_names[i].clone(), s))
            .collect();
        (rhs, one)
    }

    /// `B x` in ambient rows for the reduced vector `x`.
    fn tangent(&mut self, x: &[Option<TokenStream>]) -> Vec<Vec<Option<TokenStream>>> {
        let mut out = Vec::with_capacity(self.ids.len());
        for (li, (q, _)) in self.ids.iter().enumerate() {
            let size = self.mech.reduced.sizes[li];
            let range = self.woff[li]..self.woff[li] + size;
            out.push(tangent_map(
                &mut self.b,
                self.mech.manifolds[li],
                q,
                &x[range],
            ));
        }
        out
    }

    /// `B A⁻¹ e_j` in ambient rows, computed (and bound) once.
    fn unit_response(&mut self, j: usize) -> Vec<Option<TokenStream>> {
        if let Some(bz) = &self.unit[j] {
            return bz.clone();
        }
        let n = self.w.len();
        let mut e = vec![None; n];
        e[j] = Some(self.b.konst(&Coeff::one()));
        let names = (format!("yz{j}_"), format!("z{j}_"));
        let z = self.ldl.solve(&mut self.b, &e, (&names.0, &names.1));
        let mut bz = Vec::with_capacity(self.ctx.nq);
        for (li, t) in self.tangent(&z).into_iter().enumerate() {
            for (k, t) in t.into_iter().enumerate() {
                bz.push(t.map(|t| {
                    let nm = format_ident!("_bz{}_{}", j, self.ctx.offsets[li] + k);
                    self.b.bind_named(&nm, t);
                    quote!(#nm)
                }));
            }
        }
        self.unit[j] = Some(bz.clone());
        bz
    }

    /// `B ∂w/∂x` in ambient rows: by a solve of its own, or, when the right-hand side has one
    /// entry `r_j` and other variables share that pattern, as `r_j B A⁻¹ e_j`.
    fn response(
        &mut self,
        v: &Var,
        rhs: &[Option<TokenStream>],
        one: &[bool],
    ) -> Vec<Option<TokenStream>> {
        let nonzero: Vec<usize> = (0..rhs.len()).filter(|&i| rhs[i].is_some()).collect();
        match nonzero.as_slice() {
            [] => vec![None; self.ctx.nq],
            &[j] if self.single[j] >= 2 => {
                let bz = self.unit_response(j);
                if one[j] {
                    return bz;
                }
                let rj = rhs[j].clone().map(|e| {
                    let nm = format_ident!("_r{}", v.short());
                    self.b.bind_named(&nm, e);
                    quote!(#nm)
                });
                bz.iter()
                    .map(|t| match (t, &rj) {
                        (Some(t), Some(rj)) => Some(self.b.mul(rj, t)),
                        _ => None,
                    })
                    .collect()
            }
            _ => {
                let y = format!("y{}", v.tag);
                let x = format!("w{}", v.tag);
                let dw = self.ldl.solve(&mut self.b, rhs, (&y, &x));
                self.tangent(&dw).into_iter().flatten().collect()
            }
        }
    }

    /// The terms of `∂(B_i w_i)/∂q_im`, component `k`, and of `−∂(|q̇_i|² q_i)/∂q_im`
    /// (`true` = subtracted).
    fn position_terms(&self, li: usize, m: usize, k: usize) -> Vec<(bool, TokenStream)> {
        let mut terms = Vec::new();
        let w0 = self.woff[li];
        match self.mech.manifolds[li] {
            Manifold::S1 => {
                if let Some(w0) = &self.w[w0] {
                    match (m, k) {
                        (0, 1) => terms.push((false, w0.clone())),
                        (1, 0) => terms.push((true, w0.clone())),
                        _ => {}
                    }
                }
            }
            Manifold::S2 => {
                // (w × e_m)_k = ε_{k a m} w_a, a the third index.
                if k != m {
                    let a = 3 - k - m;
                    let positive = (k + 1) % 3 == a;
                    if let Some(wa) = &self.w[w0 + a] {
                        terms.push((!positive, wa.clone()));
                    }
                }
            }
        }
        if k == m {
            let v2 = &self.sys.speeds[li];
            terms.push((true, quote!(#v2)));
        }
        terms
    }

    /// Fills column `v.col` of the Jacobian by `v`, row by row, from `B ∂w/∂x`.
    fn fill_column(&mut self, v: &Var, bdw: &[Option<TokenStream>]) {
        for li in 0..self.ids.len() {
            for k in 0..self.ids[li].0.len() {
                let row = self.ctx.offsets[li] + k;
                let mut terms: Vec<(bool, TokenStream)> =
                    bdw[row].clone().into_iter().map(|t| (false, t)).collect();
                match v.sym {
                    Sym::Q(l, m) if l as usize == li => {
                        terms.extend(self.position_terms(li, m as usize, k));
                    }
                    Sym::Qd(l, m) if l as usize == li => {
                        // ∂(|q̇_i|² q_i)/∂q̇_im = 2 q̇_im q_i.
                        let (q, qdn) = &self.ids[li];
                        let (dm, qk) = (&qdn[m as usize], &q[k]);
                        let (dm, qk) = (quote!(#dm), quote!(#qk));
                        let t = self.b.mul(&self.two, &dm);
                        terms.push((true, self.b.mul(&t, &qk)));
                    }
                    _ => {}
                }
                let e = signed_sum(&mut self.b, terms);
                match v.sym {
                    Sym::Q(..) => self.jq[row][v.col] = e,
                    Sym::Qd(..) => self.jqd[row][v.col] = e,
                    _ => self.ju[row][v.col] = e,
                }
            }
        }
    }
}

/// `forward_dynamics_jacobians`: `q̈` with `∂q̈/∂q`, `∂q̈/∂q̇` and `∂q̈/∂u`.
pub(super) fn jacobians(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    let nq = ctx.nq;
    let nu = names.inputs.len();
    let vars = variables(ctx, mech, nu);
    let d = Derivatives::new(&mech.reduced, &vars);
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = d.polys.iter().collect();
    let (sys, droots) = bind_system(&mut b, mech, &refs);
    let ldl = Factorisation::new(&mut b, &sys.a);
    let w = ldl.solve(&mut b, &sys.c, ("y", "w"));
    let ids = link_idents(&mut b, names, mech);
    let qdd = accelerations(&mut b, mech, &ids, &sys.speeds, &w);
    let zero = b.konst(&Coeff::from_integer(0.into()));
    let two = b.konst(&Coeff::from_integer(2.into()));
    let n = w.len();
    let mut jac = Jac {
        ctx,
        mech,
        b,
        single: d.single_patterns(&w),
        sys,
        ldl,
        w,
        ids,
        woff: reduced_offsets(mech),
        d,
        droots,
        unit: vec![None; n],
        two,
        jq: vec![vec![None; nq]; nq],
        jqd: vec![vec![None; nq]; nq],
        ju: vec![vec![None; nu]; nq],
    };
    for (vi, v) in vars.iter().enumerate() {
        let (rhs, one) = jac.rhs(vi, v);
        let bdw = jac.response(v, &rhs, &one);
        jac.fill_column(v, &bdw);
    }
    let flat = |m: Entries| -> Vec<TokenStream> {
        m.into_iter()
            .flatten()
            .map(|e| e.unwrap_or_else(|| zero.clone()))
            .collect()
    };
    let ret_qdd = from_entries(ctx, nq, 1, qdd);
    let ret_q = from_entries(ctx, nq, nq, flat(jac.jq));
    let ret_qd = from_entries(ctx, nq, nq, flat(jac.jqd));
    let ret_u = from_entries(ctx, nq, nu, flat(jac.ju));
    let (body, ops) = jac.b.finish(ctx);
    let (vq, vu, krate) = (vec_ty(ctx, nq), vec_ty(ctx, nu), &ctx.krate);
    let inline = super::methods::inline_attr("forward_dynamics_jacobians", &ops);
    Method {
        name: "forward_dynamics_jacobians".into(),
        tokens: quote! {
            /// Exact Jacobians of [`forward_dynamics`](Self::forward_dynamics) at `(q, q̇, u)`,
            /// with `q̈` itself: `∂q̈/∂q`, `∂q̈/∂q̇` (NQ × NQ) and `∂q̈/∂u` (NQ × NU), ambient,
            /// row `i` is component `i` of `q̈`.
            ///
            /// Derived from the same reduced system: `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` reuses the
            /// factorisation of `A`, and `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x −
            /// ∂(|q̇_i|² q_i)/∂x`. They differentiate the emitted function, an extension of the
            /// dynamics off the manifold; only their action on directions tangent to `TQ` is
            /// intrinsic (see `Jacobians`).
            #inline
            #[must_use]
            pub fn forward_dynamics_jacobians(&self, q: &#vq, qd: &#vq, input: &#vu) -> #krate::Jacobians<Scalar, #nq, #nu> {
                #body
                #krate::Jacobians {
                    qdd: #ret_qdd,
                    q: #ret_q,
                    qd: #ret_qd,
                    u: #ret_u,
                }
            }
        },
        ops,
    }
}
