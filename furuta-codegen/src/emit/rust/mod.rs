//! Straight-line Rust from the shared expression graph.
//!
//! Every output polynomial is built, factored, into one graph per function ([`body`]); a node
//! used more than once becomes a `let`, everything else is inlined. The forward dynamics
//! (`forward.rs`) and its Jacobians (`jacobians.rs`) end with an unrolled LDLᵀ solve (`solve.rs`)
//! of the reduced system (`reduced.rs`), in a fill-reducing order, whose structural zeros are
//! skipped; above [`LOOP_THRESHOLD`] unknowns that solve runs in loops over stack arrays
//! instead (`looped.rs`); [`methods()`] assembles every method of the generated `impl`.

pub mod body;
mod derivatives;
mod forward;
mod inline;
mod jacobians;
mod looped;
pub mod methods;
pub mod prepared;
mod reduced;
pub mod regressor;
pub(crate) mod solve;

pub use body::{Body, OpCount};
pub(crate) use forward::choose_plan;
pub use looped::LOOP_THRESHOLD;
pub use methods::methods;
pub use reduced::system_ops;

use proc_macro2::TokenStream;
use quote::quote;

/// What every emitted function needs to know about the model.
pub struct EmitCtx {
    /// Path of the runtime crate.
    pub krate: TokenStream,
    /// Offset of each link in the ambient vector.
    pub offsets: Vec<usize>,
    /// Ambient dimension.
    pub nq: usize,
    /// How the reduced system is solved: chosen once per expansion ([`EmitCtx::choosing_plan`],
    /// by `choose_plan`) and read by `forward_dynamics`, its prepared form and its Jacobians.
    pub(crate) plan: solve::Plan,
}

impl EmitCtx {
    /// The context of a model's links, with the runtime path `krate` and the plain solve of
    /// the whole reduced system.
    pub fn of(krate: TokenStream, mech: &crate::mechanics::Mechanics) -> EmitCtx {
        let mut offsets = Vec::with_capacity(mech.links.len());
        let mut nq = 0;
        for l in &mech.links {
            offsets.push(nq);
            nq += l.q.len();
        }
        let plan = solve::Plan::full(&mech.reduced);
        EmitCtx {
            krate,
            offsets,
            nq,
            plan,
        }
    }

    /// With the model's solve plan chosen (`choose_plan`: it emits the forward dynamics in
    /// each candidate plan to compare them, so it is done once, here).
    #[must_use]
    pub fn choosing_plan(
        mut self,
        names: &crate::emit::names::Names,
        mech: &crate::mechanics::Mechanics,
    ) -> EmitCtx {
        self.plan = choose_plan(names, mech);
        self
    }
}

/// An emitted method with its operation count.
pub struct Method {
    /// The method's name.
    pub name: String,
    /// Its tokens.
    pub tokens: TokenStream,
    /// Its operation count.
    pub ops: OpCount,
}

/// The path of the runtime's re-exported nalgebra.
fn na(ctx: &EmitCtx) -> TokenStream {
    let k = &ctx.krate;
    quote!(#k::__private::nalgebra)
}

/// `SVector<Scalar, n>`.
fn vec_ty(ctx: &EmitCtx, n: usize) -> TokenStream {
    let na = na(ctx);
    quote!(#na::SVector<Scalar, #n>)
}

/// `SMatrix<Scalar, r, c>`.
fn mat_ty(ctx: &EmitCtx, r: usize, c: usize) -> TokenStream {
    let na = na(ctx);
    quote!(#na::SMatrix<Scalar, #r, #c>)
}

/// An `r × c` matrix from its entries in row order.
fn from_entries(ctx: &EmitCtx, r: usize, c: usize, entries: Vec<TokenStream>) -> TokenStream {
    let ty = mat_ty(ctx, r, c);
    quote!(<#ty>::from_row_slice(&[#(#entries),*]))
}
