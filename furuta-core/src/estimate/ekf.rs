//! The extended Kalman filter on the tangent bundle of (S¹)ᵏ × (S²)ˡ.

use nalgebra::{ComplexField, SMatrix, SVector};

use super::predict::{rk4_step, Directions};
use super::quantized::reading_variance;
use super::sensor::{AtEstimate, Linearized, LinkSlot};
use super::{EstimateError, Sensors};
use crate::model::{Manifold, Model};
use crate::state::{check_layout_of, check_parameters, project_measured, tangent_frame, State};

/// Most links a filtered model may have (the per-link tables are fixed arrays).
pub const MAX_LINKS: usize = 16;

/// An extended Kalman filter for model `M` with `NQ` ambient coordinates, `NU` inputs, an error
/// state of `NX = 2 · dim Q` tangent coordinates and a measurement of `NY` components.
///
/// - **Estimate.** `(q̂, q̂̇)` stays on the tangent bundle: unit links, tangent velocities.
/// - **Error state.** `δx = (δξ, δξ̇)` in the tangent coordinates of the current estimate: per
///   link the components along the tangent basis of [`TangentBasis`](crate::analysis::TangentBasis)
///   at `q̂_i` (`S q̂_i` on S¹, two orthonormal vectors on S²), the same coordinates as the
///   [`Chart`](crate::analysis::Chart) centred at `q̂`, to first order. The covariance `P`
///   (`NX × NX`) is the covariance of `δx`.
/// - **Prediction** over one sample period `h` with the applied input held: `substeps` steps
///   of classical Runge–Kutta on the ambient coordinates, each projected onto the tangent bundle
///   (the arithmetic of [`Rk4`](crate::integrate::Rk4)). The transition matrix `Φ` is the exact
///   derivative of that discrete map, composed with the charts at the old and new estimates:
///   `Φ = diag(T'ᵀ, T'ᵀ) · D(step) · [[T, 0], [Γ, T]]`, where `D(step)` carries directions
///   through the four stages with the generated Jacobians
///   ([`Model::forward_dynamics_jacobians`]) and through the projection, `T`, `T'` are the
///   tangent bases at the old and new estimates and `Γ = −q̂_i q̂̇_iᵀ T_i` is the chart's
///   curvature term. No finite differences. Then `P ← Φ P Φᵀ + Q_d`.
/// - **Process noise** is white noise on the generalized (tangential) accelerations `ξ̈_i` of
///   each link, of spectral density `q_i` in rad²/s³ (that is (rad/s²)²/Hz; isotropic in the
///   tangent plane of an S² link), so per sample `Q_d = q_i [[h³/3, h²/2], [h²/2, h]]` on each
///   coordinate and its rate.
/// - **Update** with the measurement's residual and Jacobian in the same coordinates
///   (see [`Sensor`](super::Sensor)), Joseph form; the correction moves the estimate along the
///   geodesic of each link (the exponential chart: `q_i ← cos|w| q̂_i + sin|w| w/|w|`,
///   `w = T_i δξ_i`) and parallel-transports the corrected velocity to the new point. The
///   derivative of this reset at `δx = 0` is the chart's `[[T, 0], [Γ, T]]`, so `P` carries over
///   unchanged (the reset's Jacobian is the identity to first order).
///
/// Every step is allocation-free (fixed-size nalgebra) and needs no `std`.
///
/// ```
/// use furuta_core::estimate::{Ekf, Sensor, Sensors};
/// use furuta_core::nalgebra::{SMatrix, SVector, Vector4};
/// use furuta_core::state::State;
/// use furuta_core::Model;
/// # furuta_core::pendulum! {
/// #     /// The conventional Furuta pendulum.
/// #     pub model Conventional {
/// #         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25, g: real = 9.81 }
/// #         links { q1: S1, q2: S1 }
/// #         masses { arm_tip: m1 at L1 * C * q1,
/// #                  pendulum_tip: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2) }
/// #         gravity g;
/// #         torques { u on q1 }
/// #     }
/// # }
/// let m = Conventional::default();
/// let sensors = Sensors::<2>::new(Conventional::<f64>::MANIFOLDS, 4, &[
///     Sensor::encoder(0, 2048).unwrap(),
///     Sensor::encoder(1, 2048).unwrap(),
/// ]).unwrap();
/// let s0 = State::for_model(&m, Vector4::new(1.0, 0.0, 0.0, -1.0), Vector4::zeros()).unwrap();
/// let p0 = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([1e-6, 1e-6, 1.0, 1.0]));
/// let mut ekf = Ekf::<_, 4, 1, 4, 2>::new(m, sensors, 500.0, &s0, p0)
///     .unwrap()
///     .with_process_noise(&[1.0, 1.0])
///     .unwrap();
/// let u = SVector::<f64, 1>::new(0.0);
/// ekf.predict(&u).unwrap();
/// // The pendulum reads −π/2 (hanging) and the arm 0.
/// let y = SVector::<f64, 2>::new(0.0, -std::f64::consts::FRAC_PI_2);
/// let nis = ekf.correct(&y).unwrap();
/// assert!(nis.is_finite());
/// // The estimate stays within one count (Δ = 2π/2048) of hanging.
/// assert!((ekf.q() - Vector4::new(1.0, 0.0, 0.0, -1.0)).norm() < 2.0 * std::f64::consts::PI / 2048.0);
/// ```
#[derive(Clone, Debug)]
pub struct Ekf<M, const NQ: usize, const NU: usize, const NX: usize, const NY: usize> {
    model: M,
    sensors: Sensors<NY>,
    h: f64,
    substeps: u32,
    q: SVector<f64, NQ>,
    qd: SVector<f64, NQ>,
    p: SMatrix<f64, NX, NX>,
    /// Spectral density of the acceleration noise of each tangent coordinate (first `d`).
    density: SVector<f64, NX>,
    slots: [LinkSlot; MAX_LINKS],
    links: usize,
    dim: usize,
}

