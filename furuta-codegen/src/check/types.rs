//! The checked model and its parts: what the checker hands to the mechanics.

use crate::parse::ast::{BinOp, Extent};
use num_rational::BigRational;
use proc_macro2::TokenStream;
use std::collections::HashMap;
use syn::{Attribute, Ident, Visibility};

/// The manifold a link lives on.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Manifold {
    /// The unit circle in R².
    S1,
    /// The unit sphere in R³.
    S2,
}

impl Manifold {
    /// Ambient dimension (2 for S¹ ⊂ R², 3 for S² ⊂ R³).
    pub fn ambient(self) -> usize {
        match self {
            Manifold::S1 => 2,
            Manifold::S2 => 3,
        }
    }
    /// Dimension of the manifold (its degrees of freedom): 1 for S¹, 2 for S².
    pub fn dim(self) -> usize {
        self.ambient() - 1
    }
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Manifold::S1 => "S1",
            Manifold::S2 => "S2",
        }
    }
}

/// What a parameter measures; masses and lengths must be positive.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum ParamKind {
    /// Positive mass.
    Mass,
    /// Positive length.
    Length,
    /// Any finite real.
    Real,
    /// Non-negative moment of inertia.
    Inertia,
    /// Non-negative viscous friction coefficient.
    Damping,
    /// Positive armature resistance.
    Resistance,
    /// Positive motor constant (torque or back-EMF).
    MotorConstant,
}

impl ParamKind {
    /// Every kind, for parsing.
    pub const ALL: [ParamKind; 7] = [
        ParamKind::Mass,
        ParamKind::Length,
        ParamKind::Real,
        ParamKind::Inertia,
        ParamKind::Damping,
        ParamKind::Resistance,
        ParamKind::MotorConstant,
    ];

    /// The keyword.
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Mass => "mass",
            ParamKind::Length => "length",
            ParamKind::Real => "real",
            ParamKind::Inertia => "inertia",
            ParamKind::Damping => "damping",
            ParamKind::Resistance => "resistance",
            ParamKind::MotorConstant => "motor_constant",
        }
    }

    /// The name of the matching `furuta_core::ParameterKind` variant.
    pub fn runtime_name(self) -> &'static str {
        match self {
            ParamKind::Mass => "Mass",
            ParamKind::Length => "Length",
            ParamKind::Real => "Real",
            ParamKind::Inertia => "Inertia",
            ParamKind::Damping => "Damping",
            ParamKind::Resistance => "Resistance",
            ParamKind::MotorConstant => "MotorConstant",
        }
    }

    /// True for kinds whose values must be positive (rather than non-negative or any real).
    pub fn positive(self) -> bool {
        matches!(
            self,
            ParamKind::Mass | ParamKind::Length | ParamKind::Resistance | ParamKind::MotorConstant
        )
    }

    /// True for kinds whose values must be non-negative.
    pub fn non_negative(self) -> bool {
        matches!(self, ParamKind::Inertia | ParamKind::Damping)
    }
}

/// The DSL's fixed matrices.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum FixedMatrix {
    /// `C = [e1 e2]` (3 × 2): embeds the plane of an S¹ link as the horizontal plane.
    C,
    /// `D = [0 e3]` (3 × 2): takes a plane vector's second component to the vertical.
    D,
    /// `S` (2 × 2): the rotation by a quarter turn, `S q ⊥ q` for `q` on S¹.
    S,
}

impl FixedMatrix {
    /// Every fixed matrix, for name lookup.
    pub const ALL: [FixedMatrix; 3] = [FixedMatrix::C, FixedMatrix::D, FixedMatrix::S];

    /// Its name in the DSL.
    pub fn name(self) -> &'static str {
        match self {
            FixedMatrix::C => "C",
            FixedMatrix::D => "D",
            FixedMatrix::S => "S",
        }
    }

    /// Its rows and columns.
    pub fn shape(self) -> (usize, usize) {
        match self {
            FixedMatrix::C | FixedMatrix::D => (3, 2),
            FixedMatrix::S => (2, 2),
        }
    }

    /// The matrix of that name, if any.
    pub fn from_name(n: &str) -> Option<FixedMatrix> {
        FixedMatrix::ALL.into_iter().find(|f| f.name() == n)
    }
}

/// A typed expression: shapes are resolved, names bound.
#[derive(Clone, Debug)]
pub enum TExpr {
    /// An exact number.
    Num(BigRational),
    /// A parameter, by index.
    Param(usize),
    /// A link's ambient vector, by index.
    Link(usize),
    /// One of the DSL's fixed matrices.
    Fixed(FixedMatrix),
    /// `e_index` in R^dim.
    Basis {
        /// 1-based index of the basis vector.
        index: usize,
        /// Its resolved dimension.
        dim: usize,
    },
    /// The identity of the given size.
    Identity(usize),
    /// The hat map of a vector of R³.
    Hat(Box<TExpr>),
    /// Negation.
    Neg(Box<TExpr>),
    /// Transposition.
    Transpose(Box<TExpr>),
    /// A binary operation.
    Bin(BinOp, Box<TExpr>, Box<TExpr>),
}

impl TExpr {
    /// True when the expression mentions a link (is not a function of the parameters only).
    pub fn mentions_link(&self) -> bool {
        match self {
            TExpr::Link(_) => true,
            TExpr::Num(_)
            | TExpr::Param(_)
            | TExpr::Fixed(_)
            | TExpr::Basis { .. }
            | TExpr::Identity(_) => false,
            TExpr::Hat(a) | TExpr::Neg(a) | TExpr::Transpose(a) => a.mentions_link(),
            TExpr::Bin(_, a, b) => a.mentions_link() || b.mentions_link(),
        }
    }
}

