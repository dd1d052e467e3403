//! The prediction: classical Runge–Kutta steps of the ambient system with the input held, each
//! projected back onto the tangent bundle, and the exact derivative of that map (the step's own
//! tangent map) from the generated Jacobians at the four stages.

use nalgebra::{SMatrix, SVector};

use crate::model::{Manifold, Model};
use crate::state::project_measured;

/// Directions in the ambient tangent space: `δq` and `δq̇`, one column per tangent coordinate of
/// the error state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Directions<const NQ: usize, const NX: usize> {
    pub(crate) dq: SMatrix<f64, NQ, NX>,
    pub(crate) dv: SMatrix<f64, NQ, NX>,
}

/// The stage derivative `(δv, f_q δq + f_q̇ δv)` at a stage whose Jacobians are `fq`, `fv`.
#[inline(always)]
fn stage<const NQ: usize, const NX: usize>(
    fq: &SMatrix<f64, NQ, NQ>,
    fv: &SMatrix<f64, NQ, NQ>,
    d: &Directions<NQ, NX>,
) -> SMatrix<f64, NQ, NX> {
    fq * d.dq + fv * d.dv
}

/// One step of `integrate::Rk4` (the same arithmetic, so the same state to the bit) from
/// `(q, v)` with input `u` held, carrying the directions `d` through it: on return `q`, `v` are
/// the projected new state and `d` the derivative of the step (projection included) applied to
/// the old `d`.
#[inline]
pub(crate) fn rk4_step<M, const NQ: usize, const NU: usize, const NX: usize>(
    model: &M,
    h: f64,
    q: &mut SVector<f64, NQ>,
    v: &mut SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    d: &mut Directions<NQ, NX>,
) where
    M: Model<NQ, NU, Scalar = f64>,
{
    let (q0, v0) = (*q, *v);
    let half = 0.5 * h;
    let j1 = model.forward_dynamics_jacobians(&q0, &v0, u);
    let (a1, da1) = (j1.qdd, stage(&j1.q, &j1.qd, d));
    let (q2, v2) = (q0 + v0 * half, v0 + a1 * half);
    let d2 = Directions {
        dq: d.dq + d.dv * half,
        dv: d.dv + da1 * half,
    };
    let j2 = model.forward_dynamics_jacobians(&q2, &v2, u);
    let (a2, da2) = (j2.qdd, stage(&j2.q, &j2.qd, &d2));
    let (q3, v3) = (q0 + v2 * half, v0 + a2 * half);
    let d3 = Directions {
        dq: d.dq + d2.dv * half,
        dv: d.dv + da2 * half,
    };
    let j3 = model.forward_dynamics_jacobians(&q3, &v3, u);
    let (a3, da3) = (j3.qdd, stage(&j3.q, &j3.qd, &d3));
    let (q4, v4) = (q0 + v3 * h, v0 + a3 * h);
    let d4 = Directions {
        dq: d.dq + d3.dv * h,
        dv: d.dv + da3 * h,
    };
    let j4 = model.forward_dynamics_jacobians(&q4, &v4, u);
    let (a4, da4) = (j4.qdd, stage(&j4.q, &j4.qd, &d4));
    let sixth = h / 6.0;
    let mut qn = q0 + (v0 + (v2 + v3) * 2.0 + v4) * sixth;
    let mut vn = v0 + (a1 + (a2 + a3) * 2.0 + a4) * sixth;
    let mut dn = Directions {
        dq: d.dq + (d.dv + (d2.dv + d3.dv) * 2.0 + d4.dv) * sixth,
        dv: d.dv + (da1 + (da2 + da3) * 2.0 + da4) * sixth,
    };
    project_directions(M::MANIFOLDS, &qn, &vn, &mut dn);
    project_measured(M::MANIFOLDS, &mut qn, &mut vn);
    *q = qn;
    *v = vn;
    *d = dn;
}

/// The derivative of the projection `(q, v) ↦ (n, v − (n·v) n)`, `n = q/|q|` link by link, at
/// the unprojected `(q, v)`, applied to `d` in place.
fn project_directions<const NQ: usize, const NX: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NQ>,
    d: &mut Directions<NQ, NX>,
) {
    let mut o = 0;
    for &m in manifolds {
        match m {
            Manifold::S1 => project_link::<2, NQ, NX>(o, q, v, d),
            Manifold::S2 => project_link::<3, NQ, NX>(o, q, v, d),
        }
        o += m.ambient();
    }
}

#[inline(always)]
fn project_link<const N: usize, const NQ: usize, const NX: usize>(
    o: usize,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NQ>,
    d: &mut Directions<NQ, NX>,
) {
    let ql: SVector<f64, N> = q.fixed_rows::<N>(o).into_owned();
    let vl: SVector<f64, N> = v.fixed_rows::<N>(o).into_owned();
    let r = ql.norm();
    let n = ql / r;
    let s = n.dot(&vl);
    for c in 0..NX {
        let dq: SVector<f64, N> = d.dq.fixed_view::<N, 1>(o, c).into_owned();
        let dv: SVector<f64, N> = d.dv.fixed_view::<N, 1>(o, c).into_owned();
        let dn = (dq - n * n.dot(&dq)) / r;
        let dvn = dv - n * (dn.dot(&vl) + n.dot(&dv)) - dn * s;
        d.dq.fixed_view_mut::<N, 1>(o, c).copy_from(&dn);
        d.dv.fixed_view_mut::<N, 1>(o, c).copy_from(&dvn);
    }
}
