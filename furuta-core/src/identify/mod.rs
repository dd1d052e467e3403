//! Identification of a model's parameters from a recorded run.
//!
//! The equations of motion are linear in products of the parameters
//! ([`Regressor`]: `Y(q, q̇, q̈, u) · π(p)` is the tangential residual). [`identify`] fits the
//! parameters named free to a recording of `t`, `q` and `u` in two stages:
//!
//! 1. **Equation error.** `q̇` and `q̈` come from zero-phase smoothing of the angles
//!    ([`Smoothing`]: a local cubic fitted by least squares to 21 samples centred on each
//!    instant, Savitzky–Golay). The regressors of the interior samples are stacked and reduced to
//!    their `R` factor, and `‖Y π(θ)‖` is minimised over the free parameters `θ` by
//!    Gauss–Newton (exact derivatives of the products, [`Regressor::EXPONENTS`]). The known
//!    products carry the scale: with every product free, `Y π = 0` is homogeneous and all
//!    terms scale together.
//! 2. **Output error.** The model is simulated from the recording's initial state with its
//!    inputs held between samples (RK4 on the ambient coordinates, projected after each step,
//!    steps of at most 1 ms), and the squared angle error over all samples is minimised by
//!    Levenberg–Marquardt over `θ`, the initial angle and rate of every S¹ link and a constant
//!    offset of its measured angle (an encoder's zero; dropped where it cannot be told from
//!    the initial angle, as for an arm turning about the vertical). The Jacobian is exact:
//!    dual numbers (`num-dual`) carried through the integrator, eight directions per run.
//!
//! Equation error alone is biased by the derivatives of quantized angles; the output-error fit
//! reaches the quantization floor. See docs/identification.md.
//!
//! ```
//! use furuta_core::identify::{identify, Options, Recording};
//! use furuta_core::integrate::{FixedStep, Rk4};
//! use furuta_core::nalgebra::{SVector, Vector4};
//! use furuta_core::state::State;
//! furuta_core::pendulum! {
//!     /// A pendulum on a turning arm, with friction.
//!     pub model Arm {
//!         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25,
//!                      b: damping = 0.01, g: real = 9.81 }
//!         links { q1: S1, q2: S1 }
//!         masses {
//!             a: m1 at L1 * C * q1,
//!             p: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2),
//!         }
//!         gravity g;
//!         friction { b on q2 }
//!         torques { u on q1 }
//!     }
//! }
//! // A recording of the true rig (m2 = 0.12, b = 0.02): 2 s at 200 Hz, the input held.
//! let truth = Arm { m2: 0.12, b: 0.02, ..Arm::default() };
//! let mut rec = Recording::default();
//! let mut s = State::for_model(&truth, Vector4::new(1.0, 0.0, 0.0, -1.0), Vector4::zeros()).unwrap();
//! for k in 0..400 {
//!     let t = k as f64 * 0.005;
//!     let u = SVector::<f64, 1>::new(0.3 * (7.0 * t).sin() + 0.2 * (3.1 * t).cos());
//!     rec.push(t, *s.q(), u);
//!     s = Rk4::new(0.001).integrate_steps(&truth, &s, t, 5, |_, _, _| u, |_, _| {}).unwrap().state;
//! }
//! let options = Options { fit: Some(vec!["m2".into(), "b".into()]), ..Options::default() };
//! let fit = identify(&Arm::default(), &rec, &options).unwrap();
//! assert!((fit.model.m2 - 0.12).abs() < 1e-3 * 0.12);
//! assert!((fit.model.b - 0.02).abs() < 1e-2 * 0.02);
//! ```

mod base;
pub mod excite;
mod output;
mod smooth;

pub use base::{basis, combination, null_space, BaseParameter, Basis, RANK_TOLERANCE};
pub use smooth::{unwrap, Smoothing};

use core::fmt;

use nalgebra::{DMatrix, SVector};

use crate::model::{Manifold, Model, Regressor};

/// A recorded run: sample times, configurations (ambient, on the manifold) and the inputs
/// applied from each sample to the next.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording<const NQ: usize, const NU: usize> {
    /// Sample times \[s\], strictly increasing.
    pub t: Vec<f64>,
    /// The configuration at each sample.
    pub q: Vec<SVector<f64, NQ>>,
    /// The input held from each sample to the next.
    pub u: Vec<SVector<f64, NU>>,
}

