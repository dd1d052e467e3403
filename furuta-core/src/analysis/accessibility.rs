//! Nonlinear accessibility: Lie brackets of the drift and input vector fields, exactly, from
//! truncated Taylor arithmetic run through the generated dynamics.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, SVector};

use super::jet::{monomials, Jet, Table, CAP};
use super::{AnalysisError, Chart};
use crate::{Model, WithScalar};

/// The deepest bracket ever computed.
pub const MAX_DEPTH: usize = 6;

/// The deepest bracket computed for a state of dimension `dim` (`2 · dim Q`): a bracket of
/// depth `k` at a point needs the vector fields' Taylor expansions to order `k`, and a Taylor
/// polynomial holds at most 462 monomials (6 variables to order 5, 4 to order 7), capped at
/// [`MAX_DEPTH`].
#[must_use]
pub fn max_depth(dim: usize) -> usize {
    (0..=MAX_DEPTH)
        .take_while(|&k| monomials(dim, k) <= CAP)
        .last()
        .unwrap_or(0)
}

/// One Lie bracket, evaluated at the point.
#[derive(Clone, Debug, PartialEq)]
pub struct Bracket {
    /// The bracket, right-normed, e.g. `[f,[g1,[f,g1]]]` (`f` the drift, `g1…` the inputs).
    pub word: String,
    /// Its depth (number of brackets).
    pub depth: usize,
    /// Its value at the point in the local coordinates `x = (ξ, ξ̇)` (components below
    /// round-off set to zero).
    pub value: DVector<f64>,
}

/// The accessibility rank at a state: the dimension of the span of the input vector fields
/// `g_j`, the drift `f` and their iterated Lie brackets `[X, Y] = (∂Y/∂x) X − (∂X/∂x) Y` up to
/// a depth, in the local coordinates `x = (ξ, ξ̇)` of the chart centred at the state.
///
/// Full rank (`2 · dim`) is the Lie algebra rank condition: the system is locally accessible
/// there (the reachable sets have nonempty interior). It does **not** imply small-time local
/// controllability; see `docs/analysis.md`.
#[derive(Clone, Debug, PartialEq)]
pub struct Accessibility {
    /// Names of the local coordinates `ξ`.
    pub coords: Vec<String>,
    /// The state dimension `2 · dim`.
    pub dim: usize,
    /// The depth the brackets were computed to.
    pub depth: usize,
    /// The rank of the span of all brackets up to `depth`.
    pub rank: usize,
    /// `rank_by_depth[k]`: the rank using brackets of depth `≤ k`.
    pub rank_by_depth: Vec<usize>,
    /// Relative tolerance on the singular values of the (column-normalised) bracket matrix.
    pub tolerance: f64,
    /// Every bracket computed, by depth.
    pub brackets: Vec<Bracket>,
    /// `rank == dim`.
    pub accessible: bool,
}

/// A truncated multivariate Taylor polynomial: monomial exponents → coefficient.
type Poly = BTreeMap<Vec<u8>, f64>;

/// A vector field's Taylor expansion at the point, and a bound on the size of the terms that
/// were summed into each coefficient (for telling round-off from a value).
#[derive(Clone)]
struct Expansion {
    comps: Vec<Poly>,
    mag: Vec<Poly>,
    order: usize,
}

fn degree(e: &[u8]) -> usize {
    e.iter().map(|&x| x as usize).sum()
}

fn add_to(p: &mut Poly, e: Vec<u8>, c: f64) {
    if c != 0.0 {
        *p.entry(e).or_insert(0.0) += c;
    }
}

fn deriv(p: &Poly, j: usize) -> Poly {
    let mut out = Poly::new();
    for (e, &c) in p {
        if e[j] > 0 {
            let mut f = e.clone();
            f[j] -= 1;
            add_to(&mut out, f, c * f64::from(e[j]));
        }
    }
    out
}

