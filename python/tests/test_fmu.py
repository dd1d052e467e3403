"""The FMUs of `furuta fmu` judged by FMPy, an FMI 2.0 importer furuta did not write: the model
descriptions validate, FMPy's co-simulation of 5 s with an input signal and changed parameters
agrees with `furuta simulate` (same integrator and step) at every output point, saved FMU states
replay the trajectory bit for bit, and bad calls return fmi2Error and leave the process alive."""

import ctypes
import math
import os
import pathlib

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

FMI2_ERROR = 3

# A model file with an S² link and two inputs, for the interpreted FMU.
MODEL_FILE = """furuta_core::pendulum! {
    /// An arm turning about the vertical with a spherical pendulum at its tip.
    pub model ArmSphere {
        parameters {
            /// Tip mass of the arm [kg].
            m1: mass = 0.3,
            /// Bob [kg].
            m2: mass = 0.1,
            L1: length = 0.2,
            L2: length = 0.3,
            b1: damping = 0.01,
            g: real = 9.81,
        }
        links { q1: S1, q2: S2 }
        masses {
            arm_tip: m1 at L1 * C * q1,
            bob: m2 at L1 * C * q1 + L2 * q2,
        }
        gravity g;
        friction { b1 on q1 }
        torques { u on q1, w on q1 }
    }
}
"""

# The agreement runs: model, changed parameters, start values (on the manifold), input name.
RUNS = {
    "conventional": (
        {"m2": 0.12, "L1": 0.28},
        {"q1_1": 0.8, "q1_2": 0.6, "q2_1": 0.6, "q2_2": 0.8, "qdot1_1": -0.3, "qdot1_2": 0.4,
         "qdot2_1": -1.6, "qdot2_2": 1.2},
        "u",
    ),
    "modified-3dof": (
        {"m1": 0.25, "L2": 0.22},
        {"q1_1": 1.0, "q1_2": 0.0, "q2_1": 0.0, "q2_2": 0.6, "q2_3": 0.8, "qdot1_1": 0.0,
         "qdot1_2": 0.7, "qdot2_1": 0.5, "qdot2_2": 0.8, "qdot2_3": -0.6},
        "u",
    ),
    "lab": (
        {"Rm": 7.5, "b1": 2e-3, "m2": 0.03},
        {"q1_1": 0.0, "q1_2": 1.0, "q2_1": 0.28, "q2_2": -0.96, "qdot1_1": -0.5, "qdot1_2": 0.0,
         "qdot2_1": 1.92, "qdot2_2": 0.56},
        "V",
    ),
}

DT = 0.002  # the internal step
INTERVAL = 0.01  # FMPy's communication step: five internal steps
SEGMENT = 0.5  # the input is constant over each half second
STOP = 5.0


_BUILT = {}


def build(cli, tmp_path, model, *extra):
    """The FMU of `furuta fmu MODEL *extra`, written once per test session."""
    key = (model, *extra)
    if key not in _BUILT:
        out = tmp_path / f"{len(_BUILT)}-{pathlib.Path(model).stem}.fmu"
        r = cli(["fmu", model, "--out", str(out), *extra])
        assert r.returncode == 0, r.stderr
        _BUILT[key] = str(out)
    return _BUILT[key]


def shipped(cli):
    out = cli(["list"])
    assert out.returncode == 0, out.stderr
    return [line.split("\t")[0] for line in out.stdout.splitlines() if line]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmu") / "arm_sphere.rs"
    path.write_text(MODEL_FILE)
    return str(path)


def test_every_shipped_model_and_a_model_file_validate(cli, tmp_path, model_file):
    names = shipped(cli)
    assert {"conventional", "modified-3dof", "lab"} <= set(names)
    for model in [*names, model_file]:
        fmu = build(cli, tmp_path, model)
        assert validate_fmu(fmu) == [], model
        md = fmpy.read_model_description(fmu)
        assert md.coSimulation is not None and md.coSimulation.canGetAndSetFMUstate
        # The variables the issue lists, with the CSV's names.
        by_name = {v.name: v for v in md.modelVariables}
        assert by_name["q1_1"].causality == "output" and by_name["q1_1"].initial == "exact"
        assert by_name["energy"].causality == "output"
        assert "constraint_error" in by_name and "theta1" in by_name and "omega1" in by_name


