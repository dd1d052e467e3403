//! Stage 4: [`Checked`] → [`Mechanics`]: positions, energies, mass blocks, F terms, the projected
//! Euler–Lagrange equations and the reduced linear system of the forward dynamics, all as exact
//! simplified polynomials.
//!
//! With `J_ai = ∂x_a/∂q_i`, the mass blocks are `m_ij = Σ_a m_a J_aiᵀ J_aj`, the kinetic energy
//! `T = ½ Σ_ij q̇_iᵀ m_ij q̇_j`, `F_i = Σ_j ṁ_ij q̇_j − ∂T/∂q_i`, and link `i` obeys
//! `(I − q_i q_iᵀ)(Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i) = 0` with `q_iᵀ q̈_i = −|q̇_i|²`.
//!
//! Forward dynamics, globally: write `q̈_i = B_i w_i − |q̇_i|² q_i` where the columns of `B_i` span
//! the tangent space at every point: `B_i = S q_i` (one unknown) on S¹, `B_i w = w × q_i`
//! (`B_i = −S(q_i)`, three unknowns) on S². Multiplying equation `i` by `B_iᵀ` removes the normal
//! component exactly, giving `Σ_j (B_iᵀ m_ij B_j) w_j = B_iᵀ (Σ_j m_ij |q̇_j|² q_j − F_i − ∂U/∂q_i + τ_i)`.
//! On S² the direction `w ∥ q_i` is in the kernel of `B_i` (and does not change `q̈_i`); adding
//! `λ_i q_i q_iᵀ` to the diagonal block, `λ_i = tr(m_ii) / 3 > 0`, fixes `q_iᵀ w_i = 0` and keeps
//! the matrix symmetric positive definite. For an isotropic `m_ii = μ I` (point masses) the
//! block becomes `μ I`: the spherical unknowns decouple from each other. The system is solved
//! numerically (straight-line LDLᵀ) in the generated code, never inverted symbolically.
//!
//! The steps, in [`build`]: lower positions and masses ([`lower`]), the bodies' axis points,
//! the Jacobians, the mass blocks, the energies, the F terms and gradients, the generalised
//! inputs (`forces`), the equations and the reduced system (`reduce`); then the checks of
//! `validate` (coefficients within `f64`, a mass matrix regular somewhere).

mod calculus;
mod eliminate;
mod forces;
pub mod omega;
mod reduce;
mod validate;

pub use crate::check::lower::{fixed, hat, link_symbols, lower};
pub use eliminate::{Eliminated, Elimination, Entry};

use crate::check::{Checked, Manifold, RotationKind};
use crate::errors::Diagnostics;
use crate::symbolic::passes::manifold::{simplify, Identities, LinkSyms};
use crate::symbolic::poly::{Coeff, PMat, Poly, Sym};
use calculus::{column, gradient, time_derivative};

/// The derived mechanics of a model.
pub struct Mechanics {
    /// Symbols of each link's components.
    pub links: Vec<LinkSyms>,
    /// Manifold of each link.
    pub manifolds: Vec<Manifold>,
    /// Position of each mass (3 × 1).
    pub positions: Vec<PMat>,
    /// Each mass's value (a polynomial in the parameters).
    pub mass_values: Vec<Poly>,
    /// Kinetic energy.
    pub kinetic: Poly,
    /// Potential energy.
    pub potential: Poly,
    /// `mass_blocks[i][j] = m_ij` (`d_i × d_j`), for all `i, j` (`m_ji = m_ijᵀ`).
    pub mass_blocks: Vec<Vec<PMat>>,
    /// `F_i`.
    pub f_terms: Vec<PMat>,
    /// `∂U/∂q_i`.
    pub grad_u: Vec<PMat>,
    /// `∂T/∂q_i` of `T = ½ Σ_ij q̇_iᵀ m_ij q̇_j`.
    pub grad_t: Vec<PMat>,
    /// `τ_i(q, q̇, u)`: the torques, the motors and the joint friction on link `i`.
    pub tau: Vec<PMat>,
    /// `E_i = Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i` with `q̈` symbolic.
    pub equations: Vec<PMat>,
    /// The reduced system.
    pub reduced: Reduced,
    /// Per link: whether the reduced system writes its velocity through the tangential rate
    /// `ω_i = (S q_i)ᵀ q̇_i` (`Sym::W(i)`, S¹ links only; see [`omega`]).
    pub omega: Vec<bool>,
}

impl Mechanics {
    /// `|q̇_i|²` as the reduced system uses it: `ω_i²` on a link written through `ω`, the sum
    /// of the squared components otherwise (equal on the tangent bundle).
    pub fn speed(&self, i: usize) -> Poly {
        if self.omega[i] {
            return Poly::sym(Sym::W(i as u16)).pow(2);
        }
        self.links[i]
            .qd
            .iter()
            .fold(Poly::zero(), |acc, &s| acc.add(&Poly::sym(s).pow(2)))
    }
}

