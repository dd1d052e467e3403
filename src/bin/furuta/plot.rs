//! The plot `simulate --plot` draws, as PNG or SVG: by default the joint angles (the arm's angle
//! and each other link's angle from where it hangs, unwrapped) and rates against time, and the
//! energy error `E(t) − E(0)`; with `--plot-kind ambient` the ambient components of the link
//! directions instead; with `--plot-kind phase` a phase portrait (angle, rate) of each link after
//! the arm.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::state::Link;
use furuta::Manifold;

/// What `--plot` draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlotKind {
    /// Joint angles and rates against time, and the energy error.
    Joints,
    /// The ambient components of the link directions against time, and the energy error.
    Ambient,
    /// A phase portrait (angle against rate) of each link after the arm.
    Phase,
}

/// The image formats `--plot` writes, chosen by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// A bitmap, `.png`.
    Png,
    /// A vector image, `.svg`.
    Svg,
}

impl ImageFormat {
    /// The format of `path`, from its extension (`.png` or `.svg`, any case).
    pub fn of(path: &Path) -> Result<ImageFormat, String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(format!(
                "--plot {}: the file must end in .png or .svg",
                path.display()
            )),
        }
    }
}

/// Samples of a trajectory, thinned so that a plot never holds more than about `cap` of them:
/// when the buffer fills, every other sample is dropped and the stride doubles.
#[derive(Debug)]
pub struct Recorder {
    nq: usize,
    nu: usize,
    cap: usize,
    stride: usize,
    seen: usize,
    /// Times of the kept samples.
    pub t: Vec<f64>,
    /// `q` of the kept samples, `nq` numbers each.
    pub q: Vec<f64>,
    /// `q̇` of the kept samples, `nq` numbers each.
    pub qd: Vec<f64>,
    /// `E − E(0)` of the kept samples.
    pub energy_error: Vec<f64>,
    /// The inputs applied at the kept samples, `nu` numbers each.
    pub u: Vec<f64>,
}

impl Recorder {
    /// An empty recorder for states of `nq` ambient coordinates and `nu` inputs.
    pub fn new(nq: usize, nu: usize, cap: usize) -> Recorder {
        Recorder {
            nq,
            nu,
            // An even cap keeps the next sample after a halving on the doubled stride.
            cap: cap.max(4) & !1,
            stride: 1,
            seen: 0,
            t: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            energy_error: Vec::new(),
            u: Vec::new(),
        }
    }

    /// Offers one sample (the state, its energy error and the inputs applied there); it is
    /// kept when it falls on the stride.
    pub fn push(&mut self, t: f64, q: &[f64], qd: &[f64], energy_error: f64, u: &[f64]) {
        if self.seen.is_multiple_of(self.stride) {
            self.keep(t, q, qd, energy_error, u);
            if self.t.len() >= self.cap {
                self.halve();
            }
        }
        self.seen += 1;
    }

    /// Offers the final sample: kept whatever the stride, so the plot reaches the end.
    pub fn finish(&mut self, t: f64, q: &[f64], qd: &[f64], energy_error: f64, u: &[f64]) {
        if self.t.last() != Some(&t) {
            self.keep(t, q, qd, energy_error, u);
        }
    }

    fn keep(&mut self, t: f64, q: &[f64], qd: &[f64], energy_error: f64, u: &[f64]) {
        self.t.push(t);
        self.q.extend_from_slice(&q[..self.nq]);
        self.qd.extend_from_slice(&qd[..self.nq]);
        self.energy_error.push(energy_error);
        // A run without inputs offers none; its samples are drawn without the input panel.
        self.u
            .extend((0..self.nu).map(|j| u.get(j).copied().unwrap_or(0.0)));
    }

