//! Stage 5: [`Mechanics`] → Rust tokens: the model type, its inherent methods and constants,
//! and its `Model` implementation.

pub mod mathml;
pub mod names;
pub mod rust;
pub mod text;

use crate::check::{Checked, Manifold};
use crate::mechanics::Mechanics;
use names::Names;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// `tokens` with every occurrence of the token sequence `from` replaced by `to`.
fn with_runtime_path(tokens: TokenStream, from: &TokenStream, to: &TokenStream) -> TokenStream {
    use proc_macro2::{Group, TokenTree};
    let pattern: Vec<String> = from.clone().into_iter().map(|t| t.to_string()).collect();
    let input: Vec<TokenTree> = tokens.into_iter().collect();
    let mut out = TokenStream::new();
    let mut i = 0;
    while i < input.len() {
        let matches = !pattern.is_empty()
            && i + pattern.len() <= input.len()
            && pattern
                .iter()
                .zip(&input[i..])
                .all(|(p, t)| !matches!(t, TokenTree::Group(_)) && *p == t.to_string());
        if matches {
            out.extend(to.clone());
            i += pattern.len();
            continue;
        }
        match &input[i] {
            TokenTree::Group(g) => {
                let mut ng = Group::new(g.delimiter(), with_runtime_path(g.stream(), from, to));
                ng.set_span(g.span());
                out.extend([TokenTree::Group(ng)]);
            }
            t => out.extend([t.clone()]),
        }
        i += 1;
    }
    out
}

/// The pretty-printed source of a token stream (falls back to the raw tokens).
pub fn pretty(tokens: &TokenStream) -> String {
    match syn::parse2::<syn::File>(tokens.clone()) {
        Ok(f) => prettyplease::unparse(&f),
        Err(_) => tokens.to_string(),
    }
}

fn doc_text(attrs: &[syn::Attribute]) -> String {
    let mut lines = Vec::new();
    for a in attrs {
        if let syn::Meta::NameValue(nv) = &a.meta {
            if nv.path.is_ident("doc") {
                if let syn::Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) = &nv.value
                {
                    lines.push(s.value().trim().to_string());
                }
            }
        }
    }
    lines.join("\n")
}