/// `A w = c`, `q̈_i = B_i w_i − |q̇_i|² q_i`.
pub struct Reduced {
    /// Size of each link's block of `w` (1 on S¹, 3 on S²).
    pub sizes: Vec<usize>,
    /// The matrix `A` (symmetric).
    pub a: PMat,
    /// The right-hand side `c`.
    pub c: PMat,
    /// The elimination of its constant `μ I` diagonal blocks, when some block qualifies (the
    /// emitter decides whether to use it; see `mechanics/eliminate.rs`).
    pub elimination: Option<Elimination>,
}

/// The rotational kinetic energy of the bodies as weighted "axis points": a body with rotation
/// `R = [r_1 r_2 r_3]` and principal moments `J_k` has `½ tr(Ṙ J_d Ṙᵀ) = ½ Σ_k J_dk |ṙ_k|²` with
/// `J_d = ½ tr(J) I − J`, i.e. `J_dk = ½ (J_1 + J_2 + J_3) − J_k`: the kinetic energy of point
/// "masses" `J_dk` at the positions `r_k(q)`. An axisymmetric body with axis `u` and transverse
/// moment `J⊥` has `½ J⊥ |u̇|²`, one such point. They enter the mass blocks like point masses and
/// have no weight (gravity acts on the centre of mass only).
fn axis_points(m: &Checked, links: &[LinkSyms]) -> Vec<(Poly, PMat, usize)> {
    let mut out = Vec::new();
    for (b, r) in m.rotations.iter().enumerate() {
        match &r.kind {
            RotationKind::Frame { axes, moments } => {
                let js: Vec<Poly> = moments
                    .iter()
                    .map(|j| lower(j, links).data.remove(0))
                    .collect();
                let half = Poly::constant(Coeff::new(1.into(), 2.into()));
                let half_trace = js[0].add(&js[1]).add(&js[2]).mul(&half);
                for (axis, j) in axes.iter().zip(&js) {
                    let jd = half_trace.sub(j);
                    if !jd.is_zero() {
                        out.push((jd, lower(axis, links), b));
                    }
                }
            }
            RotationKind::Axis { axis, moment } => {
                let j = lower(moment, links).data.remove(0);
                if !j.is_zero() {
                    out.push((j, lower(axis, links), b));
                }
            }
        }
    }
    out
}

/// The links' symbols and the two simplifications, shared by the steps.
struct Links {
    syms: Vec<LinkSyms>,
    manifolds: Vec<Manifold>,
}

impl Links {
    /// Simplified with `|q_i| = 1`.
    fn sphere(&self, p: &Poly) -> Poly {
        simplify(p, &self.syms, Identities::Sphere)
    }

    /// Simplified with `|q_i| = 1` and `q_iᵀ q̇_i = 0`.
    fn tangent(&self, p: &Poly) -> Poly {
        simplify(p, &self.syms, Identities::TangentBundle)
    }

    /// The velocity `q̇_i` as a column.
    fn qd(&self, i: usize) -> PMat {
        column(&self.syms[i].qd)
    }

    /// The Jacobian `∂x/∂q_i` (3 × d_i) of a position, for each link.
    fn jacobian(&self, x: &PMat) -> Vec<PMat> {
        self.syms
            .iter()
            .map(|l| {
                let mut j = PMat::zeros(3, l.q.len());
                for r in 0..3 {
                    for (k, &s) in l.q.iter().enumerate() {
                        *j.at_mut(r, k) = x.at(r, 0).diff(s);
                    }
                }
                j
            })
            .collect()
    }

    /// `m_ij = Σ_a w_a J_aiᵀ J_aj` for all `i, j` (simplified on the spheres; `m_ji = m_ijᵀ`).
    fn mass_blocks(&self, jac: &[Vec<PMat>], weights: &[Poly]) -> Vec<Vec<PMat>> {
        let nl = self.syms.len();
        let mut blocks: Vec<Vec<PMat>> = Vec::with_capacity(nl);
        for i in 0..nl {
            let mut row = Vec::with_capacity(nl);
            for j in 0..nl {
                if j < i {
                    row.push(blocks[j][i].transpose());
                    continue;
                }
                let mut acc = PMat::zeros(self.syms[i].q.len(), self.syms[j].q.len());
                for (a, ja) in jac.iter().enumerate() {
                    acc = acc.add(&ja[i].transpose().mul(&ja[j]).scale(&weights[a]));
                }
                row.push(acc.map(|p| self.sphere(p)));
            }
            blocks.push(row);
        }
        blocks
    }

    /// `T = ½ Σ_ij q̇_iᵀ m_ij q̇_j`, not simplified (its gradient is taken before).
    fn kinetic(&self, blocks: &[Vec<PMat>]) -> Poly {
        let half = Poly::constant(Coeff::new(1.into(), 2.into()));
        let mut t = Poly::zero();
        for (i, row) in blocks.iter().enumerate() {
            for (j, block) in row.iter().enumerate().skip(i) {
                let term = self
                    .qd(i)
                    .transpose()
                    .mul(block)
                    .mul(&self.qd(j))
                    .data
                    .remove(0);
                t = t.add(&if i == j { term.mul(&half) } else { term });
            }
        }
        t
    }

