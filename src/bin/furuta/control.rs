//! What `lqr`, `simulate --controller` and `basin` share: the equilibrium of `--at`, the weights
//! of `--q`/`--r`, the torque limit of `--u-max`, and the controllers built from them.

use furuta::analysis::Equilibrium;
use furuta::control::{
    default_input_limit, digital_swing_up, feasibility, smallest_limit, tilted_hanging,
    CatchRegion, ControlError, DigitalDesign, DigitalSwingUp, LocalLqr, Observer, SampledLoop,
    Saturated, Sensing,
};
use furuta::nalgebra::{DMatrix, SVector};
use furuta::Model;

use super::state;
use super::values::numbers;
use super::Failure;

/// Sample period of the swing-up supervisor (a 1 kHz digital controller).
pub const SAMPLE_PERIOD: f64 = 1e-3;

/// The equilibrium `--at` names.
#[derive(Clone, Debug, PartialEq)]
pub enum At {
    /// The rest equilibrium of highest potential energy.
    Inverted,
    /// The rest equilibrium of lowest potential energy.
    Hanging,
    /// A configuration given by its ambient components.
    Given(Vec<f64>),
}

impl At {
    /// `inverted`, `hanging` or `q=A,B,...`.
    pub fn parse(text: &str) -> Result<At, Failure> {
        let t = text.trim();
        match t {
            "inverted" | "upright" => Ok(At::Inverted),
            "hanging" | "down" => Ok(At::Hanging),
            _ => match t.strip_prefix("q=") {
                Some(list) => Ok(At::Given(numbers("at", list)?)),
                None => Err(Failure::Usage(format!(
                    "--at {text}: expected inverted, hanging or q=A,B,... (the ambient components \
                     of an equilibrium configuration, link by link)"
                ))),
            },
        }
    }

    /// `inverted`, `hanging`, `q=[…]`.
    pub fn describe(&self) -> String {
        match self {
            At::Inverted => "inverted".into(),
            At::Hanging => "hanging".into(),
            At::Given(q) => format!("q={}", state::vector(q)),
        }
    }

    /// The equilibrium of `model` this names.
    pub fn equilibrium<M, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        name: &str,
    ) -> Result<Equilibrium<NQ>, Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let found = match self {
            At::Inverted => Equilibrium::inverted(model),
            At::Hanging => Equilibrium::hanging(model),
            At::Given(q) => {
                state::check_len("--at q", q, NQ, name, M::MANIFOLDS).map_err(Failure::Usage)?;
                let q = SVector::<f64, NQ>::from_column_slice(q);
                return Equilibrium::given(model, &q)
                    .map_err(|e| Failure::Usage(format!("--at {}: {e}", self.describe())));
            }
        };
        found.map_err(|e| {
            Failure::Failed(format!("{name}: no {} equilibrium: {e}", self.describe()))
        })
    }
}

/// The diagonals of `--q` and `--r` as given (not yet checked against the model).
#[derive(Clone, Debug, Default)]
pub struct Weights {
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
}

impl Weights {
    /// Parses `--q D1,D2,…` and `--r R1,…`.
    pub fn parse(q: Option<&str>, r: Option<&str>) -> Result<Weights, Failure> {
        let q = q.map(|t| numbers("q", t)).transpose()?;
        let r = r.map(|t| numbers("r", t)).transpose()?;
        if let Some(q) = &q {
            if let Some(x) = q.iter().find(|x| **x < 0.0) {
                return Err(Failure::Usage(format!(
                    "--q: the state weights must be non-negative, got {x}"
                )));
            }
        }
        if let Some(r) = &r {
            if let Some(x) = r.iter().find(|x| **x <= 0.0) {
                return Err(Failure::Usage(format!(
                    "--r: the input weights must be positive, got {x}"
                )));
            }
        }
        Ok(Weights { q, r })
    }

