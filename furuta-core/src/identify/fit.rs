//! [`identify`]: the two stages, from names to estimates.

use nalgebra::{DMatrix, DVector, SVector};

use super::output::{levenberg_marquardt, Problem, Unknown};
use super::{
    base_parameters, combination, null_space, products, stacked, Estimate, Identified,
    IdentifyError, Options, Recording, Smoothing,
};
use crate::model::{Manifold, Model, Regressor};
use crate::scalar::WithScalar;

/// The parameters' roles: indices of the fitted ones, after the known values are set.
fn resolve<M, const NQ: usize, const NU: usize>(
    model: &M,
    options: &Options,
) -> Result<(M, Vec<usize>), IdentifyError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let names: Vec<String> = M::PARAMETERS.iter().map(|p| p.name.to_string()).collect();
    let index = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .ok_or_else(|| IdentifyError::UnknownParameter {
                name: n.to_string(),
                parameters: names.clone(),
            })
    };
    let mut m = model.clone();
    let mut known = Vec::new();
    for (n, v) in &options.known {
        let i = index(n)?;
        if known.contains(&i) {
            return Err(IdentifyError::Conflict(n.clone()));
        }
        if !v.is_finite() {
            return Err(IdentifyError::Data(format!(
                "the known value of {n} is not finite"
            )));
        }
        m.set_parameter(i, *v);
        known.push(i);
    }
    let fit = match &options.fit {
        Some(list) => {
            let mut out = Vec::new();
            for n in list {
                let i = index(n)?;
                if known.contains(&i) || out.contains(&i) {
                    return Err(IdentifyError::Conflict(n.clone()));
                }
                out.push(i);
            }
            out
        }
        None => (0..names.len()).filter(|i| !known.contains(i)).collect(),
    };
    if fit.is_empty() {
        return Err(IdentifyError::NothingToFit);
    }
    Ok((m, fit))
}

/// The smoothed state `(q, q̇, q̈)` at every sample.
type Smoothed<const NQ: usize> = Vec<(SVector<f64, NQ>, SVector<f64, NQ>, SVector<f64, NQ>)>;

/// Smooths the recording link by link: on S¹ the unwrapped angle (`q̇ = ω S q`,
/// `q̈ = α S q − ω² q`), on S² the ambient components (the point renormalised, the velocity
/// made tangent).
fn smooth<const NQ: usize, const NU: usize>(
    rec: &Recording<NQ, NU>,
    manifolds: &[Manifold],
    s: &Smoothing,
) -> Smoothed<NQ> {
    let n = rec.t.len();
    let mut out = vec![(SVector::zeros(), SVector::zeros(), SVector::zeros()); n];
    let mut off = 0;
    for m in manifolds {
        if *m == Manifold::S1 {
            let pts: Vec<(f64, f64)> = rec.q.iter().map(|q| (q[off], q[off + 1])).collect();
            let f = s.apply(&rec.t, &super::unwrap(&pts));
            for (k, [a, w, al]) in f.into_iter().enumerate() {
                let (c, si) = (a.cos(), a.sin());
                let o = &mut out[k];
                (o.0[off], o.0[off + 1]) = (c, si);
                (o.1[off], o.1[off + 1]) = (-si * w, c * w);
                (o.2[off], o.2[off + 1]) = (-si * al - c * w * w, c * al - si * w * w);
            }
            off += 2;
        } else {
            for i in 0..3 {
                let x: Vec<f64> = rec.q.iter().map(|q| q[off + i]).collect();
                for (k, [a, v, acc]) in s.apply(&rec.t, &x).into_iter().enumerate() {
                    (out[k].0[off + i], out[k].1[off + i], out[k].2[off + i]) = (a, v, acc);
                }
            }
            for o in &mut out {
                let o: &mut (SVector<f64, NQ>, SVector<f64, NQ>, SVector<f64, NQ>) = o;
                let p = o.0.fixed_rows::<3>(off).normalize();
                let v = o.1.fixed_rows::<3>(off) - p * p.dot(&o.1.fixed_rows::<3>(off));
                o.0.fixed_rows_mut::<3>(off).copy_from(&p);
                o.1.fixed_rows_mut::<3>(off).copy_from(&v);
            }
            off += 3;
        }
    }
    out
}

