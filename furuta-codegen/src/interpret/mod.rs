//! A model evaluated without compiling it: the same derived polynomials the emitter writes out
//! (factored and shared in one graph per function, exactly as [`crate::emit::rust`] builds them),
//! flattened into tapes of `f64` operations, and the same reduced system `A w = c` solved by the
//! same unrolled LDLᵀ steps in the same elimination order. Dimensions are known at run time only,
//! so vectors are slices and matrices column-major `Vec<f64>`.
//!
//! The results agree with the generated code to round-off; they are slower to get (a tape walk
//! and a few allocations per call instead of straight-line code), which is the price of trying a
//! model file in a second without rebuilding.
//!
//! ```
//! use furuta_codegen::interpret::Interpreted;
//!
//! let m = Interpreted::from_tokens(r#"::furuta_core;
//!     /// A planar pendulum.
//!     pub model Planar {
//!         parameters { m: mass = 2.0, l: length = 0.5, g: real = 9.81 }
//!         links { q: S1 }
//!         masses { bob: m at l * C * q }
//!         gravity g;
//!     }"#.parse().unwrap()).expect("a valid model");
//! assert_eq!((m.nq(), m.nu()), (2, 0));
//! let p = m.defaults();
//! // The link turns in the horizontal plane (gravity acts along e3): at rest nothing moves.
//! let qdd = m.forward_dynamics(&p, &[1.0, 0.0], &[0.0, 0.0], &[]);
//! assert!(qdd.iter().all(|x| x.abs() < 1e-15));
//! // Turning at ω = 2 rad/s: the centripetal acceleration −ω² q.
//! let qdd = m.forward_dynamics(&p, &[1.0, 0.0], &[0.0, 2.0], &[]);
//! assert!((qdd[0] + 4.0).abs() < 1e-14 && qdd[1].abs() < 1e-14);
//! assert!((m.kinetic_energy(&p, &[1.0, 0.0], &[0.0, 2.0]) - 0.5 * 2.0 * 0.25 * 4.0).abs() < 1e-14);
//! ```

mod solve;
mod tape;

pub use tape::{Env, Tape};

use crate::check::{self, Checked, Manifold, ParamKind};
use crate::emit::{mathml, names::Names, text};
use crate::mechanics::{self, Mechanics};
use crate::parse;
use crate::symbolic::poly::{PMat, Poly, Sym};
use proc_macro2::{Span, TokenStream};
use solve::Layout;

/// A parameter of an interpreted model.
#[derive(Clone, Debug)]
pub struct Parameter {
    /// Its name.
    pub name: String,
    /// What it measures.
    pub kind: ParamKind,
    /// The default the file gives.
    pub default: f64,
    /// Its doc comment.
    pub doc: String,
}

/// The Jacobians of the forward dynamics: `q̈` with `∂q̈/∂q`, `∂q̈/∂q̇` (`nq × nq`) and `∂q̈/∂u`
/// (`nq × nu`), column-major.
#[derive(Clone, Debug)]
pub struct Jacobians {
    /// `q̈`.
    pub qdd: Vec<f64>,
    /// `∂q̈/∂q`.
    pub q: Vec<f64>,
    /// `∂q̈/∂q̇`.
    pub qd: Vec<f64>,
    /// `∂q̈/∂u`.
    pub u: Vec<f64>,
}

/// The tapes of every method, built once.
#[derive(Clone, Debug)]
struct Tapes {
    positions: Tape,
    kinetic: Tape,
    potential: Tape,
    mass_matrix: Tape,
    f_terms: Tape,
    potential_gradient: Tape,
    kinetic_gradient: Tape,
    momentum_jacobian: Tape,
    kinetic_gradient_jacobians: Tape,
    force_velocity_jacobian: Tape,
    force: Tape,
    /// `G(q) = ∂τ/∂u` (column-major).
    input_matrix: Tape,
    equations: Tape,
    /// The lower triangle's nonzeros of `A` (row by row), `c`, then `|q̇_i|²` per link.
    system: Tape,
    /// For each q variable the nonzeros of `∂A/∂q_k` (lower, row by row), then `∂c/∂x` for every
    /// variable `x` of `(q, q̇, u)`.
    system_derivatives: Tape,
}

