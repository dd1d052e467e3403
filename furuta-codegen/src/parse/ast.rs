//! The parsed model: the DSL's syntax tree, every node keeping the tokens it came from.

use proc_macro2::{Span, TokenStream};
use syn::{Attribute, Ident, Visibility};

/// A whole `pendulum!` invocation.
pub struct Model {
    /// Path to the runtime crate (`$crate` of `furuta_core::pendulum!`).
    pub krate: TokenStream,
    /// Outer attributes, doc comments among them.
    pub attrs: Vec<Attribute>,
    /// Visibility of the generated type.
    pub vis: Visibility,
    /// Name of the generated type.
    pub name: Ident,
    /// The sections in order, each with the span of its keyword.
    pub sections: Vec<(Span, Section)>,
}

/// One `keyword { … }` or `keyword expr;` block of a model body.
pub enum Section {
    /// `parameters { … }`
    Parameters(Vec<Parameter>),
    /// `links { … }`
    Links(Vec<Link>),
    /// `masses { … }`
    Masses(Vec<Mass>),
    /// `gravity expr;`
    Gravity(Expr),
    /// `torques { … }`
    Torques(Vec<Torque>),
    /// `bodies { … }`
    Bodies(Vec<Body>),
    /// `friction { … }`
    Friction(Vec<Friction>),
    /// `motors { … }`
    Motors(Vec<Motor>),
    /// `definitions { … }`
    Definitions(Vec<Definition>),
}

/// `r2 = (e1^T * q2) * C * S * q1 + (e2^T * q2) * e3`: a name for an expression, usable in the
/// sections after it (and in later definitions) as if written out.
pub struct Definition {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// The expression it stands for.
    pub value: Expr,
}

/// `m1: mass = 0.3`
pub struct Parameter {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// Its kind (`mass`, `length`, `real`).
    pub kind: Ident,
    /// Its default value.
    pub default: f64,
    /// Where the default was written.
    pub default_span: Span,
}

/// `q1: S1` (doc comments allowed, for the reader of the model file)
pub struct Link {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// Its manifold (`S1`, `S2`).
    pub manifold: Ident,
}

/// `tip: m1 at L1 * C * q1`
pub struct Mass {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// Its mass.
    pub mass: Expr,
    /// Its position.
    pub position: Expr,
}

/// `u on q1`
pub struct Torque {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// The link it acts on.
    pub link: Ident,
}

/// `arm: m1 at l1 * C * q1 axes [C * q1, C * S * q1, e3] inertia [0, J1, J1]`, or an
/// axisymmetric body `rod: m at l * q axis q inertia J`.
pub struct Body {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// Its name.
    pub name: Ident,
    /// Its mass.
    pub mass: Expr,
    /// Its centre of mass.
    pub position: Expr,
    /// Its orientation and moments of inertia.
    pub rotation: BodyRotation,
}

/// How a body's orientation and inertia are declared.
pub enum BodyRotation {
    /// `axes [a, b, c] inertia [Ja, Jb, Jc]`: the columns of the rotation (body axes in the
    /// world) and the principal moments about the centre of mass along them.
    Frame {
        /// The `axes` keyword.
        keyword: Span,
        /// The three axes.
        axes: Vec<Expr>,
        /// The bracket around the axes.
        axes_span: Span,
        /// The three principal moments.
        moments: Vec<Expr>,
        /// The bracket around the moments.
        moments_span: Span,
    },
    /// `axis u inertia J`: an axisymmetric body about the unit vector `u` with transverse moment
    /// `J` (no spin about its own axis).
    Axis {
        /// The `axis` keyword.
        keyword: Span,
        /// The symmetry axis.
        axis: Expr,
        /// The transverse moment.
        moment: Expr,
    },
}

/// `b1 on q1`: viscous friction on a joint.
pub struct Friction {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// The damping coefficient.
    pub coefficient: Expr,
    /// The link whose joint it damps.
    pub link: Ident,
}

/// `V on q1 (kt = kt, km = km, Rm = Rm)`: a voltage input driving a DC motor on an S¹ link.
pub struct Motor {
    /// Doc comments.
    pub docs: Vec<Attribute>,
    /// The input's name.
    pub name: Ident,
    /// The link it drives.
    pub link: Ident,
    /// `(key, value)` pairs as written, keys among `kt`, `km`, `Rm`.
    pub constants: Vec<(Ident, Expr)>,
    /// The parentheses around the constants.
    pub paren: Span,
}

/// An expression of the position language.
pub enum Expr {
    /// A number literal, kept as written so that it converts exactly.
    Number {
        /// The literal's digits.
        text: String,
        /// Where it was written.
        span: Span,
    },
    /// A name: parameter, link, constant matrix (`C`, `D`, `S`, `I`) or basis vector (`e1`…).
    Name(Ident),
    /// `S(v)`: the hat map of a vector of R³.
    Hat {
        /// The function name (`S`).
        name: Ident,
        /// The parentheses.
        paren: Span,
        /// The argument.
        arg: Box<Expr>,
    },
    /// `(e)`, kept so that messages about the whole expression cover the parentheses.
    Paren {
        /// The parentheses.
        span: Span,
        /// The expression inside.
        arg: Box<Expr>,
    },
    /// Negation.
    Neg {
        /// The `-` token.
        span: Span,
        /// The operand.
        arg: Box<Expr>,
    },
    /// Transposition `^T`.
    Transpose {
        /// The `^`.
        span: Span,
        /// The `T`.
        t: Span,
        /// The operand.
        arg: Box<Expr>,
    },
    /// A binary operation.
    Binary {
        /// The operator.
        op: BinOp,
        /// The operator's token.
        span: Span,
        /// Left operand.
        lhs: Box<Expr>,
        /// Right operand.
        rhs: Box<Expr>,
    },
}

/// Binary operators of the position language.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
}

/// The tokens an expression covers: the spans of its first and last tokens.
#[derive(Clone, Copy, Debug)]
pub struct Extent {
    /// Span of the first token.
    pub first: Span,
    /// Span of the last token.
    pub last: Span,
}

impl Expr {
    /// The span that best points at this expression's operator (or its only token).
    pub fn span(&self) -> Span {
        match self {
            Expr::Number { span, .. } => *span,
            Expr::Name(id) => id.span(),
            Expr::Hat { name, .. } => name.span(),
            Expr::Paren { span, .. }
            | Expr::Neg { span, .. }
            | Expr::Transpose { span, .. }
            | Expr::Binary { span, .. } => *span,
        }
    }

    /// The whole expression, for messages about it as a whole.
    pub fn extent(&self) -> Extent {
        Extent {
            first: self.first(),
            last: self.last(),
        }
    }

    fn first(&self) -> Span {
        match self {
            Expr::Binary { lhs, .. } => lhs.first(),
            Expr::Transpose { arg, .. } => arg.first(),
            _ => self.span(),
        }
    }

    fn last(&self) -> Span {
        match self {
            Expr::Number { span, .. } | Expr::Paren { span, .. } => *span,
            Expr::Name(id) => id.span(),
            Expr::Hat { paren, .. } => *paren,
            Expr::Transpose { t, .. } => *t,
            Expr::Neg { arg, .. } | Expr::Binary { rhs: arg, .. } => arg.last(),
        }
    }
}
