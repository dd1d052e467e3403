//! Where the values of the solved system sit on the interpreter's tapes. The solve itself is
//! the emitter's: the same [`Plan`] (eliminated blocks, order, Cramer or LDLᵀ) and the same
//! routines, run in `f64` ([`F64`]), so the interpreter performs the generated code's
//! operations in its order.

use crate::emit::rust::solve::{combine, Plan, Solved, F64};
use crate::symbolic::poly::{Poly, Sym};

/// The positions of the solved system's polynomials on the system tape and of their
/// derivatives on the derivative tape.
#[derive(Clone, Debug)]
pub struct Layout {
    plan: Plan,
    /// `(i, j)` of the nonzeros of the solved matrix's lower triangle, with the tape positions
    /// of their nonzero parts (see `combine`).
    a_index: Vec<(usize, usize, Vec<Option<usize>>)>,
    /// The tape positions of the parts of the solved right-hand side's nonzero entries.
    c_index: Vec<Option<Vec<Option<usize>>>>,
    /// Where the back substitution's values start on the tape.
    back_start: usize,
    /// Per eliminated block and row: which entries of `A_k,kept` are nonzero, and `c_k`.
    back: Vec<Vec<(Vec<bool>, bool)>>,
    /// `(k, i, j)`: the nonzeros of `∂Â/∂q_k`, in the derivative tape's order.
    da_index: Vec<(usize, usize, usize)>,
    /// `(k, b, t, r)`: the nonzeros of `∂A_k,kept/∂q_k`, after those of `∂Â`.
    dba_index: Vec<(usize, usize, usize, usize)>,
}

/// The solved system at a state.
pub struct Values {
    /// The lower triangle of the solved matrix (`None` at structural zeros).
    pub a: Vec<Vec<Option<f64>>>,
    /// Its right-hand side.
    pub c: Vec<Option<f64>>,
    /// `1/μ` per eliminated block.
    pub inv_mu: Vec<f64>,
    /// `A_k,kept` per eliminated block and row.
    pub back_a: Vec<Vec<Vec<Option<f64>>>>,
    /// `c_k` per eliminated block and row.
    pub back_c: Vec<Vec<Option<f64>>>,
    /// `|q̇_i|²` per link.
    pub speeds: Vec<f64>,
}

/// The solution of the solved system at a state, and all of `w`.
pub struct Solution {
    /// The factorisation.
    pub factors: crate::emit::rust::solve::Factors<f64>,
    /// The solution in kept indices.
    pub x: Vec<Option<f64>>,
    /// All of `w`.
    pub w: Vec<Option<f64>>,
}

