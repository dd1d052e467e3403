//! What the generated forward dynamics is measured against, for the three paper models:
//!
//! - [`hand`]: the same global equations reduced by hand, as an engineer would write them;
//! - [`angles`]: the classical closed form in angle coordinates, with trigonometric functions;
//! - [`ad`]: a run-time route without code generation: automatic differentiation of the
//!   Lagrangian `L(q, q̇)` (num-dual hyper-dual numbers) and a dense LU solve (nalgebra);
//! - [`charts`]: the maps from angle states to ambient states that relate [`angles`] to the rest;
//! - [`states`]: deterministic random states.
//!
//! `tests/bench_baselines.rs` checks that all of them give the accelerations of the generated
//! code on random states.
//!
//! Notation: `S = [[0, −1], [1, 0]]`; on an S¹ link `q̇_i = ω_i S q_i` with
//! `ω_i = (S q_i)ᵀ q̇_i`, and `q̈_i = α_i S q_i − ω_i² q_i` with one tangential acceleration `α_i`.
//! Point masses only: `J = (m1 + m2) L1²`, `a = m2 L1 L2`, `b = m2 L2²`.

use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SMatrix, SVector, Vector1, Vector4, Vector5};

/// The global equations reduced by hand to the tangential unknowns.
pub mod hand {
    use super::*;

    /// Conventional Furuta pendulum, `q = (q1, q2) ∈ (S¹)²`.
    ///
    /// With `q2 = (p1, p2)`, the kinetic energy on the tangent bundle is
    /// `T = ½ (J + b p1²) ω1² − a p2 ω1 ω2 + ½ b ω2²` and `U = m2 g L2 p2`; the Euler–Lagrange
    /// equations in `(α1, α2)` form the symmetric 2×2 system
    ///
    /// ```text
    /// [ J + b p1²   −a p2 ] [α1]   [ u + 2 b p1 p2 ω1 ω2 + a p1 ω2² ]
    /// [ −a p2        b    ] [α2] = [ −b p1 p2 ω1² − m2 g L2 p1      ]
    /// ```
    ///
    /// solved by Cramer's rule (one division).
    #[inline]
    pub fn conventional(
        p: &Conventional,
        q: &Vector4<f64>,
        qd: &Vector4<f64>,
        input: &Vector1<f64>,
    ) -> Vector4<f64> {
        let (c1, s1, p1, p2) = (q[0], q[1], q[2], q[3]);
        let w1 = c1 * qd[1] - s1 * qd[0];
        let w2 = p1 * qd[3] - p2 * qd[2];
        let a = p.m2 * p.L1 * p.L2;
        let b = p.m2 * p.L2 * p.L2;
        let bp1 = b * p1;
        let a11 = (p.m1 + p.m2) * p.L1 * p.L1 + bp1 * p1;
        let a12 = -a * p2;
        let r1 = input[0] + (2.0 * bp1 * p2 * w1 + a * p1 * w2) * w2;
        let r2 = -(bp1 * p2 * w1 * w1 + p.m2 * p.g * p.L2 * p1);
        let inv_det = 1.0 / (a11 * b - a12 * a12);
        let al1 = (b * r1 - a12 * r2) * inv_det;
        let al2 = (a11 * r2 - a12 * r1) * inv_det;
        let (v1, v2) = (w1 * w1, w2 * w2);
        Vector4::new(
            -al1 * s1 - v1 * c1,
            al1 * c1 - v1 * s1,
            -al2 * p2 - v2 * p1,
            al2 * p1 - v2 * p2,
        )
    }

