//! Shape inference for position expressions: every subexpression is a scalar or an `r × c`
//! matrix (vectors are `n × 1`). `eᵢ` and `I` take their dimension from context, found by
//! unification; an unresolved or out-of-range dimension is an error at the user's token.

use super::{FixedMatrix, Name, Scope, TExpr};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast::{BinOp, Expr, Extent};
use crate::parse::number::parse_decimal;
use crate::symbolic::poly::fits_f64;
use proc_macro2::Span;
use std::fmt;

/// A dimension: an index into the unification table.
type DimId = usize;

#[derive(Clone, Copy, Debug)]
enum Shape {
    Scalar,
    Mat(DimId, DimId),
}

/// Union–find over dimensions, each class optionally bound to a number.
#[derive(Default)]
struct Dims {
    parent: Vec<usize>,
    value: Vec<Option<usize>>,
}

impl Dims {
    fn var(&mut self) -> DimId {
        self.parent.push(self.parent.len());
        self.value.push(None);
        self.parent.len() - 1
    }
    fn known(&mut self, n: usize) -> DimId {
        let d = self.var();
        self.value[d] = Some(n);
        d
    }
    fn find(&mut self, d: DimId) -> DimId {
        let mut r = d;
        while self.parent[r] != r {
            r = self.parent[r];
        }
        self.parent[d] = r;
        r
    }
    fn get(&mut self, d: DimId) -> Option<usize> {
        let r = self.find(d);
        self.value[r]
    }
    /// Unifies; false on a clash of two different known values.
    fn unify(&mut self, a: DimId, b: DimId) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return true;
        }
        match (self.value[ra], self.value[rb]) {
            (Some(x), Some(y)) if x != y => false,
            (va, vb) => {
                self.parent[rb] = ra;
                self.value[ra] = va.or(vb);
                true
            }
        }
    }
}

struct ShowShape(Option<usize>, Option<usize>, bool);

impl fmt::Display for ShowShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.2 {
            return f.write_str(msg::what::SCALAR);
        }
        let d = |x: Option<usize>| x.map_or("?".to_string(), |v| v.to_string());
        match (self.0, self.1) {
            (Some(r), Some(1)) => write!(f, "a vector of R{}", crate::errors::sup(r)),
            (Some(1), Some(c)) => write!(f, "a row vector of length {c}"),
            (r, c) => write!(f, "a {}×{} matrix", d(r), d(c)),
        }
    }
}

/// Pending parts of the typed tree, resolved after unification.
enum Pre {
    Num(num_rational::BigRational),
    Param(usize),
    Link(usize),
    Fixed(FixedMatrix),
    Basis {
        index: usize,
        dim: DimId,
        span: Span,
        name: String,
    },
    Identity {
        dim: DimId,
        span: Span,
    },
    Hat(Box<Pre>),
    Neg(Box<Pre>),
    Transpose(Box<Pre>),
    Bin(BinOp, Box<Pre>, Box<Pre>),
    /// A definition's checked expression, inlined.
    Typed(TExpr),
    Bad,
}

/// The result of checking an expression: its typed tree and its shape (rows, cols), `None` for a
/// scalar.
pub struct Typed {
    /// The typed tree.
    pub expr: TExpr,
    /// Rows and columns, `None` for a scalar.
    pub shape: Option<(usize, usize)>,
}

/// Infers shapes; `expect` fixes the result's shape when given (rows, cols).
pub fn check_expr(
    e: &Expr,
    scope: &Scope,
    expect: Option<(usize, usize)>,
    cx: &mut Diagnostics,
) -> Option<Typed> {
    let mut inf = Infer {
        dims: Dims::default(),
        cx,
        scope,
        failed: false,
    };
    let (pre, shape) = inf.walk(e);
    if inf.failed {
        return None;
    }
    if let (Some((r, c)), Shape::Mat(a, b)) = (expect, shape) {
        let (kr, kc) = (inf.dims.known(r), inf.dims.known(c));
        if !inf.dims.unify(a, kr) || !inf.dims.unify(b, kc) {
            // Reported by the caller, which knows what the expression is for.
        }
    }
    let shape_out = match shape {
        Shape::Scalar => None,
        Shape::Mat(a, b) => match (inf.dims.get(a), inf.dims.get(b)) {
            (Some(r), Some(c)) => Some((r, c)),
            _ => Some((0, 0)),
        },
    };
    let expr = inf.resolve(pre)?;
    Some(Typed {
        expr,
        shape: shape_out,
    })
}

/// Describes a checked shape for messages.
pub fn describe(shape: Option<(usize, usize)>) -> String {
    match shape {
        None => ShowShape(None, None, true).to_string(),
        Some((r, c)) => ShowShape(Some(r), Some(c), false).to_string(),
    }
}