impl<const NQ: usize, const NU: usize> Recording<NQ, NU> {
    /// Appends a sample.
    pub fn push(&mut self, t: f64, q: SVector<f64, NQ>, u: SVector<f64, NU>) {
        self.t.push(t);
        self.q.push(q);
        self.u.push(u);
    }

    /// Why the recording cannot be used, if it cannot: lengths, finiteness, time going
    /// backwards, configurations off the manifold.
    pub fn check(&self, manifolds: &[Manifold]) -> Result<(), IdentifyError> {
        let bad = |s: String| Err(IdentifyError::Data(s));
        if self.q.len() != self.t.len() || self.u.len() != self.t.len() {
            return bad(format!(
                "{} times, {} configurations and {} inputs: one of each per sample",
                self.t.len(),
                self.q.len(),
                self.u.len()
            ));
        }
        for k in 0..self.t.len() {
            if !self.t[k].is_finite()
                || self.q[k]
                    .iter()
                    .chain(self.u[k].iter())
                    .any(|x| !x.is_finite())
            {
                return bad(format!(
                    "sample {k} (t = {}) has a value that is not finite",
                    self.t[k]
                ));
            }
            if k > 0 && self.t[k] <= self.t[k - 1] {
                return bad(format!(
                    "time goes backwards at sample {k}: t = {} after {}",
                    self.t[k],
                    self.t[k - 1]
                ));
            }
            let mut off = 0;
            for (l, m) in manifolds.iter().enumerate() {
                let d = if *m == Manifold::S1 { 2 } else { 3 };
                let n = self.q[k].rows(off, d).norm();
                if (n - 1.0).abs() > 1e-6 {
                    return bad(format!(
                        "sample {k} (t = {}): link {} has |q| = {n}, not 1",
                        self.t[k],
                        l + 1
                    ));
                }
                off += d;
            }
        }
        Ok(())
    }
}

/// What to fit and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Parameters known exactly, by name: set to these values and held.
    pub known: Vec<(String, f64)>,
    /// The parameters to fit, by name; `None` fits every parameter not known. Parameters
    /// neither known nor fitted keep the model's values.
    pub fit: Option<Vec<String>>,
    /// The smoothing that gives stage one its derivatives.
    pub smoothing: Smoothing,
    /// Whether to run stage two (output error).
    pub refine: bool,
    /// Iterations of stage two at most.
    pub max_iterations: usize,
    /// Longest integration step of stage two \[s\]; each sample interval is divided into equal
    /// steps no longer than this.
    pub max_step: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            known: Vec::new(),
            fit: None,
            smoothing: Smoothing::default(),
            refine: true,
            max_iterations: 40,
            max_step: 1e-3,
        }
    }
}

/// Why a fit was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum IdentifyError {
    /// A name that is not one of the model's parameters.
    UnknownParameter {
        /// The name given.
        name: String,
        /// The model's parameters.
        parameters: Vec<String>,
    },
    /// A parameter both known and to be fitted, or given twice.
    Conflict(String),
    /// Nothing to fit.
    NothingToFit,
    /// Every product contains a fitted parameter: the equations are homogeneous in the
    /// products, which are determined up to a common scale only.
    Scale,
    /// The data do not determine these combinations (of the products, and of the fitted
    /// parameters).
    Undetermined(Vec<String>),
    /// The recording is unusable.
    Data(String),
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IdentifyError::UnknownParameter { name, parameters } => write!(
                f,
                "'{name}' is not a parameter of the model; its parameters are {}",
                parameters.join(", ")
            ),
            IdentifyError::Conflict(name) => {
                write!(
                    f,
                    "'{name}' is given twice (known and fitted, or twice in one list)"
                )
            }
            IdentifyError::NothingToFit => write!(f, "no parameter is left to fit"),
            IdentifyError::Scale => write!(
                f,
                "every product of the regressor contains a fitted parameter, so all terms scale \
                 together (the scale ambiguity): give at least one parameter as known (g, a \
                 length, a mass or a motor constant)"
            ),
            IdentifyError::Undetermined(c) => write!(
                f,
                "the recording does not excite enough to determine {}; record a richer \
                 excitation (furuta excite) or give more parameters as known",
                c.join("; ")
            ),
            IdentifyError::Data(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for IdentifyError {}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Its name.
    pub name: String,
    /// The fitted value.
    pub value: f64,
    /// Its standard error (from the final stage's Jacobian and residual).
    pub std_error: f64,
    /// The value after stage one.
    pub stage_one: f64,
}

