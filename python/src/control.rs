//! `Model.swing_up`: furuta's digital swing-up controller as a Python callable that keeps its
//! state between calls (the supervisor's mode, the held input, the velocity estimate).

use std::sync::Mutex;

use furuta::control::{
    digital_swing_up, feasibility, tilted_hanging, Controller, DigitalDesign, Observer, Sensing,
};
use furuta::estimate::DEFAULT_Q_NOISE;
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::input::{float_array, value_error};
use crate::Model;

/// What rebuilds the controller on the model's type (natively, for `Model.simulate`).
#[derive(Clone, Debug)]
pub struct SwingUpSpec {
    /// The model's name.
    pub model: &'static str,
    /// Its parameter values at the design.
    pub values: Vec<f64>,
    /// The input limit (one for every input).
    pub u_max: f64,
    /// The sample rate [Hz].
    pub rate: f64,
    /// A one-sample delay.
    pub delay: bool,
    /// Encoder counts per revolution, if the controller reads encoders.
    pub counts: Option<u32>,
    /// How the state is estimated from the encoders.
    pub observer: ObserverSpec,
}

/// `Model.swing_up(observer=…, q_noise=…)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObserverSpec {
    /// The extended Kalman filter with this process noise [rad²/s³].
    Kalman(f64),
    /// The filtered difference at a quarter of the Nyquist frequency.
    Difference,
}

impl ObserverSpec {
    /// Checks the arguments.
    pub fn parse(name: &str, q_noise: Option<f64>) -> PyResult<Self> {
        match (name, q_noise) {
            ("kalman", q) => {
                let q = q.unwrap_or(DEFAULT_Q_NOISE);
                if !(q.is_finite() && q >= 0.0) {
                    return Err(value_error(format!(
                        "q_noise = {q}: the process noise density must be finite and >= 0 [rad²/s³]"
                    )));
                }
                Ok(ObserverSpec::Kalman(q))
            }
            ("difference", None) => Ok(ObserverSpec::Difference),
            ("difference", Some(_)) => Err(value_error(
                "q_noise is the Kalman filter's; observer=\"difference\" takes none",
            )),
            (other, _) => Err(value_error(format!(
                "observer = {other:?}: give \"kalman\" or \"difference\""
            ))),
        }
    }

    fn observer(self, period: f64) -> Observer {
        match self {
            ObserverSpec::Kalman(q_noise) => Observer::Kalman { q_noise },
            ObserverSpec::Difference => Observer::default_difference(period),
        }
    }
}

impl SwingUpSpec {
    /// The design, with `measured` sensing (the configuration given is already a reading)
    /// when the controller reads encoders and is called from outside furuta.
    fn design<const NU: usize>(&self, measured: bool) -> DigitalDesign<NU> {
        let period = 1.0 / self.rate;
        let observer = self.observer.observer(period);
        let sensing = match (self.counts, measured) {
            (None, _) => Sensing::Exact,
            (Some(counts), true) => Sensing::Measured { counts, observer },
            (Some(counts), false) => Sensing::Encoders { counts, observer },
        };
        DigitalDesign {
            u_max: SVector::from_element(self.u_max),
            period,
            delay: self.delay,
            sensing,
            q: None,
            r: None,
        }
    }

    /// The controller on `model`'s type, simulating the encoders (for furuta's own runs).
    pub fn build<M, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
    ) -> Result<furuta::control::DigitalSwingUp<M, NQ, NU>, String>
    where
        M: furuta::Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let mut m = model.clone();
        for (i, v) in self.values.iter().enumerate() {
            m.set_parameter(i, *v);
        }
        digital_swing_up(&m, &self.design(false))
            .map(|(c, _)| c)
            .map_err(|e| e.to_string())
    }
}

/// One call of the controller: `(q, q̇)` to `u`, whether it balances now and its mode switches
/// so far, or why not.
type Step = Box<dyn FnMut(&[f64], &[f64]) -> Result<(Vec<f64>, bool, usize), String> + Send>;

