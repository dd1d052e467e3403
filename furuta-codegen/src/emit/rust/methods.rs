//! Assembly of the generated `impl`'s methods: one body per method, built from the derived
//! polynomials.

use super::body::{Body, OpCount};
use super::inline::inline_attr;
use super::{from_entries, mat_ty, na, vec_ty, EmitCtx, Method};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::poly::{PMat, Poly, Sym};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

/// All methods of the generated `impl`.
pub fn methods(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let mut out = vec![positions(ctx, names, mech)];
    out.extend(energies(ctx, names, mech));
    out.extend(mass_methods(ctx, names, mech));
    out.extend(gradients(ctx, names, mech));
    out.extend(implicit_jacobians(ctx, names, mech));
    out.extend(forces(ctx, names, mech));
    out.push(input_matrix(ctx, names, mech));
    out.push(residual(ctx, names, mech));
    out.push(super::forward::forward(ctx, names, mech));
    out.push(super::jacobians::jacobians(ctx, names, mech));
    out.extend(super::regressor::methods(ctx, names, mech));
    out
}

/// The argument list `q` (and `qd`, `input` as asked).
fn args(ctx: &EmitCtx, names: &Names, qd: bool, input: bool) -> TokenStream {
    let vq = vec_ty(ctx, ctx.nq);
    let vu = vec_ty(ctx, names.inputs.len());
    match (qd, input) {
        (false, _) => quote!(q: &#vq),
        (true, false) => quote!(q: &#vq, qd: &#vq),
        (true, true) => quote!(q: &#vq, qd: &#vq, input: &#vu),
    }
}

/// A documented `#[inline] #[must_use] pub fn name(&self, args) -> ty { body ret }` (the
/// attribute as [`inline_attr`] chooses).
fn method(
    name: &str,
    doc: &str,
    args: TokenStream,
    ty: TokenStream,
    code: (TokenStream, TokenStream),
    ops: OpCount,
) -> Method {
    let doc = format!(" {doc}");
    let ident = format_ident!("{}", name);
    let (body, ret) = code;
    let inline = inline_attr(name, &ops);
    Method {
        name: name.to_string(),
        tokens: quote! {
            #[doc = #doc]
            #inline
            #[must_use]
            pub fn #ident(&self, #args) -> #ty {
                #body
                #ret
            }
        },
        ops,
    }
}

/// Emits a function returning a matrix of polynomials.
fn matrix_fn(
    ctx: &EmitCtx,
    names: &Names,
    (name, doc): (&str, &str),
    args: TokenStream,
    m: &PMat,
) -> Method {
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = m.data.iter().collect();
    let roots = b.roots(&refs);
    let entries: Vec<TokenStream> = roots.into_iter().map(|r| b.expr(r)).collect();
    let ret = from_entries(ctx, m.rows, m.cols, entries);
    let (body, ops) = b.finish(ctx);
    let ty = mat_ty(ctx, m.rows, m.cols);
    method(name, doc, args, ty, (body, ret), ops)
}

/// Emits a function returning a tuple of matrices of polynomials, built in one graph so that
/// they share subexpressions.
fn matrices_fn(
    ctx: &EmitCtx,
    names: &Names,
    (name, doc): (&str, &str),
    args: TokenStream,
    ms: &[&PMat],
) -> Method {
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = ms.iter().flat_map(|m| m.data.iter()).collect();
    let roots = b.roots(&refs);
    let mut rets = Vec::new();
    let mut tys = Vec::new();
    let mut next = 0;
    for m in ms {
        let n = m.data.len();
        let entries: Vec<TokenStream> = roots[next..next + n].iter().map(|&r| b.expr(r)).collect();
        next += n;
        rets.push(from_entries(ctx, m.rows, m.cols, entries));
        tys.push(mat_ty(ctx, m.rows, m.cols));
    }
    let (body, ops) = b.finish(ctx);
    let code = (body, quote!((#(#rets),*)));
    method(name, doc, args, quote!((#(#tys),*)), code, ops)
}

/// Emits a function returning one polynomial.
fn scalar_fn(
    ctx: &EmitCtx,
    names: &Names,
    (name, doc): (&str, &str),
    args: TokenStream,
    p: &Poly,
) -> Method {
    let mut b = Body::new(names);
    let roots = b.roots(&[p]);
    let e = b.expr(roots[0]);
    let (body, ops) = b.finish(ctx);
    method(name, doc, args, quote!(Scalar), (body, e), ops)
}

/// `∂m/∂s` for every symbol of `syms`, as the columns of a matrix (`m` a column).
fn jacobian_of(m: &PMat, syms: &[Sym]) -> PMat {
    let mut out = PMat::zeros(m.rows, syms.len());
    for r in 0..m.rows {
        for (c, &s) in syms.iter().enumerate() {
            *out.at_mut(r, c) = m.at(r, 0).diff(s);
        }
    }
    out
}

/// The link-by-link matrices stacked into one column.
fn stack(ms: &[PMat]) -> PMat {
    PMat::column(ms.iter().flat_map(|m| m.data.iter().cloned()).collect())
}

/// The ambient mass matrix, assembled from the blocks `m_ij`.
fn full_mass(ctx: &EmitCtx, mech: &Mechanics) -> PMat {
    let nl = mech.links.len();
    let mut full = PMat::zeros(ctx.nq, ctx.nq);
    for i in 0..nl {
        for j in 0..nl {
            let blk = &mech.mass_blocks[i][j];
            for r in 0..blk.rows {
                for c in 0..blk.cols {
                    *full.at_mut(ctx.offsets[i] + r, ctx.offsets[j] + c) = blk.at(r, c).clone();
                }
            }
        }
    }
    full
}

/// Every link's position symbols, then (second) every link's velocity symbols, ambient order.
fn coordinate_syms(mech: &Mechanics) -> (Vec<Sym>, Vec<Sym>) {
    let qs = mech.links.iter().flat_map(|l| l.q.iter().copied());
    let qds = mech.links.iter().flat_map(|l| l.qd.iter().copied());
    (qs.collect(), qds.collect())
}

/// `positions`: the point masses' positions as `Vector3`s.
fn positions(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = mech.positions.iter().flat_map(|x| x.data.iter()).collect();
    let roots = b.roots(&refs);
    let na = na(ctx);
    let mut vecs = Vec::new();
    for chunk in roots.chunks(3) {
        let es: Vec<TokenStream> = chunk.iter().map(|&r| b.expr(r)).collect();
        vecs.push(quote!(#na::Vector3::new(#(#es),*)));
    }
    let (body, ops) = b.finish(ctx);
    let n = mech.positions.len();
    let vq = vec_ty(ctx, ctx.nq);
    Method {
        name: "positions".into(),
        tokens: quote! {
            /// Positions `x_a(q)` of the point masses in the inertial frame, in declaration order.
            #[inline]
            #[must_use]
            pub fn positions(&self, q: &#vq) -> [#na::Vector3<Scalar>; #n] {
                #body
                [#(#vecs),*]
            }
        },
        ops,
    }
}

/// `kinetic_energy` and `potential_energy`.
fn energies(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    vec![
        scalar_fn(
            ctx,
            names,
            (
                "kinetic_energy",
                "Kinetic energy `T(q, q̇) = ½ Σ_a m_a |ẋ_a|²`.",
            ),
            args(ctx, names, true, false),
            &mech.kinetic,
        ),
        scalar_fn(
            ctx,
            names,
            (
                "potential_energy",
                "Potential energy `U(q) = Σ_a m_a g e3ᵀ x_a`.",
            ),
            args(ctx, names, false, false),
            &mech.potential,
        ),
    ]
}

/// The mass blocks `mass_block_i_j` (`i ≤ j`) and the ambient `mass_matrix`.
fn mass_methods(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let nl = mech.links.len();
    let mut out = Vec::new();
    for i in 0..nl {
        for j in i..nl {
            let doc = format!(
                "Mass block `m_{}{}(q)`: `T = ½ Σ_i q̇_iᵀ m_ii q̇_i + Σ_{{i<j}} q̇_iᵀ m_ij q̇_j`.",
                i + 1,
                j + 1
            );
            let name = format!("mass_block_{}_{}", i + 1, j + 1);
            let a = args(ctx, names, false, false);
            out.push(matrix_fn(
                ctx,
                names,
                (&name, &doc),
                a,
                &mech.mass_blocks[i][j],
            ));
        }
    }
    out.push(matrix_fn(
        ctx,
        names,
        ("mass_matrix", "The ambient mass matrix, assembled from the blocks `m_ij` (symmetric): `T = ½ q̇ᵀ M(q) q̇`."),
        args(ctx, names, false, false),
        &full_mass(ctx, mech),
    ));
    out
}

/// `f_term_i`, `potential_gradient` and `kinetic_gradient`.
fn gradients(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let mut out = Vec::new();
    for i in 0..mech.links.len() {
        let doc = format!(
            "`F_{0}(q, q̇) = Σ_j ṁ_{0}j q̇_j − ∂T/∂q_{0}`, quadratic in the velocities.",
            i + 1
        );
        let name = format!("f_term_{}", i + 1);
        let a = args(ctx, names, true, false);
        out.push(matrix_fn(ctx, names, (&name, &doc), a, &mech.f_terms[i]));
    }
    out.push(matrix_fn(
        ctx,
        names,
        (
            "potential_gradient",
            "Gradient `∂U/∂q` of the potential, link by link.",
        ),
        args(ctx, names, false, false),
        &stack(&mech.grad_u),
    ));
    out.push(matrix_fn(
        ctx,
        names,
        ("kinetic_gradient", "Gradient `∂T/∂q` of the kinetic energy `T = ½ Σ_ij q̇_iᵀ m_ij(q) q̇_j` at fixed `q̇`, link by link."),
        args(ctx, names, true, false),
        &stack(&mech.grad_t),
    ));
    out
}

/// Derivatives of the emitted `mass_matrix` and `kinetic_gradient` (exact derivatives of the
/// polynomials those methods evaluate), for implicit integrators.
fn implicit_jacobians(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let (qs, qds) = coordinate_syms(mech);
    let momentum =
        full_mass(ctx, mech).mul(&PMat::column(qds.iter().map(|&s| Poly::sym(s)).collect()));
    let k = stack(&mech.grad_t);
    vec![
        matrix_fn(
            ctx,
            names,
            ("momentum_jacobian", "`∂(M(q) q̇)/∂q` at fixed `q̇`: the derivative of the momentum of `mass_matrix` (row i is component i of `M q̇`)."),
            args(ctx, names, true, false),
            &jacobian_of(&momentum, &qs),
        ),
        matrices_fn(
            ctx,
            names,
            ("kinetic_gradient_jacobians", "`(∂K/∂q, ∂K/∂q̇)` of `K(q, q̇) = kinetic_gradient(q, q̇)` (row i is component i of `K`)."),
            args(ctx, names, true, false),
            &[&jacobian_of(&k, &qs), &jacobian_of(&k, &qds)],
        ),
    ]
}

/// `generalized_force` and its velocity derivative (friction and back-EMF), for the implicit
/// integrators whose forcing is evaluated at a velocity that depends on the step.
fn forces(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let (_, qds) = coordinate_syms(mech);
    vec![
        matrix_fn(
            ctx,
            names,
            ("generalized_force_velocity_jacobian", "`∂τ/∂q̇` of `τ(q, q̇, u) = generalized_force(q, q̇, u)` (row i is component i of `τ`): the velocity feedback of joint friction and of the motors' back-EMF (zero without them)."),
            args(ctx, names, true, true),
            &jacobian_of(&stack(&mech.tau), &qds),
        ),
        matrix_fn(
            ctx,
            names,
            ("generalized_force", "Non-conservative generalized force `τ(q, q̇, u)`: torques (`u S q_i`), motors (`kt (V − km ω_i) / Rm · S q_i`) and joint friction (`−b ω_i S q_i` on S¹, `−b q̇_i` on S²), `ω_i = (S q_i)ᵀ q̇_i`."),
            args(ctx, names, true, true),
            &stack(&mech.tau),
        ),
    ]
}

/// `input_matrix`: `G(q) = ∂τ/∂u`, the input matrix of `τ(q, q̇, u) = τ₀(q, q̇) + G(q) u` (the
/// generalized force is affine in the inputs, so `G` depends on `q` and the parameters only).
fn input_matrix(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    let inputs: Vec<Sym> = (0..names.inputs.len())
        .map(|k| Sym::Input(k as u16))
        .collect();
    matrix_fn(
        ctx,
        names,
        ("input_matrix", "Input matrix `G(q) = ∂τ/∂u` of `τ(q, q̇, u) = generalized_force(q, q̇, u) = τ₀(q, q̇) + G(q) u` (column j is the generalized force of a unit of input j: `S q_i` for a torque, `kt / Rm · S q_i` for a motor voltage)."),
        args(ctx, names, false, false),
        &jacobian_of(&stack(&mech.tau), &inputs),
    )
}

/// `Σ_k x_k y_k`, counted.
fn dot<X: quote::ToTokens, Y: quote::ToTokens>(b: &mut Body, x: &[X], y: &[Y]) -> TokenStream {
    let terms: Vec<TokenStream> = x
        .iter()
        .zip(y)
        .map(|(x, y)| b.mul(&quote!(#x), &quote!(#y)))
        .collect();
    b.sum_of(terms).unwrap_or_default()
}

/// `residual`: the equations of motion's residual, link by link.
fn residual(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    let vq = vec_ty(ctx, ctx.nq);
    let vu = vec_ty(ctx, names.inputs.len());
    let mut b = Body::new(names);
    let all = stack(&mech.equations);
    let refs: Vec<&Poly> = all.data.iter().collect();
    let roots = b.roots(&refs);
    let mut ei = Vec::new();
    for (k, r) in roots.into_iter().enumerate() {
        let e = b.expr(r);
        let n = format_ident!("_r{}", k);
        b.bind_named(&n, e);
        ei.push(n);
    }
    let mut outs = Vec::new();
    for (l, link) in mech.links.iter().enumerate() {
        let off = ctx.offsets[l];
        let q: Vec<Ident> = link.q.iter().map(|&s| names.rust(s)).collect();
        for &s in link.q.iter().chain(&link.qd) {
            b.use_sym(s);
        }
        for k in 0..link.q.len() {
            b.use_sym(Sym::Qdd(l as u16, k as u8));
        }
        let qd: Vec<Ident> = link.qd.iter().map(|&s| names.rust(s)).collect();
        let qdd: Vec<Ident> = (0..link.q.len())
            .map(|k| names.rust(Sym::Qdd(l as u16, k as u8)))
            .collect();
        let e: Vec<&Ident> = (0..link.q.len()).map(|k| &ei[off + k]).collect();
        let dn = format_ident!("_n{}", l);
        let cn = format_ident!("_s{}", l);
        let normal = dot(&mut b, &q, &e);
        b.bind_named(&dn, normal);
        let (accel, speed) = (dot(&mut b, &q, &qdd), dot(&mut b, &qd, &qd));
        let constraint = b.add(&accel, &speed);
        b.bind_named(&cn, constraint);
        let (dn, cn) = (quote!(#dn), quote!(#cn));
        for k in 0..link.q.len() {
            let (qk, ek) = (&q[k], e[k]);
            let (qk, ek) = (quote!(#qk), quote!(#ek));
            let (qn, qc) = (b.mul(&qk, &dn), b.mul(&qk, &cn));
            let tangential = b.sub(&ek, &qn);
            outs.push(b.add(&tangential, &qc));
        }
    }
    let (body, ops) = b.finish(ctx);
    let ret = from_entries(ctx, ctx.nq, 1, outs);
    Method {
        name: "residual".into(),
        tokens: quote! {
            /// Residual of the equations of motion at `(q, q̇, q̈, u)`, link by link:
            /// `(I − q_i q_iᵀ) E_i + q_i (q_iᵀ q̈_i + |q̇_i|²)` with
            /// `E_i = Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i`. The two parts are orthogonal, so it
            /// vanishes exactly when both the projected Euler–Lagrange equation and the
            /// second-order constraint hold.
            #[inline]
            #[must_use]
            pub fn residual(&self, q: &#vq, qd: &#vq, qdd: &#vq, input: &#vu) -> #vq {
                #body
                #ret
            }
        },
        ops,
    }
}
