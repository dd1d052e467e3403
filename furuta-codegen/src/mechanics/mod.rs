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

use crate::check::{Checked, FixedMatrix, Manifold, RotationKind, TExpr};
use crate::errors::{msg, Diagnostics};
use crate::parse::ast::BinOp;
use crate::symbolic::passes::manifold::{simplify, Identities, LinkSyms};
use crate::symbolic::poly::{fits_f64, Coeff, PMat, Poly, Sym};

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
}

/// `A w = c`, `q̈_i = B_i w_i − |q̇_i|² q_i`.
pub struct Reduced {
    /// Size of each link's block of `w` (1 on S¹, 3 on S²).
    pub sizes: Vec<usize>,
    /// The matrix `A` (symmetric).
    pub a: PMat,
    /// The right-hand side `c`.
    pub c: PMat,
}

/// The entries of a fixed matrix.
pub fn fixed(f: FixedMatrix) -> PMat {
    let (r, c) = f.shape();
    match f {
        FixedMatrix::C => PMat::from_ints(r, c, &[1, 0, 0, 1, 0, 0]),
        FixedMatrix::D => PMat::from_ints(r, c, &[0, 0, 0, 0, 0, 1]),
        FixedMatrix::S => PMat::from_ints(r, c, &[0, -1, 1, 0]),
    }
}

/// The hat map `S(v)` of a 3-vector of polynomials.
pub fn hat(v: &PMat) -> PMat {
    let z = Poly::zero();
    let (a, b, c) = (v.at(0, 0), v.at(1, 0), v.at(2, 0));
    PMat {
        rows: 3,
        cols: 3,
        data: vec![
            z.clone(),
            c.neg(),
            b.clone(),
            c.clone(),
            z.clone(),
            a.neg(),
            b.neg(),
            a.clone(),
            z,
        ],
    }
}

/// Lowers a typed expression to a matrix of polynomials.
pub fn lower(e: &TExpr, links: &[LinkSyms]) -> PMat {
    match e {
        TExpr::Num(c) => PMat::scalar(Poly::constant(c.clone())),
        TExpr::Param(i) => PMat::scalar(Poly::sym(Sym::Param(*i as u16))),
        TExpr::Link(i) => PMat::column(links[*i].q.iter().map(|&s| Poly::sym(s)).collect()),
        TExpr::Fixed(f) => fixed(*f),
        TExpr::Basis { index, dim } => {
            let mut v = PMat::zeros(*dim, 1);
            *v.at_mut(index - 1, 0) = Poly::int(1);
            v
        }
        TExpr::Identity(n) => PMat::identity(*n),
        TExpr::Hat(a) => hat(&lower(a, links)),
        TExpr::Neg(a) => lower(a, links).map(Poly::neg),
        TExpr::Transpose(a) => lower(a, links).transpose(),
        TExpr::Bin(op, a, b) => {
            let (a, b) = (lower(a, links), lower(b, links));
            match op {
                BinOp::Add => a.add(&b),
                BinOp::Sub => a.sub(&b),
                BinOp::Mul => {
                    if a.cols == b.rows {
                        a.mul(&b)
                    } else if a.rows == 1 && a.cols == 1 {
                        b.scale(a.at(0, 0))
                    } else {
                        a.scale(b.at(0, 0))
                    }
                }
            }
        }
    }
}

fn column(syms: &[Sym]) -> PMat {
    PMat::column(syms.iter().map(|&s| Poly::sym(s)).collect())
}

fn gradient(p: &Poly, syms: &[Sym]) -> PMat {
    PMat::column(syms.iter().map(|&s| p.diff(s)).collect())
}

/// Time derivative along the motion of a function of `q` and `q̇` (`q̈` not allowed).
fn time_derivative(p: &Poly, links: &[LinkSyms]) -> Poly {
    let mut out = Poly::zero();
    for l in links {
        for (k, &s) in l.q.iter().enumerate() {
            let d = p.diff(s);
            if !d.is_zero() {
                out = out.add(&d.mul(&Poly::sym(l.qd[k])));
            }
        }
    }
    out
}

/// The symbols of each link's components and velocities, for links on these manifolds.
pub fn link_symbols(manifolds: &[Manifold]) -> Vec<LinkSyms> {
    manifolds
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let n = m.ambient();
            LinkSyms {
                q: (0..n).map(|k| Sym::Q(i as u16, k as u8)).collect(),
                qd: (0..n).map(|k| Sym::Qd(i as u16, k as u8)).collect(),
            }
        })
        .collect()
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

/// `ω_i = (S q_i)ᵀ q̇_i`, the rate of an S¹ link's own coordinate.
fn rate(link: &LinkSyms) -> Poly {
    let sq = fixed(FixedMatrix::S).mul(&column(&link.q));
    sq.dot(&column(&link.qd))
}

