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
    for (_, o, m) in offsets(manifolds) {
        let n = m.ambient();
        let norm = q.rows(o, n).norm();
        if norm > 0.0 {
            q.rows_mut(o, n).unscale_mut(norm);
        }
        let d = link_dot(q, qd, o, m);
        let ql = q.rows(o, n).clone_owned();
        qd.rows_mut(o, n).axpy(-d, &ql, 1.0);
    }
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

