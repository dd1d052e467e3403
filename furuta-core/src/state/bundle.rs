//! A state: a configuration and a velocity tangent to it.

use nalgebra::SVector;

use super::layout::{offsets, project_ambient, tangency_error};
use super::{check_tangent, Config, LinkPoint, S1Tangent, S2Tangent, StateError};
use crate::model::{Manifold, Model};

/// One link's velocity, as a typed tangent vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkTangent {
    /// A link on S¹.
    S1(S1Tangent),
    /// A link on S².
    S2(S2Tangent),
}

/// A state: a [`Config`] and a velocity tangent to it, link by link (a point of the tangent
/// bundle of the configuration manifold).
///
/// ```
/// use furuta_core::state::{State, StateError, PointError};
/// use furuta_core::{Manifold, nalgebra::SVector};
/// static LAYOUT: [Manifold; 1] = [Manifold::S2];
/// let q = SVector::<f64, 3>::new(0.0, 0.0, -1.0);
/// let qd = SVector::<f64, 3>::new(0.5, 0.0, 0.0);
/// let s = State::new(&LAYOUT, q, qd).unwrap();
/// assert_eq!(s.reversed().qd(), &(-qd));
/// let err = State::new(&LAYOUT, q, SVector::<f64, 3>::new(0.5, 0.0, 0.1)).unwrap_err();
/// assert!(matches!(err, StateError::Link { link: 0, error: PointError::NotTangent { .. } }));
/// println!("{err}"); // "link 0: the velocity is not tangent: …"
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const NQ: usize> {
    q: Config<NQ>,
    qd: SVector<f64, NQ>,
}

/// # Construction
impl<const NQ: usize> State<NQ> {
    /// Checks the configuration as [`Config::new`] does, and that every link's velocity is finite
    /// and tangent within [`TANGENCY_TOLERANCE`](super::TANGENCY_TOLERANCE); keeps the vectors as given.
    ///
    /// # Errors
    /// [`StateError::Dimension`], [`StateError::Link`] or [`StateError::NonFiniteVelocity`].
    pub fn new(
        manifolds: &'static [Manifold],
        q: SVector<f64, NQ>,
        qd: SVector<f64, NQ>,
    ) -> Result<Self, StateError> {
        Self::from_config(Config::new(manifolds, q)?, qd)
    }

    /// [`State::new`] with the layout of `model`.
    ///
    /// # Errors
    /// As [`State::new`].
    pub fn for_model<M: Model<NQ, NU>, const NU: usize>(
        _model: &M,
        q: SVector<f64, NQ>,
        qd: SVector<f64, NQ>,
    ) -> Result<Self, StateError> {
        Self::new(M::MANIFOLDS, q, qd)
    }

    /// A state from a checked configuration and a velocity checked for tangency.
    ///
    /// # Errors
    /// [`StateError::Link`] or [`StateError::NonFiniteVelocity`].
    pub fn from_config(q: Config<NQ>, qd: SVector<f64, NQ>) -> Result<Self, StateError> {
        if let Some(index) = qd.iter().position(|x| !x.is_finite()) {
            return Err(StateError::NonFiniteVelocity { index });
        }
        for (link, o, m) in offsets(q.manifolds) {
            let r = o..o + m.ambient();
            check_tangent(&q.q.as_slice()[r.clone()], &qd.as_slice()[r])
                .map_err(|error| StateError::Link { link, error })?;
        }
        Ok(Self { q, qd })
    }

    /// Renormalises every link of `q` and removes the normal component of every link's velocity
    /// (after renormalising), accepting any finite `q` with nonzero links.
    ///
    /// # Errors
    /// [`StateError::Dimension`], [`StateError::Link`] (non-finite or zero link) or
    /// [`StateError::NonFiniteVelocity`].
    pub fn new_projected(
        manifolds: &'static [Manifold],
        q: SVector<f64, NQ>,
        qd: SVector<f64, NQ>,
    ) -> Result<Self, StateError> {
        let config = Config::new_normalize(manifolds, q)?;
        if let Some(index) = qd.iter().position(|x| !x.is_finite()) {
            return Err(StateError::NonFiniteVelocity { index });
        }
        let mut q = config.q;
        let mut qd = qd;
        project_ambient(manifolds, &mut q, &mut qd);
        Ok(Self {
            q: Config { q, manifolds },
            qd,
        })
    }

    /// Wraps the vectors without any check; the caller promises unit links and tangent
    /// velocities in the layout `manifolds`.
    #[inline]
    #[must_use]
    pub const fn new_unchecked(
        manifolds: &'static [Manifold],
        q: SVector<f64, NQ>,
        qd: SVector<f64, NQ>,
    ) -> Self {
        Self {
            q: Config::new_unchecked(manifolds, q),
            qd,
        }
    }
}

/// # Access
impl<const NQ: usize> State<NQ> {
    /// The configuration.
    #[inline]
    #[must_use]
    pub fn config(&self) -> &Config<NQ> {
        &self.q
    }

    /// The stacked ambient configuration coordinates.
    #[inline]
    #[must_use]
    pub fn q(&self) -> &SVector<f64, NQ> {
        &self.q.q
    }

    /// The stacked ambient velocity.
    #[inline]
    #[must_use]
    pub fn qd(&self) -> &SVector<f64, NQ> {
        &self.qd
    }

    /// The manifold of each link.
    #[inline]
    #[must_use]
    pub fn manifolds(&self) -> &'static [Manifold] {
        self.q.manifolds
    }

    /// Link `i`'s velocity as a typed tangent vector, `None` past the last link.
    #[must_use]
    pub fn velocity(&self, i: usize) -> Option<LinkTangent> {
        let (_, o, _) = offsets(self.q.manifolds).nth(i)?;
        Some(match self.q.link(i)? {
            LinkPoint::S1(p) => LinkTangent::S1(S1Tangent::new_unchecked(
                p,
                self.qd.fixed_rows::<2>(o).clone_owned(),
            )),
            LinkPoint::S2(p) => LinkTangent::S2(S2Tangent::new_unchecked(
                p,
                self.qd.fixed_rows::<3>(o).clone_owned(),
            )),
        })
    }

    /// Renormalises every link and removes the normal component of every velocity (removes
    /// accumulated round-off; a valid state moves by at most the tolerances).
    #[must_use]
    pub fn project(&self) -> Self {
        let mut q = self.q.q;
        let mut qd = self.qd;
        project_ambient(self.q.manifolds, &mut q, &mut qd);
        Self {
            q: Config {
                q,
                manifolds: self.q.manifolds,
            },
            qd,
        }
    }

    /// The same configuration with the velocity negated (time reversal).
    #[must_use]
    pub fn reversed(&self) -> Self {
        Self {
            q: self.q,
            qd: -self.qd,
        }
    }

    /// Largest `| |q_i| − 1 |` over the links.
    #[must_use]
    pub fn norm_error(&self) -> f64 {
        self.q.norm_error()
    }

    /// Largest `|q_iᵀ q̇_i|` over the links.
    #[must_use]
    pub fn tangency_error(&self) -> f64 {
        tangency_error(self.q.manifolds, &self.q.q, &self.qd)
    }
}
