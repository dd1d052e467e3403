//! The [`Model`] trait every generated pendulum implements, and the metadata types it exposes.

mod checked;
mod regressor;

use nalgebra::{RealField, SMatrix, SVector};

pub use checked::{check_layout_of, check_parameters, checked_forward_dynamics};
pub use regressor::Regressor;

/// The manifold a link lives on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Manifold {
    /// The unit circle in R².
    S1,
    /// The unit sphere in R³.
    S2,
}

impl Manifold {
    /// Dimension of the ambient space (2 or 3).
    #[must_use]
    pub const fn ambient(self) -> usize {
        match self {
            Manifold::S1 => 2,
            Manifold::S2 => 3,
        }
    }

    /// Dimension of the manifold (1 or 2).
    #[must_use]
    pub const fn dim(self) -> usize {
        self.ambient() - 1
    }

    /// `"S1"` or `"S2"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Manifold::S1 => "S1",
            Manifold::S2 => "S2",
        }
    }
}

/// What a parameter measures; it decides which values are valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParameterKind {
    /// A mass: positive and finite.
    Mass,
    /// A length: positive and finite.
    Length,
    /// Any finite real (e.g. the acceleration of gravity).
    Real,
    /// A principal moment of inertia about a body's centre of mass: non-negative and finite
    /// (zero is the thin-rod limit about the rod's axis).
    Inertia,
    /// A viscous friction coefficient: non-negative and finite.
    Damping,
    /// A motor's armature resistance: positive and finite (the torque divides by it).
    Resistance,
    /// A motor's torque or back-EMF constant: positive and finite.
    MotorConstant,
}

impl ParameterKind {
    /// The kind's name in the DSL (`mass`, `length`, `real`, `inertia`, `damping`,
    /// `resistance`, `motor_constant`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            ParameterKind::Mass => "mass",
            ParameterKind::Length => "length",
            ParameterKind::Real => "real",
            ParameterKind::Inertia => "inertia",
            ParameterKind::Damping => "damping",
            ParameterKind::Resistance => "resistance",
            ParameterKind::MotorConstant => "motor_constant",
        }
    }

    /// True when `v` is a valid value of this kind.
    #[must_use]
    pub fn accepts(self, v: f64) -> bool {
        match self {
            ParameterKind::Mass
            | ParameterKind::Length
            | ParameterKind::Resistance
            | ParameterKind::MotorConstant => v.is_finite() && v > 0.0,
            ParameterKind::Inertia | ParameterKind::Damping => v.is_finite() && v >= 0.0,
            ParameterKind::Real => v.is_finite(),
        }
    }
}

/// A model parameter as declared in the DSL.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterInfo {
    /// Its name (also the struct field).
    pub name: &'static str,
    /// What it measures.
    pub kind: ParameterKind,
    /// The documented default.
    pub default: f64,
    /// Its doc comment.
    pub doc: &'static str,
}

/// Arithmetic operations of one generated function, counted at expansion (shared with the
/// compiler, which counts into it).
pub use furuta_opcount::OpCount;

/// Exact Jacobians of the forward dynamics at one state, with the acceleration itself.
///
/// These are the derivatives of the *emitted* function `f(q, q̇, u)`, which is defined on all of
/// ambient space: off the manifold it is one particular extension of the dynamics (the derived
/// polynomials are simplified with `|q_i| = 1` and `q_iᵀ q̇_i = 0`, which changes them only off
/// the tangent bundle). So only their action on directions tangent to `TQ` is intrinsic: `δq`
/// with `q_iᵀ δq_i = 0` for every link, and `δq̇` with `q_iᵀ δq̇_i + δq_iᵀ q̇_i = 0`. That is the
/// part a linearization uses; the normal components of the columns depend on the extension.
///
/// ```
/// use furuta_core::{Jacobians, Model, nalgebra::{SVector, Vector4}};
/// furuta_core::pendulum! {
///     /// Two planar links.
///     pub model Arm {
///         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
///         links { a: S1, b: S1 }
///         masses { tip: m at l * C * a + l * ((e1^T * b) * C * S * a + D * b) }
///         gravity g;
///         torques { u on a }
///     }
/// }
/// let p = Arm::default();
/// let q = Vector4::new(1.0, 0.0, 0.6, 0.8);
/// let qd = Vector4::new(0.0, 0.5, -0.8 * 0.3, 0.6 * 0.3);
/// let u = SVector::<f64, 1>::new(0.1);
/// let j: Jacobians<f64, 4, 1> = p.forward_dynamics_jacobians(&q, &qd, &u);
/// assert_eq!(j.qdd, p.forward_dynamics(&q, &qd, &u));
/// // q̈ is affine in u: one column of ∂q̈/∂u predicts a change of input exactly.
/// let du = SVector::<f64, 1>::new(0.25);
/// let predicted = j.qdd + j.u * du;
/// assert!((predicted - p.forward_dynamics(&q, &qd, &(u + du))).norm() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jacobians<T, const NQ: usize, const NU: usize> {
    /// `q̈ = f(q, q̇, u)`.
    pub qdd: SVector<T, NQ>,
    /// `∂q̈/∂q` (ambient; row i is component i of q̈).
    pub q: SMatrix<T, NQ, NQ>,
    /// `∂q̈/∂q̇`.
    pub qd: SMatrix<T, NQ, NQ>,
    /// `∂q̈/∂u`.
    pub u: SMatrix<T, NQ, NU>,
}

