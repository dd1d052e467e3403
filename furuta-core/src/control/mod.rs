//! Control: the linear–quadratic regulator on a linearization, and controllers that run on the
//! nonlinear model through the integrators.
//!
//! - [`lqr`] / [`care`]: the continuous algebraic Riccati equation, solved for its stabilizing
//!   solution (matrix sign function of the balanced Hamiltonian, Newton–Kleinman refinement to
//!   round-off); python-control's conventions, `u = −K x`. An unstabilizable pair is an error
//!   naming its modes.
//! - [`discretize`] / [`dlqr`] / [`dare`]: the zero-order-hold sampled model and the discrete
//!   algebraic Riccati equation, for controllers designed at a sample rate.
//! - [`Controller`]: a law `u = κ(t, q, q̇)`; closures are controllers and
//!   [`Controller::law`] turns any controller into the closure the integrators take.
//!   [`Saturated`] limits inputs, [`ZeroOrderHold`] samples a law.
//! - [`LocalLqr`]: the LQR of an equilibrium's linearization on the nonlinear model, through
//!   the equilibrium's chart, with a stated region of validity.
//! - [`EnergySwingUp`]: Åström–Furuta energy control of the pendulum energy, generic over models.
//! - [`SampledLoop`]: any controller run at a sample rate with a zero-order hold, an optional
//!   one-sample delay, and encoders ([`Sensing`]) with a velocity estimate.
//! - [`catch_region`]: the level set of the LQR's cost on which the limit holds and the
//!   nonlinear sampled loop decreases it.
//! - [`feasibility`] / [`smallest_limit`]: whether the energy swing-up can reach the upright
//!   energy at a limit, and the smallest limit that can.
//! - [`digital_swing_up`]: all of it for a model in one call: swing-up, discrete LQR, catch
//!   region, supervisor, sampled loop.
//! - [`Supervisor`]: swing-up until the state enters the LQR's catch region, then the LQR, with
//!   hysteresis, input limits and a zero-order hold.

mod catch;
mod controller;
mod digital;
mod discrete;
mod feasibility;
mod local_lqr;
mod riccati;
mod sampled;
mod supervisor;
mod swing_up;

pub use catch::{catch_region, CatchRegion, CATCH_HORIZON, CATCH_POINTS, RELEASE_FACTOR};
pub use controller::{saturate, Controller, Saturated, ZeroOrderHold};
pub use digital::{digital_swing_up, DigitalDesign, DigitalSwingUp};
pub use discrete::{dare, discretize, dlqr};
pub use feasibility::{feasibility, smallest_limit, tilted_hanging, Feasibility};
pub use local_lqr::LocalLqr;
pub use riccati::{care, lqr, ControlError, Lqr, RESIDUAL_TOL};
pub use sampled::{
    encoder_reading, quantize, Observer, SampledLoop, Sensing, TangentDifference, CUTOFF_FRACTION,
};
pub use supervisor::{Mode, Supervisor, CATCH, RELEASE};
pub use swing_up::{default_input_limit, default_torque_limit, EnergySwingUp, PUMP_SHARPNESS};
