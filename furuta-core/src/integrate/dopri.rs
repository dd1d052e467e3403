//! Adaptive embedded Runge–Kutta of Dormand and Prince, order 5(4), the accuracy reference.

use nalgebra::SVector;

use super::diagnostics::{EnergyCheck, Tracker};
use super::{check_span, check_start, input, IntegrateError, Integrator, Run};
use crate::model::{Manifold, Model};
use crate::state::{project_ambient, project_measured, LinkErrors, State};

/// Dormand–Prince 5(4) with error control: the accuracy reference.
///
/// It integrates the ambient system `q̇ = v`, `v̇ = forward_dynamics(q, v, u)` with the fifth-order
/// solution (local extrapolation, first-same-as-last) and accepts a step when the embedded
/// error estimate `e` satisfies `sqrt(mean((e_i / (atol + rtol · max(|y_i|, |ỹ_i|)))²)) ≤ 1`
/// over the `2 NQ` coordinates of `(q, v)`; the next step is
/// `h · clamp(0.9 · err^(−1/5), 0.2, 10)` (at most `h` right after a rejection). The first step
/// is chosen as in Hairer, Nørsett and Wanner's DOPRI5 unless [`h_initial`] is set.
///
/// After every accepted step the state is projected back onto the manifold and its tangent
/// bundle (links renormalised, normal velocity removed) and the integration continues from the
/// projected state. The generated equations hold on the manifold only, so an unprojected state
/// drifts away over long runs; [`Diagnostics::unprojected`](super::Diagnostics::unprojected)
/// records how far each step left it before the projection.
///
/// [`h_initial`]: DormandPrince::h_initial
///
/// ```
/// use furuta_core::integrate::{DormandPrince, Integrator, zero_input};
/// use furuta_core::state::State;
/// use furuta_core::nalgebra::Vector2;
/// furuta_core::pendulum! {
///     /// A planar pendulum swinging in the vertical x–z plane.
///     pub model Planar {
///         parameters { m: mass = 1.0, l: length = 1.0, g: real = 9.81 }
///         links { q: S1 }
///         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
///         gravity g;
///     }
/// }
/// let p = Planar::default();
/// // A small swing: the period is close to 2π sqrt(l/g).
/// let a = 1e-3f64;
/// let s0 = State::for_model(&p, furuta_core::nalgebra::Vector2::new(a.sin(), -a.cos()),
///                           Vector2::zeros()).unwrap();
/// let period = 2.0 * std::f64::consts::PI / 9.81f64.sqrt();
/// let run = DormandPrince::new(1e-12, 1e-14)
///     .integrate_until(&p, &s0, 0.0, period, zero_input, |_, _| {})
///     .unwrap();
/// assert!((run.state.q() - s0.q()).norm() < 1e-8);
/// assert!(run.diagnostics.steps > 10);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DormandPrince {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step size; `None` picks one from the initial derivatives.
    pub h_initial: Option<f64>,
    /// Largest step size.
    pub h_max: f64,
    /// Most steps (accepted and rejected) before the run fails.
    pub max_steps: usize,
    /// Where the diagnostics measure the energy.
    pub energy: EnergyCheck,
}

impl DormandPrince {
    /// The integrator with tolerances `rtol`, `atol` (validated when a run starts), an automatic
    /// first step, no largest step, at most 10⁸ steps, and the energy measured at the two ends
    /// of a run ([`EnergyCheck::Ends`]).
    #[must_use]
    pub const fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            h_initial: None,
            h_max: f64::INFINITY,
            max_steps: 100_000_000,
            energy: EnergyCheck::Ends,
        }
    }

    /// The same, measuring the energy where `energy` says.
    #[must_use]
    pub const fn with_energy(self, energy: EnergyCheck) -> Self {
        Self { energy, ..self }
    }
}

type V<const NQ: usize> = SVector<f64, NQ>;

// Dormand–Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: fifth-order weights minus the embedded fourth-order ones.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// RMS of `(a_i / (atol + rtol max(|y_i|, |z_i|)))` over the `2 NQ` coordinates of two pairs.
#[allow(clippy::too_many_arguments)]
fn rms<const NQ: usize>(
    aq: &V<NQ>,
    av: &V<NQ>,
    yq: &V<NQ>,
    yv: &V<NQ>,
    zq: &V<NQ>,
    zv: &V<NQ>,
    rtol: f64,
    atol: f64,
) -> f64 {
    let mut s = 0.0;
    for i in 0..NQ {
        let sq = atol + rtol * yq[i].abs().max(zq[i].abs());
        let sv = atol + rtol * yv[i].abs().max(zv[i].abs());
        s += (aq[i] / sq).powi(2) + (av[i] / sv).powi(2);
    }
    (s / (2 * NQ).max(1) as f64).sqrt()
}

