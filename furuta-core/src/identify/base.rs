//! Base parameters: the combinations of the products that the equations of motion determine,
//! from a rank-revealing QR (column pivoting) of stacked regressors.

use nalgebra::{DMatrix, DVector};

/// One identifiable combination of products: `Σ coefficient · product`.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameter {
    /// The combination written out, e.g. `J2p + m2*l2^2`.
    pub name: String,
    /// Its terms: the product's index in `Regressor::PRODUCTS` and its coefficient (the base
    /// product itself first, with coefficient 1).
    pub terms: Vec<(usize, f64)>,
}

impl BaseParameter {
    /// Its value for the products `pi`.
    #[must_use]
    pub fn value(&self, pi: &[f64]) -> f64 {
        self.terms.iter().map(|&(k, c)| c * pi[k]).sum()
    }
}

/// The column space of a stacked regressor: the base products (pivots), the others as
/// combinations of them, and the numerical rank.
#[derive(Clone, Debug)]
pub struct Basis {
    /// Indices of the base products (the first `rank` pivots).
    pub base: Vec<usize>,
    /// Indices of the other products.
    pub dependent: Vec<usize>,
    /// `K` (rank × dependent): column `d` of `Y` is `Σ_j K[j, d]` times base column `j`.
    pub k: DMatrix<f64>,
    /// The pivots' `|R_jj|` relative to the first (scaled columns), in pivot order.
    pub profile: Vec<f64>,
}

/// Relative size of a pivot below which its column depends on the previous ones.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// The rank-revealing QR of `y` (rows × products) with its columns scaled by `scale` (the
/// products' typical sizes, so that the pivoting compares their effects, not their units).
#[must_use]
pub fn basis(y: &DMatrix<f64>, scale: &[f64]) -> Basis {
    let n = y.ncols();
    let mut ys = y.clone();
    for (j, s) in scale.iter().enumerate() {
        let s = if *s == 0.0 || !s.is_finite() { 1.0 } else { *s };
        ys.column_mut(j).scale_mut(s);
    }
    let qr = ys.col_piv_qr();
    let mut order = DMatrix::<f64>::from_fn(1, n, |_, j| j as f64);
    qr.p().permute_columns(&mut order);
    let perm: Vec<usize> = order.iter().map(|&x| x as usize).collect();
    let r = qr.r();
    let diag: Vec<f64> = (0..r.nrows().min(n)).map(|j| r[(j, j)].abs()).collect();
    let top = diag.first().copied().unwrap_or(0.0);
    let rank = diag
        .iter()
        .take_while(|&&d| top > 0.0 && d > RANK_TOLERANCE * top)
        .count();
    let profile = diag
        .iter()
        .map(|d| if top > 0.0 { d / top } else { 0.0 })
        .collect();
    let (base, dependent) = (perm[..rank].to_vec(), perm[rank..].to_vec());
    // R11 K̃ = R12 on the scaled columns, then K = diag(s_b) K̃ diag(1/s_d).
    let r11 = r.view((0, 0), (rank, rank)).into_owned();
    let r12 = r.view((0, rank), (rank, n - rank)).into_owned();
    let mut k = r11
        .solve_upper_triangular(&r12)
        .unwrap_or_else(|| DMatrix::zeros(rank, n - rank));
    // Round-off on the scaled (dimensionless) columns is no dependence.
    k.iter_mut().for_each(|x| {
        if x.abs() < 1e-10 {
            *x = 0.0;
        }
    });
    let sc = |j: usize| {
        let s = scale[j];
        if s == 0.0 || !s.is_finite() {
            1.0
        } else {
            s
        }
    };
    for (a, &b) in base.iter().enumerate() {
        for (c, &d) in dependent.iter().enumerate() {
            k[(a, c)] *= sc(b) / sc(d);
        }
    }
    Basis {
        base,
        dependent,
        k,
        profile,
    }
}

/// A coefficient as written in a name: an integer or a short decimal.
fn coefficient(c: f64) -> String {
    if (c - c.round()).abs() < 1e-9 * c.abs().max(1.0) {
        format!("{}", c.round())
    } else {
        format!("{c:.6}")
    }
}

/// `Σ c_k name_k`, written `a + 2*b − c`.
#[must_use]
pub fn combination(terms: &[(usize, f64)], names: &[&str]) -> String {
    let mut s = String::new();
    for (i, &(k, c)) in terms.iter().enumerate() {
        let (sign, mag) = if c < 0.0 { ("-", -c) } else { ("+", c) };
        if i == 0 {
            if sign == "-" {
                s.push('-');
            }
        } else {
            s.push_str(&format!(" {sign} "));
        }
        if (mag - 1.0).abs() > 1e-12 {
            s.push_str(&coefficient(mag));
            s.push('*');
        }
        s.push_str(names[k]);
    }
    s
}

impl Basis {
    /// The base parameters: each base product with the dependent products folded into it.
    #[must_use]
    pub fn parameters(&self, names: &[&str]) -> Vec<BaseParameter> {
        self.base
            .iter()
            .enumerate()
            .map(|(a, &b)| {
                let mut terms = vec![(b, 1.0)];
                for (c, &d) in self.dependent.iter().enumerate() {
                    if self.k[(a, c)] != 0.0 {
                        terms.push((d, self.k[(a, c)]));
                    }
                }
                BaseParameter {
                    name: combination(&terms, names),
                    terms,
                }
            })
            .collect()
    }

    /// The numerical rank.
    #[must_use]
    pub fn rank(&self) -> usize {
        self.base.len()
    }
}

/// The null space of `a` (its right singular vectors of singular values below `tol` times
/// the largest), one vector per column.
#[must_use]
pub fn null_space(a: &DMatrix<f64>, tol: f64) -> Vec<DVector<f64>> {
    let n = a.ncols();
    // Pad with zero rows so the SVD returns all n right singular vectors.
    let mut full = DMatrix::<f64>::zeros(a.nrows().max(n), n);
    full.view_mut((0, 0), (a.nrows(), n)).copy_from(a);
    let svd = full.svd(false, true);
    let Some(vt) = svd.v_t else {
        return Vec::new();
    };
    let top = svd.singular_values.max();
    (0..n)
        .filter(|&i| svd.singular_values[i] <= tol * top)
        .map(|i| vt.row(i).transpose())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_column_is_folded_into_its_base() {
        // Columns: a, b, 2a − b, c (rank 3).
        let y = DMatrix::from_fn(8, 4, |i, j| {
            let (a, b, c) = (
                (i as f64).sin(),
                (i as f64 * 0.7).cos(),
                (i as f64 * 1.3).sin().powi(2),
            );
            [a, b, 2.0 * a - b, c][j]
        });
        // Scales far from 1, as products' values are: the folding must not depend on them.
        let basis = basis(&y, &[1e-4, 3.0, 2e-3, 1e2]);
        assert_eq!(basis.rank(), 3);
        let names = ["a", "b", "d", "c"];
        let ps = basis.parameters(&names);
        // Y π = Σ base_j β_j with β folding d into the base products.
        let pi = [0.3, -0.2, 0.7, 1.1];
        let lhs = &y * DVector::from_column_slice(&pi);
        let mut rhs = DVector::zeros(8);
        for (p, &b) in ps.iter().zip(&basis.base) {
            rhs += y.column(b) * p.value(&pi);
        }
        assert!((lhs - rhs).norm() < 1e-12);
    }
}
