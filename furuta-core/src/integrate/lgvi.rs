//! A Lie group variational integrator for chains of links on S¹ and S².

use nalgebra::{SMatrix, SVector, Vector3};

use super::diagnostics::{EnergyCheck, NewtonStats, Tracker};
use super::{drive_fixed, input, IntegrateError, Run, Stepper};
use crate::model::{Manifold, Model};
use crate::state::{measure, offsets, LinkErrors, State};

/// Residual below `NEWTON_TOLERANCE · ε · (size of its terms)` counts as round-off (sizes as
/// largest components).
const NEWTON_TOLERANCE: f64 = 16.0;

/// The Lie group variational integrator with fixed step `h`.
///
/// # Discrete mechanics
///
/// In the manner of Lee, Leok and McClamroch ("Lagrangian mechanics and variational integrators
/// on two-spheres", IJNME 79, 2009, arXiv 0707.0022), each link moves over a step by a rotation:
/// on S¹ `q_{k+1} = R(θ) q_k`, on S² `q_{k+1} = exp(ξ̂) q_k` with a rotation vector `ξ ⊥ q_k`,
/// so `|q_{k+1}| = 1` by construction. Writing `w` for the tangent displacement at `q_k` (the
/// unknowns: `θ` on S¹, the two coordinates of `ξ × q_k` in an orthonormal basis of the tangent
/// plane on S²), `q_{k+1} = cos|w| q_k + (sin|w|/|w|) w`.
///
/// The paper's discrete Lagrangian assumes a constant inertia. Here the mass matrix depends on
/// the configuration, so the integrator uses a general symmetric discrete Lagrangian:
///
/// ```text
/// L_d(q_k, q_{k+1}) = h T(q̃, v) − (h/2) (U(q_k) + U(q_{k+1})),   T(q, v) = ½ vᵀ M(q) v,
/// v = (q_{k+1} − q_k)/h,   q̃ = link-wise normalised (q_k + q_{k+1})/2.
/// ```
///
/// Normalising the midpoint keeps `q̃` on the manifold, and `v` is tangent there (the chord of a
/// circle is orthogonal to its midpoint), so the generated `mass_matrix` and `kinetic_gradient`
/// are evaluated on the tangent bundle, where they are exact. With `c_i = |(q_k + q_{k+1})_i / 2|`
/// and `P̃_i = I − q̃_i q̃_iᵀ`,
///
/// ```text
/// D1 L_d = (h/2) P̃ K(q̃, v)/c − M(q̃) v − (h/2) ∇U(q_k),
/// D2 L_d = (h/2) P̃ K(q̃, v)/c + M(q̃) v − (h/2) ∇U(q_{k+1}),
/// ```
///
/// link by link, with `K = ∂T/∂q` at fixed `v` (`kinetic_gradient`). Inputs, motors and joint
/// friction enter by the discrete Lagrange–d'Alembert principle with the trapezoidal forces
/// `f⁻_k = (h/2) F(q_k, v, ū)`, `f⁺_k = (h/2) F(q_{k+1}, v, ū)`, `F` = `generalized_force`, the
/// input `ū = u(t_k + h/2, q̃, v)` taken at the midpoint and the velocity of velocity-dependent
/// forces (friction, a motor's back-EMF) the step's midpoint velocity `v`, so that `f⁻` depends on
/// the unknown step and is part of the implicit equation; the step stays symmetric (order 2), and
/// the work of the discrete forces is the midpoint rule for `∫ τ · q̇ dt`. The variations `δq_i = η_i × q_i` span the tangent space, so the
/// discrete Euler–Lagrange equations are the tangential projections at `q_k` of
///
/// ```text
/// p_k + D1 L_d(q_k, q_{k+1}) + f⁻_k = 0,      p_{k+1} = D2 L_d(q_k, q_{k+1}) + f⁺_k,
/// ```
///
/// with `p_k` the discrete momentum (a covector, stored by its tangential part). The first is
/// solved for `w` by Newton iteration until the residual is at round-off (below 16 ε times the
/// size of its terms, or until the update itself is at round-off): analytic Jacobian, from the
/// generated derivatives of `mass_matrix` and `kinetic_gradient` (`momentum_jacobian`,
/// `kinetic_gradient_jacobians`) with the midpoint input held fixed, formed at the warm start
/// and reused while the iteration contracts at least tenfold; warm start
/// from the Taylor step `h q̇_k + (h²/2) q̈_k` (one evaluation of the forward dynamics and of the
/// control at `(t_k, q_k, q̇_k)`), which is within O(h³) of the solution, so about two iterations
/// per step suffice at moderate step sizes. The second equation is explicit. The chord `q_{k+1} − q_k = −2 sin²(|w|/2) q_k + (sin|w|/|w|) w`
/// is computed without cancellation, so the residual's round-off is ε relative to its terms.
/// The initial momentum is the continuous Legendre transform `p_0 = M(q_0) q̇_0`, and the
/// velocity reported at every step is its inverse: the tangent `q̇_k` with
/// `(I − q qᵀ) M(q_k) q̇_k = p_k`.
///
/// `L_d(a, b) = L_d(b, a)`, so the method is symmetric: order 2 and time-reversible. It is
/// variational, so symplectic with a bounded energy error, and `L_d` is invariant under any
/// rotation that leaves the Lagrangian invariant, so the corresponding momentum (e.g. the
/// angular momentum about the vertical of an unforced Furuta pendulum) is conserved to
/// round-off. After each step the links are renormalised to remove the round-off of the rotation
/// (about 10⁻¹⁶ per step; recorded in
/// [`Diagnostics::unprojected`](super::Diagnostics::unprojected)).
///
/// # Example
///
/// ```
/// use furuta_core::integrate::{EnergyCheck, FixedStep, Lgvi, zero_input};
/// use furuta_core::state::State;
/// use furuta_core::nalgebra::Vector2;
/// furuta_core::pendulum! {
///     /// A planar pendulum swinging in the vertical x–z plane.
///     pub model Planar {
///         parameters { m: mass = 1.0, l: length = 0.5, g: real = 9.81 }
///         links { q: S1 }
///         masses { bob: m at l * (e1^T * q) * e1 + l * (e2^T * q) * e3 }
///         gravity g;
///     }
/// }
/// let p = Planar::default();
/// let s0 = State::for_model(&p, Vector2::new(1.0, 0.0), Vector2::zeros()).unwrap();
/// let run = Lgvi::new(0.01)
///     .with_energy(EnergyCheck::EveryStep)
///     .integrate_steps(&p, &s0, 0.0, 10_000, zero_input, |_, _| {})
///     .unwrap();
/// let d = run.diagnostics;
/// // 100 s of swinging: the energy error stays small and bounded at every step, the link
/// // stays unit.
/// assert!(d.energy.max_rel < 1e-3);
/// assert!(d.constraints.norm < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lgvi {
    /// Step size.
    pub h: f64,
    /// Newton iterations allowed per step before the run fails.
    pub max_iterations: u32,
    /// Where the diagnostics measure the energy.
    pub energy: EnergyCheck,
}

