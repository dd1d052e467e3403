//! The LQR of a linearization, run on the nonlinear model in the chart's local coordinates.

use core::cell::RefCell;

use nalgebra::{DMatrix, DVector, SVector};

use super::controller::Controller;
use super::riccati::{lqr, ControlError, Lqr};
use crate::analysis::{AnalysisError, Chart, Equilibrium, Linearization};
use crate::model::{Manifold, Model};
use crate::state::{offsets, project_ambient};

/// An LQR about a rest equilibrium, applied to the nonlinear model: the global state `(q, q̇)`
/// is mapped to the local coordinates `x = (ξ, ξ̇)` of the equilibrium's [`Chart`] (the same
/// `x` as [`Linearization`] and `furuta linearize`), and `u = u* − K x`.
///
/// **Region of validity.** The chart covers the open hemisphere `q_i · q*_i > 0` of every link
/// around the equilibrium `q*`; the controller is defined where every link has
/// `q_i · q*_i ≥ min_cos` (default `0`: the whole chart; [`LocalLqr::with_region`] narrows it).
/// Outside, [`LocalLqr::try_control`] is an error and the [`Controller`] implementation returns
/// NaN inputs (so an integrator stops with [`NonFiniteInput`](crate::IntegrateError::NonFiniteInput)
/// instead of running a meaningless gain) and records why in [`LocalLqr::left_region`]. States
/// slightly off the manifold (the stages of Runge–Kutta) are projected onto it first.
///
/// **Symmetric links.** For a link that the model's Lagrangian does not feel the direction of
/// (the arm of a Furuta pendulum turns freely about the vertical), every rotation of the
/// equilibrium in that link is an equilibrium with the same linearization.
/// [`LocalLqr::with_free_link`] checks that and lets [`LocalLqr::engage`] recentre the chart on
/// the link's current direction (the state is turned back to the design's direction before the
/// design's chart and gain apply), so a supervisor catching the pendulum does not pull the arm
/// back to where the design was made.
///
/// ```
/// use furuta_core::analysis::Equilibrium;
/// use furuta_core::control::{Controller, LocalLqr};
/// use furuta_core::integrate::{FixedStep, Lgvi};
/// use furuta_core::nalgebra::{DMatrix, Vector4};
/// use furuta_core::state::State;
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
/// let lqr = LocalLqr::design(&m, &up, &DMatrix::identity(4, 4), &DMatrix::identity(1, 1)).unwrap();
/// assert!(lqr.lqr().closed_loop_eigenvalues.iter().all(|z| z.re < 0.0));
/// // 0.1 rad off upright: balanced after 5 s.
/// let t: f64 = 0.1;
/// let s0 = State::for_model(&m, Vector4::new(1.0, 0.0, t.sin(), t.cos()), Vector4::zeros()).unwrap();
/// let run = Lgvi::new(1e-3).integrate_steps(&m, &s0, 0.0, 5000, lqr.law(), |_, _| {}).unwrap();
/// let x = lqr.local_state(run.state.q(), run.state.qd()).unwrap();
/// assert!(x.norm() < 1e-2);
/// ```
#[derive(Clone, Debug)]
pub struct LocalLqr<const NQ: usize, const NU: usize> {
    manifolds: &'static [Manifold],
    /// The chart of the design (centred at the equilibrium).
    design_chart: Chart<NQ>,
    /// Its tangent bases, link by link, for the allocation-free map to `x`.
    frames: Vec<Frame>,
    /// For each free link, the rotation `(cos, sin)` that takes its direction at the last
    /// [`LocalLqr::engage`] to the design's (identity until then).
    rotations: RefCell<Vec<(f64, f64)>>,
    lqr: Lqr,
    q_weight: DMatrix<f64>,
    r_weight: DMatrix<f64>,
    u_eq: SVector<f64, NU>,
    min_cos: f64,
    /// Ambient offsets of the free S¹ links.
    free: Vec<usize>,
    left: RefCell<Option<AnalysisError>>,
}

impl<const NQ: usize, const NU: usize> LocalLqr<NQ, NU> {
    /// Designs the LQR of `model` at the rest equilibrium `eq` with weights `Q` (`2·dim × 2·dim`,
    /// on `x = (ξ, ξ̇)`) and `R` (`NU × NU`).
    ///
    /// # Errors
    /// [`ControlError::Analysis`] when the linearization fails; otherwise as [`lqr`] (an
    /// unstabilizable equilibrium names its modes).
    pub fn design<M>(
        model: &M,
        eq: &Equilibrium<NQ>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<Self, ControlError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let lin = eq.linearize(model).map_err(ControlError::Analysis)?;
        Self::from_linearization(M::MANIFOLDS, &lin, q, r)
    }

