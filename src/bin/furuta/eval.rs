//! `furuta eval`: forward dynamics and energy for states given as JSON lines.

use std::io::{self, BufRead, BufReader, Read, Write};

use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::Model;
use serde_json::{Map, Value};

use super::state::{self, Link};
use super::{unknown_model, Failure};

/// The long help of `furuta eval`.
pub const LONG_HELP: &str = "\
Evaluate a model's forward dynamics and energy on JSON lines read from standard input.

Each input line is one state:
  {\"q\": [...], \"qdot\": [...], \"u\": [...], \"params\": {\"name\": value, ...}}
q and qdot hold the ambient components link by link (2 per S1 link, 3 per S2 link); u holds the
inputs (the torques in declaration order, then the motors' voltages) and may be omitted only
for a model without inputs; params may be
omitted, and parameters it leaves out take the model's defaults.

Each answer is one line: {\"qddot\": [...], \"energy\": E}. With --jacobian it also has
\"jacobian\": {\"q\": [[...], ...], \"qdot\": [[...], ...], \"u\": [[...], ...]}, the exact
Jacobians of qddot (row i is component i of qddot; only their action on directions tangent to
the manifold is intrinsic). A line that is not valid (bad JSON,
an unknown field, wrong lengths, a link of q whose length is off 1 by more than 1e-9, a link of
qdot whose dot product with q is beyond 1e-9 times max(1, |qdot link|), an unknown parameter, a non-positive mass or length,
a number out of range, a non-finite result) is answered with {\"error\": \"line N: ...\"} and the
following lines are still answered; the exit status is then 1. Empty lines are skipped.";

/// Answers every line of standard input for the model called `model`.
pub fn run(model: &str, jacobian: bool) -> Result<(), Failure> {
    let output = io::BufWriter::new(io::stdout().lock());
    answer_lines(model, io::stdin().lock(), output, jacobian)
}

/// Answers every line of `input` on `output` for the model called `model` (the loop of
/// [`run`]; also the entry of the `eval` fuzz target).
pub(crate) fn answer_lines<R: Read, W: Write>(
    model: &str,
    input: R,
    output: W,
    jacobian: bool,
) -> Result<(), Failure> {
    let input = BufReader::with_capacity(1 << 16, input);
    furuta::models::visit(
        model,
        Eval {
            input,
            output,
            jacobian,
        },
    )
    .ok_or_else(|| unknown_model(model))?
}

/// The visitor that runs the answering loop with the model's types.
struct Eval<R, W> {
    input: BufReader<R>,
    output: W,
    jacobian: bool,
}

/// Answers every line of standard input for the model in the file `path`, interpreted.
pub fn run_file(path: &std::path::Path, jacobian: bool) -> Result<(), Failure> {
    let (program, info) = super::check::interpret(path)?;
    let input = BufReader::with_capacity(1 << 16, io::stdin().lock());
    let output = io::BufWriter::new(io::stdout().lock());
    let eval = Eval {
        input,
        output,
        jacobian,
    };
    furuta::interpreted::visit(program, Interpreted(eval, info.name)).map_err(Failure::Usage)?
}

/// The answering loop on an interpreted model, and the model's name.
struct Interpreted<R, W>(Eval<R, W>, &'static str);

impl<R: Read, W: Write> furuta::interpreted::Visitor for Interpreted<R, W> {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        self.0.answer_all(self.1, model)
    }
}

impl<R: Read, W: Write> Visitor for Eval<R, W> {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        model: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        self.answer_all(name, model)
    }
}

impl<R: Read, W: Write> Eval<R, W> {
    /// Answers every line for `model` (called `name`).
    fn answer_all<M, const NQ: usize, const NU: usize>(
        mut self,
        name: &'static str,
        model: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let links = state::links(M::MANIFOLDS);
        let mut buf = Vec::new();
        let (mut line_no, mut answered, mut failed) = (0usize, 0usize, 0usize);
        loop {
            buf.clear();
            let n = self
                .input
                .read_until(b'\n', &mut buf)
                .map_err(|e| Failure::Failed(format!("reading standard input: {e}")))?;
            if n == 0 {
                break;
            }
            line_no += 1;
            let reply = match std::str::from_utf8(&buf) {
                Ok(line) if line.trim().is_empty() => None,
                Ok(line) => Some(answer::<M, NQ, NU>(
                    &model,
                    name,
                    &links,
                    line.trim(),
                    self.jacobian,
                )),
                Err(e) => Some(Err(format!("the line is not UTF-8 ({e})"))),
            };
            if let Some(reply) = reply {
                answered += 1;
                match reply {
                    Ok(json) => writeln!(self.output, "{json}"),
                    Err(msg) => {
                        failed += 1;
                        writeln!(
                            self.output,
                            "{{\"error\":{}}}",
                            json_string(&format!("line {line_no}: {msg}"))
                        )
                    }
                }
                .map_err(Failure::stdout)?;
            }
            // Flush whenever the next read may wait, so that a process feeding states one at a
            // time gets each answer at once.
            if self.input.buffer().is_empty() {
                self.output.flush().map_err(Failure::stdout)?;
            }
        }
        self.output.flush().map_err(Failure::stdout)?;
        if failed > 0 {
            return Err(Failure::Failed(format!(
                "{failed} of {answered} lines had errors (see the error lines on standard output)"
            )));
        }
        Ok(())
    }
}

/// A JSON string literal.
fn json_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"unprintable message\"".to_string())
}

/// A JSON number (every caller has checked that `x` is finite).
fn json_number(x: f64) -> String {
    serde_json::to_string(&x).unwrap_or_else(|_| "null".to_string())
}

/// At most 60 characters of a JSON value, for messages.
fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() <= 60 {
        s
    } else {
        let head: String = s.chars().take(57).collect();
        format!("{head}...")
    }
}

