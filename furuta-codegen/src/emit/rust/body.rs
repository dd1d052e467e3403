//! Expression bodies: one [`Graph`] per function, its shared nodes bound as `let`s, and the
//! operation counts of what is emitted.

use super::EmitCtx;
use crate::emit::names::Names;
use crate::symbolic::graph::{Graph, Id, Node};
use crate::symbolic::passes::factor;
use crate::symbolic::poly::{Coeff, Poly, Sym};
use num_traits::{One, Signed, ToPrimitive};
use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Counts of arithmetic operations in a generated function (the runtime's `OpCount`).
pub use furuta_opcount::OpCount;

/// Emits the lets and the expressions of one function's outputs.
pub struct Body<'n> {
    g: Graph,
    names: &'n Names,
    uses: HashMap<Id, usize>,
    bound: HashMap<Id, Ident>,
    lets: Vec<TokenStream>,
    next: usize,
    syms: BTreeSet<Sym>,
    consts: BTreeMap<Coeff, Ident>,
    ops: OpCount,
    /// In a prepared form: the parameter-only values read from `self.prepared`.
    lifted: Option<&'n RefCell<Lifted>>,
    /// Memo of which nodes depend on parameters only.
    param_only: HashMap<Id, bool>,
    /// The indices of the lifted values this body reads.
    reads: BTreeSet<usize>,
}

/// The parameter-only values of a prepared form, computed once by `prepare()`: each an
/// expression in the parameters (and the constants `_k…`), keyed by its text so that every
/// occurrence shares one slot.
#[derive(Default)]
pub struct Lifted {
    /// The expressions, in slot order.
    pub exprs: Vec<TokenStream>,
    keys: HashMap<String, usize>,
    /// The constants the expressions use.
    pub consts: BTreeSet<Coeff>,
    /// The parameters the expressions use (`Sym::Param` indices).
    pub params: BTreeSet<u16>,
}

impl Lifted {
    /// The slot of an expression, added when new.
    fn slot(&mut self, e: TokenStream) -> usize {
        let key = e.to_string();
        if let Some(&i) = self.keys.get(&key) {
            return i;
        }
        self.exprs.push(e);
        self.keys.insert(key, self.exprs.len() - 1);
        self.exprs.len() - 1
    }
}

/// `let _k…: Scalar = c(…);` for each constant.
pub(super) fn const_lets<'a>(
    krate: &TokenStream,
    consts: impl Iterator<Item = (&'a Coeff, &'a Ident)>,
) -> Vec<TokenStream> {
    consts
        .map(|(v, n)| match v.to_f64() {
            Some(f) if f.is_finite() => {
                let l = proc_macro2::Literal::f64_suffixed(f);
                quote!(let #n: Scalar = #krate::__private::c(#l);)
            }
            // Coefficients are checked to fit `f64` before emission; should a derived constant
            // still not fit, the generated code says so instead of the emitter panicking.
            _ => quote!(let #n: Scalar = ::core::compile_error!(
                "a constant of the derived equations is outside the range of `f64`; rescale the model's numbers"
            );),
        })
        .collect()
}

