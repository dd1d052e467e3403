//! `furuta animate` (and `simulate --animate`): one self-contained HTML page that shows a run in
//! 3-D — the links and point masses at every frame, placed by the model's generated positions.
//!
//! The positions are computed here, in Rust, by [`Model::mass_positions`] and embedded in the page
//! as data; the page's script only projects and draws them. The page needs no network: its script
//! and style are inline.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use clap::Args;
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::Model;

use super::flags::{Params, ParamsArg};
use super::state;
use super::values::{csv_lines, numbers, CsvRow};
use super::{unknown_model, Failure};

/// Frames a page holds at most; longer runs are thinned evenly (the last frame always kept).
pub const MAX_FRAMES: usize = 3000;

/// Arguments of `animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// The CSV a `furuta simulate` run wrote (columns t, q…, qdot…, energy).
    pub csv: PathBuf,
    /// The model the run used (see `furuta list`).
    #[arg(long)]
    pub model: String,
    /// The parameters the run changed (`--params` of `simulate`).
    #[command(flatten)]
    pub params: ParamsArg,
    /// The constant torques the run used, shown beside the animation (default 0, or the CSV's
    /// columns named like the model's torques).
    #[arg(long, value_name = "U,...", allow_hyphen_values = true)]
    pub u: Option<String>,
    /// The page to write (`.html`), or an animated GIF (`.gif`).
    #[arg(long, value_name = "FILE.html|FILE.gif")]
    pub out: PathBuf,
}

/// One state of a run: what a CSV row holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time [s].
    pub t: f64,
    /// Ambient configuration.
    pub q: Vec<f64>,
    /// Ambient velocity.
    pub qd: Vec<f64>,
    /// Total energy the run recorded [J], when it did.
    pub energy: Option<f64>,
    /// The inputs at this time.
    pub u: Vec<f64>,
}

/// Runs `animate` with `args`.
pub fn run(args: &AnimateArgs) -> Result<(), Failure> {
    check_out(&args.out)?;
    let params = args.params.parse()?;
    let u = args
        .u
        .as_deref()
        .map(|text| numbers("u", text))
        .transpose()?;
    let text = fs::read_to_string(&args.csv)
        .map_err(|e| Failure::Usage(format!("{}: cannot read it: {e}", args.csv.display())))?;
    let job = Job {
        csv_name: args.csv.display().to_string(),
        text,
        params,
        u,
        out: args.out.clone(),
    };
    furuta::models::visit(&args.model, job).ok_or_else(|| unknown_model(&args.model))?
}

/// Whether `path` asks for an animated GIF rather than a page.
fn is_gif(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gif"))
}

/// Refuses an output that is neither an HTML page nor a GIF.
pub fn check_out(path: &Path) -> Result<(), Failure> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("html" | "htm" | "gif") => Ok(()),
        _ => Err(Failure::Usage(format!(
            "--out {}: the animation is an HTML page or a GIF; the file must end in .html or .gif",
            path.display()
        ))),
    }
}

/// What the visitor needs for `animate`.
struct Job {
    csv_name: String,
    text: String,
    params: Params,
    u: Option<Vec<f64>>,
    out: PathBuf,
}

impl Visitor for Job {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let mut model = base;
        self.params.apply(&mut model, name)?;
        if let Some(u) = &self.u {
            if u.len() != NU {
                return Err(Failure::Usage(format!(
                    "--u has {} values, {name} has {}",
                    u.len(),
                    state::torques_phrase(state::meta::<M, NQ, NU>().torques)
                )));
            }
        }
        let frames = read_csv::<M, NQ, NU>(&self.csv_name, &self.text, self.u.as_deref())?;
        if let Some(e) = frames[0].energy {
            let q = SVector::<f64, NQ>::from_column_slice(&frames[0].q);
            let qd = SVector::<f64, NQ>::from_column_slice(&frames[0].qd);
            let mine = model.energy(&q, &qd);
            if (mine - e).abs() > 1e-9 * mine.abs().max(e.abs()).max(1.0) {
                eprintln!(
                    "note: the CSV's energy at t = {} is {e} J, {name} with these parameters gives {mine} J; were --params those of the run?",
                    frames[0].t
                );
            }
        }
        write_page(&model, name, &frames, &self.out)
    }
}

