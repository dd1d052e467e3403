//! `furuta linearize`: the exact linearization at an equilibrium as one JSON object.

use std::io::{self, Write};

use clap::Args;
use furuta::analysis::{accessibility, controllability, max_depth, AnalysisError};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::{Model, WithScalar};
use serde_json::{json, Value};

use super::control::At;
use super::flags::{Params, ParamsArg};
use super::json::{self, pairs, rows};
use super::{unknown_model, Failure};

/// Arguments of `linearize`.
#[derive(Debug, Args)]
pub struct LinearizeArgs {
    /// The model (see `furuta list`).
    pub model: String,
    /// The equilibrium: `inverted` (highest potential energy), `hanging` (lowest), or
    /// `q=A,B,…` (ambient components link by link, checked to be an equilibrium).
    #[arg(long, value_name = "inverted|hanging|q=A,B,…")]
    pub at: String,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Also compute the Lie brackets of the drift and input fields up to this depth and the
    /// accessibility rank (at most 5 for a 3-DOF model, 7 for a 2-DOF one).
    #[arg(long, value_name = "K")]
    pub brackets: Option<usize>,
}

/// Runs `furuta linearize`.
pub fn run(args: &LinearizeArgs) -> Result<(), Failure> {
    let at = At::parse(&args.at)?;
    let params = args.params.parse()?;
    let value = furuta::models::visit(
        &args.model,
        Linearize {
            at,
            params,
            brackets: args.brackets,
        },
    )
    .ok_or_else(|| unknown_model(&args.model))??;
    let mut out = io::stdout().lock();
    writeln!(out, "{value}")
        .and_then(|()| out.flush())
        .map_err(Failure::stdout)
}

struct Linearize {
    at: At,
    params: Params,
    brackets: Option<usize>,
}

/// An analysis error is a mistake in the arguments (a configuration that is not an equilibrium).
fn analysis(e: AnalysisError) -> Failure {
    Failure::Usage(e.to_string())
}

impl Visitor for Linearize {
    type Output = Result<Value, Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        mut model: M,
    ) -> Result<Value, Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU>,
    {
        self.params.apply(&mut model, name)?;
        let eq = self.at.equilibrium(&model, name)?;
        let lin = eq.linearize(&model).map_err(analysis)?;
        let so = lin.second_order().map_err(analysis)?;
        let c = controllability(&lin.a, &lin.b);
        let mut obj = json::at_equilibrium(
            name,
            &eq,
            &model,
            json!({
            "coords": lin.coords,
            "mass": rows(&so.mass),
            "stiffness": rows(&so.stiffness),
            "damping": rows(&so.damping),
            "input": rows(&so.input),
            "A": rows(&lin.a),
            "B": rows(&lin.b),
            "eigenvalues": pairs(&c.eigenvalues),
            "controllability_rank": c.rank,
            "controllability_tolerance": c.tolerance,
            "controllability_singular_values": c.singular_values,
            "controllable": c.controllable,
            "uncontrollable_modes": pairs(&c.uncontrollable_modes),
            }),
        );
        if let Some(k) = self.brackets {
            let max = max_depth(2 * M::DOF);
            if k > max {
                return Err(Failure::Usage(format!(
                    "--brackets {k}: for {name} the brackets are computed to depth {max} at most"
                )));
            }
            let acc = accessibility(&model, &eq.q, &SVector::zeros(), k).map_err(analysis)?;
            obj["accessibility"] = json!({
                "depth": acc.depth,
                "rank": acc.rank,
                "dim": acc.dim,
                "rank_by_depth": acc.rank_by_depth,
                "tolerance": acc.tolerance,
                "accessible": acc.accessible,
                "brackets": acc.brackets.iter().map(|b| json!({
                    "bracket": b.word,
                    "depth": b.depth,
                    "value": b.value.as_slice(),
                })).collect::<Vec<_>>(),
            });
        }
        Ok(obj)
    }
}
