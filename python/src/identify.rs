//! `Model.identify`: the two-stage fit of `furuta::identify` on numpy arrays.

use furuta::identify::{identify, Estimate, Options, Recording, Smoothing};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::{Manifold, Regressor, WithScalar};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::input::{float_array, value_error};
use crate::{detached, Model};

/// What a fit returns, before it becomes a dict.
struct Report {
    estimates: Vec<Estimate>,
    condition: f64,
    rms: f64,
    rms_equation: f64,
    base: Vec<(String, f64)>,
    unidentifiable: Vec<String>,
    iterations: usize,
    params: Vec<(String, f64)>,
}

/// The fit, run on the model's type.
struct Job<'a> {
    t: &'a [f64],
    q: &'a [f64],
    u: &'a [f64],
    options: Options,
}

impl Visitor for Job<'_> {
    type Output = Result<Report, String>;
    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, m: M) -> Self::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64>
            + WithScalar<NQ, NU>
            + Regressor<NQ, NU>
            + Send
            + Sync,
    {
        let n = self.t.len();
        let s1 = M::MANIFOLDS.iter().all(|x| *x == Manifold::S1);
        let width = self.q.len() / n.max(1);
        let angles = s1 && width == M::MANIFOLDS.len() && width != NQ;
        if width * n != self.q.len() || (width != NQ && !angles) {
            return Err(format!(
                "q has {} values for {n} times; give one row of {NQ} ambient components per time{}",
                self.q.len(),
                if s1 {
                    format!(" (or {} link angles)", M::MANIFOLDS.len())
                } else {
                    String::new()
                }
            ));
        }
        if self.u.len() != n * NU {
            return Err(format!(
                "u has {} values for {n} times; give {NU} per time",
                self.u.len()
            ));
        }
        let mut rec = Recording::<NQ, NU>::default();
        for k in 0..n {
            let row = &self.q[k * width..(k + 1) * width];
            let q: Vec<f64> = if angles {
                row.iter().flat_map(|a| [a.cos(), a.sin()]).collect()
            } else {
                row.to_vec()
            };
            rec.push(
                self.t[k],
                SVector::from_column_slice(&q),
                SVector::from_column_slice(&self.u[k * NU..(k + 1) * NU]),
            );
        }
        let fit = identify(&m, &rec, &self.options).map_err(|e| e.to_string())?;
        Ok(Report {
            estimates: fit.estimates,
            condition: fit.condition,
            rms: fit.rms,
            rms_equation: fit.rms_equation,
            base: fit.base.into_iter().map(|(b, v)| (b.name, v)).collect(),
            unidentifiable: fit.unidentifiable,
            iterations: fit.iterations,
            params: M::PARAMETERS
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (
                        p.name.to_string(),
                        fit.model.parameter(i).unwrap_or(f64::NAN),
                    )
                })
                .collect(),
        })
    }
}

/// A flat float64 copy of an array argument.
fn values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let a = float_array(obj, what)?;
    Ok(a.as_slice()?.to_vec())
}

/// `Model.identify(t, q, u, known, fit, window, order, refine)`.
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    model: &Model,
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    known: Option<&Bound<'py, PyDict>>,
    fit: Option<Vec<String>>,
    smoothing: (usize, usize),
    refine: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, q, u) = (values(t, "t")?, values(q, "q")?, values(u, "u")?);
    let options = Options {
        known: super::parameter_dict(known)?,
        fit,
        smoothing: Smoothing {
            window: smoothing.0,
            order: smoothing.1,
        },
        refine,
        ..Options::default()
    };
    let job = Job {
        t: &t,
        q: &q,
        u: &u,
        options,
    };
    let report = detached(py, || model.visit(job))?.map_err(value_error)?;
    to_dict(py, report)
}

/// The report as the command line's JSON object, a dict.
fn to_dict(py: Python<'_>, r: Report) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let est = PyDict::new(py);
    for e in &r.estimates {
        let x = PyDict::new(py);
        x.set_item("value", e.value)?;
        x.set_item("std_error", e.std_error)?;
        x.set_item("stage_one", e.stage_one)?;
        est.set_item(&e.name, x)?;
    }
    d.set_item("estimates", est)?;
    d.set_item("condition", r.condition)?;
    d.set_item("rms", r.rms)?;
    d.set_item("rms_equation", r.rms_equation)?;
    d.set_item("iterations", r.iterations)?;
    let base = PyList::empty(py);
    for (n, v) in &r.base {
        let x = PyDict::new(py);
        x.set_item("name", n)?;
        x.set_item("value", *v)?;
        base.append(x)?;
    }
    d.set_item("base_parameters", base)?;
    d.set_item("unidentifiable", r.unidentifiable)?;
    let params = PyDict::new(py);
    for (n, v) in &r.params {
        params.set_item(n, *v)?;
    }
    d.set_item("params", params)?;
    Ok(d)
}
