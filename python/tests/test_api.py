"""The Python API against the Rust API (through the `furuta` command line), independent
derivations (hand-reduced numpy formulas, a SymPy angle model, finite differences, the Riccati
equation, energy conservation), and every class of bad input."""

import pickle
import threading
import warnings

import numpy as np
import pytest

import furuta
from conftest import eval_lines, random_states, tangent_directions

MODELS = [m["name"] for m in furuta.models()]


def random_params(info, rng):
    """Parameters drawn around the defaults (kinds other than `real` keep their sign)."""
    out = {}
    for p in info["parameters"]:
        if p["kind"] != "real":
            out[p["name"]] = float(p["default"] * rng.uniform(0.5, 2.0))
        else:
            out[p["name"]] = float(p["default"] + rng.uniform(-1.0, 1.0))
    return out


def close(a, b, tol=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    return float(np.max(np.abs(a - b))) <= tol * scale if a.size else True


def test_models_are_the_command_lines(cli):
    out = cli(["list"])
    assert out.returncode == 0
    rows = [line.split("\t") for line in out.stdout.splitlines()]
    listed = furuta.models()
    assert [r[0] for r in rows] == [m["name"] for m in listed]
    for r, m in zip(rows, listed):
        assert int(r[1]) == m["dof"]
        assert r[2] == m["manifold"]
        assert r[3] == m["description"]
        assert all(set(p) == {"name", "kind", "default", "doc"} for p in m["parameters"])
        model = furuta.Model(m["name"])
        assert model.params == {p["name"]: p["default"] for p in m["parameters"]}
        assert (model.nq, model.nu, model.dof) == (m["nq"], m["nu"], m["dof"])


@pytest.mark.parametrize("name", MODELS)
def test_answers_of_the_rust_api_on_random_states(cli, name):
    rng = np.random.default_rng(len(name))
    info = next(m for m in furuta.models() if m["name"] == name)
    for trial in range(2):
        params = random_params(info, rng) if trial else {}
        model = furuta.Model(name, **params)
        q, qd = random_states(model.links, 50, rng)
        u = rng.uniform(-1, 1, size=(50, model.nu)) if model.nu else None
        answers = eval_lines(cli, name, q, qd, u, params)
        want_qdd = np.array([a["qddot"] for a in answers])
        want_e = np.array([a["energy"] for a in answers])
        got = model.forward_dynamics(q, qd, u)
        assert got.shape == (50, model.nq)
        assert close(got, want_qdd)
        assert close(model.energy(q, qd), want_e)
        # One state at a time gives the same numbers as the batch.
        for i in (0, 17, 49):
            ui = None if u is None else u[i]
            assert np.array_equal(model.forward_dynamics(q[i], qd[i], ui), got[i])
            assert model.energy(q[i], qd[i]) == model.energy(q, qd)[i]


def test_conventional_against_hand_reduced_numpy_and_sympy_angles():
    import baselines

    sympy = pytest.importorskip("sympy")
    del sympy
    model = furuta.Model("conventional", m1=0.25, L2=0.3)
    p = model.params
    angles, q, qd, u = baselines.random_states(2000, seed=3)
    qdd = model.forward_dynamics(q, qd, u[:, None])
    assert close(qdd, baselines.conventional_numpy(p, q, qd, u), 1e-12)
    f = baselines.conventional_sympy(p)
    tdd, pdd = f(*angles, u)
    a1, a2 = baselines.angle_accelerations(q, qd, qdd)
    assert close(a1, tdd, 1e-10) and close(a2, pdd, 1e-10)


def test_large_batches_run_in_parallel_with_the_same_numbers():
    model = furuta.Model("modified-3dof")
    rng = np.random.default_rng(1)
    q, qd = random_states(model.links, 20000, rng)
    u = rng.uniform(-1, 1, size=(20000, 1))
    batch = model.forward_dynamics(q, qd, u)
    small = np.vstack([model.forward_dynamics(q[i : i + 100], qd[i : i + 100], u[i : i + 100]) for i in range(0, 20000, 100)])
    assert np.array_equal(batch, small)
    # One u for every row broadcasts.
    assert np.array_equal(model.forward_dynamics(q[:300], qd[:300], u[0]), model.forward_dynamics(q[:300], qd[:300], np.repeat(u[:1], 300, axis=0)))
    # Several Python threads at once (the GIL is released during the evaluation).
    results = [None] * 4

    def work(k):
        results[k] = model.forward_dynamics(q, qd, u)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(r, batch) for r in results)


