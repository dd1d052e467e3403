//! The `furuta` command line: list the shipped pendulum models, show their derived equations,
//! evaluate their dynamics on JSON lines, and simulate them. This file holds the argument
//! definitions, dispatch and error reporting; each subcommand has its module beside it.
//!
//! Run `furuta --help` (or `cargo run --release --bin furuta -- --help`) for the subcommands;
//! `docs/cli.md` has usage examples.
//!
//! Every subcommand returns `Result<(), Failure>`; [`main`] turns a [`Failure`] into one line on
//! standard error and an exit status: 2 for a human mistake (unknown model, bad or missing flag,
//! unreadable file, malformed value), 1 for a run that failed (an `eval` line with an error, a
//! simulation that left the manifold), 0 when the reader of standard output went away.

mod animate;
mod basin;
mod check;
pub(crate) mod control;
mod demo;
pub(crate) mod digital;
pub(crate) mod estimate;
pub(crate) mod eval;
mod excite;
pub(crate) mod flags;
mod fmu;
pub(crate) mod identify;
mod json;
mod linearize;
mod list;
mod lqr;
mod new;
mod plot;
mod show;
pub(crate) mod simulate;
/// The library's checks of values given as text, and the metadata of the model a command runs.
pub(crate) mod state;
pub(crate) mod values;

use std::io::{self, Write};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Why a subcommand stopped early.
#[derive(Debug)]
pub enum Failure {
    /// A human mistake (unknown model, malformed flag value, unreadable file): exit status 2.
    Usage(String),
    /// The command ran and failed: exit status 1.
    Failed(String),
    /// Standard output was closed by its reader (a broken pipe): stop quietly.
    Closed,
}

impl Failure {
    /// The failure for an error writing to standard output.
    pub fn stdout(e: io::Error) -> Failure {
        if e.kind() == io::ErrorKind::BrokenPipe {
            Failure::Closed
        } else {
            Failure::Failed(format!("writing to standard output: {e}"))
        }
    }
}

/// The failure for a model name that `furuta_models::visit` does not know.
pub fn unknown_model(name: &str) -> Failure {
    Failure::Usage(format!(
        "unknown model '{name}'; the models are {} (see 'furuta list')",
        model_names()
    ))
}

