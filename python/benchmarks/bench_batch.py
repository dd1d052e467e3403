"""Batch throughput: 10⁶ states of the conventional pendulum, furuta's generated code (one 2-D
call, Rust, SIMD lanes, GIL released, all cores) against the same hand-reduced global formulas in
vectorised numpy, and against SymPy ``lambdify`` of the angle-coordinate model; then the energy
(against numpy's hand-reduced energy) and the exact Jacobians (against numpy's central
differences of the hand-reduced accelerations, which is how one gets them without a derivation).

    pip install ./python sympy
    python python/benchmarks/bench_batch.py [--states N] [--repeats R]

All three are first checked to agree on the states (to 1e-12 for numpy, 1e-9 for the angle
model, which is a different formula), then timed in the same run, interleaved, best of R; the
table gives each wall-clock time and its ratio to numpy's, and the CPU time of the process (all
its threads: furuta's parallel batch counts every core it used), which other processes on a
loaded machine disturb much less.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import baselines  # noqa: E402

import furuta  # noqa: E402


def timed(fn):
    """Wall-clock and process CPU seconds of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    model = furuta.Model("conventional")
    p = model.params
    angles, q, qd, u = baselines.random_states(args.states, seed=42)
    u2 = u[:, None].copy()
    sym = baselines.conventional_sympy(p)

    # Agreement first.
    ours = model.forward_dynamics(q, qd, u2)
    hand = baselines.conventional_numpy(p, q, qd, u)
    scale = np.max(np.abs(hand))
    err_hand = np.max(np.abs(ours - hand)) / scale
    tdd, pdd = sym(*angles, u)
    a1, a2 = baselines.angle_accelerations(q, qd, ours)
    err_sym = max(np.max(np.abs(a1 - tdd)), np.max(np.abs(a2 - pdd))) / max(np.max(np.abs(tdd)), np.max(np.abs(pdd)))
    print(f"agreement on {args.states} states: furuta vs numpy {err_hand:.1e}, furuta vs sympy angles {err_sym:.1e} (relative)")
    if not (err_hand < 1e-12 and err_sym < 1e-9):
        raise SystemExit("the baselines disagree; not timing")

    cases = {
        "furuta (Rust, batch)": lambda: model.forward_dynamics(q, qd, u2),
        "numpy, hand-reduced global": lambda: baselines.conventional_numpy(p, q, qd, u),
        "sympy lambdify, angles": lambda: sym(*angles, u),
    }
    goal = table(args, "forward dynamics", cases, "numpy, hand-reduced global")

    # Energies and Jacobians, alike: agreement, then timing.
    e_ours, e_hand = model.energy(q, qd), baselines.conventional_energy_numpy(p, q, qd)
    err_e = np.max(np.abs(e_ours - e_hand)) / np.max(np.abs(e_hand))
    j_ours = model.jacobian(q, qd, u2)
    j_hand = baselines.conventional_jacobian_numpy(p, q, qd, u)
    err_j = max(
        np.max(np.abs(j_ours[k] - h)) / np.max(np.abs(j_ours[k])) for k, h in zip(("q", "qdot", "u"), j_hand)
    )
    print(f"\nagreement: energy {err_e:.1e}, Jacobians vs central differences {err_j:.1e} (relative)")
    if not (err_e < 1e-12 and err_j < 1e-6):
        raise SystemExit("the baselines disagree; not timing")
    table(
        args,
        "energy",
        {
            "furuta (Rust, batch)": lambda: model.energy(q, qd),
            "numpy, hand-reduced energy": lambda: baselines.conventional_energy_numpy(p, q, qd),
        },
        "numpy, hand-reduced energy",
    )
    table(
        args,
        "Jacobians",
        {
            "furuta (Rust, batch, exact)": lambda: model.jacobian(q, qd, u2),
            "numpy, central differences": lambda: baselines.conventional_jacobian_numpy(p, q, qd, u),
        },
        "numpy, central differences",
    )
    print(f"\nfuruta / numpy = {goal:.3f} wall-clock for the forward dynamics (goal <= 0.12): {'met' if goal <= 0.12 else 'NOT met'}")


def table(args, title, cases, base_name):
    """Times `cases` (interleaved rounds, best of R), prints the table, returns the first case's
    wall-clock ratio to `base_name`."""
    wall = {k: float("inf") for k in cases}
    cpu = {k: float("inf") for k in cases}
    for _ in range(args.repeats):  # interleaved rounds: load changes affect all alike
        for k, fn in cases.items():
            w, c = timed(fn)
            wall[k], cpu[k] = min(wall[k], w), min(cpu[k], c)
    base, cbase = wall[base_name], cpu[base_name]
    threads = os.environ.get("RAYON_NUM_THREADS", "all")
    print(f"\n{title}: {args.states} states, best of {args.repeats}, {os.cpu_count()} logical CPUs, rayon threads: {threads}")
    print("| implementation | wall [ms] | ns/state | wall ratio to numpy | CPU [ms] | CPU ratio to numpy |")
    print("|---|---:|---:|---:|---:|---:|")
    for k in cases:
        t, c = wall[k], cpu[k]
        print(f"| {k} | {t * 1e3:.1f} | {t / args.states * 1e9:.1f} | {t / base:.3f} | {c * 1e3:.1f} | {c / cbase:.3f} |")
    return wall[next(iter(cases))] / base


if __name__ == "__main__":
    main()
