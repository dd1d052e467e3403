//! Large reduced systems: the factorisation and the substitutions as loops over stack arrays.
//!
//! Unrolling the LDLᵀ solve of an `n × n` system emits `O(n³)` straight-line operations, and
//! the Jacobians repeat its substitutions for each of their `2 NQ + NU` variables; from about
//! twenty unknowns the unrolled functions overflow the instruction cache when they run and
//! dominate the compiler's time when they build. Above [`LOOP_THRESHOLD`] unknowns, the
//! entries of `A`, `c` and of their derivatives stay straight-line polynomials (shared
//! subexpressions, as everywhere else), but they are stored into arrays, and a generic dense
//! LDLᵀ factorisation (no pivoting: `A` is symmetric positive definite), its forward and back
//! substitutions, and the Jacobians' tangent maps run as loops over those arrays. The loops
//! use only the `LaneField` arithmetic of the generated code (`+ − × ÷`, no branches), so the
//! looped methods run on every scalar and lane type the unrolled ones run on.

use super::body::Body;
use super::derivatives::{variables, Derivatives, Var};
use super::reduced::{accelerations, bind_system, link_idents, reduced_offsets, tangent_map};
use super::solve::Plan;
use super::{from_entries, mat_ty, vec_ty, EmitCtx, Method};
use crate::check::Manifold;
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::poly::{Coeff, Poly, Sym};
use furuta_opcount::OpCount;
use num_traits::One;
use proc_macro2::TokenStream;
use quote::quote;

/// The number of reduced unknowns (`dim w`, one per S¹ link, three per S² link) from which the
/// forward dynamics and its Jacobians are emitted with loops: the (S²)⁶ chain (18 unknowns)
/// and larger. Every shipped model is far below it.
pub const LOOP_THRESHOLD: usize = 18;

/// Whether a model's forward dynamics and Jacobians take the looped path: the one place that
/// selects it.
pub(super) fn looped(mech: &Mechanics) -> bool {
    mech.reduced.a.rows >= LOOP_THRESHOLD
}

/// Operations of the in-place LDLᵀ factorisation emitted by [`factorise`] for `n` unknowns.
fn factor_ops(n: usize) -> OpCount {
    let mut ops = OpCount::default();
    for j in 0..n {
        ops.div += 1;
        for i in j + 1..n {
            // l_ji, e_ji, and the update of row i from column i on.
            ops.mul += 2;
            let len = (n - i) as u32;
            ops.mul += len;
            ops.add += len;
        }
    }
    ops
}

/// Operations of one solve emitted by [`substitute`] for `n` unknowns.
fn solve_ops(n: usize) -> OpCount {
    let pairs = (n * (n - 1)) as u32;
    OpCount {
        add: pairs,
        mul: pairs + n as u32,
        div: 0,
        sqrt: 0,
    }
}

/// `k` times an operation count.
fn times(ops: OpCount, k: usize) -> OpCount {
    let k = k as u32;
    OpCount {
        add: ops.add * k,
        mul: ops.mul * k,
        div: ops.div * k,
        sqrt: ops.sqrt * k,
    }
}

/// Factorises in place `_u`, an `n × n` array whose upper triangle holds `A` (row `j` is
/// column `j` of the lower triangle), into `A = L D Lᵀ`: afterwards `_u[j][j] = d_j`,
/// `_u[j][i] = l_ij` (`i > j`), and `_inv_d[j] = 1 / d_j`. Right-looking: each pivot row is
/// scaled, then subtracted from the rows below it, along contiguous rows.
fn factorise(n: usize, one: &TokenStream) -> TokenStream {
    quote! {
        for _j in 0..#n {
            let (_top, _rest) = _u.split_at_mut(_j + 1);
            let _p = &mut _top[_j];
            let _d = _p[_j];
            let _inv = #one / _d;
            _inv_d[_j] = _inv;
            for _e in _p[_j + 1..].iter_mut() {
                *_e = *_e * _inv;
            }
            let _p = &*_p;
            for (_o, _row) in _rest.iter_mut().enumerate() {
                let _i = _j + 1 + _o;
                let _t = _p[_i] * _d;
                for (_x, _l) in _row[_i..].iter_mut().zip(&_p[_i..]) {
                    *_x = *_x - _t * *_l;
                }
            }
        }
    }
}

