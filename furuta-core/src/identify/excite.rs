//! Excitation signals for a recording: multisines and chirps that respect an input limit.

use core::f64::consts::PI;

/// The shape of an excitation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A sum of sines at the harmonics of `1/t_end` in the band, with Schroeder's phases (a low
    /// crest factor), scaled so that its largest sample is the limit.
    Multisine,
    /// A linear sweep of the band's frequencies over the run, at the limit's amplitude.
    Chirp,
}

/// An excitation: `inputs` signals, sampled at `rate` for `t_end` seconds, each within
/// `±u_max`, exciting frequencies from `f_low` to `f_high` \[Hz\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Excitation {
    /// Multisine or chirp.
    pub kind: Kind,
    /// The input limit (positive).
    pub u_max: f64,
    /// Duration \[s\].
    pub t_end: f64,
    /// Samples per second.
    pub rate: f64,
    /// Lowest frequency \[Hz\].
    pub f_low: f64,
    /// Highest frequency \[Hz\].
    pub f_high: f64,
}

/// Why an [`Excitation`] is unusable: the setting at fault, its value and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct ExcitationError {
    /// The field's name (`u_max`, `t_end`, `rate`, `f_low`, `f_high`).
    pub setting: &'static str,
    /// Its value.
    pub value: f64,
    /// Why it is refused.
    pub message: String,
}

impl core::fmt::Display for ExcitationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} = {}: {}", self.setting, self.value, self.message)
    }
}

impl std::error::Error for ExcitationError {}

impl Excitation {
    /// Why the settings are unusable, if they are: the setting at fault (its field's name)
    /// and the reason.
    ///
    /// # Errors
    /// A limit, duration or rate that is not positive and finite, a band that is not
    /// `0 < f_low < f_high` or reaches above the Nyquist frequency, a multisine too short for any
    /// harmonic in the band.
    pub fn check(&self) -> Result<(), ExcitationError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let fail = |setting: &'static str, value: f64, message: String| {
            Err(ExcitationError {
                setting,
                value,
                message,
            })
        };
        if !positive(self.u_max) {
            return fail(
                "u_max",
                self.u_max,
                "the input limit must be positive".into(),
            );
        }
        if !positive(self.t_end) {
            return fail("t_end", self.t_end, "the duration must be positive".into());
        }
        if !positive(self.rate) {
            return fail("rate", self.rate, "the sample rate must be positive".into());
        }
        if !positive(self.f_low) {
            return fail(
                "f_low",
                self.f_low,
                "the band's bottom must be positive".into(),
            );
        }
        if !(self.f_high > self.f_low && self.f_high.is_finite()) {
            return fail(
                "f_high",
                self.f_high,
                format!(
                    "the band must be f_low < f_high, with f_low = {} Hz",
                    self.f_low
                ),
            );
        }
        if self.f_high > 0.5 * self.rate {
            return fail(
                "f_high",
                self.f_high,
                format!(
                    "the band's top is above the Nyquist frequency {} Hz of the rate",
                    0.5 * self.rate
                ),
            );
        }
        let first = (self.f_low * self.t_end).ceil().max(1.0);
        if self.kind == Kind::Multisine && (self.f_high * self.t_end).floor() < first {
            return fail(
                "t_end",
                self.t_end,
                format!(
                    "a multisine of {} s has harmonics of {} Hz only, none from {} to {} Hz: \
                     lengthen the run or widen the band",
                    self.t_end,
                    1.0 / self.t_end,
                    self.f_low,
                    self.f_high
                ),
            );
        }
        Ok(())
    }

    /// The sample times and, per sample, the `inputs` values (input `j` of a multisine takes
    /// every `inputs`-th harmonic from the `j`-th, so that the inputs are uncorrelated; chirps
    /// of several inputs are shifted in time).
    #[must_use]
    pub fn samples(&self, inputs: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
        let n = (self.t_end * self.rate).round() as usize + 1;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / self.rate).collect();
        let mut u = vec![vec![0.0; inputs]; n];
        for j in 0..inputs {
            let s = match self.kind {
                Kind::Multisine => self.multisine(&t, j, inputs),
                Kind::Chirp => self.chirp(&t, j, inputs),
            };
            for (row, v) in u.iter_mut().zip(s) {
                row[j] = v;
            }
        }
        (t, u)
    }

    fn multisine(&self, t: &[f64], j: usize, inputs: usize) -> Vec<f64> {
        let f0 = 1.0 / self.t_end;
        let first = ((self.f_low / f0).ceil() as usize).max(1);
        let last = (self.f_high / f0).floor() as usize;
        let ks: Vec<usize> = (first..=last).filter(|k| k % inputs.max(1) == j).collect();
        let m = ks.len().max(1) as f64;
        let raw: Vec<f64> = t
            .iter()
            .map(|&t| {
                ks.iter()
                    .enumerate()
                    .map(|(i, &k)| {
                        let phase = -PI * (i * (i + 1)) as f64 / m;
                        (2.0 * PI * k as f64 * f0 * t + phase).cos()
                    })
                    .sum()
            })
            .collect();
        let peak = raw.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        raw.into_iter()
            .map(|x| {
                if peak > 0.0 {
                    self.u_max * x / peak
                } else {
                    0.0
                }
            })
            .collect()
    }

    fn chirp(&self, t: &[f64], j: usize, inputs: usize) -> Vec<f64> {
        let shift = self.t_end * j as f64 / inputs.max(1) as f64;
        let rate = (self.f_high - self.f_low) / self.t_end;
        t.iter()
            .map(|&t| {
                let s = (t + shift) % self.t_end;
                self.u_max * (2.0 * PI * (self.f_low * s + 0.5 * rate * s * s)).sin()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_respect_the_limit_and_reach_it() {
        for kind in [Kind::Multisine, Kind::Chirp] {
            let e = Excitation {
                kind,
                u_max: 3.0,
                t_end: 10.0,
                rate: 500.0,
                f_low: 0.2,
                f_high: 5.0,
            };
            e.check().unwrap();
            let (t, u) = e.samples(2);
            assert_eq!(t.len(), 5001);
            let peak = u.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
            assert!(peak <= 3.0 + 1e-12 && peak > 2.9, "{kind:?}: {peak}");
        }
    }
}
