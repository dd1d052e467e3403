"""A furuta FMU in FMPy: build the conventional pendulum's FMU with `furuta fmu`, validate it,
simulate it open loop with an input signal, then close the loop around it with furuta's LQR
sampled at 100 Hz (the FMU as the plant, as a Simulink diagram would use it).

    cargo build --release --bin furuta -p furuta-fmu
    pip install ./python fmpy
    python python/examples/fmu_fmpy.py

The `furuta` binary is taken from $FURUTA_BIN, else target/release or target/debug.
"""

import math
import os
import pathlib
import subprocess
import tempfile

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import furuta

ROOT = pathlib.Path(__file__).resolve().parents[2]


def furuta_bin():
    if os.environ.get("FURUTA_BIN"):
        return os.environ["FURUTA_BIN"]
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "furuta"
        if p.exists():
            return str(p)
    raise SystemExit("build the command line first: cargo build --release --bin furuta -p furuta-fmu")


out = pathlib.Path(tempfile.mkdtemp()) / "conventional.fmu"
subprocess.run([furuta_bin(), "fmu", "conventional", "--out", str(out), "--dt", "1e-3"], check=True)
print("problems found by fmpy.validate_fmu:", validate_fmu(str(out)) or "none")
md = fmpy.read_model_description(str(out))
print("inputs:", [v.name for v in md.modelVariables if v.causality == "input"])
print("parameters:", {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"})

# Open loop: a torque pulse on the arm, with a heavier pendulum, from hanging at rest.
signal = np.array([(0.0, 0.0), (0.5, 0.0), (0.5, 0.05), (1.0, 0.05), (1.0, 0.0), (5.0, 0.0)],
                  dtype=[("time", np.float64), ("u", np.float64)])
run = fmpy.simulate_fmu(str(out), stop_time=5.0, output_interval=0.01, input=signal,
                        start_values={"m2": 0.12},
                        output=["theta1", "theta2", "omega1", "energy", "constraint_error"])
print(f"open loop: arm turned to theta1 = {run['theta1'][-1]:.4f} rad, "
      f"energy {run['energy'][0]:.6f} -> {run['energy'][-1]:.6f} J, "
      f"largest constraint error {run['constraint_error'].max():.1e}")

# Closed loop: furuta's LQR of the inverted equilibrium, sampled every 10 ms, from 10 degrees.
model = furuta.Model("conventional")
lqr = model.lqr(Q=np.diag([10.0, 10.0, 1.0, 1.0]), R=np.eye(1))
unzipped = fmpy.extract(str(out))
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
vr = {v.name: v.valueReference for v in md.modelVariables}
q_names = ["q1_1", "q1_2", "q2_1", "q2_2"]
qd_names = ["qdot1_1", "qdot1_2", "qdot2_1", "qdot2_2"]
phi = math.radians(10.0)
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.setReal([vr[n] for n in q_names], [1.0, 0.0, math.sin(phi), math.cos(phi)])
slave.setReal([vr[n] for n in qd_names], [0.0] * 4)
slave.exitInitializationMode()
t, h = 0.0, 0.01
for _ in range(500):
    q = np.array(slave.getReal([vr[n] for n in q_names]))
    qd = np.array(slave.getReal([vr[n] for n in qd_names]))
    slave.setReal([vr["u"]], [float(lqr(q, qd)[0])])
    slave.doStep(t, h)
    t += h
q2 = slave.getReal([vr["q2_1"], vr["q2_2"]])
print(f"closed loop: after {t:.2f} s the pendulum is {math.degrees(math.atan2(q2[0], q2[1])):.2e} "
      "degrees from upright")
slave.terminate()
slave.freeInstance()
assert abs(math.atan2(q2[0], q2[1])) < 1e-3
