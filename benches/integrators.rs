//! Steps per second of each integrator on each shipped model, next to the cost of one
//! forward-dynamics evaluation, with the ratios printed at the end.
//!
//! `cargo bench --bench integrators`. Each run integrates from a swinging state with `u = 0`:
//! RK4 and the LGVI take 1000 steps of 1 ms, Dormand–Prince runs 1 s at `rtol = atol = 1e-9`.
//! The times include the diagnostics: constraint errors of every state and, by default, the
//! energy at the two ends of the run; the `*_energy_each` rows measure the energy of every state
//! as well (`EnergyCheck::EveryStep`, what the command line asks for). The `parts/*` rows time
//! the model functions one LGVI step calls, and the last table adds them up per step with the
//! counts of the run (residuals and Newton matrices per step), against the step's time.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use furuta::integrate::{zero_input, DormandPrince, EnergyCheck, FixedStep, Integrator, Lgvi, Rk4};
use furuta::models::{Conventional, Modified2Dof, Modified3Dof};
use furuta::nalgebra::{SVector, Vector3, Vector4, Vector5};
use furuta::state::State;
use furuta::Model;

/// Per benchmark: total time, total elements (steps or evaluations), work per element.
struct Record {
    model: &'static str,
    what: &'static str,
    elapsed: Duration,
    elements: u64,
    evaluations_per_step: f64,
    newton_per_step: Option<f64>,
    jacobians_per_step: Option<f64>,
}

static RECORDS: Mutex<Vec<Record>> = Mutex::new(Vec::new());

fn record(model: &'static str, what: &'static str, elapsed: Duration, elements: u64) {
    let mut r = RECORDS.lock().unwrap();
    if let Some(x) = r.iter_mut().find(|x| x.model == model && x.what == what) {
        x.elapsed += elapsed;
        x.elements += elements;
    } else {
        r.push(Record {
            model,
            what,
            elapsed,
            elements,
            evaluations_per_step: 0.0,
            newton_per_step: None,
            jacobians_per_step: None,
        });
    }
}

fn annotate(model: &'static str, what: &'static str, evals: f64, newton: Option<(f64, f64)>) {
    let mut r = RECORDS.lock().unwrap();
    if let Some(x) = r.iter_mut().find(|x| x.model == model && x.what == what) {
        x.evaluations_per_step = evals;
        x.newton_per_step = newton.map(|n| n.0);
        x.jacobians_per_step = newton.map(|n| n.1);
    }
}

/// Times `f` (one call per iteration) as `parts/<what>`.
fn part<F: FnMut()>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    model: &'static str,
    what: &'static str,
    mut f: F,
) {
    g.throughput(Throughput::Elements(1));
    g.bench_function(what, |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                f();
            }
            let el = start.elapsed();
            record(model, what, el, iters);
            el
        })
    });
}

const STEPS: usize = 1000;
const H: f64 = 1e-3;

