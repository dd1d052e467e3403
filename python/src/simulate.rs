//! `Model.simulate`: the integrators of `furuta::integrate`, with the command line's handling of
//! the initial state.

use std::cell::RefCell;

use furuta::control::{Controller, LocalLqr};
use furuta::integrate::{self, Diagnostics, Method, Run, Span};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::state::State;
use furuta::IntegrateError;
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::analysis::{Lqr, LqrSpec};
use crate::input::{check_finite, float_array, value_error};
use crate::{detached, shaped, IntegrationError, Model};
use furuta::state::given as state;

/// The feedback of a run.
#[derive(Clone)]
enum Control {
    /// A constant input.
    Constant(Vec<f64>),
    /// furuta's LQR, natively.
    Lqr(LqrSpec),
    /// The Python callable of [`Args`].
    Python,
    /// furuta's digital swing-up (`Model.swing_up`), natively.
    SwingUp(crate::control::SwingUpSpec),
}

/// The checked arguments of a run.
pub struct Args<'py> {
    plan: Plan,
    /// A Python controller `f(t, q, qdot) -> u`.
    callable: Option<Bound<'py, PyAny>>,
}

/// The plain-data part of [`Args`].
struct Plan {
    q0: Vec<f64>,
    qd0: Vec<f64>,
    dt: f64,
    span: Span,
    method: Method,
    control: Control,
    every: usize,
    tol: f64,
}

impl<'py> Args<'py> {
    /// Reads and checks the arguments of `simulate`.
    #[allow(clippy::too_many_arguments)]
    pub fn read(
        model: &Model,
        _py: Python<'py>,
        q0: &Bound<'py, PyAny>,
        qdot0: &Bound<'py, PyAny>,
        dt: f64,
        steps: Option<usize>,
        t_end: Option<f64>,
        integrator: &str,
        u: Option<&Bound<'py, PyAny>>,
        controller: Option<&Bound<'py, PyAny>>,
        every: usize,
        tol: f64,
    ) -> PyResult<Self> {
        let layout = model.layout();
        let vector = |obj: &Bound<'py, PyAny>, what: &str| -> PyResult<Vec<f64>> {
            let a = float_array(obj, what)?;
            if a.ndim() != 1 {
                return Err(value_error(format!(
                    "{what} must be one state (a 1-D array), not of shape {:?}",
                    a.shape()
                )));
            }
            let v = a
                .as_slice()
                .map_err(|e| value_error(e.to_string()))?
                .to_vec();
            check_finite(what, &v).map_err(value_error)?;
            Ok(v)
        };
        let q0 = vector(q0, "q0")?;
        let qd0 = vector(qdot0, "qdot0")?;
        state::check_len("q0", &q0, layout.nq, layout.name, layout.manifolds)
            .map_err(value_error)?;
        state::check_len("qdot0", &qd0, layout.nq, layout.name, layout.manifolds)
            .map_err(value_error)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(value_error(format!(
                "dt = {dt} is not a positive finite step size"
            )));
        }
        let span = span(steps, t_end)?;
        let Some(method) = Method::from_name(integrator) else {
            return Err(value_error(format!(
                "unknown integrator '{integrator}'; the integrators are lgvi, rk4, dopri"
            )));
        };
        if every == 0 {
            return Err(value_error("every must be at least 1"));
        }
        let (control, callable) = match (u, controller) {
            (Some(_), Some(_)) => {
                return Err(value_error(
                    "give u (a constant input) or controller, not both",
                ))
            }
            (Some(u), None) => (constant(model, vector(u, "u")?)?, None),
            (None, c) => control(model, c)?,
        };
        Ok(Args {
            plan: Plan {
                q0,
                qd0,
                dt,
                span,
                method,
                control,
                every,
                tol,
            },
            callable,
        })
    }
}

/// `steps` or `t_end`, exactly one, checked.
fn span(steps: Option<usize>, t_end: Option<f64>) -> PyResult<Span> {
    match (steps, t_end) {
        (Some(n), None) => Ok(Span::Steps(n)),
        (None, Some(t)) if t.is_finite() && t >= 0.0 => Ok(Span::Until(t)),
        (None, Some(t)) => Err(value_error(format!(
            "t_end = {t} is not a finite, non-negative time"
        ))),
        _ => Err(value_error("give either steps or t_end (exactly one)")),
    }
}

/// The constant input `u`, checked against the model's inputs.
fn constant(model: &Model, u: Vec<f64>) -> PyResult<Control> {
    let layout = model.layout();
    if u.len() != layout.nu {
        return Err(value_error(format!(
            "u has {} values, {} has {}",
            u.len(),
            layout.name,
            state::torques_phrase(layout.torques)
        )));
    }
    Ok(Control::Constant(u))
}

