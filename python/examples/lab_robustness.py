"""The lab rig's robustness table: furuta's digital swing-up, designed on the nominal light-damping
model, on 20 MuJoCo rigs whose masses, inertias, damping and motor constants are drawn within
±20 % (the seeded draws of python/tests/test_lab_control.py), 500 Hz, 10 V, 2048-count encoders.

    pip install mujoco
    python python/examples/lab_robustness.py [kalman|difference]

Prints one row per draw (the factors, when it was balanced, the switches) and the count held.
"""

import os
import sys

import furuta

# The rig and the draws live beside the tests.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
import test_lab_control as lab  # noqa: E402


def main(observer="kalman", q_noise=None):
    nominal = furuta.Model("lab", **lab.LIGHT)
    extra = {} if q_noise is None else {"q_noise": float(q_noise)}
    c = nominal.swing_up(u_max=10.0, rate=lab.RATE, encoder_counts=lab.COUNTS, observer=observer, **extra)
    names = ("m1", "J1", "m2", "J2p", "b1", "b2", "kt", "km", "Rm")
    print("| draw | " + " | ".join(names) + " | balanced from [s] | switches | held |")
    print("|---" * (len(names) + 4) + "|")
    held = 0
    for i, p in enumerate(lab.robust_draws(20)):
        t, switches, _ = lab.swing_on_rig(p, c)
        ok = lab.held(t, switches)
        held += ok
        factors = " | ".join(f"{p[n] / nominal.params[n]:.3f}" for n in names)
        when = "never" if t is None else f"{t:.3f}"
        print(f"| {i + 1} | {factors} | {when} | {switches} | {'yes' if ok else 'no'} |")
    noise = "" if q_noise is None else f", q_noise {q_noise}"
    print(f"observer {observer}{noise}: {held} of 20 balanced within 6 s and held to 20 s with at most 3 switches")


if __name__ == "__main__":
    main(*sys.argv[1:])
