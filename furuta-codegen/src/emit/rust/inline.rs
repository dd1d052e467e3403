//! The inlining attribute of a generated method: shared by every file that assembles one.

use proc_macro2::TokenStream;
use quote::quote;

use super::body::OpCount;

/// The methods the batch functions of `furuta_core::batch` run on lanes.
const BATCH_METHODS: [&str; 4] = [
    "kinetic_energy",
    "potential_energy",
    "forward_dynamics",
    "forward_dynamics_jacobians",
];

/// Above this many operations a batch method keeps a plain `#[inline]`: forcing such a body
/// into every call site costs more build time than the batch path gains.
const FORCE_INLINE_OPS: u32 = 2000;

/// The inlining attribute of the generated method `name`: `#[inline(always)]` for the methods
/// of [`BATCH_METHODS`] up to [`FORCE_INLINE_OPS`] operations, `#[inline]` otherwise.
///
/// The batch functions run those methods inside functions compiled for AVX2 or AVX-512
/// (`#[target_feature]`); a method's code only gets those instructions when it is inlined
/// there, which LLVM's cost model does not promise for a body of hundreds of lane operations.
pub(super) fn inline_attr(name: &str, ops: &OpCount) -> TokenStream {
    let total = ops.add + ops.mul + ops.div + ops.sqrt;
    if BATCH_METHODS.contains(&name) && total <= FORCE_INLINE_OPS {
        quote!(#[inline(always)])
    } else {
        quote!(#[inline])
    }
}
