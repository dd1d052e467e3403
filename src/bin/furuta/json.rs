//! The JSON pieces the analyses at an equilibrium (`linearize`, `lqr`) share.

use furuta::analysis::Equilibrium;
use furuta::nalgebra::{Complex, DMatrix};
use furuta::Model;
use serde_json::{json, Map, Value};

/// A matrix as rows of numbers (`-0.0` written as `0.0`).
pub fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| Value::Array((0..m.ncols()).map(|c| json!(m[(r, c)] + 0.0)).collect()))
            .collect(),
    )
}

/// Complex numbers as `[re, im]` pairs.
pub fn pairs(zs: &[Complex<f64>]) -> Value {
    Value::Array(zs.iter().map(|z| json!([z.re, z.im])).collect())
}

/// `model`, `equilibrium`, `at` and `params` (name → value) of a result at `eq`, with `fields`
/// added (`fields` must be a JSON object).
pub fn at_equilibrium<M, const NQ: usize, const NU: usize>(
    name: &str,
    eq: &Equilibrium<NQ>,
    model: &M,
    fields: Value,
) -> Value
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let params: Map<String, Value> = M::PARAMETERS
        .iter()
        .enumerate()
        .map(|(i, p)| (p.name.to_string(), json!(model.parameter(i))))
        .collect();
    let mut obj = Map::new();
    obj.insert("model".into(), json!(name));
    obj.insert("equilibrium".into(), json!(eq.kind.name()));
    obj.insert("at".into(), json!(eq.q.as_slice()));
    obj.insert("params".into(), Value::Object(params));
    if let Value::Object(extra) = fields {
        obj.extend(extra);
    }
    Value::Object(obj)
}
