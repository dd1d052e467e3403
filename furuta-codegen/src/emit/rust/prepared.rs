//! The prepared form of a model: `model.prepare()` returns a `<Name>Prepared` that stores the
//! parameter-only subexpressions of the forward dynamics (`L1²`, `m2 L1 L2`, `1/Rm`, …),
//! computed once, and implements `Model` (the other methods are the model's own).
//!
//! The parameters are public fields, so a silent cache inside the model could go stale; the
//! prepared form is a separate value, rebuilt by `set_parameter`.

use super::body::{const_lets, const_name, lifted_name, Body, Lifted};
use super::forward::forward_in;
use super::{vec_ty, EmitCtx, Method};
use crate::emit::names::Names;
use crate::mechanics::Mechanics;
use crate::symbolic::poly::Sym;
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::cell::RefCell;

/// The model type and its visibility.
pub struct Target<'a> {
    /// The model's type name.
    pub name: &'a Ident,
    /// Its visibility.
    pub vis: &'a syn::Visibility,
    /// Its number of inputs.
    pub nu: usize,
}

/// The prepared forward dynamics and the slots it reads.
fn prepared_forward(ctx: &EmitCtx, names: &Names, mech: &Mechanics) -> (Method, Lifted) {
    let lifted = RefCell::new(Lifted::default());
    let method = forward_in(ctx, Body::prepared(names, &lifted), names, mech);
    (method, lifted.into_inner())
}

