//! Benchmarks of the generated dynamics.
//!
//! One run (`cargo bench --bench dynamics`) measures, with criterion:
//!
//! 1. the forward dynamics and its Jacobians of every model of the registry
//!    (`furuta::models::MODELS`, so a new model file is measured with no edit here), at a
//!    seeded random tangent state;
//! 2. the forward dynamics of each paper model as generated, against the hand-reduced global
//!    equations, the angle-coordinate closed form and the run-time automatic-differentiation
//!    route of `baselines.rs` (all checked equal in `tests/bench_baselines.rs`);
//! 3. the generated Jacobians of the forward dynamics of each paper model, against one
//!    `forward_dynamics` and forward-mode num-dual through `forward_dynamics` (`jacobians.rs`);
//! 4. the forward dynamics of the chains (S¹)ⁿ and (S²)ⁿ, n = 1…8, of `chains.rs`;
//!
//! then times the expansion (`furuta_codegen::derive` and `expand`) of every registered model
//! (median over repetitions), prints the tables of `BENCHMARKS.md` (medians, ratios against the
//! generated code, operation counts) and draws `docs/scaling.svg`.
//!
//! Criterion's usual arguments work (`cargo bench --bench dynamics -- fd_conventional`); the
//! tables then show only what was measured in this or an earlier run.

mod baselines;
mod chains;
mod jacobians;

use baselines::{ad, angles, charts, hand, states};
use criterion::Criterion;
use furuta::models::{Conventional, Modified2Dof, Modified3Dof, Visitor};
use furuta::nalgebra::{SVector, Vector1};
use furuta::{Model, OpCount};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The state the paper models are timed at (a generic tangent state, away from equilibria).
const ANGLES_2: ([f64; 2], [f64; 2]) = ([0.7, 0.4], [1.3, -0.8]);
/// The same for the S¹ × S² model: `(θ, φ, ψ)` and rates.
const ANGLES_3: ([f64; 3], [f64; 3]) = ([0.7, 0.9, -0.4], [1.3, -0.8, 0.6]);
const TORQUE: f64 = 0.2;
/// The seed of the random states of the registered models.
const SEED: u64 = 7;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn criterion_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target"))
        .join("criterion")
}

// ----- every registered model -----------------------------------------------------------------

/// The criterion group of a registered model.
fn model_group(name: &str) -> String {
    format!("model_{}", name.replace('-', "_"))
}

/// A seeded random tangent state of a model, and the input `TORQUE` on every input.
#[allow(clippy::type_complexity)]
fn random_state<M, const NQ: usize, const NU: usize>(
    rng: &mut states::Rng,
) -> (SVector<f64, NQ>, SVector<f64, NQ>, SVector<f64, NU>)
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let dims: Vec<usize> = M::MANIFOLDS.iter().map(|m| m.ambient()).collect();
    let (q, qd) = states::tangent::<NQ>(rng, &dims);
    (q, qd, SVector::from_element(TORQUE))
}

/// Times `forward_dynamics` and `forward_dynamics_jacobians` of the model it visits.
struct Measure<'a> {
    c: &'a mut Criterion,
    rng: &'a mut states::Rng,
}

impl Visitor for Measure<'_> {
    type Output = ();

    fn visit<M, const NQ: usize, const NU: usize>(self, name: &'static str, p: M)
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        let (q, qd, u) = random_state::<M, NQ, NU>(self.rng);
        let mut g = self.c.benchmark_group(model_group(name));
        g.bench_function("forward_dynamics", |b| {
            b.iter(|| black_box(&p).forward_dynamics(black_box(&q), black_box(&qd), black_box(&u)))
        });
        g.bench_function("jacobians", |b| {
            b.iter(|| {
                black_box(&p).forward_dynamics_jacobians(
                    black_box(&q),
                    black_box(&qd),
                    black_box(&u),
                )
            })
        });
        g.finish();
    }
}

fn registered_models(c: &mut Criterion) {
    let mut rng = states::rng(SEED);
    for e in furuta::models::MODELS {
        furuta::models::visit(
            e.name,
            Measure {
                c: &mut *c,
                rng: &mut rng,
            },
        );
    }
}

