//! Why a point, a configuration, a state, a parameter or an input was rejected.

use core::fmt;

use super::{TANGENCY_TOLERANCE, UNIT_TOLERANCE};
use crate::model::{Manifold, ParameterKind};

/// Why a single point or tangent vector was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointError {
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// The vector is zero and has no direction to normalise to.
    Zero,
    /// The norm differs from 1 by more than [`UNIT_TOLERANCE`].
    NotUnit {
        /// The norm found.
        norm: f64,
    },
    /// The velocity has a normal component beyond [`TANGENCY_TOLERANCE`].
    NotTangent {
        /// The normal component `qᵀ v` found.
        dot: f64,
    },
}

impl fmt::Display for PointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PointError::NonFinite => write!(f, "a coordinate is not finite"),
            PointError::Zero => write!(f, "the vector is zero and has no direction"),
            PointError::NotUnit { norm } => write!(
                f,
                "the norm is {norm}, not 1 (tolerance {UNIT_TOLERANCE:e}); use a normalising constructor"
            ),
            PointError::NotTangent { dot } => write!(
                f,
                "the velocity is not tangent: its component along the point is {dot} \
                 (tolerance {TANGENCY_TOLERANCE:e} relative to max(1, |v|)); use a projecting constructor"
            ),
        }
    }
}

impl core::error::Error for PointError {}

/// Why a configuration, a state, a model's parameters or an input was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateError {
    /// One link of the configuration or its velocity is invalid.
    Link {
        /// The link (0-based, chain order).
        link: usize,
        /// What is wrong with it.
        error: PointError,
    },
    /// A velocity coordinate is NaN or infinite.
    NonFiniteVelocity {
        /// The ambient coordinate.
        index: usize,
    },
    /// The links' ambient dimensions do not add up to the vector's length.
    Dimension {
        /// Σ ambient dimensions of the manifolds.
        expected: usize,
        /// The vector's length `NQ`.
        found: usize,
    },
    /// The manifolds of a configuration or state differ from those of the model it is used with.
    Manifolds {
        /// The model's name.
        model: &'static str,
    },
    /// A link given as a point lies on the wrong sphere.
    ManifoldMismatch {
        /// The link (0-based).
        link: usize,
        /// The manifold the layout asks for.
        expected: Manifold,
        /// The manifold of the point given.
        found: Manifold,
    },
    /// The number of links given differs from the layout's.
    LinkCount {
        /// Links in the layout.
        expected: usize,
        /// Links given.
        found: usize,
    },
    /// A model parameter is not a valid value of its kind.
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its kind.
        kind: ParameterKind,
        /// The value found.
        value: f64,
    },
    /// An input (torque) is NaN or infinite.
    NonFiniteInput {
        /// The input's index.
        index: usize,
    },
    /// The model returned a non-finite result from valid arguments.
    NonFiniteResult,
}

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StateError::Link { link, error } => write!(f, "link {link}: {error}"),
            StateError::NonFiniteVelocity { index } => {
                write!(f, "velocity coordinate {index} is not finite")
            }
            StateError::Dimension { expected, found } => write!(
                f,
                "the links need {expected} ambient coordinates but the vector has {found}"
            ),
            StateError::Manifolds { model } => write!(
                f,
                "the state's manifolds are not those of the model {model}"
            ),
            StateError::ManifoldMismatch {
                link,
                expected,
                found,
            } => write!(
                f,
                "link {link} lies on {}, but the layout asks for {}",
                found.name(),
                expected.name()
            ),
            StateError::LinkCount { expected, found } => {
                write!(f, "expected {expected} links, got {found}")
            }
            StateError::InvalidParameter { name, kind, value } => {
                let want = match kind {
                    ParameterKind::Mass => "a positive, finite mass",
                    ParameterKind::Length => "a positive, finite length",
                    ParameterKind::Real => "a finite number",
                    ParameterKind::Inertia => "a non-negative, finite moment of inertia",
                    ParameterKind::Damping => "a non-negative, finite damping coefficient",
                    ParameterKind::Resistance => "a positive, finite resistance",
                    ParameterKind::MotorConstant => "a positive, finite motor constant",
                };
                write!(f, "parameter {name} = {value} is not {want}")
            }
            StateError::NonFiniteInput { index } => write!(f, "input {index} is not finite"),
            StateError::NonFiniteResult => {
                write!(f, "the model returned a non-finite result")
            }
        }
    }
}

impl core::error::Error for StateError {}