def test_dtypes_and_layouts_are_converted():
    model = furuta.Model("conventional")
    q = np.array([[1, 0, 0, -1]] * 3)  # integers
    qd = np.zeros((3, 4), dtype=np.float32)
    want = model.forward_dynamics(q.astype(float), qd.astype(float), [0.0])
    assert np.array_equal(model.forward_dynamics(q, qd, [0]), want)
    assert np.array_equal(model.forward_dynamics(np.asfortranarray(q.astype(float)), qd[:, ::1], [0.0]), want)
    wide = np.zeros((3, 8))
    wide[:, ::2] = q
    assert np.array_equal(model.forward_dynamics(wide[:, ::2], qd, [0.0]), want)
    assert np.array_equal(model.forward_dynamics([[1, 0, 0, -1]] * 3, qd.tolist(), [0.0]), want)


@pytest.mark.parametrize("name", MODELS)
def test_jacobians_against_finite_differences(name):
    model = furuta.Model(name)
    rng = np.random.default_rng(7)
    q, qd = random_states(model.links, 5, rng)
    u = rng.uniform(-1, 1, size=(5, model.nu))
    jac = model.jacobian(q, qd, u)
    assert jac["q"].shape == (5, model.nq, model.nq) and jac["u"].shape == (5, model.nq, model.nu)
    assert np.array_equal(jac["qddot"], model.forward_dynamics(q, qd, u))
    eps = 1e-5
    for i in range(5):
        f = lambda a, b, c: model.forward_dynamics(a, b, c)  # noqa: E731
        d = tangent_directions(model.links, q[i], rng)
        # Along the manifold: each link turns towards d on its great circle; q̇ stays tangent by
        # dropping its normal part, which moves it by −(d·q̇) q per link to first order.
        def moved(e):
            qq, vv = q[i].copy(), qd[i].copy()
            k = 0
            for m in model.links:
                n = 2 if m == "S1" else 3
                s = slice(k, k + n)
                dn = np.linalg.norm(d[s])
                qq[s] = q[i][s] * np.cos(e * dn) + d[s] / dn * np.sin(e * dn)
                vv[s] = qd[i][s] - qq[s].dot(qd[i][s]) * qq[s]
                k += n
            return qq, vv

        fd = (f(*moved(eps), u[i]) - f(*moved(-eps), u[i])) / (2 * eps)
        dqd = np.zeros(model.nq)
        k = 0
        for m in model.links:
            n = 2 if m == "S1" else 3
            s = slice(k, k + n)
            dqd[s] = -d[s].dot(qd[i][s]) * q[i][s]
            k += n
        pred = jac["q"][i] @ d + jac["qdot"][i] @ dqd
        assert close(pred, fd, 1e-6)
        w = tangent_directions(model.links, q[i], rng)
        fd = (f(q[i], qd[i] + eps * w, u[i]) - f(q[i], qd[i] - eps * w, u[i])) / (2 * eps)
        assert close(jac["qdot"][i] @ w, fd, 1e-6)
        du = np.ones(model.nu) * 0.3
        assert close(jac["qddot"][i] + jac["u"][i] @ du, f(q[i], qd[i], u[i] + du), 1e-12)


@pytest.mark.parametrize("at,sign", [("hanging", 1.0), ("inverted", -1.0)])
def test_linearization_of_the_conventional_pendulum_against_the_angle_model(at, sign):
    model = furuta.Model("conventional", m1=0.3)
    p = model.params
    lin = model.linearize(at)
    J = (p["m1"] + p["m2"]) * p["L1"] ** 2
    a, b = p["m2"] * p["L1"] * p["L2"], p["m2"] * p["L2"] ** 2
    # Angle model at φ = π (hanging, cos φ = −1) or φ = 0 (inverted, cos φ = 1).
    c = -sign
    M = np.array([[J, a * c], [a * c, b]])
    K = np.diag([0.0, -p["m2"] * p["g"] * p["L2"] * c])
    want = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    got = np.sort(np.linalg.eigvals(np.linalg.solve(lin["M"], lin["K"])).real)
    assert close(got, want, 1e-12)
    assert lin["A"].shape == (4, 4) and lin["B"].shape == (4, 1)
    assert np.allclose(lin["M"], lin["M"].T, atol=1e-15) and np.allclose(lin["K"], lin["K"].T, atol=1e-15)
    assert close(np.sort(np.linalg.eigvals(lin["A"]).real), np.sort(lin["eigenvalues"].real), 1e-9)
    assert lin["controllable"] is True
    assert len(lin["coords"]) == 2
    # The same linearization at the configuration given explicitly, and as a batch.
    again = model.linearize(lin["q"])
    assert close(again["A"], lin["A"], 1e-12)
    batch = model.linearize(np.vstack([lin["q"], lin["q"]]))
    assert batch["A"].shape == (2, 4, 4) and close(batch["A"][1], lin["A"], 1e-12)


