//! `furuta show`: a model's derived forms or its generated Rust.

use std::io::{self, Write};

use furuta::models::Visitor;
use furuta::Model;

use super::{unknown_model, Failure, Format};

/// Picks the requested form off the model's constants.
struct Form(Format);

impl Visitor for Form {
    type Output = &'static str;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        _name: &'static str,
        _model: M,
    ) -> &'static str
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        match self.0 {
            Format::Text => M::DERIVED_TEXT,
            Format::Latex => M::DERIVED_LATEX,
            Format::Rust | Format::Html => M::GENERATED_RUST,
        }
    }
}

/// Prints `format` of the model called `model`.
pub fn run(model: &str, format: Format) -> Result<(), Failure> {
    if format == Format::Html {
        return html(model);
    }
    let text = furuta::models::visit(model, Form(format)).ok_or_else(|| unknown_model(model))?;
    // `GENERATED_RUST` is the tokens' text; it is formatted for reading here.
    let formatted;
    let text = if format == Format::Rust {
        formatted = furuta_codegen::emit::pretty_source(text);
        formatted.as_str()
    } else {
        text
    };
    let mut out = io::BufWriter::new(io::stdout().lock());
    out.write_all(text.as_bytes()).map_err(Failure::stdout)?;
    if !text.ends_with('\n') {
        out.write_all(b"\n").map_err(Failure::stdout)?;
    }
    out.flush().map_err(Failure::stdout)
}

/// Prints the HTML page of the shipped model called `model`: its file, embedded in the registry,
/// through the compiler and the MathML renderer.
fn html(model: &str) -> Result<(), Failure> {
    let entry = furuta::models::MODELS
        .iter()
        .find(|e| e.name == model)
        .ok_or_else(|| unknown_model(model))?;
    let program = furuta::interpreted::Program::from_source(entry.source)
        .map_err(|e| Failure::Failed(format!("{model}: {e}")))?;
    let mut out = io::BufWriter::new(io::stdout().lock());
    out.write_all(program.html().as_bytes())
        .map_err(Failure::stdout)?;
    out.flush().map_err(Failure::stdout)
}
