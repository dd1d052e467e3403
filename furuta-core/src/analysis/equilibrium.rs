//! Rest equilibria: the hanging and inverted configurations of any model, and user-given ones,
//! checked.

use nalgebra::SVector;

use super::{linearize, AnalysisError, Linearization};
use crate::{Manifold, Model};

/// Which rest equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EquilibriumKind {
    /// Lowest potential energy.
    Hanging,
    /// Highest potential energy.
    Inverted,
    /// Given by the user and checked.
    Given,
}

impl EquilibriumKind {
    /// `"hanging"`, `"inverted"` or `"given"`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            EquilibriumKind::Hanging => "hanging",
            EquilibriumKind::Inverted => "inverted",
            EquilibriumKind::Given => "given",
        }
    }
}

/// A rest equilibrium `q̇ = 0`, `u = 0`, `q̈ = 0` of a model.
///
/// [`Equilibrium::hanging`] and [`Equilibrium::inverted`] are the rest equilibria of lowest and
/// highest potential energy. They are found for any declared model, not looked up: every
/// configuration whose links lie on coordinate axes is examined (the potential's extrema of
/// the usual chains are there, and there the paper's coordinates apply), then a multi-start
/// Riemannian gradient search over the whole manifold confirms that no configuration off the
/// axes has a lower (higher) potential; if one does, it is taken instead, polished to an
/// equilibrium by Newton's method on the accelerations (minimum-norm steps). Among
/// configurations of equal potential the one with links at `e1` first is chosen, so a link
/// that does not change the potential (the arm) sits at `e1`.
///
/// ```
/// use furuta_core::analysis::Equilibrium;
/// furuta_core::pendulum! {
///     /// A spherical pendulum.
///     pub model Spherical {
///         parameters { m: mass = 2.0, l: length = 1.5, g: real = 9.81 }
///         links { q: S2 }
///         masses { bob: m at l * q }
///         gravity g;
///     }
/// }
/// let p = Spherical::default();
/// let down = Equilibrium::hanging(&p).unwrap();
/// assert_eq!(down.q.as_slice(), &[0.0, 0.0, -1.0]);
/// let q = furuta_core::nalgebra::SVector::<f64, 3>::new(0.6, 0.0, 0.8);
/// let err = Equilibrium::given(&p, &q).unwrap_err();
/// assert!(err.to_string().starts_with("not an equilibrium: |q̈| = "));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium<const NQ: usize> {
    /// The configuration.
    pub q: SVector<f64, NQ>,
    /// How it was obtained.
    pub kind: EquilibriumKind,
    /// Its potential energy.
    pub potential: f64,
    /// `|q̈|` at rest with zero input (round-off).
    pub accel: f64,
}

impl<const NQ: usize> Equilibrium<NQ> {
    /// The rest equilibrium of lowest potential energy.
    ///
    /// # Errors
    /// When the search does not end at a verified equilibrium.
    pub fn hanging<M, const NU: usize>(model: &M) -> Result<Self, AnalysisError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        extremal(model, EquilibriumKind::Hanging)
    }

    /// The rest equilibrium of highest potential energy.
    ///
    /// # Errors
    /// When the search does not end at a verified equilibrium.
    pub fn inverted<M, const NU: usize>(model: &M) -> Result<Self, AnalysisError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        extremal(model, EquilibriumKind::Inverted)
    }

    /// Checks that `q` is a rest equilibrium (`q̈ = 0` at `q̇ = 0`, `u = 0`, to the tolerance
    /// of an angle error of 1e-9 rad).
    ///
    /// # Errors
    /// `not an equilibrium: |q̈| = …` when it is not; also when a link is not a unit vector (to
    /// 1e-9; it is renormalised) or a component is not finite.
    pub fn given<M, const NU: usize>(model: &M, q: &SVector<f64, NQ>) -> Result<Self, AnalysisError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        check(model, q, EquilibriumKind::Given)
    }

    /// The linearization at this equilibrium (`q̇ = 0`, `u = 0`).
    ///
    /// # Errors
    /// As [`linearize`].
    pub fn linearize<M, const NU: usize>(
        &self,
        model: &M,
    ) -> Result<Linearization<NQ, NU>, AnalysisError>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        linearize(model, &self.q, &SVector::zeros(), &SVector::zeros())
    }
}