    /// The LQR of a linearization at a rest point (its `x` must be zero).
    ///
    /// # Errors
    /// As [`lqr`]; [`ControlError::Analysis`] when the linearization is not at rest.
    pub fn from_linearization(
        manifolds: &'static [Manifold],
        lin: &Linearization<NQ, NU>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<Self, ControlError> {
        if lin.qd.iter().any(|v| *v != 0.0) {
            return Err(ControlError::Analysis(AnalysisError::NotAtRest {
                velocity: lin.qd.norm(),
                accel: lin.drift.norm(),
            }));
        }
        let design = lqr(&lin.a, &lin.b, q, r)?;
        Ok(Self::with_design(manifolds, lin, design, q, r))
    }

    /// The LQR of a linearization at a rest point designed for a digital loop of sample period
    /// `period` with a zero-order hold: the discrete regulator ([`dlqr`](super::dlqr)) of the
    /// exact sampled linearization ([`discretize`](super::discretize)), weights `Q`, `R` per
    /// sample. Its [`Lqr`] holds the discrete `K`, `S` and closed-loop eigenvalues (inside the
    /// unit circle).
    ///
    /// # Errors
    /// As [`LocalLqr::from_linearization`], with [`dare`](super::dare)'s errors.
    pub fn from_linearization_sampled(
        manifolds: &'static [Manifold],
        lin: &Linearization<NQ, NU>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        period: f64,
    ) -> Result<Self, ControlError> {
        if lin.qd.iter().any(|v| *v != 0.0) {
            return Err(ControlError::Analysis(AnalysisError::NotAtRest {
                velocity: lin.qd.norm(),
                accel: lin.drift.norm(),
            }));
        }
        let (ad, bd) = super::discretize(&lin.a, &lin.b, period)?;
        let design = super::dlqr(&ad, &bd, q, r)?;
        Ok(Self::with_design(manifolds, lin, design, q, r))
    }

    fn with_design(
        manifolds: &'static [Manifold],
        lin: &Linearization<NQ, NU>,
        design: Lqr,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Self {
        LocalLqr {
            manifolds,
            frames: frames(manifolds, &lin.chart),
            design_chart: lin.chart.clone(),
            rotations: RefCell::new(Vec::new()),
            lqr: design,
            q_weight: q.clone(),
            r_weight: r.clone(),
            u_eq: lin.u,
            min_cos: 0.0,
            free: Vec::new(),
            left: RefCell::new(None),
        }
    }

    /// Restricts the region of validity to `q_i · q*_i ≥ min_cos` on every link (clamped to
    /// `[0, 1)`; `cos 45°` allows each link 45° from the equilibrium).
    #[must_use]
    pub fn with_region(mut self, min_cos: f64) -> Self {
        self.min_cos = if min_cos.is_nan() {
            0.0
        } else {
            min_cos.clamp(0.0, 1.0 - 1e-12)
        };
        self
    }

    /// Lets [`LocalLqr::engage`] recentre the chart on the current direction of S¹ link `link`
    /// (0-based), after checking that rotating the equilibrium in that link gives an equilibrium
    /// with the same linearization (to 1e-9 relative).
    ///
    /// # Errors
    /// [`ControlError::NotFreeLink`] when it is not an S¹ link or the model feels its direction;
    /// [`ControlError::Analysis`] when the check's linearization fails.
    pub fn with_free_link<M>(mut self, model: &M, link: usize) -> Result<Self, ControlError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let not_free = |reason: String| ControlError::NotFreeLink { link, reason };
        let Some((_, o, m)) = offsets(self.manifolds).nth(link) else {
            return Err(not_free(format!(
                "the model has {} links",
                self.manifolds.len()
            )));
        };
        if m != Manifold::S1 {
            return Err(not_free("it is not an S¹ link".into()));
        }
        let base = *self.design_chart.base();
        for angle in [1.0f64, 2.5] {
            let mut rotated = base;
            let (c, s) = (angle.cos(), angle.sin());
            rotated[o] = c * base[o] - s * base[o + 1];
            rotated[o + 1] = s * base[o] + c * base[o + 1];
            let eq = Equilibrium::given(model, &rotated).map_err(|e| {
                not_free(format!(
                    "turned by {angle} rad the equilibrium is not one ({e})"
                ))
            })?;
            let lin = eq.linearize(model).map_err(ControlError::Analysis)?;
            let design = self.design_chart.clone();
            let reference = crate::analysis::linearize(
                model,
                design.base(),
                &SVector::zeros(),
                &SVector::zeros(),
            )
            .map_err(ControlError::Analysis)?;
            let scale = reference.a.norm() + reference.b.norm();
            let diff = (&lin.a - &reference.a).norm() + (&lin.b - &reference.b).norm();
            if diff > 1e-9 * scale {
                return Err(not_free(format!(
                    "turned by {angle} rad the linearization changes (relative {:.3e})",
                    diff / scale
                )));
            }
        }
        if !self.free.contains(&o) {
            self.free.push(o);
            self.rotations.borrow_mut().push((1.0, 0.0));
        }
        Ok(self)
    }

    /// The indices in `ξ` of the free links' angles (see [`LocalLqr::with_free_link`]). At
    /// [`LocalLqr::engage`] each free link's chart is recentred on its current direction, so a
    /// state is read with these coordinates zero.
    #[must_use]
    pub fn free_coordinates(&self) -> Vec<usize> {
        self.frames
            .iter()
            .filter(|f| self.free.contains(&f.offset))
            .map(|f| f.col)
            .collect()
    }

    /// The LQR design: gain `K`, Riccati solution `S`, closed-loop eigenvalues.
    #[must_use]
    pub fn lqr(&self) -> &Lqr {
        &self.lqr
    }

    /// The gain `K` of `u = u* − K x`.
    #[must_use]
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.lqr.k
    }