/// `∂π/∂θ` (products × fitted) at the parameters of `m`, from the exponents.
fn product_jacobian<M, const NQ: usize, const NU: usize>(m: &M, fit: &[usize]) -> DMatrix<f64>
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let p = |i: usize| m.parameter(i).unwrap_or(0.0);
    DMatrix::from_fn(M::EXPONENTS.len(), fit.len(), |k, j| {
        let e = M::EXPONENTS[k];
        match e.iter().find(|(i, _)| *i == fit[j]) {
            None => 0.0,
            Some(&(_, x)) => e
                .iter()
                .map(|&(i, y)| {
                    if i == fit[j] {
                        f64::from(x) * p(i).powi(y - 1)
                    } else {
                        p(i).powi(y)
                    }
                })
                .product(),
        }
    })
}

/// Stage one's data: the `R` factor of the regressor stacked over the interior samples, and
/// the number of rows.
fn regressor_r<M, const NQ: usize, const NU: usize>(
    m: &M,
    rec: &Recording<NQ, NU>,
    sm: &Smoothed<NQ>,
    half: usize,
) -> (DMatrix<f64>, usize)
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let n = rec.t.len();
    let states: Vec<_> = (half..n - half)
        .map(|k| (sm[k].0, sm[k].1, sm[k].2, rec.u[k]))
        .collect();
    let y = stacked(m, &states);
    let rows = y.nrows();
    let np = y.ncols();
    let r = if rows >= np {
        y.qr().r()
    } else {
        let mut r = DMatrix::zeros(np, np);
        r.view_mut((0, 0), (rows, np)).copy_from(&y);
        r
    };
    (r, rows)
}

/// Refuses a fit the data do not determine: the scale ambiguity, and combinations of the
/// products (and of the fitted parameters) in the null space of the data.
fn check_determined<M, const NQ: usize, const NU: usize>(
    m: &M,
    fit: &[usize],
    r: &DMatrix<f64>,
) -> Result<(), IdentifyError>
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let pi = products(m);
    let free: Vec<bool> = M::EXPONENTS
        .iter()
        .map(|e| e.iter().any(|(i, _)| fit.contains(i)))
        .collect();
    let fixed_effect: f64 = (0..pi.len())
        .filter(|&k| !free[k])
        .map(|k| (r.column(k) * pi[k]).norm())
        .sum();
    if fixed_effect == 0.0 {
        return Err(IdentifyError::Scale);
    }
    let d = product_jacobian(m, fit);
    let j = r * &d;
    let norms: Vec<f64> = j.column_iter().map(|c| c.norm()).collect();
    let mut names = Vec::new();
    for (c, &nm) in norms.iter().enumerate() {
        if nm == 0.0 {
            names.push(format!(
                "{} (it does not enter the recorded motion)",
                M::PARAMETERS[fit[c]].name
            ));
        }
    }
    if !names.is_empty() {
        return Err(IdentifyError::Undetermined(names));
    }
    let scaled = DMatrix::from_fn(j.nrows(), j.ncols(), |a, b| j[(a, b)] / norms[b]);
    for v in null_space(&scaled, 1e-7) {
        let w: Vec<f64> = (0..v.len()).map(|b| v[b] / norms[b]).collect();
        names.push(direction(&w, fit, M::PARAMETERS));
    }
    if names.is_empty() {
        Ok(())
    } else {
        Err(IdentifyError::Undetermined(names))
    }
}

/// An undetermined direction of the fitted parameters, named by the parameters it moves and
/// the product combination it leaves unchanged.
fn direction(w: &[f64], fit: &[usize], params: &[crate::ParameterInfo]) -> String {
    let top = w.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let terms: Vec<(usize, f64)> = w
        .iter()
        .enumerate()
        .filter(|(_, x)| x.abs() > 1e-6 * top)
        .map(|(j, x)| (j, x / top))
        .collect();
    let names: Vec<&str> = fit.iter().map(|&i| params[i].name).collect();
    let moved: Vec<&str> = terms.iter().map(|&(j, _)| names[j]).collect();
    format!(
        "{} (moving the parameters along {} leaves the recorded equations unchanged)",
        moved.join(" against "),
        combination(&terms, &names)
    )
}