/// Derives the mechanics; reports model-level errors (fixed masses, massless links, a mass
/// matrix singular everywhere).
pub fn build(m: &Checked, cx: &mut Diagnostics) -> Option<Mechanics> {
    let links = link_symbols(&m.links.iter().map(|l| l.manifold).collect::<Vec<_>>());
    let manifolds: Vec<Manifold> = m.links.iter().map(|l| l.manifold).collect();
    let nl = links.len();
    let sph = |p: &Poly| simplify(p, &links, Identities::Sphere);
    let tb = |p: &Poly| simplify(p, &links, Identities::TangentBundle);

    let positions: Vec<PMat> = m
        .masses
        .iter()
        .map(|a| lower(&a.position, &links))
        .collect();
    let mass_values: Vec<Poly> = m
        .masses
        .iter()
        .map(|a| lower(&a.mass, &links).data.remove(0))
        .collect();

    let axes = axis_points(m, &links);
    // Everything with kinetic energy: the masses, then the bodies' weighted axis points.
    let weights: Vec<Poly> = mass_values
        .iter()
        .cloned()
        .chain(axes.iter().map(|a| a.0.clone()))
        .collect();
    // Jacobians J[a][i] (3 × d_i).
    let jac: Vec<Vec<PMat>> = positions
        .iter()
        .chain(axes.iter().map(|a| &a.1))
        .map(|x| {
            links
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
        })
        .collect();

    for (a, mass) in m.masses.iter().enumerate() {
        if jac[a].iter().all(PMat::is_zero) {
            match m.rotations.iter().position(|r| r.mass == a) {
                None => cx.error_at(mass.position_span, msg::fixed_mass(&mass.name)),
                Some(b) => {
                    let turns = axes.iter().enumerate().any(|(k, x)| {
                        x.2 == b && !jac[positions.len() + k].iter().all(PMat::is_zero)
                    });
                    if !turns {
                        cx.error_at(mass.position_span, msg::fixed_body(&mass.name));
                    }
                }
            }
        }
    }
    for (i, l) in m.links.iter().enumerate() {
        if jac.iter().all(|ja| ja[i].is_zero()) {
            cx.error(l.name.span(), msg::massless_link(&l.name));
        }
    }
    if !cx.is_ok() {
        return None;
    }

    // Mass blocks.
    let mut mass_blocks: Vec<Vec<PMat>> = Vec::with_capacity(nl);
    for i in 0..nl {
        let mut row = Vec::with_capacity(nl);
        for j in 0..nl {
            if j < i {
                let t: PMat = mass_blocks[j][i].transpose();
                row.push(t);
                continue;
            }
            let mut acc = PMat::zeros(links[i].q.len(), links[j].q.len());
            for (a, ja) in jac.iter().enumerate() {
                let blk = ja[i].transpose().mul(&ja[j]).scale(&weights[a]);
                acc = acc.add(&blk);
            }
            row.push(acc.map(sph));
        }
        mass_blocks.push(row);
    }

    // Energies.
    let half = Poly::constant(Coeff::new(1.into(), 2.into()));
    let qd: Vec<PMat> = links.iter().map(|l| column(&l.qd)).collect();
    let mut t_ext = Poly::zero();
    for i in 0..nl {
        for j in i..nl {
            let term = qd[i]
                .transpose()
                .mul(&mass_blocks[i][j])
                .mul(&qd[j])
                .data
                .remove(0);
            t_ext = t_ext.add(&if i == j { term.mul(&half) } else { term });
        }
    }
    let kinetic = tb(&t_ext);
    let potential = match &m.gravity {
        None => Poly::zero(),
        Some(g) => {
            let g = lower(g, &links).data.remove(0);
            let mut u = Poly::zero();
            for (a, x) in positions.iter().enumerate() {
                u = u.add(&mass_values[a].mul(x.at(2, 0)));
            }
            sph(&u.mul(&g))
        }
    };

    // F terms, ∂U/∂q, τ.
    let grad_t: Vec<PMat> = links.iter().map(|l| gradient(&t_ext, &l.q)).collect();
    let mut f_terms = Vec::with_capacity(nl);
    for i in 0..nl {
        let mut f = grad_t[i].map(Poly::neg);
        for j in 0..nl {
            let mdot = mass_blocks[i][j].map(|p| time_derivative(p, &links));
            f = f.add(&mdot.mul(&qd[j]));
        }
        f_terms.push(f.map(tb));
    }
    let grad_u: Vec<PMat> = links
        .iter()
        .map(|l| gradient(&potential, &l.q).map(sph))
        .collect();
    let mut tau: Vec<PMat> = links.iter().map(|l| PMat::zeros(l.q.len(), 1)).collect();
    for (k, t) in m.torques.iter().enumerate() {
        let sq = fixed(FixedMatrix::S).mul(&column(&links[t.link].q));
        tau[t.link] = tau[t.link].add(&sq.scale(&Poly::sym(Sym::Input(k as u16))));
    }
    // Motors: kt (V − km ω) / Rm about the vertical axis, the voltages after the torques.
    for (k, mo) in m.motors.iter().enumerate() {
        let link = &links[mo.link];
        let sq = fixed(FixedMatrix::S).mul(&column(&link.q));
        let v = Poly::sym(Sym::Input((m.torques.len() + k) as u16));
        let kt = lower(&mo.kt, &links).data.remove(0);
        let km = lower(&mo.km, &links).data.remove(0);
        let torque = kt
            .mul(&Poly::sym(Sym::Derived(mo.inv_rm as u16)))
            .mul(&v.sub(&km.mul(&rate(link))));
        tau[mo.link] = tau[mo.link].add(&sq.scale(&torque));
    }
    // Viscous joint friction: −b ω S q on S¹, −b q̇ on S² (power −b ω², −b |q̇|²).
    for f in &m.friction {
        let link = &links[f.link];
        let b = lower(&f.coefficient, &links).data.remove(0);
        let force = match manifolds[f.link] {
            Manifold::S1 => fixed(FixedMatrix::S)
                .mul(&column(&link.q))
                .scale(&b.mul(&rate(link)).neg()),
            Manifold::S2 => column(&link.qd).scale(&b.neg()),
        };
        tau[f.link] = tau[f.link].add(&force);
    }

    // Equations with symbolic accelerations.
    let qdd: Vec<PMat> = (0..nl)
        .map(|i| {
            PMat::column(
                (0..links[i].q.len())
                    .map(|k| Poly::sym(Sym::Qdd(i as u16, k as u8)))
                    .collect(),
            )
        })
        .collect();
    let equations: Vec<PMat> = (0..nl)
        .map(|i| {
            let mut e = f_terms[i].add(&grad_u[i]).sub(&tau[i]);
            for j in 0..nl {
                e = e.add(&mass_blocks[i][j].mul(&qdd[j]));
            }
            e
        })
        .collect();

    // Reduced system.
    let basis: Vec<PMat> = (0..nl)
        .map(|i| {
            let q = column(&links[i].q);
            match manifolds[i] {
                Manifold::S1 => fixed(FixedMatrix::S).mul(&q),
                Manifold::S2 => hat(&q).map(Poly::neg),
            }
        })
        .collect();
    let sizes: Vec<usize> = basis.iter().map(|b| b.cols).collect();
    let n: usize = sizes.iter().sum();
    let offs: Vec<usize> = sizes
        .iter()
        .scan(0, |acc, &s| {
            let o = *acc;
            *acc += s;
            Some(o)
        })
        .collect();
    let mut a = PMat::zeros(n, n);
    let mut c = PMat::zeros(n, 1);
    for i in 0..nl {
        for j in i..nl {
            let mut blk = basis[i].transpose().mul(&mass_blocks[i][j]).mul(&basis[j]);
            if i == j && manifolds[i] == Manifold::S2 {
                // λ q qᵀ with λ = tr(m_ii) / 3: for the usual isotropic m_ii = μ I the block
                // becomes μ (I − q qᵀ) + μ q qᵀ = μ I, diagonal.
                let q = column(&links[i].q);
                let m = &mass_blocks[i][i];
                let third = Poly::constant(Coeff::new(1.into(), 3.into()));
                let lambda = m.at(0, 0).add(m.at(1, 1)).add(m.at(2, 2)).mul(&third);
                blk = blk.add(&q.mul(&q.transpose()).scale(&lambda));
            }
            for r in 0..sizes[i] {
                for s in 0..sizes[j] {
                    let p = sph(blk.at(r, s));
                    *a.at_mut(offs[j] + s, offs[i] + r) = p.clone();
                    *a.at_mut(offs[i] + r, offs[j] + s) = p;
                }
            }
        }
        let mut rhs = tau[i].sub(&f_terms[i]).sub(&grad_u[i]);
        for j in 0..nl {
            let v2 = qd[j].dot(&qd[j]);
            let q = column(&links[j].q);
            rhs = rhs.add(&mass_blocks[i][j].mul(&q).scale(&v2));
        }
        let ci = basis[i].transpose().mul(&rhs);
        for r in 0..sizes[i] {
            *c.at_mut(offs[i] + r, 0) = tb(ci.at(r, 0));
        }
    }

    let grad_t_simplified: Vec<PMat> = grad_t.iter().map(|g| g.map(tb)).collect();
    let mech = Mechanics {
        links,
        manifolds,
        positions,
        mass_values,
        kinetic,
        potential,
        mass_blocks,
        f_terms,
        grad_u,
        grad_t: grad_t_simplified,
        tau,
        equations,
        reduced: Reduced { sizes, a, c },
    };
    check_coefficients(m, &mech, cx);
    if cx.is_ok() {
        check_regular(m, &mech, cx);
    }
    cx.is_ok().then_some(mech)
}