impl Layout {
    /// The layout of a plan's system; pushes the system's polynomials (in the emitter's order:
    /// the matrix, the right-hand side, then per block `μ` and its rows) onto `system` and
    /// their derivatives (`∂Â/∂q`, `∂A_k,kept/∂q`, then `∂ĉ/∂x`, `∂c_k/∂x` for `x` in `vars`) onto
    /// `derivs`.
    pub fn new<'m>(
        plan: Plan,
        sol: &Solved<'m>,
        qs: &[Sym],
        vars: &[Sym],
        system: &mut Vec<&'m Poly>,
        derivs: &mut Vec<Poly>,
    ) -> Layout {
        let n = sol.a.rows;
        let parts = |system: &mut Vec<&'m Poly>, ps: Vec<&'m Poly>| -> Vec<Option<usize>> {
            ps.into_iter()
                .map(|p| {
                    (!p.is_zero()).then(|| {
                        system.push(p);
                        system.len() - 1
                    })
                })
                .collect()
        };
        let mut a_index = Vec::new();
        for i in 0..n {
            for j in 0..=i {
                if !sol.a.at(i, j).is_zero() {
                    let ps = parts(system, sol.a_parts(i, j));
                    a_index.push((i, j, ps));
                }
            }
        }
        let c_index = (0..n)
            .map(|i| (!sol.c.at(i, 0).is_zero()).then(|| parts(system, sol.c_parts(i))))
            .collect();
        let back_start = system.len();
        let mut back = Vec::new();
        for (mu, rows, cs) in &sol.back {
            system.push(mu);
            let mut b = Vec::new();
            for (row, ct) in rows.iter().zip(cs) {
                system.extend(row.iter().copied());
                system.push(ct);
                b.push((row.iter().map(|p| !p.is_zero()).collect(), !ct.is_zero()));
            }
            back.push(b);
        }
        let mut da_index = Vec::new();
        for (k, &s) in qs.iter().enumerate() {
            for &(i, j, _) in &a_index {
                let d = sol.a.at(i, j).diff(s);
                if !d.is_zero() {
                    da_index.push((k, i, j));
                    derivs.push(d);
                }
            }
        }
        let mut dba_index = Vec::new();
        for (k, &s) in qs.iter().enumerate() {
            for (bi, (_, rows, _)) in sol.back.iter().enumerate() {
                for (t, row) in rows.iter().enumerate() {
                    for (r, p) in row.iter().enumerate() {
                        let d = p.diff(s);
                        if !d.is_zero() {
                            dba_index.push((k, bi, t, r));
                            derivs.push(d);
                        }
                    }
                }
            }
        }
        for &s in vars {
            // Total derivatives: through `ω` too, where the right-hand side is written in it.
            derivs.extend((0..n).map(|i| sol.c.at(i, 0).total_diff(s)));
            for (_, _, cs) in &sol.back {
                derivs.extend(cs.iter().map(|c| c.total_diff(s)));
            }
        }
        Layout {
            plan,
            a_index,
            c_index,
            back_start,
            back,
            da_index,
            dba_index,
        }
    }

    /// Size of the solved system.
    pub fn len(&self) -> usize {
        self.c_index.len()
    }

    /// Number of `c_k` rows of the eliminated blocks.
    fn back_rows(&self) -> usize {
        self.back.iter().map(Vec::len).sum()
    }

    /// The solved system from the system tape's values.
    pub fn values(&self, v: &[f64]) -> Values {
        let n = self.len();
        let entry = |parts: &[Option<usize>]| {
            let vals: Vec<Option<f64>> = parts.iter().map(|p| p.map(|k| v[k])).collect();
            combine(&mut F64, &vals)
        };
        let mut a: Vec<Vec<Option<f64>>> = (0..n).map(|i| vec![None; i + 1]).collect();
        for (i, j, parts) in &self.a_index {
            a[*i][*j] = entry(parts);
        }
        let c = self
            .c_index
            .iter()
            .map(|p| p.as_ref().and_then(|p| entry(p)))
            .collect();
        let mut k = self.back_start;
        let (mut inv_mu, mut back_a, mut back_c) = (Vec::new(), Vec::new(), Vec::new());
        for rows in &self.back {
            inv_mu.push(1.0 / v[k]);
            k += 1;
            let (mut ba, mut bc) = (Vec::new(), Vec::new());
            for (nz, cnz) in rows {
                ba.push(
                    nz.iter()
                        .enumerate()
                        .map(|(r, &z)| z.then_some(v[k + r]))
                        .collect(),
                );
                k += nz.len();
                bc.push(cnz.then_some(v[k]));
                k += 1;
            }
            back_a.push(ba);
            back_c.push(bc);
        }
        Values {
            a,
            c,
            inv_mu,
            back_a,
            back_c,
            speeds: v[k..].to_vec(),
        }
    }

    /// Factorises and solves the system as the generated code does, then substitutes back.
    pub fn solve(&self, s: &Values) -> Solution {
        let p = &self.plan;
        let factors = p.factorise(&mut F64, &s.a);
        let x = p.solve_first(&mut F64, &s.a, Some(&factors), &s.c, ("y", "w"));
        let w = p.back_substitute(&mut F64, &s.back_c, &s.back_a, &s.inv_mu, &x, "w");
        Solution { factors, x, w }
    }

    /// `∂w/∂x_v` for variable `v` (`nq` positions first, then the others), from the derivative
    /// tape's values `d`: `Â ∂x = ∂ĉ − (∂Â) x`, then the back substitution
    /// `∂w_k = (∂c_k − (∂A_kr) x − A_kr ∂x) / μ_k`.
    pub fn derivative(
        &self,
        s: &Values,
        sol: &Solution,
        d: &[f64],
        nq: usize,
        v: usize,
    ) -> Vec<Option<f64>> {
        let n = self.len();
        let x: Vec<f64> = sol.x.iter().map(|x| x.unwrap_or(0.0)).collect();
        let mut daw = vec![0.0; n];
        let mut dbw: Vec<Vec<f64>> = self.back.iter().map(|r| vec![0.0; r.len()]).collect();
        if v < nq {
            for (t, &(k, i, j)) in self.da_index.iter().enumerate() {
                if k == v {
                    daw[i] += d[t] * x[j];
                    if i != j {
                        daw[j] += d[t] * x[i];
                    }
                }
            }
            let o = self.da_index.len();
            for (t, &(k, bi, row, r)) in self.dba_index.iter().enumerate() {
                if k == v {
                    dbw[bi][row] += d[o + t] * x[r];
                }
            }
        }
        let base = self.da_index.len() + self.dba_index.len() + v * (n + self.back_rows());
        let rhs: Vec<Option<f64>> = (0..n).map(|i| Some(d[base + i] - daw[i])).collect();
        let dx = self.plan.solve(&mut F64, &sol.factors, &rhs, ("y", "w"));
        let mut k = base + n;
        let mut back_base = Vec::new();
        for rows in &dbw {
            back_base.push(
                rows.iter()
                    .enumerate()
                    .map(|(t, r)| Some(d[k + t] - r))
                    .collect(),
            );
            k += rows.len();
        }
        self.plan
            .back_substitute(&mut F64, &back_base, &s.back_a, &s.inv_mu, &dx, "w")
    }
}

