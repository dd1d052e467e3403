"""The MuJoCo rig (mujoco_rig.py) is the `lab` model's plant: the same motion, derived by MuJoCo.

These tests check the independent plant itself, so that the tests which judge furuta's controller,
estimator and fits on it judge them on the right rig.
"""

import math

import numpy as np
import pytest

import furuta

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs `pip install mujoco`")
import mujoco_rig as rig_module  # noqa: E402  (after the importorskip)


def lab_params(**changes):
    params = furuta.Model("lab").params
    params.update(changes)
    return params


@pytest.mark.parametrize("voltage", [0.0, 2.0])
def test_rig_matches_the_lab_model(voltage):
    """Open loop from a large swing: MuJoCo's rigid bodies, damping and actuator against furuta's
    derived lab model, both by RK4 at 1e-4 s, agree to integration error over 2 s."""
    params = lab_params(J2a=2e-6)  # a non-zero axial moment, so that it is exercised
    q0, qd0 = rig_module.state_of((0.3, 2.5), (1.0, -2.0))
    rig = rig_module.Rig(params, timestep=1e-4)
    rig.reset(q0, qd0)
    states = []
    for _ in range(200):
        rig.hold(voltage, 0.01)
        states.append(rig.state())
    model = furuta.Model("lab", **params)
    run = model.simulate(q0, qd0, dt=1e-4, t_end=2.0, integrator="rk4", u=[voltage], every=100)
    assert np.allclose(run["t"][1:], np.arange(1, 201) * 0.01, atol=1e-12)
    q_err = max(np.max(np.abs(run["q"][k + 1] - states[k][0])) for k in range(200))
    qd_err = max(np.max(np.abs(run["qdot"][k + 1] - states[k][1])) for k in range(200))
    assert q_err < 1e-7, q_err
    assert qd_err < 1e-6, qd_err
    # The run moved: the pendulum went over the top and the arm turned.
    assert np.ptp(run["q"][:, 3]) > 1.0


def test_state_conventions_round_trip():
    for theta, rate in [((0.0, 0.0), (0.0, 0.0)), ((1.2, -2.9), (3.0, -7.0)), ((-3.0, math.pi), (0.1, 0.2))]:
        q, qd = rig_module.state_of(theta, rate)
        assert np.isclose(np.linalg.norm(q[:2]), 1) and np.isclose(np.linalg.norm(q[2:]), 1)
        assert abs(q[:2] @ qd[:2]) < 1e-15 and abs(q[2:] @ qd[2:]) < 1e-15
        t = rig_module.angles_of(q)
        assert np.allclose(np.angle(np.exp(1j * (np.array(t) - theta))), 0, atol=1e-15)
        assert np.allclose(rig_module.rates_of(q, qd), rate, atol=1e-15)
    hanging, _ = rig_module.state_of((0.0, 0.0), (0.0, 0.0))
    assert np.allclose(hanging, [1, 0, 0, -1])


def test_encoders_quantize_and_count_turns():
    rig = rig_module.Rig(lab_params())
    rig.reset_angles((2.5 * math.pi + 1e-3, 0.3), (0.0, 0.0))
    counts = 2048
    delta = 2 * math.pi / counts
    phi1, phi2 = rig.encoders(counts)
    theta1, theta2 = rig.theta()[0]
    assert 0 <= theta1 - phi1 < delta and phi1 > 2 * math.pi  # a multi-turn count
    assert 0 <= (theta2 - math.pi / 2) - phi2 < delta
    assert abs(phi1 / delta - round(phi1 / delta)) < 1e-9
    with pytest.raises(ValueError, match="at least 4 counts"):
        rig.encoders(3)


def test_sampled_run_holds_the_voltage():
    """`run` holds each sample's voltage: a held constant voltage equals the open-loop run."""
    rig = rig_module.Rig(lab_params())
    q0, qd0 = rig_module.state_of((0.0, 0.05), (0.0, 0.0))
    rec = rig_module.run(rig, q0, qd0, rate=500, t_end=0.5, control=lambda t, y: 1.5, counts=2048)
    assert rec["t"].shape == (250,) and rec["y"].shape == (250, 2)
    assert np.all(rec["u"] == 1.5)
    model = furuta.Model("lab")
    ref = model.simulate(q0, qd0, dt=1e-4, steps=4980, integrator="rk4", u=[1.5], every=20)
    assert np.allclose(ref["q"], rec["q"], atol=1e-8)
    with pytest.raises(ValueError, match="rate must be positive"):
        rig_module.run(rig, q0, qd0, rate=0, t_end=1, control=lambda t, y: 0.0)
