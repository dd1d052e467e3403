"""Shared fixtures: the `furuta` command line (the Rust API's answers) and random states."""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "benchmarks"))


def _target_dir():
    """Cargo's target directory (CARGO_TARGET_DIR or a configured one count), or ROOT/target
    where cargo is not at hand."""
    cargo = shutil.which("cargo")
    if cargo:
        try:
            out = subprocess.run(
                [cargo, "metadata", "--format-version", "1", "--no-deps"],
                cwd=ROOT, capture_output=True, text=True, timeout=60, check=True,
            )
            return pathlib.Path(json.loads(out.stdout)["target_directory"])
        except (subprocess.SubprocessError, OSError, ValueError, KeyError):
            pass
    return ROOT / "target"


def _find_cli():
    env = os.environ.get("FURUTA_BIN")
    if env:
        return env
    target = _target_dir()
    for profile in ("release", "debug"):
        p = target / profile / "furuta"
        if p.exists():
            return str(p)
    return shutil.which("furuta")


@pytest.fixture(scope="session")
def cli():
    """Runs the `furuta` binary: `cli(args, stdin) -> CompletedProcess`.

    CI builds it with `cargo test --workspace` before the Python tests and points FURUTA_BIN
    at it; elsewhere it is looked for in cargo's target directory (CARGO_TARGET_DIR counts).
    """
    path = _find_cli()
    if path is None:
        pytest.fail("the furuta command line is needed (build it with cargo build --bin furuta, or set FURUTA_BIN)")

    def run(args, stdin=""):
        return subprocess.run([path, *args], input=stdin, capture_output=True, text=True, timeout=300)

    return run


def eval_lines(cli, name, q, qd, u, params=None):
    """The command line's answers (`furuta eval`) to each row: (qddot, energy) or error text."""
    lines = []
    for i in range(len(q)):
        obj = {"q": list(map(float, q[i])), "qdot": list(map(float, qd[i]))}
        if u is not None:
            obj["u"] = list(map(float, u[i]))
        if params:
            obj["params"] = params
        lines.append(json.dumps(obj))
    out = cli(["eval", name], "\n".join(lines) + "\n")
    return [json.loads(line) for line in out.stdout.splitlines()]


def random_states(manifolds, n, rng, speed=2.0):
    """`n` random states on the tangent bundle of a chain with these manifolds ("S1"/"S2")."""
    qs, qds = [], []
    for m in manifolds:
        k = 2 if m == "S1" else 3
        q = rng.normal(size=(n, k))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        v = rng.normal(size=(n, k)) * speed
        v -= np.sum(v * q, axis=1, keepdims=True) * q
        qs.append(q)
        qds.append(v)
    return np.hstack(qs), np.hstack(qds)


def tangent_directions(manifolds, q, rng):
    """Random directions tangent to the configuration `q` (one row), per link."""
    out = []
    i = 0
    for m in manifolds:
        k = 2 if m == "S1" else 3
        qi = q[i : i + k]
        d = rng.normal(size=k)
        d -= d.dot(qi) * qi
        out.append(d)
        i += k
    return np.concatenate(out)
