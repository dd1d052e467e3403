//! What the rig measures at each sample of its digital loop (`--encoder-counts` at `--rate`),
//! written by `--measurements`.

use std::io::{self, Write};
use std::path::PathBuf;

use furuta::estimate::{link_angle, Encoder, Unwrap};
use furuta::Manifold;

use super::super::digital::{encoder_counts, Sampling};
use super::super::estimate::measurement_header;
use super::super::state::Link;
use super::super::values::create;
use super::super::Failure;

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
    /// Checks `--measurements` with `--rate` and `--encoder-counts`, against the integrator's
    /// step `dt` and whether it is a fixed-step one ([`Digital::parse`] checks the flags'
    /// combinations).
    pub fn parse(
        path: Option<&PathBuf>,
        rate: Option<f64>,
        counts: Option<i64>,
        dt: f64,
        fixed_step: bool,
    ) -> Result<Option<MeasurementsArg>, Failure> {
        let Some(path) = path else {
            return Ok(None);
        };
        let (Some(rate), Some(counts)) = (rate, counts) else {
            return Err(Failure::Usage(
                "--measurements needs --rate HZ and --encoder-counts N".into(),
            ));
        };
        let sampling = Sampling::parse(rate, dt, fixed_step)?;
        let encoder = encoder_counts(counts)?;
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
