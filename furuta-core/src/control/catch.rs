//! The catch region of a saturated, sampled LQR: a level set of its Lyapunov function on which
//! the limit is never reached and the nonlinear sampled loop decreases the function.

use nalgebra::{DVector, SVector};

use super::controller::saturate;
use super::local_lqr::LocalLqr;
use crate::integrate::{FixedStep, Rk4};
use crate::model::Model;
use crate::state::State;

/// Points of each level set checked.
pub const CATCH_POINTS: usize = 2000;
/// The factor a level is shrunk by when a point of it fails.
const SHRINK: f64 = 0.8;
/// Shrinks at most.
const SHRINKS: usize = 40;
/// Integration steps per sample period in the check.
const SUBSTEPS: usize = 8;

/// A level set `xᵀSx ≤ c` of an LQR's cost-to-go `V(x) = xᵀSx`, and how it was obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CatchRegion {
    /// The level `c`.
    pub level: f64,
    /// `c* = min_j u_max,j² / (K_j S⁻¹ K_jᵀ)`: the largest level on which `|K x| ≤ u_max`.
    pub unsaturated: f64,
    /// Points of the level set `V = c` checked.
    pub points: usize,
    /// How many times the level was shrunk (by 0.8) because a point failed.
    pub shrinks: usize,
    /// The largest ratio `V(x⁺)/V(x)` over one sample period among the checked points.
    pub worst_ratio: f64,
}

/// The largest level `c ≤ c*` (`c*` the largest on which the LQR's input stays within `u_max`)
/// on which one sample period of the *nonlinear* model, from every checked point `x` of the
/// level set `xᵀSx = c` with the input `u = u* − Kx` held (saturated), ends with a smaller
/// `V(x⁺) < V(x)`: [`CATCH_POINTS`] points spread over the ellipsoid (`x = √c L⁻ᵀ z`,
/// `S = LLᵀ`, `z` from a seeded generator normalised onto the unit sphere), each integrated
/// with RK4 in 8 steps per period, every free link at the design's direction. A level whose
/// points leave the chart or fail the check is shrunk by 0.8 and checked again.
///
/// `period` is the sample period of the loop (for a continuous-time design run sampled, the
/// period it will run at).
#[must_use]
pub fn catch_region<M, const NQ: usize, const NU: usize>(
    model: &M,
    lqr: &LocalLqr<NQ, NU>,
    u_max: &SVector<f64, NU>,
    period: f64,
) -> CatchRegion
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let lqr = lqr.clone();
    lqr.engage(&lqr.base());
    let unsaturated = super::supervisor::unsaturated_level(&lqr, u_max);
    let s = &lqr.lqr().s;
    let n = s.nrows();
    let mut region = CatchRegion {
        level: unsaturated,
        unsaturated,
        points: CATCH_POINTS,
        shrinks: 0,
        worst_ratio: 0.0,
    };
    let Some(chol) = s.clone().cholesky() else {
        region.level = 0.0;
        return region;
    };
    let lt = chol.l().transpose();
    let directions: Vec<DVector<f64>> = sphere_points(n, CATCH_POINTS)
        .into_iter()
        .filter_map(|z| lt.clone().solve_upper_triangular(&z))
        .collect();
    for _ in 0..SHRINKS {
        match worst(model, &lqr, u_max, period, &directions, region.level) {
            Some(ratio) if ratio < 1.0 => {
                region.worst_ratio = ratio;
                return region;
            }
            _ => {
                region.level *= SHRINK;
                region.shrinks += 1;
            }
        }
    }
    region.level = 0.0;
    region
}

/// The largest `V(x⁺)/V(x)` over the points `√c d` (`None` when one leaves the chart or the run
/// fails).
fn worst<M, const NQ: usize, const NU: usize>(
    model: &M,
    lqr: &LocalLqr<NQ, NU>,
    u_max: &SVector<f64, NU>,
    period: f64,
    directions: &[DVector<f64>],
    level: f64,
) -> Option<f64>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let h = period / SUBSTEPS as f64;
    let mut worst = 0.0f64;
    for d in directions {
        let x = d * level.sqrt();
        let (q, qd) = lqr.from_local(&x)?;
        let state = State::new(M::MANIFOLDS, q, qd).ok()?;
        let u = lqr.try_control(&q, &qd).ok()?.zip_map(u_max, saturate);
        let held = move |_t: f64, _q: &SVector<f64, NQ>, _qd: &SVector<f64, NQ>| u;
        let run = Rk4::new(h)
            .integrate_steps(model, &state, 0.0, SUBSTEPS, held, |_, _| {})
            .ok()?;
        let before = lqr.cost(&q, &qd).ok()?;
        let after = lqr.cost(run.state.q(), run.state.qd()).ok()?;
        worst = worst.max(after / before);
    }
    Some(worst)
}

/// `count` points on the unit sphere of `R^n`, from a seeded splitmix64 generator (Gaussian by
/// Box–Muller, normalised).
fn sphere_points(n: usize, count: usize) -> Vec<DVector<f64>> {
    let mut seed: u64 = 0x5eed_ca7c_4000_0001;
    let mut uniform = move || {
        seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            let v = DVector::from_fn(n, |_, _| {
                let (a, b) = (uniform(), uniform());
                (-2.0 * a.ln()).sqrt() * (core::f64::consts::TAU * b).cos()
            });
            let norm = v.norm();
            v / norm
        })
        .collect()
}