    /// The state weight `Q`.
    #[must_use]
    pub fn q_weight(&self) -> &DMatrix<f64> {
        &self.q_weight
    }

    /// The input weight `R`.
    #[must_use]
    pub fn r_weight(&self) -> &DMatrix<f64> {
        &self.r_weight
    }

    /// Names of the local coordinates `ξ` (`x` is `ξ` then `ξ̇`).
    #[must_use]
    pub fn coords(&self) -> Vec<String> {
        self.design_chart.coords().to_vec()
    }

    /// The equilibrium the controller holds: the design's, with every free link turned to its
    /// direction at the last [`LocalLqr::engage`].
    #[must_use]
    pub fn base(&self) -> SVector<f64, NQ> {
        let mut base = *self.design_chart.base();
        for (&o, &(c, s)) in self.free.iter().zip(self.rotations.borrow().iter()) {
            // The inverse rotation (cos, −sin) takes the design's direction to the engaged one.
            let (x, y) = (base[o], base[o + 1]);
            base[o] = c * x + s * y;
            base[o + 1] = -s * x + c * y;
        }
        base
    }

    /// Makes the current direction of every free link (see [`LocalLqr::with_free_link`]) the
    /// one the controller holds: states are turned by the rotation that takes it to the design's
    /// direction before the design's chart and gain apply (by the symmetry checked there, the
    /// law is the design's law, rotated). Without free links it does nothing.
    pub fn engage(&self, q: &SVector<f64, NQ>) {
        let base = self.design_chart.base();
        let mut rotations = self.rotations.borrow_mut();
        for (&o, rot) in self.free.iter().zip(rotations.iter_mut()) {
            let (x, y) = (q[o], q[o + 1]);
            let n = x.hypot(y);
            if !(n.is_finite() && n > 0.0) {
                continue;
            }
            let (x, y) = (x / n, y / n);
            let (bx, by) = (base[o], base[o + 1]);
            // R (x, y) = (bx, by): cos = (x, y)·(bx, by), sin = (x, y) × (bx, by).
            *rot = (x * bx + y * by, x * by - y * bx);
        }
    }

