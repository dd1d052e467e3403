//! The arguments of `simulate` and their checks: everything that can be checked before the model
//! is known, gathered into a [`Sim`] for the model's visit.

use std::io::{self, Write};
use std::path::PathBuf;

use clap::{ArgGroup, Args, ValueEnum};
pub use furuta::integrate::Span;

use super::super::animate;
use super::super::control::Weights;
use super::super::digital::{Digital, LoopArgs};
use super::super::flags::{LimitArg, Params, ParamsArg, WeightArgs};
use super::super::plot::{ImageFormat, PlotKind};
use super::super::values::{create, numbers};
use super::super::{unknown_model, Failure};
use super::sampling::MeasurementsArg;

/// The integrators `--integrator` selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Classical fourth-order Runge–Kutta, projected back onto the manifold after each step;
    /// fixed step `--dt`.
    Rk4,
    /// Lie group variational integrator: symplectic, links of unit length by construction,
    /// bounded energy error; fixed step `--dt`.
    Lgvi,
    /// Dormand–Prince 5(4) with adaptive steps of at most `--dt` and tolerance `--tol`; a CSV row
    /// per accepted step.
    Dopri,
}

impl Method {
    /// The name `--integrator` takes.
    pub fn name(self) -> &'static str {
        furuta::integrate::Method::from(self).name()
    }
}

impl From<Method> for furuta::integrate::Method {
    fn from(m: Method) -> Self {
        match m {
            Method::Rk4 => Self::Rk4,
            Method::Lgvi => Self::Lgvi,
            Method::Dopri => Self::Dopri,
        }
    }
}

/// The controllers `--controller` selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// The LQR of the inverted equilibrium, on the nonlinear model through its chart.
    Lqr,
    /// Åström–Furuta energy swing-up, switching to the LQR inside its catch region.
    SwingUp,
}

impl ControllerKind {
    /// The name `--controller` takes.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Lqr => "lqr",
            ControllerKind::SwingUp => "swing-up",
        }
    }
}

/// Arguments of `simulate`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("duration").required(true).args(["steps", "t_end"])))]
pub struct SimulateArgs {
    /// The model (see `furuta list`), or a model file `FILE.rs` (interpreted: exact, slower).
    pub model: String,
    /// Initial configuration: the ambient components of q, link by link, comma-separated. Each
    /// link is a unit vector; within 1e-3 of unit length it is normalized (with a note).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub q0: String,
    /// Initial velocity: the ambient components of q̇, link by link, comma-separated, tangent to
    /// q0; a small normal part is removed (with a note).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub qdot0: String,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Constant inputs (torques, then motor voltages) in declaration order, comma-separated
    /// (default 0).
    #[arg(long, value_name = "U,...", allow_hyphen_values = true)]
    pub u: Option<String>,
    /// Inputs replayed from a CSV of `t` and one column per input (as `furuta excite` writes
    /// it), held from each sample to the next (`--u-between hold`) or interpolated
    /// (`linear`); the first value before the first sample, the last after the last.
    #[arg(long, value_name = "FILE.csv")]
    pub u_file: Option<PathBuf>,
    /// How `--u-file`'s input runs between its samples.
    #[arg(long, value_enum, default_value_t = super::replay::Between::Hold)]
    pub u_between: super::replay::Between,
    /// Time step [s] of rk4 and lgvi; largest step of dopri.
    #[arg(long, value_name = "H", allow_negative_numbers = true)]
    pub dt: f64,
    /// Number of steps of --dt (for dopri: run to N × dt).
    #[arg(long, value_name = "N")]
    pub steps: Option<usize>,
    /// End time [s]; rk4 and lgvi take ⌈T/dt⌉ equal steps of at most --dt.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// The integrator.
    #[arg(long, value_enum, default_value_t = Method::Lgvi)]
    pub integrator: Method,
    /// Relative and absolute tolerance of dopri's step control.
    #[arg(
        long,
        value_name = "TOL",
        default_value = "1e-10",
        allow_negative_numbers = true
    )]
    pub tol: f64,
    /// Write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Write every N-th state to the CSV (the first and the last always).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub every: usize,
    /// Plot the joint angles, rates and energy error against time (PNG or SVG, by extension;
    /// see --plot-kind).
    #[arg(long, value_name = "FILE.png|FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Also write an HTML page animating the run in 3-D (see `furuta animate`).
    #[arg(long, value_name = "FILE.html")]
    pub animate: Option<PathBuf>,
    /// What --plot draws: joint angles and rates, ambient components, or a phase portrait.
    #[arg(long, value_enum, default_value_t = PlotKind::Joints)]
    pub plot_kind: PlotKind,
    /// Size of the plot in pixels.
    #[arg(long, value_name = "WxH", default_value = "1000x700")]
    pub plot_size: String,
    /// Close the loop: `lqr` (the LQR of the inverted equilibrium) or `swing-up` (energy
    /// swing-up, then the LQR inside its catch region), limited to --u-max.
    #[arg(long, value_enum, value_name = "lqr|swing-up")]
    pub controller: Option<ControllerKind>,
    #[command(flatten)]
    pub limit: LimitArg,
    #[command(flatten)]
    pub weights: WeightArgs,
    #[command(flatten)]
    pub digital: LoopArgs,
    /// Write the rig's measurements at --rate here, the CSV `furuta estimate --data` reads: t,
    /// theta<i> (encoder angle of each S¹ link, quantized to --encoder-counts), q<i>_1..3 (the
    /// direction of each S² link) and the applied inputs.
    #[arg(long, value_name = "FILE.csv")]
    pub measurements: Option<PathBuf>,
}

