//! A digital control loop around any controller: sampling at a fixed rate, a zero-order hold, an
//! optional one-sample computation delay, and encoders with a state estimate.

use core::cell::{Cell, RefCell};
use core::f64::consts::TAU;
use std::boxed::Box;
use std::sync::Arc;
use std::vec::Vec;

use nalgebra::SVector;

use super::controller::{sample_index, Controller};
use crate::estimate::{link_angle, link_filter, DynFilter, Encoder, LinkFilter};
use crate::integrate::{FixedStep, Rk4};
use crate::model::{Manifold, Model};
use crate::state::{offsets, State};

/// The state a period `h` ahead of `(q, q̇)` under a held input `u` (see
/// [`SampledLoop::with_prediction`]).
pub type Predictor<const NQ: usize, const NU: usize> = Arc<
    dyn Fn(
            &SVector<f64, NQ>,
            &SVector<f64, NQ>,
            &SVector<f64, NU>,
            f64,
        ) -> (SVector<f64, NQ>, SVector<f64, NQ>)
        + Send
        + Sync,
>;

/// Builds a loop's Kalman filter from its settings and first measurement (see
/// [`SampledLoop::with_observer_model`]); `None` when the model has no such filter.
type FilterFactory = Arc<dyn Fn(&LinkFilter, &[f64]) -> Option<Box<dyn DynFilter>> + Send + Sync>;

/// Integration steps of a prediction over one period.
const PREDICTION_STEPS: usize = 4;

/// What the controller of a [`SampledLoop`] is given of the plant at each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sensing {
    /// The exact state `(q, q̇)`.
    Exact,
    /// Encoders of `counts` counts per revolution on every joint angle, and a state estimate
    /// from them by `observer`.
    ///
    /// An S¹ link's encoder reads the link's angle `atan2(q_y, q_x)`. An S² link is read as on
    /// a two-axis gimbal (a Cardan joint with an encoder on each axis, the usual mount of a
    /// spherical pendulum on a rig): `q = R_x(α) R_y(β) e₃ = (sin β, −sin α cos β, cos α cos β)`,
    /// and each of `α = atan2(−q_y, q_z)`, `β = atan2(q_x, √(q_y² + q_z²))` is quantized.
    Encoders {
        /// Counts per revolution (at least 4).
        counts: u32,
        /// How the state is estimated from the readings.
        observer: Observer,
    },
    /// The configuration given is already a measurement of `counts`-count encoders (from
    /// outside furuta, e.g. a rig's), and the velocity given is ignored: the state is estimated
    /// from the readings by `observer`. With [`Observer::Kalman`] an S¹ reading is the lower
    /// edge of its count, as [`crate::estimate::Encoder::read`] gives it.
    Measured {
        /// Counts per revolution of the encoders that made the readings (at least 4).
        counts: u32,
        /// How the state is estimated from the readings.
        observer: Observer,
    },
}

/// How a [`SampledLoop`] estimates the state from encoder readings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observer {
    /// The lab baseline: the readings' configuration, and the velocity from the
    /// [`TangentDifference`] of consecutive readings with this cut-off [rad/s].
    Difference {
        /// Cut-off [rad/s] of the first-order filter of the differenced angles.
        cutoff: f64,
    },
    /// The extended Kalman filter of [`crate::estimate`] on the model (one sensor per link,
    /// [`crate::estimate::link_filter`]), driven by the inputs the loop applied; the loop needs
    /// [`SampledLoop::with_observer_model`] (which [`crate::control::digital_swing_up`] calls).
    Kalman {
        /// Process noise: the spectral density of the generalized-acceleration noise on every
        /// link [rad²/s³] ([`crate::estimate::DEFAULT_Q_NOISE`] is the estimator's default).
        q_noise: f64,
    },
}

impl Observer {
    /// The filtered difference at [`CUTOFF_FRACTION`] of the Nyquist frequency of `period`.
    #[must_use]
    pub fn default_difference(period: f64) -> Self {
        Observer::Difference {
            cutoff: CUTOFF_FRACTION * core::f64::consts::PI / period,
        }
    }
}

/// The default cut-off of the velocity filter, as a fraction of the sample rate in rad/s: a
/// quarter of the Nyquist frequency `π/h`.
pub const CUTOFF_FRACTION: f64 = 0.25;

