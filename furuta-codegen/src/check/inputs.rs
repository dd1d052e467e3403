//! Step 6 of the checker: what acts on the links — joint friction, motors and torques.

use super::{shapes, Checker, Derived, Friction, Manifold, Motor, Name, Torque};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast;
use syn::Ident;

impl Checker<'_> {
    /// The link named `id`: `Some` for a declared link on a known manifold; an unknown name is
    /// reported with `unknown`, a link whose manifold is unknown or a reserved name was reported
    /// already.
    fn link_named(
        &self,
        id: &Ident,
        unknown: impl FnOnce() -> String,
        cx: &mut Diagnostics,
    ) -> Option<usize> {
        match self.scope.lookup(&id.to_string()) {
            Some(Name::Link(i)) => self.known_manifold[i].then_some(i),
            Some(Name::Reserved) => None,
            _ => {
                cx.error(id.span(), unknown());
                None
            }
        }
    }

    /// Checks the joint friction: a coefficient of the parameters on each link at most once.
    pub(super) fn friction(
        &self,
        friction: Vec<ast::Friction>,
        cx: &mut Diagnostics,
    ) -> Vec<Friction> {
        let mut out: Vec<Friction> = Vec::new();
        for f in friction {
            let coefficient = self.scalar_of_params(&f.coefficient, msg::what::DAMPING, cx);
            let Some(i) = self.link_named(&f.link, || msg::friction_unknown_link(&f.link), cx)
            else {
                continue;
            };
            if out.iter().any(|g| g.link == i) {
                cx.error(f.link.span(), msg::duplicate_friction(&f.link));
            } else if let Some(coefficient) = coefficient {
                out.push(Friction {
                    coefficient,
                    link: i,
                });
            }
        }
        out
    }

    /// Checks the motors; each one's `1/Rm` becomes a derived parameter.
    pub(super) fn motors(
        &self,
        motors: Vec<ast::Motor>,
        cx: &mut Diagnostics,
    ) -> (Vec<Motor>, Vec<Derived>) {
        let mut derived: Vec<Derived> = Vec::new();
        let mut out = Vec::new();
        for mo in motors {
            let link = self
                .link_named(&mo.link, || msg::motor_unknown_link(&mo.name, &mo.link), cx)
                .filter(|&i| {
                    let s1 = self.links[i].manifold == Manifold::S1;
                    if !s1 {
                        cx.error(mo.link.span(), msg::motor_on_s2(&mo.name, &mo.link));
                    }
                    s1
                });
            let [kt, km, rm] = motor_constants(&mo, cx);
            let kt = kt.and_then(|e| self.scalar_of_params(e, msg::what::MOTOR_CONSTANT, cx));
            let km = km.and_then(|e| self.scalar_of_params(e, msg::what::MOTOR_CONSTANT, cx));
            let rm = rm.and_then(|e| self.resistance(e, cx));
            if let (Some(link), Some(kt), Some(km), Some(rm)) = (link, kt, km, rm) {
                let d = Derived::Reciprocal(rm);
                let inv_rm = derived.iter().position(|&x| x == d).unwrap_or_else(|| {
                    derived.push(d);
                    derived.len() - 1
                });
                out.push(Motor {
                    name: mo.name,
                    link,
                    kt,
                    km,
                    inv_rm,
                    docs: mo.docs,
                });
            }
        }
        (out, derived)
    }

    /// The armature resistance: a positive parameter, by index.
    fn resistance(&self, e: &ast::Expr, cx: &mut Diagnostics) -> Option<usize> {
        let ast::Expr::Name(id) = e else {
            cx.error_at(e.extent(), msg::motor_resistance());
            return None;
        };
        match self.scope.lookup(&id.to_string()) {
            Some(Name::Param(p)) if self.params[p].kind.positive() => Some(p),
            Some(Name::Reserved) => None,
            Some(Name::Param(_)) => {
                cx.error_at(e.extent(), msg::motor_resistance());
                None
            }
            _ => {
                // An unknown name is reported by the shape checker; a known one that is not
                // a parameter (a definition, a link) is the wrong thing.
                if shapes::check_expr(e, self.scope, None, cx).is_some() {
                    cx.error_at(e.extent(), msg::motor_resistance());
                }
                None
            }
        }
    }

    /// Checks the torques: each acts about the vertical axis on an S¹ link.
    pub(super) fn torques(&self, torques: Vec<ast::Torque>, cx: &mut Diagnostics) -> Vec<Torque> {
        let mut out = Vec::new();
        for t in torques {
            let Some(i) =
                self.link_named(&t.link, || msg::torque_unknown_link(&t.name, &t.link), cx)
            else {
                continue;
            };
            if self.links[i].manifold == Manifold::S2 {
                cx.error(t.link.span(), msg::torque_on_s2(&t.name, &t.link));
            } else {
                out.push(Torque {
                    name: t.name,
                    link: i,
                    docs: t.docs,
                });
            }
        }
        out
    }
}

/// A motor's `kt`, `km` and `Rm` as written; an unknown or repeated key is reported, and a
/// missing one when the others were all well formed.
fn motor_constants<'m>(mo: &'m ast::Motor, cx: &mut Diagnostics) -> [Option<&'m ast::Expr>; 3] {
    const KEYS: [&str; 3] = ["kt", "km", "Rm"];
    let mut slots: [Option<&ast::Expr>; 3] = [None; 3];
    let mut complete = true;
    for (key, value) in &mo.constants {
        let written = key.to_string();
        let Some(k) = KEYS.iter().position(|&k| k == written) else {
            cx.error(key.span(), msg::motor_unknown_constant(&written));
            complete = false;
            continue;
        };
        if slots[k].is_some() {
            cx.error(key.span(), msg::motor_duplicate_constant(key));
            complete = false;
            continue;
        }
        slots[k] = Some(value);
    }
    for (k, v) in KEYS.iter().zip(&slots) {
        if v.is_none() && complete {
            cx.error(mo.paren, msg::motor_missing_constant(&mo.name, k));
        }
    }
    slots
}