    fn halve(&mut self) {
        let nq = self.nq;
        let kept: Vec<usize> = (0..self.t.len()).step_by(2).collect();
        self.t = kept.iter().map(|&k| self.t[k]).collect();
        self.energy_error = kept.iter().map(|&k| self.energy_error[k]).collect();
        self.q = kept
            .iter()
            .flat_map(|&k| self.q[k * nq..(k + 1) * nq].iter().copied())
            .collect();
        self.qd = kept
            .iter()
            .flat_map(|&k| self.qd[k * nq..(k + 1) * nq].iter().copied())
            .collect();
        let nu = self.nu;
        self.u = kept
            .iter()
            .flat_map(|&k| self.u[k * nu..(k + 1) * nu].iter().copied())
            .collect();
        self.stride *= 2;
    }
}

/// What to draw.
pub struct PlotData<'a> {
    /// The model's name, for the captions.
    pub title: &'a str,
    /// Names of the ambient components of `q` (`q1_1`, …).
    pub names: &'a [String],
    /// The samples.
    pub samples: &'a Recorder,
    /// What to draw.
    pub kind: PlotKind,
    /// The links of the model.
    pub links: &'a [Link],
    /// The hanging configuration the joint angles are measured from (ambient, link by link).
    pub hanging: &'a [f64],
    /// Legends of the inputs with their units (`V [V]`, `tau1 [N m]`), for the input panel of
    /// the joints plot; empty for a run without inputs.
    pub inputs: &'a [String],
}

/// One joint's angle and rate at the kept samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// `θ1`, `θ2`, …
    pub name: String,
    /// What the angle is, for legends.
    pub angle_label: String,
    /// What the rate is, for legends.
    pub rate_label: String,
    /// The angle [rad], unwrapped (continuous across ±π) on S¹ links.
    pub angle: Vec<f64>,
    /// The rate [rad/s].
    pub rate: Vec<f64>,
}

/// The joint angles of `samples`: link 1 (the arm) by its direction `atan2(q1_2, q1_1)`, every
/// other S¹ link by its signed angle from its direction in `hanging`, both unwrapped, with the
/// rate `q_1 q̇_2 − q_2 q̇_1` (`dθ/dt`); an S² link by its tilt from its hanging direction (in `[0, π]`)
/// with its angular speed `|q̇|`.
pub fn joints(links: &[Link], hanging: &[f64], samples: &Recorder) -> Vec<Joint> {
    let nq = samples.nq;
    let n = samples.t.len();
    links
        .iter()
        .map(|link| {
            let h = link.of(hanging);
            let k = link.number;
            let mut angle = Vec::with_capacity(n);
            let mut rate = Vec::with_capacity(n);
            for j in 0..n {
                let q = link.of(&samples.q[j * nq..(j + 1) * nq]);
                let qd = link.of(&samples.qd[j * nq..(j + 1) * nq]);
                match link.manifold {
                    Manifold::S1 => {
                        let a = if k == 1 {
                            q[1].atan2(q[0])
                        } else {
                            (h[0] * q[1] - h[1] * q[0]).atan2(h[0] * q[0] + h[1] * q[1])
                        };
                        angle.push(match angle.last() {
                            Some(&prev) => unwrap(prev, a),
                            None => a,
                        });
                        rate.push(q[0] * qd[1] - q[1] * qd[0]);
                    }
                    Manifold::S2 => {
                        let cross = [
                            h[1] * q[2] - h[2] * q[1],
                            h[2] * q[0] - h[0] * q[2],
                            h[0] * q[1] - h[1] * q[0],
                        ];
                        let c = h[0] * q[0] + h[1] * q[1] + h[2] * q[2];
                        angle.push(super::state::norm(&cross).atan2(c));
                        rate.push(super::state::norm(qd));
                    }
                }
            }
            let (angle_label, rate_label) = match (link.manifold, k) {
                (Manifold::S1, 1) => (format!("θ{k} (arm)"), format!("dθ{k}/dt")),
                (Manifold::S1, _) => (format!("θ{k} from hanging"), format!("dθ{k}/dt")),
                (Manifold::S2, _) => (format!("tilt of q{k} from hanging"), format!("|dq{k}/dt|")),
            };
            Joint {
                name: format!("θ{k}"),
                angle_label,
                rate_label,
                angle,
                rate,
            }
        })
        .collect()
}

