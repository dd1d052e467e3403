//! The forward dynamics `q̈ = f(q, q̇, u)`.

use super::body::Body;
use super::reduced::{accelerations, bind_system, link_idents};
use super::solve::Plan;
use super::{from_entries, vec_ty, EmitCtx, Method};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use quote::quote;

/// `forward_dynamics`: the reduced system (its `μ I` blocks eliminated where that is shorter),
/// its solve, and the accelerations.
pub(super) fn forward(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> Method {
    forward_in(ctx, Body::new(names), names, mech)
}

/// `forward_dynamics` emitted into a given (plain or prepared) body, in the model's plan.
pub(super) fn forward_in(ctx: &EmitCtx, b: Body, names: &Names, mech: &Mechanics) -> Method {
    if super::looped::looped(mech) {
        return super::looped::forward_in(ctx, b, names, mech);
    }
    forward_with(ctx, b, names, mech, &ctx.plan)
}

/// `forward_dynamics` emitted into a given body with a given plan: the solved system, its
/// factorisation and solve, the back substitution of the eliminated blocks, the accelerations.
pub(super) fn forward_with(
    ctx: &EmitCtx,
    mut b: Body,
    names: &Names,
    mech: &Mechanics,
    plan: &Plan,
) -> Method {
    let vq = vec_ty(ctx, ctx.nq);
    let vu = vec_ty(ctx, names.inputs.len());
    let (sys, _) = bind_system(&mut b, mech, plan, &[]);
    let x = plan.solve_first(&mut b, &sys.a, None, &sys.c, ("y", "w"));
    let w = plan.back_substitute(&mut b, &sys.back_c, &sys.back_a, &sys.inv_mu, &x, "w");
    let ids = link_idents(&mut b, names, mech);
    let outs = accelerations(&mut b, mech, &ids, &sys.speeds, &w);
    let (body, ops) = b.finish(ctx);
    let ret = from_entries(ctx, ctx.nq, 1, outs);
    let inline = super::inline::inline_attr("forward_dynamics", &ops);
    Method {
        name: "forward_dynamics".into(),
        tokens: quote! {
            /// Forward dynamics `q̈ = f(q, q̇, u)`, valid at every point of the manifold.
            ///
            /// Each link's acceleration is `q̈_i = B_i w_i − |q̇_i|² q_i` (`B_i w = w S q_i` on S¹,
            /// `w × q_i` on S²); the tangential unknowns `w` solve the symmetric positive
            /// definite system `A(q) w = c(q, q̇, u)`: a 2 × 2 system by Cramer's rule (one
            /// division), a larger one by an unrolled LDLᵀ factorisation.
            #inline
            #[must_use]
            pub fn forward_dynamics(&self, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                #body
                #ret
            }
        },
        ops,
    }
}

/// The solve plan of a model: its `μ I` blocks are eliminated when the model has a candidate
/// elimination that leaves one unknown to solve for and it makes the forward dynamics
/// shorter (fewer counted operations than the plain solve). The one place where this is
/// decided.
pub(crate) fn choose_plan(names: &Names, mech: &Mechanics) -> Plan {
    let full = Plan::full(&mech.reduced);
    // A kept system of more than one unknown is not tried: its entries' products expand
    // into polynomials that the Jacobians' graph shares differently from the forward
    // dynamics' (an inlined square `a * b * b` against a shared `a * _t`), so the two
    // methods' `q̈` would differ in the last bit.
    let Some(elim) = Plan::eliminated(&mech.reduced).filter(|p| p.kept.len() <= 1) else {
        return full;
    };
    let ctx = EmitCtx::of(quote!(::furuta_core), mech);
    let ops = |plan: &Plan| {
        forward_with(&ctx, Body::new(names), names, mech, plan)
            .ops
            .total()
    };
    if ops(&elim) < ops(&full) {
        elim
    } else {
        full
    }
}