/// The body of `prepare()`: the slots' values from the model's parameters.
fn prepare_body(ctx: &EmitCtx, names: &Names, lifted: &Lifted) -> (TokenStream, Vec<TokenStream>) {
    let consts: Vec<(&crate::symbolic::poly::Coeff, Ident)> =
        lifted.consts.iter().map(|c| (c, const_name(c))).collect();
    let consts = const_lets(&ctx.krate, consts.iter().map(|(c, n)| (*c, n)));
    let params = lifted.params.iter().map(|&i| {
        let n = names.rust(Sym::Param(i));
        let f = format_ident!("{}", names.params[i as usize]);
        quote!(let #n = self.#f;)
    });
    let values = lifted.exprs.iter().enumerate().map(|(i, e)| {
        let n = lifted_name(i);
        quote!(let #n: Scalar = #e;)
    });
    let slots = (0..lifted.exprs.len()).map(|i| {
        let n = lifted_name(i);
        quote!(#n)
    });
    (
        quote! {
            #(#consts)*
            #(#params)*
            #(#values)*
        },
        slots.collect(),
    )
}

/// The `Model` impl of the prepared type: the prepared forward dynamics, every other method and
/// constant the model's own.
fn model_impl(ctx: &EmitCtx, t: &Target, prepared: &Ident) -> TokenStream {
    let (krate, name, nq, nu) = (&ctx.krate, t.name, ctx.nq, t.nu);
    let na = quote!(#krate::__private::nalgebra);
    let vq = vec_ty(ctx, nq);
    let vu = vec_ty(ctx, nu);
    let mq = quote!(#na::SMatrix<Scalar, #nq, #nq>);
    let m = quote!(#krate::Model<#nq, #nu>);
    quote! {
        impl<Scalar: #na::RealField + Copy> #m for #prepared<Scalar> {
            type Scalar = Scalar;
            const NAME: &'static str = <#name<Scalar> as #m>::NAME;
            const DESCRIPTION: &'static str = <#name<Scalar> as #m>::DESCRIPTION;
            const MANIFOLDS: &'static [#krate::Manifold] = <#name<Scalar> as #m>::MANIFOLDS;
            const DOF: usize = <#name<Scalar> as #m>::DOF;
            const PARAMETERS: &'static [#krate::ParameterInfo] = <#name<Scalar> as #m>::PARAMETERS;
            const TORQUES: &'static [&'static str] = <#name<Scalar> as #m>::TORQUES;
            const INPUT_UNITS: &'static [&'static str] = <#name<Scalar> as #m>::INPUT_UNITS;
            const MASSES: &'static [&'static str] = <#name<Scalar> as #m>::MASSES;
            const DERIVED_TEXT: &'static str = <#name<Scalar> as #m>::DERIVED_TEXT;
            const DERIVED_LATEX: &'static str = <#name<Scalar> as #m>::DERIVED_LATEX;
            const GENERATED_RUST: &'static str = <#name<Scalar> as #m>::GENERATED_RUST;
            const OPS: &'static [(&'static str, #krate::OpCount)] = <#name<Scalar> as #m>::OPS;

            #[inline]
            fn parameter(&self, index: usize) -> ::core::option::Option<Scalar> {
                <#name<Scalar> as #m>::parameter(&self.model, index)
            }
            /// Sets the parameter on the model and prepares it again.
            fn set_parameter(&mut self, index: usize, value: Scalar) -> bool {
                let set = <#name<Scalar> as #m>::set_parameter(&mut self.model, index, value);
                if set {
                    *self = self.model.prepare();
                }
                set
            }
            #krate::__private::with_std! {
                fn mass_positions(&self, q: &#vq) -> #krate::__private::Vec<#na::Vector3<Scalar>> {
                    <#name<Scalar> as #m>::mass_positions(&self.model, q)
                }
            }
            #[inline]
            fn kinetic_energy(&self, q: &#vq, qd: &#vq) -> Scalar {
                <#name<Scalar> as #m>::kinetic_energy(&self.model, q, qd)
            }
            #[inline]
            fn potential_energy(&self, q: &#vq) -> Scalar {
                <#name<Scalar> as #m>::potential_energy(&self.model, q)
            }
            #[inline]
            fn mass_matrix(&self, q: &#vq) -> #mq {
                <#name<Scalar> as #m>::mass_matrix(&self.model, q)
            }
            #[inline]
            fn kinetic_gradient(&self, q: &#vq, qd: &#vq) -> #vq {
                <#name<Scalar> as #m>::kinetic_gradient(&self.model, q, qd)
            }
            #[inline]
            fn momentum_jacobian(&self, q: &#vq, qd: &#vq) -> #mq {
                <#name<Scalar> as #m>::momentum_jacobian(&self.model, q, qd)
            }
            #[inline]
            fn kinetic_gradient_jacobians(&self, q: &#vq, qd: &#vq) -> (#mq, #mq) {
                <#name<Scalar> as #m>::kinetic_gradient_jacobians(&self.model, q, qd)
            }
            #[inline]
            fn potential_gradient(&self, q: &#vq) -> #vq {
                <#name<Scalar> as #m>::potential_gradient(&self.model, q)
            }
            #[inline]
            fn generalized_force(&self, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                <#name<Scalar> as #m>::generalized_force(&self.model, q, qd, input)
            }
            #[inline]
            fn generalized_force_velocity_jacobian(&self, q: &#vq, qd: &#vq, input: &#vu) -> #mq {
                <#name<Scalar> as #m>::generalized_force_velocity_jacobian(&self.model, q, qd, input)
            }
            #[inline]
            fn input_matrix(&self, q: &#vq) -> #na::SMatrix<Scalar, #nq, #nu> {
                <#name<Scalar> as #m>::input_matrix(&self.model, q)
            }
            #[inline]
            fn residual(&self, q: &#vq, qd: &#vq, qdd: &#vq, input: &#vu) -> #vq {
                <#name<Scalar> as #m>::residual(&self.model, q, qd, qdd, input)
            }
            #[inline]
            fn forward_dynamics(&self, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                Self::forward_dynamics(self, q, qd, input)
            }
            #[inline]
            fn forward_dynamics_jacobians(&self, q: &#vq, qd: &#vq, input: &#vu) -> #krate::Jacobians<Scalar, #nq, #nu> {
                <#name<Scalar> as #m>::forward_dynamics_jacobians(&self.model, q, qd, input)
            }
        }
    }
}

/// The prepared type, `prepare()` on the model, and the prepared type's `Model` impl.
pub fn items(ctx: &EmitCtx, names: &Names, mech: &Mechanics, t: &Target) -> TokenStream {
    let (name, vis, krate) = (t.name, t.vis, &ctx.krate);
    let na = quote!(#krate::__private::nalgebra);
    let prepared = format_ident!("{}Prepared", name);
    let (forward, lifted) = prepared_forward(ctx, names, mech);
    let (body, slots) = prepare_body(ctx, names, &lifted);
    let k = slots.len();
    let fd = forward.tokens;
    let (a, mu, d, s) = (
        forward.ops.add,
        forward.ops.mul,
        forward.ops.div,
        forward.ops.sqrt,
    );
    let struct_doc = format!(
        " [`{name}`] with the {k} parameter-only subexpressions of its forward dynamics computed \
         once, by [`{name}::prepare`]; it implements `Model` (every other method is the model's)."
    );
    let model_impl = model_impl(ctx, t, &prepared);
    let batch_impl = batch_impl(ctx, t, &prepared);
    quote! {
        #[doc = #struct_doc]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[allow(dead_code)]
        #vis struct #prepared<Scalar = f64> {
            model: #name<Scalar>,
            prepared: [Scalar; #k],
        }

        #[allow(dead_code, non_snake_case, unused_variables, clippy::all, clippy::pedantic)]
        impl<Scalar: #na::RealField + Copy> #name<Scalar> {
            /// Operations of the prepared form's `forward_dynamics` (those of `prepare()`
            /// excluded); compare `OPS`.
            pub const PREPARED_FORWARD_OPS: #krate::OpCount = #krate::OpCount { add: #a, mul: #mu, div: #d, sqrt: #s };

            /// This model with the parameter-only subexpressions of its forward dynamics
            /// (products and sums of parameters, reciprocals) computed once: a value that
            /// implements `Model` and evaluates `forward_dynamics` with fewer operations.
            /// Prepare again after changing a field (`Model::set_parameter` on the prepared
            /// value does it).
            #[must_use]
            pub fn prepare(&self) -> #prepared<Scalar> {
                #body
                #prepared { model: *self, prepared: [#(#slots),*] }
            }
        }

        // The forward dynamics needs only the arithmetic of `LaneField`, so that the batch
        // functions run it on lanes too.
        #[allow(dead_code, non_snake_case, unused_variables, clippy::all, clippy::pedantic)]
        impl<Scalar: #krate::batch::LaneField> #prepared<Scalar> {
            /// The model it was prepared from.
            #[must_use]
            pub fn model(&self) -> &#name<Scalar> {
                &self.model
            }

            #fd
        }

        #model_impl

        #batch_impl
    }
}

