"""Shared fixtures: example-robot-data URDFs and small system files written on the fly."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ERD = "package://example-robot-data/robots"


def pytest_configure(config):
    """The C++ builds of the harness (minutes each on a cold cache) report past pytest's
    capture, on the terminal or CI log (an xdist worker's stderr is the session's), so a
    first run does not show only dots while they compile; ``mac simulate`` run by a test
    starts no detached background build."""
    from mac.harness import cppbuild

    os.environ.setdefault("MAC_BACKGROUND_BUILD", "0")
    capman = config.pluginmanager.getplugin("capturemanager")
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")

    def report(message: str) -> None:
        with capman.global_and_fixture_disabled():
            sys.stderr.write(f"\n{'[' + worker + '] ' if worker else ''}{message}\n")
            sys.stderr.flush()

    if capman is not None:
        cppbuild.REPORTER[0] = report


def pytest_collection_modifyitems(config, items):
    """The slow tier by tests/tiers.py, beside the ``@pytest.mark.slow`` marks in place."""
    from tiers import is_slow

    for item in items:
        # the test's name is exported in PYTEST_CURRENT_TEST: past Linux's 128 KiB per string
        # every exec of the test fails with E2BIG (a long string parameter needs an id=)
        if len(item.nodeid) > 4096:
            raise pytest.UsageError(f"{item.nodeid[:200]}...: a test name of {len(item.nodeid)} "
                                    "characters; give its long parameter an id")
        if is_slow(item.nodeid):
            item.add_marker(pytest.mark.slow)


def no_lq(system):
    """`system` with the LQ loop off."""
    import dataclasses
    return dataclasses.replace(system, controller=dataclasses.replace(system.controller, lq=None))


def with_options(system, **options):
    """`system` with its formulation's options replaced (``null_damping=7.0``, ...)."""
    import dataclasses
    opts = dataclasses.replace(system.controller.options, **options)
    return dataclasses.replace(system, controller=dataclasses.replace(system.controller, options=opts))


def write_system(tmp_path: Path, doc: dict, name: str = "system.yaml") -> Path:
    """Write `doc` as a YAML system file in `tmp_path` and return its path."""
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


@pytest.fixture(scope="session")
def example_controller(tmp_path_factory):
    """example_controller(name) -> a Controller of examples/<name>.yaml exactly as
    ``mac.compile(mac.load_system(...), out)`` returns it, on a work struct of its own
    (``mac.load``: fresh state, as a new compile gives).  The folder is compiled once per test
    process and then only read, so the tests that just drive an unchanged example's controller
    do not each compile it again; a test that edits a controller's folder or compiles a
    changed system compiles its own."""
    import mac

    folders: dict = {}

    def get(name: str):
        if name not in folders:
            import time

            from mac.harness import cppbuild

            out = tmp_path_factory.mktemp(f"example-{name}") / "out"
            t0 = time.monotonic()
            mac.compile(mac.load_system(EXAMPLES / f"{name}.yaml"), out, log=lambda m: None)
            if time.monotonic() - t0 > 5:  # a fixture of seconds says so, as a build does
                cppbuild.REPORTER[0](f"example_controller: compiled examples/{name}.yaml in "
                                     f"{time.monotonic() - t0:.0f} s (once per test process)")
            folders[name] = out
        return mac.load(folders[name])
    return get


@pytest.fixture
def system_file(tmp_path):
    return lambda doc, name="system.yaml": write_system(tmp_path, doc, name)


def damped_solve(A, rhs, cond, eps):
    """The runtime's damped least squares A' (A A' + l^2 I)^-1 rhs, written out independently:
    l^2 = 1e-4 tr(A A') / n (1 - (c / eps)^2) for a conditioning estimate c < eps (docs/firmware.md, "Singularities")."""
    AAt = A @ A.T
    n = len(AAt)
    return A.T @ np.linalg.solve(AAt + 1e-4 * np.trace(AAt) / n * (1 - (max(cond, 0) / eps) ** 2) * np.eye(n), rhs)


@pytest.fixture
def rng(request):
    """A generator seeded from the test's node id (crc32), so the sampled states of a test do
    not depend on which other tests ran before it, or in which order, and are the same on
    every run and platform."""
    import zlib

    return np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))


def riccati_gain(zeta, omega_n, q, r, horizon, times, h=1e-2):
    """The finite-horizon LQ gain K(t) = r^-1 b' P(t) of one 2nd-order channel (A = [[0, 1],
    [-wn^2, -2 zeta wn]], b = [0, 1]', Q = q I, R = r, P(T) = 0) at `times`, computed
    independently of mac.design's ODE integration: the Hamiltonian system [x; l]' = H [x; l]
    with l = P x is linear, so P is propagated backward exactly, step by step,
    [X; Y] = expm(-H dt) [I; P(t)], P(t - dt) = Y X^-1 (steps dt <= `h` keep X well
    conditioned)."""
    from scipy.linalg import expm

    A = np.array([[0.0, 1.0], [-omega_n ** 2, -2 * zeta * omega_n]])
    b = np.array([[0.0], [1.0]])
    H = np.block([[A, -b @ b.T / r], [-q * np.eye(2), -A.T]])
    P, t, out, E = np.zeros((2, 2)), float(horizon), {}, {}
    for tk in sorted(set(float(x) for x in times), reverse=True):
        if t > tk:
            n = int(np.ceil((t - tk) / h - 1e-9))
            dt = (t - tk) / n
            key = round(dt, 14)   # equal intervals of a uniform grid share one matrix exponential
            if key not in E:
                E[key] = expm(-H * dt)
            for _ in range(n):
                X = E[key] @ np.vstack([np.eye(2), P])
                P = np.linalg.solve(X[:2].T, X[2:].T).T   # Y X^-1
            t = tk
        out[tk] = (b.T @ P).ravel() / r
    return np.array([out[float(x)] for x in times])


def riccati_gain_chain(A, q, r, horizon, times, h=1e-2):
    """`riccati_gain` for a channel of any order n = len(A): the finite-horizon LQ gain
    K(t) = r^-1 b' P(t) with b = e_n, Q = q I_n, R = r, P(T) = 0 at `times`, by the same exact
    backward propagation of the (linear) Hamiltonian system, [X; Y] = expm(-H dt) [I; P(t)],
    P(t - dt) = Y X^-1, steps dt <= `h`; independent of mac.design's ODE integration."""
    from scipy.linalg import expm

    A = np.asarray(A, float)
    n = len(A)
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    H = np.block([[A, -b @ b.T / r], [-q * np.eye(n), -A.T]])
    P, t, out, E = np.zeros((n, n)), float(horizon), {}, {}
    for tk in sorted(set(float(x) for x in times), reverse=True):
        if t > tk:
            m = int(np.ceil((t - tk) / h - 1e-9))
            dt = (t - tk) / m
            key = round(dt, 14)
            if key not in E:
                E[key] = expm(-H * dt)
            for _ in range(m):
                X = E[key] @ np.vstack([np.eye(n), P])
                P = np.linalg.solve(X[:n].T, X[n:].T).T   # Y X^-1
                P = 0.5 * (P + P.T)
            t = tk
        out[tk] = (b.T @ P).ravel() / r
    return np.array([out[float(x)] for x in times])
