//! Encoders and angles of S¹ links: quantization, wrapping and unwrapping.

use core::f64::consts::{PI, TAU};

use nalgebra::{ComplexField, RealField};

use super::EstimateError;

/// The angle of an S¹ link `q = (q₁, q₂)` from `e1`, counter-clockwise: `atan2(q₂, q₁)` in
/// `(−π, π]`. This is what an encoder on the link reads, up to its zero and its quantization;
/// for an arm `q1 = (cos θ, sin θ)`, and a conventional pendulum hanging at `q2 = −e2` reads
/// `−π/2`.
///
/// ```
/// use furuta_core::estimate::link_angle;
/// assert!((link_angle(&[0.0, -1.0]) + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// ```
#[inline]
#[must_use]
pub fn link_angle(q: &[f64]) -> f64 {
    RealField::atan2(q[1], q[0])
}

/// `x` wrapped into `(−π, π]`.
///
/// ```
/// use furuta_core::estimate::wrap_angle;
/// use std::f64::consts::PI;
/// assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
/// assert_eq!(wrap_angle(PI), PI);
/// ```
#[inline]
#[must_use]
pub fn wrap_angle(x: f64) -> f64 {
    if x > -PI && x <= PI {
        return x;
    }
    let y = x - TAU * ComplexField::floor((x + PI) / TAU);
    if y <= -PI {
        y + TAU
    } else {
        y
    }
}

/// Makes a sequence of wrapped angles continuous: each reading is moved by a multiple of 2π to
/// within π of the previous result (the angle of a link that turns less than half a revolution
/// between two readings).
///
/// ```
/// use furuta_core::estimate::Unwrap;
/// let mut u = Unwrap::new();
/// let seq: Vec<f64> = [3.0, -3.0, -2.5].iter().map(|&a| u.next(a)).collect();
/// assert!((seq[1] - (-3.0 + std::f64::consts::TAU)).abs() < 1e-15);
/// assert!(seq[2] > seq[1]);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Unwrap {
    last: Option<f64>,
}

impl Unwrap {
    /// No reading seen yet.
    #[must_use]
    pub const fn new() -> Self {
        Self { last: None }
    }

    /// The continuous angle of the reading `angle` (the first reading is kept as it is).
    pub fn next(&mut self, angle: f64) -> f64 {
        let out = match self.last {
            None => angle,
            Some(last) => last + wrap_angle(angle - last),
        };
        self.last = Some(out);
        out
    }
}

/// An incremental encoder with `N` counts per revolution: it counts the edges it has passed,
/// so it reads an angle `θ` as `c Δ` with the count `c = ⌊θ/Δ⌋`, `Δ = 2π/N` — the lower edge
/// of the interval `[c Δ, (c + 1) Δ)` that holds `θ`. The angle is then uniform on that
/// interval: its mean is the reading plus `Δ/2` (which the filter's encoder model adds) and
/// its variance `Δ²/12`.
///
/// The reading keeps the turns (it quantizes an unwrapped angle): the count may exceed `N`.
///
/// ```
/// use furuta_core::estimate::Encoder;
/// let e = Encoder::new(2048).unwrap();
/// let d = e.resolution();
/// assert!((d - 2.0 * std::f64::consts::PI / 2048.0).abs() < 1e-18);
/// assert_eq!(e.count(10.6 * d), 10);
/// assert_eq!(e.count(-0.2 * d), -1);
/// assert_eq!(e.read(10.6 * d), 10.0 * d);
/// assert!((e.variance() - d * d / 12.0).abs() < 1e-20);
/// assert!(Encoder::new(3).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encoder {
    counts: u32,
}

impl Encoder {
    /// An encoder of `counts` counts per revolution.
    ///
    /// # Errors
    /// [`EstimateError::Counts`] below 4 counts.
    pub const fn new(counts: u32) -> Result<Self, EstimateError> {
        if counts < 4 {
            return Err(EstimateError::Counts { counts });
        }
        Ok(Self { counts })
    }

    /// Counts per revolution.
    #[must_use]
    pub const fn counts(&self) -> u32 {
        self.counts
    }

    /// `Δ = 2π/N`, rad.
    #[must_use]
    pub fn resolution(&self) -> f64 {
        TAU / f64::from(self.counts)
    }

    /// The variance of the reading error, `Δ²/12` (rad²).
    #[must_use]
    pub fn variance(&self) -> f64 {
        let d = self.resolution();
        d * d / 12.0
    }

    /// The count of the angle `angle` (rad, unwrapped): `⌊angle/Δ⌋`.
    #[must_use]
    pub fn count(&self, angle: f64) -> i64 {
        ComplexField::floor(angle / self.resolution()) as i64
    }

    /// The reading of the angle: its count times `Δ` (rad).
    #[must_use]
    pub fn read(&self, angle: f64) -> f64 {
        ComplexField::floor(angle / self.resolution()) * self.resolution()
    }
}
