//! Exact multivariate polynomials with rational coefficients: the canonical form the mechanics is
//! computed in. Like terms combine and constants fold by construction; differentiation is exact.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

/// Exact rational coefficient.
pub type Coeff = BigRational;

/// A symbol: a parameter, a derived parameter, a control input, or a component of `q`, `q̇`, `q̈` of a link.
///
/// Indices are declaration orders; components are 0-based.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum Sym {
    /// A parameter, by index.
    Param(u16),
    /// A derived parameter, by index into the model's derived parameters (e.g. `1/Rm`): a
    /// function of the parameters that is not polynomial, computed once at the top of each
    /// generated method that uses it. Ordered after the parameters, which it is computed from.
    Derived(u16),
    /// A control input, by index.
    Input(u16),
    /// Component `k` of `q_link`.
    Q(u16, u8),
    /// Component `k` of `q̇_link`.
    Qd(u16, u8),
    /// The tangential rate `ω = (S q_link)ᵀ q̇_link` of an S¹ link, so that `q̇_link = ω S q_link`
    /// on TS¹. Not an independent symbol: it stands for `q_1 q̇_2 − q_2 q̇_1`, bound once per
    /// function after the link's components (see [`omega_poly`]).
    W(u16),
    /// Component `k` of `q̈_link`.
    Qdd(u16, u8),
}

/// A product of symbols with positive exponents, sorted by symbol.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, Default)]
pub struct Monomial(Vec<(Sym, u32)>);

impl Monomial {
    /// The empty product.
    pub fn one() -> Self {
        Monomial(Vec::new())
    }

    /// A single symbol.
    pub fn sym(s: Sym) -> Self {
        Monomial(vec![(s, 1)])
    }

    /// The factors.
    pub fn factors(&self) -> &[(Sym, u32)] {
        &self.0
    }

    /// Builds from factors in any order (exponent 0 dropped, repeats merged).
    pub fn from_factors(mut f: Vec<(Sym, u32)>) -> Self {
        f.sort_by_key(|a| a.0);
        let mut out: Vec<(Sym, u32)> = Vec::with_capacity(f.len());
        for (s, e) in f {
            if e == 0 {
                continue;
            }
            match out.last_mut() {
                Some(last) if last.0 == s => last.1 += e,
                _ => out.push((s, e)),
            }
        }
        Monomial(out)
    }

    /// Exponent of `s`.
    pub fn degree(&self, s: Sym) -> u32 {
        self.0
            .binary_search_by_key(&s, |a| a.0)
            .map(|i| self.0[i].1)
            .unwrap_or(0)
    }

    /// Product of two monomials.
    pub fn mul(&self, other: &Monomial) -> Monomial {
        let (a, b) = (&self.0, &other.0);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                std::cmp::Ordering::Less => {
                    out.push(a[i]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    out.push(b[j]);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    out.push((a[i].0, a[i].1 + b[j].1));
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend_from_slice(&a[i..]);
        out.extend_from_slice(&b[j..]);
        Monomial(out)
    }

    /// `self` with the exponent of `s` set to `e`.
    pub fn with_degree(&self, s: Sym, e: u32) -> Monomial {
        let mut f: Vec<(Sym, u32)> = self.0.iter().copied().filter(|a| a.0 != s).collect();
        f.push((s, e));
        Monomial::from_factors(f)
    }

    /// Total degree.
    pub fn total_degree(&self) -> u32 {
        self.0.iter().map(|a| a.1).sum()
    }
}

/// A polynomial: a sum of monomials with non-zero rational coefficients.
#[derive(Clone, PartialEq, Eq, Hash, Default)]
pub struct Poly {
    terms: BTreeMap<Monomial, Coeff>,
}

impl fmt::Debug for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.terms.is_empty() {
            return write!(f, "0");
        }
        let mut first = true;
        for (m, c) in &self.terms {
            if !first {
                write!(f, " + ")?;
            }
            first = false;
            write!(f, "{c}")?;
            for (s, e) in m.factors() {
                write!(f, "*{s:?}^{e}")?;
            }
        }
        Ok(())
    }
}

