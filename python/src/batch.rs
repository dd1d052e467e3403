//! The batch path of `forward_dynamics`, `energy` and `jacobian`: the rows are cut into blocks,
//! and each block is checked (the command line's state checks, the first failing row named) and
//! then evaluated on SIMD lanes by `furuta::batch`, in the same pass while the block is in
//! cache; large batches run their blocks across all cores. The numpy arrays are read in place
//! (a C-ordered `(rows, nq)` float64 array is a slice of `SVector<f64, nq>`) and the results are
//! written straight into the arrays returned.

use furuta::batch::{self as lanes, BatchModel};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::state::given as state;
use furuta::Jacobians;

use crate::input::{check_state, View, TOLERANCE};
use crate::rows::for_each_block;

/// Rows of one block: small enough to stay in the first cache levels, large enough that the
/// lanes run long loops.
pub const BLOCK_ROWS: usize = 512;

/// What to evaluate.
#[derive(Clone, Copy, Debug)]
pub enum Op {
    /// `q̈`: one output of `nq` per row.
    ForwardDynamics,
    /// `T + U`: one output of 1 per row.
    Energy,
    /// `q̈` and its Jacobians: outputs of `nq`, `nq²`, `nq²` and `nq·nu` per row, row-major.
    Jacobian,
}

impl Op {
    /// The width of each output, per row.
    pub fn widths(self, nq: usize, nu: usize) -> Vec<usize> {
        match self {
            Op::ForwardDynamics => vec![nq],
            Op::Energy => vec![1],
            Op::Jacobian => vec![nq, nq * nq, nq * nq, nq * nu],
        }
    }
}

/// Evaluates `op` on every row of `view` into `outs` (one per [`Op::widths`], each
/// `rows × width`), for a model chosen by name.
pub struct Eval<'a> {
    /// The states.
    pub view: View<'a>,
    /// What to evaluate.
    pub op: Op,
    /// The outputs.
    pub outs: &'a mut [Vec<f64>],
}

impl Visitor for Eval<'_> {
    type Output = Result<(), (usize, String)>;
    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, m: M) -> Self::Output
    where
        M: furuta::Model<NQ, NU, Scalar = f64> + BatchModel<NQ, NU> + Send + Sync,
    {
        let view = self.view;
        let links = state::links(M::MANIFOLDS);
        let q: &[SVector<f64, NQ>] = bytemuck::cast_slice(view.q);
        let qd: &[SVector<f64, NQ>] = bytemuck::cast_slice(view.qd);
        let widths = self.op.widths(NQ, NU);
        let op = self.op;
        // The energy reads no input.
        let nu = if matches!(op, Op::Energy) { 0 } else { NU };
        // One input for every row (or none): one block's worth of copies, made once.
        let broadcast = if nu == 0 || view.u_broadcast {
            let one = if nu == 0 {
                SVector::zeros()
            } else {
                SVector::from_column_slice(&view.u[..NU])
            };
            vec![one; BLOCK_ROWS.min(view.rows)]
        } else {
            Vec::new()
        };
        for_each_block(view.rows, BLOCK_ROWS, self.outs, &widths, |first, outs| {
            let n = outs[0].len() / widths[0];
            let rows = first..first + n;
            let (q, qd) = (&q[rows.clone()], &qd[rows]);
            let (u_rows, u): (&[f64], &[SVector<f64, NU>]) = if broadcast.is_empty() {
                let u_rows = &view.u[first * NU..(first + n) * NU];
                (u_rows, bytemuck::cast_slice(u_rows))
            } else {
                (&view.u[..nu], &broadcast[..n])
            };
            if !surely_valid::<M, NQ, NU>(q, qd, u_rows) {
                // The fast test is only sufficient: the full checks find (and word) the row.
                for k in 0..n {
                    let (qk, qdk, uk) = view.row(first + k, NQ, nu);
                    check_state(&links, qk, qdk, uk).map_err(|e| (first + k, e))?;
                }
            }
            let lengths = |e: lanes::BatchError| (first, format!("internal error: {e}"));
            match op {
                Op::ForwardDynamics => {
                    let out: &mut [SVector<f64, NQ>] = bytemuck::cast_slice_mut(&mut *outs[0]);
                    lanes::forward_dynamics(&m, q, qd, u, out).map_err(lengths)?;
                    finite(first, NQ, outs[0], |row| {
                        format!(
                            "the result is not finite (qddot = {}): the numbers are too large",
                            state::vector(row)
                        )
                    })
                }
                Op::Energy => {
                    lanes::energy(&m, q, qd, outs[0]).map_err(lengths)?;
                    finite(first, 1, outs[0], |row| {
                        format!(
                            "the result is not finite (energy = {}): the numbers are too large",
                            row[0]
                        )
                    })
                }
                Op::Jacobian => {
                    let zero = Jacobians::<f64, NQ, NU> {
                        qdd: SVector::zeros(),
                        q: furuta::nalgebra::SMatrix::zeros(),
                        qd: furuta::nalgebra::SMatrix::zeros(),
                        u: furuta::nalgebra::SMatrix::zeros(),
                    };
                    let mut j = vec![zero; n];
                    lanes::forward_dynamics_jacobians(&m, q, qd, u, &mut j).map_err(lengths)?;
                    scatter(&j, outs);
                    for (k, jk) in j.iter().enumerate() {
                        let all = jk.qdd.iter().chain(&jk.q).chain(&jk.qd).chain(&jk.u);
                        if !all.into_iter().all(|x| x.is_finite()) {
                            return Err((
                                first + k,
                                "the result is not finite: the numbers are too large".into(),
                            ));
                        }
                    }
                    Ok(())
                }
            }
        })
    }
}

