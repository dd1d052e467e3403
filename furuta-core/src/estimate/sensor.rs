//! The sensors of a rig and their measurement models, in the tangent coordinates of the
//! estimate.

use nalgebra::{ComplexField, RealField, SMatrix, SVector};

use super::{link_angle, wrap_angle, Encoder, EstimateError};
use crate::model::Manifold;

/// One sensor of a rig. Each reads a fixed number of measured components
/// ([`Sensor::len`]); a measurement vector stacks the sensors' components in declaration order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sensor {
    /// An encoder on S¹ link `link` (0-based): reads the link's angle [`link_angle`] (rad, any
    /// branch: the residual is wrapped into `(−π, π]`), quantized by `encoder` to the lower
    /// edge of its count's interval ([`Encoder::read`]); the model takes the interval's middle,
    /// `y + Δ/2`, with the quantization's variance `Δ²/12`, multiplied by the number of
    /// samples in the quantization error's correlation time while the link crosses a cell in
    /// more than `3√3` samples (successive readings of one cell share one error; see
    /// `docs/estimation.md`). One component.
    Encoder {
        /// The link.
        link: usize,
        /// The encoder.
        encoder: Encoder,
    },
    /// The direction of link `link` (a unit vector of R² or R³ in the world frame, e.g. an
    /// IMU's estimate of a pendulum's axis): as many components as the link's ambient
    /// coordinates. The noise is isotropic on the sphere: the geodesic deviation from the true
    /// direction has standard deviation `std` (rad) along every tangent direction.
    Direction {
        /// The link.
        link: usize,
        /// Standard deviation of the direction on the sphere, rad.
        std: f64,
    },
    /// Ambient component `index` of the configuration `q` (dimensionless: a component of a unit
    /// vector), with additive noise of standard deviation `std`. One component.
    Position {
        /// The component of `q`.
        index: usize,
        /// Standard deviation.
        std: f64,
    },
    /// Ambient component `index` of the velocity `q̇` (1/s), with additive noise of standard
    /// deviation `std` (1/s). One component.
    Velocity {
        /// The component of `q̇`.
        index: usize,
        /// Standard deviation, 1/s.
        std: f64,
    },
}

impl Sensor {
    /// An encoder of `counts` counts per revolution on S¹ link `link`.
    ///
    /// # Errors
    /// [`EstimateError::Counts`] below 4 counts.
    pub const fn encoder(link: usize, counts: u32) -> Result<Self, EstimateError> {
        match Encoder::new(counts) {
            Ok(encoder) => Ok(Sensor::Encoder { link, encoder }),
            Err(e) => Err(e),
        }
    }

    /// The number of measured components: 1, or the link's ambient size for a direction.
    #[must_use]
    pub fn len(&self, manifolds: &[Manifold]) -> usize {
        match *self {
            Sensor::Direction { link, .. } => manifolds.get(link).map_or(0, |m| m.ambient()),
            _ => 1,
        }
    }

    /// The noise level to check: `(what, value)`.
    fn noise(&self) -> Option<(&'static str, f64)> {
        match *self {
            Sensor::Encoder { .. } => None,
            Sensor::Direction { std, .. } => Some(("the direction noise", std)),
            Sensor::Position { std, .. } => Some(("the position noise", std)),
            Sensor::Velocity { std, .. } => Some(("the velocity noise", std)),
        }
    }
}

/// The sensors of a rig, declared in code, with `NY` measured components in all (a fixed-size
/// list: no allocation, no `std`).
///
/// ```
/// use furuta_core::estimate::{Sensor, Sensors};
/// use furuta_core::Manifold;
/// const RIG: [Manifold; 2] = [Manifold::S1, Manifold::S2];
/// let s = Sensors::<4>::new(&RIG, 5, &[
///     Sensor::encoder(0, 2048).unwrap(),
///     Sensor::Direction { link: 1, std: 0.01 },
/// ]).unwrap();
/// assert_eq!(s.sensors().len(), 2);
/// // An encoder on the S² link is refused.
/// assert!(Sensors::<1>::new(&RIG, 5, &[Sensor::encoder(1, 2048).unwrap()]).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors<const NY: usize> {
    list: [Sensor; NY],
    len: usize,
}

