//! Stage two: output-error refinement. The model is simulated from the recording's initial state
//! with its inputs (held constant between samples), and the angle error is minimised by
//! Levenberg–Marquardt; the sensitivities are exact, from forward-mode dual numbers carried
//! through the integrator.

use nalgebra::{DMatrix, DVector, RealField, SVector, U1};
use num_dual::{Derivative, DualSVec64};

use crate::model::{Manifold, Model};
use crate::scalar::WithScalar;

/// Directions differentiated in one pass of the simulation.
const LANES: usize = 8;
type D8 = DualSVec64<LANES>;

/// An unknown of stage two.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Unknown {
    /// A model parameter, by index.
    Param(usize),
    /// The initial angle of an S¹ link, as an offset from the smoothed one.
    Angle(usize),
    /// The initial rate `ω` of an S¹ link.
    Rate(usize),
    /// A constant offset of an S¹ link's measured angle (an encoder's zero).
    Offset(usize),
}

/// The recording as stage two reads it.
pub(crate) struct Problem<'a, const NQ: usize, const NU: usize> {
    pub t: &'a [f64],
    pub q: &'a [SVector<f64, NQ>],
    pub u: &'a [SVector<f64, NU>],
    pub manifolds: &'static [Manifold],
    /// The smoothed initial state.
    pub q0: SVector<f64, NQ>,
    pub qd0: SVector<f64, NQ>,
    /// RK4 steps per sample interval.
    pub substeps: usize,
    pub unknowns: Vec<Unknown>,
}

/// Each link's offset in the ambient vector and its size.
fn layout(manifolds: &[Manifold]) -> Vec<(usize, usize)> {
    let mut off = 0;
    manifolds
        .iter()
        .map(|m| {
            let d = if *m == Manifold::S1 { 2 } else { 3 };
            off += d;
            (off - d, d)
        })
        .collect()
}

/// Renormalises every link and removes the normal part of its velocity.
fn project<S: RealField + Copy, const NQ: usize>(
    lay: &[(usize, usize)],
    q: &mut SVector<S, NQ>,
    qd: &mut SVector<S, NQ>,
) {
    for &(o, d) in lay {
        let n = q.rows(o, d).norm();
        let qi = q.rows(o, d) / n;
        q.rows_mut(o, d).copy_from(&qi);
        let vn = qi.dot(&qd.rows(o, d));
        let v = qd.rows(o, d) - qi * vn;
        qd.rows_mut(o, d).copy_from(&v);
    }
}

impl<const NQ: usize, const NU: usize> Problem<'_, NQ, NU> {
    /// Number of residuals: one per S¹ link and three per S² link, at every sample.
    pub fn residuals(&self) -> usize {
        let per: usize = self
            .manifolds
            .iter()
            .map(|m| if *m == Manifold::S1 { 1 } else { 3 })
            .sum();
        per * self.t.len()
    }

    /// The residuals of the model `m` with the unknowns' values `x` (scalars of the model's
    /// type): simulated minus measured angle on S¹ links (wrapped), ambient difference on S².
    fn run<S, M>(&self, m: &M, x: &[S], out: &mut Vec<S>)
    where
        S: RealField + Copy,
        M: Model<NQ, NU, Scalar = S>,
    {
        let lay = layout(self.manifolds);
        let c = |v: f64| nalgebra::convert::<f64, S>(v);
        let mut q = self.q0.map(c);
        let mut qd = self.qd0.map(c);
        let mut offsets = vec![S::zero(); lay.len()];
        for (u, &xv) in self.unknowns.iter().zip(x) {
            match *u {
                Unknown::Angle(l) => {
                    let (o, _) = lay[l];
                    let a = q[o + 1].atan2(q[o]) + xv;
                    q[o] = a.cos();
                    q[o + 1] = a.sin();
                }
                Unknown::Offset(l) => offsets[l] = xv,
                _ => {}
            }
        }
        for (u, &xv) in self.unknowns.iter().zip(x) {
            if let Unknown::Rate(l) = *u {
                let (o, _) = lay[l];
                qd[o] = -q[o + 1] * xv;
                qd[o + 1] = q[o] * xv;
            }
        }
        out.clear();
        let n = self.t.len();
        for k in 0..n {
            self.compare(&lay, &q, &offsets, k, out);
            if k + 1 == n {
                break;
            }
            let u = self.u[k].map(c);
            let h = c((self.t[k + 1] - self.t[k]) / self.substeps as f64);
            for _ in 0..self.substeps {
                rk4(m, &mut q, &mut qd, &u, h);
                project(&lay, &mut q, &mut qd);
            }
        }
    }

    /// Appends the residuals at sample `k`.
    fn compare<S: RealField + Copy>(
        &self,
        lay: &[(usize, usize)],
        q: &SVector<S, NQ>,
        offsets: &[S],
        k: usize,
        out: &mut Vec<S>,
    ) {
        let c = |v: f64| nalgebra::convert::<f64, S>(v);
        let y = &self.q[k];
        for (l, &(o, d)) in lay.iter().enumerate() {
            if d == 2 {
                // The measured point turned back by the link's offset, against the simulated.
                let (co, so) = (offsets[l].cos(), offsets[l].sin());
                let (m1, m2) = (
                    c(y[o]) * co + c(y[o + 1]) * so,
                    c(y[o + 1]) * co - c(y[o]) * so,
                );
                let cross = m1 * q[o + 1] - m2 * q[o];
                let dot = m1 * q[o] + m2 * q[o + 1];
                out.push(cross.atan2(dot));
            } else {
                for i in 0..3 {
                    out.push(q[o + i] - c(y[o + i]));
                }
            }
        }
    }

    /// The residuals in `f64` at the unknowns `x`.
    pub fn residual<M>(&self, model: &M, x: &[f64]) -> DVector<f64>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut m = model.clone();
        for (u, &v) in self.unknowns.iter().zip(x) {
            if let Unknown::Param(i) = *u {
                m.set_parameter(i, v);
            }
        }
        let mut out = Vec::with_capacity(self.residuals());
        self.run(&m, x, &mut out);
        DVector::from_vec(out)
    }

    /// The residuals and their exact Jacobian in the unknowns at `x`, from dual numbers
    /// (`LANES` directions per simulation).
    pub fn jacobian<M>(&self, model: &M, x: &[f64]) -> (DVector<f64>, DMatrix<f64>)
    where
        M: WithScalar<NQ, NU>,
    {
        let n = x.len();
        let rows = self.residuals();
        let mut jac = DMatrix::<f64>::zeros(rows, n);
        let mut res = DVector::<f64>::zeros(rows);
        let mut out: Vec<D8> = Vec::with_capacity(rows);
        for start in (0..n.max(1)).step_by(LANES) {
            let seed = |j: usize, v: f64| {
                if j >= start && j < start + LANES {
                    D8::new(
                        v,
                        Derivative::derivative_generic(nalgebra::Const::<LANES>, U1, j - start),
                    )
                } else {
                    D8::from_re(v)
                }
            };
            let xs: Vec<D8> = x.iter().enumerate().map(|(j, &v)| seed(j, v)).collect();
            let mut md = model.with_scalar::<D8>();
            for (u, xv) in self.unknowns.iter().zip(&xs) {
                if let Unknown::Param(i) = *u {
                    md.set_parameter(i, *xv);
                }
            }
            self.run(&md, &xs, &mut out);
            for (r, d) in out.iter().enumerate() {
                res[r] = d.re;
                let e = d.eps.unwrap_generic(nalgebra::Const::<LANES>, U1);
                for j in start..(start + LANES).min(n) {
                    jac[(r, j)] = e[j - start];
                }
            }
        }
        (res, jac)
    }
}