fn bench_model<M, const NQ: usize>(c: &mut Criterion, model: M, s0: State<NQ>)
where
    M: Model<NQ, 1, Scalar = f64>,
{
    let name = M::NAME;
    let mut g = c.benchmark_group(name);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    g.sample_size(20);

    let u = SVector::<f64, 1>::zeros();
    g.throughput(Throughput::Elements(1));
    g.bench_function("forward_dynamics", |b| {
        b.iter_custom(|iters| {
            let (q, qd) = (*s0.q(), *s0.qd());
            let start = Instant::now();
            for _ in 0..iters {
                black_box(model.forward_dynamics(black_box(&q), black_box(&qd), black_box(&u)));
            }
            let el = start.elapsed();
            record(name, "forward_dynamics", el, iters);
            el
        })
    });

    fn fixed<I: FixedStep, M: Model<NQ, 1, Scalar = f64>, const NQ: usize>(
        g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
        what: &'static str,
        integrator: I,
        model: &M,
        s0: &State<NQ>,
    ) {
        let probe = integrator
            .integrate_steps(model, s0, 0.0, STEPS, zero_input, |_, _| {})
            .unwrap()
            .diagnostics;
        g.throughput(Throughput::Elements(STEPS as u64));
        g.bench_function(what, |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    black_box(
                        integrator
                            .integrate_steps(
                                model,
                                black_box(s0),
                                0.0,
                                STEPS,
                                zero_input,
                                |_, _| {},
                            )
                            .unwrap(),
                    );
                }
                let el = start.elapsed();
                record(M::NAME, what, el, iters * STEPS as u64);
                el
            })
        });
        annotate(
            M::NAME,
            what,
            probe.evaluations as f64 / probe.steps as f64,
            probe
                .newton
                .map(|n| (n.mean(probe.steps), n.jacobians as f64 / probe.steps as f64)),
        );
    }
    let each = EnergyCheck::EveryStep;
    fixed(&mut g, "rk4", Rk4::new(H), &model, &s0);
    fixed(
        &mut g,
        "rk4_energy_each",
        Rk4::new(H).with_energy(each),
        &model,
        &s0,
    );
    fixed(&mut g, "lgvi", Lgvi::new(H), &model, &s0);
    fixed(
        &mut g,
        "lgvi_energy_each",
        Lgvi::new(H).with_energy(each),
        &model,
        &s0,
    );

    // The model functions of an LGVI step, one call each.
    let (q, qd) = (*s0.q(), *s0.qd());
    part(&mut g, name, "parts/mass_matrix", || {
        black_box(model.mass_matrix(black_box(&q)));
    });
    part(&mut g, name, "parts/kinetic_gradient", || {
        black_box(model.kinetic_gradient(black_box(&q), black_box(&qd)));
    });
    part(&mut g, name, "parts/generalized_force", || {
        black_box(model.generalized_force(black_box(&q), black_box(&qd), black_box(&u)));
    });
    part(&mut g, name, "parts/potential_gradient", || {
        black_box(model.potential_gradient(black_box(&q)));
    });
    part(&mut g, name, "parts/momentum_jacobian", || {
        black_box(model.momentum_jacobian(black_box(&q), black_box(&qd)));
    });
    part(&mut g, name, "parts/kinetic_gradient_jacobians", || {
        black_box(model.kinetic_gradient_jacobians(black_box(&q), black_box(&qd)));
    });
    part(&mut g, name, "parts/force_velocity_jacobian", || {
        black_box(model.generalized_force_velocity_jacobian(
            black_box(&q),
            black_box(&qd),
            black_box(&u),
        ));
    });
    part(&mut g, name, "parts/energy", || {
        black_box(
            model.kinetic_energy(black_box(&q), black_box(&qd))
                + model.potential_energy(black_box(&q)),
        );
    });

    let dp = DormandPrince::new(1e-9, 1e-9);
    let probe = dp
        .integrate_until(&model, &s0, 0.0, 1.0, zero_input, |_, _| {})
        .unwrap()
        .diagnostics;
    let steps = probe.steps as u64;
    g.throughput(Throughput::Elements(steps));
    g.bench_function("dopri_1e-9", |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                black_box(
                    dp.integrate_until(&model, black_box(&s0), 0.0, 1.0, zero_input, |_, _| {})
                        .unwrap(),
                );
            }
            let el = start.elapsed();
            record(name, "dopri_1e-9", el, iters * steps);
            el
        })
    });
    annotate(
        name,
        "dopri_1e-9",
        probe.evaluations as f64 / probe.steps as f64,
        None,
    );
    g.finish();
}

fn state_2dof<M: Model<4, 1, Scalar = f64>>(m: &M) -> State<4> {
    let a = -1.2f64;
    State::for_model(
        m,
        Vector4::new(1.0, 0.0, a.cos(), a.sin()),
        Vector4::new(0.0, 2.0, -3.0 * a.sin(), 3.0 * a.cos()),
    )
    .unwrap()
}

fn state_3dof(m: &Modified3Dof) -> State<5> {
    let q2 = Vector3::new(0.5, 0.3, -0.8).normalize();
    let v2 = Vector3::new(1.0, -2.0, 0.7);
    let v2 = v2 - q2 * q2.dot(&v2);
    State::for_model(
        m,
        Vector5::new(1.0, 0.0, q2.x, q2.y, q2.z),
        Vector5::new(0.0, 1.5, v2.x, v2.y, v2.z),
    )
    .unwrap()
}

