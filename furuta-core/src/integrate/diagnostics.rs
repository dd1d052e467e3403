//! What a run measured about itself: energy error, constraint errors, work done.

use nalgebra::SVector;

use crate::model::{Manifold, Model};
use crate::state::{measure, LinkErrors};

/// How far states were from the manifold and its tangent bundle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstraintErrors {
    /// Largest `| |q_i| − 1 |` over links and steps.
    pub norm: f64,
    /// Largest `|q_iᵀ q̇_i|` over links and steps.
    pub tangency: f64,
}

impl ConstraintErrors {
    fn update(&mut self, norm: f64, tangency: f64) {
        self.norm = self.norm.max(norm);
        self.tangency = self.tangency.max(tangency);
    }
}

/// Energy `E = T + U` along the run, against its initial value `E0`.
///
/// `E − E0` is an integration error only when the inputs do no work (`u = 0`); with inputs it
/// is the work done plus the error. Which states are measured is the integrator's
/// [`EnergyCheck`]: by default the initial and the final state ([`EnergyCheck::Ends`]), with
/// [`EnergyCheck::EveryStep`] every state the observer sees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyErrors {
    /// `E0`.
    pub initial: f64,
    /// The energy scale the relative error is measured against: the largest kinetic energy
    /// of the measured states (the energy the motion exchanges, independent of where the potential is
    /// zero). Zero only for a run at rest.
    pub scale: f64,
    /// `max |E − E0|` over the measured states.
    pub max_abs: f64,
    /// `max |E − E0| / scale` (`max |E − E0|` itself when the scale is zero).
    pub max_rel: f64,
    /// `|E − E0|` at the last state.
    pub final_abs: f64,
}

/// Which states of a run the diagnostics evaluate the energy `T + U` of.
///
/// The constraint errors are measured at every state in either case (they come with the
/// projection for free); the energy costs two generated functions per state, about a third of
/// an RK4 step of a small model, so by default it is evaluated at the two ends of the run only.
/// With [`EveryStep`](EnergyCheck::EveryStep), [`EnergyErrors::max_abs`] is the largest error
/// over the whole trajectory; with [`Ends`](EnergyCheck::Ends) it is the error of the final
/// state (`max_abs == final_abs`), which for a conservative run is the drift over the run.
/// An observer that needs the energy of every state can also evaluate
/// [`Model::energy`](crate::model::Model::energy) itself.
///
/// ```
/// use furuta_core::integrate::{EnergyCheck, FixedStep, Rk4, zero_input};
/// use furuta_core::state::State;
/// use furuta_core::nalgebra::Vector2;
/// furuta_core::pendulum! {
///     /// A planar pendulum swinging in the vertical x–z plane.
///     pub model Planar {
///         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
///         links { q: S1 }
///         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
///         gravity g;
///     }
/// }
/// let p = Planar::default();
/// let s0 = State::for_model(&p, Vector2::new(1.0, 0.0), Vector2::zeros()).unwrap();
/// let ends = Rk4::new(1e-2).integrate_steps(&p, &s0, 0.0, 100, zero_input, |_, _| {}).unwrap();
/// let every = Rk4::new(1e-2)
///     .with_energy(EnergyCheck::EveryStep)
///     .integrate_steps(&p, &s0, 0.0, 100, zero_input, |_, _| {})
///     .unwrap();
/// // The same trajectory; the final error is the same, the maximum covers more states.
/// assert_eq!(ends.state, every.state);
/// assert_eq!(ends.diagnostics.energy.final_abs, every.diagnostics.energy.final_abs);
/// assert_eq!(ends.diagnostics.energy.max_abs, ends.diagnostics.energy.final_abs);
/// assert!(every.diagnostics.energy.max_abs >= ends.diagnostics.energy.max_abs);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EnergyCheck {
    /// The initial and the final state (the default).
    #[default]
    Ends,
    /// Every state: the initial one and the one after every step.
    EveryStep,
}

/// Newton iterations of an implicit integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NewtonStats {
    /// Iterations (linear solves) over the run.
    pub total: u64,
    /// Most iterations in one step.
    pub max: u32,
    /// Jacobians formed over the run (a Jacobian is reused while the iteration contracts fast).
    pub jacobians: u64,
    /// Largest residual left at convergence, relative to the size of the terms that make it up
    /// (≈ a few ε when each step is solved to round-off).
    pub max_relative_residual: f64,
}

impl NewtonStats {
    /// Mean iterations per step over `steps` steps.
    #[must_use]
    pub fn mean(&self, steps: usize) -> f64 {
        if steps == 0 {
            0.0
        } else {
            self.total as f64 / steps as f64
        }
    }
}

