//! Arguments from Python: arrays of float64 (converted from other real dtypes), one state or a
//! batch, with the checks and messages of the command line.

use numpy::prelude::*;
use numpy::{PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use furuta::state::given::{self as state, Link};

/// Tolerance of the fast path of [`check_state`], per link: the library's bound on `||q_i| − 1|`
/// and its tangency bound at unit speed.
pub const TOLERANCE: f64 = furuta::state::UNIT_TOLERANCE;

/// A `ValueError`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `obj` as a C-contiguous float64 array. Integer and float dtypes are converted; booleans,
/// complex numbers, strings and objects are refused.
pub fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = obj.py();
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        let view = a.readonly();
        // `as_slice` also accepts Fortran order; the rows must be C-ordered.
        if a.is_c_contiguous() && view.as_slice().is_ok() {
            return Ok(view);
        }
    }
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| value_error(format!("{what} is not an array of numbers: {e}")))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(value_error(format!(
            "{what} has dtype {dtype}; give real numbers (float64, or integers or other floats, \
             which are converted)"
        )));
    }
    // C order and aligned (arrays unpickled from a buffer may be misaligned).
    let f64_type = np.getattr("float64")?;
    let converted = np.call_method1("require", (arr, f64_type, "CA"))?;
    Ok(converted.cast::<PyArrayDyn<f64>>()?.readonly())
}

/// One state (1-D arrays) or a batch (2-D, one state a row) of `q`, `q̇` and `u`.
pub struct States<'py> {
    /// Whether the arguments were 2-D.
    pub batched: bool,
    /// Rows (1 for a single state).
    pub rows: usize,
    q: PyReadonlyArrayDyn<'py, f64>,
    qd: PyReadonlyArrayDyn<'py, f64>,
    /// `None`: no input (the model has none).
    u: Option<PyReadonlyArrayDyn<'py, f64>>,
    /// Whether one `u` row applies to every state of a batch.
    u_broadcast: bool,
}

/// Rows and columns of a 1-D or 2-D array; an error for other dimensions.
fn rows_cols(a: &PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<(bool, usize, usize)> {
    let shape = a.shape();
    match shape.len() {
        1 => Ok((false, 1, shape[0])),
        2 => Ok((true, shape[0], shape[1])),
        n => Err(value_error(format!(
            "{what} has {n} dimensions (shape {shape:?}); give one state as a 1-D array or a batch \
             as a 2-D array, one state a row"
        ))),
    }
}

/// What a model's layout needs, for the checks.
#[derive(Clone, Copy)]
pub struct Layout {
    /// The model's name.
    pub name: &'static str,
    /// Ambient coordinates.
    pub nq: usize,
    /// Inputs.
    pub nu: usize,
    /// Manifolds of the links.
    pub manifolds: &'static [furuta::Manifold],
    /// Torque names.
    pub torques: &'static [&'static str],
}

impl<'py> States<'py> {
    /// Reads `q`, `qdot` and `u` and checks their shapes against the model's layout; `u` is
    /// required when the model has inputs and `needs_input`.
    pub fn read(
        layout: &Layout,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        u: Option<&Bound<'py, PyAny>>,
        needs_input: bool,
    ) -> PyResult<Self> {
        let q = float_array(q, "q")?;
        let qd = float_array(qd, "qdot")?;
        let (qb, qr, qc) = rows_cols(&q, "q")?;
        let (db, dr, dc) = rows_cols(&qd, "qdot")?;
        if qb != db || qr != dr {
            return Err(value_error(format!(
                "q has shape {:?} and qdot {:?}: give both as one state (1-D) or both as a batch \
                 (2-D) with the same number of rows",
                q.shape(),
                qd.shape()
            )));
        }
        let zeros = vec![0.0; qc.max(dc)];
        state::check_len("q", &zeros[..qc], layout.nq, layout.name, layout.manifolds)
            .map_err(value_error)?;
        state::check_len(
            "qdot",
            &zeros[..dc],
            layout.nq,
            layout.name,
            layout.manifolds,
        )
        .map_err(value_error)?;
        let phrase = state::torques_phrase(layout.torques);
        let (u, u_broadcast) = match u {
            None if layout.nu == 0 || !needs_input => (None, false),
            None => {
                return Err(value_error(format!(
                    "u is missing: {} has {phrase}; give u=[...]",
                    layout.name
                )))
            }
            Some(u) => {
                let u = float_array(u, "u")?;
                let (ub, ur, uc) = rows_cols(&u, "u")?;
                if uc != layout.nu {
                    return Err(value_error(format!(
                        "u has {uc} components, {} has {phrase}",
                        layout.name
                    )));
                }
                if ub && !qb {
                    return Err(value_error(format!(
                        "u is a batch (shape {:?}) but q is one state",
                        u.shape()
                    )));
                }
                if ub && ur != qr {
                    return Err(value_error(format!(
                        "u has {ur} rows and q {qr}: give one u per state, or one u for all"
                    )));
                }
                (Some(u), qb && !ub)
            }
        };
        Ok(States {
            batched: qb,
            rows: qr,
            q,
            qd,
            u,
            u_broadcast,
        })
    }

