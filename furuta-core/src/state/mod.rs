//! Points of S¹ and S², their tangent vectors, and the configuration and state of a model.
//!
//! The generated [`Model`](crate::Model) methods take raw ambient vectors and trust them: they are the
//! unchecked, zero-cost fast path. The types here carry the invariants instead:
//!
//! - [`S1Point`] / [`S2Point`] (aliases of [`SpherePoint`]) are unit vectors of R² / R³;
//! - [`S1Tangent`] / [`S2Tangent`] (aliases of [`SphereTangent`]) are vectors tangent to such a
//!   point;
//! - [`Config`] is a point of a product of spheres laid out as a model's
//!   [`MANIFOLDS`](crate::Model::MANIFOLDS), stacked link by link in one ambient `SVector<f64, NQ>`;
//! - [`State`] is a point of its tangent bundle: a [`Config`] and a velocity tangent to every link.
//!
//! Each type has a checked constructor (`new`, returning a [`Result`]), a renormalising or
//! projecting one (`new_normalize`, `new_projected`) and `new_unchecked`. The checked constructors
//! accept a vector whose norm is within [`UNIT_TOLERANCE`] of 1 and a velocity whose normal
//! component is within [`TANGENCY_TOLERANCE`] (relative, see there); they keep the vector as given
//! (no silent renormalisation). [`checked_forward_dynamics`] validates parameters and inputs before
//! calling the model.
//!
//! ```
//! use furuta_core::state::{S1Point, State};
//! use furuta_core::nalgebra::{Vector2, Vector4};
//! # furuta_core::pendulum! {
//! #     /// Two planar links.
//! #     pub model Double {
//! #         parameters { m: mass = 1.0, l: length = 1.0, g: real = 9.81 }
//! #         links { a: S1, b: S1 }
//! #         masses { p: m at l * (e1^T * a) * e1 + l * (e2^T * a) * e3,
//! #                  r: m at l * (e1^T * a) * e1 + l * (e2^T * a) * e3 + l * (e1^T * b) * e1 + l * (e2^T * b) * e3 }
//! #         gravity g;
//! #     }
//! # }
//! let model = Double::<f64>::default();
//! // A checked point: the norm must be 1 within the tolerance.
//! assert!(S1Point::new(Vector2::new(0.6, 0.8)).is_ok());
//! assert!(S1Point::new(Vector2::new(0.6, 0.9)).is_err());
//! // A state of the model: unit links, velocities tangent to them.
//! let q = Vector4::new(1.0, 0.0, 0.0, -1.0);
//! let qd = Vector4::new(0.0, 2.0, 0.5, 0.0);
//! let s = State::for_model(&model, q, qd).unwrap();
//! assert_eq!(s.q(), &q);
//! // A velocity with a normal component is rejected, or projected on request.
//! let bad = Vector4::new(0.1, 2.0, 0.5, 0.0);
//! assert!(State::for_model(&model, q, bad).is_err());
//! let fixed = State::new_projected(Double::<f64>::MANIFOLDS, q, bad).unwrap();
//! assert_eq!(fixed.qd(), &qd);
//! ```
//!
//! # Tolerances
//!
//! One rule for each invariant, used by every checked constructor here, by the integrators'
//! callers and by the command line ([`check_point`], [`check_tangent`]): a point is accepted when
//! `| |q_i| − 1 | ≤ UNIT_TOLERANCE`, a velocity when `|q_iᵀ q̇_i| ≤ TANGENCY_TOLERANCE ·
//! max(1, |q̇_i|)`, link by link. The tangency bound is relative to the link's speed because the
//! round-off of a velocity is: a fast state computed to full precision has a normal component of
//! order `ε |q̇_i|`.

mod bundle;
mod config;
mod error;
mod frame;
#[cfg(feature = "std")]
pub mod given;
pub(crate) mod layout;
mod sphere;

pub use bundle::{LinkTangent, State};
pub use config::{Config, LinkPoint};
pub use error::{PointError, StateError};
#[cfg(feature = "std")]
pub(crate) use frame::axis;
pub(crate) use frame::tangent_frame;
pub(crate) use layout::project_measured;
#[cfg(feature = "std")]
pub(crate) use layout::{measure, offsets, project_ambient, LinkErrors};
pub(crate) use sphere::all_finite;
pub use sphere::{
    check_point, check_tangent, S1Point, S1Tangent, S2Point, S2Tangent, SpherePoint, SphereTangent,
};

// The checks of a model's parameters and the checked forward dynamics live beside the model
// trait; they are re-exported here, where the state types they take are.
pub use crate::model::{check_layout_of, check_parameters, checked_forward_dynamics};

/// Largest accepted `| |q| − 1 |` of a point given to a checked constructor.
///
/// Loose enough for coordinates typed with ten significant digits, tight enough that the
/// generated equations (which assume `|q| = 1` exactly) stay accurate; renormalise with
/// `new_normalize` or [`State::new_projected`] for anything rougher.
pub const UNIT_TOLERANCE: f64 = 1e-9;

/// Largest accepted `|qᵀ v| / max(1, |v|)` of a tangent vector given to a checked constructor.
pub const TANGENCY_TOLERANCE: f64 = 1e-9;
