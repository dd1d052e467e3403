//! Classical Runge–Kutta of order 4 on the ambient coordinates, projected after every step.

use nalgebra::SVector;

use super::diagnostics::{EnergyCheck, Tracker};
use super::{drive_fixed, input, IntegrateError, Run, Stepper};
use crate::model::{Manifold, Model};
use crate::state::{project_measured, LinkErrors, State};

/// Classical fourth-order Runge–Kutta with fixed step `h`.
///
/// Each step integrates the ambient system `q̇ = v`, `v̇ = forward_dynamics(q, v, u)` (four
/// evaluations of the forward dynamics and of the control, at the stage states, which lie
/// slightly off the manifold), then projects: every link is renormalised and the normal
/// component of its velocity removed. The projection moves the state by the size of the local
/// error, so the order stays 4; the energy error is not bounded and drifts over long runs.
/// [`Diagnostics::unprojected`](super::Diagnostics::unprojected) records how far each raw step
/// left the manifold.
///
/// ```
/// use furuta_core::integrate::{FixedStep, Rk4, zero_input};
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
/// // A conical pendulum: |q̇|² = g cos α / l … here circling at height z = −cos α.
/// let (s, c) = (0.6f64, 0.8f64);
/// let w = (9.81 / c).sqrt();
/// let s0 = State::for_model(&p, Vector3::new(s, 0.0, -c), Vector3::new(0.0, w * s, 0.0)).unwrap();
/// let run = Rk4::new(1e-3).integrate_steps(&p, &s0, 0.0, 2000, zero_input, |_, _| {}).unwrap();
/// // The bob stays at its height.
/// assert!((run.state.q()[2] + c).abs() < 1e-9);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rk4 {
    /// Step size.
    pub h: f64,
    /// Where the diagnostics measure the energy.
    pub energy: EnergyCheck,
}

impl Rk4 {
    /// RK4 with step `h` (validated when a run starts), measuring the energy at the two ends of
    /// a run ([`EnergyCheck::Ends`]).
    #[must_use]
    pub const fn new(h: f64) -> Self {
        Self {
            h,
            energy: EnergyCheck::Ends,
        }
    }

    /// The same, measuring the energy where `energy` says.
    #[must_use]
    pub const fn with_energy(self, energy: EnergyCheck) -> Self {
        Self { energy, ..self }
    }
}

struct Rk4Stepper<'a, M, C, const NQ: usize> {
    model: &'a M,
    control: &'a C,
    manifolds: &'static [Manifold],
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
}

impl<M, C, const NQ: usize, const NU: usize> Rk4Stepper<'_, M, C, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    #[inline]
    fn accel(
        &self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NQ>, IntegrateError> {
        let u = input(self.control, t, q, qd)?;
        Ok(self.model.forward_dynamics(q, qd, &u))
    }
}

impl<M, C, const NQ: usize, const NU: usize> Stepper<NQ> for Rk4Stepper<'_, M, C, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    fn step(
        &mut self,
        t: f64,
        h: f64,
        tracker: &mut Tracker,
    ) -> Result<LinkErrors, IntegrateError> {
        let (q, v) = (self.q, self.qd);
        let half = 0.5 * h;
        let a1 = self.accel(t, &q, &v)?;
        let (q2, v2) = (q + v * half, v + a1 * half);
        let a2 = self.accel(t + half, &q2, &v2)?;
        let (q3, v3) = (q + v2 * half, v + a2 * half);
        let a3 = self.accel(t + half, &q3, &v3)?;
        let (q4, v4) = (q + v3 * h, v + a3 * h);
        let a4 = self.accel(t + h, &q4, &v4)?;
        let sixth = h / 6.0;
        let mut qn = q + (v + (v2 + v3) * 2.0 + v4) * sixth;
        let mut vn = v + (a1 + (a2 + a3) * 2.0 + a4) * sixth;
        tracker.diag.evaluations += 4;
        let (before, after) = project_measured(self.manifolds, &mut qn, &mut vn);
        tracker.unprojected(before.norm, before.tangency);
        self.q = qn;
        self.qd = vn;
        Ok(after)
    }

    fn q(&self) -> &SVector<f64, NQ> {
        &self.q
    }

    fn qd(&self) -> &SVector<f64, NQ> {
        &self.qd
    }
}

super::fixed_step_integrator!(Rk4);

impl Rk4 {
    #[allow(clippy::too_many_arguments)]
    fn run<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        initial: &State<NQ>,
        (t0, t_end): (f64, Option<f64>),
        h: f64,
        n: usize,
        control: &C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>),
    {
        let mut stepper = Rk4Stepper {
            model,
            control,
            manifolds: M::MANIFOLDS,
            q: *initial.q(),
            qd: *initial.qd(),
        };
        drive_fixed(
            model,
            &mut stepper,
            (t0, t_end),
            h,
            n,
            self.energy,
            observer,
        )
    }
}