/// The hanging configuration of `model` (its rest equilibrium of least potential energy), the
/// zero of the joint angles; when the search fails, every S¹ link at `−e2` and S² link at `−e3`
/// (where the shipped models hang).
pub fn hanging<M, const NQ: usize, const NU: usize>(model: &M) -> Vec<f64>
where
    M: furuta::Model<NQ, NU, Scalar = f64>,
{
    match furuta::analysis::Equilibrium::hanging(model) {
        Ok(e) => e.q.as_slice().to_vec(),
        Err(_) => M::MANIFOLDS
            .iter()
            .flat_map(|m| match m {
                Manifold::S1 => vec![0.0, -1.0],
                Manifold::S2 => vec![0.0, 0.0, -1.0],
            })
            .collect(),
    }
}

/// `a` plus the multiple of 2π that brings it nearest `prev`.
fn unwrap(prev: f64, a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a + tau * ((prev - a) / tau).round()
}

/// A picture drawn with plotters on any backend: `simulate`'s time series ([`PlotData`]) and
/// `basin`'s heat map, written by [`write_image`].
pub trait Figure {
    /// Draws the picture on `root`; without `labels` (no font was found) it draws no text.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        labels: bool,
    ) -> DrawResult<DB>;
}

impl Figure for PlotData<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        labels: bool,
    ) -> DrawResult<DB> {
        draw(root, self, labels)
    }
}

/// Writes `figure` to `path` in `format`, `size` pixels (width, height). Returns a note for the
/// user when no font was found and the picture carries no text.
pub fn write_image(
    path: &Path,
    format: ImageFormat,
    size: (u32, u32),
    figure: &impl Figure,
) -> Result<Option<String>, String> {
    let font = register_font();
    let labels = font.is_some();
    let fail = |e: String| format!("drawing {}: {e}", path.display());
    match format {
        ImageFormat::Png => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            figure
                .draw(&root, labels)
                .map_err(|e| fail(e.to_string()))?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        ImageFormat::Svg => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure
                .draw(&root, labels)
                .map_err(|e| fail(e.to_string()))?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
    }
    Ok((!labels).then(|| {
        format!(
            "no font found, so {} has no text; set FURUTA_FONT to a .ttf file",
            path.display()
        )
    }))
}

/// Fonts tried, in order, after `$FURUTA_FONT`.
const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "/Library/Fonts/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Registers the first readable font as plotters' `sans-serif`; its path, or `None`.
pub fn register_font() -> Option<PathBuf> {
    let candidates = std::env::var_os("FURUTA_FONT")
        .map(PathBuf::from)
        .into_iter()
        .chain(FONT_PATHS.iter().map(PathBuf::from));
    for path in candidates {
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        // plotters keeps fonts for the life of the process; one font is read once per run.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
            return Some(path);
        }
    }
    None
}

/// Distinct colours that read on white.
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

/// What drawing on a backend `DB` returns.
pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws the plot of `data.kind` on `root`: the panels of that kind, each with its axes
/// labelled when `labels` (a font was found).
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    labels: bool,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let s = data.samples;
    let t0 = s.t.first().copied().unwrap_or(0.0);
    let mut t1 = s.t.last().copied().unwrap_or(1.0);
    if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        t1 = t0 + 1.0;
    }
    let energy: Vec<Series> = vec![("E - E(0)".to_string(), zip_t(&s.t, &s.energy_error))];
    match data.kind {
        PlotKind::Ambient => draw_ambient(root, data, labels, (t0, t1), &energy),
        PlotKind::Joints => draw_joints(root, data, labels, (t0, t1), &energy),
        PlotKind::Phase => draw_phase(root, data, labels),
    }
}