/// A checked parameter.
pub struct Param {
    /// Its name.
    pub name: Ident,
    /// What it measures.
    pub kind: ParamKind,
    /// Its default value.
    pub default: f64,
    /// Its doc comments.
    pub docs: Vec<Attribute>,
}

/// A checked link.
pub struct Link {
    /// Its name.
    pub name: Ident,
    /// The manifold it lives on.
    pub manifold: Manifold,
    /// Its doc comments.
    pub docs: Vec<Attribute>,
}

/// A checked point mass.
pub struct Mass {
    /// Its name.
    pub name: Ident,
    /// Its mass (parameters only).
    pub mass: TExpr,
    /// Where the mass expression was written.
    pub mass_span: Extent,
    /// Its position (a vector of R³).
    pub position: TExpr,
    /// Where the position was written.
    pub position_span: Extent,
}

/// A checked torque.
pub struct Torque {
    /// Its name.
    pub name: Ident,
    /// Index of the S¹ link it acts on.
    pub link: usize,
    /// Its doc comments.
    pub docs: Vec<Attribute>,
}

/// The rotational inertia of a body, whose centre of mass is one of the model's masses.
pub struct Rotation {
    /// The body's name.
    pub name: Ident,
    /// Index of its centre of mass in [`Checked::masses`].
    pub mass: usize,
    /// Its axes and moments.
    pub kind: RotationKind,
}

/// How a body's rotational kinetic energy is given.
pub enum RotationKind {
    /// The columns `r_k` of its rotation (proven orthonormal and right-handed on the manifold)
    /// and the principal moments `J_k` along them.
    Frame {
        /// The three axes (vectors of R³).
        axes: Vec<TExpr>,
        /// The three moments (parameters only).
        moments: Vec<TExpr>,
    },
    /// An axisymmetric body: its unit symmetry axis and transverse moment.
    Axis {
        /// The axis (a vector of R³, proven unit on the manifold).
        axis: TExpr,
        /// The transverse moment (parameters only).
        moment: TExpr,
    },
}

/// Viscous friction on a link's joint.
pub struct Friction {
    /// The coefficient (parameters only).
    pub coefficient: TExpr,
    /// Index of the link.
    pub link: usize,
}

/// A DC motor driven by a voltage input.
pub struct Motor {
    /// The voltage input's name.
    pub name: Ident,
    /// Index of the S¹ link it drives.
    pub link: usize,
    /// Torque constant (parameters only).
    pub kt: TExpr,
    /// Back-EMF constant (parameters only).
    pub km: TExpr,
    /// Index into [`Checked::derived`] of `1/Rm`.
    pub inv_rm: usize,
    /// Its doc comments.
    pub docs: Vec<Attribute>,
}

/// A derived parameter: a non-polynomial function of the parameters, computed once at the top of
/// each generated method that uses it (symbol [`crate::symbolic::poly::Sym::Derived`]).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Derived {
    /// `1 / p` of a positive parameter `p`, by index.
    Reciprocal(usize),
}

/// The checked model.
pub struct Checked {
    /// Path of the runtime crate.
    pub krate: TokenStream,
    /// The model's attributes (doc comments).
    pub attrs: Vec<Attribute>,
    /// The model type's visibility.
    pub vis: Visibility,
    /// The model type's name.
    pub name: Ident,
    /// Parameters in declaration order.
    pub params: Vec<Param>,
    /// Links in chain order.
    pub links: Vec<Link>,
    /// Point masses.
    pub masses: Vec<Mass>,
    /// The gravity expression, if any.
    pub gravity: Option<TExpr>,
    /// Torques in input order.
    pub torques: Vec<Torque>,
    /// Rotational inertia of the bodies (their centres of mass are among `masses`).
    pub rotations: Vec<Rotation>,
    /// Joint friction.
    pub friction: Vec<Friction>,
    /// Motors; their voltages are the inputs after the torques.
    pub motors: Vec<Motor>,
    /// Derived parameters.
    pub derived: Vec<Derived>,
}

/// A declared name.
#[derive(Clone, Copy, Debug)]
pub enum Name {
    /// A parameter, by index.
    Param(usize),
    /// A link, by index.
    Link(usize),
    /// A point mass.
    Mass,
    /// A torque.
    Torque,
    /// A definition, by index.
    Definition(usize),
    /// A parameter or link given a name of the DSL (reported): its uses are skipped silently
    /// rather than read with either meaning, which would only produce follow-on errors.
    Reserved,
}

/// Names in scope, and the ambient dimension of each link (`None` when its manifold is unknown,
/// which was reported already).
pub struct Scope {
    pub(super) names: HashMap<String, Name>,
    /// Ambient dimension of each link (`None` for an invalid manifold).
    pub links: Vec<Option<usize>>,
    /// The definitions, as they are checked in order.
    pub definitions: Vec<DefinitionState>,
}

/// Where the checker is with a definition.
#[derive(Clone)]
pub enum DefinitionState {
    /// Not checked yet: a use of it comes before it.
    Pending,
    /// Its expression had errors (reported): uses are skipped silently.
    Failed,
    /// Checked: the typed expression and its shape (`None` for a scalar).
    Ready(TExpr, Option<(usize, usize)>),
}

impl Scope {
    /// Looks a name up.
    pub fn lookup(&self, n: &str) -> Option<Name> {
        self.names.get(n).copied()
    }
}