impl Lgvi {
    /// The integrator with step `h` (validated when a run starts), at most 50 Newton
    /// iterations per step, measuring the energy at the two ends of a run
    /// ([`EnergyCheck::Ends`]).
    #[must_use]
    pub const fn new(h: f64) -> Self {
        Self {
            h,
            max_iterations: 50,
            energy: EnergyCheck::Ends,
        }
    }

    /// The same, measuring the energy where `energy` says.
    #[must_use]
    pub const fn with_energy(self, energy: EnergyCheck) -> Self {
        Self { energy, ..self }
    }

    /// The same with another limit on Newton iterations per step.
    #[must_use]
    pub const fn with_max_iterations(self, max_iterations: u32) -> Self {
        Self {
            max_iterations,
            ..self
        }
    }
}

/// Orthonormal frame of the ambient space adapted to `q`, block-diagonal by link: for each link
/// its tangent basis first (one vector on S¹, two on S²), then `q_i` itself (the normal slot).
#[inline(always)]
fn frame<const NQ: usize>(manifolds: &[Manifold], q: &SVector<f64, NQ>) -> SMatrix<f64, NQ, NQ> {
    let mut f = SMatrix::<f64, NQ, NQ>::zeros();
    for (_, o, m) in offsets(manifolds) {
        match m {
            Manifold::S1 => {
                let (x, y) = (q[o], q[o + 1]);
                f[(o, o)] = -y;
                f[(o + 1, o)] = x;
                f[(o, o + 1)] = x;
                f[(o + 1, o + 1)] = y;
            }
            Manifold::S2 => {
                let qi = Vector3::new(q[o], q[o + 1], q[o + 2]);
                let j = qi.iamin();
                let mut b1 = -qi * qi[j];
                b1[j] += 1.0;
                b1.unscale_mut(b1.norm());
                let b2 = qi.cross(&b1);
                for r in 0..3 {
                    f[(o + r, o)] = b1[r];
                    f[(o + r, o + 1)] = b2[r];
                    f[(o + r, o + 2)] = qi[r];
                }
            }
        }
    }
    f
}

/// `true` at the normal slot of every link.
const fn normal_slots<const NQ: usize>(manifolds: &[Manifold]) -> [bool; NQ] {
    let mut n = [false; NQ];
    let (mut i, mut o) = (0, 0);
    while i < manifolds.len() {
        o += manifolds[i].ambient();
        n[o - 1] = true;
        i += 1;
    }
    n
}