struct Infer<'a> {
    dims: Dims,
    cx: &'a mut Diagnostics,
    scope: &'a Scope,
    failed: bool,
}

impl Infer<'_> {
    fn show(&mut self, s: Shape) -> ShowShape {
        match s {
            Shape::Scalar => ShowShape(None, None, true),
            Shape::Mat(a, b) => ShowShape(self.dims.get(a), self.dims.get(b), false),
        }
    }

    fn mat(&mut self, r: usize, c: usize) -> Shape {
        Shape::Mat(self.dims.known(r), self.dims.known(c))
    }

    fn fail(&mut self, span: Span, m: String) -> (Pre, Shape) {
        self.cx.error(span, m);
        self.failed = true;
        (Pre::Bad, Shape::Scalar)
    }

    fn fail_at(&mut self, extent: Extent, m: String) -> (Pre, Shape) {
        self.cx.error_at(extent, m);
        self.failed = true;
        (Pre::Bad, Shape::Scalar)
    }

    /// Fails without a message: the cause was reported already (e.g. a link's unknown manifold).
    fn fail_silently(&mut self) -> (Pre, Shape) {
        self.failed = true;
        (Pre::Bad, Shape::Scalar)
    }

    fn walk(&mut self, e: &Expr) -> (Pre, Shape) {
        match e {
            Expr::Number { text, span } => match parse_decimal(text) {
                Some(c) if fits_f64(&c) => (Pre::Num(c), Shape::Scalar),
                Some(_) => self.fail(*span, msg::number_out_of_range(text)),
                None => self.fail(*span, msg::bad_number(text)),
            },
            Expr::Name(id) => self.name(id),
            Expr::Paren { arg, .. } => self.walk(arg),
            Expr::Hat { name, arg, .. } => self.hat(name, arg),
            Expr::Neg { arg, .. } => {
                let (p, s) = self.walk(arg);
                (Pre::Neg(Box::new(p)), s)
            }
            Expr::Transpose { arg, .. } => {
                let (p, s) = self.walk(arg);
                let s = match s {
                    Shape::Scalar => Shape::Scalar,
                    Shape::Mat(a, b) => Shape::Mat(b, a),
                };
                (Pre::Transpose(Box::new(p)), s)
            }
            Expr::Binary { op, lhs, rhs, .. } => self.binary(e, *op, lhs, rhs),
        }
    }

    /// A name: a declared parameter, link or definition, or one of the DSL's.
    fn name(&mut self, id: &syn::Ident) -> (Pre, Shape) {
        let s = id.to_string();
        match self.scope.lookup(&s) {
            Some(Name::Param(i)) => (Pre::Param(i), Shape::Scalar),
            Some(Name::Link(i)) => match self.scope.links[i] {
                Some(d) => (Pre::Link(i), self.mat(d, 1)),
                None => self.fail_silently(),
            },
            Some(Name::Reserved) => self.fail_silently(),
            Some(Name::Definition(i)) => match &self.scope.definitions[i] {
                super::DefinitionState::Ready(t, shape) => {
                    let sh = match shape {
                        None => Shape::Scalar,
                        Some((r, c)) => self.mat(*r, *c),
                    };
                    (Pre::Typed(t.clone()), sh)
                }
                super::DefinitionState::Failed => self.fail_silently(),
                super::DefinitionState::Pending => {
                    self.fail(id.span(), msg::used_before_definition(&s))
                }
            },
            Some(Name::Mass) | Some(Name::Torque) | None => {
                match (FixedMatrix::from_name(&s), s.as_str()) {
                    (Some(f), _) => {
                        let (r, c) = f.shape();
                        (Pre::Fixed(f), self.mat(r, c))
                    }
                    (None, "I") => {
                        let d = self.dims.var();
                        (
                            Pre::Identity {
                                dim: d,
                                span: id.span(),
                            },
                            Shape::Mat(d, d),
                        )
                    }
                    _ if s.len() >= 2
                        && s.starts_with('e')
                        && s[1..].chars().all(|c| c.is_ascii_digit()) =>
                    {
                        let index: usize = s[1..].parse().unwrap_or(0);
                        if index == 0 || index > 3 {
                            return self.fail(id.span(), msg::bad_basis(&s));
                        }
                        let d = self.dims.var();
                        let one = self.dims.known(1);
                        (
                            Pre::Basis {
                                index,
                                dim: d,
                                span: id.span(),
                                name: s.clone(),
                            },
                            Shape::Mat(d, one),
                        )
                    }
                    _ => self.fail(id.span(), msg::unknown_name(&s)),
                }
            }
        }
    }

    /// `S(v)`, the hat map of a vector of R³ (no other name is a function).
    fn hat(&mut self, name: &syn::Ident, arg: &Expr) -> (Pre, Shape) {
        if name != FixedMatrix::S.name() {
            return self.fail(name.span(), msg::hat_not_function(name));
        }
        let failed_before = std::mem::take(&mut self.failed);
        let (p, s) = self.walk(arg);
        if std::mem::replace(&mut self.failed, true) {
            // The argument's own error is the one to read.
            return (Pre::Bad, Shape::Scalar);
        }
        self.failed = failed_before;
        match s {
            Shape::Mat(r, c) => {
                let (k3, k1) = (self.dims.known(3), self.dims.known(1));
                if self.dims.unify(r, k3) && self.dims.unify(c, k1) {
                    (Pre::Hat(Box::new(p)), self.mat(3, 3))
                } else {
                    let sh = self.show(s).to_string();
                    self.fail_at(arg.extent(), msg::hat_arg(sh))
                }
            }
            Shape::Scalar => self.fail_at(arg.extent(), msg::hat_arg(msg::what::SCALAR)),
        }
    }

    /// `lhs op rhs`: shapes unified for sums, inner dimensions for products.
    fn binary(&mut self, e: &Expr, op: BinOp, lhs: &Expr, rhs: &Expr) -> (Pre, Shape) {
        let (pl, sl) = self.walk(lhs);
        let (pr, sr) = self.walk(rhs);
        if self.failed {
            return (Pre::Bad, Shape::Scalar);
        }
        let node = Pre::Bin(op, Box::new(pl), Box::new(pr));
        match op {
            BinOp::Add | BinOp::Sub => match (sl, sr) {
                (Shape::Scalar, Shape::Scalar) => (node, Shape::Scalar),
                (Shape::Mat(a, b), Shape::Mat(c, d)) => {
                    let (x, y) = (self.show(sl).to_string(), self.show(sr).to_string());
                    if self.dims.unify(a, c) && self.dims.unify(b, d) {
                        (node, sl)
                    } else {
                        self.fail_at(e.extent(), msg::add_shapes(x, y))
                    }
                }
                _ => {
                    let (x, y) = (self.show(sl).to_string(), self.show(sr).to_string());
                    self.fail_at(e.extent(), msg::add_shapes(x, y))
                }
            },
            BinOp::Mul => match (sl, sr) {
                (Shape::Scalar, s) | (s, Shape::Scalar) => (node, s),
                (Shape::Mat(a, b), Shape::Mat(c, d)) => {
                    let (x, y) = (self.show(sl).to_string(), self.show(sr).to_string());
                    if !self.dims.unify(b, c) {
                        return self.fail_at(e.extent(), msg::mul_shapes(x, y));
                    }
                    if self.dims.get(a) == Some(1) && self.dims.get(d) == Some(1) {
                        (node, Shape::Scalar)
                    } else {
                        (node, Shape::Mat(a, d))
                    }
                }
            },
        }
    }

    fn resolve(&mut self, p: Pre) -> Option<TExpr> {
        Some(match p {
            Pre::Bad => return None,
            Pre::Num(c) => TExpr::Num(c),
            Pre::Param(i) => TExpr::Param(i),
            Pre::Typed(t) => t,
            Pre::Link(i) => TExpr::Link(i),
            Pre::Fixed(n) => TExpr::Fixed(n),
            Pre::Basis {
                index,
                dim,
                span,
                name,
            } => match self.dims.get(dim) {
                None => {
                    self.cx.error(span, msg::cannot_infer(&name));
                    return None;
                }
                Some(n) if index > n => {
                    self.cx.error(span, msg::basis_out_of_range(&name, n));
                    return None;
                }
                Some(n) => TExpr::Basis { index, dim: n },
            },
            Pre::Identity { dim, span } => match self.dims.get(dim) {
                None => {
                    self.cx.error(span, msg::cannot_infer("I"));
                    return None;
                }
                Some(n) => TExpr::Identity(n),
            },
            Pre::Hat(a) => TExpr::Hat(Box::new(self.resolve(*a)?)),
            Pre::Neg(a) => TExpr::Neg(Box::new(self.resolve(*a)?)),
            Pre::Transpose(a) => TExpr::Transpose(Box::new(self.resolve(*a)?)),
            Pre::Bin(op, a, b) => {
                let a = self.resolve(*a);
                let b = self.resolve(*b);
                TExpr::Bin(op, Box::new(a?), Box::new(b?))
            }
        })
    }
}
