//! Runtime of furuta: the types the generated pendulum dynamics target, and the
//! [`pendulum!`] macro that generates them.
//!
//! A model is declared once in the DSL; the macro derives its mechanics symbolically at compile
//! time and emits a parameter struct with straight-line methods (energies, mass blocks, F terms,
//! residual, forward dynamics and its exact Jacobians) that implements [`Model`].
//!
//! ```
//! furuta_core::pendulum! {
//!     /// A planar pendulum hanging from a fixed pivot, swinging in the vertical x–z plane.
//!     pub model Planar {
//!         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
//!         links { q: S1 }
//!         // C q lies in the horizontal plane; swap axes so the link swings vertically.
//!         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
//!         gravity g;
//!     }
//! }
//! use furuta_core::nalgebra::{SVector, Vector2};
//! let p = Planar::default();
//! // Link horizontal, at rest: gravity alone accelerates the bob downwards along the circle.
//! let q = SVector::<f64, 2>::new(1.0, 0.0);
//! let qd = SVector::<f64, 2>::zeros();
//! let qdd = p.forward_dynamics(&q, &qd, &SVector::<f64, 0>::zeros());
//! assert!((qdd - Vector2::new(0.0, -9.81 / 0.5)).norm() < 1e-12);
//! ```

//!
//! # Features
//!
//! - `std` (default): the integrators ([`integrate`]), the analyses and controllers
//!   ([`analysis`], [`control`]), [`Model::mass_positions`] and the checks of values given as
//!   text ([`state::given`]). Without it the crate is `#![no_std]`: the [`Model`] trait, the state
//!   types and their checks, and the code [`pendulum!`] generates, in any scalar type (`f32` on a
//!   microcontroller); see `docs/no-std.md`.

#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
pub mod analysis;
pub mod batch;
#[cfg(feature = "std")]
pub mod control;
pub mod estimate;
#[cfg(feature = "std")]
pub mod identify;
#[cfg(feature = "std")]
pub mod integrate;
pub mod model;
pub mod scalar;
pub mod state;

#[cfg(feature = "std")]
pub use integrate::{
    Diagnostics, DormandPrince, FixedStep, IntegrateError, Integrator, Lgvi, Rk4, Run,
};
pub use model::Regressor;
pub use model::{Jacobians, Manifold, Model, OpCount, ParameterInfo, ParameterKind};
pub use nalgebra;
pub use scalar::WithScalar;
pub use state::{
    checked_forward_dynamics, Config, S1Point, S1Tangent, S2Point, S2Tangent, State, StateError,
};

/// Items the generated code names by absolute path. Not part of the public API.
#[doc(hidden)]
pub mod __private {
    pub use furuta_derive::pendulum_impl;
    pub use nalgebra;

    /// The items the generated code writes only with the `std` feature (the trait's
    /// `mass_positions`): expands to its input with `std`, to nothing without.
    #[cfg(feature = "std")]
    #[macro_export]
    #[doc(hidden)]
    macro_rules! __with_std {
        ($($item:item)*) => { $($item)* };
    }
    /// The items the generated code writes only with the `std` feature: without it, nothing.
    #[cfg(not(feature = "std"))]
    #[macro_export]
    #[doc(hidden)]
    macro_rules! __with_std {
        ($($item:item)*) => {};
    }
    pub use crate::__with_std as with_std;
    #[cfg(feature = "std")]
    pub use std::vec::Vec;

    /// Converts a constant of the generated code to the scalar type (free for `f64`).
    #[inline(always)]
    #[must_use]
    pub fn c<T: crate::batch::LaneField>(x: f64) -> T {
        T::from_f64(x)
    }
}

/// Declares a pendulum model and generates its dynamics.
///
/// # The DSL
///
/// ```text
/// /// Doc comment: its first paragraph is the model's one-line description.
/// pub model Name {
///     parameters { name: kind = default, … }   // kind: mass | length | real | inertia |
///                                               // damping | resistance | motor_constant
///     links { name: S1 | S2, … }                // in chain order; the state is their ambient coordinates
///     definitions { name = expr, … }            // optional; names for expressions, read in order
///     masses { name: mass_expr at position_expr, … }
///     gravity expr;                             // optional; U = Σ m g e3ᵀ x
///     torques { name on s1_link, … }            // optional; generalized force u S q
///     bodies {                                  // optional; rigid bodies
///         name: mass_expr at centre_expr axes [r1, r2, r3] inertia [J1, J2, J3],
///         name: mass_expr at centre_expr axis u inertia J,   // axisymmetric about u
///     }
///     friction { damping_expr on link, … }      // optional; −b ω S q on S1, −b q̇ on S2
///     motors { V on s1_link (kt = …, km = …, Rm = resistance_param), … }  // voltage inputs
/// }
/// ```
///
/// Positions are vectors of R³ written with the parameters, the links, `C = [e1 e2]` (3×2),
/// `D = [0 e3]` (3×2), `S` (rotation by +90°, 2×2), `I` (identity, size from context), the basis
/// vectors `e1`, `e2`, `e3` (size from context), the hat map `S(v)` of a vector of R³, `+`, `-`,
/// `*` (scalar, matrix and matrix–vector products) and transposition `^T`, so the paper's
/// `e1ᵀ q2` is `e1^T * q2`. Numbers are read exactly (`0.5` is ½).
///
/// Every error is reported at the offending tokens; see the crate's `tests/ui` for each
/// diagnostic. A mass whose position depends on no link is an error (it adds nothing), as is a
/// link that moves no mass (the mass matrix would be singular everywhere). A body's axes must be
/// a rotation wherever the links are unit vectors, which the macro proves symbolically. See
/// `docs/models.md` for a guide.
#[macro_export]
macro_rules! pendulum {
    ($($tt:tt)*) => {
        $crate::__private::pendulum_impl! { $crate; $($tt)* }
    };
}
