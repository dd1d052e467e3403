//! Points of S¹ and S² and their tangent vectors, and the one rule that checks them.

use nalgebra::{ComplexField, SVector, Vector2, Vector3};

use super::{PointError, TANGENCY_TOLERANCE, UNIT_TOLERANCE};

/// Euclidean norm of a slice (`libm`'s square root without `std`).
#[inline]
pub(crate) fn slice_norm(v: &[f64]) -> f64 {
    ComplexField::sqrt(v.iter().map(|x| x * x).sum::<f64>())
}

/// Dot product of two slices of the same length.
#[inline]
pub(crate) fn slice_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The rule for a point, shared by every checked constructor (and the command line): every
/// coordinate finite and `| |q| − 1 | ≤ UNIT_TOLERANCE`.
///
/// ```
/// use furuta_core::state::{check_point, PointError};
/// assert_eq!(check_point(&[0.6, 0.8]), Ok(()));
/// assert!(matches!(check_point(&[0.6, 0.9]), Err(PointError::NotUnit { .. })));
/// assert_eq!(check_point(&[f64::NAN, 1.0]), Err(PointError::NonFinite));
/// ```
///
/// # Errors
/// [`PointError::NonFinite`] or [`PointError::NotUnit`].
pub fn check_point(q: &[f64]) -> Result<(), PointError> {
    if !q.iter().all(|x| x.is_finite()) {
        return Err(PointError::NonFinite);
    }
    let norm = slice_norm(q);
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(PointError::NotUnit { norm });
    }
    Ok(())
}

/// The one tangency rule, shared by every checked constructor, the integrators' callers and the
/// command line: every coordinate of `v` finite and
/// `|qᵀ v| ≤ TANGENCY_TOLERANCE · max(1, |v|)`.
///
/// The bound is relative to the speed, because the round-off of a velocity is: a fast state
/// typed or computed to full precision has a normal component of about `ε |v|`, which an
/// absolute bound would reject. Below unit speed the bound is absolute.
///
/// ```
/// use furuta_core::state::{check_tangent, PointError};
/// // A fast velocity with a normal component of 10⁻⁶ (relative 10⁻¹⁰) is tangent …
/// assert_eq!(check_tangent(&[1.0, 0.0], &[1e-6, 1e4]), Ok(()));
/// // … a slow one with the same normal component is not.
/// assert!(matches!(check_tangent(&[1.0, 0.0], &[1e-6, 1.0]), Err(PointError::NotTangent { .. })));
/// ```
///
/// # Errors
/// [`PointError::NonFinite`] or [`PointError::NotTangent`].
pub fn check_tangent(q: &[f64], v: &[f64]) -> Result<(), PointError> {
    if !v.iter().all(|x| x.is_finite()) {
        return Err(PointError::NonFinite);
    }
    let dot = slice_dot(q, v);
    if dot.is_nan() || dot.abs() > TANGENCY_TOLERANCE * slice_norm(v).max(1.0) {
        return Err(PointError::NotTangent { dot });
    }
    Ok(())
}

/// A point of the unit sphere in Rᴺ: S¹ for `N = 2`, S² for `N = 3`.
///
/// The invariant `|q| = 1` holds to within [`UNIT_TOLERANCE`] for values built by [`new`]
/// (and to round-off for [`new_normalize`]); [`new_unchecked`] trusts the caller.
///
/// [`new`]: SpherePoint::new
/// [`new_normalize`]: SpherePoint::new_normalize
/// [`new_unchecked`]: SpherePoint::new_unchecked
///
/// ```
/// use furuta_core::state::{PointError, S2Point};
/// use furuta_core::nalgebra::Vector3;
/// let p = S2Point::new_normalize(Vector3::new(0.0, 3.0, 4.0)).unwrap();
/// assert!((p.as_vector() - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
/// assert_eq!(S2Point::new_normalize(Vector3::zeros()), Err(PointError::Zero));
/// assert!(matches!(S2Point::new(Vector3::new(0.0, 3.0, 4.0)), Err(PointError::NotUnit { .. })));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpherePoint<const N: usize>(SVector<f64, N>);

/// A point of S¹ ⊂ R².
pub type S1Point = SpherePoint<2>;
/// A point of S² ⊂ R³.
pub type S2Point = SpherePoint<3>;

/// A vector tangent to the unit sphere in Rᴺ at a base point: `qᵀ v = 0`.
///
/// ```
/// use furuta_core::state::{S1Point, S1Tangent};
/// use furuta_core::nalgebra::Vector2;
/// let q = S1Point::new(Vector2::new(1.0, 0.0)).unwrap();
/// let v = S1Tangent::new(q, Vector2::new(0.0, 2.0)).unwrap();
/// assert_eq!(v.angular_rate(), 2.0);
/// assert!(S1Tangent::new(q, Vector2::new(1.0, 2.0)).is_err());
/// let p = S1Tangent::new_projected(q, Vector2::new(1.0, 2.0)).unwrap();
/// assert_eq!(p.vector(), &Vector2::new(0.0, 2.0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereTangent<const N: usize> {
    base: SpherePoint<N>,
    v: SVector<f64, N>,
}

