//! One model's simulation behind the FMI calls, monomorphised for the model (compiled or
//! interpreted) and seen by the rest of the library as a [`Simulation`].

use furuta::fmu::{Layout, Role};
use furuta::integrate::Method;
use furuta::nalgebra::SVector;
use furuta::state::{given, State};
use furuta::{FixedStep, Lgvi, Model, ParameterInfo, Rk4};

/// Communication steps within this relative distance of a whole number of internal steps are
/// taken as that many steps of exactly the internal step (an importer's time grid `t0 + k H`
/// has steps `(k + 1) H − k H` that differ from `H` by round-off).
pub const SNAP: f64 = 1e-9;

/// The most internal steps one `fmi2DoStep` takes.
pub const MAX_SUBSTEPS: f64 = 1e9;

/// The internal steps of a communication step `h`: `n` steps of `dt` when `h` is within
/// [`SNAP`] of `n dt`, else `⌈h / dt⌉` equal steps of at most `dt`.
///
/// # Errors
/// When `h` needs more than [`MAX_SUBSTEPS`] steps.
pub fn substeps(h: f64, dt: f64) -> Result<(usize, f64), String> {
    let r = h / dt;
    if r > MAX_SUBSTEPS {
        return Err(format!(
            "a communication step of {h} s takes {r:.3e} internal steps of {dt} s, more than \
             {MAX_SUBSTEPS:e}"
        ));
    }
    let whole = r.round();
    if whole >= 1.0 && (r - whole).abs() <= SNAP * whole {
        return Ok((whole as usize, dt));
    }
    let n = r.ceil().max(1.0);
    Ok((n as usize, h / n))
}

/// What the FMI calls ask of a model's simulation.
pub trait Simulation: Send {
    /// The variables.
    fn layout(&self) -> &Layout;
    /// The value of a variable.
    fn get(&self, vr: u32) -> Result<f64, String>;
    /// Sets a variable; `before_init` is true until `fmi2ExitInitializationMode` (only then may
    /// the start values of `q` and `q̇` be set).
    fn set(&mut self, vr: u32, value: f64, before_init: bool) -> Result<(), String>;
    /// Takes the start values as the initial state (projected onto the manifold when within
    /// [`given::PROJECTABLE`], with the notes returned).
    fn initialize(&mut self) -> Result<Vec<String>, String>;
    /// Integrates over `[t, t + h]` with the inputs held; returns the internal steps taken.
    fn step(&mut self, t: f64, h: f64) -> Result<usize, String>;
    /// Back to the model's defaults and the description's start values, inputs zero.
    fn reset(&mut self);
    /// Everything that evolves or can be set, as numbers.
    fn save(&self) -> Vec<f64>;
    /// Puts back what [`save`](Simulation::save) gave.
    fn restore(&mut self, saved: &[f64]) -> Result<(), String>;
}

/// A model's simulation.
pub struct Sim<M, const NQ: usize, const NU: usize> {
    defaults: M,
    model: M,
    parameters: &'static [ParameterInfo],
    name: &'static str,
    layout: Layout,
    method: Method,
    dt: f64,
    q0: SVector<f64, NQ>,
    qd0: SVector<f64, NQ>,
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
    u: SVector<f64, NU>,
    /// The unwrapped angle of each S¹ link, by the offset of its first component.
    angles: Vec<(usize, f64)>,
}

/// `atan2(q[o + 1], q[o])`.
fn angle<const NQ: usize>(q: &SVector<f64, NQ>, o: usize) -> f64 {
    q[o + 1].atan2(q[o])
}

/// `a` plus the multiple of 2π that brings it nearest `prev`.
fn unwrap(prev: f64, a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a + tau * ((prev - a) / tau).round()
}

