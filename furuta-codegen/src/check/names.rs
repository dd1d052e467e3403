//! Step 2 of the checker: one namespace for parameters, links, masses, bodies, definitions and
//! inputs; names of the DSL, of the generated methods' arguments and of the generated code's
//! locals are refused.

use super::Name;
use crate::errors::{msg, Diagnostics};
use crate::parse::ast;
use proc_macro2::Span;
use std::collections::HashMap;
use syn::Ident;

/// Names of the DSL itself.
const RESERVED: &[&str] = &["C", "D", "S", "I", "e1", "e2", "e3", "T", "Scalar"];
/// Argument names of the generated methods: a parameter or torque (bound as a local) may not
/// take them; a link may.
const ARGUMENTS: &[&str] = &["q", "qd", "qdd", "input"];

fn digits(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_digit())
}

/// True when `n` would collide with a local of the generated code: the emitter's own locals all
/// start with `_` (`_t0`, `_k2`, `_a0_1`, …); a link's components and velocities are
/// `<link>_<k>`, `d_<link>_<k>` and `dd_<link>_<k>`. A link is also refused a name starting with
/// `d_` or `dd_`, whose components would read as another link's velocities.
fn reserved_pattern(n: &str, links: &[String], is_link: bool) -> bool {
    if n.starts_with('_') || (is_link && (n.starts_with("d_") || n.starts_with("dd_"))) {
        return true;
    }
    let component_of = |rest: &str| {
        links.iter().any(|l| {
            rest.strip_prefix(l.as_str())
                .and_then(|r| r.strip_prefix('_'))
                .is_some_and(digits)
        })
    };
    component_of(n)
        || n.strip_prefix("d_").is_some_and(component_of)
        || n.strip_prefix("dd_").is_some_and(component_of)
}

/// The names declared so far.
pub(super) struct Declared {
    names: HashMap<String, Name>,
    spans: HashMap<String, Span>,
    link_names: Vec<String>,
}

impl Declared {
    /// An empty namespace for a model with these links (whose component names are refused).
    pub fn new(links: &[ast::Link]) -> Self {
        Declared {
            names: HashMap::new(),
            spans: HashMap::new(),
            link_names: links.iter().map(|l| l.name.to_string()).collect(),
        }
    }

    /// Declares `id` as `n`; reports a reserved, raw, colliding or repeated name. A repeated
    /// name keeps its first meaning; a parameter or link named like a DSL name becomes
    /// [`Name::Reserved`], whose uses are skipped silently.
    pub fn declare(&mut self, id: &Ident, n: Name, cx: &mut Diagnostics) {
        let s = id.to_string();
        let local = matches!(n, Name::Param(_) | Name::Torque);
        let builtin = RESERVED.contains(&s.as_str());
        if builtin || (local && ARGUMENTS.contains(&s.as_str())) {
            cx.error(id.span(), msg::reserved(&s));
        } else if s.starts_with("r#") {
            cx.error(id.span(), msg::raw_name(&s));
        } else if reserved_pattern(&s, &self.link_names, matches!(n, Name::Link(_))) {
            cx.error(id.span(), msg::reserved_pattern(&s));
        }
        if let Some(first) = self.spans.get(&s) {
            let mut e = syn::Error::new(id.span(), msg::duplicate(&s));
            e.combine(syn::Error::new(*first, msg::first_declared(&s)));
            cx.push(e);
            return;
        }
        self.spans.insert(s.clone(), id.span());
        let n = match n {
            Name::Param(_) | Name::Link(_) if builtin => Name::Reserved,
            n => n,
        };
        self.names.insert(s, n);
    }

    /// Declares the masses, bodies, definitions, torques and motors, in that order.
    pub fn declare_items(
        &mut self,
        masses: &[ast::Mass],
        bodies: &[ast::Body],
        definitions: &[ast::Definition],
        torques: &[ast::Torque],
        motors: &[ast::Motor],
        cx: &mut Diagnostics,
    ) {
        let items = masses
            .iter()
            .map(|m| (&m.name, Name::Mass))
            .chain(bodies.iter().map(|b| (&b.name, Name::Mass)))
            .chain(
                definitions
                    .iter()
                    .enumerate()
                    .map(|(i, d)| (&d.name, Name::Definition(i))),
            )
            .chain(torques.iter().map(|t| (&t.name, Name::Torque)))
            .chain(motors.iter().map(|t| (&t.name, Name::Torque)));
        for (id, n) in items {
            self.declare(id, n, cx);
        }
    }

    /// The namespace.
    pub fn into_names(self) -> HashMap<String, Name> {
        self.names
    }
}
