//! The stacked ambient layout of a chain of links, and the link-wise operations on it.

use nalgebra::SVector;

use super::StateError;
use crate::model::Manifold;

/// Offsets of the links of `manifolds` in the stacked ambient vector.
pub(crate) fn offsets(
    manifolds: &[Manifold],
) -> impl Iterator<Item = (usize, usize, Manifold)> + '_ {
    manifolds
        .iter()
        .scan(0usize, |o, &m| {
            let start = *o;
            *o += m.ambient();
            Some(start)
        })
        .enumerate()
        .map(move |(i, o)| (i, o, manifolds[i]))
}

pub(crate) fn check_layout<const NQ: usize>(manifolds: &[Manifold]) -> Result<(), StateError> {
    let expected: usize = manifolds.iter().map(|m| m.ambient()).sum();
    if expected != NQ {
        return Err(StateError::Dimension {
            expected,
            found: NQ,
        });
    }
    Ok(())
}

fn link_norm<const NQ: usize>(q: &SVector<f64, NQ>, o: usize, m: Manifold) -> f64 {
    q.rows(o, m.ambient()).norm()
}

fn link_dot<const NQ: usize>(
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    o: usize,
    m: Manifold,
) -> f64 {
    q.rows(o, m.ambient()).dot(&qd.rows(o, m.ambient()))
}

/// Renormalises every link of `q` and removes the normal component of every link of `qd`, in
/// place. Links that are zero or non-finite are left as they are (they make the result
/// non-finite or non-unit, which callers detect).
pub(crate) fn project_ambient<const NQ: usize>(
    manifolds: &[Manifold],
    q: &mut SVector<f64, NQ>,
    qd: &mut SVector<f64, NQ>,
) {
    project_measured(manifolds, q, qd);
}

/// Largest `| |q_i| − 1 |` over the links.
pub(crate) fn norm_error<const NQ: usize>(manifolds: &[Manifold], q: &SVector<f64, NQ>) -> f64 {
    offsets(manifolds)
        .map(|(_, o, m)| (link_norm(q, o, m) - 1.0).abs())
        .fold(0.0, f64::max)
}

/// Largest `|q_iᵀ q̇_i|` over the links.
pub(crate) fn tangency_error<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> f64 {
    offsets(manifolds)
        .map(|(_, o, m)| link_dot(q, qd, o, m).abs())
        .fold(0.0, f64::max)
}

/// Constraint errors of states: the largest `| |q_i| − 1 |` and `|q_iᵀ q̇_i|` over the links.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LinkErrors {
    /// Largest `| |q_i| − 1 |`.
    pub(crate) norm: f64,
    /// Largest `|q_iᵀ q̇_i|`.
    pub(crate) tangency: f64,
}

/// [`project_ambient`] and the constraint errors before and after it, in one pass over the
/// links (fixed-size link blocks; per link one division and two square roots, the second for
/// the error of the returned state).
#[inline]
pub(crate) fn project_measured<const NQ: usize>(
    manifolds: &[Manifold],
    q: &mut SVector<f64, NQ>,
    qd: &mut SVector<f64, NQ>,
) -> (LinkErrors, LinkErrors) {
    let mut before = LinkErrors::default();
    let mut after = LinkErrors::default();
    let mut o = 0;
    for &m in manifolds {
        match m {
            Manifold::S1 => project_link::<2, NQ>(o, q, qd, &mut before, &mut after),
            Manifold::S2 => project_link::<3, NQ>(o, q, qd, &mut before, &mut after),
        }
        o += m.ambient();
    }
    (before, after)
}

#[inline(always)]
fn project_link<const N: usize, const NQ: usize>(
    o: usize,
    q: &mut SVector<f64, NQ>,
    qd: &mut SVector<f64, NQ>,
    before: &mut LinkErrors,
    after: &mut LinkErrors,
) {
    let mut ql: SVector<f64, N> = q.fixed_rows::<N>(o).into_owned();
    let mut vl: SVector<f64, N> = qd.fixed_rows::<N>(o).into_owned();
    let norm = ql.norm();
    before.norm = before.norm.max((norm - 1.0).abs());
    before.tangency = before.tangency.max(ql.dot(&vl).abs());
    if norm > 0.0 {
        // One division per link.
        ql *= 1.0 / norm;
    }
    let d = ql.dot(&vl);
    vl.axpy(-d, &ql, 1.0);
    // Measured exactly as `norm_error` would measure the returned state.
    after.norm = after.norm.max((ql.norm() - 1.0).abs());
    after.tangency = after.tangency.max(ql.dot(&vl).abs());
    q.fixed_rows_mut::<N>(o).copy_from(&ql);
    qd.fixed_rows_mut::<N>(o).copy_from(&vl);
}

/// The constraint errors of `(q, qd)` in one pass over the links.
#[cfg(feature = "std")]
#[inline]
pub(crate) fn measure<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> LinkErrors {
    let mut e = LinkErrors::default();
    let mut o = 0;
    for &m in manifolds {
        let (norm, dot) = match m {
            Manifold::S1 => link_norm_dot::<2, NQ>(o, q, qd),
            Manifold::S2 => link_norm_dot::<3, NQ>(o, q, qd),
        };
        e.norm = e.norm.max((norm - 1.0).abs());
        e.tangency = e.tangency.max(dot.abs());
        o += m.ambient();
    }
    e
}

#[cfg(feature = "std")]
#[inline(always)]
fn link_norm_dot<const N: usize, const NQ: usize>(
    o: usize,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> (f64, f64) {
    let ql = q.fixed_rows::<N>(o);
    (ql.norm(), ql.dot(&qd.fixed_rows::<N>(o)))
}
