//! `furuta check FILE.rs` and `furuta show FILE.rs`: the DSL compiler (furuta-codegen, a plain
//! library) run on a model file at run time, so that a new model's mistakes and equations are
//! seen without adding it to the workspace and rebuilding.

use std::io::{self, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use clap::Args;
use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, Config};
use furuta::interpreted::{Info, Program};
use proc_macro2::{LineColumn, TokenStream};
use std::sync::Arc;

use super::{Failure, Format};

/// Arguments of `check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A model file: one `furuta_core::pendulum! { … }` (as `furuta new` writes).
    pub file: PathBuf,
}

/// Whether `show`'s argument names a model file rather than a shipped model.
pub fn is_file(arg: &str) -> bool {
    arg.ends_with(".rs") || arg.contains('/') || arg.contains('\\')
}

/// Runs `check`: prints `FILE: model NAME (…): ok` or the diagnostics with source snippets.
pub fn run(args: &CheckArgs) -> Result<(), Failure> {
    let derived = compile(&args.file)?;
    let first = derived.text.lines().next().unwrap_or_default().to_string();
    let mut out = io::stdout().lock();
    writeln!(out, "{}: ok", args.file.display()).map_err(Failure::stdout)?;
    if !first.is_empty() {
        writeln!(out, "{first}").map_err(Failure::stdout)?;
    }
    out.flush().map_err(Failure::stdout)
}

/// Runs `show FILE.rs`: the derived forms of the model in the file.
pub fn show(path: &Path, format: Format) -> Result<(), Failure> {
    let text = if format == Format::Html {
        run_compiler(path, Program::from_tokens)?.html().to_string()
    } else {
        let d = compile(path)?;
        match format {
            Format::Text => d.text,
            Format::Latex => d.latex,
            _ => d.rust,
        }
    };
    let mut out = io::BufWriter::new(io::stdout().lock());
    out.write_all(text.as_bytes()).map_err(Failure::stdout)?;
    if !text.ends_with('\n') {
        out.write_all(b"\n").map_err(Failure::stdout)?;
    }
    out.flush().map_err(Failure::stdout)
}

/// Reads, parses and derives the model in `path`; on errors prints them with snippets on stderr
/// and fails (exit status 1).
fn compile(path: &Path) -> Result<furuta_codegen::Derived, Failure> {
    run_compiler(path, furuta_codegen::derive)
}

/// The model in `path` compiled to the interpreter's tapes, with its metadata (leaked: one model
/// file per process), and registered as the process's interpreted model; errors as [`compile`]
/// reports them.
pub fn interpret(path: &Path) -> Result<(Arc<Program>, Info), Failure> {
    let program = Arc::new(run_compiler(path, Program::from_tokens)?);
    let info = Info::leak(&program);
    super::state::set_interpreted(info);
    Ok((program, info))
}

/// Reads the model in `path` and hands its macro input to `stage`; on errors prints them with
/// snippets on stderr and fails (exit status 1).
#[allow(clippy::result_large_err)]
fn run_compiler<T>(
    path: &Path,
    stage: impl FnOnce(TokenStream) -> Result<T, syn::Error>,
) -> Result<T, Failure> {
    let source = std::fs::read_to_string(path)
        .map_err(|e| Failure::Usage(format!("{}: cannot read it: {e}", path.display())))?;
    let name = path.display().to_string();
    let file = SimpleFile::new(name.clone(), source.as_str());
    let errors: Vec<(String, Range<usize>)> = match model_tokens(&source) {
        Err(e) => vec![e],
        Ok(None) => {
            return Err(Failure::Usage(format!(
                "{name}: no `pendulum! {{ … }}` in it (see `furuta new`)"
            )))
        }
        Ok(Some(body)) => {
            let mut input: TokenStream = "::furuta_core;".parse().expect("a path parses");
            input.extend(body);
            match stage(input) {
                Ok(d) => return Ok(d),
                Err(e) => e
                    .into_iter()
                    .map(|e| (e.to_string(), range(&source, &e)))
                    .collect(),
            }
        }
    };
    let mut err = io::stderr().lock();
    for (message, span) in &errors {
        let diagnostic = Diagnostic::error()
            .with_message(message)
            .with_labels(vec![Label::primary((), span.clone())]);
        let text = term::emit_into_string(&Config::default(), &file, &diagnostic)
            .unwrap_or_else(|_| format!("error: {message}\n"));
        let _ = err.write_all(text.as_bytes());
    }
    let n = errors.len();
    Err(Failure::Failed(format!(
        "{name}: {n} error{} in the model",
        if n == 1 { "" } else { "s" }
    )))
}

/// The tokens inside the file's `pendulum! { … }`, `None` without one, or a syntax error.
fn model_tokens(source: &str) -> Result<Option<TokenStream>, (String, Range<usize>)> {
    let file = syn::parse_file(source).map_err(|e| (e.to_string(), range(source, &e)))?;
    Ok(file.items.into_iter().find_map(|item| match item {
        syn::Item::Macro(m)
            if m.mac
                .path
                .segments
                .last()
                .is_some_and(|s| s.ident == "pendulum") =>
        {
            Some(m.mac.tokens)
        }
        _ => None,
    }))
}

/// The byte range of an error's span in `source`.
fn range(source: &str, e: &syn::Error) -> Range<usize> {
    let span = e.span();
    let start = offset(source, span.start());
    let end = offset(source, span.end()).max(start);
    start..end
}

/// The byte offset of a line (1-based) and column (0-based, in characters) in `source`.
fn offset(source: &str, at: LineColumn) -> usize {
    let mut line_start = 0;
    for (i, line) in source.split_inclusive('\n').enumerate() {
        if i + 1 == at.line {
            return line_start
                + line
                    .char_indices()
                    .nth(at.column)
                    .map_or(line.len(), |(b, _)| b);
        }
        line_start += line.len();
    }
    source.len()
}
