//! `furuta._furuta`: the extension module behind the `furuta` Python package.
//!
//! Every shipped model (the registry of `furuta_models`, dispatched by name with its `visit`)
//! is available as `furuta.Model(name, **params)`: forward dynamics, energy, exact Jacobians,
//! linearizations, LQR designs and simulations on numpy arrays. A 2-D argument is a batch, one
//! state a row, evaluated in Rust with the GIL released and across all cores when it is large.
//! Arguments get the checks of the command line, with its messages, as `ValueError`s.

#![warn(missing_docs)]

mod analysis;
mod batch;
mod control;
mod estimate;
mod identify;
mod input;
mod rows;
mod simulate;
/// The library's checks of values given as slices, with the command line's messages.
use furuta::state::given as state;

use std::panic::{catch_unwind, AssertUnwindSafe};

use furuta::models::{self as registry, Visitor};
use furuta::{Manifold, ParameterInfo, ParameterKind};
use numpy::ndarray::IxDyn;
use numpy::prelude::*;
use numpy::{PyArray1, PyArrayDyn};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyTuple};

use input::{value_error, Layout, States, View};

pyo3::create_exception!(
    furuta,
    IntegrationError,
    PyRuntimeError,
    "A simulation stopped before its end (Newton failure, blow-up, too many steps)."
);

/// Runs `f` without the GIL; a Rust panic becomes a `RuntimeError` instead of unwinding into
/// the interpreter.
pub(crate) fn detached<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> T + Send,
{
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| {
            PyRuntimeError::new_err(format!(
                "internal error in furuta: {}",
                furuta::panic_message(&*p)
            ))
        })
}

/// Runs `f` with the GIL held; a Rust panic becomes a `RuntimeError`.
pub(crate) fn guarded<T, F: FnOnce() -> PyResult<T>>(f: F) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        PyRuntimeError::new_err(format!(
            "internal error in furuta: {}",
            furuta::panic_message(&*p)
        ))
    })?
}

/// The kind's DSL name (`mass`, `length`, `real`, `inertia`, …).
fn kind_name(kind: ParameterKind) -> &'static str {
    kind.name()
}

/// What a model is, independent of its parameter values.
#[derive(Clone, Copy)]
pub(crate) struct Info {
    layout: Layout,
    dof: usize,
    description: &'static str,
    parameters: &'static [ParameterInfo],
}

/// Reads a model's [`Info`].
struct GetInfo;

impl Visitor for GetInfo {
    type Output = Info;
    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, _: M) -> Info
    where
        M: furuta::Model<NQ, NU, Scalar = f64>,
    {
        Info {
            layout: Layout {
                name,
                nq: NQ,
                nu: NU,
                manifolds: M::MANIFOLDS,
                torques: M::TORQUES,
            },
            dof: M::DOF,
            description: M::DESCRIPTION,
            parameters: M::PARAMETERS,
        }
    }
}

/// Sets parameters by name with the command line's checks; the values in declaration order.
struct SetParameters(Vec<(String, f64)>);

impl Visitor for SetParameters {
    type Output = Result<Vec<f64>, String>;
    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        mut model: M,
    ) -> Result<Vec<f64>, String>
    where
        M: furuta::Model<NQ, NU, Scalar = f64>,
    {
        for (key, value) in &self.0 {
            state::set_parameter(&mut model, name, key, *value)?;
        }
        Ok((0..M::PARAMETERS.len())
            .map(|i| model.parameter(i).unwrap_or(f64::NAN))
            .collect())
    }
}

/// A visitor run on the model with the given parameter values.
struct WithParameters<'a, V> {
    values: &'a [f64],
    inner: V,
}

impl<V: Visitor> Visitor for WithParameters<'_, V> {
    type Output = V::Output;
    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        mut model: M,
    ) -> V::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64>
            + furuta::WithScalar<NQ, NU>
            + furuta::Regressor<NQ, NU>
            + furuta::batch::BatchModel<NQ, NU>
            + Send
            + Sync
            + 'static,
    {
        for (i, v) in self.values.iter().enumerate() {
            model.set_parameter(i, *v);
        }
        self.inner.visit(name, model)
    }
}

