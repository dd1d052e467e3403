//! The derived forms as plain text and as LaTeX.

use super::names::Names;
use crate::check::Checked;
use crate::mechanics::Mechanics;
use crate::symbolic::graph::{Graph, Id, Node};
use crate::symbolic::passes::factor;
use crate::symbolic::poly::{PMat, Poly};
use num_traits::{One, Signed};
use std::fmt::Write;

/// Output syntax.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Plain text.
    Text,
    /// LaTeX (an `aligned` environment).
    Latex,
}

struct Printer<'a> {
    g: &'a mut Graph,
    names: &'a Names,
    style: Style,
}

impl Printer<'_> {
    fn poly(&mut self, p: &Poly) -> String {
        let id = factor::build(self.g, p);
        self.expr(id, 0)
    }

    /// `prec`: 0 sum context, 1 product context, 2 power base.
    fn expr(&mut self, id: Id, prec: u8) -> String {
        let node = self.g.node(id).clone();
        match node {
            Node::Num(c) => {
                let s = match self.style {
                    Style::Latex if !c.is_integer() => {
                        let sign = if c.is_negative() { "-" } else { "" };
                        format!("{sign}\\tfrac{{{}}}{{{}}}", c.numer().abs(), c.denom())
                    }
                    _ => c.to_string(),
                };
                if c.is_negative() && prec > 0 {
                    format!("({s})")
                } else {
                    s
                }
            }
            Node::Sym(s) => match self.style {
                Style::Text => self.names.plain(s),
                Style::Latex => self.names.latex(s),
            },
            Node::Pow(b, e) => {
                let base = self.expr(b, 2);
                match self.style {
                    Style::Text => format!("{base}^{e}"),
                    Style::Latex => format!("{base}^{{{e}}}"),
                }
            }
            Node::Mul(ch) => {
                let (neg, body) = self.product(&ch);
                let s = if neg { format!("-{body}") } else { body };
                if prec >= 2 || (neg && prec >= 1) {
                    self.paren(&s)
                } else {
                    s
                }
            }
            Node::Add(ch) => {
                let mut parts: Vec<(bool, String)> =
                    ch.iter().map(|&c| self.signed_term(c)).collect();
                // Positive terms first reads better.
                parts.sort_by_key(|p| p.0);
                let mut s = String::new();
                for (i, (neg, t)) in parts.iter().enumerate() {
                    match (i, neg) {
                        (0, false) => s.push_str(t),
                        (0, true) => write!(s, "-{t}").unwrap_or_default(),
                        (_, false) => write!(s, " + {t}").unwrap_or_default(),
                        (_, true) => write!(s, " - {t}").unwrap_or_default(),
                    }
                }
                if prec >= 1 {
                    self.paren(&s)
                } else {
                    s
                }
            }
        }
    }

    fn paren(&self, s: &str) -> String {
        match self.style {
            Style::Text => format!("({s})"),
            Style::Latex => format!("\\left({s}\\right)"),
        }
    }

    /// A product's factors, with the sign of its coefficient separated.
    fn product(&mut self, ch: &[Id]) -> (bool, String) {
        let mut neg = false;
        let mut coeff = None;
        let mut factors = Vec::new();
        for &c in ch {
            match self.g.node(c).clone() {
                Node::Num(k) => {
                    neg = k.is_negative();
                    let a = k.abs();
                    if !a.is_one() {
                        coeff = Some(self.expr_num(&a));
                    }
                }
                _ => factors.push(c),
            }
        }
        let mut parts: Vec<String> = coeff.into_iter().collect();
        for f in factors {
            parts.push(self.expr(f, 1));
        }
        let sep = match self.style {
            Style::Text => "*",
            Style::Latex => " ",
        };
        (neg, parts.join(sep))
    }

    fn expr_num(&mut self, k: &crate::symbolic::poly::Coeff) -> String {
        let id = self.g.num(k.clone());
        self.expr(id, 1)
    }

    fn signed_term(&mut self, id: Id) -> (bool, String) {
        match self.g.node(id).clone() {
            Node::Mul(ch) => self.product(&ch),
            Node::Num(k) if k.is_negative() => (true, self.expr_num(&k.abs())),
            _ => (false, self.expr(id, 0)),
        }
    }

    fn matrix(&mut self, m: &PMat) -> String {
        if m.rows > 1 && m.rows == m.cols {
            if let Some(d) = m.as_scaled_identity() {
                let s = self.poly(&d);
                return match self.style {
                    Style::Text => format!("({s}) I"),
                    Style::Latex => format!("\\left({s}\\right) I_{{{}}}", m.rows),
                };
            }
        }
        let rows: Vec<Vec<String>> = (0..m.rows)
            .map(|i| (0..m.cols).map(|j| self.poly(m.at(i, j))).collect())
            .collect();
        match self.style {
            Style::Text => {
                if m.cols == 1 {
                    let v: Vec<String> = rows.into_iter().map(|r| r[0].clone()).collect();
                    format!("[{}]", v.join(", "))
                } else {
                    let v: Vec<String> = rows.into_iter().map(|r| r.join(", ")).collect();
                    format!("[{}]", v.join("; "))
                }
            }
            Style::Latex => {
                let v: Vec<String> = rows.into_iter().map(|r| r.join(" & ")).collect();
                format!("\\begin{{bmatrix}} {} \\end{{bmatrix}}", v.join(" \\\\ "))
            }
        }
    }
}