def test_model_file_variables_and_units(cli, tmp_path, model_file):
    md = fmpy.read_model_description(build(cli, tmp_path, model_file))
    v = {x.name: x for x in md.modelVariables}
    assert [x.name for x in md.modelVariables if x.causality == "parameter"] == [
        "m1", "m2", "L1", "L2", "b1", "g"]
    assert (v["m1"].unit, v["L1"].unit, v["b1"].unit, v["g"].unit) == ("kg", "m", "N.m.s/rad", None)
    assert float(v["m2"].start) == 0.1
    assert [x.name for x in md.modelVariables if x.causality == "input"] == ["u", "w"]
    assert v["u"].unit == "N.m"
    assert "q2_3" in v and "qdot2_3" in v and "theta2" not in v  # the S² link has no angle


def signal(name, k):
    """The input of segment k: a deterministic, varied sequence."""
    return round(0.2 * math.sin(1.3 * k + 0.4) + 0.05 * k * (-1) ** k, 6)


def input_table(name):
    n = int(round(STOP / SEGMENT))
    rows = []
    for k in range(n):
        rows.append((k * SEGMENT, signal(name, k)))
        rows.append(((k + 1) * SEGMENT, signal(name, k)))
    return np.array(rows, dtype=[("time", np.float64), (name, np.float64)])


def reference(cli, model, params, start, name, integrator, columns):
    """`furuta simulate`, one run per constant input segment, each from the last row of the
    previous one (the CSV's numbers round-trip exactly)."""
    q = [start[c] for c in columns if c.startswith("q") and not c.startswith("qdot")]
    qd = [start[c] for c in columns if c.startswith("qdot")]
    steps = int(round(SEGMENT / DT))
    every = int(round(INTERVAL / DT))
    p = ",".join(f"{k}={v!r}" for k, v in params.items())
    rows = []
    for k in range(int(round(STOP / SEGMENT))):
        r = cli(["simulate", model, "--q0", ",".join(map(repr, q)), "--qdot0",
                 ",".join(map(repr, qd)), "--u", repr(signal(name, k)), "--params", p, "--dt",
                 repr(DT), "--steps", str(steps), "--every", str(every), "--integrator",
                 integrator])
        assert r.returncode == 0, r.stderr
        lines = r.stdout.splitlines()
        header = lines[0].split(",")
        n = header.index("energy")  # t, q, qdot, energy, then the applied inputs
        assert header[1:n] == columns
        data = np.array([[float(x) for x in line.split(",")[:n + 1]] for line in lines[1:]])
        data[:, 0] += k * SEGMENT
        rows.append(data if k == 0 else data[1:])
        last = data[-1]
        q = [float(x) for x in last[1:1 + len(q)]]
        qd = [float(x) for x in last[1 + len(q):1 + 2 * len(q)]]
    return np.vstack(rows)


@pytest.mark.parametrize("integrator", ["lgvi", "rk4"])
@pytest.mark.parametrize("model", sorted(RUNS))
def test_fmpy_agrees_with_simulate(cli, tmp_path, model, integrator):
    params, start, name = RUNS[model]
    fmu = build(cli, tmp_path, model, "--integrator", integrator, "--dt", repr(DT))
    md = fmpy.read_model_description(fmu)
    columns = [v.name for v in md.modelVariables
               if v.causality == "output" and v.name.startswith("q")]
    result = fmpy.simulate_fmu(
        fmu, start_time=0.0, stop_time=STOP, output_interval=INTERVAL, input=input_table(name),
        start_values={**params, **start}, output=columns + ["energy", "constraint_error"],
        fmi_type="CoSimulation")
    ref = reference(cli, model, params, start, name, integrator, columns)
    assert len(result) == len(ref) == int(round(STOP / INTERVAL)) + 1
    assert np.allclose(result["time"], ref[:, 0], rtol=0, atol=1e-12)
    got = np.column_stack([result[c] for c in columns + ["energy"]])
    worst = np.max(np.abs(got - ref[:, 1:]))
    assert worst <= 1e-9, f"{model} {integrator}: largest difference {worst:.3e}"
    # The run moved (the comparison is not of two resting states) and stayed on the manifold.
    assert np.ptp(result["q1_1"]) > 0.1
    assert np.max(result["constraint_error"]) < 1e-12


