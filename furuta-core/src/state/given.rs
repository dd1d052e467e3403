//! Values given from outside as plain slices and names (the command line's arguments, the
//! Python package's arrays), checked with messages that name the link and show the numbers.
//!
//! The rules are those of the typed constructors ([`super::check_point`],
//! [`check_tangent`](super::check_tangent)); this module only adds the wording, the layout
//! checks of slices whose length is not known at compile time, parameters set by name, and the
//! lenient reading of an initial state ([`initial_state`]).
//!
//! ```
//! use furuta_core::state::given;
//! use furuta_core::Manifold;
//! let links = given::links(&[Manifold::S1, Manifold::S2]);
//! let q = [1.0, 0.0, 0.0, 0.6, 0.8];
//! assert!(given::check_unit("q", &q, &links).is_ok());
//! // Tangency is relative to the speed: a fast velocity off by 10⁻⁶ (relative 10⁻¹⁰) passes.
//! let qd = [1e-6, 1e4, 0.0, 0.0, 0.0];
//! assert!(given::check_tangent("qdot", &q, &qd, &links).is_ok());
//! let e = given::check_tangent("qdot", &q, &[1e-6, 1.0, 0.0, 0.0, 0.0], &links).unwrap_err();
//! assert!(e.starts_with("qdot link 1 = [0.000001, 1] is not tangent"), "{e}");
//! ```

use nalgebra::SVector;

use super::sphere::{slice_dot, slice_norm};
use super::{check_point, check_tangent as tangent_rule, PointError, State};
use super::{TANGENCY_TOLERANCE, UNIT_TOLERANCE};
use crate::model::{Manifold, Model, ParameterInfo, ParameterKind};

/// Initial states farther than this from the manifold (per link: `| |q_i| − 1 |`, and
/// `|q̂_iᵀ q̇_i| / max(1, |q̇_i|)` on the normalised link) are refused by [`initial_state`];
/// closer ones that fail the strict rule are projected onto it, with a note.
pub const PROJECTABLE: f64 = 1e-3;

/// Where one link's ambient coordinates sit in `q`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
    ///
    /// # Panics
    /// When `v` is shorter than the layout (check it with [`check_len`] first).
    #[must_use]
    pub fn of<'a>(&self, v: &'a [f64]) -> &'a [f64] {
        &v[self.offset..self.offset + self.manifold.ambient()]
    }
}

/// The links of a chain with these manifolds, in order.
#[must_use]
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
#[must_use]
pub fn manifold_name(manifolds: &[Manifold]) -> String {
    manifolds
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join("x")
}

/// How the ambient coordinates are laid out, e.g. `"2 (S1) + 3 (S2)"`.
#[must_use]
pub fn layout(manifolds: &[Manifold]) -> String {
    manifolds
        .iter()
        .map(|m| format!("{} ({})", m.ambient(), m.name()))
        .collect::<Vec<_>>()
        .join(" + ")
}

/// `[a, b, c]` with Rust's shortest round-trip formatting.
#[must_use]
pub fn vector(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", parts.join(", "))
}

/// Euclidean norm.
#[must_use]
pub fn norm(v: &[f64]) -> f64 {
    slice_norm(v)
}

/// Dot product.
#[must_use]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    slice_dot(a, b)
}

/// Checks that `v` has `expected` components, naming the layout when it does not.
///
/// # Errors
/// The message, e.g. `q has 3 components, Conventional (S1xS1) needs 4: 2 (S1) + 2 (S1), link by
/// link`.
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

/// Checks every link of `q` by the library's rule ([`check_point`]: finite, `| |q_i| − 1 | ≤`
/// [`UNIT_TOLERANCE`]).
///
/// # Errors
/// The message for the first link that fails.
pub fn check_unit(what: &str, q: &[f64], links: &[Link]) -> Result<(), String> {
    check_unit_within(what, q, links, UNIT_TOLERANCE)
}