fn check<M, const NQ: usize, const NU: usize>(
    model: &M,
    q: &SVector<f64, NQ>,
    kind: EquilibriumKind,
) -> Result<Equilibrium<NQ>, AnalysisError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let lin = linearize(model, q, &SVector::zeros(), &SVector::zeros())?;
    let q = lin.q;
    let accel = model
        .forward_dynamics(&q, &SVector::zeros(), &SVector::zeros())
        .norm();
    let tol = lin.rest_tolerance();
    if accel.is_nan() || accel > tol {
        return Err(AnalysisError::NotAnEquilibrium {
            accel,
            tolerance: tol,
        });
    }
    Ok(Equilibrium {
        q,
        kind,
        potential: model.potential_energy(&q),
        accel,
    })
}

/// Link offsets and ambient sizes.
fn layout(manifolds: &[Manifold]) -> Vec<(usize, usize)> {
    let mut off = 0;
    manifolds
        .iter()
        .map(|m| {
            let o = off;
            off += m.ambient();
            (o, m.ambient())
        })
        .collect()
}

/// The gradient of `U` projected onto the tangent space, link by link.
fn riemannian_gradient<M, const NQ: usize, const NU: usize>(
    model: &M,
    links: &[(usize, usize)],
    q: &SVector<f64, NQ>,
) -> SVector<f64, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut g = model.potential_gradient(q);
    for &(o, n) in links {
        let d = g.rows(o, n).dot(&q.rows(o, n));
        for r in 0..n {
            g[o + r] -= d * q[o + r];
        }
    }
    g
}

fn normalize_links<const NQ: usize>(links: &[(usize, usize)], q: &mut SVector<f64, NQ>) {
    for &(o, n) in links {
        let norm = q.rows(o, n).norm();
        for r in 0..n {
            q[o + r] /= norm;
        }
    }
}

/// Minimises `sign · U` from `q` by Riemannian gradient descent with backtracking.
fn descend<M, const NQ: usize, const NU: usize>(
    model: &M,
    links: &[(usize, usize)],
    mut q: SVector<f64, NQ>,
    sign: f64,
) -> SVector<f64, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let mut step = 1.0;
    let mut u = sign * model.potential_energy(&q);
    for _ in 0..2000 {
        let g = sign * riemannian_gradient(model, links, &q);
        let gn = g.norm();
        if gn == 0.0 || !gn.is_finite() {
            break;
        }
        let mut moved = false;
        for _ in 0..60 {
            let mut trial = q - g * (step / gn) * 0.5;
            normalize_links(links, &mut trial);
            let ut = sign * model.potential_energy(&trial);
            if ut < u {
                q = trial;
                u = ut;
                step = (step * 2.0).min(1.0);
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            break;
        }
    }
    q
}