/// Solves `A x = b` in place in the array `x` (holding `b`) with the factorisation of
/// [`factorise`]: `L y = b`, `z = D⁻¹ y`, `Lᵀ x = z`.
fn substitute(n: usize, x: &TokenStream) -> TokenStream {
    quote! {
        for _j in 0..#n {
            let (_h, _t) = #x.split_at_mut(_j + 1);
            let _xj = _h[_j];
            for (_xi, _l) in _t.iter_mut().zip(&_u[_j][_j + 1..]) {
                *_xi = *_xi - *_l * _xj;
            }
        }
        for (_xi, _s) in #x.iter_mut().zip(&_inv_d) {
            *_xi = *_xi * *_s;
        }
        for _i in (0..#n).rev() {
            let (_h, _t) = #x.split_at_mut(_i + 1);
            let mut _s = _h[_i];
            for (_xk, _l) in _t.iter().zip(&_u[_i][_i + 1..]) {
                _s = _s - *_l * *_xk;
            }
            _h[_i] = _s;
        }
    }
}

/// Solves `A X = B` in place in the array `_r` of `n` rows (row `i` holds entry `i` of every
/// right-hand side) with the factorisation of [`factorise`], the right-hand sides innermost
/// (contiguous, so the updates of all of them vectorise together).
fn substitute_many(n: usize) -> TokenStream {
    quote! {
        for _j in 0..#n {
            let (_h, _t) = _r.split_at_mut(_j + 1);
            let _rj = &_h[_j];
            for (_ri, _l) in _t.iter_mut().zip(&_u[_j][_j + 1..]) {
                for (_x, _y) in _ri.iter_mut().zip(_rj) {
                    *_x = *_x - *_l * *_y;
                }
            }
        }
        for (_ri, _s) in _r.iter_mut().zip(&_inv_d) {
            for _x in _ri.iter_mut() {
                *_x = *_x * *_s;
            }
        }
        for _i in (0..#n).rev() {
            let (_h, _t) = _r.split_at_mut(_i + 1);
            let _ri = &mut _h[_i];
            for (_rk, _l) in _t.iter().zip(&_u[_i][_i + 1..]) {
                for (_x, _y) in _ri.iter_mut().zip(_rk) {
                    *_x = *_x - *_l * *_y;
                }
            }
        }
    }
}

/// The looped solve of a reduced system: the statements, the roots of the extra polynomials,
/// each link's `|q̇_i|²`, `w` as the entries `_w[i]`, and the operations of the loops.
struct Solved {
    code: TokenStream,
    roots: Vec<crate::symbolic::graph::Id>,
    speeds: Vec<proc_macro2::Ident>,
    w: Vec<Option<TokenStream>>,
    ops: OpCount,
}

