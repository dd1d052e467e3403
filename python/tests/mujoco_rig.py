"""The `lab` rig as an independent plant: MuJoCo's physics, from an MJCF written from parameters.

furuta did not write MuJoCo, so a controller, an estimator or a fit that works on this plant works
on dynamics derived by someone else. The rig is the `lab` model's (models/lab.rs) geometry, built
the way MuJoCo users build a rotary pendulum:

- the arm: a hinge about the vertical axis `z` at the origin, a rigid body of mass `m1` with its
  centre of mass `l1` along its own `x` axis and principal moments `(0, J1, J1)` about
  `(x, y, z)`;
- the pendulum: a hinge about the arm's `x` axis at `(L1, 0, 0)`, a rigid body of mass `m2`
  hanging along its own `-z` at `l2`, principal moments `J2p` about `x` (the swing axis), `J2n`
  about `y` and `J2a` about its long axis `z`;
- viscous joint damping `b1 + kt km / Rm` on the arm (friction and the motor's back-EMF) and `b2`
  on the pendulum (relative to the arm, as in the model);
- the motor as a torque actuator of gear `kt / Rm`, so that the control `V` (volts) gives the
  torque `kt V / Rm`; gravity `-g` along `z`.

MuJoCo refuses a zero principal moment of a moving body, so a zero moment (the thin rods' axial
moments `J2a` and the arm's about its own axis) becomes `1e-12` kg m²: the arm never turns about
its own axis, and the pendulum's axial moment changes its energy by less than 1e-12 relative.

Conventions (furuta's): `q1 = (cos θ1, sin θ1)` with `θ1` the arm's hinge angle, and
`q2 = (sin θ2, -cos θ2)` with `θ2` the pendulum's hinge angle from hanging, so `q2 = (0, -1)`
hangs and `q2 = (0, 1)` is upright; `q̇1 = θ̇1 S q1`, `q̇2 = θ̇2 S q2`. A link's angle in furuta's
sense is `φ = atan2(q[1], q[0])`: `φ1 = θ1` and `φ2 = θ2 - π/2`.

Encoders: an incremental encoder of `N` counts per revolution reads `Δ·floor(θ/Δ)`, `Δ = 2π/N`,
of its joint angle (zeroed where the rig starts: the arm at `θ1 = 0`, the pendulum hanging), not
wrapped (it counts turns). `Rig.encoders` returns those readings as link angles `φ`.
"""

import math

import mujoco
import numpy as np

#: The `lab` model's parameter names that the rig reads.
PARAMETERS = ("m1", "l1", "J1", "L1", "m2", "l2", "J2a", "J2p", "J2n", "b1", "b2", "kt", "km", "Rm", "g")

_MIN_INERTIA = 1e-12


def _moment(j):
    return max(float(j), _MIN_INERTIA)


def mjcf(params, timestep=1e-4):
    """The MJCF of the rig for a dict of the `lab` model's parameters (all of `PARAMETERS`)."""
    missing = [n for n in PARAMETERS if n not in params]
    if missing:
        raise ValueError(f"the rig needs the parameters {', '.join(missing)}")
    p = {n: float(params[n]) for n in PARAMETERS}
    arm_damping = p["b1"] + p["kt"] * p["km"] / p["Rm"]
    return f"""<mujoco model="furuta-lab-rig">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{timestep!r}" gravity="0 0 {-p['g']!r}" integrator="RK4"/>
  <worldbody>
    <body name="arm" pos="0 0 0">
      <joint name="theta1" type="hinge" axis="0 0 1" damping="{arm_damping!r}"/>
      <inertial pos="{p['l1']!r} 0 0" mass="{p['m1']!r}"
                diaginertia="{_MIN_INERTIA!r} {_moment(p['J1'])!r} {_moment(p['J1'])!r}"/>
      <geom type="capsule" fromto="0 0 0 {p['L1']!r} 0 0" size="0.004" contype="0" conaffinity="0"/>
      <body name="pendulum" pos="{p['L1']!r} 0 0">
        <joint name="theta2" type="hinge" axis="1 0 0" damping="{p['b2']!r}"/>
        <inertial pos="0 0 {-p['l2']!r}" mass="{p['m2']!r}"
                  diaginertia="{_moment(p['J2p'])!r} {_moment(p['J2n'])!r} {_moment(p['J2a'])!r}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-2 * p['l2']!r}" size="0.003" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="V" joint="theta1" gear="{p['kt'] / p['Rm']!r}"/>
  </actuator>
</mujoco>
"""


def angles_of(q):
    """Hinge angles `(θ1, θ2)` of a furuta configuration `q = (q1, q2)` (4 components)."""
    q = np.asarray(q, dtype=float)
    return math.atan2(q[1], q[0]), math.atan2(q[2], -q[3])


