//! Step 5 of the checker: point masses and bodies, with the proofs that bodies' orientations are
//! rotations on the manifold.

use super::{rotation, shapes, Checker, Mass, Rotation, RotationKind, TExpr};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast::{self, Extent};
use syn::Ident;

impl Checker<'_> {
    /// Checks the point masses.
    pub(super) fn masses(&self, masses: Vec<ast::Mass>, cx: &mut Diagnostics) -> Vec<Mass> {
        let mut out = Vec::new();
        for m in masses {
            let mass = self.scalar_of_params(&m.mass, msg::what::MASS, cx);
            let position = self.vector(&m.position, msg::position_shape, cx);
            if let (Some(mass), Some(position)) = (mass, position) {
                out.push(Mass {
                    name: m.name,
                    mass,
                    mass_span: m.mass.extent(),
                    position,
                    position_span: m.position.extent(),
                });
            }
        }
        out
    }

    /// Checks the bodies: each one's centre of mass joins `masses`, its rotational inertia is
    /// returned.
    pub(super) fn bodies(
        &self,
        bodies: Vec<ast::Body>,
        masses: &mut Vec<Mass>,
        cx: &mut Diagnostics,
    ) -> Vec<Rotation> {
        let mut out = Vec::new();
        for b in bodies {
            let mass = self.scalar_of_params(&b.mass, msg::what::MASS, cx);
            let position = self.vector(&b.position, msg::position_shape, cx);
            let kind = match &b.rotation {
                ast::BodyRotation::Frame {
                    keyword,
                    axes,
                    axes_span,
                    moments,
                    moments_span,
                } => self.frame(
                    &b.name,
                    *keyword,
                    (axes, *axes_span),
                    (moments, *moments_span),
                    cx,
                ),
                ast::BodyRotation::Axis {
                    keyword,
                    axis,
                    moment,
                } => self.axis(&b.name, *keyword, axis, moment, cx),
            };
            if let (Some(mass), Some(position), Some(kind)) = (mass, position, kind) {
                out.push(Rotation {
                    name: b.name.clone(),
                    mass: masses.len(),
                    kind,
                });
                masses.push(Mass {
                    name: b.name,
                    mass,
                    mass_span: b.mass.extent(),
                    position,
                    position_span: b.position.extent(),
                });
            }
        }
        out
    }

    /// `axes [a, b, c] inertia [Ja, Jb, Jc]`: three axes proven a rotation, three moments
    /// satisfying the triangle inequality.
    fn frame(
        &self,
        body: &Ident,
        keyword: proc_macro2::Span,
        (axes, axes_span): (&[ast::Expr], proc_macro2::Span),
        (moments, moments_span): (&[ast::Expr], proc_macro2::Span),
        cx: &mut Diagnostics,
    ) -> Option<RotationKind> {
        if axes.len() != 3 {
            cx.error(axes_span, msg::axes_count(axes.len()));
        }
        if moments.len() != 3 {
            cx.error(moments_span, msg::moments_count(moments.len()));
        }
        let ax: Vec<Option<TExpr>> = axes
            .iter()
            .map(|a| self.vector(a, msg::axis_shape, cx))
            .collect();
        let mo: Vec<Option<TExpr>> = moments
            .iter()
            .map(|j| self.scalar_of_params(j, msg::what::MOMENT, cx))
            .collect();
        if axes.len() != 3 || moments.len() != 3 {
            return None;
        }
        let ax = ax.into_iter().collect::<Option<Vec<_>>>()?;
        let mo = mo.into_iter().collect::<Option<Vec<_>>>()?;
        let extent = Extent {
            first: keyword,
            last: axes_span,
        };
        let ok = rotation::prove_rotation(body, &ax, &self.link_syms, extent, cx);
        let ok = ok && rotation::check_triangle(body, &mo, &self.defaults, moments_span, cx);
        ok.then_some(RotationKind::Frame {
            axes: ax,
            moments: mo,
        })
    }

    /// `axis u inertia J`: a unit axis (proven on the manifold) and a transverse moment.
    fn axis(
        &self,
        body: &Ident,
        keyword: proc_macro2::Span,
        axis: &ast::Expr,
        moment: &ast::Expr,
        cx: &mut Diagnostics,
    ) -> Option<RotationKind> {
        let ax = self.vector(axis, msg::axis_shape, cx);
        let mo = self.scalar_of_params(moment, msg::what::MOMENT, cx);
        let (ax, mo) = (ax?, mo?);
        let extent = Extent {
            first: keyword,
            last: axis.extent().last,
        };
        rotation::prove_unit(body, &ax, &self.link_syms, extent, cx).then_some(RotationKind::Axis {
            axis: ax,
            moment: mo,
        })
    }

    /// A vector of R³; `what` words the message for another shape.
    pub(super) fn vector(
        &self,
        e: &ast::Expr,
        what: fn(String) -> String,
        cx: &mut Diagnostics,
    ) -> Option<TExpr> {
        let t = shapes::check_expr(e, self.scope, Some((3, 1)), cx)?;
        if t.shape != Some((3, 1)) {
            cx.error_at(e.extent(), what(shapes::describe(t.shape)));
            return None;
        }
        Some(t.expr)
    }

    /// A scalar of the parameters only (a mass, a moment, a coefficient); `what` names it in
    /// the messages.
    pub(super) fn scalar_of_params(
        &self,
        e: &ast::Expr,
        what: &str,
        cx: &mut Diagnostics,
    ) -> Option<TExpr> {
        let t = shapes::check_expr(e, self.scope, None, cx)?;
        if t.shape.is_some() {
            cx.error_at(e.extent(), msg::not_scalar(what, shapes::describe(t.shape)));
            return None;
        }
        if t.expr.mentions_link() {
            cx.error_at(e.extent(), msg::depends_on_links(what));
            return None;
        }
        Some(t.expr)
    }
}
