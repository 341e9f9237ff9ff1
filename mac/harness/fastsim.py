"""Closed loops at compiled speed: :func:`simulate_fast`, the loop of
:func:`mac.harness.simulate.simulate` (RK4, zero-order hold or the controller at every stage,
the records) in C++ on Pinocchio's headers, one call per run.

The C++ (``csrc/fastsim/mac_fastsim.cpp``) does not depend on the controller: it is built
once on the ``pin`` wheel's headers (:func:`mac.harness.cppbuild.reference_command`'s flags) and
cached in ``$XDG_CACHE_HOME/mac/fastsim-<hash>/`` like the reference; the controller's C
(``OUTDIR/c``) is compiled into a library of its own (cached in ``OUTDIR/lib``) and the loop
calls its ``<name>_init`` / ``<name>_step_x`` through function pointers.  The plant's
Pinocchio models are handed over per run joint by joint as the Python plant
(:func:`mac.harness.plants.make_plant`) has built them, so ``perturbation`` and ``params``
apply unchanged and the plant stays Pinocchio's (``aba``), independent of the controller's
model.  The reference is sampled in Python at every time the loop reads it (vectorized for
:class:`mac.design.QuinticMove`, :class:`mac.design.RestToRest`,
:class:`mac.planning.PlannedMove` and :class:`mac.planning.TabulatedReference`), once per
:class:`CompiledLoop`.

The free arms' forward dynamics and tool kinematics are by default Pinocchio's templates
evaluated on ``casadi::SX`` and written out as C (:func:`dynamics_library`,
``csrc/fastsim/mac_plantgen.cpp``): the same algorithm, unrolled for the arm (on the UR5 about
1,900 instructions an ``aba`` against 11,000 through the templates, callgrind);
``dynamics="pinocchio"`` calls the templates.  The rigid and flexible closed chains' constrained
accelerations are by default a generated step too: ``mac_plantgen`` writes the terms of the
KKT system of ``pinocchio::constraintDynamics`` (crba, nonLinearEffects, the grasps'
constraint Jacobian and drift, on the chain's inertias as inputs) and the loop solves it by
Pinocchio's sparse ``cholesky::decompose`` of M and a Cholesky factor of the Schur complement
(:func:`chain_step` in NumPy; :func:`chain_acceleration` calls the loop's);
``constraintDynamics`` runs for the object on a surface and a planar chain
(:func:`_generated_step`), where a factor is not positive definite, and with
``dynamics="pinocchio"``.

Done: free arms (one or several), rigid torque-driven, DC motors (voltage input, L > 0 or
L = 0), flexible joints; the rigid closed chain (:class:`mac.harness.plants.ClosedChainPlant`:
its one Pinocchio model of the arms and the object's free flyer, its CONTACT_6D constraint
models, Baumgarte gains and proximal settings handed over, ``pinocchio::constraintDynamics``
and ``pinocchio::integrate`` in C++, the drift and internal-wrench records computed in C++ as
the plant's methods do); the flexible closed chain
(:class:`mac.harness.plants.FlexibleClosedChainPlant`: the same with the springs' torques, the
rotors' states and arm 0's internal wrench among the outputs, its rate by the plant's central
differences); the arms touching planes (:class:`mac.harness.plants.ContactPlant`: its planes,
fixed or held by another arm's tip, a fixed plane's face contact (its tilt stiffnesses and
moment rows), the task frame and its wrist sensors handed over as numbers, the penalty force,
the face's moment, J' f and the sensors' wrench, which the controller reads as meas, and the
pose in the task frame computed in C++ on Pinocchio's kinematics as the plant's methods do;
without the sensors' noise); the object on a surface
(:class:`mac.harness.plants.SurfacePlant`: the closed chain's grasps beside the surface's row in
the KKT system solved in least squares as :meth:`SurfacePlant.solve` does, the surface's
kinematics CasADi's C of the plant's own function (:func:`_surface_library`), the normal force
the controller reads as meas under the acting torque as simulate's loop reads it).  Every plant:
the readings of ``simulate.measurement`` (:func:`mac.harness.loop.readings`: its model read
by :func:`mac.harness.loop.reading_model`, the noise drawn ahead in NumPy from its seed by
:func:`mac.harness.loop.reading_noise`, the same numbers as the Python loop's, quantized and
delayed in C++).  A direct law's persistent state (``SimResult.state``) is recorded.  Not
done: float controllers, the squeezed box (:class:`mac.harness.plants.BoxPlant`), hinge
grasps and the sensors' noise: :func:`simulate_fast` runs :func:`simulate` for them
(``fallback`` says why).
"""
from __future__ import annotations

import argparse
import ctypes
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import casadi
import numpy as np
import pinocchio as pin
from numpy.polynomial import polynomial

from ..build import CFLAGS, MissingTool, compiler_command, run_compiler
from ..design import QuinticMove, RestToRest
from ..planning import PlannedMove, TabulatedReference
from ..files import CSRC
from ..errors import MissingPrerequisite
from ..laws import actuation, law_of
from ..model import force_layout, output_layout
from ..schema import FORCE_AXES, MOMENT_AXES
from .cppbuild import (REPORTER, _compiler_key, cache_root, cached_build, cached_path, reference_command,
                       run_reported)
from .plants import (FRICTION_EPS, MOTOR_FIELDS, ClosedChainPlant, ContactPlant, FlexibleClosedChainPlant,
                     FlexiblePlant, MotorPlant, Plant, SurfacePlant, apply_params, friction_params, make_plant,
                     motor_params, stiffness_params)
from .loop import (SimResult, _revolute, follower_layout, leader_rows, output_names, reading_model, reading_noise,
                   sensor_reading_noise, simulate, surface_layout, tick_schedule, wrap_angles)

_CHAINS = (ClosedChainPlant, FlexibleClosedChainPlant, SurfacePlant)

__all__ = ["FASTSIM_SOURCE", "PLANTGEN_SOURCE", "CompiledLoop", "build_in_background", "chain_acceleration",
           "chain_step", "choose_loop", "dynamics_library", "fallback_reason", "fastsim_library", "plantgen_program",
           "programs_built", "simulate_fast"]

FASTSIM_SOURCE = CSRC / "fastsim" / "mac_fastsim.cpp"
PLANTGEN_SOURCE = CSRC / "fastsim" / "mac_plantgen.cpp"
PLANT_MODEL_HEADER = CSRC / "fastsim" / "plant_model.hpp"
_JOINT_CODES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2, "JointModelRevoluteUnaligned": 3,
                "JointModelRUBX": 4, "JointModelRUBY": 5, "JointModelRUBZ": 6,
                "JointModelRevoluteUnboundedUnaligned": 7, "JointModelPX": 8, "JointModelPY": 9,
                "JointModelPZ": 10, "JointModelPrismaticUnaligned": 11, "JointModelFreeFlyer": 12}
_LOADED: dict[str, ctypes.CDLL] = {}
_BUILT: dict[str, Path] = {}


def _fastsim_build() -> tuple:
    """cached_build's arguments for the compiled loop's library."""
    cmd = reference_command() + ["-fPIC", "-shared", "-fvisibility=hidden", "-Wl,-Bsymbolic"]
    return "fastsim", "mac_fastsim.so", [FASTSIM_SOURCE, PLANT_MODEL_HEADER], cmd, ()


def _plantgen_build() -> tuple:
    """cached_build's arguments for mac_plantgen (Raises RuntimeError: no casadi headers)."""
    lib = Path(casadi.__file__).parent
    if not (lib / "include" / "casadi" / "casadi.hpp").is_file():
        raise RuntimeError(f"the casadi wheel has no C++ headers ({lib / 'include'}): no generated plant dynamics")
    cmd = reference_command() + [f"-I{lib / 'include'}"]
    return ("plantgen", "mac_plantgen", [PLANTGEN_SOURCE, PLANT_MODEL_HEADER], cmd,
            (f"-L{lib}", "-lcasadi", f"-Wl,-rpath,{lib}"))