/// A model file compiled to tapes: its metadata and its derived functions, for `f64` inputs.
#[derive(Clone, Debug)]
pub struct Interpreted {
    name: String,
    description: String,
    manifolds: Vec<Manifold>,
    offsets: Vec<usize>,
    parameters: Vec<Parameter>,
    derived: Vec<check::Derived>,
    inputs: Vec<String>,
    links: Vec<String>,
    masses: Vec<String>,
    text: String,
    latex: String,
    html: String,
    nq: usize,
    nu: usize,
    /// Size of each link's block of `w`.
    sizes: Vec<usize>,
    /// The emitter's plan of the solve and where its values are on the tapes.
    layout: Layout,
    /// Per link: whether its velocity enters through `ω` (`Mechanics::omega`).
    omega: Vec<bool>,
    tapes: Tapes,
}

/// The lines of doc comments, trimmed (as the generated `ParameterInfo::doc` has them).
fn doc_lines(attrs: &[syn::Attribute]) -> Vec<String> {
    let mut lines = Vec::new();
    for a in attrs {
        if let syn::Meta::NameValue(nv) = &a.meta {
            if let syn::Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s),
                ..
            }) = &nv.value
            {
                if nv.path.is_ident("doc") {
                    lines.push(s.value().trim().to_string());
                }
            }
        }
    }
    lines
}

