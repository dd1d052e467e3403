//! `furuta list`: the shipped models, one a line.

use std::io::{self, Write};

use super::Failure;

/// Writes one tab-separated line per model: name, degrees of freedom, manifold, description.
pub fn run() -> Result<(), Failure> {
    let mut out = io::BufWriter::new(io::stdout().lock());
    for e in furuta::models::MODELS {
        writeln!(
            out,
            "{}\t{}\t{}\t{}",
            e.name, e.dof, e.manifold, e.description
        )
        .map_err(Failure::stdout)?;
    }
    out.flush().map_err(Failure::stdout)
}
