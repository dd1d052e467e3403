"""`Model.estimator` on an independent plant: a MuJoCo recording of the `lab` rig (mujoco_rig.py)
at 500 Hz with 2048-count encoders, filtered, against MuJoCo's own velocities and the best
first-order filtered difference; and the estimator's bad input."""

import math

import numpy as np
import pytest

import furuta

RATE = 500.0
COUNTS = 2048


def _rates(q, qd):
    """The tangent rates `(S q_i)ᵀ q̇_i` of both links, row by row."""
    q, qd = np.asarray(q), np.asarray(qd)
    return np.stack([q[:, 0] * qd[:, 1] - q[:, 1] * qd[:, 0], q[:, 2] * qd[:, 3] - q[:, 3] * qd[:, 2]], axis=1)


def _rmse(est, true):
    return float(np.sqrt(np.mean((np.asarray(est) - np.asarray(true)) ** 2)))


def _best_difference(y, true):
    """The best filtered difference over cutoffs 1–249 Hz: (rmse, cutoff)."""
    best = (math.inf, 0.0)
    for fc in 1.1 ** np.arange(60):
        if fc >= RATE / 2:
            break
        r = _rmse(furuta.filtered_difference(y, RATE, fc), true)
        best = min(best, (r, fc))
    return best


def _recording(params, seconds=6.0):
    """A MuJoCo run of the lab rig driven at the pendulum's resonance (large swings, the arm
    turning back and forth): readings, inputs, true rates."""
    mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs `pip install mujoco`")
    del mujoco
    import mujoco_rig

    lin = furuta.Model("lab", **params).linearize("hanging")
    omega = max(abs(np.imag(lin["eigenvalues"])))
    rig = mujoco_rig.Rig(params, timestep=1e-4)
    q0, qd0 = mujoco_rig.state_of((0.0, 0.05), (0.0, 0.0))
    run = mujoco_rig.run(rig, q0, qd0, RATE, seconds, lambda t, y: 6.0 * math.sin(omega * t), counts=COUNTS)
    return run["y"], run["u"][:, None], _rates(run["q"], run["qdot"])


def _filtered(y, u, **kw):
    est = furuta.Model("lab", **kw.pop("model", {})).estimator(rate=RATE, encoder_counts=COUNTS, **kw)
    out = est.filter(y, u)
    return _rates(out["q"], out["qdot"]), out


def test_ekf_beats_the_best_filtered_difference_on_mujoco():
    params = furuta.Model("lab").params
    y, u, true = _recording(params)
    assert np.max(np.abs(true[:, 1])) > 10.0, "the excitation should swing the pendulum far"
    best, fc = _best_difference(y, true)
    est, out = _filtered(y, u)
    r = _rmse(est, true)
    print(f"MuJoCo lab rig: EKF velocity RMSE {r:.5f} rad/s, best filtered difference {best:.5f} rad/s at {fc:.1f} Hz, ratio {r / best:.4f}")
    assert r <= 0.15 * best
    assert out["std"].shape == (len(y), 4) and np.all(out["std"] > 0)


def test_ekf_beats_the_best_filtered_difference_on_a_mujoco_swing_up():
    """A swing-up and balance of the light-damping MuJoCo rig at 10 V by `Model.swing_up` (its own
    observer inside), recorded; then filtered offline by a fresh estimator on the nominal model."""
    pytest.importorskip("mujoco", reason="the MuJoCo plant needs `pip install mujoco`")
    import mujoco_rig

    light = {"b1": 2.7e-4, "b2": 5e-5}
    model = furuta.Model("lab", **light)
    c = model.swing_up(u_max=10.0, rate=RATE, encoder_counts=COUNTS)

    def control(t, y):
        return c(np.array([math.cos(y[0]), math.sin(y[0]), math.cos(y[1]), math.sin(y[1])]))[0]

    rig = mujoco_rig.Rig(model.params, timestep=2e-4)
    q0, qd0 = mujoco_rig.state_of((0.0, 0.05), (0.0, 0.0))
    run = mujoco_rig.run(rig, q0, qd0, RATE, 8.0, control, counts=COUNTS)
    y, u, true = run["y"], run["u"][:, None], _rates(run["q"], run["qdot"])
    tilt = np.abs(np.arctan2(run["q"][:, 2], run["q"][:, 3]))
    assert np.all(tilt[run["t"] >= 6.0] <= 0.01), "the run should end balanced"
    best, fc = _best_difference(y, true)
    results = {}
    for q in (1e-3, 1e-2, 1e-1):
        est, _ = _filtered(y, u, model=light, q_noise=q)
        results[q] = _rmse(est, true)
    text = ", ".join(f"q_noise {q:g}: {r:.5f} ({r / best:.4f}×)" for q, r in results.items())
    print(f"MuJoCo lab swing-up and balance, 8 s: best filtered difference {best:.4f} rad/s at {fc:.1f} Hz; EKF {text}")
    assert results[1e-2] <= 0.15 * best


@pytest.mark.parametrize("scale", [0.8, 1.2])
def test_mismatched_plant_degrades_and_process_noise_recovers(scale):
    """The plant's masses, inertias and friction off by ±20 % from the filter's model: the EKF with
    the default process noise, and with more, against the best filtered difference (printed; the
    numbers are in docs/estimation.md). The tuned filter must still beat the baseline."""
    nominal = furuta.Model("lab").params
    plant = dict(nominal)
    for k in ("m1", "m2", "J1", "J2p", "J2n", "b1", "b2"):
        plant[k] = nominal[k] * scale
    y, u, true = _recording(plant)
    best, fc = _best_difference(y, true)
    results = {}
    for q in (1e-2, 1e-1, 1.0, 10.0, 100.0):
        est, _ = _filtered(y, u, q_noise=q)
        results[q] = _rmse(est, true)
    text = ", ".join(f"q_noise {q:g}: {r:.4f} ({r / best:.3f}×)" for q, r in results.items())
    print(f"plant parameters ×{scale}: best filtered difference {best:.4f} rad/s at {fc:.1f} Hz; EKF {text}")
    assert min(results.values()) <= 0.5 * best


def test_update_matches_filter_and_bad_input_is_refused():
    m = furuta.Model("conventional")
    est = m.estimator(rate=RATE, encoder_counts=COUNTS)
    y = np.array([[0.0, -math.pi / 2], [0.001, -math.pi / 2 + 0.002], [0.003, -math.pi / 2 + 0.005]])
    u = np.array([[0.01], [0.02], [0.0]])
    out = est.filter(y, u)
    q, qd = est.update(y[0])
    for k in (1, 2):
        q, qd = est.update(y[k], u[k - 1])
    assert np.allclose(q, out["q"][-1], atol=1e-15) and np.allclose(qd, out["qdot"][-1], atol=1e-15)
    for bad in (dict(rate=0.0, encoder_counts=COUNTS), dict(rate=RATE, encoder_counts=3),
                dict(rate=RATE, encoder_counts=COUNTS, q_noise=-1.0),
                dict(rate=RATE, encoder_counts=COUNTS, q_noise=[1.0, 1.0, 1.0])):
        with pytest.raises(ValueError):
            m.estimator(**bad)
    with pytest.raises(ValueError):
        est.update([0.0, 0.0, 0.0], [0.0])
    with pytest.raises(ValueError):
        est.filter(y[:, :1], u)
    with pytest.raises(ValueError):
        furuta.filtered_difference(y, RATE, -1.0)
