//! Simulation on the configuration manifold, for any [`Model`].
//!
//! Three integrators, one file each:
//!
//! - [`Rk4`]: classical fourth-order Runge–Kutta on the ambient coordinates, each step followed
//!   by a projection back onto the manifold and its tangent bundle. Order 4; the energy error
//!   drifts.
//! - [`Lgvi`]: a Lie group variational integrator in the manner of Lee, Leok and McClamroch.
//!   Each link moves by a rotation, so unit length holds by construction; the step solves the
//!   discrete Euler–Lagrange equations of the model's Lagrangian by Newton iteration to
//!   round-off. Order 2, symplectic, time-reversible, exact conservation of the momentum maps of
//!   the symmetries of the model, and an energy error that stays bounded over long runs.
//! - [`DormandPrince`]: adaptive embedded Runge–Kutta 5(4) with error control, the accuracy
//!   reference.
//!
//! A method chosen at run time (by name) runs through one [`Plan`].
//!
//! Every integrator runs until a time ([`Integrator::integrate_until`]); the fixed-step ones also
//! run a number of steps ([`FixedStep::integrate_steps`]). The control input is a function
//! `Fn(t, &q, &q̇) -> SVector<f64, NU>` (use [`zero_input`] for none); an observer
//! `FnMut(t, &State)` sees the initial state and the state after every step (collect it for a
//! trajectory). A run returns the final state and its [`Diagnostics`]: constraint errors of
//! every state, and the energy error of the final state or, opted in per integrator with
//! `with_energy(EnergyCheck::EveryStep)`, of every state ([`EnergyCheck`]).
//!
//! The integrators validate what comes from outside (the initial state's layout, the model's
//! parameters, step sizes, tolerances, time spans, finiteness of the inputs returned by the
//! control) and then call the unchecked [`Model`] methods in their inner loops.
//!
//! ```
//! use furuta_core::integrate::{FixedStep, Integrator, Lgvi, Rk4, DormandPrince, zero_input};
//! use furuta_core::state::State;
//! use furuta_core::nalgebra::Vector2;
//! furuta_core::pendulum! {
//!     /// A planar pendulum swinging in the vertical x–z plane.
//!     pub model Planar {
//!         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
//!         links { q: S1 }
//!         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
//!         gravity g;
//!     }
//! }
//! let p = Planar::default();
//! let s0 = State::for_model(&p, Vector2::new(1.0, 0.0), Vector2::zeros()).unwrap();
//! let reference = DormandPrince::new(1e-12, 1e-12)
//!     .integrate_until(&p, &s0, 0.0, 1.0, zero_input, |_, _| {})
//!     .unwrap();
//! let mut trajectory = Vec::new();
//! let rk4 = Rk4::new(1e-3)
//!     .integrate_steps(&p, &s0, 0.0, 1000, zero_input, |t, s| trajectory.push((t, *s)))
//!     .unwrap();
//! assert_eq!(trajectory.len(), 1001);
//! assert!((rk4.state.q() - reference.state.q()).norm() < 1e-9);
//! let lgvi = Lgvi::new(1e-3)
//!     .integrate_until(&p, &s0, 0.0, 1.0, zero_input, |_, _| {})
//!     .unwrap();
//! assert!((lgvi.state.q() - reference.state.q()).norm() < 1e-4);
//! ```

mod diagnostics;
mod dispatch;
mod dopri;
mod lgvi;
mod rk4;

use core::fmt;

use nalgebra::SVector;

pub use diagnostics::{ConstraintErrors, Diagnostics, EnergyCheck, EnergyErrors, NewtonStats};
pub use dispatch::{Method, Plan, Span};
pub use dopri::DormandPrince;
pub use lgvi::Lgvi;
pub use rk4::Rk4;

use crate::model::Model;
use crate::state::{check_layout_of, check_parameters, LinkErrors, State, StateError};
use diagnostics::Tracker;

