//! The derived forms in MathML (presentation markup, which browsers render without scripts),
//! from the same structures the text and LaTeX renderers read: each polynomial factored into a
//! [`Graph`], the model's [`Names`], the [`Mechanics`]. [`render`] gives a list of titled
//! sections of `<math display="block">` equations; [`page`] one self-contained HTML page.

use super::names::Names;
use crate::check::{Checked, Manifold, RotationKind};
use crate::mechanics::{lower, Mechanics};
use crate::symbolic::graph::{Graph, Id, Node};
use crate::symbolic::passes::factor;
use crate::symbolic::poly::{Coeff, PMat, Poly, Sym};
use num_traits::{One, Signed};

/// A titled group of equations, each one `<math>` element.
pub struct Section {
    /// The heading.
    pub title: &'static str,
    /// One `<math display="block">…</math>` per equation.
    pub equations: Vec<String>,
}

fn mi(s: &str) -> String {
    format!("<mi>{s}</mi>")
}

fn mo(s: &str) -> String {
    format!("<mo>{s}</mo>")
}

fn mn(s: &str) -> String {
    format!("<mn>{s}</mn>")
}

fn row(parts: &[String]) -> String {
    format!("<mrow>{}</mrow>", parts.concat())
}

fn sub(base: &str, s: &str) -> String {
    format!("<msub>{base}{s}</msub>")
}

fn sup(base: &str, s: &str) -> String {
    format!("<msup>{base}{s}</msup>")
}

/// A fence that stretches to its contents (with a math font; the page asks for one).
fn fence(s: &str) -> String {
    format!("<mo fence=\"true\" stretchy=\"true\">{s}</mo>")
}

fn paren(s: &str) -> String {
    row(&[fence("("), s.to_string(), fence(")")])
}

const GREEK: [(&str, char); 22] = [
    ("alpha", 'α'),
    ("beta", 'β'),
    ("gamma", 'γ'),
    ("delta", 'δ'),
    ("epsilon", 'ε'),
    ("zeta", 'ζ'),
    ("eta", 'η'),
    ("theta", 'θ'),
    ("iota", 'ι'),
    ("kappa", 'κ'),
    ("lambda", 'λ'),
    ("mu", 'μ'),
    ("nu", 'ν'),
    ("xi", 'ξ'),
    ("pi", 'π'),
    ("rho", 'ρ'),
    ("sigma", 'σ'),
    ("tau", 'τ'),
    ("phi", 'φ'),
    ("chi", 'χ'),
    ("psi", 'ψ'),
    ("omega", 'ω'),
];

/// How a name is accented: not, `˙` (velocity) or `¨` (acceleration).
#[derive(Clone, Copy)]
enum Accent {
    None,
    Dot,
    Ddot,
}

/// `L1` → L with subscript 1, `q2` with component 1 → q with subscript 21, `arm` → upright
/// "arm", `theta` → θ; the accent sits on the base letter (as in the LaTeX, `\dot{q}_{21}`).
fn ident(name: &str, component: Option<u8>, accent: Accent) -> String {
    let split = name
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_ascii_digit())
        .last()
        .map_or(name.len(), |(i, _)| i);
    let (base, digits) = name.split_at(split);
    let base = base.trim_end_matches('_');
    let base_ml = match GREEK.iter().find(|(n, _)| *n == base) {
        Some((_, c)) => mi(&c.to_string()),
        None if base.chars().count() == 1 => mi(base),
        None => format!("<mi mathvariant=\"normal\">{base}</mi>"),
    };
    let base_ml = match accent {
        Accent::None => base_ml,
        Accent::Dot => format!("<mover accent=\"true\">{base_ml}<mo>&#x2D9;</mo></mover>"),
        Accent::Ddot => format!("<mover accent=\"true\">{base_ml}<mo>&#xA8;</mo></mover>"),
    };
    let mut subscript = digits.to_string();
    if let Some(k) = component {
        if subscript.len() <= 1 {
            subscript.push_str(&k.to_string());
        } else {
            subscript = format!("{subscript},{k}");
        }
    }
    if subscript.is_empty() {
        base_ml
    } else {
        sub(&base_ml, &mn(&subscript))
    }
}

