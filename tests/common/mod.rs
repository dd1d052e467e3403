//! Shared helpers for the integration tests: a deterministic generator of random states on the
//! manifold and random physical parameters.

#![allow(dead_code)]

pub mod lab;

use furuta::nalgebra::{SVector, Vector2, Vector3};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// The seeded generator of the tests and benchmarks (`rand`'s ChaCha8, reproducible across
/// platforms), with samplers of states on the manifold.
pub struct Rng(ChaCha8Rng);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(ChaCha8Rng::seed_from_u64(seed))
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0.random::<f64>()
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// A point of S¹ and a tangent vector at it.
    pub fn s1(&mut self, speed: f64) -> (Vector2<f64>, Vector2<f64>) {
        let t = self.range(-std::f64::consts::PI, std::f64::consts::PI);
        let q = Vector2::new(t.cos(), t.sin());
        let w = self.range(-speed, speed);
        (q, Vector2::new(-q.y, q.x) * w)
    }
    /// A point of S² and a tangent vector at it.
    pub fn s2(&mut self, speed: f64) -> (Vector3<f64>, Vector3<f64>) {
        let v = loop {
            let v = Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n < 1.0 {
                break v / n;
            }
        };
        let w = Vector3::new(
            self.range(-speed, speed),
            self.range(-speed, speed),
            self.range(-speed, speed),
        );
        (v, w.cross(&v))
    }
}

/// Stacks link vectors into the ambient coordinates.
pub fn stack<const N: usize>(parts: &[&[f64]]) -> SVector<f64, N> {
    let v: Vec<f64> = parts.iter().flat_map(|p| p.iter().copied()).collect();
    SVector::<f64, N>::from_column_slice(&v)
}

/// Relative difference of two vectors, with a floor on the scale.
pub fn rel<const N: usize>(a: &SVector<f64, N>, b: &SVector<f64, N>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

/// Random physical parameters `(m1, m2, L1, L2, g)`.
pub fn params(rng: &mut Rng) -> (f64, f64, f64, f64, f64) {
    (
        rng.range(0.05, 2.0),
        rng.range(0.05, 2.0),
        rng.range(0.1, 1.5),
        rng.range(0.1, 1.5),
        rng.range(1.0, 20.0),
    )
}

/// The conventional Furuta pendulum in angles, derived independently of the generated code:
/// arm angle θ with `q1 = (cos θ, sin θ)`, pendulum angle β with `q2 = (cos β, sin β)`
/// (β = π/2 inverted). `T = ½ J(β) θ̇² − m2 L1 L2 sin β θ̇ β̇ + ½ m2 L2² β̇²`,
/// `J = (m1 + m2) L1² + m2 L2² cos² β`, `U = m2 g L2 sin β`, the torque `u` acting on θ.
/// Returns `(θ̈, β̈)` (θ itself does not enter: the vertical axis is a symmetry). Generic over
/// num-dual's numbers, so that it can be differentiated exactly.
pub fn conventional_angles<D: num_dual::DualNum<Primitive = f64> + Copy>(
    (m1, m2, l1, l2, g): (f64, f64, f64, f64, f64),
    b: D,
    thd: D,
    bd: D,
    u: D,
) -> (D, D) {
    let (sb, cb) = b.sin_cos();
    let j = cb * cb * (m2 * l2 * l2) + (m1 + m2) * l1 * l1;
    let dj = cb * sb * (-2.0 * m2 * l2 * l2);
    let k = m2 * l1 * l2;
    let m22 = m2 * l2 * l2;
    // M = [[J, −k sin β], [−k sin β, m2 L2²]], M (θ̈, β̈) = r, solved by Cramer's rule.
    let r0 = u - dj * bd * thd + cb * bd * bd * k;
    let r1 = cb * sb * thd * thd * (-m22) - cb * (m2 * g * l2);
    let det = j * m22 - sb * sb * (k * k);
    ((r0 * m22 + sb * r1 * k) / det, (j * r1 + sb * r0 * k) / det)
}
