//! The exact Jacobians of the forward dynamics, from the same solved system.
//!
//! With the solved system `Â x = ĉ` (the reduced `A w = c`, or its kept rows after the
//! elimination of `μ I` blocks), `Â ∂x/∂v = ∂ĉ/∂v − (∂Â/∂v) x` reuses the factorisation of `Â`
//! (one more substitution per variable), the eliminated blocks follow from differentiating
//! their back substitution, `∂w_k/∂v = (∂c_k/∂v − (∂A_kr/∂v) x − A_kr ∂x/∂v) / μ_k`, and
//! `∂q̈_i/∂v = (∂B_i/∂v) w_i + B_i ∂w_i/∂v − ∂(|q̇_i|² q_i)/∂v`. The polynomials are exact
//! derivatives of those the forward dynamics emits, built into the same graph; structural
//! zeros are skipped.

use super::body::Body;
use super::derivatives::{rate_variables, variables, Derivatives, Var};
use super::reduced::{
    accelerations, bind_system, link_idents, reduced_offsets, tangent_map, System,
};
use super::solve::{signed_sum, sum_into, Factors, Plan};
use super::{from_entries, vec_ty, EmitCtx, Method};
use crate::check::Manifold;
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::graph::Id;
use crate::symbolic::poly::{Coeff, Poly, Sym};
use num_traits::One;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// An entry of a Jacobian, `None` when structurally zero.
type Entries = Vec<Vec<Option<TokenStream>>>;