    /// Modified 2-DOF pendulum, `(S¹)²`. With `r = L1 + L2 p1` (the horizontal distance of the
    /// pendulum tip from the axis), `T = ½ (m1 L1² + m2 r²) ω1² + ½ b ω2²`: the mass matrix is
    /// diagonal and the two equations decouple:
    /// `α1 = (u + 2 m2 L2 r p2 ω1 ω2) / (m1 L1² + m2 r²)`, `α2 = −(r p2 ω1² + g p1) / L2`.
    #[inline]
    pub fn modified_2dof(
        p: &Modified2Dof,
        q: &Vector4<f64>,
        qd: &Vector4<f64>,
        input: &Vector1<f64>,
    ) -> Vector4<f64> {
        let (c1, s1, p1, p2) = (q[0], q[1], q[2], q[3]);
        let w1 = c1 * qd[1] - s1 * qd[0];
        let w2 = p1 * qd[3] - p2 * qd[2];
        let r = p.L1 + p.L2 * p1;
        let (v1, v2) = (w1 * w1, w2 * w2);
        let al1 =
            (input[0] + 2.0 * p.m2 * p.L2 * r * p2 * w1 * w2) / (p.m1 * p.L1 * p.L1 + p.m2 * r * r);
        let al2 = -(r * p2 * v1 + p.g * p1) / p.L2;
        Vector4::new(
            -al1 * s1 - v1 * c1,
            al1 * c1 - v1 * s1,
            -al2 * p2 - v2 * p1,
            al2 * p1 - v2 * p2,
        )
    }

    /// Modified 3-DOF pendulum, `S¹ × S²`, in the Lee–Leok–McClamroch ω-form: `q̇2 = ω × q2`
    /// with `ω ⊥ q2`, so `q̈2 = ω̇ × q2 − |ω|² q2` and `|ω| = |q̇2|`.
    ///
    /// The mass blocks are constant (`m11 = J I`, `m12 = a Cᵀ`, `m22 = b I`), so there is no
    /// Coriolis term. Crossing the second equation with `q2` gives
    /// `ω̇ = q2 × h`, `h = −(L1/L2) C (α1 S q1 − ω1² q1) − (g/L2) e3`; putting this into the first
    /// equation projected on `S q1` and simplifying the triple products (with
    /// `σ = q2ᵀ C S q1`, `ρ = q2ᵀ C q1`, `z = e3ᵀ q2`) leaves one scalar equation:
    ///
    /// ```text
    /// α1 = (u + m2 L1 σ (L1 ω1² ρ − g z + L2 |q̇2|²)) / (L1² (m1 + m2 σ²))
    /// ```
    #[inline]
    pub fn modified_3dof(
        p: &Modified3Dof,
        q: &Vector5<f64>,
        qd: &Vector5<f64>,
        input: &Vector1<f64>,
    ) -> Vector5<f64> {
        let (c1, s1) = (q[0], q[1]);
        let (x, y, z) = (q[2], q[3], q[4]);
        let w1 = c1 * qd[1] - s1 * qd[0];
        let v1 = w1 * w1;
        let v2 = qd[2] * qd[2] + qd[3] * qd[3] + qd[4] * qd[4];
        let sigma = y * c1 - x * s1;
        let rho = x * c1 + y * s1;
        let al1 = (input[0] + p.m2 * p.L1 * sigma * (p.L1 * v1 * rho - p.g * z + p.L2 * v2))
            / (p.L1 * p.L1 * (p.m1 + p.m2 * sigma * sigma));
        // h = −(L1/L2) C (α1 S q1 − ω1² q1) − (g/L2) e3.
        let k = p.L1 / p.L2;
        let h = [
            k * (al1 * s1 + v1 * c1),
            k * (v1 * s1 - al1 * c1),
            -p.g / p.L2,
        ];
        // ω̇ = q2 × h, then q̈2 = ω̇ × q2 − |ω|² q2.
        let wd = [
            y * h[2] - z * h[1],
            z * h[0] - x * h[2],
            x * h[1] - y * h[0],
        ];
        Vector5::new(
            -al1 * s1 - v1 * c1,
            al1 * c1 - v1 * s1,
            wd[1] * z - wd[2] * y - v2 * x,
            wd[2] * x - wd[0] * z - v2 * y,
            wd[0] * y - wd[1] * x - v2 * z,
        )
    }
}

/// The closed forms in angle coordinates (the point-mass lab models), derived from the
/// Lagrangian written in angles.
pub mod angles {
    use super::*;

