//! The CSV of a recording: `t`, the configuration (ambient or S¹ angles) and the inputs.

use furuta::identify::Recording;
use furuta::nalgebra::SVector;
use furuta::{Manifold, Model};

use super::super::state;
use super::super::values::{csv_lines, CsvRow};
use super::super::Failure;

/// Where each part of a sample is in a row.
struct Columns {
    t: usize,
    /// Per link: the ambient columns, or the angle column of an S¹ link.
    links: Vec<Result<Vec<usize>, usize>>,
    inputs: Vec<usize>,
}

/// Finds the columns of `M`'s recording in `header`.
fn columns<M, const NQ: usize, const NU: usize>(header: &[&str]) -> Result<Columns, String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let column = |n: &str| header.iter().position(|h| *h == n);
    let t = column("t").ok_or("no column 't'")?;
    let mut links = Vec::new();
    for l in state::links(M::MANIFOLDS) {
        let ambient: Option<Vec<usize>> = (1..=l.manifold.ambient())
            .map(|c| column(&format!("q{}_{c}", l.number)))
            .collect();
        let angle = column(&format!("angle{}", l.number));
        links.push(match (ambient, angle, l.manifold) {
            (Some(a), _, _) => Ok(a),
            (None, Some(a), Manifold::S1) => Err(a),
            _ => {
                let also = if l.manifold == Manifold::S1 {
                    format!(" or angle{}", l.number)
                } else {
                    String::new()
                };
                return Err(format!(
                    "no columns q{n}_1..q{n}_{d}{also} for link {n} (the model is {})",
                    state::layout(M::MANIFOLDS),
                    n = l.number,
                    d = l.manifold.ambient()
                ));
            }
        });
    }
    let torques = state::meta::<M, NQ, NU>().torques;
    let inputs = torques
        .iter()
        .enumerate()
        .map(|(k, n)| {
            column(n)
                .or_else(|| column(&format!("u{}", k + 1)))
                .ok_or_else(|| format!("no column '{n}' (or 'u{}') for the input {n}", k + 1))
        })
        .collect::<Result<_, _>>()?;
    Ok(Columns { t, links, inputs })
}

/// Reads the recording in `text` (the file `csv`, for messages).
pub fn read<M, const NQ: usize, const NU: usize>(
    csv: &str,
    text: &str,
) -> Result<Recording<NQ, NU>, Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let bad = |msg: String| Failure::Usage(format!("--data {csv}: {msg}"));
    let (header, lines) = csv_lines(text).ok_or_else(|| bad("empty".into()))?;
    let cols = columns::<M, NQ, NU>(&header).map_err(bad)?;
    let mut rec = Recording::default();
    for (number, line) in lines {
        let row = CsvRow::new(number, line, &header);
        let cell = |c: usize| row.number(c).map_err(bad);
        let mut q = Vec::with_capacity(NQ);
        for l in &cols.links {
            match l {
                Ok(cs) => {
                    for &c in cs {
                        q.push(cell(c)?);
                    }
                }
                Err(c) => {
                    let a = cell(*c)?;
                    q.extend([a.cos(), a.sin()]);
                }
            }
        }
        let u: Vec<f64> = cols
            .inputs
            .iter()
            .map(|&c| cell(c))
            .collect::<Result<_, _>>()?;
        rec.push(
            cell(cols.t)?,
            SVector::from_column_slice(&q),
            SVector::from_column_slice(&u),
        );
    }
    if rec.t.is_empty() {
        return Err(bad("no rows after the header".into()));
    }
    rec.check(M::MANIFOLDS).map_err(|e| bad(e.to_string()))?;
    Ok(rec)
}