/// `unknown model 'x'; the models are …`, as the command line says it.
fn unknown_model(name: &str) -> PyErr {
    let names: Vec<&str> = registry::MODELS.iter().map(|e| e.name).collect();
    value_error(format!(
        "unknown model '{name}'; the models are {} (see furuta.models())",
        names.join(", ")
    ))
}

/// The parameters of a model as a list of dicts.
fn parameter_list<'py>(py: Python<'py>, params: &[ParameterInfo]) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for p in params {
        let d = PyDict::new(py);
        d.set_item("name", p.name)?;
        d.set_item("kind", kind_name(p.kind))?;
        d.set_item("default", p.default)?;
        d.set_item("doc", p.doc)?;
        list.append(d)?;
    }
    Ok(list)
}

/// `"S1xS2"`.
fn manifold_text(m: &[Manifold]) -> String {
    state::manifold_name(m)
}

/// The shipped models: a list of dicts with `name`, `dof`, `manifold`, `description`, `nq`,
/// `nu`, `torques` and `parameters` (each a dict with `name`, `kind`, `default`, `doc`).
#[pyfunction]
fn models(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for e in registry::MODELS {
        let info = registry::visit(e.name, GetInfo).ok_or_else(|| unknown_model(e.name))?;
        let d = PyDict::new(py);
        d.set_item("name", e.name)?;
        d.set_item("dof", e.dof)?;
        d.set_item("manifold", e.manifold)?;
        d.set_item("description", e.description)?;
        d.set_item("nq", info.layout.nq)?;
        d.set_item("nu", info.layout.nu)?;
        d.set_item("torques", info.layout.torques.to_vec())?;
        d.set_item("parameters", parameter_list(py, info.parameters)?)?;
        list.append(d)?;
    }
    Ok(list)
}

/// Panics inside the guarded evaluation path (for the test that a panic becomes an exception);
/// only in a build with the `test-hooks` feature, never in the published module.
#[cfg(feature = "test-hooks")]
#[pyfunction]
fn _panic_for_test(py: Python<'_>, message: String) -> PyResult<()> {
    detached(py, move || -> () { panic!("{message}") })
}

/// A shipped model with its parameter values.
#[pyclass(module = "furuta", name = "Model", frozen)]
pub struct Model {
    info: Info,
    values: Vec<f64>,
}

impl Model {
    /// Runs `visitor` on this model (its type and parameter values).
    pub(crate) fn visit<V: Visitor>(&self, visitor: V) -> V::Output {
        registry::visit(
            self.info.layout.name,
            WithParameters {
                values: &self.values,
                inner: visitor,
            },
        )
        .expect("a Model's name is a registered model")
    }

    /// The model called `name` with parameter values `values` (declaration order, already
    /// valid).
    pub(crate) fn from_values(name: &str, values: Vec<f64>) -> PyResult<Self> {
        let info = registry::visit(name, GetInfo).ok_or_else(|| unknown_model(name))?;
        Ok(Model { info, values })
    }

    /// The parameter values in declaration order.
    pub(crate) fn values(&self) -> &[f64] {
        &self.values
    }

