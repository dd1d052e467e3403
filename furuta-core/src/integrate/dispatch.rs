//! One entry point for a method chosen at run time (the command line's `--integrator`, the
//! Python package's `method=`).

use nalgebra::SVector;

use super::{DormandPrince, EnergyCheck, FixedStep, IntegrateError, Integrator, Lgvi, Rk4, Run};
use crate::model::Model;
use crate::state::State;

/// An integrator chosen by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// [`Rk4`]: fixed step, projected after every step.
    Rk4,
    /// [`Lgvi`]: the variational integrator, fixed step.
    Lgvi,
    /// [`DormandPrince`]: adaptive steps of at most the step size, at a tolerance.
    Dopri,
}

impl Method {
    /// Every method, in the order the command line lists them.
    pub const ALL: [Method; 3] = [Method::Rk4, Method::Lgvi, Method::Dopri];

    /// `"rk4"`, `"lgvi"` or `"dopri"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Lgvi => "lgvi",
            Method::Dopri => "dopri",
        }
    }

    /// The method called `name` ([`name`](Method::name)'s spelling).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// How long a run lasts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Span {
    /// `n` steps of the step size (for [`Method::Dopri`]: until `n` times the step size).
    Steps(usize),
    /// Until a time.
    Until(f64),
}

/// A run chosen at run time: the method, its step size (the largest step for
/// [`Method::Dopri`]), how long, dopri's tolerance (relative and absolute; unused by the
/// fixed-step methods), and where the diagnostics measure the energy (the command line and the
/// Python package ask for [`EnergyCheck::EveryStep`], so that the maximum energy error they
/// report covers the whole trajectory).
///
/// ```
/// use furuta_core::integrate::{zero_input, EnergyCheck, Method, Plan, Span};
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
/// let ends: Vec<_> = Method::ALL
///     .into_iter()
///     .map(|method| {
///         let plan = Plan {
///             method,
///             dt: 1e-3,
///             span: Span::Until(0.5),
///             tol: 1e-10,
///             energy: EnergyCheck::EveryStep,
///         };
///         plan.integrate(&p, &s0, zero_input, |_, _| {}).unwrap()
///     })
///     .collect();
/// for run in &ends {
///     assert_eq!(run.t, 0.5);
///     assert!((run.state.q() - ends[2].state.q()).norm() < 1e-5);
/// }
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// The integrator.
    pub method: Method,
    /// Step size (fixed-step methods) or largest step ([`Method::Dopri`]).
    pub dt: f64,
    /// How long.
    pub span: Span,
    /// Relative and absolute tolerance of [`Method::Dopri`].
    pub tol: f64,
    /// Where the diagnostics measure the energy.
    pub energy: EnergyCheck,
}

impl Plan {
    /// Runs the plan on `model` from `(0, s0)`, handing every state to `observer`.
    ///
    /// [`Method::Dopri`] runs to `n · dt` for [`Span::Steps`] and allows a hundred times the
    /// steps of `dt` (at least 10⁶, at most 10⁸) before it fails with
    /// [`IntegrateError::TooManySteps`], so that a run whose step size collapses stops instead
    /// of writing a row per tiny step.
    ///
    /// # Errors
    /// See [`IntegrateError`].
    pub fn integrate<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        s0: &State<NQ>,
        control: C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>),
    {
        let dt = self.dt;
        match (self.method, self.span) {
            (Method::Rk4, Span::Steps(n)) => Rk4::new(dt)
                .with_energy(self.energy)
                .integrate_steps(model, s0, 0.0, n, control, observer),
            (Method::Rk4, Span::Until(t)) => Rk4::new(dt)
                .with_energy(self.energy)
                .integrate_until(model, s0, 0.0, t, control, observer),
            (Method::Lgvi, Span::Steps(n)) => Lgvi::new(dt)
                .with_energy(self.energy)
                .integrate_steps(model, s0, 0.0, n, control, observer),
            (Method::Lgvi, Span::Until(t)) => Lgvi::new(dt)
                .with_energy(self.energy)
                .integrate_until(model, s0, 0.0, t, control, observer),
            (Method::Dopri, span) => {
                let t_end = match span {
                    Span::Steps(n) => n as f64 * dt,
                    Span::Until(t) => t,
                };
                let expected = (t_end / dt).ceil().min(1e8) as usize;
                let dopri = DormandPrince {
                    h_max: dt,
                    max_steps: expected.saturating_mul(100).clamp(1_000_000, 100_000_000),
                    ..DormandPrince::new(self.tol, self.tol).with_energy(self.energy)
                };
                dopri.integrate_until(model, s0, 0.0, t_end, control, observer)
            }
        }
    }
}