impl<M, const NQ: usize, const NU: usize, const NX: usize, const NY: usize> Ekf<M, NQ, NU, NX, NY>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    /// A filter for `model` with `sensors`, sampled at `rate` Hz, starting from the estimate
    /// `initial` with covariance `p0` (tangent coordinates at `initial`; symmetrised), without
    /// process noise (see [`Ekf::with_process_noise`]) and with one Runge–Kutta step per sample
    /// (see [`Ekf::with_substeps`]).
    ///
    /// # Errors
    /// An invalid model or initial state, `NX ≠ 2 · dim Q`, sensors that do not fit the model
    /// (links, manifolds, `NY`), a rate that is not positive and finite, or a `p0` that is not
    /// finite.
    pub fn new(
        model: M,
        sensors: Sensors<NY>,
        rate: f64,
        initial: &State<NQ>,
        p0: SMatrix<f64, NX, NX>,
    ) -> Result<Self, EstimateError> {
        check_layout_of::<M, NQ, NU>(initial)?;
        check_parameters(&model)?;
        let manifolds = M::MANIFOLDS;
        let dim: usize = manifolds.iter().map(|m| m.dim()).sum();
        if NX != 2 * dim {
            return Err(EstimateError::Dimension {
                what: "the error state",
                expected: 2 * dim,
                got: NX,
            });
        }
        if manifolds.len() > MAX_LINKS {
            return Err(EstimateError::Dimension {
                what: "the chain",
                expected: MAX_LINKS,
                got: manifolds.len(),
            });
        }
        // The sensors were checked against some layout; check them against this model's.
        Sensors::<NY>::new(manifolds, NQ, sensors.sensors())?;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(EstimateError::Rate { rate });
        }
        if let Some(index) = p0.iter().position(|x| !x.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "initial covariance",
                index,
            });
        }
        let mut slots = [LinkSlot {
            offset: 0,
            col: 0,
            manifold: Manifold::S1,
        }; MAX_LINKS];
        let (mut offset, mut col) = (0, 0);
        for (i, &m) in manifolds.iter().enumerate() {
            slots[i] = LinkSlot {
                offset,
                col,
                manifold: m,
            };
            offset += m.ambient();
            col += m.dim();
        }
        Ok(Self {
            model,
            sensors,
            h: 1.0 / rate,
            substeps: 1,
            q: *initial.q(),
            qd: *initial.qd(),
            p: (p0 + p0.transpose()) * 0.5,
            density: SVector::zeros(),
            slots,
            links: manifolds.len(),
            dim,
        })
    }

    /// The same filter with process noise of spectral density `density[i]` (rad²/s³, that is
    /// (rad/s²)²/Hz) on the generalized acceleration of link `i`, one value per link
    /// (isotropic on an S² link).
    ///
    /// # Errors
    /// [`EstimateError::Dimension`] when there is not one value per link,
    /// [`EstimateError::Noise`] for a negative or non-finite value.
    pub fn with_process_noise(mut self, density: &[f64]) -> Result<Self, EstimateError> {
        if density.len() != self.links {
            return Err(EstimateError::Dimension {
                what: "the process noise",
                expected: self.links,
                got: density.len(),
            });
        }
        for (i, &q) in density.iter().enumerate() {
            if !(q.is_finite() && q >= 0.0) {
                return Err(EstimateError::Noise {
                    what: "the process noise",
                    value: q,
                });
            }
            let l = self.slots[i];
            for j in 0..l.manifold.dim() {
                self.density[l.col + j] = q;
            }
        }
        Ok(self)
    }

    /// The same filter predicting with `n` Runge–Kutta steps per sample period.
    ///
    /// # Errors
    /// [`EstimateError::Substeps`] for `n = 0`.
    pub fn with_substeps(mut self, n: u32) -> Result<Self, EstimateError> {
        if n == 0 {
            return Err(EstimateError::Substeps);
        }
        self.substeps = n;
        Ok(self)
    }

    /// The estimated configuration `q̂` (ambient, on the manifold).
    #[must_use]
    pub fn q(&self) -> &SVector<f64, NQ> {
        &self.q
    }

    /// The estimated velocity `q̂̇` (ambient, tangent).
    #[must_use]
    pub fn qd(&self) -> &SVector<f64, NQ> {
        &self.qd
    }

    /// The estimate as a [`State`].
    #[must_use]
    pub fn state(&self) -> State<NQ> {
        State::new_unchecked(M::MANIFOLDS, self.q, self.qd)
    }

    /// The covariance of the error state `δx = (δξ, δξ̇)` in the tangent coordinates of the
    /// current estimate.
    #[must_use]
    pub fn covariance(&self) -> &SMatrix<f64, NX, NX> {
        &self.p
    }

    /// The sample period `h = 1/rate`, s.
    #[must_use]
    pub fn period(&self) -> f64 {
        self.h
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The sensors.
    #[must_use]
    pub fn sensors(&self) -> &Sensors<NY> {
        &self.sensors
    }

    /// Predicts over one sample period with the input `u` held (the applied input); returns the
    /// transition matrix `Φ` of the step (from the tangent coordinates at the old estimate to
    /// those at the new one).
    ///
    /// # Errors
    /// [`EstimateError::NonFinite`] for a non-finite input, [`EstimateError::Diverged`] when the
    /// estimate becomes non-finite.
    pub fn predict(&mut self, u: &SVector<f64, NU>) -> Result<SMatrix<f64, NX, NX>, EstimateError> {
        if let Some(index) = u.iter().position(|x| !x.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "input",
                index,
            });
        }
        let d = self.dim;
        let slots = &self.slots[..self.links];
        let t = frame_at(slots, &self.q);
        let mut dirs = Directions {
            dq: t,
            dv: gamma_at(slots, &self.q, &self.qd, &t),
        };
        // Columns d.. move the velocity: δq̇ = T δξ̇.
        for c in 0..d {
            dirs.dv.set_column(d + c, &t.column(c));
        }
        let h = self.h / f64::from(self.substeps);
        let (mut q, mut v) = (self.q, self.qd);
        for _ in 0..self.substeps {
            rk4_step(&self.model, h, &mut q, &mut v, u, &mut dirs);
        }
        if !(q.iter().chain(v.iter()).all(|x| x.is_finite())) {
            return Err(EstimateError::Diverged);
        }
        let tn = frame_at(slots, &q).transpose();
        let pq: SMatrix<f64, NX, NX> = tn * dirs.dq;
        let pv: SMatrix<f64, NX, NX> = tn * dirs.dv;
        let mut phi = SMatrix::<f64, NX, NX>::zeros();
        phi.view_mut((0, 0), (d, NX))
            .copy_from(&pq.view((0, 0), (d, NX)));
        phi.view_mut((d, 0), (d, NX))
            .copy_from(&pv.view((0, 0), (d, NX)));
        let mut p = phi * self.p * phi.transpose();
        let hh = self.h;
        for c in 0..d {
            let qc = self.density[c];
            p[(c, c)] += qc * hh * hh * hh / 3.0;
            p[(c, d + c)] += qc * hh * hh / 2.0;
            p[(d + c, c)] += qc * hh * hh / 2.0;
            p[(d + c, d + c)] += qc * hh;
        }
        self.p = (p + p.transpose()) * 0.5;
        self.q = q;
        self.qd = v;
        Ok(phi)
    }

    /// The residual `y − h(x̂)` of the measurement `y` at the current estimate (wrapped angles,
    /// logarithms on the sphere) and its Jacobian `H` in the tangent coordinates `δx`: to first
    /// order, the residual of a true state `δx` away from the estimate is `H δx` less than this.
    /// Rows past a direction sensor's dimension are zero.
    #[must_use]
    pub fn innovation(&self, y: &SVector<f64, NY>) -> (SVector<f64, NY>, SMatrix<f64, NY, NX>) {
        let (lin, _) = self.linearized(y);
        (lin.residual, lin.h)
    }

    /// The measurement models linearized at the current estimate (residual, `H` and the noise
    /// variances `R` of the measurement `y`) and the tangent frame they are taken in.
    fn linearized(&self, y: &SVector<f64, NY>) -> (Linearized<NX, NY>, SMatrix<f64, NQ, NX>) {
        let slots = &self.slots[..self.links];
        let t = frame_at(slots, &self.q);
        let gamma = gamma_at(slots, &self.q, &self.qd, &t);
        let at = AtEstimate {
            q: &self.q,
            qd: &self.qd,
            t: &t,
            gamma: &gamma,
            slots,
            dim: self.dim,
        };
        (self.sensors.linearize(&at, y), t)
    }

    /// Corrects the estimate with the measurement `y` (the sensors' components stacked in
    /// declaration order); returns the normalized innovation squared `rᵀ S⁻¹ r` (χ² with
    /// [`Sensors::dof`] degrees of freedom when the filter is consistent).
    ///
    /// # Errors
    /// [`EstimateError::NonFinite`] for a non-finite measurement, [`EstimateError::Diverged`]
    /// when the innovation covariance is not positive definite.
    pub fn correct(&mut self, y: &SVector<f64, NY>) -> Result<f64, EstimateError> {
        if let Some(index) = y.iter().position(|x| !x.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "measurement",
                index,
            });
        }
        let (mut lin, t) = self.linearized(y);
        // An encoder's readings of one cell share one error: its variance counts the samples
        // over which that error stays correlated (`quantized`).
        for i in 0..NY {
            if lin.cells[i] > 0.0 {
                let mut rate_row = SVector::<f64, NX>::zeros();
                for c in 0..self.dim {
                    rate_row[self.dim + c] = lin.h[(i, c)];
                }
                let rate_std = ComplexField::sqrt(rate_row.dot(&(self.p * rate_row)).max(0.0));
                lin.r[i] = reading_variance(lin.cells[i], self.h, lin.rates[i], rate_std);
            }
        }
        let hp = lin.h * self.p;
        let s = hp * lin.h.transpose() + SMatrix::<f64, NY, NY>::from_diagonal(&lin.r);
        let chol = s.cholesky().ok_or(EstimateError::Diverged)?;
        let kt = chol.solve(&hp);
        let k = kt.transpose();
        let dx = k * lin.residual;
        let nis = lin.residual.dot(&chol.solve(&lin.residual));
        let ikh = SMatrix::<f64, NX, NX>::identity() - k * lin.h;
        let kr = k * SMatrix::<f64, NY, NY>::from_diagonal(&lin.r);
        let p = ikh * self.p * ikh.transpose() + kr * k.transpose();
        self.p = (p + p.transpose()) * 0.5;
        self.reset(&t, &dx);
        if !(self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite()) && nis.is_finite()) {
            return Err(EstimateError::Diverged);
        }
        Ok(nis)
    }

    /// [`Ekf::predict`] with `u_prev` (the input held over the period that ends now), then
    /// [`Ekf::correct`] with `y`; returns the normalized innovation squared.
    ///
    /// # Errors
    /// As [`Ekf::predict`] and [`Ekf::correct`].
    pub fn step(
        &mut self,
        y: &SVector<f64, NY>,
        u_prev: &SVector<f64, NU>,
    ) -> Result<f64, EstimateError> {
        self.predict(u_prev)?;
        self.correct(y)
    }

    /// Moves the estimate by the correction `dx` through the exponential chart of each link
    /// and parallel-transports the corrected velocity.
    fn reset(&mut self, t: &SMatrix<f64, NQ, NX>, dx: &SVector<f64, NX>) {
        let d = self.dim;
        let mut q = self.q;
        let mut v = self.qd;
        for l in &self.slots[..self.links] {
            let n = l.manifold.ambient();
            let mut w = [0.0; 3];
            let mut vl = [0.0; 3];
            for r in 0..n {
                vl[r] = self.qd[l.offset + r];
                for j in 0..l.manifold.dim() {
                    w[r] += t[(l.offset + r, l.col + j)] * dx[l.col + j];
                    vl[r] += t[(l.offset + r, l.col + j)] * dx[d + l.col + j];
                }
            }
            let theta = ComplexField::sqrt(w[..n].iter().map(|x| x * x).sum::<f64>());
            let (s, c) = (ComplexField::sin(theta), ComplexField::cos(theta));
            let along: f64 = if theta > 0.0 {
                w[..n].iter().zip(&vl[..n]).map(|(a, b)| a * b).sum::<f64>() / theta
            } else {
                0.0
            };
            for r in 0..n {
                let qr = self.q[l.offset + r];
                let e = if theta > 0.0 { w[r] / theta } else { 0.0 };
                q[l.offset + r] = c * qr + s * e;
                // v = (v·e) e + v⊥ ↦ (v·e)(c e − s q̂) + v⊥.
                v[l.offset + r] = vl[r] + along * ((c - 1.0) * e - s * qr);
            }
        }
        project_measured(M::MANIFOLDS, &mut q, &mut v);
        self.q = q;
        self.qd = v;
    }
}

