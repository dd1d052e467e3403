//! `Model.estimator`: the extended Kalman filter of `furuta::estimate` with one sensor per link
//! (an encoder on each S¹ link, a direction on each S² link), for a loop (`update`) or a whole
//! recording (`filter`); and the filtered-difference baseline.

use furuta::estimate::{link_filter, DynFilter, FilteredDifference, LinkFilter};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::Manifold;
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::input::{float_array, value_error};
use crate::Model;

/// An estimate `(q, qdot)` as two arrays.
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Builds the filter of a model from its first measurement.
struct Build<'a> {
    config: &'a LinkFilter,
    y0: &'a [f64],
}

impl Visitor for Build<'_> {
    type Output = Result<Box<dyn DynFilter>, String>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        model: M,
    ) -> Self::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        link_filter(model, self.config, self.y0)
            .ok_or_else(|| {
                format!("{name} has more than 4 degrees of freedom; the estimator takes up to 4")
            })?
            .map_err(|e| e.to_string())
    }
}

/// An extended Kalman filter on the manifold for a model's rig: an encoder of
/// `encoder_counts` counts on every S¹ link, a direction sensor on every S² link, sampled at
/// `rate` Hz. A measurement stacks, in chain order, the encoder angle `atan2(q_i2, q_i1)` of
/// each S¹ link (rad, any branch) and the measured direction (3 components) of each S² link.
#[pyclass(module = "furuta", name = "Estimator")]
pub struct Estimator {
    model: Py<Model>,
    config: LinkFilter,
    filter: Option<Box<dyn DynFilter>>,
    ny: usize,
    nu: usize,
}

impl Estimator {
    /// The estimator of `model` (checked settings).
    pub fn new(model: Py<Model>, m: &Model, config: LinkFilter) -> PyResult<Self> {
        let layout = m.layout();
        let ny = layout
            .manifolds
            .iter()
            .map(|l| if *l == Manifold::S1 { 1 } else { 3 })
            .sum();
        if !(config.rate.is_finite() && config.rate > 0.0) {
            return Err(value_error(format!(
                "rate = {}: the sample rate must be positive and finite",
                config.rate
            )));
        }
        if config.encoder_counts < 4 {
            return Err(value_error(format!(
                "encoder_counts = {}: an encoder needs at least 4 counts per revolution",
                config.encoder_counts
            )));
        }
        let links = layout.manifolds.len();
        if config.q_noise.len() != 1 && config.q_noise.len() != links {
            return Err(value_error(format!(
                "q_noise has {} values; give one, or one per link ({links})",
                config.q_noise.len()
            )));
        }
        for (what, v) in config.q_noise.iter().map(|v| ("q_noise", *v)).chain([
            ("direction_noise", config.direction_std),
            ("initial_rate_std", config.initial_rate_std),
        ]) {
            let positive = what != "q_noise";
            if !v.is_finite() || v < 0.0 || (positive && v == 0.0) {
                return Err(value_error(format!(
                    "{what} = {v}: must be finite and {}",
                    if positive { "positive" } else { "non-negative" }
                )));
            }
        }
        if config.substeps == 0 {
            return Err(value_error("substeps = 0: give at least 1"));
        }
        let nu = layout.nu;
        Ok(Estimator {
            model,
            config,
            filter: None,
            ny,
            nu,
        })
    }

