//! The whole digital swing-up controller of a model, designed in one call: the energy swing-up,
//! the discrete LQR at the sample rate, its checked catch region, the supervisor, and the sampled
//! loop with its sensing.

use nalgebra::{DMatrix, SVector};

use super::catch::{catch_region, CatchRegion, RELEASE_FACTOR};
use super::local_lqr::LocalLqr;
use super::sampled::{Observer, SampledLoop, Sensing};
use super::supervisor::Supervisor;
use super::swing_up::EnergySwingUp;
use super::ControlError;
use crate::analysis::Equilibrium;
use crate::model::Model;

/// The controller [`digital_swing_up`] builds.
pub type DigitalSwingUp<M, const NQ: usize, const NU: usize> =
    SampledLoop<Supervisor<EnergySwingUp<M, NQ, NU>, NQ, NU>, NQ, NU>;

/// How the digital swing-up of [`digital_swing_up`] runs.
#[derive(Clone, Debug)]
pub struct DigitalDesign<const NU: usize> {
    /// The input limits, in the inputs' units (N m for a torque, V for a motor voltage).
    pub u_max: SVector<f64, NU>,
    /// The sample period \[s\].
    pub period: f64,
    /// A one-sample computation delay (compensated by predicting the state one period ahead).
    pub delay: bool,
    /// What the controller reads.
    pub sensing: Sensing,
    /// The LQR's state weight `Q` per sample (default identity).
    pub q: Option<DMatrix<f64>>,
    /// The LQR's input weight `R` per sample (default identity).
    pub r: Option<DMatrix<f64>>,
}

/// The digital swing-up controller of `model` and its catch region: the energy swing-up
/// ([`EnergySwingUp`], limited to `u_max`), the discrete LQR of the upright equilibrium at the
/// sample period ([`LocalLqr::from_linearization_sampled`]) with every S¹ link the model is
/// symmetric in left free, the catch region `xᵀSx ≤ c` of [`catch_region`] (on which the LQR
/// does not saturate and the nonlinear sampled loop decreases `xᵀSx`), a [`Supervisor`] that
/// catches there and releases above [`RELEASE_FACTOR`]` · c`, all inside a [`SampledLoop`] at
/// the period with the delay and sensing asked for (with [`Observer::Kalman`], the extended
/// Kalman filter of `model` in the loop).
///
/// # Errors
/// A limit or period that is not positive and finite ([`ControlError::NonFinite`]); the
/// errors of the equilibrium, the design and the swing-up.
pub fn digital_swing_up<M, const NQ: usize, const NU: usize>(
    model: &M,
    design: &DigitalDesign<NU>,
) -> Result<(DigitalSwingUp<M, NQ, NU>, CatchRegion), ControlError>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    if !(design.period.is_finite() && design.period > 0.0) {
        return Err(ControlError::NonFinite {
            what: "the sample period (it must be positive and finite)",
        });
    }
    let up = Equilibrium::inverted(model).map_err(ControlError::Analysis)?;
    let lin = up.linearize(model).map_err(ControlError::Analysis)?;
    let n = 2 * lin.chart.dim();
    let q = design.q.clone().unwrap_or_else(|| DMatrix::identity(n, n));
    let r = design
        .r
        .clone()
        .unwrap_or_else(|| DMatrix::identity(NU, NU));
    let mut lqr = LocalLqr::from_linearization_sampled(M::MANIFOLDS, &lin, &q, &r, design.period)?;
    for link in 0..M::MANIFOLDS.len() {
        if let Ok(free) = lqr.clone().with_free_link(model, link) {
            lqr = free;
        }
    }
    let swing = EnergySwingUp::new(model, &up.q, design.u_max)?;
    let region = catch_region(model, &lqr, &design.u_max, design.period);
    let sup = Supervisor::new(swing, lqr, design.u_max, design.period)
        .with_catch_region(&region, RELEASE_FACTOR);
    let mut c = SampledLoop::new(
        sup,
        M::MANIFOLDS,
        design.period,
        design.delay,
        design.sensing,
    );
    if design.delay {
        c = c.with_prediction(model.clone());
    }
    if let Sensing::Encoders {
        observer: Observer::Kalman { .. },
        ..
    }
    | Sensing::Measured {
        observer: Observer::Kalman { .. },
        ..
    } = design.sensing
    {
        c = c.with_observer_model(model.clone());
    }
    Ok((c, region))
}
