"""Identification on data furuta did not make: the `lab` rig simulated by MuJoCo (mujoco_rig.py),
its parameters off nominal by up to 30 %, excited by `furuta excite`, sampled at 500 Hz through
2048-count encoders. The fit knows the masses, lengths, motor constants and g; it must find the
inertias and the friction, and predict a held-out run far better than the nominal model."""

import csv
import io
import math
import time

import numpy as np
import pytest

import furuta

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs `pip install mujoco`")
import mujoco_rig as rig_module  # noqa: E402  (after the importorskip)

RATE = 500
COUNTS = 2048
KNOWN = ("m1", "l1", "L1", "m2", "l2", "kt", "km", "Rm", "g")
FIT = ["J1", "J2p", "J2n", "b1", "b2"]
# The rig's deviations from the nominal (default) parameters, up to 30 %.
FACTORS = {
    "m1": 1.10, "l1": 0.95, "J1": 1.25, "L1": 1.05, "m2": 0.90, "l2": 1.08,
    "J2p": 0.80, "J2n": 0.80, "b1": 1.30, "b2": 0.75, "kt": 0.95, "km": 1.04, "Rm": 1.10,
}


def truth():
    params = furuta.Model("lab").params
    for name, f in FACTORS.items():
        params[name] *= f
    return params


def excitation(cli, kind, t_end, u_max):
    out = cli(["excite", "lab", "--u-max", str(u_max), "--t-end", str(t_end), "--kind", kind,
               "--rate", str(RATE)])
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(io.StringIO(out.stdout)))
    t = np.array([float(r["t"]) for r in rows])
    v = np.array([float(r["V"]) for r in rows])
    assert np.max(np.abs(v)) <= u_max
    return t, v


def record(params, v, t_end, theta0=(0.0, 0.0)):
    rig = rig_module.Rig(params)
    q0, qd0 = rig_module.state_of(theta0, (0.0, 0.0))
    return rig_module.run(rig, q0, qd0, rate=RATE, t_end=t_end,
                          control=lambda t, y: v[int(round(t * RATE))], counts=COUNTS)


def predict(model, q0, qd0, u):
    """The model's angles at the samples, the input held between them (LGVI, whose midpoint
    input is the held value)."""
    q, qd = np.asarray(q0, float), np.asarray(qd0, float)
    out = [q]
    for uk in u[:-1]:
        run = model.simulate(q, qd, dt=1e-4, steps=int(round(1e4 / RATE)), u=[uk], every=1000)
        q, qd = run["q"][-1], run["qdot"][-1]
        out.append(q)
    return np.array(out)


def angle_error(q, q_true):
    a = np.arctan2(q[:, 1::2], q[:, 0::2])
    b = np.arctan2(q_true[:, 1::2], q_true[:, 0::2])
    return np.sqrt(np.mean(np.angle(np.exp(1j * (a - b))) ** 2))


def test_fit_of_the_mujoco_rig(cli):
    p = truth()
    t, v = excitation(cli, "multisine", 10.0, 5.0)
    rec = record(p, v, 10.0)
    nominal = furuta.Model("lab")
    start = time.perf_counter()
    fit = nominal.identify(rec["t"], rec["y"], rec["u"], known={n: p[n] for n in KNOWN}, fit=FIT)
    seconds = time.perf_counter() - start
    est = fit["estimates"]
    errors = {name: (est[name]["value"] - p[name]) / p[name] for name in FIT}
    print(
        f"MuJoCo rig fit ({len(rec['t'])} samples): {seconds:.3f} s, {fit['iterations']} iterations; "
        + ", ".join(f"{n} {100 * e:+.3f} %" for n, e in errors.items())
    )
    for name, tol in [("J1", 0.02), ("J2p", 0.02), ("J2n", 0.10), ("b1", 0.05), ("b2", 0.05)]:
        assert abs(errors[name]) < tol, (name, est[name], p[name], errors[name])
    # The output error reaches the encoders' quantization floor, Δ/√12 per angle.
    delta = 2 * math.pi / COUNTS
    assert fit["rms"] < 2 * delta / math.sqrt(12), fit["rms"]
    assert fit["condition"] > 1 and set(est) == set(FIT)

    # A held-out run (a chirp, from another initial state): the fitted model predicts it far
    # better than the nominal one.
    _, v2 = excitation(cli, "chirp", 5.0, 4.0)
    held = record(p, v2, 5.0, theta0=(0.5, 0.3))
    fitted = nominal.with_params(**fit["params"])
    q0, qd0 = held["q"][0], held["qdot"][0]
    e_fit = angle_error(predict(fitted, q0, qd0, held["u"]), held["q"])
    e_nom = angle_error(predict(nominal, q0, qd0, held["u"]), held["q"])
    assert e_fit <= 0.3 * e_nom, (e_fit, e_nom)


def test_too_little_excitation_is_refused():
    """At rest, with no input, nothing is excited: the fit names what it cannot determine."""
    n = 2000
    t = np.arange(n) / RATE
    q = np.tile([0.0, -math.pi / 2], (n, 1))
    with pytest.raises(ValueError, match="does not excite enough"):
        furuta.Model("lab").identify(t, q, np.zeros(n), known={k: 1.0 for k in ("g",)}, fit=["J1", "b1"])


def test_bad_names_and_time_going_backwards():
    m = furuta.Model("lab")
    t = np.arange(100) / RATE
    q = np.tile([0.0, -math.pi / 2], (100, 1))
    with pytest.raises(ValueError, match="not a parameter"):
        m.identify(t, q, np.zeros(100), fit=["J9"])
    with pytest.raises(ValueError, match="not a parameter"):
        m.identify(t, q, np.zeros(100), known={"x": 1.0})
    t2 = t.copy()
    t2[50] = t2[10]
    with pytest.raises(ValueError, match="time goes backwards"):
        m.identify(t2, q, np.zeros(100), fit=["J1"])
    with pytest.raises(ValueError, match="unknown parameter 'J9'"):
        m.with_params(J9=1.0)