fn print_table() {
    let r = RECORDS.lock().unwrap();
    println!();
    println!(
        "{:<14} {:<18} {:>12} {:>14} {:>16} {:>12} {:>10} {:>14}",
        "model",
        "what",
        "ns/element",
        "per second",
        "× forward dyn.",
        "evals/step",
        "Newton/step",
        "× its evals"
    );
    for x in r.iter().filter(|x| !x.what.starts_with("parts/")) {
        let ns = x.elapsed.as_nanos() as f64 / x.elements.max(1) as f64;
        let fd = r
            .iter()
            .find(|y| y.model == x.model && y.what == "forward_dynamics")
            .map(|y| y.elapsed.as_nanos() as f64 / y.elements.max(1) as f64)
            .unwrap_or(f64::NAN);
        // A Runge–Kutta step against the forward-dynamics evaluations it makes (the LGVI's
        // evaluations are residuals, not forward dynamics).
        let own = if x.what.starts_with("rk4") || x.what.starts_with("dopri") {
            format!("{:.2}", ns / (fd * x.evaluations_per_step))
        } else {
            String::from("-")
        };
        println!(
            "{:<14} {:<18} {:>12.1} {:>14.3e} {:>16.2} {:>12} {:>10} {:>14}",
            x.model,
            x.what,
            ns,
            1e9 / ns,
            ns / fd,
            if x.what == "forward_dynamics" {
                String::from("-")
            } else {
                format!("{:.2}", x.evaluations_per_step)
            },
            x.newton_per_step
                .map(|n| format!("{n:.2}"))
                .unwrap_or_else(|| String::from("-")),
            own,
        );
    }
    println!(
        "(ns/element: per step for the integrators, per evaluation for forward_dynamics; \
         × forward dyn.: cost of one step in forward-dynamics evaluations of the same model; \
         × its evals: a Runge–Kutta step over the evaluations it makes, diagnostics included)"
    );
    lgvi_breakdown(&r);
}

/// Where an LGVI step's time goes: the model functions it calls (timed alone, times the calls
/// per step of the benchmark's run) and the rest (the integrator's own arithmetic: frames,
/// chords, products with the block-diagonal factors, the solves, the driver and diagnostics).
fn lgvi_breakdown(r: &[Record]) {
    let cost = |model: &str, what: &str| {
        r.iter()
            .find(|y| y.model == model && y.what == what)
            .map(|y| y.elapsed.as_nanos() as f64 / y.elements.max(1) as f64)
    };
    println!();
    println!("LGVI step: ns per step in the model functions (calls per step × ns per call)");
    for x in r.iter().filter(|x| x.what == "lgvi") {
        let (Some(jac), true) = (x.jacobians_per_step, x.elements > 0) else {
            continue;
        };
        let res = x.evaluations_per_step;
        let step = x.elapsed.as_nanos() as f64 / x.elements as f64;
        // Per residual: mass_matrix, kinetic_gradient, generalized_force; per Newton matrix:
        // the three Jacobians; per step: two potential gradients, the warm start's forward
        // dynamics, and the end of the step's mass matrix and generalized force.
        let calls: [(&str, f64); 9] = [
            ("parts/mass_matrix", res + 1.0),
            ("parts/kinetic_gradient", res),
            ("parts/generalized_force", res + 1.0),
            ("parts/potential_gradient", 2.0),
            ("forward_dynamics", 1.0),
            ("parts/momentum_jacobian", jac),
            ("parts/kinetic_gradient_jacobians", jac),
            ("parts/force_velocity_jacobian", jac),
            ("parts/energy", 0.0),
        ];
        let mut total = 0.0;
        let mut line = String::new();
        for (what, n) in calls {
            let Some(c) = cost(x.model, what) else {
                continue;
            };
            if n > 0.0 {
                total += n * c;
                line.push_str(&format!(
                    " {}: {n:.2} × {c:.1};",
                    what.trim_start_matches("parts/")
                ));
            }
        }
        println!(
            "{:<14} step {step:.1} ns = model functions {total:.1} ns ({:.0} %) + rest {:.1} ns ({:.0} %);{line} energy (per state, not in the default step): {:.1}",
            x.model,
            100.0 * total / step,
            step - total,
            100.0 * (step - total) / step,
            cost(x.model, "parts/energy").unwrap_or(f64::NAN),
        );
    }
}

