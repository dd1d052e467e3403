//! `furuta simulate`: integrate a model from an initial state; CSV, a summary, a plot.

use std::fs::File;
use std::io::{self, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{ArgGroup, Args, ValueEnum};
use furuta::control::{Controller, EnergySwingUp, LocalLqr, Saturated, Supervisor};
use furuta::integrate::{Diagnostics, DormandPrince, FixedStep, Integrator, Lgvi, Rk4, Run};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::state::State;
use furuta::{IntegrateError, Model};
use indicatif::{ProgressBar, ProgressStyle};

use super::control::{self, At, Weights};
use super::plot::{self, ImageFormat, PlotKind, Recorder};
use super::state::{self, Link};
use super::{unknown_model, Failure};

/// Initial states within this of the manifold (per link) are used as given.
const EXACT: f64 = 1e-9;
/// Initial states within this of the manifold are projected onto it (with a note); farther ones
/// are refused.
const PROJECTABLE: f64 = 1e-3;
/// Samples the plot keeps at most.
const PLOT_SAMPLES: usize = 4000;
/// A run still going after this long shows a progress bar (when stderr is a terminal).
const PROGRESS_AFTER: Duration = Duration::from_millis(500);
/// Units of the progress bar (it measures simulated time).
const PROGRESS_UNITS: u64 = 1000;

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
    fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Lgvi => "lgvi",
            Method::Dopri => "dopri",
        }
    }
}

/// Arguments of `simulate`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("duration").required(true).args(["steps", "t_end"])))]
pub struct SimulateArgs {
    /// The model (see `furuta list`).
    pub model: String,
    /// Initial configuration: the ambient components of q, link by link, comma-separated. Each
    /// link is a unit vector; within 1e-3 of unit length it is normalized (with a note).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub q0: String,
    /// Initial velocity: the ambient components of q̇, link by link, comma-separated, tangent to
    /// q0; a small normal part is removed (with a note).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub qdot0: String,
    /// Parameters to change from the model's defaults, e.g. `m1=0.3,L2=0.2`.
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub params: Option<String>,
    /// Constant inputs (torques, then motor voltages) in declaration order, comma-separated
    /// (default 0).
    #[arg(long, value_name = "U,...", allow_hyphen_values = true)]
    pub u: Option<String>,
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
    /// Input limit of --controller, one value or one per input [N·m for a torque, V for a motor
    /// voltage] (default: the input whose torque at rest is the potential-energy gap between the
    /// inverted and the hanging equilibrium).
    #[arg(long, value_name = "U,...")]
    pub u_max: Option<String>,
    /// Diagonal of the LQR's state weight Q on x = (ξ, ξ̇) (default: ones).
    #[arg(long, value_name = "D1,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Diagonal of the LQR's input weight R (default: ones).
    #[arg(long, value_name = "R1,...", allow_hyphen_values = true)]
    pub r: Option<String>,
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
    fn name(self) -> &'static str {
        match self {
            ControllerKind::Lqr => "lqr",
            ControllerKind::SwingUp => "swing-up",
        }
    }
}

/// The input law of a run.
enum Law<M, const NQ: usize, const NU: usize> {
    /// Constant torques.
    Constant(SVector<f64, NU>),
    /// A saturated LQR.
    Lqr(Box<Saturated<LocalLqr<NQ, NU>, NU>>),
    /// The swing-up supervisor.
    SwingUp(Box<Supervisor<EnergySwingUp<M, NQ, NU>, NQ, NU>>),
}

impl<M, const NQ: usize, const NU: usize> Law<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        match self {
            Law::Constant(u) => *u,
            Law::Lqr(c) => c.control(t, q, qd),
            Law::SwingUp(c) => c.control(t, q, qd),
        }
    }
}

/// How long to run.
#[derive(Clone, Copy, Debug)]
enum Span {
    /// `n` steps of `dt`.
    Steps(usize),
    /// Until a time.
    Until(f64),
}

