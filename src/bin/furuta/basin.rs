//! `furuta basin`: the basin of attraction of a controller, mapped on a grid of initial
//! conditions run in parallel on the nonlinear model; CSV and a heat map.

use std::io::{self, Write};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use clap::{Args, ValueEnum};
use furuta::control::{Controller, LocalLqr, SampledLoop, Saturated};
use furuta::integrate::{Integrator, Lgvi, Rk4};
use furuta::models::Visitor;
use furuta::nalgebra::DVector;
use furuta::state::State;
use furuta::Model;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;

use super::control::{self, At, Weights};
use super::digital::{Digital, LoopArgs};
use super::flags::{AtArg, LimitArg, Params, ParamsArg, WeightArgs};
use super::plot::{self, DrawResult, Figure, ImageFormat};
use super::values::{create, numbers};
use super::{unknown_model, Failure};

/// A state is settled when every entry of its local state `x = (ξ, ξ̇)` is within this
/// (`--settle`'s default).
pub const SETTLED: f64 = 1e-2;
/// Runs are integrated in segments of this length [s], checked for an early stop in between.
const SEGMENT: f64 = 0.5;

/// The controllers `basin` maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BasinController {
    /// The LQR of the equilibrium `--at`, limited to `--u-max`.
    Lqr,
}

/// The integrators `basin` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BasinIntegrator {
    /// Classical Runge–Kutta, projected onto the manifold after each step (about twice as fast
    /// here as lgvi, and of order 4).
    Rk4,
    /// The Lie group variational integrator.
    Lgvi,
}

/// Arguments of `basin`.
#[derive(Debug, Args)]
pub struct BasinArgs {
    /// The model (see `furuta list`).
    pub model: String,
    /// The controller.
    #[arg(long, value_enum)]
    pub controller: BasinController,
    #[command(flatten)]
    pub at: AtArg,
    /// Grid points per axis (N × N initial conditions).
    #[arg(long, value_name = "N", default_value_t = 50)]
    pub grid: usize,
    /// The two entries of x = (ξ, ξ̇) to vary (names as in `furuta lqr`'s "state"; default the
    /// last coordinate, the pendulum's, and its rate). The others start at 0.
    #[arg(long, value_name = "COORD,COORD")]
    pub over: Option<String>,
    /// Ranges of the two entries: `LO1,HI1,LO2,HI2` (default: ±0.9 for a coordinate, which is
    /// the sine of the link's angle from the equilibrium, ±5 1/s for a rate).
    #[arg(long, value_name = "LO1,HI1,LO2,HI2", allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Simulated time of each run [s].
    #[arg(
        long,
        value_name = "T",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    pub t_end: f64,
    /// Time step [s].
    #[arg(
        long,
        value_name = "H",
        default_value_t = 2e-3,
        allow_negative_numbers = true
    )]
    pub dt: f64,
    /// The integrator of each run.
    #[arg(long, value_enum, default_value_t = BasinIntegrator::Rk4)]
    pub integrator: BasinIntegrator,
    #[command(flatten)]
    pub limit: LimitArg,
    #[command(flatten)]
    pub weights: WeightArgs,
    #[command(flatten)]
    pub params: ParamsArg,
    /// The controller's digital loop: with --rate the LQR is designed in discrete time and runs
    /// sampled, reading exact states or --encoder-counts encoders through --observer.
    #[command(flatten)]
    pub digital: LoopArgs,
    /// A run is caught when every entry of its local state x = (ξ, ξ̇) ends within this (and
    /// never left the controller's region). An encoder-read loop settles to a limit cycle of
    /// the quantization's size, not to zero: give it a tolerance above that cycle.
    #[arg(long, value_name = "TOL", default_value_t = SETTLED, allow_negative_numbers = true)]
    pub settle: f64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Write the CSV here instead of standard output.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Draw the heat map (PNG or SVG, by extension).
    #[arg(long, value_name = "FILE.png|FILE.svg")]
    pub plot: Option<PathBuf>,
}

/// The outcome of one initial condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// The two varied entries of `x(0)`.
    pub at: (f64, f64),
    /// Settled at the end of the run, never having left the controller's region.
    pub caught: bool,
    /// The time after which `‖x‖∞ ≤ --settle` held to the end (caught runs only).
    pub settle: Option<f64>,
}

