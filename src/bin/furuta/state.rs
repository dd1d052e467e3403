//! Checks shared by `eval` and `simulate`: the layout of `q` link by link, unit length and
//! tangency, and parameters by name.

use furuta::{Manifold, Model, ParameterKind};

/// Where one link's ambient coordinates sit in `q`.
#[derive(Clone, Copy, Debug)]
pub struct Link {
    /// 1-based position in the chain.
    pub number: usize,
    /// Index of its first coordinate in `q`.
    pub offset: usize,
    /// Its manifold.
    pub manifold: Manifold,
}

impl Link {
    /// The link's coordinates in the stacked vector `v`.
    pub fn of<'a>(&self, v: &'a [f64]) -> &'a [f64] {
        &v[self.offset..self.offset + self.manifold.ambient()]
    }
}

/// The links of a chain with these manifolds, in order.
pub fn links(manifolds: &[Manifold]) -> Vec<Link> {
    let mut offset = 0;
    manifolds
        .iter()
        .enumerate()
        .map(|(i, &manifold)| {
            let link = Link {
                number: i + 1,
                offset,
                manifold,
            };
            offset += manifold.ambient();
            link
        })
        .collect()
}

/// `"S1xS2"`.
pub fn manifold_name(manifolds: &[Manifold]) -> String {
    manifolds
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join("x")
}

/// How the ambient coordinates are laid out, e.g. `"2 (S1) + 3 (S2)"`.
pub fn layout(manifolds: &[Manifold]) -> String {
    manifolds
        .iter()
        .map(|m| format!("{} ({})", m.ambient(), m.name()))
        .collect::<Vec<_>>()
        .join(" + ")
}

/// `[a, b, c]` with Rust's shortest round-trip formatting.
pub fn vector(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", parts.join(", "))
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Checks that `v` has `expected` components, naming the layout when it does not.
pub fn check_len(
    what: &str,
    v: &[f64],
    expected: usize,
    model: &str,
    manifolds: &[Manifold],
) -> Result<(), String> {
    if v.len() == expected {
        return Ok(());
    }
    Err(format!(
        "{what} has {} components, {model} ({}) needs {expected}: {}, link by link",
        v.len(),
        manifold_name(manifolds),
        layout(manifolds)
    ))
}

/// `|x| ≤ tol`, false for NaN.
fn within(x: f64, tol: f64) -> bool {
    x.abs() <= tol
}

/// Checks `||q_i| − 1| ≤ tol` for every link.
pub fn check_unit(what: &str, q: &[f64], links: &[Link], tol: f64) -> Result<(), String> {
    for link in links {
        let qi = link.of(q);
        let n = norm(qi);
        if !within(n - 1.0, tol) {
            return Err(format!(
                "{what} link {} ({}) = {} has length {n}, not 1 (off by {:.3e}, tolerance {tol:e})",
                link.number,
                link.manifold.name(),
                vector(qi),
                (n - 1.0).abs()
            ));
        }
    }
    Ok(())
}

/// Checks `|q_iᵀ q̇_i| ≤ tol` for every link.
pub fn check_tangent(
    what: &str,
    q: &[f64],
    qd: &[f64],
    links: &[Link],
    tol: f64,
) -> Result<(), String> {
    for link in links {
        let (qi, qdi) = (link.of(q), link.of(qd));
        let d = dot(qi, qdi);
        if !within(d, tol) {
            return Err(format!(
                "{what} link {} = {} is not tangent to q link {} = {}: their dot product is {d:.3e} \
                 (tolerance {tol:e})",
                link.number,
                vector(qdi),
                link.number,
                vector(qi)
            ));
        }
    }
    Ok(())
}

/// The name of a parameter kind and the values it takes.
fn kind_rule(kind: ParameterKind) -> &'static str {
    match kind {
        ParameterKind::Mass => "mass (masses are positive and finite)",
        ParameterKind::Length => "length (lengths are positive and finite)",
        ParameterKind::Real => "real (it must be finite)",
        ParameterKind::Inertia => "inertia (moments of inertia are non-negative and finite)",
        ParameterKind::Damping => "damping (damping coefficients are non-negative and finite)",
        ParameterKind::Resistance => "resistance (resistances are positive and finite)",
        ParameterKind::MotorConstant => "motor_constant (motor constants are positive and finite)",
    }
}