/// A comma-separated list of finite numbers.
pub(crate) fn numbers(flag: &str, text: &str) -> Result<Vec<f64>, Failure> {
    text.split(',')
        .map(|s| {
            let s = s.trim();
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(Failure::Usage(format!(
                    "--{flag} {text}: '{s}' is not a finite number"
                ))),
            }
        })
        .collect()
}

/// `NAME=VALUE,...`.
pub(crate) fn parameter_list(text: &str) -> Result<Vec<(String, f64)>, Failure> {
    text.split(',')
        .map(|item| {
            let Some((name, value)) = item.split_once('=') else {
                return Err(Failure::Usage(format!(
                    "--params {text}: '{item}' is not NAME=VALUE"
                )));
            };
            let (name, value) = (name.trim(), value.trim());
            match value.parse::<f64>() {
                Ok(v) if !name.is_empty() => Ok((name.to_string(), v)),
                Ok(_) => Err(Failure::Usage(format!(
                    "--params {text}: '{item}' has no parameter name"
                ))),
                Err(_) => Err(Failure::Usage(format!(
                    "--params {text}: '{value}' (for {name}) is not a number"
                ))),
            }
        })
        .collect()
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

/// Creates an output file; failing to is a usage error.
fn create(flag: &str, path: &Path) -> Result<File, Failure> {
    File::create(path).map_err(|e| {
        Failure::Usage(format!(
            "--{flag} {}: cannot create it: {e}",
            path.display()
        ))
    })
}

/// Everything the visitor needs, checked as far as it can be without the model.
struct Sim {
    q0: Vec<f64>,
    qd0: Vec<f64>,
    u: Option<Vec<f64>>,
    params: Vec<(String, f64)>,
    dt: f64,
    span: Span,
    method: Method,
    tol: f64,
    every: usize,
    csv: Box<dyn Write>,
    csv_to_stdout: bool,
    plot: Option<(PathBuf, ImageFormat, (u32, u32))>,
    controller: Option<ControllerKind>,
    u_max: Option<String>,
    weights: Weights,
    animate: Option<PathBuf>,
    plot_kind: PlotKind,
}

/// Runs `simulate` with `args`.
pub fn run(args: &SimulateArgs) -> Result<(), Failure> {
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(Failure::Usage(format!(
            "--dt {}: the time step must be positive and finite",
            args.dt
        )));
    }
    let span = match (args.steps, args.t_end) {
        (Some(0), _) => return Err(Failure::Usage("--steps 0: give at least one step".into())),
        (Some(n), _) => Span::Steps(n),
        (None, Some(t)) if t.is_finite() && t > 0.0 => Span::Until(t),
        (None, Some(t)) => {
            return Err(Failure::Usage(format!(
                "--t-end {t}: the end time must be positive and finite"
            )))
        }
        (None, None) => return Err(Failure::Usage("give --steps N or --t-end T".into())),
    };
    if args.every == 0 {
        return Err(Failure::Usage("--every 0: give N >= 1".into()));
    }
    if !(args.tol.is_finite() && args.tol > 0.0) {
        return Err(Failure::Usage(format!(
            "--tol {}: the tolerance must be positive and finite",
            args.tol
        )));
    }
    if args.controller.is_none() {
        for (flag, given) in [
            ("--u-max", args.u_max.is_some()),
            ("--q", args.q.is_some()),
            ("--r", args.r.is_some()),
        ] {
            if given {
                return Err(Failure::Usage(format!(
                    "{flag} needs --controller lqr|swing-up"
                )));
            }
        }
    } else if args.u.is_some() {
        return Err(Failure::Usage(
            "--u gives constant torques; with --controller the controller sets them".into(),
        ));
    }
    let weights = Weights::parse(args.q.as_deref(), args.r.as_deref())?;
    let q0 = numbers("q0", &args.q0)?;
    let qd0 = numbers("qdot0", &args.qdot0)?;
    let u = args.u.as_deref().map(|u| numbers("u", u)).transpose()?;
    let params = args
        .params
        .as_deref()
        .map(parameter_list)
        .transpose()?
        .unwrap_or_default();
    let size = plot_size(&args.plot_size)?;
    let plot = match &args.plot {
        Some(path) => Some((
            path.clone(),
            ImageFormat::of(path).map_err(Failure::Usage)?,
            size,
        )),
        None => None,
    };
    if furuta::models::MODELS.iter().all(|e| e.name != args.model) {
        return Err(unknown_model(&args.model));
    }
    // Create the outputs before running, so that a bad path fails at once.
    let (csv, csv_to_stdout): (Box<dyn Write>, bool) = match &args.out {
        Some(path) => (Box::new(io::BufWriter::new(create("out", path)?)), false),
        None => (Box::new(io::BufWriter::new(io::stdout().lock())), true),
    };
    if let Some((path, _, _)) = &plot {
        create("plot", path)?;
    }
    if let Some(path) = &args.animate {
        super::animate::check_out(path)?;
        create("animate", path)?;
    }
    let sim = Sim {
        q0,
        qd0,
        u,
        params,
        dt: args.dt,
        span,
        method: args.integrator,
        tol: args.tol,
        every: args.every,
        csv,
        csv_to_stdout,
        plot,
        controller: args.controller,
        u_max: args.u_max.clone(),
        weights,
        animate: args.animate.clone(),
        plot_kind: args.plot_kind,
    };
    furuta::models::visit(&args.model, sim).ok_or_else(|| unknown_model(&args.model))?
}

