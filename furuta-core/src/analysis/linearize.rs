//! The exact first-order linearization of the dynamics at any state, and the second-order form
//! at a rest equilibrium.

use nalgebra::{DMatrix, DVector, SVector};

use super::{AnalysisError, Chart};
use crate::Model;

/// The linearization of `q̈ = f(q, q̇, u)` at a state `(q, q̇)` and input `u`, in the local
/// coordinates `x = (ξ, ξ̇)` of the [`Chart`] centred at `q`:
///
/// `δẋ = A δx + B δu`, with `ẋ = drift` at the point itself (zero at an equilibrium).
///
/// It is exact: built from the generated Jacobians of the forward dynamics applied to tangent
/// directions only, plus the chart's own derivatives. With `T` the tangent bases at `q`
/// (block diagonal), `ξ̈ = Tᵀ q̈` holds exactly in this chart, and
///
/// - `∂ξ̈/∂ξ  = Tᵀ (∂f/∂q T + ∂f/∂q̇ Γ)`, where `Γ = ∂q̇/∂ξ = −q_i ξ̇_iᵀ` per link is the chart's
///   curvature term (zero at rest),
/// - `∂ξ̈/∂ξ̇ = Tᵀ ∂f/∂q̇ T`,
/// - `∂ξ̈/∂u  = Tᵀ ∂f/∂u`.
///
/// ```
/// use furuta_core::analysis::{linearize, Equilibrium};
/// furuta_core::pendulum! {
///     /// A planar pendulum swinging in the vertical x–z plane.
///     pub model Planar {
///         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
///         links { q: S1 }
///         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
///         gravity g;
///     }
/// }
/// let p = Planar::default();
/// let eq = Equilibrium::inverted(&p).unwrap();           // q = e2: the bob straight up
/// let lin = eq.linearize(&p).unwrap();
/// assert_eq!(lin.coords, ["xi11"]);
/// // ξ̈ = (g / l) ξ: an unstable pair ±√(g/l).
/// assert!((lin.a[(1, 0)] - 9.81 / 0.5).abs() < 1e-12);
/// let so = lin.second_order().unwrap();
/// assert!((so.stiffness[(0, 0)] + 1.0 * 9.81 * 0.5).abs() < 1e-12); // K = −m g l
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization<const NQ: usize, const NU: usize> {
    /// Names of the local coordinates `ξ` (`x` is `ξ` then `ξ̇`).
    pub coords: Vec<String>,
    /// State matrix (`2·dim × 2·dim`).
    pub a: DMatrix<f64>,
    /// Input matrix (`2·dim × NU`).
    pub b: DMatrix<f64>,
    /// `ẋ` at the point (`(ξ̇, ξ̈)`): zero at an equilibrium.
    pub drift: DVector<f64>,
    /// The local state of the point, `(0, ξ̇)`.
    pub x: DVector<f64>,
    /// The local mass matrix `Tᵀ M(q) T` (the kinetic energy is `½ ξ̇ᵀ M ξ̇` to second order).
    pub mass: DMatrix<f64>,
    /// The chart the coordinates refer to (centred at `q`).
    pub chart: Chart<NQ>,
    /// The configuration.
    pub q: SVector<f64, NQ>,
    /// The velocity.
    pub qd: SVector<f64, NQ>,
    /// The input.
    pub u: SVector<f64, NU>,
}

/// The second-order form `M ξ̈ + D ξ̇ + K ξ = B u` of a linearization at a rest equilibrium.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondOrder {
    /// Names of the coordinates `ξ`.
    pub coords: Vec<String>,
    /// Mass matrix `M` (symmetric positive definite).
    pub mass: DMatrix<f64>,
    /// Damping matrix `D` (zero for conservative models: gyroscopic terms vanish at rest).
    pub damping: DMatrix<f64>,
    /// Stiffness matrix `K` (the Hessian of the potential in `ξ`; symmetric).
    pub stiffness: DMatrix<f64>,
    /// Input matrix `B`.
    pub input: DMatrix<f64>,
}