    /// Conventional Furuta pendulum: arm angle `θ` about the vertical, pendulum angle `φ` from
    /// the upright in the plane orthogonal to the arm. Chart: `q1 = (cos θ, sin θ)`,
    /// `q2 = (sin φ, cos φ)`. Returns `(θ̈, φ̈)` for `x = (θ, φ)`, `xd = (θ̇, φ̇)`.
    ///
    /// `T = ½ (J + b sin²φ) θ̇² + a cos φ θ̇ φ̇ + ½ b φ̇²`, `U = m2 g L2 cos φ`:
    ///
    /// ```text
    /// (J + b sin²φ) θ̈ + a cos φ φ̈ + 2 b sin φ cos φ θ̇ φ̇ − a sin φ φ̇² = u
    /// a cos φ θ̈ + b φ̈ − b sin φ cos φ θ̇² − m2 g L2 sin φ = 0
    /// ```
    #[inline]
    pub fn conventional(p: &Conventional, x: &[f64; 2], xd: &[f64; 2], u: f64) -> [f64; 2] {
        let (s, c) = x[1].sin_cos();
        let (td, pd) = (xd[0], xd[1]);
        let a = p.m2 * p.L1 * p.L2;
        let b = p.m2 * p.L2 * p.L2;
        let m11 = (p.m1 + p.m2) * p.L1 * p.L1 + b * s * s;
        let m12 = a * c;
        let r1 = u - 2.0 * b * s * c * td * pd + a * s * pd * pd;
        let r2 = b * s * c * td * td + p.m2 * p.g * p.L2 * s;
        let inv_det = 1.0 / (m11 * b - m12 * m12);
        [
            (b * r1 - m12 * r2) * inv_det,
            (m11 * r2 - m12 * r1) * inv_det,
        ]
    }

    /// Modified 2-DOF pendulum: the pendulum angle `φ` from the upright in the vertical plane
    /// of the arm; same chart as [`conventional`]. With `r = L1 + L2 sin φ`,
    /// `T = ½ (m1 L1² + m2 r²) θ̇² + ½ b φ̇²`:
    ///
    /// ```text
    /// (m1 L1² + m2 r²) θ̈ + 2 m2 r L2 cos φ θ̇ φ̇ = u
    /// L2 φ̈ − r cos φ θ̇² − g sin φ = 0
    /// ```
    #[inline]
    pub fn modified_2dof(p: &Modified2Dof, x: &[f64; 2], xd: &[f64; 2], u: f64) -> [f64; 2] {
        let (s, c) = x[1].sin_cos();
        let (td, pd) = (xd[0], xd[1]);
        let r = p.L1 + p.L2 * s;
        [
            (u - 2.0 * p.m2 * r * p.L2 * c * td * pd) / (p.m1 * p.L1 * p.L1 + p.m2 * r * r),
            (r * c * td * td + p.g * s) / p.L2,
        ]
    }

    /// Modified 3-DOF pendulum: arm angle `θ`, pendulum polar angle `φ` from the upright and
    /// azimuth `ψ`; chart `q1 = (cos θ, sin θ)`, `q2 = (sin φ cos ψ, sin φ sin ψ, cos φ)`
    /// (singular at the poles `φ = 0, π`, the upright and hanging positions). Returns
    /// `(θ̈, φ̈, ψ̈)` for `x = (θ, φ, ψ)`.
    ///
    /// With `δ = ψ − θ`: `M = [[J, a cφ sδ, a sφ cδ], [·, b, 0], [·, 0, b s²φ]]`,
    /// `U = m2 g L2 cφ`, and the velocity terms
    /// `h1 = 2a cφ cδ φ̇ψ̇ − a sφ sδ (φ̇² + ψ̇²)`, `h2 = −a cφ cδ θ̇² − b sφ cφ ψ̇²`,
    /// `h3 = a sφ sδ θ̇² + 2b sφ cφ φ̇ψ̇`. The second and third equations give `φ̈` and `ψ̈` in
    /// terms of `θ̈`; the first then reads
    /// `(J − a² (c²φ s²δ + c²δ) / b) θ̈ = u − h1 − a cφ sδ (m2 g L2 sφ − h2) / b + a cδ (h3 / sφ) / b`.
    #[inline]
    pub fn modified_3dof(p: &Modified3Dof, x: &[f64; 3], xd: &[f64; 3], u: f64) -> [f64; 3] {
        let (sp, cp) = x[1].sin_cos();
        let (sd, cd) = (x[2] - x[0]).sin_cos();
        let (td, pd, yd) = (xd[0], xd[1], xd[2]);
        let a = p.m2 * p.L1 * p.L2;
        let b = p.m2 * p.L2 * p.L2;
        let j = (p.m1 + p.m2) * p.L1 * p.L1;
        let h1 = 2.0 * a * cp * cd * pd * yd - a * sp * sd * (pd * pd + yd * yd);
        let h2 = -a * cp * cd * td * td - b * sp * cp * yd * yd;
        // h3 / sin φ
        let h3s = a * sd * td * td + 2.0 * b * cp * pd * yd;
        let grav = p.m2 * p.g * p.L2 * sp;
        let m12 = a * cp * sd;
        let tdd = (u - h1 - m12 * (grav - h2) / b + a * cd * h3s / b)
            / (j - a * a * (cp * cp * sd * sd + cd * cd) / b);
        [
            tdd,
            (grav - h2 - m12 * tdd) / b,
            -(h3s + a * cd * tdd) / (b * sp),
        ]
    }
}