def fastsim_library(*, note=None) -> Path:
    """The compiled loop, built on first use (a few minutes, reported on stderr) and cached;
    ``$MAC_FASTSIM`` names a prebuilt one."""
    if os.environ.get("MAC_FASTSIM"):
        return Path(os.environ["MAC_FASTSIM"])
    if "library" not in _BUILT:
        kind, filename, sources, cmd, link = _fastsim_build()
        _BUILT["library"] = cached_build(kind, filename, sources, cmd, link, note=note,
                                         label="the compiled closed loop")
    return _BUILT["library"]


def _build_programs(dynamics: str, note=None) -> Path:
    """fastsim_library(), with mac_plantgen compiled beside it on first use when the loop will
    need it (two C++ builds of minutes each, on two cores at once); returns the loop's library."""
    pending = None
    if dynamics == "generated" and "plantgen" not in _BUILT and not os.environ.get("MAC_PLANTGEN"):
        def build():
            try:
                plantgen_program(note=note)
            except Exception:  # said again, and handled, where the loop asks for it
                pass
        pending = threading.Thread(target=build, daemon=True)
        pending.start()
    try:
        return fastsim_library(note=note)
    finally:
        if pending is not None:
            pending.join()


def plantgen_program(*, note=None) -> Path:
    """``mac_plantgen`` (``csrc/fastsim/mac_plantgen.cpp``): Pinocchio's aba evaluated on
    ``casadi::SX`` and written out as C by CasADi's code generator, built on first use (a few
    minutes, on the ``pin`` and ``casadi`` wheels' headers, linked to the ``casadi`` wheel's
    ``libcasadi``) and cached; ``$MAC_PLANTGEN`` names a prebuilt one."""
    if os.environ.get("MAC_PLANTGEN"):
        return Path(os.environ["MAC_PLANTGEN"])
    if "plantgen" not in _BUILT:
        kind, filename, sources, cmd, link = _plantgen_build()
        _BUILT["plantgen"] = cached_build(kind, filename, sources, cmd, link, note=note,
                                          label="the plant-dynamics generator")
    return _BUILT["plantgen"]


def programs_built() -> bool:
    """Whether the compiled loop's C++ programs (its library and the plant-dynamics generator)
    are built, without building them.

    Raises
    ------
    mac.errors.MissingPrerequisite
        They cannot be built here (Eigen's headers, a C++ compiler); the message says how to
        install what is missing.
    """
    builds = []
    if not os.environ.get("MAC_FASTSIM"):
        builds.append(_fastsim_build())
    if not os.environ.get("MAC_PLANTGEN"):
        try:
            builds.append(_plantgen_build())
        except RuntimeError:  # no casadi headers: the loop runs Pinocchio's templates
            pass
    return all(cached_path(k, f, s, c, l).is_file() for k, f, s, c, l in builds)


def build_in_background() -> tuple[bool, Path]:
    """Start building the compiled loop's programs in a detached, niced process
    (``python -m mac.harness.fastsim --build``) unless one already is; returns (whether this
    call started it, the build's log)."""
    root = cache_root()
    root.mkdir(parents=True, exist_ok=True)
    log = root / "build.log"
    with open(root / "background.lock", "w") as f:
        try:  # the builder holds this lock while it runs
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False, log
    with open(log, "a") as out:
        subprocess.Popen([sys.executable, "-m", "mac.harness.fastsim", "--build"], stdin=subprocess.DEVNULL,
                         stdout=out, stderr=subprocess.STDOUT, start_new_session=True, close_fds=True)
    return True, log


def choose_loop(loop: str = "auto") -> tuple[bool, str | None]:
    """Which closed loop a one-off run (``mac simulate``, ``mac report``) takes: (True, None)
    for the compiled one, else (False, why not).  ``auto`` takes the compiled loop once its
    C++ programs are built and otherwise the Python loop (seconds, not the build's minutes),
    starting the build in the background for the next runs; ``compiled`` builds them now
    (reported on stderr); ``python`` never.

    Raises
    ------
    mac.errors.MissingPrerequisite
        ``compiled`` where they cannot be built (the message has the install line).
    """
    if loop == "python":
        return False, "--loop python"
    try:
        built = programs_built()
    except MissingPrerequisite as exc:
        if loop == "compiled":
            raise
        return False, f"the compiled loop cannot be built here: {exc}"
    if built or loop == "compiled":
        return True, None
    if os.environ.get("MAC_BACKGROUND_BUILD", "1") == "0":
        return False, "the compiled loop is not built yet: --loop compiled builds it, a few minutes once"
    started, log = build_in_background()
    return False, (f"the compiled loop is {'now ' if started else ''}being built in the background for the "
                   f"next runs, a few minutes once; log {log}")


def _main(argv=None) -> int:
    """``python -m mac.harness.fastsim --build``: build the compiled loop's programs (what
    :func:`build_in_background` runs), at low priority, holding ``background.lock``."""
    ap = argparse.ArgumentParser(prog="python -m mac.harness.fastsim", description=_main.__doc__.splitlines()[0])
    ap.add_argument("--build", action="store_true", help="build the compiled loop's C++ programs")
    if not ap.parse_args(argv).build:
        ap.print_help()
        return 0
    os.nice(10)  # a background build should not slow the user's foreground work
    root = cache_root()
    root.mkdir(parents=True, exist_ok=True)
    with open(root / "background.lock", "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print("mac: another background build is running", flush=True)
            return 0
        t0 = time.monotonic()
        print(f"mac: {time.strftime('%Y-%m-%d %H:%M:%S')} building the compiled loop (pid {os.getpid()})", flush=True)
        _build_programs("generated")
        print(f"mac: the compiled loop is built ({time.monotonic() - t0:.0f} s)", flush=True)
    return 0


def dynamics_library(plant, system, *, note=None) -> Path | None:
    """The plant's dynamics as C, by ``mac_plantgen``: for free arms Pinocchio's aba and tool
    kinematics per arm on this plant's joint structure (placements, axes, armature, gravity;
    the links' inertias are inputs, those of their dynamic parameters that are zero here
    constant zeros); for a rigid or flexible closed chain the terms of the KKT system of its
    ``constraintDynamics`` (crba, nonLinearEffects, the grasps' constraint Jacobian, their
    drift and velocity errors and relative placements, on the chain's model with its links'
    and the object's inertias as inputs), which the loop solves (``Chain::generated_accel``).
    Compiled with ``-O3 -march=native`` and cached per structure and zero pattern in
    ``cache_root()/plant-<hash>/``, so every sample of a campaign shares it (the campaign's
    draws scale each nonzero parameter and keep each zero); the key covers ``mac_plantgen``'s
    build (its source) and the layout of the functions the loop calls.  None for the object on
    a surface and a planar chain (:func:`_generated_step`: constraintDynamics runs them)."""
    chain = type(plant) in _CHAINS
    if chain and not _generated_step(plant):
        return None
    gen = plantgen_program(note=note)
    # the layout of the generated functions (mac_fastsim.cpp's calls): a change of it is a new key
    h = hashlib.sha256(b"chain 1: M, nle, J, drift, verr, c1Mc2\0" if chain else
                       b"aba and tool 3: structure, zero flags of the dynamic parameters\0")
    h.update(_plant_config(plant, system, inertias=False).tobytes())
    h.update(gen.parent.name.encode())
    key = h.hexdigest()[:16]
    if key in _BUILT:
        return _BUILT[key]
    folder = cache_root() / f"plant-{key}"
    stem = "chain" if chain else "aba"
    out = folder / f"{stem}.so"
    if not out.is_file():
        say = note or REPORTER[0]
        folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=folder))
        t0 = time.monotonic()
        what = (f"building the plant's dynamics ({', '.join(a.name for a in system.arms)}: Pinocchio's "
                + ("constrained-dynamics terms as C)" if chain else "aba as C)"))
        say(f"mac: {what}: once per {'chain' if chain else 'arm'} structure; cached in {folder}")
        try:
            (tmp / "cfg.bin").write_bytes(_plant_config(plant, system).tobytes())
            r = subprocess.run([str(gen), "cfg.bin", f"{stem}.c", "mac_plant"], cwd=tmp, capture_output=True,
                               text=True)
            if r.returncode != 0:
                raise RuntimeError((r.stderr or r.stdout).strip()[-1500:])
            cmd = [*compiler_command(), "-O3", "-march=native", "-fPIC", "-shared", "-o", f"{stem}.so", f"{stem}.c",
                   "-lm"]
            r = run_reported(cmd, what, cwd=tmp, note=note)
            if r.returncode != 0:
                run_compiler(cmd, tmp)  # again, for its BuildError (command, folder, stderr)
            (_check_chain if chain else _check_generated)(tmp / f"{stem}.so", plant)
            os.replace(tmp / f"{stem}.c", folder / f"{stem}.c")  # kept beside it, to read
            os.replace(tmp / f"{stem}.so", out)
            say(f"mac: built the plant's dynamics in {time.monotonic() - t0:.0f} s")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    _BUILT[key] = out
    return out


