//! A configuration: one unit vector per link.

use nalgebra::SVector;

use super::layout::{check_layout, norm_error, offsets, project_ambient};
use super::{check_point, PointError, S1Point, S2Point, StateError};
use crate::model::{Manifold, Model};

/// One link of a configuration, as a typed point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkPoint {
    /// A link on S¹.
    S1(S1Point),
    /// A link on S².
    S2(S2Point),
}

impl LinkPoint {
    /// The sphere the point lies on.
    #[must_use]
    pub const fn manifold(&self) -> Manifold {
        match self {
            LinkPoint::S1(_) => Manifold::S1,
            LinkPoint::S2(_) => Manifold::S2,
        }
    }
}

/// A configuration: one unit vector per link, stacked in an ambient `SVector<f64, NQ>` in the
/// layout of a list of manifolds (normally a model's [`MANIFOLDS`](Model::MANIFOLDS)).
///
/// ```
/// use furuta_core::state::{Config, LinkPoint, S1Point, S2Point};
/// use furuta_core::{Manifold, nalgebra::{SVector, Vector2, Vector3}};
/// static LAYOUT: [Manifold; 2] = [Manifold::S1, Manifold::S2];
/// let c = Config::<5>::from_links(&LAYOUT, &[
///     LinkPoint::S1(S1Point::from_angle(0.3).unwrap()),
///     LinkPoint::S2(S2Point::new(Vector3::new(0.0, 0.0, -1.0)).unwrap()),
/// ]).unwrap();
/// assert_eq!(c.link(1), Some(LinkPoint::S2(S2Point::new(Vector3::new(0.0, 0.0, -1.0)).unwrap())));
/// // A wrong ambient length is an error, not a panic.
/// assert!(Config::<4>::new(&LAYOUT, SVector::<f64, 4>::zeros()).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const NQ: usize> {
    pub(super) q: SVector<f64, NQ>,
    pub(super) manifolds: &'static [Manifold],
}

/// # Construction
impl<const NQ: usize> Config<NQ> {
    /// Checks that the layout has `NQ` ambient coordinates and every link is finite and of unit
    /// norm within [`UNIT_TOLERANCE`](super::UNIT_TOLERANCE); keeps `q` as given.
    ///
    /// # Errors
    /// [`StateError::Dimension`] or [`StateError::Link`].
    pub fn new(manifolds: &'static [Manifold], q: SVector<f64, NQ>) -> Result<Self, StateError> {
        check_layout::<NQ>(manifolds)?;
        for (link, o, m) in offsets(manifolds) {
            check_point(&q.as_slice()[o..o + m.ambient()])
                .map_err(|error| StateError::Link { link, error })?;
        }
        Ok(Self { q, manifolds })
    }

    /// [`Config::new`] with the layout of `model`.
    ///
    /// # Errors
    /// As [`Config::new`].
    pub fn for_model<M: Model<NQ, NU>, const NU: usize>(
        _model: &M,
        q: SVector<f64, NQ>,
    ) -> Result<Self, StateError> {
        Self::new(M::MANIFOLDS, q)
    }

    /// Divides every link by its norm (any finite nonzero link is accepted).
    ///
    /// # Errors
    /// [`StateError::Dimension`] or [`StateError::Link`] (non-finite or zero link).
    pub fn new_normalize(
        manifolds: &'static [Manifold],
        mut q: SVector<f64, NQ>,
    ) -> Result<Self, StateError> {
        check_layout::<NQ>(manifolds)?;
        for (link, o, m) in offsets(manifolds) {
            let mut l = q.rows_mut(o, m.ambient());
            if !l.iter().all(|x| x.is_finite()) {
                return Err(StateError::Link {
                    link,
                    error: PointError::NonFinite,
                });
            }
            let norm = l.norm();
            if norm == 0.0 {
                return Err(StateError::Link {
                    link,
                    error: PointError::Zero,
                });
            }
            l.unscale_mut(norm);
        }
        Ok(Self { q, manifolds })
    }

    /// Stacks typed points in the layout `manifolds`.
    ///
    /// # Errors
    /// [`StateError::Dimension`], [`StateError::LinkCount`] or [`StateError::ManifoldMismatch`].
    pub fn from_links(
        manifolds: &'static [Manifold],
        links: &[LinkPoint],
    ) -> Result<Self, StateError> {
        check_layout::<NQ>(manifolds)?;
        if links.len() != manifolds.len() {
            return Err(StateError::LinkCount {
                expected: manifolds.len(),
                found: links.len(),
            });
        }
        let mut q = SVector::<f64, NQ>::zeros();
        for ((link, o, m), p) in offsets(manifolds).zip(links) {
            if p.manifold() != m {
                return Err(StateError::ManifoldMismatch {
                    link,
                    expected: m,
                    found: p.manifold(),
                });
            }
            match p {
                LinkPoint::S1(p) => q.fixed_rows_mut::<2>(o).copy_from(p.as_vector()),
                LinkPoint::S2(p) => q.fixed_rows_mut::<3>(o).copy_from(p.as_vector()),
            }
        }
        Ok(Self { q, manifolds })
    }

    /// Wraps `q` without any check. The caller promises that the layout has `NQ` coordinates and
    /// every link has unit norm; with a wrong layout the link accessors return `None` for links
    /// that do not fit and the equations of motion are meaningless.
    #[inline]
    #[must_use]
    pub const fn new_unchecked(manifolds: &'static [Manifold], q: SVector<f64, NQ>) -> Self {
        Self { q, manifolds }
    }
}

/// # Access
impl<const NQ: usize> Config<NQ> {
    /// The stacked ambient coordinates.
    #[inline]
    #[must_use]
    pub fn as_vector(&self) -> &SVector<f64, NQ> {
        &self.q
    }

    /// The stacked ambient coordinates, by value.
    #[inline]
    #[must_use]
    pub fn into_inner(self) -> SVector<f64, NQ> {
        self.q
    }

    /// The manifold of each link.
    #[inline]
    #[must_use]
    pub fn manifolds(&self) -> &'static [Manifold] {
        self.manifolds
    }

    /// Link `i` as a typed point, `None` past the last link.
    #[must_use]
    pub fn link(&self, i: usize) -> Option<LinkPoint> {
        let (_, o, m) = offsets(self.manifolds).nth(i)?;
        if o + m.ambient() > NQ {
            return None;
        }
        Some(match m {
            Manifold::S1 => LinkPoint::S1(S1Point::new_unchecked(
                self.q.fixed_rows::<2>(o).clone_owned(),
            )),
            Manifold::S2 => LinkPoint::S2(S2Point::new_unchecked(
                self.q.fixed_rows::<3>(o).clone_owned(),
            )),
        })
    }

    /// Every link as a typed point, in chain order.
    pub fn links(&self) -> impl Iterator<Item = LinkPoint> + '_ {
        (0..self.manifolds.len()).filter_map(|i| self.link(i))
    }

    /// Every link renormalised (removes accumulated round-off).
    #[must_use]
    pub fn project(&self) -> Self {
        let mut q = self.q;
        let mut zero = SVector::<f64, NQ>::zeros();
        project_ambient(self.manifolds, &mut q, &mut zero);
        Self { q, ..*self }
    }

    /// Largest `| |q_i| − 1 |` over the links.
    #[must_use]
    pub fn norm_error(&self) -> f64 {
        norm_error(self.manifolds, &self.q)
    }
}
