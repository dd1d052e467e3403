//! Model files run without compiling them: [`furuta_codegen::interpret`] evaluates the derived
//! polynomials and the reduced system from tapes, and [`Interpreted`] presents that program as a
//! [`Model`], so the runtime's integrators, analysis and controllers work on it unchanged.
//!
//! `Model` has const dimensions and const metadata, known only at run time for a file. The
//! dimensions and the manifold of each link are therefore type parameters, and [`visit`]
//! dispatches over the few shapes a quickly tried model has: one to three links, each on S¹ or
//! S², with up to two inputs (42 monomorphisations; a larger model belongs in the workspace).
//! The metadata that cannot be a constant (names, parameters, the derived forms) comes from
//! [`Info`], leaked once per process so that it is `'static` like a compiled model's.
//!
//! ```
//! use std::sync::Arc;
//! use furuta::interpreted::{self, Program};
//! use furuta::nalgebra::SVector;
//! use furuta::Model;
//!
//! let source = "furuta_core::pendulum! {
//!     /// A spherical pendulum.
//!     pub model Spherical {
//!         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
//!         links { q: S2 }
//!         masses { bob: m at l * q }
//!         gravity g;
//!     }
//! }";
//! let program = Arc::new(Program::from_source(source).expect("a valid model"));
//!
//! struct Fall;
//! impl interpreted::Visitor for Fall {
//!     type Output = Vec<f64>;
//!     fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Vec<f64>
//!     where
//!         M: Model<NQ, NU, Scalar = f64> + Send + Sync,
//!     {
//!         let mut q = SVector::<f64, NQ>::zeros();
//!         q[0] = 1.0; // horizontal, at rest
//!         let qd = SVector::<f64, NQ>::zeros();
//!         model.forward_dynamics(&q, &qd, &SVector::zeros()).as_slice().to_vec()
//!     }
//! }
//! let qdd = interpreted::visit(program, Fall).expect("a supported shape");
//! // The bob starts to fall: q̈ = −(g / l) e3.
//! assert!((qdd[2] + 9.81 / 0.5).abs() < 1e-12 && qdd[0].abs() < 1e-15);
//! ```

use std::sync::Arc;

use furuta_codegen::check::{Manifold as CodegenManifold, ParamKind};
use nalgebra::{SMatrix, SVector, Vector3};

use crate::{Jacobians, Manifold, Model, OpCount, ParameterInfo, ParameterKind};

pub use furuta_codegen::interpret::Interpreted as Program;

/// The [`Model::NAME`] of every interpreted model (not a Rust identifier, so no compiled model
/// has it); its real name is in [`Info`].
pub const NAME: &str = "<interpreted>";

/// What a compiled model has as constants, for an interpreted one: leaked, hence `'static`.
#[derive(Clone, Copy, Debug)]
pub struct Info {
    /// The model type's name.
    pub name: &'static str,
    /// First paragraph of its documentation.
    pub description: &'static str,
    /// Manifold of each link.
    pub manifolds: &'static [Manifold],
    /// The parameters with the file's defaults.
    pub parameters: &'static [ParameterInfo],
    /// Input names: the torques, then the motors' voltages.
    pub torques: &'static [&'static str],
    /// Names of the point masses, then of the bodies.
    pub masses: &'static [&'static str],
    /// The derived forms as plain text.
    pub derived_text: &'static str,
    /// The derived forms as LaTeX.
    pub derived_latex: &'static str,
}

fn leak(s: &str) -> &'static str {
    Box::leak(s.to_owned().into_boxed_str())
}

fn manifold(m: CodegenManifold) -> Manifold {
    match m {
        CodegenManifold::S1 => Manifold::S1,
        CodegenManifold::S2 => Manifold::S2,
    }
}

/// The runtime's kind of a DSL parameter kind.
#[must_use]
pub fn kind(k: ParamKind) -> ParameterKind {
    match k {
        ParamKind::Mass => ParameterKind::Mass,
        ParamKind::Length => ParameterKind::Length,
        ParamKind::Real => ParameterKind::Real,
        ParamKind::Inertia => ParameterKind::Inertia,
        ParamKind::Damping => ParameterKind::Damping,
        ParamKind::Resistance => ParameterKind::Resistance,
        ParamKind::MotorConstant => ParameterKind::MotorConstant,
    }
}