def test_the_modified_2dof_upright_is_not_stabilizable():
    # Its linearization at the inverted equilibrium is not controllable (an unreachable unstable
    # mode); the design says so instead of returning a gain.
    m = furuta.Model("modified-2dof")
    assert m.linearize("inverted")["controllable"] is False
    with pytest.raises(ValueError, match="not stabilizable"):
        m.lqr()


@pytest.mark.parametrize("name", ["modified-3dof"])
def test_single_input_uprights_that_are_not_stabilizable(name):
    with pytest.raises(ValueError, match="not stabilizable"):
        furuta.Model(name).lqr()


@pytest.mark.parametrize("name", ["conventional"])
def test_lqr_solves_the_riccati_equation_and_stabilizes(name):
    model = furuta.Model(name)
    lin = model.linearize("inverted")
    n = lin["A"].shape[0]
    Q = np.eye(n) * 2.0
    R = np.eye(model.nu) * 0.5
    c = model.lqr(Q=Q, R=R)
    A, B, S, K = lin["A"], lin["B"], c.S, c.K
    res = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T) @ S + Q
    assert np.max(np.abs(res)) <= 1e-9 * np.max(np.abs(S))
    assert close(K, np.linalg.solve(R, B.T @ S), 1e-10)
    assert close(np.sort(np.linalg.eigvals(A - B @ K).real), np.sort(c.eigenvalues.real), 1e-8)
    assert np.all(c.eigenvalues.real < 0)
    # u = −K x at the equilibrium itself is zero; a batch gives the rows of singles.
    q0 = c.q
    assert np.allclose(c(q0, np.zeros_like(q0)), 0.0, atol=1e-12)
    rng = np.random.default_rng(0)
    qs, qds = random_states(model.links, 5, rng, speed=0.1)
    qs = q0 + 0.05 * (qs - q0)
    k = 0
    for m in model.links:  # back onto the manifold
        nn = 2 if m == "S1" else 3
        qs[:, k : k + nn] /= np.linalg.norm(qs[:, k : k + nn], axis=1, keepdims=True)
        qds[:, k : k + nn] -= np.sum(qds[:, k : k + nn] * qs[:, k : k + nn], axis=1, keepdims=True) * qs[:, k : k + nn]
        k += nn
    us = c(qs, qds)
    assert us.shape == (5, model.nu)
    assert np.array_equal(us[3], c(qs[3], qds[3]))
    # Closed loop on the nonlinear model from a nearby state: back to the equilibrium.
    run = model.simulate(qs[0], qds[0], dt=2e-3, t_end=8.0, controller=c)
    assert np.max(np.abs(run["q"][-1] - q0)) < 1e-3
    # The design pickles (designed again from model, weights and equilibrium).
    back = pickle.loads(pickle.dumps(c))
    assert np.array_equal(back.K, c.K) and np.array_equal(back.Q, c.Q) and back.model == c.model
    # A Python callable controller gives the same run as the native one.
    if name == "conventional":
        py = model.simulate(qs[0], qds[0], dt=2e-3, t_end=0.5, controller=lambda t, q, qd: c(q, qd))
        nat = model.simulate(qs[0], qds[0], dt=2e-3, t_end=0.5, controller=c)
        assert close(py["q"], nat["q"], 1e-12)