/// A vector tangent to S¹.
pub type S1Tangent = SphereTangent<2>;
/// A vector tangent to S².
pub type S2Tangent = SphereTangent<3>;

pub(crate) fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// # Construction
impl<const N: usize> SpherePoint<N> {
    /// Checks that `v` is finite and of unit norm within [`UNIT_TOLERANCE`]; keeps `v` as given.
    ///
    /// # Errors
    /// [`PointError::NonFinite`] or [`PointError::NotUnit`].
    pub fn new(v: SVector<f64, N>) -> Result<Self, PointError> {
        check_point(v.as_slice())?;
        Ok(Self(v))
    }

    /// Divides `v` by its norm (any finite nonzero vector is accepted).
    ///
    /// # Errors
    /// [`PointError::NonFinite`] or [`PointError::Zero`].
    pub fn new_normalize(v: SVector<f64, N>) -> Result<Self, PointError> {
        if !all_finite(&v) {
            return Err(PointError::NonFinite);
        }
        let norm = v.norm();
        if norm == 0.0 {
            return Err(PointError::Zero);
        }
        Ok(Self(v / norm))
    }

    /// Wraps `v` without any check. The caller promises `|v| = 1`; nothing breaks memory-wise
    /// otherwise, but every equation of motion assumes it.
    #[inline]
    #[must_use]
    pub const fn new_unchecked(v: SVector<f64, N>) -> Self {
        Self(v)
    }
}

/// # Access
impl<const N: usize> SpherePoint<N> {
    /// The unit vector.
    #[inline]
    #[must_use]
    pub fn as_vector(&self) -> &SVector<f64, N> {
        &self.0
    }

    /// The unit vector, by value.
    #[inline]
    #[must_use]
    pub fn into_inner(self) -> SVector<f64, N> {
        self.0
    }

    /// The same direction with the norm restored to 1 (removes accumulated round-off).
    #[inline]
    #[must_use]
    pub fn renormalize(&self) -> Self {
        Self(self.0 / self.0.norm())
    }
}

impl S1Point {
    /// The point `(cos θ, sin θ)`, for building states from angles.
    ///
    /// # Errors
    /// [`PointError::NonFinite`] when `theta` is not finite.
    pub fn from_angle(theta: f64) -> Result<Self, PointError> {
        if !theta.is_finite() {
            return Err(PointError::NonFinite);
        }
        let (s, c) = theta.sin_cos();
        Ok(Self(Vector2::new(c, s)))
    }
}

/// # Construction
impl<const N: usize> SphereTangent<N> {
    /// Checks that `v` is finite and tangent at `base`: `|baseᵀ v| ≤ TANGENCY_TOLERANCE · max(1, |v|)`.
    ///
    /// # Errors
    /// [`PointError::NonFinite`] or [`PointError::NotTangent`].
    pub fn new(base: SpherePoint<N>, v: SVector<f64, N>) -> Result<Self, PointError> {
        check_tangent(base.0.as_slice(), v.as_slice())?;
        Ok(Self { base, v })
    }

    /// Removes the normal component of `v`: `v − (qᵀ v) q`.
    ///
    /// # Errors
    /// [`PointError::NonFinite`].
    pub fn new_projected(base: SpherePoint<N>, v: SVector<f64, N>) -> Result<Self, PointError> {
        if !all_finite(&v) {
            return Err(PointError::NonFinite);
        }
        let q = base.0;
        Ok(Self {
            base,
            v: v - q * q.dot(&v),
        })
    }

    /// Wraps `v` without any check; the caller promises `baseᵀ v = 0`.
    #[inline]
    #[must_use]
    pub const fn new_unchecked(base: SpherePoint<N>, v: SVector<f64, N>) -> Self {
        Self { base, v }
    }
}

/// # Access
impl<const N: usize> SphereTangent<N> {
    /// The base point.
    #[inline]
    #[must_use]
    pub fn base(&self) -> &SpherePoint<N> {
        &self.base
    }

    /// The ambient tangent vector.
    #[inline]
    #[must_use]
    pub fn vector(&self) -> &SVector<f64, N> {
        &self.v
    }
}

impl S1Tangent {
    /// The angular rate `ω = (S q)ᵀ v` (positive counter-clockwise), so that `v = ω S q`.
    #[inline]
    #[must_use]
    pub fn angular_rate(&self) -> f64 {
        let q = self.base.0;
        q.x * self.v.y - q.y * self.v.x
    }
}

impl S2Tangent {
    /// The angular velocity `ω = q × v`, orthogonal to `q`, so that `v = ω × q`.
    #[inline]
    #[must_use]
    pub fn angular_velocity(&self) -> Vector3<f64> {
        self.base.0.cross(&self.v)
    }
}