fn mul_into(out: &mut Poly, a: &Poly, b: &Poly, order: usize, sign: f64) {
    for (ea, &ca) in a {
        let da = degree(ea);
        for (eb, &cb) in b {
            if da + degree(eb) > order {
                continue;
            }
            let e: Vec<u8> = ea.iter().zip(eb).map(|(x, y)| x + y).collect();
            add_to(out, e, sign * ca * cb);
        }
    }
}

fn abs(p: &Poly) -> Poly {
    p.iter().map(|(e, c)| (e.clone(), c.abs())).collect()
}

/// `[X, Y] = (∂Y/∂x) X − (∂X/∂x) Y`, valid to one order less than its arguments.
fn bracket(x: &Expansion, y: &Expansion) -> Expansion {
    let n = x.comps.len();
    let order = x.order.min(y.order).saturating_sub(1);
    let trunc = |p: &Poly| -> Poly {
        p.iter()
            .filter(|(e, _)| degree(e) <= order)
            .map(|(e, c)| (e.clone(), *c))
            .collect()
    };
    let (xc, yc): (Vec<Poly>, Vec<Poly>) = (
        x.comps.iter().map(trunc).collect(),
        y.comps.iter().map(trunc).collect(),
    );
    let (xa, ya): (Vec<Poly>, Vec<Poly>) =
        (xc.iter().map(abs).collect(), yc.iter().map(abs).collect());
    let (xm, ym): (Vec<Poly>, Vec<Poly>) = (
        x.mag.iter().map(trunc).collect(),
        y.mag.iter().map(trunc).collect(),
    );
    let mut comps = vec![Poly::new(); n];
    let mut mag = vec![Poly::new(); n];
    for i in 0..n {
        for j in 0..n {
            if !xc[j].is_empty() {
                let dy = deriv(&y.comps[i], j);
                if !dy.is_empty() {
                    mul_into(&mut comps[i], &dy, &xc[j], order, 1.0);
                    mul_into(&mut mag[i], &abs(&dy), &xm[j], order, 1.0);
                }
                let dym = deriv(&y.mag[i], j);
                mul_into(&mut mag[i], &dym, &xa[j], order, 1.0);
            }
            if !yc[j].is_empty() {
                let dx = deriv(&x.comps[i], j);
                if !dx.is_empty() {
                    mul_into(&mut comps[i], &dx, &yc[j], order, -1.0);
                    mul_into(&mut mag[i], &abs(&dx), &ym[j], order, 1.0);
                }
                let dxm = deriv(&x.mag[i], j);
                mul_into(&mut mag[i], &dxm, &ya[j], order, 1.0);
            }
        }
        comps[i].retain(|_, c| *c != 0.0);
    }
    Expansion { comps, mag, order }
}

fn value(p: &Poly, n: usize) -> f64 {
    p.get(&vec![0u8; n]).copied().unwrap_or(0.0)
}

/// The local field `x ↦ (ξ̇, ξ̈)` at `x0 + h` as Taylor polynomials in `h` (to the table's
/// order), with input `e_j` (or zero): one run of the generated dynamics in truncated Taylor
/// arithmetic, `ξ̈ = Tᵀ f(q(ξ), q̇(ξ, ξ̇), u)`. Jets are large: callers run it on a thread with
/// a large stack.
fn taylor_field<M, const NQ: usize, const NU: usize>(
    params: &[f64],
    chart: &Chart<NQ>,
    x0: &DVector<f64>,
    table: &'static Table,
    input: Option<usize>,
) -> Vec<Poly>
where
    M: WithScalar<NQ, NU>,
{
    let d = chart.dim();
    let n = 2 * d;
    let t = chart.tangent_matrix();
    let mut md = M::With::<Jet>::default();
    for (i, &v) in params.iter().enumerate() {
        md.set_parameter(i, Jet::constant(v));
    }
    let x: Vec<Jet> = (0..n).map(|k| Jet::variable(table, x0[k], k)).collect();
    let (qj, qdj) = chart.from_local_in(&x[..d], &x[d..]);
    let u = SVector::<Jet, NU>::from_fn(|i, _| Jet::constant(f64::from(Some(i) == input)));
    let qdd = md.forward_dynamics(&qj, &qdj, &u);
    let mut out: Vec<Jet> = x[d..].to_vec();
    for r in 0..d {
        let mut s = Jet::constant(0.0);
        for k in 0..NQ {
            if t[(k, r)] != 0.0 {
                s += qdd[k] * Jet::constant(t[(k, r)]);
            }
        }
        out.push(s);
    }
    out.iter()
        .map(|j| {
            let mut p = Poly::new();
            for (i, e) in table.exps.iter().enumerate() {
                add_to(&mut p, e.clone(), j.coefficient(i));
            }
            p
        })
        .collect()
}