def rates_of(q, qdot):
    """Hinge rates `(θ̇1, θ̇2)` of a furuta state: the tangential rates `(S q_i)ᵀ q̇_i`."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qdot, dtype=float)
    return q[0] * qd[1] - q[1] * qd[0], q[2] * qd[3] - q[3] * qd[2]


def state_of(theta, theta_dot):
    """The furuta state `(q, q̇)` of hinge angles and rates."""
    t1, t2 = theta
    w1, w2 = theta_dot
    q = np.array([math.cos(t1), math.sin(t1), math.sin(t2), -math.cos(t2)])
    qdot = np.array([-math.sin(t1) * w1, math.cos(t1) * w1, math.cos(t2) * w2, math.sin(t2) * w2])
    return q, qdot


class Rig:
    """The rig in MuJoCo, stepped with a sample-and-hold voltage.

    ``Rig(params)`` builds it from a dict of the `lab` parameters; ``reset(q, qdot)`` puts it in a
    furuta state; ``hold(V, dt)`` applies the voltage `V` for `dt` seconds (a whole number of
    MuJoCo steps); ``state()`` is the true furuta state, ``encoders(counts)`` the readings.
    """

    def __init__(self, params, timestep=1e-4):
        self.params = {n: float(params[n]) for n in PARAMETERS}
        self.model = mujoco.MjModel.from_xml_string(mjcf(self.params, timestep))
        self.data = mujoco.MjData(self.model)
        self.timestep = timestep
        self._zero = (0.0, 0.0)

    def reset(self, q, qdot):
        """Puts the rig in the furuta state `(q, q̇)` at `t = 0`; the encoders are zeroed at
        `θ1 = 0` and the hanging pendulum, as on a rig started at rest."""
        self.reset_angles(angles_of(q), rates_of(q, qdot))

    def reset_angles(self, theta, theta_dot):
        """Puts the rig at the hinge angles `θ` (not wrapped: the encoders count whole turns
        from zero) and rates `θ̇` at `t = 0`."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = theta
        self.data.qvel[:] = theta_dot
        mujoco.mj_forward(self.model, self.data)

    @property
    def t(self):
        """MuJoCo's time [s]."""
        return float(self.data.time)

    def hold(self, voltage, dt):
        """Applies `voltage` [V] for `dt` seconds: `round(dt / timestep)` MuJoCo steps."""
        n = int(round(dt / self.timestep))
        if n < 1 or abs(n * self.timestep - dt) > 1e-9 * max(1.0, dt):
            raise ValueError(f"dt = {dt} is not a whole number of MuJoCo steps of {self.timestep}")
        v = float(voltage)
        if not math.isfinite(v):
            raise ValueError(f"the voltage must be finite, not {voltage}")
        self.data.ctrl[0] = v
        mujoco.mj_step(self.model, self.data, nstep=n)

    def theta(self):
        """The hinge angles and rates `((θ1, θ2), (θ̇1, θ̇2))`."""
        return (float(self.data.qpos[0]), float(self.data.qpos[1])), (
            float(self.data.qvel[0]),
            float(self.data.qvel[1]),
        )

    def state(self):
        """The true furuta state `(q, q̇)`."""
        return state_of(*self.theta())

    def encoders(self, counts):
        """The readings of two encoders of `counts` counts per revolution, as furuta link angles
        `(φ1, φ2)` (`φ2 = θ2 - π/2`; quantized, not wrapped)."""
        if counts < 4:
            raise ValueError(f"an encoder has at least 4 counts per revolution, not {counts}")
        delta = 2 * math.pi / counts
        (t1, t2), _ = self.theta()
        return (delta * math.floor(t1 / delta), delta * math.floor(t2 / delta) - math.pi / 2)


def run(rig, q0, qdot0, rate, t_end, control, counts=None):
    """A sampled run: at each sample `k` (every `1/rate` s) the controller sees the readings and
    returns the voltage held until the next sample.

    ``control(t, y)`` gets the time and the encoder readings (`counts` given) or the true
    `(q, q̇)` (`counts=None`). Returns a dict of arrays sampled at the instants: `t`, `q`, `qdot`
    (true, at the instant), `y` (readings, when `counts` is given) and `u` (the voltage applied
    from that instant on).
    """
    if rate <= 0:
        raise ValueError(f"the rate must be positive, not {rate}")
    rig.reset(q0, qdot0)
    dt = 1.0 / rate
    n = int(round(t_end * rate))
    t, qs, qds, ys, us = [], [], [], [], []
    for k in range(n):
        q, qd = rig.state()
        y = rig.encoders(counts) if counts is not None else (q, qd)
        u = float(control(k * dt, y))
        t.append(k * dt)
        qs.append(q)
        qds.append(qd)
        if counts is not None:
            ys.append(y)
        us.append(u)
        rig.hold(u, dt)
    out = {"t": np.array(t), "q": np.array(qs), "qdot": np.array(qds), "u": np.array(us)}
    if counts is not None:
        out["y"] = np.array(ys)
    return out