/// What one run measured.
///
/// ```
/// use furuta_core::integrate::{FixedStep, Integrator, Lgvi, zero_input};
/// use furuta_core::state::State;
/// use furuta_core::nalgebra::Vector3;
/// furuta_core::pendulum! {
///     /// A spherical pendulum.
///     pub model Spherical {
///         parameters { m: mass = 1.0, l: length = 1.0, g: real = 9.81 }
///         links { q: S2 }
///         masses { bob: m at l * q }
///         gravity g;
///     }
/// }
/// let p = Spherical::default();
/// let s0 = State::for_model(&p, Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0)).unwrap();
/// let run = Lgvi::new(1e-3).integrate_steps(&p, &s0, 0.0, 1000, zero_input, |_, _| {}).unwrap();
/// let d = run.diagnostics;
/// assert_eq!(d.steps, 1000);
/// assert!(d.energy.max_rel < 1e-4);
/// assert!(d.constraints.norm < 1e-14);
/// assert!(d.newton.unwrap().mean(d.steps) < 5.0);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (adaptive integrators; zero otherwise).
    pub rejected_steps: usize,
    /// Model evaluations: forward dynamics for the Runge–Kutta methods, discrete
    /// Euler–Lagrange residuals for the variational integrator (which also evaluates the
    /// forward dynamics once per step for its warm start).
    pub evaluations: u64,
    /// Energy at the states the integrator's [`EnergyCheck`] selects.
    pub energy: EnergyErrors,
    /// Constraint errors of the returned and observed states.
    pub constraints: ConstraintErrors,
    /// Constraint errors before the integrator's projection or renormalisation (what the method
    /// itself produced; see each integrator for what is projected).
    pub unprojected: ConstraintErrors,
    /// Newton statistics of an implicit integrator (`None` for explicit ones).
    pub newton: Option<NewtonStats>,
}

/// Accumulates [`Diagnostics`] along a run.
pub(crate) struct Tracker {
    manifolds: &'static [Manifold],
    every_step: bool,
    pub(crate) diag: Diagnostics,
}

impl Tracker {
    /// Starts a run at `(q, qd)`, measuring the energy where `check` says.
    pub(crate) fn new<M, const NQ: usize, const NU: usize>(
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        check: EnergyCheck,
    ) -> Self
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut me = Self {
            manifolds: M::MANIFOLDS,
            every_step: check == EnergyCheck::EveryStep,
            diag: Diagnostics::default(),
        };
        let t = model.kinetic_energy(q, qd);
        me.diag.energy.initial = t + model.potential_energy(q);
        me.record_energy(t, me.diag.energy.initial);
        let errors = measure(me.manifolds, q, qd);
        me.diag.constraints.update(errors.norm, errors.tangency);
        me
    }

    /// Ends a run at `(q, qd)` (the state returned): its energy, unless every state was
    /// measured already.
    pub(crate) fn finish<M, const NQ: usize, const NU: usize>(
        &mut self,
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) where
        M: Model<NQ, NU, Scalar = f64>,
    {
        if !self.every_step {
            self.energy(model, q, qd);
        }
    }

    /// Measures the energy at `(q, qd)`.
    #[inline]
    fn energy<M, const NQ: usize, const NU: usize>(
        &mut self,
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let t = model.kinetic_energy(q, qd);
        self.record_energy(t, t + model.potential_energy(q));
    }

    /// Records a kinetic energy `t` and a total energy `e`.
    #[inline]
    fn record_energy(&mut self, t: f64, e: f64) {
        let err = (e - self.diag.energy.initial).abs();
        let en = &mut self.diag.energy;
        en.scale = en.scale.max(t.abs());
        en.max_abs = en.max_abs.max(err);
        en.final_abs = err;
        en.max_rel = if en.scale > 0.0 {
            en.max_abs / en.scale
        } else {
            en.max_abs
        };
    }

    /// Records a state returned to the caller whose constraint errors the integrator measured
    /// already (while projecting it).
    #[inline]
    pub(crate) fn observe_measured<M, const NQ: usize, const NU: usize>(
        &mut self,
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        errors: LinkErrors,
    ) where
        M: Model<NQ, NU, Scalar = f64>,
    {
        if self.every_step {
            self.energy(model, q, qd);
        }
        self.diag.constraints.update(errors.norm, errors.tangency);
    }

    /// Records the constraint errors of a state before projection.
    pub(crate) fn unprojected(&mut self, norm: f64, tangency: f64) {
        self.diag.unprojected.update(norm, tangency);
    }
}
