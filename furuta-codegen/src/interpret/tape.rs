//! Polynomials built, factored, into one hash-consed [`Graph`] (as the emitter builds them) and
//! flattened into a tape of `f64` operations in child-before-parent order.

use crate::symbolic::graph::{Graph, Id, Node};
use crate::symbolic::passes::factor;
use crate::symbolic::poly::{Poly, Sym};
use num_traits::ToPrimitive;
use std::collections::{BTreeSet, HashMap};

/// One operation of a [`Tape`]; operands are indices of earlier slots.
#[derive(Clone, Debug)]
enum Op {
    Const(f64),
    Sym(Sym),
    Add(Vec<u32>),
    Mul(Vec<u32>),
    /// `base * base * …`, as the emitter writes a power.
    Pow(u32, u32),
}

/// The values a tape reads: parameters, derived parameters, inputs and the state.
pub struct Env<'a> {
    /// Parameter values, in declaration order.
    pub params: &'a [f64],
    /// Derived parameter values (`1/Rm`, …), in the model's order.
    pub derived: &'a [f64],
    /// Inputs.
    pub u: &'a [f64],
    /// Ambient configuration.
    pub q: &'a [f64],
    /// Ambient velocity.
    pub qd: &'a [f64],
    /// Ambient acceleration (only the residual reads it).
    pub qdd: &'a [f64],
    /// Offset of each link's block in the ambient vectors.
    pub offsets: &'a [usize],
}

impl Env<'_> {
    fn value(&self, s: Sym) -> f64 {
        let at = |v: &[f64], l: u16, k: u8| v[self.offsets[l as usize] + k as usize];
        match s {
            Sym::Param(i) => self.params[i as usize],
            Sym::Derived(i) => self.derived[i as usize],
            Sym::Input(i) => self.u[i as usize],
            Sym::Q(l, k) => at(self.q, l, k),
            Sym::Qd(l, k) => at(self.qd, l, k),
            Sym::Qdd(l, k) => at(self.qdd, l, k),
            // As the generated code binds it: `q_1 q̇_2 − q_2 q̇_1`.
            Sym::W(l) => {
                at(self.q, l, 0) * at(self.qd, l, 1) - at(self.q, l, 1) * at(self.qd, l, 0)
            }
        }
    }
}

/// A straight-line program computing several polynomials with shared subexpressions.
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    roots: Vec<u32>,
}

impl Tape {
    /// Builds the polynomials into one graph (factored, shared) and flattens what they reach.
    pub fn new(polys: &[&Poly]) -> Tape {
        let mut g = Graph::new();
        let ids: Vec<Id> = polys.iter().map(|p| factor::build(&mut g, p)).collect();
        let mut reach: BTreeSet<Id> = BTreeSet::new();
        let mut stack = ids.clone();
        while let Some(id) = stack.pop() {
            if !reach.insert(id) {
                continue;
            }
            match g.node(id) {
                Node::Add(ch) | Node::Mul(ch) => stack.extend(ch.iter().copied()),
                Node::Pow(b, _) => stack.push(*b),
                Node::Num(_) | Node::Sym(_) => {}
            }
        }
        // Children have smaller ids than their parents, so id order is an evaluation order.
        let mut slot: HashMap<Id, u32> = HashMap::new();
        let mut ops = Vec::with_capacity(reach.len());
        for &id in &reach {
            let at = |c: &Id| slot[c];
            let op = match g.node(id) {
                Node::Num(c) => Op::Const(c.to_f64().unwrap_or(f64::NAN)),
                Node::Sym(s) => Op::Sym(*s),
                Node::Add(ch) => Op::Add(ch.iter().map(at).collect()),
                Node::Mul(ch) => Op::Mul(ch.iter().map(at).collect()),
                Node::Pow(b, e) => Op::Pow(at(b), *e),
            };
            slot.insert(id, ops.len() as u32);
            ops.push(op);
        }
        let roots = ids.iter().map(|id| slot[id]).collect();
        Tape { ops, roots }
    }

    /// Number of polynomials the tape computes.
    pub fn len(&self) -> usize {
        self.roots.len()
    }

    /// Whether the tape computes nothing.
    pub fn is_empty(&self) -> bool {
        self.roots.is_empty()
    }

    /// The values of the polynomials at `env`, in the order they were given.
    pub fn eval(&self, env: &Env) -> Vec<f64> {
        let mut v: Vec<f64> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let x = match op {
                Op::Const(c) => *c,
                Op::Sym(s) => env.value(*s),
                Op::Add(ch) => ch.iter().map(|&c| v[c as usize]).sum(),
                Op::Mul(ch) => ch.iter().map(|&c| v[c as usize]).product(),
                Op::Pow(b, e) => {
                    let b = v[*b as usize];
                    (1..*e).fold(b, |acc, _| acc * b)
                }
            };
            v.push(x);
        }
        self.roots.iter().map(|&r| v[r as usize]).collect()
    }
}