/// The accessibility rank at `(q, q̇)` with brackets up to `depth` (at most [`max_depth`]);
/// see [`Accessibility`]. The drift is the dynamics with zero input.
///
/// ```
/// use furuta_core::analysis::{accessibility, Equilibrium};
/// furuta_core::pendulum! {
///     /// A torqued planar pendulum.
///     pub model Driven {
///         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
///         links { q: S1 }
///         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
///         gravity g;
///         torques { u on q }
///     }
/// }
/// let p = Driven::default();
/// let eq = Equilibrium::hanging(&p).unwrap();
/// let acc = accessibility(&p, &eq.q, &Default::default(), 1).unwrap();
/// assert_eq!(acc.rank_by_depth, [1, 2]); // g, then [f, g]
/// assert!(acc.accessible);
/// ```
///
/// # Errors
/// When `depth > max_depth(2 · dim)` or the state is invalid (as [`Chart::to_local`]).
pub fn accessibility<M, const NQ: usize, const NU: usize>(
    model: &M,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    depth: usize,
) -> Result<Accessibility, AnalysisError>
where
    M: WithScalar<NQ, NU>,
{
    let chart = Chart::new(M::MANIFOLDS, q)?;
    let x0 = chart.to_local(q, qd)?;
    let d = chart.dim();
    let n = 2 * d;
    let max = max_depth(n);
    if depth > max {
        return Err(AnalysisError::DepthTooLarge { depth, max });
    }
    let table = Table::get(n, depth).ok_or(AnalysisError::DepthTooLarge { depth, max })?;
    let params: Vec<f64> = (0..M::PARAMETERS.len())
        .map(|i| model.parameter(i).unwrap_or(0.0))
        .collect();
    let (drift, with_inputs) = std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(1 << 29)
            .spawn_scoped(s, || {
                let f0 = taylor_field::<M, NQ, NU>(&params, &chart, &x0, table, None);
                let fu: Vec<Vec<Poly>> = (0..NU)
                    .map(|j| taylor_field::<M, NQ, NU>(&params, &chart, &x0, table, Some(j)))
                    .collect();
                (f0, fu)
            })
            .map_err(|_| AnalysisError::NoConvergence("starting the bracket computation"))?
            .join()
            .map_err(|_| AnalysisError::NoConvergence("the bracket computation"))
    })?;
    let (f, gens) = expansions(drift, &with_inputs, depth);
    let letters: Vec<(String, &Expansion)> = std::iter::once(("f".to_string(), &f))
        .chain(
            gens.iter()
                .enumerate()
                .map(|(j, g)| (format!("g{}", j + 1), g)),
        )
        .collect();
    let brackets = all_brackets(&letters, depth, n);
    let tolerance = 1e-9;
    let rank_by_depth: Vec<usize> = (0..=depth)
        .map(|k| rank_upto(&brackets, k, tolerance))
        .collect();
    let rank = rank_by_depth[depth];
    Ok(Accessibility {
        coords: chart.coords().to_vec(),
        dim: n,
        depth,
        rank,
        rank_by_depth,
        tolerance,
        brackets,
        accessible: rank == n,
    })
}