struct Job {
    at: At,
    weights: Weights,
    params: Params,
    grid: usize,
    over: Option<Vec<String>>,
    range: Option<Vec<f64>>,
    t_end: f64,
    dt: f64,
    method: BasinIntegrator,
    settle: f64,
    u_max: Option<String>,
    digital: Option<Digital>,
    threads: usize,
    csv: Box<dyn Write>,
    csv_to_stdout: bool,
    plot: Option<(PathBuf, ImageFormat)>,
}

/// Runs `basin` with `args`.
pub fn run(args: &BasinArgs) -> Result<(), Failure> {
    if !(2..=2000).contains(&args.grid) {
        return Err(Failure::Usage(format!(
            "--grid {}: give 2 to 2000 points per axis",
            args.grid
        )));
    }
    if !(args.t_end.is_finite() && args.t_end > 0.0) {
        return Err(Failure::Usage(format!(
            "--t-end {}: the end time must be positive and finite",
            args.t_end
        )));
    }
    if !(args.dt.is_finite() && args.dt > 0.0 && args.dt <= args.t_end) {
        return Err(Failure::Usage(format!(
            "--dt {}: the time step must be positive, finite and at most --t-end",
            args.dt
        )));
    }
    if !(args.settle.is_finite() && args.settle > 0.0) {
        return Err(Failure::Usage(format!(
            "--settle {}: the settled tolerance must be positive and finite",
            args.settle
        )));
    }
    let threads = match args.threads {
        Some(0) => return Err(Failure::Usage("--threads 0: give at least one".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let over = match &args.over {
        Some(text) => {
            let names: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
            if names.len() != 2 || names[0] == names[1] {
                return Err(Failure::Usage(format!(
                    "--over {text}: give two different entries of x, e.g. xi21,xi21_dot"
                )));
            }
            Some(names)
        }
        None => None,
    };
    let range = match &args.range {
        Some(text) => {
            let r = numbers("range", text)?;
            if r.len() != 4 || r[0] >= r[1] || r[2] >= r[3] {
                return Err(Failure::Usage(format!(
                    "--range {text}: give LO1,HI1,LO2,HI2 with LO < HI"
                )));
            }
            Some(r)
        }
        None => None,
    };
    let plot = match &args.plot {
        Some(path) => Some((path.clone(), ImageFormat::of(path).map_err(Failure::Usage)?)),
        None => None,
    };
    let digital = Digital::parse(&args.digital, true, false, args.dt, true)?;
    let job = Job {
        at: args.at.parse()?,
        weights: args.weights.parse()?,
        params: args.params.parse()?,
        grid: args.grid,
        over,
        range,
        t_end: args.t_end,
        dt: args.dt,
        method: args.integrator,
        settle: args.settle,
        u_max: args.limit.u_max.clone(),
        digital,
        threads,
        csv: Box::new(io::sink()),
        csv_to_stdout: false,
        plot,
    };
    if furuta::models::MODELS.iter().all(|e| e.name != args.model) {
        return Err(unknown_model(&args.model));
    }
    let (csv, csv_to_stdout): (Box<dyn Write>, bool) = match &args.out {
        Some(path) => (Box::new(io::BufWriter::new(create("out", path)?)), false),
        None => (Box::new(io::BufWriter::new(io::stdout().lock())), true),
    };
    if let Some((path, _)) = &job.plot {
        create("plot", path)?;
    }
    let job = Job {
        csv,
        csv_to_stdout,
        ..job
    };
    furuta::models::visit(&args.model, job).ok_or_else(|| unknown_model(&args.model))?
}

/// A controller `basin` maps: a saturated LQR, continuous or in a digital loop; its LQR gives
/// the chart of the initial conditions, the settled test and the region it must not leave.
trait BasinLaw<const NQ: usize, const NU: usize>: Controller<NQ, NU> + Clone + Send {
    /// The LQR inside.
    fn lqr(&self) -> &LocalLqr<NQ, NU>;
}

impl<const NQ: usize, const NU: usize> BasinLaw<NQ, NU> for Saturated<LocalLqr<NQ, NU>, NU> {
    fn lqr(&self) -> &LocalLqr<NQ, NU> {
        &self.inner
    }
}

impl<const NQ: usize, const NU: usize> BasinLaw<NQ, NU>
    for SampledLoop<Saturated<LocalLqr<NQ, NU>, NU>, NQ, NU>
{
    fn lqr(&self) -> &LocalLqr<NQ, NU> {
        &self.inner.inner
    }
}

/// Runs one initial condition: `x(0)` with `x[i] = a`, `x[j] = b`.
#[allow(clippy::too_many_arguments)]
fn run_cell<M, L, const NQ: usize, const NU: usize>(
    model: &M,
    law: &L,
    dim: usize,
    (i, j): (usize, usize),
    (a, b): (f64, f64),
    (t_end, dt, method): (f64, f64, BasinIntegrator),
    (settle, stop_level): (f64, f64),
) -> Cell
where
    M: Model<NQ, NU, Scalar = f64>,
    L: BasinLaw<NQ, NU>,
{
    law.reset();
    let lqr = law.lqr();
    let mut x = DVector::<f64>::zeros(2 * dim);
    x[i] = a;
    x[j] = b;
    let lost = Cell {
        at: (a, b),
        caught: false,
        settle: None,
    };
    let Some((q0, qd0)) = lqr.from_local(&x) else {
        return lost;
    };
    let Ok(s0) = State::new_projected(M::MANIFOLDS, q0, qd0) else {
        return lost;
    };
    let mut last_unsettled = 0.0;
    let mut settled_now = false;
    let mut s = s0;
    let mut t = 0.0;
    while t < t_end {
        let t_next = (t + SEGMENT).min(t_end);
        let observe = |t: f64, s: &State<NQ>| {
            let inside = lqr
                .local_state(s.q(), s.qd())
                .map(|x| x.amax() <= settle)
                .unwrap_or(false);
            if !inside {
                last_unsettled = t;
            }
            settled_now = inside;
        };
        let result = match method {
            BasinIntegrator::Rk4 => {
                Rk4::new(dt).integrate_until(model, &s, t, t_next, law.law(), observe)
            }
            BasinIntegrator::Lgvi => {
                Lgvi::new(dt).integrate_until(model, &s, t, t_next, law.law(), observe)
            }
        };
        let Ok(run) = result else {
            return lost;
        };
        if lqr.left_region().is_some() {
            return lost;
        }
        (s, t) = (run.state, run.t);
        // Deep inside a level set of the Lyapunov function xᵀSx that lies within the settled box
        // (and on which the LQR does not saturate) the state stays settled: stop early.
        if settled_now && lqr.cost(s.q(), s.qd()).is_ok_and(|c| c <= stop_level) {
            break;
        }
    }
    if settled_now {
        Cell {
            at: (a, b),
            caught: true,
            settle: Some(last_unsettled),
        }
    } else {
        lost
    }
}

/// `min(c*, min_i (settle/2)² / (S⁻¹)_ii)`: a level of `xᵀSx` whose set lies inside
/// `‖x‖∞ ≤ settle/2` and on which the LQR's input stays within `u_max`.
fn stop_level<const NQ: usize, const NU: usize>(
    lqr: &LocalLqr<NQ, NU>,
    u_max: &furuta::nalgebra::SVector<f64, NU>,
    settle: f64,
) -> f64 {
    let design = lqr.lqr();
    let Some(s_inv) = design.s.clone().try_inverse() else {
        return 0.0;
    };
    let half = 0.5 * settle;
    let mut level = (0..s_inv.nrows())
        .map(|i| half * half / s_inv[(i, i)])
        .fold(f64::INFINITY, f64::min);
    for j in 0..NU {
        let kj = design.k.row(j);
        let w = (kj * &s_inv * kj.transpose())[(0, 0)];
        if w > 0.0 {
            level = level.min(u_max[j] * u_max[j] / w);
        }
    }
    level
}

/// The plane a basin is drawn over: the two varied entries of `x(0)` (indices into the state
/// names) and their ranges.
struct Plane {
    axes: (usize, usize),
    ranges: ((f64, f64), (f64, f64)),
}

impl Job {
    /// The plane of `--over` and `--range` (defaults: the last angle and its rate), checked
    /// against the state names of the controller.
    fn plane(&self, name: &str, names: &[String], dim: usize) -> Result<Plane, Failure> {
        let pick = |n: &str| {
            names.iter().position(|x| x == n).ok_or_else(|| {
                Failure::Usage(format!(
                    "--over: {name} has no entry '{n}' in x; it has {}",
                    names.join(", ")
                ))
            })
        };
        let (i, j) = match &self.over {
            Some(o) => (pick(&o[0])?, pick(&o[1])?),
            None => (dim - 1, 2 * dim - 1),
        };
        let default_range = |k: usize| if k < dim { (-0.9, 0.9) } else { (-5.0, 5.0) };
        let (r1, r2) = match &self.range {
            Some(r) => ((r[0], r[1]), (r[2], r[3])),
            None => (default_range(i), default_range(j)),
        };
        for (k, r) in [(i, r1), (j, r2)] {
            if k < dim && (r.0 <= -1.0 || r.1 >= 1.0) {
                return Err(Failure::Usage(format!(
                    "--range: {} is the sine of an angle from the equilibrium; keep it inside \
                     (-1, 1)",
                    names[k]
                )));
            }
        }
        Ok(Plane {
            axes: (i, j),
            ranges: (r1, r2),
        })
    }

    /// Runs every initial condition of the grid over `plane` on `self.threads` threads, with a
    /// progress bar; the cells in row-major order and the seconds taken.
    fn sweep<M, L, const NQ: usize, const NU: usize>(
        &self,
        model: &M,
        law: &L,
        dim: usize,
        plane: &Plane,
        stop: f64,
    ) -> Result<(Vec<Cell>, f64), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync,
        L: BasinLaw<NQ, NU>,
    {
        let n = self.grid;
        let (r1, r2) = plane.ranges;
        let value = |r: (f64, f64), k: usize| r.0 + (r.1 - r.0) * k as f64 / (n - 1) as f64;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .map_err(|e| Failure::Failed(format!("starting {} threads: {e}", self.threads)))?;
        let bar = ProgressBar::new((n * n) as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:40} {pos}/{len} initial conditions, {per_sec}, eta {eta}",
        ) {
            bar.set_style(style);
        }
        let template = Mutex::new(law.clone());
        // The run settings by value: the job holds the CSV writer, which threads cannot share.
        let run = (self.t_end, self.dt, self.method);
        let settle = self.settle;
        let start = Instant::now();
        let cells: Vec<Cell> = pool.install(|| {
            (0..n * n)
                .into_par_iter()
                .map_init(
                    || {
                        template
                            .lock()
                            .map(|l| l.clone())
                            .unwrap_or_else(|e| e.into_inner().clone())
                    },
                    |law, k| {
                        let (row, col) = (k / n, k % n);
                        let cell = run_cell(
                            model,
                            law,
                            dim,
                            plane.axes,
                            (value(r1, col), value(r2, row)),
                            run,
                            (settle, stop),
                        );
                        bar.inc(1);
                        cell
                    },
                )
                .collect()
        });
        let elapsed = start.elapsed().as_secs_f64();
        bar.finish_and_clear();
        Ok((cells, elapsed))
    }

    /// Writes the cells as CSV (`x name, y name, caught, t_settle`).
    fn write_csv(&mut self, names: (&str, &str), cells: &[Cell]) -> Result<(), Failure> {
        let to_stdout = self.csv_to_stdout;
        let csv_failure = move |e: io::Error| {
            if to_stdout {
                Failure::stdout(e)
            } else {
                Failure::Failed(format!("writing the CSV: {e}"))
            }
        };
        let mut write = || -> io::Result<()> {
            writeln!(self.csv, "{},{},caught,t_settle", names.0, names.1)?;
            for c in cells {
                let settle = c.settle.map(|t| format!("{t:?}")).unwrap_or_default();
                writeln!(
                    self.csv,
                    "{:?},{:?},{},{settle}",
                    c.at.0,
                    c.at.1,
                    u8::from(c.caught)
                )?;
            }
            self.csv.flush()
        };
        write().map_err(csv_failure)
    }
}

impl Job {
    /// The heat map's title: the model, the LQR's equilibrium, the limit and the digital loop.
    fn title(&self, name: &str, u_max: &[f64]) -> String {
        let limit: Vec<String> = u_max.iter().map(|x| format!("{x:.4}")).collect();
        let sampled = self
            .digital
            .map(|d| {
                let counts = match d.sensing {
                    furuta::control::Sensing::Encoders { counts, .. } => {
                        format!(", {counts} counts")
                    }
                    _ => String::new(),
                };
                format!(", {} Hz{counts}", 1.0 / d.sampling.period)
            })
            .unwrap_or_default();
        format!(
            "{name}: LQR at {}, |u| <= {}{sampled}",
            self.at.describe(),
            limit.join(",")
        )
    }
}

impl Visitor for Job {
    type Output = Result<(), Failure>;

    fn visit<M, const NQ: usize, const NU: usize>(
        mut self,
        name: &'static str,
        base: M,
    ) -> Result<(), Failure>
    where
        M: Model<NQ, NU, Scalar = f64> + Send + Sync + 'static,
    {
        let mut model = base;
        self.params.apply(&mut model, name)?;
        let (u_max, default_limit) = control::torque_limit(&model, name, self.u_max.as_deref())?;
        let (_, lqr) = control::design(&model, name, &self.at, &self.weights)?;
        let coords = lqr.coords();
        let dim = coords.len();
        let names = control::state_names(&coords);
        let plane = self.plane(name, &names, dim)?;
        let (i, j) = plane.axes;
        let n = self.grid;
        let (cells, elapsed, gain) = match self.digital {
            None => {
                let stop = stop_level(&lqr, &u_max, self.settle);
                let law = Saturated::new(lqr, u_max);
                let (cells, elapsed) = self.sweep(&model, &law, dim, &plane, stop)?;
                (cells, elapsed, law.inner.gain().clone())
            }
            Some(d) => {
                let looped = control::Loop {
                    period: d.sampling.period,
                    sensing: d.sensing,
                    delay: d.delay,
                };
                let law =
                    control::sampled_lqr(&model, name, &self.at, &self.weights, u_max, looped)?;
                let stop = stop_level(&law.inner.inner, &u_max, self.settle);
                let (cells, elapsed) = self.sweep(&model, &law, dim, &plane, stop)?;
                (cells, elapsed, law.inner.inner.gain().clone())
            }
        };
        self.write_csv((&names[i], &names[j]), &cells)?;
        let sampled = self
            .digital
            .map(|d| format!(", {}", d.describe()))
            .unwrap_or_default();

        if let Some((path, format)) = &self.plot {
            let data = HeatMap {
                title: self.title(name, u_max.as_slice()),
                x_name: names[i].clone(),
                y_name: names[j].clone(),
                x_range: plane.ranges.0,
                y_range: plane.ranges.1,
                n,
                cells: &cells,
                t_end: self.t_end,
            };
            match plot::write_image(path, *format, (900, 800), &data) {
                Ok(Some(note)) => {
                    let _ = writeln!(io::stderr(), "note: {note}");
                }
                Ok(None) => {}
                Err(e) => return Err(Failure::Failed(e)),
            }
        }
        let caught = cells.iter().filter(|c| c.caught).count();
        let _ = writeln!(
            io::stderr(),
            "{name}: LQR at {} (K = {}){sampled}, torque limit {}\nbasin over {} x {}: {caught} of {} \
             initial conditions caught ({:.1}%), settled to |x| <= {} within t = {} s\n\
             {} threads, {elapsed:.3} s ({:.1} initial conditions/s)",
            self.at.describe(),
            control::row_text(&gain),
            control::limit_text(&u_max, default_limit),
            names[i],
            names[j],
            n * n,
            100.0 * caught as f64 / (n * n) as f64,
            self.settle,
            self.t_end,
            self.threads,
            (n * n) as f64 / elapsed.max(1e-9)
        );
        Ok(())
    }
}

/// What the heat map shows.
struct HeatMap<'a> {
    title: String,
    x_name: String,
    y_name: String,
    x_range: (f64, f64),
    y_range: (f64, f64),
    n: usize,
    cells: &'a [Cell],
    t_end: f64,
}

/// Settling time → colour: dark blue (fast) to yellow (at the end); not caught is grey.
fn color(c: &Cell, t_end: f64) -> RGBColor {
    match c.settle {
        Some(t) if c.caught => {
            let s = (t / t_end).clamp(0.0, 1.0);
            let lerp = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
            RGBColor(lerp(30.0, 250.0), lerp(40.0, 220.0), lerp(140.0, 40.0))
        }
        _ => RGBColor(200, 200, 200),
    }
}

impl Figure for HeatMap<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        labels: bool,
    ) -> DrawResult<DB> {
        draw(root, self, labels)
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &HeatMap,
    labels: bool,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if labels {
        builder
            .caption(&data.title, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(60);
    }
    let (x0, x1) = data.x_range;
    let (y0, y1) = data.y_range;
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
    let n = data.n;
    let (dx, dy) = ((x1 - x0) / (n - 1) as f64, (y1 - y0) / (n - 1) as f64);
    chart.draw_series(data.cells.iter().map(|c| {
        let (x, y) = c.at;
        Rectangle::new(
            [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
            color(c, data.t_end).filled(),
        )
    }))?;
    if labels {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(format!("{} (0)", data.x_name))
            .y_desc(format!("{} (0)", data.y_name))
            .draw()?;
        let _ = root.draw(&Text::new(
            format!(
                "grey: not caught; colour: settling time, blue 0 s to yellow {} s",
                data.t_end
            ),
            (20, root.dim_in_pixel().1 as i32 - 18),
            ("sans-serif", 15),
        ));
    }
    Ok(())
}
