//! `furuta new NAME [--links S1,S2,…]`: a commented model-file skeleton, ready to edit and to
//! check with `furuta check`.

use std::fs::OpenOptions;
use std::io::{self, Write};
use std::path::PathBuf;

use clap::Args;

use super::Failure;

/// Arguments of `new`.
#[derive(Debug, Args)]
pub struct NewArgs {
    /// The model's name, e.g. `double-arm` (letters, digits, `-` and `_`, starting with a
    /// letter); the Rust type is its CamelCase form (`DoubleArm`).
    pub name: String,
    /// The links in chain order, each S1 or S2 (default S1,S1: an arm and a pendulum).
    #[arg(long, value_name = "S1,S2,...", default_value = "S1,S1")]
    pub links: String,
    /// Write the file here (refusing to overwrite one) instead of standard output.
    #[arg(long, value_name = "FILE.rs")]
    pub out: Option<PathBuf>,
}

/// Runs `new` with `args`.
pub fn run(args: &NewArgs) -> Result<(), Failure> {
    let type_name = type_name(&args.name)?;
    let links = links(&args.links)?;
    let text = skeleton(&args.name, &type_name, &links);
    match &args.out {
        None => {
            let mut out = io::stdout().lock();
            out.write_all(text.as_bytes()).map_err(Failure::stdout)?;
            out.flush().map_err(Failure::stdout)
        }
        Some(path) => {
            let mut file = OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
                .map_err(|e| {
                    Failure::Usage(format!("--out {}: cannot create it: {e}", path.display()))
                })?;
            file.write_all(text.as_bytes())
                .map_err(|e| Failure::Failed(format!("writing {}: {e}", path.display())))
        }
    }
}

/// `double-arm` → `DoubleArm`.
fn type_name(name: &str) -> Result<String, Failure> {
    let ok = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !ok {
        return Err(Failure::Usage(format!(
            "'{name}' is not a model name: use letters, digits, '-' and '_', starting with a letter"
        )));
    }
    Ok(name
        .split(['-', '_'])
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            let first = c.next().map(|f| f.to_ascii_uppercase());
            first.into_iter().chain(c).collect::<String>()
        })
        .collect())
}

/// A link's manifold, as the DSL spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    S1,
    S2,
}

/// `S1,S2,…`.
fn links(text: &str) -> Result<Vec<Kind>, Failure> {
    text.split(',')
        .map(|s| match s.trim().to_ascii_uppercase().as_str() {
            "S1" => Ok(Kind::S1),
            "S2" => Ok(Kind::S2),
            other => Err(Failure::Usage(format!(
                "--links {text}: '{other}' is not S1 or S2"
            ))),
        })
        .collect()
}

/// The model file.
fn skeleton(name: &str, type_name: &str, links: &[Kind]) -> String {
    let n = links.len();
    let mut s = String::new();
    s += "// A furuta model file. Check it with `furuta check FILE.rs`, see its equations with\n";
    s += "// `furuta show FILE.rs`; to ship it, put it beside models/conventional.rs and add a line\n";
    s += "// to the `models!` list in models/lib.rs.\n";
    s += "furuta_core::pendulum! {\n";
    s += &format!(
        "    /// The {name} pendulum: a chain of {n} link{} on {} (describe it here; the first\n",
        if n == 1 { "" } else { "s" },
        links
            .iter()
            .map(|k| format!("{k:?}"))
            .collect::<Vec<_>>()
            .join(" × ")
    );
    s += "    /// paragraph is the model's one-line description).\n";
    s += &format!("    pub model {type_name} {{\n");
    s += "        // Scalars with a kind (`mass` and `length` positive, `real` any finite number) and\n";
    s += "        // a default; `--params NAME=VALUE` changes them at run time.\n";
    s += "        parameters {\n";
    for k in 1..=n {
        s += &format!("            /// Point mass at the tip of link {k} [kg].\n");
        s += &format!("            m{k}: mass = 0.1,\n");
        s += &format!("            /// Length of link {k} [m].\n");
        s += &format!("            L{k}: length = 0.25,\n");
    }
    s += "            /// Acceleration of gravity [m/s²].\n";
    s += "            g: real = 9.81,\n";
    s += "        }\n";
    s += "        // In chain order: S1 is a unit vector of R², S2 one of R³.\n";
    s += "        links {\n";
    for (i, k) in links.iter().enumerate() {
        let what = match k {
            Kind::S1 if i == 0 => "Direction of link 1 in the horizontal plane.",
            Kind::S1 => "Direction of the link in its vertical plane.",
            Kind::S2 => "Direction of the link in space.",
        };
        s += &format!("            /// {what}\n");
        s += &format!("            q{}: {k:?},\n", i + 1);
    }
    s += "        }\n";
    s += "        // Point masses `name: mass at position` (R³, the third axis vertical). Write positions\n";
    s += "        // with the parameters, the links, C = [e1 e2] (3×2), D = [0 e3] (3×2), S (rotation by\n";
    s += "        // +90°), I, e1, e2, e3, the hat map S(v), +, -, * and ^T.\n";
    s += "        masses {\n";
    let mut position = String::new();
    for (i, k) in links.iter().enumerate() {
        let j = i + 1;
        let term = match (k, i) {
            (Kind::S1, 0) => format!("L{j} * C * q{j}"),
            (Kind::S2, _) => format!("L{j} * q{j}"),
            // In the vertical plane orthogonal to the previous S¹ link (the conventional
            // pendulum's form), or the e1–e3 plane after an S² link.
            (Kind::S1, _) if links[i - 1] == Kind::S1 => {
                format!("L{j} * ((e1^T * q{j}) * C * S * q{i} + D * q{j})")
            }
            (Kind::S1, _) => format!("L{j} * ((e1^T * q{j}) * C * e1 + D * q{j})"),
        };
        position = if position.is_empty() {
            term
        } else {
            format!("{position} + {term}")
        };
        s += &format!("            tip{j}: m{j} at {position},\n");
    }
    s += "        }\n";
    s += "        // Adds U = Σ m g e3ᵀ x; delete for a chain without gravity.\n";
    s += "        gravity g;\n";
    if links[0] == Kind::S1 {
        s += "        // Torques about the vertical axis on S1 links, in input order.\n";
        s += "        torques {\n";
        s += "            /// Torque on link 1 [N m].\n";
        s += "            u on q1,\n";
        s += "        }\n";
    } else {
        s += "        // Torques act on S1 links only (`torques { u on q1 }`); this chain has none first.\n";
    }
    s += "    }\n";
    s += "}\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_camel_case() {
        assert_eq!(type_name("double-arm").ok(), Some("DoubleArm".into()));
        assert_eq!(type_name("my_rig2").ok(), Some("MyRig2".into()));
        assert!(type_name("2x").is_err());
        assert!(type_name("a b").is_err());
    }
}
