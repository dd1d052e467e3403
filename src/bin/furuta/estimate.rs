//! `furuta estimate`: the extended Kalman filter of `furuta::estimate` run over a recording of
//! encoder angles (and S² directions) and applied inputs; CSV of the estimated states and their
//! standard deviations.
//!
//! The measurement CSV (what `furuta simulate --measurements` writes): a header, then one row per
//! sample at `--rate`: `t` (s, increasing by 1/rate), `theta<i>` for each S¹ link `i` (the
//! encoder angle `atan2(q_i2, q_i1)` in rad, any branch), `q<i>_1,q<i>_2,q<i>_3` for each S² link
//! (its measured direction), and one column per model input named as the model names it (`u`,
//! `V`, …): the input applied from that sample to the next. Columns may come in any order; a
//! missing or unexpected column is an error.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::PathBuf;

use clap::Args;
use furuta::estimate::{link_filter, DynFilter, FilteredDifference, LinkFilter};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::{Manifold, Model};

use super::flags::{Params, ParamsArg};
use super::state::{self, Link};
use super::values::{create, csv_lines, numbers, CsvRow};
use super::{unknown_model, Failure};

/// Arguments of `estimate`.
#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// The model (see `furuta list`). Model files are not supported here yet.
    pub model: String,
    /// The measurement CSV: t, theta<i> per S¹ link, q<i>_1..3 per S² link, one column per input.
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Sample rate of the recording [Hz]; the rows' times must step by 1/rate.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: f64,
    /// Encoder counts per revolution on the S¹ links (at least 4); the angle noise is Δ²/12,
    /// Δ = 2π/N, counted once per correlation time while a link stays within a cell.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub encoder_counts: i64,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Process noise: spectral density of the generalized-acceleration noise [rad²/s³], one value
    /// for every link or one per link (default 1e-2).
    #[arg(long, value_name = "Q,...", allow_hyphen_values = true)]
    pub q_noise: Option<String>,
    /// Standard deviation of the measured direction of each S² link [rad].
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.01,
        allow_negative_numbers = true
    )]
    pub direction_noise: f64,
    /// Standard deviation of the initial rate estimate (zero) [rad/s].
    #[arg(
        long,
        value_name = "RAD/S",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub initial_rate_std: f64,
    /// Runge–Kutta steps per sample in the prediction.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub substeps: u32,
    /// Also write the lab baseline: the first-order filtered difference of each S¹ angle with
    /// this cutoff [Hz], in columns diff_omega<i>.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub baseline_cutoff: Option<f64>,
    /// Write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// Runs `estimate` with `args`.
pub fn run(args: &EstimateArgs) -> Result<(), Failure> {
    if super::check::is_file(&args.model) {
        return Err(Failure::Usage(format!(
            "{}: furuta estimate takes a shipped model (see 'furuta list'); model files are not \
             supported by this subcommand yet",
            args.model
        )));
    }
    let job = Job::parse(args)?;
    furuta::models::visit(&args.model, job).ok_or_else(|| unknown_model(&args.model))?
}

/// The checked arguments.
struct Job {
    config: LinkFilter,
    params: Params,
    text: String,
    data: String,
    baseline: Option<f64>,
    out: Box<dyn Write>,
}

impl Job {
    fn parse(args: &EstimateArgs) -> Result<Job, Failure> {
        if !(args.rate.is_finite() && args.rate > 0.0) {
            return Err(Failure::Usage(format!(
                "--rate {}: the sample rate must be positive and finite",
                args.rate
            )));
        }
        let counts = match u32::try_from(args.encoder_counts) {
            Ok(n) if n >= 4 => n,
            _ => {
                return Err(Failure::Usage(format!(
                    "--encoder-counts {}: an encoder needs at least 4 counts per revolution",
                    args.encoder_counts
                )))
            }
        };
        let mut config = LinkFilter::new(args.rate, counts);
        if let Some(q) = &args.q_noise {
            config.q_noise = numbers("q-noise", q)?;
            if let Some(v) = config.q_noise.iter().find(|v| **v < 0.0) {
                return Err(Failure::Usage(format!(
                    "--q-noise {q}: {v} is negative; the process noise density must be >= 0"
                )));
            }
        }
        for (flag, v) in [
            ("direction-noise", args.direction_noise),
            ("initial-rate-std", args.initial_rate_std),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Failure::Usage(format!(
                    "--{flag} {v}: must be positive and finite"
                )));
            }
        }
        config.direction_std = args.direction_noise;
        config.initial_rate_std = args.initial_rate_std;
        if args.substeps == 0 {
            return Err(Failure::Usage("--substeps 0: give at least 1".into()));
        }
        config.substeps = args.substeps;
        if let Some(fc) = args.baseline_cutoff {
            if !(fc.is_finite() && fc > 0.0 && fc < args.rate / 2.0) {
                return Err(Failure::Usage(format!(
                    "--baseline-cutoff {fc}: must be positive and below half the rate"
                )));
            }
        }
        let text = args.data.display().to_string();
        let data = fs::read_to_string(&args.data)
            .map_err(|e| Failure::Usage(format!("--data {text}: cannot read it: {e}")))?;
        let out: Box<dyn Write> = match &args.out {
            Some(path) => Box::new(BufWriter::new(create("out", path)?)),
            None => Box::new(BufWriter::new(io::stdout())),
        };
        Ok(Job {
            config,
            params: args.params.parse()?,
            text,
            data,
            baseline: args.baseline_cutoff,
            out,
        })
    }
}