/// The ambient components of `q` over time (upper 3/5), the energy error below.
fn draw_ambient<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    labels: bool,
    (t0, t1): (f64, f64),
    energy: &[Series],
) -> DrawResult<DB> {
    let s = data.samples;
    let nq = s.nq;
    let (_, height) = root.dim_in_pixel();
    let (upper, lower) = root.split_vertically(height * 3 / 5);
    let series: Vec<Series> = data
        .names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let points = (0..s.t.len()).map(|k| (s.t[k], s.q[k * nq + j])).collect();
            (name.clone(), points)
        })
        .collect();
    let caption = format!("{}: link directions (ambient components)", data.title);
    let axes = Axes::new(&caption, "t [s]", "component of q [1]", labels);
    panel(&upper, &axes, Some((t0, t1, -1.1, 1.1)), &series, false)?;
    let axes = Axes::new("energy error", "t [s]", "E(t) - E(0) [J]", labels);
    panel(
        &lower,
        &axes,
        Some((t0, t1, f64::NAN, f64::NAN)),
        energy,
        true,
    )
}

/// The joint angles, their rates and the energy error over time, one panel each.
fn draw_joints<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    labels: bool,
    (t0, t1): (f64, f64),
    energy: &[Series],
) -> DrawResult<DB> {
    let s = data.samples;
    let joints = joints(data.links, data.hanging, s);
    let nu = data.inputs.len().min(s.nu);
    let areas = root.split_evenly((if nu > 0 { 4 } else { 3 }, 1));
    let angles: Vec<Series> = joints
        .iter()
        .map(|j| (format!("{} [rad]", j.angle_label), zip_t(&s.t, &j.angle)))
        .collect();
    let rates: Vec<Series> = joints
        .iter()
        .map(|j| (format!("{} [rad/s]", j.rate_label), zip_t(&s.t, &j.rate)))
        .collect();
    let whole = Some((t0, t1, f64::NAN, f64::NAN));
    let caption = format!("{}: joint angles", data.title);
    let axes = Axes::new(&caption, "t [s]", "angle [rad]", labels);
    panel(&areas[0], &axes, whole, &angles, false)?;
    let axes = Axes::new("joint rates", "t [s]", "rate [rad/s]", labels);
    panel(&areas[1], &axes, whole, &rates, false)?;
    if nu > 0 {
        let inputs: Vec<Series> = data.inputs[..nu]
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let points = (0..s.t.len())
                    .map(|k| (s.t[k], s.u[k * s.nu + j]))
                    .collect();
                (name.clone(), points)
            })
            .collect();
        let axes = Axes::new("inputs applied", "t [s]", "input", labels);
        panel(&areas[2], &axes, whole, &inputs, false)?;
    }
    let axes = Axes::new("energy error", "t [s]", "E(t) - E(0) [J]", labels);
    panel(&areas[areas.len() - 1], &axes, whole, energy, true)
}

/// The phase portrait (angle, rate) of each link after the arm, side by side; a one-link chain
/// shows its only link.
fn draw_phase<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    labels: bool,
) -> DrawResult<DB> {
    let joints = joints(data.links, data.hanging, data.samples);
    let shown: Vec<&Joint> = if joints.len() > 1 {
        joints[1..].iter().collect()
    } else {
        joints.iter().collect()
    };
    let areas = root.split_evenly((1, shown.len().max(1)));
    for (area, j) in areas.iter().zip(shown) {
        let points: Vec<(f64, f64)> = j
            .angle
            .iter()
            .copied()
            .zip(j.rate.iter().copied())
            .collect();
        let caption = format!("{}: phase portrait of {}", data.title, j.name);
        let x = format!("{} [rad]", j.angle_label);
        let y = format!("{} [rad/s]", j.rate_label);
        let axes = Axes::new(&caption, &x, &y, labels);
        panel(area, &axes, None, &[(j.name.clone(), points)], false)?;
    }
    Ok(())
}

