//! `--u-file`: inputs replayed from a CSV (`t` and one column per input, as `furuta excite`
//! writes it), held constant from each sample to the next or interpolated linearly.

use clap::ValueEnum;
use furuta::nalgebra::SVector;

use super::super::values::{csv_lines, CsvRow};
use super::super::Failure;

/// How the input runs between the file's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Between {
    /// Each value held until the next sample (a zero-order hold, as a sampled controller
    /// applies it).
    Hold,
    /// Straight lines between the samples.
    Linear,
}

/// The replayed inputs.
#[derive(Clone, Debug)]
pub struct Replay<const NU: usize> {
    t: Vec<f64>,
    u: Vec<SVector<f64, NU>>,
    between: Between,
}

impl<const NU: usize> Replay<NU> {
    /// Reads the file `path` (text `text`) with the columns `names` (the model's inputs; `u1`,
    /// `u2`, … also accepted).
    pub fn read(path: &str, text: &str, names: &[&str], between: Between) -> Result<Self, Failure> {
        let bad = |m: String| Failure::Usage(format!("--u-file {path}: {m}"));
        let (header, lines) = csv_lines(text).ok_or_else(|| bad("empty".into()))?;
        let col = |n: &str| header.iter().position(|h| *h == n);
        let tc = col("t").ok_or_else(|| bad("no column 't'".into()))?;
        let cols: Vec<usize> = names
            .iter()
            .enumerate()
            .map(|(k, n)| {
                col(n)
                    .or_else(|| col(&format!("u{}", k + 1)))
                    .ok_or_else(|| bad(format!("no column '{n}' (or 'u{}')", k + 1)))
            })
            .collect::<Result<_, _>>()?;
        let (mut t, mut u) = (Vec::new(), Vec::new());
        for (number, line) in lines {
            let row = CsvRow::new(number, line, &header);
            let cell = |c: usize| row.number(c).map_err(bad);
            let tk = cell(tc)?;
            if let Some(&last) = t.last() {
                if tk <= last {
                    return Err(bad(format!(
                        "line {}: time goes backwards (t = {tk} after {last})",
                        number + 1
                    )));
                }
            }
            t.push(tk);
            let v: Vec<f64> = cols.iter().map(|&c| cell(c)).collect::<Result<_, _>>()?;
            u.push(SVector::from_column_slice(&v));
        }
        if t.is_empty() {
            return Err(bad("no rows after the header".into()));
        }
        Ok(Replay { t, u, between })
    }

    /// The input at time `t`: the first value before the first sample, the last after the
    /// last.
    pub fn at(&self, t: f64) -> SVector<f64, NU> {
        let k = self.t.partition_point(|&s| s <= t);
        if k == 0 {
            return self.u[0];
        }
        if k == self.t.len() || self.between == Between::Hold {
            return self.u[k - 1];
        }
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let a = (t - t0) / (t1 - t0);
        self.u[k - 1] * (1.0 - a) + self.u[k] * a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_and_linear_inputs() {
        let text = "t,V\n0,1\n1,3\n2,-1\n";
        let h = Replay::<1>::read("f", text, &["V"], Between::Hold).unwrap();
        let l = Replay::<1>::read("f", text, &["V"], Between::Linear).unwrap();
        assert_eq!(h.at(0.5)[0], 1.0);
        assert_eq!(h.at(1.0)[0], 3.0);
        assert_eq!(l.at(0.5)[0], 2.0);
        assert_eq!(l.at(5.0)[0], -1.0);
        assert_eq!(l.at(-1.0)[0], 1.0);
        assert!(Replay::<1>::read("f", "t,V\n1,0\n0,1\n", &["V"], Between::Hold).is_err());
        assert!(Replay::<1>::read("f", "t,W\n1,0\n", &["V"], Between::Hold).is_err());
    }
}