/// The checks of `simulate` that need the model, in order: the `--params` values set on
/// `model`, the lengths of `--q0`, `--qdot0` and `--u` (default zero), and the initial state (see
/// [`initial_state`]; its notes are pushed on `notes`). Returns the constant input and the state.
pub(crate) fn start<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    name: &str,
    params: &[(String, f64)],
    q0: &[f64],
    qd0: &[f64],
    u: Option<Vec<f64>>,
    notes: &mut Vec<String>,
) -> Result<(SVector<f64, NU>, State<NQ>), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    for (key, value) in params {
        state::set_parameter(model, name, key, *value)
            .map_err(|e| Failure::Usage(format!("--params: {e}")))?;
    }
    let links = state::links(M::MANIFOLDS);
    state::check_len("--q0", q0, NQ, name, M::MANIFOLDS).map_err(Failure::Usage)?;
    state::check_len("--qdot0", qd0, NQ, name, M::MANIFOLDS).map_err(Failure::Usage)?;
    let u = match u {
        Some(u) if u.len() == NU => u,
        Some(u) => {
            return Err(Failure::Usage(format!(
                "--u has {} values, {name} has {}",
                u.len(),
                state::torques_phrase(M::TORQUES)
            )))
        }
        None => vec![0.0; NU],
    };
    let s0 = initial_state(M::MANIFOLDS, q0, qd0, &links, notes)?;
    Ok((SVector::<f64, NU>::from_column_slice(&u), s0))
}

/// The initial state: as given when it is on the manifold to [`EXACT`], projected onto it (with
/// a note) within [`PROJECTABLE`], refused beyond.
fn initial_state<const NQ: usize>(
    manifolds: &'static [furuta::Manifold],
    q: &[f64],
    qd: &[f64],
    links: &[Link],
    notes: &mut Vec<String>,
) -> Result<State<NQ>, Failure> {
    let mut project = false;
    for link in links {
        let (qi, qdi) = (link.of(q), link.of(qd));
        let n = state::norm(qi);
        let off = (n - 1.0).abs();
        if off.is_nan() || off > PROJECTABLE {
            return Err(Failure::Usage(format!(
                "--q0: link {} ({}) = {} has length {n}, not 1; give a unit vector",
                link.number,
                link.manifold.name(),
                state::vector(qi)
            )));
        }
        if off > EXACT {
            notes.push(format!(
                "q0 link {} had length {n}; normalized",
                link.number
            ));
            project = true;
        }
        // Tangency relative to the link's speed, measured on the normalized link.
        let d = state::dot(qi, qdi) / n;
        if d.is_nan() || d.abs() > PROJECTABLE * state::norm(qdi).max(1.0) {
            return Err(Failure::Usage(format!(
                "--qdot0: link {} = {} is not tangent to q0 link {} = {} (their dot product is {d})",
                link.number,
                state::vector(qdi),
                link.number,
                state::vector(qi)
            )));
        }
        if d.abs() > EXACT * state::norm(qdi).max(1.0) {
            notes.push(format!(
                "qdot0 link {} had a normal component {d:.3e}; removed",
                link.number
            ));
            project = true;
        }
    }
    let q = SVector::<f64, NQ>::from_column_slice(q);
    let qd = SVector::<f64, NQ>::from_column_slice(qd);
    let made = if project {
        State::new_projected(manifolds, q, qd)
    } else {
        State::new(manifolds, q, qd)
    };
    made.map_err(|e| Failure::Usage(format!("--q0/--qdot0: {e}")))
}