/// Gauss–Newton on `‖R π(θ)‖²` from the model's values; returns the model at the minimum.
fn stage_one<M, const NQ: usize, const NU: usize>(m: &M, fit: &[usize], r: &DMatrix<f64>) -> M
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let mut m = m.clone();
    for _ in 0..50 {
        let pi = DVector::from_vec(products(&m));
        let res = r * &pi;
        let j = r * product_jacobian(&m, fit);
        let Ok(step) = j.clone().svd(true, true).solve(&(-&res), 1e-12) else {
            break;
        };
        let mut small = true;
        for (c, &i) in fit.iter().enumerate() {
            let v = m.parameter(i).unwrap_or(0.0);
            small &= step[c].abs() <= 1e-12 * v.abs().max(1e-300);
            m.set_parameter(i, v + step[c]);
        }
        if small {
            break;
        }
    }
    m
}

/// Condition number of `j` with its columns scaled to unit norm.
fn condition(j: &DMatrix<f64>) -> f64 {
    let scaled = DMatrix::from_fn(j.nrows(), j.ncols(), |a, b| {
        let n = j.column(b).norm();
        if n > 0.0 {
            j[(a, b)] / n
        } else {
            0.0
        }
    });
    let s = scaled.singular_values();
    s.max() / s.min()
}

/// Standard errors of least squares: `σ² (JᵀJ)⁻¹` with `σ² = ‖r‖² / (m − n)`.
fn standard_errors(j: &DMatrix<f64>, r: &DVector<f64>) -> Vec<f64> {
    let (m, n) = (j.nrows(), j.ncols());
    let dof = m.saturating_sub(n).max(1) as f64;
    let s2 = r.norm_squared() / dof;
    match (j.transpose() * j).try_inverse() {
        Some(c) => (0..n).map(|i| (s2 * c[(i, i)]).max(0.0).sqrt()).collect(),
        None => vec![f64::INFINITY; n],
    }
}

/// The unknowns of stage two and their starting values.
fn unknowns<M, const NQ: usize, const NU: usize>(
    m: &M,
    fit: &[usize],
    sm: &Smoothed<NQ>,
) -> (Vec<Unknown>, Vec<f64>)
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut u: Vec<Unknown> = fit.iter().map(|&i| Unknown::Param(i)).collect();
    let mut x: Vec<f64> = fit.iter().map(|&i| m.parameter(i).unwrap_or(0.0)).collect();
    let mut off = 0;
    for (l, man) in M::MANIFOLDS.iter().enumerate() {
        if *man == Manifold::S1 {
            let (q, qd) = (&sm[0].0, &sm[0].1);
            u.extend([Unknown::Angle(l), Unknown::Rate(l), Unknown::Offset(l)]);
            x.extend([0.0, q[off] * qd[off + 1] - q[off + 1] * qd[off], 0.0]);
            off += 2;
        } else {
            off += 3;
        }
    }
    (u, x)
}

/// Drops each offset whose sensitivity is that of its link's initial angle (a link whose
/// motion is invariant under turning it, such as an arm about the vertical axis).
fn drop_collinear_offsets(j: &DMatrix<f64>, u: &mut Vec<Unknown>, x: &mut Vec<f64>) {
    let col = |k: usize| j.column(k).into_owned();
    let mut keep = vec![true; u.len()];
    for (k, uk) in u.iter().enumerate() {
        if let Unknown::Offset(l) = *uk {
            let a = u.iter().position(|v| *v == Unknown::Angle(l)).unwrap_or(k);
            let (ca, co) = (col(a), col(k));
            let cos = ca.dot(&co).abs() / (ca.norm() * co.norm()).max(f64::MIN_POSITIVE);
            if cos > 1.0 - 1e-9 {
                keep[k] = false;
            }
        }
    }
    let mut it = keep.iter();
    u.retain(|_| *it.next().unwrap_or(&true));
    let mut it = keep.iter();
    x.retain(|_| *it.next().unwrap_or(&true));
}