def fmu_slave(path, logger=None):
    md = fmpy.read_model_description(path)
    unzipped = fmpy.extract(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="test")
    callbacks = None
    if logger is not None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    slave.instantiate(callbacks=callbacks)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return slave, refs, md


def test_fmu_state_round_trip_is_bit_for_bit(cli, tmp_path):
    for integrator in ["lgvi", "rk4"]:
        fmu = build(cli, tmp_path, "conventional", "--integrator", integrator)
        slave, refs, md = fmu_slave(fmu)
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([refs["q2_1"], refs["q2_2"], refs["qdot2_1"], refs["qdot2_2"]],
                      [0.6, 0.8, -1.6, 1.2])
        slave.exitInitializationMode()

        def run(t0, n):
            rows = []
            for k in range(n):
                slave.setReal([refs["u"]], [0.1 * math.sin(t0 + 0.05 * k)])
                slave.doStep(t0 + 0.05 * k, 0.05)
                rows.append(slave.getReal(outs))
            return np.array(rows)

        run(0.0, 10)
        state = slave.getFMUstate()
        serialized = slave.serializeFMUstate(state)
        first = run(0.5, 20)
        slave.setFMUstate(state)
        again = run(0.5, 20)
        assert np.array_equal(first, again)
        # Through the serialized bytes, after a reset, too.
        slave.reset()
        restored = slave.deSerializeFMUstate(serialized)
        slave.setFMUstate(restored)
        assert np.array_equal(run(0.5, 20), first)
        slave.freeFMUstate(state)
        slave.freeFMUstate(restored)
        slave.terminate()
        slave.freeInstance()


def expect_error(call, *args):
    with pytest.raises(FMICallException) as e:
        call(*args)
    assert e.value.status == FMI2_ERROR


def test_bad_calls_return_errors_and_the_process_survives(cli, tmp_path):
    fmu = build(cli, tmp_path, "conventional")
    messages = []

    def logger(env, name, status, category, message):
        messages.append((status, message.decode()))

    slave, refs, md = fmu_slave(fmu, logger)
    n = len(md.modelVariables)

    def logged(text):
        assert any(s == FMI2_ERROR and text in m for s, m in messages), (text, messages)

    slave.setupExperiment(startTime=0.0)
    expect_error(slave.doStep, 0.0, 0.01)  # before initialisation
    logged("not allowed while the instance is instantiated")
    expect_error(slave.setReal, [refs["m1"]], [-1.0])  # a mass out of its kind's range
    logged("m1 = -1 is not a valid mass")
    expect_error(slave.setReal, [refs["L1"]], [0.0])
    expect_error(slave.setReal, [n + 5], [1.0])  # a wrong value reference
    logged(f"no variable has value reference {n + 5}")
    expect_error(slave.setReal, [refs["energy"]], [1.0])  # a calculated output
    slave.enterInitializationMode()
    expect_error(slave.setReal, [refs["u"]], [math.nan])  # a non-finite input
    logged("not a finite number")
    expect_error(slave.setReal, [refs["u"]], [math.inf])
    expect_error(slave.getReal, [n])
    slave.setReal([refs["q2_2"]], [5.0])  # far off the circle: refused at the exit
    expect_error(slave.exitInitializationMode)
    logged("has length")
    slave.setReal([refs["q2_2"]], [-1.0])
    slave.exitInitializationMode()
    expect_error(slave.setReal, [refs["q1_1"]], [1.0])  # a start value after initialisation
    expect_error(slave.doStep, 0.0, -0.01)  # a negative step
    logged("not negative")
    expect_error(slave.doStep, 0.0, math.nan)
    expect_error(slave.doStep, 0.3, 0.01)  # from another time
    expect_error(slave.getInteger, [0])
    expect_error(slave.setBoolean, [0], [True])

    # NULL pointers, straight through the C functions.
    dll, c = slave.dll, slave.component
    assert dll.fmi2GetReal(c, None, 1, None) == FMI2_ERROR
    assert dll.fmi2SetReal(c, None, 2, None) == FMI2_ERROR
    logged("vr is NULL")
    assert dll.fmi2GetFMUstate(c, None) == FMI2_ERROR
    assert dll.fmi2SetFMUstate(c, None) == FMI2_ERROR
    assert dll.fmi2DoStep(None, ctypes.c_double(0.0), ctypes.c_double(0.01), 1) == FMI2_ERROR
    bogus = ctypes.c_void_p(12345)
    assert dll.fmi2DoStep(bogus, ctypes.c_double(0.0), ctypes.c_double(0.01), 1) == FMI2_ERROR
    dll.fmi2FreeInstance(bogus)  # not an instance: ignored
    assert dll.fmi2DeSerializeFMUstate(c, b"not a state", 11, ctypes.byref(ctypes.c_void_p())) \
        == FMI2_ERROR
    resources = pathlib.Path(slave.unzipDirectory, "resources").as_uri().encode()
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    assert not dll.fmi2Instantiate(b"x", 1, b"{wrong-guid}", resources, ctypes.byref(callbacks),
                                   0, 0)
    logged("is not this FMU's")
    assert not dll.fmi2Instantiate(b"x", 0, md.guid.encode(), resources, ctypes.byref(callbacks),
                                   0, 0)
    logged("co-simulation only")
    assert not dll.fmi2Instantiate(b"x", 1, md.guid.encode(), b"file:///nonexistent",
                                   ctypes.byref(callbacks), 0, 0)
    logged("reading /nonexistent/furuta.txt")

    # The refused calls changed nothing: the instance still steps, from the hanging state.
    slave.doStep(0.0, 0.01)
    q = slave.getReal([refs["q2_1"], refs["q2_2"], refs["constraint_error"]])
    assert q[1] == pytest.approx(-1.0) and q[2] < 1e-14
    # fmi2Reset: the defaults and the description's start values again.
    slave.setReal([refs["m2"], refs["u"]], [0.3, 0.2])
    slave.reset()
    expect_error(slave.getReal, [refs["m2"]])  # instantiated: nothing to read yet
    slave.enterInitializationMode()
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    names = ["m2", "u", "q1_1", "q1_2", "q2_1", "q2_2", "qdot2_2"]
    assert slave.getReal([refs[k] for k in names]) == [start[k] for k in names]
    slave.exitInitializationMode()
    slave.terminate()
    slave.freeInstance()