/// Reads a CSV of `furuta simulate` for a model `M`: the columns are found by name (`t`,
/// `q1_1`, …, `qdot1_1`, …, `energy` when present, a column per torque when present).
fn read_csv<M, const NQ: usize, const NU: usize>(
    csv: &str,
    text: &str,
    u: Option<&[f64]>,
) -> Result<Vec<Frame>, Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let bad = |msg: String| Failure::Usage(format!("{csv}: {msg}"));
    let (header, lines) = csv_lines(text)
        .ok_or_else(|| bad("empty; expected the CSV of 'furuta simulate'".into()))?;
    let column = |name: &str| header.iter().position(|h| *h == name);
    let links = state::links(M::MANIFOLDS);
    let names = |prefix: &str| -> Vec<String> {
        links
            .iter()
            .flat_map(|l| {
                (1..=l.manifold.ambient()).map(move |c| format!("{prefix}{}_{c}", l.number))
            })
            .collect()
    };
    let find = |names: Vec<String>| -> Result<Vec<usize>, Failure> {
        names
            .iter()
            .map(|n| {
                column(n).ok_or_else(|| {
                    bad(format!(
                        "no column '{n}' (the model has {} links: {})",
                        links.len(),
                        state::layout(M::MANIFOLDS)
                    ))
                })
            })
            .collect()
    };
    let t_col = column("t").ok_or_else(|| bad("no column 't'".into()))?;
    let q_cols = find(names("q"))?;
    let qd_cols = find(names("qdot"))?;
    let e_col = column("energy");
    let u_cols: Vec<Option<usize>> = state::meta::<M, NQ, NU>()
        .torques
        .iter()
        .enumerate()
        .map(|(k, name)| column(name).or_else(|| column(&format!("u{}", k + 1))))
        .collect();
    let mut frames = Vec::new();
    for (number, line) in lines {
        let row = CsvRow::new(number, line, &header);
        let cell = |c: usize| row.number(c).map_err(bad);
        let q = q_cols
            .iter()
            .map(|&c| cell(c))
            .collect::<Result<Vec<_>, _>>()?;
        state::check_unit_within(&format!("line {}: q", number + 1), &q, &links, 1e-6)
            .map_err(bad)?;
        let inputs = u_cols
            .iter()
            .enumerate()
            .map(|(k, c)| match c {
                Some(c) => cell(*c),
                None => Ok(u.map_or(0.0, |u| u[k])),
            })
            .collect::<Result<Vec<_>, _>>()?;
        frames.push(Frame {
            t: cell(t_col)?,
            q,
            qd: qd_cols.iter().map(|&c| cell(c)).collect::<Result<_, _>>()?,
            energy: e_col.map(cell).transpose()?,
            u: inputs,
        });
    }
    if frames.is_empty() {
        return Err(bad("no rows after the header".into()));
    }
    Ok(frames)
}

/// Writes the page for `frames` of `model` to `out`.
pub fn write_page<M, const NQ: usize, const NU: usize>(
    model: &M,
    name: &str,
    frames: &[Frame],
    out: &Path,
) -> Result<(), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    if is_gif(out) {
        return write_gif(model, frames, out);
    }
    let html = page(model, name, frames);
    fs::write(out, html).map_err(|e| Failure::Failed(format!("writing {}: {e}", out.display())))
}

/// GIF size in pixels.
const GIF_SIZE: (u32, u32) = (480, 400);
/// GIF frames at most.
const GIF_FRAMES: usize = 300;

/// Writes an animated GIF of `frames`: the page's default view (the same camera), in real time
/// (frames of at least 40 ms), with the time in a corner when a font is found.
fn write_gif<M, const NQ: usize, const NU: usize>(
    model: &M,
    frames: &[Frame],
    out: &Path,
) -> Result<(), Failure>
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let fail = |e: String| Failure::Failed(format!("writing {}: {e}", out.display()));
    let points: Vec<Vec<[f64; 3]>> = frames
        .iter()
        .map(|f| {
            let q = SVector::<f64, NQ>::from_column_slice(&f.q);
            model
                .mass_positions(&q)
                .into_iter()
                .map(|x| [x.x, x.y, x.z])
                .collect()
        })
        .collect();
    let r = points
        .iter()
        .flatten()
        .flat_map(|p| p.iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    let camera = Camera {
        r: if r > 0.0 && r.is_finite() { r } else { 1.0 },
        size: GIF_SIZE,
    };
    let (picked, delay_ms) = gif_schedule(frames);
    let labels = super::plot::register_font().is_some();
    let palette = gif_palette();
    let (w, h) = GIF_SIZE;
    let flat: Vec<u8> = palette.iter().flatten().copied().collect();
    let file = fs::File::create(out).map_err(|e| fail(e.to_string()))?;
    let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), w as u16, h as u16, &flat)
        .map_err(|e| fail(e.to_string()))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| fail(e.to_string()))?;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    for (j, &k) in picked.iter().enumerate() {
        let trail = &picked[j.saturating_sub(60)..=j];
        let label = labels.then(|| format!("t = {:.2} s", frames[k].t));
        draw_gif_frame(&mut rgb, &camera, &points, trail, label)
            .map_err(|e| fail(e.to_string()))?;
        let frame = gif::Frame {
            width: w as u16,
            height: h as u16,
            buffer: std::borrow::Cow::Owned(rgb.chunks(3).map(|p| nearest(&palette, p)).collect()),
            delay: (delay_ms / 10) as u16,
            ..gif::Frame::default()
        };
        encoder
            .write_frame(&frame)
            .map_err(|e| fail(e.to_string()))?;
    }
    Ok(())
}

