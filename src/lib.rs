//! furuta: exact, angle-free equations of motion for Furuta pendulums and other serial chains of
//! links on S¹ and S², derived at compile time.
//!
//! This facade re-exports the runtime ([`furuta_core`]), the [`pendulum!`] macro and the shipped
//! [`models`].
//!
//! ```
//! use furuta::models::Conventional;
//! use furuta::nalgebra::{SVector, Vector4};
//!
//! let p = Conventional::default();
//! // Arm along e1, pendulum hanging (q2 = −e2), arm turning at 1 rad/s.
//! let q = Vector4::new(1.0, 0.0, 0.0, -1.0);
//! let qd = Vector4::new(0.0, 1.0, 0.0, 0.0);
//! let u = SVector::<f64, 1>::new(0.0);
//! let qdd = p.forward_dynamics(&q, &qd, &u);
//! // The accelerations satisfy the equations of motion to round-off.
//! assert!(p.residual(&q, &qd, &qdd, &u).norm() < 1e-12);
//! ```

#![warn(missing_docs)]

pub use furuta_core::*;
pub use furuta_models as models;

pub mod fmu;
#[cfg(feature = "interpret")]
pub mod interpreted;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The model-writing guide's examples (`docs/models.md`), compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../docs/models.md")]
pub struct ModelsGuideDoctests;

#[cfg(doctest)]
#[doc = include_str!("../docs/batch.md")]
pub struct BatchGuideDoctests;
