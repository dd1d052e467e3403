//! `furuta fmu MODEL|FILE.rs --out model.fmu`: an FMI 2.0 co-simulation FMU of a model, for
//! Simulink, OpenModelica, Dymola, FMPy and other FMI importers (docs/fmu.md).
//!
//! The FMU is a zip of `modelDescription.xml` (written here from the model's metadata,
//! [`furuta::fmu::model_description`]), the shared library of the `furuta-fmu` crate as
//! `binaries/linux64/<modelIdentifier>.so` (one library runs every shipped model compiled and
//! any model file interpreted), and `resources/`: the run settings ([`furuta::fmu::Config`]) and,
//! for a model file, its source. The library is found beside this executable
//! (`libfuruta_fmu.so`, where `cargo build -p furuta-fmu` puts it for the same profile), or at
//! `$FURUTA_FMU_LIB`.

use std::io::{self, Seek, Write};
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use furuta::fmu::{
    model_description, Config, Description, Layout, Source, CONFIG_FILE, MODEL_FILE,
};
use furuta::integrate::Method;
use furuta::{Model, ParameterInfo};
use zip::write::SimpleFileOptions;

use super::state;
use super::values::{create, numbers};
use super::{unknown_model, Failure};

/// The environment variable that names the shared library, overriding the one beside the
/// executable.
pub const LIB_VAR: &str = "FURUTA_FMU_LIB";
/// The shared library's file name, as cargo builds it.
pub const LIB_FILE: &str = "libfuruta_fmu.so";

/// The integrators an FMU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FmuIntegrator {
    /// The Lie group variational integrator (symplectic, unit links by construction).
    Lgvi,
    /// Classical Runge–Kutta 4, projected onto the manifold after every step.
    Rk4,
}

/// Arguments of `fmu`.
#[derive(Debug, Args)]
pub struct FmuArgs {
    /// The model (see `furuta list`; compiled into the FMU), or a model file `FILE.rs`
    /// (carried in the FMU's resources and interpreted).
    pub model: String,
    /// Where to write the FMU.
    #[arg(long, value_name = "FILE.fmu")]
    pub out: PathBuf,
    /// The integrator inside the FMU.
    #[arg(long, value_enum, default_value_t = FmuIntegrator::Lgvi)]
    pub integrator: FmuIntegrator,
    /// The largest internal step [s]: each fmi2DoStep takes ⌈H/dt⌉ equal steps (exactly dt when
    /// the communication step H is a multiple of it).
    #[arg(
        long,
        value_name = "H",
        default_value_t = 1e-3,
        allow_negative_numbers = true
    )]
    pub dt: f64,
    /// Start values of q (link by link, comma-separated; default: the hanging equilibrium).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub q0: Option<String>,
    /// Start values of q̇ (default: at rest).
    #[arg(long, value_name = "A,B,...", allow_hyphen_values = true)]
    pub qdot0: Option<String>,
}

/// What the description needs from the model, and the start state.
struct Shape {
    name: String,
    description: String,
    layout: Layout,
    defaults: Vec<f64>,
    q0: Vec<f64>,
    qdot0: Vec<f64>,
}

/// Collects the [`Shape`] of a compiled or interpreted model.
struct Measure<'a> {
    args: &'a FmuArgs,
    name: String,
    description: String,
    parameters: &'static [ParameterInfo],
    inputs: &'static [&'static str],
}

impl Measure<'_> {
    fn shape<M, const NQ: usize, const NU: usize>(self, model: &M) -> Result<Shape, Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let q0 = match &self.args.q0 {
            Some(text) => numbers("q0", text)?,
            None => super::plot::hanging(model),
        };
        let qdot0 = match &self.args.qdot0 {
            Some(text) => numbers("qdot0", text)?,
            None => vec![0.0; NQ],
        };
        state::check_len("--q0", &q0, NQ, &self.name, M::MANIFOLDS).map_err(Failure::Usage)?;
        state::check_len("--qdot0", &qdot0, NQ, &self.name, M::MANIFOLDS)
            .map_err(Failure::Usage)?;
        state::initial_state::<NQ>(M::MANIFOLDS, &q0, &qdot0, "--").map_err(Failure::Usage)?;
        Ok(Shape {
            layout: Layout::new(M::MANIFOLDS, self.parameters, self.inputs),
            defaults: self.parameters.iter().map(|p| p.default).collect(),
            name: self.name,
            description: self.description,
            q0,
            qdot0,
        })
    }
}

impl furuta::models::Visitor for Measure<'_> {
    type Output = Result<Shape, Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, m: M) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let me = Measure {
            parameters: M::PARAMETERS,
            inputs: M::TORQUES,
            ..self
        };
        me.shape(&m)
    }
}

impl furuta::interpreted::Visitor for Measure<'_> {
    type Output = Result<Shape, Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(self, m: M) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        self.shape(&m)
    }
}

/// The unit of each input of the model in `source`: `N.m` for the torques, then `V` for the
/// motors' voltages (the DSL compiler's checked model says how many of each).
fn input_units(source: &str) -> Vec<&'static str> {
    let checked = (|| {
        let body = furuta_codegen::interpret::model_tokens(source).ok()??;
        let mut input: proc_macro2::TokenStream = "::furuta_core;".parse().ok()?;
        input.extend(body);
        let model = furuta_codegen::parse::parse_model(input).ok()?;
        let mut cx = furuta_codegen::errors::Diagnostics::default();
        furuta_codegen::check::check(model, &mut cx)
    })();
    checked.map_or_else(Vec::new, |c| {
        std::iter::repeat_n("N.m", c.torques.len())
            .chain(std::iter::repeat_n("V", c.motors.len()))
            .collect()
    })
}