fn extremal<M, const NQ: usize, const NU: usize>(
    model: &M,
    kind: EquilibriumKind,
) -> Result<Equilibrium<NQ>, AnalysisError>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let sign = if kind == EquilibriumKind::Hanging {
        1.0
    } else {
        -1.0
    };
    let links = layout(M::MANIFOLDS);
    // Axis points of each link in preference order: +e1, +e2, (+e3), −e1, −e2, (−e3).
    let choices: Vec<usize> = links.iter().map(|&(_, n)| 2 * n).collect();
    let total: usize = choices.iter().product();
    let config = |mut idx: usize| {
        let mut q = SVector::<f64, NQ>::zeros();
        for (l, &(o, n)) in links.iter().enumerate().rev() {
            let c = idx % choices[l];
            idx /= choices[l];
            q[o + c % n] = if c < n { 1.0 } else { -1.0 };
        }
        q
    };
    let mut axis_best: Option<(f64, SVector<f64, NQ>)> = None;
    let mut scale = 0.0f64;
    if total <= 1 << 16 {
        let grads: Vec<(SVector<f64, NQ>, f64, f64)> = (0..total)
            .map(|i| {
                let q = config(i);
                let g = riemannian_gradient(model, &links, &q).norm();
                (q, g, model.potential_gradient(&q).norm())
            })
            .collect();
        let gscale = grads.iter().map(|x| x.2).fold(0.0, f64::max);
        for (q, g, _) in &grads {
            let u = sign * model.potential_energy(q);
            scale = scale.max(u.abs());
            if *g <= 1e-12 * gscale && axis_best.as_ref().is_none_or(|(b, _)| u < *b) {
                axis_best = Some((u, *q));
            }
        }
    }
    // Multi-start search over the whole manifold (deterministic starts).
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut rand = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut search_best: Option<(f64, SVector<f64, NQ>)> = None;
    for _ in 0..24 {
        let mut q = SVector::<f64, NQ>::from_fn(|_, _| rand());
        normalize_links(&links, &mut q);
        let q = descend(model, &links, q, sign);
        let u = sign * model.potential_energy(&q);
        scale = scale.max(u.abs());
        if search_best.as_ref().is_none_or(|(b, _)| u < *b) {
            search_best = Some((u, q));
        }
    }
    let tie = 1e-9 * scale.max(f64::MIN_POSITIVE);
    let mut q = match (axis_best, search_best) {
        (Some((ua, qa)), Some((us, qs))) => {
            if us < ua - tie {
                qs
            } else {
                qa
            }
        }
        (Some((_, qa)), None) => qa,
        (None, Some((_, qs))) => qs,
        (None, None) => return Err(AnalysisError::NoConvergence("the equilibrium search")),
    };
    // Links that do not change the potential go to e1.
    for &(o, n) in &links {
        let mut trial = q;
        for r in 0..n {
            trial[o + r] = f64::from(r == 0);
        }
        if (model.potential_energy(&trial) - model.potential_energy(&q)).abs() <= tie
            && riemannian_gradient(model, &links, &trial).norm()
                <= riemannian_gradient(model, &links, &q).norm().max(tie)
        {
            q = trial;
        }
    }
    check(model, &polish(model, q), kind)
}

/// Newton's method on `ξ̈(ξ) = 0` at rest in the chart centred at the current point, with the
/// minimum-norm step (neutral directions, such as the arm, do not move): turns the end of a
/// gradient search into an equilibrium to round-off.
fn polish<M, const NQ: usize, const NU: usize>(
    model: &M,
    mut q: SVector<f64, NQ>,
) -> SVector<f64, NQ>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    for _ in 0..30 {
        let Ok(lin) = linearize(model, &q, &SVector::zeros(), &SVector::zeros()) else {
            break;
        };
        let d = lin.dim();
        let acc = lin.drift.rows(d, d).into_owned();
        if acc.norm() <= 1e-3 * lin.rest_tolerance() {
            break;
        }
        let a21 = lin.a21();
        let svd = a21.svd(true, true);
        let eps = 1e-12 * svd.singular_values.max();
        let Ok(step) = svd.solve(&acc, eps) else {
            break;
        };
        let mut x = nalgebra::DVector::zeros(2 * d);
        x.rows_mut(0, d).copy_from(&(-step));
        match lin.chart.try_from_local(&x) {
            Ok((next, _)) => q = next,
            Err(_) => break,
        }
    }
    q
}

#[cfg(test)]
mod tests {
    #[test]
    fn chart_is_reexported() {
        let q = nalgebra::SVector::<f64, 2>::new(0.0, -1.0);
        let c = super::super::Chart::new(&[crate::Manifold::S1], &q).unwrap();
        assert_eq!(c.coords(), ["xi11"]);
    }
}