    /// The parameter values by name.
    pub(crate) fn params_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, v) in self.info.parameters.iter().zip(&self.values) {
            d.set_item(p.name, *v)?;
        }
        Ok(d)
    }

    /// The layout, for the argument checks.
    pub(crate) fn layout(&self) -> &Layout {
        &self.info.layout
    }

    /// Reads and checks `q`, `qdot`, `u`.
    fn states<'py>(
        &self,
        q: &Bound<'py, PyAny>,
        qdot: &Bound<'py, PyAny>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<States<'py>> {
        States::read(&self.info.layout, q, qdot, u, true)
    }

    /// Evaluates `op` on every row into fresh arrays, one per output of [`batch::Op::widths`]
    /// (`rows × width` values, row-major), on the batch path.
    fn batch(&self, py: Python<'_>, view: View<'_>, op: batch::Op) -> PyResult<Vec<Vec<f64>>> {
        let widths = op.widths(self.info.layout.nq, self.info.layout.nu);
        let mut outs: Vec<Vec<f64>> = widths.iter().map(|w| vec![0.0; view.rows * w]).collect();
        let result = detached(py, || {
            self.visit(batch::Eval {
                view,
                op,
                outs: &mut outs,
            })
        })?;
        result.map_err(|(i, e)| value_error(format!("{}{e}", view.prefix(i))))?;
        Ok(outs)
    }
}

/// An array of `rows × shape` (or `shape` for one state) from row-major data.
fn shaped<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    batched: bool,
    rows: usize,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let mut dims = Vec::with_capacity(shape.len() + 1);
    if batched {
        dims.push(rows);
    }
    dims.extend_from_slice(shape);
    PyArray1::from_vec(py, data).reshape(IxDyn(&dims))
}

/// A parameter value from Python: a real number (not a bool).
/// A dict of parameter values by name (keyword arguments, `known=`) as pairs, each value checked
/// by [`parameter_value`].
pub(crate) fn parameter_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, f64)>> {
    let mut out = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            out.push((key.clone(), parameter_value(&key, &v)?));
        }
    }
    Ok(out)
}

fn parameter_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<PyBool>() {
        return Err(value_error(format!(
            "parameter {key} = {v} is not a number"
        )));
    }
    v.extract::<f64>().map_err(|_| {
        let shown = v
            .repr()
            .map(|r| r.to_string())
            .unwrap_or_else(|_| "?".into());
        value_error(format!("parameter {key} = {shown} is not a number"))
    })
}

#[pymethods]
impl Model {
    /// `Model(name, **params)`: the shipped model `name` (see `furuta.models()`), with the
    /// parameters given by keyword changed from their defaults. Unknown names and invalid values
    /// raise `ValueError` with the command line's messages.
    #[new]
    #[pyo3(signature = (name, **params))]
    fn new(name: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let info = registry::visit(name, GetInfo).ok_or_else(|| unknown_model(name))?;
        let mut given = Vec::new();
        if let Some(params) = params {
            for (k, v) in params.iter() {
                let key: String = k.extract()?;
                given.push((key.clone(), parameter_value(&key, &v)?));
            }
        }
        let values = registry::visit(name, SetParameters(given))
            .ok_or_else(|| unknown_model(name))?
            .map_err(value_error)?;
        Ok(Model { info, values })
    }

