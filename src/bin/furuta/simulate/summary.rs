//! What `simulate` writes to standard error at the end of a run: the integrator's diagnostics
//! (steps, energy, constraints, speed), or why the run stopped.

use std::time::Duration;

use furuta::integrate::Diagnostics;
use furuta::IntegrateError;

use super::super::Failure;
use super::args::{ControllerKind, Method};

/// The summary of a run of `method` on the model `name` that reached time `t`, after `elapsed`
/// of which `busy` went to the output; `torqued` when inputs, friction or motors change the
/// energy.
pub fn summary(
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

/// The failure of a run of `method` that stopped with `e`; `reason` says why the controller (when
/// there is one) had no input.
pub fn stopped(
    method: Method,
    controller: Option<ControllerKind>,
    e: IntegrateError,
    reason: impl FnOnce() -> Option<String>,
) -> Failure {
    match e {
        IntegrateError::NonFiniteInput { t, .. } if controller.is_some() => {
            let why = reason().unwrap_or_else(|| "a non-finite input".into());
            Failure::Failed(format!(
                "{} stopped at t = {t}: the {} controller has no input for the state there \
                 ({why}; the LQR is valid only inside its chart around the equilibrium); the \
                 CSV holds the states up to there",
                method.name(),
                controller.map_or("", ControllerKind::name)
            ))
        }
        e => Failure::Failed(format!(
            "{} stopped: {e} (the CSV holds the states up to there)",
            method.name()
        )),
    }
}