/// The model file interpreted by this process, if any (`furuta eval/simulate FILE.rs`): its
/// metadata, which an interpreted model cannot carry as constants.
static INTERPRETED: std::sync::OnceLock<furuta::interpreted::Info> = std::sync::OnceLock::new();

/// Records the metadata of the model file this process interprets (one per process).
pub fn set_interpreted(info: furuta::interpreted::Info) {
    let _ = INTERPRETED.set(info);
}

/// What the command line says about a model: its constants for a compiled model, the file's
/// metadata for the interpreted one.
#[derive(Clone, Copy, Debug)]
pub struct Meta {
    /// The parameters.
    pub parameters: &'static [furuta::ParameterInfo],
    /// Input names.
    pub torques: &'static [&'static str],
    /// Mass names.
    pub masses: &'static [&'static str],
}

/// The [`Meta`] of `M`.
pub fn meta<M, const NQ: usize, const NU: usize>() -> Meta
where
    M: Model<NQ, NU, Scalar = f64>,
{
    match INTERPRETED.get() {
        Some(info) if M::NAME == furuta::interpreted::NAME => Meta {
            parameters: info.parameters,
            torques: info.torques,
            masses: info.masses,
        },
        _ => Meta {
            parameters: M::PARAMETERS,
            torques: M::TORQUES,
            masses: M::MASSES,
        },
    }
}

/// Sets the parameter called `name`, refusing unknown names and values of the wrong kind.
pub fn set_parameter<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    model_name: &str,
    name: &str,
    value: f64,
) -> Result<(), String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let parameters = meta::<M, NQ, NU>().parameters;
    let Some(index) = parameters.iter().position(|p| p.name == name) else {
        let known: Vec<&str> = parameters.iter().map(|p| p.name).collect();
        return Err(format!(
            "unknown parameter '{name}' ({model_name} has {})",
            known.join(", ")
        ));
    };
    let kind = parameters[index].kind;
    if !kind.accepts(value) {
        return Err(format!(
            "parameter {name} = {value} is not a valid {}",
            kind_rule(kind)
        ));
    }
    if model.set_parameter(index, value) {
        Ok(())
    } else {
        Err(format!("{model_name} has no parameter number {index}"))
    }
}

/// `"1 input (u)"`, `"no inputs"` (inputs are the torques, then the motors' voltages).
pub fn torques_phrase(torques: &[&str]) -> String {
    match torques.len() {
        0 => "no inputs".to_string(),
        1 => format!("1 input ({})", torques[0]),
        n => format!("{n} inputs ({})", torques.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_of_s1_s2() {
        let l = links(&[Manifold::S1, Manifold::S2]);
        assert_eq!((l[0].offset, l[1].offset), (0, 2));
        let q = [1.0, 0.0, 0.0, 0.6, 0.8];
        assert_eq!(l[1].of(&q), &[0.0, 0.6, 0.8]);
        assert!(check_unit("q", &q, &l, 1e-9).is_ok());
        let bad = [1.0, 0.0, 0.0, 0.6, 0.81];
        let e = check_unit("q", &bad, &l, 1e-9).unwrap_err();
        assert!(e.contains("link 2 (S2)"), "{e}");
    }

    #[test]
    fn nan_is_neither_unit_nor_tangent() {
        let l = links(&[Manifold::S1]);
        assert!(check_unit("q", &[f64::NAN, 0.0], &l, 1e-9).is_err());
        assert!(check_tangent("qdot", &[1.0, 0.0], &[f64::NAN, 0.0], &l, 1e-9).is_err());
    }
}