/// Renders every derived form of a model.
pub fn render(m: &Checked, mech: &Mechanics, names: &Names, style: Style) -> String {
    let mut g = Graph::new();
    let mut p = Printer {
        g: &mut g,
        names,
        style,
    };
    let mut out = String::new();
    let nl = mech.links.len();
    let link_tex = |i: usize| names.latex_link(i);
    let manifold = mech
        .manifolds
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join(" x ");
    // Writing to a String cannot fail; results are ignored.
    let line = |out: &mut String, lhs: String, rhs: String| match style {
        Style::Text => {
            let _ = writeln!(out, "{lhs} = {rhs}");
        }
        Style::Latex => {
            let _ = writeln!(out, "{lhs} &= {rhs} \\\\");
        }
    };
    match style {
        Style::Text => {
            let _ = writeln!(out, "model {} on {manifold}", m.name);
            for (i, l) in m.links.iter().enumerate() {
                let comps: Vec<String> = mech.links[i].q.iter().map(|&s| names.plain(s)).collect();
                let _ = writeln!(
                    out,
                    "link {} in {} = ({})",
                    l.name,
                    l.manifold.name(),
                    comps.join(", ")
                );
            }
        }
        Style::Latex => {
            let _ = writeln!(out, "\\begin{{aligned}}");
        }
    }
    for (a, x) in mech.positions.iter().enumerate() {
        let name = m.masses[a].name.to_string();
        let lhs = match style {
            Style::Text => format!("x_{name}"),
            Style::Latex => format!("x_{{\\mathrm{{{}}}}}", name.replace('_', "\\_")),
        };
        let rhs = p.matrix(x);
        line(&mut out, lhs, rhs);
    }
    for r in &m.rotations {
        let name = r.name.to_string();
        let tex = name.replace('_', "\\_");
        let (lhs, mat) = match &r.kind {
            crate::check::RotationKind::Frame { axes, .. } => {
                let cols: Vec<PMat> = axes
                    .iter()
                    .map(|a| crate::mechanics::lower(a, &mech.links))
                    .collect();
                let mut rm = PMat::zeros(3, 3);
                for (j, c) in cols.iter().enumerate() {
                    for i in 0..3 {
                        *rm.at_mut(i, j) = c.at(i, 0).clone();
                    }
                }
                let lhs = match style {
                    Style::Text => format!("R_{name}"),
                    Style::Latex => format!("R_{{\\mathrm{{{tex}}}}}"),
                };
                (lhs, rm)
            }
            crate::check::RotationKind::Axis { axis, .. } => {
                let lhs = match style {
                    Style::Text => format!("axis_{name}"),
                    Style::Latex => format!("u_{{\\mathrm{{{tex}}}}}"),
                };
                (lhs, crate::mechanics::lower(axis, &mech.links))
            }
        };
        let rhs = p.matrix(&mat);
        line(&mut out, lhs, rhs);
    }
    let t = p.poly(&mech.kinetic);
    line(&mut out, "T".into(), t);
    let u = p.poly(&mech.potential);
    line(&mut out, "U".into(), u);
    for i in 0..nl {
        for j in i..nl {
            let lhs = match style {
                Style::Text => format!("m_{}_{}", i + 1, j + 1),
                Style::Latex => format!("m_{{{}{}}}", i + 1, j + 1),
            };
            let rhs = p.matrix(&mech.mass_blocks[i][j]);
            line(&mut out, lhs, rhs);
        }
    }
    for i in 0..nl {
        let lhs = match style {
            Style::Text => format!("F_{}", i + 1),
            Style::Latex => format!("F_{{{}}}", i + 1),
        };
        let rhs = p.matrix(&mech.f_terms[i]);
        line(&mut out, lhs, rhs);
    }
    for i in 0..nl {
        let lhs = match style {
            Style::Text => format!("dU/d{}", m.links[i].name),
            Style::Latex => format!("\\frac{{\\partial U}}{{\\partial {}}}", link_tex(i)),
        };
        let rhs = p.matrix(&mech.grad_u[i]);
        line(&mut out, lhs, rhs);
    }
    for i in 0..nl {
        if mech.tau[i].is_zero() {
            continue;
        }
        let lhs = match style {
            Style::Text => format!("tau_{}", i + 1),
            Style::Latex => format!("\\tau_{{{}}}", i + 1),
        };
        let rhs = p.matrix(&mech.tau[i]);
        line(&mut out, lhs, rhs);
    }
    // Equations of motion.
    for i in 0..nl {
        let qi = &m.links[i].name;
        match style {
            Style::Text => {
                let mut sum: Vec<String> = (0..nl)
                    .map(|j| {
                        if j < i {
                            format!("m_{}_{}^T {}''", j + 1, i + 1, m.links[j].name)
                        } else {
                            format!("m_{}_{} {}''", i + 1, j + 1, m.links[j].name)
                        }
                    })
                    .collect();
                sum.push(format!("F_{}", i + 1));
                sum.push(format!("dU/d{qi}"));
                if !mech.tau[i].is_zero() {
                    sum.push(format!("- tau_{}", i + 1));
                }
                let _ = writeln!(
                    out,
                    "EL_{}: (I - {qi} {qi}^T) ({}) = 0,  {qi}^T {qi}'' = -|{qi}'|^2",
                    i + 1,
                    sum.join(" + ").replace("+ -", "-")
                );
            }
            Style::Latex => {
                let q = link_tex(i);
                let mut sum: Vec<String> = (0..nl)
                    .map(|j| {
                        let qj = link_tex(j);
                        if j < i {
                            format!("m_{{{}{}}}^T \\ddot{{{qj}}}", j + 1, i + 1)
                        } else {
                            format!("m_{{{}{}}} \\ddot{{{qj}}}", i + 1, j + 1)
                        }
                    })
                    .collect();
                sum.push(format!("F_{{{}}}", i + 1));
                sum.push(format!("\\frac{{\\partial U}}{{\\partial {q}}}"));
                let tau = if mech.tau[i].is_zero() {
                    String::new()
                } else {
                    format!(" - \\tau_{{{}}}", i + 1)
                };
                let _ = writeln!(
                    out,
                    "0 &= \\left(I - {q} {q}^T\\right)\\left({}{tau}\\right), \\quad {q}^T \\ddot{{{q}}} = -\\lVert \\dot{{{q}}} \\rVert^2 \\\\",
                    sum.join(" + ")
                );
            }
        }
    }
    // Forward dynamics.
    let r = &mech.reduced;
    for i in 0..nl {
        let qi = &m.links[i].name;
        let w = match style {
            Style::Text => format!("w_{}", i + 1),
            Style::Latex => format!("w_{{{}}}", i + 1),
        };
        let (lhs, rhs) = match (style, mech.manifolds[i]) {
            (Style::Text, crate::check::Manifold::S1) => {
                (format!("{qi}''"), format!("{w} S {qi} - |{qi}'|^2 {qi}"))
            }
            (Style::Text, crate::check::Manifold::S2) => {
                (format!("{qi}''"), format!("{w} x {qi} - |{qi}'|^2 {qi}"))
            }
            (Style::Latex, crate::check::Manifold::S1) => {
                let q = link_tex(i);
                (
                    format!("\\ddot{{{q}}}"),
                    format!("{w} S {q} - \\lVert \\dot{{{q}}} \\rVert^2 {q}"),
                )
            }
            (Style::Latex, crate::check::Manifold::S2) => {
                let q = link_tex(i);
                (
                    format!("\\ddot{{{q}}}"),
                    format!("{w} \\times {q} - \\lVert \\dot{{{q}}} \\rVert^2 {q}"),
                )
            }
        };
        line(&mut out, lhs, rhs);
    }
    let a = p.matrix(&r.a);
    let c = p.matrix(&r.c);
    match style {
        Style::Text => {
            let _ = writeln!(out, "A w = c, solved by LDL^T, with");
            line(&mut out, "A".into(), a);
            line(&mut out, "c".into(), c);
        }
        Style::Latex => {
            line(&mut out, "A".into(), a);
            line(&mut out, "c".into(), c);
            let _ = writeln!(
                out,
                "&\\text{{with }} A w = c \\text{{ solved by }} L D L^T"
            );
            let _ = writeln!(out, "\\end{{aligned}}");
        }
    }
    match style {
        Style::Text => out,
        Style::Latex => accents_on_base(&out),
    }
}

/// Rewrites `\dot{q_{1}}` as `\dot{q}_{1}` (accents on the base letter only).
fn accents_on_base(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find("dot{") {
        let (head, tail) = rest.split_at(i + 4);
        out.push_str(head);
        // The accented group ends at the matching brace.
        let mut depth = 1usize;
        let mut end = None;
        for (k, c) in tail.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = Some(k);
                        break;
                    }
                }
                _ => {}
            }
        }
        let Some(end) = end else {
            out.push_str(tail);
            return out;
        };
        let inner = &tail[..end];
        match inner.find("_{") {
            Some(u) if !inner[..u].contains('{') => {
                out.push_str(&inner[..u]);
                out.push('}');
                out.push_str(&inner[u..]);
            }
            _ => {
                out.push_str(inner);
                out.push('}');
            }
        }
        rest = &tail[end + 1..];
    }
    out.push_str(rest);
    out
}