    /// The model's name, e.g. `"conventional"`.
    #[getter]
    fn name(&self) -> &'static str {
        self.info.layout.name
    }

    /// Ambient coordinates of `q` (2 per S¹ link, 3 per S² link).
    #[getter]
    fn nq(&self) -> usize {
        self.info.layout.nq
    }

    /// Inputs (torques).
    #[getter]
    fn nu(&self) -> usize {
        self.info.layout.nu
    }

    /// Degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.info.dof
    }

    /// The configuration manifold, e.g. `"S1xS1"`.
    #[getter]
    fn manifold(&self) -> String {
        manifold_text(self.info.layout.manifolds)
    }

    /// The manifold of each link, `["S1", "S2"]`.
    #[getter]
    fn links(&self) -> Vec<&'static str> {
        self.info
            .layout
            .manifolds
            .iter()
            .map(|m| m.name())
            .collect()
    }

    /// Torque names in input order.
    #[getter]
    fn torques(&self) -> Vec<&'static str> {
        self.info.layout.torques.to_vec()
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> &'static str {
        self.info.description
    }

    /// The parameter values, by name (a new dict).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.params_dict(py)
    }

    /// The declared parameters: name, kind, default, doc.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        parameter_list(py, self.info.parameters)
    }

    /// `q̈ = f(q, q̇, u)` for one state (1-D arrays, result `(nq,)`) or a batch (2-D, one state a
    /// row, result `(rows, nq)`). `u` may be omitted only for a model without inputs; one 1-D
    /// `u` applies to every row of a batch.
    #[pyo3(signature = (q, qdot, u=None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qdot: &Bound<'py, PyAny>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        guarded(|| {
            let states = self.states(q, qdot, u)?;
            let view = states.view()?;
            let nq = self.info.layout.nq;
            let [out] =
                <[Vec<f64>; 1]>::try_from(self.batch(py, view, batch::Op::ForwardDynamics)?)
                    .expect("one output");
            shaped(py, out, view.batched, view.rows, &[nq])
        })
    }

    /// Total energy `T + U`: a float for one state, an array `(rows,)` for a batch.
    fn energy<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qdot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guarded(|| {
            // The energy does not depend on the inputs.
            let states = States::read(&self.info.layout, q, qdot, None, false)?;
            let view = states.view()?;
            let [out] = <[Vec<f64>; 1]>::try_from(self.batch(py, view, batch::Op::Energy)?)
                .expect("one output");
            if view.batched {
                Ok(shaped(py, out, true, view.rows, &[])?.into_any())
            } else {
                Ok(PyFloat::new(py, out[0]).into_any())
            }
        })
    }

    /// Exact Jacobians of the forward dynamics (generated, not differenced): a dict of
    /// `qddot` `(…, nq)`, `q` = ∂q̈/∂q `(…, nq, nq)`, `qdot` = ∂q̈/∂q̇ `(…, nq, nq)` and
    /// `u` = ∂q̈/∂u `(…, nq, nu)`, entry `[i, j]` the derivative of q̈_i by the j-th variable.
    /// Ambient: only their action on tangent directions is intrinsic.
    #[pyo3(signature = (q, qdot, u=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qdot: &Bound<'py, PyAny>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let states = self.states(q, qdot, u)?;
            let view = states.view()?;
            let (nq, nu) = (self.info.layout.nq, self.info.layout.nu);
            let outs = self.batch(py, view, batch::Op::Jacobian)?;
            let shapes = [vec![nq], vec![nq, nq], vec![nq, nq], vec![nq, nu]];
            let d = PyDict::new(py);
            for ((key, shape), data) in ["qddot", "q", "qdot", "u"]
                .into_iter()
                .zip(shapes)
                .zip(outs)
            {
                d.set_item(key, shaped(py, data, view.batched, view.rows, &shape)?)?;
            }
            Ok(d)
        })
    }

    /// The exact linearization `δẋ = A δx + B δu` in local coordinates `x = (ξ, ξ̇)` of the
    /// chart centred at `at`: `"hanging"` (default), `"inverted"`, or a configuration `q`
    /// (1-D; then `qdot` and `u` may be given too, default zero) or a batch of them (2-D).
    /// Returns a dict of numpy arrays: `A`, `B`, `M` (local mass matrix), `K` (stiffness
    /// `−M ∂ξ̈/∂ξ`, at rest equilibria; `None` elsewhere), `q` (the point), `coords` (names of
    /// ξ), `eigenvalues` (of A, complex), `controllable` (Kalman rank test), `drift`.
    #[pyo3(signature = (at=None, qdot=None, u=None))]
    fn linearize<'py>(
        &self,
        py: Python<'py>,
        at: Option<&Bound<'py, PyAny>>,
        qdot: Option<&Bound<'py, PyAny>>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| analysis::linearize(self, py, at, qdot, u))
    }

    /// An LQR design at a rest equilibrium (`at`: `"inverted"` by default, `"hanging"`, or a
    /// configuration): weights `Q` on `x = (ξ, ξ̇)` (default identity) and `R` on `u` (default
    /// identity). Returns an `Lqr`: gain `K`, Riccati solution `S`, closed-loop eigenvalues;
    /// call it on states for `u = u* − K x`, or pass it to `simulate(controller=...)`.
    #[pyo3(signature = (Q=None, R=None, at=None))]
    #[allow(non_snake_case)]
    fn lqr(
        &self,
        py: Python<'_>,
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<analysis::Lqr> {
        guarded(|| analysis::Lqr::design(self, py, Q, R, at))
    }

    /// Fits the parameters to a recorded run: `t` (N,), `q` (N, nq) ambient or (N, links)
    /// link angles φ = atan2(q_2, q_1) on an all-S¹ model, `u` (N, nu) or (N,) the input held
    /// from each sample to the next. `known` parameters are set and held, `fit` names those to
    /// fit (default: all others); `window` and `order` set stage one's smoothing, `refine=False`
    /// stops after it. Returns the command line's fields as a dict: `estimates` (name →
    /// `value`, `std_error`, `stage_one`), `condition`, `rms`, `rms_equation`, `iterations`,
    /// `base_parameters`, `unidentifiable` and `params` (all parameters, for `with_params`).
    /// Bad names, bad data and too little excitation raise `ValueError`.
    #[pyo3(signature = (t, q, u, known=None, fit=None, window=21, order=3, refine=true))]
    #[allow(clippy::too_many_arguments)]
    fn identify<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        known: Option<&Bound<'py, PyDict>>,
        fit: Option<Vec<String>>,
        window: usize,
        order: usize,
        refine: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| identify::run(self, py, t, q, u, known, fit, (window, order), refine))
    }

    /// This model with the parameters given by keyword changed (the others kept), e.g.
    /// `m.with_params(**fit["params"])`; the constructor's checks.
    #[pyo3(signature = (**params))]
    fn with_params(&self, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let given = parameter_dict(params)?;
        let values = self.visit(SetParameters(given)).map_err(value_error)?;
        Ok(Model {
            info: self.info,
            values,
        })
    }

    /// furuta's digital swing-up controller for this model: the energy swing-up limited to
    /// `u_max` (in the input's units: V for a motor voltage, N m for a torque), the discrete LQR
    /// of the upright equilibrium at `rate` Hz, its catch region (checked on the nonlinear
    /// sampled loop) and the supervisor between them, with a one-sample `delay` and
    /// `encoder_counts` if asked. With encoders the state comes from `observer`: `"kalman"`
    /// (default: the extended Kalman filter of `Model.estimator`, process noise `q_noise`
    /// rad²/s³, default 1e-2) or `"difference"` (the filtered difference of the readings).
    /// Returns a `SwingUp`: call it as `c(q, qdot)` once per sample (from a loop driving any
    /// plant), or pass it to `simulate(controller=c)`. Raises `ValueError` for a limit or rate
    /// that is not positive, fewer than 4 counts, an unknown observer or a negative noise.
    #[pyo3(signature = (u_max, rate, delay=false, encoder_counts=None, observer="kalman", q_noise=None))]
    #[allow(clippy::too_many_arguments)]
    fn swing_up(
        &self,
        u_max: f64,
        rate: f64,
        delay: bool,
        encoder_counts: Option<u32>,
        observer: &str,
        q_noise: Option<f64>,
    ) -> PyResult<control::SwingUp> {
        let observer = control::ObserverSpec::parse(observer, q_noise)?;
        guarded(|| control::SwingUp::design(self, u_max, rate, delay, encoder_counts, observer))
    }

    /// Integrates from `(q0, qdot0)` with `integrator` (`"lgvi"`, `"rk4"` or `"dopri"`) for
    /// `steps` steps of `dt` or until `t_end`; `u` a constant input (default zero) or
    /// `controller` a feedback law (an `Lqr`, or a callable `f(t, q, qdot) -> u`, slower: it
    /// runs Python every step). Initial states within 1e-3 of the manifold are projected onto it
    /// (with a warning), farther ones refused, as on the command line. Returns a dict of numpy
    /// arrays `t`, `q`, `qdot`, `energy` (every `every`-th state, and the last) and the
    /// diagnostics.
    #[pyo3(signature = (q0, qdot0, dt, steps=None, t_end=None, integrator="lgvi", u=None, controller=None, every=1, tol=1e-10))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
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
    ) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let args = simulate::Args::read(
                self, py, q0, qdot0, dt, steps, t_end, integrator, u, controller, every, tol,
            )?;
            simulate::run(self, py, args)
        })
    }

    /// An extended Kalman filter on the manifold for this model's rig, sampled at `rate` Hz:
    /// an encoder of `encoder_counts` counts on every S¹ link (angle noise Δ²/12, Δ = 2π/N), a
    /// direction sensor of `direction_noise` rad on every S² link; process noise `q_noise`
    /// (spectral density of the generalized-acceleration noise, rad²/s³; one value, or one per
    /// link; default 1e-2); `initial_rate_std` (rad/s) the uncertainty of the starting rates
    /// (zero); `substeps` Runge–Kutta steps per sample. Returns an `Estimator`:
    /// `update(measurement, u) -> (q, qdot)` in a loop, `filter(measurements, inputs)` for a
    /// recording.
    #[pyo3(signature = (rate, encoder_counts, q_noise=None, direction_noise=0.01, initial_rate_std=1.0, substeps=1))]
    fn estimator(
        slf: &Bound<'_, Self>,
        rate: f64,
        encoder_counts: i64,
        q_noise: Option<&Bound<'_, PyAny>>,
        direction_noise: f64,
        initial_rate_std: f64,
        substeps: u32,
    ) -> PyResult<estimate::Estimator> {
        let counts = u32::try_from(encoder_counts).unwrap_or(0);
        let mut config = furuta::estimate::LinkFilter::new(rate, counts);
        if counts < 4 {
            return Err(value_error(format!(
                "encoder_counts = {encoder_counts}: an encoder needs at least 4 counts per revolution"
            )));
        }
        if let Some(q) = q_noise {
            let a = input::float_array(q, "q_noise")?;
            config.q_noise = a
                .as_slice()
                .map_err(|e| value_error(e.to_string()))?
                .to_vec();
        }
        config.direction_std = direction_noise;
        config.initial_rate_std = initial_rate_std;
        config.substeps = substeps;
        estimate::Estimator::new(slf.clone().unbind(), slf.get(), config)
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = self
            .info
            .parameters
            .iter()
            .zip(&self.values)
            .map(|(p, v)| format!("{}={v:?}", p.name))
            .collect();
        format!(
            "furuta.Model('{}', {})",
            self.info.layout.name,
            parts.join(", ")
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<Model>() {
            Ok(o) => {
                let o = o.get();
                o.info.layout.name == self.info.layout.name
                    && o.values
                        .iter()
                        .map(|v| v.to_bits())
                        .eq(self.values.iter().map(|v| v.to_bits()))
            }
            Err(_) => false,
        }
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.info.layout.name.hash(&mut h);
        for v in &self.values {
            v.to_bits().hash(&mut h);
        }
        h.finish()
    }

    /// Pickles by name and parameters: `furuta._restore(name, params)`.
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let restore = py.import("furuta")?.getattr("_restore")?;
        let args = PyTuple::new(
            py,
            [
                self.name().into_pyobject(py)?.into_any(),
                self.params(py)?.into_any(),
            ],
        )?;
        Ok((restore, args))
    }
}

/// The extension module.
#[pymodule]
fn _furuta(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(models, m)?)?;
    #[cfg(feature = "test-hooks")]
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_class::<Model>()?;
    m.add_class::<analysis::Lqr>()?;
    m.add_class::<control::SwingUp>()?;
    m.add_class::<estimate::Estimator>()?;
    m.add_function(wrap_pyfunction!(estimate::filtered_difference, m)?)?;
    m.add("IntegrationError", m.py().get_type::<IntegrationError>())?;
    Ok(())
}