/// `q1_1,q1_2,...`.
fn component_names(prefix: &str, links: &[Link]) -> Vec<String> {
    links
        .iter()
        .flat_map(|l| (1..=l.manifold.ambient()).map(move |c| format!("{prefix}{}_{c}", l.number)))
        .collect()
}

/// Shows a progress bar, in simulated time, once a run has taken a while and when stderr is a
/// terminal.
struct Progress {
    start: Instant,
    bar: Option<ProgressBar>,
    terminal: bool,
    t_end: f64,
    calls: u64,
}

impl Progress {
    fn new(t_end: f64) -> Progress {
        Progress {
            start: Instant::now(),
            bar: None,
            terminal: io::stderr().is_terminal(),
            t_end,
            calls: 0,
        }
    }

    fn update(&mut self, t: f64) {
        self.calls += 1;
        if !self.terminal || !self.calls.is_multiple_of(256) {
            return;
        }
        if self.bar.is_none() && self.start.elapsed() > PROGRESS_AFTER {
            let bar = ProgressBar::new(PROGRESS_UNITS);
            if let Ok(style) =
                ProgressStyle::with_template("{bar:40} {percent:>3}% of simulated time, eta {eta}")
            {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let fraction = (t / self.t_end).clamp(0.0, 1.0);
            bar.set_position((fraction * PROGRESS_UNITS as f64) as u64);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// What the observer does with each state the integrator reports.
struct Sink<'a, M> {
    model: &'a M,
    csv: &'a mut dyn Write,
    every: usize,
    seen: usize,
    e0: f64,
    last_written: Option<f64>,
    error: Option<io::Error>,
    recorder: Option<Recorder>,
    progress: Progress,
    busy: Duration,
    frames: Option<Vec<super::animate::Frame>>,
}

impl<M> Sink<'_, M> {
    fn row(&mut self, t: f64, q: &[f64], qd: &[f64], energy: f64) {
        if self.error.is_some() {
            return;
        }
        let mut write = || -> io::Result<()> {
            write!(self.csv, "{t:?}")?;
            for x in q.iter().chain(qd) {
                write!(self.csv, ",{x:?}")?;
            }
            writeln!(self.csv, ",{energy:?}")
        };
        match write() {
            Ok(()) => self.last_written = Some(t),
            Err(e) => self.error = Some(e),
        }
        if let Some(frames) = &mut self.frames {
            frames.push(super::animate::Frame {
                t,
                q: q.to_vec(),
                qd: qd.to_vec(),
                energy: Some(energy),
                u: Vec::new(),
            });
        }
    }
}

impl<M> Sink<'_, M> {
    fn see<const NQ: usize, const NU: usize>(&mut self, t: f64, s: &State<NQ>)
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let start = Instant::now();
        let energy = self.model.energy(s.q(), s.qd());
        if self.seen.is_multiple_of(self.every) {
            self.row(t, s.q().as_slice(), s.qd().as_slice(), energy);
        }
        if let Some(r) = &mut self.recorder {
            r.push(t, s.q().as_slice(), s.qd().as_slice(), energy - self.e0);
        }
        self.seen += 1;
        self.progress.update(t);
        self.busy += start.elapsed();
    }