/// The MathML of a symbol.
fn symbol(names: &Names, s: Sym) -> String {
    match s {
        Sym::Param(i) => ident(&names.params[i as usize], None, Accent::None),
        Sym::Derived(i) => match names.derived[i as usize] {
            crate::check::Derived::Reciprocal(p) => sup(
                &ident(&names.params[p], None, Accent::None),
                &row(&[mo("&#x2212;"), mn("1")]),
            ),
        },
        Sym::Input(i) => ident(&names.inputs[i as usize], None, Accent::None),
        Sym::Q(l, k) => ident(&names.links[l as usize], Some(k + 1), Accent::None),
        Sym::Qd(l, k) => ident(&names.links[l as usize], Some(k + 1), Accent::Dot),
        Sym::Qdd(l, k) => ident(&names.links[l as usize], Some(k + 1), Accent::Ddot),
        Sym::W(l) => sub(
            &mi("&#x3C9;"),
            &ident(&names.links[l as usize], None, Accent::None),
        ),
    }
}

fn link(names: &Names, l: usize, accent: Accent) -> String {
    ident(&names.links[l], None, accent)
}

struct Printer<'a> {
    g: Graph,
    names: &'a Names,
}

impl Printer<'_> {
    fn poly(&mut self, p: &Poly) -> String {
        let id = factor::build(&mut self.g, p);
        self.expr(id, 0)
    }

    fn number(c: &Coeff) -> String {
        let a = c.abs();
        if a.is_integer() {
            mn(&a.numer().to_string())
        } else {
            format!(
                "<mfrac>{}{}</mfrac>",
                mn(&a.numer().to_string()),
                mn(&a.denom().to_string())
            )
        }
    }

    /// `prec`: 0 sum context, 1 product context, 2 power base.
    fn expr(&mut self, id: Id, prec: u8) -> String {
        match self.g.node(id).clone() {
            Node::Num(c) => {
                let s = Self::number(&c);
                if c.is_negative() {
                    let s = row(&[mo("&#x2212;"), s]);
                    if prec > 0 {
                        paren(&s)
                    } else {
                        s
                    }
                } else {
                    s
                }
            }
            Node::Sym(s) => symbol(self.names, s),
            Node::Pow(b, e) => sup(&self.expr(b, 2), &mn(&e.to_string())),
            Node::Mul(ch) => {
                let (neg, body) = self.product(&ch);
                let s = if neg {
                    row(&[mo("&#x2212;"), body])
                } else {
                    body
                };
                if prec >= 2 || (neg && prec >= 1) {
                    paren(&s)
                } else {
                    s
                }
            }
            Node::Add(ch) => {
                let mut parts: Vec<(bool, String)> =
                    ch.iter().map(|&c| self.signed_term(c)).collect();
                // Positive terms first, as in the text and LaTeX.
                parts.sort_by_key(|p| p.0);
                let mut out = Vec::new();
                for (i, (neg, t)) in parts.into_iter().enumerate() {
                    match (i, neg) {
                        (0, false) => {}
                        (_, true) => out.push(mo("&#x2212;")),
                        (_, false) => out.push(mo("+")),
                    }
                    out.push(t);
                }
                let s = row(&out);
                if prec >= 1 {
                    paren(&s)
                } else {
                    s
                }
            }
        }
    }

    fn product(&mut self, ch: &[Id]) -> (bool, String) {
        let mut neg = false;
        let mut parts = Vec::new();
        let mut factors = Vec::new();
        for &c in ch {
            match self.g.node(c).clone() {
                Node::Num(k) => {
                    neg = k.is_negative();
                    if !k.abs().is_one() {
                        parts.push(Self::number(&k));
                    }
                }
                _ => factors.push(c),
            }
        }
        for f in factors {
            parts.push(self.expr(f, 1));
        }
        // Invisible times between factors.
        (neg, row(&[parts.join("<mo>&#x2062;</mo>")]))
    }

    fn signed_term(&mut self, id: Id) -> (bool, String) {
        match self.g.node(id).clone() {
            Node::Mul(ch) => self.product(&ch),
            Node::Num(k) if k.is_negative() => (true, Self::number(&k)),
            _ => (false, self.expr(id, 0)),
        }
    }

    fn matrix(&mut self, m: &PMat) -> String {
        if m.rows > 1 && m.rows == m.cols {
            if let Some(d) = m.as_scaled_identity() {
                let s = self.poly(&d);
                return row(&[paren(&s), sub(&mi("I"), &mn(&m.rows.to_string()))]);
            }
        }
        if m.rows == 1 && m.cols == 1 {
            return self.poly(m.at(0, 0));
        }
        let rows: Vec<String> = (0..m.rows)
            .map(|i| {
                let cells: Vec<String> = (0..m.cols)
                    .map(|j| format!("<mtd>{}</mtd>", self.poly(m.at(i, j))))
                    .collect();
                format!("<mtr>{}</mtr>", cells.concat())
            })
            .collect();
        row(&[
            fence("["),
            format!("<mtable>{}</mtable>", rows.concat()),
            fence("]"),
        ])
    }
}

