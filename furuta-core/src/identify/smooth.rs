//! Zero-phase smoothing and differentiation of sampled signals: local polynomial least squares
//! (Savitzky–Golay) over a centred window of samples.

use nalgebra::{DMatrix, DVector};

/// The smoother: a polynomial of degree `order` fitted by least squares to the `window`
/// samples centred on each instant (the window slides inward at the two ends), evaluated with
/// its first two derivatives at that instant.
///
/// On uniform samples this is the Savitzky–Golay filter; the fit uses the actual times, so
/// uneven sampling is handled too. A centred window has no phase lag: the derivative of a
/// delayed signal is not delayed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothing {
    /// Number of samples in the window (odd, greater than `order`).
    pub window: usize,
    /// Degree of the local polynomial (2 or more, for a second derivative).
    pub order: usize,
}

impl Default for Smoothing {
    /// A window of 21 samples (40 ms at 500 Hz) and cubic polynomials.
    fn default() -> Self {
        Smoothing {
            window: 21,
            order: 3,
        }
    }
}

impl Smoothing {
    /// Why these settings cannot smooth `n` samples, if they cannot.
    pub fn check(&self, n: usize) -> Result<(), String> {
        if self.order < 2 {
            return Err(format!(
                "the smoothing polynomial's degree must be at least 2 (for accelerations), not {}",
                self.order
            ));
        }
        if self.window.is_multiple_of(2) || self.window <= self.order {
            return Err(format!(
                "the smoothing window must be odd and longer than the degree {}, not {}",
                self.order, self.window
            ));
        }
        if n < self.window {
            return Err(format!(
                "{n} samples are fewer than the smoothing window of {}",
                self.window
            ));
        }
        Ok(())
    }

    /// The smoothed values and first two derivatives of `x(t)` at every sample. `t` increases
    /// strictly and `x.len() == t.len() >= window` ([`check`](Self::check)).
    #[must_use]
    pub fn apply(&self, t: &[f64], x: &[f64]) -> Vec<[f64; 3]> {
        let n = t.len();
        let half = self.window / 2;
        let cols = self.order + 1;
        (0..n)
            .map(|k| {
                let start = k.saturating_sub(half).min(n - self.window);
                let t0 = t[k];
                // A scale of time keeps the Vandermonde matrix well conditioned.
                let span = (t[start + self.window - 1] - t[start]).max(f64::MIN_POSITIVE);
                let a = DMatrix::from_fn(self.window, cols, |i, j| {
                    ((t[start + i] - t0) / span).powi(j as i32)
                });
                let b = DVector::from_fn(self.window, |i, _| x[start + i]);
                let c = a
                    .svd(true, true)
                    .solve(&b, 1e-14)
                    .unwrap_or_else(|_| DVector::zeros(cols));
                [c[0], c[1] / span, 2.0 * c[2] / (span * span)]
            })
            .collect()
    }
}

/// The angle of an S¹ point, unwrapped along a sequence (continuous, counting turns).
#[must_use]
pub fn unwrap(points: &[(f64, f64)]) -> Vec<f64> {
    let mut out = Vec::with_capacity(points.len());
    let mut prev: Option<f64> = None;
    for &(c, s) in points {
        let a = s.atan2(c);
        let v = match prev {
            None => a,
            Some(p) => {
                let d = (a - p + core::f64::consts::PI).rem_euclid(core::f64::consts::TAU)
                    - core::f64::consts::PI;
                p + d
            }
        };
        out.push(v);
        prev = Some(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cubic_is_differentiated_exactly_and_a_sine_closely() {
        let t: Vec<f64> = (0..200)
            .map(|k| 0.002 * k as f64 + 0.0001 * (k % 3) as f64)
            .collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 + 2.0 * t - 3.0 * t * t + 0.5 * t.powi(3))
            .collect();
        let s = Smoothing::default().apply(&t, &x);
        for (k, &tk) in t.iter().enumerate() {
            let want = [x[k], 2.0 - 6.0 * tk + 1.5 * tk * tk, -6.0 + 3.0 * tk];
            for d in 0..3 {
                assert!(
                    (s[k][d] - want[d]).abs() < 1e-8,
                    "{k} {d}: {} vs {}",
                    s[k][d],
                    want[d]
                );
            }
        }
        let x: Vec<f64> = t.iter().map(|&t| (3.0 * t).sin()).collect();
        let s = Smoothing::default().apply(&t, &x);
        let k = 100;
        assert!((s[k][1] - 3.0 * (3.0 * t[k]).cos()).abs() < 1e-6);
        // The bias of a local cubic's second derivative over ±a is a² f⁽⁴⁾ / 14 (the t⁴ term
        // projected on the cubics): 81 · 0.02² / 14 = 2.3e-3 here.
        let bias = 81.0 * 0.02f64.powi(2) / 14.0;
        assert!((s[k][2] + 9.0 * (3.0 * t[k]).sin()).abs() < 1.2 * bias);
    }

    #[test]
    fn unwrapping_counts_turns() {
        let pts: Vec<(f64, f64)> = (0..100)
            .map(|k| {
                let a = 0.3 * k as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let u = unwrap(&pts);
        for (k, v) in u.iter().enumerate() {
            assert!((v - 0.3 * k as f64).abs() < 1e-12);
        }
    }
}