    /// `Q` (on `x = (ξ, ξ̇)`, `2·dim` diagonal entries, default the identity) and `R` (`nu`
    /// entries, default the identity).
    pub fn matrices(
        &self,
        coords: &[String],
        nu: usize,
        name: &str,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), Failure> {
        let n = 2 * coords.len();
        let q = match &self.q {
            None => DMatrix::identity(n, n),
            Some(d) if d.len() == n => DMatrix::from_diagonal(&d.clone().into()),
            Some(d) => {
                return Err(Failure::Usage(format!(
                    "--q has {} values, {name} needs {n}: one per entry of x = ({})",
                    d.len(),
                    state_names(coords).join(", ")
                )))
            }
        };
        let r = match &self.r {
            None => DMatrix::identity(nu, nu),
            Some(d) if d.len() == nu => DMatrix::from_diagonal(&d.clone().into()),
            Some(d) => {
                return Err(Failure::Usage(format!(
                    "--r has {} values, {name} has {nu} inputs",
                    d.len()
                )))
            }
        };
        Ok((q, r))
    }
}

/// The names of `x = (ξ, ξ̇)`: the coordinates, then `…_dot`.
pub fn state_names(coords: &[String]) -> Vec<String> {
    coords
        .iter()
        .cloned()
        .chain(coords.iter().map(|c| format!("{c}_dot")))
        .collect()
}

/// The failure of a design: an unstabilizable equilibrium is a result of the model (exit 1).
pub fn design_failure(name: &str, at: &At, e: &ControlError) -> Failure {
    Failure::Failed(format!("{name} at {}: no LQR: {e}", at.describe()))
}

/// Designs the LQR of `model` at `at`.
pub fn design<M, const NQ: usize, const NU: usize>(
    model: &M,
    name: &str,
    at: &At,
    weights: &Weights,
) -> Result<(Equilibrium<NQ>, LocalLqr<NQ, NU>), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    if NU == 0 {
        return Err(Failure::Usage(format!(
            "{name} has no torques to control it with"
        )));
    }
    let eq = at.equilibrium(model, name)?;
    let lin = eq
        .linearize(model)
        .map_err(|e| Failure::Failed(format!("{name} at {}: {e}", at.describe())))?;
    let (q, r) = weights.matrices(&lin.coords, NU, name)?;
    let lqr = LocalLqr::from_linearization(M::MANIFOLDS, &lin, &q, &r)
        .map_err(|e| design_failure(name, at, &e))?;
    Ok((eq, lqr))
}

/// The torque limit: `--u-max` (one value for every input, or one per input) or the model's
/// default ([`default_input_limit`], in the input's units); the second value tells whether it is the default.
pub fn torque_limit<M, const NQ: usize, const NU: usize>(
    model: &M,
    name: &str,
    u_max: Option<&str>,
) -> Result<(SVector<f64, NU>, bool), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    match u_max {
        Some(text) => {
            let v = numbers("u-max", text)?;
            if let Some(x) = v.iter().find(|x| **x <= 0.0) {
                return Err(Failure::Usage(format!(
                    "--u-max {text}: the torque limit must be positive, got {x}"
                )));
            }
            match v.len() {
                1 => Ok((SVector::from_element(v[0]), false)),
                n if n == NU => Ok((SVector::from_column_slice(&v), false)),
                n => Err(Failure::Usage(format!(
                    "--u-max has {n} values, {name} has {}",
                    state::torques_phrase(state::meta::<M, NQ, NU>().torques)
                ))),
            }
        }
        None => default_input_limit(model).map(|u| (u, true)).map_err(|e| {
            Failure::Failed(format!(
                "{name}: no default torque limit ({e}); give --u-max"
            ))
        }),
    }
}

/// `0.490500 (N·m for a torque, V for a motor voltage) (default: …)`.
pub fn limit_text<const NU: usize>(u: &SVector<f64, NU>, default: bool) -> String {
    let values: Vec<String> = u.iter().map(|x| format!("{x:.6}")).collect();
    format!(
        "{} (N·m for a torque, V for a motor voltage){}",
        values.join(", "),
        if default {
            " (default: the input whose torque at rest is the potential-energy gap between \
             the inverted and the hanging equilibrium; --u-max to change)"
        } else {
            ""
        }
    )
}

/// How a digital controller runs: its sample period, what it reads, a one-sample delay.
#[derive(Clone, Copy, Debug)]
pub struct Loop {
    /// The sample period [s].
    pub period: f64,
    /// What the controller reads.
    pub sensing: Sensing,
    /// A one-sample computation delay.
    pub delay: bool,
}

