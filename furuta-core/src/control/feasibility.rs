//! Whether an energy swing-up can reach the upright energy at an input limit, and the smallest
//! limit at which it can.

use nalgebra::SVector;

use super::controller::{Controller, ZeroOrderHold};
use super::swing_up::EnergySwingUp;
use super::ControlError;
use crate::integrate::{FixedStep, Rk4};
use crate::model::Model;
use crate::state::State;

/// Step of the pumping runs, as a fraction of the hanging pendulum's period.
const STEPS_PER_PERIOD: f64 = 200.0;
/// Pendulum periods a pumping run lasts at most.
const PERIODS: usize = 60;
/// A period whose highest energy is within this fraction of the remaining gap of the best so
/// far does not count as progress.
const STALL: f64 = 1e-3;
/// Periods without progress after which the pumping is taken to have reached its limit cycle.
const STALLED_PERIODS: usize = 5;
/// Bisection steps of [`smallest_limit`] (relative precision `2⁻¹²` of the bracket).
const BISECTIONS: usize = 12;

/// The answer of [`feasibility`]: how far the most energetic pumping gets at a limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feasibility {
    /// The input limit examined (one scale for all inputs: `u_max`).
    pub u_max: f64,
    /// `E*`: the pendulum energy at rest upright.
    pub target: f64,
    /// The largest pendulum energy the bang–bang pumping reached.
    pub peak: f64,
    /// The time it took to reach `E*` \[s\], if it did.
    pub reached_at: Option<f64>,
}

impl Feasibility {
    /// True when the pumping reached the upright energy.
    #[must_use]
    pub fn reachable(&self) -> bool {
        self.reached_at.is_some()
    }

    /// `E* − peak`: the energy still missing at the best (positive when unreachable).
    #[must_use]
    pub fn shortfall(&self) -> f64 {
        self.target - self.peak
    }
}

/// Runs the most energetic pumping law at the limits `u_max`: every input at its limit in the
/// direction that raises the pendulum energy fastest, `u_j = u_max,j sign(∂Ė_p/∂u_j)` (the law
/// [`EnergySwingUp`] approaches far from the target), sampled and held every step, from the
/// hanging configuration `hanging` with a small tilt `start` of the unactuated links already
/// in it. The run ends when `E_p ≥ E*` or after 60 periods of the hanging pendulum, whose
/// friction and back-EMF (in the model) have by then balanced the pumping.
///
/// Damping in the model's `τ₀` (friction, back-EMF) is what makes the swing-up impossible at a
/// low limit: the pumped energy per swing is bounded by the limit, the dissipated energy grows
/// with the amplitude. The bang–bang law is the greedy one (largest `Ė_p` at every instant), so
/// a limit it cannot reach `E*` with is out of reach of the energy swing-up.
///
/// # Errors
/// As [`EnergySwingUp::new`]; [`ControlError::NonFinite`] if the run fails.
pub fn feasibility<M, const NQ: usize, const NU: usize>(
    model: &M,
    upright: &SVector<f64, NQ>,
    start: &State<NQ>,
    u_max: SVector<f64, NU>,
) -> Result<Feasibility, ControlError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let swing = EnergySwingUp::new(model, upright, u_max)?;
    let target = swing.target;
    let period = hanging_period(model);
    let h = period / STEPS_PER_PERIOD;
    let greedy = |_t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>| {
        let e = swing.input_effect(q, qd);
        SVector::<f64, NU>::from_fn(|j, _| u_max[j] * sign(e[j]))
    };
    let held = ZeroOrderHold::new(greedy, h);
    let mut peak = swing.pendulum_energy(start.q(), start.qd());
    let mut reached_at = None;
    let mut state = *start;
    let mut t = 0.0;
    let per = STEPS_PER_PERIOD as usize;
    let mut stalled = 0;
    for _ in 0..PERIODS {
        let mut chunk_peak = f64::NEG_INFINITY;
        let run = Rk4::new(h)
            .integrate_steps(model, &state, t, per, held.law(), |tt, s: &State<NQ>| {
                let e = swing.pendulum_energy(s.q(), s.qd());
                if e > chunk_peak {
                    chunk_peak = e;
                }
                if e >= target && reached_at.is_none() {
                    reached_at = Some(tt);
                }
            })
            .map_err(|_| ControlError::NonFinite {
                what: "the pumping run (the integrator stopped)",
            })?;
        // The pumping has settled on its limit cycle when the swings stop getting higher.
        if chunk_peak <= peak + STALL * (target - peak).abs() {
            stalled += 1;
        } else {
            stalled = 0;
        }
        peak = peak.max(chunk_peak);
        state = run.state;
        t = run.t;
        if reached_at.is_some() || stalled >= STALLED_PERIODS {
            break;
        }
    }
    Ok(Feasibility {
        u_max: u_max.amax(),
        target,
        peak,
        reached_at,
    })
}

/// The smallest uniform scale `s` of the limits `direction` (the limit `s · direction`) at which
/// [`feasibility`] reaches the upright energy, by bisection between `lo` (known too little) and
/// `hi` (known enough), to `2⁻¹²` of the bracket; `None` when even `hi · direction` is too
/// little.
///
/// # Errors
/// As [`feasibility`].
pub fn smallest_limit<M, const NQ: usize, const NU: usize>(
    model: &M,
    upright: &SVector<f64, NQ>,
    start: &State<NQ>,
    direction: SVector<f64, NU>,
    bracket: (f64, f64),
) -> Result<Option<f64>, ControlError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let (mut lo, mut hi) = bracket;
    if !feasibility(model, upright, start, direction * hi)?.reachable() {
        return Ok(None);
    }
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if feasibility(model, upright, start, direction * mid)?.reachable() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}

/// The hanging equilibrium of `model` with every S¹ link turned by `angle` \[rad\], at rest: the
/// start of a swing-up (exactly at rest hanging, no energy law has a lever).
///
/// # Errors
/// [`ControlError::Analysis`] when there is no hanging equilibrium.
pub fn tilted_hanging<M, const NQ: usize, const NU: usize>(
    model: &M,
    angle: f64,
) -> Result<State<NQ>, ControlError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let eq = crate::analysis::Equilibrium::hanging(model).map_err(ControlError::Analysis)?;
    let mut q = eq.q;
    let (c, s) = (angle.cos(), angle.sin());
    for (_, o, m) in crate::state::offsets(M::MANIFOLDS) {
        if m == crate::model::Manifold::S1 {
            let (x, y) = (q[o], q[o + 1]);
            q[o] = c * x - s * y;
            q[o + 1] = s * x + c * y;
        }
    }
    State::new_projected(M::MANIFOLDS, q, SVector::zeros()).map_err(|_| ControlError::NonFinite {
        what: "the hanging configuration",
    })
}

/// The period of the slowest oscillation of the hanging equilibrium (2π over the
/// smallest nonzero natural frequency of its linearization; 1 s when there is none).
fn hanging_period<M, const NQ: usize, const NU: usize>(model: &M) -> f64
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let omega = crate::analysis::Equilibrium::hanging(model)
        .ok()
        .and_then(|eq| eq.linearize(model).ok())
        .map(|lin| {
            lin.a
                .complex_eigenvalues()
                .iter()
                .map(|z| z.im.abs())
                .filter(|w| *w > 1e-9)
                .fold(f64::INFINITY, f64::min)
        })
        .unwrap_or(f64::INFINITY);
    if omega.is_finite() && omega > 0.0 {
        core::f64::consts::TAU / omega
    } else {
        1.0
    }
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