/// A named line: (legend, points).
type Series = (String, Vec<(f64, f64)>);

/// `(t_k, v_k)`.
fn zip_t(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    t.iter().copied().zip(v.iter().copied()).collect()
}

/// A panel's caption and axis descriptions (drawn only when a font was found).
struct Axes {
    caption: String,
    x: String,
    y: String,
    labels: bool,
}

impl Axes {
    fn new(caption: &str, x: &str, y: &str, labels: bool) -> Axes {
        Axes {
            caption: caption.into(),
            x: x.into(),
            y: y.into(),
            labels,
        }
    }
}

/// Draws `series` in `area`; `bounds` (x0, x1, y0, y1) fixes the ranges, NaN (or `None`) fits
/// them to the data. `sci` labels the y axis in scientific notation (and omits the legend).
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &Axes,
    bounds: Option<(f64, f64, f64, f64)>,
    series: &[Series],
    sci: bool,
) -> DrawResult<DB> {
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .collect();
    let ys: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .collect();
    let (fx0, fx1) = range(&xs);
    let (fy0, fy1) = range(&ys);
    let (x0, x1, y0, y1) = bounds.unwrap_or((fx0, fx1, fy0, fy1));
    let pick = |given: f64, fitted: f64| if given.is_nan() { fitted } else { given };
    let (x0, x1, y0, y1) = (pick(x0, fx0), pick(x1, fx1), pick(y0, fy0), pick(y1, fy1));
    let mut builder = ChartBuilder::on(area);
    builder.margin(12);
    if axes.labels {
        builder
            .caption(&axes.caption, ("sans-serif", 18))
            .x_label_area_size(40)
            .y_label_area_size(if sci { 80 } else { 60 });
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
    if axes.labels {
        let span = y1 - y0;
        chart
            .configure_mesh()
            .x_desc(axes.x.as_str())
            .y_desc(axes.y.as_str())
            .y_label_formatter(&|v| {
                // A tick at round-off distance from zero is zero.
                let v = if v.abs() < span * 1e-9 { 0.0 } else { *v };
                if sci {
                    format!("{v:.1e}")
                } else {
                    format!("{v:.1}")
                }
            })
            .draw()?;
    }
    for (j, (name, points)) in series.iter().enumerate() {
        let color = if sci { RED } else { COLORS[j % COLORS.len()] };
        let drawn = chart.draw_series(LineSeries::new(
            points.iter().copied(),
            color.stroke_width(2),
        ))?;
        if axes.labels && !sci {
            drawn
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
    }
    if axes.labels && !sci {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// A y range holding every value, padded; never empty.
fn range(v: &[f64]) -> (f64, f64) {
    let finite = v.iter().copied().filter(|x| x.is_finite());
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    if lo.is_infinite() || hi.is_infinite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05)
        .max(hi.abs().max(lo.abs()) * 1e-3)
        .max(1e-300);
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorder_thins_to_its_cap_and_keeps_the_ends() {
        let mut r = Recorder::new(1, 0, 64);
        for k in 0..10_000 {
            r.push(k as f64, &[k as f64], &[1.0], 0.0, &[]);
        }
        r.finish(9_999.0, &[9_999.0], &[1.0], 0.0, &[]);
        assert!(r.t.len() <= 65, "{}", r.t.len());
        assert!(r.t.len() >= 32, "{}", r.t.len());
        assert_eq!(r.t[0], 0.0);
        assert_eq!(*r.t.last().unwrap(), 9_999.0);
        // Kept samples are evenly spaced (the stride), except the final one.
        let d = r.t[1] - r.t[0];
        for w in r.t[..r.t.len() - 1].windows(2) {
            assert_eq!(w[1] - w[0], d);
        }
        assert_eq!(r.q, r.t);
    }

    #[test]
    fn recorder_keeps_each_samples_inputs_through_the_thinning() {
        let mut r = Recorder::new(1, 2, 16);
        for k in 0..1000 {
            let t = k as f64;
            r.push(t, &[t], &[1.0], 0.0, &[t, -t]);
        }
        r.finish(999.0, &[999.0], &[1.0], 0.0, &[999.0, -999.0]);
        assert_eq!(r.u.len(), 2 * r.t.len());
        for (k, t) in r.t.iter().enumerate() {
            assert_eq!((r.u[2 * k], r.u[2 * k + 1]), (*t, -*t));
        }
    }

    #[test]
    fn range_pads_a_constant() {
        let (lo, hi) = range(&[0.0, 0.0]);
        assert!(lo < 0.0 && hi > 0.0);
        let (lo, hi) = range(&[1e-12, 3e-12]);
        assert!(lo < 1e-12 && hi > 3e-12);
    }

    /// A run of the conventional pendulum's layout (two S¹ links) from angles `a(t)`, `b(t)`
    /// (b measured from hanging, `q2 = −e2`) and their rates.
    fn recorded(samples: &[(f64, f64, f64, f64, f64)]) -> Recorder {
        let mut r = Recorder::new(4, 0, 1 << 20);
        for &(t, a, ad, b, bd) in samples {
            // Hanging is (0, −1); the link at angle b from it is (sin b, −cos b).
            let q = [a.cos(), a.sin(), b.sin(), -b.cos()];
            let qd = [-a.sin() * ad, a.cos() * ad, b.cos() * bd, b.sin() * bd];
            r.push(t, &q, &qd, 0.0, &[]);
        }
        r
    }

    #[test]
    fn joint_angles_unwrap_and_measure_from_hanging() {
        let links = super::super::state::links(&[Manifold::S1, Manifold::S1]);
        // The arm turns 3 revolutions at 2 rad/s; the pendulum swings to ±3 rad about hanging
        // and goes over the top once (b grows past π).
        let samples: Vec<_> = (0..2000)
            .map(|k| {
                let t = k as f64 * 0.005;
                let b = 3.0 * (1.3 * t).sin() + 0.4 * t;
                let bd = 3.9 * (1.3 * t).cos() + 0.4;
                (t, 2.0 * t, 2.0, b, bd)
            })
            .collect();
        let r = recorded(&samples);
        let j = joints(&links, &[1.0, 0.0, 0.0, -1.0], &r);
        assert_eq!(j.len(), 2);
        for (k, &(_, a, ad, b, bd)) in samples.iter().enumerate() {
            assert!(
                (j[0].angle[k] - a).abs() < 1e-12,
                "{k}: {} vs {a}",
                j[0].angle[k]
            );
            assert!((j[0].rate[k] - ad).abs() < 1e-12);
            assert!(
                (j[1].angle[k] - b).abs() < 1e-12,
                "{k}: {} vs {b}",
                j[1].angle[k]
            );
            assert!((j[1].rate[k] - bd).abs() < 1e-12);
        }
        assert!(j[0].angle.last().unwrap() > &(3.0 * std::f64::consts::TAU));
    }

    #[test]
    fn spherical_link_tilt_and_speed() {
        let links = super::super::state::links(&[Manifold::S1, Manifold::S2]);
        let mut r = Recorder::new(5, 0, 16);
        // Tilted by 0.5 rad from hanging (−e3) towards e1, moving at 0.7 rad/s along e2.
        let q = [1.0, 0.0, 0.5f64.sin(), 0.0, -(0.5f64.cos())];
        let qd = [0.0, 0.0, 0.0, 0.7, 0.0];
        r.push(0.0, &q, &qd, 0.0, &[]);
        let j = joints(&links, &[1.0, 0.0, 0.0, 0.0, -1.0], &r);
        assert!((j[1].angle[0] - 0.5).abs() < 1e-15);
        assert!((j[1].rate[0] - 0.7).abs() < 1e-15);
    }
}