/// Median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Same-run ratios that do not depend on the load changing between two criterion
/// measurements: `ROUNDS` rounds, each timing in turn 4000 `forward_dynamics` calls and 1000
/// steps of RK4 (energy at the ends and at every step) and of the LGVI (energy at the ends);
/// medians of the per-round ratios.
fn interleaved<M, const NQ: usize>(model: &M, s0: &State<NQ>)
where
    M: Model<NQ, 1, Scalar = f64>,
{
    const ROUNDS: usize = 40;
    let u = SVector::<f64, 1>::zeros();
    let (q, qd) = (*s0.q(), *s0.qd());
    let each = EnergyCheck::EveryStep;
    let time = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        f();
        start.elapsed().as_nanos() as f64
    };
    let (mut fd, mut rk, mut rk_each, mut lg) = (vec![], vec![], vec![], vec![]);
    let (mut r_rk, mut r_rk_each, mut r_lg) = (vec![], vec![], vec![]);
    for _ in 0..ROUNDS {
        let f = time(&mut || {
            for _ in 0..4 * STEPS {
                black_box(model.forward_dynamics(black_box(&q), black_box(&qd), black_box(&u)));
            }
        }) / (4 * STEPS) as f64;
        let steps = |i: &dyn Fn() -> f64| i() / STEPS as f64;
        let a = steps(&|| {
            time(&mut || {
                black_box(
                    Rk4::new(H)
                        .integrate_steps(model, black_box(s0), 0.0, STEPS, zero_input, |_, _| {})
                        .unwrap(),
                );
            })
        });
        let b = steps(&|| {
            time(&mut || {
                black_box(
                    Rk4::new(H)
                        .with_energy(each)
                        .integrate_steps(model, black_box(s0), 0.0, STEPS, zero_input, |_, _| {})
                        .unwrap(),
                );
            })
        });
        let c = steps(&|| {
            time(&mut || {
                black_box(
                    Lgvi::new(H)
                        .integrate_steps(model, black_box(s0), 0.0, STEPS, zero_input, |_, _| {})
                        .unwrap(),
                );
            })
        });
        fd.push(f);
        rk.push(a);
        rk_each.push(b);
        lg.push(c);
        r_rk.push(a / (4.0 * f));
        r_rk_each.push(b / (4.0 * f));
        r_lg.push(c / f);
    }
    println!(
        "{:<14} interleaved ({ROUNDS} rounds, medians): forward_dynamics {:.1} ns; rk4 {:.1} ns/step = {:.2} × its 4 evaluations; \
         rk4 with energy at every step {:.1} ns/step = {:.2} ×; lgvi {:.1} ns/step = {:.1} × one forward_dynamics",
        M::NAME,
        median(&mut fd),
        median(&mut rk),
        median(&mut r_rk),
        median(&mut rk_each),
        median(&mut r_rk_each),
        median(&mut lg),
        median(&mut r_lg),
    );
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_model(
        &mut c,
        Conventional::default(),
        state_2dof(&Conventional::default()),
    );
    bench_model(
        &mut c,
        Modified2Dof::default(),
        state_2dof(&Modified2Dof::default()),
    );
    bench_model(
        &mut c,
        Modified3Dof::default(),
        state_3dof(&Modified3Dof::default()),
    );
    c.final_summary();
    print_table();
    println!();
    interleaved(
        &Conventional::default(),
        &state_2dof(&Conventional::default()),
    );
    interleaved(
        &Modified2Dof::default(),
        &state_2dof(&Modified2Dof::default()),
    );
    interleaved(
        &Modified3Dof::default(),
        &state_3dof(&Modified3Dof::default()),
    );
}
