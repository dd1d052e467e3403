//! What a Functional Mock-up Unit (FMI 2.0 co-simulation) of a furuta model is made of, shared by
//! the command line that writes it (`furuta fmu`) and the shared library that runs it
//! (the `furuta-fmu` crate): the variables and their value references ([`Layout`]), the run
//! settings the library reads from the FMU's resources ([`Config`]), and the
//! `modelDescription.xml` ([`model_description`]). Both sides compute the layout with the same
//! function from the same model metadata, so the value references they use agree; the library
//! checks the count and the GUID the description was written with.
//!
//! ```
//! use furuta::fmu::{Config, Layout, Role, Source};
//! use furuta::models::Conventional;
//! use furuta::Model;
//!
//! let layout = Layout::new(
//!     Conventional::<f64>::MANIFOLDS,
//!     Conventional::<f64>::PARAMETERS,
//!     Conventional::<f64>::TORQUES,
//! );
//! let names: Vec<&str> = layout.variables.iter().map(|v| v.name.as_str()).collect();
//! assert_eq!(&names[..6], ["m1", "m2", "L1", "L2", "g", "u"]);
//! assert_eq!(&names[6..10], ["q1_1", "q1_2", "q2_1", "q2_2"]);
//! assert_eq!(names.last(), Some(&"constraint_error"));
//! assert_eq!(layout.variables[6].role, Role::Q(0));
//! // The value reference is the index.
//! assert!(layout.variables.iter().enumerate().all(|(i, v)| v.value_reference as usize == i));
//!
//! let config = Config {
//!     source: Source::Model("conventional".into()),
//!     integrator: furuta::integrate::Method::Lgvi,
//!     dt: 1e-3,
//!     guid: "{0}".into(),
//!     variables: layout.variables.len(),
//!     q0: vec![1.0, 0.0, 0.0, -1.0],
//!     qdot0: vec![0.0; 4],
//! };
//! assert_eq!(Config::parse(&config.to_text()), Ok(config));
//! ```

use std::fmt::Write as _;

use crate::integrate::Method;
use crate::state::given::links;
use crate::{Manifold, ParameterInfo, ParameterKind};

/// The file in the FMU's `resources/` folder that holds the [`Config`].
pub const CONFIG_FILE: &str = "furuta.txt";
/// The file in `resources/` that holds the model file's source, for an interpreted model.
pub const MODEL_FILE: &str = "model.rs";
/// The version of the [`Config`] text (the library refuses another).
pub const CONFIG_FORMAT: u32 = 1;

/// What a variable of the FMU is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The model's parameter of this index (declaration order).
    Parameter(usize),
    /// Input of this index: the torques, then the motors' voltages.
    Input(usize),
    /// Ambient component of `q` of this index; its start value sets the initial state.
    Q(usize),
    /// Ambient component of `q̇` of this index; its start value sets the initial velocity.
    Qd(usize),
    /// The angle `θ = atan2(q_2, q_1)` of the S¹ link whose first component is at this offset,
    /// unwrapped over the run (counts revolutions).
    Angle(usize),
    /// The rate `ω = q_1 q̇_2 − q_2 q̇_1` of the S¹ link at this offset.
    Rate(usize),
    /// The total energy `T + U`.
    Energy,
    /// The largest of `| |q_i| − 1 |` and `|q_iᵀ q̇_i|` over the links.
    ConstraintError,
}

/// One scalar variable of the FMU.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its name in `modelDescription.xml`.
    pub name: String,
    /// Its value reference (its index in [`Layout::variables`]).
    pub value_reference: u32,
    /// What it is.
    pub role: Role,
    /// One line for the description.
    pub description: String,
    /// Its unit, when known (a name of [`UNITS`]).
    pub unit: Option<&'static str>,
    /// Its least valid value, when the kind has an inclusive one (`0` for inertias and
    /// dampings; masses, lengths, resistances and motor constants must be positive, which a
    /// `min` cannot say).
    pub min: Option<f64>,
}

/// The FMU's variables: the parameters, the inputs, `q` and `q̇` (named like the CSV columns of
/// `furuta simulate`: `q1_1`, …, `qdot1_1`, …), each S¹ link's angle and rate (`theta1`,
/// `omega1`, … by link number), `energy` and `constraint_error`, value references counting from
/// 0 in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The variables in value-reference order.
    pub variables: Vec<Variable>,
    /// Number of ambient coordinates.
    pub nq: usize,
}

/// The unit a parameter of `kind` is measured in (SI; `None` for `real`, whose unit the kind
/// does not say).
#[must_use]
pub fn parameter_unit(kind: ParameterKind) -> Option<&'static str> {
    match kind {
        ParameterKind::Mass => Some("kg"),
        ParameterKind::Length => Some("m"),
        ParameterKind::Inertia => Some("kg.m2"),
        ParameterKind::Damping => Some("N.m.s/rad"),
        ParameterKind::Resistance => Some("Ohm"),
        ParameterKind::MotorConstant => Some("N.m/A"),
        ParameterKind::Real => None,
    }
}