/// The operation counts of the generated methods of the model it visits.
struct Ops;

impl Visitor for Ops {
    type Output = &'static [(&'static str, OpCount)];

    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, _: M) -> Self::Output
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        M::OPS
    }
}

/// The operation counts of the registered model `name`.
fn ops(name: &str) -> &'static [(&'static str, OpCount)] {
    furuta::models::visit(name, Ops).unwrap_or_default()
}

fn report_registered() {
    println!("\n## Every registered model\n");
    println!("Criterion medians, ns per call [95 % confidence interval], at a seeded random tangent state; the expansion (`furuta_codegen::derive`, everything the tools get including the pretty-printed source, and `furuta_codegen::expand`, what the macro does) as the median over repetitions, in ms (target < 20 ms).\n");
    println!("| model | manifold | forward_dynamics | jacobians | jac / fd | forward_dynamics ops (+ × ÷) | jacobian ops | derive ms | expand ms |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for e in furuta::models::MODELS {
        let group = model_group(e.name);
        let f = median(&group, "forward_dynamics");
        let j = median(&group, "jacobians");
        let o = ops(e.name);
        let path = workspace().join("models").join(e.file);
        let source = std::fs::read_to_string(&path)
            .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
        let times: Vec<(Duration, Duration)> =
            invocations(&source).iter().map(|s| expansion(s)).collect();
        let (d, x) = times.first().copied().unwrap_or_default();
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} |",
            e.name,
            e.manifold,
            fmt_ns(f),
            fmt_ns(j),
            fmt_ratio(j, f),
            fmt_ops(ops_of(o, "forward_dynamics")),
            ops_of(o, "forward_dynamics_jacobians").total(),
            ms(d),
            ms(x)
        );
    }

    println!("\n### Operation counts of the generated methods\n");
    let names: Vec<&str> = furuta::models::MODELS.iter().map(|e| e.name).collect();
    println!("| method | {} |", names.join(" | "));
    println!("|---{}|", "|---".repeat(names.len()));
    let mut methods: Vec<&str> = Vec::new();
    for name in &names {
        for (m, _) in ops(name) {
            if !methods.contains(m) {
                methods.push(m);
            }
        }
    }
    for method in methods {
        let cells: Vec<String> = names
            .iter()
            .map(|n| match ops(n).iter().find(|(m, _)| *m == method) {
                Some((_, o)) => fmt_ops(*o),
                None => "—".into(),
            })
            .collect();
        println!("| {method} | {} |", cells.join(" | "));
    }
}

// ----- the paper models against their baselines -----------------------------------------------

/// The paper models, which have hand-reduced and angle-coordinate baselines in `baselines.rs`,
/// listed once: `callback!(name, module, Type, chart, angles, NQ, 2 NQ, 2 NQ + NU)` for each
/// (`module` names the baselines and the criterion groups `fd_module` and `jac_module`).
macro_rules! for_each_paper_model {
    ($callback:ident) => {
        $callback!(
            "conventional",
            conventional,
            Conventional,
            s1s1,
            ANGLES_2,
            4,
            8,
            9
        );
        $callback!(
            "modified-2dof",
            modified_2dof,
            Modified2Dof,
            s1s1,
            ANGLES_2,
            4,
            8,
            9
        );
        $callback!(
            "modified-3dof",
            modified_3dof,
            Modified3Dof,
            s1s2,
            ANGLES_3,
            5,
            10,
            11
        );
    };
}

/// A paper model with its default parameters at its angle state: `(p, x, ẋ, q, q̇, u)`.
macro_rules! paper_state {
    ($ty:ident, $chart:ident, $angles:ident) => {{
        let (x, xd) = $angles;
        let (q, qd, _) = charts::$chart(&x, &xd, &x.map(|_| 0.0));
        ($ty::default(), x, xd, q, qd, Vector1::new(TORQUE))
    }};
}

