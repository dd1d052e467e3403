//! `furuta lqr`: the LQR of a model at an equilibrium, as JSON.

use std::io::{self, Write};

use clap::Args;
use furuta::models::Visitor;
use furuta::Model;
use serde_json::json;

use super::control::{self, At, Weights};
use super::flags::{AtArg, Params, ParamsArg, WeightArgs};
use super::json::{self, pairs, rows};
use super::{unknown_model, Failure};

/// Arguments of `lqr`.
#[derive(Debug, Args)]
pub struct LqrArgs {
    /// The model (see `furuta list`).
    pub model: String,
    #[command(flatten)]
    pub at: AtArg,
    #[command(flatten)]
    pub weights: WeightArgs,
    #[command(flatten)]
    pub params: ParamsArg,
}

struct Job {
    at: At,
    weights: Weights,
    params: Params,
}

/// Runs `lqr` with `args`.
pub fn run(args: &LqrArgs) -> Result<(), Failure> {
    let job = Job {
        at: args.at.parse()?,
        weights: args.weights.parse()?,
        params: args.params.parse()?,
    };
    let text =
        furuta::models::visit(&args.model, job).ok_or_else(|| unknown_model(&args.model))??;
    let mut out = io::stdout().lock();
    writeln!(out, "{text}")
        .and_then(|()| out.flush())
        .map_err(Failure::stdout)
}

impl Visitor for Job {
    type Output = Result<String, Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        base: M,
    ) -> Result<String, Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut model = base;
        self.params.apply(&mut model, name)?;
        let (eq, lqr) = control::design(&model, name, &self.at, &self.weights)?;
        let design = lqr.lqr();
        let coords = lqr.coords();
        let value = json::at_equilibrium(
            name,
            &eq,
            &model,
            json!({
            "coords": coords,
            "state": control::state_names(&coords),
            "K": rows(&design.k),
            "S": rows(&design.s),
            "Q": rows(lqr.q_weight()),
            "R": rows(lqr.r_weight()),
            "closed_loop_eigenvalues": pairs(&design.closed_loop_eigenvalues),
            "riccati_relative_residual": design.relative_residual,
            }),
        );
        serde_json::to_string(&value)
            .map_err(|e| Failure::Failed(format!("formatting the JSON: {e}")))
    }
}
