//! Swing-up, then balance: a supervisor switching between two laws with hysteresis.

use core::cell::Cell;

use nalgebra::SVector;

use super::controller::{sample_index, saturate, Controller};
use super::local_lqr::LocalLqr;

/// The default catch level, in units of `c*`.
pub const CATCH: f64 = 300.0;
/// The default release level, in units of `c*`.
pub const RELEASE: f64 = 3000.0;

/// Which law a [`Supervisor`] applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The swing-up law.
    SwingUp,
    /// The LQR about the upright equilibrium.
    Balance,
}

#[derive(Clone, Copy, Debug)]
struct Memory<const NU: usize> {
    t0: f64,
    k: f64,
    last: f64,
    mode: Mode,
    u: SVector<f64, NU>,
    switches: usize,
    balanced_since: Option<f64>,
}

/// Runs a swing-up law until the state enters the LQR's catch region, then the LQR; back to
/// the swing-up if the state leaves the (larger) release region. Both laws are limited to
/// `±u_max`, and the supervisor is a sampled controller: at the first call at or after each
/// sample time `t0 + k·period` it decides the mode and computes the input, which it holds until
/// the next sample (a zero-order hold, so the discontinuous switch never happens inside a step of
/// a fixed-step integrator whose step divides the period).
///
/// **Catch and release.** With `S` the LQR's Riccati solution and `K` its gain, the level set
/// `xᵀ S x ≤ c*`, `c* = min_j u_max,j² / (K_j S⁻¹ K_jᵀ)`, is the largest on which the linear
/// closed loop never asks for more than the limit (and it is invariant for the linear closed
/// loop). The supervisor catches when `xᵀ S x ≤ catch · c*` and releases when
/// `xᵀ S x > release · c*` or the state leaves the LQR's chart (`catch < release`: hysteresis).
/// On catching, the LQR's free links (the arm) are recentred on their current direction
/// ([`LocalLqr::engage`]).
///
/// ```
/// use furuta_core::analysis::Equilibrium;
/// use furuta_core::control::{Controller, EnergySwingUp, LocalLqr, Mode, Supervisor};
/// use furuta_core::nalgebra::{DMatrix, SVector, Vector4};
/// # furuta_core::pendulum! {
/// #     /// A Furuta pendulum.
/// #     pub model Furuta {
/// #         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
/// #         links { q1: S1, q2: S1 }
/// #         masses { a: m1 at L1 * C * q1, p: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2) }
/// #         gravity g;
/// #         torques { u on q1 }
/// #     }
/// # }
/// let m = Furuta::<f64>::default();
/// let up = Equilibrium::inverted(&m).unwrap();
/// let u_max = SVector::<f64, 1>::new(0.25);
/// let lqr = LocalLqr::design(&m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1))
///     .unwrap()
///     .with_free_link(&m, 0)
///     .unwrap();
/// let swing = EnergySwingUp::new(&m, &up.q, u_max).unwrap();
/// let sup = Supervisor::new(swing, lqr, u_max, 1e-3);
/// // Hanging: swing up. Just off upright, at rest: balance.
/// let z = Vector4::zeros();
/// sup.control(0.0, &Vector4::new(1.0, 0.0, 0.0, -1.0), &z);
/// assert_eq!(sup.mode(), Mode::SwingUp);
/// sup.reset();
/// let t: f64 = 0.01;
/// sup.control(0.0, &Vector4::new(0.0, 1.0, t.sin(), t.cos()), &z);
/// assert_eq!(sup.mode(), Mode::Balance);
/// ```
#[derive(Clone, Debug)]
pub struct Supervisor<S, const NQ: usize, const NU: usize> {
    /// The swing-up law.
    pub swing_up: S,
    /// The balancing LQR.
    pub lqr: LocalLqr<NQ, NU>,
    /// Input limits.
    pub u_max: SVector<f64, NU>,
    /// Sample period of the decisions and inputs.
    pub period: f64,
    /// Catch when `xᵀSx ≤ catch · c*` (see the type's documentation).
    pub catch: f64,
    /// Release when `xᵀSx > release · c*`.
    pub release: f64,
    level: f64,
    memory: Cell<Option<Memory<NU>>>,
}

