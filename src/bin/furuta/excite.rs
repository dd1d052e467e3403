//! `furuta excite`: an input signal for a recording on the rig (CSV of `t` and one column per
//! input, named as the model's inputs), within the input limit.

use std::io::{self, Write};
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use furuta::identify::excite::{Excitation, Kind};
use furuta::models::Visitor;
use furuta::{Model, Regressor, WithScalar};

use super::values::create;
use super::{state, unknown_model, Failure};

/// The shapes of `--kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    /// A sum of sines with Schroeder's phases at the harmonics of 1/T in the band.
    Multisine,
    /// A linear frequency sweep through the band.
    Chirp,
}

/// Arguments of `excite`.
#[derive(Debug, Args)]
pub struct ExciteArgs {
    /// The model (see `furuta list`): it names the input columns.
    pub model: String,
    /// The input limit: every sample lies within ±U (N·m or V).
    #[arg(long, value_name = "U")]
    pub u_max: f64,
    /// Duration [s].
    #[arg(long, value_name = "T")]
    pub t_end: f64,
    /// The signal's shape.
    #[arg(long, value_enum, default_value_t = KindArg::Multisine)]
    pub kind: KindArg,
    /// Samples per second (the rig's control rate: each value is held until the next).
    #[arg(long, value_name = "HZ", default_value_t = 500.0)]
    pub rate: f64,
    /// Lowest frequency excited [Hz].
    #[arg(long, value_name = "HZ", default_value_t = 0.2)]
    pub f_low: f64,
    /// Highest frequency excited [Hz].
    #[arg(long, value_name = "HZ", default_value_t = 5.0)]
    pub f_high: f64,
    /// Write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// Runs `furuta excite`.
pub fn run(args: &ExciteArgs) -> Result<(), Failure> {
    let e = Excitation {
        kind: match args.kind {
            KindArg::Multisine => Kind::Multisine,
            KindArg::Chirp => Kind::Chirp,
        },
        u_max: args.u_max,
        t_end: args.t_end,
        rate: args.rate,
        f_low: args.f_low,
        f_high: args.f_high,
    };
    // The settings are the flags: `u_max` is `--u-max`.
    e.check().map_err(|e| {
        Failure::Usage(format!(
            "--{} {}: {}",
            e.setting.replace('_', "-"),
            e.value,
            e.message
        ))
    })?;
    let names =
        furuta::models::visit(&args.model, Names).ok_or_else(|| unknown_model(&args.model))?;
    let (t, u) = e.samples(names.len());
    let mut text = format!("t,{}\n", names.join(","));
    for (tk, uk) in t.iter().zip(&u) {
        let cells: Vec<String> = uk.iter().map(|v| format!("{v:e}")).collect();
        text.push_str(&format!("{tk},{}\n", cells.join(",")));
    }
    match &args.out {
        Some(path) => {
            let mut f = create("out", path)?;
            f.write_all(text.as_bytes())
                .map_err(|e| Failure::Failed(format!("--out {}: writing it: {e}", path.display())))
        }
        None => {
            let mut out = io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(Failure::stdout)
        }
    }
}

/// The model's input names.
struct Names;

impl Visitor for Names {
    type Output = Vec<String>;
    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, _: M) -> Vec<String>
    where
        M: Model<NQ, NU, Scalar = f64> + WithScalar<NQ, NU> + Regressor<NQ, NU> + Send + Sync,
    {
        state::meta::<M, NQ, NU>()
            .torques
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}