/// An encoder's reading of an angle: the centre of its count, `(⌊θ N / 2π⌋ + ½) 2π / N`.
///
/// ```
/// use furuta_core::control::quantize;
/// let q = quantize(0.001, 2048);
/// assert!((q - 0.5 * std::f64::consts::TAU / 2048.0).abs() < 1e-15);
/// assert!((quantize(1.0, 2048) - 1.0).abs() <= 0.5 * std::f64::consts::TAU / 2048.0);
/// ```
#[must_use]
pub fn quantize(angle: f64, counts: u32) -> f64 {
    let step = TAU / f64::from(counts);
    ((angle / step).floor() + 0.5) * step
}

/// What the encoders of `manifolds` read of the configuration `q` (each link's angles quantized
/// to `counts` per revolution, see [`Sensing::Encoders`]), returned as the configuration they
/// stand for.
#[must_use]
pub fn encoder_reading<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    counts: u32,
) -> SVector<f64, NQ> {
    let mut out = *q;
    for (_, o, m) in offsets(manifolds) {
        match m {
            Manifold::S1 => {
                let a = quantize(q[o + 1].atan2(q[o]), counts);
                out[o] = a.cos();
                out[o + 1] = a.sin();
            }
            Manifold::S2 => {
                let (x, y, z) = (q[o], q[o + 1], q[o + 2]);
                let alpha = quantize((-y).atan2(z), counts);
                let beta = quantize(x.atan2(y.hypot(z)), counts);
                out[o] = beta.sin();
                out[o + 1] = -alpha.sin() * beta.cos();
                out[o + 2] = alpha.cos() * beta.cos();
            }
        }
    }
    out
}

/// The Kalman filter's measurement of `q` (the layout of [`link_filter`]: an angle per S¹
/// link, a direction per S² link): read by `counts`-count encoders here (`simulated`: an S¹
/// angle as [`Encoder::read`] gives it, an S² direction through the gimbal of
/// [`encoder_reading`]), or taken as the reading it already is. `None` for fewer than 4 counts.
fn measurement<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    counts: u32,
    simulated: bool,
) -> Option<Vec<f64>> {
    let enc = Encoder::new(counts).ok()?;
    let read = if simulated {
        encoder_reading(manifolds, q, counts)
    } else {
        *q
    };
    let mut y = Vec::with_capacity(NQ);
    for (_, o, m) in offsets(manifolds) {
        match m {
            Manifold::S1 => {
                let angle = link_angle(&q.as_slice()[o..o + 2]);
                y.push(if simulated { enc.read(angle) } else { angle });
            }
            Manifold::S2 => y.extend_from_slice(&read.as_slice()[o..o + 3]),
        }
    }
    Some(y)
}

/// The baseline velocity estimate from sampled positions of any links (the ambient form of
/// [`crate::estimate::FilteredDifference`], which works on S¹ angles): the difference of consecutive
/// readings over the period, projected onto the tangent space (for S¹ links the wrapped angle
/// difference times the tangent `S q`), through a first-order low-pass filter
/// `v ← a v + (1 − a) Δq/h`, `a = e^{−ω_c h}`.
#[derive(Clone, Copy, Debug)]
pub struct TangentDifference<const NQ: usize> {
    /// The last reading.
    last: SVector<f64, NQ>,
    /// The filtered velocity.
    velocity: SVector<f64, NQ>,
    /// Samples seen.
    samples: usize,
}

impl<const NQ: usize> TangentDifference<NQ> {
    /// A filter whose first reading will be `q` (velocity zero).
    #[must_use]
    pub fn new(q: &SVector<f64, NQ>) -> Self {
        TangentDifference {
            last: *q,
            velocity: SVector::zeros(),
            samples: 0,
        }
    }

    /// Takes the reading `q` a period `h` after the last one; returns the velocity estimate
    /// (tangent at `q`) with cut-off `cutoff` [rad/s].
    pub fn update(
        &mut self,
        manifolds: &[Manifold],
        q: &SVector<f64, NQ>,
        h: f64,
        cutoff: f64,
    ) -> SVector<f64, NQ> {
        if self.samples > 0 {
            let raw = difference(manifolds, &self.last, q) / h;
            // The first difference initialises the filter, later ones are filtered.
            let a = if self.samples == 1 {
                0.0
            } else {
                (-cutoff * h).exp()
            };
            self.velocity = transport(manifolds, &self.velocity, q) * a + raw * (1.0 - a);
        }
        self.last = *q;
        self.samples += 1;
        self.velocity
    }
}

