//! Step 1 of the checker: the model's sections gathered by kind, a repeated section reported.

use crate::errors::{msg, Diagnostics};
use crate::parse::ast::{self, Section};
use std::collections::HashSet;

/// The items of every section, by kind, in the order written.
#[derive(Default)]
pub(super) struct Sections {
    pub params: Vec<ast::Parameter>,
    pub links: Vec<ast::Link>,
    pub masses: Vec<ast::Mass>,
    pub gravity: Option<ast::Expr>,
    pub torques: Vec<ast::Torque>,
    pub bodies: Vec<ast::Body>,
    pub friction: Vec<ast::Friction>,
    pub motors: Vec<ast::Motor>,
    pub definitions: Vec<ast::Definition>,
}

/// The section's keyword.
fn keyword(s: &Section) -> &'static str {
    match s {
        Section::Parameters(_) => "parameters",
        Section::Links(_) => "links",
        Section::Masses(_) => "masses",
        Section::Gravity(_) => "gravity",
        Section::Torques(_) => "torques",
        Section::Bodies(_) => "bodies",
        Section::Friction(_) => "friction",
        Section::Motors(_) => "motors",
        Section::Definitions(_) => "definitions",
    }
}

/// Gathers the sections; a section written twice is reported (and its items still read).
pub(super) fn gather(
    sections: Vec<(proc_macro2::Span, Section)>,
    cx: &mut Diagnostics,
) -> Sections {
    let mut out = Sections::default();
    let mut seen = HashSet::new();
    for (span, s) in sections {
        let key = keyword(&s);
        if !seen.insert(key) {
            cx.error(span, msg::duplicate_section(key));
        }
        match s {
            Section::Parameters(p) => out.params.extend(p),
            Section::Links(l) => out.links.extend(l),
            Section::Masses(m) => out.masses.extend(m),
            Section::Gravity(g) => out.gravity = Some(g),
            Section::Torques(t) => out.torques.extend(t),
            Section::Bodies(b) => out.bodies.extend(b),
            Section::Friction(f) => out.friction.extend(f),
            Section::Motors(m) => out.motors.extend(m),
            Section::Definitions(d) => out.definitions.extend(d),
        }
    }
    out
}