/// Converts a small integer to a coefficient.
pub fn int(n: i64) -> Coeff {
    BigRational::from_integer(BigInt::from(n))
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        Poly::default()
    }

    /// A constant.
    pub fn constant(c: Coeff) -> Self {
        let mut p = Poly::zero();
        p.add_term(Monomial::one(), c);
        p
    }

    /// An integer constant.
    pub fn int(n: i64) -> Self {
        Poly::constant(int(n))
    }

    /// A symbol.
    pub fn sym(s: Sym) -> Self {
        let mut p = Poly::zero();
        p.add_term(Monomial::sym(s), Coeff::one());
        p
    }

    /// Adds `c · m` in place.
    pub fn add_term(&mut self, m: Monomial, c: Coeff) {
        if c.is_zero() {
            return;
        }
        use std::collections::btree_map::Entry;
        match self.terms.entry(m) {
            Entry::Vacant(v) => {
                v.insert(c);
            }
            Entry::Occupied(mut o) => {
                *o.get_mut() += c;
                if o.get().is_zero() {
                    o.remove();
                }
            }
        }
    }

    /// The terms, in monomial order.
    pub fn terms(&self) -> impl Iterator<Item = (&Monomial, &Coeff)> {
        self.terms.iter()
    }

    /// Number of terms.
    #[allow(clippy::len_without_is_empty)] // `is_zero` is the emptiness test of a polynomial
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Sum.
    pub fn add(&self, other: &Poly) -> Poly {
        if !crate::limits::charge((self.terms.len() + other.terms.len()) as u64) {
            return Poly::zero();
        }
        let mut out = self.clone();
        for (m, c) in &other.terms {
            out.add_term(m.clone(), c.clone());
        }
        out
    }

    /// Difference.
    pub fn sub(&self, other: &Poly) -> Poly {
        if !crate::limits::charge((self.terms.len() + other.terms.len()) as u64) {
            return Poly::zero();
        }
        let mut out = self.clone();
        for (m, c) in &other.terms {
            out.add_term(m.clone(), -c.clone());
        }
        out
    }

    /// Negation.
    pub fn neg(&self) -> Poly {
        self.scale(&int(-1))
    }

    /// Product with a constant.
    pub fn scale(&self, k: &Coeff) -> Poly {
        if k.is_zero() {
            return Poly::zero();
        }
        Poly {
            terms: self.terms.iter().map(|(m, c)| (m.clone(), c * k)).collect(),
        }
    }

    /// Product.
    pub fn mul(&self, other: &Poly) -> Poly {
        // The expansion's work budget (`crate::limits`): zero once it is spent.
        if !crate::limits::charge((self.terms.len() as u64) * (other.terms.len() as u64)) {
            return Poly::zero();
        }
        let mut out = Poly::zero();
        for (m1, c1) in &self.terms {
            for (m2, c2) in &other.terms {
                out.add_term(m1.mul(m2), c1 * c2);
            }
        }
        out
    }

    /// Product with a monomial times a coefficient.
    pub fn mul_term(&self, m: &Monomial, k: &Coeff) -> Poly {
        if !crate::limits::charge(self.terms.len() as u64) {
            return Poly::zero();
        }
        let mut out = Poly::zero();
        for (m1, c1) in &self.terms {
            out.add_term(m1.mul(m), c1 * k);
        }
        out
    }

    /// Non-negative integer power.
    pub fn pow(&self, n: u32) -> Poly {
        let mut out = Poly::int(1);
        for _ in 0..n {
            out = out.mul(self);
        }
        out
    }

    /// Partial derivative with respect to `s`.
    pub fn diff(&self, s: Sym) -> Poly {
        let mut out = Poly::zero();
        for (m, c) in &self.terms {
            let e = m.degree(s);
            if e > 0 {
                out.add_term(m.with_degree(s, e - 1), c * int(i64::from(e)));
            }
        }
        out
    }

    /// `self` with every occurrence of `s` replaced by the polynomial `by`.
    pub fn substitute(&self, s: Sym, by: &Poly) -> Poly {
        if !self.contains(s) {
            return self.clone();
        }
        let mut powers: Vec<Poly> = vec![Poly::int(1)];
        let mut out = Poly::zero();
        for (m, c) in &self.terms {
            let e = m.degree(s) as usize;
            while powers.len() <= e {
                let next = powers[powers.len() - 1].mul(by);
                powers.push(next);
            }
            let rest = m.with_degree(s, 0);
            for (m2, c2) in powers[e].mul_term(&rest, c).terms() {
                out.add_term(m2.clone(), c2.clone());
            }
        }
        out
    }

    /// The total derivative by `s` when the symbols `Sym::W(l)` stand for
    /// `ω_l = q_l1 q̇_l2 − q_l2 q̇_l1`: `∂p/∂s + Σ_l ∂p/∂ω_l · ∂ω_l/∂s` (exact for the ambient
    /// function that evaluates `ω_l` from `q` and `q̇`).
    pub fn total_diff(&self, s: Sym) -> Poly {
        let mut out = self.diff(s);
        let ws: BTreeSet<u16> = self
            .terms
            .keys()
            .flat_map(|m| m.factors().iter())
            .filter_map(|&(f, _)| match f {
                Sym::W(l) => Some(l),
                _ => None,
            })
            .collect();
        for l in ws {
            let dw = omega_partial(l, s);
            if !dw.is_zero() {
                out = out.add(&self.diff(Sym::W(l)).mul(&dw));
            }
        }
        out
    }

    /// True when `s` occurs.
    pub fn contains(&self, s: Sym) -> bool {
        self.terms.keys().any(|m| m.degree(s) > 0)
    }

    /// Evaluates with the values given by `env` (floating point; used for checks at expansion).
    pub fn eval(&self, env: &dyn Fn(Sym) -> f64) -> f64 {
        self.terms
            .iter()
            .map(|(m, c)| {
                let mut t = c.to_f64().unwrap_or(f64::NAN);
                for (s, e) in m.factors() {
                    t *= env(*s).powi(*e as i32);
                }
                t
            })
            .sum()
    }

    /// A size measure used to decide whether a rewrite shortened the polynomial: the number of
    /// terms first, then the summed degrees.
    pub fn cost(&self) -> (usize, u32) {
        (
            self.terms.len(),
            self.terms.keys().map(Monomial::total_degree).sum(),
        )
    }

    /// True when every coefficient is negative.
    pub fn all_negative(&self) -> bool {
        !self.terms.is_empty() && self.terms.values().all(|c| c.is_negative())
    }
}

