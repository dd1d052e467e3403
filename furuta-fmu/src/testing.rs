//! Resources of an FMU written without the command line, for the tests, the examples and the
//! benchmark of this crate (`furuta fmu` writes the same files, with the model description).

use std::path::Path;

use furuta::fmu::{guid_of, Config, Layout, Source, CONFIG_FILE, MODEL_FILE};
use furuta::integrate::Method;
use furuta::Manifold;

/// The start values [`write_resources`] writes: every S¹ link at `(0.6, 0.8)`, every S² link at
/// `(0, 0.6, 0.8)` (for the shipped models, tilted 37° from upright), at rest.
#[must_use]
pub fn start(manifolds: &[Manifold]) -> Vec<f64> {
    manifolds
        .iter()
        .flat_map(|m| match m {
            Manifold::S1 => vec![0.6, 0.8],
            Manifold::S2 => vec![0.0, 0.6, 0.8],
        })
        .collect()
}

macro_rules! shapes {
    ($($name:literal => $module:ident :: $ty:ident),* $(,)?) => {
        /// The manifolds, parameters and inputs of the shipped model `name`.
        fn shape(
            name: &str,
        ) -> Option<(&'static [Manifold], &'static [furuta::ParameterInfo], &'static [&'static str])> {
            use furuta::models::*;
            match name {
                $($name => Some((
                    <$ty<f64>>::MANIFOLDS,
                    <$ty<f64>>::PARAMETERS,
                    <$ty<f64>>::TORQUES,
                )),)*
                _ => None,
            }
        }
    };
}

furuta::models::for_each_model!(shapes);

/// Writes `dir/furuta.txt` for `model` run by `integrator` (`lgvi` or `rk4`) at step `dt`,
/// from [`start`]; returns the GUID to instantiate it with. `model` is a
/// shipped model's name, or the source of a model file (then also written, as `model.rs`).
///
/// # Errors
/// An unknown model or integrator, a model file that does not compile, or a file that cannot
/// be written.
pub fn write_resources(
    dir: &Path,
    model: &str,
    integrator: &str,
    dt: f64,
) -> Result<String, String> {
    let file = model.contains("pendulum!");
    let (manifolds, parameters, inputs) = if file {
        let program =
            furuta::interpreted::Program::from_source(model).map_err(|e| e.to_string())?;
        let info = furuta::interpreted::Info::leak(&program);
        (info.manifolds, info.parameters, info.torques)
    } else {
        shape(model).ok_or_else(|| format!("no shipped model '{model}'"))?
    };
    let integrator =
        Method::from_name(integrator).ok_or_else(|| format!("no integrator '{integrator}'"))?;
    let layout = Layout::new(manifolds, parameters, inputs);
    let q0 = start(manifolds);
    let mut config = Config {
        source: if file {
            Source::File
        } else {
            Source::Model(model.into())
        },
        integrator,
        dt,
        guid: String::new(),
        variables: layout.variables.len(),
        qdot0: vec![0.0; q0.len()],
        q0,
    };
    config.guid = guid_of(&config.to_text());
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    std::fs::write(dir.join(CONFIG_FILE), config.to_text()).map_err(|e| e.to_string())?;
    if file {
        std::fs::write(dir.join(MODEL_FILE), model).map_err(|e| e.to_string())?;
    }
    Ok(config.guid)
}
