//! How symbols are spelled in generated Rust, in text and in LaTeX.

use crate::check::{Checked, Derived};
use crate::symbolic::poly::Sym;
use proc_macro2::{Ident, Span};

/// Spellings of the model's symbols.
pub struct Names {
    /// Parameter names.
    pub params: Vec<String>,
    /// Link names.
    pub links: Vec<String>,
    /// Input names: the torques, then the motors' voltages.
    pub inputs: Vec<String>,
    /// The derived parameters.
    pub derived: Vec<Derived>,
}

impl Names {
    /// From a checked model.
    pub fn new(m: &Checked) -> Self {
        Names {
            params: m.params.iter().map(|p| p.name.to_string()).collect(),
            links: m.links.iter().map(|l| l.name.to_string()).collect(),
            inputs: m
                .torques
                .iter()
                .map(|t| t.name.to_string())
                .chain(m.motors.iter().map(|t| t.name.to_string()))
                .collect(),
            derived: m.derived.clone(),
        }
    }

    /// The Rust local variable of a symbol (`_p<i>` for a derived parameter, `_om<l>` for the
    /// tangential rate of link `l`).
    pub fn rust(&self, s: Sym) -> Ident {
        match s {
            Sym::Derived(i) => Ident::new(&format!("_p{i}"), Span::call_site()),
            Sym::W(l) => Ident::new(&format!("_om{l}"), Span::call_site()),
            _ => Ident::new(&self.plain(s), Span::call_site()),
        }
    }

    /// The plain-text spelling (also the Rust local's name, except for derived parameters).
    pub fn plain(&self, s: Sym) -> String {
        match s {
            Sym::Param(i) => self.params[i as usize].clone(),
            Sym::Derived(i) => match self.derived[i as usize] {
                Derived::Reciprocal(p) => format!("(1/{})", self.params[p]),
            },
            Sym::Input(i) => self.inputs[i as usize].clone(),
            Sym::Q(l, k) => format!("{}_{}", self.links[l as usize], k + 1),
            Sym::Qd(l, k) => format!("d_{}_{}", self.links[l as usize], k + 1),
            Sym::Qdd(l, k) => format!("dd_{}_{}", self.links[l as usize], k + 1),
            Sym::W(l) => format!("om_{}", self.links[l as usize]),
        }
    }

    /// The LaTeX spelling.
    pub fn latex(&self, s: Sym) -> String {
        match s {
            Sym::Param(i) => latex_ident(&self.params[i as usize], None),
            Sym::Derived(i) => match self.derived[i as usize] {
                Derived::Reciprocal(p) => {
                    format!("{{{}^{{-1}}}}", latex_ident(&self.params[p], None))
                }
            },
            Sym::Input(i) => latex_ident(&self.inputs[i as usize], None),
            Sym::Q(l, k) => latex_ident(&self.links[l as usize], Some(k + 1)),
            Sym::Qd(l, k) => accent("\\dot", &latex_ident(&self.links[l as usize], Some(k + 1))),
            Sym::Qdd(l, k) => accent("\\ddot", &latex_ident(&self.links[l as usize], Some(k + 1))),
            Sym::W(l) => format!("\\omega_{{{}}}", latex_ident(&self.links[l as usize], None)),
        }
    }

    /// LaTeX for a link's name (a vector).
    pub fn latex_link(&self, l: usize) -> String {
        latex_ident(&self.links[l], None)
    }
}

/// Puts an accent on the base of `x_{sub}`: `\dot{x}_{sub}`.
fn accent(acc: &str, ident: &str) -> String {
    match ident.find("_{") {
        Some(i) => format!("{acc}{{{}}}{}", &ident[..i], &ident[i..]),
        None => format!("{acc}{{{ident}}}"),
    }
}

/// `L1` → `L_{1}`, `q2` with component 1 → `q_{21}`, `arm` → `\mathrm{arm}`.
pub fn latex_ident(name: &str, component: Option<u8>) -> String {
    let split = name
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_ascii_digit())
        .last()
        .map(|(i, _)| i)
        .unwrap_or(name.len());
    let (base, digits) = name.split_at(split);
    let base = base.trim_end_matches('_');
    let greek = [
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
    ];
    let base_tex = if base.chars().count() == 1 {
        base.to_string()
    } else if greek.contains(&base) {
        format!("\\{base}")
    } else {
        format!("\\mathrm{{{}}}", base.replace('_', "\\_"))
    };
    let mut sub = digits.to_string();
    if let Some(k) = component {
        if !sub.is_empty() && sub.len() == 1 {
            sub.push_str(&k.to_string());
        } else if sub.is_empty() {
            sub = k.to_string();
        } else {
            sub = format!("{sub},{k}");
        }
    }
    if sub.is_empty() {
        base_tex
    } else {
        format!("{base_tex}_{{{sub}}}")
    }
}