impl<M, const NQ: usize, const NU: usize> Sim<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64> + Send,
{
    /// The simulation of `model` (at its defaults) called `name`, with these parameters and
    /// input names, run by `method` at internal step `dt` from the start values `q0`, `qd0`.
    ///
    /// # Errors
    /// When the start values do not fit the model's layout.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: M,
        name: &'static str,
        parameters: &'static [ParameterInfo],
        inputs: &[&str],
        method: Method,
        dt: f64,
        q0: &[f64],
        qd0: &[f64],
    ) -> Result<Self, String> {
        if q0.len() != NQ || qd0.len() != NQ {
            return Err(format!(
                "the start values have {} and {} components; {name} has {NQ}",
                q0.len(),
                qd0.len()
            ));
        }
        let layout = Layout::new(M::MANIFOLDS, parameters, inputs);
        let q0 = SVector::from_column_slice(q0);
        let angles = layout
            .variables
            .iter()
            .filter_map(|v| match v.role {
                Role::Angle(o) => Some((o, angle(&q0, o))),
                _ => None,
            })
            .collect();
        Ok(Sim {
            defaults: model.clone(),
            model,
            parameters,
            name,
            layout,
            method,
            dt,
            q0,
            qd0: SVector::from_column_slice(qd0),
            q: q0,
            qd: SVector::from_column_slice(qd0),
            u: SVector::zeros(),
            angles,
        })
    }

    fn constraint_error(&self) -> f64 {
        let mut worst = 0.0f64;
        for l in given::links(M::MANIFOLDS) {
            let (q, qd) = (l.of(self.q.as_slice()), l.of(self.qd.as_slice()));
            worst = worst
                .max((given::norm(q) - 1.0).abs())
                .max(given::dot(q, qd).abs());
        }
        worst
    }

    fn reangle(&mut self) {
        for (o, a) in &mut self.angles {
            *a = angle(&self.q, *o);
        }
    }

    fn run<I: FixedStep>(&mut self, integrator: I, t: f64, n: usize) -> Result<(), String> {
        let s0 = State::new_unchecked(M::MANIFOLDS, self.q, self.qd);
        let u = self.u;
        let mut angles = self.angles.clone();
        let run = integrator
            .integrate_steps(
                &self.model,
                &s0,
                t,
                n,
                |_, _, _| u,
                |_, s: &State<NQ>| {
                    for (o, a) in &mut angles {
                        *a = unwrap(*a, angle(s.q(), *o));
                    }
                },
            )
            .map_err(|e| format!("{}: {e}", self.name))?;
        self.q = *run.state.q();
        self.qd = *run.state.qd();
        self.angles = angles;
        Ok(())
    }
}

impl<M, const NQ: usize, const NU: usize> Simulation for Sim<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64> + Send,
{
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn get(&self, vr: u32) -> Result<f64, String> {
        let v = self
            .layout
            .get(vr)
            .ok_or_else(|| unknown(vr, &self.layout))?;
        Ok(match v.role {
            Role::Parameter(i) => self.model.parameter(i).unwrap_or(f64::NAN),
            Role::Input(i) => self.u[i],
            Role::Q(i) => self.q[i],
            Role::Qd(i) => self.qd[i],
            Role::Angle(o) => self
                .angles
                .iter()
                .find(|(k, _)| *k == o)
                .map_or(f64::NAN, |(_, a)| *a),
            Role::Rate(o) => self.q[o] * self.qd[o + 1] - self.q[o + 1] * self.qd[o],
            Role::Energy => self.model.energy(&self.q, &self.qd),
            Role::ConstraintError => self.constraint_error(),
        })
    }

    fn set(&mut self, vr: u32, value: f64, before_init: bool) -> Result<(), String> {
        let v = self
            .layout
            .get(vr)
            .ok_or_else(|| unknown(vr, &self.layout))?;
        if !value.is_finite() {
            return Err(format!("{} = {value}: not a finite number", v.name));
        }
        match v.role {
            Role::Parameter(i) => given::set_parameter_among(
                &mut self.model,
                self.parameters,
                self.name,
                self.parameters[i].name,
                value,
            ),
            Role::Input(i) => {
                self.u[i] = value;
                Ok(())
            }
            Role::Q(_) | Role::Qd(_) if !before_init => Err(format!(
                "{} is an output: its start value sets the initial state, and it can be set only \
                 before fmi2ExitInitializationMode",
                v.name
            )),
            Role::Q(i) => {
                self.q[i] = value;
                self.reangle();
                Ok(())
            }
            Role::Qd(i) => {
                self.qd[i] = value;
                Ok(())
            }
            _ => Err(format!(
                "{} is an output the FMU calculates; it cannot be set",
                v.name
            )),
        }
    }