    /// `U = g Σ_a m_a x_a,3` (zero without gravity).
    fn potential(&self, m: &Checked, positions: &[PMat], mass_values: &[Poly]) -> Poly {
        let Some(g) = &m.gravity else {
            return Poly::zero();
        };
        let g = lower(g, &self.syms).data.remove(0);
        let mut u = Poly::zero();
        for (a, x) in positions.iter().enumerate() {
            u = u.add(&mass_values[a].mul(x.at(2, 0)));
        }
        self.sphere(&u.mul(&g))
    }

    /// `F_i = Σ_j ṁ_ij q̇_j − ∂T/∂q_i`.
    fn f_terms(&self, grad_t: &[PMat], blocks: &[Vec<PMat>]) -> Vec<PMat> {
        grad_t
            .iter()
            .zip(blocks)
            .map(|(g, row)| {
                let mut f = g.map(Poly::neg);
                for (j, block) in row.iter().enumerate() {
                    let mdot = block.map(|p| time_derivative(p, &self.syms));
                    f = f.add(&mdot.mul(&self.qd(j)));
                }
                f.map(|p| self.tangent(p))
            })
            .collect()
    }

    /// `E_i = Σ_j m_ij q̈_j + F_i + ∂U/∂q_i − τ_i` with `q̈` symbolic.
    fn equations(
        &self,
        blocks: &[Vec<PMat>],
        f_terms: &[PMat],
        grad_u: &[PMat],
        tau: &[PMat],
    ) -> Vec<PMat> {
        let nl = self.syms.len();
        let qdd: Vec<PMat> = (0..nl)
            .map(|i| {
                PMat::column(
                    (0..self.syms[i].q.len())
                        .map(|k| Poly::sym(Sym::Qdd(i as u16, k as u8)))
                        .collect(),
                )
            })
            .collect();
        (0..nl)
            .map(|i| {
                let mut e = f_terms[i].add(&grad_u[i]).sub(&tau[i]);
                for j in 0..nl {
                    e = e.add(&blocks[i][j].mul(&qdd[j]));
                }
                e
            })
            .collect()
    }
}

/// Derives the mechanics; reports model-level errors (fixed masses, massless links, a mass
/// matrix singular everywhere).
pub fn build(m: &Checked, cx: &mut Diagnostics) -> Option<Mechanics> {
    build_with(m, cx, true)
}

/// [`build`], with the velocities of the reduced system written through `ω` where that is
/// shorter (`omega`, as [`build`] does) or always componentwise.
pub fn build_with(m: &Checked, cx: &mut Diagnostics, omega: bool) -> Option<Mechanics> {
    let manifolds: Vec<Manifold> = m.links.iter().map(|l| l.manifold).collect();
    let links = Links {
        syms: link_symbols(&manifolds),
        manifolds,
    };
    let positions: Vec<PMat> = m
        .masses
        .iter()
        .map(|a| lower(&a.position, &links.syms))
        .collect();
    let mass_values: Vec<Poly> = m
        .masses
        .iter()
        .map(|a| lower(&a.mass, &links.syms).data.remove(0))
        .collect();
    let axes = axis_points(m, &links.syms);
    // Everything with kinetic energy: the masses, then the bodies' weighted axis points.
    let weights: Vec<Poly> = mass_values
        .iter()
        .cloned()
        .chain(axes.iter().map(|a| a.0.clone()))
        .collect();
    let jac: Vec<Vec<PMat>> = positions
        .iter()
        .chain(axes.iter().map(|a| &a.1))
        .map(|x| links.jacobian(x))
        .collect();
    validate::check_moving(m, positions.len(), &axes, &jac, cx);
    if !cx.is_ok() {
        return None;
    }

    let mass_blocks = links.mass_blocks(&jac, &weights);
    let t_ext = links.kinetic(&mass_blocks);
    let kinetic = links.tangent(&t_ext);
    let potential = links.potential(m, &positions, &mass_values);
    let grad_t: Vec<PMat> = links.syms.iter().map(|l| gradient(&t_ext, &l.q)).collect();
    let f_terms = links.f_terms(&grad_t, &mass_blocks);
    let grad_u: Vec<PMat> = links
        .syms
        .iter()
        .map(|l| gradient(&potential, &l.q).map(|p| links.sphere(p)))
        .collect();
    let tau = forces::generalized_inputs(m, &links);
    let equations = links.equations(&mass_blocks, &f_terms, &grad_u, &tau);
    let reduced = reduce::reduce(&links, &mass_blocks, &f_terms, &grad_u, &tau);

    let nl = links.syms.len();
    let mut mech = Mechanics {
        grad_t: grad_t.iter().map(|g| g.map(|p| links.tangent(p))).collect(),
        links: links.syms,
        manifolds: links.manifolds,
        positions,
        mass_values,
        kinetic,
        potential,
        mass_blocks,
        f_terms,
        grad_u,
        tau,
        equations,
        reduced,
        omega: vec![false; nl],
    };
    validate::check_coefficients(m, &mech, cx);
    if cx.is_ok() {
        validate::check_regular(m, &mech, cx);
    }
    if cx.is_ok() && omega {
        omega::apply(m, &mut mech);
    }
    cx.is_ok().then_some(mech)
}
