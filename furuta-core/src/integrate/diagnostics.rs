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
/// is the work done plus the error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyErrors {
    /// `E0`.
    pub initial: f64,
    /// The energy scale the relative error is measured against: the largest kinetic energy
    /// along the run (the energy the motion exchanges, independent of where the potential is
    /// zero). Zero only for a run at rest.
    pub scale: f64,
    /// `max |E − E0|` over the states of the run.
    pub max_abs: f64,
    /// `max |E − E0| / scale` (`max |E − E0|` itself when the scale is zero).
    pub max_rel: f64,
    /// `|E − E0|` at the last state.
    pub final_abs: f64,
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
    /// Energy along the returned and observed states.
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
    pub(crate) diag: Diagnostics,
}

impl Tracker {
    /// Starts a run at `(q, qd)`.
    pub(crate) fn new<M, const NQ: usize, const NU: usize>(
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Self
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut me = Self {
            manifolds: M::MANIFOLDS,
            diag: Diagnostics::default(),
        };
        me.diag.energy.initial = model.energy(q, qd);
        me.observe(model, q, qd);
        me
    }

    /// Records a state returned to the caller.
    pub(crate) fn observe<M, const NQ: usize, const NU: usize>(
        &mut self,
        model: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let errors = measure(self.manifolds, q, qd);
        self.observe_measured(model, q, qd, errors);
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
        let t = model.kinetic_energy(q, qd);
        let e = t + model.potential_energy(q);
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
        self.diag.constraints.update(errors.norm, errors.tangency);
    }

    /// Records the constraint errors of a state before projection.
    pub(crate) fn unprojected(&mut self, norm: f64, tangency: f64) {
        self.diag.unprojected.update(norm, tangency);
    }
}