/// Below this rotation angle the chord coefficients and `β` are evaluated by their series
/// instead of `sin_cos` (a step of a link rarely turns farther: `h |q̇|`).
const SERIES_BELOW: f64 = 0.1;

/// `(1 − cos φ, sin φ / φ)`: by their series below [`SERIES_BELOW`] (seven terms each; the first
/// omitted ones, `φ¹⁶/16!` against `φ²/2` and `φ¹⁴/15!` against 1, are below 10⁻²² relative
/// there), else from one `sin_cos` of `φ/2`.
#[inline]
fn chord_coefficients(phi: f64) -> (f64, f64) {
    if phi < SERIES_BELOW {
        let x = phi * phi;
        // 1 − cos φ = (φ²/2) Σ_k (−1)^k 2 φ^{2k} / (2k+2)!, sin φ / φ = Σ_k (−1)^k φ^{2k} / (2k+1)!.
        let c = 1.0
            - x / 12.0
                * (1.0
                    - x / 30.0
                        * (1.0
                            - x / 56.0 * (1.0 - x / 90.0 * (1.0 - x / 132.0 * (1.0 - x / 182.0)))));
        let s = 1.0
            - x / 6.0
                * (1.0
                    - x / 20.0
                        * (1.0
                            - x / 42.0 * (1.0 - x / 72.0 * (1.0 - x / 110.0 * (1.0 - x / 156.0)))));
        (0.5 * x * c, s)
    } else {
        let (s, c) = (0.5 * phi).sin_cos();
        (2.0 * s * s, 2.0 * s * c / phi)
    }
}

/// `a b` for a block-diagonal `b` (one block per link; the entries outside the blocks are not
/// read).
#[inline(always)]
fn right_block_mul<const NQ: usize>(
    manifolds: &[Manifold],
    a: &SMatrix<f64, NQ, NQ>,
    b: &SMatrix<f64, NQ, NQ>,
) -> SMatrix<f64, NQ, NQ> {
    let mut out = SMatrix::<f64, NQ, NQ>::zeros();
    for (_, o, m) in offsets(manifolds) {
        let n = m.ambient();
        for c in 0..n {
            for r in 0..NQ {
                let mut acc = 0.0;
                for k in 0..n {
                    acc += a[(r, o + k)] * b[(o + k, o + c)];
                }
                out[(r, o + c)] = acc;
            }
        }
    }
    out
}

/// `β(φ) = (φ cos φ − sin φ)/φ³`, the derivative of `sin φ / φ` divided by `φ`; by its series
/// below [`SERIES_BELOW`] (six terms, `Σ_k (−1)^k 2k φ^{2k−2} / (2k+1)!`; the first omitted
/// one is below 10⁻²² relative there), where the closed form cancels.
#[inline]
fn chord_beta(phi: f64) -> f64 {
    if phi < SERIES_BELOW {
        let x = phi * phi;
        -1.0 / 3.0
            * (1.0
                - x / 10.0
                    * (1.0 - x / 28.0 * (1.0 - x / 54.0 * (1.0 - x / 88.0 * (1.0 - x / 130.0)))))
    } else {
        let (s, c) = phi.sin_cos();
        (phi * c - s) / (phi * phi * phi)
    }
}

/// Removes the normal component of every link of `p` at `q` (unit links).
#[inline(always)]
fn tangential<const NQ: usize>(
    manifolds: &[Manifold],
    q: &SVector<f64, NQ>,
    mut p: SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    for (_, o, m) in offsets(manifolds) {
        let n = m.ambient();
        let d = q.rows(o, n).dot(&p.rows(o, n));
        p.rows_mut(o, n).axpy(-d, &q.rows(o, n), 1.0);
    }
    p
}

/// The tangent slots of the frame coordinates: for each, its index and the offset and size of
/// its link's block. Every matrix the step solves is the identity on the normal slots, with a
/// zero right-hand side there, so only the `dof × dof` block of the tangent slots is factored.
#[derive(Clone, Copy)]
struct Slots<const NQ: usize> {
    /// Index of each tangent slot (the first `dof` entries).
    index: [usize; NQ],
    /// `(offset, size)` of the link block of each tangent slot.
    block: [(usize, usize); NQ],
    /// Number of tangent slots (the dimension of the manifold).
    dof: usize,
}

