//! The controller interface of the integrators, input saturation and a zero-order hold.

use core::cell::Cell;

use nalgebra::SVector;

/// A state-feedback law `u = κ(t, q, q̇)` on a model's ambient state.
///
/// Every closure `Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>` is a
/// controller, and every controller becomes the closure the integrators take with
/// [`Controller::law`]. Controllers with memory (a [`ZeroOrderHold`], a
/// [`Supervisor`](super::Supervisor)) keep it in cells: give each run its own instance (they are
/// `Clone`), or call [`Controller::reset`] between runs; a call at a time earlier than the last
/// one also starts afresh.
///
/// ```
/// use furuta_core::control::{Controller, Saturated};
/// use furuta_core::nalgebra::SVector;
/// // Proportional–derivative law on the first coordinate, limited to ±0.5.
/// let pd = |_t: f64, q: &SVector<f64, 2>, qd: &SVector<f64, 2>| {
///     SVector::<f64, 1>::new(-10.0 * q[1] - 2.0 * qd[1])
/// };
/// let limited = Saturated::new(pd, SVector::<f64, 1>::new(0.5));
/// let u = limited.control(0.0, &SVector::<f64, 2>::new(0.0, 1.0), &SVector::zeros());
/// assert_eq!(u[0], -0.5);
/// let law = limited.law(); // what `Integrator::integrate_until` takes
/// assert!((law(0.0, &SVector::<f64, 2>::new(0.0, 0.01), &SVector::zeros())[0] + 0.1).abs() < 1e-15);
/// ```
pub trait Controller<const NQ: usize, const NU: usize> {
    /// The input at time `t` and state `(q, q̇)`.
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU>;

    /// Forgets any memory (held inputs, modes) so the next call starts a new run.
    fn reset(&self) {}

    /// The controller as the closure the integrators take.
    fn law(&self) -> impl Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU> + '_
    where
        Self: Sized,
    {
        move |t, q, qd| self.control(t, q, qd)
    }
}

impl<F, const NQ: usize, const NU: usize> Controller<NQ, NU> for F
where
    F: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    #[inline]
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        self(t, q, qd)
    }
}

/// Clamps each input of a controller to `[−limit_i, limit_i]`.
///
/// See [`Controller`] for an example.
#[derive(Clone, Debug)]
pub struct Saturated<C, const NU: usize> {
    /// The unlimited law.
    pub inner: C,
    /// The limit of each input (positive).
    pub limits: SVector<f64, NU>,
}

impl<C, const NU: usize> Saturated<C, NU> {
    /// Limits `inner` to `±limits` (each limit is used by its absolute value).
    #[must_use]
    pub fn new(inner: C, limits: SVector<f64, NU>) -> Self {
        Saturated {
            inner,
            limits: limits.abs(),
        }
    }
}

/// `x` clamped to `[−limit, limit]`; NaN stays NaN (the integrators refuse it).
#[inline]
#[must_use]
pub fn saturate(x: f64, limit: f64) -> f64 {
    if x.is_nan() {
        x
    } else {
        x.clamp(-limit, limit)
    }
}

impl<C, const NQ: usize, const NU: usize> Controller<NQ, NU> for Saturated<C, NU>
where
    C: Controller<NQ, NU>,
{
    #[inline]
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let u = self.inner.control(t, q, qd);
        u.zip_map(&self.limits, saturate)
    }

    fn reset(&self) {
        self.inner.reset();
    }
}

/// A sampled controller: the inner law is evaluated at the first call at or after each sample
/// time `t0 + k·period` and its value held until the next one, as a digital controller with a
/// zero-order hold does.
///
/// Held inputs are constant over each step of a fixed-step integrator whose step divides the
/// period, so a discontinuous law (a bang–bang swing-up, a mode switch) never changes inside an
/// implicit step's Newton iteration. The first call of a run (or any call at an earlier time than
/// the last) samples afresh.
///
/// ```
/// use furuta_core::control::{Controller, ZeroOrderHold};
/// use furuta_core::nalgebra::SVector;
/// let law = |t: f64, _q: &SVector<f64, 2>, _qd: &SVector<f64, 2>| SVector::<f64, 1>::new(t);
/// let held = ZeroOrderHold::new(law, 0.01);
/// let z = SVector::<f64, 2>::zeros();
/// assert_eq!(held.control(0.0, &z, &z)[0], 0.0);
/// assert_eq!(held.control(0.005, &z, &z)[0], 0.0); // held
/// assert_eq!(held.control(0.012, &z, &z)[0], 0.012); // sampled at the first call after 0.01
/// ```
#[derive(Clone, Debug)]
pub struct ZeroOrderHold<C, const NU: usize> {
    /// The sampled law.
    pub inner: C,
    /// The sample period (positive).
    pub period: f64,
    held: Cell<Option<Held<NU>>>,
}

#[derive(Clone, Copy, Debug)]
struct Held<const NU: usize> {
    /// Start of the run.
    t0: f64,
    /// Index of the last sample taken.
    k: f64,
    /// Time of the last call.
    last: f64,
    /// The held input.
    u: SVector<f64, NU>,
}

impl<C, const NU: usize> ZeroOrderHold<C, NU> {
    /// Samples `inner` every `period` seconds (a period that is not positive and finite samples at
    /// every call: no hold).
    #[must_use]
    pub fn new(inner: C, period: f64) -> Self {
        ZeroOrderHold {
            inner,
            period,
            held: Cell::new(None),
        }
    }
}

/// Index of the sample period of `t` in a run started at `t0` (a time within 10⁻⁹ periods below a
/// sample time belongs to it).
#[inline]
pub(crate) fn sample_index(t: f64, t0: f64, period: f64) -> f64 {
    ((t - t0) / period + 1e-9).floor()
}

impl<C, const NQ: usize, const NU: usize> Controller<NQ, NU> for ZeroOrderHold<C, NU>
where
    C: Controller<NQ, NU>,
{
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let held = match self.held.get() {
            // A time a hair before the last one (an integrator's step time and its last stage's
            // `t + h` can differ in the last bits) continues the run.
            Some(h)
                if self.period.is_finite()
                    && self.period > 0.0
                    && t >= h.last - 1e-9 * self.period =>
            {
                let k = sample_index(t, h.t0, self.period);
                if k > h.k {
                    Held {
                        k,
                        last: t,
                        u: self.inner.control(t, q, qd),
                        ..h
                    }
                } else {
                    Held { last: t, ..h }
                }
            }
            _ => {
                self.inner.reset();
                Held {
                    t0: t,
                    k: 0.0,
                    last: t,
                    u: self.inner.control(t, q, qd),
                }
            }
        };
        self.held.set(Some(held));
        held.u
    }

    fn reset(&self) {
        self.held.set(None);
        self.inner.reset();
    }
}