/// The feedback of `controller`: none (zero input), an `Lqr` or a `SwingUp` of this model (run
/// natively) or a Python callable (returned too, for the run to call).
fn control<'py>(
    model: &Model,
    controller: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Control, Option<Bound<'py, PyAny>>)> {
    let layout = model.layout();
    let Some(c) = controller else {
        return Ok((Control::Constant(vec![0.0; layout.nu]), None));
    };
    if let Ok(lqr) = c.cast::<Lqr>() {
        let spec = lqr.get().spec.clone();
        if spec.model != layout.name {
            return Err(value_error(format!(
                "the controller was designed for {}, not {}",
                spec.model, layout.name
            )));
        }
        Ok((Control::Lqr(spec), None))
    } else if let Ok(sw) = c.cast::<crate::control::SwingUp>() {
        let spec = sw.get().spec.clone();
        if spec.model != layout.name {
            return Err(value_error(format!(
                "the controller was designed for {}, not {}",
                spec.model, layout.name
            )));
        }
        Ok((Control::SwingUp(spec), None))
    } else if c.is_callable() {
        Ok((Control::Python, Some(c.clone())))
    } else {
        Err(value_error(
            "controller must be an Lqr (Model.lqr()), a SwingUp (Model.swing_up()) or a \
             callable f(t, q, qdot) -> u",
        ))
    }
}

/// Runs `method` on `model` from `s0` with the feedback `control` (the library's dispatch).
fn integrate<M, C, O, const NQ: usize, const NU: usize>(
    args: &Plan,
    model: &M,
    s0: &State<NQ>,
    control: C,
    observer: O,
) -> Result<Run<NQ>, IntegrateError>
where
    M: furuta::Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
    O: FnMut(f64, &State<NQ>),
{
    let plan = integrate::Plan {
        method: args.method,
        dt: args.dt,
        span: args.span,
        tol: args.tol,
        energy: integrate::EnergyCheck::EveryStep,
    };
    plan.integrate(model, s0, control, observer)
}

/// The recorded samples of a run.
#[derive(Default)]
struct Samples {
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    energy: Vec<f64>,
    seen: usize,
}

impl Samples {
    /// Records the state `s` at `t`, of energy `e`.
    fn push<const NQ: usize>(&mut self, t: f64, s: &State<NQ>, e: f64) {
        self.t.push(t);
        self.q.extend_from_slice(s.q().as_slice());
        self.qd.extend_from_slice(s.qd().as_slice());
        self.energy.push(e);
    }
}

/// The feedback law that calls the Python controller `f(t, q, qdot) -> u` of the model `name`
/// (with inputs `torques`). Its first error is kept in `err` and every later call returns NaN,
/// which stops the integrator; the caller raises the kept error.
fn python_law<'a, 'py, const NQ: usize, const NU: usize>(
    py: Python<'py>,
    f: &'a Bound<'py, PyAny>,
    err: &'a RefCell<Option<PyErr>>,
    name: &'a str,
    torques: &'a [&'a str],
) -> impl Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU> + 'a
where
    'py: 'a,
{
    move |t, q, qd| {
        let nan = SVector::<f64, NU>::from_element(f64::NAN);
        if err.borrow().is_some() {
            return nan;
        }
        let call = || -> PyResult<SVector<f64, NU>> {
            let qa = PyArray1::from_slice(py, q.as_slice());
            let qda = PyArray1::from_slice(py, qd.as_slice());
            let out = f.call1((t, qa, qda))?;
            let a = float_array(&out, "the controller's u")?;
            let v = a.as_slice().map_err(|e| value_error(e.to_string()))?;
            if v.len() != NU {
                return Err(value_error(format!(
                    "the controller returned {} values at t = {t}, {name} has {}",
                    v.len(),
                    state::torques_phrase(torques)
                )));
            }
            Ok(SVector::from_column_slice(v))
        };
        match call() {
            Ok(u) => u,
            Err(e) => {
                *err.borrow_mut() = Some(e);
                nan
            }
        }
    }
}

/// What a run returns to Python, before conversion.
pub struct Outcome {
    samples: Samples,
    result: Result<Diagnostics, String>,
    notes: Vec<String>,
    nq: usize,
}