/// The measured columns of a model with `links` and inputs `torques`, in the order
/// `simulate --measurements` writes them.
pub fn measurement_header(links: &[Link], torques: &[&str]) -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for l in links {
        match l.manifold {
            Manifold::S1 => h.push(format!("theta{}", l.number)),
            Manifold::S2 => h.extend((1..=3).map(|c| format!("q{}_{c}", l.number))),
        }
    }
    h.extend(torques.iter().map(|s| s.to_string()));
    h
}

/// A recording: times, measurements and inputs, row by row.
struct Recording {
    t: Vec<f64>,
    y: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
}

/// Reads the measurement CSV `text` (called `name`) for a model with `links` and `torques`.
fn read(
    name: &str,
    text: &str,
    links: &[Link],
    torques: &[&str],
    rate: f64,
) -> Result<Recording, Failure> {
    let bad = |msg: String| Failure::Usage(format!("--data {name}: {msg}"));
    let (header, lines) =
        csv_lines(text).ok_or_else(|| bad("empty; expected a header line".into()))?;
    let wanted = measurement_header(links, torques);
    let mut cols = Vec::with_capacity(wanted.len());
    for w in &wanted {
        match header.iter().filter(|h| *h == w).count() {
            1 => cols.push(header.iter().position(|h| h == w).unwrap_or(0)),
            0 => {
                return Err(bad(format!(
                    "no column '{w}'; the columns are {}",
                    wanted.join(",")
                )))
            }
            _ => return Err(bad(format!("column '{w}' appears twice"))),
        }
    }
    if let Some(extra) = header.iter().find(|h| !wanted.iter().any(|w| w == *h)) {
        return Err(bad(format!(
            "unexpected column '{extra}'; the columns are {}",
            wanted.join(",")
        )));
    }
    let ny = wanted.len() - 1 - torques.len();
    let mut rec = Recording {
        t: Vec::new(),
        y: Vec::new(),
        u: Vec::new(),
    };
    for (i, line) in lines {
        let cells = CsvRow::new(i, line, &header);
        if cells.len() != header.len() {
            return Err(bad(format!(
                "line {}: {} cells, the header has {}",
                cells.line(),
                cells.len(),
                header.len()
            )));
        }
        let row = cols
            .iter()
            .map(|&c| cells.number(c).map_err(bad))
            .collect::<Result<Vec<f64>, Failure>>()?;
        let t = row[0];
        if let Some(&last) = rec.t.last() {
            let step = t - last;
            if step <= 0.0 {
                return Err(bad(format!(
                    "line {}: t = {t} does not increase (previous {last})",
                    i + 1
                )));
            }
            if (step * rate - 1.0).abs() > 1e-6 {
                return Err(bad(format!(
                    "line {}: t steps by {step} s; --rate {rate} samples every {} s",
                    i + 1,
                    1.0 / rate
                )));
            }
        }
        rec.t.push(t);
        rec.y.push(row[1..=ny].to_vec());
        rec.u.push(row[ny + 1..].to_vec());
    }
    if rec.t.is_empty() {
        return Err(bad("no rows after the header".into()));
    }
    Ok(rec)
}

/// The output header: t, q, qdot, omega per S¹ link, the standard deviations, the baseline.
fn output_header(links: &[Link], baseline: bool) -> Vec<String> {
    let comps = |prefix: &str| -> Vec<String> {
        links
            .iter()
            .flat_map(|l| {
                (1..=l.manifold.ambient()).map(move |c| format!("{prefix}{}_{c}", l.number))
            })
            .collect()
    };
    let local = |prefix: &str| -> Vec<String> {
        links
            .iter()
            .flat_map(|l| match l.manifold {
                Manifold::S1 => vec![format!("{prefix}{}", l.number)],
                Manifold::S2 => vec![
                    format!("{prefix}{}a", l.number),
                    format!("{prefix}{}b", l.number),
                ],
            })
            .collect()
    };
    let s1: Vec<&Link> = links
        .iter()
        .filter(|l| l.manifold == Manifold::S1)
        .collect();
    let mut h = vec!["t".to_string()];
    h.extend(comps("q"));
    h.extend(comps("qdot"));
    h.extend(s1.iter().map(|l| format!("omega{}", l.number)));
    h.extend(local("std_xi"));
    h.extend(local("std_xidot"));
    if baseline {
        h.extend(s1.iter().map(|l| format!("diff_omega{}", l.number)));
    }
    h
}

