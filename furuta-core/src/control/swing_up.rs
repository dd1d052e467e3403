//! Energy-based swing-up in the manner of Åström and Furuta (2000), for any model.

use nalgebra::{SMatrix, SVector};

use super::controller::{saturate, Controller};
use super::ControlError;
use crate::model::Model;
use crate::state::offsets;

/// Åström–Furuta energy control: pump the *pendulum energy* to its value at the upright
/// equilibrium, with a torque limit.
///
/// The pendulum energy `E_p(q, q̇) = E(q, P q̇)` is the model's energy with the velocities of the
/// actuated links (those an input acts on) set to zero: for the Furuta pendulums,
/// `½ m2 L2² |q̇2|² + m2 g L2 e3ᵀ·(pendulum direction)`, the energy Åström and Furuta control.
/// Its target `E* = U(q*)` is the potential energy of the upright configuration `q*` at rest.
/// The rate at which input `j` changes it, `g_j = ∂Ė_p/∂u_j = (P M(q) P q̇)ᵀ ∂q̈/∂u_j`, is read off
/// the model's forward dynamics (which are affine in `u`), so the law is generic. It commands the
/// angular accelerations `a_j` of the links the inputs turn, with `h_j = ∂Ė_p/∂a_j`:
///
/// `a_j = k_j (E* + margin − E_p) h_j / h_s,j − d_j ω_j`,
///
/// realised through the forward dynamics and saturated at `u_max` in the input's units, with
/// `ω_j` the angular rate `(S q)ᵀ q̇` of the link input `j` turns (a light damping of the arm
/// that keeps it from spinning up; `d = 0` is the original law). Where `h_s,j` (a
/// [`PUMP_SHARPNESS`]th of `|h_j|` at the bottom of a swing that reaches the top) scales `h_j`,
/// the input saturates over most of a large swing, as Åström and Furuta's `sign(h_j)` does, and
/// is linear where `h_j` is small: for a Furuta pendulum `h ∝ ω₂ cos θ₂ = d(sin θ₂)/dt`, whose
/// mean over a revolution vanishes, so a pendulum circling over the top with a small energy
/// surplus gets no net push on the arm (the sign's mean push spins the arm up). With `k` large
/// the law is bang–bang at the limit while the energy gap is large: the pendulum's energy rises
/// by about the work of the limited torque per swing. Being discontinuous, it is meant to run
/// sampled (inside a [`Supervisor`](super::Supervisor) or a
/// [`ZeroOrderHold`](super::ZeroOrderHold)).
///
/// ```
/// use furuta_core::control::{Controller, EnergySwingUp};
/// use furuta_core::nalgebra::{SVector, Vector4};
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
/// let upright = Vector4::new(1.0, 0.0, 0.0, 1.0);
/// let swing = EnergySwingUp::new(&m, &upright, SVector::<f64, 1>::new(0.2)).unwrap();
/// // Hanging at rest: the gap is the full 2 m2 g L2.
/// let hanging = Vector4::new(1.0, 0.0, 0.0, -1.0);
/// let gap = swing.energy_gap(&hanging, &Vector4::zeros());
/// assert!((gap - 2.0 * 0.1 * 9.81 * 0.25).abs() < 1e-12);
/// // Swinging through the bottom towards +e1: the torque that adds energy, at the limit.
/// let qd = Vector4::new(0.0, 0.0, 1.0, 0.0);
/// let u = swing.control(0.0, &hanging, &qd);
/// assert_eq!(u[0].abs(), 0.2);
/// ```
#[derive(Clone, Debug)]
pub struct EnergySwingUp<M, const NQ: usize, const NU: usize> {
    model: M,
    /// `1` on the coordinates of unactuated links, `0` on actuated ones.
    unactuated: SVector<f64, NQ>,
    /// Ambient offset of the S¹ link each input turns (for the damping term), if any.
    turned: [Option<usize>; NU],
    /// `E*`: the pendulum energy of the upright configuration at rest.
    pub target: f64,
    /// The law drives `E_p` to `E* + margin` (a small surplus, so the pendulum arrives at the top
    /// still moving slowly rather than stalling short of it).
    pub margin: f64,
    /// Torque limits.
    pub u_max: SVector<f64, NU>,
    /// Gains `k_j` [rad/s² of the turned link per joule].
    pub gain: SVector<f64, NU>,
    /// Damping `d_j` of the turned link's rate [rad/s² per rad/s].
    pub damping: SVector<f64, NU>,
    /// Scales `h_j` of the channels `∂Ė_p/∂a_j`: the law pumps along `h_j / h_s,j` instead of
    /// `sign(h_j)` (`0`: the sign, the original law).
    pub scale: SVector<f64, NU>,
}