/// The array of numbers under `key`, if present.
fn numbers(obj: &Map<String, Value>, key: &str) -> Result<Option<Vec<f64>>, String> {
    let Some(v) = obj.get(key) else {
        return Ok(None);
    };
    let Value::Array(items) = v else {
        return Err(format!(
            "{key} must be an array of numbers, not {}",
            short(v)
        ));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, x)| match x.as_f64() {
            Some(f) if f.is_finite() => Ok(f),
            Some(f) => Err(format!("{key}[{i}] = {f} is not finite")),
            None => Err(format!("{key}[{i}] = {} is not a number", short(x))),
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(Some)
}

/// The fields a state line may have.
const FIELDS: [&str; 4] = ["q", "qdot", "u", "params"];

/// Answers one non-empty line: the JSON reply, or what is wrong with the line.
fn answer<M, const NQ: usize, const NU: usize>(
    base: &M,
    name: &str,
    links: &[Link],
    line: &str,
    jacobian: bool,
) -> Result<String, String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let value: Value = serde_json::from_str(line).map_err(|e| format!("invalid JSON: {e}"))?;
    let Value::Object(obj) = &value else {
        return Err(format!(
            "expected an object {{\"q\": [...], \"qdot\": [...], \"u\": [...], \"params\": {{...}}}}, not {}",
            short(&value)
        ));
    };
    if let Some(key) = obj.keys().find(|k| !FIELDS.contains(&k.as_str())) {
        return Err(format!(
            "unknown field '{key}' (the fields are q, qdot, u, params)"
        ));
    }
    let q = numbers(obj, "q")?.ok_or("q is missing")?;
    let qd = numbers(obj, "qdot")?.ok_or("qdot is missing")?;
    state::check_len("q", &q, NQ, name, M::MANIFOLDS)?;
    state::check_len("qdot", &qd, NQ, name, M::MANIFOLDS)?;
    let u = inputs::<M, NQ, NU>(obj, name)?;
    let model = with_params(base, name, obj)?;
    state::check_unit("q", &q, links)?;
    state::check_tangent("qdot", &q, &qd, links)?;

    let q = SVector::<f64, NQ>::from_column_slice(&q);
    let qd = SVector::<f64, NQ>::from_column_slice(&qd);
    let u = SVector::<f64, NU>::from_column_slice(&u);
    let qdd = model.forward_dynamics(&q, &qd, &u);
    let energy = model.energy(&q, &qd);
    if !(energy.is_finite() && qdd.iter().all(|x| x.is_finite())) {
        return Err(format!(
            "the result is not finite (qddot = {}, energy = {energy}): the numbers are too large",
            state::vector(qdd.as_slice())
        ));
    }
    let parts: Vec<String> = qdd.iter().map(|&x| json_number(x)).collect();
    let jac = if jacobian {
        jacobian_json(&model.forward_dynamics_jacobians(&q, &qd, &u))?
    } else {
        String::new()
    };
    Ok(format!(
        "{{\"qddot\":[{}],\"energy\":{}{jac}}}",
        parts.join(","),
        json_number(energy)
    ))
}

