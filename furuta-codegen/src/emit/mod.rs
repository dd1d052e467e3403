//! Stage 5: [`Mechanics`] → Rust tokens: the model type, its inherent methods and constants,
//! and its `Model` implementation.

mod fallback;
pub mod mathml;
pub mod names;
pub mod rust;
pub mod text;

use crate::check::{Checked, Manifold};
use crate::mechanics::Mechanics;
pub use fallback::{fallback, Dims, Fallback};
use names::Names;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

/// `tokens` with every occurrence of the token sequence `from` replaced by `to` (a copy of
/// `tokens` when the two print alike).
fn with_runtime_path(tokens: TokenStream, from: &TokenStream, to: &TokenStream) -> TokenStream {
    use proc_macro2::{Group, TokenTree};
    if from.to_string() == to.to_string() {
        return tokens;
    }
    // Compared token by token without printing each: identifiers by name, punctuation by
    // character (a path has no literals or groups).
    let same = |p: &TokenTree, t: &TokenTree| match (p, t) {
        (TokenTree::Ident(a), TokenTree::Ident(b)) => a == b,
        (TokenTree::Punct(a), TokenTree::Punct(b)) => a.as_char() == b.as_char(),
        (TokenTree::Literal(a), TokenTree::Literal(b)) => a.to_string() == b.to_string(),
        _ => false,
    };
    let pattern: Vec<TokenTree> = from.clone().into_iter().collect();
    let input: Vec<TokenTree> = tokens.into_iter().collect();
    let mut out = TokenStream::new();
    let mut i = 0;
    while i < input.len() {
        let matches = !pattern.is_empty()
            && i + pattern.len() <= input.len()
            && pattern.iter().zip(&input[i..]).all(|(p, t)| same(p, t));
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

/// The source shown as `GENERATED_RUST`: the tokens' own text (unformatted, compilable). The
/// macro does not pretty-print it: parsing and formatting the whole `impl` was half of every
/// expansion of a shipped model (BENCHMARKS.md, "Expansion cost"), and an IDE re-expands the
/// macro on every edit. Readers format it with [`pretty_source`] (`furuta show --format rust`
/// does).
fn source_text(tokens: &TokenStream) -> String {
    tokens.to_string()
}

/// The pretty-printed source of a token stream (falls back to the raw tokens).
pub fn pretty(tokens: &TokenStream) -> String {
    match syn::parse2::<syn::File>(tokens.clone()) {
        Ok(f) => prettyplease::unparse(&f),
        Err(_) => tokens.to_string(),
    }
}

/// Rust source text pretty-printed (a model's `GENERATED_RUST`, say): the same as [`pretty`] of
/// its tokens; text that does not parse as a file is returned as it is.
///
/// ```
/// let text = "fn f (x : f64) -> f64 { x * 2.0 }";
/// assert_eq!(furuta_codegen::emit::pretty_source(text), "fn f(x: f64) -> f64 {\n    x * 2.0\n}\n");
/// assert_eq!(furuta_codegen::emit::pretty_source("not rust ("), "not rust (");
/// ```
pub fn pretty_source(src: &str) -> String {
    match syn::parse_file(src) {
        Ok(f) => prettyplease::unparse(&f),
        Err(_) => src.to_string(),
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

/// The sizes and paths every part of the emitted items uses.
struct Common<'a> {
    m: &'a Checked,
    krate: &'a TokenStream,
    /// `<runtime>::__private::nalgebra`.
    na: TokenStream,
    nq: usize,
    nu: usize,
    dof: usize,
}

/// Emits everything for a derived model.
pub fn emit(
    m: &Checked,
    mech: &Mechanics,
    text: &str,
    latex: &str,
) -> (TokenStream, Vec<(String, rust::OpCount)>) {
    let names = Names::new(m);
    let krate = &m.krate;
    let sh = Common {
        m,
        krate,
        na: quote!(#krate::__private::nalgebra),
        nq: mech.links.iter().map(|l| l.q.len()).sum(),
        nu: m.torques.len() + m.motors.len(),
        dof: mech.manifolds.iter().map(|x| x.dim()).sum(),
    };
    let ctx = rust::EmitCtx::of(m.krate.clone(), mech).choosing_plan(&names, mech);
    let methods = rust::methods(&ctx, &names, mech);
    let target = rust::prepared::Target {
        name: &m.name,
        vis: &m.vis,
        nu: sh.nu,
    };
    let prepared = rust::prepared::items(&ctx, &names, mech, &target);
    let inherent_impl = inherent(&sh, &methods);
    // The source users read names the runtime as `::furuta_core`, not the `$crate` it was
    // expanded with.
    let generated = source_text(&with_runtime_path(
        inherent_impl.clone(),
        &m.krate,
        &quote!(::furuta_core),
    ));
    let definition = definition(&sh, mech, text);
    let forms = Forms {
        text,
        latex,
        generated: &generated,
    };
    let constants = constants(&sh, mech, &names, &methods, &forms);
    let model = model_impl(&sh);
    let batch = batch_impl(&sh);
    let regressor_consts = rust::regressor::constants(&m.name, &names, mech);
    let regressor_impl = rust::regressor::trait_impl(&ctx, &m.name, sh.nu, mech);
    let tokens = quote! {
        #definition
        #constants
        #inherent_impl
        #batch
        #model
        #regressor_consts
        #regressor_impl

        #prepared
    };
    let op_list = methods.iter().map(|x| (x.name.clone(), x.ops)).collect();
    (tokens, op_list)
}

/// The generated methods, `energy` and `lagrangian`: the source shown as `GENERATED_RUST`.
fn inherent(sh: &Common, methods: &[rust::Method]) -> TokenStream {
    let (name, na, nq, krate) = (&sh.m.name, &sh.na, sh.nq, sh.krate);
    // The batch methods carry `#[inline(always)]` from their emission (`methods::inline_attr`).
    let ms = methods.iter().map(|x| &x.tokens);
    quote! {
        #[allow(non_snake_case, unused_variables, clippy::all, clippy::pedantic)]
        impl<Scalar: #krate::batch::LaneField> #name<Scalar> {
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
}

/// `BatchModel` for the `f64` model: the parameters broadcast to lanes and the lane methods the
/// batch functions of `furuta_core::batch` call.
fn batch_impl(sh: &Common) -> TokenStream {
    let Common {
        m,
        krate,
        na,
        nq,
        nu,
        ..
    } = sh;
    let name = &m.name;
    let splat_fields: Vec<TokenStream> = if m.params.is_empty() {
        vec![quote!(__scalar: ::core::marker::PhantomData)]
    } else {
        m.params
            .iter()
            .map(|p| {
                let n = &p.name;
                quote!(#n: <L as #krate::batch::LaneField>::from_f64(self.#n))
            })
            .collect()
    };
    quote! {
        impl #krate::batch::BatchModel<#nq, #nu> for #name<f64> {
            type Lanes<L: #krate::batch::LaneField> = #name<L>;
            #[inline(always)]
            fn splat<L: #krate::batch::LaneField>(&self) -> #name<L> {
                #name { #(#splat_fields,)* }
            }
            #[inline(always)]
            fn lanes_kinetic_energy<L: #krate::batch::LaneField>(m: &#name<L>, q: &#na::SVector<L, #nq>, qd: &#na::SVector<L, #nq>) -> L {
                m.kinetic_energy(q, qd)
            }
            #[inline(always)]
            fn lanes_potential_energy<L: #krate::batch::LaneField>(m: &#name<L>, q: &#na::SVector<L, #nq>) -> L {
                m.potential_energy(q)
            }
            #[inline(always)]
            fn lanes_forward_dynamics<L: #krate::batch::LaneField>(m: &#name<L>, q: &#na::SVector<L, #nq>, qd: &#na::SVector<L, #nq>, input: &#na::SVector<L, #nu>) -> #na::SVector<L, #nq> {
                m.forward_dynamics(q, qd, input)
            }
            #[inline(always)]
            fn lanes_forward_dynamics_jacobians<L: #krate::batch::LaneField>(m: &#name<L>, q: &#na::SVector<L, #nq>, qd: &#na::SVector<L, #nq>, input: &#na::SVector<L, #nu>) -> #krate::Jacobians<L, #nq, #nu> {
                m.forward_dynamics_jacobians(q, qd, input)
            }
        }
    }
}

