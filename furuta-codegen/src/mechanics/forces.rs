//! The generalised inputs `τ_i(q, q̇, u)`: torques, motors and viscous joint friction.

use super::calculus::column;
use super::{fixed, lower, Links};
use crate::check::{Checked, FixedMatrix, Manifold};
use crate::symbolic::passes::manifold::LinkSyms;
use crate::symbolic::poly::{PMat, Poly, Sym};

/// `ω_i = (S q_i)ᵀ q̇_i`, the rate of an S¹ link's own coordinate.
fn rate(link: &LinkSyms) -> Poly {
    tangent(link).dot(&column(&link.qd))
}

/// `S q_i`, the unit tangent of an S¹ link (the direction of its positive rotation).
fn tangent(link: &LinkSyms) -> PMat {
    fixed(FixedMatrix::S).mul(&column(&link.q))
}

/// `τ_i` for every link: the torques `u_k S q_i`, the motors `kt (V − km ω) / Rm S q_i` (their
/// voltages are the inputs after the torques) and the friction `−b ω S q` on S¹, `−b q̇` on S²
/// (power `−b ω²`, `−b |q̇|²`).
pub(super) fn generalized_inputs(m: &Checked, links: &Links) -> Vec<PMat> {
    let syms = &links.syms;
    let mut tau: Vec<PMat> = syms.iter().map(|l| PMat::zeros(l.q.len(), 1)).collect();
    for (k, t) in m.torques.iter().enumerate() {
        let u = Poly::sym(Sym::Input(k as u16));
        tau[t.link] = tau[t.link].add(&tangent(&syms[t.link]).scale(&u));
    }
    for (k, mo) in m.motors.iter().enumerate() {
        let link = &syms[mo.link];
        let v = Poly::sym(Sym::Input((m.torques.len() + k) as u16));
        let kt = lower(&mo.kt, syms).data.remove(0);
        let km = lower(&mo.km, syms).data.remove(0);
        let torque = kt
            .mul(&Poly::sym(Sym::Derived(mo.inv_rm as u16)))
            .mul(&v.sub(&km.mul(&rate(link))));
        tau[mo.link] = tau[mo.link].add(&tangent(link).scale(&torque));
    }
    for f in &m.friction {
        let link = &syms[f.link];
        let b = lower(&f.coefficient, syms).data.remove(0);
        let force = match links.manifolds[f.link] {
            Manifold::S1 => tangent(link).scale(&b.mul(&rate(link)).neg()),
            Manifold::S2 => column(&link.qd).scale(&b.neg()),
        };
        tau[f.link] = tau[f.link].add(&force);
    }
    tau
}
