//! Readers of flag values, below every subcommand and the shared flags: comma-separated
//! numbers, `NAME=VALUE` lists, output files and the CSV files flags name, each failing with a
//! usage error that names its flag.

use std::fs::File;
use std::path::Path;

use super::Failure;

/// A comma-separated list of finite numbers, the value of `--flag`.
pub fn numbers(flag: &str, text: &str) -> Result<Vec<f64>, Failure> {
    text.split(',')
        .map(|s| {
            let s = s.trim();
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(Failure::Usage(format!(
                    "--{flag} {text}: '{s}' is not a finite number"
                ))),
            }
        })
        .collect()
}

/// `NAME=VALUE,...`, the value of `--params`.
pub fn parameter_list(text: &str) -> Result<Vec<(String, f64)>, Failure> {
    text.split(',')
        .map(|item| {
            let Some((name, value)) = item.split_once('=') else {
                return Err(Failure::Usage(format!(
                    "--params {text}: '{item}' is not NAME=VALUE"
                )));
            };
            let (name, value) = (name.trim(), value.trim());
            match value.parse::<f64>() {
                Ok(v) if !name.is_empty() => Ok((name.to_string(), v)),
                Ok(_) => Err(Failure::Usage(format!(
                    "--params {text}: '{item}' has no parameter name"
                ))),
                Err(_) => Err(Failure::Usage(format!(
                    "--params {text}: '{value}' (for {name}) is not a number"
                ))),
            }
        })
        .collect()
}

/// Creates the output file of `--flag`; failing to is a usage error.
pub fn create(flag: &str, path: &Path) -> Result<File, Failure> {
    File::create(path).map_err(|e| {
        Failure::Usage(format!(
            "--{flag} {}: cannot create it: {e}",
            path.display()
        ))
    })
}

/// One data line of a CSV a command reads, with the header it is read against.
pub struct CsvRow<'a, 'h> {
    index: usize,
    cells: Vec<&'a str>,
    header: &'h [&'h str],
}

impl<'a, 'h> CsvRow<'a, 'h> {
    /// The line at `index` (0-based, as [`csv_lines`] numbers it), split into trimmed cells.
    pub fn new(index: usize, line: &'a str, header: &'h [&'h str]) -> Self {
        CsvRow {
            index,
            cells: line.split(',').map(str::trim).collect(),
            header,
        }
    }

    /// The line's number in the file, 1-based, for messages.
    pub fn line(&self) -> usize {
        self.index + 1
    }

    /// How many cells the line has.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// The finite number in column `c`, or a message naming the line and the column (a line
    /// too short for `c` is named by its count of cells against the header's).
    pub fn number(&self, c: usize) -> Result<f64, String> {
        let Some(s) = self.cells.get(c) else {
            return Err(format!(
                "line {}: {} cells, the header has {}",
                self.line(),
                self.cells.len(),
                self.header.len()
            ));
        };
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!(
                "line {}: '{s}' in column '{}' is not a finite number",
                self.line(),
                self.header.get(c).copied().unwrap_or("?")
            )),
        }
    }
}

/// The CSV `text`: its header's trimmed names, and the other non-empty lines with their line
/// index (from 0, the header's included); `None` when it has no non-empty line.
pub fn csv_lines(text: &str) -> Option<(Vec<&str>, impl Iterator<Item = (usize, &str)>)> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next()?;
    Some((header.split(',').map(str::trim).collect(), lines))
}
