"""What furuta's generated conventional pendulum is measured against, in Python.

- ``conventional_numpy``: the global equations of the conventional Furuta pendulum reduced by
  hand to the two tangential accelerations (the same reduction as ``benches/baselines.rs``),
  written in vectorised numpy over a batch of ambient states;
- ``conventional_sympy``: the classical angle-coordinate model, derived here with SymPy from its
  Lagrangian and compiled with ``lambdify`` to numpy;
- ``angles_to_ambient``: the chart that relates the two.

Notation: ``S = [[0, -1], [1, 0]]``; on an S¹ link ``qdot_i = w_i S q_i`` with
``w_i = (S q_i)ᵀ qdot_i`` and ``qddot_i = alpha_i S q_i - w_i² q_i``. Point masses:
``J = (m1 + m2) L1²``, ``a = m2 L1 L2``, ``b = m2 L2²``. With ``q2 = (p1, p2)``,
``T = ½ (J + b p1²) w1² - a p2 w1 w2 + ½ b w2²``, ``U = m2 g L2 p2``, and

    [ J + b p1²   -a p2 ] [alpha1]   [ u + 2 b p1 p2 w1 w2 + a p1 w2² ]
    [ -a p2        b    ] [alpha2] = [ -b p1 p2 w1² - m2 g L2 p1      ]
"""

import numpy as np


def conventional_numpy(p, q, qd, u):
    """Accelerations ``(rows, 4)`` of the conventional pendulum for ambient states ``(rows, 4)``.

    ``p`` is a dict of the parameters ``m1, m2, L1, L2, g``; ``u`` has shape ``(rows,)``.
    """
    c1, s1, p1, p2 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    w1 = c1 * qd[:, 1] - s1 * qd[:, 0]
    w2 = p1 * qd[:, 3] - p2 * qd[:, 2]
    a = p["m2"] * p["L1"] * p["L2"]
    b = p["m2"] * p["L2"] * p["L2"]
    bp1 = b * p1
    a11 = (p["m1"] + p["m2"]) * p["L1"] * p["L1"] + bp1 * p1
    a12 = -a * p2
    r1 = u + (2.0 * bp1 * p2 * w1 + a * p1 * w2) * w2
    r2 = -(bp1 * p2 * w1 * w1 + p["m2"] * p["g"] * p["L2"] * p1)
    inv_det = 1.0 / (a11 * b - a12 * a12)
    al1 = (b * r1 - a12 * r2) * inv_det
    al2 = (a11 * r2 - a12 * r1) * inv_det
    v1, v2 = w1 * w1, w2 * w2
    out = np.empty_like(q)
    out[:, 0] = -al1 * s1 - v1 * c1
    out[:, 1] = al1 * c1 - v1 * s1
    out[:, 2] = -al2 * p2 - v2 * p1
    out[:, 3] = al2 * p1 - v2 * p2
    return out


def conventional_energy_numpy(p, q, qd):
    """Total energies ``(rows,)``: ``T = ½ (J + b p1²) w1² − a p2 w1 w2 + ½ b w2²`` plus
    ``U = m2 g L2 p2`` (the module's notation), vectorised."""
    p1, p2 = q[:, 2], q[:, 3]
    w1 = q[:, 0] * qd[:, 1] - q[:, 1] * qd[:, 0]
    w2 = p1 * qd[:, 3] - p2 * qd[:, 2]
    j = (p["m1"] + p["m2"]) * p["L1"] * p["L1"]
    a = p["m2"] * p["L1"] * p["L2"]
    b = p["m2"] * p["L2"] * p["L2"]
    t = 0.5 * (j + b * p1 * p1) * w1 * w1 - a * p2 * w1 * w2 + 0.5 * b * w2 * w2
    return t + p["m2"] * p["g"] * p["L2"] * p2