fn paper_models(c: &mut Criterion) {
    macro_rules! bench {
        ($name:literal, $module:ident, $ty:ident, $chart:ident, $angles:ident, $nq:literal, $n2:literal, $nj:literal) => {{
            let (p, x, xd, q, qd, u) = paper_state!($ty, $chart, $angles);
            let mut g = c.benchmark_group(concat!("fd_", stringify!($module)));
            g.bench_function("generated", |b| {
                b.iter(|| {
                    black_box(&p).forward_dynamics(black_box(&q), black_box(&qd), black_box(&u))
                })
            });
            g.bench_function("hand", |b| {
                b.iter(|| {
                    hand::$module(black_box(&p), black_box(&q), black_box(&qd), black_box(&u))
                })
            });
            g.bench_function("angles", |b| {
                b.iter(|| {
                    angles::$module(
                        black_box(&p),
                        black_box(&x),
                        black_box(&xd),
                        black_box(TORQUE),
                    )
                })
            });
            g.bench_function("ad", |b| {
                b.iter(|| {
                    ad::forward_dynamics::<_, $nq, $n2, 2>(
                        black_box(&p),
                        black_box(&q),
                        black_box(&qd),
                        black_box(u.as_slice()),
                    )
                })
            });
            g.finish();
        }};
    }
    for_each_paper_model!(bench);
}

/// A paper model at its angle state in `f64` and both dual types, for the Jacobian benchmarks.
macro_rules! jacobian_case {
    ($name:literal, $module:ident, $ty:ident, $chart:ident, $angles:ident, $nq:literal, $nj:literal) => {{
        use num_dual::{Dual64, DualSVec64};
        let (p, _, _, q, qd, u) = paper_state!($ty, $chart, $angles);
        jacobians::Case {
            name: $name,
            group: concat!("jac_", stringify!($module)),
            pv: jacobians::convert::<_, $ty<DualSVec64<$nj>>, $nq, 1>(
                &p,
                DualSVec64::<$nj>::from_re,
            ),
            pd: jacobians::convert::<_, $ty<Dual64>, $nq, 1>(&p, Dual64::from_re),
            p,
            q,
            qd,
            u,
        }
    }};
}

fn jacobian_models(c: &mut Criterion) {
    macro_rules! bench {
        ($name:literal, $module:ident, $ty:ident, $chart:ident, $angles:ident, $nq:literal, $n2:literal, $nj:literal) => {
            jacobian_case!($name, $module, $ty, $chart, $angles, $nq, $nj).bench::<$nj>(c);
        };
    }
    for_each_paper_model!(bench);
}

fn report_jacobians() {
    println!("\n## Jacobians of the forward dynamics\n");
    println!("`forward_dynamics_jacobians` (all of `∂q̈/∂q`, `∂q̈/∂q̇`, `∂q̈/∂u` and `q̈`) against one `forward_dynamics` and against forward-mode num-dual through `forward_dynamics`: one evaluation in `DualSVec64<2 NQ + NU>` (all directions at once) and `2 NQ + NU` evaluations in `Dual64`. Criterion medians, ns per call [95 % confidence interval].\n");
    println!("| model | forward_dynamics | jacobians | dual vector | dual columns | jac / fd | dual vector / jac | dual columns / jac | jacobian ops (+ × ÷) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut rows: Vec<(&str, &str, OpCount)> = Vec::new();
    macro_rules! row {
        ($name:literal, $module:ident, $ty:ident, $($rest:tt)*) => {
            rows.push((
                $name,
                concat!("jac_", stringify!($module)),
                ops_of($ty::<f64>::OPS, "forward_dynamics_jacobians"),
            ));
        };
    }
    for_each_paper_model!(row);
    for (name, group, ops) in rows {
        let f = median(group, "forward_dynamics");
        let j = median(group, "jacobians");
        let v = median(group, "dual_vec");
        let d = median(group, "dual_columns");
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            fmt_ns(f),
            fmt_ns(j),
            fmt_ns(v),
            fmt_ns(d),
            fmt_ratio(j, f),
            fmt_ratio(v, j),
            fmt_ratio(d, j),
            fmt_ops(ops)
        );
    }
    println!("\nInterleaved batches (400 rounds; medians of ns per call, and medians over rounds of the per-round ratio):\n");
    println!("| model | forward_dynamics ns | jacobians ns | dual vector ns | dual columns ns | jac / fd | dual vector / jac | dual columns / jac |");
    println!("|---|---|---|---|---|---|---|---|");
    let rounds = 400;
    let mut results = Vec::new();
    macro_rules! interleave {
        ($name:literal, $module:ident, $ty:ident, $chart:ident, $angles:ident, $nq:literal, $n2:literal, $nj:literal) => {{
            let r = jacobian_case!($name, $module, $ty, $chart, $angles, $nq, $nj)
                .interleaved::<$nj>(rounds);
            // The Jacobians are the base of the per-round ratios (the median of reciprocals is
            // the reciprocal of the median).
            let (jac, vec, col) = (1.0 / r[1].1, r[2].1, r[3].1);
            println!(
                "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {jac:.2} | {vec:.1} | {col:.1} |",
                $name, r[1].0, r[0].0, r[2].0, r[3].0
            );
            results.push(($name, jac, vec.min(col)));
        }};
    }
    for_each_paper_model!(interleave);
    println!();
    for (name, jac, dual) in results {
        println!(
            "Targets ({name}, interleaved): jacobians / forward_dynamics = {jac:.2} (target ≤ 4: {}), fastest num-dual route / jacobians = {dual:.1} (target ≥ 30: {}).",
            if jac <= 4.0 { "met" } else { "missed" },
            if dual >= 30.0 { "met" } else { "missed" }
        );
    }
}

