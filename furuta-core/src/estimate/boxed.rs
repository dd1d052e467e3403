//! A filter with one sensor per link behind a trait object, for code that picks the model at
//! run time (the command line, the Python package).

use std::boxed::Box;
use std::vec::Vec;

use nalgebra::{SMatrix, SVector};

use super::{with_link_sensors, DimsVisitor, Ekf, EstimateError, Sensors};
use crate::model::Model;
use crate::state::State;

/// How to set up a filter of one sensor per link ([`Sensors::per_link`]) for [`link_filter`].
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFilter {
    /// Sample rate, Hz.
    pub rate: f64,
    /// Encoder counts per revolution on the S¹ links.
    pub encoder_counts: u32,
    /// Standard deviation of the direction measured on each S² link, rad.
    pub direction_std: f64,
    /// Process noise: spectral density of the generalized acceleration noise, rad²/s³, one value
    /// per link (or one for all).
    pub q_noise: Vec<f64>,
    /// Standard deviation of the initial velocity estimate (zero), rad/s.
    pub initial_rate_std: f64,
    /// Runge–Kutta steps per sample.
    pub substeps: u32,
}

impl LinkFilter {
    /// `rate` Hz and `encoder_counts` counts with the defaults: direction noise 0.01 rad,
    /// process noise [`DEFAULT_Q_NOISE`] on every link, initial rate uncertainty 1 rad/s, one
    /// Runge–Kutta step per sample.
    #[must_use]
    pub fn new(rate: f64, encoder_counts: u32) -> Self {
        Self {
            rate,
            encoder_counts,
            direction_std: 0.01,
            q_noise: std::vec![DEFAULT_Q_NOISE],
            initial_rate_std: 1.0,
            substeps: 1,
        }
    }
}

/// The default process noise density, rad²/s³ (see `docs/estimation.md` for how it was chosen).
pub const DEFAULT_Q_NOISE: f64 = 1e-2;

/// A running filter whose model and sizes are known only at run time. Measurements stack one
/// encoder angle per S¹ link (rad) and one direction (3 components) per S² link, in chain
/// order.
pub trait DynFilter: Send + Sync {
    /// Predicts over one period with `u_prev` (the input held since the previous sample), unless
    /// `None` (the first sample), then corrects with the measurement `y`; returns the normalized
    /// innovation squared.
    ///
    /// # Errors
    /// Wrong lengths ([`EstimateError::Dimension`]) and those of [`Ekf::predict`] and
    /// [`Ekf::correct`].
    fn step(&mut self, y: &[f64], u_prev: Option<&[f64]>) -> Result<f64, EstimateError>;
    /// The estimated configuration (ambient).
    fn q(&self) -> Vec<f64>;
    /// The estimated velocity (ambient).
    fn qd(&self) -> Vec<f64>;
    /// The standard deviation of each local coordinate of the error state `(δξ, δξ̇)`.
    fn std_dev(&self) -> Vec<f64>;
    /// The number of measured components.
    fn measured(&self) -> usize;
    /// A copy of the filter in its current state.
    fn boxed_clone(&self) -> Box<dyn DynFilter>;
}

impl<M, const NQ: usize, const NU: usize, const NX: usize, const NY: usize> DynFilter
    for Ekf<M, NQ, NU, NX, NY>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    fn step(&mut self, y: &[f64], u_prev: Option<&[f64]>) -> Result<f64, EstimateError> {
        if y.len() != NY {
            return Err(EstimateError::Dimension {
                what: "the measurement",
                expected: NY,
                got: y.len(),
            });
        }
        if let Some(u) = u_prev {
            if u.len() != NU {
                return Err(EstimateError::Dimension {
                    what: "the input",
                    expected: NU,
                    got: u.len(),
                });
            }
            self.predict(&SVector::from_column_slice(u))?;
        }
        self.correct(&SVector::from_column_slice(y))
    }

    fn q(&self) -> Vec<f64> {
        Ekf::q(self).as_slice().to_vec()
    }

    fn qd(&self) -> Vec<f64> {
        Ekf::qd(self).as_slice().to_vec()
    }

    fn std_dev(&self) -> Vec<f64> {
        self.covariance()
            .diagonal()
            .iter()
            .map(|v| v.max(0.0).sqrt())
            .collect()
    }

    fn measured(&self) -> usize {
        NY
    }

    fn boxed_clone(&self) -> Box<dyn DynFilter> {
        Box::new(self.clone())
    }
}

/// A filter of `model` with one sensor per link set up by `config`, started at the
/// configuration the first measurement `y0` reads, at rest, with the sensors' variance on the
/// configuration and `initial_rate_std²` on the rates. `None` when the model has more than 4
/// degrees of freedom ([`with_link_sensors`]).
///
/// # Errors
/// Those of [`Sensors::per_link`], [`Ekf::new`], [`Ekf::with_process_noise`] and
/// [`Ekf::with_substeps`]; a `y0` of the wrong length or not finite.
pub fn link_filter<M, const NQ: usize, const NU: usize>(
    model: M,
    config: &LinkFilter,
    y0: &[f64],
) -> Option<Result<Box<dyn DynFilter>, EstimateError>>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    with_link_sensors(M::MANIFOLDS, Build::<M, NQ, NU> { model, config, y0 })
}

struct Build<'a, M, const NQ: usize, const NU: usize> {
    model: M,
    config: &'a LinkFilter,
    y0: &'a [f64],
}

impl<M, const NQ: usize, const NU: usize> DimsVisitor for Build<'_, M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    type Output = Result<Box<dyn DynFilter>, EstimateError>;

    fn visit<const NX: usize, const NY: usize>(self) -> Self::Output {
        let c = self.config;
        let manifolds = M::MANIFOLDS;
        let sensors = Sensors::<NY>::per_link(manifolds, NQ, c.encoder_counts, c.direction_std)?;
        if self.y0.len() != NY {
            return Err(EstimateError::Dimension {
                what: "the measurement",
                expected: NY,
                got: self.y0.len(),
            });
        }
        if let Some(index) = self.y0.iter().position(|x| !x.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "measurement",
                index,
            });
        }
        let y0 = SVector::<f64, NY>::from_column_slice(self.y0);
        let q0 = sensors
            .configuration::<NQ>(manifolds, &y0)
            .ok_or(EstimateError::NonFinite {
                what: "measurement",
                index: 0,
            })?;
        let start = State::new_projected(manifolds, q0, SVector::zeros())?;
        if !(c.initial_rate_std.is_finite() && c.initial_rate_std > 0.0) {
            return Err(EstimateError::Noise {
                what: "the initial rate uncertainty",
                value: c.initial_rate_std,
            });
        }
        let enc = super::Encoder::new(c.encoder_counts)?;
        let d = NX / 2;
        let mut p0 = SMatrix::<f64, NX, NX>::zeros();
        let mut col = 0;
        for m in manifolds {
            for _ in 0..m.dim() {
                p0[(col, col)] = match m {
                    crate::Manifold::S1 => enc.variance(),
                    crate::Manifold::S2 => c.direction_std * c.direction_std,
                };
                p0[(d + col, d + col)] = c.initial_rate_std * c.initial_rate_std;
                col += 1;
            }
        }
        let q_noise = match c.q_noise.len() {
            1 => std::vec![c.q_noise[0]; manifolds.len()],
            _ => c.q_noise.clone(),
        };
        let ekf = Ekf::<M, NQ, NU, NX, NY>::new(self.model, sensors, c.rate, &start, p0)?
            .with_process_noise(&q_noise)?
            .with_substeps(c.substeps)?;
        Ok(Box::new(ekf))
    }
}