impl<const NQ: usize> Slots<NQ> {
    const fn new(manifolds: &[Manifold]) -> Self {
        let mut me = Self {
            index: [0; NQ],
            block: [(0, 0); NQ],
            dof: 0,
        };
        let (mut i, mut o) = (0, 0);
        while i < manifolds.len() {
            let m = manifolds[i];
            let mut k = 0;
            while k < m.dim() {
                me.index[me.dof] = o + k;
                me.block[me.dof] = (o, m.ambient());
                me.dof += 1;
                k += 1;
            }
            o += m.ambient();
            i += 1;
        }
        me
    }
}

/// LU factorisation with partial pivoting of the tangent block of a Newton matrix (nalgebra's
/// needs type-level dimensions that a generic `NQ` does not provide).
struct Lu<const NQ: usize> {
    /// The factors, in the leading `dof × dof` block.
    a: SMatrix<f64, NQ, NQ>,
    perm: [usize; NQ],
}

impl<const NQ: usize> Lu<NQ> {
    /// Factors the tangent block of `j`; `None` when a pivot vanishes or is not finite.
    #[inline(always)]
    fn new(j: &SMatrix<f64, NQ, NQ>, slots: &Slots<NQ>) -> Option<Self> {
        let n = slots.dof;
        let mut a = SMatrix::<f64, NQ, NQ>::zeros();
        for r in 0..n {
            for c in 0..n {
                a[(r, c)] = j[(slots.index[r], slots.index[c])];
            }
        }
        let mut perm = [0usize; NQ];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..n {
            let (mut piv, mut best) = (k, a[(k, k)].abs());
            for i in k + 1..n {
                if a[(i, k)].abs() > best {
                    piv = i;
                    best = a[(i, k)].abs();
                }
            }
            if best == 0.0 || !best.is_finite() {
                return None;
            }
            if piv != k {
                a.swap_rows(piv, k);
                perm.swap(piv, k);
            }
            let d = a[(k, k)];
            for i in k + 1..n {
                let l = a[(i, k)] / d;
                a[(i, k)] = l;
                for j in k + 1..n {
                    a[(i, j)] -= l * a[(k, j)];
                }
            }
        }
        Some(Self { a, perm })
    }

    /// Solves `J x = b` for a `b` that is zero on the normal slots (so is `x`).
    #[inline(always)]
    fn solve(&self, b: &SVector<f64, NQ>, slots: &Slots<NQ>) -> SVector<f64, NQ> {
        let n = slots.dof;
        let mut x = SVector::<f64, NQ>::zeros();
        for i in 0..n {
            x[i] = b[slots.index[self.perm[i]]];
        }
        for i in 0..n {
            for j in 0..i {
                x[i] -= self.a[(i, j)] * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in i + 1..n {
                x[i] -= self.a[(i, j)] * x[j];
            }
            x[i] /= self.a[(i, i)];
        }
        let mut out = SVector::<f64, NQ>::zeros();
        for i in 0..n {
            out[slots.index[i]] = x[i];
        }
        out
    }
}

/// `F w` for the block-diagonal frame `F` (only the link blocks are read).
#[inline(always)]
fn frame_mul<const NQ: usize>(
    manifolds: &[Manifold],
    f: &SMatrix<f64, NQ, NQ>,
    w: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut out = SVector::<f64, NQ>::zeros();
    for (_, o, m) in offsets(manifolds) {
        let n = m.ambient();
        for r in 0..n {
            let mut acc = 0.0;
            for c in 0..n {
                acc += f[(o + r, o + c)] * w[o + c];
            }
            out[o + r] = acc;
        }
    }
    out
}

/// `Fᵀ x` for the block-diagonal frame `F`, set to zero on the normal slots.
#[inline(always)]
fn frame_tr_mul<const NQ: usize>(
    slots: &Slots<NQ>,
    f: &SMatrix<f64, NQ, NQ>,
    x: &SVector<f64, NQ>,
) -> SVector<f64, NQ> {
    let mut out = SVector::<f64, NQ>::zeros();
    for i in 0..slots.dof {
        let (c, (o, n)) = (slots.index[i], slots.block[i]);
        let mut acc = 0.0;
        for k in 0..n {
            acc += f[(o + k, c)] * x[o + k];
        }
        out[c] = acc;
    }
    out
}

/// One evaluation of the discrete Euler–Lagrange residual.
struct Eval<const NQ: usize, const NU: usize> {
    /// Residual in frame coordinates (zero at the normal slots).
    r: SVector<f64, NQ>,
    /// Size of the terms that make up the residual.
    scale: f64,
    /// `q_{k+1}` before renormalisation.
    q1: SVector<f64, NQ>,
    /// `(h/2) P̃ K(q̃, v)/c`.
    hkp: SVector<f64, NQ>,
    /// `M(q̃) v`.
    mv: SVector<f64, NQ>,
    /// Midpoint input.
    u: SVector<f64, NU>,
    /// The tangent displacement `W = F w` (ambient).
    disp: SVector<f64, NQ>,
    /// The normalised midpoint `q̃`.
    qt: SVector<f64, NQ>,
    /// `v = (q_{k+1} − q_k)/h`.
    v: SVector<f64, NQ>,
    /// `1/c_i` of each link, repeated over its components.
    inv_c: SVector<f64, NQ>,
    /// `M(q̃)`.
    m: SMatrix<f64, NQ, NQ>,
    /// `K(q̃, v)` (before the projection).
    k: SVector<f64, NQ>,
}

struct LgviStepper<'a, M, C, const NQ: usize> {
    model: &'a M,
    control: &'a C,
    max_iterations: u32,
    /// Configuration (unit links).
    q: SVector<f64, NQ>,
    /// Frame at `q`.
    frame: SMatrix<f64, NQ, NQ>,
    /// Tangential part of the discrete momentum at `q`.
    p: SVector<f64, NQ>,
    /// Velocity from the inverse Legendre transform of `p`.
    qd: SVector<f64, NQ>,
    newton: NewtonStats,
}

