//! The catch region of a saturated, sampled LQR: a level set of its Lyapunov function from
//! which the nonlinear sampled loop, its input saturated at the limit, decreases the function
//! within a few samples and never reaches the release level on the way.

use nalgebra::{DVector, SVector};

use super::controller::saturate;
use super::local_lqr::LocalLqr;
use crate::integrate::{FixedStep, Rk4};
use crate::model::Model;
use crate::state::State;

/// Points of each level set checked.
pub const CATCH_POINTS: usize = 2000;
/// Sample periods within which the cost must fall below its start (a finite-step Lyapunov
/// decrease), from every checked point.
pub const CATCH_HORIZON: usize = 1000;
/// The release level of the supervisor, in units of the catch region's level: it lets go only
/// when the cost is four times what it caught at, and no checked run from the catch level
/// reaches it.
pub const RELEASE_FACTOR: f64 = 4.0;
/// The factor a level is shrunk by when a point of it fails.
const SHRINK: f64 = 0.8;
/// Shrinks at most.
const SHRINKS: usize = 40;
/// The factor a passing level is grown by, `2^(1/4)`: every shell of the ladder from `c*` up
/// is checked.
const GROW: f64 = 1.189_207_115_002_721;
/// The largest level grown to, in units of `c*`.
const GROW_CAP: f64 = 1000.0;
/// Integration steps per sample period in the check.
const SUBSTEPS: usize = 8;

/// A level set `xᵀSx ≤ c` of an LQR's cost-to-go `V(x) = xᵀSx`, and how it was obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CatchRegion {
    /// The level `c`.
    pub level: f64,
    /// `c* = min_j u_max,j² / (K_j S⁻¹ K_jᵀ)`: the largest level on which `|K x| ≤ u_max`.
    pub unsaturated: f64,
    /// Points of each level set `V = c` checked.
    pub points: usize,
    /// How many times the level was shrunk (by 0.8) because a point failed.
    pub shrinks: usize,
    /// How many times a passing level was grown (by `2^(1/4)`, every shell checked) beyond
    /// `c*`, where the limit is reached and the check runs the saturated input.
    pub grows: usize,
    /// The largest ratio `V(x_k)/V(x)` at the first sample `k` with `V(x_k) < V(x)`, over the
    /// checked points of every level passed.
    pub worst_ratio: f64,
    /// The most samples a checked point needed before its cost fell below its start (1: the
    /// cost fell over one sample everywhere, a one-step Lyapunov decrease).
    pub samples: usize,
    /// The largest `V(x_j)/V(x)` on the way, before the cost fell (below
    /// [`RELEASE_FACTOR`]; 1 when every point fell at once).
    pub excursion: f64,
}

/// A level `c` of the cost `V(x) = xᵀSx` from which the *nonlinear* model in the sampled loop,
/// the input `u = u* − Kx` held over each period and saturated at `u_max`, falls below its
/// start: from every checked point `x` of the level set `V(x) = c`, some sample
/// `k ≤` [`CATCH_HORIZON`] has `V(x_k) < V(x)`, and no sample before it reaches
/// [`RELEASE_FACTOR`]` · c`. This is a finite-step Lyapunov decrease: the supervisor that
/// caught at `c` does not release, and the cost keeps falling. Near `c*` every point falls in
/// one sample; beyond it, where the input saturates, some first spend samples turning the arm.
/// [`CATCH_POINTS`] points are spread over the ellipsoid (`x = √c L⁻ᵀ z`, `S = LLᵀ`, `z` from a
/// seeded generator normalised onto the unit sphere), each integrated with RK4 in 8 steps per
/// period, every free link at the design's direction.
///
/// The search starts at `c*`, the largest level on which the LQR's input stays within `u_max`.
/// A level whose points leave the chart or fail the check is shrunk by 0.8 and checked again.
/// If `c*` passes, the level is grown by `2^(1/4)` while the next shell passes too (up to
/// `1000 c*`), so every shell of the ladder from `c*` to `c` passes.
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
        grows: 0,
        worst_ratio: 0.0,
        samples: 0,
        excursion: 1.0,
    };
    // The supervisor engages the LQR (recentring every free link on its direction) before it
    // reads the cost, so it catches only states whose free links' angles are zero: the level
    // set is checked on that slice.
    let free = lqr.free_coordinates();
    let kept: Vec<usize> = (0..n).filter(|i| !free.contains(i)).collect();
    let slice = s.select_rows(&kept).select_columns(&kept);
    let Some(chol) = slice.cholesky() else {
        region.level = 0.0;
        return region;
    };
    let lt = chol.l().transpose();
    let directions: Vec<DVector<f64>> = sphere_points(kept.len(), CATCH_POINTS)
        .into_iter()
        .filter_map(|z| lt.clone().solve_upper_triangular(&z))
        .map(|d| {
            let mut x = DVector::zeros(n);
            for (&i, v) in kept.iter().zip(d.iter()) {
                x[i] = *v;
            }
            x
        })
        .collect();
    let check = |level: f64| decrease(model, &lqr, u_max, period, &directions, level);
    for _ in 0..SHRINKS {
        if let Some(found) = check(region.level) {
            found.record(&mut region);
            if region.shrinks == 0 {
                grow(&mut region, check);
            }
            return region;
        }
        region.level *= SHRINK;
        region.shrinks += 1;
    }
    region.level = 0.0;
    region
}