def test_fmu_size(cli, tmp_path, model_file):
    """An FMU is at most 5 MB (one library holds every shipped model and the interpreter)."""
    for model in ["lab", model_file]:
        size = os.path.getsize(build(cli, tmp_path, model))
        assert size <= 5 * 1024 * 1024, (model, size)


def test_the_fmpy_example_runs(cli):
    """python/examples/fmu_fmpy.py: open loop, then furuta's LQR balancing the FMU."""
    import subprocess
    import sys

    from conftest import ROOT, _find_cli

    env = {**os.environ, "FURUTA_BIN": _find_cli()}
    r = subprocess.run([sys.executable, str(ROOT / "python" / "examples" / "fmu_fmpy.py")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "problems found by fmpy.validate_fmu: none" in r.stdout
    assert "degrees from upright" in r.stdout


def test_command_line_mistakes_exit_2_with_one_line(cli, tmp_path):
    import subprocess

    from conftest import _find_cli

    out = str(tmp_path / "x.fmu")
    for args, text in [
        (["fmu", "furutta", "--out", out], "unknown model 'furutta'"),
        (["fmu", "conventional", "--out", out, "--dt", "-1"], "--dt -1"),
        (["fmu", "conventional", "--out", out, "--q0", "1,0,0"], "--q0"),
        (["fmu", "conventional", "--out", out, "--q0", "3,0,0,-1"], "has length"),
        (["fmu", "conventional", "--out", out, "--integrator", "dopri"], "dopri"),
    ]:
        r = cli(args)
        assert r.returncode == 2 and text in r.stderr and r.stderr.count("\n") == 1, (args, r)
    env = {**os.environ, "FURUTA_FMU_LIB": str(tmp_path / "nowhere.so")}
    r = subprocess.run([_find_cli(), "fmu", "conventional", "--out", out], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 2 and "nowhere.so: no such file" in r.stderr
    assert not os.path.exists(out)