impl<const NY: usize> Sensors<NY> {
    /// The sensors `list` of a chain of links on `manifolds` with `nq` ambient coordinates.
    ///
    /// # Errors
    /// A sensor on a missing link or an encoder on an S² link, an ambient component past `nq`,
    /// a noise that is not positive and finite, or components that do not add up to `NY`.
    pub fn new(manifolds: &[Manifold], nq: usize, list: &[Sensor]) -> Result<Self, EstimateError> {
        let filler = Sensor::Position { index: 0, std: 1.0 };
        let mut out = Self {
            list: [filler; NY],
            len: 0,
        };
        let mut row = 0;
        for (i, s) in list.iter().enumerate() {
            check_sensor(i, s, manifolds, nq)?;
            let n = s.len(manifolds);
            if row + n > NY || out.len >= NY {
                return Err(EstimateError::Dimension {
                    what: "the measurement",
                    expected: total_len(list, manifolds),
                    got: NY,
                });
            }
            out.list[out.len] = *s;
            out.len += 1;
            row += n;
        }
        if row != NY {
            return Err(EstimateError::Dimension {
                what: "the measurement",
                expected: row,
                got: NY,
            });
        }
        Ok(out)
    }

    /// The sensors, in declaration order.
    #[must_use]
    pub fn sensors(&self) -> &[Sensor] {
        &self.list[..self.len]
    }

    /// The number of residual components (degrees of freedom of the innovation): a direction
    /// sensor measures `n` components of a unit vector but `n − 1` independent ones.
    #[must_use]
    pub fn dof(&self, manifolds: &[Manifold]) -> usize {
        self.sensors()
            .iter()
            .map(|s| match *s {
                Sensor::Direction { link, .. } => manifolds[link].dim(),
                _ => 1,
            })
            .sum()
    }
}

fn total_len(list: &[Sensor], manifolds: &[Manifold]) -> usize {
    list.iter().map(|s| s.len(manifolds)).sum()
}

fn check_sensor(
    i: usize,
    s: &Sensor,
    manifolds: &[Manifold],
    nq: usize,
) -> Result<(), EstimateError> {
    if let Some((what, value)) = s.noise() {
        if !(value.is_finite() && value > 0.0) {
            return Err(EstimateError::Noise { what, value });
        }
    }
    let link = match *s {
        Sensor::Encoder { link, .. } | Sensor::Direction { link, .. } => link,
        Sensor::Position { index, .. } | Sensor::Velocity { index, .. } => {
            if index >= nq {
                return Err(EstimateError::NoSuchComponent {
                    sensor: i,
                    component: index,
                    components: nq,
                });
            }
            return Ok(());
        }
    };
    let Some(&m) = manifolds.get(link) else {
        return Err(EstimateError::NoSuchLink {
            sensor: i,
            link,
            links: manifolds.len(),
        });
    };
    if matches!(s, Sensor::Encoder { .. }) && m != Manifold::S1 {
        return Err(EstimateError::WrongManifold {
            sensor: i,
            link,
            expected: Manifold::S1,
        });
    }
    Ok(())
}

/// Where each link sits: its ambient offset and its first tangent coordinate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LinkSlot {
    pub(crate) offset: usize,
    pub(crate) col: usize,
    pub(crate) manifold: Manifold,
}

/// The linearized measurement at the estimate: residual `y − h(x̂)` (on the sphere: the
/// logarithm of the measured direction at the estimated one), its Jacobian `H` in the tangent
/// coordinates `δx = (δξ, δξ̇)` and the noise variances.
pub(crate) struct Linearized<const NX: usize, const NY: usize> {
    pub(crate) residual: SVector<f64, NY>,
    pub(crate) h: SMatrix<f64, NY, NX>,
    pub(crate) r: SVector<f64, NY>,
    /// The cell width `Δ` of an encoder's row, 0 elsewhere.
    pub(crate) cells: SVector<f64, NY>,
    /// The estimated rate of an encoder's link (rad/s), 0 elsewhere.
    pub(crate) rates: SVector<f64, NY>,
}