impl Visitor for Job {
    type Output = Result<(), Failure>;

    #[allow(clippy::needless_range_loop)]
    fn visit<M, const NQ: usize, const NU: usize>(
        mut self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let mut model = base;
        self.params.apply(&mut model, name)?;
        let links = state::links(M::MANIFOLDS);
        let torques = state::meta::<M, NQ, NU>().torques;
        let rec = read(&self.text, &self.data, &links, torques, self.config.rate)?;
        let given = self.config.q_noise.len();
        if given != 1 && given != links.len() {
            return Err(Failure::Usage(format!(
                "--q-noise: {given} values; give one for every link or one per link ({} for {name})",
                links.len()
            )));
        }
        let mut filter = link_filter(model, &self.config, &rec.y[0])
            .ok_or_else(|| {
                Failure::Usage(format!(
                    "{name} has more than 4 degrees of freedom; furuta estimate filters up to 4"
                ))
            })?
            .map_err(|e| Failure::Usage(e.to_string()))?;
        let out = &mut self.out;
        let fail = |e: io::Error| Failure::Failed(format!("writing the CSV: {e}"));
        writeln!(
            out,
            "{}",
            output_header(&links, self.baseline.is_some()).join(",")
        )
        .map_err(fail)?;
        let s1: Vec<usize> = links
            .iter()
            .filter(|l| l.manifold == Manifold::S1)
            .map(|l| l.offset)
            .collect();
        let mut baseline = Baseline::new(self.baseline, self.config.rate, &links);
        let mut nis_sum = 0.0;
        for k in 0..rec.t.len() {
            let u_prev = (k > 0).then(|| rec.u[k - 1].as_slice());
            let nis = filter
                .step(&rec.y[k], u_prev)
                .map_err(|e| Failure::Failed(format!("t = {}: {e}", rec.t[k])))?;
            nis_sum += nis;
            write_row(
                out,
                rec.t[k],
                filter.as_ref(),
                &s1,
                baseline.as_mut().map(|b| b.update(&rec.y[k])),
            )
            .map_err(fail)?;
        }
        out.flush().map_err(fail)?;
        let _ = writeln!(
            io::stderr(),
            "estimated {} samples of {name} at {} Hz with {} counts; mean normalized innovation squared {:.3} (≈ the measured dimension when consistent)",
            rec.t.len(),
            self.config.rate,
            self.config.encoder_counts,
            nis_sum / rec.t.len() as f64
        );
        Ok(())
    }
}

/// The filtered differences of the S¹ angles, by measured column.
struct Baseline {
    cols: Vec<(usize, FilteredDifference<1>)>,
}

impl Baseline {
    fn new(cutoff: Option<f64>, rate: f64, links: &[Link]) -> Option<Baseline> {
        let fd = FilteredDifference::<1>::new(rate, cutoff?).ok()?;
        let mut cols = Vec::new();
        let mut col = 0;
        for l in links {
            if l.manifold == Manifold::S1 {
                cols.push((col, fd));
                col += 1;
            } else {
                col += 3;
            }
        }
        Some(Baseline { cols })
    }

    fn update(&mut self, y: &[f64]) -> Vec<f64> {
        self.cols
            .iter_mut()
            .map(|(c, f)| f.update(&SVector::from([y[*c]]))[0])
            .collect()
    }
}

fn write_row(
    out: &mut dyn Write,
    t: f64,
    filter: &dyn DynFilter,
    s1: &[usize],
    baseline: Option<Vec<f64>>,
) -> io::Result<()> {
    let (q, qd) = (filter.q(), filter.qd());
    write!(out, "{t:?}")?;
    for x in q.iter().chain(&qd) {
        write!(out, ",{x:?}")?;
    }
    for &o in s1 {
        write!(out, ",{:?}", q[o] * qd[o + 1] - q[o + 1] * qd[o])?;
    }
    for s in filter.std_dev() {
        write!(out, ",{s:?}")?;
    }
    for b in baseline.unwrap_or_default() {
        write!(out, ",{b:?}")?;
    }
    writeln!(out)
}