/// Maps from the angle charts of [`angles`] to ambient states and accelerations.
pub mod charts {
    use super::*;

    /// `(q, q̇, q̈)` of the (S¹)² models for `q1 = (cos θ, sin θ)`, `q2 = (sin φ, cos φ)`.
    pub fn s1s1(
        x: &[f64; 2],
        xd: &[f64; 2],
        xdd: &[f64; 2],
    ) -> (Vector4<f64>, Vector4<f64>, Vector4<f64>) {
        let (st, ct) = x[0].sin_cos();
        let (sp, cp) = x[1].sin_cos();
        let (td, pd) = (xd[0], xd[1]);
        let (tdd, pdd) = (xdd[0], xdd[1]);
        (
            Vector4::new(ct, st, sp, cp),
            Vector4::new(-st * td, ct * td, cp * pd, -sp * pd),
            Vector4::new(
                -ct * td * td - st * tdd,
                -st * td * td + ct * tdd,
                -sp * pd * pd + cp * pdd,
                -cp * pd * pd - sp * pdd,
            ),
        )
    }

    /// `(q, q̇, q̈)` of the S¹ × S² model for `q1 = (cos θ, sin θ)`,
    /// `q2 = n(φ, ψ) = (sin φ cos ψ, sin φ sin ψ, cos φ)`: with `e_φ = ∂n/∂φ` and
    /// `e_ψ = (−sin ψ, cos ψ, 0)`, `q̇2 = φ̇ e_φ + sin φ ψ̇ e_ψ` and
    /// `q̈2 = (φ̈ − sin φ cos φ ψ̇²) e_φ + (sin φ ψ̈ + 2 cos φ φ̇ ψ̇) e_ψ − (φ̇² + sin²φ ψ̇²) n`.
    pub fn s1s2(
        x: &[f64; 3],
        xd: &[f64; 3],
        xdd: &[f64; 3],
    ) -> (Vector5<f64>, Vector5<f64>, Vector5<f64>) {
        let (st, ct) = x[0].sin_cos();
        let (sp, cp) = x[1].sin_cos();
        let (sy, cy) = x[2].sin_cos();
        let (td, pd, yd) = (xd[0], xd[1], xd[2]);
        let (tdd, pdd, ydd) = (xdd[0], xdd[1], xdd[2]);
        let n = [sp * cy, sp * sy, cp];
        let ep = [cp * cy, cp * sy, -sp];
        let ey = [-sy, cy, 0.0];
        let (kp, ky, kn) = (
            pdd - sp * cp * yd * yd,
            sp * ydd + 2.0 * cp * pd * yd,
            pd * pd + sp * sp * yd * yd,
        );
        let v = |k: usize| pd * ep[k] + sp * yd * ey[k];
        let acc = |k: usize| kp * ep[k] + ky * ey[k] - kn * n[k];
        (
            Vector5::new(ct, st, n[0], n[1], n[2]),
            Vector5::new(-st * td, ct * td, v(0), v(1), v(2)),
            Vector5::new(
                -ct * td * td - st * tdd,
                -st * td * td + ct * tdd,
                acc(0),
                acc(1),
                acc(2),
            ),
        )
    }
}

