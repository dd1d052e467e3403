//! The command line's view of states and parameters: furuta-core's checks of values given as
//! text ([`furuta::state::given`]), and the metadata of the model a command runs, compiled or a
//! model file interpreted.

pub use furuta::state::given::*;
use furuta::Model;

/// The model file interpreted by this process, if any (`furuta eval/simulate FILE.rs`): its
/// metadata, which an interpreted model cannot carry as constants.
static INTERPRETED: std::sync::OnceLock<furuta::interpreted::Info> = std::sync::OnceLock::new();

/// Records the metadata of the model file this process interprets (one per process).
pub fn set_interpreted(info: furuta::interpreted::Info) {
    let _ = INTERPRETED.set(info);
}

/// What the command line says about a model: its constants for a compiled model, the file's
/// metadata for the interpreted one.
#[derive(Clone, Copy, Debug)]
pub struct Meta {
    /// The parameters.
    pub parameters: &'static [furuta::ParameterInfo],
    /// Input names.
    pub torques: &'static [&'static str],
    /// Mass names.
    pub masses: &'static [&'static str],
}

/// The unit of each input of `M`: the model's `INPUT_UNITS` (`N m` for a torque, `V` for a
/// motor voltage), or `N m or V` for each input of a model that does not say.
pub fn input_units<M, const NQ: usize, const NU: usize>() -> Vec<&'static str>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    if M::INPUT_UNITS.len() == NU {
        M::INPUT_UNITS.to_vec()
    } else {
        vec!["N m or V"; NU]
    }
}

/// The [`Meta`] of `M`.
pub fn meta<M, const NQ: usize, const NU: usize>() -> Meta
where
    M: Model<NQ, NU, Scalar = f64>,
{
    match INTERPRETED.get() {
        Some(info) if M::NAME == furuta::interpreted::NAME => Meta {
            parameters: info.parameters,
            torques: info.torques,
            masses: info.masses,
        },
        _ => Meta {
            parameters: M::PARAMETERS,
            torques: M::TORQUES,
            masses: M::MASSES,
        },
    }
}

/// Sets the parameter called `name` of a compiled or interpreted model, refusing unknown names
/// and values of the wrong kind ([`set_parameter_among`] over the model's [`meta`]).
pub fn set_parameter<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    model_name: &str,
    name: &str,
    value: f64,
) -> Result<(), String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    set_parameter_among(
        model,
        meta::<M, NQ, NU>().parameters,
        model_name,
        name,
        value,
    )
}