def test_simulation_matches_the_command_line_and_conserves_energy(cli):
    model = furuta.Model("conventional")
    q0, qd0 = [1.0, 0.0, 0.6, 0.8], [0.0, 2.0, 0.0, 0.0]
    for integrator in ("lgvi", "rk4", "dopri"):
        run = model.simulate(q0, qd0, dt=1e-3, steps=500, integrator=integrator)
        out = cli(["simulate", "conventional", "--q0", "1,0,0.6,0.8", "--qdot0", "0,2,0,0", "--dt", "1e-3", "--steps", "500", "--integrator", integrator])
        assert out.returncode == 0, out.stderr
        rows = np.array([[float(x) for x in line.split(",")] for line in out.stdout.splitlines()[1:]])
        assert rows.shape[0] == run["t"].shape[0]
        assert close(run["t"], rows[:, 0]) and close(run["q"], rows[:, 1:5]) and close(run["qdot"], rows[:, 5:9])
        assert close(run["energy"], rows[:, 9])
        d = run["diagnostics"]
        assert d["constraint_norm"] < 1e-12
        # Energy computed in Python from the returned states agrees with the recorded one.
        assert close(model.energy(run["q"], run["qdot"]), run["energy"])
        assert d["energy_error"] == pytest.approx(np.max(np.abs(run["energy"] - run["energy"][0])), rel=1e-9, abs=1e-15)
    lgvi = model.simulate(q0, qd0, dt=1e-3, t_end=2.0, every=100)
    assert lgvi["t"].shape == (21,) and lgvi["t"][-1] == pytest.approx(2.0)
    assert lgvi["diagnostics"]["newton"]["mean"] >= 1.0
    # The LGVI is of order 2: halving the step divides its energy error by about 4.
    half = model.simulate(q0, qd0, dt=5e-4, t_end=2.0, every=100)
    ratio = lgvi["diagnostics"]["energy_error"] / half["diagnostics"]["energy_error"]
    assert 3.0 < ratio < 5.0, ratio


def test_pickling_by_name_and_parameters():
    m = furuta.Model("modified-2dof", m2=0.3, g=9.8)
    back = pickle.loads(pickle.dumps(m))
    assert back == m and hash(back) == hash(m) and back.params == m.params
    assert back != furuta.Model("modified-2dof")
    q, qd = [1.0, 0.0, 0.6, 0.8], [0.0, 1.0, -0.8, 0.6]
    assert np.array_equal(back.forward_dynamics(q, qd, [0.1]), m.forward_dynamics(q, qd, [0.1]))
    assert "m2=0.3" in repr(m)


def message(excinfo):
    return str(excinfo.value)


def cli_error(cli, name, obj):
    import json

    out = cli(["eval", name], json.dumps(obj) + "\n")
    assert out.returncode == 1
    text = json.loads(out.stdout)["error"]
    assert text.startswith("line 1: ")
    return text[len("line 1: ") :]