/// The ingredients of the measurement models at the estimate `(q, q̇)`: the tangent frame `t`
/// (`NQ × NX`, columns `0..d` are the basis, the rest zero) and the chart term `Γ = ∂q̇/∂ξ`.
pub(crate) struct AtEstimate<'a, const NQ: usize, const NX: usize> {
    pub(crate) q: &'a SVector<f64, NQ>,
    pub(crate) qd: &'a SVector<f64, NQ>,
    pub(crate) t: &'a SMatrix<f64, NQ, NX>,
    pub(crate) gamma: &'a SMatrix<f64, NQ, NX>,
    pub(crate) slots: &'a [LinkSlot],
    pub(crate) dim: usize,
}

impl<const NY: usize> Sensors<NY> {
    /// The residual, Jacobian and noise of the measurement `y` at the estimate.
    pub(crate) fn linearize<const NQ: usize, const NX: usize>(
        &self,
        at: &AtEstimate<'_, NQ, NX>,
        y: &SVector<f64, NY>,
    ) -> Linearized<NX, NY> {
        let mut out = Linearized {
            residual: SVector::zeros(),
            h: SMatrix::zeros(),
            r: SVector::repeat(1.0),
            cells: SVector::zeros(),
            rates: SVector::zeros(),
        };
        let mut row = 0;
        for s in self.sensors() {
            row += linearize_one(s, at, y, row, &mut out);
        }
        out
    }
}

/// One sensor's rows from `row` on; returns how many measured components it has.
fn linearize_one<const NQ: usize, const NX: usize, const NY: usize>(
    s: &Sensor,
    at: &AtEstimate<'_, NQ, NX>,
    y: &SVector<f64, NY>,
    row: usize,
    out: &mut Linearized<NX, NY>,
) -> usize {
    match *s {
        Sensor::Encoder { link, encoder } => {
            let l = at.slots[link];
            let angle = link_angle(&at.q.as_slice()[l.offset..l.offset + 2]);
            out.residual[row] = wrap_angle(y[row] + 0.5 * encoder.resolution() - angle);
            // On S¹ the tangent basis is S q (or ±e_j at the axes, which is S q or its
            // opposite): dθ = (S q)ᵀ dq = (S q)ᵀ t δξ.
            let sq = [-at.q[l.offset + 1], at.q[l.offset]];
            out.h[(row, l.col)] =
                sq[0] * at.t[(l.offset, l.col)] + sq[1] * at.t[(l.offset + 1, l.col)];
            out.r[row] = encoder.variance();
            out.cells[row] = encoder.resolution();
            out.rates[row] = sq[0] * at.qd[l.offset] + sq[1] * at.qd[l.offset + 1];
            1
        }
        Sensor::Direction { link, std } => {
            let l = at.slots[link];
            let n = l.manifold.ambient();
            let k = l.manifold.dim();
            direction_residual(at, l, y, row, out);
            for j in 0..k {
                out.h[(row + j, l.col + j)] = 1.0;
                out.r[row + j] = std * std;
            }
            n
        }
        Sensor::Position { index, std } => {
            out.residual[row] = y[row] - at.q[index];
            for c in 0..at.dim {
                out.h[(row, c)] = at.t[(index, c)];
            }
            out.r[row] = std * std;
            1
        }
        Sensor::Velocity { index, std } => {
            out.residual[row] = y[row] - at.qd[index];
            for c in 0..at.dim {
                out.h[(row, c)] = at.gamma[(index, c)];
                out.h[(row, at.dim + c)] = at.t[(index, c)];
            }
            out.r[row] = std * std;
            1
        }
    }
}