/// The struct (a documented field per parameter), its `Default`, `new` and `WithScalar`.
fn definition(sh: &Common, mech: &Mechanics, text: &str) -> TokenStream {
    let Common {
        m,
        krate,
        na,
        nq,
        nu,
        dof,
        ..
    } = sh;
    let (name, vis, attrs) = (&m.name, &m.vis, &m.attrs);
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
    let manifold_str = manifold_name(mech);
    let struct_doc = format!(
        "\n\n# Derived equations\n\nGenerated by `furuta::pendulum!` on {manifold_str} \
         ({nq} ambient coordinates, {dof} degrees of freedom, {nu} inputs).\n\n```text\n{text}```\n"
    );
    quote! {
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
    }
}

/// The configuration manifold's name, e.g. `S1xS2`.
fn manifold_name(mech: &Mechanics) -> String {
    mech.manifolds
        .iter()
        .map(|x| x.name())
        .collect::<Vec<_>>()
        .join("x")
}

/// The derived forms and the generated source, as the constants show them.
struct Forms<'a> {
    text: &'a str,
    latex: &'a str,
    generated: &'a str,
}

/// The inherent constants: names, sizes, parameters, derived forms, operation counts.
fn constants(
    sh: &Common,
    mech: &Mechanics,
    names: &Names,
    methods: &[rust::Method],
    forms: &Forms,
) -> TokenStream {
    let Common {
        m,
        krate,
        nq,
        nu,
        dof,
        ..
    } = sh;
    let Forms {
        text,
        latex,
        generated,
    } = forms;
    let name = &m.name;
    let param_infos = m.params.iter().map(|p| {
        let n = p.name.to_string();
        let kind = format_ident!("{}", p.kind.runtime_name());
        let v = proc_macro2::Literal::f64_suffixed(p.default);
        let doc = doc_text(&p.docs);
        quote!(#krate::ParameterInfo { name: #n, kind: #krate::ParameterKind::#kind, default: #v, doc: #doc })
    });
    let manifolds = mech.manifolds.iter().map(|x| match x {
        Manifold::S1 => quote!(#krate::Manifold::S1),
        Manifold::S2 => quote!(#krate::Manifold::S2),
    });
    let link_names = m.links.iter().map(|l| l.name.to_string());
    let inputs = input_constants(m, names);
    let mass_names = m.masses.iter().map(|a| a.name.to_string());
    let manifold_str = manifold_name(mech);
    // The first paragraph of the doc comment, which may wrap over several lines, as one line.
    let description = doc_text(&m.attrs)
        .lines()
        .take_while(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let ops = methods.iter().map(|x| {
        let n = &x.name;
        let (a, mu, d, s) = (x.ops.add, x.ops.mul, x.ops.div, x.ops.sqrt);
        quote!((#n, #krate::OpCount { add: #a, mul: #mu, div: #d, sqrt: #s }))
    });
    let type_name = name.to_string();
    quote! {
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
            #inputs
            /// The parameters, in declaration order.
            pub const PARAMETERS: &'static [#krate::ParameterInfo] = &[#(#param_infos),*];
            /// The derived forms as plain text.
            pub const DERIVED_TEXT: &'static str = #text;
            /// The derived forms as LaTeX (an `aligned` environment).
            pub const DERIVED_LATEX: &'static str = #latex;
            /// The generated Rust source of the dynamics, as the tokens print it (unformatted).
            pub const GENERATED_RUST: &'static str = #generated;
            /// Arithmetic operations performed by each generated method.
            pub const OPS: &'static [(&'static str, #krate::OpCount)] = &[#(#ops),*];
        }
    }
}

/// The inherent constants of the inputs (the torques, then the motors): names, docs, units and
/// the links they act on.
fn input_constants(m: &Checked, names: &Names) -> TokenStream {
    let torque_names = names.inputs.iter();
    let torque_docs = m
        .torques
        .iter()
        .map(|t| doc_text(&t.docs))
        .chain(m.motors.iter().map(|t| doc_text(&t.docs)));
    let torque_links = m
        .torques
        .iter()
        .map(|t| t.link)
        .chain(m.motors.iter().map(|t| t.link));
    let input_units = m
        .torques
        .iter()
        .map(|_| "N m")
        .chain(m.motors.iter().map(|_| "V"));
    quote! {
        /// Input names, in the order of the input vector: the torques, then the motors' voltages.
        pub const TORQUES: &'static [&'static str] = &[#(#torque_names),*];
        /// Doc comment of each input, in the order of `TORQUES` (empty when it has none).
        pub const TORQUE_DOCS: &'static [&'static str] = &[#(#torque_docs),*];
        /// The unit of each input, in the order of `TORQUES`: `N m` for a torque, `V` for a motor's voltage.
        pub const INPUT_UNITS: &'static [&'static str] = &[#(#input_units),*];
        /// Index of the link each input (torque or motor) acts on.
        pub const TORQUE_LINKS: &'static [usize] = &[#(#torque_links),*];
    }
}

/// One method of the `Model` trait that the generated type implements by calling its inherent
/// method of the same name: the name, the vector arguments after `&self`, the return type.
pub(crate) struct Forwarded {
    /// The method's name.
    pub name: &'static str,
    /// Its arguments, among `q`, `qd`, `qdd` (length NQ) and `input` (length NU).
    pub args: &'static [&'static str],
    /// Its return type.
    pub ret: Returns,
}

/// What a forwarded method returns.
#[derive(Clone, Copy)]
pub(crate) enum Returns {
    /// `Scalar`.
    Scalar,
    /// An NQ-vector.
    Vector,
    /// An NQ × NQ matrix.
    Matrix,
    /// Two NQ × NQ matrices.
    Matrices,
    /// `Jacobians<Scalar, NQ, NU>`.
    Jacobians,
    /// An NQ × NU matrix.
    InputMatrix,
}

/// The `Model` methods forwarded to the inherent methods.
pub(crate) const FORWARDED: &[Forwarded] = &[
    Forwarded {
        name: "kinetic_energy",
        args: &["q", "qd"],
        ret: Returns::Scalar,
    },
    Forwarded {
        name: "potential_energy",
        args: &["q"],
        ret: Returns::Scalar,
    },
    Forwarded {
        name: "kinetic_gradient",
        args: &["q", "qd"],
        ret: Returns::Vector,
    },
    Forwarded {
        name: "potential_gradient",
        args: &["q"],
        ret: Returns::Vector,
    },
    Forwarded {
        name: "generalized_force",
        args: &["q", "qd", "input"],
        ret: Returns::Vector,
    },
    Forwarded {
        name: "generalized_force_velocity_jacobian",
        args: &["q", "qd", "input"],
        ret: Returns::Matrix,
    },
    Forwarded {
        name: "input_matrix",
        args: &["q"],
        ret: Returns::InputMatrix,
    },
    Forwarded {
        name: "momentum_jacobian",
        args: &["q", "qd"],
        ret: Returns::Matrix,
    },
    Forwarded {
        name: "kinetic_gradient_jacobians",
        args: &["q", "qd"],
        ret: Returns::Matrices,
    },
    Forwarded {
        name: "mass_matrix",
        args: &["q"],
        ret: Returns::Matrix,
    },
    Forwarded {
        name: "residual",
        args: &["q", "qd", "qdd", "input"],
        ret: Returns::Vector,
    },
    Forwarded {
        name: "forward_dynamics",
        args: &["q", "qd", "input"],
        ret: Returns::Vector,
    },
    Forwarded {
        name: "forward_dynamics_jacobians",
        args: &["q", "qd", "input"],
        ret: Returns::Jacobians,
    },
];

impl Forwarded {
    /// The signature's parts: the name, `q: &SVector<…>, …` and the return type, for sizes `nq`
    /// and `nu` (literals or const generics).
    pub(crate) fn signature(
        &self,
        krate: &TokenStream,
        nq: &TokenStream,
        nu: &TokenStream,
    ) -> (proc_macro2::Ident, TokenStream, TokenStream) {
        let na = quote!(#krate::__private::nalgebra);
        let name = format_ident!("{}", self.name);
        let params = self.args.iter().map(|a| {
            let n = format_ident!("{}", a);
            let len = if *a == "input" { nu } else { nq };
            quote!(#n: &#na::SVector<Scalar, #len>)
        });
        let m = quote!(#na::SMatrix<Scalar, #nq, #nq>);
        let ret = match self.ret {
            Returns::Scalar => quote!(Scalar),
            Returns::Vector => quote!(#na::SVector<Scalar, #nq>),
            Returns::Matrix => m,
            Returns::Matrices => quote!((#m, #m)),
            Returns::Jacobians => quote!(#krate::Jacobians<Scalar, #nq, #nu>),
            Returns::InputMatrix => quote!(#na::SMatrix<Scalar, #nq, #nu>),
        };
        (name, quote!(#(#params),*), ret)
    }

    /// True when the method takes the input vector.
    pub(crate) fn takes_input(&self) -> bool {
        self.args.contains(&"input")
    }

    /// True when the signature involves the number of inputs (an input argument or a matrix of
    /// one column per input).
    pub(crate) fn sized_by_inputs(&self) -> bool {
        self.takes_input() || matches!(self.ret, Returns::InputMatrix)
    }
}

/// The `Model` implementation: the constants and the accessors, the rest forwarded.
fn model_impl(sh: &Common) -> TokenStream {
    let Common {
        m,
        krate,
        na,
        nq,
        nu,
        dof,
    } = sh;
    let name = &m.name;
    let get_arms = m.params.iter().enumerate().map(|(i, p)| {
        let n = &p.name;
        quote!(#i => ::core::option::Option::Some(self.#n))
    });
    let set_arms = m.params.iter().enumerate().map(|(i, p)| {
        let n = &p.name;
        quote!(#i => { self.#n = value; true })
    });
    let (nq_t, nu_t) = (quote!(#nq), quote!(#nu));
    let forwarded = FORWARDED.iter().map(|f| {
        let (n, params, ret) = f.signature(krate, &nq_t, &nu_t);
        let args = f.args.iter().map(|a| format_ident!("{}", a));
        quote! {
            #[inline]
            fn #n(&self, #params) -> #ret {
                Self::#n(self, #(#args),*)
            }
        }
    });
    quote! {
        impl<Scalar: #na::RealField + Copy> #krate::Model<#nq, #nu> for #name<Scalar> {
            type Scalar = Scalar;
            const NAME: &'static str = Self::NAME;
            const DESCRIPTION: &'static str = Self::DESCRIPTION;
            const MANIFOLDS: &'static [#krate::Manifold] = Self::MANIFOLDS;
            const DOF: usize = #dof;
            const PARAMETERS: &'static [#krate::ParameterInfo] = Self::PARAMETERS;
            const TORQUES: &'static [&'static str] = Self::TORQUES;
            const INPUT_UNITS: &'static [&'static str] = Self::INPUT_UNITS;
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
            #krate::__private::with_std! {
                fn mass_positions(&self, q: &#na::SVector<Scalar, #nq>) -> #krate::__private::Vec<#na::Vector3<Scalar>> {
                    #krate::__private::Vec::from(Self::positions(self, q))
                }
            }
            #(#forwarded)*
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{pretty, pretty_source, source_text};
    use proc_macro2::TokenStream;
    use quote::{format_ident, quote};

    /// A function of `n` `let`s, with a doc comment.
    fn lets(n: usize) -> TokenStream {
        let ls = (0..n).map(|i| {
            let x = format_ident!("x{i}");
            quote!(let #x: f64 = 1.5 * y + 2.0;)
        });
        quote!(
            /// Doc.
            fn f(y: f64) { #(#ls)* }
        )
    }

    #[test]
    fn the_source_text_is_the_tokens_and_formats_as_the_tokens_do() {
        let t = lets(10);
        let text = source_text(&t);
        assert_eq!(text, t.to_string());
        let back: syn::File = syn::parse_str(&text).expect("the unformatted source parses");
        assert_eq!(quote!(#back).to_string(), text);
        assert_eq!(pretty_source(&text), pretty(&t));
        assert!(pretty_source(&text).contains("/// Doc.\nfn f(y: f64) {\n    let x0: f64"));
    }
}