def _generated_step(plant) -> bool:
    """Whether a closed chain's constrained accelerations take the generated step: the rigid
    and flexible chains in space.  Not the object on a surface (its least-squares KKT system)
    nor a planar chain: its 6-D grasps repeat the object's three out-of-plane rows, so their
    Schur complement is singular, and constraintDynamics' proximal iterations take them."""
    return type(plant) in (ClosedChainPlant, FlexibleClosedChainPlant) and not plant.planar


def _dynamic_params(model) -> np.ndarray:
    """The plant's inertias as the generated dynamics take them: Pinocchio's 10 dynamic
    parameters of every body, in joint order ((10 (njoints - 1),))."""
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def _casadi_call(fn, ins, sizes) -> list[np.ndarray]:
    """A function of mac_plantgen's C (CasADi's calling convention, no work) on the float64
    arrays `ins`; its outputs of `sizes` reals each."""
    P = ctypes.POINTER(ctypes.c_double)
    ins = [np.ascontiguousarray(x, float) for x in ins]  # held until the call returns
    outs = [np.zeros(n) for n in sizes]
    fn((P * len(ins))(*[x.ctypes.data_as(P) for x in ins]),
       (P * len(outs))(*[o.ctypes.data_as(P) for o in outs]), None, None, 0)
    return outs


def chain_terms(lib: Path, plant, x: np.ndarray, v: np.ndarray) -> dict:
    """The generated chain step's terms at (x, v) on `plant`'s inertias: M (nv, nv), nle (nv),
    J (m, nv), drift, verr (m) and c1Mc2 (a pin.SE3 per grasp), as the loop reads them."""
    m, nv, k = plant.model, plant._nv, len(plant.cmodels)
    pi = _dynamic_params(m)
    fn = getattr(_load(lib), "mac_plant_chain")
    M, nle, J, drift, verr, rel = _casadi_call(fn, (x, v, pi), (nv * nv, nv, 6 * k * nv, 6 * k, 6 * k, 12 * k))
    return {"M": M.reshape(nv, nv, order="F"), "nle": nle, "J": J.reshape(6 * k, nv, order="F"), "drift": drift,
            "verr": verr, "c1Mc2": [pin.SE3(r[:9].reshape(3, 3), r[9:]) for r in rel.reshape(k, 12)]}


