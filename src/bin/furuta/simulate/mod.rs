//! `furuta simulate`: integrate a model from an initial state; CSV, a summary, a plot.
//!
//! [`args`] reads and checks the flags into a [`Sim`], the model's visit here takes the initial
//! state, the input law ([`law`]) and runs the integrator, [`sink`] writes what each state
//! gives, and [`summary`] says how the run went.

pub(crate) mod args;
mod law;
mod replay;
mod sampling;
mod sink;
mod summary;

use std::cell::Cell;
use std::io::{self, Write};
use std::time::{Duration, Instant};

use furuta::integrate::{EnergyCheck, Plan, Run};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::state::State;
use furuta::{IntegrateError, Model};

use super::animate;
use super::flags::apply_parameters;
use super::plot;
use super::state::{self, Link};
use super::{unknown_model, Failure};
pub use args::SimulateArgs;
use args::{Schedule, Sim};
use law::Law;
use sampling::Measurements;
use sink::Sink;

/// Runs `simulate` with `args`.
pub fn run(args: &SimulateArgs) -> Result<(), Failure> {
    if super::check::is_file(&args.model) {
        // The model file first, so that its mistakes are reported before any output is created.
        let (program, info) = super::check::interpret(args.model.as_ref())?;
        let sim = Sim::parse(args)?;
        return furuta::interpreted::visit(program, Interpreted(sim, info.name))
            .map_err(Failure::Usage)?;
    }
    let sim = Sim::parse(args)?;
    furuta::models::visit(&args.model, sim).ok_or_else(|| unknown_model(&args.model))?
}

/// A run of the interpreted model of a file, and the model's name.
struct Interpreted(Sim, &'static str);

impl furuta::interpreted::Visitor for Interpreted {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        self.0.run_model(self.1, model)
    }
}

impl Schedule {
    /// Runs the integrator on `model` from `s0`, handing every state to `observer`.
    fn run<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        s0: &State<NQ>,
        control: C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>),
    {
        let plan = Plan {
            method: self.method.into(),
            dt: self.dt,
            span: self.span,
            tol: self.tol,
            // The summary reports the largest energy error along the trajectory.
            energy: EnergyCheck::EveryStep,
        };
        plan.integrate(model, s0, control, observer)
    }
}

/// Writes `note: …` on standard error.
fn note(text: &str) {
    let _ = writeln!(io::stderr(), "note: {text}");
}

/// The checks of `simulate` that need the model, in order: the `--params` values set on
/// `model`, the lengths of `--q0`, `--qdot0` and `--u` (default zero), and the initial state
/// ([`state::initial_state`]; its notes are pushed on `notes`). Returns the constant input and
/// the state. (Also the entry of the `simulate` fuzz target.)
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
    apply_parameters(model, name, params)?;
    state::check_len("--q0", q0, NQ, name, M::MANIFOLDS).map_err(Failure::Usage)?;
    state::check_len("--qdot0", qd0, NQ, name, M::MANIFOLDS).map_err(Failure::Usage)?;
    let u = match u {
        Some(u) if u.len() == NU => u,
        Some(u) => {
            return Err(Failure::Usage(format!(
                "--u has {} values, {name} has {}",
                u.len(),
                state::torques_phrase(state::meta::<M, NQ, NU>().torques)
            )))
        }
        None => vec![0.0; NU],
    };
    let (s0, found) = state::initial_state(M::MANIFOLDS, q0, qd0, "--").map_err(Failure::Usage)?;
    notes.extend(found);
    Ok((SVector::<f64, NU>::from_column_slice(&u), s0))
}

impl Sim {
    /// Writes the plot of the run's samples, when asked for.
    fn draw<M, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        name: &str,
        links: &[Link],
        samples: Option<&plot::Recorder>,
        torqued: bool,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let (Some(r), Some((path, format, size))) = (samples, &self.plot) else {
            return Ok(());
        };
        let hanging = plot::hanging(model);
        let names = sink::component_names("q", links);
        // Inputs are drawn when the run has any (a controller, --u, --u-file or a motor).
        let inputs: Vec<String> = if torqued {
            let units = state::input_units::<M, NQ, NU>();
            state::meta::<M, NQ, NU>()
                .torques
                .iter()
                .zip(units)
                .map(|(n, unit)| format!("{n} [{unit}]"))
                .collect()
        } else {
            Vec::new()
        };
        let data = plot::PlotData {
            title: name,
            names: &names,
            samples: r,
            kind: self.plot_kind,
            links,
            hanging: &hanging,
            inputs: &inputs,
        };
        match plot::write_image(path, *format, *size, &data) {
            Ok(Some(text)) => note(&text),
            Ok(None) => {}
            Err(e) => return Err(Failure::Failed(e)),
        }
        Ok(())
    }
}

impl Visitor for Sim {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        self.run_model(name, base)
    }
}

