//! From the FMU's resources to a [`Simulation`]: the settings ([`Config`]), then the shipped
//! model compiled into this library, or the model file interpreted.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use furuta::fmu::{Config, Source, CONFIG_FILE, MODEL_FILE};
use furuta::interpreted::{Info, Program};
use furuta::Model;

use crate::sim::{Sim, Simulation};

/// The simulation an FMU's resources describe, with its settings.
pub struct Loaded {
    /// The simulation at the start values.
    pub sim: Box<dyn Simulation>,
    /// The settings.
    pub config: Config,
}

/// The folder of a `fmuResourceLocation`: a `file:` URI (`file:///a/b`, `file:/a/b`,
/// `file://localhost/a/b`, percent-encoded), or a plain absolute path.
///
/// # Errors
/// Another URI scheme or host, or a bad percent escape.
pub fn resource_dir(location: &str) -> Result<PathBuf, String> {
    let path = if let Some(rest) = location.strip_prefix("file:") {
        let rest = if let Some(authority) = rest.strip_prefix("//") {
            match authority.find('/') {
                Some(0) => authority,
                Some(i) if &authority[..i] == "localhost" => &authority[i..],
                _ => {
                    return Err(format!(
                        "resource location '{location}': only local file: URIs are supported"
                    ))
                }
            }
        } else {
            rest
        };
        percent_decode(rest)
            .ok_or_else(|| format!("resource location '{location}': malformed percent escape"))?
    } else if location.starts_with('/') {
        location.to_string()
    } else {
        return Err(format!(
            "resource location '{location}' is not a file: URI or an absolute path"
        ));
    };
    Ok(PathBuf::from(path))
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

fn read(dir: &Path, file: &str) -> Result<String, String> {
    let path = dir.join(file);
    std::fs::read_to_string(&path).map_err(|e| format!("reading {}: {e}", path.display()))
}

/// Loads the simulation of the FMU whose resources are in `dir`, checking that `guid` is the
/// GUID its description was written with.
///
/// # Errors
/// A missing or malformed settings file, another GUID, an unknown model, a model file the
/// compiler refuses, or a layout that does not match the description's.
pub fn load(dir: &Path, guid: &str) -> Result<Loaded, String> {
    let config = Config::parse(&read(dir, CONFIG_FILE)?)?;
    if config.guid != guid {
        return Err(format!(
            "the GUID {guid} is not this FMU's ({}): the modelDescription.xml and the resources \
             come from different FMUs",
            config.guid
        ));
    }
    let sim = match &config.source {
        Source::Model(name) => compiled(name, &config).ok_or_else(|| {
            format!(
                "this library has no compiled model '{name}'; it has {}",
                names().join(", ")
            )
        })??,
        Source::File => {
            let (program, info) = interpret(&read(dir, MODEL_FILE)?)?;
            furuta::interpreted::visit(program, Interpreted(&config, info))??
        }
    };
    let n = sim.layout().variables.len();
    if n != config.variables {
        return Err(format!(
            "the description declares {} variables, the model has {n}: the FMU was written by \
             another version of furuta",
            config.variables
        ));
    }
    Ok(Loaded { sim, config })
}

fn names() -> Vec<&'static str> {
    furuta::models::MODELS.iter().map(|e| e.name).collect()
}

/// The simulation of a model, from the settings.
fn boxed<M, const NQ: usize, const NU: usize>(
    name: &'static str,
    model: M,
    parameters: &'static [furuta::ParameterInfo],
    inputs: &[&str],
    config: &Config,
) -> Result<Box<dyn Simulation>, String>
where
    M: Model<NQ, NU, Scalar = f64> + Send + 'static,
{
    let sim = Sim::new(
        model,
        name,
        parameters,
        inputs,
        config.integrator,
        config.dt,
        &config.q0,
        &config.qdot0,
    )?;
    Ok(Box::new(sim))
}

macro_rules! compiled_models {
    ($($name:literal => $module:ident :: $ty:ident),* $(,)?) => {
        /// The shipped model called `name`, compiled; `None` for another name.
        fn compiled(name: &str, config: &Config) -> Option<Result<Box<dyn Simulation>, String>> {
            use furuta::models::*;
            match name {
                $($name => Some(boxed(
                    $name,
                    <$ty<f64>>::default(),
                    <$ty<f64>>::PARAMETERS,
                    <$ty<f64>>::TORQUES,
                    config,
                )),)*
                _ => None,
            }
        }
    };
}

furuta::models::for_each_model!(compiled_models);

/// The programs of the model files this process interpreted, with their metadata (leaked once
/// per distinct file, however often an FMU of it is instantiated).
static PROGRAMS: Mutex<Vec<(String, Arc<Program>, Info)>> = Mutex::new(Vec::new());

/// The program of a model file's source, compiled once per process.
fn interpret(source: &str) -> Result<(Arc<Program>, Info), String> {
    let mut cache = PROGRAMS.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((_, p, info)) = cache.iter().find(|(s, _, _)| s == source) {
        return Ok((Arc::clone(p), *info));
    }
    let program = Program::from_source(source)
        .map_err(|e| format!("the model file does not compile: {e}"))?;
    let info = Info::leak(&program);
    let program = Arc::new(program);
    cache.push((source.to_string(), Arc::clone(&program), info));
    Ok((program, info))
}

/// Builds the simulation of an interpreted model.
struct Interpreted<'a>(&'a Config, Info);

impl furuta::interpreted::Visitor for Interpreted<'_> {
    type Output = Result<Box<dyn Simulation>, String>;

    fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let Interpreted(config, info) = self;
        boxed(info.name, model, info.parameters, info.torques, config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_locations() {
        let p = |s: &str| resource_dir(s).map(|p| p.display().to_string());
        assert_eq!(
            p("file:///tmp/a%20b/resources"),
            Ok("/tmp/a b/resources".into())
        );
        assert_eq!(p("file:/tmp/x"), Ok("/tmp/x".into()));
        assert_eq!(p("file://localhost/tmp/x/"), Ok("/tmp/x/".into()));
        assert_eq!(p("/tmp/x"), Ok("/tmp/x".into()));
        assert!(p("file://server/share").unwrap_err().contains("only local"));
        assert!(p("http://example.org/x").is_err());
        assert!(p("file:///tmp/%zz").unwrap_err().contains("percent"));
    }

    #[test]
    fn load_refuses_another_guid_and_a_missing_file() {
        let dir = std::env::temp_dir().join(format!("furuta-fmu-load-{}", std::process::id()));
        let guid = crate::testing::write_resources(&dir, "lab", "rk4", 1e-3).unwrap();
        let loaded = load(&dir, &guid).unwrap();
        assert_eq!(loaded.config.integrator, furuta::integrate::Method::Rk4);
        assert!(load(&dir, "{other}")
            .err()
            .unwrap()
            .contains("different FMUs"));
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(load(&dir, &guid).err().unwrap().contains("reading"));
    }
}