impl<M, C, const NQ: usize, const NU: usize> LgviStepper<'_, M, C, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    /// The tangent slots of the model's layout (a constant, so the loops over links unroll).
    const SLOTS: Slots<NQ> = Slots::new(M::MANIFOLDS);
    /// The normal slots of the model's layout.
    const NORMAL: [bool; NQ] = normal_slots(M::MANIFOLDS);

    /// The tangent displacement `W` (ambient) for frame coordinates `w`, and the chord
    /// `q_{k+1} − q_k = −2 sin²(|w|/2) q_k + (sin|w|/|w|) W`, computed without cancellation.
    #[inline(always)]
    fn rotate(&self, w: &SVector<f64, NQ>) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        let disp = frame_mul(M::MANIFOLDS, &self.frame, w);
        let mut chord = SVector::<f64, NQ>::zeros();
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            let (one_minus_cos, sinc) = chord_coefficients(disp.rows(o, n).norm());
            let mut l = chord.rows_mut(o, n);
            l.axpy(-one_minus_cos, &self.q.rows(o, n), 0.0);
            l.axpy(sinc, &disp.rows(o, n), 1.0);
        }
        (disp, chord)
    }

    #[inline]
    fn residual(
        &self,
        t: f64,
        h: f64,
        w: &SVector<f64, NQ>,
        grad_u0: &SVector<f64, NQ>,
    ) -> Result<Eval<NQ, NU>, IntegrateError> {
        let (disp, chord) = self.rotate(w);
        let q1 = self.q + chord;
        let v = chord / h;
        let mut qt = self.q + chord * 0.5;
        let mut inv_c = SVector::<f64, NQ>::zeros();
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            let c = qt.rows(o, n).norm();
            qt.rows_mut(o, n).unscale_mut(c);
            inv_c.rows_mut(o, n).fill(1.0 / c);
        }
        let m = self.model.mass_matrix(&qt);
        let mv = m * v;
        let k = self.model.kinetic_gradient(&qt, &v);
        let hkp = tangential(M::MANIFOLDS, &qt, k).component_mul(&inv_c) * (0.5 * h);
        let u = input(self.control, t + 0.5 * h, &qt, &v)?;
        let f0 = self.model.generalized_force(&self.q, &v, &u) * (0.5 * h);
        let hg = grad_u0 * (0.5 * h);
        let full = self.p + hkp - mv - hg + f0;
        let r = frame_tr_mul(&Self::SLOTS, &self.frame, &full);
        let scale = self.p.amax() + mv.amax() + hkp.amax() + hg.amax() + f0.amax();
        Ok(Eval {
            r,
            scale,
            q1,
            hkp,
            mv,
            u,
            disp,
            qt,
            v,
            inv_c,
            m,
            k,
        })
    }

    /// Jacobian `∂r/∂w` of the residual in frame coordinates at the evaluation `e`, analytic
    /// (identity on the normal slots). The midpoint input is held at its value in `e`: the
    /// control closure cannot be differentiated, so its dependence on the state is frozen within
    /// a step (Newton's fixed point is the same; with a state feedback the convergence is then
    /// linear, at a rate of order `h²` times the feedback gain).
    ///
    /// With `X = ∂chord/∂w` (link by link `(b I − b q Wᵀ + β W Wᵀ) F`, `b = sin φ/φ`,
    /// `β = (φ cos φ − sin φ)/φ³`, `φ = |W|`), `∂v/∂w = X/h`, `∂c_i/∂w = q̃_iᵀ X_i / 2`,
    /// `∂q̃_i/∂w = P̃_i X_i / (2 c_i)`:
    /// `∂(M v) = (∂(M q̇)/∂q) ∂q̃ + M X/h` and `∂K = (∂K/∂q) ∂q̃ + (∂K/∂q̇) X/h` from the
    /// generated `momentum_jacobian` and `kinetic_gradient_jacobians`, then the product rule
    /// through `(h/2) P̃ K / c`. All of these are evaluated along a curve in `TQ` (`q̃` unit, `v`
    /// tangent at it for every `w`), where the derivatives of the emitted extensions are exact.
    #[inline]
    fn jacobian(&self, h: f64, e: &Eval<NQ, NU>) -> SMatrix<f64, NQ, NQ> {
        // Every factor but the mass-matrix and kinetic-gradient derivatives is block-diagonal
        // by link, so the Jacobian is assembled as Fᵀ T X with X = (∂chord/∂W) F and
        // T = ∂(hkp − mv)/∂chord: only products of a dense matrix with a block-diagonal one.
        //
        let (x, d) = self.chord_derivatives(e);
        // ∂(M v)/∂chord = (∂(M q̇)/∂q) D + M / h, ∂K/∂chord = (∂K/∂q) D + (∂K/∂q̇) / h.
        let ih = 1.0 / h;
        let g_mv = right_block_mul(M::MANIFOLDS, &self.model.momentum_jacobian(&e.qt, &e.v), &d)
            + e.m * ih;
        let (kq, kv) = self.model.kinetic_gradient_jacobians(&e.qt, &e.v);
        let g_k = right_block_mul(M::MANIFOLDS, &kq, &d) + kv * ih;
        // ∂((h/2) P̃ K / c)/∂chord per link, from d(P̃ k) = P̃ dk − dq̃ (q̃ᵀ k) − q̃ (kᵀ dq̃) and
        // d(1/c) = −dc / c²: rows (h/2)/c [P̃ G_k] on every column, plus, in the link's own
        // columns, (h/2)/c [−(q̃ᵀk) D − q̃ (kᵀ D) − (P̃ k) q̃ᵀ / (2c)].
        // The forcing (h/2) F(q_k, v, ū) depends on the step through v = chord / h (friction,
        // back-EMF): ∂/∂chord = ½ ∂F/∂q̇, the input held fixed like the rest of the step.
        let fv = self
            .model
            .generalized_force_velocity_jacobian(&self.q, &e.v, &e.u);
        let mut t = fv * 0.5 - g_mv;
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            let qt = e.qt.rows(o, n);
            let ki = e.k.rows(o, n);
            let qk = qt.dot(&ki);
            let s = 0.5 * h * e.inv_c[o];
            for c in 0..NQ {
                let mut proj = 0.0;
                for r in 0..n {
                    proj += qt[r] * g_k[(o + r, c)];
                }
                for r in 0..n {
                    t[(o + r, c)] += s * (g_k[(o + r, c)] - qt[r] * proj);
                }
            }
            let half_ic = 0.5 * e.inv_c[o];
            for c in 0..n {
                // kᵀ D, column c.
                let mut kd = 0.0;
                for r in 0..n {
                    kd += ki[r] * d[(o + r, o + c)];
                }
                for r in 0..n {
                    let pk = ki[r] - qt[r] * qk;
                    t[(o + r, o + c)] +=
                        s * (-qk * d[(o + r, o + c)] - qt[r] * kd - pk * qt[c] * half_ic);
                }
            }
        }
        // J = Fᵀ T X; identity on the normal slots.
        self.in_frame(&right_block_mul(M::MANIFOLDS, &t, &x))
    }

    /// `X = (∂chord/∂W) F`, block-diagonal (zero columns at the normal slots), and
    /// `D = P̃ / (2c)`, with `∂q̃ = D X`, `∂c_i = q̃_iᵀ X_i / 2`, at the evaluation `e`.
    #[inline]
    fn chord_derivatives(&self, e: &Eval<NQ, NU>) -> (SMatrix<f64, NQ, NQ>, SMatrix<f64, NQ, NQ>) {
        let mut x = SMatrix::<f64, NQ, NQ>::zeros();
        let mut d = SMatrix::<f64, NQ, NQ>::zeros();
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            let wi = e.disp.rows(o, n);
            let phi = wi.norm();
            let (_, b) = chord_coefficients(phi);
            let beta = chord_beta(phi);
            let qi = self.q.rows(o, n);
            let qt = e.qt.rows(o, n);
            let half_ic = 0.5 * e.inv_c[o];
            // ∂chord_i/∂W_i = b I − b q Wᵀ + β W Wᵀ, times the link's frame block.
            for r in 0..n {
                for c in 0..n {
                    let identity = if r == c { 1.0 } else { 0.0 };
                    d[(o + r, o + c)] = half_ic * (identity - qt[r] * qt[c]);
                }
            }
            for r in 0..n {
                for c in 0..n {
                    let mut acc = 0.0;
                    for k in 0..n {
                        let mut dcw = -b * qi[r] * wi[k] + beta * wi[r] * wi[k];
                        if r == k {
                            dcw += b;
                        }
                        acc += dcw * self.frame[(o + k, o + c)];
                    }
                    x[(o + r, o + c)] = if Self::NORMAL[o + c] { 0.0 } else { acc };
                }
            }
        }
        (x, d)
    }

    /// `Fᵀ TX` (the rows in the links' frames) with the identity on the normal slots.
    #[inline]
    fn in_frame(&self, tx: &SMatrix<f64, NQ, NQ>) -> SMatrix<f64, NQ, NQ> {
        let mut j = SMatrix::<f64, NQ, NQ>::zeros();
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            for r in 0..n {
                for c in 0..NQ {
                    let mut acc = 0.0;
                    for k in 0..n {
                        acc += self.frame[(o + k, o + r)] * tx[(o + k, c)];
                    }
                    j[(o + r, c)] = acc;
                }
            }
        }
        for (s, &is_normal) in Self::NORMAL.iter().enumerate() {
            if is_normal {
                j.row_mut(s).fill(0.0);
                j[(s, s)] = 1.0;
            }
        }
        j
    }

    /// Inverse Legendre transform at `q` with frame `f`: the tangent `q̇` with
    /// `(I − q qᵀ) M(q) q̇ = p`.
    #[inline]
    fn velocity(
        &self,
        t: f64,
        q: &SVector<f64, NQ>,
        f: &SMatrix<f64, NQ, NQ>,
        p: &SVector<f64, NQ>,
    ) -> Result<SVector<f64, NQ>, IntegrateError> {
        // The tangent block A = Bᵀ M B of the frame's tangent columns B, and Bᵀ p, with the
        // block structure of F; then a Cholesky factorisation of A.
        let mass = self.model.mass_matrix(q);
        let sl = &Self::SLOTS;
        let n = sl.dof;
        let mut mb = SMatrix::<f64, NQ, NQ>::zeros();
        for c in 0..n {
            let (col, (o, len)) = (sl.index[c], sl.block[c]);
            for r in 0..NQ {
                let mut acc = 0.0;
                for k in 0..len {
                    acc += mass[(r, o + k)] * f[(o + k, col)];
                }
                mb[(r, c)] = acc;
            }
        }
        let mut a = SMatrix::<f64, NQ, NQ>::zeros();
        let mut x = SVector::<f64, NQ>::zeros();
        for r in 0..n {
            let (row, (o, len)) = (sl.index[r], sl.block[r]);
            for c in 0..=r {
                let mut acc = 0.0;
                for k in 0..len {
                    acc += f[(o + k, row)] * mb[(o + k, c)];
                }
                a[(r, c)] = acc;
            }
            let mut acc = 0.0;
            for k in 0..len {
                acc += f[(o + k, row)] * p[o + k];
            }
            x[r] = acc;
        }
        // A = L Lᵀ in the lower triangle, then L Lᵀ x = Bᵀ p.
        for j in 0..n {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= a[(j, k)] * a[(j, k)];
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(IntegrateError::SingularMassMatrix { t });
            }
            let l = d.sqrt();
            a[(j, j)] = l;
            for i in j + 1..n {
                let mut acc = a[(i, j)];
                for k in 0..j {
                    acc -= a[(i, k)] * a[(j, k)];
                }
                a[(i, j)] = acc / l;
            }
        }
        for i in 0..n {
            for k in 0..i {
                x[i] -= a[(i, k)] * x[k];
            }
            x[i] /= a[(i, i)];
        }
        for i in (0..n).rev() {
            for k in i + 1..n {
                x[i] -= a[(k, i)] * x[k];
            }
            x[i] /= a[(i, i)];
        }
        // q̇ = B x.
        let mut qd = SVector::<f64, NQ>::zeros();
        for c in 0..n {
            let (col, (o, len)) = (sl.index[c], sl.block[c]);
            for k in 0..len {
                qd[o + k] += f[(o + k, col)] * x[c];
            }
        }
        Ok(qd)
    }
}