#[cfg(test)]
mod tests {
    use super::{Layout, Plan};
    use crate::check::{self, Checked};
    use crate::interpret::{Interpreted, Tape};
    use crate::mechanics::{self, Mechanics};
    use crate::parse;
    use crate::symbolic::poly::{Poly, Sym};

    fn derive(src: &str) -> (Checked, Mechanics) {
        let model = parse::parse_model(src.parse().unwrap()).unwrap();
        let mut cx = Default::default();
        let checked = check::check(model, &mut cx).unwrap();
        let mech = mechanics::build(&checked, &mut cx).unwrap();
        (checked, mech)
    }

    /// A state on `TQ` from a small deterministic generator.
    fn state(mech: &Mechanics, seed: &mut u64) -> (Vec<f64>, Vec<f64>) {
        let mut next = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut q, mut qd) = (Vec::new(), Vec::new());
        for l in &mech.links {
            let v: Vec<f64> = l.q.iter().map(|_| next()).collect();
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let v: Vec<f64> = v.iter().map(|x| x / norm).collect();
            let r: Vec<f64> = l.q.iter().map(|_| 2.0 * next()).collect();
            let dot: f64 = r.iter().zip(&v).map(|(a, b)| a * b).sum();
            qd.extend(r.iter().zip(&v).map(|(a, b)| a - dot * b));
            q.extend(v);
        }
        (q, qd)
    }

    /// Evaluates a polynomial at a state.
    fn eval(mech: &Mechanics, p: &Poly, par: &[f64], q: &[f64], qd: &[f64], u: &[f64]) -> f64 {
        let offs: Vec<usize> = mech
            .links
            .iter()
            .scan(0, |acc, l| {
                let o = *acc;
                *acc += l.q.len();
                Some(o)
            })
            .collect();
        p.eval(&|s| match s {
            Sym::Param(i) => par[i as usize],
            Sym::Input(i) => u[i as usize],
            Sym::Q(l, k) => q[offs[l as usize] + k as usize],
            Sym::Qd(l, k) => qd[offs[l as usize] + k as usize],
            _ => f64::NAN,
        })
    }

    const M3: &str = r#"::furuta_core;
        /// Modified 3-DOF.
        pub model M3 {
            parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
            links { q1: S1, q2: S2 }
            masses { a: m1 at L1 * C * q1, b: m2 at L1 * C * q1 + L2 * q2 }
            gravity g;
            torques { u on q1 }
        }"#;

    /// Every S² block of a double spherical pendulum is `μ I`, but they are coupled: one is
    /// eliminated.
    const DSP: &str = r#"::furuta_core;
        /// Double spherical pendulum.
        pub model Dsp {
            parameters { m1: mass = 0.7, m2: mass = 0.4, l1: length = 0.9, l2: length = 0.6, g: real = 9.81 }
            links { q1: S2, q2: S2 }
            masses { a: m1 at l1 * q1, b: m2 at l1 * q1 + l2 * q2 }
            gravity g;
        }"#;

    /// The S² block of this pendulum is `m2 L2² (I + 3 e3 e3ᵀ)` before projection: not a multiple
    /// of the identity, so it is never eliminated.
    const ANISOTROPIC: &str = r#"::furuta_core;
        /// An anisotropic spherical link.
        pub model Aniso {
            parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
            links { q1: S1, q2: S2 }
            masses { a: m1 at L1 * C * q1, b: m2 at L1 * C * q1 + L2 * q2 + L2 * (e3^T * q2) * e3 }
            gravity g;
            torques { u on q1 }
        }"#;

    /// The planned solve, with and without the eliminated blocks, satisfies the full reduced
    /// system `A w = c` at random states, which a wrong elimination or back substitution would
    /// not; the model's own plan eliminates exactly where expected.
    #[test]
    fn the_planned_solve_satisfies_the_full_system() {
        let mut seed = 7;
        for (src, candidate, chosen) in [
            (M3, true, Some(true)),
            (DSP, true, None),
            (ANISOTROPIC, false, Some(false)),
        ] {
            let (checked, mech) = derive(src);
            let r = &mech.reduced;
            assert_eq!(r.elimination.is_some(), candidate, "{src}");
            let m = Interpreted::new(&checked, &mech);
            if let Some(chosen) = chosen {
                assert_eq!(m.layout.plan.eliminates(), chosen, "{src}");
            }
            let par = m.defaults();
            let u = vec![0.3; m.nu()];
            let plans = [Some(Plan::full(r)), Plan::eliminated(r)];
            for plan in plans.into_iter().flatten() {
                let sol = plan.system(r);
                let (mut system, mut derivs) = (Vec::new(), Vec::new());
                let layout = Layout::new(plan.clone(), &sol, &[], &[], &mut system, &mut derivs);
                let tape = Tape::new(&system);
                for _ in 0..20 {
                    let (q, qd) = state(&mech, &mut seed);
                    let v = m.eval(&tape, &par, &q, &qd, &[], &u);
                    let w: Vec<f64> = layout
                        .solve(&layout.values(&v))
                        .w
                        .iter()
                        .map(|x| x.unwrap_or(0.0))
                        .collect();
                    for i in 0..w.len() {
                        let lhs: f64 = (0..w.len())
                            .map(|j| eval(&mech, r.a.at(i, j), &par, &q, &qd, &u) * w[j])
                            .sum();
                        let rhs = eval(&mech, r.c.at(i, 0), &par, &q, &qd, &u);
                        assert!(
                            (lhs - rhs).abs() < 1e-12 * (1.0 + rhs.abs()),
                            "{src} {plan:?}: row {i}: {lhs} vs {rhs}"
                        );
                    }
                }
            }
        }
    }
}