/// `(q₁ − q₀)` as a tangent vector at `q₁`: the wrapped angle difference along `S q₁` on S¹, the
/// projected chord on S².
fn difference<const NQ: usize>(
    manifolds: &[Manifold],
    q0: &SVector<f64, NQ>,
    q1: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut out = SVector::<f64, NQ>::zeros();
    for (_, o, m) in offsets(manifolds) {
        match m {
            Manifold::S1 => {
                let (x0, y0, x1, y1) = (q0[o], q0[o + 1], q1[o], q1[o + 1]);
                let d = (x0 * y1 - y0 * x1).atan2(x0 * x1 + y0 * y1);
                out[o] = -d * y1;
                out[o + 1] = d * x1;
            }
            Manifold::S2 => {
                let c = q1.fixed_rows::<3>(o) - q0.fixed_rows::<3>(o);
                let n = q1.fixed_rows::<3>(o);
                let t = c - n * n.dot(&c);
                out.fixed_rows_mut::<3>(o).copy_from(&t);
            }
        }
    }
    out
}

/// A tangent vector carried to the tangent space at `q` (S¹: the same rate along `S q`; S²:
/// projected).
fn transport<const NQ: usize>(
    manifolds: &[Manifold],
    v: &SVector<f64, NQ>,
    q: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut out = *v;
    for (_, o, m) in offsets(manifolds) {
        match m {
            Manifold::S1 => {
                let (x, y) = (q[o], q[o + 1]);
                let rate = v[o].hypot(v[o + 1]) * (v[o + 1] * x - v[o] * y).signum();
                out[o] = -rate * y;
                out[o + 1] = rate * x;
            }
            Manifold::S2 => {
                let n = q.fixed_rows::<3>(o);
                let w = v.fixed_rows::<3>(o);
                let t = w - n * n.dot(&w);
                out.fixed_rows_mut::<3>(o).copy_from(&t);
            }
        }
    }
    out
}

#[derive(Clone, Copy, Debug)]
struct LoopMemory<const NQ: usize, const NU: usize> {
    t0: f64,
    k: f64,
    last: f64,
    /// The input applied now.
    applied: SVector<f64, NU>,
    /// With a delay: the input computed at the last sample, applied from the next.
    pending: SVector<f64, NU>,
    filter: TangentDifference<NQ>,
    /// The estimate the controller was given at the last sample.
    estimate: (SVector<f64, NQ>, SVector<f64, NQ>),
}

/// A digital controller around `inner`: at the first call at or after each sample time
/// `t0 + k h` it reads the plant ([`Sensing`]), gives `inner` what it read (with encoders, the
/// estimate of its [`Observer`]), and holds the input until
/// the next sample. With `delay` the input computed at a sample is applied from the next one (a
/// computation that takes one period), zero before.
///
/// ```
/// use furuta_core::control::{Controller, Observer, SampledLoop, Sensing};
/// use furuta_core::model::Manifold;
/// use furuta_core::nalgebra::SVector;
/// // A law that reports the rate it is given: with encoders it sees the estimate.
/// let law = |_t: f64, q: &SVector<f64, 2>, qd: &SVector<f64, 2>| {
///     SVector::<f64, 1>::new(q[0] * qd[1] - q[1] * qd[0])
/// };
/// let sensing = Sensing::Encoders { counts: 4096, observer: Observer::Difference { cutoff: 1e9 } };
/// let c = SampledLoop::new(law, &[Manifold::S1], 0.01, false, sensing);
/// let at = |t: f64| {
///     let a = 2.0 * t; // turning at 2 rad/s
///     (SVector::<f64, 2>::new(a.cos(), a.sin()), SVector::<f64, 2>::new(-2.0 * a.sin(), 2.0 * a.cos()))
/// };
/// for k in 0..5 {
///     let (q, qd) = at(0.01 * k as f64);
///     let u = c.control(0.01 * k as f64, &q, &qd);
///     if k >= 2 {
///         assert!((u[0] - 2.0).abs() < 0.2, "{u}");
///     }
/// }
/// ```
pub struct SampledLoop<C, const NQ: usize, const NU: usize> {
    /// The law run at each sample.
    pub inner: C,
    /// The sample period \[s\].
    pub period: f64,
    /// A one-sample computation delay.
    pub delay: bool,
    /// What the law is given.
    pub sensing: Sensing,
    manifolds: &'static [Manifold],
    predictor: Option<Predictor<NQ, NU>>,
    observer_model: Option<FilterFactory>,
    memory: Cell<Option<LoopMemory<NQ, NU>>>,
    /// The running Kalman filter ([`Observer::Kalman`]).
    filter: RefCell<Option<Box<dyn DynFilter>>>,
}

