//! The tangent frame of one link at a point: the orthonormal basis that
//! [`TangentBasis`](crate::analysis::TangentBasis) names, computed into fixed arrays (no
//! allocation, no `std`), so the analyses and the estimator share one definition.

use nalgebra::ComplexField;

use crate::model::Manifold;

/// The tangent basis of a link on `manifold` at the unit vector `q` (ambient length): columns
/// `frame[0]` and, on S², `frame[1]`, each with `manifold.ambient()` meaningful components.
///
/// - At a point on a coordinate axis (`q = ±e_k` exactly), the other unit axes in increasing
///   order;
/// - on S¹ otherwise `S q` (rotation by +90°);
/// - on S² otherwise the projection of the axis most orthogonal to `q`, normalised, then `q × a`.
#[must_use]
#[allow(clippy::needless_range_loop)]
pub(crate) fn tangent_frame(manifold: Manifold, q: &[f64]) -> [[f64; 3]; 2] {
    let n = manifold.ambient();
    let mut frame = [[0.0; 3]; 2];
    if let Some(k) = axis(&q[..n]) {
        for (c, j) in (0..n).filter(|&j| j != k).enumerate() {
            frame[c][j] = 1.0;
        }
        return frame;
    }
    match manifold {
        Manifold::S1 => frame[0][..2].copy_from_slice(&[-q[1], q[0]]),
        Manifold::S2 => {
            let mut k = 0;
            for i in 1..3 {
                if q[i].abs() < q[k].abs() {
                    k = i;
                }
            }
            let mut a = [-q[k] * q[0], -q[k] * q[1], -q[k] * q[2]];
            a[k] += 1.0;
            let na = ComplexField::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            let a = [a[0] / na, a[1] / na, a[2] / na];
            frame[0] = a;
            frame[1] = [
                q[1] * a[2] - q[2] * a[1],
                q[2] * a[0] - q[0] * a[2],
                q[0] * a[1] - q[1] * a[0],
            ];
        }
    }
    frame
}

/// The index `k` when `q = ±e_k` exactly.
pub(crate) fn axis(q: &[f64]) -> Option<usize> {
    let mut found = None;
    for (i, &x) in q.iter().enumerate() {
        if x.abs() == 1.0 {
            if found.is_some() {
                return None;
            }
            found = Some(i);
        } else if x != 0.0 {
            return None;
        }
    }
    found
}
