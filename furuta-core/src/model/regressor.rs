//! The regressor form of a model's equations of motion, for identification.

use super::Model;
use nalgebra::SVector;

/// A model whose equations of motion are written linearly in products of its parameters:
/// `Y(q, q̇, q̈, u) · π(p)` is the tangential part of [`Model::residual`],
/// `(I − q_i q_iᵀ) E_i` link by link, with `E_i = Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i`.
///
/// Every model written with `pendulum!` implements it; the products `π` are the parameter
/// monomials the derivation produced (`m2*L1*l2`, `kt*km/Rm`, `b1`, `1` for the term of a
/// torque input), named by [`PRODUCTS`](Self::PRODUCTS). The inherent methods `regressor` and
/// `products` return fixed-size matrices; these write into slices, so code generic over models
/// needs no size parameter for the products.
///
/// ```
/// use furuta_core::{Model, Regressor};
/// use furuta_core::nalgebra::{SVector, Vector4};
/// furuta_core::pendulum! {
///     /// A pendulum on a turning arm.
///     pub model Arm {
///         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
///         links { q1: S1, q2: S1 }
///         masses {
///             a: m1 at L1 * C * q1,
///             b: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2),
///         }
///         gravity g;
///         torques { u on q1 }
///     }
/// }
/// let p = Arm::default();
/// let (q, qd) = (Vector4::new(0.6, 0.8, 1.0, 0.0), Vector4::new(-0.8, 0.6, 0.0, 0.5));
/// let u = SVector::<f64, 1>::new(0.3);
/// let qdd = p.forward_dynamics(&q, &qd, &u);
/// let (y, pi) = (p.regressor(&q, &qd, &qdd, &u), p.products());
/// assert_eq!(pi.len(), <Arm as Regressor<4, 1>>::PRODUCTS.len());
/// // On the motion the residual vanishes, and so does Y π.
/// assert!((y * pi).norm() < 1e-12);
/// ```
pub trait Regressor<const NQ: usize, const NU: usize>: Model<NQ, NU> {
    /// Names of the products, in the order of the regressor's columns.
    const PRODUCTS: &'static [&'static str];

    /// Each product as `(parameter index, exponent)` pairs: `π_k = Π p_i^e` (a reciprocal such
    /// as `1/Rm` has exponent −1; the empty list is the product `1`).
    const EXPONENTS: &'static [&'static [(usize, i32)]];

    /// Writes `Y(q, q̇, q̈, u)` into `out` (NQ × `PRODUCTS.len()`, column-major).
    ///
    /// # Panics
    /// When `out.len() != NQ * PRODUCTS.len()`.
    fn regressor_into(
        &self,
        q: &SVector<Self::Scalar, NQ>,
        qd: &SVector<Self::Scalar, NQ>,
        qdd: &SVector<Self::Scalar, NQ>,
        input: &SVector<Self::Scalar, NU>,
        out: &mut [Self::Scalar],
    );

    /// Writes the products `π(p)` into `out`.
    ///
    /// # Panics
    /// When `out.len() != PRODUCTS.len()`.
    fn products_into(&self, out: &mut [Self::Scalar]);
}