/// Forward dynamics at run time, without generated code: the Lagrangian
/// `L(q, q̇) = Σ_a ½ m_a |ẋ_a|² − g Σ_a m_a e3ᵀ x_a` is built from the positions alone
/// (`ẋ_a` by forward-mode differentiation of `x_a(q + ε q̇)`), its partial Hessian
/// `∂²L/∂q̇ ∂(q, q̇)` and gradient `∂L/∂q` come from one evaluation in hyper-dual numbers, and
/// the projected Euler–Lagrange system
/// `(I − q_i q_iᵀ)(M q̈ + (∂²L/∂q̇∂q) q̇ − ∂L/∂q − τ)_i + q_i (q_iᵀ q̈_i + |q̇_i|²) = 0`
/// is solved for `q̈` by dense LU.
pub mod ad {
    use super::*;
    use furuta::nalgebra::{Const, DimMin};
    use furuta::nalgebra::{Const as AdConst, U1};
    use num_dual::{Derivative, Dual, DualNum, HyperDualVec};

    /// The scalar of one Lagrangian evaluation: derivatives along `q̇` (`NQ` directions) and
    /// along `(q, q̇)` (`N2 = 2 NQ` directions), and their mixed second derivatives.
    pub type Hd<const NQ: usize, const N2: usize> = HyperDualVec<f64, AdConst<NQ>, AdConst<N2>>;

    /// A chain of point masses on spheres, described by its positions only.
    pub trait Mechanism<const NQ: usize, const NM: usize> {
        /// Ambient dimension (2 or 3) of each link, in order.
        fn link_dims(&self) -> &[usize];
        /// The point masses.
        fn masses(&self) -> [f64; NM];
        /// The acceleration of gravity (along `−e3`).
        fn gravity(&self) -> f64;
        /// Positions of the masses, generic over the number type.
        fn positions<D: DualNum<Primitive = f64> + Copy>(&self, q: &[D; NQ]) -> [[D; 3]; NM];
        /// Generalized force of the inputs.
        fn generalized_force(&self, q: &SVector<f64, NQ>, input: &[f64]) -> SVector<f64, NQ> {
            let _ = (q, input);
            SVector::zeros()
        }
    }

    /// `(M, ∂²L/∂q̇∂q, ∂L/∂q)` at `(q, q̇)`.
    #[allow(clippy::type_complexity)]
    pub fn lagrangian_derivatives<M, const NQ: usize, const N2: usize, const NM: usize>(
        m: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
    ) -> (SMatrix<f64, NQ, NQ>, SMatrix<f64, NQ, NQ>, SVector<f64, NQ>)
    where
        M: Mechanism<NQ, NM>,
    {
        assert_eq!(N2, 2 * NQ, "N2 must be 2 NQ");
        let along_y = |k: usize| Derivative::derivative_generic(U1, AdConst::<N2>, k);
        let z: [Dual<Hd<NQ, N2>>; NQ] = std::array::from_fn(|k| {
            let qk = Hd::new(q[k], Derivative::none(), along_y(k), Derivative::none());
            let qdk = Hd::new(
                qd[k],
                Derivative::derivative_generic(AdConst::<NQ>, U1, k),
                along_y(NQ + k),
                Derivative::none(),
            );
            Dual::new(qk, qdk)
        });
        let x = m.positions(&z);
        let masses = m.masses();
        let g = m.gravity();
        let mut l = Hd::<NQ, N2>::from(0.0);
        for (xa, &ma) in x.iter().zip(&masses) {
            let v2 = xa[0].eps * xa[0].eps + xa[1].eps * xa[1].eps + xa[2].eps * xa[2].eps;
            l = l + v2 * (0.5 * ma) - xa[2].re * (g * ma);
        }
        let h = l.eps1eps2.unwrap_generic(AdConst::<NQ>, AdConst::<N2>);
        let dl = l.eps2.unwrap_generic(U1, AdConst::<N2>);
        let mass = SMatrix::<f64, NQ, NQ>::from_fn(|r, c| h[(r, NQ + c)]);
        let mixed = SMatrix::<f64, NQ, NQ>::from_fn(|r, c| h[(r, c)]);
        let dq = SVector::<f64, NQ>::from_fn(|r, _| dl[r]);
        (mass, mixed, dq)
    }