/// The swing-up controller of `model`: [`digital_swing_up`] in the loop `at`, the LQR weighted
/// by `weights`, both laws limited to `u_max`; with its catch region.
pub fn swing_up<M, const NQ: usize, const NU: usize>(
    model: &M,
    name: &str,
    weights: &Weights,
    u_max: SVector<f64, NU>,
    digital: Loop,
) -> Result<(DigitalSwingUp<M, NQ, NU>, CatchRegion), Failure>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    let at = At::Inverted;
    // The weights are checked against the continuous design's coordinates first (the same x).
    let (_, lqr) = design(model, name, &at, weights)?;
    let (q, r) = weights.matrices(&lqr.coords(), NU, name)?;
    let spec = DigitalDesign {
        u_max,
        period: digital.period,
        delay: digital.delay,
        sensing: digital.sensing,
        q: Some(q),
        r: Some(r),
    };
    digital_swing_up(model, &spec).map_err(|e| design_failure(name, &at, &e))
}

/// The LQR of `model` at `at` designed in discrete time for the loop `digital` (weights per
/// sample), saturated at `u_max` and run in that loop (with the model's Kalman filter or
/// prediction where the loop needs them).
pub fn sampled_lqr<M, const NQ: usize, const NU: usize>(
    model: &M,
    name: &str,
    at: &At,
    weights: &Weights,
    u_max: SVector<f64, NU>,
    digital: Loop,
) -> Result<SampledLoop<Saturated<LocalLqr<NQ, NU>, NU>, NQ, NU>, Failure>
where
    M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
{
    let (eq, continuous) = design(model, name, at, weights)?;
    let (q, r) = weights.matrices(&continuous.coords(), NU, name)?;
    let lin = eq
        .linearize(model)
        .map_err(|e| design_failure(name, at, &ControlError::Analysis(e)))?;
    let lqr = LocalLqr::from_linearization_sampled(M::MANIFOLDS, &lin, &q, &r, digital.period)
        .map_err(|e| design_failure(name, at, &e))?;
    let mut c = SampledLoop::new(
        Saturated::new(lqr, u_max),
        M::MANIFOLDS,
        digital.period,
        digital.delay,
        digital.sensing,
    );
    if digital.delay {
        c = c.with_prediction(model.clone());
    }
    if matches!(
        digital.sensing,
        Sensing::Encoders {
            observer: Observer::Kalman { .. },
            ..
        }
    ) {
        c = c.with_observer_model(model.clone());
    }
    Ok(c)
}

/// What the swing-up can reach at the limit `u_max`: a line for the summary, and whether the
/// upright energy is out of reach ([`feasibility`] from 0.05 rad off hanging; the smallest limit
/// by bisection up to four times the limit).
pub fn feasibility_text<M, const NQ: usize, const NU: usize>(
    model: &M,
    u_max: &SVector<f64, NU>,
) -> Option<(String, bool)>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let up = Equilibrium::inverted(model).ok()?;
    let s0 = tilted_hanging(model, 0.05).ok()?;
    let f = feasibility(model, &up.q, &s0, *u_max).ok()?;
    let scale = u_max.amax();
    let direction = u_max / scale;
    let smallest = smallest_limit(model, &up.q, &s0, direction, (0.0, 4.0 * scale))
        .ok()
        .flatten();
    let least = match smallest {
        Some(s) => format!("the smallest limit that reaches it is {:.3}", s),
        None => format!("no limit up to {:.3} reaches it", 4.0 * scale),
    };
    Some(match f.reached_at {
        Some(t) => (
            format!(
                "swing-up feasibility: bang-bang pumping at the limit reaches the upright energy \
                 after {t:.3} s; {least}"
            ),
            false,
        ),
        None => (
            format!(
                "swing-up feasibility: at this limit the energy cannot reach upright: bang-bang \
                 pumping peaks {:.4e} J below it (friction and back-EMF balance the pumping); \
                 {least}",
                f.shortfall()
            ),
            true,
        ),
    })
}

/// `[a, b]` of a gain row.
pub fn row_text(k: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..k.nrows())
        .map(|i| {
            let r: Vec<String> = k.row(i).iter().map(|x| format!("{x:.6}")).collect();
            format!("[{}]", r.join(", "))
        })
        .collect();
    rows.join("; ")
}
