//! Straight-line Rust from the shared expression graph.
//!
//! Every output polynomial is built, factored, into one [`Graph`] per function; a node used more
//! than once becomes a `let`, everything else is inlined. The forward dynamics ends with an
//! unrolled LDLᵀ solve of the reduced system, in a fill-reducing order, whose structural zeros
//! are skipped.

use super::names::Names;
use crate::check::Manifold;
use crate::mechanics::Mechanics;
use crate::symbolic::graph::{Graph, Id, Node};
use crate::symbolic::passes::factor;
use crate::symbolic::poly::{Coeff, PMat, Poly, Sym};
use num_traits::{One, Signed, ToPrimitive};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::collections::{BTreeSet, HashMap};

/// Counts of arithmetic operations in a generated function.
#[derive(Clone, Copy, Default, Debug, PartialEq, Eq)]
pub struct Ops {
    /// Additions and subtractions.
    pub add: u32,
    /// Multiplications.
    pub mul: u32,
    /// Divisions.
    pub div: u32,
    /// Square roots.
    pub sqrt: u32,
}

impl Ops {
    fn plus(self, o: Ops) -> Ops {
        Ops {
            add: self.add + o.add,
            mul: self.mul + o.mul,
            div: self.div + o.div,
            sqrt: self.sqrt + o.sqrt,
        }
    }
}

/// Emits the lets and the expressions of one function's outputs.
pub struct Body<'n> {
    g: Graph,
    names: &'n Names,
    uses: HashMap<Id, usize>,
    bound: HashMap<Id, Ident>,
    lets: Vec<TokenStream>,
    next: usize,
    syms: BTreeSet<Sym>,
    consts: std::collections::BTreeMap<Coeff, Ident>,
    /// Operation counts of what has been emitted.
    pub ops: Ops,
}

