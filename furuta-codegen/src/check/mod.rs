//! Stage 2: [`crate::parse::ast::Model`] → [`Checked`]. Names are resolved, kinds and manifolds
//! validated, shapes inferred; every error is collected with the user's span.
//!
//! The steps, one file each: [`sections`](self) gathers the sections, `names` declares every
//! name in one namespace, `params` checks parameters and links, `definitions` builds the scope,
//! `masses` the masses and bodies (with [`rotation`]'s proofs), `inputs` friction, motors and
//! torques; [`shapes`] types every expression.

mod definitions;
mod inputs;
pub mod lower;
mod masses;
mod names;
mod params;
pub mod rotation;
mod sections;
pub mod shapes;
#[cfg(test)]
mod tests;
mod types;

pub use types::*;

use crate::errors::{msg, Diagnostics};
use crate::parse::ast;
use crate::symbolic::passes::manifold::LinkSyms;

/// What the steps after the scope read: the scope and the checked parameters and links.
struct Checker<'a> {
    scope: &'a Scope,
    params: &'a [Param],
    links: &'a [Link],
    /// False for a link whose manifold is unknown (reported already).
    known_manifold: &'a [bool],
    /// The links' symbols, for the proofs about bodies' axes.
    link_syms: Vec<LinkSyms>,
    /// The parameters' defaults, for the checks that need numbers.
    defaults: Vec<f64>,
}

/// Checks a parsed model.
pub fn check(model: ast::Model, cx: &mut Diagnostics) -> Option<Checked> {
    let s = sections::gather(model.sections, cx);
    let mut declared = names::Declared::new(&s.links);
    let params = params::check_params(s.params, &mut declared, cx);
    let (links, known_manifold) = params::check_links(s.links, &mut declared, cx);
    declared.declare_items(
        &s.masses,
        &s.bodies,
        &s.definitions,
        &s.torques,
        &s.motors,
        cx,
    );
    if links.is_empty() {
        cx.error(model.name.span(), msg::missing_links());
    }
    if s.masses.is_empty() && s.bodies.is_empty() {
        cx.error(model.name.span(), msg::missing_masses());
    }
    let scope = definitions::scope(
        declared.into_names(),
        &links,
        &known_manifold,
        &s.definitions,
        cx,
    );
    let checker = Checker {
        scope: &scope,
        params: &params,
        links: &links,
        known_manifold: &known_manifold,
        link_syms: lower::link_symbols(&links.iter().map(|l| l.manifold).collect::<Vec<_>>()),
        defaults: params.iter().map(|p| p.default).collect(),
    };
    let mut masses = checker.masses(s.masses, cx);
    let rotations = checker.bodies(s.bodies, &mut masses, cx);
    let gravity = s
        .gravity
        .and_then(|g| checker.scalar_of_params(&g, msg::what::GRAVITY, cx));
    let friction = checker.friction(s.friction, cx);
    let (motors, derived) = checker.motors(s.motors, cx);
    let torques = checker.torques(s.torques, cx);
    if !cx.is_ok() {
        return None;
    }
    Some(Checked {
        krate: model.krate,
        attrs: model.attrs,
        vis: model.vis,
        name: model.name,
        params,
        links,
        masses,
        gravity,
        torques,
        rotations,
        friction,
        motors,
        derived,
    })
}