/// `ω_l = q_l1 q̇_l2 − q_l2 q̇_l1` as a polynomial in the components.
pub fn omega_poly(l: u16) -> Poly {
    let (q1, q2) = (Poly::sym(Sym::Q(l, 0)), Poly::sym(Sym::Q(l, 1)));
    let (d1, d2) = (Poly::sym(Sym::Qd(l, 0)), Poly::sym(Sym::Qd(l, 1)));
    q1.mul(&d2).sub(&q2.mul(&d1))
}

/// `∂ω_l/∂s` of `ω_l = q_l1 q̇_l2 − q_l2 q̇_l1`: `(q̇_l2, −q̇_l1)` by `q_l`, `(−q_l2, q_l1)` by `q̇_l`
/// (on TS¹ these are `ω_l q_l` and `S q_l`), zero by anything else.
pub fn omega_partial(l: u16, s: Sym) -> Poly {
    omega_poly(l).diff(s)
}

/// A matrix of polynomials (row-major). Vectors are `n × 1`, scalars `1 × 1`.
#[derive(Clone, PartialEq, Debug)]
pub struct PMat {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Entries, row-major.
    pub data: Vec<Poly>,
}

impl PMat {
    /// All-zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        PMat {
            rows,
            cols,
            data: vec![Poly::zero(); rows * cols],
        }
    }

    /// Identity.
    pub fn identity(n: usize) -> Self {
        let mut m = PMat::zeros(n, n);
        for i in 0..n {
            *m.at_mut(i, i) = Poly::int(1);
        }
        m
    }

    /// Matrix of integer constants.
    pub fn from_ints(rows: usize, cols: usize, v: &[i64]) -> Self {
        PMat {
            rows,
            cols,
            data: v.iter().map(|&x| Poly::int(x)).collect(),
        }
    }

    /// Column vector.
    pub fn column(v: Vec<Poly>) -> Self {
        PMat {
            rows: v.len(),
            cols: 1,
            data: v,
        }
    }

    /// A 1 × 1 matrix.
    pub fn scalar(p: Poly) -> Self {
        PMat {
            rows: 1,
            cols: 1,
            data: vec![p],
        }
    }

    /// Entry.
    pub fn at(&self, i: usize, j: usize) -> &Poly {
        &self.data[i * self.cols + j]
    }

    /// Mutable entry.
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut Poly {
        &mut self.data[i * self.cols + j]
    }

    /// Transpose.
    pub fn transpose(&self) -> PMat {
        let mut t = PMat::zeros(self.cols, self.rows);
        for i in 0..self.rows {
            for j in 0..self.cols {
                *t.at_mut(j, i) = self.at(i, j).clone();
            }
        }
        t
    }

    /// Entrywise map.
    pub fn map(&self, f: impl Fn(&Poly) -> Poly) -> PMat {
        PMat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(f).collect(),
        }
    }

    /// Sum (shapes must agree; the checker guarantees it).
    pub fn add(&self, o: &PMat) -> PMat {
        debug_assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        PMat {
            rows: self.rows,
            cols: self.cols,
            data: self
                .data
                .iter()
                .zip(&o.data)
                .map(|(a, b)| a.add(b))
                .collect(),
        }
    }

    /// Difference.
    pub fn sub(&self, o: &PMat) -> PMat {
        self.add(&o.map(Poly::neg))
    }

    /// Product with a scalar polynomial.
    pub fn scale(&self, k: &Poly) -> PMat {
        self.map(|p| p.mul(k))
    }

    /// Matrix product.
    pub fn mul(&self, o: &PMat) -> PMat {
        debug_assert_eq!(self.cols, o.rows);
        let mut out = PMat::zeros(self.rows, o.cols);
        for i in 0..self.rows {
            for j in 0..o.cols {
                let mut acc = Poly::zero();
                for k in 0..self.cols {
                    let (a, b) = (self.at(i, k), o.at(k, j));
                    if !a.is_zero() && !b.is_zero() {
                        acc = acc.add(&a.mul(b));
                    }
                }
                *out.at_mut(i, j) = acc;
            }
        }
        out
    }

    /// Dot product of two column vectors.
    pub fn dot(&self, o: &PMat) -> Poly {
        self.transpose().mul(o).data.remove(0)
    }

    /// True when every entry is zero.
    pub fn is_zero(&self) -> bool {
        self.data.iter().all(Poly::is_zero)
    }

    /// `Some(p)` when the matrix is `p · I` (square, equal diagonal, zero elsewhere).
    pub fn as_scaled_identity(&self) -> Option<Poly> {
        if self.rows != self.cols {
            return None;
        }
        let d = self.at(0, 0);
        for i in 0..self.rows {
            for j in 0..self.cols {
                let e = self.at(i, j);
                if (i == j && e != d) || (i != j && !e.is_zero()) {
                    return None;
                }
            }
        }
        Some(d.clone())
    }
}