impl Info {
    /// The metadata of a program, leaked (call it once per model and process).
    #[must_use]
    pub fn leak(p: &Program) -> Info {
        let manifolds: Vec<Manifold> = p.manifolds().iter().map(|&m| manifold(m)).collect();
        let parameters: Vec<ParameterInfo> = p
            .parameters()
            .iter()
            .map(|x| ParameterInfo {
                name: leak(&x.name),
                kind: kind(x.kind),
                default: x.default,
                doc: leak(&x.doc),
            })
            .collect();
        let names = |v: &[String]| -> &'static [&'static str] {
            Box::leak(
                v.iter()
                    .map(|s| leak(s.as_str()))
                    .collect::<Vec<_>>()
                    .into_boxed_slice(),
            )
        };
        Info {
            name: leak(p.name()),
            description: leak(p.description()),
            manifolds: Box::leak(manifolds.into_boxed_slice()),
            parameters: Box::leak(parameters.into_boxed_slice()),
            torques: names(p.inputs()),
            masses: names(p.masses()),
            derived_text: leak(p.text()),
            derived_latex: leak(p.latex()),
        }
    }
}

/// `N` manifolds from the bits of `code` (bit `i` set: link `i` on S²).
const fn decode<const N: usize>(code: u32) -> [Manifold; N] {
    let mut a = [Manifold::S1; N];
    let mut i = 0;
    while i < N {
        if (code >> i) & 1 == 1 {
            a[i] = Manifold::S2;
        }
        i += 1;
    }
    a
}

/// The manifold code of a list of links (bit `i` set: link `i` on S²).
fn code(manifolds: &[CodegenManifold]) -> u32 {
    manifolds
        .iter()
        .enumerate()
        .map(|(i, m)| u32::from(*m == CodegenManifold::S2) << i)
        .sum()
}

/// An interpreted model as a [`Model`]: `LINKS` encodes the manifold of each of its `NL` links
/// (bit `i` set: link `i` on S²), `NQ` and `NU` are its dimensions. Built by [`visit`], which
/// checks that they match the program. The metadata constants are empty (see [`Info`]).
#[derive(Clone, Debug)]
pub struct Interpreted<const LINKS: u32, const NL: usize, const NQ: usize, const NU: usize> {
    program: Arc<Program>,
    params: Vec<f64>,
}

impl<const LINKS: u32, const NL: usize, const NQ: usize, const NU: usize>
    Interpreted<LINKS, NL, NQ, NU>
{
    const LIST: [Manifold; NL] = decode::<NL>(LINKS);

    /// The model with the file's default parameters.
    fn new(program: Arc<Program>) -> Self {
        let params = program.defaults();
        Interpreted { program, params }
    }

    /// The program behind the model.
    #[must_use]
    pub fn program(&self) -> &Program {
        &self.program
    }
}

fn vector<const N: usize>(v: &[f64]) -> SVector<f64, N> {
    SVector::from_column_slice(v)
}

fn matrix<const R: usize, const C: usize>(v: &[f64]) -> SMatrix<f64, R, C> {
    SMatrix::from_column_slice(v)
}