/// The result of [`identify`].
#[derive(Clone, Debug)]
pub struct Identified<M> {
    /// The model with the fitted (and known) parameters.
    pub model: M,
    /// The fitted parameters.
    pub estimates: Vec<Estimate>,
    /// Condition number of the final stage's Jacobian, its columns scaled to unit norm.
    pub condition: f64,
    /// The base parameters of the model and their values at the fit.
    pub base: Vec<(BaseParameter, f64)>,
    /// RMS of the final residual: the angle error \[rad\] after stage two, else the equation
    /// error.
    pub rms: f64,
    /// RMS of stage one's equation error.
    pub rms_equation: f64,
    /// Products that cannot be identified separately (folded into the base parameters).
    pub unidentifiable: Vec<String>,
    /// Iterations of stage two.
    pub iterations: usize,
}

/// A small deterministic generator (SplitMix64) for the sampled states of
/// [`base_parameters`].
struct Mix(u64);

impl Mix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64) -> f64 {
        a * (2.0 * self.unit() - 1.0)
    }
}

/// One state of the regressor: `(q, q̇, q̈, u)`.
type Sample<const NQ: usize, const NU: usize> = (
    SVector<f64, NQ>,
    SVector<f64, NQ>,
    SVector<f64, NQ>,
    SVector<f64, NU>,
);

/// The regressor stacked over `states`.
fn stacked<M, const NQ: usize, const NU: usize>(
    model: &M,
    states: &[Sample<NQ, NU>],
) -> DMatrix<f64>
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let np = M::PRODUCTS.len();
    let mut y = DMatrix::<f64>::zeros(NQ * states.len(), np);
    let mut buf = vec![0.0; NQ * np];
    for (s, (q, qd, qdd, u)) in states.iter().enumerate() {
        model.regressor_into(q, qd, qdd, u, &mut buf);
        let yk = DMatrix::from_column_slice(NQ, np, &buf);
        y.view_mut((NQ * s, 0), (NQ, np)).copy_from(&yk);
    }
    y
}

/// The products of `model` as a vector.
fn products<M, const NQ: usize, const NU: usize>(model: &M) -> Vec<f64>
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let mut pi = vec![0.0; M::PRODUCTS.len()];
    model.products_into(&mut pi);
    pi
}

/// Random states of the manifold, accelerations and inputs (for the structural analysis).
fn sampled_states<const NQ: usize, const NU: usize>(
    manifolds: &[Manifold],
    n: usize,
) -> Vec<Sample<NQ, NU>> {
    let mut rng = Mix(23);
    (0..n)
        .map(|_| {
            let (mut q, mut qd) = (SVector::<f64, NQ>::zeros(), SVector::<f64, NQ>::zeros());
            let mut off = 0;
            for m in manifolds {
                let d = if *m == Manifold::S1 { 2 } else { 3 };
                let v = loop {
                    let v = nalgebra::DVector::from_fn(d, |_, _| rng.range(1.0));
                    if v.norm() > 0.1 {
                        break v.normalize();
                    }
                };
                let w = nalgebra::DVector::from_fn(d, |_, _| rng.range(3.0));
                let w = &w - &v * v.dot(&w);
                q.rows_mut(off, d).copy_from(&v);
                qd.rows_mut(off, d).copy_from(&w);
                off += d;
            }
            let qdd = SVector::<f64, NQ>::from_fn(|_, _| rng.range(5.0));
            let u = SVector::<f64, NU>::from_fn(|_, _| rng.range(2.0));
            (q, qd, qdd, u)
        })
        .collect()
}

/// The products' typical sizes at the model's parameters (1 where a product vanishes).
fn scales(pi: &[f64]) -> Vec<f64> {
    pi.iter()
        .map(|p| if *p == 0.0 { 1.0 } else { p.abs() })
        .collect()
}

/// The model's base parameters: the combinations of products that its equations of motion
/// determine, from a rank-revealing QR of the regressor stacked at 64 sampled states (with
/// random accelerations and inputs, so every term is excited). Products that are not base
/// products are folded into the base parameters with the coefficients of their dependence.
#[must_use]
pub fn base_parameters<M, const NQ: usize, const NU: usize>(model: &M) -> Basis
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let states = sampled_states::<NQ, NU>(M::MANIFOLDS, 64);
    basis(&stacked(model, &states), &scales(&products(model)))
}

mod fit;
pub use fit::identify;
