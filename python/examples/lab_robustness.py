"""The lab rig's robustness table: furuta's digital swing-up, designed on the nominal light-damping
model, on 20 MuJoCo rigs whose masses, inertias, damping and motor constants are drawn within
±20 % (the seeded draws of python/tests/test_lab_control.py), 500 Hz, 10 V, 2048-count encoders.

    pip install mujoco
    python python/examples/lab_robustness.py [--observer kalman|difference] [--q-noise Q]
        [--draws N] [--seed S]

Prints one row per draw (the factors, when it was balanced, the switches) and the count held.
The table in docs/control.md is the default (20 draws, seed 2026); `--seed 2027 --draws 40`
gives draws the controller's defaults were not chosen on.
"""

import argparse
import os
import sys

import furuta

# The rig and the draws live beside the tests.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
import test_lab_control as lab  # noqa: E402


def main(observer="kalman", q_noise=None, draws=20, seed=2026):
    nominal = furuta.Model("lab", **lab.LIGHT)
    extra = {} if q_noise is None else {"q_noise": float(q_noise)}
    c = nominal.swing_up(u_max=10.0, rate=lab.RATE, encoder_counts=lab.COUNTS, observer=observer, **extra)
    names = ("m1", "J1", "m2", "J2p", "b1", "b2", "kt", "km", "Rm")
    print("| draw | " + " | ".join(names) + " | balanced from [s] | switches | held |")
    print("|---" * (len(names) + 4) + "|")
    held = 0
    for i, p in enumerate(lab.robust_draws(draws, seed)):
        t, switches, _ = lab.swing_on_rig(p, c)
        ok = lab.held(t, switches)
        held += ok
        factors = " | ".join(f"{p[n] / nominal.params[n]:.3f}" for n in names)
        when = "never" if t is None else f"{t:.3f}"
        print(f"| {i + 1} | {factors} | {when} | {switches} | {'yes' if ok else 'no'} |")
    noise = "" if q_noise is None else f", q_noise {q_noise}"
    print(
        f"observer {observer}{noise}, seed {seed}: {held} of {draws} balanced within 6 s and held "
        "to 20 s with at most 3 switches"
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--observer", choices=("kalman", "difference"), default="kalman")
    parser.add_argument("--q-noise", type=float, default=None, help="the filter's process noise")
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--seed", type=int, default=2026)
    a = parser.parse_args()
    main(a.observer, a.q_noise, a.draws, a.seed)
