//! The factorisation and solve of the reduced system `A w = c`, step for step as the emitter
//! unrolls them: Cramer's rule for a 2 × 2 system, otherwise an LDLᵀ with the same fill-reducing
//! elimination order, the same structural zeros skipped, the same operations in the same order.

use std::collections::BTreeSet;

/// The structure of `A`: which entries of its lower triangle are nonzero polynomials, and the
/// elimination order chosen from them.
#[derive(Clone, Debug)]
pub struct Pattern {
    /// `nonzero[i][j]` for `j ≤ i`.
    nonzero: Vec<Vec<bool>>,
    /// The elimination order (a permutation of `0..n`).
    order: Vec<usize>,
}

impl Pattern {
    /// The pattern of a symmetric matrix from its lower triangle's structural nonzeros.
    pub fn new(nonzero: Vec<Vec<bool>>) -> Pattern {
        let order = elimination_order(&nonzero);
        Pattern { nonzero, order }
    }

    /// Size of the system.
    pub fn len(&self) -> usize {
        self.nonzero.len()
    }

    /// The elimination order.
    #[cfg(test)]
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// `x_i = rhs_i / a_ii` when `A` is diagonal, as the emitter solves a single right-hand
    /// side of a decoupled system; `None` otherwise.
    pub fn divide_diagonal(
        &self,
        a: &[Vec<Option<f64>>],
        rhs: &[Option<f64>],
    ) -> Option<Vec<Option<f64>>> {
        let diagonal = self
            .nonzero
            .iter()
            .enumerate()
            .all(|(i, row)| row[i] && row[..i].iter().all(|&nz| !nz));
        if !diagonal {
            return None;
        }
        Some((0..rhs.len()).map(|i| Some(rhs[i]? / a[i][i]?)).collect())
    }

    /// Factorises `A` as the emitter does; `a[i][j]` (`j ≤ i`) holds the lower triangle,
    /// structural zeros being `None`.
    pub fn factorise(&self, a: &[Vec<Option<f64>>]) -> Factorisation {
        if let [r0, r1] = a {
            if let (Some(a00), Some(a11)) = (r0[0], r1[1]) {
                let a10 = r1[0];
                let det = match a10 {
                    Some(a10) => a00 * a11 - a10 * a10,
                    None => a00 * a11,
                };
                return Factorisation::Cramer {
                    a00,
                    a10,
                    a11,
                    inv_det: 1.0 / det,
                };
            }
        }
        Factorisation::Ldl(self.ldl(a))
    }

    /// Factorises `P A Pᵀ = L D Lᵀ`.
    fn ldl(&self, a: &[Vec<Option<f64>>]) -> Ldl {
        let n = self.len();
        let order = &self.order;
        let at = |i: usize, j: usize| a[order[i].max(order[j])][order[i].min(order[j])];
        let mut l: Vec<Vec<Option<f64>>> = vec![vec![None; n]; n];
        let mut e: Vec<Vec<Option<f64>>> = vec![vec![None; n]; n];
        let mut inv_d = Vec::with_capacity(n);
        for j in 0..n {
            let subs: Vec<f64> = (0..j).filter_map(|k| Some(l[j][k]? * e[j][k]?)).collect();
            let dj = sum_into(at(j, j), &subs).unwrap_or(0.0);
            inv_d.push(1.0 / dj);
            for i in j + 1..n {
                let subs: Vec<f64> = (0..j).filter_map(|k| Some(l[i][k]? * e[j][k]?)).collect();
                if let Some(eij) = sum_into(at(i, j), &subs) {
                    l[i][j] = Some(eij * inv_d[j]);
                    e[i][j] = Some(eij);
                }
            }
        }
        Ldl {
            order: order.clone(),
            l,
            inv_d,
        }
    }
}

/// `base − s₁ − s₂ − …` (or `−s₁ − …` without a base); `None` when there is nothing.
fn sum_into(base: Option<f64>, subs: &[f64]) -> Option<f64> {
    let mut acc = base;
    for &s in subs {
        acc = Some(match acc {
            Some(a) => a - s,
            None => -s,
        });
    }
    acc
}

/// Greedy minimum degree on the graph of the nonzeros, ties broken by the lower index (the
/// emitter's order, so that a dense matrix keeps its natural order).
fn elimination_order(nonzero: &[Vec<bool>]) -> Vec<usize> {
    let n = nonzero.len();
    let mut adj: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for i in 0..n {
        for j in 0..i {
            if nonzero[i][j] {
                adj[i].insert(j);
                adj[j].insert(i);
            }
        }
    }
    let mut left: BTreeSet<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(&p) = left.iter().min_by_key(|&&i| (adj[i].len(), i)) {
        left.remove(&p);
        order.push(p);
        let nb: Vec<usize> = adj[p].iter().copied().collect();
        for &x in &nb {
            adj[x].remove(&p);
            for &y in &nb {
                if x != y {
                    adj[x].insert(y);
                }
            }
        }
    }
    order
}

