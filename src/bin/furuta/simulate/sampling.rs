//! The rig's digital loop: its sample rate (`--rate`) and what it measures at each sample
//! (`--encoder-counts`, written by `--measurements`). The sampling is held here, in one place,
//! so that whatever else runs at the rate (a sampled controller) takes its instants from it.

use std::io::{self, Write};
use std::path::PathBuf;

use furuta::estimate::{link_angle, Encoder, Unwrap};
use furuta::Manifold;

use super::super::estimate::measurement_header;
use super::super::state::Link;
use super::super::values::create;
use super::super::Failure;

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

/// `--measurements`, checked before the model is known: the file and the encoder.
pub struct MeasurementsArg {
    /// Where the CSV goes.
    pub path: PathBuf,
    /// The writer, created at once (a bad path fails before the run).
    pub writer: Box<dyn Write>,
    /// The encoder on every S¹ link.
    pub encoder: Encoder,
    /// The sample instants.
    pub sampling: Sampling,
}

impl MeasurementsArg {
    /// Checks `--measurements`, `--rate` and `--encoder-counts` together, against the
    /// integrator's step `dt` and whether it is a fixed-step one.
    pub fn parse(
        path: Option<&PathBuf>,
        rate: Option<f64>,
        counts: Option<i64>,
        dt: f64,
        fixed_step: bool,
    ) -> Result<Option<MeasurementsArg>, Failure> {
        let Some(path) = path else {
            if let Some(flag) = [
                ("--rate", rate.is_some()),
                ("--encoder-counts", counts.is_some()),
            ]
            .iter()
            .find_map(|(f, g)| g.then_some(f))
            {
                return Err(Failure::Usage(format!(
                    "{flag} sets how --measurements FILE.csv samples the rig; give --measurements"
                )));
            }
            return Ok(None);
        };
        let (Some(rate), Some(counts)) = (rate, counts) else {
            return Err(Failure::Usage(
                "--measurements needs --rate HZ and --encoder-counts N".into(),
            ));
        };
        let sampling = Sampling::parse(rate, dt, fixed_step)?;
        let encoder = u32::try_from(counts)
            .ok()
            .and_then(|n| Encoder::new(n).ok())
            .ok_or_else(|| {
                Failure::Usage(format!(
                    "--encoder-counts {counts}: an encoder needs at least 4 counts per revolution"
                ))
            })?;
        let writer = Box::new(io::BufWriter::new(create("measurements", path)?));
        Ok(Some(MeasurementsArg {
            path: path.clone(),
            writer,
            encoder,
            sampling,
        }))
    }
}

/// Writes the measurement CSV of a run: at each sample instant the encoder angles of the S¹
/// links (unwrapped, then quantized), the exact directions of the S² links, and the inputs.
pub struct Measurements {
    arg: MeasurementsArg,
    links: Vec<Link>,
    unwrap: Vec<Unwrap>,
    seen: usize,
    error: Option<io::Error>,
}

impl Measurements {
    /// Starts the CSV (its header) for a model with `links` and inputs `torques`.
    pub fn new(mut arg: MeasurementsArg, links: &[Link], torques: &[&str]) -> Measurements {
        let error = writeln!(
            arg.writer,
            "{}",
            measurement_header(links, torques).join(",")
        )
        .err();
        Measurements {
            arg,
            links: links.to_vec(),
            unwrap: vec![Unwrap::new(); links.len()],
            seen: 0,
            error,
        }
    }

    /// Takes the state after the next integrator step (the first call: the initial state) and
    /// the input applied from it; writes a row at the sample instants, timed from `t0`, the
    /// run's start.
    pub fn see(&mut self, t0: f64, q: &[f64], u: &[f64]) {
        let step = self.seen;
        self.seen += 1;
        let Some(dt) = self.arg.sampling.instant(step) else {
            return;
        };
        if self.error.is_some() {
            return;
        }
        let t = t0 + dt;
        let mut row = format!("{t:?}");
        for (l, unwrap) in self.links.iter().zip(&mut self.unwrap) {
            let link = &q[l.offset..l.offset + l.manifold.ambient()];
            match l.manifold {
                Manifold::S1 => {
                    let angle = self.arg.encoder.read(unwrap.next(link_angle(link)));
                    row.push_str(&format!(",{angle:?}"));
                }
                Manifold::S2 => link.iter().for_each(|x| row.push_str(&format!(",{x:?}"))),
            }
        }
        u.iter().for_each(|x| row.push_str(&format!(",{x:?}")));
        if let Err(e) = writeln!(self.arg.writer, "{row}") {
            self.error = Some(e);
        }
    }

    /// Flushes the CSV; the first error writing it, if any.
    pub fn close(mut self) -> Result<(), Failure> {
        let path = self.arg.path.display().to_string();
        match self.error.take() {
            Some(e) => Err(e),
            None => self.arg.writer.flush(),
        }
        .map_err(|e| Failure::Failed(format!("writing --measurements {path}: {e}")))
    }
}