impl<M, C, const NQ: usize, const NU: usize> Stepper<NQ> for LgviStepper<'_, M, C, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
    C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
{
    fn step(
        &mut self,
        t: f64,
        h: f64,
        tracker: &mut Tracker,
    ) -> Result<LinkErrors, IntegrateError> {
        let grad_u0 = self.model.potential_gradient(&self.q);
        // Warm start: the Taylor step q + h q̇ + (h²/2) q̈ read in the tangent frame (within
        // O(h³) of the solution).
        let u0 = input(self.control, t, &self.q, &self.qd)?;
        let qdd = self.model.forward_dynamics(&self.q, &self.qd, &u0);
        let mut w = frame_tr_mul(
            &Self::SLOTS,
            &self.frame,
            &(self.qd * h + qdd * (0.5 * h * h)),
        );
        let mut e = self.residual(t, h, &w, &grad_u0)?;
        tracker.diag.evaluations += 1;
        let mut iterations = 0u32;
        let mut lu = None;
        let mut refresh = true;
        loop {
            let rel = e.r.amax() / e.scale.max(f64::MIN_POSITIVE);
            if rel <= NEWTON_TOLERANCE * f64::EPSILON || e.r.amax() == 0.0 {
                self.newton.max_relative_residual = self.newton.max_relative_residual.max(rel);
                break;
            }
            if iterations >= self.max_iterations || !rel.is_finite() {
                return Err(IntegrateError::NewtonFailed {
                    t,
                    iterations,
                    relative_residual: rel,
                });
            }
            if refresh || lu.is_none() {
                let j = self.jacobian(h, &e);
                lu = Lu::new(&j, &Self::SLOTS);
                self.newton.jacobians += 1;
            }
            let dw = lu
                .as_ref()
                .map(|lu| lu.solve(&(-e.r), &Self::SLOTS))
                .ok_or(IntegrateError::NewtonFailed {
                    t,
                    iterations,
                    relative_residual: rel,
                })?;
            w += dw;
            iterations += 1;
            let next = self.residual(t, h, &w, &grad_u0)?;
            tracker.diag.evaluations += 1;
            // Reuse the Jacobian only while it contracts by at least 10 per iteration.
            refresh = next.r.amax() > 0.1 * e.r.amax();
            let stalled = dw.amax() <= 4.0 * f64::EPSILON * w.amax();
            e = next;
            if stalled {
                let rel = e.r.amax() / e.scale.max(f64::MIN_POSITIVE);
                self.newton.max_relative_residual = self.newton.max_relative_residual.max(rel);
                break;
            }
        }
        self.newton.total += u64::from(iterations);
        self.newton.max = self.newton.max.max(iterations);

        // The new configuration, renormalised to remove the rotation's round-off.
        let mut q1 = e.q1;
        let mut worst = 0.0f64;
        for (_, o, m) in offsets(M::MANIFOLDS) {
            let n = m.ambient();
            let norm = q1.rows(o, n).norm();
            worst = worst.max((norm - 1.0).abs());
            q1.rows_mut(o, n).unscale_mut(norm);
        }
        let f1 = self.model.generalized_force(&q1, &e.v, &e.u) * (0.5 * h);
        let hg1 = self.model.potential_gradient(&q1) * (0.5 * h);
        let p1 = tangential(M::MANIFOLDS, &q1, e.hkp + e.mv - hg1 + f1);
        let frame1 = frame(M::MANIFOLDS, &q1);
        let qd1 = self.velocity(t + h, &q1, &frame1, &p1)?;
        let errors = measure(M::MANIFOLDS, &q1, &qd1);
        tracker.unprojected(worst, errors.tangency);

        self.q = q1;
        self.frame = frame1;
        self.p = p1;
        self.qd = qd1;
        tracker.diag.newton = Some(self.newton);
        Ok(errors)
    }

    fn q(&self) -> &SVector<f64, NQ> {
        &self.q
    }

    fn qd(&self) -> &SVector<f64, NQ> {
        &self.qd
    }
}

super::fixed_step_integrator!(Lgvi);

impl Lgvi {
    #[allow(clippy::too_many_arguments)]
    fn run<M, C, O, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        initial: &State<NQ>,
        (t0, t_end): (f64, Option<f64>),
        h: f64,
        n: usize,
        control: &C,
        observer: O,
    ) -> Result<Run<NQ>, IntegrateError>
    where
        M: Model<NQ, NU, Scalar = f64>,
        C: Fn(f64, &SVector<f64, NQ>, &SVector<f64, NQ>) -> SVector<f64, NU>,
        O: FnMut(f64, &State<NQ>),
    {
        let manifolds = M::MANIFOLDS;
        let q = *initial.q();
        let qd = *initial.qd();
        let p = tangential(manifolds, &q, model.mass_matrix(&q) * qd);
        let mut stepper = LgviStepper {
            model,
            control,
            max_iterations: self.max_iterations,
            q,
            frame: frame(manifolds, &q),
            p,
            qd,
            newton: NewtonStats::default(),
        };
        let mut run = drive_fixed(
            model,
            &mut stepper,
            (t0, t_end),
            h,
            n,
            self.energy,
            observer,
        )?;
        run.diagnostics.newton = Some(stepper.newton);
        Ok(run)
    }
}