/// Grows a passing level by [`GROW`] while the next shell passes `check`, up to
/// [`GROW_CAP`]` · c*`.
fn grow(region: &mut CatchRegion, check: impl Fn(f64) -> Option<Decrease>) {
    while region.level * GROW <= GROW_CAP * region.unsaturated {
        let Some(found) = check(region.level * GROW) else {
            return;
        };
        region.level *= GROW;
        region.grows += 1;
        found.record(region);
    }
}

/// How the points of a level set passed: the worst ratio at the first decrease, the most
/// samples it took, the largest excursion before it.
#[derive(Clone, Copy, Debug)]
struct Decrease {
    ratio: f64,
    samples: usize,
    excursion: f64,
}

impl Decrease {
    /// Folds this level's figures into the region's (the worst over every level passed).
    fn record(self, region: &mut CatchRegion) {
        region.worst_ratio = region.worst_ratio.max(self.ratio);
        region.samples = region.samples.max(self.samples);
        region.excursion = region.excursion.max(self.excursion);
    }
}

/// Runs the saturated sampled loop from every point `√c d` until its cost falls below its
/// start; `None` when one does not within [`CATCH_HORIZON`] samples, reaches the release level,
/// leaves the chart or fails to integrate.
fn decrease<M, const NQ: usize, const NU: usize>(
    model: &M,
    lqr: &LocalLqr<NQ, NU>,
    u_max: &SVector<f64, NU>,
    period: f64,
    directions: &[DVector<f64>],
    level: f64,
) -> Option<Decrease>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let rk4 = Rk4::new(period / SUBSTEPS as f64);
    let mut found = Decrease {
        ratio: 0.0,
        samples: 0,
        excursion: 1.0,
    };
    for d in directions {
        let (q, qd) = lqr.from_local(&(d * level.sqrt()))?;
        let mut state = State::new(M::MANIFOLDS, q, qd).ok()?;
        let start = lqr.cost(&q, &qd).ok()?;
        let mut excursion = 1.0f64;
        let mut fell = None;
        for k in 1..=CATCH_HORIZON {
            let u = lqr
                .try_control(state.q(), state.qd())
                .ok()?
                .zip_map(u_max, saturate);
            let held = move |_t: f64, _q: &SVector<f64, NQ>, _qd: &SVector<f64, NQ>| u;
            state = rk4
                .integrate_steps(model, &state, 0.0, SUBSTEPS, held, |_, _| {})
                .ok()?
                .state;
            let ratio = lqr.cost(state.q(), state.qd()).ok()? / start;
            if ratio.is_nan() || ratio >= RELEASE_FACTOR {
                return None;
            }
            if ratio < 1.0 {
                fell = Some((k, ratio));
                break;
            }
            excursion = excursion.max(ratio);
        }
        let (k, ratio) = fell?;
        found.ratio = found.ratio.max(ratio);
        found.samples = found.samples.max(k);
        found.excursion = found.excursion.max(excursion);
    }
    Some(found)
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
