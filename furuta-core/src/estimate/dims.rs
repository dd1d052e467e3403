//! Choosing the filter's sizes at run time, for code that holds a model only through its
//! ambient sizes (the command line, the Python package).

use crate::model::Manifold;

/// Code generic over the error-state size `NX` and the measurement size `NY`, run by
/// [`with_link_sensors`].
pub trait DimsVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with `NX = 2 · dim Q` and `NY` the measured components of one sensor per link.
    fn visit<const NX: usize, const NY: usize>(self) -> Self::Output;
}

/// Runs `v` with the sizes of a filter that measures every link of `manifolds` once: an encoder
/// angle on each S¹ link (one component), a direction on each S² link (three), so
/// `NX = 2 (k + 2l)` and `NY = k + 3l` for `k` S¹ and `l` S² links. `None` for chains of more
/// than 4 degrees of freedom (the library's [`Ekf`](super::Ekf) takes any sizes; this dispatch
/// instantiates each size it offers).
///
/// ```
/// use furuta_core::estimate::{with_link_sensors, DimsVisitor};
/// use furuta_core::Manifold;
/// struct Sizes;
/// impl DimsVisitor for Sizes {
///     type Output = (usize, usize);
///     fn visit<const NX: usize, const NY: usize>(self) -> (usize, usize) { (NX, NY) }
/// }
/// assert_eq!(with_link_sensors(&[Manifold::S1, Manifold::S2], Sizes), Some((6, 4)));
/// ```
pub fn with_link_sensors<V: DimsVisitor>(manifolds: &[Manifold], v: V) -> Option<V::Output> {
    let s1 = manifolds.iter().filter(|m| **m == Manifold::S1).count();
    let s2 = manifolds.len() - s1;
    Some(match (s1, s2) {
        (1, 0) => v.visit::<2, 1>(),
        (2, 0) => v.visit::<4, 2>(),
        (3, 0) => v.visit::<6, 3>(),
        (4, 0) => v.visit::<8, 4>(),
        (0, 1) => v.visit::<4, 3>(),
        (1, 1) => v.visit::<6, 4>(),
        (2, 1) => v.visit::<8, 5>(),
        (0, 2) => v.visit::<8, 6>(),
        _ => return None,
    })
}