impl Sim {
    /// The input law: `--u-file`'s replay, else [`Law::new`]'s.
    fn law<M, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        name: &str,
        u: SVector<f64, NU>,
    ) -> Result<(Law<M, NQ, NU>, Option<String>), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        if let Some((path, text, between)) = &self.u_file {
            let names = state::meta::<M, NQ, NU>().torques;
            let replay = replay::Replay::read(path, text, names, *between)?;
            return Ok((Law::Replay(Box::new(replay)), None));
        }
        Law::new(
            model,
            name,
            self.controller,
            u,
            self.u_max.as_deref(),
            &self.weights,
            self.digital.as_ref(),
        )
    }

    /// The run of `base` (called `name`), compiled or interpreted.
    fn run_model<M, const NQ: usize, const NU: usize>(
        mut self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let mut model = base;
        let mut notes = Vec::new();
        let (u, s0) = start(
            &mut model,
            name,
            self.params.list(),
            &self.q0,
            &self.qd0,
            self.u.take(),
            &mut notes,
        )?;
        let links = state::links(M::MANIFOLDS);
        let (law, description) = self.law(&model, name, u)?;
        let torqued = dissipative::<M, NQ, NU>()
            || self.controller.is_some()
            || self.u_file.is_some()
            || u.iter().any(|&x| x != 0.0);
        let largest_input = Cell::new(0.0f64);
        let animating = self.animate.is_some();
        let control_law = |t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>| {
            let u = law.control(t, q, qd);
            largest_input.set(u.iter().fold(largest_input.get(), |m, x| m.max(x.abs())));
            u
        };
        for text in &notes {
            note(text);
        }

        let torques = state::meta::<M, NQ, NU>().torques;
        let header = sink::header(&links, torques);
        writeln!(self.csv.writer, "{}", header.join(",")).map_err(|e| self.csv.failure(e))?;
        let mut sink = Sink::new(
            &model,
            self.csv.writer.as_mut(),
            self.every,
            model.energy(s0.q(), s0.qd()),
            NQ,
            NU,
            self.plot.is_some(),
            animating,
            self.schedule.t_end,
        );
        let mut measurements = self
            .measurements
            .take()
            .map(|arg| Measurements::new(arg, &links, torques));
        let start = Instant::now();
        // The input applied at a state's time (a sampled controller holds it over its period).
        let applied_at = |t: f64, s: &State<NQ>| law.control(t, s.q(), s.qd());
        let result = self
            .schedule
            .run(&model, &s0, control_law, |t, s: &State<NQ>| {
                let u = applied_at(t, s);
                sink.see::<NQ, NU>(t, s, u.as_slice());
                if let Some(m) = &mut measurements {
                    m.see(0.0, s.q().as_slice(), u.as_slice());
                }
            });
        let elapsed = start.elapsed();
        if let Ok(run) = &result {
            sink.last::<NQ, NU>(run.t, &run.state, applied_at(run.t, &run.state).as_slice());
        }
        let recorded = sink.close().map_err(|e| self.csv.failure(e))?;
        if let Some(m) = measurements {
            m.close()?;
        }
        self.csv.writer.flush().map_err(|e| self.csv.failure(e))?;

        self.draw(&model, name, &links, recorded.samples.as_ref(), torqued)?;
        if let (Some(frames), Some(path)) = (recorded.frames, &self.animate) {
            if !frames.is_empty() {
                animate::write_page(&model, name, &frames, path)?;
            }
        }
        let effort = Effort {
            elapsed,
            busy: recorded.busy,
            torqued,
            largest_input: largest_input.get(),
        };
        self.report(name, &law, description.as_deref(), result, &effort)
    }

    /// Says on standard error how the run of `name` under `law` went: the law's description
    /// and outcome, then the summary; or, for a run that stopped, why (the error returned).
    fn report<M, const NQ: usize, const NU: usize>(
        &self,
        name: &str,
        law: &Law<M, NQ, NU>,
        description: Option<&str>,
        result: Result<Run<NQ>, IntegrateError>,
        effort: &Effort,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let method = self.schedule.method;
        match result {
            Ok(run) => {
                let mut text = summary::summary(
                    name,
                    method,
                    run.t,
                    &run.diagnostics,
                    effort.elapsed,
                    effort.busy,
                    effort.torqued,
                );
                if let Some(d) = description {
                    text = format!("{d}\n{}\n{text}", law.outcome(effort.largest_input));
                }
                let _ = writeln!(io::stderr(), "{text}");
                Ok(())
            }
            Err(e) => Err(summary::stopped(method, self.controller, e, || {
                law.no_input_reason()
            })),
        }
    }
}

/// What a finished run cost and did, for its summary.
struct Effort {
    /// Wall time of the run.
    elapsed: Duration,
    /// The part of it spent writing the output.
    busy: Duration,
    /// Whether inputs, friction or motors change the energy.
    torqued: bool,
    /// The largest |u| applied.
    largest_input: f64,
}

/// Whether friction or motors (their back-EMF) dissipate energy in `M` even without an input.
fn dissipative<M, const NQ: usize, const NU: usize>() -> bool
where
    M: Model<NQ, NU, Scalar = f64>,
{
    state::meta::<M, NQ, NU>().parameters.iter().any(|p| {
        matches!(
            p.kind,
            furuta::ParameterKind::Damping | furuta::ParameterKind::Resistance
        )
    })
}