/// Rejects derived forms with a coefficient that `f64`, in which the generated code computes,
/// cannot hold (e.g. from `1e200 * 1e200`): its literal would be infinite or vanish.
fn check_coefficients(m: &Checked, mech: &Mechanics, cx: &mut Diagnostics) {
    let mats = mech
        .positions
        .iter()
        .chain(mech.mass_blocks.iter().flatten())
        .chain(&mech.f_terms)
        .chain(&mech.grad_u)
        .chain(&mech.grad_t)
        .chain(&mech.tau)
        .chain(&mech.equations)
        .chain([&mech.reduced.a, &mech.reduced.c]);
    let polys = mats
        .flat_map(|x| x.data.iter())
        .chain(&mech.mass_values)
        .chain([&mech.kinetic, &mech.potential]);
    for p in polys {
        if let Some((_, c)) = p.terms().find(|(_, c)| !fits_f64(c)) {
            // log₁₀ |c| from the bit lengths, enough to say how far out of range it is.
            let bits = c.numer().bits() as i64 - c.denom().bits() as i64;
            let log10 = (bits as f64 * std::f64::consts::LOG10_2).round() as i64;
            cx.error(m.name.span(), msg::coefficient_out_of_range(log10));
            return;
        }
    }
}

/// A small deterministic generator for the expansion-time checks.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Rejects models whose mass matrix is singular at random configurations (with the default
/// parameters), and masses that are not positive there.
fn check_regular(m: &Checked, mech: &Mechanics, cx: &mut Diagnostics) {
    let mut rng = Lcg(0x5eed_f00d);
    let params: Vec<f64> = m.params.iter().map(|p| p.default).collect();
    for (a, mv) in mech.mass_values.iter().enumerate() {
        let v = mv.eval(&|s| match s {
            Sym::Param(i) => params[i as usize],
            _ => 0.0,
        });
        if v.is_finite() && v <= 0.0 {
            cx.error_at(
                m.masses[a].mass_span,
                msg::nonpositive_mass(&m.masses[a].name),
            );
        }
    }
    if !cx.is_ok() {
        return;
    }
    let n = mech.reduced.a.rows;
    let mut singular_everywhere: Option<usize> = None;
    for trial in 0..4 {
        let mut q: Vec<Vec<f64>> = Vec::new();
        for l in &mech.links {
            let mut v: Vec<f64> = (0..l.q.len()).map(|_| rng.next()).collect();
            let nrm = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-3);
            v.iter_mut().for_each(|x| *x /= nrm);
            q.push(v);
        }
        let env = |s: Sym| match s {
            Sym::Param(i) => params[i as usize],
            Sym::Q(l, k) => q[l as usize][k as usize],
            _ => 0.0,
        };
        let mut a: Vec<Vec<f64>> = (0..n)
            .map(|r| (0..n).map(|c| mech.reduced.a.at(r, c).eval(&env)).collect())
            .collect();
        let scale = (0..n)
            .map(|i| a[i][i].abs())
            .fold(0.0, f64::max)
            .max(1e-300);
        // LDLᵀ without pivoting; the first vanishing pivot names the link.
        let mut bad = None;
        for k in 0..n {
            let d = a[k][k];
            if d.abs() <= 1e-9 * scale || !d.is_finite() {
                bad = Some(k);
                break;
            }
            let pivot_row = a[k].clone();
            for row in a.iter_mut().skip(k + 1) {
                let f = row[k] / d;
                for (x, p) in row.iter_mut().zip(&pivot_row).skip(k) {
                    *x -= f * p;
                }
            }
        }
        match bad {
            None => return,
            Some(k) => {
                let mut off = 0;
                let mut link = 0;
                for (i, s) in mech.reduced.sizes.iter().enumerate() {
                    if k < off + s {
                        link = i;
                        break;
                    }
                    off += s;
                }
                if trial == 0 {
                    singular_everywhere = Some(link);
                }
            }
        }
    }
    if let Some(l) = singular_everywhere {
        cx.error(m.links[l].name.span(), msg::singular(&m.links[l].name));
    }
}