def chain_step(lib: Path, plant, x: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The loop's generated constrained step (``Chain::generated_accel``) written out in NumPy:
    (the accelerations (nv), Pinocchio's lambda_c (m)) for the arms' torques `tau` (nth),
    without friction.  The KKT system of ``pinocchio::constraintDynamics``, solved exactly:

        M a = tau - nle + J' lambda,    J a = drift - Kp e - Kd verr,   e = -log6(c1Mc2)
    """
    t = chain_terms(lib, plant, x, v)
    rhs = np.concatenate([d - cm.m_baumgarte_parameters.Kp * (-pin.log6(T).vector)
                          - cm.m_baumgarte_parameters.Kd * e
                          for d, e, T, cm in zip(t["drift"].reshape(-1, 6), t["verr"].reshape(-1, 6), t["c1Mc2"],
                                                 plant.cmodels)])
    nv, M, J = plant._nv, t["M"], t["J"]
    b = np.concatenate([np.asarray(tau, float), np.zeros(nv - len(tau))]) - t["nle"]
    K = np.block([[M, -J.T], [J, np.zeros((len(rhs), len(rhs)))]])
    sol = np.linalg.solve(K, np.concatenate([b, rhs]))
    return sol[:nv], sol[nv:]


def chain_acceleration(plant, system, x: np.ndarray, v: np.ndarray, tau: np.ndarray,
                       dynamics: str = "generated") -> tuple[np.ndarray, np.ndarray, bool]:
    """The compiled loop's constrained accelerations of the rigid closed chain `plant` at one
    state (``Chain::accel`` in ``mac_fastsim.cpp``): (a (nv), Pinocchio's lambda_c (6 per
    grasp), whether the generated step solved it) for the arms' torques `tau` (nth, N m);
    ``dynamics="pinocchio"`` runs ``pinocchio::constraintDynamics`` there."""
    fs = _load(fastsim_library())
    gen = None
    if dynamics == "generated" and _generated_step(plant):
        gen = ctypes.cast(getattr(_load(dynamics_library(plant, system)), "mac_plant_chain"), ctypes.c_void_p)
    cfg = _plant_config(plant, system)
    a, lam = np.zeros(plant._nv), np.zeros(6 * len(plant.cmodels))
    err = ctypes.create_string_buffer(512)
    D = lambda z: np.ascontiguousarray(z, float).ctypes.data_as(ctypes.c_void_p)
    fn = fs.mac_fastsim_chain_accel
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    x, v, tau = (np.ascontiguousarray(z, float) for z in (x, v, tau))
    rc = fn(D(cfg), len(cfg), gen, D(x), D(v), D(tau), a.ctypes.data_as(ctypes.c_void_p),
            lam.ctypes.data_as(ctypes.c_void_p), err, len(err))
    if rc < 0:
        raise RuntimeError(err.value.decode(errors="replace"))
    return a, lam, rc == 1


def _check_chain(lib: Path, plant, tol: float = 1e-8) -> None:
    """The generated chain step against ``pinocchio.constraintDynamics`` (accelerations and
    multipliers), ``crba`` and ``getConstraintsJacobian`` on `plant` at a few random states
    (a build that disagrees is not cached: RuntimeError)."""
    rng = np.random.default_rng(0)
    m, d = plant.model, plant.model.createData()
    cds = pin.StdVec_RigidConstraintData()
    for cm in plant.cmodels:
        cds.append(cm.createData())
    pin.initConstraintDynamics(m, d, plant.cmodels, cds)
    for _ in range(3):
        x = pin.randomConfiguration(m, -np.ones(m.nq), np.ones(m.nq))
        v, tau = rng.uniform(-1, 1, m.nv), rng.uniform(-20, 20, plant.nth)
        a, lam = chain_step(lib, plant, x, v, tau)
        want = pin.constraintDynamics(m, d, x, v, np.r_[tau, np.zeros(m.nv - plant.nth)], plant.cmodels, cds,
                                      pin.ProximalSettings(1e-14, 1e-14, 1e-12, 50)).copy()
        J = pin.getConstraintsJacobian(m, d, plant.cmodels, cds)
        t = chain_terms(lib, plant, x, v)
        M = pin.crba(m, d, x)
        M = np.triu(M) + np.triu(M, 1).T
        for what, got, ref in (("accelerations", a, want), ("multipliers", lam, d.lambda_c), ("mass matrix", t["M"], M),
                               ("constraint Jacobian", t["J"], J)):
            if not np.all(np.abs(got - ref) <= tol * max(1.0, float(np.abs(ref).max()))):
                raise RuntimeError(f"the generated chain step's {what} differ from Pinocchio's by "
                                   f"{np.abs(got - ref).max():.3g}: not used")


def _check_generated(lib: Path, plant, tol: float = 1e-9) -> None:
    """The generated aba and tool kinematics against ``pinocchio.aba`` and Pinocchio's frame
    placement and velocity on `plant` at a few random states (a build that disagrees is not
    cached: RuntimeError)."""
    dll = ctypes.CDLL(str(lib))
    call = lambda fn, ins, n: _casadi_call(fn, ins, (n,))[0]
    rng = np.random.default_rng(0)
    for a, arm in enumerate(plant.arms):
        m, d = arm.model, arm.data
        pi = _dynamic_params(m)
        for _ in range(3):
            q, v, tau = rng.uniform(-2, 2, m.nv), rng.uniform(-2, 2, m.nv), rng.uniform(-20, 20, m.nv)
            pq = arm.pin_q(q)
            want = pin.aba(m, d, pq, v, tau).copy()
            pin.forwardKinematics(m, d, pq, v)
            pin.updateFramePlacements(m, d)
            T = arm.world * d.oMf[arm.tool_frame]
            mo = pin.getFrameVelocity(m, d, arm.tool_frame, pin.LOCAL_WORLD_ALIGNED)
            R0 = arm.world.rotation
            tool = np.r_[T.translation, T.rotation.ravel(), R0 @ mo.linear, R0 @ mo.angular]
            for what, got, ref in (("aba", call(getattr(dll, f"mac_plant_aba{a}"), (q, v, tau, pi), m.nv), want),
                                   ("tool kinematics", call(getattr(dll, f"mac_plant_tool{a}"), (q, v), 18), tool)):
                if not np.all(np.abs(got - ref) <= tol * max(1.0, float(np.abs(ref).max()))):
                    raise RuntimeError(f"the generated {what} of arm {a} differs from Pinocchio's by "
                                       f"{np.abs(got - ref).max():.3g}: not used")


#: the controller's library in the compiled loop: the firmware's flags (CFLAGS: C99, so no
#: contraction into fused multiply-adds, the Python extension's arithmetic) at -O3 for this
#: machine's instruction set (the loop calls it once a tick: a third of a free arm's run)
LOOP_CFLAGS = [*CFLAGS, "-O3", "-march=native"]


def _controller_library(outdir: Path, name: str) -> Path:
    """The controller's C (OUTDIR/c/*.c) as a shared library of its own (:data:`LOOP_CFLAGS`),
    cached in OUTDIR/lib under a key of the sources and of the compiler with what
    ``-march=native`` means on this machine (:func:`mac.harness.cppbuild._compiler_key`), so an
    OUTDIR copied to another CPU builds its own library instead of loading this one's."""
    cdir = outdir / "c"
    cmd = [*compiler_command(), *LOOP_CFLAGS]
    h = hashlib.sha256(_compiler_key(cmd).encode())
    for p in sorted(cdir.iterdir()):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    libdir = outdir / "lib"
    libdir.mkdir(parents=True, exist_ok=True)
    out = libdir / f"_mac_fastctl_{name}_{h.hexdigest()[:16]}.so"
    if not out.exists():
        tmp = libdir / f".{out.name}.{os.getpid()}.tmp"
        try:
            run_compiler([*cmd, "-fPIC", "-shared", "-o", tmp.resolve(),
                          *[s.resolve() for s in sorted(cdir.glob("*.c"))], "-lm"], cdir)
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    return out


def _load(path: Path) -> ctypes.CDLL:
    key = str(path)
    if key not in _LOADED:
        _LOADED[key] = ctypes.CDLL(key)
    return _LOADED[key]


def fallback_reason(controller, system, plant=None) -> str | None:
    """Why :func:`simulate_fast` runs the Python loop for this case (None: it does not)."""
    plant = plant or make_plant(system)
    law = law_of(system)
    if law.holds_object and not law.on_surface and type(plant) not in _CHAINS:
        return f"the closed chain's {type(plant).__name__} is not in the compiled loop yet"
    if system.task.frame is not None and type(plant) is not ContactPlant:
        return "the compiled loop takes task.frame on the contact plant (environment:) only"
    if system.object is not None and system.object.constraint is not None and system.object.constraint.k > 1:
        return "the compiled loop has one surface row; k > 1 constraints (object.constraint.surfaces) not yet"
    if system.object is not None and system.object.constraint is not None and system.object.constraint.timed:
        return "the compiled loop has no moving surface (t in object.constraint) yet"
    if system.object is not None and system.object.hinges:
        return "the compiled loop has no hinge grasps (their 5-D constraints) yet"
    if type(plant) not in (Plant, MotorPlant, FlexiblePlant, ContactPlant, *_CHAINS):
        return f"no compiled loop for {type(plant).__name__}"
    meta = json.loads((Path(controller.outdir) / "controller.json").read_text())
    if meta.get("real") != "double":
        return "the compiled loop calls double controllers only"
    if meta.get("nmeas") and type(plant) not in (ContactPlant, SurfacePlant):
        return "the controller reads sensor values (meas) of a plant other than ContactPlant's or SurfacePlant's"
    if type(plant) is ContactPlant and np.any(plant.sensor_noise > 0):
        return "the sensors' noise (sensor_noise): the Python loop draws it"
    return None


def _plant_config(plant, system, inertias: bool = True) -> np.ndarray:
    """The plant as numbers for the C++ Loop: its Pinocchio models joint by joint.  With
    ``inertias=False``, the arms' structure alone (:func:`dynamics_library`'s key): in place of
    each link's mass, lever and inertia, which of its ten dynamic parameters are zero."""
    orient = {"none": 0, "planar": 1}.get(system.task.orientation, 2)
    if type(plant) in _CHAINS:
        return _chain_config(plant, orient, inertias)
    kind = 1 if isinstance(plant, MotorPlant) else 2 if isinstance(plant, FlexiblePlant) else 0
    out = [len(plant.arms), kind, int(getattr(plant, "electrical", False)), orient]
    for a in plant.arms:
        m = a.model
        out.append(m.njoints - 1)
        for j in range(1, m.njoints):
            jm = m.joints[j]
            code = _JOINT_CODES.get(jm.shortname())
            if code is None:
                raise ValueError(f"fastsim: joint type {jm.shortname()}")
            axis = np.asarray(jm.extract().axis, float) if code in (3, 7, 11) else np.zeros(3)
            M, I = m.jointPlacements[j], m.inertias[j]
            out += [code, m.parents[j], *axis, *M.rotation.ravel(), *M.translation]
            out += [I.mass, *I.lever, *np.ravel(I.inertia)] if inertias else list(_zeros(I))
        out += list(np.asarray(m.armature, float))
        out += list(m.gravity.linear)
        f = m.frames[a.tool_frame]
        out += [f.parentJoint, *f.placement.rotation.ravel(), *f.placement.translation]
        out += [*a.world.rotation.ravel(), *a.world.translation]
    if not inertias:  # the structure: the arms' links alone
        return np.ascontiguousarray(out, dtype=float)
    if kind == 1:
        for v in (plant.G, plant.kt, plant.ke, plant.R, plant.L, plant.Br):
            out += list(np.asarray(v, float))
    if kind == 2:
        out += list(plant.K) + list(plant.Jr)
    out += _friction_config(plant)
    if kind == 0:
        out += _contact_config(plant, system)
    return np.ascontiguousarray(out, dtype=float)


def _contact_config(plant, system) -> list:
    """A torque-driven plant's planes and sensors for the C++ Loop: 0 (none: :class:`Plant`),
    or :class:`ContactPlant`'s numbers as it holds them -- 1, per arm 0 (no plane) or 1, k, b,
    point, unit normal, the holding arm (-1: fixed), the axis of its force row (-1: none) and
    that axis (``task.axis``: in the world, or in the tip frame on the tool; zeros without) and
    its weights W_p, W_F (``task.weight``), whether it is curved (its Phi's C is handed over
    beside the generated dynamics: :func:`_curved_library`), the face (0, or 1, its tilt stiffnesses k_rx, k_ry,
    the count of its moment rows and per row its index in the arm's y, its axis and weights);
    the sensors (count, per sensor its arm, its frame's parent joint and placement); the arms
    reading joint torques (count, their indices); the bias of every value; the task frame (0,
    or 1 fixed in the world, 2 on the tool, and ``task.frame``'s rotation and origin)."""
    if not isinstance(plant, ContactPlant):
        return [0]
    out = [1]
    task = system.task
    for i, (a, ct) in enumerate(zip(system.arms, plant.contacts)):
        if ct is None:
            out.append(0)
            continue
        k, b, point, n, h = ct
        ax = task.force_axis(a.name)
        c = -1 if ax is None else FORCE_AXES.index(ax)
        out += [1, k, b, *point, *n, -1 if h is None else h, c, *(np.zeros(3) if c < 0 else task.axis(c)),
                *(task.weight(ax) if c >= 0 else (0.0, 1.0)), int(plant._curved[i] is not None)]
        kr = plant._face_kr[i]
        if kr is None:
            out.append(0)
            continue
        rows = [({"mz": 3, "my": 4, "mx": 5}[m], task.axis(MOMENT_AXES.index(m)), task.weight(m))
                for m in task.wrench_axes(a.name) if m in MOMENT_AXES]
        out += [1, *kr, len(rows)]
        for row, e, w in rows:
            out += [row, *e, *w]
    out.append(len(plant.sensor_frames))
    for i, fid in zip(plant.sensor_arms, plant.sensor_frames):
        f = plant.arms[i].model.frames[fid]
        out += [i, f.parentJoint, *_se3(f.placement)]
    out += [len(plant.torque_arms), *plant.torque_arms]
    out += list(np.asarray(plant.sensor_bias, float))
    F = task.frame
    if F is None:
        return out + [0]
    return out + [2 if task.on_tool else 1, *np.asarray(F, float)[:3, :3].ravel(), *np.asarray(F, float)[:3, 3]]


def _zeros(I: pin.Inertia) -> np.ndarray:
    """Which of the link's ten dynamic parameters are zero (1.0) (mac_plantgen's constant zeros)."""
    return (I.toDynamicParameters() == 0.0).astype(float)


def _friction_config(plant) -> list:
    """The joints' friction (plants.joint_friction): 0, or 1, viscous (nq), coulomb (nq), eps."""
    if plant.friction is None:
        return [0]
    return [1, *plant.friction[0], *plant.friction[1], FRICTION_EPS]


def _se3(M) -> list:
    return [*M.rotation.ravel(), *M.translation]


def _chain_config(plant, orient, inertias: bool = True) -> np.ndarray:
    """The closed chain for the C++ Chain: its model joint by joint, its constraint models
    (joints, placements, Baumgarte gains) and proximal settings, as ClosedChainPlant built them.
    With ``inertias=False``, the structure of its generated step (:func:`dynamics_library`'s
    key): the links' zero flags in place of their inertias, the grasps without their gains."""
    m = plant.model
    flex = type(plant) is FlexibleClosedChainPlant
    surface = type(plant) is SurfacePlant
    out = [0, 4 if flex else 5 if surface else 3, 0, orient, m.njoints - 1]
    for j in range(1, m.njoints):
        jm = m.joints[j]
        code = _JOINT_CODES.get(jm.shortname())
        if code not in (3, 11, 12):
            raise ValueError(f"fastsim: closed-chain joint type {jm.shortname()}")
        axis = np.asarray(jm.extract().axis, float) if code in (3, 11) else np.zeros(3)
        I = m.inertias[j]
        out += [code, m.parents[j], *axis, *_se3(m.jointPlacements[j])]
        out += [I.mass, *I.lever, *np.ravel(I.inertia)] if inertias else list(_zeros(I))
    out += list(np.asarray(m.armature, float)) + list(m.gravity.linear)
    out += [plant.nth, int(plant.planar), len(plant.cmodels)]
    for cm in plant.cmodels:
        if cm.type != pin.ContactType.CONTACT_6D or cm.reference_frame != pin.ReferenceFrame.LOCAL:
            raise ValueError("fastsim: the closed chain's constraints must be CONTACT_6D, LOCAL")
        b = cm.m_baumgarte_parameters
        out += [cm.joint1_id, *_se3(cm.joint1_placement), cm.joint2_id, *_se3(cm.joint2_placement)]
        out += [b.Kp, b.Kd] if inertias else []
    if not inertias:  # the structure: the model and the grasps alone
        return np.ascontiguousarray(out, dtype=float)
    pr = plant.prox
    out += [pr.absolute_accuracy, pr.relative_accuracy, pr.mu, pr.max_iter]
    if flex:
        out += list(np.asarray(plant.K, float)) + list(np.asarray(plant.Jr, float))
    if surface:  # r's size, the surface row's Baumgarte gains, its kinematics' work
        out += [plant._kin.size1_out(0), *plant.baumgarte, _surface_function(plant).sz_w()]
    return np.ascontiguousarray(out + _friction_config(plant), dtype=float)


def _surface_function(plant) -> casadi.Function:
    """SurfacePlant's own kinematics (p, R, V) -> (r, r', J_s, gamma) with dense outputs (J_s
    a 1 x 6 row), for CasADi's C: the plant's function, not a copy of its equations."""
    p, R, V = casadi.SX.sym("p", 3), casadi.SX.sym("R", 9), casadi.SX.sym("V", 6)
    return casadi.Function("mac_surface", [p, R, V], [casadi.densify(o) for o in plant._kin(p, R, V)])


def _surface_library(plant) -> Path:
    """:func:`_surface_function` as C (mac.emit's CasADi source, warning-free under -Wall
    -Wextra -Wpedantic -Werror) compiled into a library, cached by its source in
    ``cache_root()/surface-<hash>/``; exports ``mac_surface``."""
    from ..emit import _casadi_source

    tmp = Path(tempfile.mkdtemp())
    try:
        _casadi_source([_surface_function(plant)], "mac_surface", "double", tmp,
                       "/* SurfacePlant's surface kinematics (mac.harness.fastsim._surface_library) */\n")
        return _c_library("surface", "mac_surface", (tmp / "mac_surface.c").read_text())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _c_library(kind: str, name: str, source: str) -> Path:
    """C `source` compiled (CFLAGS: warning-free under -Wall -Wextra -Wpedantic -Werror) into
    ``cache_root()/<kind>-<hash of the source, compiler and flags>/<name>.so``, once; the source
    kept beside it, to read."""
    key = hashlib.sha256(source.encode() + " ".join(map(str, [*compiler_command(), *CFLAGS])).encode()).hexdigest()[:16]
    if key in _BUILT:
        return _BUILT[key]
    folder = cache_root() / f"{kind}-{key}"
    out = folder / f"{name}.so"
    if not out.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=folder))
        try:
            (tmp / f"{name}.c").write_text(source)
            run_compiler([*compiler_command(), *CFLAGS, "-fPIC", "-shared", "-o", f"{name}.so", f"{name}.c", "-lm"], tmp)
            os.replace(tmp / f"{name}.c", folder / f"{name}.c")
            os.replace(tmp / f"{name}.so", out)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    _BUILT[key] = out
    return out


