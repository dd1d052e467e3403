"""Steps per second of a furuta FMU run by FMPy against `furuta simulate`'s own (its summary's
"steps/s integrating"), same model, integrator, step and start, printing the ratios FMU /
simulate (1 = as fast; the goal is at least 0.5).

    cargo build --release --bin furuta -p furuta-fmu
    python python/benchmarks/fmu_speed.py target/release/furuta

The FMU is extracted and instantiated once (FMPy's `FMU2Slave`); what is timed is the loop of
`fmi2DoStep` calls from Python over 20 s of simulated time at dt = 1 ms, from 37° off upright,
best of three: with a communication step of 1 ms (one internal step per call) the ratio carries
Python's cost per call (ctypes, FMPy's checks); at 10 and 100 ms it is the FMU's own stepping.
"""

import pathlib
import re
import subprocess
import sys
import tempfile
import time

import fmpy
from fmpy.fmi2 import FMU2Slave

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/furuta"
START = ["--q0", "0.6,0.8,0.6,0.8", "--qdot0", "0,0,0,0"]
tmp = pathlib.Path(tempfile.mkdtemp())
print(f"{'model':<14} {'method':<6} {'interval':>8} {'FMPy steps/s':>14} {'simulate':>12} {'ratio':>6}")
for model, integrator in [("conventional", "lgvi"), ("conventional", "rk4"), ("lab", "lgvi")]:
    fmu = str(tmp / f"{model}-{integrator}.fmu")
    subprocess.run([BIN, "fmu", model, "--out", fmu, "--integrator", integrator, "--dt", "1e-3",
                    *START], check=True, capture_output=True)
    r = subprocess.run([BIN, "simulate", model, *START, "--dt", "1e-3", "--steps", "20000",
                        "--integrator", integrator, "--out", "/dev/null"],
                       check=True, capture_output=True, text=True)
    simulate = float(re.search(r"speed: ([0-9.e+-]+) steps/s integrating", r.stderr).group(1))
    md = fmpy.read_model_description(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(fmu),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    for interval in [1e-3, 1e-2, 1e-1]:
        best = float("inf")
        for _ in range(3):
            slave.reset()
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            n = int(round(20.0 / interval))
            t0 = time.perf_counter()
            for k in range(n):
                slave.doStep(k * interval, interval)
            best = min(best, time.perf_counter() - t0)
        rate = 20000 / best
        print(f"{model:<14} {integrator:<6} {interval:>8g} {rate:>14.3e} {simulate:>12.3e} "
              f"{rate / simulate:>6.2f}")
    slave.freeInstance()