def conventional_jacobian_numpy(p, q, qd, u, h=1e-6):
    """``(d qddot/dq, d qddot/dqdot, d qddot/du)``, shapes ``(rows, 4, 4)``, ``(rows, 4, 4)``,
    ``(rows, 4, 1)``: central differences of ``conventional_numpy`` in each ambient variable, the
    way a numpy user gets Jacobians without a derivation (18 evaluations; truncation error
    ``O(h²)``, round-off ``O(ε/h)``)."""
    rows = q.shape[0]
    dq = np.empty((rows, 4, 4))
    dqd = np.empty((rows, 4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        dq[:, :, j] = (conventional_numpy(p, q + e, qd, u) - conventional_numpy(p, q - e, qd, u)) / (2 * h)
        dqd[:, :, j] = (conventional_numpy(p, q, qd + e, u) - conventional_numpy(p, q, qd - e, u)) / (2 * h)
    du = ((conventional_numpy(p, q, qd, u + h) - conventional_numpy(p, q, qd, u - h)) / (2 * h))[:, :, None]
    return dq, dqd, du


def conventional_sympy(p):
    """``f(theta, phi, theta_dot, phi_dot, u) -> (theta_ddot, phi_ddot)``, vectorised.

    The angle model: arm angle ``theta`` about the vertical, pendulum angle ``phi`` from the
    upright in the plane orthogonal to the arm (chart ``q1 = (cos theta, sin theta)``,
    ``q2 = (sin phi, cos phi)``). Its Lagrangian
    ``T = ½ (J + b sin²phi) theta_dot² + a cos phi theta_dot phi_dot + ½ b phi_dot²``,
    ``U = m2 g L2 cos phi`` is differentiated by SymPy, the Euler–Lagrange equations solved
    for the accelerations, and the result compiled with ``lambdify``.
    """
    import sympy as sp

    th, ph, thd, phd, thdd, phdd, u = sp.symbols("theta phi thetad phid thetadd phidd u")
    m1, m2, L1, L2, g = (sp.Float(p[k]) for k in ("m1", "m2", "L1", "L2", "g"))
    J = (m1 + m2) * L1**2
    a = m2 * L1 * L2
    b = m2 * L2**2
    T = (J + b * sp.sin(ph) ** 2) * thd**2 / 2 + a * sp.cos(ph) * thd * phd + b * phd**2 / 2
    U = m2 * g * L2 * sp.cos(ph)
    L = T - U
    coords = [(th, thd, thdd), (ph, phd, phdd)]
    forces = [u, 0]
    eqs = []
    for (x, xd, xdd), f in zip(coords, forces):
        dl_dxd = sp.diff(L, xd)
        # d/dt along the motion: chain rule over the coordinates and velocities.
        ddt = sum(sp.diff(dl_dxd, y) * yd + sp.diff(dl_dxd, yd) * ydd for y, yd, ydd in coords)
        eqs.append(sp.Eq(ddt - sp.diff(L, x), f))
    sol = sp.solve(eqs, [thdd, phdd], dict=True)[0]
    return sp.lambdify((th, ph, thd, phd, u), [sol[thdd], sol[phdd]], modules="numpy")


def angles_to_ambient(theta, phi, theta_dot, phi_dot):
    """Ambient ``q, qdot`` ``(rows, 4)`` of angle states in the chart of ``conventional_sympy``."""
    q = np.stack([np.cos(theta), np.sin(theta), np.sin(phi), np.cos(phi)], axis=1)
    qd = np.stack(
        [
            -np.sin(theta) * theta_dot,
            np.cos(theta) * theta_dot,
            np.cos(phi) * phi_dot,
            -np.sin(phi) * phi_dot,
        ],
        axis=1,
    )
    return q, qd


def angle_accelerations(q, qd, qdd):
    """``(theta_ddot, phi_ddot)`` of ambient accelerations in that chart.

    ``theta_ddot`` is the tangential acceleration ``(S q1)ᵀ qddot1``; for
    ``q2 = (sin phi, cos phi)``, ``S q2`` points along ``-d q2/d phi``, so
    ``phi_ddot = -(S q2)ᵀ qddot2``.
    """
    alpha1 = q[:, 0] * qdd[:, 1] - q[:, 1] * qdd[:, 0]
    alpha2 = q[:, 2] * qdd[:, 3] - q[:, 3] * qdd[:, 2]
    return alpha1, -alpha2


def random_states(n, seed=0):
    """``n`` random angle states and their ambient images: ``(angles, q, qdot, u)``."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-np.pi, np.pi, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    theta_dot = rng.uniform(-3.0, 3.0, n)
    phi_dot = rng.uniform(-3.0, 3.0, n)
    u = rng.uniform(-0.5, 0.5, n)
    q, qd = angles_to_ambient(theta, phi, theta_dot, phi_dot)
    return (theta, phi, theta_dot, phi_dot), q, qd, u