    /// The last state, written and recorded unless it already was.
    fn last<const NQ: usize, const NU: usize>(&mut self, t: f64, s: &State<NQ>)
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let energy = self.model.energy(s.q(), s.qd());
        if self.last_written != Some(t) {
            self.row(t, s.q().as_slice(), s.qd().as_slice(), energy);
        }
        if let Some(r) = &mut self.recorder {
            r.finish(t, s.q().as_slice(), s.qd().as_slice(), energy - self.e0);
        }
    }
}

/// Runs `method` on `model` from `s0`, handing every state to `observer`.
#[allow(clippy::too_many_arguments)]
fn integrate<M, C, O, const NQ: usize, const NU: usize>(
    method: Method,
    model: &M,
    s0: &State<NQ>,
    dt: f64,
    span: Span,
    tol: f64,
    control: C,
    observer: O,
) -> Result<Run<NQ>, IntegrateError>
where
    M: Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
    O: FnMut(f64, &State<NQ>),
{
    match (method, span) {
        (Method::Rk4, Span::Steps(n)) => {
            Rk4::new(dt).integrate_steps(model, s0, 0.0, n, control, observer)
        }
        (Method::Rk4, Span::Until(t)) => {
            Rk4::new(dt).integrate_until(model, s0, 0.0, t, control, observer)
        }
        (Method::Lgvi, Span::Steps(n)) => {
            Lgvi::new(dt).integrate_steps(model, s0, 0.0, n, control, observer)
        }
        (Method::Lgvi, Span::Until(t)) => {
            Lgvi::new(dt).integrate_until(model, s0, 0.0, t, control, observer)
        }
        (Method::Dopri, span) => {
            let t_end = match span {
                Span::Steps(n) => n as f64 * dt,
                Span::Until(t) => t,
            };
            // A run whose step size collapses would write a row per step: stop it at a hundred
            // times the steps of --dt instead of the library's 10⁸.
            let expected = (t_end / dt).ceil().min(1e8) as usize;
            let dopri = DormandPrince {
                h_max: dt,
                max_steps: expected.saturating_mul(100).clamp(1_000_000, 100_000_000),
                ..DormandPrince::new(tol, tol)
            };
            dopri.integrate_until(model, s0, 0.0, t_end, control, observer)
        }
    }
}

/// The summary written to stderr after a run.
fn summary(
    name: &str,
    method: Method,
    t: f64,
    d: &Diagnostics,
    elapsed: Duration,
    busy: Duration,
    torqued: bool,
) -> String {
    let secs = elapsed.as_secs_f64();
    let integrating = (secs - busy.as_secs_f64()).max(1e-9);
    let mut s = format!("{name}: {}, {} steps to t = {t} s", method.name(), d.steps);
    if d.rejected_steps > 0 {
        s += &format!(" ({} rejected)", d.rejected_steps);
    }
    s += &format!(
        "\nenergy: E(0) = {:.6e} J, max |E - E(0)| = {:.3e} J, relative to the largest kinetic energy {:.3e}{}",
        d.energy.initial,
        d.energy.max_abs,
        d.energy.max_rel,
        if torqued {
            " (with inputs, friction or motors, E - E(0) includes their work)"
        } else {
            ""
        }
    );
    s += &format!(
        "\nconstraint: max ||q_i| - 1| = {:.3e}, max |q_i . qdot_i| = {:.3e}",
        d.constraints.norm, d.constraints.tangency
    );
    s += &format!(
        "\n  before the integrator's projection: max ||q_i| - 1| = {:.3e}, max |q_i . qdot_i| = {:.3e}",
        d.unprojected.norm, d.unprojected.tangency
    );
    if let Some(newton) = d.newton {
        s += &format!(
            "\nnewton: {:.2} iterations per step (at most {}), {} jacobians",
            newton.mean(d.steps),
            newton.max,
            newton.jacobians
        );
    }
    s += &format!(
        "\nspeed: {:.3e} steps/s integrating, {:.3e} steps/s with output ({secs:.3} s)",
        d.steps as f64 / integrating,
        d.steps as f64 / secs.max(1e-9)
    );
    s
}

