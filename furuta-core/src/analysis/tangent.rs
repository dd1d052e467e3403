//! Tangent bases of S¹ and S², and the names of the local coordinates along them.

use nalgebra::DMatrix;

use crate::state::{axis, tangent_frame};
use crate::Manifold;

/// An orthonormal basis of the tangent space of one link at a point, with a name for the
/// coordinate along each basis vector.
///
/// - On S¹ the basis is `S q` (rotation of `q` by +90°), named `xi{i}` for link `i` (1-based);
/// - on S² two orthonormal vectors `a`, `b` orthogonal to `q` with `(a, b, q)` right-handed,
///   named `xi{i}a`, `xi{i}b`;
/// - **at a point on a coordinate axis** (`q = ±e_k` exactly) the basis vectors are the other
///   unit axes `e_j`, `j ≠ k`, in increasing order, named `xi{i}{j}`: the local coordinates are
///   the ambient components orthogonal to the axis, as in §5 of the paper (`xi12` for `q1` near
///   `e1`, `xi21` for an S¹ link near `±e2`, `xi21, xi22` for an S² link near `±e3`).
///
/// ```
/// use furuta_core::analysis::TangentBasis;
/// use furuta_core::Manifold;
/// let t = TangentBasis::new(Manifold::S2, 2, &[0.0, 0.0, 1.0]);
/// assert_eq!(t.names, ["xi21", "xi22"]);
/// assert_eq!(t.vectors.column(0).as_slice(), &[1.0, 0.0, 0.0]);
/// let t = TangentBasis::new(Manifold::S1, 1, &[0.6, 0.8]);
/// assert_eq!(t.names, ["xi1"]);
/// assert_eq!(t.vectors.column(0).as_slice(), &[-0.8, 0.6]); // S q
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct TangentBasis {
    /// The basis vectors as columns (ambient × dimension: 2×1 on S¹, 3×2 on S²).
    pub vectors: DMatrix<f64>,
    /// The name of the coordinate along each basis vector.
    pub names: Vec<String>,
}

impl TangentBasis {
    /// The tangent basis of link `link` (1-based, used in the names) on `manifold` at the unit
    /// vector `q` (its components, ambient length).
    #[must_use]
    pub fn new(manifold: Manifold, link: usize, q: &[f64]) -> Self {
        let (n, d) = (manifold.ambient(), manifold.dim());
        let frame = tangent_frame(manifold, q);
        let vectors = DMatrix::from_fn(n, d, |r, c| frame[c][r]);
        let names = if let Some(k) = axis(q) {
            (0..n)
                .filter(|&j| j != k)
                .map(|j| format!("xi{link}{}", j + 1))
                .collect()
        } else {
            match manifold {
                Manifold::S1 => vec![format!("xi{link}")],
                Manifold::S2 => vec![format!("xi{link}a"), format!("xi{link}b")],
            }
        };
        TangentBasis { vectors, names }
    }
}