/// The exact linearization at `(q, q̇, u)`; see [`Linearization`].
///
/// # Errors
/// When the state is not finite, a link is not a unit vector (to 1e-9; it is then
/// renormalised) or a velocity is not tangent.
pub fn linearize<M, const NQ: usize, const NU: usize>(
    model: &M,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<Linearization<NQ, NU>, AnalysisError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    if u.iter().any(|x| !x.is_finite()) {
        return Err(AnalysisError::NotFinite("the input"));
    }
    let chart = Chart::new(M::MANIFOLDS, q)?;
    let x = chart.to_local(q, qd)?;
    let q = *chart.base();
    let d = chart.dim();
    let t = chart.tangent_matrix();
    // The velocity projected onto the tangent space (removes round-off normal components).
    let xid = x.rows(d, d).into_owned();
    let qd = SVector::<f64, NQ>::from_iterator((&t * &xid).iter().copied());
    let jac = model.forward_dynamics_jacobians(&q, &qd, u);
    let fq = DMatrix::from_column_slice(NQ, NQ, jac.q.as_slice());
    let fqd = DMatrix::from_column_slice(NQ, NQ, jac.qd.as_slice());
    let fu = DMatrix::from_column_slice(NQ, NU, jac.u.as_slice());
    // Γ = ∂q̇/∂ξ at ξ = 0: −q_i ξ̇_iᵀ on each link's block.
    let mut gamma = DMatrix::zeros(NQ, d);
    let (mut row, mut col) = (0, 0);
    for m in M::MANIFOLDS {
        let (n, k) = (m.ambient(), m.dim());
        for r in 0..n {
            for c in 0..k {
                gamma[(row + r, col + c)] = -q[row + r] * xid[col + c];
            }
        }
        row += n;
        col += k;
    }
    let tt = t.transpose();
    let a21 = &tt * (&fq * &t + &fqd * &gamma);
    let a22 = &tt * &fqd * &t;
    let b2 = &tt * &fu;
    let mut a = DMatrix::zeros(2 * d, 2 * d);
    a.view_mut((0, d), (d, d)).fill_with_identity();
    a.view_mut((d, 0), (d, d)).copy_from(&a21);
    a.view_mut((d, d), (d, d)).copy_from(&a22);
    let mut b = DMatrix::zeros(2 * d, NU);
    b.view_mut((d, 0), (d, NU)).copy_from(&b2);
    let qdd = DVector::from_column_slice(jac.qdd.as_slice());
    let xidd = &tt * qdd;
    let mut drift = DVector::zeros(2 * d);
    drift.rows_mut(0, d).copy_from(&xid);
    drift.rows_mut(d, d).copy_from(&xidd);
    let mm = model.mass_matrix(&q);
    let mass = &tt * DMatrix::from_column_slice(NQ, NQ, mm.as_slice()) * &t;
    Ok(Linearization {
        coords: chart.coords().to_vec(),
        a,
        b,
        drift,
        x,
        mass,
        chart,
        q,
        qd,
        u: *u,
    })
}

impl<const NQ: usize, const NU: usize> Linearization<NQ, NU> {
    /// The dimension of the configuration manifold (half the state dimension).
    #[must_use]
    pub fn dim(&self) -> usize {
        self.coords.len()
    }

    /// `∂ξ̈/∂ξ`, the lower left block of `A`.
    #[must_use]
    pub fn a21(&self) -> DMatrix<f64> {
        let d = self.dim();
        self.a.view((d, 0), (d, d)).into_owned()
    }

    /// The largest `|ξ̈|` a rest point may have and still count as an equilibrium:
    /// `1e-9 ‖∂ξ̈/∂ξ‖`, the acceleration of a configuration 1e-9 rad away from one (plus 1e-12
    /// for models without restoring forces).
    pub(crate) fn rest_tolerance(&self) -> f64 {
        1e-9 * self.a21().norm() + 1e-12
    }

    /// The second-order form `M ξ̈ + D ξ̇ + K ξ = B u` (`K = −M ∂ξ̈/∂ξ`, `D = −M ∂ξ̈/∂ξ̇`,
    /// `B = M ∂ξ̈/∂u`).
    ///
    /// # Errors
    /// When the point is not a rest equilibrium: nonzero velocity, or `|ξ̈|` above the
    /// tolerance of [`super::Equilibrium::given`].
    pub fn second_order(&self) -> Result<SecondOrder, AnalysisError> {
        let d = self.dim();
        let velocity = self.drift.rows(0, d).norm();
        let accel = self.drift.rows(d, d).norm();
        if velocity > 0.0 || accel > self.rest_tolerance() {
            return Err(AnalysisError::NotAtRest { velocity, accel });
        }
        let m = &self.mass;
        let a21 = self.a21();
        let a22 = self.a.view((d, d), (d, d)).into_owned();
        let b2 = self.b.view((d, 0), (d, NU)).into_owned();
        Ok(SecondOrder {
            coords: self.coords.clone(),
            mass: m.clone(),
            damping: -(m * a22),
            stiffness: -(m * a21),
            input: m * b2,
        })
    }
}
