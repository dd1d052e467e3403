//! Why an estimator, a sensor or a baseline was refused or stopped.

use core::fmt;

use crate::model::Manifold;
use crate::state::StateError;

/// Why an estimator, a sensor or a baseline was refused, or a step could not be taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EstimateError {
    /// The initial state or the model's parameters are invalid.
    State(StateError),
    /// A size does not match: the error state (`NX` must be `2 · dim Q`), or the measurement
    /// (`NY` must be the sum of the sensors' measured components).
    Dimension {
        /// What is sized.
        what: &'static str,
        /// The size the model or the sensors need.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// A sensor names a link the model does not have.
    NoSuchLink {
        /// The sensor (0-based, declaration order).
        sensor: usize,
        /// The link named.
        link: usize,
        /// The model's number of links.
        links: usize,
    },
    /// A sensor is on a link of the wrong manifold (an encoder on an S² link).
    WrongManifold {
        /// The sensor.
        sensor: usize,
        /// The link.
        link: usize,
        /// The manifold the sensor needs.
        expected: Manifold,
    },
    /// An ambient sensor names a component past the last one.
    NoSuchComponent {
        /// The sensor.
        sensor: usize,
        /// The component named.
        component: usize,
        /// The number of ambient components (`NQ`).
        components: usize,
    },
    /// A noise level is negative, not finite, or zero where a positive one is needed.
    Noise {
        /// Which noise.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// An encoder with fewer than 4 counts per revolution.
    Counts {
        /// The counts given.
        counts: u32,
    },
    /// A sample rate that is not a positive finite number.
    Rate {
        /// The rate given (Hz).
        rate: f64,
    },
    /// A cutoff frequency that is not a positive finite number.
    Cutoff {
        /// The cutoff given (Hz).
        cutoff: f64,
    },
    /// Zero integrator steps per sample.
    Substeps,
    /// A measurement or an input is not finite.
    NonFinite {
        /// Which one.
        what: &'static str,
        /// Its index.
        index: usize,
    },
    /// The innovation covariance is not positive definite, or the estimate became non-finite:
    /// the filter has diverged (or a noise level is zero where the covariance is singular).
    Diverged,
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            EstimateError::State(e) => write!(f, "invalid initial state or model: {e}"),
            EstimateError::Dimension { what, expected, got } => {
                write!(f, "{what} has {got} components, the model and sensors need {expected}")
            }
            EstimateError::NoSuchLink { sensor, link, links } => write!(
                f,
                "sensor {sensor} is on link {link}, but the model has {links} links (0-based)"
            ),
            EstimateError::WrongManifold { sensor, link, expected } => write!(
                f,
                "sensor {sensor} needs an {} link, link {link} is not one",
                expected.name()
            ),
            EstimateError::NoSuchComponent { sensor, component, components } => write!(
                f,
                "sensor {sensor} reads ambient component {component}, but there are {components} (0-based)"
            ),
            EstimateError::Noise { what, value } => {
                write!(f, "{what} is {value}; it must be a finite number ≥ 0 (> 0 for a measurement)")
            }
            EstimateError::Counts { counts } => {
                write!(f, "an encoder needs at least 4 counts per revolution, got {counts}")
            }
            EstimateError::Rate { rate } => {
                write!(f, "the sample rate is {rate} Hz; it must be a positive finite number")
            }
            EstimateError::Cutoff { cutoff } => {
                write!(f, "the cutoff is {cutoff} Hz; it must be a positive finite number")
            }
            EstimateError::Substeps => write!(f, "the prediction needs at least one step per sample"),
            EstimateError::NonFinite { what, index } => {
                write!(f, "component {index} of the {what} is not finite")
            }
            EstimateError::Diverged => write!(
                f,
                "the filter diverged (innovation covariance not positive definite or a non-finite estimate)"
            ),
        }
    }
}

impl core::error::Error for EstimateError {}

impl From<StateError> for EstimateError {
    fn from(e: StateError) -> Self {
        EstimateError::State(e)
    }
}
