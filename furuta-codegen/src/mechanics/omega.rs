//! Pass: the S¹ velocities of the reduced system through the tangential rate
//! `ω_i = (S q_i)ᵀ q̇_i`.
//!
//! On TS¹, `q̇_i = ω_i S q_i` exactly (`q̇_i ⊥ q_i` and `|q_i| = 1`), so substituting
//! `q̇_i1 → −ω_i q_i2`, `q̇_i2 → ω_i q_i1` in `c` and simplifying on the spheres leaves every
//! quadratic velocity monomial of an S¹ link as `ω_i ω_j · p(q)`, and `|q̇_i|² = ω_i²`. The
//! symbol `Sym::W(i)` stands for `q_i1 q̇_i2 − q_i2 q̇_i1`, bound once per generated function
//! (and evaluated the same way by the interpreter), so the emitted `forward_dynamics` is an
//! ambient function of `(q, q̇, u)` whose Jacobians follow by the chain rule
//! ([`Poly::total_diff`]).
//!
//! The rewrite is kept for a model only when it shortens the emitted reduced system: the
//! operations of `A`, `c`, `|q̇_i|²` and the `ω` locals, counted by the emitter's builders
//! ([`crate::emit::rust::system_ops`]), with and without it.

use super::Mechanics;
use crate::check::{Checked, Manifold};
use crate::symbolic::passes::manifold::{simplify, Identities};
use crate::symbolic::poly::{PMat, Poly, Sym};

/// `c` with the velocities of the links `s1` written through `ω`, simplified on the tangent
/// bundle.
pub fn rewrite(mech: &Mechanics, c: &PMat, s1: &[usize]) -> PMat {
    c.map(|p| {
        let mut p = p.clone();
        for &l in s1 {
            let l = l as u16;
            let w = Poly::sym(Sym::W(l));
            let (q1, q2) = (Poly::sym(Sym::Q(l, 0)), Poly::sym(Sym::Q(l, 1)));
            p = p.substitute(Sym::Qd(l, 0), &w.mul(&q2).neg());
            p = p.substitute(Sym::Qd(l, 1), &w.mul(&q1));
        }
        simplify(&p, &mech.links, Identities::TangentBundle)
    })
}