/// A factorisation of the reduced matrix, as the emitter unrolls it.
#[derive(Clone, Debug)]
pub enum Factorisation {
    /// `A⁻¹ = adj(A) / det A` for a 2 × 2 system with both diagonal entries nonzero.
    Cramer {
        /// `A₀₀`.
        a00: f64,
        /// `A₁₀`, `None` when structurally zero.
        a10: Option<f64>,
        /// `A₁₁`.
        a11: f64,
        /// `1 / (A₀₀ A₁₁ − A₁₀²)`.
        inv_det: f64,
    },
    /// `P A Pᵀ = L D Lᵀ`.
    Ldl(Ldl),
}

impl Factorisation {
    /// Solves `A x = rhs` (`None` entries are structural zeros); the result is `None` where it is
    /// structurally zero.
    pub fn solve(&self, rhs: &[Option<f64>]) -> Vec<Option<f64>> {
        match self {
            Factorisation::Ldl(l) => l.solve(rhs),
            Factorisation::Cramer {
                a00,
                a10,
                a11,
                inv_det,
            } => {
                // `x0 = (a11 r0 − a10 r1) / det`, `x1 = (a00 r1 − a10 r0) / det`.
                let row = |diag: f64, own: Option<f64>, other: Option<f64>| {
                    let off = a10.zip(other).map(|(a, r)| a * r);
                    let num = match (own.map(|r| diag * r), off) {
                        (Some(p), Some(q)) => Some(p - q),
                        (Some(p), None) => Some(p),
                        (None, Some(q)) => Some(-q),
                        (None, None) => None,
                    };
                    num.map(|n| n * inv_det)
                };
                vec![row(*a11, rhs[0], rhs[1]), row(*a00, rhs[1], rhs[0])]
            }
        }
    }
}

/// A factorisation `P A Pᵀ = L D Lᵀ`.
#[derive(Clone, Debug)]
pub struct Ldl {
    order: Vec<usize>,
    l: Vec<Vec<Option<f64>>>,
    inv_d: Vec<f64>,
}

impl Ldl {
    /// Solves `A x = rhs` (`None` entries are structural zeros); the result is `None` where it is
    /// structurally zero.
    pub fn solve(&self, rhs: &[Option<f64>]) -> Vec<Option<f64>> {
        let n = rhs.len();
        let (order, l) = (&self.order, &self.l);
        let mut y: Vec<Option<f64>> = Vec::with_capacity(n);
        for i in 0..n {
            let subs: Vec<f64> = (0..i).filter_map(|k| Some(l[i][k]? * y[k]?)).collect();
            y.push(sum_into(rhs[order[i]], &subs));
        }
        let mut v: Vec<Option<f64>> = vec![None; n];
        let mut x: Vec<Option<f64>> = vec![None; n];
        for i in (0..n).rev() {
            let subs: Vec<f64> = (i + 1..n).filter_map(|k| Some(l[k][i]? * v[k]?)).collect();
            v[i] = sum_into(y[i].map(|yi| yi * self.inv_d[i]), &subs);
            x[order[i]] = v[i];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_sparse_symmetric_system() {
        // A = [[4, 1, 0], [1, 3, 0], [0, 0, 2]]; the third unknown decouples.
        let nz = vec![vec![true], vec![true, true], vec![false, false, true]];
        let p = Pattern::new(nz);
        let a = vec![
            vec![Some(4.0)],
            vec![Some(1.0), Some(3.0)],
            vec![None, None, Some(2.0)],
        ];
        let ldl = p.factorise(&a);
        let x = ldl.solve(&[Some(1.0), Some(2.0), Some(4.0)]);
        let x: Vec<f64> = x.into_iter().map(|v| v.unwrap_or(0.0)).collect();
        // By Cramer's rule: det = 11, x0 = (3 − 2)/11, x1 = (8 − 1)/11, x2 = 2.
        assert!((x[0] - 1.0 / 11.0).abs() < 1e-15);
        assert!((x[1] - 7.0 / 11.0).abs() < 1e-15);
        assert!((x[2] - 2.0).abs() < 1e-15);
        // The decoupled unknown goes first (degree 0).
        assert_eq!(p.order(), &[2, 0, 1]);
    }

    #[test]
    fn a_two_by_two_system_is_solved_by_cramers_rule() {
        // A = [[4, 1], [1, 3]]: the residual of the solution vanishes, with and without A₁₀.
        let p = Pattern::new(vec![vec![true], vec![true, true]]);
        let a = vec![vec![Some(4.0)], vec![Some(1.0), Some(3.0)]];
        let f = p.factorise(&a);
        assert!(matches!(f, Factorisation::Cramer { .. }));
        let x = f.solve(&[Some(1.0), Some(2.0)]);
        let (x0, x1) = (x[0].unwrap(), x[1].unwrap());
        assert!((4.0 * x0 + x1 - 1.0).abs() < 1e-15 && (x0 + 3.0 * x1 - 2.0).abs() < 1e-15);
        // A structurally zero right-hand side entry and a diagonal matrix.
        let p = Pattern::new(vec![vec![true], vec![false, true]]);
        let f = p.factorise(&[vec![Some(2.0)], vec![None, Some(5.0)]]);
        assert_eq!(f.solve(&[None, Some(10.0)]), vec![None, Some(2.0)]);
    }
}