/// The first paragraph of doc comments, as one line.
fn doc_line(attrs: &[syn::Attribute]) -> String {
    doc_lines(attrs)
        .iter()
        .take_while(|l| !l.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The tokens inside the first `pendulum! { … }` item of a Rust source file (`None` without
/// one), or its syntax error.
#[allow(clippy::result_large_err)]
pub fn model_tokens(source: &str) -> Result<Option<TokenStream>, syn::Error> {
    let file = syn::parse_file(source)?;
    Ok(file.items.into_iter().find_map(|item| match item {
        syn::Item::Macro(m)
            if m.mac
                .path
                .segments
                .last()
                .is_some_and(|s| s.ident == "pendulum") =>
        {
            Some(m.mac.tokens)
        }
        _ => None,
    }))
}

/// `∂m/∂s` for every symbol of `syms`, as the columns of a matrix (`m` a column).
fn jacobian_of(m: &PMat, syms: &[Sym]) -> PMat {
    let mut j = PMat::zeros(m.rows, syms.len());
    for r in 0..m.rows {
        for (c, &s) in syms.iter().enumerate() {
            *j.at_mut(r, c) = m.at(r, 0).diff(s);
        }
    }
    j
}

/// The entries of `m` column by column (nalgebra's storage order).
fn column_major(m: &PMat) -> Vec<&Poly> {
    (0..m.cols)
        .flat_map(|c| (0..m.rows).map(move |r| (r, c)))
        .map(|(r, c)| m.at(r, c))
        .collect()
}

fn stack(ms: &[PMat]) -> PMat {
    PMat::column(ms.iter().flat_map(|m| m.data.iter().cloned()).collect())
}

impl Interpreted {
    /// Compiles macro input (`<runtime path>; <model>`, as `pendulum!` receives it) to tapes.
    ///
    /// # Errors
    /// The model's diagnostics, the same as the macro reports, combined into one error.
    #[allow(clippy::result_large_err)]
    pub fn from_tokens(input: TokenStream) -> Result<Interpreted, syn::Error> {
        let model = parse::parse_model(input)?;
        // The diagnostics collector, whatever its name, as `check` takes it.
        let mut cx = Default::default();
        let checked = check::check(model, &mut cx);
        cx.check()?;
        let checked = checked
            .ok_or_else(|| syn::Error::new(Span::call_site(), "the model could not be checked"))?;
        let mech = mechanics::build(&checked, &mut cx);
        cx.check()?;
        let mech = mech.ok_or_else(|| {
            syn::Error::new(checked.name.span(), "the mechanics could not be derived")
        })?;
        Ok(Interpreted::new(&checked, &mech))
    }

    /// Compiles the model of a model file: the first `pendulum! { … }` item of `source` (as
    /// `furuta new` writes it), its runtime path taken as `::furuta_core`.
    ///
    /// # Errors
    /// A syntax error of the file, a file without a `pendulum!` item, or the model's diagnostics.
    #[allow(clippy::result_large_err)]
    pub fn from_source(source: &str) -> Result<Interpreted, syn::Error> {
        let body = model_tokens(source)?.ok_or_else(|| {
            syn::Error::new(Span::call_site(), "no `pendulum! { … }` in the file")
        })?;
        let mut input: TokenStream = "::furuta_core;".parse().map_err(|_| {
            syn::Error::new(Span::call_site(), "the runtime path does not tokenize")
        })?;
        input.extend(body);
        Interpreted::from_tokens(input)
    }

    /// Builds the tapes of a checked and derived model.
    pub fn new(m: &Checked, mech: &Mechanics) -> Interpreted {
        let names = Names::new(m);
        let manifolds = mech.manifolds.clone();
        let offsets: Vec<usize> = mech
            .links
            .iter()
            .scan(0, |acc, l| {
                let o = *acc;
                *acc += l.q.len();
                Some(o)
            })
            .collect();
        let nq: usize = mech.links.iter().map(|l| l.q.len()).sum();
        let nu = names.inputs.len();
        let nl = mech.links.len();
        let qs: Vec<Sym> = mech.links.iter().flat_map(|l| l.q.clone()).collect();
        let qds: Vec<Sym> = mech.links.iter().flat_map(|l| l.qd.clone()).collect();
        let us: Vec<Sym> = (0..nu).map(|i| Sym::Input(i as u16)).collect();

        let mut full = PMat::zeros(nq, nq);
        for i in 0..nl {
            for j in 0..nl {
                let blk = &mech.mass_blocks[i][j];
                for r in 0..blk.rows {
                    for c in 0..blk.cols {
                        *full.at_mut(offsets[i] + r, offsets[j] + c) = blk.at(r, c).clone();
                    }
                }
            }
        }
        let momentum = full.mul(&PMat::column(qds.iter().map(|&s| Poly::sym(s)).collect()));
        let grad_t = stack(&mech.grad_t);
        let tau = stack(&mech.tau);
        let kgq = jacobian_of(&grad_t, &qs);
        let kgqd = jacobian_of(&grad_t, &qds);
        let mut kgj = column_major(&kgq);
        kgj.extend(column_major(&kgqd));
        let momentum_jac = jacobian_of(&momentum, &qs);
        let force_jac = jacobian_of(&tau, &qds);
        let input_jac = jacobian_of(&tau, &us);

        // The solved system, as `bind_system` puts it into one graph, in the emitter's plan.
        let plan = crate::emit::rust::choose_plan(&names, mech);
        let sol = plan.system(&mech.reduced);
        let vars: Vec<Sym> = qs.iter().chain(&qds).chain(&us).copied().collect();
        let (mut system, mut derivs) = (Vec::new(), Vec::new());
        let layout = Layout::new(plan, &sol, &qs, &vars, &mut system, &mut derivs);
        let speeds: Vec<Poly> = (0..mech.links.len()).map(|i| mech.speed(i)).collect();
        system.extend(speeds.iter());
        let derivs: Vec<&Poly> = derivs.iter().collect();

        let positions: Vec<&Poly> = mech.positions.iter().flat_map(|x| x.data.iter()).collect();
        let tapes = Tapes {
            positions: Tape::new(&positions),
            kinetic: Tape::new(&[&mech.kinetic]),
            potential: Tape::new(&[&mech.potential]),
            mass_matrix: Tape::new(&column_major(&full)),
            f_terms: Tape::new(&stack(&mech.f_terms).data.iter().collect::<Vec<_>>()),
            potential_gradient: Tape::new(&stack(&mech.grad_u).data.iter().collect::<Vec<_>>()),
            kinetic_gradient: Tape::new(&grad_t.data.iter().collect::<Vec<_>>()),
            momentum_jacobian: Tape::new(&column_major(&momentum_jac)),
            kinetic_gradient_jacobians: Tape::new(&kgj),
            force_velocity_jacobian: Tape::new(&column_major(&force_jac)),
            force: Tape::new(&tau.data.iter().collect::<Vec<_>>()),
            input_matrix: Tape::new(&column_major(&input_jac)),
            equations: Tape::new(&stack(&mech.equations).data.iter().collect::<Vec<_>>()),
            system: Tape::new(&system),
            system_derivatives: Tape::new(&derivs),
        };
        Interpreted {
            name: m.name.to_string(),
            description: doc_line(&m.attrs),
            manifolds,
            offsets,
            parameters: m
                .params
                .iter()
                .map(|p| Parameter {
                    name: p.name.to_string(),
                    kind: p.kind,
                    default: p.default,
                    doc: doc_lines(&p.docs).join("\n"),
                })
                .collect(),
            derived: m.derived.clone(),
            inputs: names.inputs.clone(),
            links: names.links.clone(),
            masses: m.masses.iter().map(|a| a.name.to_string()).collect(),
            text: text::render(m, mech, &names, text::Style::Text),
            latex: text::render(m, mech, &names, text::Style::Latex),
            html: mathml::page(m, mech, &names, &doc_line(&m.attrs)),
            nq,
            nu,
            sizes: mech.reduced.sizes.clone(),
            layout,
            omega: mech.omega.clone(),
            tapes,
        }
    }
}

/// # Metadata
impl Interpreted {
    /// The model type's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// First paragraph of the model's documentation, as one line.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Manifold of each link, in declaration order.
    pub fn manifolds(&self) -> &[Manifold] {
        &self.manifolds
    }
    /// Link names.
    pub fn links(&self) -> &[String] {
        &self.links
    }
    /// The parameters, in declaration order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }
    /// The file's default parameter values, in declaration order.
    pub fn defaults(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }
    /// Input names: the torques, then the motors' voltages.
    pub fn inputs(&self) -> &[String] {
        &self.inputs
    }
    /// Names of the point masses, then of the bodies.
    pub fn masses(&self) -> &[String] {
        &self.masses
    }
    /// The derived forms as plain text.
    pub fn text(&self) -> &str {
        &self.text
    }
    /// The derived forms as LaTeX.
    pub fn latex(&self) -> &str {
        &self.latex
    }
    /// The derived forms typeset in MathML, as one self-contained HTML page
    /// ([`crate::emit::mathml::page`]).
    pub fn html(&self) -> &str {
        &self.html
    }
    /// Ambient coordinates of `q`.
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Number of inputs.
    pub fn nu(&self) -> usize {
        self.nu
    }
    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.manifolds.iter().map(|m| m.ambient() - 1).sum()
    }
}

/// # Evaluation
///
/// `p` holds the parameters in declaration order, `q`, `qd`, `qdd` the ambient components link
/// by link, `u` the inputs. Lengths are the caller's to check (the methods panic on short
/// slices, like indexing).
impl Interpreted {
    fn eval(
        &self,
        tape: &Tape,
        p: &[f64],
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        u: &[f64],
    ) -> Vec<f64> {
        let derived: Vec<f64> = self
            .derived
            .iter()
            .map(|d| match d {
                check::Derived::Reciprocal(i) => 1.0 / p[*i],
            })
            .collect();
        tape.eval(&Env {
            params: p,
            derived: &derived,
            u,
            q,
            qd,
            qdd,
            offsets: &self.offsets,
        })
    }

    /// Positions `x_a(q)` of the point masses (then of the bodies' centres), in declaration order.
    pub fn positions(&self, p: &[f64], q: &[f64]) -> Vec<[f64; 3]> {
        self.eval(&self.tapes.positions, p, q, &[], &[], &[])
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    }
    /// Kinetic energy `T(q, q̇)`.
    pub fn kinetic_energy(&self, p: &[f64], q: &[f64], qd: &[f64]) -> f64 {
        self.eval(&self.tapes.kinetic, p, q, qd, &[], &[])[0]
    }
    /// Potential energy `U(q)`.
    pub fn potential_energy(&self, p: &[f64], q: &[f64]) -> f64 {
        self.eval(&self.tapes.potential, p, q, &[], &[], &[])[0]
    }
    /// Total energy `T + U`.
    pub fn energy(&self, p: &[f64], q: &[f64], qd: &[f64]) -> f64 {
        self.kinetic_energy(p, q, qd) + self.potential_energy(p, q)
    }
    /// The ambient mass matrix `M(q)` assembled from the blocks `m_ij` (column-major).
    pub fn mass_matrix(&self, p: &[f64], q: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.mass_matrix, p, q, &[], &[], &[])
    }
    /// The F terms `F_i(q, q̇)`, stacked link by link.
    pub fn f_terms(&self, p: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.f_terms, p, q, qd, &[], &[])
    }
    /// `∂U/∂q`, link by link.
    pub fn potential_gradient(&self, p: &[f64], q: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.potential_gradient, p, q, &[], &[], &[])
    }
    /// `∂T/∂q` at fixed `q̇`, link by link.
    pub fn kinetic_gradient(&self, p: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.kinetic_gradient, p, q, qd, &[], &[])
    }
    /// `∂(M(q) q̇)/∂q` at fixed `q̇` (column-major).
    pub fn momentum_jacobian(&self, p: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.momentum_jacobian, p, q, qd, &[], &[])
    }
    /// `(∂K/∂q, ∂K/∂q̇)` of `K = kinetic_gradient` (each column-major).
    pub fn kinetic_gradient_jacobians(
        &self,
        p: &[f64],
        q: &[f64],
        qd: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let mut v = self.eval(&self.tapes.kinetic_gradient_jacobians, p, q, qd, &[], &[]);
        let second = v.split_off(self.nq * self.nq);
        (v, second)
    }
    /// The generalized force `τ(q, q̇, u)` (torques, motors, friction).
    pub fn generalized_force(&self, p: &[f64], q: &[f64], qd: &[f64], u: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.force, p, q, qd, &[], u)
    }
    /// The input matrix `G(q) = ∂τ/∂u` of `τ = τ₀(q, q̇) + G(q) u` (column-major, NQ × NU).
    pub fn input_matrix(&self, p: &[f64], q: &[f64]) -> Vec<f64> {
        self.eval(&self.tapes.input_matrix, p, q, &[], &[], &[])
    }
    /// `∂τ/∂q̇` (column-major).
    pub fn generalized_force_velocity_jacobian(
        &self,
        p: &[f64],
        q: &[f64],
        qd: &[f64],
        u: &[f64],
    ) -> Vec<f64> {
        self.eval(&self.tapes.force_velocity_jacobian, p, q, qd, &[], u)
    }
    /// The residual `(I − q_i q_iᵀ) E_i + q_i (q_iᵀ q̈_i + |q̇_i|²)` of the equations of motion.
    pub fn residual(&self, p: &[f64], q: &[f64], qd: &[f64], qdd: &[f64], u: &[f64]) -> Vec<f64> {
        let e = self.eval(&self.tapes.equations, p, q, qd, qdd, u);
        let mut out = Vec::with_capacity(self.nq);
        for (l, m) in self.manifolds.iter().enumerate() {
            let (o, n) = (self.offsets[l], m.ambient());
            let dot = |a: &[f64], b: &[f64]| -> f64 { (0..n).map(|k| a[o + k] * b[o + k]).sum() };
            let normal = dot(q, &e);
            let constraint = dot(q, qdd) + dot(qd, qd);
            for k in 0..n {
                out.push(e[o + k] - q[o + k] * normal + q[o + k] * constraint);
            }
        }
        out
    }

    /// The solved system at a state.
    fn system(&self, p: &[f64], q: &[f64], qd: &[f64], u: &[f64]) -> solve::Values {
        let v = self.eval(&self.tapes.system, p, q, qd, &[], u);
        self.layout.values(&v)
    }

    /// `q̈_i = B_i w_i − |q̇_i|² q_i` for every link.
    fn accelerations(&self, q: &[f64], w: &[Option<f64>], speeds: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.nq);
        let mut wo = 0;
        for (l, m) in self.manifolds.iter().enumerate() {
            let o = self.offsets[l];
            let ql = &q[o..o + m.ambient()];
            let wl = &w[wo..wo + self.sizes[l]];
            wo += self.sizes[l];
            let t = tangent_map(*m, ql, wl);
            for (k, t) in t.into_iter().enumerate() {
                out.push(t.unwrap_or(0.0) - speeds[l] * ql[k]);
            }
        }
        out
    }

    /// Forward dynamics `q̈ = f(q, q̇, u)`: `A(q) w = c(q, q̇, u)` solved by the steps of the
    /// generated code (its plan: eliminated blocks, Cramer's rule or LDLᵀ), then
    /// `q̈_i = B_i w_i − |q̇_i|² q_i`.
    pub fn forward_dynamics(&self, p: &[f64], q: &[f64], qd: &[f64], u: &[f64]) -> Vec<f64> {
        let s = self.system(p, q, qd, u);
        let w = self.layout.solve(&s).w;
        self.accelerations(q, &w, &s.speeds)
    }

    /// The forward dynamics with its exact Jacobians, from the same reduced system:
    /// `A ∂w/∂x = ∂c/∂x − (∂A/∂x) w` and
    /// `∂q̈_i/∂x = (∂B_i/∂x) w_i + B_i ∂w_i/∂x − ∂(|q̇_i|² q_i)/∂x`.
    pub fn forward_dynamics_jacobians(
        &self,
        p: &[f64],
        q: &[f64],
        qd: &[f64],
        u: &[f64],
    ) -> Jacobians {
        let s = self.system(p, q, qd, u);
        let sol = self.layout.solve(&s);
        let speeds = &s.speeds;
        let qdd = self.accelerations(q, &sol.w, speeds);
        let d = self.eval(&self.tapes.system_derivatives, p, q, qd, &[], u);
        let (nq, nu) = (self.nq, self.nu);
        let wv: Vec<f64> = sol.w.iter().map(|x| x.unwrap_or(0.0)).collect();
        let mut jq = vec![0.0; nq * nq];
        let mut jqd = vec![0.0; nq * nq];
        let mut ju = vec![0.0; nq * nu];
        for x in 0..nq + nq + nu {
            let dw = self.layout.derivative(&s, &sol, &d, nq, x);
            let mut col = Vec::with_capacity(nq);
            let mut wo = 0;
            for (l, m) in self.manifolds.iter().enumerate() {
                let (o, na) = (self.offsets[l], m.ambient());
                let ql = &q[o..o + na];
                let size = self.sizes[l];
                let t = tangent_map(*m, ql, &dw[wo..wo + size]);
                let wl = &wv[wo..wo + size];
                wo += size;
                for (k, t) in t.into_iter().enumerate() {
                    let mut v = t.unwrap_or(0.0);
                    if x < nq && (o..o + na).contains(&x) {
                        let mm = x - o;
                        v += d_tangent_map(*m, wl, mm)[k];
                        if k == mm {
                            v -= speeds[l];
                        }
                        if self.omega[l] {
                            // −2 ω ∂ω/∂q_m q_k, ∂ω/∂q = (q̇₂, −q̇₁).
                            let dw = if mm == 0 { qd[o + 1] } else { -qd[o] };
                            v -= 2.0 * omega(ql, &qd[o..o + na]) * dw * ql[k];
                        }
                    } else if (nq..2 * nq).contains(&x) && (o..o + na).contains(&(x - nq)) {
                        let mm = x - nq - o;
                        if self.omega[l] {
                            // −2 ω ∂ω/∂q̇_m q_k, ∂ω/∂q̇ = (−q₂, q₁).
                            let dw = if mm == 0 { -ql[1] } else { ql[0] };
                            v -= 2.0 * omega(ql, &qd[o..o + na]) * dw * ql[k];
                        } else {
                            v -= 2.0 * qd[o + mm] * ql[k];
                        }
                    }
                    col.push(v);
                }
            }
            let dst = if x < nq {
                &mut jq[x * nq..(x + 1) * nq]
            } else if x < 2 * nq {
                &mut jqd[(x - nq) * nq..(x - nq + 1) * nq]
            } else {
                &mut ju[(x - 2 * nq) * nq..(x - 2 * nq + 1) * nq]
            };
            dst.copy_from_slice(&col);
        }
        Jacobians {
            qdd,
            q: jq,
            qd: jqd,
            u: ju,
        }
    }
}