impl<S, const NQ: usize, const NU: usize> Supervisor<S, NQ, NU>
where
    S: Controller<NQ, NU>,
{
    /// The supervisor of `swing_up` and `lqr`, limited to `±u_max`, sampling every `period`
    /// seconds, catching at [`CATCH`]` · c*` and releasing at [`RELEASE`]` · c*`.
    #[must_use]
    pub fn new(swing_up: S, lqr: LocalLqr<NQ, NU>, u_max: SVector<f64, NU>, period: f64) -> Self {
        let u_max = u_max.abs();
        let level = unsaturated_level(&lqr, &u_max);
        Supervisor {
            swing_up,
            lqr,
            u_max,
            period,
            catch: CATCH,
            release: RELEASE,
            level,
            memory: Cell::new(None),
        }
    }

    /// With catch and release levels as multiples of `c*` (`release` is raised to `catch` if
    /// smaller).
    #[must_use]
    pub fn with_levels(mut self, catch: f64, release: f64) -> Self {
        self.catch = catch;
        self.release = release.max(catch);
        self
    }

    /// Catches on the level set of a [`CatchRegion`](super::CatchRegion), `xᵀSx ≤ c`, and
    /// releases above `release · c` (`release ≥ 1`: hysteresis).
    #[must_use]
    pub fn with_catch_region(mut self, region: &super::CatchRegion, release: f64) -> Self {
        self.level = region.level;
        self.catch = 1.0;
        self.release = release.max(1.0);
        self
    }

    /// The unit of the catch and release levels: `c*` (the largest level of `xᵀSx` on which
    /// the LQR's input stays within the limit), or the level of the catch region given with
    /// [`Supervisor::with_catch_region`].
    #[must_use]
    pub fn unsaturated_level(&self) -> f64 {
        self.level
    }

    /// The mode of the last decision (swing-up before the first).
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.memory.get().map_or(Mode::SwingUp, |m| m.mode)
    }

    /// Mode switches since the start of the run.
    #[must_use]
    pub fn switches(&self) -> usize {
        self.memory.get().map_or(0, |m| m.switches)
    }

    /// The time of the last switch to balancing, if balancing now.
    #[must_use]
    pub fn balancing_since(&self) -> Option<f64> {
        self.memory.get().and_then(|m| m.balanced_since)
    }

    fn decide(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>, mem: &mut Memory<NU>) {
        let cost = |lqr: &LocalLqr<NQ, NU>| lqr.cost(q, qd).unwrap_or(f64::INFINITY);
        match mem.mode {
            Mode::SwingUp => {
                self.lqr.engage(q);
                if cost(&self.lqr) <= self.catch * self.level {
                    mem.mode = Mode::Balance;
                    mem.switches += 1;
                    mem.balanced_since = Some(t);
                }
            }
            Mode::Balance => {
                let c = cost(&self.lqr);
                if c.is_nan() || c > self.release * self.level {
                    mem.mode = Mode::SwingUp;
                    mem.switches += 1;
                    mem.balanced_since = None;
                }
            }
        }
        let u = match mem.mode {
            Mode::SwingUp => self.swing_up.control(t, q, qd),
            Mode::Balance => self
                .lqr
                .try_control(q, qd)
                .unwrap_or_else(|_| SVector::from_element(f64::NAN)),
        };
        mem.u = u.zip_map(&self.u_max, saturate);
    }
}

/// `min_j u_max,j² / (K_j S⁻¹ K_jᵀ)` (infinite for a zero gain row, zero if `S` is singular).
pub(super) fn unsaturated_level<const NQ: usize, const NU: usize>(
    lqr: &LocalLqr<NQ, NU>,
    u_max: &SVector<f64, NU>,
) -> f64 {
    let design = lqr.lqr();
    let Some(s_inv) = design.s.clone().try_inverse() else {
        return 0.0;
    };
    let mut level = f64::INFINITY;
    for j in 0..NU {
        let kj = design.k.row(j);
        let w = (kj * &s_inv * kj.transpose())[(0, 0)];
        if w > 0.0 {
            level = level.min(u_max[j] * u_max[j] / w);
        }
    }
    level
}

impl<S, const NQ: usize, const NU: usize> Controller<NQ, NU> for Supervisor<S, NQ, NU>
where
    S: Controller<NQ, NU>,
{
    fn control(&self, t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let sampled = self.period.is_finite() && self.period > 0.0;
        // A time a hair before the last one (an integrator's step time and its last stage's
        // `t + h` can differ in the last bits) continues the run.
        let slack = if sampled { 1e-9 * self.period } else { 0.0 };
        let mut mem = match self.memory.get() {
            Some(m) if t >= m.last - slack => m,
            _ => {
                self.swing_up.reset();
                self.lqr.reset();
                let mut m = Memory {
                    t0: t,
                    k: 0.0,
                    last: t,
                    mode: Mode::SwingUp,
                    u: SVector::zeros(),
                    switches: 0,
                    balanced_since: None,
                };
                self.decide(t, q, qd, &mut m);
                self.memory.set(Some(m));
                return m.u;
            }
        };
        let k = if sampled {
            sample_index(t, mem.t0, self.period)
        } else {
            mem.k + 1.0
        };
        if k > mem.k {
            mem.k = k;
            self.decide(t, q, qd, &mut mem);
        }
        mem.last = t;
        self.memory.set(Some(mem));
        mem.u
    }

    fn reset(&self) {
        self.memory.set(None);
        self.swing_up.reset();
        self.lqr.reset();
    }
}