    /// Forward dynamics `q̈`; `None` when the linear system is singular.
    pub fn forward_dynamics<M, const NQ: usize, const N2: usize, const NM: usize>(
        m: &M,
        q: &SVector<f64, NQ>,
        qd: &SVector<f64, NQ>,
        input: &[f64],
    ) -> Option<SVector<f64, NQ>>
    where
        M: Mechanism<NQ, NM>,
        Const<NQ>: DimMin<Const<NQ>, Output = Const<NQ>>,
    {
        let (mass, mixed, dq) = lagrangian_derivatives::<M, NQ, N2, NM>(m, q, qd);
        let h = mixed * qd - dq - m.generalized_force(q, input);
        let mut k = SMatrix::<f64, NQ, NQ>::zeros();
        let mut rhs = SVector::<f64, NQ>::zeros();
        let mut off = 0;
        for &d in m.link_dims() {
            let block = off..off + d;
            let v2: f64 = block.clone().map(|s| qd[s] * qd[s]).sum();
            for r in block.clone() {
                for c in 0..NQ {
                    let normal: f64 = block.clone().map(|s| q[s] * mass[(s, c)]).sum();
                    k[(r, c)] = mass[(r, c)] - q[r] * normal;
                }
                for s in block.clone() {
                    k[(r, s)] += q[r] * q[s];
                }
                let normal: f64 = block.clone().map(|s| q[s] * h[s]).sum();
                rhs[r] = -(h[r] - q[r] * normal) - q[r] * v2;
            }
            off += d;
        }
        k.lu().solve(&rhs)
    }

    /// `u S q_1` on the arm (link 1) of the paper models.
    fn arm_torque<const NQ: usize>(q: &SVector<f64, NQ>, input: &[f64]) -> SVector<f64, NQ> {
        let mut f = SVector::zeros();
        f[0] = -input[0] * q[1];
        f[1] = input[0] * q[0];
        f
    }

    impl Mechanism<4, 2> for Conventional {
        fn link_dims(&self) -> &[usize] {
            &[2, 2]
        }
        fn masses(&self) -> [f64; 2] {
            [self.m1, self.m2]
        }
        fn gravity(&self) -> f64 {
            self.g
        }
        /// `x1 = L1 C q1`, `x2 = x1 + L2 ((e1ᵀ q2) C S q1 + D q2)`.
        fn positions<D: DualNum<Primitive = f64> + Copy>(&self, q: &[D; 4]) -> [[D; 3]; 2] {
            let zero = D::from(0.0);
            let x1 = [q[0] * self.L1, q[1] * self.L1, zero];
            let x2 = [
                x1[0] - q[2] * q[1] * self.L2,
                x1[1] + q[2] * q[0] * self.L2,
                q[3] * self.L2,
            ];
            [x1, x2]
        }
        fn generalized_force(&self, q: &SVector<f64, 4>, input: &[f64]) -> SVector<f64, 4> {
            arm_torque(q, input)
        }
    }

    impl Mechanism<4, 2> for Modified2Dof {
        fn link_dims(&self) -> &[usize] {
            &[2, 2]
        }
        fn masses(&self) -> [f64; 2] {
            [self.m1, self.m2]
        }
        fn gravity(&self) -> f64 {
            self.g
        }
        /// `x1 = L1 C q1`, `x2 = x1 + L2 ((e1ᵀ q2) C q1 + D q2)`.
        fn positions<D: DualNum<Primitive = f64> + Copy>(&self, q: &[D; 4]) -> [[D; 3]; 2] {
            let zero = D::from(0.0);
            let x1 = [q[0] * self.L1, q[1] * self.L1, zero];
            let x2 = [
                x1[0] + q[2] * q[0] * self.L2,
                x1[1] + q[2] * q[1] * self.L2,
                q[3] * self.L2,
            ];
            [x1, x2]
        }
        fn generalized_force(&self, q: &SVector<f64, 4>, input: &[f64]) -> SVector<f64, 4> {
            arm_torque(q, input)
        }
    }

    impl Mechanism<5, 2> for Modified3Dof {
        fn link_dims(&self) -> &[usize] {
            &[2, 3]
        }
        fn masses(&self) -> [f64; 2] {
            [self.m1, self.m2]
        }
        fn gravity(&self) -> f64 {
            self.g
        }
        /// `x1 = L1 C q1`, `x2 = x1 + L2 q2`.
        fn positions<D: DualNum<Primitive = f64> + Copy>(&self, q: &[D; 5]) -> [[D; 3]; 2] {
            let zero = D::from(0.0);
            let x1 = [q[0] * self.L1, q[1] * self.L1, zero];
            let x2 = [
                x1[0] + q[2] * self.L2,
                x1[1] + q[3] * self.L2,
                q[4] * self.L2,
            ];
            [x1, x2]
        }
        fn generalized_force(&self, q: &SVector<f64, 5>, input: &[f64]) -> SVector<f64, 5> {
            arm_torque(q, input)
        }
    }