/// Why a run stopped without a result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrateError {
    /// The initial state does not fit the model, or a parameter is invalid.
    State(StateError),
    /// The step size is not a positive finite number.
    StepSize {
        /// The step size given.
        h: f64,
    },
    /// The time span is not finite or runs backwards (`t_end < t0`; reverse the velocity to run
    /// a conservative system backwards).
    TimeSpan {
        /// Start.
        t0: f64,
        /// End.
        t_end: f64,
    },
    /// The tolerances are negative, not finite, or both zero.
    Tolerance {
        /// Relative tolerance given.
        rtol: f64,
        /// Absolute tolerance given.
        atol: f64,
    },
    /// The control returned a non-finite input.
    NonFiniteInput {
        /// Time of the evaluation.
        t: f64,
        /// The input's index.
        index: usize,
    },
    /// The state became non-finite (the solution blew up).
    NonFiniteState {
        /// Time reached.
        t: f64,
    },
    /// The Newton iteration of an implicit step did not reach round-off.
    NewtonFailed {
        /// Time at the start of the step.
        t: f64,
        /// Iterations made.
        iterations: u32,
        /// Residual left, relative to the size of its terms.
        relative_residual: f64,
    },
    /// The mass matrix restricted to the tangent space is not positive definite (a model whose
    /// masses do not move every link, or invalid parameters).
    SingularMassMatrix {
        /// Time reached.
        t: f64,
    },
    /// The adaptive step size fell below what the time's resolution allows.
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
        /// Step size proposed.
        h: f64,
    },
    /// The run needed more steps than allowed.
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
}

impl fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            IntegrateError::State(e) => write!(f, "invalid initial state or model: {e}"),
            IntegrateError::StepSize { h } => {
                write!(f, "step size {h} is not a positive finite number")
            }
            IntegrateError::TimeSpan { t0, t_end } => write!(
                f,
                "time span [{t0}, {t_end}] is not finite or runs backwards"
            ),
            IntegrateError::Tolerance { rtol, atol } => write!(
                f,
                "tolerances rtol = {rtol}, atol = {atol} must be finite, non-negative and not both zero"
            ),
            IntegrateError::NonFiniteInput { t, index } => {
                write!(f, "the control returned a non-finite input {index} at t = {t}")
            }
            IntegrateError::NonFiniteState { t } => {
                write!(f, "the state became non-finite at t = {t}")
            }
            IntegrateError::NewtonFailed {
                t,
                iterations,
                relative_residual,
            } => write!(
                f,
                "the implicit step at t = {t} did not converge in {iterations} Newton iterations \
                 (relative residual {relative_residual:e}); reduce the step size"
            ),
            IntegrateError::SingularMassMatrix { t } => write!(
                f,
                "the mass matrix on the tangent space is singular at t = {t}"
            ),
            IntegrateError::StepSizeUnderflow { t, h } => write!(
                f,
                "the step size fell to {h:e} at t = {t}; loosen the tolerances"
            ),
            IntegrateError::TooManySteps { t, max_steps } => {
                write!(f, "more than {max_steps} steps needed; stopped at t = {t}")
            }
        }
    }
}

impl std::error::Error for IntegrateError {}

impl From<StateError> for IntegrateError {
    fn from(e: StateError) -> Self {
        IntegrateError::State(e)
    }
}

/// The end of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Run<const NQ: usize> {
    /// The time reached.
    pub t: f64,
    /// The state there.
    pub state: State<NQ>,
    /// What the run measured.
    pub diagnostics: Diagnostics,
}

/// An integrator that runs a model from an initial state until a time.
pub trait Integrator {
    /// Integrates from `(t0, initial)` to `t_end`, calling `observer` with the initial state and
    /// after every step.
    ///
    /// # Errors
    /// See [`IntegrateError`].
    fn integrate_until<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        initial: &State<NQ>,
        t0: f64,
        t_end: f64,
        control: C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>);
}

/// A fixed-step integrator: also runs a given number of steps.
///
/// `integrate_until` takes `n = ⌈(t_end − t0)/h⌉` equal steps of `(t_end − t0)/n ≤ h` (a ratio
/// within 10⁻⁹ of an integer counts as that integer), so the run ends exactly at `t_end`.
pub trait FixedStep: Integrator {
    /// The step size.
    fn step_size(&self) -> f64;

