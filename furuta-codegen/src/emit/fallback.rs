//! What is emitted when a model has errors: the errors, and a type of the model's name that
//! declares what the generated type would (its fields, `Default`, `new`, the inherent methods
//! and constants, the `Model` and `WithScalar` implementations), so that code using the model
//! reports nothing beyond the model's own errors. Every body is `unreachable!()` and every
//! constant empty: the type exists only in a crate that does not compile, so none is ever run
//! or read (as thiserror's fallback impls do).

use super::FORWARDED;
use crate::parse::ast::{self, Section};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// What a model that failed to expand still declares.
#[derive(Clone)]
pub struct Fallback {
    /// Path of the runtime crate.
    pub krate: TokenStream,
    /// Visibility of the model type.
    pub vis: syn::Visibility,
    /// Name of the model type.
    pub name: syn::Ident,
    /// Parameter names, each once, in declaration order (empty when the body did not parse).
    pub params: Vec<syn::Ident>,
    /// The model's dimensions, when its body parsed and every link's manifold is known.
    pub dims: Option<Dims>,
}

/// The dimensions of a model that parsed, read from its declarations alone.
#[derive(Clone)]
pub struct Dims {
    /// Ambient dimension of each link (2 on S¹, 3 on S²).
    pub links: Vec<usize>,
    /// Number of inputs (torques and motors).
    pub nu: usize,
    /// Number of point masses and bodies.
    pub masses: usize,
}

impl Fallback {
    /// The fallback of a model whose body parsed.
    pub fn of_model(model: &ast::Model) -> Fallback {
        let mut params: Vec<syn::Ident> = Vec::new();
        let (mut links, mut nu, mut masses) = (Some(Vec::new()), 0, 0);
        for (_, s) in &model.sections {
            match s {
                Section::Parameters(ps) => {
                    for p in ps {
                        if !params.contains(&p.name) {
                            params.push(p.name.clone());
                        }
                    }
                }
                Section::Links(ls) => {
                    for l in ls {
                        let ambient = match l.manifold.to_string().as_str() {
                            "S1" => Some(2),
                            "S2" => Some(3),
                            _ => None,
                        };
                        links = links.zip(ambient).map(|(mut v, a)| {
                            v.push(a);
                            v
                        });
                    }
                }
                Section::Torques(t) => nu += t.len(),
                Section::Motors(m) => nu += m.len(),
                Section::Masses(m) => masses += m.len(),
                Section::Bodies(b) => masses += b.len(),
                _ => {}
            }
        }
        Fallback {
            krate: model.krate.clone(),
            vis: model.vis.clone(),
            name: model.name.clone(),
            params,
            dims: links.map(|links| Dims { links, nu, masses }),
        }
    }
}

/// The model's errors and its fallback type.
pub fn fallback(f: Option<&Fallback>, err: syn::Error) -> TokenStream {
    let e = err.to_compile_error();
    let Some(f) = f else {
        return e;
    };
    let ty = definition(f);
    let methods = inherent(f);
    let model = model_impl(f);
    quote! {
        #e
        #ty
        #methods
        #model
    }
}