/// `ω = (S q)ᵀ q̇ = q_1 q̇_2 − q_2 q̇_1` of an S¹ link.
fn omega(q: &[f64], qd: &[f64]) -> f64 {
    q[0] * qd[1] - q[1] * qd[0]
}

/// `B w` for one link: `w S q` on S¹, `w × q` on S²; `None` for structurally zero components.
fn tangent_map(m: Manifold, q: &[f64], w: &[Option<f64>]) -> Vec<Option<f64>> {
    match m {
        Manifold::S1 => match w[0] {
            None => vec![None, None],
            Some(w0) => vec![Some(-(w0 * q[1])), Some(w0 * q[0])],
        },
        Manifold::S2 => {
            let cross = |a: usize, b: usize| -> Option<f64> {
                let t1 = w[a].map(|wa| wa * q[b]);
                let t2 = w[b].map(|wb| wb * q[a]);
                match (t1, t2) {
                    (Some(x), Some(y)) => Some(x - y),
                    (Some(x), None) => Some(x),
                    (None, Some(y)) => Some(-y),
                    (None, None) => None,
                }
            };
            vec![cross(1, 2), cross(2, 0), cross(0, 1)]
        }
    }
}

/// `∂(B w)/∂q_m` at fixed `w`: `(0, w)` / `(−w, 0)` on S¹, `w × e_m` on S².
fn d_tangent_map(m: Manifold, w: &[f64], mm: usize) -> Vec<f64> {
    match m {
        Manifold::S1 => {
            if mm == 0 {
                vec![0.0, w[0]]
            } else {
                vec![-w[0], 0.0]
            }
        }
        Manifold::S2 => {
            let mut e = [0.0; 3];
            e[mm] = 1.0;
            vec![
                w[1] * e[2] - w[2] * e[1],
                w[2] * e[0] - w[0] * e[2],
                w[0] * e[1] - w[1] * e[0],
            ]
        }
    }
}
