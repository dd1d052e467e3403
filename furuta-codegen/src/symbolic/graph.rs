//! The hash-consed expression graph that emission works on.
//!
//! Nodes live in one arena; children always have smaller ids than their parents, and a hash map
//! from node to id makes equal subexpressions one node. Structural equality is id equality, and
//! common-subexpression elimination is a matter of counting uses. Constructors canonicalise
//! (flatten, fold constants, drop neutral elements, merge equal factors into powers, sort).

#[cfg(test)]
use crate::symbolic::poly::Poly;
use crate::symbolic::poly::{Coeff, Monomial, Sym};
use num_traits::{One, Zero};
use std::collections::HashMap;

/// Handle of a node in a [`Graph`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Id(u32);

impl Id {
    /// Index into the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One node of the graph.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// A rational constant.
    Num(Coeff),
    /// A symbol.
    Sym(Sym),
    /// A sum (children sorted).
    Add(Vec<Id>),
    /// A product (children sorted).
    Mul(Vec<Id>),
    /// A positive integer power.
    Pow(Id, u32),
}

impl Node {
    /// The node's operands, in order (none for constants and symbols). Every walk over the
    /// graph goes through this.
    pub fn children(&self) -> &[Id] {
        match self {
            Node::Num(_) | Node::Sym(_) => &[],
            Node::Add(ch) | Node::Mul(ch) => ch,
            Node::Pow(b, _) => std::slice::from_ref(b),
        }
    }
}