/// The frames a GIF shows, evenly spread over the run (one per 40 ms at most, at most
/// [`GIF_FRAMES`]), and the delay between them in ms.
fn gif_schedule(frames: &[Frame]) -> (Vec<usize>, u32) {
    let (t0, t1) = (frames[0].t, frames[frames.len() - 1].t);
    let n = frames.len();
    let wanted = (((t1 - t0) / 0.04).ceil() as usize)
        .clamp(1, GIF_FRAMES)
        .min(n);
    let delay_ms = (((t1 - t0) / wanted as f64) * 1000.0).round().max(40.0) as u32;
    let picked = (0..wanted)
        .map(|j| {
            if wanted == 1 {
                n - 1
            } else {
                j * (n - 1) / (wanted - 1)
            }
        })
        .collect();
    (picked, delay_ms)
}

/// The page's default camera for a GIF of `size` pixels: a perspective view from azimuth −0.7
/// and elevation 0.35 rad, framing a ball of radius `r` around the base.
struct Camera {
    r: f64,
    size: (u32, u32),
}

impl Camera {
    /// The pixel of the point `p`.
    fn project(&self, p: [f64; 3]) -> (i32, i32) {
        let (w, h) = (f64::from(self.size.0), f64::from(self.size.1));
        let (az, el) = (-0.7f64, 0.35f64);
        let (ca, sa, ce, se) = (az.cos(), az.sin(), el.cos(), el.sin());
        let x1 = ca * p[0] + sa * p[1];
        let y1 = -sa * p[0] + ca * p[1];
        let up = p[2] * ce + y1 * se;
        let depth = y1 * ce - p[2] * se;
        let dist = 4.0 * self.r;
        let s = dist / (dist + depth) * w.min(h) / (2.6 * self.r);
        (
            (w / 2.0 + s * x1).round() as i32,
            (0.45 * h - s * up).round() as i32,
        )
    }
}

/// One global palette: the colours drawn and the greys of anti-aliased edges. Frames are mapped
/// to it exactly (nearest colour), so the tip keeps its colour in every frame.
fn gif_palette() -> Vec<[u8; 3]> {
    let mut palette: Vec<[u8; 3]> = vec![
        [255, 255, 255],
        [187, 187, 187],
        [51, 51, 51],
        [224, 128, 128],
        [112, 176, 112],
        [112, 144, 224],
        [31, 119, 180],
        [214, 39, 40],
        [240, 177, 177],
        [0, 0, 0],
    ];
    palette.extend((1..16).map(|k| [(k * 16) as u8; 3]));
    palette
}

/// The index of the palette colour nearest to the pixel `p` (RGB).
fn nearest(palette: &[[u8; 3]], p: &[u8]) -> u8 {
    let d = |c: &[u8; 3]| -> i32 {
        (0..3)
            .map(|i| (i32::from(p[i]) - i32::from(c[i])).pow(2))
            .sum()
    };
    (0..palette.len())
        .min_by_key(|&i| d(&palette[i]))
        .unwrap_or(0) as u8
}