impl<const LINKS: u32, const NL: usize, const NQ: usize, const NU: usize> Model<NQ, NU>
    for Interpreted<LINKS, NL, NQ, NU>
{
    type Scalar = f64;
    const NAME: &'static str = NAME;
    const DESCRIPTION: &'static str = "";
    const MANIFOLDS: &'static [Manifold] = &Self::LIST;
    const DOF: usize = NQ - NL;
    const PARAMETERS: &'static [ParameterInfo] = &[];
    const TORQUES: &'static [&'static str] = &[];
    const MASSES: &'static [&'static str] = &[];
    const DERIVED_TEXT: &'static str = "";
    const DERIVED_LATEX: &'static str = "";
    const GENERATED_RUST: &'static str = "";
    const OPS: &'static [(&'static str, OpCount)] = &[];

    fn parameter(&self, index: usize) -> Option<f64> {
        self.params.get(index).copied()
    }
    fn set_parameter(&mut self, index: usize, value: f64) -> bool {
        match self.params.get_mut(index) {
            Some(p) => {
                *p = value;
                true
            }
            None => false,
        }
    }
    fn mass_positions(&self, q: &SVector<f64, NQ>) -> Vec<Vector3<f64>> {
        self.program
            .positions(&self.params, q.as_slice())
            .into_iter()
            .map(Vector3::from)
            .collect()
    }
    fn kinetic_energy(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> f64 {
        self.program
            .kinetic_energy(&self.params, q.as_slice(), qd.as_slice())
    }
    fn potential_energy(&self, q: &SVector<f64, NQ>) -> f64 {
        self.program.potential_energy(&self.params, q.as_slice())
    }
    fn mass_matrix(&self, q: &SVector<f64, NQ>) -> SMatrix<f64, NQ, NQ> {
        matrix(&self.program.mass_matrix(&self.params, q.as_slice()))
    }
    fn kinetic_gradient(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        vector(
            &self
                .program
                .kinetic_gradient(&self.params, q.as_slice(), qd.as_slice()),
        )
    }
    fn momentum_jacobian(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> SMatrix<f64, NQ, NQ> {
        matrix(
            &self
                .program
                .momentum_jacobian(&self.params, q.as_slice(), qd.as_slice()),
        )
    }
    fn kinetic_gradient_jacobians(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SMatrix<f64, NQ, NQ>) {
        let (a, b) =
            self.program
                .kinetic_gradient_jacobians(&self.params, q.as_slice(), qd.as_slice());
        (matrix(&a), matrix(&b))
    }
    fn potential_gradient(&self, q: &SVector<f64, NQ>) -> SVector<f64, NQ> {
        vector(&self.program.potential_gradient(&self.params, q.as_slice()))
    }
    fn generalized_force(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        input: &SVector<f64, NU>,
    ) -> SVector<f64, NQ> {
        vector(&self.program.generalized_force(
            &self.params,
            q.as_slice(),
            qd.as_slice(),
            input.as_slice(),
        ))
    }
    fn input_matrix(&self, q: &SVector<f64, NQ>) -> SMatrix<f64, NQ, NU> {
        matrix(&self.program.input_matrix(&self.params, q.as_slice()))
    }
    fn generalized_force_velocity_jacobian(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        input: &SVector<f64, NU>,
    ) -> SMatrix<f64, NQ, NQ> {
        matrix(&self.program.generalized_force_velocity_jacobian(
            &self.params,
            q.as_slice(),
            qd.as_slice(),
            input.as_slice(),
        ))
    }
    fn residual(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        qdd: &SVector<f64, NQ>,
        input: &SVector<f64, NU>,
    ) -> SVector<f64, NQ> {
        vector(&self.program.residual(
            &self.params,
            q.as_slice(),
            qd.as_slice(),
            qdd.as_slice(),
            input.as_slice(),
        ))
    }
    fn forward_dynamics(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        input: &SVector<f64, NU>,
    ) -> SVector<f64, NQ> {
        vector(&self.program.forward_dynamics(
            &self.params,
            q.as_slice(),
            qd.as_slice(),
            input.as_slice(),
        ))
    }
    fn forward_dynamics_jacobians(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        input: &SVector<f64, NU>,
    ) -> Jacobians<f64, NQ, NU> {
        let j = self.program.forward_dynamics_jacobians(
            &self.params,
            q.as_slice(),
            qd.as_slice(),
            input.as_slice(),
        );
        Jacobians {
            qdd: vector(&j.qdd),
            q: matrix(&j.q),
            qd: matrix(&j.qd),
            u: matrix(&j.u),
        }
    }
}

/// Something to do with an interpreted model, monomorphised for its shape.
pub trait Visitor {
    /// What the visit returns.
    type Output;
    /// Called with the model at the file's default parameters (`'static`: it owns its
    /// program, so a visitor may box it as a trait object).
    fn visit<M, const NQ: usize, const NU: usize>(self, model: M) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static;
}

/// The most links and inputs [`visit`] dispatches over.
pub const MAX_LINKS: usize = 3;
/// See [`MAX_LINKS`].
pub const MAX_INPUTS: usize = 2;

macro_rules! by_links {
    ($p:ident, $v:ident, $key:ident, $nu:literal; $(($c:literal, $nl:literal, $nq:literal)),*) => {
        match $key {
            $(($c, $nl) => {
                return Ok($v.visit(Interpreted::<$c, $nl, $nq, $nu>::new($p)))
            })*
            _ => {}
        }
    };
}

macro_rules! sequences {
    ($m:ident ! ($($args:tt)*)) => {
        $m!($($args)*;
            (0, 1, 2), (1, 1, 3),
            (0, 2, 4), (1, 2, 5), (2, 2, 5), (3, 2, 6),
            (0, 3, 6), (1, 3, 7), (2, 3, 7), (3, 3, 8),
            (4, 3, 7), (5, 3, 8), (6, 3, 8), (7, 3, 9))
    };
}

/// Runs `visitor` on the program as a [`Model`] of its shape.
///
/// # Errors
/// A message when the model has more than [`MAX_LINKS`] links or [`MAX_INPUTS`] inputs.
pub fn visit<V: Visitor>(program: Arc<Program>, visitor: V) -> Result<V::Output, String> {
    let key = (code(program.manifolds()), program.manifolds().len());
    let (nl, nu) = (program.manifolds().len(), program.nu());
    let p = program;
    let v = visitor;
    match nu {
        0 => sequences!(by_links!(p, v, key, 0)),
        1 => sequences!(by_links!(p, v, key, 1)),
        2 => sequences!(by_links!(p, v, key, 2)),
        _ => {}
    }
    Err(format!(
        "the interpreter runs models of up to {MAX_LINKS} links and {MAX_INPUTS} inputs; this \
         one has {nl} link{} and {nu} input{}: add it to the workspace (models/) to compile it",
        if nl == 1 { "" } else { "s" },
        if nu == 1 { "" } else { "s" },
    ))
}