impl<C: Clone, const NQ: usize, const NU: usize> Clone for SampledLoop<C, NQ, NU> {
    fn clone(&self) -> Self {
        SampledLoop {
            inner: self.inner.clone(),
            period: self.period,
            delay: self.delay,
            sensing: self.sensing,
            manifolds: self.manifolds,
            predictor: self.predictor.clone(),
            observer_model: self.observer_model.clone(),
            memory: self.memory.clone(),
            filter: RefCell::new(self.filter.borrow().as_ref().map(|f| f.boxed_clone())),
        }
    }
}

impl<C: core::fmt::Debug, const NQ: usize, const NU: usize> core::fmt::Debug
    for SampledLoop<C, NQ, NU>
{
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SampledLoop")
            .field("inner", &self.inner)
            .field("period", &self.period)
            .field("delay", &self.delay)
            .field("sensing", &self.sensing)
            .field("predicts", &self.predictor.is_some())
            .field("observer_model", &self.observer_model.is_some())
            .finish_non_exhaustive()
    }
}

impl<C, const NQ: usize, const NU: usize> SampledLoop<C, NQ, NU>
where
    C: Controller<NQ, NU>,
{
    /// `inner` sampled every `period` seconds on a model with links `manifolds`.
    #[must_use]
    pub fn new(
        inner: C,
        manifolds: &'static [Manifold],
        period: f64,
        delay: bool,
        sensing: Sensing,
    ) -> Self {
        SampledLoop {
            inner,
            period,
            delay,
            sensing,
            manifolds,
            predictor: None,
            observer_model: None,
            memory: Cell::new(None),
            filter: RefCell::new(None),
        }
    }

    /// Gives [`Observer::Kalman`] its model: the loop then runs the extended Kalman filter of
    /// `model` ([`link_filter`]: an encoder on each S¹ link, a direction on each S² link, the
    /// latter with the gimbal encoders' quantization `Δ/√12` as its noise), started at the
    /// first reading at rest and driven by the inputs the loop applied. Without it (or should
    /// the filter fail), [`Observer::Kalman`] falls back to the filtered difference at
    /// [`CUTOFF_FRACTION`] of the Nyquist frequency.
    #[must_use]
    pub fn with_observer_model<M>(mut self, model: M) -> Self
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        self.observer_model = Some(Arc::new(move |config: &LinkFilter, y0: &[f64]| {
            link_filter(model.clone(), config, y0).and_then(Result::ok)
        }));
        self
    }

    /// With a delay, gives the law the state predicted by `model` for the next sample (when the
    /// input it computes will be applied): the estimate integrated over one period (RK4, four
    /// steps) under the input held until then. This compensates the delay for any law; the
    /// LQR then acts on the state its input will meet.
    #[must_use]
    pub fn with_prediction<M>(mut self, model: M) -> Self
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let predict =
            move |q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>, u: &SVector<f64, NU>, h: f64| {
                let held = *u;
                let law = move |_t: f64, _q: &SVector<f64, NQ>, _qd: &SVector<f64, NQ>| held;
                match State::new_projected(M::MANIFOLDS, *q, *qd).map(|s0| {
                    Rk4::new(h / PREDICTION_STEPS as f64).integrate_steps(
                        &model,
                        &s0,
                        0.0,
                        PREDICTION_STEPS,
                        law,
                        |_, _| {},
                    )
                }) {
                    Ok(Ok(run)) => (*run.state.q(), *run.state.qd()),
                    _ => (*q, *qd),
                }
            };
        self.predictor = Some(Arc::new(predict));
        self
    }

    /// The state the law was given at the last sample (the estimate, with encoders).
    #[must_use]
    pub fn estimate(&self) -> Option<(SVector<f64, NQ>, SVector<f64, NQ>)> {
        self.memory.get().map(|m| m.estimate)
    }

    /// The state estimate from encoders of `counts` on the configuration `q`, read here
    /// (`simulated`) or already a reading.
    fn observe(
        &self,
        q: &SVector<f64, NQ>,
        counts: u32,
        observer: Observer,
        simulated: bool,
        mem: &mut LoopMemory<NQ, NU>,
    ) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        let cutoff = match observer {
            Observer::Difference { cutoff } => cutoff,
            Observer::Kalman { q_noise } => {
                if let Some(x) = self.kalman(q, counts, q_noise, simulated, &mem.applied) {
                    return x;
                }
                CUTOFF_FRACTION * core::f64::consts::PI / self.period
            }
        };
        let r = if simulated {
            encoder_reading(self.manifolds, q, counts)
        } else {
            *q
        };
        let v = mem.filter.update(self.manifolds, &r, self.period, cutoff);
        (r, v)
    }

    /// One step of the Kalman filter on the reading of `q`, with `applied` the input held since
    /// the last sample; a new filter at the first sample, or when the last one failed.
    fn kalman(
        &self,
        q: &SVector<f64, NQ>,
        counts: u32,
        q_noise: f64,
        simulated: bool,
        applied: &SVector<f64, NU>,
    ) -> Option<(SVector<f64, NQ>, SVector<f64, NQ>)> {
        let factory = self.observer_model.as_ref()?;
        let y = measurement(self.manifolds, q, counts, simulated)?;
        let mut slot = self.filter.borrow_mut();
        let stepped = match slot.as_mut() {
            Some(f) => f.step(&y, Some(applied.as_slice())).is_ok(),
            None => false,
        };
        if !stepped {
            let mut config = LinkFilter::new(1.0 / self.period, counts);
            config.q_noise = std::vec![q_noise];
            config.direction_std = TAU / f64::from(counts) / 12f64.sqrt();
            let mut f = factory(&config, &y)?;
            f.step(&y, None).ok()?;
            *slot = Some(f);
        }
        let f = slot.as_ref()?;
        Some((
            SVector::from_column_slice(&f.q()),
            SVector::from_column_slice(&f.qd()),
        ))
    }

    /// Reads the plant at a sample and runs the law.
    fn sample(
        &self,
        t: f64,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        mem: &mut LoopMemory<NQ, NU>,
    ) {
        let (qe, qde) = match self.sensing {
            Sensing::Exact => (*q, *qd),
            Sensing::Encoders { counts, observer } => self.observe(q, counts, observer, true, mem),
            Sensing::Measured { counts, observer } => self.observe(q, counts, observer, false, mem),
        };
        mem.estimate = (qe, qde);
        let (qe, qde, te) = match (&self.predictor, self.delay) {
            (Some(p), true) => {
                let (a, b) = p(&qe, &qde, &mem.pending, self.period);
                (a, b, t + self.period)
            }
            _ => (qe, qde, t),
        };
        let u = self.inner.control(te, &qe, &qde);
        if self.delay {
            mem.applied = mem.pending;
            mem.pending = u;
        } else {
            mem.applied = u;
        }
    }
}

impl<C, const NQ: usize, const NU: usize> Controller<NQ, NU> for SampledLoop<C, NQ, NU>
where
    C: Controller<NQ, NU>,
{
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let mut mem = match self.memory.get() {
            // A time a hair before the last one (the integrators' step times and their stages'
            // `t + h` can differ in the last bits) continues the run.
            Some(m) if t >= m.last - 1e-9 * self.period => m,
            _ => {
                self.inner.reset();
                self.filter.replace(None);
                let mut m = LoopMemory {
                    t0: t,
                    k: 0.0,
                    last: t,
                    applied: SVector::zeros(),
                    pending: SVector::zeros(),
                    filter: TangentDifference::new(q),
                    estimate: (*q, *qd),
                };
                self.sample(t, q, qd, &mut m);
                self.memory.set(Some(m));
                return m.applied;
            }
        };
        let k = sample_index(t, mem.t0, self.period);
        if k > mem.k {
            mem.k = k;
            self.sample(t, q, qd, &mut mem);
        }
        mem.last = t;
        self.memory.set(Some(mem));
        mem.applied
    }

    fn reset(&self) {
        self.memory.set(None);
        self.filter.replace(None);
        self.inner.reset();
    }
}