impl Visitor for Sim {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        mut self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut model = base;
        let mut notes = Vec::new();
        let (u, s0) = start(
            &mut model,
            name,
            &self.params,
            &self.q0,
            &self.qd0,
            self.u.take(),
            &mut notes,
        )?;
        let links = state::links(M::MANIFOLDS);
        // Friction and motors (their back-EMF) dissipate even without an input.
        let dissipative = M::PARAMETERS.iter().any(|p| {
            matches!(
                p.kind,
                furuta::ParameterKind::Damping | furuta::ParameterKind::Resistance
            )
        });
        let (law, mut control_text) = match self.controller {
            None => (Law::Constant(u), None),
            Some(kind) => {
                let (u_max, default) = control::torque_limit(&model, name, self.u_max.as_deref())?;
                let limit = control::limit_text(&u_max, default);
                match kind {
                    ControllerKind::Lqr => {
                        let (_, lqr) = control::design(&model, name, &At::Inverted, &self.weights)?;
                        let text = format!(
                            "controller: lqr at the inverted equilibrium, K = {} on x = ({}), \
                             torque limit {limit}",
                            control::row_text(lqr.gain()),
                            control::state_names(&lqr.coords()).join(", ")
                        );
                        (Law::Lqr(Box::new(Saturated::new(lqr, u_max))), Some(text))
                    }
                    ControllerKind::SwingUp => {
                        let sup = control::swing_up(&model, name, &self.weights, u_max)?;
                        let text = format!(
                            "controller: swing-up (energy, Åström–Furuta) then lqr at the \
                             inverted equilibrium, K = {}, catch at x'Sx <= {:.4e}, release above \
                             {:.4e}, sampled every {} s; torque limit {limit}",
                            control::row_text(sup.lqr.gain()),
                            sup.catch * sup.unsaturated_level(),
                            sup.release * sup.unsaturated_level(),
                            control::SAMPLE_PERIOD
                        );
                        (Law::SwingUp(Box::new(sup)), Some(text))
                    }
                }
            }
        };
        let torqued = dissipative || self.controller.is_some() || u.iter().any(|&x| x != 0.0);
        let largest_input = std::cell::Cell::new(0.0f64);
        // The inputs as applied (time of each evaluation), for the animation's input readout.
        let applied = std::cell::RefCell::new(Vec::<(f64, SVector<f64, NU>)>::new());
        let control_law = |t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>| {
            let u = law.control(t, q, qd);
            largest_input.set(u.iter().fold(largest_input.get(), |m, x| m.max(x.abs())));
            if self.animate.is_some() {
                applied.borrow_mut().push((t, u));
            }
            u
        };
        for note in &notes {
            let _ = writeln!(io::stderr(), "note: {note}");
        }

        let names = component_names("q", &links);
        let header: Vec<String> = std::iter::once("t".to_string())
            .chain(names.iter().cloned())
            .chain(component_names("qdot", &links))
            .chain(std::iter::once("energy".to_string()))
            .collect();
        let to_stdout = self.csv_to_stdout;
        let csv_failure = move |e: io::Error| {
            if to_stdout {
                Failure::stdout(e)
            } else {
                Failure::Failed(format!("writing the CSV: {e}"))
            }
        };
        writeln!(self.csv, "{}", header.join(",")).map_err(csv_failure)?;

