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

/// The message of a caught panic's payload (from `std::panic::catch_unwind`), for the
/// boundaries that turn a panic into an error instead of unwinding into foreign code: the
/// FMU's C interface and the Python module. Pass the payload itself (`&*payload`), not the box.
///
/// ```
/// let payload = std::panic::catch_unwind(|| panic!("at {}", 3)).unwrap_err();
/// assert_eq!(furuta::panic_message(&*payload), "at 3");
/// ```
#[must_use]
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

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
