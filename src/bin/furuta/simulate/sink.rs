//! Where the states of a run go: the CSV rows (every `--every`-th state, the first and the last
//! always), the plot's samples, the animation's frames, and a progress bar on a terminal.

use std::io::{self, IsTerminal, Write};
use std::time::{Duration, Instant};

use furuta::state::State;
use furuta::Model;
use indicatif::{ProgressBar, ProgressStyle};

use super::super::animate::Frame;
use super::super::plot::Recorder;
use super::super::state::Link;

/// Samples the plot keeps at most.
const PLOT_SAMPLES: usize = 4000;
/// A run still going after this long shows a progress bar (when stderr is a terminal).
const PROGRESS_AFTER: Duration = Duration::from_millis(500);
/// Units of the progress bar (it measures simulated time).
const PROGRESS_UNITS: u64 = 1000;

/// The CSV's header: `t`, the components of `q` and `q̇` link by link, `energy`, then the
/// inputs applied at each row's time, named as the model names them (`u`, `V`, …).
pub fn header(links: &[Link], torques: &[&str]) -> Vec<String> {
    std::iter::once("t".to_string())
        .chain(component_names("q", links))
        .chain(component_names("qdot", links))
        .chain(std::iter::once("energy".to_string()))
        .chain(torques.iter().map(|s| s.to_string()))
        .collect()
}

/// `q1_1,q1_2,...`.
pub fn component_names(prefix: &str, links: &[Link]) -> Vec<String> {
    links
        .iter()
        .flat_map(|l| (1..=l.manifold.ambient()).map(move |c| format!("{prefix}{}_{c}", l.number)))
        .collect()
}

/// Shows a progress bar, in simulated time, once a run has taken a while and when stderr is a
/// terminal.
struct Progress {
    start: Instant,
    bar: Option<ProgressBar>,
    terminal: bool,
    t_end: f64,
    calls: u64,
}

impl Progress {
    fn new(t_end: f64) -> Progress {
        Progress {
            start: Instant::now(),
            bar: None,
            terminal: io::stderr().is_terminal(),
            t_end,
            calls: 0,
        }
    }

    fn update(&mut self, t: f64) {
        self.calls += 1;
        if !self.terminal || !self.calls.is_multiple_of(256) {
            return;
        }
        if self.bar.is_none() && self.start.elapsed() > PROGRESS_AFTER {
            let bar = ProgressBar::new(PROGRESS_UNITS);
            if let Ok(style) =
                ProgressStyle::with_template("{bar:40} {percent:>3}% of simulated time, eta {eta}")
            {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let fraction = (t / self.t_end).clamp(0.0, 1.0);
            bar.set_position((fraction * PROGRESS_UNITS as f64) as u64);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// What the observer does with each state the integrator reports.
pub struct Sink<'a, M> {
    model: &'a M,
    csv: &'a mut dyn Write,
    every: usize,
    seen: usize,
    e0: f64,
    last_written: Option<f64>,
    error: Option<io::Error>,
    recorder: Option<Recorder>,
    progress: Progress,
    busy: Duration,
    frames: Option<Vec<Frame>>,
}

/// What a run recorded besides its CSV.
pub struct Recorded {
    /// Time spent on the output (the CSV, the samples, the frames), not integrating.
    pub busy: Duration,
    /// The plot's samples, when there is a plot.
    pub samples: Option<Recorder>,
    /// The animation's frames, when there is an animation.
    pub frames: Option<Vec<Frame>>,
}

impl<'a, M> Sink<'a, M> {
    /// A sink writing every `every`-th state to `csv`, recording plot samples and animation
    /// frames when asked; energies are measured from `e0`, progress against `t_end`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &'a M,
        csv: &'a mut dyn Write,
        every: usize,
        e0: f64,
        nq: usize,
        nu: usize,
        plot: bool,
        animate: bool,
        t_end: f64,
    ) -> Self {
        Sink {
            model,
            csv,
            every,
            seen: 0,
            e0,
            last_written: None,
            error: None,
            recorder: plot.then(|| Recorder::new(nq, nu, PLOT_SAMPLES)),
            progress: Progress::new(t_end),
            busy: Duration::ZERO,
            frames: animate.then(Vec::new),
        }
    }

    /// Ends the run's output: clears the progress bar, and hands back what was recorded or the
    /// first error writing the CSV.
    pub fn close(mut self) -> Result<Recorded, io::Error> {
        self.progress.finish();
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(Recorded {
                busy: self.busy,
                samples: self.recorder.take(),
                frames: self.frames.take(),
            }),
        }
    }
}

impl<M> Sink<'_, M> {
    fn row(&mut self, t: f64, q: &[f64], qd: &[f64], energy: f64, u: &[f64]) {
        if self.error.is_some() {
            return;
        }
        let mut write = || -> io::Result<()> {
            write!(self.csv, "{t:?}")?;
            for x in q.iter().chain(qd) {
                write!(self.csv, ",{x:?}")?;
            }
            write!(self.csv, ",{energy:?}")?;
            for x in u {
                write!(self.csv, ",{x:?}")?;
            }
            writeln!(self.csv)
        };
        match write() {
            Ok(()) => self.last_written = Some(t),
            Err(e) => self.error = Some(e),
        }
        if let Some(frames) = &mut self.frames {
            frames.push(Frame {
                t,
                q: q.to_vec(),
                qd: qd.to_vec(),
                energy: Some(energy),
                u: u.to_vec(),
            });
        }
    }
}

impl<M> Sink<'_, M> {
    /// Takes the state `s` at time `t` and the input `u` applied there.
    pub fn see<const NQ: usize, const NU: usize>(&mut self, t: f64, s: &State<NQ>, u: &[f64])
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let start = Instant::now();
        let energy = self.model.energy(s.q(), s.qd());
        if self.seen.is_multiple_of(self.every) {
            self.row(t, s.q().as_slice(), s.qd().as_slice(), energy, u);
        }
        if let Some(r) = &mut self.recorder {
            r.push(t, s.q().as_slice(), s.qd().as_slice(), energy - self.e0, u);
        }
        self.seen += 1;
        self.progress.update(t);
        self.busy += start.elapsed();
    }

    /// The last state and the input there, written and recorded unless it already was.
    pub fn last<const NQ: usize, const NU: usize>(&mut self, t: f64, s: &State<NQ>, u: &[f64])
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let energy = self.model.energy(s.q(), s.qd());
        if self.last_written != Some(t) {
            self.row(t, s.q().as_slice(), s.qd().as_slice(), energy, u);
        }
        if let Some(r) = &mut self.recorder {
            r.finish(t, s.q().as_slice(), s.qd().as_slice(), energy - self.e0, u);
        }
    }
}