        let t_end = match self.span {
            Span::Steps(n) => n as f64 * self.dt,
            Span::Until(t) => t,
        };
        let mut sink = Sink {
            model: &model,
            csv: self.csv.as_mut(),
            every: self.every,
            seen: 0,
            e0: model.energy(s0.q(), s0.qd()),
            last_written: None,
            error: None,
            recorder: self.plot.as_ref().map(|_| Recorder::new(NQ, PLOT_SAMPLES)),
            progress: Progress::new(t_end),
            busy: Duration::ZERO,
            frames: self.animate.as_ref().map(|_| Vec::new()),
        };
        let start = Instant::now();
        let result = integrate(
            self.method,
            &model,
            &s0,
            self.dt,
            self.span,
            self.tol,
            control_law,
            |t, s: &State<NQ>| sink.see::<NQ, NU>(t, s),
        );
        let elapsed = start.elapsed();
        sink.progress.finish();
        if let Ok(run) = &result {
            sink.last::<NQ, NU>(run.t, &run.state);
        }
        if let Some(e) = sink.error.take() {
            return Err(csv_failure(e));
        }
        let (busy, recorder, frames) = (sink.busy, sink.recorder.take(), sink.frames.take());
        self.csv.flush().map_err(csv_failure)?;

        if let (Some(r), Some((path, format, size))) = (&recorder, &self.plot) {
            let hanging = plot::hanging(&model);
            let data = plot::PlotData {
                title: name,
                names: &names,
                samples: r,
                kind: self.plot_kind,
                links: &links,
                hanging: &hanging,
            };
            match plot::write(path, *format, *size, &data) {
                Ok(Some(note)) => {
                    let _ = writeln!(io::stderr(), "note: {note}");
                }
                Ok(None) => {}
                Err(e) => return Err(Failure::Failed(e)),
            }
        }
        if let Some(text) = &mut control_text {
            text.push_str(&format!(
                "\nlargest |u| applied: {:.6} (N·m or V)",
                largest_input.get()
            ));
            match &law {
                Law::SwingUp(sup) => text.push_str(&match sup.balancing_since() {
                    Some(t) => format!(
                        "\nbalancing since t = {t:.3} s ({} mode switches)",
                        sup.switches()
                    ),
                    None => format!(
                        "\nnot balancing at the end ({} mode switches)",
                        sup.switches()
                    ),
                }),
                Law::Lqr(c) => {
                    if let Some(e) = c.inner.left_region() {
                        text.push_str(&format!("\nthe LQR lost the state: {e}"));
                    }
                }
                Law::Constant(_) => {}
            }
        }
        if let (Some(mut frames), Some(path)) = (frames, &self.animate) {
            // Each frame shows the input of the last evaluation at or before its time (the
            // constant input when there is no controller).
            let applied = applied.borrow();
            let mut k = 0;
            for f in &mut frames {
                while k + 1 < applied.len() && applied[k + 1].0 <= f.t {
                    k += 1;
                }
                let uk = match applied.get(k) {
                    Some((t, uk)) if *t <= f.t || k + 1 == applied.len() => uk,
                    _ => &u,
                };
                f.u = uk.as_slice().to_vec();
            }
            if !frames.is_empty() {
                super::animate::write_page(&model, name, &frames, path)?;
            }
        }
        match result {
            Ok(run) => {
                let mut text = summary(
                    name,
                    self.method,
                    run.t,
                    &run.diagnostics,
                    elapsed,
                    busy,
                    torqued,
                );
                if let Some(c) = &control_text {
                    text = format!("{c}\n{text}");
                }
                let _ = writeln!(io::stderr(), "{text}");
                Ok(())
            }
            Err(IntegrateError::NonFiniteInput { t, .. }) if self.controller.is_some() => {
                let why = match &law {
                    Law::Lqr(c) => c
                        .inner
                        .left_region()
                        .map(|e| e.to_string())
                        .unwrap_or_else(|| "a non-finite input".into()),
                    _ => "a non-finite input".into(),
                };
                Err(Failure::Failed(format!(
                    "{} stopped at t = {t}: the {} controller has no input for the state there \
                     ({why}; the LQR is valid only inside its chart around the equilibrium); the \
                     CSV holds the states up to there",
                    self.method.name(),
                    self.controller.map_or("", ControllerKind::name)
                )))
            }
            Err(e) => Err(Failure::Failed(format!(
                "{} stopped: {e} (the CSV holds the states up to there)",
                self.method.name()
            ))),
        }
    }
}