def _curved_library(expression: str) -> Path:
    """A curved contact surface's Phi(x, y, z) (``environment[].surface.expression``), its
    gradient and Hessian as C, ``void mac_curved(const double p[3], double out[13])`` (out =
    [Phi, grad Phi, H row-major]): SymPy's derivatives of the expression the plant's
    :class:`mac.harness.plants.CurvedSurface` lambdifies, printed by SymPy's C printer after
    its common-subexpression elimination, compiled by :func:`_c_library`."""
    import sympy as sp  # SymPy's import (about a second): only for a curved surface

    from ..describe.contact import CURVED_NAMES  # with SymPy: only for a curved surface
    from .plants.contact import curved_derivatives

    _, phi, grad, hess = curved_derivatives(expression)
    exprs = [phi, *grad, *[h for row in hess for h in row]]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    body = [f"    const double {v} = p[{i}];" for i, v in enumerate(CURVED_NAMES)]
    body += [f"    const double {t} = {sp.ccode(e, standard='c99')};" for t, e in subs]
    body += [f"    out[{i}] = {sp.ccode(e, standard='c99')};" for i, e in enumerate(reduced)]
    source = "\n".join([
        f"/* environment[].surface.expression {expression!r}: Phi, grad Phi, Hessian (mac.harness.fastsim) */",
        "#include <math.h>", "#ifndef M_PI", "#define M_PI 3.14159265358979323846", "#endif",
        "#ifndef M_E", "#define M_E 2.71828182845904523536", "#endif",
        "void mac_curved(const double *p, double *out);",
        "void mac_curved(const double *p, double *out) {", *body,
        *[f"    (void){v};" for v in CURVED_NAMES], "}", ""])
    return _c_library("curved", "mac_curved", source)


