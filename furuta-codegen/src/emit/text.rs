//! The derived forms as plain text and as LaTeX.

use super::names::Names;
use crate::check::lower::lower;
use crate::check::{Checked, Manifold, RotationKind};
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
    let mut r = Render {
        p: Printer {
            g: &mut g,
            names,
            style,
        },
        m,
        mech,
        out: String::new(),
    };
    r.header();
    r.positions();
    r.rotations();
    r.energies();
    r.blocks_and_forces();
    r.equations_of_motion();
    r.forward_dynamics();
    r.footer();
    match style {
        Style::Text => r.out,
        Style::Latex => accents_on_base(&r.out),
    }
}

/// The rendering of one model in one style: the printer, the model and the text so far.
/// Writing to a `String` cannot fail; the `fmt::Result`s are ignored.
struct Render<'a> {
    p: Printer<'a>,
    m: &'a Checked,
    mech: &'a Mechanics,
    out: String,
}

impl Render<'_> {
    fn style(&self) -> Style {
        self.p.style
    }

    /// `lhs = rhs` (an aligned row in LaTeX).
    fn line(&mut self, lhs: &str, rhs: &str) {
        let _ = match self.style() {
            Style::Text => writeln!(self.out, "{lhs} = {rhs}"),
            Style::Latex => writeln!(self.out, "{lhs} &= {rhs} \\\\"),
        };
    }

    /// `name = matrix`.
    fn matrix_line(&mut self, lhs: &str, m: &PMat) {
        let rhs = self.p.matrix(m);
        self.line(lhs, &rhs);
    }

    /// `base_k` (text: `base_k`, LaTeX: `base_{k}`).
    fn indexed(&self, base: &str, k: &str) -> String {
        match self.style() {
            Style::Text => format!("{base}_{k}"),
            Style::Latex => format!("{base}_{{{k}}}"),
        }
    }

    /// `base_name` with an upright name (for masses and bodies).
    fn named(&self, text: &str, latex: &str, name: &str) -> String {
        match self.style() {
            Style::Text => format!("{text}_{name}"),
            Style::Latex => format!("{latex}_{{\\mathrm{{{}}}}}", name.replace('_', "\\_")),
        }
    }

    fn link_tex(&self, i: usize) -> String {
        self.p.names.latex_link(i)
    }

    /// The model's name, manifold and links (text), or the opening of the `aligned` environment.
    fn header(&mut self) {
        if self.style() == Style::Latex {
            let _ = writeln!(self.out, "\\begin{{aligned}}");
            return;
        }
        let manifold = self
            .mech
            .manifolds
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(" x ");
        let _ = writeln!(self.out, "model {} on {manifold}", self.m.name);
        for (i, l) in self.m.links.iter().enumerate() {
            let comps: Vec<String> = self.mech.links[i]
                .q
                .iter()
                .map(|&s| self.p.names.plain(s))
                .collect();
            let _ = writeln!(
                self.out,
                "link {} in {} = ({})",
                l.name,
                l.manifold.name(),
                comps.join(", ")
            );
        }
    }

    /// The masses' positions.
    fn positions(&mut self) {
        let (m, mech) = (self.m, self.mech);
        for (a, x) in mech.positions.iter().enumerate() {
            let lhs = self.named("x", "x", &m.masses[a].name.to_string());
            self.matrix_line(&lhs, x);
        }
    }

    /// The bodies' rotations (or symmetry axes).
    fn rotations(&mut self) {
        let (m, mech) = (self.m, self.mech);
        for r in &m.rotations {
            let name = r.name.to_string();
            let (lhs, mat) = match &r.kind {
                RotationKind::Frame { axes, .. } => {
                    let mut rm = PMat::zeros(3, 3);
                    for (j, a) in axes.iter().enumerate() {
                        let col = lower(a, &mech.links);
                        for i in 0..3 {
                            *rm.at_mut(i, j) = col.at(i, 0).clone();
                        }
                    }
                    (self.named("R", "R", &name), rm)
                }
                RotationKind::Axis { axis, .. } => {
                    (self.named("axis", "u", &name), lower(axis, &mech.links))
                }
            };
            self.matrix_line(&lhs, &mat);
        }
    }

    /// `T` and `U`.
    fn energies(&mut self) {
        let t = self.p.poly(&self.mech.kinetic);
        self.line("T", &t);
        let u = self.p.poly(&self.mech.potential);
        self.line("U", &u);
    }

    /// The mass blocks, the F terms, the potential's gradients and the inputs' terms.
    fn blocks_and_forces(&mut self) {
        let (m, mech) = (self.m, self.mech);
        let nl = mech.links.len();
        for i in 0..nl {
            for j in i..nl {
                let lhs = match self.style() {
                    Style::Text => format!("m_{}_{}", i + 1, j + 1),
                    Style::Latex => format!("m_{{{}{}}}", i + 1, j + 1),
                };
                self.matrix_line(&lhs, &mech.mass_blocks[i][j]);
            }
        }
        for i in 0..nl {
            let lhs = self.indexed("F", &(i + 1).to_string());
            self.matrix_line(&lhs, &mech.f_terms[i]);
        }
        for i in 0..nl {
            let lhs = match self.style() {
                Style::Text => format!("dU/d{}", m.links[i].name),
                Style::Latex => format!("\\frac{{\\partial U}}{{\\partial {}}}", self.link_tex(i)),
            };
            self.matrix_line(&lhs, &mech.grad_u[i]);
        }
        for i in 0..nl {
            if !mech.tau[i].is_zero() {
                let lhs = self.indexed(
                    if self.style() == Style::Text {
                        "tau"
                    } else {
                        "\\tau"
                    },
                    &(i + 1).to_string(),
                );
                self.matrix_line(&lhs, &mech.tau[i]);
            }
        }
    }

    /// The projected Euler–Lagrange equation of each link.
    fn equations_of_motion(&mut self) {
        for i in 0..self.mech.links.len() {
            match self.style() {
                Style::Text => self.equation_text(i),
                Style::Latex => self.equation_latex(i),
            }
        }
    }

    fn equation_text(&mut self, i: usize) {
        let m = self.m;
        let nl = m.links.len();
        let qi = &m.links[i].name;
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
        if !self.mech.tau[i].is_zero() {
            sum.push(format!("- tau_{}", i + 1));
        }
        let _ = writeln!(
            self.out,
            "EL_{}: (I - {qi} {qi}^T) ({}) = 0,  {qi}^T {qi}'' = -|{qi}'|^2",
            i + 1,
            sum.join(" + ").replace("+ -", "-")
        );
    }

    fn equation_latex(&mut self, i: usize) {
        let nl = self.m.links.len();
        let q = self.link_tex(i);
        let mut sum: Vec<String> = (0..nl)
            .map(|j| {
                let qj = self.link_tex(j);
                if j < i {
                    format!("m_{{{}{}}}^T \\ddot{{{qj}}}", j + 1, i + 1)
                } else {
                    format!("m_{{{}{}}} \\ddot{{{qj}}}", i + 1, j + 1)
                }
            })
            .collect();
        sum.push(format!("F_{{{}}}", i + 1));
        sum.push(format!("\\frac{{\\partial U}}{{\\partial {q}}}"));
        let tau = if self.mech.tau[i].is_zero() {
            String::new()
        } else {
            format!(" - \\tau_{{{}}}", i + 1)
        };
        let _ = writeln!(
            self.out,
            "0 &= \\left(I - {q} {q}^T\\right)\\left({}{tau}\\right), \\quad {q}^T \\ddot{{{q}}} = -\\lVert \\dot{{{q}}} \\rVert^2 \\\\",
            sum.join(" + ")
        );
    }

    /// `q̈_i = B_i w_i − |q̇_i|² q_i` for each link, and `A` and `c`.
    fn forward_dynamics(&mut self) {
        for i in 0..self.mech.links.len() {
            let w = self.indexed("w", &(i + 1).to_string());
            let (lhs, rhs) = match self.style() {
                Style::Text => {
                    let qi = &self.m.links[i].name;
                    let turn = match self.mech.manifolds[i] {
                        Manifold::S1 => "S",
                        Manifold::S2 => "x",
                    };
                    (
                        format!("{qi}''"),
                        format!("{w} {turn} {qi} - |{qi}'|^2 {qi}"),
                    )
                }
                Style::Latex => {
                    let q = self.link_tex(i);
                    let turn = match self.mech.manifolds[i] {
                        Manifold::S1 => "S",
                        Manifold::S2 => "\\times",
                    };
                    (
                        format!("\\ddot{{{q}}}"),
                        format!("{w} {turn} {q} - \\lVert \\dot{{{q}}} \\rVert^2 {q}"),
                    )
                }
            };
            self.line(&lhs, &rhs);
        }
        if self.style() == Style::Text {
            let _ = writeln!(self.out, "A w = c, solved by LDL^T, with");
        }
        let mech = self.mech;
        let reduced = &mech.reduced;
        self.matrix_line("A", &reduced.a);
        self.matrix_line("c", &reduced.c);
        // The tangential rates `c` is written in.
        for i in (0..mech.links.len()).filter(|&i| mech.omega[i]) {
            let s = crate::symbolic::poly::Sym::W(i as u16);
            let (lhs, rhs) = match self.style() {
                Style::Text => {
                    let qi = &self.m.links[i].name;
                    (self.p.names.plain(s), format!("(S {qi})^T {qi}'"))
                }
                Style::Latex => {
                    let q = self.link_tex(i);
                    (self.p.names.latex(s), format!("(S {q})^T \\dot{{{q}}}"))
                }
            };
            self.line(&lhs, &rhs);
        }
    }

    /// The closing of the `aligned` environment (LaTeX).
    fn footer(&mut self) {
        if self.style() == Style::Latex {
            let _ = writeln!(
                self.out,
                "&\\text{{with }} A w = c \\text{{ solved by }} L D L^T"
            );
            let _ = writeln!(self.out, "\\end{{aligned}}");
        }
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
