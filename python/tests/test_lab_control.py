"""furuta's digital swing-up (`Model.swing_up`) judged on a plant furuta did not write: the MuJoCo
rig of mujoco_rig.py, driven at 500 Hz with a sample-and-hold voltage, read by 2048-count
encoders (the controller estimates the state from the readings with furuta's extended Kalman
filter).

The full robustness table (20 draws) is `python/examples/lab_robustness.py`; CI runs the first
`ROBUST_DRAWS` of the same seeded draws.
"""

import math
import os

import numpy as np
import pytest

import furuta

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs `pip install mujoco`")
import mujoco_rig as rig_module  # noqa: E402  (after the importorskip)

RATE = 500.0
COUNTS = 2048
LIGHT = {"b1": 2.7e-4, "b2": 5e-5}
#: Draws of the robustness check (all 20 of the goal unless set lower).
ROBUST_DRAWS = int(os.environ.get("FURUTA_ROBUST_DRAWS", "20"))


def swing_on_rig(plant_params, controller, t_end=20.0, timestep=2e-4):
    """From 0.05 rad off hanging at rest: the rig in closed loop with `controller`, called once a
    sample with the encoders' readings. Returns the time from which |tilt| <= 0.01 rad held to
    the end (or None), the switches, the largest |u|."""
    rig = rig_module.Rig(plant_params, timestep=timestep)
    q0, qd0 = rig_module.state_of((0.0, 0.05), (0.0, 0.0))
    controller.reset()
    dt = 1.0 / RATE
    balanced_from, largest = None, 0.0
    rig.reset(q0, qd0)
    for k in range(int(round(t_end * RATE))):
        phi1, phi2 = rig.encoders(COUNTS)
        y = np.array([math.cos(phi1), math.sin(phi1), math.cos(phi2), math.sin(phi2)])
        u = float(controller(y)[0])
        largest = max(largest, abs(u))
        q, _ = rig.state()
        tilt = abs(math.atan2(q[2], q[3]))
        if tilt <= 0.01:
            if balanced_from is None:
                balanced_from = k * dt
        else:
            balanced_from = None
        rig.hold(u, dt)
    return balanced_from, controller.switches, largest


def test_light_damping_rig_is_swung_up_and_held():
    model = furuta.Model("lab", **LIGHT)
    c = model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS)
    assert c.feasible
    params = model.params
    t, switches, largest = swing_on_rig(params, c)
    assert t is not None and t <= 6.0, t
    assert switches <= 3, switches
    assert largest <= 10.0 + 1e-12
    assert c.mode == "balance"


def test_default_damping_rig_at_18_volts():
    model = furuta.Model("lab")
    assert not model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS).feasible
    c = model.swing_up(u_max=18.0, rate=RATE, encoder_counts=COUNTS)
    t, switches, _ = swing_on_rig(model.params, c)
    assert t is not None and t <= 10.0, t
    assert switches <= 3, switches


def robust_draws(n, seed=2026):
    """Seeded draws of the plant's masses, inertias, damping and motor constants within ±20 %
    (each a uniform factor in [0.8, 1.2]; the pendulum's transverse moments by one factor)."""
    rng = np.random.default_rng(seed)
    names = ("m1", "J1", "m2", "J2p", "b1", "b2", "kt", "km", "Rm")
    nominal = furuta.Model("lab", **LIGHT).params
    out = []
    for _ in range(n):
        p = dict(nominal)
        for name in names:
            p[name] = nominal[name] * rng.uniform(0.8, 1.2)
        # The pendulum is a thin rod: its two transverse moments stay equal (a rigid body's
        # moments satisfy the triangle inequality, which independent draws would break).
        p["J2n"] = p["J2p"]
        out.append(p)
    return out


def held(balanced_from, switches):
    """The light-damping goal: balanced (|tilt| <= 0.01 rad) within 6 s and held to the end of the
    run, with at most 3 switches."""
    return balanced_from is not None and balanced_from <= 6.0 and switches <= 3


def test_robust_to_plus_minus_20_percent():
    """The controller designed on the nominal light-damping model holds the perturbed rigs."""
    c = furuta.Model("lab", **LIGHT).swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS)
    n_held = 0
    draws = robust_draws(20)[:ROBUST_DRAWS]
    for p in draws:
        t, switches, _ = swing_on_rig(p, c)
        if held(t, switches):
            n_held += 1
    # The goal: 18 of 20 (20 measured, docs/control.md); of fewer draws, the same share.
    print(f"robustness on MuJoCo: {n_held} of {len(draws)} held")
    assert n_held >= len(draws) - (2 * len(draws)) // 20, (n_held, len(draws))


def test_simulate_runs_the_same_controller_natively():
    model = furuta.Model("lab", **LIGHT)
    c = model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS)
    q0, qd0 = rig_module.state_of((0.0, 0.05), (0.0, 0.0))
    run = model.simulate(q0, qd0, dt=0.5e-3, t_end=8.0, integrator="rk4", controller=c, every=20)
    tilt = np.abs(np.arctan2(run["q"][:, 2], run["q"][:, 3]))
    late = run["t"] >= 6.0
    assert np.all(tilt[late] <= 0.01), tilt[late].max()


def test_bad_arguments_are_value_errors():
    model = furuta.Model("lab")
    with pytest.raises(ValueError, match="input limit"):
        model.swing_up(u_max=0.0, rate=RATE)
    with pytest.raises(ValueError, match="sample rate"):
        model.swing_up(u_max=10.0, rate=-1.0)
    with pytest.raises(ValueError, match="at least 4 counts"):
        model.swing_up(u_max=10.0, rate=RATE, encoder_counts=3)
    with pytest.raises(ValueError, match="kalman"):
        model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS, observer="luenberger")
    with pytest.raises(ValueError, match="q_noise"):
        model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS, q_noise=-1.0)
    with pytest.raises(ValueError, match="q_noise"):
        model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS, observer="difference", q_noise=1.0)
    c = model.swing_up(u_max=10.0, rate=RATE)
    with pytest.raises(ValueError, match="qdot is needed"):
        c(np.array([1.0, 0.0, 0.0, -1.0]))