/// What the design reports.
struct Built {
    step: Step,
    level: f64,
    unsaturated: f64,
    feasible: bool,
    peak_gap: f64,
}

/// Builds the controller for calls from outside furuta.
struct Build<'a>(&'a SwingUpSpec);

impl Visitor for Build<'_> {
    type Output = Result<Built, String>;
    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, m: M) -> Self::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64> + furuta::WithScalar<NQ, NU> + Send + Sync + 'static,
    {
        let spec = self.0;
        let (c, region) =
            digital_swing_up(&m, &spec.design::<NU>(true)).map_err(|e| e.to_string())?;
        // Feasibility from hanging with a small tilt (see `furuta::control::feasibility`).
        let up = furuta::analysis::Equilibrium::inverted(&m).map_err(|e| e.to_string())?;
        let s0 = tilted_hanging(&m, 0.05).map_err(|e| e.to_string())?;
        let f = feasibility(&m, &up.q, &s0, SVector::from_element(spec.u_max))
            .map_err(|e| e.to_string())?;
        let period = 1.0 / spec.rate;
        let mut k = 0u64;
        let step: Step = Box::new(move |q: &[f64], qd: &[f64]| {
            if q.len() != NQ || qd.len() != NQ {
                return Err(format!("q and qdot must have {NQ} components"));
            }
            let q = SVector::<f64, NQ>::from_column_slice(q);
            let qd = SVector::<f64, NQ>::from_column_slice(qd);
            let u = c.control(k as f64 * period, &q, &qd);
            k += 1;
            let balancing = c.inner.mode() == furuta::control::Mode::Balance;
            Ok((u.as_slice().to_vec(), balancing, c.inner.switches()))
        });
        Ok(Built {
            step,
            level: region.level,
            unsaturated: region.unsaturated,
            feasible: f.reachable(),
            peak_gap: f.shortfall(),
        })
    }
}

/// furuta's digital swing-up controller (`Model.swing_up`): call it once per sample as
/// `c(q, qdot)` for the input `u` to hold until the next sample; or pass it to
/// `Model.simulate(controller=c)`, which runs the same design natively at its rate.
#[pyclass(module = "furuta", name = "SwingUp", frozen)]
pub struct SwingUp {
    /// The design.
    pub spec: SwingUpSpec,
    step: Mutex<Option<Step>>,
    /// Balancing at the last call, and the switches so far.
    status: Mutex<(bool, usize)>,
    level: f64,
    unsaturated: f64,
    feasible: bool,
    peak_gap: f64,
    nq: usize,
}

impl SwingUp {
    /// Designs on `model`.
    pub fn design(
        model: &Model,
        u_max: f64,
        rate: f64,
        delay: bool,
        encoder_counts: Option<u32>,
        observer: ObserverSpec,
    ) -> PyResult<Self> {
        if !(u_max.is_finite() && u_max > 0.0) {
            return Err(value_error(format!(
                "u_max = {u_max}: the input limit must be positive and finite"
            )));
        }
        if !(rate.is_finite() && rate > 0.0) {
            return Err(value_error(format!(
                "rate = {rate}: the sample rate must be positive and finite [Hz]"
            )));
        }
        if let Some(n) = encoder_counts {
            if n < 4 {
                return Err(value_error(format!(
                    "encoder_counts = {n}: an encoder has at least 4 counts per revolution"
                )));
            }
        }
        let spec = SwingUpSpec {
            model: model.layout().name,
            values: model.values().to_vec(),
            u_max,
            rate,
            delay,
            counts: encoder_counts,
            observer,
        };
        let built = model.visit(Build(&spec)).map_err(value_error)?;
        Ok(SwingUp {
            spec,
            step: Mutex::new(Some(built.step)),
            status: Mutex::new((false, 0)),
            level: built.level,
            unsaturated: built.unsaturated,
            feasible: built.feasible,
            peak_gap: built.peak_gap,
            nq: model.layout().nq,
        })
    }
}