/// Every unit a variable may have, with its exponents of the SI base units and the radian
/// (`kg, m, s, A, rad`), as `modelDescription.xml` defines them.
pub const UNITS: &[(&str, [i32; 5])] = &[
    ("kg", [1, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0, 0]),
    ("N.m.s/rad", [1, 2, -1, 0, -1]),
    ("Ohm", [1, 2, -3, -2, 0]),
    ("N.m/A", [1, 2, -2, -1, 0]),
    ("N.m", [1, 2, -2, 0, 0]),
    ("V", [1, 2, -3, -1, 0]),
    ("1/s", [0, 0, -1, 0, 0]),
    ("rad", [0, 0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 0, 1]),
    ("J", [1, 2, -2, 0, 0]),
];

fn first_line(doc: &str) -> String {
    doc.lines().next().unwrap_or("").trim().to_string()
}

impl Layout {
    /// The layout of a model with these links, parameters and inputs.
    #[must_use]
    pub fn new<S: AsRef<str>>(
        manifolds: &[Manifold],
        parameters: &[ParameterInfo],
        inputs: &[S],
    ) -> Layout {
        let mut v: Vec<(String, Role, String, Option<&'static str>)> = Vec::new();
        let mut mins = Vec::new();
        for (i, p) in parameters.iter().enumerate() {
            let doc = first_line(p.doc);
            let description = if doc.is_empty() {
                format!("parameter ({})", p.kind.name())
            } else {
                format!("{doc} ({})", p.kind.name())
            };
            v.push((
                p.name.into(),
                Role::Parameter(i),
                description,
                parameter_unit(p.kind),
            ));
            mins.push(
                matches!(p.kind, ParameterKind::Inertia | ParameterKind::Damping).then_some(0.0),
            );
        }
        for (i, name) in inputs.iter().enumerate() {
            v.push((name.as_ref().into(), Role::Input(i), "input".into(), None));
        }
        let chain = links(manifolds);
        for (prefix, what) in [("q", "configuration"), ("qdot", "velocity")] {
            for l in &chain {
                for c in 1..=l.manifold.ambient() {
                    let i = l.offset + c - 1;
                    let role = if prefix == "q" {
                        Role::Q(i)
                    } else {
                        Role::Qd(i)
                    };
                    let unit = (prefix == "qdot").then_some("1/s");
                    let description = format!(
                        "{what}: component {c} of link {} ({}); its start value sets the initial state",
                        l.number,
                        l.manifold.name()
                    );
                    v.push((format!("{prefix}{}_{c}", l.number), role, description, unit));
                }
            }
        }
        for l in chain.iter().filter(|l| l.manifold == Manifold::S1) {
            let n = l.number;
            v.push((
                format!("theta{n}"),
                Role::Angle(l.offset),
                format!("angle atan2(q{n}_2, q{n}_1) of link {n}, unwrapped"),
                Some("rad"),
            ));
            v.push((
                format!("omega{n}"),
                Role::Rate(l.offset),
                format!("rate q{n}_1 qdot{n}_2 - q{n}_2 qdot{n}_1 of link {n}"),
                Some("rad/s"),
            ));
        }
        v.push((
            "energy".into(),
            Role::Energy,
            "total energy T + U".into(),
            Some("J"),
        ));
        v.push((
            "constraint_error".into(),
            Role::ConstraintError,
            "largest of ||q_i| - 1| and |q_i . qdot_i| over the links".into(),
            None,
        ));
        let variables = v
            .into_iter()
            .enumerate()
            .map(|(i, (name, role, description, unit))| Variable {
                name,
                value_reference: i as u32,
                role,
                description,
                unit,
                min: mins.get(i).copied().flatten(),
            })
            .collect();
        Layout {
            variables,
            nq: chain.iter().map(|l| l.manifold.ambient()).sum(),
        }
    }

    /// The variable with this value reference.
    #[must_use]
    pub fn get(&self, value_reference: u32) -> Option<&Variable> {
        self.variables.get(value_reference as usize)
    }
}

/// Which model an FMU runs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A shipped model, compiled into the library, by its name (`conventional`, …).
    Model(String),
    /// The model file [`MODEL_FILE`] in the resources, run by the interpreter.
    File,
}