/// [`check_unit`] with another bound on `| |q_i| − 1 |`, for coordinates read back from a file
/// written with fewer digits.
///
/// # Errors
/// The message for the first link that fails.
pub fn check_unit_within(what: &str, q: &[f64], links: &[Link], tol: f64) -> Result<(), String> {
    for link in links {
        let qi = link.of(q);
        let n = norm(qi);
        let off = (n - 1.0).abs();
        if off.is_nan() || off > tol {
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

/// Checks every link of `qd` for tangency to `q` by the library's one rule
/// ([`check_tangent`](super::check_tangent): `|q_iᵀ q̇_i| ≤ TANGENCY_TOLERANCE · max(1, |q̇_i|)`).
///
/// # Errors
/// The message for the first link that fails.
pub fn check_tangent(what: &str, q: &[f64], qd: &[f64], links: &[Link]) -> Result<(), String> {
    for link in links {
        let (qi, qdi) = (link.of(q), link.of(qd));
        if tangent_rule(qi, qdi).is_err() {
            return Err(format!(
                "{what} link {} = {} is not tangent to q link {} = {}: their dot product is {:.3e} \
                 (tolerance {TANGENCY_TOLERANCE:e} relative to max(1, |{what}|))",
                link.number,
                vector(qdi),
                link.number,
                vector(qi),
                dot(qi, qdi)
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

/// Sets the parameter called `name`, refusing unknown names and values of the wrong kind
/// ([`ParameterKind::accepts`], the rule of [`check_parameters`](super::check_parameters)).
///
/// # Errors
/// The message naming the known parameters, or the kind's rule.
pub fn set_parameter<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    model_name: &str,
    name: &str,
    value: f64,
) -> Result<(), String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    set_parameter_among(model, M::PARAMETERS, model_name, name, value)
}

/// [`set_parameter`] with the model's parameters given, for a model whose parameter list is not
/// its `PARAMETERS` constant (a model file interpreted at run time).
///
/// # Errors
/// An unknown name, a value its kind refuses, or an index the model does not have.
pub fn set_parameter_among<M, const NQ: usize, const NU: usize>(
    model: &mut M,
    parameters: &[ParameterInfo],
    model_name: &str,
    name: &str,
    value: f64,
) -> Result<(), String>
where
    M: Model<NQ, NU, Scalar = f64>,
{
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
#[must_use]
pub fn torques_phrase(torques: &[&str]) -> String {
    match torques.len() {
        0 => "no inputs".to_string(),
        1 => format!("1 input ({})", torques[0]),
        n => format!("{n} inputs ({})", torques.join(", ")),
    }
}

/// An initial state read leniently: used as given when it passes the library's rules
/// ([`check_point`], [`check_tangent`](super::check_tangent)), projected onto the manifold (with
/// a note per link) within [`PROJECTABLE`], refused beyond. `flag` is how the caller names its
/// arguments (`"--"` gives `--q0`, `--qdot0`; `""` gives `q0`, `qdot0`).
///
/// ```
/// use furuta_core::state::given::initial_state;
/// use furuta_core::Manifold;
/// static LAYOUT: [Manifold; 1] = [Manifold::S1];
/// let (s, notes) = initial_state::<2>(&LAYOUT, &[1.0, 0.0], &[0.0, 3.0], "--").unwrap();
/// assert!(notes.is_empty() && s.qd()[1] == 3.0);
/// let (s, notes) = initial_state::<2>(&LAYOUT, &[1.0, 1e-6], &[0.0, 3.0], "--").unwrap();
/// assert_eq!(notes.len(), 1);
/// assert!(s.norm_error() < 1e-15);
/// assert!(initial_state::<2>(&LAYOUT, &[1.0, 0.1], &[0.0, 3.0], "--").is_err());
/// ```
///
/// # Errors
/// The message for the first link that is too far from the manifold, or a wrong length.
pub fn initial_state<const NQ: usize>(
    manifolds: &'static [Manifold],
    q: &[f64],
    qd: &[f64],
    flag: &str,
) -> Result<(State<NQ>, Vec<String>), String> {
    if q.len() != NQ || qd.len() != NQ {
        return Err(format!(
            "{flag}q0/{flag}qdot0 have {} and {} components, the layout needs {NQ}",
            q.len(),
            qd.len()
        ));
    }
    let mut notes = Vec::new();
    let mut project = false;
    for link in links(manifolds) {
        let (qi, qdi) = (link.of(q), link.of(qd));
        let n = norm(qi);
        let off = (n - 1.0).abs();
        if off.is_nan() || off > PROJECTABLE {
            return Err(format!(
                "{flag}q0: link {} ({}) = {} has length {n}, not 1; give a unit vector",
                link.number,
                link.manifold.name(),
                vector(qi)
            ));
        }
        let unit = check_point(qi).is_ok();
        if !unit {
            notes.push(format!(
                "q0 link {} had length {n}; normalized",
                link.number
            ));
            project = true;
        }
        // Tangency relative to the link's speed, measured on the normalized link.
        let d = dot(qi, qdi) / n;
        if d.is_nan() || d.abs() > PROJECTABLE * norm(qdi).max(1.0) {
            return Err(format!(
                "{flag}qdot0: link {} = {} is not tangent to q0 link {} = {} (their dot product is {d})",
                link.number,
                vector(qdi),
                link.number,
                vector(qi)
            ));
        }
        let tangent = if unit {
            tangent_rule(qi, qdi)
        } else if d.abs() <= TANGENCY_TOLERANCE * norm(qdi).max(1.0) {
            Ok(())
        } else {
            Err(PointError::NotTangent { dot: d })
        };
        if tangent.is_err() {
            notes.push(format!(
                "qdot0 link {} had a normal component {d:.3e}; removed",
                link.number
            ));
            project = true;
        }
    }
    let q = SVector::<f64, NQ>::from_column_slice(q);
    let qd = SVector::<f64, NQ>::from_column_slice(qd);
    let made = if project {
        State::new_projected(manifolds, q, qd)
    } else {
        State::new(manifolds, q, qd)
    };
    made.map(|s| (s, notes))
        .map_err(|e| format!("{flag}q0/{flag}qdot0: {e}"))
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
        assert!(check_unit("q", &q, &l).is_ok());
        let bad = [1.0, 0.0, 0.0, 0.6, 0.81];
        let e = check_unit("q", &bad, &l).unwrap_err();
        assert!(e.contains("link 2 (S2)"), "{e}");
    }

    #[test]
    fn nan_is_neither_unit_nor_tangent() {
        let l = links(&[Manifold::S1]);
        assert!(check_unit("q", &[f64::NAN, 0.0], &l).is_err());
        assert!(check_tangent("qdot", &[1.0, 0.0], &[f64::NAN, 0.0], &l).is_err());
        static LAYOUT: [Manifold; 1] = [Manifold::S1];
        assert!(initial_state::<2>(&LAYOUT, &[f64::NAN, 0.0], &[0.0, 1.0], "").is_err());
        assert!(initial_state::<2>(&LAYOUT, &[1.0, 0.0], &[f64::NAN, 1.0], "").is_err());
    }

    /// The text checks accept exactly what the typed constructors accept, fast states included.
    #[test]
    fn text_checks_agree_with_the_typed_constructors() {
        static LAYOUT: [Manifold; 1] = [Manifold::S1];
        let l = links(&LAYOUT);
        let q = [0.6, 0.8];
        for speed in [0.0, 1e-3, 1.0, 10.0, 1e3, 1e6] {
            for normal in [0.0, 1e-12, 1e-10, 5e-10, 2e-9, 1e-7, 1e-5] {
                // A tangent of the given speed plus a normal component `normal · max(1, speed)`.
                let scale = f64::max(1.0, speed);
                let qd = [
                    -0.8 * speed + 0.6 * normal * scale,
                    0.6 * speed + 0.8 * normal * scale,
                ];
                let typed = State::<2>::new(&LAYOUT, q.into(), qd.into()).is_ok();
                let text = check_tangent("qdot", &q, &qd, &l).is_ok();
                let lenient = initial_state::<2>(&LAYOUT, &q, &qd, "").unwrap();
                assert_eq!(typed, text, "speed {speed}, normal {normal}");
                assert_eq!(
                    typed,
                    lenient.1.is_empty(),
                    "speed {speed}, normal {normal}"
                );
                assert_eq!(typed, normal <= 1e-9, "speed {speed}, normal {normal}");
            }
        }
    }
}