def _sample(reference, times: np.ndarray, rmax: int, ny: int) -> np.ndarray:
    """(N, ny, rmax + 1): the reference's rows at `times` (row-major as step_x reads ref)."""
    t = np.asarray(times, float)
    if isinstance(reference, QuinticMove) and rmax <= 2:
        d = reference.tf - reference.t0
        u = np.clip((t - reference.t0) / d, 0.0, 1.0)
        s = u ** 3 * (10 - 15 * u + 6 * u ** 2)
        sd = 30 * u ** 2 * (1 - u) ** 2 / d
        sdd = 60 * u * (1 - u) * (1 - 2 * u) / d ** 2
        before, after = t <= reference.t0, t >= reference.tf
        s = np.where(before, 0.0, np.where(after, 1.0, s))
        sd, sdd = (np.where(before | after, 0.0, x) for x in (sd, sdd))
        y0 = np.asarray(reference.y0, float)
        dy = np.asarray(reference.y1, float) - y0
        rows = [y0 + s[:, None] * dy, sd[:, None] * dy, sdd[:, None] * dy][:rmax + 1]
        return np.ascontiguousarray(np.stack(rows, axis=2))
    if isinstance(reference, RestToRest) and rmax <= reference.order:
        d, dy = reference.t1 - reference.t0, reference.end - reference.start
        u = (t - reference.t0) / d
        S = np.stack([polynomial.polyval(u, a) / d ** k for k, a in enumerate(reference._coef)], axis=1)
        S[t >= reference.t1] = 0.0
        S[t >= reference.t1, 0] = 1.0
        S[t <= reference.t0] = 0.0
        out = S[:, :, None] * dy[None, None, :]
        out[:, 0] += reference.start
        return np.ascontiguousarray(out[:, :rmax + 1].transpose(0, 2, 1))
    if isinstance(reference, (PlannedMove, TabulatedReference)) and rmax <= reference.order:
        return reference.sample(t)[:, :, :rmax + 1]
    out = np.empty((len(t), ny, rmax + 1))
    for i, tt in enumerate(t):
        rows = reference(float(tt))
        if len(rows) < rmax + 1:
            raise ValueError(f"reference: the controller needs y_d and {rmax} derivatives; it gives {len(rows)} rows")
        out[i] = np.array([np.asarray(r, float) for r in rows[:rmax + 1]]).T
    return out


def simulate_fast(controller, system, reference, q0, qd0=None, *, duration: float = 2.0, dt: float = 1e-3,
                  rate: float | None = 1000.0, perturbation: float = 0.0, x0=None, params=None,
                  fallback: bool = True, dynamics: str = "generated", torque_scale: float = 1.0) -> SimResult:
    """:func:`mac.harness.simulate.simulate` (same arguments, same :class:`SimResult`) with the
    loop in C++: one call per run.  Cases the compiled loop does not cover
    (:func:`fallback_reason`: float controllers, the box plant, hinges) run the Python
    loop, or raise NotImplementedError with ``fallback=False``.  The readings are the
    system's ``simulate.measurement``, as the Python loop's of that system.

    `dynamics` picks the free arms' forward dynamics and tool kinematics: ``"generated"``
    (default) Pinocchio's aba and forward kinematics unrolled for the arm's structure
    (:func:`dynamics_library`; the UR5's aba in about 1,900 instructions against 11,000
    through Pinocchio's templates, equal to them to round-off, 5e-16 relative), ``"pinocchio"`` Pinocchio's
    templates (``pinocchio::aba``, ``forwardKinematics``) as the Python plant calls them.
    For the rigid and flexible closed chains ``"generated"`` is the terms of
    ``constraintDynamics``' KKT system generated the same way and solved by Cholesky in the
    loop (equal to it to round-off), ``"pinocchio"`` ``pinocchio::constraintDynamics``; the
    object on a surface and the planar chains always run the latter.  Many runs of one set-up (a campaign):
    :class:`CompiledLoop`."""
    try:
        loop = CompiledLoop(controller, system, reference, q0, qd0, duration=duration, dt=dt, rate=rate, x0=x0,
                            dynamics=dynamics)
    except NotImplementedError:
        if not fallback:
            raise
        return simulate(controller, system, reference, q0, qd0, duration=duration, dt=dt, rate=rate,
                        perturbation=perturbation, x0=x0, params=params, torque_scale=torque_scale,
                        measurement=None if system.simulation is None else system.simulation.measurement)
    return loop.run(perturbation=perturbation, params=params, torque_scale=torque_scale)