/// The shipped models' names, comma-separated.
pub fn model_names() -> String {
    furuta::models::MODELS
        .iter()
        .map(|e| e.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Exact, angle-free equations of motion for Furuta pendulums, derived at compile time.
///
/// With no subcommand, runs `demo`.
#[derive(Debug, Parser)]
#[command(
    name = "furuta",
    version,
    after_help = "With no subcommand, runs `demo`."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the shipped models, one a line, tab-separated: name, degrees of freedom, manifold,
    /// description.
    List,
    /// Print a model's derived equations (text or LaTeX) or its generated Rust.
    Show(ShowArgs),
    /// Evaluate a model's forward dynamics and energy on JSON lines read from standard input.
    #[command(long_about = eval::LONG_HELP)]
    Eval(EvalArgs),
    /// Derive and print the conventional Furuta pendulum's equations (what runs with no
    /// subcommand).
    Demo,
    /// Integrate a model from an initial state: CSV of t, q, q̇ and energy, a summary on stderr,
    /// optionally a plot.
    Simulate(Box<simulate::SimulateArgs>),
    /// Design the LQR of a model at an equilibrium: JSON with the gain K of u = −K x, the
    /// Riccati solution S, the weights and the closed-loop eigenvalues.
    Lqr(lqr::LqrArgs),
    /// Map the basin of attraction of a controller on the nonlinear model: a grid of initial
    /// conditions run in parallel; CSV and a heat map.
    Basin(Box<basin::BasinArgs>),
    /// Linearize a model at an equilibrium: one JSON object with the second-order form, the
    /// first-order matrices, eigenvalues, controllability and (with --brackets) accessibility.
    Linearize(linearize::LinearizeArgs),
    /// Estimate the states of a recording (encoder angles and applied inputs, the CSV of
    /// `simulate --measurements`) with the extended Kalman filter on the manifold: CSV of t, q̂,
    /// q̂̇, the S¹ rates and the standard deviation of each local coordinate.
    Estimate(Box<estimate::EstimateArgs>),
    /// Write a self-contained HTML page animating a run (a CSV of `simulate`) in 3-D.
    Animate(animate::AnimateArgs),
    /// Write a commented model-file skeleton, ready to edit and to `furuta check`.
    New(new::NewArgs),
    /// Run the DSL compiler on a model file and print its diagnostics with source snippets.
    Check(check::CheckArgs),
    /// Fit a model's parameters to a recorded run (CSV): JSON with the estimates, their
    /// standard errors, the base parameters and the fit's residual.
    Identify(Box<identify::IdentifyArgs>),
    /// Write an excitation signal for a recording (CSV of t and the inputs, within ±U).
    Excite(excite::ExciteArgs),
    /// Write an FMI 2.0 co-simulation FMU of a model (for Simulink, OpenModelica, Dymola,
    /// FMPy): the manifold integrator inside, parameters, inputs and the state as variables.
    Fmu(Box<fmu::FmuArgs>),
}

/// Arguments of `show`.
#[derive(Debug, Args)]
struct ShowArgs {
    /// The model (see `furuta list`), or a model file `FILE.rs`.
    model: String,
    /// What to print.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

/// The forms `show` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// The derived positions, energies, mass blocks and equations of motion as plain text.
    Text,
    /// The same as a LaTeX `aligned` environment.
    Latex,
    /// The generated Rust source of the dynamics.
    Rust,
    /// One self-contained HTML page with the derived forms typeset in MathML (no scripts).
    Html,
}

/// Arguments of `eval`.
#[derive(Debug, Args)]
struct EvalArgs {
    /// The model (see `furuta list`), or a model file `FILE.rs` (interpreted).
    model: String,
    /// Add the exact Jacobians of the accelerations to every answer.
    #[arg(long)]
    jacobian: bool,
}

/// Runs the command line on the process's arguments and returns its exit status.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_failure(&e),
    };
    let result = match cli.command.unwrap_or(Command::Demo) {
        Command::List => list::run(),
        Command::Show(a) if check::is_file(&a.model) => check::show(a.model.as_ref(), a.format),
        Command::Show(a) => show::run(&a.model, a.format),
        Command::Eval(a) if check::is_file(&a.model) => {
            eval::run_file(a.model.as_ref(), a.jacobian)
        }
        Command::Eval(a) => eval::run(&a.model, a.jacobian),
        Command::Demo => demo::run(),
        Command::Simulate(a) => simulate::run(&a),
        Command::Lqr(a) => lqr::run(&a),
        Command::Basin(a) => basin::run(&a),
        Command::Linearize(a) => linearize::run(&a),
        Command::Animate(a) => animate::run(&a),
        Command::Estimate(a) => estimate::run(&a),
        Command::New(a) => new::run(&a),
        Command::Check(a) => check::run(&a),
        Command::Identify(a) => identify::run(&a),
        Command::Excite(a) => excite::run(&a),
        Command::Fmu(a) => fmu::run(&a),
    };
    match result {
        Ok(()) | Err(Failure::Closed) => ExitCode::SUCCESS,
        Err(Failure::Usage(msg)) => {
            report(&msg);
            ExitCode::from(2)
        }
        Err(Failure::Failed(msg)) => {
            report(&msg);
            ExitCode::from(1)
        }
    }
}

/// Writes `error: msg` as one line on standard error.
fn report(msg: &str) {
    let one_line = msg.split_whitespace().collect::<Vec<_>>().join(" ");
    // Nothing sensible is left to do when standard error itself is gone.
    let _ = writeln!(io::stderr(), "error: {one_line}");
}

/// Help and version go to standard output as clap formats them; a usage error becomes one line on
/// standard error (clap's message and tip, and where to find help) and exit status 2.
fn clap_failure(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    let rendered = e.render().to_string();
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let mut out = io::stdout().lock();
        // A closed standard output leaves nothing to report to.
        let _ = out
            .write_all(rendered.trim_end().as_bytes())
            .and_then(|()| out.write_all(b"\n"))
            .and_then(|()| out.flush());
        return ExitCode::SUCCESS;
    }
    let message = rendered.split("Usage:").next().unwrap_or_default();
    let message: Vec<&str> = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    let mut joined = String::new();
    for line in message {
        if !joined.is_empty() {
            joined.push_str(if joined.ends_with(':') { " " } else { "; " });
        }
        joined.push_str(line);
    }
    let message = joined.strip_prefix("error:").unwrap_or(&joined).trim();
    report(&format!("{message} (see '{} --help')", command_path()));
    ExitCode::from(2)
}

/// `furuta` or `furuta SUBCOMMAND`, from the process's arguments.
fn command_path() -> String {
    use clap::CommandFactory;
    let cmd = Cli::command();
    let sub = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .filter(|a| cmd.find_subcommand(a).is_some());
    match sub {
        Some(s) => format!("furuta {s}"),
        None => "furuta".to_string(),
    }
}