/// The line's `u`: as many components as the model has inputs (none may be omitted when it has
/// none).
fn inputs<M, const NQ: usize, const NU: usize>(
    obj: &serde_json::Map<String, Value>,
    name: &str,
) -> Result<Vec<f64>, String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    match numbers(obj, "u")? {
        Some(u) if u.len() == NU => Ok(u),
        Some(u) => Err(format!(
            "u has {} components, {name} has {}",
            u.len(),
            state::torques_phrase(state::meta::<M, NQ, NU>().torques)
        )),
        None if NU == 0 => Ok(Vec::new()),
        None => Err(format!(
            "u is missing: {name} has {}; give \"u\": [...]",
            state::torques_phrase(state::meta::<M, NQ, NU>().torques)
        )),
    }
}

/// The model with the line's `params` set on a copy of `base`.
fn with_params<M, const NQ: usize, const NU: usize>(
    base: &M,
    name: &str,
    obj: &serde_json::Map<String, Value>,
) -> Result<M, String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut model = base.clone();
    if let Some(params) = obj.get("params") {
        let Value::Object(params) = params else {
            return Err(format!(
                "params must be an object {{\"name\": value, ...}}, not {}",
                short(params)
            ));
        };
        for (key, v) in params {
            let Some(x) = v.as_f64() else {
                return Err(format!("parameter {key} = {} is not a number", short(v)));
            };
            state::set_parameter(&mut model, name, key, x)?;
        }
    }
    Ok(model)
}

/// The `"jacobian"` member of an answer (row `i` is component `i` of `q̈`), or the error of a
/// Jacobian that is not finite.
fn jacobian_json<const NQ: usize, const NU: usize>(
    j: &furuta::Jacobians<f64, NQ, NU>,
) -> Result<String, String> {
    if !j
        .q
        .iter()
        .chain(j.qd.iter())
        .chain(j.u.iter())
        .all(|x| x.is_finite())
    {
        return Err("the Jacobian is not finite: the numbers are too large".to_string());
    }
    // Row i is component i of q̈.
    let rows = |m: &[f64], cols: usize| -> String {
        let rs: Vec<String> = (0..NQ)
            .map(|r| {
                let row: Vec<String> = (0..cols).map(|c| json_number(m[r + NQ * c])).collect();
                format!("[{}]", row.join(","))
            })
            .collect();
        format!("[{}]", rs.join(","))
    };
    Ok(format!(
        ",\"jacobian\":{{\"q\":{},\"qdot\":{},\"u\":{}}}",
        rows(j.q.as_slice(), NQ),
        rows(j.qd.as_slice(), NQ),
        rows(j.u.as_slice(), NU)
    ))
}