/// The shared library: `$FURUTA_FMU_LIB`, or `libfuruta_fmu.so` beside this executable.
pub fn library() -> Result<PathBuf, Failure> {
    if let Some(p) = std::env::var_os(LIB_VAR).filter(|v| !v.is_empty()) {
        let p = PathBuf::from(p);
        if !p.is_file() {
            return Err(Failure::Usage(format!(
                "${LIB_VAR} = {}: no such file",
                p.display()
            )));
        }
        return Ok(p);
    }
    let exe = std::env::current_exe()
        .map_err(|e| Failure::Failed(format!("cannot locate this executable: {e}")))?;
    let beside = exe.with_file_name(LIB_FILE);
    if beside.is_file() {
        return Ok(beside);
    }
    Err(Failure::Usage(format!(
        "the FMU's shared library {} is not there: build it with `cargo build -p furuta-fmu` \
         (add --release for a release furuta), or point ${LIB_VAR} at it",
        beside.display()
    )))
}

/// A C identifier from a model's name: `furuta_` and its letters, digits and underscores.
fn identifier(name: &str) -> String {
    let tail: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    format!("furuta_{tail}")
}

/// Runs `fmu`.
pub fn run(args: &FmuArgs) -> Result<(), Failure> {
    if !cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        return Err(Failure::Usage(
            "furuta writes FMUs for linux64 (x86-64 Linux) only".into(),
        ));
    }
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(Failure::Usage(format!(
            "--dt {}: the time step must be positive and finite",
            args.dt
        )));
    }
    let (shape, source, file) = shape(args)?;
    let library = library()?;
    let binary = std::fs::read(&library)
        .map_err(|e| Failure::Usage(format!("{}: cannot read it: {e}", library.display())))?;
    let mut config = Config {
        source: if file.is_some() {
            Source::File
        } else {
            Source::Model(args.model.clone())
        },
        integrator: match args.integrator {
            FmuIntegrator::Lgvi => Method::Lgvi,
            FmuIntegrator::Rk4 => Method::Rk4,
        },
        dt: args.dt,
        guid: String::new(),
        variables: shape.layout.variables.len(),
        q0: shape.q0.clone(),
        qdot0: shape.qdot0.clone(),
    };
    let id = identifier(&shape.name);
    let units = input_units(&source);
    let tool = format!("furuta {}", env!("CARGO_PKG_VERSION"));
    let (xml, guid) = model_description(
        &shape.layout,
        &Description {
            model_name: &shape.name,
            description: &shape.description,
            identifier: &id,
            input_units: &units,
            defaults: &shape.defaults,
            config: &config,
            tool: &tool,
        },
    );
    config.guid = guid;
    let mut entries = vec![
        ("modelDescription.xml".to_string(), xml.into_bytes()),
        (format!("binaries/linux64/{id}.so"), binary),
        (
            format!("resources/{CONFIG_FILE}"),
            config.to_text().into_bytes(),
        ),
    ];
    if let Some(text) = file {
        entries.push((format!("resources/{MODEL_FILE}"), text.into_bytes()));
    }
    let out = create("out", &args.out)?;
    write_zip(out, &entries)
        .map_err(|e| Failure::Failed(format!("writing {}: {e}", args.out.display())))?;
    let size = std::fs::metadata(&args.out).map_or(0, |m| m.len());
    let _ = writeln!(
        io::stderr(),
        "{}: FMI 2.0 co-simulation FMU of {} ({}, {} internal steps of at most {} s), {} \
         variables, {size} bytes",
        args.out.display(),
        shape.name,
        if matches!(config.source, Source::File) {
            "interpreted"
        } else {
            "compiled"
        },
        config.integrator.name(),
        config.dt,
        config.variables
    );
    Ok(())
}

/// The model's shape, its source, and the model file's text when it is one.
fn shape(args: &FmuArgs) -> Result<(Shape, String, Option<String>), Failure> {
    if super::check::is_file(&args.model) {
        let path = Path::new(&args.model);
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::Usage(format!("{}: cannot read it: {e}", path.display())))?;
        let (program, info) = super::check::interpret(path)?;
        let measure = Measure {
            args,
            name: info.name.to_string(),
            description: info.description.to_string(),
            parameters: info.parameters,
            inputs: info.torques,
        };
        let shape = furuta::interpreted::visit(program, measure).map_err(Failure::Usage)??;
        return Ok((shape, text.clone(), Some(text)));
    }
    let entry = furuta::models::MODELS
        .iter()
        .find(|e| e.name == args.model)
        .ok_or_else(|| unknown_model(&args.model))?;
    let measure = Measure {
        args,
        name: entry.name.to_string(),
        description: entry.description.to_string(),
        parameters: &[],
        inputs: &[],
    };
    let shape =
        furuta::models::visit(entry.name, measure).ok_or_else(|| unknown_model(&args.model))??;
    Ok((shape, entry.source.to_string(), None))
}

/// Writes the entries as a zip (deflated).
fn write_zip<W: Write + Seek>(out: W, entries: &[(String, Vec<u8>)]) -> zip::result::ZipResult<()> {
    let mut zip = zip::ZipWriter::new(out);
    let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        let mode = if name.ends_with(".so") { 0o755 } else { 0o644 };
        zip.start_file(name.as_str(), options.unix_permissions(mode))?;
        zip.write_all(bytes)?;
    }
    zip.finish()?;
    Ok(())
}