fn chain_models(c: &mut Criterion) {
    let mut rng = states::rng(SEED);
    macro_rules! bench {
        ($m:ident, $n:literal, $ty:ident, $nq:literal, $n2:literal) => {{
            let model = chains::$ty::default();
            let (q, qd) = states::chain::<$nq>(&mut rng, $nq / $n);
            let none = SVector::<f64, 0>::zeros();
            let mut g = c.benchmark_group(concat!("chain_", stringify!($m)));
            g.bench_function(concat!("n", $n), |b| {
                b.iter(|| {
                    black_box(&model).forward_dynamics(
                        black_box(&q),
                        black_box(&qd),
                        black_box(&none),
                    )
                })
            });
            let mech = ad::Chain::<$nq, $n>::of(&model);
            g.bench_function(concat!("ad_n", $n), |b| {
                b.iter(|| {
                    ad::forward_dynamics::<_, $nq, $n2, $n>(
                        black_box(&mech),
                        black_box(&q),
                        black_box(&qd),
                        &[],
                    )
                })
            });
            g.finish();
        }};
    }
    chains::for_each_chain!(bench);
}

/// A criterion median and its 95 % confidence interval, in ns, from an earlier or this run.
#[derive(Clone, Copy)]
struct Median {
    ns: f64,
    lo: f64,
    hi: f64,
}

fn median(group: &str, function: &str) -> Option<Median> {
    let path = criterion_dir()
        .join(group)
        .join(function)
        .join("new")
        .join("estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let m = &v["median"];
    Some(Median {
        ns: m["point_estimate"].as_f64()?,
        lo: m["confidence_interval"]["lower_bound"].as_f64()?,
        hi: m["confidence_interval"]["upper_bound"].as_f64()?,
    })
}

fn fmt_ns(m: Option<Median>) -> String {
    match m {
        Some(m) => format!("{:.1} [{:.1}, {:.1}]", m.ns, m.lo, m.hi),
        None => "—".into(),
    }
}

fn fmt_ratio(a: Option<Median>, b: Option<Median>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!("{:.2}", a.ns / b.ns),
        _ => "—".into(),
    }
}

fn fmt_ops(o: OpCount) -> String {
    format!("{} ({}+ {}× {}÷)", o.total(), o.add, o.mul, o.div)
}

fn ops_of(ops: &[(&str, OpCount)], name: &str) -> OpCount {
    ops.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, o)| *o)
        .unwrap_or_default()
}

/// The DSL body of each `pendulum! { … }` invocation in `src`, as `derive` input.
fn invocations(src: &str) -> Vec<String> {
    src.split("pendulum! {")
        .skip(1)
        .filter_map(|part| {
            part.find("\n}\n")
                .map(|end| format!("::furuta_core; {}", &part[..end]))
        })
        .collect()
}

