//! The model-level checks on the derived mechanics: every mass moves and every link moves a
//! mass, every coefficient fits `f64`, the masses are positive and the mass matrix is regular
//! somewhere.

use super::Mechanics;
use crate::check::Checked;
use crate::errors::{msg, Diagnostics};
use crate::symbolic::poly::{fits_f64, PMat, Poly, Sym};

/// Reports masses whose position depends on no link (and bodies that neither move nor turn),
/// and links that move no mass. `jac` holds the Jacobians of the `n_masses` masses, then of the
/// bodies' axis points `axes` (weight, position, body index).
pub(super) fn check_moving(
    m: &Checked,
    n_masses: usize,
    axes: &[(Poly, PMat, usize)],
    jac: &[Vec<PMat>],
    cx: &mut Diagnostics,
) {
    for (a, mass) in m.masses.iter().enumerate() {
        if !jac[a].iter().all(PMat::is_zero) {
            continue;
        }
        match m.rotations.iter().position(|r| r.mass == a) {
            None => cx.error_at(mass.position_span, msg::fixed_mass(&mass.name)),
            Some(b) => {
                let turns = axes
                    .iter()
                    .enumerate()
                    .any(|(k, x)| x.2 == b && !jac[n_masses + k].iter().all(PMat::is_zero));
                if !turns {
                    cx.error_at(mass.position_span, msg::fixed_body(&mass.name));
                }
            }
        }
    }
    for (i, l) in m.links.iter().enumerate() {
        if jac.iter().all(|ja| ja[i].is_zero()) {
            cx.error(l.name.span(), msg::massless_link(&l.name));
        }
    }
}

/// Rejects derived forms with a coefficient that `f64`, in which the generated code computes,
/// cannot hold (e.g. from `1e200 * 1e200`): its literal would be infinite or vanish.
pub(super) fn check_coefficients(m: &Checked, mech: &Mechanics, cx: &mut Diagnostics) {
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

/// Reports masses that are not positive with the default parameters.
fn check_positive_masses(m: &Checked, mech: &Mechanics, params: &[f64], cx: &mut Diagnostics) {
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
}

/// The index of the first vanishing pivot of an LDLᵀ factorisation without pivoting (relative
/// to the largest diagonal entry), `None` when the matrix is regular.
fn first_zero_pivot(mut a: Vec<Vec<f64>>) -> Option<usize> {
    let n = a.len();
    let scale = (0..n)
        .map(|i| a[i][i].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    for k in 0..n {
        let d = a[k][k];
        if d.abs() <= 1e-9 * scale || !d.is_finite() {
            return Some(k);
        }
        let pivot_row = a[k].clone();
        for row in a.iter_mut().skip(k + 1) {
            let f = row[k] / d;
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(k) {
                *x -= f * p;
            }
        }
    }
    None
}

/// The link whose block of the unknowns `w` holds unknown `k`.
fn link_of_unknown(sizes: &[usize], k: usize) -> usize {
    let mut off = 0;
    for (i, s) in sizes.iter().enumerate() {
        if k < off + s {
            return i;
        }
        off += s;
    }
    0
}

/// Rejects models whose mass matrix is singular at random configurations (with the default
/// parameters), and masses that are not positive there.
pub(super) fn check_regular(m: &Checked, mech: &Mechanics, cx: &mut Diagnostics) {
    let params: Vec<f64> = m.params.iter().map(|p| p.default).collect();
    check_positive_masses(m, mech, &params, cx);
    if !cx.is_ok() {
        return;
    }
    let mut rng = Lcg(0x5eed_f00d);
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
        let a: Vec<Vec<f64>> = (0..n)
            .map(|r| (0..n).map(|c| mech.reduced.a.at(r, c).eval(&env)).collect())
            .collect();
        match first_zero_pivot(a) {
            None => return,
            Some(k) if trial == 0 => {
                singular_everywhere = Some(link_of_unknown(&mech.reduced.sizes, k));
            }
            Some(_) => {}
        }
    }
    if let Some(l) = singular_everywhere {
        cx.error(m.links[l].name.span(), msg::singular(&m.links[l].name));
    }
}
