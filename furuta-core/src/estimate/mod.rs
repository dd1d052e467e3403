//! State estimation on the manifold: an extended Kalman filter driven by the generated
//! Jacobians, the sensors of a rig, encoders, and the baseline labs use.
//!
//! Rigs measure angles, not states: encoders are quantized and velocities are not measured.
//! [`Ekf`] estimates `(q, q̇)` on the tangent bundle of (S¹)ᵏ × (S²)ˡ for any model: the
//! estimate stays on the manifold, the error state and covariance live in the tangent
//! coordinates of the current estimate (`2 · dim Q` of them), the prediction integrates the
//! model with the applied input and propagates the covariance with the exact tangent map of
//! the step (the generated Jacobians, no finite differences), and the update goes through the
//! chart of each link. It is allocation-free per step and works without `std`.
//!
//! - [`Sensor`], [`Sensors`]: encoder angles of S¹ links (quantization noise `Δ²/12`, counted
//!   once per correlation time of the quantization error while a link stays within a cell;
//!   wrapping handled), the direction of a link on the sphere (e.g. an IMU's pendulum axis), ambient
//!   components of `q` or `q̇`; a rig's sensors are declared in code.
//! - [`Encoder`], [`link_angle`], [`wrap_angle`], [`Unwrap`]: what an encoder reads.
//! - [`FilteredDifference`]: the lab practice, a first-order filtered difference of the angles
//!   with a chosen cutoff, to compare on the same data.
//! - [`with_link_sensors`]: the filter's sizes chosen at run time for one sensor per link;
//!   [`link_filter`] (with `std`): such a filter behind a trait object, [`DynFilter`].
//!
//! The method, its conventions and the measured accuracy are in `docs/estimation.md`.
//!
//! ```
//! use furuta_core::estimate::{link_angle, Ekf, Encoder, FilteredDifference, Sensors};
//! use furuta_core::integrate::{zero_input, FixedStep, Rk4};
//! use furuta_core::nalgebra::{SMatrix, SVector, Vector4};
//! use furuta_core::state::State;
//! use furuta_core::Model;
//! # furuta_core::pendulum! {
//! #     /// The conventional Furuta pendulum.
//! #     pub model Conventional {
//! #         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
//! #         links { q1: S1, q2: S1 }
//! #         masses { arm_tip: m1 at L1 * C * q1,
//! #                  pendulum_tip: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2) }
//! #         gravity g;
//! #         torques { u on q1 }
//! #     }
//! # }
//! let m = Conventional::default();
//! let (rate, counts) = (500.0, 2048);
//! // The truth: released at 90° from hanging, sampled at 500 Hz.
//! let s0 = State::for_model(&m, Vector4::new(1.0, 0.0, 1.0, 0.0), Vector4::zeros()).unwrap();
//! let mut truth = Vec::new();
//! Rk4::new(1e-4).integrate_steps(&m, &s0, 0.0, 10_000, zero_input, |_, s| truth.push(*s)).unwrap();
//! let samples: Vec<_> = truth.iter().step_by(20).collect();
//! let enc = Encoder::new(counts).unwrap();
//! let read = |s: &State<4>| SVector::<f64, 2>::new(
//!     enc.read(link_angle(&s.q().as_slice()[0..2])),
//!     enc.read(link_angle(&s.q().as_slice()[2..4])),
//! );
//! let sensors = Sensors::<2>::per_link(Conventional::<f64>::MANIFOLDS, 4, counts, 0.0).unwrap();
//! let q0 = sensors.configuration::<4>(Conventional::<f64>::MANIFOLDS, &read(samples[0])).unwrap();
//! let start = State::for_model(&m, q0, Vector4::zeros()).unwrap();
//! let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([1e-6, 1e-6, 1e-2, 1e-2]));
//! let mut ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, rate, &start, p0).unwrap()
//!     .with_process_noise(&[1e-2, 1e-2]).unwrap();
//! let mut diff = FilteredDifference::<2>::new(rate, 40.0).unwrap();
//! let (mut e_ekf, mut e_diff) = (0.0f64, 0.0f64); // sums of squared rate errors
//! let u = SVector::<f64, 1>::zeros();
//! for (k, s) in samples.iter().enumerate() {
//!     let y = read(*s);
//!     if k > 0 { ekf.predict(&u).unwrap(); }
//!     ekf.correct(&y).unwrap();
//!     let w = diff.update(&y);
//!     let true_rate = s.qd()[3] * s.q()[2] - s.qd()[2] * s.q()[3]; // ω2 = (S q2)ᵀ q̇2
//!     if k > 100 {
//!         let (q, v) = (ekf.q(), ekf.qd());
//!         e_ekf += (q[2] * v[3] - q[3] * v[2] - true_rate).powi(2);
//!         e_diff += (w[1] - true_rate).powi(2);
//!     }
//! }
//! // The pendulum's rate: the EKF's RMSE well below the filtered difference's.
//! assert!(e_ekf.sqrt() < 0.25 * e_diff.sqrt(), "EKF {e_ekf}, filtered difference {e_diff}");
//! ```

// Index loops over links and tangent coordinates address several arrays at offsets.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "std")]
mod boxed;
mod difference;
mod dims;
mod ekf;
mod encoder;
mod error;
mod predict;
mod quantized;
mod sensor;

#[cfg(feature = "std")]
pub use boxed::{link_filter, DynFilter, LinkFilter, DEFAULT_Q_NOISE};
pub use difference::FilteredDifference;
pub use dims::{with_link_sensors, DimsVisitor};
pub use ekf::{Ekf, MAX_LINKS};
pub use encoder::{link_angle, wrap_angle, Encoder, Unwrap};
pub use error::EstimateError;
pub use sensor::{Sensor, Sensors};