/// Draws one GIF frame into `rgb`: the post, the axes, the chain at the last frame of `trail`
/// with the tip's recent path (`trail`, indices into `points`), and the `label`.
fn draw_gif_frame(
    rgb: &mut [u8],
    camera: &Camera,
    points: &[Vec<[f64; 3]>],
    trail: &[usize],
    label: Option<String>,
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;

    let (r, k) = (camera.r, trail[trail.len() - 1]);
    let project = |p| camera.project(p);
    let m = points[k].len();
    let root = BitMapBackend::with_buffer(rgb, camera.size).into_drawing_area();
    root.fill(&WHITE)?;
    let o = project([0.0, 0.0, 0.0]);
    let seg = |a: (i32, i32), b: (i32, i32), c: RGBColor, width: u32| {
        PathElement::new(vec![a, b], c.stroke_width(width))
    };
    root.draw(&seg(
        project([0.0, 0.0, -0.9 * r]),
        o,
        RGBColor(187, 187, 187),
        6,
    ))?;
    let a = 0.35 * r;
    root.draw(&seg(o, project([a, 0.0, 0.0]), RGBColor(224, 128, 128), 2))?;
    root.draw(&seg(o, project([0.0, a, 0.0]), RGBColor(112, 176, 112), 2))?;
    root.draw(&seg(o, project([0.0, 0.0, a]), RGBColor(112, 144, 224), 2))?;
    let path: Vec<(i32, i32)> = (trail[0]..=k).map(|i| project(points[i][m - 1])).collect();
    root.draw(&PathElement::new(
        path,
        RGBColor(240, 177, 177).stroke_width(2),
    ))?;
    let mut prev = o;
    for p in &points[k] {
        let s = project(*p);
        root.draw(&seg(prev, s, RGBColor(51, 51, 51), 4))?;
        prev = s;
    }
    root.draw(&Circle::new(o, 5, RGBColor(51, 51, 51).filled()))?;
    for p in &points[k][..m - 1] {
        root.draw(&Circle::new(
            project(*p),
            7,
            RGBColor(31, 119, 180).filled(),
        ))?;
    }
    root.draw(&Circle::new(
        project(points[k][m - 1]),
        8,
        RGBColor(214, 39, 40).filled(),
    ))?;
    if let Some(text) = label {
        root.draw(&Text::new(text, (10, 10), ("sans-serif", 18)))?;
    }
    root.present()?;
    Ok(())
}

/// The frames kept: all when there are at most [`MAX_FRAMES`], else an even stride and the last.
fn thinned(n: usize) -> Vec<usize> {
    if n <= MAX_FRAMES {
        return (0..n).collect();
    }
    let stride = n.div_ceil(MAX_FRAMES - 1);
    let mut kept: Vec<usize> = (0..n).step_by(stride).collect();
    if kept.last() != Some(&(n - 1)) {
        kept.push(n - 1);
    }
    kept
}

/// Appends `[a,b,…]` with round-trip formatting.
fn json_numbers(s: &mut String, xs: impl IntoIterator<Item = f64>) {
    s.push('[');
    for (i, x) in xs.into_iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        // Non-finite values cannot occur: the rows were checked finite, and polynomials of finite
        // numbers are finite unless they overflow, which the page shows as 0.
        let x = if x.is_finite() { x } else { 0.0 };
        let _ = write!(s, "{x:?}");
    }
    s.push(']');
}

/// Appends `["a","b",…]`; the names are Rust identifiers, so they need no escaping.
fn json_names(s: &mut String, names: &[&str]) {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    let _ = write!(s, "[{}]", quoted.join(","));
}

/// The page's data: times, positions (frame by frame, mass by mass, x y z), energy errors, inputs.
fn data<M, const NQ: usize, const NU: usize>(model: &M, name: &str, frames: &[Frame]) -> String
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let kept = thinned(frames.len());
    let energy = |f: &Frame| {
        f.energy.unwrap_or_else(|| {
            model.energy(
                &SVector::<f64, NQ>::from_column_slice(&f.q),
                &SVector::<f64, NQ>::from_column_slice(&f.qd),
            )
        })
    };
    let e0 = energy(&frames[0]);
    let mut s = String::new();
    let _ = write!(s, "{{\"model\":\"{name}\",\"masses\":");
    json_names(&mut s, state::meta::<M, NQ, NU>().masses);
    s.push_str(",\"torques\":");
    json_names(&mut s, state::meta::<M, NQ, NU>().torques);
    // Each input's unit (N m for a torque, V for a motor voltage; empty when not known).
    s.push_str(",\"units\":");
    json_names(&mut s, &state::input_units::<M, NQ, NU>());
    s.push_str(",\"t\":");
    json_numbers(&mut s, kept.iter().map(|&k| frames[k].t));
    s.push_str(",\"x\":");
    json_numbers(
        &mut s,
        kept.iter().flat_map(|&k| {
            let q = SVector::<f64, NQ>::from_column_slice(&frames[k].q);
            model
                .mass_positions(&q)
                .into_iter()
                .flat_map(|x| [x.x, x.y, x.z])
        }),
    );
    s.push_str(",\"de\":");
    json_numbers(&mut s, kept.iter().map(|&k| energy(&frames[k]) - e0));
    s.push_str(",\"u\":");
    json_numbers(
        &mut s,
        kept.iter().flat_map(|&k| frames[k].u.iter().copied()),
    );
    s.push('}');
    s
}

/// The whole page.
fn page<M, const NQ: usize, const NU: usize>(model: &M, name: &str, frames: &[Frame]) -> String
where
    M: Model<NQ, NU, Scalar = f64>,
{
    PAGE.replace("__TITLE__", name)
        .replace("__DATA__", &data(model, name, frames))
}

/// The page template: `__TITLE__` and `__DATA__` are filled in.
const PAGE: &str = include_str!("animate.html");