    /// The borrowed data, for work without the GIL.
    pub fn view(&self) -> PyResult<View<'_>> {
        fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> PyResult<&'a [f64]> {
            a.as_slice()
                .map_err(|e| value_error(format!("array is not contiguous: {e}")))
        }
        Ok(View {
            batched: self.batched,
            rows: self.rows,
            q: slice(&self.q)?,
            qd: slice(&self.qd)?,
            u: match &self.u {
                Some(u) => slice(u)?,
                None => &[],
            },
            u_broadcast: self.u_broadcast,
        })
    }
}

/// The data of [`States`], row by row.
#[derive(Clone, Copy)]
pub struct View<'a> {
    /// Whether the arguments were 2-D.
    pub batched: bool,
    /// Rows.
    pub rows: usize,
    /// `q`, row-major.
    pub q: &'a [f64],
    /// `q̇`, row-major.
    pub qd: &'a [f64],
    /// `u`, row-major (one row when broadcast, empty without inputs).
    pub u: &'a [f64],
    /// Whether one `u` row applies to every state.
    pub u_broadcast: bool,
}

impl<'a> View<'a> {
    /// Row `i`: `(q, q̇, u)` (`u` empty for a model without inputs).
    pub fn row(&self, i: usize, nq: usize, nu: usize) -> (&'a [f64], &'a [f64], &'a [f64]) {
        let q = &self.q[i * nq..(i + 1) * nq];
        let qd = &self.qd[i * nq..(i + 1) * nq];
        let u = if nu == 0 {
            &self.u[..0]
        } else if self.u_broadcast {
            &self.u[..nu]
        } else {
            &self.u[i * nu..(i + 1) * nu]
        };
        (q, qd, u)
    }

    /// `"row 3: "` for a batch, nothing for one state.
    pub fn prefix(&self, i: usize) -> String {
        if self.batched {
            format!("row {i}: ")
        } else {
            String::new()
        }
    }
}

/// `what[i] = x is not finite` for the first non-finite component.
pub fn check_finite(what: &str, v: &[f64]) -> Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!("{what}[{i}] = {} is not finite", v[i])),
        None => Ok(()),
    }
}

/// True when `x · 0` is zero for every component, i.e. all are finite (NaN and ±∞ give NaN).
#[inline]
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(0.0, |acc, x| acc + x * 0.0) == 0.0
}

/// A sufficient test for [`check_state`] without square roots or messages: every component
/// finite, `|q_i|² − 1| ≤ tol` (which implies `||q_i| − 1| ≤ tol / (1 + |q_i|) < tol`) and
/// `|q_iᵀ q̇_i| ≤ tol` (which implies the library's relative rule, `≤ tol · max(1, |q̇_i|)`).
/// When it fails, the full check decides (and words the error).
#[inline]
fn surely_valid(links: &[Link], q: &[f64], qd: &[f64], u: &[f64]) -> bool {
    if !(all_finite(q) && all_finite(qd) && all_finite(u)) {
        return false;
    }
    links.iter().all(|link| {
        let (qi, qdi) = (link.of(q), link.of(qd));
        let n2: f64 = qi.iter().map(|x| x * x).sum();
        let d: f64 = qi.iter().zip(qdi).map(|(x, y)| x * y).sum();
        (n2 - 1.0).abs() <= TOLERANCE && d.abs() <= TOLERANCE
    })
}

/// The command line's checks of one state: finite, unit links, tangent velocities, finite
/// inputs.
#[inline]
pub fn check_state(links: &[Link], q: &[f64], qd: &[f64], u: &[f64]) -> Result<(), String> {
    if surely_valid(links, q, qd, u) {
        return Ok(());
    }
    check_finite("q", q)?;
    check_finite("qdot", qd)?;
    check_finite("u", u)?;
    state::check_unit("q", q, links)?;
    state::check_tangent("qdot", q, qd, links)
}