/// One display equation `lhs = rhs`.
fn equation(lhs: &str, rhs: &str) -> String {
    format!(
        "<math display=\"block\"><mrow>{lhs}{}{rhs}</mrow></math>",
        mo("=")
    )
}

/// `∂U/∂q`.
fn partial(num: &str, den: &str) -> String {
    format!(
        "<mfrac>{}{}</mfrac>",
        row(&[mo("&#x2202;"), num.to_string()]),
        row(&[mo("&#x2202;"), den.to_string()])
    )
}

fn indexed(base: &str, i: usize, j: Option<usize>) -> String {
    let s = match j {
        Some(j) => format!("{i}{j}"),
        None => i.to_string(),
    };
    sub(&mi(base), &mn(&s))
}

fn norm_sq(x: &str) -> String {
    sup(
        &row(&[mo("&#x2016;"), x.to_string(), mo("&#x2016;")]),
        &mn("2"),
    )
}

fn transposed(x: &str) -> String {
    sup(x, &mi("T"))
}

/// Every derived form of a model, in the order of the text and LaTeX renderings.
pub fn render(m: &Checked, mech: &Mechanics, names: &Names) -> Vec<Section> {
    let mut p = Printer {
        g: Graph::new(),
        names,
    };
    let nl = mech.links.len();
    let mut out = vec![Section {
        title: "Positions",
        equations: positions(&mut p, m, mech),
    }];
    out.push(Section {
        title: "Energies",
        equations: vec![
            equation(&mi("T"), &p.poly(&mech.kinetic)),
            equation(&mi("U"), &p.poly(&mech.potential)),
        ],
    });
    let mut blocks = Vec::new();
    for i in 0..nl {
        for j in i..nl {
            blocks.push(equation(
                &indexed("m", i + 1, Some(j + 1)),
                &p.matrix(&mech.mass_blocks[i][j]),
            ));
        }
    }
    out.push(Section {
        title: "Mass blocks",
        equations: blocks,
    });
    out.push(Section {
        title: "F terms, potential gradients and generalized forces",
        equations: forces(&mut p, mech, names),
    });
    out.push(Section {
        title: "Equations of motion",
        equations: (0..nl).map(|i| motion(mech, names, i)).collect(),
    });
    let mut forward = Vec::new();
    for i in 0..nl {
        let q = link(names, i, Accent::None);
        let w = indexed("w", i + 1, None);
        let tangent = match mech.manifolds[i] {
            Manifold::S1 => row(&[w, mi("S"), q.clone()]),
            Manifold::S2 => row(&[w, mo("&#xD7;"), q.clone()]),
        };
        let rhs = row(&[
            tangent,
            mo("&#x2212;"),
            norm_sq(&link(names, i, Accent::Dot)),
            q.clone(),
        ]);
        forward.push(equation(&link(names, i, Accent::Ddot), &rhs));
    }
    forward.push(equation(&mi("A"), &p.matrix(&mech.reduced.a)));
    forward.push(equation(&mi("c"), &p.matrix(&mech.reduced.c)));
    out.push(Section {
        title: "Forward dynamics: A w = c, solved by LDLᵀ",
        equations: forward,
    });
    out
}

/// The positions of the masses and the orientations of the bodies.
fn positions(p: &mut Printer, m: &Checked, mech: &Mechanics) -> Vec<String> {
    let mut positions = Vec::new();
    for (a, x) in mech.positions.iter().enumerate() {
        let lhs = sub(
            &mi("x"),
            &format!("<mi mathvariant=\"normal\">{}</mi>", m.masses[a].name),
        );
        positions.push(equation(&lhs, &p.matrix(x)));
    }
    for r in &m.rotations {
        let name = format!("<mi mathvariant=\"normal\">{}</mi>", r.name);
        match &r.kind {
            RotationKind::Frame { axes, .. } => {
                let mut rm = PMat::zeros(3, 3);
                for (j, a) in axes.iter().enumerate() {
                    let c = lower(a, &mech.links);
                    for i in 0..3 {
                        *rm.at_mut(i, j) = c.at(i, 0).clone();
                    }
                }
                positions.push(equation(&sub(&mi("R"), &name), &p.matrix(&rm)));
            }
            RotationKind::Axis { axis, .. } => {
                let u = lower(axis, &mech.links);
                positions.push(equation(&sub(&mi("u"), &name), &p.matrix(&u)));
            }
        }
    }
    positions
}