    fn vector(&self, obj: &Bound<'_, PyAny>, what: &str, len: usize) -> PyResult<Vec<f64>> {
        let a = float_array(obj, what)?;
        let v = a
            .as_slice()
            .map_err(|e| value_error(e.to_string()))?
            .to_vec();
        if a.ndim() != 1 || v.len() != len {
            return Err(value_error(format!(
                "{what} must have {len} values (shape ({len},)), not shape {:?}",
                a.shape()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(value_error(format!("{what}[{i}] is not finite")));
        }
        Ok(v)
    }

    fn step(&mut self, py: Python<'_>, y: &[f64], u: Option<&[f64]>) -> PyResult<()> {
        match &mut self.filter {
            Some(f) => f
                .step(y, u)
                .map(|_| ())
                .map_err(|e| value_error(e.to_string())),
            None => {
                let m = self.model.bind(py).get();
                let f = m
                    .visit(Build {
                        config: &self.config,
                        y0: y,
                    })
                    .map_err(value_error)?;
                self.filter = Some(f);
                self.filter.as_mut().map_or(Ok(()), |f| {
                    f.step(y, None)
                        .map(|_| ())
                        .map_err(|e| value_error(e.to_string()))
                })
            }
        }
    }

    fn matrix(
        &self,
        obj: &Bound<'_, PyAny>,
        what: &str,
        width: usize,
    ) -> PyResult<(usize, Vec<f64>)> {
        let a = float_array(obj, what)?;
        let shape = a.shape().to_vec();
        let ok = match shape.as_slice() {
            [_, w] => *w == width,
            [_] => width == 1,
            _ => false,
        };
        if !ok {
            return Err(value_error(format!(
                "{what} must have {width} columns (shape (n, {width})), not shape {shape:?}"
            )));
        }
        let v = a
            .as_slice()
            .map_err(|e| value_error(e.to_string()))?
            .to_vec();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(value_error(format!(
                "{what} has a non-finite value at row {}",
                i / width.max(1)
            )));
        }
        Ok((shape[0], v))
    }
}

#[pymethods]
impl Estimator {
    /// Takes the measurement of one sample and the input `u` applied since the previous sample
    /// (ignored at the first sample, which only corrects the start); returns the estimate
    /// `(q, qdot)`. The first call starts the filter at the configuration it reads, at rest.
    #[pyo3(signature = (measurement, u=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        measurement: &Bound<'py, PyAny>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Pair<'py>> {
        let y = self.vector(measurement, "measurement", self.ny)?;
        let u = match u {
            Some(u) => self.vector(u, "u", self.nu)?,
            None if self.nu == 0 || self.filter.is_none() => vec![0.0; self.nu],
            None => {
                return Err(value_error(format!(
                    "u: give the {} inputs applied since the previous sample",
                    self.nu
                )))
            }
        };
        let started = self.filter.is_some();
        self.step(py, &y, started.then_some(u.as_slice()))?;
        let f = self
            .filter
            .as_ref()
            .ok_or_else(|| value_error("the filter did not start"))?;
        Ok((
            PyArray1::from_vec(py, f.q()),
            PyArray1::from_vec(py, f.qd()),
        ))
    }

    /// Filters a whole recording with a fresh filter: `measurements` of shape `(n, ny)`,
    /// `inputs` of shape `(n, nu)` where row `k` is the input applied from sample `k` to
    /// `k + 1` (the last row is not used). Returns a dict of arrays: `q`, `qdot` (`(n, nq)`),
    /// `std` (`(n, 2·dof)`, the standard deviation of each local coordinate `(δξ, δξ̇)`) and
    /// `nis` (`(n,)`, the normalized innovation squared). The loop state of `update` is left
    /// as it was.
    fn filter<'py>(
        &mut self,
        py: Python<'py>,
        measurements: &Bound<'py, PyAny>,
        inputs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (n, y) = self.matrix(measurements, "measurements", self.ny)?;
        let (nu_rows, u) = if self.nu == 0 {
            (n, Vec::new())
        } else {
            self.matrix(inputs, "inputs", self.nu)?
        };
        if nu_rows != n {
            return Err(value_error(format!(
                "inputs has {nu_rows} rows, measurements {n}"
            )));
        }
        if n == 0 {
            return Err(value_error("measurements has no rows"));
        }
        let (ny, nuw) = (self.ny, self.nu);
        let m = self.model.bind(py).get();
        let mut f = m
            .visit(Build {
                config: &self.config,
                y0: &y[..ny],
            })
            .map_err(value_error)?;
        let out = py.detach(|| -> Result<_, String> {
            let (mut q, mut qd, mut sd, mut nis) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::with_capacity(n));
            for k in 0..n {
                let prev = (k > 0).then(|| &u[(k - 1) * nuw..k * nuw]);
                let r = f
                    .step(&y[k * ny..(k + 1) * ny], prev)
                    .map_err(|e| format!("row {k}: {e}"))?;
                nis.push(r);
                q.extend(f.q());
                qd.extend(f.qd());
                sd.extend(f.std_dev());
            }
            Ok((q, qd, sd, nis))
        });
        let (q, qd, sd, nis) = out.map_err(value_error)?;
        let d = PyDict::new(py);
        let nq = q.len() / n;
        let nx = sd.len() / n;
        d.set_item("q", PyArray1::from_vec(py, q).reshape([n, nq])?)?;
        d.set_item("qdot", PyArray1::from_vec(py, qd).reshape([n, nq])?)?;
        d.set_item("std", PyArray1::from_vec(py, sd).reshape([n, nx])?)?;
        d.set_item("nis", PyArray1::from_vec(py, nis))?;
        Ok(d)
    }

    /// Forgets the loop state: the next `update` starts the filter again.
    fn reset(&mut self) {
        self.filter = None;
    }

    /// The standard deviation of each local coordinate of the current estimate, `(δξ, δξ̇)`
    /// (`None` before the first update).
    #[getter]
    fn std<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.filter
            .as_ref()
            .map(|f| PyArray1::from_vec(py, f.std_dev()))
    }

    /// The number of measured components per sample.
    #[getter]
    fn measured(&self) -> usize {
        self.ny
    }
}

/// The lab baseline: the first-order filtered difference of each column of `angles`
/// (`(n, k)` or `(n,)`, rad, sampled at `rate` Hz) with cutoff `cutoff` Hz,
/// `ω_k = α ω_{k−1} + (1 − α)(θ_k − θ_{k−1})/h`, `α = exp(−2π f_c h)`, differences wrapped
/// into `(−π, π]`; the first row is 0. Returns the rates, shaped like `angles`.
#[pyfunction]
pub fn filtered_difference<'py>(
    py: Python<'py>,
    angles: &Bound<'py, PyAny>,
    rate: f64,
    cutoff: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let a = float_array(angles, "angles")?;
    let shape = a.shape().to_vec();
    let (n, k) = match shape.as_slice() {
        [n] => (*n, 1),
        [n, k] => (*n, *k),
        _ => {
            return Err(value_error(format!(
                "angles must be 1-D or 2-D, not shape {shape:?}"
            )))
        }
    };
    let v = a
        .as_slice()
        .map_err(|e| value_error(e.to_string()))?
        .to_vec();
    let base =
        FilteredDifference::<1>::new(rate, cutoff).map_err(|e| value_error(e.to_string()))?;
    let mut filters = vec![base; k];
    let mut out = vec![0.0; n * k];
    for r in 0..n {
        for (c, f) in filters.iter_mut().enumerate() {
            out[r * k + c] = f.update(&SVector::from([v[r * k + c]]))[0];
        }
    }
    let arr = PyArray1::from_vec(py, out);
    Ok(if shape.len() == 1 {
        arr.into_any()
    } else {
        arr.reshape([n, k])?.into_any()
    })
}