/// The arena.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<Node>,
    memo: HashMap<Node, Id>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Graph::default()
    }

    fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.memo.get(&n) {
            return id;
        }
        debug_assert!(
            n.children().iter().all(|c| c.index() < self.nodes.len()),
            "a node's children precede it in the arena"
        );
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(n.clone());
        self.memo.insert(n, id);
        id
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    /// A constant.
    pub fn num(&mut self, c: Coeff) -> Id {
        self.intern(Node::Num(c))
    }

    /// A symbol.
    pub fn sym(&mut self, s: Sym) -> Id {
        self.intern(Node::Sym(s))
    }

    fn as_num(&self, id: Id) -> Option<&Coeff> {
        match self.node(id) {
            Node::Num(c) => Some(c),
            _ => None,
        }
    }

    /// A sum (canonicalised).
    pub fn add(&mut self, items: Vec<Id>) -> Id {
        let mut flat = Vec::new();
        let mut k = Coeff::zero();
        for id in items {
            match self.node(id).clone() {
                Node::Add(ch) => {
                    for c in ch {
                        match self.as_num(c) {
                            Some(v) => k += v,
                            None => flat.push(c),
                        }
                    }
                }
                Node::Num(v) => k += v,
                _ => flat.push(id),
            }
        }
        if !k.is_zero() {
            flat.push(self.num(k));
        }
        match flat.len() {
            0 => self.num(Coeff::zero()),
            1 => flat[0],
            _ => {
                flat.sort();
                self.intern(Node::Add(flat))
            }
        }
    }

    /// A product (canonicalised).
    pub fn mul(&mut self, items: Vec<Id>) -> Id {
        let mut k = Coeff::one();
        let mut bases: Vec<(Id, u32)> = Vec::new();
        let push = |g: &Graph, id: Id, e: u32, bases: &mut Vec<(Id, u32)>| {
            let (b, e) = match g.node(id) {
                Node::Pow(b, pe) => (*b, pe * e),
                _ => (id, e),
            };
            match bases.iter_mut().find(|x| x.0 == b) {
                Some(x) => x.1 += e,
                None => bases.push((b, e)),
            }
        };
        for id in items {
            match self.node(id).clone() {
                Node::Num(v) => k *= v,
                Node::Mul(ch) => {
                    for c in ch {
                        match self.as_num(c) {
                            Some(v) => k *= v,
                            None => push(self, c, 1, &mut bases),
                        }
                    }
                }
                _ => push(self, id, 1, &mut bases),
            }
        }
        if k.is_zero() {
            return self.num(Coeff::zero());
        }
        let mut flat: Vec<Id> = bases.into_iter().map(|(b, e)| self.pow(b, e)).collect();
        if !k.is_one() {
            flat.push(self.num(k));
        }
        match flat.len() {
            0 => self.num(Coeff::one()),
            1 => flat[0],
            _ => {
                flat.sort();
                self.intern(Node::Mul(flat))
            }
        }
    }

    /// A power with a positive integer exponent.
    pub fn pow(&mut self, base: Id, e: u32) -> Id {
        match (e, self.node(base).clone()) {
            (0, _) => self.num(Coeff::one()),
            (1, _) => base,
            (_, Node::Num(c)) => {
                let mut r = Coeff::one();
                for _ in 0..e {
                    r *= c.clone();
                }
                self.num(r)
            }
            (_, Node::Pow(b, pe)) => self.pow(b, pe * e),
            _ => self.intern(Node::Pow(base, e)),
        }
    }

    /// Expands a node back into a polynomial (exact; used to check passes).
    #[cfg(test)]
    pub fn to_poly(&self, id: Id) -> Poly {
        let mut memo: HashMap<Id, Poly> = HashMap::new();
        self.to_poly_memo(id, &mut memo)
    }

    #[cfg(test)]
    fn to_poly_memo(&self, id: Id, memo: &mut HashMap<Id, Poly>) -> Poly {
        if let Some(p) = memo.get(&id) {
            return p.clone();
        }
        let p = match self.node(id) {
            Node::Num(c) => Poly::constant(c.clone()),
            Node::Sym(s) => Poly::sym(*s),
            Node::Add(ch) => ch
                .iter()
                .fold(Poly::zero(), |acc, &c| acc.add(&self.to_poly_memo(c, memo))),
            Node::Mul(ch) => ch
                .iter()
                .fold(Poly::int(1), |acc, &c| acc.mul(&self.to_poly_memo(c, memo))),
            Node::Pow(b, e) => self.to_poly_memo(*b, memo).pow(*e),
        };
        memo.insert(id, p.clone());
        p
    }

    /// The product `c · m` of a coefficient and a monomial.
    pub fn term(&mut self, m: &Monomial, c: &Coeff) -> Id {
        let mut f: Vec<Id> = m
            .factors()
            .iter()
            .map(|&(s, e)| {
                let b = self.sym(s);
                self.pow(b, e)
            })
            .collect();
        f.push(self.num(c.clone()));
        self.mul(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::poly::int;

    #[test]
    fn equal_expressions_are_one_node() {
        let mut g = Graph::new();
        let x = g.sym(Sym::Q(0, 0));
        let y = g.sym(Sym::Q(0, 1));
        let a = g.mul(vec![x, y]);
        let b = g.mul(vec![y, x]);
        assert_eq!(a, b);
        let s1 = g.add(vec![a, x]);
        let s2 = g.add(vec![x, b]);
        assert_eq!(s1, s2);
    }

    #[test]
    fn constants_fold_and_neutral_elements_vanish() {
        let mut g = Graph::new();
        let x = g.sym(Sym::Param(0));
        let two = g.num(int(2));
        let three = g.num(int(3));
        let zero = g.num(int(0));
        let one = g.num(int(1));
        let p = g.mul(vec![two, x, three, one]);
        assert_eq!(g.to_poly(p), Poly::sym(Sym::Param(0)).scale(&int(6)));
        let s = g.add(vec![x, zero]);
        assert_eq!(s, x);
        let z = g.mul(vec![x, zero]);
        assert_eq!(g.node(z), &Node::Num(int(0)));
        let xx = g.mul(vec![x, x]);
        assert_eq!(g.node(xx), &Node::Pow(x, 2));
    }
}