/// A sufficient test that every row of a block passes [`check_state`], branch-free over the
/// rows so that it runs at the speed of the data: every component finite, `|q_i|² − 1| ≤ tol`
/// and `|q_iᵀ q̇_i| ≤ tol` for each link of `M::MANIFOLDS`: `check_state`'s own fast path
/// (`input::surely_valid`, one row at a time), over a block.
fn surely_valid<M, const NQ: usize, const NU: usize>(
    q: &[SVector<f64, NQ>],
    qd: &[SVector<f64, NQ>],
    u: &[f64],
) -> bool
where
    M: furuta::Model<NQ, NU>,
{
    // An integer `and` over the components (associative, so it vectorises; a float sum would
    // be one long dependency chain).
    let finite = |v: &[f64]| v.iter().fold(true, |acc, x| acc & x.is_finite());
    let mut ok = finite(u) && finite(bytemuck::cast_slice(q)) && finite(bytemuck::cast_slice(qd));
    for (a, b) in q.iter().zip(qd) {
        // `M::MANIFOLDS` is a constant of the model: the loop over links unrolls.
        let mut offset = 0;
        for m in M::MANIFOLDS {
            let (mut n2, mut d) = (0.0, 0.0);
            for c in offset..offset + m.ambient() {
                n2 += a[c] * a[c];
                d += a[c] * b[c];
            }
            ok &= (n2 - 1.0f64).abs() <= TOLERANCE && d.abs() <= TOLERANCE;
            offset += m.ambient();
        }
    }
    ok
}

/// The first row of `out` (`width` values a row, the block starting at row `first`) with a
/// non-finite value, worded by `message`.
fn finite(
    first: usize,
    width: usize,
    out: &[f64],
    message: impl Fn(&[f64]) -> String,
) -> Result<(), (usize, String)> {
    if out.iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    let k = out
        .chunks(width)
        .position(|row| !row.iter().all(|x| x.is_finite()))
        .unwrap_or(0);
    Err((first + k, message(&out[k * width..(k + 1) * width])))
}

/// Writes the Jacobians of a block into its four outputs, each matrix row-major.
fn scatter<const NQ: usize, const NU: usize>(
    j: &[Jacobians<f64, NQ, NU>],
    outs: &mut [&mut [f64]],
) {
    let [qdd, dq, dqd, du] = outs else {
        unreachable!("a Jacobian has four outputs")
    };
    for (k, jk) in j.iter().enumerate() {
        qdd[k * NQ..(k + 1) * NQ].copy_from_slice(jk.qdd.as_slice());
        for r in 0..NQ {
            for c in 0..NQ {
                dq[k * NQ * NQ + r * NQ + c] = jk.q[(r, c)];
                dqd[k * NQ * NQ + r * NQ + c] = jk.qd[(r, c)];
            }
            for c in 0..NU {
                du[k * NQ * NU + r * NU + c] = jk.u[(r, c)];
            }
        }
    }
}