/// `base * base * …` (`e` factors).
fn power(base: &TokenStream, e: u32) -> TokenStream {
    let mut acc = base.clone();
    for _ in 1..e {
        acc = quote!(#acc * #base);
    }
    acc
}

/// The local name of a constant: `_k2` for 2, `_k1_2` for ½, `_km3` for −3. Every local the
/// emitter introduces starts with `_`, a prefix the checker refuses for the model's own names.
fn const_name(c: &Coeff) -> Ident {
    let sign = if c.is_negative() { "m" } else { "" };
    let a = c.abs();
    if a.is_integer() {
        format_ident!("_k{}{}", sign, a.numer().to_string())
    } else {
        format_ident!(
            "_k{}{}_{}",
            sign,
            a.numer().to_string(),
            a.denom().to_string()
        )
    }
}

impl<'n> Body<'n> {
    /// An empty body.
    pub fn new(names: &'n Names) -> Self {
        Body {
            g: Graph::new(),
            names,
            uses: HashMap::new(),
            bound: HashMap::new(),
            lets: Vec::new(),
            next: 0,
            syms: BTreeSet::new(),
            consts: std::collections::BTreeMap::new(),
            ops: Ops::default(),
        }
    }

    /// A constant, bound once at the top of the function.
    pub fn konst(&mut self, c: &Coeff) -> TokenStream {
        let n = self
            .consts
            .entry(c.clone())
            .or_insert_with(|| const_name(c))
            .clone();
        quote!(#n)
    }

    /// Adds polynomials to the function's graph; returns their roots.
    pub fn roots(&mut self, ps: &[&Poly]) -> Vec<Id> {
        let ids: Vec<Id> = ps.iter().map(|p| factor::build(&mut self.g, p)).collect();
        let mut seen = BTreeSet::new();
        for &id in &ids {
            self.count(id, &mut seen);
            *self.uses.entry(id).or_default() += 1;
        }
        ids
    }

    fn count(&mut self, id: Id, seen: &mut BTreeSet<Id>) {
        if !seen.insert(id) {
            return;
        }
        let ch: Vec<Id> = self.g.node(id).children().to_vec();
        for c in ch {
            *self.uses.entry(c).or_default() += 1;
            self.count(c, seen);
        }
    }

    fn fresh(&mut self) -> Ident {
        let id = format_ident!("_t{}", self.next);
        self.next += 1;
        id
    }

    /// Binds an expression to a new `let`, returning its name.
    pub fn bind(&mut self, e: TokenStream) -> Ident {
        let n = self.fresh();
        self.lets.push(quote!(let #n = #e;));
        n
    }

    /// Binds under a given name.
    pub fn bind_named(&mut self, n: &Ident, e: TokenStream) {
        self.lets.push(quote!(let #n = #e;));
    }

    /// The expression of a root (lets for shared nodes are pushed as a side effect).
    pub fn expr(&mut self, id: Id) -> TokenStream {
        if let Some(n) = self.bound.get(&id) {
            return quote!(#n);
        }
        let node = self.g.node(id).clone();
        let e = match node {
            Node::Num(c) => return self.konst(&c),
            Node::Sym(s) => {
                if self.syms.insert(s) && matches!(s, Sym::Derived(_)) {
                    self.ops.div += 1;
                }
                let n = self.names.rust(s);
                return quote!(#n);
            }
            Node::Pow(b, e) => {
                // The base is a symbol or a bound local, so the power repeats a name only.
                let base = match (self.bound.get(&b).cloned(), self.g.node(b).clone()) {
                    (Some(n), _) => quote!(#n),
                    (None, Node::Sym(s)) => {
                        self.syms.insert(s);
                        let n = self.names.rust(s);
                        quote!(#n)
                    }
                    (None, _) => {
                        let inner = self.expr(b);
                        let n = self.bind(inner);
                        self.bound.insert(b, n.clone());
                        quote!(#n)
                    }
                };
                self.ops.mul += e - 1;
                power(&base, e)
            }
            Node::Mul(ch) => self.product(&ch),
            Node::Add(ch) => self.sum(&ch),
        };
        if self.uses.get(&id).copied().unwrap_or(0) > 1 {
            let n = self.bind(e);
            self.bound.insert(id, n.clone());
            quote!(#n)
        } else {
            e
        }
    }

    /// Splits a product into (sign, |coefficient|, other factors).
    fn split_product(&self, ch: &[Id]) -> (bool, Option<Coeff>, Vec<Id>) {
        let mut neg = false;
        let mut k = None;
        let mut rest = Vec::new();
        for &c in ch {
            match self.g.node(c) {
                Node::Num(v) => {
                    neg = v.is_negative();
                    let a = v.abs();
                    if !a.is_one() {
                        k = Some(a);
                    }
                }
                _ => rest.push(c),
            }
        }
        (neg, k, rest)
    }

    fn product_abs(&mut self, k: Option<Coeff>, rest: &[Id]) -> TokenStream {
        let mut parts: Vec<TokenStream> = Vec::new();
        if let Some(k) = k {
            parts.push(self.konst(&k));
        }
        for &f in rest {
            let e = self.expr(f);
            let e = if matches!(self.g.node(f), Node::Add(_)) && !self.bound.contains_key(&f) {
                quote!((#e))
            } else {
                e
            };
            parts.push(e);
        }
        if parts.is_empty() {
            return self.konst(&Coeff::one());
        }
        self.ops.mul += parts.len() as u32 - 1;
        let mut it = parts.into_iter();
        let first = it.next().unwrap_or_default();
        it.fold(first, |acc, p| quote!(#acc * #p))
    }

    fn product(&mut self, ch: &[Id]) -> TokenStream {
        let (neg, k, rest) = self.split_product(ch);
        let body = self.product_abs(k, &rest);
        if neg {
            quote!(-(#body))
        } else {
            body
        }
    }

    fn sum(&mut self, ch: &[Id]) -> TokenStream {
        let mut pos = Vec::new();
        let mut neg = Vec::new();
        for &c in ch {
            let (is_neg, t) = match self.g.node(c).clone() {
                Node::Mul(m) if !self.bound.contains_key(&c) => {
                    let (n, k, rest) = self.split_product(&m);
                    if n && self.uses.get(&c).copied().unwrap_or(0) <= 1 {
                        (true, self.product_abs(k, &rest))
                    } else {
                        (false, self.expr(c))
                    }
                }
                Node::Num(v) if v.is_negative() => (true, self.konst(&v.abs())),
                _ => (false, self.expr(c)),
            };
            if is_neg {
                neg.push(t);
            } else {
                pos.push(t);
            }
        }
        self.ops.add += (pos.len() + neg.len()).saturating_sub(1) as u32;
        let mut acc = match pos.first() {
            Some(f) => f.clone(),
            None => {
                let first = neg.remove(0);
                quote!(-(#first))
            }
        };
        for p in pos.into_iter().skip(1) {
            acc = quote!(#acc + #p);
        }
        for n in neg {
            acc = quote!(#acc - #n);
        }
        acc
    }

    /// The prologue binding every symbol used, then the lets.
    pub fn finish(mut self, ctx: &Ctx) -> TokenStream {
        // A derived parameter is computed from parameters, bound before it (`Param < Derived`).
        let derived: Vec<Sym> = self
            .syms
            .iter()
            .filter(|s| matches!(s, Sym::Derived(_)))
            .copied()
            .collect();
        for s in derived {
            if let Sym::Derived(i) = s {
                match self.names.derived[i as usize] {
                    crate::check::Derived::Reciprocal(p) => {
                        self.syms.insert(Sym::Param(p as u16));
                    }
                }
            }
        }
        let krate = &ctx.krate;
        let mut pro = Vec::new();
        for s in &self.syms {
            let n = self.names.rust(*s);
            let src = match *s {
                Sym::Param(i) => {
                    let f = format_ident!("{}", self.names.params[i as usize]);
                    quote!(self.#f)
                }
                Sym::Derived(i) => match self.names.derived[i as usize] {
                    crate::check::Derived::Reciprocal(p) => {
                        let p = self.names.rust(Sym::Param(p as u16));
                        quote!(#krate::__private::c::<Scalar>(1.0f64) / #p)
                    }
                },
                Sym::Input(i) => {
                    let i = i as usize;
                    quote!(input[#i])
                }
                Sym::Q(l, k) => {
                    let i = ctx.offsets[l as usize] + k as usize;
                    quote!(q[#i])
                }
                Sym::Qd(l, k) => {
                    let i = ctx.offsets[l as usize] + k as usize;
                    quote!(qd[#i])
                }
                Sym::Qdd(l, k) => {
                    let i = ctx.offsets[l as usize] + k as usize;
                    quote!(qdd[#i])
                }
            };
            pro.push(quote!(let #n = #src;));
        }
        let lets = self.lets;
        let consts = self.consts.iter().map(|(v, n)| match v.to_f64() {
            Some(f) if f.is_finite() => {
                let l = proc_macro2::Literal::f64_suffixed(f);
                quote!(let #n: Scalar = #krate::__private::c(#l);)
            }
            // Coefficients are checked to fit `f64` before emission; should a derived constant
            // still not fit, the generated code says so instead of the emitter panicking.
            _ => quote!(let #n: Scalar = ::core::compile_error!(
                "a constant of the derived equations is outside the range of `f64`; rescale the model's numbers"
            );),
        });
        quote! {
            #(#consts)*
            #(#pro)*
            #(#lets)*
        }
    }
}

/// What every function needs to know about the model.
pub struct Ctx {
    /// Path of the runtime crate.
    pub krate: TokenStream,
    /// Offset of each link in the ambient vector.
    pub offsets: Vec<usize>,
    /// Ambient dimension.
    pub nq: usize,
}

/// An emitted method with its operation count.
pub struct Method {
    /// The method's name.
    pub name: String,
    /// Its tokens.
    pub tokens: TokenStream,
    /// Its operation count.
    pub ops: Ops,
}

fn na(ctx: &Ctx) -> TokenStream {
    let k = &ctx.krate;
    quote!(#k::__private::nalgebra)
}

fn vec_ty(ctx: &Ctx, n: usize) -> TokenStream {
    let na = na(ctx);
    quote!(#na::SVector<Scalar, #n>)
}

fn mat_ty(ctx: &Ctx, r: usize, c: usize) -> TokenStream {
    let na = na(ctx);
    quote!(#na::SMatrix<Scalar, #r, #c>)
}

fn from_entries(ctx: &Ctx, r: usize, c: usize, entries: Vec<TokenStream>) -> TokenStream {
    let ty = mat_ty(ctx, r, c);
    quote!(<#ty>::from_row_slice(&[#(#entries),*]))
}

/// Emits a function returning a matrix of polynomials.
fn matrix_fn(
    ctx: &Ctx,
    names: &Names,
    doc: &str,
    name: &str,
    args: TokenStream,
    m: &PMat,
) -> Method {
    let doc = format!(" {doc}");
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = m.data.iter().collect();
    let roots = b.roots(&refs);
    let entries: Vec<TokenStream> = roots.into_iter().map(|r| b.expr(r)).collect();
    let ops = b.ops;
    let ret = from_entries(ctx, m.rows, m.cols, entries);
    let body = b.finish(ctx);
    let ty = mat_ty(ctx, m.rows, m.cols);
    let ident = format_ident!("{}", name);
    Method {
        name: name.to_string(),
        tokens: quote! {
            #[doc = #doc]
            #[inline]
            #[must_use]
            pub fn #ident(&self, #args) -> #ty {
                #body
                #ret
            }
        },
        ops,
    }
}

/// Emits a function returning a tuple of matrices of polynomials, built in one graph so that
/// they share subexpressions.
fn matrices_fn(
    ctx: &Ctx,
    names: &Names,
    doc: &str,
    name: &str,
    args: TokenStream,
    ms: &[&PMat],
) -> Method {
    let doc = format!(" {doc}");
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
    let ops = b.ops;
    let body = b.finish(ctx);
    let ident = format_ident!("{}", name);
    Method {
        name: name.to_string(),
        tokens: quote! {
            #[doc = #doc]
            #[inline]
            #[must_use]
            pub fn #ident(&self, #args) -> (#(#tys),*) {
                #body
                (#(#rets),*)
            }
        },
        ops,
    }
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

fn scalar_fn(
    ctx: &Ctx,
    names: &Names,
    doc: &str,
    name: &str,
    args: TokenStream,
    p: &Poly,
) -> Method {
    let doc = format!(" {doc}");
    let mut b = Body::new(names);
    let roots = b.roots(&[p]);
    let e = b.expr(roots[0]);
    let ops = b.ops;
    let body = b.finish(ctx);
    let ident = format_ident!("{}", name);
    Method {
        name: name.to_string(),
        tokens: quote! {
            #[doc = #doc]
            #[inline]
            #[must_use]
            pub fn #ident(&self, #args) -> Scalar {
                #body
                #e
            }
        },
        ops,
    }
}

fn stack(ms: &[PMat]) -> PMat {
    PMat::column(ms.iter().flat_map(|m| m.data.iter().cloned()).collect())
}

/// All methods of the generated `impl`.
pub fn methods(ctx: &Ctx, names: &Names, mech: &Mechanics) -> Vec<Method> {
    let nq = ctx.nq;
    let vq = vec_ty(ctx, nq);
    let nu = names.inputs.len();
    let vu = vec_ty(ctx, nu);
    let nl = mech.links.len();
    let mut out = Vec::new();

    // Positions.
    {
        let mut b = Body::new(names);
        let refs: Vec<&Poly> = mech.positions.iter().flat_map(|x| x.data.iter()).collect();
        let roots = b.roots(&refs);
        let na = na(ctx);
        let mut vecs = Vec::new();
        for chunk in roots.chunks(3) {
            let es: Vec<TokenStream> = chunk.iter().map(|&r| b.expr(r)).collect();
            vecs.push(quote!(#na::Vector3::new(#(#es),*)));
        }
        let ops = b.ops;
        let body = b.finish(ctx);
        let n = mech.positions.len();
        out.push(Method {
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
        });
    }
    out.push(scalar_fn(
        ctx,
        names,
        "Kinetic energy `T(q, q̇) = ½ Σ_a m_a |ẋ_a|²`.",
        "kinetic_energy",
        quote!(q: &#vq, qd: &#vq),
        &mech.kinetic,
    ));
    out.push(scalar_fn(
        ctx,
        names,
        "Potential energy `U(q) = Σ_a m_a g e3ᵀ x_a`.",
        "potential_energy",
        quote!(q: &#vq),
        &mech.potential,
    ));
    for i in 0..nl {
        for j in i..nl {
            out.push(matrix_fn(
                ctx,
                names,
                &format!(
                    "Mass block `m_{}{}(q)`: `T = ½ Σ_i q̇_iᵀ m_ii q̇_i + Σ_{{i<j}} q̇_iᵀ m_ij q̇_j`.",
                    i + 1,
                    j + 1
                ),
                &format!("mass_block_{}_{}", i + 1, j + 1),
                quote!(q: &#vq),
                &mech.mass_blocks[i][j],
            ));
        }
    }
    {
        let mut full = PMat::zeros(nq, nq);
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
        out.push(matrix_fn(
            ctx,
            names,
            "The ambient mass matrix, assembled from the blocks `m_ij` (symmetric): `T = ½ q̇ᵀ M(q) q̇`.",
            "mass_matrix",
            quote!(q: &#vq),
            &full,
        ));
    }
    for i in 0..nl {
        out.push(matrix_fn(
            ctx,
            names,
            &format!(
                "`F_{0}(q, q̇) = Σ_j ṁ_{0}j q̇_j − ∂T/∂q_{0}`, quadratic in the velocities.",
                i + 1
            ),
            &format!("f_term_{}", i + 1),
            quote!(q: &#vq, qd: &#vq),
            &mech.f_terms[i],
        ));
    }
    out.push(matrix_fn(
        ctx,
        names,
        "Gradient `∂U/∂q` of the potential, link by link.",
        "potential_gradient",
        quote!(q: &#vq),
        &stack(&mech.grad_u),
    ));
    out.push(matrix_fn(
        ctx,
        names,
        "Gradient `∂T/∂q` of the kinetic energy `T = ½ Σ_ij q̇_iᵀ m_ij(q) q̇_j` at fixed `q̇`, link by link.",
        "kinetic_gradient",
        quote!(q: &#vq, qd: &#vq),
        &stack(&mech.grad_t),
    ));
    {
        // Derivatives of the emitted `mass_matrix` and `kinetic_gradient` (exact derivatives of
        // the polynomials those methods evaluate), for implicit integrators.
        let qs: Vec<Sym> = mech
            .links
            .iter()
            .flat_map(|l| l.q.iter().copied())
            .collect();
        let qds: Vec<Sym> = mech
            .links
            .iter()
            .flat_map(|l| l.qd.iter().copied())
            .collect();
        let mut full = PMat::zeros(nq, nq);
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
        let momentum = full.mul(&PMat::column(qds.iter().map(|&s| Poly::sym(s)).collect()));
        out.push(matrix_fn(
            ctx,
            names,
            "`∂(M(q) q̇)/∂q` at fixed `q̇`: the derivative of the momentum of `mass_matrix` (row i is component i of `M q̇`).",
            "momentum_jacobian",
            quote!(q: &#vq, qd: &#vq),
            &jacobian_of(&momentum, &qs),
        ));
        let k = stack(&mech.grad_t);
        out.push(matrices_fn(
            ctx,
            names,
            "`(∂K/∂q, ∂K/∂q̇)` of `K(q, q̇) = kinetic_gradient(q, q̇)` (row i is component i of `K`).",
            "kinetic_gradient_jacobians",
            quote!(q: &#vq, qd: &#vq),
            &[&jacobian_of(&k, &qs), &jacobian_of(&k, &qds)],
        ));
    }
    {
        // The velocity derivative of the generalized force (friction and back-EMF), for the
        // implicit integrators whose forcing is evaluated at a velocity that depends on the step.
        let qds: Vec<Sym> = mech
            .links
            .iter()
            .flat_map(|l| l.qd.iter().copied())
            .collect();
        out.push(matrix_fn(
            ctx,
            names,
            "`∂τ/∂q̇` of `τ(q, q̇, u) = generalized_force(q, q̇, u)` (row i is component i of `τ`): the velocity feedback of joint friction and of the motors' back-EMF (zero without them).",
            "generalized_force_velocity_jacobian",
            quote!(q: &#vq, qd: &#vq, input: &#vu),
            &jacobian_of(&stack(&mech.tau), &qds),
        ));
    }
    out.push(matrix_fn(
        ctx,
        names,
        "Non-conservative generalized force `τ(q, q̇, u)`: torques (`u S q_i`), motors (`kt (V − km ω_i) / Rm · S q_i`) and joint friction (`−b ω_i S q_i` on S¹, `−b q̇_i` on S²), `ω_i = (S q_i)ᵀ q̇_i`.",
        "generalized_force",
        quote!(q: &#vq, qd: &#vq, input: &#vu),
        &stack(&mech.tau),
    ));
    out.push(residual(ctx, names, mech));
    out.push(forward(ctx, names, mech));
    out.push(jacobians(ctx, names, mech));
    out
}

fn residual(ctx: &Ctx, names: &Names, mech: &Mechanics) -> Method {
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
    let mut ops = b.ops;
    for (l, link) in mech.links.iter().enumerate() {
        let off = ctx.offsets[l];
        let q: Vec<Ident> = link.q.iter().map(|&s| names.rust(s)).collect();
        for &s in link.q.iter().chain(&link.qd) {
            b.syms.insert(s);
        }
        for k in 0..link.q.len() {
            b.syms.insert(Sym::Qdd(l as u16, k as u8));
        }
        let qd: Vec<Ident> = link.qd.iter().map(|&s| names.rust(s)).collect();
        let qdd: Vec<Ident> = (0..link.q.len())
            .map(|k| names.rust(Sym::Qdd(l as u16, k as u8)))
            .collect();
        let e: Vec<&Ident> = (0..link.q.len()).map(|k| &ei[off + k]).collect();
        let dn = format_ident!("_n{}", l);
        let cn = format_ident!("_s{}", l);
        let n = link.q.len() as u32;
        ops = ops.plus(Ops {
            add: 3 * (n - 1) + 1 + 2 * n,
            mul: 3 * n + 2 * n,
            div: 0,
            sqrt: 0,
        });
        b.lets.push(quote!(let #dn = #(#q * #e)+*;));
        b.lets
            .push(quote!(let #cn = #(#q * #qdd)+* + #(#qd * #qd)+*;));
        for k in 0..link.q.len() {
            let (qk, ek) = (&q[k], e[k]);
            outs.push(quote!(#ek - #qk * #dn + #qk * #cn));
        }
    }
    let body = b.finish(ctx);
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

/// A fill-reducing elimination order for the LDLᵀ factorisation of a symmetric matrix whose
/// structural zeros are known (`a[i][j]` for `j ≤ i`, `None` when zero): greedy minimum degree
/// on the graph of its nonzeros, with ties broken by the lower index, so a dense matrix keeps
/// its natural order. Eliminating a node joins its remaining neighbours (the fill); nodes whose
/// neighbours are few go first, e.g. the diagonal block of a spherical link coupled only to
/// one other link.
fn elimination_order(a: &[Vec<Option<TokenStream>>]) -> Vec<usize> {
    let n = a.len();
    let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for i in 0..n {
        for j in 0..i {
            if a[i][j].is_some() {
                adj[i].insert(j);
                adj[j].insert(i);
            }
        }
    }
    let mut left: BTreeSet<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(&p) = left.iter().min_by_key(|&&i| (adj[i].len(), i)) {
        left.remove(&p);
        order.push(p);
        let nb: Vec<usize> = adj[p].iter().copied().collect();
        for &x in &nb {
            adj[x].remove(&p);
            for &y in &nb {
                if x != y {
                    adj[x].insert(y);
                }
            }
        }
    }
    order
}

/// `base − s₁ − s₂ − …` (or `−(s₁) − …` without a base); `None` when there is nothing.
fn sum_into(
    base: Option<TokenStream>,
    subs: Vec<TokenStream>,
    ops: &mut Ops,
) -> Option<TokenStream> {
    let mut acc = base;
    for s in subs {
        ops.add += 1;
        acc = Some(match acc {
            Some(a) => quote!(#a - #s),
            None => quote!(-(#s)),
        });
    }
    acc
}

/// A signed sum of terms (`true` = subtracted); `None` when there are none.
fn signed_sum(terms: Vec<(bool, TokenStream)>, ops: &mut Ops) -> Option<TokenStream> {
    let (pos, neg): (Vec<_>, Vec<_>) = terms.into_iter().partition(|(n, _)| !n);
    let mut it = pos.into_iter().map(|(_, t)| t);
    let base = it.next();
    let mut acc = base;
    for p in it {
        ops.add += 1;
        acc = acc.map(|a| quote!(#a + #p));
    }
    sum_into(acc, neg.into_iter().map(|(_, t)| t).collect(), ops)
}

/// The reduced system `A w = c` of a function, bound as locals: the lower triangle of `A`
/// (`None` at structural zeros), `c`, and each link's `|q̇_i|²`.
struct System {
    a: Vec<Vec<Option<TokenStream>>>,
    c: Vec<Option<TokenStream>>,
    speeds: Vec<Ident>,
}

/// Puts `A`, `c`, `|q̇_i|²` and the `extra` polynomials into the body's one graph (so that they
/// share subexpressions), binds `A`, `c` and the speeds, and returns the roots of `extra`
/// (emitted later by the caller, where it needs them).
fn bind_system(b: &mut Body, mech: &Mechanics, extra: &[&Poly]) -> (System, Vec<Id>) {
    let r = &mech.reduced;
    let n = r.a.rows;
    let mut polys: Vec<&Poly> = Vec::new();
    let mut index = Vec::new();
    for i in 0..n {
        for j in 0..=i {
            if !r.a.at(i, j).is_zero() {
                index.push((i, j));
                polys.push(r.a.at(i, j));
            }
        }
    }
    let nz_a = polys.len();
    for i in 0..n {
        polys.push(r.c.at(i, 0));
    }
    // |q̇_i|², in the same graph as A and c so that a copy inside c is computed once.
    let speeds: Vec<Poly> = mech
        .links
        .iter()
        .map(|link| {
            link.qd
                .iter()
                .fold(Poly::zero(), |acc, &s| acc.add(&Poly::sym(s).pow(2)))
        })
        .collect();
    let nz_c = polys.len();
    polys.extend(speeds.iter());
    let nz_v = polys.len();
    polys.extend(extra.iter().copied());
    let roots = b.roots(&polys);
    let mut a: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
    for (k, &(i, j)) in index.iter().enumerate() {
        let e = b.expr(roots[k]);
        let nm = format_ident!("_a{}_{}", i, j);
        b.bind_named(&nm, e);
        a[i][j] = Some(quote!(#nm));
    }
    let mut c: Vec<Option<TokenStream>> = Vec::new();
    for i in 0..n {
        if r.c.at(i, 0).is_zero() {
            c.push(None);
            continue;
        }
        let e = b.expr(roots[nz_a + i]);
        let nm = format_ident!("_c{}", i);
        b.bind_named(&nm, e);
        c.push(Some(quote!(#nm)));
    }
    let speeds: Vec<Ident> = (0..mech.links.len())
        .map(|li| {
            let e = b.expr(roots[nz_c + li]);
            let nm = format_ident!("_v{}", li);
            b.bind_named(&nm, e);
            nm
        })
        .collect();
    (System { a, c, speeds }, roots[nz_v..].to_vec())
}

/// An unrolled LDLᵀ factorisation `P A Pᵀ = L D Lᵀ` bound in a body, in a fill-reducing
/// elimination order `P` (see [`elimination_order`]), whose structural zeros are skipped.
struct Ldl {
    order: Vec<usize>,
    /// `l[i][j]` (`i > j`, permuted indices), `None` at structural zeros.
    l: Vec<Vec<Option<TokenStream>>>,
    /// `1 / d_j`.
    inv_d: Vec<TokenStream>,
}

impl Ldl {
    /// Factorises the matrix whose lower triangle is `a` (`a[i][j]`, `j ≤ i`).
    fn factorise(b: &mut Body, a: &[Vec<Option<TokenStream>>], ops: &mut Ops) -> Ldl {
        let n = a.len();
        let order = elimination_order(a);
        let at = |i: usize, j: usize| {
            let (r, c) = (order[i].max(order[j]), order[i].min(order[j]));
            a[r][c].clone()
        };
        // l[i][j] (i > j), e[i][j] = l[i][j] d[j], d[j], inv_d[j].
        let mut l: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
        let mut e: Vec<Vec<Option<TokenStream>>> = vec![vec![None; n]; n];
        let mut inv_d: Vec<TokenStream> = Vec::new();
        for j in 0..n {
            // d_j = a_jj − Σ_k l_jk e_jk
            let mut subs = Vec::new();
            for k in 0..j {
                if let (Some(ljk), Some(ejk)) = (&l[j][k], &e[j][k]) {
                    ops.mul += 1;
                    subs.push(quote!(#ljk * #ejk));
                }
            }
            let dj = sum_into(at(j, j), subs, ops)
                .unwrap_or_else(|| b.konst(&Coeff::from_integer(0.into())));
            let dn = format_ident!("_d{}", j);
            b.bind_named(&dn, dj);
            let idn = format_ident!("_inv_d{}", j);
            ops.div += 1;
            let one = b.konst(&Coeff::one());
            b.bind_named(&idn, quote!(#one / #dn));
            inv_d.push(quote!(#idn));
            for i in j + 1..n {
                // e_ij = a_ij − Σ_k l_ik e_jk, l_ij = e_ij / d_j
                let mut subs = Vec::new();
                for k in 0..j {
                    if let (Some(lik), Some(ejk)) = (&l[i][k], &e[j][k]) {
                        ops.mul += 1;
                        subs.push(quote!(#lik * #ejk));
                    }
                }
                let base = at(i, j);
                let plain = subs.is_empty();
                if let Some(num) = sum_into(base, subs, ops) {
                    let eij = if plain {
                        num
                    } else {
                        let nm = format_ident!("_e{}_{}", i, j);
                        b.bind_named(&nm, num);
                        quote!(#nm)
                    };
                    let nm = format_ident!("_l{}_{}", i, j);
                    let idj = &inv_d[j];
                    ops.mul += 1;
                    b.bind_named(&nm, quote!(#eij * #idj));
                    l[i][j] = Some(quote!(#nm));
                    e[i][j] = Some(eij);
                }
            }
        }
        Ldl { order, l, inv_d }
    }

    /// Solves `A x = rhs` (`None` entries are structural zeros) by forward substitution
    /// `L y = P rhs`, `z = y / d`, back substitution `Lᵀ v = z`, `x = Pᵀ v`. The intermediate
    /// and result locals are named `_<y>i` and `_<x>i`; the result is in the original order,
    /// `None` where it is structurally zero.
    fn solve(
        &self,
        b: &mut Body,
        rhs: &[Option<TokenStream>],
        (y_name, x_name): (&str, &str),
        ops: &mut Ops,
    ) -> Vec<Option<TokenStream>> {
        let n = rhs.len();
        let (order, l) = (&self.order, &self.l);
        let mut y: Vec<Option<TokenStream>> = Vec::new();
        for i in 0..n {
            let mut subs = Vec::new();
            for (k, yk) in y.iter().enumerate().take(i) {
                if let (Some(lik), Some(yk)) = (&l[i][k], yk) {
                    ops.mul += 1;
                    subs.push(quote!(#lik * #yk));
                }
            }
            let v = sum_into(rhs[order[i]].clone(), subs, ops).map(|e| {
                let nm = format_ident!("_{}{}", y_name, i);
                b.bind_named(&nm, e);
                quote!(#nm)
            });
            y.push(v);
        }
        let mut x: Vec<Option<TokenStream>> = vec![None; n];
        let mut v: Vec<Option<TokenStream>> = vec![None; n];
        for i in (0..n).rev() {
            let mut subs = Vec::new();
            for k in i + 1..n {
                if let (Some(lki), Some(vk)) = (&l[k][i], &v[k]) {
                    ops.mul += 1;
                    subs.push(quote!(#lki * #vk));
                }
            }
            let z = y[i].clone().map(|yi| {
                let idi = &self.inv_d[i];
                ops.mul += 1;
                quote!(#yi * #idi)
            });
            v[i] = sum_into(z, subs, ops).map(|e| {
                let nm = format_ident!("_{}{}", x_name, order[i]);
                b.bind_named(&nm, e);
                quote!(#nm)
            });
            x[order[i]] = v[i].clone();
        }
        x
    }
}

/// `B_i w` for one link: `w S q` on S¹ (one unknown), `w × q` on S² (three); `None` for
/// structurally zero components.
fn tangent_map(
    manifold: Manifold,
    q: &[Ident],
    w: &[Option<TokenStream>],
    ops: &mut Ops,
) -> Vec<Option<TokenStream>> {
    match manifold {
        Manifold::S1 => {
            let (q1, q2) = (&q[0], &q[1]);
            match &w[0] {
                None => vec![None, None],
                Some(w0) => {
                    ops.mul += 2;
                    vec![Some(quote!(-(#w0 * #q2))), Some(quote!(#w0 * #q1))]
                }
            }
        }
        Manifold::S2 => {
            // (w × q)_k = w_a q_b − w_b q_a for (k, a, b) cyclic.
            let cross = |a: usize, bb: usize, ops: &mut Ops| -> Option<TokenStream> {
                let (qa, qb) = (&q[bb], &q[a]);
                let t1 = w[a].as_ref().map(|wa| quote!(#wa * #qa));
                let t2 = w[bb].as_ref().map(|wb| quote!(#wb * #qb));
                match (t1, t2) {
                    (Some(x), Some(y)) => {
                        ops.mul += 2;
                        ops.add += 1;
                        Some(quote!(#x - #y))
                    }
                    (Some(x), None) => {
                        ops.mul += 1;
                        Some(x)
                    }
                    (None, Some(y)) => {
                        ops.mul += 1;
                        Some(quote!(-(#y)))
                    }
                    (None, None) => None,
                }
            };
            vec![cross(1, 2, ops), cross(2, 0, ops), cross(0, 1, ops)]
        }
    }
}

/// Offsets of each link's block in the reduced unknowns `w`.
fn reduced_offsets(mech: &Mechanics) -> Vec<usize> {
    mech.reduced
        .sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect()
}

/// The link components' local names, and registers them (and the velocities) as used.
fn link_idents(b: &mut Body, names: &Names, mech: &Mechanics) -> Vec<(Vec<Ident>, Vec<Ident>)> {
    mech.links
        .iter()
        .map(|link| {
            for &s in link.q.iter().chain(&link.qd) {
                b.syms.insert(s);
            }
            (
                link.q.iter().map(|&s| names.rust(s)).collect(),
                link.qd.iter().map(|&s| names.rust(s)).collect(),
            )
        })
        .collect()
}

/// `q̈_i = B_i w_i − |q̇_i|² q_i` for every link, in ambient order.
fn accelerations(
    b: &mut Body,
    mech: &Mechanics,
    ids: &[(Vec<Ident>, Vec<Ident>)],
    speeds: &[Ident],
    w: &[Option<TokenStream>],
    ops: &mut Ops,
) -> Vec<TokenStream> {
    let woff = reduced_offsets(mech);
    let mut outs = Vec::new();
    for (li, (q, _)) in ids.iter().enumerate() {
        let v2 = &speeds[li];
        let zero = b.konst(&Coeff::from_integer(0.into()));
        let size = mech.reduced.sizes[li];
        let tangent = tangent_map(mech.manifolds[li], q, &w[woff[li]..woff[li] + size], ops);
        for (k, t) in tangent.into_iter().enumerate() {
            let qk = &q[k];
            ops.mul += 1;
            outs.push(match t {
                Some(t) => {
                    ops.add += 1;
                    quote!(#t - #v2 * #qk)
                }
                None => quote!(#zero - #v2 * #qk),
            });
        }
    }
    outs
}

fn forward(ctx: &Ctx, names: &Names, mech: &Mechanics) -> Method {
    let vq = vec_ty(ctx, ctx.nq);
    let vu = vec_ty(ctx, names.inputs.len());
    let mut b = Body::new(names);
    let (sys, _) = bind_system(&mut b, mech, &[]);
    let mut ops = Ops::default();
    let ldl = Ldl::factorise(&mut b, &sys.a, &mut ops);
    let w = ldl.solve(&mut b, &sys.c, ("y", "w"), &mut ops);
    let ids = link_idents(&mut b, names, mech);
    let outs = accelerations(&mut b, mech, &ids, &sys.speeds, &w, &mut ops);
    let ops = ops.plus(b.ops);
    let body = b.finish(ctx);
    let ret = from_entries(ctx, ctx.nq, 1, outs);
    Method {
        name: "forward_dynamics".into(),
        tokens: quote! {
            /// Forward dynamics `q̈ = f(q, q̇, u)`, valid at every point of the manifold.
            ///
            /// Each link's acceleration is `q̈_i = B_i w_i − |q̇_i|² q_i` (`B_i w = w S q_i` on S¹,
            /// `w × q_i` on S²); the tangential unknowns `w` solve the symmetric positive
            /// definite system `A(q) w = c(q, q̇, u)` by an unrolled LDLᵀ factorisation.
            #[inline]
            #[must_use]
            pub fn forward_dynamics(&self, q: &#vq, qd: &#vq, input: &#vu) -> #vq {
                #body
                #ret
            }
        },
        ops,
    }
}

/// One variable the Jacobians differentiate by: a symbol, the tag of its locals, and where its
/// column is (`Q`/`Qd`: ambient index; `Input`: input index).
struct Var {
    sym: Sym,
    tag: String,
    col: usize,
}

/// The Jacobians of the forward dynamics, from the same reduced system: with `A w = c`,
/// `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` reuses the factorisation of `A` (one more substitution per
/// variable), and `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x − ∂(|q̇_i|² q_i)/∂x`. The polynomials
/// `∂A/∂q_k`, `∂c/∂x` are exact derivatives of the emitted `A` and `c`, built into the same
/// graph; structural zeros are skipped.
fn jacobians(ctx: &Ctx, names: &Names, mech: &Mechanics) -> Method {
    let nq = ctx.nq;
    let nu = names.inputs.len();
    let vq = vec_ty(ctx, nq);
    let vu = vec_ty(ctx, nu);
    let r = &mech.reduced;
    let n = r.a.rows;
    let mut vars: Vec<Var> = Vec::new();
    for (l, link) in mech.links.iter().enumerate() {
        for (k, &s) in link.q.iter().enumerate() {
            let col = ctx.offsets[l] + k;
            vars.push(Var {
                sym: s,
                tag: format!("q{col}_"),
                col,
            });
        }
    }
    for (l, link) in mech.links.iter().enumerate() {
        for (k, &s) in link.qd.iter().enumerate() {
            let col = ctx.offsets[l] + k;
            vars.push(Var {
                sym: s,
                tag: format!("qd{col}_"),
                col,
            });
        }
    }
    for k in 0..nu {
        vars.push(Var {
            sym: Sym::Input(k as u16),
            tag: format!("u{k}_"),
            col: k,
        });
    }
    // Per variable: the nonzero ∂c_i/∂x and ∂a_ij/∂x (j ≤ i), with their place in `extra`.
    let mut dpolys: Vec<Poly> = Vec::new();
    let mut dc: Vec<Vec<Option<usize>>> = Vec::new();
    let mut da: Vec<Vec<(usize, usize, usize)>> = Vec::new();
    for v in &vars {
        let mut dci = Vec::with_capacity(n);
        for i in 0..n {
            let d = r.c.at(i, 0).diff(v.sym);
            dci.push((!d.is_zero()).then(|| {
                dpolys.push(d);
                dpolys.len() - 1
            }));
        }
        let mut dai = Vec::new();
        for i in 0..n {
            for j in 0..=i {
                let d = r.a.at(i, j).diff(v.sym);
                if !d.is_zero() {
                    dpolys.push(d);
                    dai.push((i, j, dpolys.len() - 1));
                }
            }
        }
        dc.push(dci);
        da.push(dai);
    }
    let mut b = Body::new(names);
    let refs: Vec<&Poly> = dpolys.iter().collect();
    let (sys, droots) = bind_system(&mut b, mech, &refs);
    let mut ops = Ops::default();
    let ldl = Ldl::factorise(&mut b, &sys.a, &mut ops);
    let w = ldl.solve(&mut b, &sys.c, ("y", "w"), &mut ops);
    let ids = link_idents(&mut b, names, mech);
    let qdd = accelerations(&mut b, mech, &ids, &sys.speeds, &w, &mut ops);
    let woff = reduced_offsets(mech);
    // Link of each ambient coordinate, and its component.
    let mut owner = Vec::with_capacity(nq);
    for (l, link) in mech.links.iter().enumerate() {
        for k in 0..link.q.len() {
            owner.push((l, k));
        }
    }
    let zero = b.konst(&Coeff::from_integer(0.into()));
    let two = b.konst(&Coeff::from_integer(2.into()));
    let mut jq: Vec<Vec<Option<TokenStream>>> = vec![vec![None; nq]; nq];
    let mut jqd: Vec<Vec<Option<TokenStream>>> = vec![vec![None; nq]; nq];
    let mut ju: Vec<Vec<Option<TokenStream>>> = vec![vec![None; nu]; nq];
    // Structural pattern of each variable's right-hand side, and how many variables have a
    // right-hand side with the single nonzero entry j.
    let mut single = vec![0usize; n];
    for vi in 0..vars.len() {
        let mut nz: Vec<bool> = dc[vi].iter().map(Option::is_some).collect();
        for &(i, j, _) in &da[vi] {
            nz[i] |= w[j].is_some();
            if i != j {
                nz[j] |= w[i].is_some();
            }
        }
        if let [j] = (0..n).filter(|&i| nz[i]).collect::<Vec<_>>().as_slice() {
            single[*j] += 1;
        }
    }
    let mut unit: Vec<Option<Vec<Option<TokenStream>>>> = vec![None; n];
    for (vi, v) in vars.iter().enumerate() {
        // rhs_i = ∂c_i/∂x − Σ_j ∂a_ij/∂x w_j.
        let mut rhs: Vec<Option<TokenStream>> = Vec::with_capacity(n);
        let mut dc_names: Vec<Option<TokenStream>> = Vec::with_capacity(n);
        for (i, slot) in dc[vi].iter().enumerate() {
            dc_names.push(slot.map(|k| {
                let e = b.expr(droots[k]);
                // A constant is already a local (`_k1`); anything else gets a name.
                if dpolys[k].terms().all(|(m, _)| m.total_degree() == 0) {
                    return e;
                }
                let nm = format_ident!("_dc{}_{}", i, v.tag.trim_end_matches('_'));
                b.bind_named(&nm, e);
                quote!(#nm)
            }));
        }
        let mut subs: Vec<Vec<TokenStream>> = vec![Vec::new(); n];
        for &(i, j, k) in &da[vi] {
            let e = b.expr(droots[k]);
            let nm = format_ident!("_da{}_{}_{}", i, j, v.tag.trim_end_matches('_'));
            b.bind_named(&nm, e);
            if let Some(wj) = &w[j] {
                ops.mul += 1;
                subs[i].push(quote!(#nm * #wj));
            }
            if i != j {
                if let Some(wi) = &w[i] {
                    ops.mul += 1;
                    subs[j].push(quote!(#nm * #wi));
                }
            }
        }
        // Entries that are exactly 1 (an input entering `c` linearly with unit coefficient).
        let one: Vec<bool> = (0..n)
            .map(|i| subs[i].is_empty() && dc[vi][i].is_some_and(|k| dpolys[k] == Poly::int(1)))
            .collect();
        for (i, s) in subs.into_iter().enumerate() {
            rhs.push(sum_into(dc_names[i].clone(), s, &mut ops));
        }
        // B ∂w/∂x in ambient rows: by a solve of its own, or, when the right-hand side has one
        // entry r_j and other variables share that pattern, as r_j B A⁻¹ e_j.
        let nonzero: Vec<usize> = (0..n).filter(|&i| rhs[i].is_some()).collect();
        let bdw: Vec<Option<TokenStream>> = match nonzero.as_slice() {
            [] => vec![None; nq],
            &[j] if single[j] >= 2 => {
                if unit[j].is_none() {
                    let mut e = vec![None; n];
                    e[j] = Some(b.konst(&Coeff::one()));
                    let z = ldl.solve(
                        &mut b,
                        &e,
                        (&format!("yz{j}_"), &format!("z{j}_")),
                        &mut ops,
                    );
                    let mut bz = Vec::with_capacity(nq);
                    for (li, (q, _)) in ids.iter().enumerate() {
                        let size = r.sizes[li];
                        let t = tangent_map(
                            mech.manifolds[li],
                            q,
                            &z[woff[li]..woff[li] + size],
                            &mut ops,
                        );
                        for (k, t) in t.into_iter().enumerate() {
                            bz.push(t.map(|t| {
                                let nm = format_ident!("_bz{}_{}", j, ctx.offsets[li] + k);
                                b.bind_named(&nm, t);
                                quote!(#nm)
                            }));
                        }
                    }
                    unit[j] = Some(bz);
                }
                let bz = unit[j].as_deref().unwrap_or(&[]);
                if one[j] {
                    bz.to_vec()
                } else {
                    let rj = rhs[j].clone().map(|e| {
                        let nm = format_ident!("_r{}", v.tag.trim_end_matches('_'));
                        b.bind_named(&nm, e);
                        quote!(#nm)
                    });
                    bz.iter()
                        .map(|t| match (t, &rj) {
                            (Some(t), Some(rj)) => {
                                ops.mul += 1;
                                Some(quote!(#rj * #t))
                            }
                            _ => None,
                        })
                        .collect()
                }
            }
            _ => {
                let y = format!("y{}", v.tag);
                let x = format!("w{}", v.tag);
                let dw = ldl.solve(&mut b, &rhs, (&y, &x), &mut ops);
                let mut out = Vec::with_capacity(nq);
                for (li, (q, _)) in ids.iter().enumerate() {
                    let size = r.sizes[li];
                    out.extend(tangent_map(
                        mech.manifolds[li],
                        q,
                        &dw[woff[li]..woff[li] + size],
                        &mut ops,
                    ));
                }
                out
            }
        };
        // ∂q̈/∂x, row by row.
        for (li, (q, qdn)) in ids.iter().enumerate() {
            for k in 0..q.len() {
                let t = bdw[ctx.offsets[li] + k].clone();
                let row = ctx.offsets[li] + k;
                let mut terms: Vec<(bool, TokenStream)> =
                    t.into_iter().map(|t| (false, t)).collect();
                match v.sym {
                    Sym::Q(l, m) if l as usize == li => {
                        let m = m as usize;
                        // ∂(B_i w_i)/∂q_im, component k.
                        match mech.manifolds[li] {
                            Manifold::S1 => {
                                if let Some(w0) = &w[woff[li]] {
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
                                    if let Some(wa) = &w[woff[li] + a] {
                                        terms.push((!positive, wa.clone()));
                                    }
                                }
                            }
                        }
                        if k == m {
                            let v2 = &sys.speeds[li];
                            terms.push((true, quote!(#v2)));
                        }
                    }
                    Sym::Qd(l, m) if l as usize == li => {
                        // ∂(|q̇_i|² q_i)/∂q̇_im = 2 q̇_im q_i.
                        let (dm, qk) = (&qdn[m as usize], &q[k]);
                        ops.mul += 2;
                        terms.push((true, quote!(#two * #dm * #qk)));
                    }
                    _ => {}
                }
                let e = signed_sum(terms, &mut ops);
                match v.sym {
                    Sym::Q(..) => jq[row][v.col] = e,
                    Sym::Qd(..) => jqd[row][v.col] = e,
                    _ => ju[row][v.col] = e,
                }
            }
        }
    }
    let ops = ops.plus(b.ops);
    let flat = |m: Vec<Vec<Option<TokenStream>>>| -> Vec<TokenStream> {
        m.into_iter()
            .flatten()
            .map(|e| e.unwrap_or_else(|| zero.clone()))
            .collect()
    };
    let ret_qdd = from_entries(ctx, nq, 1, qdd);
    let ret_q = from_entries(ctx, nq, nq, flat(jq));
    let ret_qd = from_entries(ctx, nq, nq, flat(jqd));
    let ret_u = from_entries(ctx, nq, nu, flat(ju));
    let body = b.finish(ctx);
    let krate = &ctx.krate;
    Method {
        name: "forward_dynamics_jacobians".into(),
        tokens: quote! {
            /// Exact Jacobians of [`forward_dynamics`](Self::forward_dynamics) at `(q, q̇, u)`,
            /// with `q̈` itself: `∂q̈/∂q`, `∂q̈/∂q̇` (NQ × NQ) and `∂q̈/∂u` (NQ × NU), ambient,
            /// row `i` is component `i` of `q̈`.
            ///
            /// Derived from the same reduced system: `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` reuses the
            /// LDLᵀ factorisation of `A`, and `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x −
            /// ∂(|q̇_i|² q_i)/∂x`. They differentiate the emitted function, an extension of the
            /// dynamics off the manifold; only their action on directions tangent to `TQ` is
            /// intrinsic (see `Jacobians`).
            #[inline]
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