impl DormandPrince {
    /// The tolerances and step sizes must be usable.
    fn check_settings(&self) -> Result<(), IntegrateError> {
        let (rtol, atol) = (self.rtol, self.atol);
        if !(rtol.is_finite() && atol.is_finite() && rtol >= 0.0 && atol >= 0.0)
            || rtol + atol == 0.0
        {
            return Err(IntegrateError::Tolerance { rtol, atol });
        }
        if self.h_max.is_nan()
            || self.h_max <= 0.0
            || self.h_initial.is_some_and(|h| !(h.is_finite() && h > 0.0))
        {
            return Err(IntegrateError::StepSize {
                h: self.h_initial.unwrap_or(self.h_max),
            });
        }
        Ok(())
    }

    /// After `tried` steps (accepted or rejected), at `t`: at most `max_steps` are tried.
    fn check_budget(&self, tried: usize, t: f64) -> Result<(), IntegrateError> {
        if tried >= self.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                max_steps: self.max_steps,
            });
        }
        Ok(())
    }
}

/// The starting step of Hairer, Nørsett and Wanner (II.4): from the sizes of the state, its
/// rate and a trial Euler step's change of rate (one more evaluation).
#[allow(clippy::too_many_arguments)]
fn starting_step<F, const NQ: usize>(
    accel: &F,
    t: f64,
    q: &V<NQ>,
    v: &V<NQ>,
    k1: &V<NQ>,
    span: f64,
    rtol: f64,
    atol: f64,
) -> Result<f64, IntegrateError>
where
    F: Fn(f64, &V<NQ>, &V<NQ>) -> Result<V<NQ>, IntegrateError>,
{
    let d0 = rms(q, v, q, v, q, v, rtol, atol);
    let d1 = rms(v, k1, q, v, q, v, rtol, atol);
    let h0 = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(span);
    let (q1, v1) = (q + v * h0, v + k1 * h0);
    let a1 = accel(t + h0, &q1, &v1)?;
    let d2 = rms(&(v1 - v), &(a1 - k1), q, v, q, v, rtol, atol) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    Ok((100.0 * h0).min(h1))
}

/// One trial step: the fifth-order result, its rate (the first stage of the next step), and
/// the difference to the embedded fourth-order result.
struct Trial<const NQ: usize> {
    qn: V<NQ>,
    vn: V<NQ>,
    k7: V<NQ>,
    eq: V<NQ>,
    ev: V<NQ>,
}

/// The six new stages of a step of size `h` from `(q, v)` with `k1` its rate.
fn trial<F, const NQ: usize>(
    accel: &F,
    t: f64,
    h: f64,
    q: &V<NQ>,
    v: &V<NQ>,
    k1: &V<NQ>,
) -> Result<Trial<NQ>, IntegrateError>
where
    F: Fn(f64, &V<NQ>, &V<NQ>) -> Result<V<NQ>, IntegrateError>,
{
    let (q, v, k1) = (*q, *v, *k1);
    let q2 = q + v * (h * A21);
    let v2 = v + k1 * (h * A21);
    let k2 = accel(t + C2 * h, &q2, &v2)?;
    let q3 = q + (v * A31 + v2 * A32) * h;
    let v3 = v + (k1 * A31 + k2 * A32) * h;
    let k3 = accel(t + C3 * h, &q3, &v3)?;
    let q4 = q + (v * A41 + v2 * A42 + v3 * A43) * h;
    let v4 = v + (k1 * A41 + k2 * A42 + k3 * A43) * h;
    let k4 = accel(t + C4 * h, &q4, &v4)?;
    let q5 = q + (v * A51 + v2 * A52 + v3 * A53 + v4 * A54) * h;
    let v5 = v + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h;
    let k5 = accel(t + C5 * h, &q5, &v5)?;
    let q6 = q + (v * A61 + v2 * A62 + v3 * A63 + v4 * A64 + v5 * A65) * h;
    let v6 = v + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h;
    let k6 = accel(t + h, &q6, &v6)?;
    let qn = q + (v * B1 + v3 * B3 + v4 * B4 + v5 * B5 + v6 * B6) * h;
    let vn = v + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
    let k7 = accel(t + h, &qn, &vn)?;

    let eq = (v * E1 + v3 * E3 + v4 * E4 + v5 * E5 + v6 * E6 + vn * E7) * h;
    let ev = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
    Ok(Trial { qn, vn, k7, eq, ev })
}