/// Median wall time of `f` over at least 5 and at most 41 repetitions (about 2 s).
fn median_time(mut f: impl FnMut()) -> Duration {
    let start = Instant::now();
    let mut times = Vec::new();
    while times.len() < 5 || (times.len() < 41 && start.elapsed() < Duration::from_secs(2)) {
        let t = Instant::now();
        f();
        times.push(t.elapsed());
    }
    times.sort();
    times[times.len() / 2]
}

/// Median expansion times (`derive`, `expand`) of one model.
fn expansion(src: &str) -> (Duration, Duration) {
    let tokens: proc_macro2::TokenStream = match src.parse() {
        Ok(t) => t,
        Err(e) => panic!("model source does not lex: {e}"),
    };
    let derive = median_time(|| {
        let d = furuta_codegen::derive(tokens.clone());
        assert!(d.is_ok(), "model does not derive");
        black_box(d.ok());
    });
    let expand = median_time(|| {
        black_box(furuta_codegen::expand(tokens.clone()));
    });
    (derive, expand)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Median ns per call of each of `fs`, measured in interleaved batches: every round times one
/// batch of each function (about 50 µs each) in turn, so a change of machine load between
/// rounds affects all of them alike. Also returns, for each function, the median over rounds of
/// its time divided by the first function's time in the same round.
fn interleaved(fs: &mut [(&str, &mut dyn FnMut())], rounds: usize) -> Vec<(f64, f64)> {
    // Calibrate the batch sizes.
    let batch: Vec<u32> = fs
        .iter_mut()
        .map(|(_, f)| {
            let t = Instant::now();
            let mut n = 0u32;
            while t.elapsed() < Duration::from_micros(200) {
                f();
                n += 1;
            }
            (n / 4).max(1)
        })
        .collect();
    let mut per_call: Vec<Vec<f64>> = vec![Vec::with_capacity(rounds); fs.len()];
    for _ in 0..rounds {
        for (k, (_, f)) in fs.iter_mut().enumerate() {
            let t = Instant::now();
            for _ in 0..batch[k] {
                f();
            }
            per_call[k].push(t.elapsed().as_secs_f64() * 1e9 / f64::from(batch[k]));
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let base = per_call[0].clone();
    per_call
        .iter()
        .map(|v| {
            let mut ratios: Vec<f64> = v.iter().zip(&base).map(|(a, b)| a / b).collect();
            let mut v = v.clone();
            (med(&mut v), med(&mut ratios))
        })
        .collect()
}

fn report_interleaved() {
    println!("\n### The same, measured in interleaved batches\n");
    println!("Each of 400 rounds times a batch of every implementation in turn; medians of ns per call, and medians over rounds of the per-round ratio to the generated code (robust to load changing during the run).\n");
    println!("| model | generated ns | hand ns | angles ns | AD + LU ns | gen / hand | gen / angles | AD / gen |");
    println!("|---|---|---|---|---|---|---|---|");
    let rounds = 400;
    let row = |name: &str, r: &[(f64, f64)]| {
        println!(
            "| {name} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.0} |",
            r[0].0,
            r[1].0,
            r[2].0,
            r[3].0,
            1.0 / r[1].1,
            1.0 / r[2].1,
            r[3].1
        );
    };
    macro_rules! measure {
        ($name:literal, $module:ident, $ty:ident, $chart:ident, $angles:ident, $nq:literal, $n2:literal, $nj:literal) => {{
            let (p, x, xd, q, qd, u) = paper_state!($ty, $chart, $angles);
            let r = interleaved(
                &mut [
                    ("generated", &mut || {
                        black_box(black_box(&p).forward_dynamics(
                            black_box(&q),
                            black_box(&qd),
                            black_box(&u),
                        ));
                    }),
                    ("hand", &mut || {
                        black_box(hand::$module(
                            black_box(&p),
                            black_box(&q),
                            black_box(&qd),
                            black_box(&u),
                        ));
                    }),
                    ("angles", &mut || {
                        black_box(angles::$module(
                            black_box(&p),
                            black_box(&x),
                            black_box(&xd),
                            black_box(TORQUE),
                        ));
                    }),
                    ("ad", &mut || {
                        black_box(ad::forward_dynamics::<_, $nq, $n2, 2>(
                            black_box(&p),
                            black_box(&q),
                            black_box(&qd),
                            black_box(u.as_slice()),
                        ));
                    }),
                ],
                rounds,
            );
            row($name, &r);
        }};
    }
    for_each_paper_model!(measure);
}

fn report_paper() {
    println!("\n## Forward dynamics of the paper models\n");
    println!("Median ns per call [95 % confidence interval of the median]; ratios of median times: generated / hand-reduced and generated / angles (the targets are ≤ 1.15 and ≤ 0.5), AD / generated.\n");
    println!("| model | generated | hand-reduced | angles | AD + LU | gen / hand | gen / angles | AD / gen | generated ops (+ × ÷) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut rows: Vec<(&str, &str, OpCount)> = Vec::new();
    macro_rules! row {
        ($name:literal, $module:ident, $ty:ident, $($rest:tt)*) => {
            rows.push((
                $name,
                concat!("fd_", stringify!($module)),
                ops_of($ty::<f64>::OPS, "forward_dynamics"),
            ));
        };
    }
    for_each_paper_model!(row);
    for (name, group, ops) in rows {
        let g = median(group, "generated");
        let h = median(group, "hand");
        let a = median(group, "angles");
        let d = median(group, "ad");
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |",
            fmt_ns(g),
            fmt_ns(h),
            fmt_ns(a),
            fmt_ns(d),
            fmt_ratio(g, h),
            fmt_ratio(g, a),
            fmt_ratio(d, g),
            fmt_ops(ops)
        );
    }
    if let (Some(g), Some(h), Some(a)) = (
        median("fd_conventional", "generated"),
        median("fd_conventional", "hand"),
        median("fd_conventional", "angles"),
    ) {
        let r_hand = g.ns / h.ns;
        let r_ang = g.ns / a.ns;
        println!(
            "\nTargets (conventional): generated / hand = {r_hand:.2} (target ≤ 1.15: {}), generated / angles = {r_ang:.2} (target ≤ 0.5: {}).",
            if r_hand <= 1.15 { "met" } else { "missed" },
            if r_ang <= 0.5 { "met" } else { "missed" }
        );
    }

    report_interleaved();
}

/// One row of the scaling table.
struct ChainRow {
    manifold: &'static str,
    n: usize,
    nq: usize,
    derive: Duration,
    expand: Duration,
    fd: OpCount,
    mass: OpCount,
    residual: OpCount,
    eval: Option<Median>,
    ad: Option<Median>,
}

fn report_chains() -> Vec<ChainRow> {
    let sources = invocations(include_str!("chains.rs"));
    let mut sources = sources.iter();
    let mut rows = Vec::new();
    macro_rules! row {
        ($m:ident, $n:literal, $ty:ident, $nq:literal, $n2:literal) => {{
            let (derive, expand) = expansion(sources.next().map_or("", String::as_str));
            let ops = chains::$ty::<f64>::OPS;
            rows.push(ChainRow {
                manifold: stringify!($m),
                n: $n,
                nq: $nq,
                derive,
                expand,
                fd: ops_of(ops, "forward_dynamics"),
                mass: ops_of(ops, "mass_matrix"),
                residual: ops_of(ops, "residual"),
                eval: median(concat!("chain_", stringify!($m)), concat!("n", $n)),
                ad: median(concat!("chain_", stringify!($m)), concat!("ad_n", $n)),
            });
        }};
    }
    chains::for_each_chain!(row);

    println!("\n## Scaling along chains (S1)^n and (S2)^n\n");
    println!("| chain | n | NQ | derive ms | expand ms | forward_dynamics ops | mass_matrix ops | residual ops | forward_dynamics ns | AD + LU ns | AD / gen |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {} | {:.1} | {:.1} | {} | {} | {} | {} | {} | {} |",
            r.manifold,
            r.n,
            r.nq,
            ms(r.derive),
            ms(r.expand),
            fmt_ops(r.fd),
            r.mass.total(),
            r.residual.total(),
            fmt_ns(r.eval),
            fmt_ns(r.ad),
            fmt_ratio(r.ad, r.eval)
        );
    }
    println!("\nLog-log slopes (least squares over n = 4…8; 3 is cubic growth):\n");
    println!("| chain | forward_dynamics ops | residual ops | forward_dynamics ns | derive ms |");
    println!("|---|---|---|---|---|");
    for m in ["S1", "S2"] {
        let sel: Vec<&ChainRow> = rows
            .iter()
            .filter(|r| r.manifold == m && r.n >= 4)
            .collect();
        let slope = |f: &dyn Fn(&ChainRow) -> Option<f64>| -> String {
            let pts: Option<Vec<(f64, f64)>> = sel
                .iter()
                .map(|r| f(r).map(|y| ((r.n as f64).ln(), y.ln())))
                .collect();
            match pts {
                Some(p) if p.len() >= 2 => format!("{:.2}", fit_slope(&p)),
                _ => "—".into(),
            }
        };
        println!(
            "| {m} | {} | {} | {} | {} |",
            slope(&|r| Some(f64::from(r.fd.total()))),
            slope(&|r| Some(f64::from(r.residual.total()))),
            slope(&|r| r.eval.map(|e| e.ns)),
            slope(&|r| Some(ms(r.derive))),
        );
    }
    rows
}

fn fit_slope(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx) * (q.0 - mx)).sum();
    sxy / sxx
}