@pytest.mark.parametrize(
    "obj,params",
    [
        ({"q": [1, 0, 0], "qdot": [0, 1, 0, 0], "u": [0]}, {}),
        ({"q": [1, 0.1, 0, -1], "qdot": [0, 1, 0, 0], "u": [0]}, {}),
        ({"q": [1, 0, 0, -1], "qdot": [1, 1, 0, 0], "u": [0]}, {}),
        ({"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0, 1]}, {}),
        ({"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0]}, {"m1": -1.0}),
        ({"q": [1, 0, 0, -1], "qdot": [0, 1, 0, 0], "u": [0]}, {"mass": 1.0}),
    ],
)
def test_messages_are_the_command_lines(cli, obj, params):
    want = cli_error(cli, "conventional", dict(obj, params=params) if params else obj)
    with pytest.raises(ValueError) as e:
        furuta.Model("conventional", **params).forward_dynamics(obj["q"], obj["qdot"], obj["u"])
    assert message(e) == want


def test_bad_input_raises_value_errors_naming_the_row():
    m = furuta.Model("conventional")
    q = np.tile([1.0, 0.0, 0.0, -1.0], (1000, 1))
    qd = np.tile([0.0, 1.0, 0.0, 0.0], (1000, 1))
    u = np.zeros((1000, 1))
    cases = []
    bad = q.copy()
    bad[700, 1] = np.nan
    cases.append(((bad, qd, u), "row 700: q[1] = NaN is not finite"))
    bad = qd.copy()
    bad[3, 0] = np.inf
    cases.append(((q, bad, u), "row 3: qdot[0] = inf is not finite"))
    bad = q.copy()
    bad[512] = [1.0, 1e-3, 0.0, -1.0]
    cases.append(((bad, qd, u), "row 512: q link 1 (S1)"))
    bad = qd.copy()
    bad[999] = [0.0, 1.0, 0.0, 1e-6]
    cases.append(((q, bad, u), "row 999: qdot link 2 = "))
    badu = u.copy()
    badu[10, 0] = np.nan
    cases.append(((q, qd, badu), "row 10: u[0] = NaN is not finite"))
    cases.append(((q, qd), "u is missing: conventional has 1 input (u)"))
    cases.append(((q, qd[:5], u), "q has shape [1000, 4] and qdot [5, 4]"))
    cases.append(((q, qd, u[:7]), "u has 7 rows and q 1000"))
    cases.append(((q[0], qd[0], u), "u is a batch"))
    cases.append(((q[None], qd[None], u), "q has 3 dimensions"))
    cases.append(((q[:, :3], qd[:, :3], u), "q has 3 components, conventional (S1xS1) needs 4"))
    cases.append(((q + 0j, qd, u), "q has dtype complex128"))
    cases.append(((np.array([["a"] * 4]), qd[:1], u[:1]), "q has dtype <U1"))
    cases.append(((q, qd, np.zeros((1000, 2))), "u has 2 components, conventional has 1 input (u)"))
    cases.append((([[1, 0], [0, 1, 0]], qd[:2], u[:2]), "q is not an array of numbers"))
    for args, text in cases:
        with pytest.raises(ValueError) as e:
            m.forward_dynamics(*args)
        assert text in message(e), (text, message(e))
    with pytest.raises(ValueError, match="the result is not finite"):
        m.forward_dynamics([1.0, 0.0, 0.0, -1.0], [0.0, 1e200, 0.0, 0.0], [0.0])
    with pytest.raises(ValueError, match="row 2: q link 1"):
        m.energy(np.vstack([q[:2], [[2.0, 0, 0, -1]]]), qd[:3])
    with pytest.raises(ValueError, match="row 1: q link"):
        m.jacobian(np.vstack([q[:1], [[2.0, 0, 0, -1]]]), qd[:2], u[:2])


def test_the_batch_path_equals_single_calls_and_names_the_first_bad_row():
    """Batches run blocks of rows on SIMD lanes across cores: every row equals its single-state
    call bit for bit (energy, forward dynamics, Jacobians; rows across block boundaries, a
    broadcast u), and of several bad rows in different blocks the lowest is named."""
    m = furuta.Model("conventional")
    rng = np.random.default_rng(7)
    n = 9001  # parallel, blocks of 512 with a short last one
    q, qd = random_states(m.links, n, rng)
    u = rng.uniform(-1, 1, size=(n, 1))
    fd, e, j = m.forward_dynamics(q, qd, u), m.energy(q, qd), m.jacobian(q, qd, u)
    for i in (0, 511, 512, 4095, 4096, n - 1):
        assert np.array_equal(fd[i], m.forward_dynamics(q[i], qd[i], u[i]))
        assert e[i] == m.energy(q[i], qd[i])
        one = m.jacobian(q[i], qd[i], u[i])
        assert all(np.array_equal(j[k][i], one[k]) for k in ("qddot", "q", "qdot", "u"))
    assert np.array_equal(m.forward_dynamics(q, qd, u[0]), m.forward_dynamics(q, qd, np.repeat(u[:1], n, axis=0)))
    bad = q.copy()
    bad[8000] = [2.0, 0.0, 0.0, -1.0]
    bad[5000, 1] = np.nan
    for f in (lambda: m.forward_dynamics(bad, qd, u), lambda: m.energy(bad, qd), lambda: m.jacobian(bad, qd, u)):
        with pytest.raises(ValueError, match="^row 5000: q\\[1\\] = NaN is not finite"):
            f()
    huge = qd.copy()
    huge[6001] = [0.0, 1e200, 0.0, 0.0]
    huge[6001, :2] = 1e200 * np.array([-q[6001, 1], q[6001, 0]])
    with pytest.raises(ValueError, match="^row 6001: the result is not finite"):
        m.forward_dynamics(q, huge, u)


def test_bad_models_and_parameters():
    with pytest.raises(ValueError, match=r"^unknown model 'furuta'; the models are conventional, modified-2dof, modified-3dof"):
        furuta.Model("furuta")
    with pytest.raises(ValueError, match=r"^unknown parameter 'M1' \(conventional has m1, m2, L1, L2, g\)$"):
        furuta.Model("conventional", M1=1.0)
    for value in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="is not a valid length"):
            furuta.Model("conventional", L1=value)
    with pytest.raises(ValueError, match="parameter g = inf is not a valid real"):
        furuta.Model("conventional", g=float("inf"))
    with pytest.raises(ValueError, match="parameter m1 = 'heavy' is not a number"):
        furuta.Model("conventional", m1="heavy")
    with pytest.raises(ValueError, match="is not a number"):
        furuta.Model("conventional", m1=True)
    assert furuta.Model("conventional", g=-9.81).params["g"] == -9.81


def test_bad_simulations():
    m = furuta.Model("conventional")
    q0, qd0 = [1.0, 0.0, 0.0, -1.0], [0.0, 1.0, 0.0, 0.0]
    cases = [
        (dict(dt=1e-3), "give either steps or t_end"),
        (dict(dt=1e-3, steps=3, t_end=1.0), "give either steps or t_end"),
        (dict(dt=0.0, steps=3), "dt = 0 is not a positive finite step size"),
        (dict(dt=float("nan"), steps=3), "is not a positive finite step size"),
        (dict(dt=1e-3, t_end=-1.0), "t_end = -1 is not a finite, non-negative time"),
        (dict(dt=1e-3, steps=3, integrator="euler"), "unknown integrator 'euler'; the integrators are lgvi, rk4, dopri"),
        (dict(dt=1e-3, steps=3, every=0), "every must be at least 1"),
        (dict(dt=1e-3, steps=3, u=[1.0, 2.0]), "u has 2 values, conventional has 1 input (u)"),
        (dict(dt=1e-3, steps=3, u=[1.0], controller=lambda t, q, qd: [0.0]), "not both"),
        (dict(dt=1e-3, steps=3, controller=3), "controller must be an Lqr"),
    ]
    for kw, text in cases:
        with pytest.raises(ValueError) as e:
            m.simulate(q0, qd0, **kw)
        assert text in message(e), (text, message(e))
    with pytest.raises(ValueError, match=r"q0: link 2 \(S1\) = \[0, -1.1\] has length 1.1, not 1; give a unit vector"):
        m.simulate(q0[:2] + [0.0, -1.1], qd0, dt=1e-3, steps=3)
    with pytest.raises(ValueError, match="qdot0: link 1 = .* is not tangent to q0 link 1"):
        m.simulate(q0, [1.0, 1.0, 0.0, 0.0], dt=1e-3, steps=3)
    with pytest.raises(ValueError, match="q0 has 3 components"):
        m.simulate(q0[:3], qd0, dt=1e-3, steps=3)
    with pytest.warns(UserWarning, match="q0 link 2 had length"):
        run = m.simulate([1.0, 0.0, 0.0, -1.0001], qd0, dt=1e-3, steps=3)
    assert abs(np.linalg.norm(run["q"][0][2:]) - 1) < 1e-15 and run["notes"]

    def boom(t, q, qd):
        raise KeyError("from the controller")

    with pytest.raises(KeyError, match="from the controller"):
        m.simulate(q0, qd0, dt=1e-3, steps=10, controller=boom)
    with pytest.raises(ValueError, match="the controller returned 2 values at t = 0"):
        m.simulate(q0, qd0, dt=1e-3, steps=10, controller=lambda t, q, qd: [0.0, 0.0])
    with pytest.raises(furuta.IntegrationError, match="lgvi stopped: the control returned a non-finite input"):
        m.simulate(q0, qd0, dt=1e-3, steps=10, controller=lambda t, q, qd: [np.nan] if t > 0.004 else [0.0])
    other = furuta.Model("modified-2dof")
    with pytest.raises(ValueError, match="designed for conventional, not modified-2dof"):
        other.simulate(q0, [0.0, 1.0, 0.0, 0.0], dt=1e-3, steps=3, controller=m.lqr())


def test_bad_analysis_arguments():
    m = furuta.Model("conventional")
    with pytest.raises(ValueError, match="at = 'upright'"):
        m.linearize("upright")
    with pytest.raises(ValueError, match="q link 2"):
        m.linearize([1.0, 0.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="qdot and u go with a configuration"):
        m.linearize("hanging", qdot=[0.0] * 4)
    with pytest.raises(ValueError, match="not an equilibrium"):
        m.lqr(at=[1.0, 0.0, 0.6, 0.8])
    with pytest.raises(ValueError):
        m.lqr(Q=np.eye(3))
    with pytest.raises(ValueError, match="Q must be a 2-D matrix"):
        m.lqr(Q=np.ones(4))
    c = m.lqr()
    with pytest.raises(ValueError, match="row 1: "):
        c(np.array([[1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, -1.0]]), np.zeros((2, 4)))