/// The run settings of an FMU, in [`CONFIG_FILE`]: which model, the integrator and its step,
/// and the initial state its `q`/`q̇` start values give. Written as `key = value` lines
/// ([`Config::to_text`]), numbers in Rust's shortest round-trip form.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The model.
    pub source: Source,
    /// The integrator ([`Method::Lgvi`] or [`Method::Rk4`]).
    pub integrator: Method,
    /// The largest internal step, in seconds.
    pub dt: f64,
    /// The GUID of the model description.
    pub guid: String,
    /// The number of variables the description declares.
    pub variables: usize,
    /// Start values of `q`.
    pub q0: Vec<f64>,
    /// Start values of `q̇`.
    pub qdot0: Vec<f64>,
}

fn numbers(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn parse_numbers(key: &str, text: &str) -> Result<Vec<f64>, String> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("{key}: '{}' is not a number", x.trim()))
        })
        .collect()
}

impl Config {
    /// The settings as text.
    #[must_use]
    pub fn to_text(&self) -> String {
        let source = match &self.source {
            Source::Model(name) => format!("model = {name}"),
            Source::File => format!("file = {MODEL_FILE}"),
        };
        format!(
            "# furuta FMU settings\nformat = {CONFIG_FORMAT}\n{source}\nintegrator = {}\n\
             dt = {:?}\nguid = {}\nvariables = {}\nq0 = {}\nqdot0 = {}\n",
            self.integrator.name(),
            self.dt,
            self.guid,
            self.variables,
            numbers(&self.q0),
            numbers(&self.qdot0)
        )
    }

    /// Reads settings written by [`to_text`](Config::to_text).
    ///
    /// # Errors
    /// A message naming the missing or malformed key.
    pub fn parse(text: &str) -> Result<Config, String> {
        let mut map = std::collections::HashMap::new();
        for line in text.lines().map(str::trim) {
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let (k, v) = line
                .split_once('=')
                .ok_or_else(|| format!("'{line}' is not 'key = value'"))?;
            map.insert(k.trim().to_string(), v.trim().to_string());
        }
        let get = |k: &str| {
            map.get(k)
                .ok_or_else(|| format!("no '{k}' in {CONFIG_FILE}"))
        };
        let format: u32 = get("format")?
            .parse()
            .map_err(|_| "bad 'format'".to_string())?;
        if format != CONFIG_FORMAT {
            return Err(format!(
                "{CONFIG_FILE} has format {format}; this library reads format {CONFIG_FORMAT} \
                 (write the FMU again with the same furuta)"
            ));
        }
        let source = match (map.get("model"), map.get("file")) {
            (Some(name), None) => Source::Model(name.clone()),
            (None, Some(file)) if file == MODEL_FILE => Source::File,
            _ => {
                return Err(format!(
                    "{CONFIG_FILE} needs one of 'model' or 'file = {MODEL_FILE}'"
                ))
            }
        };
        let integrator = match Method::from_name(get("integrator")?) {
            Some(m @ (Method::Lgvi | Method::Rk4)) => m,
            _ => return Err(format!("integrator '{}': lgvi or rk4", get("integrator")?)),
        };
        let dt: f64 = get("dt")?.parse().map_err(|_| "bad 'dt'".to_string())?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("dt = {dt}: the step must be positive and finite"));
        }
        Ok(Config {
            source,
            integrator,
            dt,
            guid: get("guid")?.clone(),
            variables: get("variables")?
                .parse()
                .map_err(|_| "bad 'variables'".to_string())?,
            q0: parse_numbers("q0", get("q0")?)?,
            qdot0: parse_numbers("qdot0", get("qdot0")?)?,
        })
    }
}

/// What `modelDescription.xml` says besides the layout.
#[derive(Clone, Debug)]
pub struct Description<'a> {
    /// The model's name (`modelName`).
    pub model_name: &'a str,
    /// One line about it.
    pub description: &'a str,
    /// The `modelIdentifier`: the shared library's file name without `.so`, a C identifier.
    pub identifier: &'a str,
    /// The unit of each input (`N.m` for a torque, `V` for a motor voltage).
    pub input_units: &'a [&'static str],
    /// The parameters' start values (the model's defaults), in declaration order.
    pub defaults: &'a [f64],
    /// The run settings (integrator, step, start values; its GUID is ignored here).
    pub config: &'a Config,
    /// The tool that wrote it (`generationTool`).
    pub tool: &'a str,
}

