//! `furuta demo` (and `furuta` alone): the conventional Furuta pendulum's derived equations and
//! a brief simulation.

use std::io::{self, Write};

use std::time::Instant;

use furuta::integrate::{zero_input, EnergyCheck, FixedStep, Lgvi};
use furuta::models::Conventional;
use furuta::nalgebra::Vector4;
use furuta::state::State;

use super::Failure;

/// Step and number of steps of the demo's simulation.
const DEMO_STEP: f64 = 1e-3;
const DEMO_STEPS: usize = 5000;

/// Prints what the macro derived for the conventional Furuta pendulum, a brief simulation of it,
/// then where to go next.
pub fn run() -> Result<(), Failure> {
    let mut out = io::BufWriter::new(io::stdout().lock());
    write_equations(&mut out).map_err(Failure::stdout)?;
    write_simulation(&mut out)?;
    write_next_steps(&mut out).map_err(Failure::stdout)?;
    out.flush().map_err(Failure::stdout)
}

fn write_equations(out: &mut impl Write) -> io::Result<()> {
    type P = Conventional<f64>;
    writeln!(
        out,
        "{} (model `conventional` on {}, {} degrees of freedom, {} ambient coordinates)",
        P::NAME,
        P::MANIFOLD,
        P::DOF,
        P::NQ
    )?;
    writeln!(out, "{}", P::DESCRIPTION)?;
    writeln!(out)?;
    writeln!(
        out,
        "Derived at compile time by furuta::pendulum! (exact polynomials, no angles):"
    )?;
    writeln!(out)?;
    write!(out, "{}", P::DERIVED_TEXT)?;
    if !P::DERIVED_TEXT.ends_with('\n') {
        writeln!(out)?;
    }
    Ok(())
}

/// Releases the pendulum from the horizontal with the arm at rest and runs the Lie group
/// variational integrator for a few seconds; prints what the run measured.
fn write_simulation(out: &mut impl Write) -> Result<(), Failure> {
    let model = Conventional::default();
    // Arm along e1; pendulum horizontal (q2 = e1 of its plane); at rest.
    let q = Vector4::new(1.0, 0.0, 1.0, 0.0);
    let s0 = State::for_model(&model, q, Vector4::zeros())
        .map_err(|e| Failure::Failed(format!("the demo's initial state: {e}")))?;
    let start = Instant::now();
    let run = Lgvi::new(DEMO_STEP)
        .with_energy(EnergyCheck::EveryStep)
        .integrate_steps(&model, &s0, 0.0, DEMO_STEPS, zero_input, |_, _| {})
        .map_err(|e| Failure::Failed(format!("the demo's simulation: {e}")))?;
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    let d = run.diagnostics;
    let q = run.state.q();
    (|| -> std::io::Result<()> {
        writeln!(out)?;
        writeln!(
            out,
            "Simulated: pendulum released from the horizontal, arm at rest, {} s with the Lie \
             group variational integrator (h = {} s):",
            run.t, DEMO_STEP
        )?;
        writeln!(
            out,
            "  q({}) = [{:.6}, {:.6}, {:.6}, {:.6}]",
            run.t, q[0], q[1], q[2], q[3]
        )?;
        writeln!(
            out,
            "  energy error max |E - E(0)| = {:.2e} J (E(0) = {:.4} J, largest kinetic energy {:.4} J)",
            d.energy.max_abs, d.energy.initial, d.energy.scale
        )?;
        writeln!(
            out,
            "  constraint error max ||q_i| - 1| = {:.1e}, max |q_i . qdot_i| = {:.1e}",
            d.constraints.norm, d.constraints.tangency
        )?;
        writeln!(
            out,
            "  {} steps in {:.3} s ({:.3e} steps/s)",
            d.steps,
            secs,
            d.steps as f64 / secs
        )
    })()
    .map_err(Failure::stdout)
}

fn write_next_steps(out: &mut impl Write) -> io::Result<()> {
    const NEXT: &str = "
Next:
  furuta list                              the shipped models
  furuta show MODEL --format latex|rust    derived forms, generated code
  furuta eval MODEL < states.jsonl         forward dynamics and energy
  furuta simulate MODEL --q0 A,B,.. --qdot0 A,B,.. --dt H --t-end T --plot run.png
  furuta --help                            everything else
";
    out.write_all(NEXT.as_bytes())
}