/// Fits the free parameters of `model` to the recording (see the [module](super) docs).
///
/// # Errors
/// Unknown or repeated names, nothing to fit, an unusable recording (lengths, non-finite
/// values, time going backwards, points off the manifold, fewer samples than the smoothing
/// window), the scale ambiguity, and combinations the recording does not determine, named.
pub fn identify<M, const NQ: usize, const NU: usize>(
    model: &M,
    rec: &Recording<NQ, NU>,
    options: &Options,
) -> Result<Identified<M>, IdentifyError>
where
    M: Regressor<NQ, NU> + WithScalar<NQ, NU>,
{
    rec.check(M::MANIFOLDS)?;
    options
        .smoothing
        .check(rec.t.len())
        .map_err(IdentifyError::Data)?;
    let (m0, fit) = resolve(model, options)?;
    let sm = smooth(rec, M::MANIFOLDS, &options.smoothing);
    let half = options.smoothing.window / 2;
    let (r, rows) = regressor_r(&m0, rec, &sm, half);
    check_determined(&m0, &fit, &r)?;
    let m1 = stage_one(&m0, &fit, &r);
    let res1 = &r * DVector::from_vec(products(&m1));
    let rms_equation = res1.norm() / (rows as f64).sqrt();
    let stage_one: Vec<f64> = fit
        .iter()
        .map(|&i| m1.parameter(i).unwrap_or(0.0))
        .collect();
    let (model_out, j, resid, iterations) = if options.refine {
        refine(&m1, &fit, rec, &sm, options)
    } else {
        let j = &r * product_jacobian(&m1, &fit);
        (m1, j, res1, 0)
    };
    Ok(finish(
        model_out,
        &fit,
        stage_one,
        (&j, &resid),
        iterations,
        rms_equation,
    ))
}

/// Stage two; returns the model, the Jacobian and residual of the fitted parameters'
/// problem, and the iterations.
fn refine<M, const NQ: usize, const NU: usize>(
    m1: &M,
    fit: &[usize],
    rec: &Recording<NQ, NU>,
    sm: &Smoothed<NQ>,
    options: &Options,
) -> (M, DMatrix<f64>, DVector<f64>, usize)
where
    M: Regressor<NQ, NU> + WithScalar<NQ, NU>,
{
    let dt = rec.t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let substeps = ((dt / options.max_step).ceil() as usize).max(1);
    let (mut u, mut x) = unknowns(m1, fit, sm);
    let mut p = Problem {
        t: &rec.t,
        q: &rec.q,
        u: &rec.u,
        manifolds: M::MANIFOLDS,
        q0: sm[0].0,
        qd0: sm[0].1,
        substeps,
        unknowns: u.clone(),
    };
    let (_, j0) = p.jacobian(m1, &x);
    drop_collinear_offsets(&j0, &mut u, &mut x);
    p.unknowns = u;
    let sol = levenberg_marquardt(&p, m1, &x, options.max_iterations);
    let mut m = m1.clone();
    for (c, &i) in fit.iter().enumerate() {
        m.set_parameter(i, sol.x[c]);
    }
    (m, sol.jacobian, sol.residual, sol.iterations)
}

/// Estimates, standard errors, condition number and base parameters of the final stage.
fn finish<M, const NQ: usize, const NU: usize>(
    m: M,
    fit: &[usize],
    stage_one: Vec<f64>,
    (j, r): (&DMatrix<f64>, &DVector<f64>),
    iterations: usize,
    rms_equation: f64,
) -> Identified<M>
where
    M: Regressor<NQ, NU> + Model<NQ, NU, Scalar = f64>,
{
    let se = standard_errors(j, r);
    let estimates = fit
        .iter()
        .enumerate()
        .map(|(c, &i)| Estimate {
            name: M::PARAMETERS[i].name.to_string(),
            value: m.parameter(i).unwrap_or(0.0),
            std_error: se[c],
            stage_one: stage_one[c],
        })
        .collect();
    let basis = base_parameters(&m);
    let pi = products(&m);
    let base = basis
        .parameters(M::PRODUCTS)
        .into_iter()
        .map(|b| {
            let v = b.value(&pi);
            (b, v)
        })
        .collect();
    Identified {
        model: m,
        estimates,
        condition: condition(j),
        base,
        rms: r.norm() / (r.len() as f64).sqrt(),
        rms_equation,
        unidentifiable: basis
            .dependent
            .iter()
            .map(|&k| M::PRODUCTS[k].to_string())
            .collect(),
        iterations,
    }
}