/// `s` with the five XML special characters escaped, and control characters dropped.
#[must_use]
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A GUID for a model description: two 64-bit FNV-1a hashes of its text, so that the same model
/// and settings always give the same GUID, and any change gives another.
#[must_use]
pub fn guid_of(text: &str) -> String {
    let fnv = |seed: u64| {
        text.bytes().fold(seed, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The placeholder the GUID takes while the description is hashed.
const GUID_SLOT: &str = "@GUID@";

/// The `modelDescription.xml` of an FMU with `layout`, and its GUID (a hash of the text).
#[must_use]
pub fn model_description(layout: &Layout, d: &Description<'_>) -> (String, String) {
    let mut x = String::new();
    let c = d.config;
    let _ = write!(
        x,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"2.0\" \
         modelName=\"{}\" guid=\"{GUID_SLOT}\" description=\"{}\" generationTool=\"{}\" \
         variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n",
        xml_escape(d.model_name),
        xml_escape(d.description),
        xml_escape(d.tool)
    );
    let _ = writeln!(
        x,
        "  <CoSimulation modelIdentifier=\"{}\" canHandleVariableCommunicationStepSize=\"true\" \
         canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" \
         canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" \
         canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>",
        xml_escape(d.identifier)
    );
    units(&mut x, layout, d.input_units);
    x.push_str(
        "  <LogCategories>\n    <Category name=\"logStatusError\" description=\"refused calls \
         and failed steps\"/>\n    <Category name=\"logStatusWarning\" description=\"initial \
         states projected onto the manifold\"/>\n    <Category name=\"logAll\" \
         description=\"everything\"/>\n  </LogCategories>\n",
    );
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"{:?}\"/>",
        c.dt
    );
    variables(&mut x, layout, d);
    structure(&mut x, layout);
    x.push_str("</fmiModelDescription>\n");
    let guid = guid_of(&x);
    (x.replace(GUID_SLOT, &guid), guid)
}

fn unit_of(v: &Variable, input_units: &[&'static str]) -> Option<&'static str> {
    match v.role {
        Role::Input(i) => input_units.get(i).copied(),
        _ => v.unit,
    }
}

fn units(x: &mut String, layout: &Layout, input_units: &[&'static str]) {
    let used: Vec<&str> = UNITS
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| {
            layout
                .variables
                .iter()
                .any(|v| unit_of(v, input_units) == Some(n))
        })
        .collect();
    if used.is_empty() {
        return;
    }
    x.push_str("  <UnitDefinitions>\n");
    for (name, e) in UNITS.iter().filter(|(n, _)| used.contains(n)) {
        let mut base = String::new();
        for (sym, k) in ["kg", "m", "s", "A", "rad"].iter().zip(e) {
            if *k != 0 {
                let _ = write!(base, " {sym}=\"{k}\"");
            }
        }
        let _ = writeln!(
            x,
            "    <Unit name=\"{}\">\n      <BaseUnit{base}/>\n    </Unit>",
            xml_escape(name)
        );
    }
    x.push_str("  </UnitDefinitions>\n");
}

fn variables(x: &mut String, layout: &Layout, d: &Description<'_>) {
    x.push_str("  <ModelVariables>\n");
    for v in &layout.variables {
        let (causality, variability, initial, start) = match v.role {
            Role::Parameter(i) => (
                "parameter",
                "tunable",
                Some("exact"),
                d.defaults.get(i).copied(),
            ),
            Role::Input(_) => ("input", "continuous", None, Some(0.0)),
            Role::Q(i) => (
                "output",
                "continuous",
                Some("exact"),
                d.config.q0.get(i).copied(),
            ),
            Role::Qd(i) => (
                "output",
                "continuous",
                Some("exact"),
                d.config.qdot0.get(i).copied(),
            ),
            _ => ("output", "continuous", Some("calculated"), None),
        };
        let _ = write!(
            x,
            "    <!-- {} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" \
             description=\"{}\" causality=\"{causality}\" variability=\"{variability}\"",
            v.value_reference + 1,
            xml_escape(&v.name),
            v.value_reference,
            xml_escape(&v.description)
        );
        if let Some(i) = initial {
            let _ = write!(x, " initial=\"{i}\"");
        }
        x.push_str(">\n      <Real");
        if let Some(u) = unit_of(v, d.input_units) {
            let _ = write!(x, " unit=\"{}\"", xml_escape(u));
        }
        if let Some(m) = v.min {
            let _ = write!(x, " min=\"{m:?}\"");
        }
        if let Some(s) = start {
            let _ = write!(x, " start=\"{s:?}\"");
        }
        x.push_str("/>\n    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");
}

fn structure(x: &mut String, layout: &Layout) {
    let outputs: Vec<&Variable> = layout
        .variables
        .iter()
        .filter(|v| !matches!(v.role, Role::Parameter(_) | Role::Input(_)))
        .collect();
    x.push_str("  <ModelStructure>\n    <Outputs>\n");
    for v in &outputs {
        let _ = writeln!(x, "      <Unknown index=\"{}\"/>", v.value_reference + 1);
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for v in outputs
        .iter()
        .filter(|v| !matches!(v.role, Role::Q(_) | Role::Qd(_)))
    {
        let _ = writeln!(x, "      <Unknown index=\"{}\"/>", v.value_reference + 1);
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n");
}