    /// Takes `n` steps of [`step_size`](FixedStep::step_size) from `(t0, initial)`, calling
    /// `observer` with the initial state and after every step (at `t0 + k h`).
    ///
    /// # Errors
    /// See [`IntegrateError`].
    fn integrate_steps<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        initial: &State<NQ>,
        t0: f64,
        n: usize,
        control: C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>);
}

/// The control that applies no input: `u = 0` at every time and state.
///
/// ```
/// use furuta_core::integrate::zero_input;
/// use furuta_core::nalgebra::SVector;
/// let u: SVector<f64, 1> = zero_input(0.0, &SVector::<f64, 4>::zeros(), &SVector::<f64, 4>::zeros());
/// assert_eq!(u[0], 0.0);
/// ```
#[inline]
#[must_use]
pub fn zero_input<const NQ: usize, const NU: usize>(
    _t: f64,
    _q: &SVector<f64, NQ>,
    _qd: &SVector<f64, NQ>,
) -> SVector<f64, NU> {
    SVector::zeros()
}

/// Evaluates the control and checks the result is finite.
#[inline]
pub(crate) fn input<C, const NQ: usize, const NU: usize>(
    control: &C,
    t: f64,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> Result<SVector<f64, NU>, IntegrateError>
where
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    let u = control(t, q, qd);
    if let Some(index) = u.iter().position(|x| !x.is_finite()) {
        return Err(IntegrateError::NonFiniteInput { t, index });
    }
    Ok(u)
}

/// Validates the model and the initial state.
pub(crate) fn check_start<M, const NQ: usize, const NU: usize>(
    model: &M,
    initial: &State<NQ>,
    t0: f64,
) -> Result<(), IntegrateError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    check_layout_of::<M, NQ, NU>(initial)?;
    check_parameters(model)?;
    if !t0.is_finite() {
        return Err(IntegrateError::TimeSpan { t0, t_end: t0 });
    }
    Ok(())
}

pub(crate) fn check_span(t0: f64, t_end: f64) -> Result<(), IntegrateError> {
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(IntegrateError::TimeSpan { t0, t_end });
    }
    Ok(())
}

pub(crate) fn check_step(h: f64) -> Result<(), IntegrateError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(IntegrateError::StepSize { h });
    }
    Ok(())
}

/// Number of equal steps of at most `h` that cover `[t0, t_end]`.
pub(crate) fn steps_for_span(t0: f64, t_end: f64, h: f64) -> Result<(usize, f64), IntegrateError> {
    let span = t_end - t0;
    if span == 0.0 {
        return Ok((0, h));
    }
    let r = span / h;
    let n = if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
        r.round()
    } else {
        r.ceil()
    };
    if n > 1e15 {
        return Err(IntegrateError::TooManySteps {
            t: t0,
            max_steps: 1_000_000_000_000_000,
        });
    }
    let n = n.max(1.0) as usize;
    Ok((n, span / n as f64))
}