/// The logarithm of the measured direction at the estimated one, in the link's tangent basis:
/// `θ · Tᵀ y / |Tᵀ y|` with `θ = atan2(|Tᵀ y|, q̂ · y)` the geodesic distance (the measured
/// vector is normalised first). Its derivative along the true link at the estimate is the
/// identity, so `H` is `I` on the link's coordinates. The rows past the link's dimension stay
/// zero (residual, `H`) with unit variance: they add nothing to the update.
fn direction_residual<const NQ: usize, const NX: usize, const NY: usize>(
    at: &AtEstimate<'_, NQ, NX>,
    l: LinkSlot,
    y: &SVector<f64, NY>,
    row: usize,
    out: &mut Linearized<NX, NY>,
) {
    let n = l.manifold.ambient();
    let k = l.manifold.dim();
    let yv = &y.as_slice()[row..row + n];
    let norm = ComplexField::sqrt(yv.iter().map(|v| v * v).sum::<f64>());
    let mut c = [0.0; 2];
    let mut cos = 0.0;
    for r in 0..n {
        let yr = yv[r] / norm;
        cos += at.q[l.offset + r] * yr;
        for (j, cj) in c.iter_mut().enumerate().take(k) {
            *cj += at.t[(l.offset + r, l.col + j)] * yr;
        }
    }
    let sin = ComplexField::sqrt(c[0] * c[0] + c[1] * c[1]);
    let scale = if sin > 0.0 {
        RealField::atan2(sin, cos) / sin
    } else {
        1.0
    };
    for j in 0..k {
        out.residual[row + j] = c[j] * scale;
    }
}

/// # One sensor per link
impl<const NY: usize> Sensors<NY> {
    /// An encoder of `counts` counts on every S¹ link and a direction sensor of noise
    /// `direction_std` (rad) on every S² link, in chain order: the rig the command line and
    /// the Python package filter.
    ///
    /// # Errors
    /// As [`Sensor::encoder`] and [`Sensors::new`].
    pub fn per_link(
        manifolds: &[Manifold],
        nq: usize,
        counts: u32,
        direction_std: f64,
    ) -> Result<Self, EstimateError> {
        let encoder = Encoder::new(counts)?;
        let filler = Sensor::Position { index: 0, std: 1.0 };
        let mut list = [filler; NY];
        if manifolds.len() > NY {
            return Err(EstimateError::Dimension {
                what: "the measurement",
                expected: manifolds
                    .iter()
                    .map(|m| m.ambient() - 1 + usize::from(*m == Manifold::S2))
                    .sum(),
                got: NY,
            });
        }
        for (link, m) in manifolds.iter().enumerate() {
            list[link] = match m {
                Manifold::S1 => Sensor::Encoder { link, encoder },
                Manifold::S2 => Sensor::Direction {
                    link,
                    std: direction_std,
                },
            };
        }
        Self::new(manifolds, nq, &list[..manifolds.len()])
    }

    /// The configuration the measurement `y` reads when every link has an encoder or a
    /// direction sensor (the last one read wins): the starting point of a filter. `None` when
    /// a link is measured by neither or a direction is zero.
    #[must_use]
    pub fn configuration<const NQ: usize>(
        &self,
        manifolds: &[Manifold],
        y: &SVector<f64, NY>,
    ) -> Option<SVector<f64, NQ>> {
        let mut q = SVector::<f64, NQ>::zeros();
        let mut seen = [false; 32];
        let offset = |link: usize| manifolds[..link].iter().map(|m| m.ambient()).sum::<usize>();
        let mut row = 0;
        for s in self.sensors() {
            match *s {
                Sensor::Encoder { link, encoder } => {
                    let (o, a) = (offset(link), y[row] + 0.5 * encoder.resolution());
                    q[o] = ComplexField::cos(a);
                    q[o + 1] = ComplexField::sin(a);
                    *seen.get_mut(link)? = true;
                }
                Sensor::Direction { link, .. } => {
                    let (o, n) = (offset(link), manifolds[link].ambient());
                    let v = &y.as_slice()[row..row + n];
                    let norm = ComplexField::sqrt(v.iter().map(|x| x * x).sum::<f64>());
                    if !(norm > 0.0 && norm.is_finite()) {
                        return None;
                    }
                    for r in 0..n {
                        q[o + r] = v[r] / norm;
                    }
                    *seen.get_mut(link)? = true;
                }
                _ => {}
            }
            row += s.len(manifolds);
        }
        seen[..manifolds.len()].iter().all(|&s| s).then_some(q)
    }
}