    /// The local state `x = (ξ, ξ̇)` of `(q, q̇)`: projected onto the manifold, free links turned
    /// by their engaged rotation, then read in the design's chart.
    ///
    /// # Errors
    /// [`AnalysisError::OutsideChart`] outside the region of validity (naming the link and its
    /// `q_i · q*_i`); [`AnalysisError::NotFinite`] for a non-finite state.
    pub fn local_state(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<DVector<f64>, AnalysisError> {
        let (xi, xid) = self.local(q, qd)?;
        let d = self.design_chart.dim();
        Ok(DVector::from_fn(2 * d, |i, _| {
            if i < d {
                xi[i]
            } else {
                xid[i - d]
            }
        }))
    }

    /// `(ξ, ξ̇)` in the first `dim` entries of two stack vectors, without allocating.
    fn local(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<(SVector<f64, NQ>, SVector<f64, NQ>), AnalysisError> {
        let (mut q, mut qd) = (*q, *qd);
        if q.iter().chain(qd.iter()).any(|x| !x.is_finite()) {
            return Err(AnalysisError::NotFinite("the state"));
        }
        project_ambient(self.manifolds, &mut q, &mut qd);
        for (&o, &(c, s)) in self.free.iter().zip(self.rotations.borrow().iter()) {
            for v in [&mut q, &mut qd] {
                let (x, y) = (v[o], v[o + 1]);
                v[o] = c * x - s * y;
                v[o + 1] = s * x + c * y;
            }
        }
        let base = self.design_chart.base();
        let mut xi = SVector::<f64, NQ>::zeros();
        let mut xid = SVector::<f64, NQ>::zeros();
        for (i, f) in self.frames.iter().enumerate() {
            let cos: f64 = (0..f.n).map(|r| q[f.offset + r] * base[f.offset + r]).sum();
            if cos <= self.min_cos {
                return Err(AnalysisError::OutsideChart { link: i, cos });
            }
            for c in 0..f.k {
                let t = &f.t[c];
                xi[f.col + c] = (0..f.n).map(|r| t[r] * q[f.offset + r]).sum();
                xid[f.col + c] = (0..f.n).map(|r| t[r] * qd[f.offset + r]).sum();
            }
        }
        Ok((xi, xid))
    }

    /// The state `(q, q̇)` with local coordinates `x = (ξ, ξ̇)` in the design's chart (free
    /// links at their design direction); `None` when `x` has the wrong dimension or some
    /// `|ξ_i| ≥ 1`.
    #[must_use]
    pub fn from_local(&self, x: &DVector<f64>) -> Option<(SVector<f64, NQ>, SVector<f64, NQ>)> {
        self.design_chart.try_from_local(x).ok()
    }

    /// `xᵀ S x`: the LQR's cost-to-go from `(q, q̇)` (on the linearization).
    ///
    /// # Errors
    /// As [`LocalLqr::local_state`].
    pub fn cost(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> Result<f64, AnalysisError> {
        let (xi, xid) = self.local(q, qd)?;
        let d = self.design_chart.dim();
        let x = |i: usize| if i < d { xi[i] } else { xid[i - d] };
        let s = &self.lqr.s;
        let mut total = 0.0;
        for i in 0..2 * d {
            let xi_i = x(i);
            for j in 0..2 * d {
                total += xi_i * s[(i, j)] * x(j);
            }
        }
        Ok(total)
    }

    /// `u = u* − K x`, or why the state is outside the region of validity.
    ///
    /// # Errors
    /// As [`LocalLqr::local_state`].
    pub fn try_control(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NU>, AnalysisError> {
        let (xi, xid) = self.local(q, qd)?;
        let d = self.design_chart.dim();
        let k = &self.lqr.k;
        Ok(SVector::<f64, NU>::from_fn(|j, _| {
            let mut kx = 0.0;
            for c in 0..d {
                kx += k[(j, c)] * xi[c] + k[(j, d + c)] * xid[c];
            }
            self.u_eq[j] - kx
        }))
    }

    /// Why the controller last refused a state (it returned NaN inputs), since the last
    /// [`Controller::reset`].
    #[must_use]
    pub fn left_region(&self) -> Option<AnalysisError> {
        self.left.borrow().clone()
    }
}

impl<const NQ: usize, const NU: usize> Controller<NQ, NU> for LocalLqr<NQ, NU> {
    fn control(&self, _t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        match self.try_control(q, qd) {
            Ok(u) => u,
            Err(e) => {
                *self.left.borrow_mut() = Some(e);
                SVector::from_element(f64::NAN)
            }
        }
    }

    fn reset(&self) {
        *self.left.borrow_mut() = None;
        for r in self.rotations.borrow_mut().iter_mut() {
            *r = (1.0, 0.0);
        }
    }
}

/// One link's tangent basis at the design point: `k` columns of `n` ambient components.
#[derive(Clone, Debug)]
struct Frame {
    offset: usize,
    n: usize,
    col: usize,
    k: usize,
    t: [[f64; 3]; 2],
}

fn frames<const NQ: usize>(manifolds: &[Manifold], chart: &Chart<NQ>) -> Vec<Frame> {
    let mut col = 0;
    offsets(manifolds)
        .zip(chart.bases())
        .map(|((_, offset, m), basis)| {
            let (n, k) = (m.ambient(), basis.vectors.ncols());
            let mut t = [[0.0; 3]; 2];
            for (c, tc) in t.iter_mut().enumerate().take(k) {
                for (r, v) in tc.iter_mut().enumerate().take(n) {
                    *v = basis.vectors[(r, c)];
                }
            }
            let f = Frame {
                offset,
                n,
                col,
                k,
                t,
            };
            col += k;
            f
        })
        .collect()
}