/// One classical RK4 step of the ambient system with the input held.
fn rk4<S, M, const NQ: usize, const NU: usize>(
    m: &M,
    q: &mut SVector<S, NQ>,
    qd: &mut SVector<S, NQ>,
    u: &SVector<S, NU>,
    h: S,
) where
    S: RealField + Copy,
    M: Model<NQ, NU, Scalar = S>,
{
    let half = h * nalgebra::convert::<f64, S>(0.5);
    let sixth = h / nalgebra::convert::<f64, S>(6.0);
    let two = nalgebra::convert::<f64, S>(2.0);
    let (q1, v1) = (*q, *qd);
    let a1 = m.forward_dynamics(&q1, &v1, u);
    let (q2, v2) = (q1 + v1 * half, v1 + a1 * half);
    let a2 = m.forward_dynamics(&q2, &v2, u);
    let (q3, v3) = (q1 + v2 * half, v1 + a2 * half);
    let a3 = m.forward_dynamics(&q3, &v3, u);
    let (q4, v4) = (q1 + v3 * h, v1 + a3 * h);
    let a4 = m.forward_dynamics(&q4, &v4, u);
    *q = q1 + (v1 + (v2 + v3) * two + v4) * sixth;
    *qd = v1 + (a1 + (a2 + a3) * two + a4) * sixth;
}

/// The result of Levenberg–Marquardt.
pub(crate) struct Solution {
    pub x: Vec<f64>,
    pub residual: DVector<f64>,
    pub jacobian: DMatrix<f64>,
    pub iterations: usize,
}

/// Levenberg–Marquardt (Marquardt's scaling of the normal equations) from `x0`.
pub(crate) fn levenberg_marquardt<M, const NQ: usize, const NU: usize>(
    p: &Problem<'_, NQ, NU>,
    model: &M,
    x0: &[f64],
    max_iterations: usize,
) -> Solution
where
    M: WithScalar<NQ, NU>,
{
    let mut x = x0.to_vec();
    let (mut r, mut j) = p.jacobian(model, &x);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let rt = p.residual(model, &trial);
            let ct = rt.norm_squared();
            if ct.is_finite() && ct < cost {
                let small = step
                    .iter()
                    .zip(&x)
                    .all(|(d, v)| d.abs() <= 1e-10 * (v.abs() + 1e-12));
                let relative = (cost - ct) / cost;
                x = trial;
                cost = ct;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                if small || relative < 1e-12 {
                    let (r2, j2) = p.jacobian(model, &x);
                    return Solution {
                        x,
                        residual: r2,
                        jacobian: j2,
                        iterations,
                    };
                }
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
        (r, j) = p.jacobian(model, &x);
    }
    Solution {
        x,
        residual: r,
        jacobian: j,
        iterations,
    }
}
