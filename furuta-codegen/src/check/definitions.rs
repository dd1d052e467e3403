//! Step 4 of the checker: the scope, with the definitions checked in order, each in the scope
//! of the ones before it.

use super::{shapes, DefinitionState, Link, Name, Scope};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast;
use std::collections::HashMap;

/// The scope for the model's expressions: the declared names, each link's ambient dimension
/// (`None` for an unknown manifold) and the checked definitions.
pub(super) fn scope(
    names: HashMap<String, Name>,
    links: &[Link],
    known_manifold: &[bool],
    definitions: &[ast::Definition],
    cx: &mut Diagnostics,
) -> Scope {
    let mut scope = Scope {
        names,
        links: links
            .iter()
            .zip(known_manifold)
            .map(|(l, &known)| known.then(|| l.manifold.ambient()))
            .collect(),
        definitions: vec![DefinitionState::Pending; definitions.len()],
    };
    for (i, d) in definitions.iter().enumerate() {
        let state = match shapes::check_expr(&d.value, &scope, None, cx) {
            Some(t) if t.shape != Some((0, 0)) => DefinitionState::Ready(t.expr, t.shape),
            Some(_) => {
                cx.error_at(d.value.extent(), msg::cannot_infer(&d.name));
                DefinitionState::Failed
            }
            None => DefinitionState::Failed,
        };
        // A definition reported as a duplicate keeps its first meaning.
        if matches!(scope.lookup(&d.name.to_string()), Some(Name::Definition(j)) if j == i) {
            scope.definitions[i] = state;
        }
    }
    scope
}
