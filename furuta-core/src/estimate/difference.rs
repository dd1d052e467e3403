//! The lab practice to compare against: differentiate the angles, low-pass the difference.

use core::f64::consts::TAU;

use nalgebra::{ComplexField, SVector};

use super::{wrap_angle, EstimateError};

/// A first-order filtered difference of `N` angles sampled at `rate` Hz: the backward
/// difference `(θ_k − θ_{k−1})/h` (wrapped into `(−π, π]/h`, so wrapped readings work) through
/// the first-order low-pass of cutoff `f_c`, discretized exactly for a held input:
///
/// `ω_k = α ω_{k−1} + (1 − α) (θ_k − θ_{k−1})/h`, `α = exp(−2π f_c h)`.
///
/// The first sample gives `ω = 0`. It lags by about `1/(2π f_c) + h/2` and passes the
/// quantization steps through as `Δ/h` spikes attenuated by `1 − α`: the trade-off the cutoff
/// sets.
///
/// ```
/// use furuta_core::estimate::FilteredDifference;
/// use furuta_core::nalgebra::SVector;
/// let mut f = FilteredDifference::<1>::new(500.0, 40.0).unwrap();
/// let mut w = SVector::<f64, 1>::zeros();
/// for k in 0..2000 {
///     w = f.update(&SVector::from([0.5 * k as f64 / 500.0]));
/// }
/// assert!((w[0] - 0.5).abs() < 1e-9); // a ramp of 0.5 rad/s, after the transient
/// assert!(FilteredDifference::<1>::new(500.0, -1.0).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredDifference<const N: usize> {
    h: f64,
    alpha: f64,
    last: Option<SVector<f64, N>>,
    rate: SVector<f64, N>,
}

impl<const N: usize> FilteredDifference<N> {
    /// A filtered difference at `rate` Hz with cutoff `cutoff` Hz.
    ///
    /// # Errors
    /// [`EstimateError::Rate`] or [`EstimateError::Cutoff`] when not positive and finite.
    pub fn new(rate: f64, cutoff: f64) -> Result<Self, EstimateError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(EstimateError::Rate { rate });
        }
        if !(cutoff.is_finite() && cutoff > 0.0) {
            return Err(EstimateError::Cutoff { cutoff });
        }
        let h = 1.0 / rate;
        Ok(Self {
            h,
            alpha: ComplexField::exp(-TAU * cutoff * h),
            last: None,
            rate: SVector::zeros(),
        })
    }

    /// The smoothing factor `α = exp(−2π f_c h)`.
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Takes the next angles (rad) and returns the filtered rates (rad/s).
    pub fn update(&mut self, angles: &SVector<f64, N>) -> SVector<f64, N> {
        if let Some(last) = self.last {
            for i in 0..N {
                let d = wrap_angle(angles[i] - last[i]) / self.h;
                self.rate[i] = self.alpha * self.rate[i] + (1.0 - self.alpha) * d;
            }
        }
        self.last = Some(*angles);
        self.rate
    }
}