    /// A chain of `NM` links of ambient dimension `NQ / NM` with a mass at each joint end:
    /// `x_a = Σ_{k≤a} L_k r(q_k)`, `r(q) = (q_1, 0, q_2)` on S¹ (the vertical x–z plane) and
    /// `r(q) = q` on S². Parameters are read from a model declared with `m1…mn, L1…Ln, g`.
    pub struct Chain<const NQ: usize, const NM: usize> {
        dims: [usize; NM],
        masses: [f64; NM],
        lengths: [f64; NM],
        g: f64,
    }

    impl<const NQ: usize, const NM: usize> Chain<NQ, NM> {
        /// The chain with the parameters of `model` (declared `m1…mn, L1…Ln, g`).
        pub fn of<T: furuta::Model<NQ, 0, Scalar = f64>>(model: &T) -> Self {
            let p = |i: usize| model.parameter(i).unwrap_or(f64::NAN);
            Chain {
                dims: [NQ / NM; NM],
                masses: std::array::from_fn(p),
                lengths: std::array::from_fn(|k| p(NM + k)),
                g: p(2 * NM),
            }
        }
    }

    impl<const NQ: usize, const NM: usize> Mechanism<NQ, NM> for Chain<NQ, NM> {
        fn link_dims(&self) -> &[usize] {
            &self.dims
        }
        fn masses(&self) -> [f64; NM] {
            self.masses
        }
        fn gravity(&self) -> f64 {
            self.g
        }
        fn positions<D: DualNum<Primitive = f64> + Copy>(&self, q: &[D; NQ]) -> [[D; 3]; NM] {
            let d = NQ / NM;
            let zero = D::from(0.0);
            let mut acc = [zero; 3];
            std::array::from_fn(|k| {
                let l = self.lengths[k];
                let o = k * d;
                let r = if d == 2 {
                    [q[o], zero, q[o + 1]]
                } else {
                    [q[o], q[o + 1], q[o + 2]]
                };
                for i in 0..3 {
                    acc[i] += r[i] * l;
                }
                acc
            })
        }
    }
}

/// Deterministic random states for the benchmark and its tests.
pub mod states {
    use super::*;

    use rand::{RngExt, SeedableRng};

    /// The seeded generator of the tests and benchmarks: `rand`'s ChaCha8, whose stream is
    /// reproducible across platforms and versions.
    pub type Rng = rand::rngs::ChaCha8Rng;

    /// The generator of `seed`.
    pub fn rng(seed: u64) -> Rng {
        Rng::seed_from_u64(seed)
    }

    /// Uniform reals from the generator.
    pub trait Uniform {
        /// Uniform in `[lo, hi)`.
        fn uniform(&mut self, lo: f64, hi: f64) -> f64;
    }

    impl Uniform for Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.random::<f64>()
        }
    }

    /// A random state on the tangent bundle of a chain of `d`-dimensional links
    /// (`|q_k| = 1`, `q_kᵀ q̇_k = 0`).
    pub fn chain<const NQ: usize>(rng: &mut Rng, d: usize) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        tangent::<NQ>(rng, &vec![d; NQ / d])
    }

    /// A random state on the tangent bundle of links of the ambient dimensions `dims`, in order
    /// (`|q_k| = 1`, `q_kᵀ q̇_k = 0`).
    pub fn tangent<const NQ: usize>(
        rng: &mut Rng,
        dims: &[usize],
    ) -> (SVector<f64, NQ>, SVector<f64, NQ>) {
        assert_eq!(dims.iter().sum::<usize>(), NQ, "the links fill NQ");
        let mut q = SVector::<f64, NQ>::zeros();
        let mut qd = SVector::<f64, NQ>::zeros();
        let mut o = 0;
        for &d in dims {
            let mut v: Vec<f64> = (0..d).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-3);
            v.iter_mut().for_each(|x| *x /= n);
            let mut w: Vec<f64> = (0..d).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let dot: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
            w.iter_mut().zip(&v).for_each(|(x, a)| *x -= dot * a);
            for k in 0..d {
                q[o + k] = v[k];
                qd[o + k] = w[k];
            }
            o += d;
        }
        (q, qd)
    }
}