/// `BatchModel` for the prepared `f64` model: the parameters and the prepared slots broadcast
/// to lanes once per batch call, the prepared forward dynamics on lanes, every other method the
/// model's.
fn batch_impl(ctx: &EmitCtx, t: &Target, prepared: &Ident) -> TokenStream {
    let (krate, name, nq, nu) = (&ctx.krate, t.name, ctx.nq, t.nu);
    let na = quote!(#krate::__private::nalgebra);
    let lf = quote!(#krate::batch::LaneField);
    let bm = quote!(#krate::batch::BatchModel<#nq, #nu>);
    let vq = quote!(#na::SVector<L, #nq>);
    let vu = quote!(#na::SVector<L, #nu>);
    quote! {
        impl #bm for #prepared<f64> {
            type Lanes<L: #lf> = #prepared<L>;
            #[inline(always)]
            fn splat<L: #lf>(&self) -> #prepared<L> {
                #prepared {
                    model: <#name<f64> as #bm>::splat(&self.model),
                    prepared: self.prepared.map(<L as #lf>::from_f64),
                }
            }
            #[inline(always)]
            fn lanes_kinetic_energy<L: #lf>(m: &#prepared<L>, q: &#vq, qd: &#vq) -> L {
                m.model.kinetic_energy(q, qd)
            }
            #[inline(always)]
            fn lanes_potential_energy<L: #lf>(m: &#prepared<L>, q: &#vq) -> L {
                m.model.potential_energy(q)
            }
            #[inline(always)]
            fn lanes_forward_dynamics<L: #lf>(m: &#prepared<L>, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                m.forward_dynamics(q, qd, input)
            }
            #[inline(always)]
            fn lanes_forward_dynamics_jacobians<L: #lf>(m: &#prepared<L>, q: &#vq, qd: &#vq, input: &#vu) -> #krate::Jacobians<L, #nq, #nu> {
                m.model.forward_dynamics_jacobians(q, qd, input)
            }
        }
    }
}