/// The state of one Jacobian emission: the body, the solved reduced system, and the three
/// Jacobians filled column by column.
struct Jac<'a, 'n> {
    ctx: &'a EmitCtx,
    mech: &'a Mechanics,
    b: Body<'n>,
    sys: System,
    plan: Plan,
    ldl: Factors<TokenStream>,
    /// The solution of the solved system (kept indices).
    x: Vec<Option<TokenStream>>,
    /// All of `w`.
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
        let n = self.x.len();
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
            if let Some(wj) = &self.x[j] {
                subs[i].push(self.b.mul(&nm, wj));
            }
            if i != j {
                if let Some(wi) = &self.x[i] {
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

    /// The back substitution of `∂x` (kept indices) for variable `vi` (`None`: a variable that
    /// does not enter it): `∂w_k = (∂c_k − (∂A_kr) x − A_kr ∂x) / μ_k`, with all of `∂w`.
    fn back(
        &mut self,
        vi: Option<(usize, &Var)>,
        dx: &[Option<TokenStream>],
        x_name: &str,
    ) -> Vec<Option<TokenStream>> {
        let mut base: Vec<Vec<Option<TokenStream>>> = self
            .sys
            .back_c
            .iter()
            .map(|rows| vec![None; rows.len()])
            .collect();
        if let Some((vi, v)) = vi {
            let mut subs: Vec<Vec<Vec<TokenStream>>> =
                base.iter().map(|r| vec![Vec::new(); r.len()]).collect();
            for &(bi, t, r, k) in &self.d.ba[vi] {
                let e = self.b.expr(self.droots[k]);
                let nm = format_ident!(
                    "_da{}_{}_{}",
                    self.plan.blocks[bi].offset + t,
                    self.plan.kept[r],
                    v.short()
                );
                self.b.bind_named(&nm, e);
                if let Some(xr) = &self.x[r] {
                    subs[bi][t].push(self.b.mul(&quote!(#nm), xr));
                }
            }
            for (bi, rows) in subs.into_iter().enumerate() {
                for (t, s) in rows.into_iter().enumerate() {
                    let dc = self.d.bc[vi][bi][t].map(|k| {
                        let e = self.b.expr(self.droots[k]);
                        if self.d.polys[k].terms().all(|(m, _)| m.total_degree() == 0) {
                            return e;
                        }
                        let nm =
                            format_ident!("_dc{}_{}", self.plan.blocks[bi].offset + t, v.short());
                        self.b.bind_named(&nm, e);
                        quote!(#nm)
                    });
                    base[bi][t] = sum_into(&mut self.b, dc, s);
                }
            }
        }
        let (a, inv_mu) = (self.sys.back_a.clone(), self.sys.inv_mu.clone());
        self.plan
            .back_substitute(&mut self.b, &base, &a, &inv_mu, dx, x_name)
    }

    /// `B A⁻¹ e_j` in ambient rows, computed (and bound) once.
    fn unit_response(&mut self, j: usize) -> Vec<Option<TokenStream>> {
        if let Some(bz) = &self.unit[j] {
            return bz.clone();
        }
        let n = self.x.len();
        let mut e = vec![None; n];
        e[j] = Some(self.b.konst(&Coeff::one()));
        let names = (format!("yz{j}_"), format!("z{j}_"));
        let z = self
            .plan
            .solve(&mut self.b, &self.ldl, &e, (&names.0, &names.1));
        let z = self.back(None, &z, &names.1);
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
        vi: usize,
        v: &Var,
        rhs: &[Option<TokenStream>],
        one: &[bool],
    ) -> Vec<Option<TokenStream>> {
        let nonzero: Vec<usize> = (0..rhs.len()).filter(|&i| rhs[i].is_some()).collect();
        let in_back = self.d.in_back(vi);
        match nonzero.as_slice() {
            [] if !in_back => vec![None; self.ctx.nq],
            &[j] if self.single[j] >= 2 && !in_back => {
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
                let dx = if nonzero.is_empty() {
                    vec![None; rhs.len()]
                } else {
                    self.plan.solve(&mut self.b, &self.ldl, rhs, (&y, &x))
                };
                let dw = self.back(Some((vi, v)), &dx, &x);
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

    /// `∂q̈/∂ω_l` in ambient rows for the rate variable `v` (`ω_l`): `B ∂w/∂ω_l`, and on the
    /// rows of link `l` the `−2 ω_l q_lk` of `−∂(ω_l² q_l)/∂ω_l`; each nonzero row bound once
    /// (`_bw<l>_<row>`), as every variable of link `l` reuses it.
    fn rate_response(&mut self, vi: usize, v: &Var) -> Vec<Option<TokenStream>> {
        let (rhs, one) = self.rhs(vi, v);
        let bdw = self.response(vi, v, &rhs, &one);
        let l = v.col;
        let om = self.b.names_rust(Sym::W(l as u16));
        self.b.use_sym(Sym::W(l as u16));
        let two_om = self.b.mul(&self.two, &quote!(#om));
        let nm = format_ident!("_om{}_2", l);
        self.b.bind_named(&nm, two_om);
        let own = self.ctx.offsets[l]..self.ctx.offsets[l] + 2;
        bdw.into_iter()
            .enumerate()
            .map(|(row, t)| {
                let mut terms: Vec<(bool, TokenStream)> =
                    t.into_iter().map(|t| (false, t)).collect();
                if own.contains(&row) {
                    let qk = &self.ids[l].0[row - own.start];
                    terms.push((true, self.b.mul(&quote!(#nm), &quote!(#qk))));
                }
                signed_sum(&mut self.b, terms).map(|e| {
                    let nm = format_ident!("_bw{}_{}", l, row);
                    self.b.bind_named(&nm, e);
                    quote!(#nm)
                })
            })
            .collect()
    }

    /// The chain-rule terms of `B ∂w/∂x` through `ω_l` for a variable of link `l`, per
    /// ambient row: `(B ∂w/∂ω_l) ∂ω_l/∂x` with `∂ω/∂q = (q̇₂, −q̇₁)`, `∂ω/∂q̇ = (−q₂, q₁)`
    /// (`true` = subtracted).
    fn chain(
        &mut self,
        v: &Var,
        bw: &[Vec<Option<TokenStream>>],
    ) -> Vec<Option<(bool, TokenStream)>> {
        let (l, minus, partial) = match v.sym {
            Sym::Q(l, m) | Sym::Qd(l, m) if self.mech.omega[l as usize] => {
                let (q, qd) = &self.ids[l as usize];
                let (minus, p) = match (v.sym, m) {
                    (Sym::Q(..), 0) => (false, &qd[1]),
                    (Sym::Q(..), _) => (true, &qd[0]),
                    (_, 0) => (true, &q[1]),
                    _ => (false, &q[0]),
                };
                (l as usize, minus, quote!(#p))
            }
            _ => return vec![None; self.ctx.nq],
        };
        let at = self.mech.omega[..l].iter().filter(|&&w| w).count();
        bw[at]
            .clone()
            .into_iter()
            .map(|t| t.map(|t| (minus, self.b.mul(&t, &partial))))
            .collect()
    }

    /// Fills column `v.col` of the Jacobian by `v`, row by row, from `B ∂w/∂x` (its explicit
    /// part `bdw` and the chain-rule terms through `ω`).
    fn fill_column(
        &mut self,
        v: &Var,
        bdw: &[Option<TokenStream>],
        chain: &[Option<(bool, TokenStream)>],
    ) {
        for li in 0..self.ids.len() {
            for k in 0..self.ids[li].0.len() {
                let row = self.ctx.offsets[li] + k;
                let mut terms: Vec<(bool, TokenStream)> =
                    bdw[row].clone().into_iter().map(|t| (false, t)).collect();
                terms.extend(chain[row].clone());
                match v.sym {
                    Sym::Q(l, m) if l as usize == li => {
                        terms.extend(self.position_terms(li, m as usize, k));
                    }
                    // Through ω: in the chain-rule terms.
                    Sym::Qd(..) if self.mech.omega[li] => {}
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
    if super::looped::looped(mech) {
        return super::looped::jacobians(ctx, names, mech);
    }
    let nq = ctx.nq;
    let nu = names.inputs.len();
    let mut vars = variables(ctx, mech, nu);
    let ncols = vars.len();
    vars.extend(rate_variables(mech));
    let plan = &ctx.plan;
    let d = Derivatives::new(&plan.system(&mech.reduced), &vars);
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = d.polys.iter().collect();
    let (sys, droots) = bind_system(&mut b, mech, plan, &refs);
    let ldl = plan.factorise(&mut b, &sys.a);
    // `w` exactly as `forward_dynamics` computes it, so that `qdd` is the same to the bit.
    let x = plan.solve_first(&mut b, &sys.a, Some(&ldl), &sys.c, ("y", "w"));
    let w = plan.back_substitute(&mut b, &sys.back_c, &sys.back_a, &sys.inv_mu, &x, "w");
    let ids = link_idents(&mut b, names, mech);
    let qdd = accelerations(&mut b, mech, &ids, &sys.speeds, &w);
    let zero = b.konst(&Coeff::from_integer(0.into()));
    let two = b.konst(&Coeff::from_integer(2.into()));
    let n = x.len();
    let mut jac = Jac {
        ctx,
        mech,
        b,
        single: d.single_patterns(&x),
        sys,
        plan: plan.clone(),
        ldl,
        x,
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
    // The rates first: their responses serve the columns of their links.
    let bw: Vec<Vec<Option<TokenStream>>> = (ncols..vars.len())
        .map(|vi| jac.rate_response(vi, &vars[vi]))
        .collect();
    for (vi, v) in vars.iter().enumerate().take(ncols) {
        let (rhs, one) = jac.rhs(vi, v);
        let bdw = jac.response(vi, v, &rhs, &one);
        let chain = jac.chain(v, &bw);
        jac.fill_column(v, &bdw, &chain);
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
    let inline = super::inline::inline_attr("forward_dynamics_jacobians", &ops);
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
