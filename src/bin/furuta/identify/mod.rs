//! `furuta identify`: fit a model's parameters to a recorded run (CSV), as one JSON object.
//!
//! [`recording`] reads the CSV; the fit is `furuta::identify::identify`.

mod recording;

use std::io::{self, Write};
use std::path::PathBuf;

use clap::Args;
use furuta::identify::{identify, Identified, IdentifyError, Options, Smoothing};
use furuta::models::Visitor;
use furuta::{Model, Regressor, WithScalar};
use serde_json::{json, Map, Value};

use super::flags::ParamsArg;
use super::values::parameter_list;
use super::{unknown_model, Failure};

/// Arguments of `identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The model (see `furuta list`).
    pub model: String,
    /// The recording: a CSV with `t`, the configuration (`q1_1,q1_2,…` ambient, as `furuta
    /// simulate` writes it, or `angle1,…` for S¹ links, φ = atan2(q_2, q_1)) and one column per
    /// input named as the model's inputs (`u`, `V`) or `u1,…`; other columns are ignored.
    #[arg(long, value_name = "FILE.csv")]
    pub data: PathBuf,
    /// Parameters known exactly, held at these values, e.g. `g=9.81,L1=0.085`.
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub known: Option<String>,
    /// The parameters to fit (default: every parameter not known); the others keep the
    /// model's values (`--params`).
    #[arg(long, value_name = "NAME,...")]
    pub fit: Option<String>,
    #[command(flatten)]
    pub params: ParamsArg,
    /// Samples in the smoothing window of stage one (odd).
    #[arg(long, value_name = "N", default_value_t = 21)]
    pub window: usize,
    /// Degree of the smoothing polynomial (at least 2).
    #[arg(long, value_name = "D", default_value_t = 3)]
    pub order: usize,
    /// Stop after stage one (equation error on the smoothed derivatives).
    #[arg(long)]
    pub no_refine: bool,
}

/// Runs `furuta identify`.
pub fn run(args: &IdentifyArgs) -> Result<(), Failure> {
    if super::check::is_file(&args.model) {
        return Err(Failure::Usage(format!(
            "identify: {} is a model file; identification runs on the shipped models only \
             (see 'furuta list')",
            args.model
        )));
    }
    let known = args.known.as_deref().map(parameter_list).transpose()?;
    let fit = args.fit.as_deref().map(|s| {
        s.split(',')
            .map(|n| n.trim().to_string())
            .filter(|n| !n.is_empty())
            .collect::<Vec<_>>()
    });
    let options = Options {
        known: known.unwrap_or_default(),
        fit,
        smoothing: Smoothing {
            window: args.window,
            order: args.order,
        },
        refine: !args.no_refine,
        ..Options::default()
    };
    let text = std::fs::read_to_string(&args.data).map_err(|e| {
        Failure::Usage(format!(
            "--data {}: cannot read it: {e}",
            args.data.display()
        ))
    })?;
    let job = Job {
        csv: args.data.display().to_string(),
        text,
        options,
        params: args.params.parse()?,
    };
    let value =
        furuta::models::visit(&args.model, job).ok_or_else(|| unknown_model(&args.model))??;
    let mut out = io::stdout().lock();
    writeln!(out, "{value}")
        .and_then(|()| out.flush())
        .map_err(Failure::stdout)
}

struct Job {
    csv: String,
    text: String,
    options: Options,
    params: super::flags::Params,
}

/// The library's refusal as a usage error (bad names, bad data, too little excitation).
fn refused(e: IdentifyError) -> Failure {
    Failure::Usage(format!("identify: {e}"))
}

impl Visitor for Job {
    type Output = Result<Value, Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        mut model: M,
    ) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU> + Regressor<NQ, NU> + Send + Sync,
    {
        self.params.apply(&mut model, name)?;
        let rec = recording::read::<M, NQ, NU>(&self.csv, &self.text)?;
        let fit = identify(&model, &rec, &self.options).map_err(refused)?;
        Ok(report(name, rec.t.len(), &self.options, &fit))
    }
}

/// The JSON object of a fit.
pub fn report<M, const NQ: usize, const NU: usize>(
    name: &str,
    samples: usize,
    options: &Options,
    fit: &Identified<M>,
) -> Value
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut estimates = Map::new();
    for e in &fit.estimates {
        estimates.insert(
            e.name.clone(),
            json!({ "value": e.value, "std_error": e.std_error, "stage_one": e.stage_one }),
        );
    }
    let mut params = Map::new();
    for (i, p) in M::PARAMETERS.iter().enumerate() {
        params.insert(
            p.name.to_string(),
            json!(fit.model.parameter(i).unwrap_or(f64::NAN)),
        );
    }
    let known: Map<String, Value> = options
        .known
        .iter()
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    json!({
        "model": name,
        "samples": samples,
        "known": known,
        "estimates": estimates,
        "condition": fit.condition,
        "rms": fit.rms,
        "rms_equation": fit.rms_equation,
        "iterations": fit.iterations,
        "base_parameters": fit.base.iter().map(|(b, v)| json!({"name": b.name, "value": v})).collect::<Vec<_>>(),
        "unidentifiable": fit.unidentifiable,
        "params": params,
    })
}