/// The run, monomorphised per model; `python` holds the controller when it is Python's.
struct Sim<'a, 'py> {
    args: &'a Plan,
    python: Option<(Python<'py>, &'a Bound<'py, PyAny>)>,
    python_error: &'a RefCell<Option<PyErr>>,
}

impl Visitor for Sim<'_, '_> {
    type Output = Result<Outcome, String>;
    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        model: M,
    ) -> Self::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let args = self.args;
        let (s0, notes): (State<NQ>, _) =
            state::initial_state(M::MANIFOLDS, &args.q0, &args.qd0, "")?;
        let mut samples = Samples::default();
        let every = args.every;
        let mut observe = |t: f64, s: &State<NQ>| {
            if samples.seen.is_multiple_of(every) {
                samples.push(t, s, model.energy(s.q(), s.qd()));
            }
            samples.seen += 1;
        };
        let (run, left) = match &args.control {
            Control::Constant(u) => {
                let u = SVector::<f64, NU>::from_column_slice(u);
                let law = move |_: f64, _: &SVector<f64, NQ>, _: &SVector<f64, NQ>| u;
                (integrate(args, &model, &s0, law, &mut observe), None)
            }
            Control::Lqr(spec) => {
                let lqr: LocalLqr<NQ, NU> = spec.build(&model)?;
                let run = integrate(args, &model, &s0, lqr.law(), &mut observe);
                (run, lqr.left_region().map(|e| e.to_string()))
            }
            Control::SwingUp(spec) => {
                let c = spec.build(&model)?;
                (integrate(args, &model, &s0, c.law(), &mut observe), None)
            }
            Control::Python => {
                let (py, f) = self
                    .python
                    .ok_or("a Python controller needs the interpreter")?;
                let law = python_law::<NQ, NU>(py, f, self.python_error, name, M::TORQUES);
                (integrate(args, &model, &s0, law, &mut observe), None)
            }
        };
        let result = match run {
            Ok(run) => {
                if samples.t.last() != Some(&run.t) {
                    let e = model.energy(run.state.q(), run.state.qd());
                    samples.push(run.t, &run.state, e);
                }
                Ok(run.diagnostics)
            }
            Err(
                e @ (IntegrateError::StepSize { .. }
                | IntegrateError::TimeSpan { .. }
                | IntegrateError::Tolerance { .. }
                | IntegrateError::State(_)),
            ) => return Err(e.to_string()),
            Err(e) => {
                let mut msg = format!("{} stopped: {e}", args.method.name());
                if let Some(why) = left {
                    msg += &format!(" (the LQR's state left its region: {why})");
                }
                Err(msg)
            }
        };
        Ok(Outcome {
            samples,
            result,
            notes,
            nq: NQ,
        })
    }
}

/// Runs the simulation: natively without the GIL, or with it for a Python controller.
pub fn run<'py>(model: &Model, py: Python<'py>, args: Args<'py>) -> PyResult<Bound<'py, PyDict>> {
    let python_error = RefCell::new(None);
    let plan = &args.plan;
    let outcome = match &args.callable {
        Some(f) => model.visit(Sim {
            args: plan,
            python: Some((py, f)),
            python_error: &python_error,
        }),
        // Without the GIL: the plan is plain data.
        None => detached(py, || {
            let error = RefCell::new(None);
            model.visit(Sim {
                args: plan,
                python: None,
                python_error: &error,
            })
        })?,
    };
    if let Some(e) = python_error.into_inner() {
        return Err(e);
    }
    let outcome = outcome.map_err(value_error)?;
    for note in &outcome.notes {
        let warnings = py.import("warnings")?;
        warnings.call_method1("warn", (note.as_str(),))?;
    }
    let diag = outcome.result.map_err(IntegrationError::new_err)?;
    let s = outcome.samples;
    let n = s.t.len();
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, s.t))?;
    d.set_item("q", shaped(py, s.q, true, n, &[outcome.nq])?)?;
    d.set_item("qdot", shaped(py, s.qd, true, n, &[outcome.nq])?)?;
    d.set_item("energy", PyArray1::from_vec(py, s.energy))?;
    d.set_item("diagnostics", diagnostics(py, &diag)?)?;
    d.set_item("notes", PyList::new(py, &outcome.notes)?)?;
    Ok(d)
}

/// The diagnostics as a dict.
fn diagnostics<'py>(py: Python<'py>, d: &Diagnostics) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("steps", d.steps)?;
    out.set_item("rejected_steps", d.rejected_steps)?;
    out.set_item("evaluations", d.evaluations)?;
    out.set_item("energy_initial", d.energy.initial)?;
    out.set_item("energy_error", d.energy.max_abs)?;
    out.set_item("energy_error_relative", d.energy.max_rel)?;
    out.set_item("energy_error_final", d.energy.final_abs)?;
    out.set_item("constraint_norm", d.constraints.norm)?;
    out.set_item("constraint_tangency", d.constraints.tangency)?;
    out.set_item("unprojected_norm", d.unprojected.norm)?;
    out.set_item("unprojected_tangency", d.unprojected.tangency)?;
    match d.newton {
        Some(nw) => {
            let n = PyDict::new(py);
            n.set_item("iterations", nw.total)?;
            n.set_item("mean", nw.mean(d.steps))?;
            n.set_item("max", nw.max)?;
            n.set_item("jacobians", nw.jacobians)?;
            n.set_item("max_relative_residual", nw.max_relative_residual)?;
            out.set_item("newton", n)?;
        }
        None => out.set_item("newton", py.None())?,
    }
    Ok(out)
}