/// The drift `f = f(·, 0)` and the input fields `g_j = f(·, e_j) − f(·, 0)` (the dynamics are
/// affine in `u`) as expansions, with the sizes of the terms that were summed into each
/// coefficient, which bound the round-off of the difference.
fn expansions(
    drift: Vec<Poly>,
    with_inputs: &[Vec<Poly>],
    depth: usize,
) -> (Expansion, Vec<Expansion>) {
    let n = drift.len();
    let mut gens = Vec::with_capacity(with_inputs.len());
    for fu in with_inputs {
        let mut g = vec![Poly::new(); n];
        let mut m = vec![Poly::new(); n];
        for i in 0..n {
            for (e, &c) in &fu[i] {
                add_to(&mut g[i], e.clone(), c);
                add_to(&mut m[i], e.clone(), c.abs());
            }
            for (e, &c) in &drift[i] {
                add_to(&mut g[i], e.clone(), -c);
                add_to(&mut m[i], e.clone(), c.abs());
            }
            g[i].retain(|_, c| *c != 0.0);
        }
        raise_to_floor(&g, &mut m, depth);
        gens.push(Expansion {
            comps: g,
            mag: m,
            order: depth,
        });
    }
    let mut drift_mag = drift.iter().map(abs).collect::<Vec<_>>();
    raise_to_floor(&drift, &mut drift_mag, depth);
    let f = Expansion {
        comps: drift,
        mag: drift_mag,
        order: depth,
    };
    (f, gens)
}

/// The round-off floor of each coefficient: the largest coefficient of its degree in the field.
fn raise_to_floor(comps: &[Poly], mag: &mut [Poly], depth: usize) {
    let mut top = vec![0.0f64; depth + 1];
    for (p, m) in comps.iter().zip(mag.iter()) {
        for (e, c) in p.iter().chain(m.iter()) {
            let k = degree(e);
            top[k] = top[k].max(c.abs());
        }
    }
    for m in mag.iter_mut() {
        for (e, c) in m.iter_mut() {
            *c = c.max(top[degree(e)]);
        }
    }
    for (p, m) in comps.iter().zip(mag.iter_mut()) {
        for e in p.keys() {
            m.entry(e.clone()).or_insert(top[degree(e)]);
        }
    }
}

/// Every right-normed bracket of the letters up to `depth`, evaluated at the point (a value at
/// the round-off of its terms is zero).
fn all_brackets(letters: &[(String, &Expansion)], depth: usize, n: usize) -> Vec<Bracket> {
    let clean = |jet: &Expansion| -> DVector<f64> {
        DVector::from_fn(n, |i, _| {
            let v = value(&jet.comps[i], n);
            if v.abs() <= 1e3 * f64::EPSILON * value(&jet.mag[i], n) {
                0.0
            } else {
                v
            }
        })
    };
    let mut brackets = Vec::new();
    let mut level: Vec<(String, Expansion)> = letters
        .iter()
        .map(|(w, j)| (w.clone(), (*j).clone()))
        .collect();
    for k in 0..=depth {
        for (w, j) in &level {
            brackets.push(Bracket {
                word: w.clone(),
                depth: k,
                value: clean(j),
            });
        }
        if k == depth {
            break;
        }
        let mut next = Vec::new();
        for (lx, (wx, jx)) in letters.iter().enumerate() {
            for (wy, jy) in &level {
                // [X, X] = 0 and [X, Y] = −[Y, X] for letters; a zero field brackets to zero.
                let ly = letters.iter().position(|(w, _)| w == wy);
                if ly.is_some_and(|ly| ly <= lx) || jy.comps.iter().all(Poly::is_empty) {
                    continue;
                }
                next.push((format!("[{wx},{wy}]"), bracket(jx, jy)));
            }
        }
        level = next;
    }
    brackets
}

