//! The noise of a quantized reading. Readings far apart in angle have independent
//! quantization errors, uniform of variance `Δ²/12`; but while the angle moves less than a
//! cell between samples, successive readings carry nearly the same error. A filter that counts
//! each of them as new evidence grows overconfident the longer a link rests: on the
//! conventional swing-up of `examples/estimation.rs` its normalized estimation error squared
//! rises from 4 (the number of error coordinates) while swinging to 16 once balanced.
//!
//! A link turning at rate `v` crosses a cell in `T = Δ/v`; its quantization error is then a
//! sawtooth of period `T`, whose autocorrelation is `ρ(τ) = 1 − 6|τ|/T + 6τ²/T²` on
//! `|τ| ≤ T/2`. Its central positive lobe ends at `τ₀ = T (1/2 − 1/√12)` and has the area
//! `∫ ρ = T/(3√3)`: the error's correlation time. Readings within it carry one reading's
//! information, so each is given the variance `Δ²/12` times the number of samples in it (the
//! standard inflation for measurement noise correlated over `n` samples):
//!
//! `R = Δ²/12 · max(1, Δ / (3√3 · h · (|θ̂̇| + σ_θ̇)))`,
//!
//! with the rate taken from the estimate and its standard deviation (a rate the filter is
//! unsure of may be crossing cells). A link that crosses a cell in less than `3√3` samples keeps
//! `Δ²/12`.
//!
//! Tried and left: Curry's interval update (conditioning the Gaussian prior on the reading's
//! cell) truncates the prior again at each repeated reading and shrinks its variance
//! geometrically (NEES in the thousands); counting a run of identical readings as at most two
//! readings (variance `Δ²/12 · n(n+1)/2` for the `n`-th) left it overconfident at rest (NEES
//! 8–9); the whole crossing time `T` instead of `T/(3√3)` made it conservative (NEES 2.5).

/// `3√3`: the cell-crossing time over the quantization error's correlation time.
const CROSSING_OVER_CORRELATION: f64 = 5.196_152_422_706_632;

/// The variance of an encoder reading of cell width `w` sampled every `h` seconds, for a link
/// whose estimated rate is `rate` (rad/s) with standard deviation `rate_std`.
#[must_use]
pub(crate) fn reading_variance(w: f64, h: f64, rate: f64, rate_std: f64) -> f64 {
    let white = w * w / 12.0;
    let per_sample = CROSSING_OVER_CORRELATION * h * (rate.abs() + rate_std.max(0.0));
    if per_sample >= w || !per_sample.is_finite() {
        white
    } else if per_sample > 0.0 {
        white * (w / per_sample)
    } else {
        white / f64::EPSILON
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sawtooth's correlation time by quadrature of its autocorrelation's central lobe.
    #[test]
    fn the_correlation_time_is_that_of_the_sawtooth() {
        let rho = |x: f64| 1.0 - 6.0 * x.abs() + 6.0 * x * x;
        let x0 = 0.5 - 1.0 / 12f64.sqrt();
        assert!(rho(x0).abs() < 1e-15);
        let n = 100_000;
        let h = 2.0 * x0 / n as f64;
        let area: f64 = (0..n).map(|i| rho(-x0 + (i as f64 + 0.5) * h) * h).sum();
        assert!(
            (area * CROSSING_OVER_CORRELATION - 1.0).abs() < 1e-9,
            "{area}"
        );
        assert!((CROSSING_OVER_CORRELATION - 3.0 * 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn moving_links_keep_the_white_variance_and_slow_ones_count_a_correlation_time_once() {
        let w = core::f64::consts::TAU / 2048.0;
        let h = 2e-3;
        let white = w * w / 12.0;
        assert_eq!(reading_variance(w, h, 5.0, 0.0), white);
        assert_eq!(reading_variance(w, h, -0.1, 10.0), white);
        // Ten samples in a correlation time.
        let rate = 0.1 * w / (CROSSING_OVER_CORRELATION * h);
        let r = reading_variance(w, h, rate, 0.0);
        assert!((r / white - 10.0).abs() < 1e-12, "{r}");
        // The rate's uncertainty counts as motion.
        let r = reading_variance(w, h, -0.5 * rate, 0.5 * rate);
        assert!((r / white - 10.0).abs() < 1e-12, "{r}");
        assert!(reading_variance(w, h, 0.0, 0.0).is_finite());
    }
}
