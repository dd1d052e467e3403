//! The rig's digital loop, as `simulate` and `basin` take it: the sample rate (`--rate`), the
//! encoders (`--encoder-counts`), the observer that estimates the state from them
//! (`--observer`, `--q-noise`) and a computation delay (`--delay`). The sample instants are
//! held here, in one place, so that whatever runs at the rate (a sampled controller, the
//! measurements) takes them from it.

use clap::Args;
use furuta::control::{Observer, Sensing};
use furuta::estimate::{Encoder, DEFAULT_Q_NOISE};

use super::Failure;

/// The flags of the rig's digital loop.
#[derive(Clone, Copy, Debug, Args)]
pub struct LoopArgs {
    /// Sample rate [Hz] of the rig's digital loop (every 1/rate, a whole number of steps of
    /// --dt; rk4 or lgvi): the --controller runs at it with a zero-order hold (the LQR designed
    /// in discrete time for it), and `simulate --measurements` samples at it.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Counts per revolution of the encoders on the S¹ links (at least 4; an S² link is read by
    /// a gimbal of two): the --controller reads them and estimates the state (--observer), and
    /// `simulate --measurements` records them. Needs --rate.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub encoder_counts: Option<i64>,
    /// A one-sample computation delay in the controller's loop: the input computed at a sample
    /// is applied from the next one (compensated by predicting the state). Needs --rate.
    #[arg(long)]
    pub delay: bool,
    /// How the controller estimates the state from the --encoder-counts readings: the extended
    /// Kalman filter of `furuta estimate` (default) or the filtered difference.
    #[arg(long, value_enum, value_name = "kalman|difference")]
    pub observer: Option<ObserverKind>,
    /// The Kalman observer's process noise: spectral density of the generalized-acceleration
    /// noise on every link [rad²/s³] (default 1e-2).
    #[arg(long, value_name = "Q", allow_negative_numbers = true)]
    pub q_noise: Option<f64>,
}

/// The sample instants of a run: every `steps_per_sample` integrator steps of `dt`, that is at
/// `t0 + k / rate`.
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// The sample period `1/rate`, s.
    pub period: f64,
    /// Integrator steps per sample period.
    pub steps_per_sample: usize,
}

impl Sampling {
    /// Checks `--rate` against the integration: a positive finite rate, a fixed-step integrator
    /// (`fixed_step`), and a time step `dt` that divides the period.
    pub fn parse(rate: f64, dt: f64, fixed_step: bool) -> Result<Sampling, Failure> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(Failure::Usage(format!(
                "--rate {rate}: the sample rate must be positive and finite"
            )));
        }
        if !fixed_step {
            return Err(Failure::Usage(
                "--rate samples at fixed instants; use a fixed-step integrator (--integrator rk4 or lgvi)".into(),
            ));
        }
        let ratio = 1.0 / (rate * dt);
        let n = ratio.round();
        if n < 1.0 || (ratio - n).abs() > 1e-9 * ratio {
            return Err(Failure::Usage(format!(
                "--rate {rate}: the sample period {} s must be a whole number of steps of --dt {}",
                1.0 / rate,
                dt
            )));
        }
        Ok(Sampling {
            period: 1.0 / rate,
            steps_per_sample: n as usize,
        })
    }

    /// The time since the start of the sample instant reached after `step` integrator steps,
    /// `None` between instants.
    pub fn instant(&self, step: usize) -> Option<f64> {
        step.is_multiple_of(self.steps_per_sample)
            .then(|| (step / self.steps_per_sample) as f64 * self.period)
    }
}

/// How a sampled controller reading encoders estimates the state (`--observer`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ObserverKind {
    /// The extended Kalman filter of `furuta estimate` on the model, driven by the applied
    /// inputs.
    Kalman,
    /// The lab baseline: the filtered difference of the readings at a quarter of the Nyquist
    /// frequency.
    Difference,
}

/// The controller's digital loop (`--controller` with `--rate`): its sample instants, its
/// encoders and its observer, its delay.
#[derive(Clone, Copy, Debug)]
pub struct Digital {
    /// The sample instants.
    pub sampling: Sampling,
    /// What the controller reads.
    pub sensing: Sensing,
    /// A one-sample computation delay.
    pub delay: bool,
}