/// Writes the S¹ velocities of `mech`'s reduced system through `ω` when that shortens the
/// emitted code (see the module documentation); otherwise leaves `mech` as it is.
pub fn apply(m: &Checked, mech: &mut Mechanics) {
    let s1: Vec<usize> = (0..mech.manifolds.len())
        .filter(|&i| mech.manifolds[i] == Manifold::S1)
        .collect();
    // The looped solve of long chains (`emit::rust::LOOP_THRESHOLD`) differentiates the
    // componentwise form only.
    if s1.is_empty() || mech.reduced.a.rows >= crate::emit::rust::LOOP_THRESHOLD {
        return;
    }
    let c = rewrite(mech, &mech.reduced.c, &s1);
    let before = crate::emit::rust::system_ops(m, mech);
    let old = std::mem::replace(&mut mech.reduced.c, c);
    for &i in &s1 {
        mech.omega[i] = true;
    }
    let after = crate::emit::rust::system_ops(m, mech);
    if after >= before {
        mech.reduced.c = old;
        mech.omega.iter_mut().for_each(|w| *w = false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::Derived;
    use crate::errors::Diagnostics;

    /// The shipped models and two chains of S¹ links (one with friction), as checked models.
    fn models() -> Vec<(String, Checked)> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
        let mut sources: Vec<(String, String)> = std::fs::read_dir(dir)
            .expect("the models folder")
            .map(|e| e.expect("an entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "rs") && !p.ends_with("lib.rs"))
            .map(|p| {
                let src = std::fs::read_to_string(&p).expect("a model file");
                let body = crate::interpret::model_tokens(&src)
                    .expect("parses")
                    .expect("a pendulum! item");
                (p.display().to_string(), format!("::furuta_core; {body}"))
            })
            .collect();
        sources.push((
            "triple S¹ chain with friction".into(),
            "::furuta_core; model Chain3 {
                parameters { m1: mass = 0.2, m2: mass = 0.1, m3: mass = 0.3, L1: length = 0.3,
                    L2: length = 0.25, L3: length = 0.4, b: damping = 0.01, g: real = 9.81 }
                links { q1: S1, q2: S1, q3: S1 }
                masses {
                    a: m1 at L1 * C * q1,
                    b2: m2 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2),
                    c: m3 at L1 * C * q1 + L2 * ((e1^T * q2) * C * S * q1 + D * q2)
                        + L3 * ((e1^T * q3) * C * S * q1 + D * q3),
                }
                gravity g;
                friction { b on q2 }
                torques { u on q1 }
            }"
            .into(),
        ));
        sources
            .into_iter()
            .map(|(name, src)| {
                let model = crate::parse::parse_model(src.parse().expect("tokens"))
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                let mut cx = Diagnostics::new();
                let checked = crate::check::check(model, &mut cx).expect("checks");
                assert!(cx.is_ok(), "{name}");
                (name, checked)
            })
            .collect()
    }

    /// A small deterministic generator (xorshift) of numbers in `[lo, hi)`.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// A random point of TQ (`tangent`) or of the ambient space near it, with random
    /// parameters and inputs, as an evaluation environment in which `Sym::W(l)` is
    /// `q_l1 q̇_l2 − q_l2 q̇_l1`.
    fn env(m: &Checked, mech: &Mechanics, rng: &mut Rng, tangent: bool) -> impl Fn(Sym) -> f64 {
        let params: Vec<f64> = (0..m.params.len()).map(|_| rng.next(0.1, 2.0)).collect();
        let derived: Vec<f64> = m
            .derived
            .iter()
            .map(|d| match d {
                Derived::Reciprocal(p) => 1.0 / params[*p],
            })
            .collect();
        let inputs: Vec<f64> = (0..8).map(|_| rng.next(-2.0, 2.0)).collect();
        let mut q: Vec<Vec<f64>> = Vec::new();
        let mut qd: Vec<Vec<f64>> = Vec::new();
        for link in &mech.links {
            let n = link.q.len();
            let mut x: Vec<f64> = (0..n).map(|_| rng.next(-1.0, 1.0)).collect();
            let mut v: Vec<f64> = (0..n).map(|_| rng.next(-3.0, 3.0)).collect();
            if tangent {
                let r = x.iter().map(|a| a * a).sum::<f64>().sqrt();
                x.iter_mut().for_each(|a| *a /= r);
                let d: f64 = x.iter().zip(&v).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(&x).for_each(|(b, a)| *b -= d * a);
            }
            q.push(x);
            qd.push(v);
        }
        move |s: Sym| match s {
            Sym::Param(i) => params[i as usize],
            Sym::Derived(i) => derived[i as usize],
            Sym::Input(i) => inputs[i as usize],
            Sym::Q(l, k) => q[l as usize][k as usize],
            Sym::Qd(l, k) => qd[l as usize][k as usize],
            Sym::W(l) => {
                let (x, v) = (&q[l as usize], &qd[l as usize]);
                x[0] * v[1] - x[1] * v[0]
            }
            Sym::Qdd(..) => f64::NAN,
        }
    }

    fn s1_links(mech: &Mechanics) -> Vec<usize> {
        (0..mech.manifolds.len())
            .filter(|&i| mech.manifolds[i] == Manifold::S1)
            .collect()
    }

    #[test]
    fn omega_form_equals_the_componentwise_form_on_the_tangent_bundle() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for (name, m) in models() {
            let mut cx = Diagnostics::new();
            let plain = crate::mechanics::build_with(&m, &mut cx, false).expect("derives");
            let s1 = s1_links(&plain);
            let c = rewrite(&plain, &plain.reduced.c, &s1);
            for p in &c.data {
                for &l in &s1 {
                    for &s in &plain.links[l].qd {
                        assert!(!p.contains(s), "{name}: a velocity component is left");
                    }
                }
            }
            let chosen = crate::mechanics::build(&m, &mut cx).expect("derives");
            for _ in 0..50 {
                let e = env(&m, &plain, &mut rng, true);
                for (i, (a, b)) in plain.reduced.c.data.iter().zip(&c.data).enumerate() {
                    let (a, b) = (a.eval(&e), b.eval(&e));
                    let scale = a.abs().max(1.0);
                    assert!((a - b).abs() < 1e-12 * scale, "{name}: c{i} {a} vs {b}");
                    let used = chosen.reduced.c.data[i].eval(&e);
                    assert!((used - a).abs() < 1e-12 * scale, "{name}: c{i} as chosen");
                }
                for l in 0..plain.links.len() {
                    let (a, b) = (plain.speed(l).eval(&e), chosen.speed(l).eval(&e));
                    assert!((a - b).abs() < 1e-12 * a.max(1.0), "{name}: |q̇_{l}|²");
                }
            }
        }
    }

    #[test]
    fn total_derivatives_through_omega_match_the_substituted_polynomials() {
        // Off the tangent bundle too: `total_diff` differentiates the ambient function in which
        // `ω = q_1 q̇_2 − q_2 q̇_1`, i.e. the polynomial with ω written out.
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for (name, m) in models() {
            let mut cx = Diagnostics::new();
            let mech = crate::mechanics::build(&m, &mut cx).expect("derives");
            let vars: Vec<Sym> = mech
                .links
                .iter()
                .flat_map(|l| l.q.iter().chain(&l.qd).copied())
                .collect();
            for p in &mech.reduced.c.data {
                let mut expanded = p.clone();
                for (l, _) in mech.omega.iter().enumerate().filter(|(_, &w)| w) {
                    let l = l as u16;
                    expanded =
                        expanded.substitute(Sym::W(l), &crate::symbolic::poly::omega_poly(l));
                }
                for &v in &vars {
                    let (d, e) = (p.total_diff(v), expanded.diff(v));
                    for _ in 0..5 {
                        let env = env(&m, &mech, &mut rng, false);
                        let (a, b) = (d.eval(&env), e.eval(&env));
                        assert!((a - b).abs() < 1e-11 * b.abs().max(1.0), "{name}: ∂/∂{v:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_two_s1_models_are_written_through_omega() {
        for (name, m) in models() {
            if !(name.ends_with("conventional.rs") || name.ends_with("modified_2dof.rs")) {
                continue;
            }
            let mut cx = Diagnostics::new();
            let mech = crate::mechanics::build(&m, &mut cx).expect("derives");
            assert_eq!(mech.omega, vec![true, true], "{name}");
            let plain = crate::mechanics::build_with(&m, &mut cx, false).expect("derives");
            assert!(
                crate::emit::rust::system_ops(&m, &mech)
                    < crate::emit::rust::system_ops(&m, &plain),
                "{name}"
            );
        }
    }
}