/// The rank of the brackets up to depth `k`: normalised columns, singular values above
/// `tolerance` times the largest.
fn rank_upto(brackets: &[Bracket], k: usize, tolerance: f64) -> usize {
    let cols: Vec<DVector<f64>> = brackets
        .iter()
        .filter(|b| b.depth <= k)
        .filter_map(|b| {
            let nv = b.value.norm();
            (nv > 0.0).then(|| &b.value / nv)
        })
        .collect();
    if cols.is_empty() {
        return 0;
    }
    let m = DMatrix::from_columns(&cols);
    let sv = m.singular_values();
    let smax = sv.max();
    sv.iter().filter(|&&s| s > tolerance * smax).count()
}

impl Accessibility {
    /// The brackets of depth `k`.
    pub fn at_depth(&self, k: usize) -> impl Iterator<Item = &Bracket> {
        self.brackets.iter().filter(move |b| b.depth == k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::HyperHyperDual64 as H;

    crate::pendulum! {
        /// A spherical pendulum on a turning arm (the 3-DOF modified Furuta pendulum).
        pub model Arm3 {
            parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
            links { q1: S1, q2: S2 }
            masses { arm_tip: m1 at L1 * C * q1, bob: m2 at L1 * C * q1 + L2 * q2 }
            gravity g;
            torques { u on q1 }
        }
    }

    /// Third-order Taylor coefficients of the local field from the jets against hyper-hyper-dual
    /// numbers (num-dual) of the same composed map, at states off equilibrium.
    #[test]
    fn taylor_coefficients_match_hyper_dual_numbers() {
        let m = Arm3::new();
        let params: Vec<f64> = (0..5).map(|i| m.parameter(i).unwrap()).collect();
        let mh = m.with_scalar::<H>();
        let (a, b) = (0.7f64, 0.4f64);
        let q = SVector::<f64, 5>::new(a.cos(), a.sin(), b.sin() * 0.6, b.sin() * 0.8, b.cos());
        let w = nalgebra::Vector3::new(0.3, -1.1, 0.5);
        let q2 = nalgebra::Vector3::new(q[2], q[3], q[4]);
        let v2 = w.cross(&q2);
        let qd = SVector::<f64, 5>::new(-a.sin() * 1.3, a.cos() * 1.3, v2.x, v2.y, v2.z);
        // A chart centred elsewhere, so that ξ ≠ 0 too.
        let base = SVector::<f64, 5>::new(1.0, 0.0, 0.0, 0.0, 1.0);
        let chart = Chart::new(&[crate::Manifold::S1, crate::Manifold::S2], &base).unwrap();
        let x0 = chart.to_local(&q, &qd).unwrap();
        let n = 6;
        let table = Table::get(n, 3).unwrap();
        let polys = std::thread::scope(|s| {
            std::thread::Builder::new()
                .stack_size(1 << 29)
                .spawn_scoped(s, || {
                    taylor_field::<Arm3, 5, 1>(&params, &chart, &x0, table, Some(0))
                })
                .unwrap()
                .join()
                .unwrap()
        });
        let t = chart.tangent_matrix();
        for i in 0..n {
            for j in i..n {
                for k in j..n {
                    let x: Vec<H> = (0..n)
                        .map(|r| {
                            let one = |c: usize| f64::from(c == r);
                            H::new(x0[r], one(i), one(j), one(k), 0.0, 0.0, 0.0, 0.0)
                        })
                        .collect();
                    let (qh, qdh) = chart.from_local_in(&x[..3], &x[3..]);
                    let qdd = mh.forward_dynamics(&qh, &qdh, &SVector::<H, 1>::new(H::from(1.0)));
                    let mut e = vec![0u8; n];
                    e[i] += 1;
                    e[j] += 1;
                    e[k] += 1;
                    let fact: f64 = e
                        .iter()
                        .map(|&c| (1..=c).map(f64::from).product::<f64>())
                        .product();
                    for r in 0..3 {
                        let mut acc = H::from(0.0);
                        for c in 0..5 {
                            acc += qdd[c] * t[(c, r)];
                        }
                        let want = acc.eps1eps2eps3 / fact;
                        let got = polys[3 + r].get(&e).copied().unwrap_or(0.0);
                        assert!(
                            (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                            "d³ξ̈{r}/dx{i}dx{j}dx{k}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}