class CompiledLoop:
    """:func:`simulate_fast`'s set-up (the controller's library and work buffer, the sampled
    reference, the tick schedule, the loop's C++), made once and run on many plants: each
    :meth:`run` builds only the plant (its perturbation or params) and calls the C++ loop.

    `measurement`: what the controller reads each tick (:class:`mac.describe.Measurement`, or
    None: the exact state); by default the system's ``simulate.measurement``.

    Raises NotImplementedError where :func:`fallback_reason` names a case the compiled loop
    does not cover (and for readings without a rate, which :func:`simulate` refuses).
    """

    def __init__(self, controller, system, reference, q0, qd0=None, *, duration: float = 2.0, dt: float = 1e-3,
                 rate: float | None = 1000.0, x0=None, dynamics: str = "generated", measurement="system") -> None:
        if dynamics not in ("generated", "pinocchio"):
            raise ValueError(f"dynamics: expected 'generated' or 'pinocchio', got {dynamics!r}")
        nominal = make_plant(system)
        why = fallback_reason(controller, system, nominal)
        if why is not None:
            raise NotImplementedError(why)
        if measurement == "system":  # simulate_fast's and the campaign's: the file's simulate.measurement
            measurement = None if system.simulation is None else system.simulation.measurement
        if measurement is not None and rate is None:  # simulate says why (ValueError)
            raise NotImplementedError("simulate.measurement needs a sampled controller (a rate)")
        self.controller, self.system, self.dynamics = controller, system, dynamics
        outdir = Path(controller.outdir)
        meta = json.loads((outdir / "controller.json").read_text())
        name = meta["name"]
        self.rmax = rmax = max(int(r) for r in meta["relative_degree"])
        nx, self.ny, self.nu = len(meta["state_names"]), int(meta["ny"]), int(meta["nu"])
        if nx != nominal.nx:
            raise ValueError(f"the controller measures {nx} states, the plant of {system.name} has {nominal.nx}")
        self.dt, self.rate = dt, rate
        self.sub, self.steps = tick_schedule(rate, dt, duration, meta.get("hold_compensation", False))
        self.q0 = np.array(q0, dtype=float)
        self.qd0 = np.zeros(len(self.q0)) if qd0 is None else np.array(qd0, dtype=float)
        self.x0 = x0
        ny, steps, sub = self.ny, self.steps, self.sub
        self.nref = nref = ny * (rmax + 1)
        k = np.arange(steps)
        ticks = k[k % sub == 0]
        self.need = np.r_[ticks, steps]
        self.t = np.r_[ticks * dt, steps * dt]
        self.ref0 = np.zeros((steps + 1, nref))
        self.ref0[self.need] = _sample(reference, self.t, rmax, ny).reshape(len(self.need), nref)
        if rate is None:
            self.refh = _sample(reference, k * dt + 0.5 * dt, rmax, ny).reshape(steps, nref)
            self.ref1 = _sample(reference, k * dt + dt, rmax, ny).reshape(steps, nref)
        else:
            self.refh = self.ref1 = np.zeros((1, nref))
        R0 = self.ref0[self.need].reshape(len(self.t), ny, rmax + 1)
        self._yd, self._ydd = R0[:, :, 0].copy(), R0[:, :, 1].copy()
        # simulate.measurement: loop.readings' model (reading_model) as numbers, the noise of
        # every tick's reading drawn ahead from its seed (reading_noise: the same numbers)
        self.measurement = measurement
        self._quant = self._noise = None
        if measurement is not None:
            sd, quantized, step = reading_model(measurement, nominal.state_names, _revolute(system, nominal.nq))
            self._quant = np.ascontiguousarray(np.where(quantized, step, 0.0) if step else np.zeros(nx))
            self._noise = reading_noise(measurement, sd, len(ticks))
        self._nmeas = nominal.nmeas if type(nominal) is ContactPlant else 0
        # the sensor values' readings (loop.sensor_readings): the contact plant's wrench, or f_n
        self._mnoise = None
        nsv = 1 if type(nominal) is SurfacePlant else self._nmeas
        if measurement is not None and nsv:
            self._mnoise = sensor_reading_noise(measurement, nsv, type(nominal) is not SurfacePlant, len(ticks),
                                                int(getattr(nominal, "ntorque", 0)))
        self._nls = int(getattr(controller, "ns", 0) or 0)  # a direct law's persistent state, recorded
        self._surface = type(nominal) is SurfacePlant
        # the contact plant's records: the true sensor values, then per joint-torque arm its
        # true contact wrench (ContactPlant.extras' contact_wrench)
        self._ncw = 6 * len(nominal.torque_arms) if type(nominal) is ContactPlant else 0
        self._nw = self._nmeas + self._ncw
        # per arm its curved surface's Phi as C (environment[].surface.expression), or None
        self._curved = [None if c is None or c.expression is None else _load(_curved_library(c.expression))
                        for c in (map(system.contact, (a.name for a in system.arms)) if type(nominal) is ContactPlant
                                  else ())]
        if self._surface:  # its records [f_n, r, r'] and its kinematics' C
            self._nw = 1 + 2 * nominal._kin.size1_out(0)
            self._surface_lib = _load(_surface_library(nominal))
        self._fs = _load(_build_programs(dynamics))
        ctl = _load(_controller_library(outdir, name))
        ws = getattr(ctl, f"{name}_work_size")
        ws.restype = ctypes.c_size_t
        self._work = ctypes.create_string_buffer(int(ws()))
        self._init, self._step = getattr(ctl, f"{name}_init"), getattr(ctl, f"{name}_step_x")
        run = self._fs.mac_fastsim_run
        run.restype = ctypes.c_int
        run.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_long, ctypes.c_double,
                        ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_int,
                        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p,
                        ctypes.c_long, ctypes.c_int, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
        self._run = run
        joints = [(a, jt) for a in system.arms for jt in a.joints]
        self._jnames = tuple(jt.name if len(system.arms) == 1 else f"{a.name} {jt.name}" for a, jt in joints)
        self._revolute = np.array([jt.kind == "revolute" for _, jt in joints])
        self._mask, self._positions = output_layout(system)
        self._frows = force_layout(system)
        if law_of(system).on_surface:  # y = [r_p..., f_n]
            self._mask, self._positions, self._frows = surface_layout(system)
        self._names = tuple(output_names(system))
        # leader/follower: the plant measures both arms (ny_meas), the references are the
        # leader's; e is the leader's and rel the follower's relative error (simulate's)
        self._lf = leader_rows(system)
        self.ny_meas = ny
        if self._lf is not None:
            lay = self._lay = follower_layout(system, self._positions, self._frows)
            self.ny_meas = len(lay.la) + len(lay.fo)
            self._rel_positions = lay.rel_positions
            self._mask, self._positions = self._mask[lay.la], lay.leader_positions
            self._rel_mask = np.tile(self._mask, len(lay.fo) // len(lay.la))
            self._names = tuple(np.array(self._names)[lay.la])
            self._frows = np.asarray([] if lay.rel_frows is None else lay.rel_frows, dtype=int)
            # simulate's: a follower's force row is its force error against the constant target
            self._solo = lay.solo
        self._actuation = actuation(system)
        # the plant of the runs without a perturbation, rebuilt by resetting its inertias and
        # friction rather than from the URDF (make_plant: 1 ms, a campaign's sample 30 ms)
        self._plant = nominal
        self._slots = nominal.param_slots()
        self._nominal = {name: [model.inertias[j].copy() for j in ids] for name, (model, ids) in self._slots.items()}
        self._springs = np.array(nominal.K, dtype=float) if hasattr(nominal, "K") else None  # elastic joints
        # the motors' kt, ke, R, L (voltage-driven arms)
        self._motors = ({f: np.array(getattr(nominal, a), dtype=float) for f, a in zip(MOTOR_FIELDS, ("kt", "ke", "R", "L"))}
                        if isinstance(nominal, MotorPlant) else None)
        self._libs: dict[bytes, Path] = {}

    def _make_plant(self, perturbation: float, params):
        """make_plant(system, perturbation, params), the nominal plant reset and reused when
        there is no perturbation (the same numbers: its inertias are the nominal ones with
        `params` applied, as make_plant applies them)."""
        if perturbation or self._surface:  # (SurfacePlant sets its true object from params: built anew)
            return make_plant(self.system, perturbation, params)
        plant = self._plant
        for name, (model, ids) in self._slots.items():
            for j, I in zip(ids, self._nominal[name]):
                model.inertias[j] = I.copy()
        apply_params(params, self._slots)
        plant.friction = friction_params(params, self.system.arms)
        if self._springs is not None:  # params' springs, else the model's
            plant.K = stiffness_params(params, self.system.arms, self._springs)
        if self._motors is not None:  # params' motor constants, else the model's
            plant.set_motors(motor_params(params, self.system.arms, self._motors))
        return plant

    def _generated(self, plant):
        """The generated aba and tool kinematics per arm for `plant`, or a closed chain's
        generated step (None: Pinocchio's templates, constraintDynamics)."""
        chain = type(plant) in _CHAINS
        if self.dynamics != "generated" or (chain and not _generated_step(plant)):
            return None
        models = [plant.model] if chain else [arm.model for arm in plant.arms]
        pattern = b"".join(_zeros(m.inertias[j]).tobytes() for m in models for j in range(1, m.njoints))
        gen = self._libs.get(pattern)  # the structure is this loop's: the zero pattern picks the build
        if gen is None:
            try:
                gen = self._libs[pattern] = dynamics_library(plant, self.system)
            except (RuntimeError, OSError, MissingTool) as exc:  # no casadi headers, no compiler: the templates
                print(f"mac: the generated plant dynamics are unavailable ({str(exc).splitlines()[0][:200]}); "
                      "the compiled loop runs Pinocchio's templates (the same results, slower)",
                      file=sys.stderr, flush=True)
                self.dynamics = "pinocchio"
                return None
        lib = _load(gen)
        if chain:
            return (ctypes.c_void_p * 1)(ctypes.cast(lib.mac_plant_chain, ctypes.c_void_p))
        return (ctypes.c_void_p * (2 * len(plant.arms)))(
            *[ctypes.cast(getattr(lib, f"mac_plant_{what}{a}"), ctypes.c_void_p)
              for a in range(len(plant.arms)) for what in ("aba", "tool")])

    def run(self, perturbation: float = 0.0, params=None, torque_scale: float = 1.0) -> SimResult:
        """One closed loop on the plant with `perturbation` / `params` / `torque_scale`
        (:func:`simulate`'s).

        An actuator gain s (torque-driven free arms) runs as the equivalent plant: M qdd + C qd
        + g + tau_f = s u is (M qdd + C qd + g + tau_f) / s = u, every link inertia (mass, rotor
        armature) and the friction divided by s; the records' tau is the delivered s u."""
        system, nu, nref, steps, sub = self.system, self.nu, self.nref, self.steps, self.sub
        if torque_scale != 1.0:
            plant = make_plant(system, perturbation, params, torque_scale=torque_scale)
            for a in plant.arms:
                for j in range(1, a.model.njoints):
                    I = a.model.inertias[j]
                    a.model.inertias[j] = pin.Inertia(I.mass / torque_scale, I.lever, I.inertia / torque_scale)
                a.model.armature = np.asarray(a.model.armature) / torque_scale
                a.data = a.model.createData()
            if plant.friction is not None:
                plant.friction = tuple(f / torque_scale for f in plant.friction)
        else:
            plant = self._make_plant(perturbation, params)
        s0 = np.ascontiguousarray(plant.initial_state(self.q0, self.qd0, self.x0), float)
        cfg = _plant_config(plant, system)
        gen = self._generated(plant)
        if any(c is not None for c in self._curved):  # gen: the arms' pairs (or nulls), then per arm Phi's C
            na = len(plant.arms)
            gen = (ctypes.c_void_p * (3 * na))(*(list(gen) if gen is not None else [None] * (2 * na)),
                                              *[None if c is None else ctypes.cast(c.mac_curved, ctypes.c_void_p)
                                                for c in self._curved])
        K, ns = len(self.t), len(s0)
        S, U = np.zeros((K, ns)), np.zeros((K, nu))
        Y, YD = np.zeros((K, self.ny_meas)), np.zeros((K, self.ny_meas))
        status = np.zeros(K, dtype=np.intc)
        chain = type(plant) in _CHAINS
        ni = ((3 if plant.planar else 6) * len(plant.cmodels)) if chain else 0
        drift, internal = np.zeros(K), np.zeros((K, ni))
        W, LS = np.zeros((K, self._nw)), np.zeros((K, self._nls))
        if self._surface:
            gen = (ctypes.c_void_p * 1)(ctypes.cast(self._surface_lib.mac_surface, ctypes.c_void_p))
        noise = self._noise
        err = ctypes.create_string_buffer(512)
        D = lambda a: a.ctypes.data_as(ctypes.c_void_p)
        t_loop = time.perf_counter()
        rc = self._run(D(cfg), len(cfg), ctypes.cast(self._work, ctypes.c_void_p),
                       ctypes.cast(self._init, ctypes.c_void_p), ctypes.cast(self._step, ctypes.c_void_p), nu,
                       self.ny_meas,
                       nref, D(s0), steps, self.dt, 0 if self.rate is None else sub, D(self.ref0), D(self.refh),
                       D(self.ref1), D(S), D(U), D(Y), D(YD), D(status), D(drift), D(internal), ni,
                       self._nmeas, self._nw, D(W), self._nls, D(LS), None if self._quant is None else D(self._quant),
                       None if noise is None else D(noise), 0 if noise is None else len(noise),
                       None if self._mnoise is None else D(self._mnoise),
                       0 if self._mnoise is None else len(self._mnoise),
                       0 if self.measurement is None else int(self.measurement.delay), gen, err, len(err))
        t_loop = time.perf_counter() - t_loop
        if rc != 0:
            raise RuntimeError(err.value.decode(errors="replace"))
        res = self._result(plant, S, U, Y, YD, status, drift, internal, t_loop, W, LS)
        if torque_scale != 1.0:
            res.tau = torque_scale * U
        return res

    def _result(self, plant, S, U, Y, YD, status, drift, internal, t_loop, W, LS) -> SimResult:
        """The records, as simulate's plant methods compute them (the same numpy operations)."""
        chain = type(plant) in _CHAINS
        n = plant.nq
        q, qd, ext = S[:, :n], S[:, n:2 * n], S[:, 2 * n:]
        if chain:
            q, qd, ext = S[:, :n], S[:, plant._nc:plant._nc + n], S[:, plant._nc + plant._nv:]
        yd, ydd = self._yd, self._ydd
        extra = {}
        if self._lf is not None:
            la, fo, lr = self._lay.la, self._lay.fo, self._lay.la_rep
            d = self.system.controller.options.offset
            solo = self._solo
            extra = {"rel": wrap_angles(Y[:, fo] - np.where(solo, 0, Y[:, lr]) - d, self._rel_mask),
                     "rel_rate": YD[:, fo] - np.where(solo, 0, YD[:, lr]), "rel_positions": self._rel_positions}
            Y, YD = Y[:, la], YD[:, la]
        if isinstance(plant, MotorPlant):
            cur = ext.copy() if plant.electrical else (U - plant.ke * plant.G * qd) / plant.R
            tau = plant.G * plant.kt * cur - plant.Br * qd
            x = S.copy()
            extra["current"] = cur
        elif isinstance(plant, (FlexiblePlant, FlexibleClosedChainPlant)):
            tau = plant.K * (ext[:, :n] - q)
            x = np.hstack([q, qd, ext]) if chain else S
            extra = {"theta": ext[:, :n], "theta_d": ext[:, n:]}
        elif chain:
            tau, x = U, np.hstack([q, qd])
            if self._surface:  # SurfacePlant.extras
                k = (W.shape[1] - 1) // 2
                extra = {"normal_force": W[:, :1], "phi": W[:, 1:2], "r": W[:, 1:1 + k], "r_dot": W[:, 1 + k:]}
        elif self._nmeas:  # ContactPlant: the sensors' true wrench (and the joint-torque arms' contact wrench)
            tau, x = U, S
            extra["wrench"] = W[:, :self._nmeas]
            if self._ncw:
                extra["contact_wrench"] = W[:, self._nmeas:]
        else:  # the records share S and U (views, not copies: a campaign runs thousands)
            tau, x = U, S
        res = SimResult(t=self.t.copy(), q=q, qd=qd, tau=tau, e=wrap_angles(Y - yd, self._mask),
                        ed=YD - ydd, status=status.astype(int), drift=drift, internal=internal, y=Y, yd=yd.copy(),
                        x=x, u=U, position_rows=self._positions, angles=self._mask, names=self._names,
                        joint_names=self._jnames, revolute=self._revolute.copy(), actuation=self._actuation,
                        state_names=tuple(plant.state_names), force_rows=self._frows,
                        **({"state": LS} if self._nls else {}), **extra)
        res.loop_seconds = t_loop  # the C++ call alone (benchmarks/closed_loop_speed.py)
        return res


if __name__ == "__main__":
    sys.exit(_main())