#[pymethods]
impl SwingUp {
    /// The input for the state `(q, qdot)` at this sample (1-D arrays); the controller keeps
    /// its mode, held input and estimate between calls, each call one sample. With
    /// `encoder_counts`, `q` is the encoders' reading (e.g. a rig's) and `qdot` may be omitted:
    /// the velocities are estimated from the readings.
    #[pyo3(signature = (q, qdot=None))]
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qdot: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = float_array(q, "q")?;
        let q = q
            .as_slice()
            .map_err(|e| value_error(e.to_string()))?
            .to_vec();
        let qd =
            match qdot {
                Some(v) => {
                    let a = float_array(v, "qdot")?;
                    a.as_slice()
                        .map_err(|e| value_error(e.to_string()))?
                        .to_vec()
                }
                None if self.spec.counts.is_some() => vec![0.0; q.len()],
                None => return Err(value_error(
                    "qdot is needed: the controller reads exact states (give encoder_counts to \
                     estimate the velocities from readings)",
                )),
            };
        if q.len() != self.nq || qd.len() != self.nq {
            return Err(value_error(format!(
                "q and qdot must have {} components, got {} and {}",
                self.nq,
                q.len(),
                qd.len()
            )));
        }
        if q.iter().chain(&qd).any(|x| !x.is_finite()) {
            return Err(value_error("q and qdot must be finite"));
        }
        let mut guard = self
            .step
            .lock()
            .map_err(|_| value_error("the controller failed"))?;
        let step = guard
            .as_mut()
            .ok_or_else(|| value_error("the controller failed"))?;
        let (u, balancing, switches) = step(&q, &qd).map_err(value_error)?;
        if let Ok(mut st) = self.status.lock() {
            *st = (balancing, switches);
        }
        Ok(PyArray1::from_vec(py, u))
    }

    /// Starts a new run (forgets the mode, the held input and the estimate).
    fn reset(&self) -> PyResult<()> {
        let model = Model::from_values(self.spec.model, self.spec.values.clone())?;
        let built = model.visit(Build(&self.spec)).map_err(value_error)?;
        *self
            .step
            .lock()
            .map_err(|_| value_error("the controller failed"))? = Some(built.step);
        if let Ok(mut st) = self.status.lock() {
            *st = (false, 0);
        }
        Ok(())
    }

    /// `"balance"` when the LQR held the pendulum at the last call, else `"swing-up"`.
    #[getter]
    fn mode(&self) -> &'static str {
        match self.status.lock().map(|s| s.0) {
            Ok(true) => "balance",
            _ => "swing-up",
        }
    }

    /// Mode switches since the start of the run.
    #[getter]
    fn switches(&self) -> usize {
        self.status.lock().map_or(0, |s| s.1)
    }

    /// The catch level `c` of `xᵀSx ≤ c` (checked on the nonlinear sampled loop).
    #[getter]
    fn catch_level(&self) -> f64 {
        self.level
    }

    /// `c*`: the largest level on which the LQR's input stays within the limit.
    #[getter]
    fn unsaturated_level(&self) -> f64 {
        self.unsaturated
    }

    /// Whether the most energetic pumping reaches the upright energy at this limit.
    #[getter]
    fn feasible(&self) -> bool {
        self.feasible
    }

    /// `E* − E_peak` of the most energetic pumping at this limit [J] (negative when feasible).
    #[getter]
    fn energy_shortfall(&self) -> f64 {
        self.peak_gap
    }

    /// The sample rate [Hz].
    #[getter]
    fn rate(&self) -> f64 {
        self.spec.rate
    }

    /// The input limit.
    #[getter]
    fn u_max(&self) -> f64 {
        self.spec.u_max
    }

    fn __repr__(&self) -> String {
        format!(
            "SwingUp(model={:?}, u_max={}, rate={}, delay={}, encoder_counts={:?}, observer={}, catch_level={:.4e})",
            self.spec.model,
            self.spec.u_max,
            self.spec.rate,
            self.spec.delay,
            self.spec.counts,
            match self.spec.observer {
                ObserverSpec::Kalman(q) => format!("kalman(q_noise={q})"),
                ObserverSpec::Difference => "difference".to_string(),
            },
            self.level
        )
    }
}