/// The struct, its `Default` and `new`.
fn definition(f: &Fallback) -> TokenStream {
    let Fallback {
        krate,
        vis,
        name,
        params,
        ..
    } = f;
    let na = quote!(#krate::__private::nalgebra);
    let attrs = quote! {
        #[allow(dead_code, non_snake_case)]
        #[derive(Clone, Copy, Debug, PartialEq)]
    };
    let (body, default) = if params.is_empty() {
        (
            quote!((::core::marker::PhantomData<Scalar>);),
            quote! {
                impl<Scalar> ::core::default::Default for #name<Scalar> {
                    fn default() -> Self {
                        Self(::core::marker::PhantomData)
                    }
                }
            },
        )
    } else {
        (
            quote!({ #(pub #params: Scalar,)* }),
            quote! {
                impl<Scalar: #na::RealField + Copy> ::core::default::Default for #name<Scalar> {
                    fn default() -> Self {
                        Self { #(#params: #na::zero(),)* }
                    }
                }
            },
        )
    };
    quote! {
        #attrs
        #vis struct #name<Scalar = f64> #body
        #default
        #[allow(dead_code)]
        impl #name<f64> {
            /// The model's defaults (this model has errors).
            #[must_use]
            pub fn new() -> Self {
                <Self as ::core::default::Default>::default()
            }
        }
    }
}

/// The sizes in the signatures: literals when the dimensions are known, else const generics
/// (`__NQ`, `__NU`) on the `Model` impl and on each method.
struct Sizes {
    nq: TokenStream,
    nu: TokenStream,
    /// The generics of the `Model` impl: `const __NQ: usize, const __NU: usize,` or nothing.
    both: TokenStream,
    /// The generics of a method that takes `q` only: `<const __NQ: usize>` or nothing.
    method_q: TokenStream,
    /// The generics of a method that takes `q` and `input`.
    method_qu: TokenStream,
}

fn sizes(f: &Fallback) -> Sizes {
    match &f.dims {
        Some(d) => {
            let (nq, nu) = (d.links.iter().sum::<usize>(), d.nu);
            Sizes {
                nq: quote!(#nq),
                nu: quote!(#nu),
                both: TokenStream::new(),
                method_q: TokenStream::new(),
                method_qu: TokenStream::new(),
            }
        }
        None => Sizes {
            nq: quote!(__NQ),
            nu: quote!(__NU),
            both: quote!(const __NQ: usize, const __NU: usize,),
            method_q: quote!(<const __NQ: usize>),
            method_qu: quote!(<const __NQ: usize, const __NU: usize>),
        },
    }
}

/// The inherent methods and constants, with the generated type's signatures.
fn inherent(f: &Fallback) -> TokenStream {
    let Fallback { krate, name, .. } = f;
    let na = quote!(#krate::__private::nalgebra);
    let Sizes {
        nq,
        nu,
        method_q: g,
        method_qu: gu,
        ..
    } = sizes(f);
    let v = |n: &TokenStream| quote!(&#na::SVector<Scalar, #n>);
    let q = v(&nq);
    let never = quote!({ ::core::unreachable!() });
    let per_link = f.dims.iter().flat_map(|d| {
        let n = d.links.len();
        let blocks = (0..n).flat_map(move |i| (i..n).map(move |j| (i, j)));
        let block_fns = blocks.map(|(i, j)| {
            let f = format_ident!("mass_block_{}_{}", i + 1, j + 1);
            let (r, c) = (d.links[i], d.links[j]);
            quote!(pub fn #f(&self, q: #q) -> #na::SMatrix<Scalar, #r, #c> #never)
        });
        let f_fns = d.links.iter().enumerate().map(|(i, &r)| {
            let f = format_ident!("f_term_{}", i + 1);
            quote!(pub fn #f(&self, q: #q, qd: #q) -> #na::SMatrix<Scalar, #r, 1> #never)
        });
        block_fns.chain(f_fns).collect::<Vec<_>>()
    });
    let positions = match &f.dims {
        Some(d) => {
            let n = d.masses;
            quote!(pub fn positions(&self, q: #q) -> [#na::Vector3<Scalar>; #n] #never)
        }
        None => quote! {
            pub fn positions<const __NQ: usize, const __N: usize>(&self, q: #q) -> [#na::Vector3<Scalar>; __N] #never
        },
    };
    let forwarded = FORWARDED.iter().map(|fw| {
        let (n, params, ret) = fw.signature(krate, &nq, &nu);
        let generics = if fw.sized_by_inputs() { &gu } else { &g };
        quote!(pub fn #n #generics (&self, #params) -> #ret #never)
    });
    let consts = constants(f);
    quote! {
        #[allow(dead_code, non_snake_case)]
        impl<Scalar> #name<Scalar> {
            #consts
        }

        #[allow(dead_code, non_snake_case, unused_variables, clippy::all)]
        impl<Scalar: #na::RealField + Copy> #name<Scalar> {
            #positions
            #(#per_link)*
            pub fn energy #g (&self, q: #q, qd: #q) -> Scalar #never
            pub fn lagrangian #g (&self, q: #q, qd: #q) -> Scalar #never
            #(#forwarded)*
        }
    }
}

/// The inherent constants, empty.
fn constants(f: &Fallback) -> TokenStream {
    let Fallback { krate, name, .. } = f;
    let type_name = name.to_string();
    let (dof, nq, nu) = match &f.dims {
        Some(d) => (
            d.links.iter().map(|a| a - 1).sum::<usize>(),
            d.links.iter().sum::<usize>(),
            d.nu,
        ),
        None => (0, 0, 0),
    };
    quote! {
        pub const NAME: &'static str = #type_name;
        pub const DESCRIPTION: &'static str = "";
        pub const MANIFOLDS: &'static [#krate::Manifold] = &[];
        pub const MANIFOLD: &'static str = "";
        pub const DOF: usize = #dof;
        pub const NQ: usize = #nq;
        pub const NU: usize = #nu;
        pub const LINKS: &'static [&'static str] = &[];
        pub const MASSES: &'static [&'static str] = &[];
        pub const TORQUES: &'static [&'static str] = &[];
        pub const TORQUE_DOCS: &'static [&'static str] = &[];
        pub const INPUT_UNITS: &'static [&'static str] = &[];
        pub const TORQUE_LINKS: &'static [usize] = &[];
        pub const PARAMETERS: &'static [#krate::ParameterInfo] = &[];
        pub const DERIVED_TEXT: &'static str = "";
        pub const DERIVED_LATEX: &'static str = "";
        pub const GENERATED_RUST: &'static str = "";
        pub const OPS: &'static [(&'static str, #krate::OpCount)] = &[];
    }
}

/// The `Model` and `WithScalar` implementations.
fn model_impl(f: &Fallback) -> TokenStream {
    let Fallback { krate, name, .. } = f;
    let na = quote!(#krate::__private::nalgebra);
    let Sizes {
        nq,
        nu,
        both: generics,
        ..
    } = sizes(f);
    let v = |n: &TokenStream| quote!(&#na::SVector<Scalar, #n>);
    let q = v(&nq);
    let never = quote!({ ::core::unreachable!() });
    let forwarded = FORWARDED.iter().map(|fw| {
        let (n, params, ret) = fw.signature(krate, &nq, &nu);
        quote!(fn #n(&self, #params) -> #ret #never)
    });
    quote! {
        #[allow(unused_variables, clippy::all)]
        impl<Scalar: #na::RealField + Copy, #generics> #krate::Model<#nq, #nu> for #name<Scalar> {
            type Scalar = Scalar;
            const NAME: &'static str = "";
            const DESCRIPTION: &'static str = "";
            const MANIFOLDS: &'static [#krate::Manifold] = &[];
            const DOF: usize = 0;
            const PARAMETERS: &'static [#krate::ParameterInfo] = &[];
            const TORQUES: &'static [&'static str] = &[];
            const MASSES: &'static [&'static str] = &[];
            const DERIVED_TEXT: &'static str = "";
            const DERIVED_LATEX: &'static str = "";
            const GENERATED_RUST: &'static str = "";
            const OPS: &'static [(&'static str, #krate::OpCount)] = &[];
            fn parameter(&self, index: usize) -> ::core::option::Option<Scalar> #never
            fn set_parameter(&mut self, index: usize, value: Scalar) -> bool #never
            #krate::__private::with_std! {
                fn mass_positions(&self, q: #q) -> #krate::__private::Vec<#na::Vector3<Scalar>> #never
            }
            #(#forwarded)*
        }

        impl<#generics> #krate::WithScalar<#nq, #nu> for #name<f64> {
            type With<Scalar: #na::RealField + Copy> = #name<Scalar>;
        }
    }
}