/// A pendulum model: what every type generated by [`crate::pendulum!`] implements.
///
/// `NQ` is the number of ambient coordinates of the configuration (2 per S¹ link, 3 per S²
/// link, stacked link by link) and `NU` the number of control inputs. States are ambient vectors;
/// the methods expect `|q_i| = 1` and `q_iᵀ q̇_i = 0` and do not check them: they are the
/// unchecked, zero-cost fast path (straight-line arithmetic, no branches, no allocation). Code
/// that takes states or parameters from outside goes through the checked entry points of
/// [`crate::state`] ([`State`](crate::state::State)'s constructors,
/// [`crate::state::checked_forward_dynamics`]) or the integrators,
/// which validate once and then call these methods.
///
/// ```
/// use furuta_core::{Model, nalgebra::SVector};
/// furuta_core::pendulum! {
///     /// A spherical pendulum.
///     pub model Spherical {
///         parameters { m: mass = 2.0, l: length = 1.5, g: real = 9.81 }
///         links { q: S2 }
///         masses { bob: m at l * q }
///         gravity g;
///     }
/// }
/// fn total_energy<M: Model<NQ, NU, Scalar = f64>, const NQ: usize, const NU: usize>(
///     m: &M, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>,
/// ) -> f64 {
///     m.energy(q, qd)
/// }
/// let p = Spherical::default();
/// let q = SVector::<f64, 3>::new(0.0, 0.0, -1.0);
/// let qd = SVector::<f64, 3>::new(0.5, 0.0, 0.0);
/// let e = total_energy(&p, &q, &qd);
/// assert!((e - (0.5 * 2.0 * 1.5f64.powi(2) * 0.25 - 2.0 * 9.81 * 1.5)).abs() < 1e-12);
/// ```
pub trait Model<const NQ: usize, const NU: usize>: Clone {
    /// The scalar type (`f64`, `f32`, …).
    type Scalar: RealField + Copy;
    /// The model's type name.
    const NAME: &'static str;
    /// One-line description (the first paragraph of the model's doc comment).
    const DESCRIPTION: &'static str;
    /// Manifold of each link.
    const MANIFOLDS: &'static [Manifold];
    /// Degrees of freedom.
    const DOF: usize;
    /// Parameters in declaration order.
    const PARAMETERS: &'static [ParameterInfo];
    /// Input names in input order: the torques, then the motors' voltages.
    const TORQUES: &'static [&'static str];
    /// The unit of each input, in the order of [`TORQUES`](Model::TORQUES): `"N m"` for a
    /// torque, `"V"` for a motor's voltage (empty when not known, e.g. an interpreted model).
    const INPUT_UNITS: &'static [&'static str] = &[];
    /// Point-mass names in declaration order (the order of [`mass_positions`](Model::mass_positions)).
    const MASSES: &'static [&'static str];
    /// Derived forms as text.
    const DERIVED_TEXT: &'static str;
    /// Derived forms as LaTeX.
    const DERIVED_LATEX: &'static str;
    /// Generated Rust source: the tokens' text, unformatted (`furuta show MODEL --format rust`
    /// prints it formatted).
    const GENERATED_RUST: &'static str;
    /// Operation counts of the generated methods.
    const OPS: &'static [(&'static str, OpCount)];

    /// The value of parameter `index` (declaration order).
    fn parameter(&self, index: usize) -> Option<Self::Scalar>;
    /// Sets parameter `index`; false when there is no such parameter.
    fn set_parameter(&mut self, index: usize, value: Self::Scalar) -> bool;
    /// Positions `x_a(q)` of the point masses in the inertial frame, in declaration order (the
    /// generated `positions`, one vector per entry of [`MASSES`](Model::MASSES)).
    ///
    /// Only with the `std` feature (the default); without it, the generated inherent
    /// `positions` returns the same vectors as an array.
    #[cfg(feature = "std")]
    fn mass_positions(&self, q: &SVector<Self::Scalar, NQ>)
        -> Vec<nalgebra::Vector3<Self::Scalar>>;
    /// Kinetic energy.
    fn kinetic_energy(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> Self::Scalar;
    /// Potential energy.
    fn potential_energy(&self, q: &SVector<Self::Scalar, NQ>) -> Self::Scalar;
    /// Total energy `T + U`.
    fn energy(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> Self::Scalar {
        self.kinetic_energy(q, qd) + self.potential_energy(q)
    }
    /// The Lagrangian `T − U`.
    fn lagrangian(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> Self::Scalar {
        self.kinetic_energy(q, qd) - self.potential_energy(q)
    }
    /// Ambient mass matrix `M(q)` with `T = ½ q̇ᵀ M q̇`.
    fn mass_matrix(&self, q: &SVector<Self::Scalar, NQ>) -> SMatrix<Self::Scalar, NQ, NQ>;
    /// `∂T/∂q` at fixed `q̇` (ambient, link by link), for `T = ½ q̇ᵀ M(q) q̇`.
    fn kinetic_gradient(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> SVector<Self::Scalar, NQ>;
    /// `∂(M(q) q̇)/∂q` at fixed `q̇`, the derivative of the momentum of
    /// [`mass_matrix`](Model::mass_matrix) (row i is component i of `M q̇`). Like the other
    /// derivatives it differentiates the emitted extension off the manifold; along curves in
    /// `TQ` it is intrinsic.
    fn momentum_jacobian(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> SMatrix<Self::Scalar, NQ, NQ>;
    /// `(∂K/∂q, ∂K/∂q̇)` of `K(q, q̇)` = [`kinetic_gradient`](Model::kinetic_gradient) (row i is
    /// component i of `K`), exact derivatives of the emitted polynomials.
    fn kinetic_gradient_jacobians(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
    ) -> (SMatrix<Self::Scalar, NQ, NQ>, SMatrix<Self::Scalar, NQ, NQ>);
    /// `∂U/∂q` (ambient, link by link).
    fn potential_gradient(&self, q: &SVector<Self::Scalar, NQ>) -> SVector<Self::Scalar, NQ>;
    /// The non-conservative generalized force `τ(q, q̇, u)` (ambient, link by link): the
    /// torques (`u S q_i` on a torqued S¹ link), the DC motors (`kt (V − km ω_i) / Rm · S q_i`)
    /// and the viscous joint friction (`−b ω_i S q_i` on S¹, `−b q̇_i` on S²), with
    /// `ω_i = (S q_i)ᵀ q̇_i`. Its power `τ · q̇` is the rate of change of the energy.
    fn generalized_force(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
    ) -> SVector<Self::Scalar, NQ>;
    /// `∂τ/∂q̇` of [`generalized_force`](Model::generalized_force) (row i is component i of
    /// `τ`): the velocity feedback of joint friction and of the motors' back-EMF, zero for a
    /// model without them. Exact derivative of the emitted polynomial; implicit integrators use
    /// it when the force is evaluated at a velocity that depends on the unknown step.
    fn generalized_force_velocity_jacobian(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
    ) -> SMatrix<Self::Scalar, NQ, NQ>;
    /// The input matrix `G(q) = ∂τ/∂u` of [`generalized_force`](Model::generalized_force),
    /// which is affine in the inputs: `τ(q, q̇, u) = τ₀(q, q̇) + G(q) u`. Column `j` is the
    /// generalized force of a unit of input `j`: `S q_i` for a torque on S¹ link `i`,
    /// `kt / Rm · S q_i` for a motor voltage (the back-EMF and friction are in `τ₀`). Generated
    /// from the same polynomials as `τ`.
    fn input_matrix(&self, q: &SVector<Self::Scalar, NQ>) -> SMatrix<Self::Scalar, NQ, NU>;
    /// Residual of the equations of motion (zero exactly on solutions).
    fn residual(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        qdd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
    ) -> SVector<Self::Scalar, NQ>;
    /// Forward dynamics `q̈ = f(q, q̇, u)`.
    fn forward_dynamics(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
    ) -> SVector<Self::Scalar, NQ>;
    /// Exact Jacobians `∂q̈/∂q`, `∂q̈/∂q̇`, `∂q̈/∂u` of [`forward_dynamics`](Model::forward_dynamics)
    /// (ambient), with `q̈` itself; generated symbolically, straight-line. Only their action on
    /// tangent directions is intrinsic: see [`Jacobians`].
    fn forward_dynamics_jacobians(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
    ) -> Jacobians<Self::Scalar, NQ, NU>;
}