/// The [`Integrator`] and [`FixedStep`] impls of a fixed-step method: a type with a field `h`
/// (the step size) and a method `run(&self, model, initial, (t0, Option<t_end>), h, n, &control,
/// observer)` that takes `n` steps of `h` from a validated start. Both entry points validate the
/// step and the start here, once for every method; `integrate_until` also picks the `n` equal
/// steps that end at `t_end` ([`steps_for_span`]).
macro_rules! fixed_step_integrator {
    ($method:ty) => {
        impl $crate::integrate::Integrator for $method {
            fn integrate_until<M, C, O, const NQ: usize, const NU: usize>(
                &self,
                model: &M,
                initial: &$crate::state::State<NQ>,
                t0: f64,
                t_end: f64,
                control: C,
                observer: O,
            ) -> Result<$crate::integrate::Run<NQ>, $crate::integrate::IntegrateError>
            where
                M: $crate::model::Model<NQ, NU, Scalar = f64>,
                C: Fn(
                    f64,
                    &nalgebra::SVector<f64, NQ>,
                    &nalgebra::SVector<f64, NQ>,
                ) -> nalgebra::SVector<f64, NU>,
                O: FnMut(f64, &$crate::state::State<NQ>),
            {
                $crate::integrate::check_step(self.h)?;
                $crate::integrate::check_span(t0, t_end)?;
                let (n, h) = $crate::integrate::steps_for_span(t0, t_end, self.h)?;
                $crate::integrate::check_start(model, initial, t0)?;
                self.run(model, initial, (t0, Some(t_end)), h, n, &control, observer)
            }
        }

        impl $crate::integrate::FixedStep for $method {
            fn step_size(&self) -> f64 {
                self.h
            }

            fn integrate_steps<M, C, O, const NQ: usize, const NU: usize>(
                &self,
                model: &M,
                initial: &$crate::state::State<NQ>,
                t0: f64,
                n: usize,
                control: C,
                observer: O,
            ) -> Result<$crate::integrate::Run<NQ>, $crate::integrate::IntegrateError>
            where
                M: $crate::model::Model<NQ, NU, Scalar = f64>,
                C: Fn(
                    f64,
                    &nalgebra::SVector<f64, NQ>,
                    &nalgebra::SVector<f64, NQ>,
                ) -> nalgebra::SVector<f64, NU>,
                O: FnMut(f64, &$crate::state::State<NQ>),
            {
                $crate::integrate::check_step(self.h)?;
                $crate::integrate::check_start(model, initial, t0)?;
                self.run(model, initial, (t0, None), self.h, n, &control, observer)
            }
        }
    };
}
pub(crate) use fixed_step_integrator;

/// One fixed step of a method, on states it keeps itself.
pub(crate) trait Stepper<const NQ: usize> {
    /// Advances from `t` by `h`, updating the diagnostics' unprojected errors and counters;
    /// returns the constraint errors of the new state.
    fn step(&mut self, t: f64, h: f64, tracker: &mut Tracker)
        -> Result<LinkErrors, IntegrateError>;
    /// The current configuration (on the manifold).
    fn q(&self) -> &SVector<f64, NQ>;
    /// The current velocity (tangent).
    fn qd(&self) -> &SVector<f64, NQ>;
}

/// Runs `n` steps of `h` of a fixed-step method and tracks diagnostics (the energy where
/// `energy` says); the last step ends at `t_end` exactly when given.
#[allow(clippy::too_many_arguments)]
pub(crate) fn drive_fixed<M, S, O, const NQ: usize, const NU: usize>(
    model: &M,
    stepper: &mut S,
    (t0, t_end): (f64, Option<f64>),
    h: f64,
    n: usize,
    energy: EnergyCheck,
    mut observer: O,
) -> Result<Run<NQ>, IntegrateError>
where
    M: Model<NQ, NU, Scalar = f64>,
    S: Stepper<NQ>,
    O: FnMut(f64, &State<NQ>),
{
    let manifolds = M::MANIFOLDS;
    let mut tracker = Tracker::new(model, stepper.q(), stepper.qd(), energy);
    observer(
        t0,
        &State::new_unchecked(manifolds, *stepper.q(), *stepper.qd()),
    );
    let mut t = t0;
    for k in 0..n {
        let errors = stepper.step(t, h, &mut tracker)?;
        t = match t_end {
            Some(t_end) if k + 1 == n => t_end,
            _ => t0 + (k + 1) as f64 * h,
        };
        let (q, qd) = (stepper.q(), stepper.qd());
        if !(q.iter().all(|x| x.is_finite()) && qd.iter().all(|x| x.is_finite())) {
            return Err(IntegrateError::NonFiniteState { t });
        }
        tracker.diag.steps += 1;
        tracker.observe_measured(model, q, qd, errors);
        observer(t, &State::new_unchecked(manifolds, *q, *qd));
    }
    tracker.finish(model, stepper.q(), stepper.qd());
    Ok(Run {
        t,
        state: State::new_unchecked(manifolds, *stepper.q(), *stepper.qd()),
        diagnostics: tracker.diag,
    })
}