/// Binds the reduced system in `b` (with the `extra` polynomials in its graph), and emits the
/// statements that store it, factorise `A` and solve for `w` into the array `_w`.
fn solve_system(b: &mut Body, mech: &Mechanics, extra: &[&Poly]) -> Solved {
    let n = mech.reduced.a.rows;
    let (sys, roots) = bind_system(b, mech, &Plan::full(&mech.reduced), extra);
    let zero = b.konst(&Coeff::from_integer(0.into()));
    let one = b.konst(&Coeff::one());
    let mut stores = Vec::new();
    for (i, row) in sys.a.iter().enumerate() {
        for (j, a) in row.iter().enumerate().take(i + 1) {
            if let Some(a) = a {
                stores.push(quote!(_u[#j][#i] = #a;));
            }
        }
    }
    let c: Vec<TokenStream> = sys
        .c
        .iter()
        .map(|c| c.clone().unwrap_or_else(|| zero.clone()))
        .collect();
    let factor = factorise(n, &one);
    let solve = substitute(n, &quote!(_w));
    let code = quote! {
        let mut _u = [[#zero; #n]; #n];
        #(#stores)*
        let mut _inv_d = [#zero; #n];
        #factor
        let mut _w = [#(#c),*];
        #solve
    };
    Solved {
        code,
        roots,
        speeds: sys.speeds,
        w: (0..n).map(|i| Some(quote!(_w[#i]))).collect(),
        ops: factor_ops(n) + solve_ops(n),
    }
}

/// `forward_dynamics` with the looped solve, emitted into a given (plain or prepared) body.
pub(super) fn forward_in(ctx: &EmitCtx, mut b: Body, names: &Names, mech: &Mechanics) -> Method {
    let vq = vec_ty(ctx, ctx.nq);
    let vu = vec_ty(ctx, names.inputs.len());
    let s = solve_system(&mut b, mech, &[]);
    let ids = link_idents(&mut b, names, mech);
    let outs = accelerations(&mut b, mech, &ids, &s.speeds, &s.w);
    let (body, ops) = b.finish(ctx);
    let ret = from_entries(ctx, ctx.nq, 1, outs);
    let solve = s.code;
    Method {
        name: "forward_dynamics".into(),
        tokens: quote! {
            /// Forward dynamics `q̈ = f(q, q̇, u)`, valid at every point of the manifold.
            ///
            /// Each link's acceleration is `q̈_i = B_i w_i − |q̇_i|² q_i` (`B_i w = w S q_i` on S¹,
            /// `w × q_i` on S²); the tangential unknowns `w` solve the symmetric positive
            /// definite system `A(q) w = c(q, q̇, u)`, whose entries are straight-line
            /// polynomials, by a dense LDLᵀ factorisation in loops over stack arrays (the
            /// system is large).
            #[inline]
            #[must_use]
            pub fn forward_dynamics(&self, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                #body
                #solve
                #ret
            }
        },
        ops: ops + s.ops,
    }
}

/// One link as the Jacobian's direct terms see it: its manifold, the offset of its block of
/// `w`, its components' and velocities' locals, and its `|q̇_i|²`.
struct LinkView<'a> {
    manifold: Manifold,
    w0: usize,
    q: &'a [proc_macro2::Ident],
    qd: &'a [proc_macro2::Ident],
    speed: &'a proc_macro2::Ident,
}

/// The terms `(subtracted, term)` that the column of `sym` adds to row `k` of link `li`
/// beside `B_i ∂w_i/∂x`: `∂(B_i w_i)/∂q_im` and `−∂(|q̇_i|² q_i)/∂x`.
fn direct_terms(
    b: &mut Body,
    sym: Sym,
    li: usize,
    k: usize,
    link: &LinkView,
    two: &TokenStream,
) -> Vec<(bool, TokenStream)> {
    let mut terms = Vec::new();
    let w0 = link.w0;
    match sym {
        Sym::Q(l, m) if l as usize == li => {
            let m = m as usize;
            match link.manifold {
                Manifold::S1 => match (m, k) {
                    (0, 1) => terms.push((false, quote!(_w[#w0]))),
                    (1, 0) => terms.push((true, quote!(_w[#w0]))),
                    _ => {}
                },
                Manifold::S2 => {
                    // (w × e_m)_k = ε_{k a m} w_a, a the third index.
                    if k != m {
                        let a = 3 - k - m;
                        let positive = (k + 1) % 3 == a;
                        let wa = w0 + a;
                        terms.push((!positive, quote!(_w[#wa])));
                    }
                }
            }
            if k == m {
                let v2 = link.speed;
                terms.push((true, quote!(#v2)));
            }
        }
        Sym::Qd(l, m) if l as usize == li => {
            // ∂(|q̇_i|² q_i)/∂q̇_im = 2 q̇_im q_i.
            let (dm, qk) = (&link.qd[m as usize], &link.q[k]);
            let t = b.mul(two, &quote!(#dm));
            terms.push((true, b.mul(&t, &quote!(#qk))));
        }
        _ => {}
    }
    terms
}

/// The right-hand sides `∂c/∂x − (∂A/∂x) w`, one column of `_r` per variable, as stores.
fn rhs_stores(b: &mut Body, d: &Derivatives, s: &Solved, n: usize) -> Vec<TokenStream> {
    let mut stores = Vec::new();
    for vi in 0..d.dc.len() {
        let mut terms: Vec<Vec<(bool, TokenStream)>> = vec![Vec::new(); n];
        for (i, slot) in d.dc[vi].iter().enumerate() {
            if let Some(k) = slot {
                let e = b.expr(s.roots[*k]);
                terms[i].push((false, quote!((#e))));
            }
        }
        for &(i, j, k) in &d.da[vi] {
            let e = b.expr(s.roots[k]);
            let e = quote!((#e));
            let t = b.mul(&e, &quote!(_w[#j]));
            terms[i].push((true, t));
            if i != j {
                let t = b.mul(&e, &quote!(_w[#i]));
                terms[j].push((true, t));
            }
        }
        for (i, t) in terms.into_iter().enumerate() {
            if let Some(e) = super::solve::signed_sum(b, t) {
                stores.push(quote!(_r[#i][#vi] = #e;));
            }
        }
    }
    stores
}

/// `B ∂w/∂x` for the variable `_v`, in ambient rows, from column `_v` of `_r` (the body of the
/// loop over the variables), and the operations of one pass.
fn tangent_column(
    ctx: &EmitCtx,
    names: &Names,
    mech: &Mechanics,
    ids: &[(Vec<proc_macro2::Ident>, Vec<proc_macro2::Ident>)],
    woff: &[usize],
) -> (Vec<TokenStream>, OpCount) {
    let mut tangent_ops = Body::new(names);
    let mut column = Vec::new();
    for (li, (q, _)) in ids.iter().enumerate() {
        let size = mech.reduced.sizes[li];
        let dw: Vec<Option<TokenStream>> = (woff[li]..woff[li] + size)
            .map(|i| Some(quote!(_r[#i][_v])))
            .collect();
        for (k, t) in tangent_map(&mut tangent_ops, mech.manifolds[li], q, &dw)
            .into_iter()
            .enumerate()
        {
            let row = ctx.offsets[li] + k;
            if let Some(t) = t {
                column.push(quote!(_col[#row] = #t;));
            }
        }
    }
    let (_, ops) = tangent_ops.finish(ctx);
    (column, ops)
}

/// The terms of `∂q̈/∂x` beside `B ∂w/∂x`, variable by variable, as updates of `_jac`.
#[allow(clippy::too_many_arguments)]
fn direct_stores(
    b: &mut Body,
    ctx: &EmitCtx,
    mech: &Mechanics,
    vars: &[Var],
    ids: &[(Vec<proc_macro2::Ident>, Vec<proc_macro2::Ident>)],
    s: &Solved,
    woff: &[usize],
    two: &TokenStream,
) -> Vec<TokenStream> {
    let mut direct = Vec::new();
    for (vi, v) in vars.iter().enumerate() {
        for (li, (q, qdn)) in ids.iter().enumerate() {
            for k in 0..q.len() {
                let row = ctx.offsets[li] + k;
                let link = LinkView {
                    manifold: mech.manifolds[li],
                    w0: woff[li],
                    q,
                    qd: qdn,
                    speed: &s.speeds[li],
                };
                let terms = direct_terms(b, v.sym, li, k, &link, two);
                for (neg, t) in terms {
                    let e = if neg {
                        b.sub(&quote!(_jac[#vi][#row]), &t)
                    } else {
                        b.add(&quote!(_jac[#vi][#row]), &t)
                    };
                    direct.push(quote!(_jac[#vi][#row] = #e;));
                }
            }
        }
    }
    direct
}

/// `forward_dynamics_jacobians` with looped solves: `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` for every
/// variable at once (the right-hand sides straight-line, then the substitutions of the one
/// factorisation in loops over all of them together), and the tangent maps `B ∂w/∂x` in a
/// loop over the variables.
pub(super) fn jacobians(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    let nq = ctx.nq;
    let nu = names.inputs.len();
    let vars = variables(ctx, mech, nu);
    let nv = vars.len();
    let d = Derivatives::new(&Plan::full(&mech.reduced).system(&mech.reduced), &vars);
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = d.polys.iter().collect();
    let s = solve_system(&mut b, mech, &refs);
    let n = s.w.len();
    let ids = link_idents(&mut b, names, mech);
    let qdd = accelerations(&mut b, mech, &ids, &s.speeds, &s.w);
    let zero = b.konst(&Coeff::from_integer(0.into()));
    let two = b.konst(&Coeff::from_integer(2.into()));
    let rhs_stores = rhs_stores(&mut b, &d, &s, n);
    let woff = reduced_offsets(mech);
    let (column, tangent_ops) = tangent_column(ctx, names, mech, &ids, &woff);
    let direct = direct_stores(&mut b, ctx, mech, &vars, &ids, &s, &woff, &two);
    let ret_qdd = from_entries(ctx, nq, 1, qdd);
    let (body, ops) = b.finish(ctx);
    let solve_all = substitute_many(n);
    let (mq, mu) = (mat_ty(ctx, nq, nq), mat_ty(ctx, nq, nu));
    let (vq, vu, krate) = (vec_ty(ctx, nq), vec_ty(ctx, nu), &ctx.krate);
    let solve = s.code;
    let ops = ops + s.ops + times(solve_ops(n) + tangent_ops, nv);
    Method {
        name: "forward_dynamics_jacobians".into(),
        tokens: quote! {
            /// Exact Jacobians of [`forward_dynamics`](Self::forward_dynamics) at `(q, q̇, u)`,
            /// with `q̈` itself: `∂q̈/∂q`, `∂q̈/∂q̇` (NQ × NQ) and `∂q̈/∂u` (NQ × NU), ambient,
            /// row `i` is component `i` of `q̈`.
            ///
            /// Derived from the same reduced system: `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` reuses the
            /// factorisation of `A` (the system is large: its LDLᵀ factorisation and the
            /// substitutions for all variables run in loops over stack arrays), and
            /// `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x − ∂(|q̇_i|² q_i)/∂x`. They differentiate
            /// the emitted function, an extension of the dynamics off the manifold; only their
            /// action on directions tangent to `TQ` is intrinsic (see `Jacobians`).
            #[inline]
            #[must_use]
            pub fn forward_dynamics_jacobians(&self, q: &#vq, qd: &#vq, input: &#vu) -> #krate::Jacobians<Scalar, #nq, #nu> {
                #body
                #solve
                let mut _r = [[#zero; #nv]; #n];
                #(#rhs_stores)*
                #solve_all
                let mut _jac = [[#zero; #nq]; #nv];
                for (_v, _col) in _jac.iter_mut().enumerate() {
                    #(#column)*
                }
                #(#direct)*
                #krate::Jacobians {
                    qdd: #ret_qdd,
                    q: <#mq>::from_fn(|_i, _j| _jac[_j][_i]),
                    qd: <#mq>::from_fn(|_i, _j| _jac[#nq + _j][_i]),
                    u: <#mu>::from_fn(|_i, _j| _jac[2 * #nq + _j][_i]),
                }
            }
        },
        ops,
    }
}