impl Digital {
    /// Checks the loop's flags together, against the integrator's step `dt` and whether it is a
    /// fixed-step one; `controller` and `measurements` tell whether a controller closes the loop
    /// and whether `--measurements` records it. `None` without `--rate` or a controller.
    pub fn parse(
        f: &LoopArgs,
        controller: bool,
        measurements: bool,
        dt: f64,
        fixed_step: bool,
    ) -> Result<Option<Digital>, Failure> {
        let need = |flag: &str, what: &str| Failure::Usage(format!("{flag} needs {what}"));
        let controller_flags = [
            ("--delay", f.delay),
            ("--observer", f.observer.is_some()),
            ("--q-noise", f.q_noise.is_some()),
        ];
        // A controller's flag without a controller is named first: it is the flag in error.
        if let Some((flag, _)) = controller_flags
            .iter()
            .find(|(_, given)| *given && !controller)
        {
            return Err(need(flag, "--controller lqr|swing-up"));
        }
        if f.rate.is_some() && !controller && !measurements {
            return Err(need(
                "--rate",
                "--controller lqr|swing-up (the controller's sample rate) or --measurements",
            ));
        }
        if f.encoder_counts.is_some() && f.rate.is_none() {
            return Err(need(
                "--encoder-counts",
                "--rate HZ (the encoders are read at the samples)",
            ));
        }
        for (flag, given) in controller_flags {
            if given && f.rate.is_none() {
                return Err(need(flag, "--rate HZ"));
            }
        }
        for (flag, given) in [
            ("--observer", f.observer.is_some()),
            ("--q-noise", f.q_noise.is_some()),
        ] {
            if given && f.encoder_counts.is_none() {
                return Err(need(
                    flag,
                    "--encoder-counts N (it estimates the state from encoders)",
                ));
            }
        }
        if f.q_noise.is_some() && f.observer == Some(ObserverKind::Difference) {
            return Err(Failure::Usage(
                "--q-noise is the Kalman filter's; --observer difference takes none".into(),
            ));
        }
        let (Some(rate), true) = (f.rate, controller) else {
            return Ok(None);
        };
        let sampling = Sampling::parse(rate, dt, fixed_step)?;
        let sensing = match f.encoder_counts {
            None => Sensing::Exact,
            Some(n) => {
                let counts = encoder_counts(n)?.counts();
                let observer = match f.observer.unwrap_or(ObserverKind::Kalman) {
                    ObserverKind::Kalman => {
                        let q_noise = f.q_noise.unwrap_or(DEFAULT_Q_NOISE);
                        if !(q_noise.is_finite() && q_noise >= 0.0) {
                            return Err(Failure::Usage(format!(
                                "--q-noise {q_noise}: the process noise density must be finite and >= 0"
                            )));
                        }
                        Observer::Kalman { q_noise }
                    }
                    ObserverKind::Difference => Observer::default_difference(sampling.period),
                };
                Sensing::Encoders { counts, observer }
            }
        };
        Ok(Some(Digital {
            sampling,
            sensing,
            delay: f.delay,
        }))
    }

    /// The loop in words, for the controller's description.
    pub fn describe(&self) -> String {
        let reads = match self.sensing {
            Sensing::Exact => "exact states".to_string(),
            Sensing::Encoders { counts, observer } | Sensing::Measured { counts, observer } => {
                format!(
                    "{counts}-count encoders, the state from {}",
                    match observer {
                        Observer::Kalman { q_noise } => format!(
                            "the extended Kalman filter (process noise {q_noise:e} rad²/s³)"
                        ),
                        Observer::Difference { cutoff } =>
                            format!("the filtered difference (cut-off {cutoff:.1} rad/s)"),
                    }
                )
            }
        };
        format!(
            "sampled at {} Hz (zero-order hold{}), reading {reads}",
            1.0 / self.sampling.period,
            if self.delay { ", one-sample delay" } else { "" }
        )
    }
}

/// `--encoder-counts N` as an encoder.
pub fn encoder_counts(counts: i64) -> Result<Encoder, Failure> {
    u32::try_from(counts)
        .ok()
        .and_then(|n| Encoder::new(n).ok())
        .ok_or_else(|| {
            Failure::Usage(format!(
                "--encoder-counts {counts}: an encoder needs at least 4 counts per revolution"
            ))
        })
}
