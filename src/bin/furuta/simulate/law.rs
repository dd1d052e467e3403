//! The input law of a run: constant inputs, or a controller (`--controller`) with the lines that
//! describe it before and after the run.

use furuta::control::{
    CatchRegion, Controller, DigitalSwingUp, LocalLqr, SampledLoop, Saturated, Sensing,
};
use furuta::nalgebra::SVector;
use furuta::Model;

use super::super::control::{self, At, Weights};
use super::super::digital::Digital;
use super::super::Failure;
use super::args::ControllerKind;

/// The input law of a run.
pub enum Law<M, const NQ: usize, const NU: usize> {
    /// Constant torques.
    Constant(SVector<f64, NU>),
    /// A saturated LQR.
    Lqr(Box<Saturated<LocalLqr<NQ, NU>, NU>>),
    /// A saturated discrete LQR in a digital loop (`--rate`).
    SampledLqr(Box<SampledLoop<Saturated<LocalLqr<NQ, NU>, NU>, NQ, NU>>),
    /// The swing-up supervisor, sampled.
    SwingUp(Box<DigitalSwingUp<M, NQ, NU>>),
    /// Inputs replayed from a file (`--u-file`).
    Replay(Box<super::replay::Replay<NU>>),
}

impl<M, const NQ: usize, const NU: usize> Law<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    /// The law for `model` (called `name`): the constant input `u` without a controller, else the
    /// controller designed with `weights` and limited to `u_max` (the model's default when not
    /// given), with a line describing it.
    pub fn new(
        model: &M,
        name: &str,
        controller: Option<ControllerKind>,
        u: SVector<f64, NU>,
        u_max: Option<&str>,
        weights: &Weights,
        digital: Option<&Digital>,
    ) -> Result<(Self, Option<String>), Failure> {
        let Some(kind) = controller else {
            return Ok((Law::Constant(u), None));
        };
        let (u_max, default) = control::torque_limit(model, name, u_max)?;
        let limit = control::limit_text(&u_max, default);
        let looped = |d: &Digital| control::Loop {
            period: d.sampling.period,
            sensing: d.sensing,
            delay: d.delay,
        };
        Ok(match kind {
            ControllerKind::Lqr if digital.is_some() => {
                let d = digital.map(looped).unwrap_or(control::Loop {
                    period: control::SAMPLE_PERIOD,
                    sensing: Sensing::Exact,
                    delay: false,
                });
                let c = control::sampled_lqr(model, name, &At::Inverted, weights, u_max, d)?;
                let text = format!(
                    "controller: discrete lqr at the inverted equilibrium, K = {} on x = ({}), \
                     {}; torque limit {limit}",
                    control::row_text(c.inner.inner.gain()),
                    control::state_names(&c.inner.inner.coords()).join(", "),
                    digital.map(Digital::describe).unwrap_or_default()
                );
                (Law::SampledLqr(Box::new(c)), Some(text))
            }
            ControllerKind::Lqr => {
                let (_, lqr) = control::design(model, name, &At::Inverted, weights)?;
                let text = format!(
                    "controller: lqr at the inverted equilibrium, K = {} on x = ({}), \
                     torque limit {limit}",
                    control::row_text(lqr.gain()),
                    control::state_names(&lqr.coords()).join(", ")
                );
                (Law::Lqr(Box::new(Saturated::new(lqr, u_max))), Some(text))
            }
            ControllerKind::SwingUp => {
                let d = digital.map(looped).unwrap_or(control::Loop {
                    period: control::SAMPLE_PERIOD,
                    sensing: Sensing::Exact,
                    delay: false,
                });
                let (sup, region) = control::swing_up(model, name, weights, u_max, d)?;
                let how = match digital {
                    Some(dl) => dl.describe(),
                    None => format!("sampled every {} s, reading exact states", d.period),
                };
                let mut text = format!(
                    "controller: swing-up (energy, Åström–Furuta) then the discrete lqr at the \
                     inverted equilibrium, K = {}, {how}; {}; torque limit {limit}",
                    control::row_text(sup.inner.lqr.gain()),
                    catch_text(&region),
                );
                if let Some((line, impossible)) = control::feasibility_text(model, &u_max) {
                    text.push('\n');
                    if impossible {
                        text.push_str("warning: ");
                    }
                    text.push_str(&line);
                }
                (Law::SwingUp(Box::new(sup)), Some(text))
            }
        })
    }

    /// The input at time `t` and state `(q, q̇)`.
    pub fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        match self {
            Law::Constant(u) => *u,
            Law::Lqr(c) => c.control(t, q, qd),
            Law::SampledLqr(c) => c.control(t, q, qd),
            Law::SwingUp(c) => c.control(t, q, qd),
            Law::Replay(r) => r.at(t),
        }
    }

    /// What the controller did, after the run: the largest input applied, and whether the
    /// swing-up ended balancing or the LQR lost the state.
    pub fn outcome(&self, largest_input: f64) -> String {
        let mut text = format!("largest |u| applied: {largest_input:.6} (N·m or V)");
        match self {
            Law::SwingUp(sup) => text.push_str(&match sup.inner.balancing_since() {
                Some(t) => format!(
                    "\nbalancing since t = {t:.3} s ({} mode switches)",
                    sup.inner.switches()
                ),
                None => format!(
                    "\nnot balancing at the end ({} mode switches)",
                    sup.inner.switches()
                ),
            }),
            Law::Lqr(c) => {
                if let Some(e) = c.inner.left_region() {
                    text.push_str(&format!("\nthe LQR lost the state: {e}"));
                }
            }
            Law::SampledLqr(c) => {
                if let Some(e) = c.inner.inner.left_region() {
                    text.push_str(&format!("\nthe LQR lost the state: {e}"));
                }
            }
            Law::Constant(_) | Law::Replay(_) => {}
        }
        text
    }

    /// Why the law has no input, when it is the LQR that left its region.
    pub fn no_input_reason(&self) -> Option<String> {
        match self {
            Law::Lqr(c) => c.inner.left_region().map(|e| e.to_string()),
            Law::SampledLqr(c) => c.inner.inner.left_region().map(|e| e.to_string()),
            _ => None,
        }
    }
}

/// How the catch region was obtained, for the description of a swing-up.
pub fn catch_text(region: &CatchRegion) -> String {
    let search = if region.grows > 0 {
        format!("grown {} times by 2^(1/4)", region.grows)
    } else {
        format!("shrunk {} times by 0.8", region.shrinks)
    };
    format!(
        "catch at x'Sx <= {:.4e} (c* = {:.4e}, on which |Kx| <= the limit, {search} while from \
         each of {} points of every level set the nonlinear sampled loop, saturated, brings x'Sx \
         below its start within {} samples (took at most {}, worst ratio {:.6}, peak {:.3} times \
         the start) and never to the release level), release above {} times that",
        region.level,
        region.unsaturated,
        region.points,
        furuta::control::CATCH_HORIZON,
        region.samples,
        region.worst_ratio,
        region.excursion,
        furuta::control::RELEASE_FACTOR
    )
}