/// True when `c` is zero or a finite, non-zero `f64`, so the generated code, which computes in
/// `f64`, keeps its value (neither overflowing to infinity nor vanishing).
pub fn fits_f64(c: &Coeff) -> bool {
    c.is_zero() || c.to_f64().is_some_and(|v| v.is_finite() && v != 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(i: u8) -> Poly {
        Poly::sym(Sym::Q(0, i))
    }

    #[test]
    fn like_terms_and_cancellation() {
        let a = q(0).add(&q(1));
        let b = q(0).sub(&q(1));
        // (x + y)(x - y) = x² - y²
        let p = a.mul(&b);
        assert_eq!(p.len(), 2);
        assert_eq!(p.sub(&q(0).pow(2)).add(&q(1).pow(2)), Poly::zero());
    }

    #[test]
    fn derivative_of_power() {
        let p = q(0).pow(3).scale(&int(2));
        let d = p.diff(Sym::Q(0, 0));
        assert_eq!(d, q(0).pow(2).scale(&int(6)));
        assert!(p.diff(Sym::Q(0, 1)).is_zero());
    }

    #[test]
    fn scaled_identity_is_recognised() {
        let mut m = PMat::identity(2).scale(&q(0));
        assert_eq!(m.as_scaled_identity(), Some(q(0)));
        *m.at_mut(0, 1) = q(1);
        assert_eq!(m.as_scaled_identity(), None);
    }
}
