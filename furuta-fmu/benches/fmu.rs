//! Steps per second of an FMU's `fmi2DoStep` against what `furuta simulate` integrates with
//! (the same integrator run by `Plan`, energy measured at every step, no output), in the same
//! run: for the compiled conventional and lab models and for the conventional model's file
//! interpreted, with one internal step per `fmi2DoStep` (the worst case: every call pays the
//! restart) and with ten. Prints the ratios of steps per second, FMU / simulate (1 = as fast,
//! 0.5 = half as fast; the goal is at least 0.5).
//!
//! `cargo bench -p furuta-fmu --bench fmu` (release). Times are the best of a few repetitions.

use std::ffi::CString;
use std::hint::black_box;
use std::time::Instant;

use furuta::integrate::{EnergyCheck, Method, Plan, Span};
use furuta::models::Visitor;
use furuta::nalgebra::SVector;
use furuta::state::State;
use furuta::Model;
use furuta_fmu::ffi::*;
use furuta_fmu::fmi2::{CallbackFunctions, Component, Status, CO_SIMULATION};

const DT: f64 = 1e-3;
const STEPS: usize = 20_000;
const REPEATS: usize = 3;

fn best(mut f: impl FnMut() -> f64) -> f64 {
    (0..REPEATS).map(|_| f()).fold(f64::INFINITY, f64::min)
}

/// Seconds per step of `Plan::integrate`, as `furuta simulate` runs it.
struct Baseline(Method);

impl Visitor for Baseline {
    type Output = f64;
    fn visit<M, const NQ: usize, const NU: usize>(self, _: &'static str, m: M) -> f64
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        baseline(&m, self.0)
    }
}

impl furuta::interpreted::Visitor for Baseline {
    type Output = f64;
    fn visit<M, const NQ: usize, const NU: usize>(self, m: M) -> f64
    where
        M: Model<NQ, NU, Scalar = f64>,
    {
        baseline(&m, self.0)
    }
}

fn baseline<M, const NQ: usize, const NU: usize>(m: &M, method: Method) -> f64
where
    M: Model<NQ, NU, Scalar = f64>,
{
    let q = SVector::<f64, NQ>::from_column_slice(&furuta_fmu::testing::start(M::MANIFOLDS));
    let qd = SVector::<f64, NQ>::zeros();
    let s0 = State::new_unchecked(M::MANIFOLDS, q, qd);
    let plan = Plan {
        method,
        dt: DT,
        span: Span::Steps(STEPS),
        tol: 1e-10,
        energy: EnergyCheck::EveryStep,
    };
    let u = SVector::<f64, NU>::zeros();
    best(|| {
        let start = Instant::now();
        let run = plan
            .integrate(m, &s0, |_, _, _| u, |_, _| {})
            .expect("runs");
        black_box(run);
        start.elapsed().as_secs_f64() / STEPS as f64
    })
}

/// Seconds per internal step of `fmi2DoStep` with `per_call` internal steps per call, and the
/// seconds `fmi2Instantiate` took.
fn fmu(model: &str, integrator: &str, per_call: usize) -> (f64, f64) {
    let dir = std::env::temp_dir().join(format!("furuta-fmu-bench-{}", std::process::id()));
    let guid = furuta_fmu::testing::write_resources(&dir, model, integrator, DT).expect("writes");
    let callbacks = CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let name = CString::new("bench").expect("a name");
    let guid = CString::new(guid).expect("a guid");
    let location = CString::new(format!("file://{}", dir.display())).expect("a path");
    let h = DT * per_call as f64;
    let calls = STEPS / per_call;
    // SAFETY: valid strings and callbacks; the instance is used and freed here.
    let started = Instant::now();
    let (secs, instantiate) = unsafe {
        let c: Component = fmi2Instantiate(
            name.as_ptr(),
            CO_SIMULATION,
            guid.as_ptr(),
            location.as_ptr(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        let instantiate = started.elapsed().as_secs_f64();
        let secs = best(|| {
            assert_eq!(fmi2Reset(c), Status::Ok);
            assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
            assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
            let start = Instant::now();
            let mut t = 0.0;
            for _ in 0..calls {
                assert_eq!(fmi2DoStep(c, t, h, 1), Status::Ok);
                t += h;
            }
            start.elapsed().as_secs_f64() / STEPS as f64
        });
        fmi2FreeInstance(c);
        (secs, instantiate)
    };
    let _ = std::fs::remove_dir_all(&dir);
    (secs, instantiate)
}

fn main() {
    let conventional_file = furuta::models::MODELS[0].source;
    println!("steps/s of fmi2DoStep against furuta simulate's integration (Plan, no output)");
    println!(
        "{:<26} {:<6} {:>12} {:>12} {:>7} {:>12} {:>7} {:>12}",
        "model", "method", "simulate", "FMU 1/call", "ratio", "FMU 10/call", "ratio", "instantiate"
    );
    for (label, model) in [
        ("conventional", "conventional"),
        ("lab", "lab"),
        ("conventional.rs (interp.)", conventional_file),
    ] {
        for (method, name) in [(Method::Lgvi, "lgvi"), (Method::Rk4, "rk4")] {
            let base = if model.contains("pendulum!") {
                let program = std::sync::Arc::new(
                    furuta::interpreted::Program::from_source(model).expect("compiles"),
                );
                furuta::interpreted::visit(program, Baseline(method)).expect("a shape")
            } else {
                furuta::models::visit(model, Baseline(method)).expect("a model")
            };
            let (one, first) = fmu(model, name, 1);
            let (ten, _) = fmu(model, name, 10);
            println!(
                "{label:<26} {name:<6} {:>12.3e} {:>12.3e} {:>7.2} {:>12.3e} {:>7.2} {:>10.1} ms",
                1.0 / base,
                1.0 / one,
                base / one,
                1.0 / ten,
                base / ten,
                first * 1e3
            );
        }
    }
}