/// `(a op b op …)`.
fn join(parts: Vec<TokenStream>, op: TokenStream) -> TokenStream {
    let mut it = parts.into_iter();
    let first = it.next().unwrap_or_default();
    let e = it.fold(first, |acc, p| quote!(#acc #op #p));
    quote!((#e))
}

/// The local of lifted slot `i`.
pub fn lifted_name(i: usize) -> Ident {
    format_ident!("_pp{}", i)
}

/// The local name of a constant: `_k2` for 2, `_k1_2` for ½, `_km3` for −3. Every local the
/// emitter introduces starts with `_`, a prefix the checker refuses for the model's own names.
pub(super) fn const_name(c: &Coeff) -> Ident {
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
            consts: BTreeMap::new(),
            ops: OpCount::default(),
            lifted: None,
            param_only: HashMap::new(),
            reads: BTreeSet::new(),
        }
    }

    /// An empty body of a prepared form: its parameter-only subexpressions are slots of
    /// `lifted`, read from `self.prepared`, and its parameters are read from `self.model`.
    pub fn prepared(names: &'n Names, lifted: &'n RefCell<Lifted>) -> Self {
        Body {
            lifted: Some(lifted),
            ..Body::new(names)
        }
    }

    /// Whether a node depends on parameters only (and is worth a slot: not a constant, not a
    /// plain parameter).
    fn is_param_only(&mut self, id: Id) -> bool {
        if let Some(&v) = self.param_only.get(&id) {
            return v;
        }
        let v = match self.g.node(id).clone() {
            Node::Num(_) => true,
            Node::Sym(s) => matches!(s, Sym::Param(_) | Sym::Derived(_)),
            Node::Pow(b, _) => self.is_param_only(b),
            Node::Mul(ch) | Node::Add(ch) => ch.iter().all(|&c| self.is_param_only(c)),
        };
        self.param_only.insert(id, v);
        v
    }

    /// A node computed by `prepare()`: all parameter-only nodes but constants and plain
    /// parameters (a reciprocal is one: its division moves to `prepare()`).
    fn liftable(&mut self, id: Id) -> bool {
        self.lifted.is_some()
            && !matches!(self.g.node(id), Node::Num(_) | Node::Sym(Sym::Param(_)))
            && self.is_param_only(id)
    }

    /// A parameter-only node written out in full (every subexpression in parentheses), in the
    /// parameters and constants, for `prepare()`.
    fn render_param(&self, id: Id, lifted: &mut Lifted) -> TokenStream {
        match self.g.node(id).clone() {
            Node::Num(c) => {
                let n = const_name(&c);
                lifted.consts.insert(c);
                quote!(#n)
            }
            Node::Sym(Sym::Param(i)) => {
                lifted.params.insert(i);
                let n = self.names.rust(Sym::Param(i));
                quote!(#n)
            }
            Node::Sym(Sym::Derived(i)) => match self.names.derived[i as usize] {
                crate::check::Derived::Reciprocal(p) => {
                    let one = Coeff::one();
                    let k = const_name(&one);
                    lifted.consts.insert(one);
                    lifted.params.insert(p as u16);
                    let p = self.names.rust(Sym::Param(p as u16));
                    quote!((#k / #p))
                }
            },
            Node::Sym(_) => unreachable!("a parameter-only node holds parameters only"),
            Node::Pow(b, e) => {
                let b = self.render_param(b, lifted);
                join((0..e).map(|_| b.clone()).collect(), quote!(*))
            }
            Node::Mul(ch) => {
                let fs: Vec<TokenStream> =
                    ch.iter().map(|&c| self.render_param(c, lifted)).collect();
                join(fs, quote!(*))
            }
            Node::Add(ch) => {
                let ts: Vec<TokenStream> =
                    ch.iter().map(|&c| self.render_param(c, lifted)).collect();
                join(ts, quote!(+))
            }
        }
    }

    /// The local holding a lifted expression.
    fn read_slot(&mut self, e: TokenStream) -> TokenStream {
        let i = self
            .lifted
            .map(|l| l.borrow_mut().slot(e))
            .unwrap_or_default();
        self.reads.insert(i);
        let n = lifted_name(i);
        quote!(#n)
    }

    /// The local holding a lifted node.
    fn lift(&mut self, id: Id) -> TokenStream {
        let e = match self.lifted {
            Some(l) => self.render_param(id, &mut l.borrow_mut()),
            None => return TokenStream::new(),
        };
        self.read_slot(e)
    }

    /// `a * b`, counted.
    pub fn mul(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        self.ops.mul += 1;
        quote!(#a * #b)
    }

    /// `a / b`, counted.
    pub fn div(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        self.ops.div += 1;
        quote!(#a / #b)
    }

    /// `a + b`, counted.
    pub fn add(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        self.ops.add += 1;
        quote!(#a + #b)
    }

    /// `a - b`, counted.
    pub fn sub(&mut self, a: &TokenStream, b: &TokenStream) -> TokenStream {
        self.ops.add += 1;
        quote!(#a - #b)
    }

    /// `-(a)`: a sign change, free (it folds into the neighbouring operation).
    pub fn neg(&self, a: &TokenStream) -> TokenStream {
        quote!(-(#a))
    }

    /// `a * a * …` (`e` factors), counted.
    fn power(&mut self, a: &TokenStream, e: u32) -> TokenStream {
        let mut acc = a.clone();
        for _ in 1..e {
            acc = self.mul(&acc, a);
        }
        acc
    }

    /// A sum of terms, left to right, counted (`None` when there are none).
    pub fn sum_of(&mut self, parts: Vec<TokenStream>) -> Option<TokenStream> {
        let mut it = parts.into_iter();
        let first = it.next()?;
        Some(it.fold(first, |acc, p| self.add(&acc, &p)))
    }

    /// A product of factors, left to right, counted (`None` when there are none).
    pub fn product_of(&mut self, parts: Vec<TokenStream>) -> Option<TokenStream> {
        let mut it = parts.into_iter();
        let first = it.next()?;
        Some(it.fold(first, |acc, p| self.mul(&acc, &p)))
    }

    /// The local name of a symbol.
    pub fn names_rust(&self, s: Sym) -> Ident {
        self.names.rust(s)
    }

    /// Registers a symbol as read by the function, so the prologue binds it.
    pub fn use_sym(&mut self, s: Sym) {
        self.syms.insert(s);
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
        if self.liftable(id) {
            return self.lift(id);
        }
        let node = self.g.node(id).clone();
        let e = match node {
            Node::Num(c) => return self.konst(&c),
            Node::Sym(s) => {
                self.syms.insert(s);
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
                self.power(&base, e)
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

    /// `1 / root`, counted: in a prepared form, a parameter-only root's reciprocal is a slot
    /// computed by `prepare()` (the division leaves the call).
    pub fn reciprocal(&mut self, id: Id) -> TokenStream {
        let one = Coeff::one();
        if self.lifted.is_some() && self.is_param_only(id) {
            let e = match self.lifted {
                Some(l) => {
                    let mut l = l.borrow_mut();
                    let k = const_name(&one);
                    l.consts.insert(one);
                    let d = self.render_param(id, &mut l);
                    quote!((#k / #d))
                }
                None => TokenStream::new(),
            };
            return self.read_slot(e);
        }
        let d = self.expr(id);
        let compound = matches!(self.g.node(id), Node::Add(_) | Node::Mul(_) | Node::Pow(..));
        let d = if compound && !self.bound.contains_key(&id) {
            quote!((#d))
        } else {
            d
        };
        let k = self.konst(&one);
        self.div(&k, &d)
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
        let rest = self.lift_factors(k.as_ref(), rest, &mut parts);
        if parts.is_empty() {
            if let Some(k) = k {
                parts.push(self.konst(&k));
            }
        }
        for &f in &rest {
            let e = self.expr(f);
            // A compound factor is grouped: a sum for precedence, a product or power so that it
            // is evaluated as one value whether it is inlined or shared (`a * (b * b)` rounds
            // as `a * _t` with `_t = b * b`, where `a * b * b` would not), which keeps two
            // methods that share it differently equal to the bit.
            let compound = matches!(self.g.node(f), Node::Add(_) | Node::Mul(_) | Node::Pow(..));
            let e = if compound && !self.bound.contains_key(&f) {
                quote!((#e))
            } else {
                e
            };
            parts.push(e);
        }
        if parts.is_empty() {
            return self.konst(&Coeff::one());
        }
        self.product_of(parts).unwrap_or_default()
    }

    /// In a prepared form, the coefficient and the parameter-only factors of a product, when
    /// there are two or more of them, as one lifted factor (pushed onto `parts`); returns the
    /// factors left.
    fn lift_factors(
        &mut self,
        k: Option<&Coeff>,
        rest: &[Id],
        parts: &mut Vec<TokenStream>,
    ) -> Vec<Id> {
        let Some(l) = self.lifted else {
            return rest.to_vec();
        };
        let (params, others): (Vec<Id>, Vec<Id>) =
            rest.iter().partition(|&&f| self.is_param_only(f));
        if params.len() + usize::from(k.is_some()) < 2 {
            return rest.to_vec();
        }
        let e = {
            let mut l = l.borrow_mut();
            let mut fs: Vec<TokenStream> = Vec::new();
            if let Some(k) = k {
                let n = const_name(k);
                l.consts.insert(k.clone());
                fs.push(quote!(#n));
            }
            for &f in &params {
                fs.push(self.render_param(f, &mut l));
            }
            join(fs, quote!(*))
        };
        let slot = self.read_slot(e);
        parts.push(slot);
        others
    }

    fn product(&mut self, ch: &[Id]) -> TokenStream {
        let (neg, k, rest) = self.split_product(ch);
        let body = self.product_abs(k, &rest);
        if neg {
            self.neg(&body)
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
        let mut acc = match pos.first() {
            Some(f) => f.clone(),
            None => {
                let first = neg.remove(0);
                self.neg(&first)
            }
        };
        for p in pos.into_iter().skip(1) {
            acc = self.add(&acc, &p);
        }
        for n in neg {
            acc = self.sub(&acc, &n);
        }
        acc
    }

    /// The prologue binding every symbol used, then the lets; with the operation count of the
    /// whole body.
    pub fn finish(mut self, ctx: &EmitCtx) -> (TokenStream, OpCount) {
        // A derived parameter is computed from parameters, bound before it (`Param < Derived`).
        let derived: Vec<Sym> = self
            .syms
            .iter()
            .filter(|s| matches!(s, Sym::Derived(_)))
            .copied()
            .collect();
        // The tangential rate of a link is computed from its components, bound before it
        // (`Q < Qd < W`).
        let rates: Vec<u16> = self
            .syms
            .iter()
            .filter_map(|s| match s {
                Sym::W(l) => Some(*l),
                _ => None,
            })
            .collect();
        for l in rates {
            for k in 0..2 {
                self.syms.insert(Sym::Q(l, k));
                self.syms.insert(Sym::Qd(l, k));
            }
        }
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
                    if self.lifted.is_some() {
                        quote!(self.model.#f)
                    } else {
                        quote!(self.#f)
                    }
                }
                Sym::Derived(i) => match self.names.derived[i as usize] {
                    crate::check::Derived::Reciprocal(p) => {
                        let p = self.names.rust(Sym::Param(p as u16));
                        self.ops.div += 1;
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
                Sym::W(l) => {
                    // ω = (S q)ᵀ q̇ = q_1 q̇_2 − q_2 q̇_1.
                    let n = |s: Sym| self.names.rust(s);
                    let (q1, q2) = (n(Sym::Q(l, 0)), n(Sym::Q(l, 1)));
                    let (d1, d2) = (n(Sym::Qd(l, 0)), n(Sym::Qd(l, 1)));
                    self.ops.mul += 2;
                    self.ops.add += 1;
                    quote!(#q1 * #d2 - #q2 * #d1)
                }
            };
            pro.push(quote!(let #n = #src;));
        }
        for &i in &self.reads {
            let n = lifted_name(i);
            pro.push(quote!(let #n = self.prepared[#i];));
        }
        let lets = self.lets;
        let consts = const_lets(krate, self.consts.iter());
        let code = quote! {
            #(#consts)*
            #(#pro)*
            #(#lets)*
        };
        (code, self.ops)
    }
}