impl<M, const NQ: usize, const NU: usize> EnergySwingUp<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    /// The swing-up of `model` towards the upright configuration `upright`, limited to `±u_max`.
    ///
    /// Defaults: gains `k_j = 6 a_j / ΔU`, with `ΔU = U(upright) − U(hanging)` (hanging: the
    /// unactuated links flipped) and `a_j` the turned link's angular acceleration under the full
    /// torque at rest hanging, so the commanded acceleration reaches `a_j` at a sixth of the
    /// gap; an energy margin of `0.03 ΔU`; damping of the turned links' rates at a tenth of the
    /// fastest natural frequency of the hanging configuration (it keeps the arm slow enough to be
    /// caught); the scales `h_s` of the pumping direction from the hanging configuration (see
    /// [`PUMP_SHARPNESS`]). These were chosen by simulation of the shipped pendulums
    /// (docs/control.md).
    ///
    /// # Errors
    /// [`ControlError::NoInput`] when the model has no inputs or an input moves no link,
    /// [`ControlError::NonFinite`] for a non-finite or non-positive limit.
    pub fn new(
        model: &M,
        upright: &SVector<f64, NQ>,
        u_max: SVector<f64, NU>,
    ) -> Result<Self, ControlError> {
        if NU == 0 {
            return Err(ControlError::NoInput);
        }
        if u_max.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(ControlError::NonFinite {
                what: "the torque limit (it must be positive and finite)",
            });
        }
        let mut unactuated = SVector::<f64, NQ>::from_element(1.0);
        let mut turned = [None; NU];
        // The input matrix G(q) of τ = τ₀(q, q̇) + G(q) u: column j is input j's direction.
        let g = model.input_matrix(upright);
        for (j, turned_j) in turned.iter_mut().enumerate() {
            let f = g.column(j);
            let mut moved = false;
            for (_, o, m) in offsets(M::MANIFOLDS) {
                let n = m.ambient();
                if f.rows(o, n).amax() > 0.0 {
                    unactuated.rows_mut(o, n).fill(0.0);
                    moved = true;
                    if m == crate::model::Manifold::S1 && turned_j.is_none() {
                        *turned_j = Some(o);
                    }
                }
            }
            if !moved {
                return Err(ControlError::NoInput);
            }
        }
        let target = model.potential_energy(upright);
        // The lowest potential over flipping each unactuated link (hanging for a pendulum).
        let mut low = *upright;
        for (_, o, m) in offsets(M::MANIFOLDS) {
            if unactuated[o] == 1.0 {
                let n = m.ambient();
                let v = -low.rows(o, n);
                low.rows_mut(o, n).copy_from(&v);
            }
        }
        let gap = (target - model.potential_energy(&low))
            .abs()
            .max(f64::MIN_POSITIVE);
        let mut swing = EnergySwingUp {
            model: model.clone(),
            unactuated,
            turned,
            target,
            margin: 0.03 * gap,
            u_max,
            gain: SVector::zeros(),
            damping: SVector::zeros(),
            scale: SVector::zeros(),
        };
        // a_ref: the turned link's angular acceleration under the full torque, at rest hanging.
        let (_, accel, _) = swing.channels(&low, &SVector::zeros());
        swing.gain = SVector::<f64, NU>::from_fn(|j, _| {
            let a_ref = (u_max[j] * accel[(j, j)]).abs();
            if a_ref > 0.0 {
                6.0 * a_ref / gap
            } else {
                6.0 * u_max[j] / gap
            }
        });
        // Damping: a tenth of the fastest natural frequency of the hanging configuration.
        let omega = crate::analysis::linearize(model, &low, &SVector::zeros(), &SVector::zeros())
            .map(|lin| {
                lin.a
                    .complex_eigenvalues()
                    .iter()
                    .map(|z| z.im.abs())
                    .fold(0.0, f64::max)
            })
            .unwrap_or(0.0);
        swing.damping = SVector::from_element(0.1 * omega);
        swing.scale = swing.reference_scale(&low, gap);
        Ok(swing)
    }

    /// `h_s,j`: a [`PUMP_SHARPNESS`]th of `|h_j|` at the bottom of a swing that carries the
    /// pendulum to the top (hanging, the unactuated links moving along the direction input `j`
    /// accelerates them, with kinetic energy `ΔU`); zero (the sign law) where that is zero.
    fn reference_scale(&self, low: &SVector<f64, NQ>, gap: f64) -> SVector<f64, NU> {
        let zero = SVector::<f64, NQ>::zeros();
        let f0 = self.model.forward_dynamics(low, &zero, &SVector::zeros());
        SVector::<f64, NU>::from_fn(|j, _| {
            let mut e = SVector::<f64, NU>::zeros();
            e[j] = 1.0;
            let mut v =
                (self.model.forward_dynamics(low, &zero, &e) - f0).component_mul(&self.unactuated);
            let kinetic = self.model.energy(low, &v) - self.model.potential_energy(low);
            if !(kinetic.is_finite() && kinetic > 0.0) {
                return 0.0;
            }
            v *= (gap / kinetic).sqrt();
            let h = self.energy_rates(low, &v)[j].abs();
            if h.is_finite() {
                h / PUMP_SHARPNESS
            } else {
                0.0
            }
        })
    }

    /// `h`: the rate at which each channel changes `E_p`, `∂Ė_p/∂a_j` per unit of the turned
    /// links' angular accelerations when they can be commanded independently, else `∂Ė_p/∂u_j`.
    #[must_use]
    pub fn energy_rates(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let (effect, accel, _) = self.channels(q, qd);
        rates(&effect, accel.try_inverse().as_ref())
    }

    /// The pumping direction of channel `j`: `h_j / h_s,j`, or `sign(h_j)` without a scale.
    fn pump(&self, j: usize, h: f64) -> f64 {
        if self.scale[j] > 0.0 {
            h / self.scale[j]
        } else {
            sign(h)
        }
    }

    /// With damping `d` of each turned link's rate.
    #[must_use]
    pub fn with_damping(mut self, damping: SVector<f64, NU>) -> Self {
        self.damping = damping;
        self
    }

    /// With gains `k`.
    #[must_use]
    pub fn with_gain(mut self, gain: SVector<f64, NU>) -> Self {
        self.gain = gain;
        self
    }

    /// The pendulum energy `E_p = E(q, P q̇)`.
    #[must_use]
    pub fn pendulum_energy(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> f64 {
        let v = qd.component_mul(&self.unactuated);
        self.model.energy(q, &v)
    }

    /// `E* − E_p`: the energy still to be added (negative when there is too much).
    #[must_use]
    pub fn energy_gap(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> f64 {
        self.target - self.pendulum_energy(q, qd)
    }

    /// Per unit of each input: its effect on `Ė_p`, the matrix of its effect on the turned
    /// links' angular accelerations, and those accelerations without input.
    #[allow(clippy::type_complexity)]
    fn channels(
        &self,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> (SVector<f64, NU>, SMatrix<f64, NU, NU>, SVector<f64, NU>) {
        let v = qd.component_mul(&self.unactuated);
        let p = (self.model.mass_matrix(q) * v).component_mul(&self.unactuated);
        let f0 = self.model.forward_dynamics(q, qd, &SVector::zeros());
        let rate = |o: usize, x: &SVector<f64, NQ>| q[o] * x[o + 1] - q[o + 1] * x[o];
        let mut effect = SVector::<f64, NU>::zeros();
        let mut accel = SMatrix::<f64, NU, NU>::zeros();
        let mut free_accel = SVector::<f64, NU>::zeros();
        for j in 0..NU {
            if let Some(o) = self.turned[j] {
                free_accel[j] = rate(o, &f0);
            }
        }
        for i in 0..NU {
            let mut e = SVector::<f64, NU>::zeros();
            e[i] = 1.0;
            let df = self.model.forward_dynamics(q, qd, &e) - f0;
            effect[i] = p.dot(&df);
            for j in 0..NU {
                if let Some(o) = self.turned[j] {
                    accel[(j, i)] = rate(o, &df);
                }
            }
        }
        (effect, accel, free_accel)
    }

    /// `∂Ė_p/∂u_j` for every input.
    #[must_use]
    pub fn input_effect(&self, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let v = qd.component_mul(&self.unactuated);
        let p = (self.model.mass_matrix(q) * v).component_mul(&self.unactuated);
        let f0 = self.model.forward_dynamics(q, qd, &SVector::zeros());
        SVector::<f64, NU>::from_fn(|j, _| {
            let mut e = SVector::<f64, NU>::zeros();
            e[j] = 1.0;
            let fj = self.model.forward_dynamics(q, qd, &e);
            p.dot(&(fj - f0))
        })
    }
}

impl<M, const NQ: usize, const NU: usize> Controller<NQ, NU> for EnergySwingUp<M, NQ, NU>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    fn control(&self, _t: f64, q: &SVector<f64, NQ>, qd: &SVector<f64, NQ>) -> SVector<f64, NU> {
        let gap = self.energy_gap(q, qd) + self.margin;
        let (effect, accel, free_accel) = self.channels(q, qd);
        let omega = SVector::<f64, NU>::from_fn(|j, _| match self.turned[j] {
            Some(o) => q[o] * qd[o + 1] - q[o + 1] * qd[o],
            None => 0.0,
        });
        let inv = accel.try_inverse();
        let h = rates(&effect, inv.as_ref());
        let target = SVector::<f64, NU>::from_fn(|j, _| {
            self.gain[j] * gap * self.pump(j, h[j]) - self.damping[j] * omega[j]
        });
        let u = match inv {
            // Acceleration level (Åström–Furuta): the turned links' angular accelerations `a`
            // are the inputs, `u = A⁻¹ (a − a₀)`.
            Some(inv) => inv * (target - free_accel),
            // Inputs that share a link: torque level, the target is the input.
            None => target,
        };
        u.zip_map(&self.u_max, saturate)
    }
}

/// How sharply the law pumps: `h_s` is this fraction of the largest `|h|` of a swing that
/// reaches the top, so the pumping direction `h / h_s` saturates the input over most of a large
/// swing (as the sign law does) and is linear where `h` is small.
pub const PUMP_SHARPNESS: f64 = 8.0;

/// `h`: the effect on `Ė_p` of the turned links' accelerations, `effectᵀ A⁻¹` (acceleration
/// level, `A = ∂a/∂u` invertible), or of the inputs themselves, `effect` (torque level).
fn rates<const NU: usize>(
    effect: &SVector<f64, NU>,
    inv: Option<&SMatrix<f64, NU, NU>>,
) -> SVector<f64, NU> {
    match inv {
        Some(inv) => inv.transpose() * effect,
        None => *effect,
    }
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The default torque limit of a model: the potential-energy gap between its inverted and
/// hanging equilibria, `U(q_inverted) − U(q_hanging)`, read as a torque (N·m: the torque whose
/// work over one radian of the arm is the energy of the swing-up). For a single pendulum link of
/// mass `m2` at distance `L2` this is `2 m2 g L2`, twice its largest gravity torque; for the
/// shipped conventional pendulum, 0.4905 N·m. With it the swing-up of the shipped pendulum takes
/// about 3 s and the LQR catches it from a 0.3 rad tilt (docs/control.md has the numbers; half of
/// it is too little to hold that tilt).
///
/// ```
/// use furuta_core::control::default_torque_limit;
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
/// assert!((default_torque_limit(&m).unwrap() - 2.0 * 0.1 * 9.81 * 0.25).abs() < 1e-12);
/// ```
///
/// # Errors
/// [`ControlError::Analysis`] when an equilibrium is not found; [`ControlError::NoInput`] when the
/// gap is zero (no gravity).
pub fn default_torque_limit<M, const NQ: usize, const NU: usize>(
    model: &M,
) -> Result<f64, ControlError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    use crate::analysis::Equilibrium;
    let up = Equilibrium::inverted(model).map_err(ControlError::Analysis)?;
    let down = Equilibrium::hanging(model).map_err(ControlError::Analysis)?;
    let gap = up.potential - down.potential;
    if gap.is_finite() && gap > 0.0 {
        Ok(gap)
    } else {
        Err(ControlError::NoInput)
    }
}

/// The default limit of each input, in the input's own units: the [`default_torque_limit`]
/// divided by the generalized force one unit of the input exerts at the inverted equilibrium,
/// the norm of column `j` of the input matrix [`Model::input_matrix`] (`τ = τ₀ + G u`). For a torque input that force is 1 and the limit is the torque
/// limit in N·m; for a DC-motor voltage it is `kt / Rm` and the limit is the voltage (V) whose
/// stall torque equals the torque limit.
///
/// ```
/// use furuta_core::control::{default_input_limit, default_torque_limit};
/// # furuta_core::pendulum! {
/// #     /// A Furuta pendulum driven by a DC motor.
/// #     pub model Driven {
/// #         parameters { m1: mass = 0.2, m2: mass = 0.1, L1: length = 0.3, L2: length = 0.25,
/// #                      kt: motor_constant = 0.042, km: motor_constant = 0.042, Rm: resistance = 8.4, g: real = 9.81 }
/// #         links { q1: S1, q2: S1 }
/// #         masses { a: m1 at L1 * C * q1, p: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2) }
/// #         gravity g;
/// #         motors { V on q1 (kt = kt, km = km, Rm = Rm) }
/// #     }
/// # }
/// let m = Driven::<f64>::default();
/// let volts = default_input_limit(&m).unwrap()[0];
/// assert!((volts * 0.042 / 8.4 - default_torque_limit(&m).unwrap()).abs() < 1e-12);
/// ```
///
/// # Errors
/// Those of [`default_torque_limit`]; [`ControlError::NoInput`] when an input exerts no force at
/// the inverted equilibrium.
pub fn default_input_limit<M, const NQ: usize, const NU: usize>(
    model: &M,
) -> Result<SVector<f64, NU>, ControlError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    use crate::analysis::Equilibrium;
    let torque = default_torque_limit(model)?;
    let up = Equilibrium::inverted(model).map_err(ControlError::Analysis)?;
    let mut limit = SVector::<f64, NU>::zeros();
    let g = model.input_matrix(&up.q);
    for j in 0..NU {
        let gain = g.column(j).norm();
        if !(gain.is_finite() && gain > 0.0) {
            return Err(ControlError::NoInput);
        }
        limit[j] = torque / gain;
    }
    Ok(limit)
}