/// Emits everything for a derived model.
pub fn emit(
    m: &Checked,
    mech: &Mechanics,
    text: &str,
    latex: &str,
) -> (TokenStream, Vec<(String, rust::Ops)>) {
    let names = Names::new(m);
    let nq: usize = mech.links.iter().map(|l| l.q.len()).sum();
    let nu = m.torques.len() + m.motors.len();
    let dof: usize = mech.manifolds.iter().map(|x| x.dof()).sum();
    let offsets: Vec<usize> = mech
        .links
        .iter()
        .scan(0, |acc, l| {
            let o = *acc;
            *acc += l.q.len();
            Some(o)
        })
        .collect();

    let ctx = rust::Ctx {
        krate: m.krate.clone(),
        offsets,
        nq,
    };
    let methods = rust::methods(&ctx, &names, mech);

    let name = &m.name;
    let vis = &m.vis;
    let krate = &m.krate;
    let na = quote!(#krate::__private::nalgebra);
    let attrs = &m.attrs;

    let method_tokens: Vec<&TokenStream> = methods.iter().map(|x| &x.tokens).collect();
    let inherent = |ms: &[&TokenStream], na: &TokenStream| {
        quote! {
            #[allow(non_snake_case, unused_variables, clippy::all, clippy::pedantic)]
            impl<Scalar: #na::RealField + Copy> #name<Scalar> {
                #(#ms)*

                /// Total energy `T + U`.
                #[inline]
                #[must_use]
                pub fn energy(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> Scalar {
                    self.kinetic_energy(q, qd) + self.potential_energy(q)
                }

                /// The Lagrangian `T − U`.
                #[inline]
                #[must_use]
                pub fn lagrangian(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> Scalar {
                    self.kinetic_energy(q, qd) - self.potential_energy(q)
                }
            }
        }
    };
    let inherent_impl = inherent(&method_tokens, &na);
    // The source users read names the runtime as `::furuta_core`, not the `$crate` it was
    // expanded with.
    let generated = pretty(&with_runtime_path(
        inherent_impl.clone(),
        &m.krate,
        &quote!(::furuta_core),
    ));

    // Parameters.
    let fields = m.params.iter().map(|p| {
        let n = &p.name;
        let docs = &p.docs;
        let extra = format!(" Kind: {}; default {:?}.", p.kind.name(), p.default);
        quote! { #(#docs)* #[doc = #extra] pub #n: Scalar }
    });
    let defaults = m.params.iter().map(|p| {
        let n = &p.name;
        let v = proc_macro2::Literal::f64_suffixed(p.default);
        quote!(#n: #krate::__private::c(#v))
    });
    // A model without parameters still uses `Scalar` (else E0392).
    let (fields, defaults): (Vec<TokenStream>, Vec<TokenStream>) = if m.params.is_empty() {
        (
            vec![quote!(#[doc(hidden)] pub __scalar: ::core::marker::PhantomData<Scalar>)],
            vec![quote!(__scalar: ::core::marker::PhantomData)],
        )
    } else {
        (fields.collect(), defaults.collect())
    };
    let param_infos = m.params.iter().map(|p| {
        let n = p.name.to_string();
        let kind = format_ident!("{}", p.kind.runtime_name());
        let v = proc_macro2::Literal::f64_suffixed(p.default);
        let doc = doc_text(&p.docs);
        quote!(#krate::ParameterInfo { name: #n, kind: #krate::ParameterKind::#kind, default: #v, doc: #doc })
    });
    let get_arms = m.params.iter().enumerate().map(|(i, p)| {
        let n = &p.name;
        quote!(#i => ::core::option::Option::Some(self.#n))
    });
    let set_arms = m.params.iter().enumerate().map(|(i, p)| {
        let n = &p.name;
        quote!(#i => { self.#n = value; true })
    });
    let manifolds = mech.manifolds.iter().map(|x| match x {
        Manifold::S1 => quote!(#krate::Manifold::S1),
        Manifold::S2 => quote!(#krate::Manifold::S2),
    });
    let link_names = m.links.iter().map(|l| l.name.to_string());
    let torque_names = names.inputs.iter();
    let torque_links = m
        .torques
        .iter()
        .map(|t| t.link)
        .chain(m.motors.iter().map(|t| t.link));
    let mass_names = m.masses.iter().map(|a| a.name.to_string());
    let manifold_str = mech
        .manifolds
        .iter()
        .map(|x| x.name())
        .collect::<Vec<_>>()
        .join("x");
    // The first paragraph of the doc comment, which may wrap over several lines, as one line.
    let description = doc_text(attrs)
        .lines()
        .take_while(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let ops = methods.iter().map(|x| {
        let n = &x.name;
        let (a, mu, d, s) = (x.ops.add, x.ops.mul, x.ops.div, x.ops.sqrt);
        quote!((#n, #krate::OpCount { add: #a, mul: #mu, div: #d, sqrt: #s }))
    });
    let struct_doc = format!(
        "\n\n# Derived equations\n\nGenerated by `furuta::pendulum!` on {manifold_str} \
         ({nq} ambient coordinates, {dof} degrees of freedom, {nu} inputs).\n\n```text\n{text}```\n"
    );
    let type_name = name.to_string();
    let op_list = methods.iter().map(|x| (x.name.clone(), x.ops)).collect();

    let tokens = quote! {
        #(#attrs)*
        #[doc = #struct_doc]
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[allow(non_snake_case)]
        #vis struct #name<Scalar = f64> {
            #(#fields,)*
        }

        impl<Scalar: #na::RealField + Copy> ::core::default::Default for #name<Scalar> {
            /// The documented default parameters.
            fn default() -> Self {
                Self { #(#defaults,)* }
            }
        }

        impl #name<f64> {
            /// The documented default parameters in `f64` (`Default` for any scalar type).
            #[must_use]
            pub fn new() -> Self {
                <Self as ::core::default::Default>::default()
            }
        }

        impl #krate::WithScalar<#nq, #nu> for #name<f64> {
            type With<Scalar: #na::RealField + Copy> = #name<Scalar>;
        }

        #[allow(non_snake_case)]
        impl<Scalar> #name<Scalar> {
            /// The model's type name.
            pub const NAME: &'static str = #type_name;
            /// First paragraph of the model's documentation, as one line.
            pub const DESCRIPTION: &'static str = #description;
            /// Manifold of each link, in declaration order.
            pub const MANIFOLDS: &'static [#krate::Manifold] = &[#(#manifolds),*];
            /// The configuration manifold, e.g. `S1xS2`.
            pub const MANIFOLD: &'static str = #manifold_str;
            /// Degrees of freedom (dimension of the configuration manifold).
            pub const DOF: usize = #dof;
            /// Ambient coordinates of `q` (2 per S¹ link, 3 per S² link).
            pub const NQ: usize = #nq;
            /// Number of control inputs.
            pub const NU: usize = #nu;
            /// Link names, in declaration order.
            pub const LINKS: &'static [&'static str] = &[#(#link_names),*];
            /// Names of the point masses, then of the bodies (whose centres of mass `positions` gives), in declaration order.
            pub const MASSES: &'static [&'static str] = &[#(#mass_names),*];
            /// Input names, in the order of the input vector: the torques, then the motors' voltages.
            pub const TORQUES: &'static [&'static str] = &[#(#torque_names),*];
            /// Index of the link each input (torque or motor) acts on.
            pub const TORQUE_LINKS: &'static [usize] = &[#(#torque_links),*];
            /// The parameters, in declaration order.
            pub const PARAMETERS: &'static [#krate::ParameterInfo] = &[#(#param_infos),*];
            /// The derived forms as plain text.
            pub const DERIVED_TEXT: &'static str = #text;
            /// The derived forms as LaTeX (an `aligned` environment).
            pub const DERIVED_LATEX: &'static str = #latex;
            /// The generated Rust source of the dynamics, pretty-printed.
            pub const GENERATED_RUST: &'static str = #generated;
            /// Arithmetic operations performed by each generated method.
            pub const OPS: &'static [(&'static str, #krate::OpCount)] = &[#(#ops),*];
        }

        #inherent_impl

        impl<Scalar: #na::RealField + Copy> #krate::Model<#nq, #nu> for #name<Scalar> {
            type Scalar = Scalar;
            const NAME: &'static str = Self::NAME;
            const DESCRIPTION: &'static str = Self::DESCRIPTION;
            const MANIFOLDS: &'static [#krate::Manifold] = Self::MANIFOLDS;
            const DOF: usize = #dof;
            const PARAMETERS: &'static [#krate::ParameterInfo] = Self::PARAMETERS;
            const TORQUES: &'static [&'static str] = Self::TORQUES;
            const MASSES: &'static [&'static str] = Self::MASSES;
            const DERIVED_TEXT: &'static str = Self::DERIVED_TEXT;
            const DERIVED_LATEX: &'static str = Self::DERIVED_LATEX;
            const GENERATED_RUST: &'static str = Self::GENERATED_RUST;
            const OPS: &'static [(&'static str, #krate::OpCount)] = Self::OPS;

            #[inline]
            fn parameter(&self, index: usize) -> ::core::option::Option<Scalar> {
                match index {
                    #(#get_arms,)*
                    _ => ::core::option::Option::None,
                }
            }
            #[inline]
            fn set_parameter(&mut self, index: usize, value: Scalar) -> bool {
                match index {
                    #(#set_arms)*
                    _ => false,
                }
            }
            fn mass_positions(&self, q: &#na::SVector<Scalar, #nq>) -> ::std::vec::Vec<#na::Vector3<Scalar>> {
                ::std::vec::Vec::from(Self::positions(self, q))
            }
            #[inline]
            fn kinetic_energy(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> Scalar {
                Self::kinetic_energy(self, q, qd)
            }
            #[inline]
            fn potential_energy(&self, q: &#na::SVector<Scalar, #nq>) -> Scalar {
                Self::potential_energy(self, q)
            }
            #[inline]
            fn kinetic_gradient(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> #na::SVector<Scalar, #nq> {
                Self::kinetic_gradient(self, q, qd)
            }
            #[inline]
            fn potential_gradient(&self, q: &#na::SVector<Scalar, #nq>) -> #na::SVector<Scalar, #nq> {
                Self::potential_gradient(self, q)
            }
            #[inline]
            fn generalized_force(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>, input: &#na::SVector<Scalar, #nu>) -> #na::SVector<Scalar, #nq> {
                Self::generalized_force(self, q, qd, input)
            }
            #[inline]
            fn generalized_force_velocity_jacobian(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>, input: &#na::SVector<Scalar, #nu>) -> #na::SMatrix<Scalar, #nq, #nq> {
                Self::generalized_force_velocity_jacobian(self, q, qd, input)
            }
            #[inline]
            fn momentum_jacobian(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> #na::SMatrix<Scalar, #nq, #nq> {
                Self::momentum_jacobian(self, q, qd)
            }
            #[inline]
            fn kinetic_gradient_jacobians(&self, q: &#na::SVector<Scalar, #nq>, qd: &#na::SVector<Scalar, #nq>) -> (#na::SMatrix<Scalar, #nq, #nq>, #na::SMatrix<Scalar, #nq, #nq>) {
                Self::kinetic_gradient_jacobians(self, q, qd)
            }
            #[inline]
            fn mass_matrix(&self, q: &#na::SVector<Scalar, #nq>) -> #na::SMatrix<Scalar, #nq, #nq> {
                Self::mass_matrix(self, q)
            }
            #[inline]
            fn residual(
                &self,
                q: &#na::SVector<Scalar, #nq>,
                qd: &#na::SVector<Scalar, #nq>,
                qdd: &#na::SVector<Scalar, #nq>,
                input: &#na::SVector<Scalar, #nu>,
            ) -> #na::SVector<Scalar, #nq> {
                Self::residual(self, q, qd, qdd, input)
            }
            #[inline]
            fn forward_dynamics(
                &self,
                q: &#na::SVector<Scalar, #nq>,
                qd: &#na::SVector<Scalar, #nq>,
                input: &#na::SVector<Scalar, #nu>,
            ) -> #na::SVector<Scalar, #nq> {
                Self::forward_dynamics(self, q, qd, input)
            }
            #[inline]
            fn forward_dynamics_jacobians(
                &self,
                q: &#na::SVector<Scalar, #nq>,
                qd: &#na::SVector<Scalar, #nq>,
                input: &#na::SVector<Scalar, #nu>,
            ) -> #krate::Jacobians<Scalar, #nq, #nu> {
                Self::forward_dynamics_jacobians(self, q, qd, input)
            }
        }
    };
    (tokens, op_list)
}

/// What a model that failed to expand still declares, so that code using it reports nothing
/// beyond the model's own errors: its name and the parameters that parsed.
#[derive(Clone)]
pub struct Fallback {
    /// Visibility of the model type.
    pub vis: syn::Visibility,
    /// Name of the model type.
    pub name: syn::Ident,
    /// Parameter names, each once, in declaration order (empty when the body did not parse).
    pub params: Vec<syn::Ident>,
}

/// What is emitted when the model has errors: the errors, and a type of the model's name with a
/// `Default` and a public field per parameter, so that code using it does not drown the errors
/// in follow-on ones. (Its methods and constants are absent.)
pub fn fallback(f: Option<&Fallback>, err: syn::Error) -> TokenStream {
    let e = err.to_compile_error();
    let Some(Fallback { vis, name, params }) = f else {
        return e;
    };
    let attrs = quote! {
        #[allow(dead_code, non_snake_case)]
        #[derive(Clone, Copy, Debug, PartialEq)]
    };
    if params.is_empty() {
        quote! {
            #e
            #attrs
            #vis struct #name<Scalar = f64>(::core::marker::PhantomData<Scalar>);
            impl<Scalar> ::core::default::Default for #name<Scalar> {
                fn default() -> Self {
                    Self(::core::marker::PhantomData)
                }
            }
        }
    } else {
        quote! {
            #e
            #attrs
            #vis struct #name<Scalar = f64> {
                #(pub #params: Scalar,)*
            }
            impl<Scalar: ::core::default::Default> ::core::default::Default for #name<Scalar> {
                fn default() -> Self {
                    Self { #(#params: ::core::default::Default::default(),)* }
                }
            }
        }
    }
}