/// How a run is integrated: the method, its step and tolerance, and how long, with the end time
/// computed once from `--steps` or `--t-end`.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// The integrator.
    pub method: Method,
    /// The step of rk4 and lgvi, the largest step of dopri.
    pub dt: f64,
    /// Steps or an end time, as given.
    pub span: Span,
    /// The end time the span reaches.
    pub t_end: f64,
    /// dopri's relative and absolute tolerance.
    pub tol: f64,
}

impl Schedule {
    /// Checks `--dt`, `--steps`/`--t-end` and `--tol`.
    fn parse(args: &SimulateArgs) -> Result<Schedule, Failure> {
        let dt = args.dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Failure::Usage(format!(
                "--dt {dt}: the time step must be positive and finite"
            )));
        }
        let (span, t_end) = match (args.steps, args.t_end) {
            (Some(0), _) => return Err(Failure::Usage("--steps 0: give at least one step".into())),
            (Some(n), _) => (Span::Steps(n), n as f64 * dt),
            (None, Some(t)) if t.is_finite() && t > 0.0 => (Span::Until(t), t),
            (None, Some(t)) => {
                return Err(Failure::Usage(format!(
                    "--t-end {t}: the end time must be positive and finite"
                )))
            }
            (None, None) => return Err(Failure::Usage("give --steps N or --t-end T".into())),
        };
        if !(args.tol.is_finite() && args.tol > 0.0) {
            return Err(Failure::Usage(format!(
                "--tol {}: the tolerance must be positive and finite",
                args.tol
            )));
        }
        Ok(Schedule {
            method: args.integrator,
            dt,
            span,
            t_end,
            tol: args.tol,
        })
    }
}

/// Where the CSV goes: a file of `--out` or standard output.
pub struct CsvOut {
    /// The buffered writer.
    pub writer: Box<dyn Write>,
    /// Whether it is standard output (a closed pipe then ends the run quietly).
    pub to_stdout: bool,
}

impl CsvOut {
    /// The failure for an error writing the CSV.
    pub fn failure(&self, e: io::Error) -> Failure {
        if self.to_stdout {
            Failure::stdout(e)
        } else {
            Failure::Failed(format!("writing the CSV: {e}"))
        }
    }
}

/// Everything the model's visit needs, checked as far as it can be without the model.
pub struct Sim {
    /// `--q0`.
    pub q0: Vec<f64>,
    /// `--qdot0`.
    pub qd0: Vec<f64>,
    /// `--u`, when given.
    pub u: Option<Vec<f64>>,
    /// `--params`.
    pub params: Params,
    /// The integrator and the span.
    pub schedule: Schedule,
    /// `--every`.
    pub every: usize,
    /// The CSV's destination.
    pub csv: CsvOut,
    /// `--plot`: the file, its format and size.
    pub plot: Option<(PathBuf, ImageFormat, (u32, u32))>,
    /// `--plot-kind`.
    pub plot_kind: PlotKind,
    /// `--animate`.
    pub animate: Option<PathBuf>,
    /// `--controller`.
    pub controller: Option<ControllerKind>,
    /// `--u-max`, read with the model.
    pub u_max: Option<String>,
    /// `--q` and `--r`.
    pub weights: Weights,
    /// `--u-file`: its path and text, and `--u-between`.
    pub u_file: Option<(String, String, super::replay::Between)>,
    /// `--measurements` with `--rate` and `--encoder-counts`.
    pub measurements: Option<MeasurementsArg>,
    /// The controller's digital loop: `--controller` with `--rate` (`--encoder-counts`,
    /// `--observer`, `--q-noise`, `--delay`).
    pub digital: Option<Digital>,
}