fn plot(rows: &[ChainRow], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let root = SVGBackend::new(path, (1350, 450)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 3));
    type Getter = fn(&ChainRow) -> Option<f64>;
    let specs: [(&str, &str, Getter); 3] = [
        ("Expansion (derive)", "ms", |r| Some(ms(r.derive))),
        ("Operations of forward_dynamics", "operations", |r| {
            Some(f64::from(r.fd.total()))
        }),
        ("Evaluation of forward_dynamics", "ns per call", |r| {
            r.eval.map(|e| e.ns)
        }),
    ];
    for (panel, (title, unit, get)) in panels.iter().zip(specs) {
        let ys: Vec<f64> = rows.iter().filter_map(get).collect();
        if ys.is_empty() {
            continue;
        }
        let lo = ys.iter().cloned().fold(f64::INFINITY, f64::min) / 1.5;
        let hi = ys.iter().cloned().fold(0.0, f64::max) * 1.5;
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0.9f64..8.5f64).log_scale(), (lo..hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("links n")
            .y_desc(unit)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| {
                if *v >= 10.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.1}")
                }
            })
            .draw()?;
        for (m, color) in [("S1", BLUE), ("S2", RED)] {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.manifold == m)
                .filter_map(|r| get(r).map(|y| (r.n as f64, y)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
                .label(format!("(S{})^n", &m[1..]))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        // Reference c n³ through the largest value at n = 8.
        let top = rows
            .iter()
            .filter(|r| r.n == 8)
            .filter_map(get)
            .fold(0.0, f64::max);
        if top > 0.0 {
            let c = top / 512.0;
            let pts: Vec<(f64, f64)> = (1..=8)
                .map(|n| (n as f64, c * (n as f64).powi(3)))
                .filter(|p| p.1 >= lo)
                .collect();
            chart
                .draw_series(LineSeries::new(pts, BLACK.mix(0.4)))?
                .label("c n³")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // Only `cargo bench` passes `--bench`; under `cargo test --benches`, `--test` or `--list`
    // criterion runs each benchmark once or not at all, and there is nothing to report.
    let quick =
        !args.iter().any(|a| a == "--bench") || args.iter().any(|a| a == "--test" || a == "--list");
    let mut c = Criterion::default()
        .output_directory(&criterion_dir())
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    registered_models(&mut c);
    paper_models(&mut c);
    jacobian_models(&mut c);
    chain_models(&mut c);
    c.final_summary();
    if quick {
        return;
    }
    report_registered();
    report_paper();
    report_jacobians();
    let rows = report_chains();
    let svg = workspace().join("docs").join("scaling.svg");
    let _ = std::fs::create_dir_all(svg.parent().unwrap_or(Path::new(".")));
    match plot(&rows, &svg) {
        Ok(()) => println!("\nPlot: {}", svg.display()),
        Err(e) => eprintln!("could not draw {}: {e}", svg.display()),
    }
}
