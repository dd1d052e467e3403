//! Flags several subcommands share, each defined once with its check and flattened into the
//! subcommands' arguments (`#[command(flatten)]`): `--params` (simulate, lqr, basin, linearize,
//! animate), the LQR weights `--q`/`--r` and the input limit `--u-max` (simulate, lqr, basin).
//! The readers of their values are in `values`.

use clap::Args;
use furuta::Model;

use super::control::{At, Weights};
use super::values::parameter_list;
use super::{state, Failure};

/// `--params NAME=VALUE,...`.
#[derive(Clone, Debug, Default, Args)]
pub struct ParamsArg {
    /// Parameters changed from the model's defaults, e.g. `m1=0.3,L2=0.2`.
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub params: Option<String>,
}

impl ParamsArg {
    /// The pairs given, read (their names are checked against the model by [`Params::apply`]).
    pub fn parse(&self) -> Result<Params, Failure> {
        Ok(Params(
            self.params
                .as_deref()
                .map(parameter_list)
                .transpose()?
                .unwrap_or_default(),
        ))
    }
}

/// The `NAME=VALUE` pairs of `--params`, in the order given.
#[derive(Clone, Debug, Default)]
pub struct Params(Vec<(String, f64)>);

impl Params {
    /// The `NAME=VALUE` pairs, in the order given.
    pub fn list(&self) -> &[(String, f64)] {
        &self.0
    }

    /// Sets each parameter on `model` (called `name` in messages), with the library's checks of
    /// names and values.
    pub fn apply<M, const NQ: usize, const NU: usize>(
        &self,
        model: &mut M,
        name: &str,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        apply_parameters(model, name, &self.0)
    }
}

/// Sets each `NAME=VALUE` of `params` on `model` (called `name` in messages), as `--params` does.
pub fn apply_parameters<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    name: &str,
    params: &[(String, f64)],
) -> Result<(), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    for (key, value) in params {
        state::set_parameter(model, name, key, *value)
            .map_err(|e| Failure::Usage(format!("--params: {e}")))?;
    }
    Ok(())
}

/// `--at`, the equilibrium an LQR is designed at.
#[derive(Clone, Debug, Default, Args)]
pub struct AtArg {
    /// The equilibrium the LQR is designed at: `inverted`, `hanging`, or `q=A,B,...` (ambient
    /// components, link by link).
    #[arg(
        long,
        value_name = "inverted|hanging|q=...",
        default_value = "inverted",
        allow_hyphen_values = true
    )]
    pub at: String,
}

impl AtArg {
    /// The equilibrium named (checked against the model later).
    pub fn parse(&self) -> Result<At, Failure> {
        At::parse(&self.at)
    }
}

/// `--q` and `--r`, the diagonals of the LQR's weights.
#[derive(Clone, Debug, Default, Args)]
pub struct WeightArgs {
    /// Diagonal of the LQR's state weight Q on x = (ξ, ξ̇), the coordinates of `furuta
    /// linearize` (default: ones).
    #[arg(long, value_name = "D1,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Diagonal of the LQR's input weight R (default: ones).
    #[arg(long, value_name = "R1,...", allow_hyphen_values = true)]
    pub r: Option<String>,
}

impl WeightArgs {
    /// The weights, read and checked for sign (their lengths are checked against the model).
    pub fn parse(&self) -> Result<Weights, Failure> {
        Weights::parse(self.q.as_deref(), self.r.as_deref())
    }

    /// The flags given, by name (for `simulate`, which takes them only with a controller).
    pub fn given(&self) -> impl Iterator<Item = &'static str> {
        [("--q", self.q.is_some()), ("--r", self.r.is_some())]
            .into_iter()
            .filter_map(|(flag, given)| given.then_some(flag))
    }
}

/// `--u-max`, the input limit of a controller.
#[derive(Clone, Debug, Default, Args)]
pub struct LimitArg {
    /// Input limit of the controller, one value or one per input [N·m for a torque, V for a
    /// motor voltage] (default: the input whose torque at rest is the potential-energy gap
    /// between the inverted and the hanging equilibrium).
    #[arg(long, value_name = "U,...")]
    pub u_max: Option<String>,
}