impl Sim {
    /// Checks `args` and creates the outputs (so that a bad path fails before the run).
    pub fn parse(args: &SimulateArgs) -> Result<Sim, Failure> {
        let schedule = Schedule::parse(args)?;
        if args.every == 0 {
            return Err(Failure::Usage("--every 0: give N >= 1".into()));
        }
        if args.controller.is_none() {
            let limit = args.limit.u_max.is_some().then_some("--u-max");
            if let Some(flag) = limit.into_iter().chain(args.weights.given()).next() {
                return Err(Failure::Usage(format!(
                    "{flag} needs --controller lqr|swing-up"
                )));
            }
        } else if args.u.is_some() {
            return Err(Failure::Usage(
                "--u gives constant torques; with --controller the controller sets them".into(),
            ));
        }
        let u_file = read_u_file(args)?;
        let weights = args.weights.parse()?;
        let q0 = numbers("q0", &args.q0)?;
        let qd0 = numbers("qdot0", &args.qdot0)?;
        let u = args.u.as_deref().map(|u| numbers("u", u)).transpose()?;
        let params = args.params.parse()?;
        let size = plot_size(&args.plot_size)?;
        let plot = match &args.plot {
            Some(path) => Some((
                path.clone(),
                ImageFormat::of(path).map_err(Failure::Usage)?,
                size,
            )),
            None => None,
        };
        if !super::super::check::is_file(&args.model)
            && furuta::models::MODELS.iter().all(|e| e.name != args.model)
        {
            return Err(unknown_model(&args.model));
        }
        // Create the outputs before running, so that a bad path fails at once.
        let csv = match &args.out {
            Some(path) => CsvOut {
                writer: Box::new(io::BufWriter::new(create("out", path)?)),
                to_stdout: false,
            },
            None => CsvOut {
                writer: Box::new(io::BufWriter::new(io::stdout().lock())),
                to_stdout: true,
            },
        };
        if let Some((path, _, _)) = &plot {
            create("plot", path)?;
        }
        let digital = Digital::parse(
            &args.digital,
            args.controller.is_some(),
            args.measurements.is_some(),
            schedule.dt,
            schedule.method != Method::Dopri,
        )?;
        let measurements = MeasurementsArg::parse(
            args.measurements.as_ref(),
            args.digital.rate,
            args.digital.encoder_counts,
            schedule.dt,
            schedule.method != Method::Dopri,
        )?;
        if let Some(path) = &args.animate {
            animate::check_out(path)?;
            create("animate", path)?;
        }
        Ok(Sim {
            q0,
            qd0,
            u,
            params,
            schedule,
            every: args.every,
            csv,
            plot,
            plot_kind: args.plot_kind,
            animate: args.animate.clone(),
            controller: args.controller,
            u_max: args.limit.u_max.clone(),
            weights,
            u_file,
            measurements,
            digital,
        })
    }
}

/// `--u-file`'s text, refused with `--u` or `--controller`.
fn read_u_file(
    args: &SimulateArgs,
) -> Result<Option<(String, String, super::replay::Between)>, Failure> {
    let Some(path) = &args.u_file else {
        return Ok(None);
    };
    if args.u.is_some() || args.controller.is_some() {
        return Err(Failure::Usage(
            "--u-file sets the inputs; give neither --u nor --controller with it".into(),
        ));
    }
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Usage(format!("--u-file {shown}: cannot read it: {e}")))?;
    Ok(Some((shown, text, args.u_between)))
}

/// `WxH`.
pub(crate) fn plot_size(text: &str) -> Result<(u32, u32), Failure> {
    let bad = || {
        Failure::Usage(format!(
            "--plot-size {text}: expected WIDTHxHEIGHT in pixels, each 100 to 10000, e.g. 1000x700"
        ))
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if !(100..=10_000).contains(&w) || !(100..=10_000).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}