/// The step to try at `t`: `h`, or what is left of the span when `h` reaches `t_end` (then
/// `true`: the last step); a step too small to move `t` is an error.
fn clipped_step(t: f64, t_end: f64, h: f64) -> Result<(f64, bool), IntegrateError> {
    let remaining = t_end - t;
    if h >= remaining {
        return Ok((remaining, true));
    }
    if h <= 8.0 * f64::EPSILON * t.abs().max(t_end.abs()) || !h.is_finite() {
        return Err(IntegrateError::StepSizeUnderflow { t, h });
    }
    Ok((h, false))
}

/// An accepted step's state put back on the manifold, with how far it was off (recorded) and
/// what is left after the projection.
///
/// Back onto the manifold after every accepted step: the generated equations hold on the
/// manifold only, and an unprojected state drifts away over long runs. The projection moves the
/// state by far less than the tolerance; it costs the first-same-as-last evaluation.
fn onto_manifold<const NQ: usize>(
    manifolds: &'static [Manifold],
    tracker: &mut Tracker,
    qn: V<NQ>,
    vn: V<NQ>,
) -> (State<NQ>, LinkErrors) {
    let (mut pq, mut pv) = (qn, vn);
    let (before, after) = project_measured(manifolds, &mut pq, &mut pv);
    tracker.unprojected(before.norm, before.tangency);
    (State::new_unchecked(manifolds, pq, pv), after)
}

impl Integrator for DormandPrince {
    fn integrate_until<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        initial: &State<NQ>,
        t0: f64,
        t_end: f64,
        control: C,
        mut observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>),
    {
        self.check_settings()?;
        let (rtol, atol) = (self.rtol, self.atol);
        check_span(t0, t_end)?;
        check_start(model, initial, t0)?;
        let manifolds: &'static [Manifold] = M::MANIFOLDS;
        let accel = |t: f64, q: &V<NQ>, v: &V<NQ>| -> Result<V<NQ>, IntegrateError> {
            let u = input(&control, t, q, v)?;
            Ok(model.forward_dynamics(q, v, &u))
        };

        let (mut q, mut v) = (*initial.q(), *initial.qd());
        let mut tracker = Tracker::new(model, &q, &v, self.energy);
        observer(t0, initial);
        let mut t = t0;
        let span = t_end - t0;
        if span == 0.0 {
            return Ok(Run {
                t,
                state: *initial,
                diagnostics: tracker.diag,
            });
        }

        let mut k1 = accel(t, &q, &v)?;
        tracker.diag.evaluations += 1;
        let mut h = match self.h_initial {
            Some(h) => h,
            None => {
                tracker.diag.evaluations += 1;
                starting_step(&accel, t, &q, &v, &k1, span, rtol, atol)?
            }
        }
        .min(self.h_max);

        let mut just_rejected = false;
        while t < t_end {
            self.check_budget(tracker.diag.steps + tracker.diag.rejected_steps, t)?;
            let (clipped, last) = clipped_step(t, t_end, h)?;
            h = clipped;
            let Trial { qn, vn, k7, eq, ev } = trial(&accel, t, h, &q, &v, &k1)?;
            tracker.diag.evaluations += 6;
            let err = rms(&eq, &ev, &q, &v, &qn, &vn, rtol, atol);
            if !err.is_finite() {
                // An overflowing trial step: shrink until the step size underflows.
                tracker.diag.rejected_steps += 1;
                h *= 0.2;
                just_rejected = true;
                continue;
            }
            let mut fac = (0.9 * err.max(1e-300).powf(-0.2)).clamp(0.2, 10.0);
            if err <= 1.0 {
                t = if last { t_end } else { t + h };
                tracker.diag.steps += 1;
                let (out, after) = onto_manifold(manifolds, &mut tracker, qn, vn);
                q = *out.q();
                v = *out.qd();
                k1 = if q == qn && v == vn {
                    k7
                } else {
                    tracker.diag.evaluations += 1;
                    accel(t, &q, &v)?
                };
                tracker.observe_measured(model, out.q(), out.qd(), after);
                observer(t, &out);
                if just_rejected {
                    fac = fac.min(1.0);
                }
                just_rejected = false;
                h = (h * fac).min(self.h_max);
            } else {
                tracker.diag.rejected_steps += 1;
                just_rejected = true;
                h *= fac.min(1.0);
            }
        }
        let (mut q, mut v) = (q, v);
        project_ambient(manifolds, &mut q, &mut v);
        let state = State::new_unchecked(manifolds, q, v);
        tracker.finish(model, state.q(), state.qd());
        Ok(Run {
            t,
            state,
            diagnostics: tracker.diag,
        })
    }
}