/// The F terms, the potential gradients and the nonzero generalized forces.
fn forces(p: &mut Printer, mech: &Mechanics, names: &Names) -> Vec<String> {
    let nl = mech.links.len();
    let mut forces = Vec::new();
    for i in 0..nl {
        forces.push(equation(
            &indexed("F", i + 1, None),
            &p.matrix(&mech.f_terms[i]),
        ));
    }
    for i in 0..nl {
        forces.push(equation(
            &partial(&mi("U"), &link(names, i, Accent::None)),
            &p.matrix(&mech.grad_u[i]),
        ));
    }
    for i in 0..nl {
        if !mech.tau[i].is_zero() {
            forces.push(equation(
                &indexed("&#x3C4;", i + 1, None),
                &p.matrix(&mech.tau[i]),
            ));
        }
    }
    forces
}

/// The projected Euler–Lagrange equation of link `i` and its second-order constraint.
fn motion(mech: &Mechanics, names: &Names, i: usize) -> String {
    let nl = mech.links.len();
    let q = link(names, i, Accent::None);
    let mut sum = Vec::new();
    for j in 0..nl {
        if j > 0 {
            sum.push(mo("+"));
        }
        let qdd = link(names, j, Accent::Ddot);
        let blk = if j < i {
            transposed(&indexed("m", j + 1, Some(i + 1)))
        } else {
            indexed("m", i + 1, Some(j + 1))
        };
        sum.push(blk);
        sum.push(qdd);
    }
    sum.push(mo("+"));
    sum.push(indexed("F", i + 1, None));
    sum.push(mo("+"));
    sum.push(partial(&mi("U"), &q));
    if !mech.tau[i].is_zero() {
        sum.push(mo("&#x2212;"));
        sum.push(indexed("&#x3C4;", i + 1, None));
    }
    let projector = paren(&row(&[mi("I"), mo("&#x2212;"), q.clone(), transposed(&q)]));
    let lhs = row(&[projector, paren(&row(&sum))]);
    let constraint = row(&[
        transposed(&q),
        link(names, i, Accent::Ddot),
        mo("="),
        mo("&#x2212;"),
        norm_sq(&link(names, i, Accent::Dot)),
    ]);
    format!(
        "<math display=\"block\"><mrow>{lhs}{}{}<mo separator=\"true\">,</mo><mspace width=\"2em\"/>{constraint}</mrow></math>",
        mo("="),
        mn("0"),
    )
}

/// `&`, `<`, `>` and `"` escaped for HTML text and attributes.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One self-contained HTML page (no scripts, no external resources) with the model's derived
/// forms typeset in MathML under a short header: its name, description and manifold.
pub fn page(m: &Checked, mech: &Mechanics, names: &Names, description: &str) -> String {
    let manifold = mech
        .manifolds
        .iter()
        .map(|x| x.name().replace('1', "¹").replace('2', "²"))
        .collect::<Vec<_>>()
        .join(" × ");
    let links: Vec<String> = m
        .links
        .iter()
        .map(|l| format!("{} ∈ {}", l.name, l.manifold.name()))
        .collect();
    let mut body = String::new();
    for s in render(m, mech, names) {
        body.push_str(&format!("<section>\n<h2>{}</h2>\n", escape(s.title)));
        for e in s.equations {
            body.push_str(&format!("<div class=\"eq\">{e}</div>\n"));
        }
        body.push_str("</section>\n");
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{name}: derived equations</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n\
         <header>\n<h1>{name}</h1>\n<p class=\"what\">{description}</p>\n\
         <p class=\"meta\">on {manifold} ({links}); derived by furuta in the global formulation \
         (no angles): each link is a unit vector.</p>\n</header>\n<main>\n{body}</main>\n\
         </body>\n</html>\n",
        name = escape(&m.name.to_string()),
        description = escape(description),
        links = escape(&links.join(", ")),
    )
}

const STYLE: &str = "body { font-family: Georgia, 'DejaVu Serif', serif; margin: 2em auto; \
max-width: 64em; padding: 0 1.5em; color: #1d1d1f; background: #fdfdfb; line-height: 1.45; }
h1 { font-size: 1.9em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #d8d8d0; padding-bottom: 0.2em; margin-top: 1.6em; }
p.what { font-size: 1.1em; margin: 0.2em 0; }
p.meta { color: #555; margin-top: 0.2em; }
.eq { overflow-x: auto; padding: 0.35em 0; }
math { font-size: 1.2em; font-family: 'STIX Two Math', 'Latin Modern Math', 'DejaVu Math TeX Gyre', \
'Cambria Math', math; }
mtd { padding: 0.15em 0.6em; }
";