    fn initialize(&mut self) -> Result<Vec<String>, String> {
        let (s, notes) =
            given::initial_state::<NQ>(M::MANIFOLDS, self.q.as_slice(), self.qd.as_slice(), "")?;
        self.q = *s.q();
        self.qd = *s.qd();
        self.reangle();
        Ok(notes)
    }

    fn step(&mut self, t: f64, h: f64) -> Result<usize, String> {
        if h == 0.0 {
            return Ok(0);
        }
        let (n, hs) = substeps(h, self.dt)?;
        match self.method {
            Method::Rk4 => self.run(Rk4::new(hs), t, n)?,
            _ => self.run(Lgvi::new(hs), t, n)?,
        }
        Ok(n)
    }

    fn reset(&mut self) {
        self.model = self.defaults.clone();
        self.q = self.q0;
        self.qd = self.qd0;
        self.u = SVector::zeros();
        self.reangle();
    }

    fn save(&self) -> Vec<f64> {
        let mut s: Vec<f64> = (0..self.parameters.len())
            .map(|i| self.model.parameter(i).unwrap_or(f64::NAN))
            .collect();
        s.extend(self.u.iter());
        s.extend(self.q.iter());
        s.extend(self.qd.iter());
        s.extend(self.angles.iter().map(|(_, a)| *a));
        s
    }

    fn restore(&mut self, saved: &[f64]) -> Result<(), String> {
        let np = self.parameters.len();
        let len = np + NU + 2 * NQ + self.angles.len();
        if saved.len() != len {
            return Err(format!(
                "the saved state has {} numbers, {} needs {len}",
                saved.len(),
                self.name
            ));
        }
        for (i, &p) in saved[..np].iter().enumerate() {
            if !self.model.set_parameter(i, p) {
                return Err(format!("{} has no parameter number {i}", self.name));
            }
        }
        let rest = &saved[np..];
        self.u = SVector::from_column_slice(&rest[..NU]);
        self.q = SVector::from_column_slice(&rest[NU..NU + NQ]);
        self.qd = SVector::from_column_slice(&rest[NU + NQ..NU + 2 * NQ]);
        for ((_, a), &v) in self.angles.iter_mut().zip(&rest[NU + 2 * NQ..]) {
            *a = v;
        }
        Ok(())
    }
}

/// The message for a value reference the layout does not have.
pub fn unknown(vr: u32, layout: &Layout) -> String {
    format!(
        "no variable has value reference {vr} (this FMU's value references are 0 to {})",
        layout.variables.len().saturating_sub(1)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substeps_snap_to_the_step_and_cover_the_rest() {
        // An importer's grid: (k + 1) H − k H differs from H by round-off.
        let h = 0.03 - 0.02;
        assert_ne!(h, 0.01);
        assert_eq!(substeps(h, 0.01), Ok((1, 0.01)));
        assert_eq!(substeps(0.05, 0.01), Ok((5, 0.01)));
        // Not a multiple: ⌈H/dt⌉ equal steps of at most dt.
        let (n, hs) = substeps(0.025, 0.01).unwrap();
        assert_eq!(n, 3);
        assert!((hs * 3.0 - 0.025).abs() < 1e-17 && hs <= 0.01);
        // Shorter than one step: one step of H.
        assert_eq!(substeps(0.004, 0.01), Ok((1, 0.004)));
        assert!(substeps(1e6, 1e-6).unwrap_err().contains("more than"));
    }

    #[test]
    fn unwrapping_follows_the_angle_through_pi() {
        let tau = std::f64::consts::TAU;
        assert!((unwrap(3.1, -3.1) - (tau - 3.1)).abs() < 1e-15);
        assert!((unwrap(-3.1 + 2.0 * tau, 3.1) - (3.1 + tau)).abs() < 1e-12);
        assert_eq!(unwrap(0.5, 0.6), 0.6);
    }
}