/// The tangent frame at `q` (`NQ × NX`: columns `0..d` the per-link bases, the rest zero).
fn frame_at<const NQ: usize, const NX: usize>(
    slots: &[LinkSlot],
    q: &SVector<f64, NQ>,
) -> SMatrix<f64, NQ, NX> {
    let mut t = SMatrix::<f64, NQ, NX>::zeros();
    for l in slots {
        let n = l.manifold.ambient();
        let f = tangent_frame(l.manifold, &q.as_slice()[l.offset..l.offset + n]);
        for (j, col) in f.iter().enumerate().take(l.manifold.dim()) {
            for r in 0..n {
                t[(l.offset + r, l.col + j)] = col[r];
            }
        }
    }
    t
}

/// The chart's curvature term `Γ = ∂q̇/∂ξ = −q_i (q̇_iᵀ T_i)` per link (`NQ × NX`, same columns
/// as the frame).
fn gamma_at<const NQ: usize, const NX: usize>(
    slots: &[LinkSlot],
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    t: &SMatrix<f64, NQ, NX>,
) -> SMatrix<f64, NQ, NX> {
    let mut g = SMatrix::<f64, NQ, NX>::zeros();
    for l in slots {
        let n = l.manifold.ambient();
        for j in 0..l.manifold.dim() {
            let c = l.col + j;
            let rate: f64 = (0..n)
                .map(|r| qd[l.offset + r] * t[(l.offset + r, c)])
                .sum();
            for r in 0..n {
                g[(l.offset + r, c)] = -q[l.offset + r] * rate;
            }
        }
    }
    g
}
