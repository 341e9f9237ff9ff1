"""`mac bench`: per-tick time of the generated ``<name>_step`` in C, beside Pinocchio.

Laws without ``<name>_step`` (a relative degree other than 2 or a state beyond (q, qd): DC
motors with voltage input, flexible joints) are timed through ``<name>_step_x``; the
reference exists only for rigid torque-driven laws, so for the others mac's tick and its
instruction count are reported alone (no ratio).

The controller is compiled with ``-O3 -march=native`` and timed by ``csrc/mac_bench.c`` (median
of repeated batches).  The reference, ``csrc/reference/mac_reference.cpp``, computes the same
controller (the same gains, outputs and torques, to round-off: tests/test_reference.py) with
Pinocchio's C++ algorithms on the headers and libraries of the ``pin`` wheel, built with the
same flags on first use and cached (:func:`reference_binary`); both are run in the same
invocation on the same states, so the ratio compares like with like on this machine.  A DH
arm is handed to the reference as a URDF written from its chain (:func:`write_urdf`), a URDF
or MJCF arm as Pinocchio's parse of its own file.  ``valgrind --tool=callgrind`` counts the instructions of one tick when
valgrind is installed (repeatable, unlike times).
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..build import compiler_command, driver_defines, run_compiler
from ..compiler import compile_stages
from ..describe import Arm, System
from ..design import design_channel
from ..files import CSRC
from ..laws import actuation, formulation
from ..model import euler_zyx, output_layout
from ..schema import NULL_DAMPING
from .cppbuild import BuildFailed, cache_root, cached_build, reference_command  # noqa: F401 (re-exported)
from .reference import PinocchioArm

__all__ = ["BenchResult", "ReferenceUnavailable", "bench", "cached_build", "reference_binary", "reference_torques",
           "write_reference_config", "write_urdf"]

BENCH_FLAGS = ["-std=c99", "-O3", "-march=native", "-DNDEBUG"]
REFERENCE_SOURCE = CSRC / "reference" / "mac_reference.cpp"


@dataclass
class BenchResult:
    """Timings of one system (microseconds per tick, seconds per compile stage)."""
    name: str
    step_us: float
    anchor_us: float | None
    instructions: float | None
    stages: dict[str, float] = field(default_factory=dict)
    round_ratios: list[float] = field(default_factory=list)
    entry: str = "step"              # the timed function: <name>_step or <name>_step_x
    real: str = "double"
    no_reference: str | None = None  # why there is no reference beside the tick

    @property
    def ratio(self) -> float | None:
        """Pinocchio time / mac time (> 1: mac is faster)."""
        return None if self.anchor_us is None else self.anchor_us / self.step_us

    def summary(self) -> str:
        parts = [f"{self.name} ({self.real}): <name>_{self.entry} {self.step_us:.3f} us/tick"]
        if self.instructions is not None:
            parts.append(f"{self.instructions:,.0f} instructions/tick (callgrind)")
        if self.anchor_us is not None:
            spread = (f" (rounds {min(self.round_ratios):.2f}-{max(self.round_ratios):.2f}x)"
                      if len(self.round_ratios) > 1 else "")
            parts.append(f"Pinocchio reference {self.anchor_us:.3f} us/tick, ratio {self.ratio:.2f}x{spread}")
        elif self.no_reference:
            parts.append(f"no Pinocchio reference ({self.no_reference})")
        parts.append("compile " + ", ".join(f"{k} {v:.2f} s" for k, v in self.stages.items()))
        return "; ".join(parts)


def write_urdf(arm: Arm, path: Path) -> str:
    """Write the chain of `arm` as a URDF (the tip as a fixed frame named 'mac_tip')."""
    def f(x) -> str:
        return f"{float(x):.17g}"

    def origin(T: np.ndarray) -> str:
        a, b, c = euler_zyx(T[:3, :3])
        return (f'<origin xyz="{f(T[0, 3])} {f(T[1, 3])} {f(T[2, 3])}" '
                f'rpy="{f(float(c))} {f(float(b))} {f(float(a))}"/>')

    links = ['<link name="base"/>']
    joints = []
    for i, j in enumerate(arm.joints):
        I = j.inertia
        links.append(
            f'<link name="l{i + 1}"><inertial><origin xyz="{f(j.com[0])} {f(j.com[1])} {f(j.com[2])}"/>'
            f'<mass value="{f(j.mass)}"/><inertia ixx="{f(I[0, 0])}" ixy="{f(I[0, 1])}" ixz="{f(I[0, 2])}" '
            f'iyy="{f(I[1, 1])}" iyz="{f(I[1, 2])}" izz="{f(I[2, 2])}"/></inertial></link>')
        kind = "revolute" if j.kind == "revolute" else "prismatic"
        joints.append(
            f'<joint name="j{i + 1}" type="{kind}"><parent link="{"base" if i == 0 else f"l{i}"}"/>'
            f'<child link="l{i + 1}"/>{origin(j.placement)}<axis xyz="{f(j.axis[0])} {f(j.axis[1])} {f(j.axis[2])}"/>'
            '<limit lower="-10" upper="10" effort="1000" velocity="10"/></joint>')
    links.append('<link name="mac_tip"/>')
    joints.append(f'<joint name="tip_joint" type="fixed"><parent link="l{arm.nq}"/><child link="mac_tip"/>'
                  f'{origin(arm.tip)}</joint>')
    path.write_text(f'<robot name="{arm.name}">' + "".join(links + joints) + "</robot>\n")
    return "mac_tip"


class ReferenceUnavailable(RuntimeError):
    """The Pinocchio reference cannot be built or run here (the message says why; a missing
    prerequisite is :class:`mac.errors.MissingPrerequisite`, with its install line)."""


class _ReferenceFailed(ReferenceUnavailable, BuildFailed):
    """The reference did not compile."""


def reference_binary(*, note=None) -> Path:
    """The reference program, built on first use and cached.

    ``$MAC_REFERENCE`` names a prebuilt binary (used as is).  Otherwise the program is
    compiled from ``csrc/reference/mac_reference.cpp`` (:func:`reference_command`) into
    ``$XDG_CACHE_HOME/mac/reference-<hash>/`` (``~/.cache`` without it) by
    :func:`cached_build`, as the compiled loop's programs are.

    Raises
    ------
    ReferenceUnavailable
    """
    if os.environ.get("MAC_REFERENCE"):
        exe = Path(os.environ["MAC_REFERENCE"])
        if not os.access(exe, os.X_OK):
            raise ReferenceUnavailable(f"MAC_REFERENCE={exe} is not an executable")
        return exe
    return cached_build("reference", "mac_reference", [REFERENCE_SOURCE], reference_command(), note=note,
                        error=_ReferenceFailed, label="the benchmark's Pinocchio reference")


def _row(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(x))


_JOINTS = {"JointModelRX": ("R", (1, 0, 0)), "JointModelRY": ("R", (0, 1, 0)), "JointModelRZ": ("R", (0, 0, 1)),
           "JointModelRUBX": ("U", (1, 0, 0)), "JointModelRUBY": ("U", (0, 1, 0)), "JointModelRUBZ": ("U", (0, 0, 1)),
           "JointModelPX": ("P", (1, 0, 0)), "JointModelPY": ("P", (0, 1, 0)), "JointModelPZ": ("P", (0, 0, 1)),
           "JointModelRevoluteUnaligned": ("R", None), "JointModelRevoluteUnboundedUnaligned": ("U", None),
           "JointModelPrismaticUnaligned": ("P", None)}


def _arm_lines(arm: Arm, gravity, folder: Path) -> list[str]:
    """One arm for the reference: Pinocchio's parse of its URDF or MJCF reduced to the chain (a DH
    arm: of the URDF :func:`write_urdf` writes), joint by joint, the tool frame and the
    world <- universe transform (:class:`mac.harness.reference.PinocchioArm`)."""
    armature = [j.armature for j in arm.joints]
    if arm.file is None:  # joint 1's placement holds the base, the tip the tool
        path = folder / f"{arm.name}.urdf"
        arm = dataclasses.replace(arm, urdf=path, urdf_tip=write_urdf(arm, path), urdf_root=None,
                                  base=np.eye(4), tool=np.eye(4))
    pa = PinocchioArm(arm, np.asarray(gravity, float))
    m, out = pa.model, []
    for j in range(1, m.njoints):
        jm = m.joints[j]
        kind, axis = _JOINTS.get(jm.shortname(), (None, None))
        if kind is None:
            raise ReferenceUnavailable(f"arm {arm.name}: joint type {jm.shortname()} is not handled by the reference")
        axis = np.asarray(jm.extract().axis if axis is None else axis, float)
        M, I = m.jointPlacements[j], m.inertias[j]
        out.append(f"joint {m.parents[j]} {kind} {_row(axis)} {_row(M.rotation)} {_row(M.translation)} "
                   f"{_row([I.mass, *I.lever, *np.ravel(I.inertia)])} {float(armature[m.idx_vs[j]]):.17g}")
    f = m.frames[pa.tool_frame]
    out += [f"tool {f.parentJoint} {_row(f.placement.rotation)} {_row(f.placement.translation)}",
            f"world {_row(pa.world.rotation)} {_row(pa.world.translation)}"]
    return out


def write_reference_config(system: System, folder: Path) -> Path:
    """Write what the reference needs to compute `system`'s controller to folder/reference.txt.

    The same gains as the generated runtime at t = 0 (pole placement plus the LQ correction;
    a finite-horizon table's first row), the angle outputs whose errors wrap, gravity, and per
    arm its joints as Pinocchio reads its URDF (:func:`_arm_lines`), the tool frame and
    the world transform; for a closed chain the object, the grasps, the internal
    wrench commands (or ``free`` with the load weights); torque limits when set.
    """
    c = system.controller
    ch = design_channel(2, c.zeta, c.omega_n, c.lq)
    K = np.asarray(ch.k, float) + np.asarray(ch.gain_at(0.0), float)
    angles, _ = output_layout(system)
    lines = ["# mac reference configuration (mac.harness.bench.write_reference_config)",
             f"formulation {c.formulation}", f"orientation {system.task.orientation}",
             f"gains {_row(K)}", f"angles {' '.join(str(int(a)) for a in angles)}",
             f"gravity {_row(system.gravity)}",
             f"null_damping {float(getattr(c.options, 'null_damping', NULL_DAMPING)):.17g}"]
    if c.options.torque_limits is not None:
        lines.append(f"torque_limits {_row(c.options.torque_limits)}")
    closed = formulation(system).holds_object
    internal = c.options.internal_wrench if closed else {}
    if closed:
        o = system.object
        lines.append(f"object {_row([o.mass, *np.ravel(o.com), *np.ravel(o.inertia)])}")
        if internal == "free":
            lines += ["internal free",
                      f"load_weights {_row(np.broadcast_to(np.asarray(c.options.load_weights, float), (system.nq,)))}"]
    for arm in system.arms:
        lines += [f"arm {arm.name}", *_arm_lines(arm, system.gravity, folder)]
        if closed:
            lines.append(f"grasp {_row(system.object.grasps[arm.name])}")
            if internal != "free":
                lines.append(f"wrench {_row(internal.get(arm.name, np.zeros(6)) if internal else np.zeros(6))}")
    path = folder / "reference.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def reference_torques(exe: Path, config: Path, q, qd, yd, yd_dot, yd_ddot) -> np.ndarray:
    """The reference's torques at states (rows of q, qd, yd, yd_dot, yd_ddot; t = 0), (N, nq)."""
    rows = np.hstack([np.atleast_2d(np.asarray(x, float)) for x in (q, qd, yd, yd_dot, yd_ddot)])
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        f.write("\n".join(_row(r) for r in rows) + "\n")
    try:
        r = subprocess.run([str(exe), str(config), "--check", f.name], capture_output=True, text=True)
    finally:
        os.unlink(f.name)
    if r.returncode != 0:
        raise ReferenceUnavailable(f"the reference failed: {r.stderr.strip()[-800:]}")
    return np.array([[float(v) for v in line.split()] for line in r.stdout.splitlines() if line.strip()])


def _callgrind(exe: Path, fn: str, ticks: int) -> float | None:
    """Instructions per tick of `fn` (its calls included) over the bench's ticks + warm-up."""
    if shutil.which("valgrind") is None:
        return None
    out = exe.with_suffix(".cg")
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        f"--toggle-collect={fn}", str(exe), str(ticks), "1"],
                       capture_output=True, text=True)
    if r.returncode != 0 or not out.exists():
        return None
    m = re.search(r"^(?:summary|totals):\s+(\d+)", out.read_text(), re.M)
    return int(m.group(1)) / (ticks + ticks // 10) if m else None


def bench(system: System, *, iterations: int = 200000, anchor: bool = True, rounds: int = 3,
          log=print) -> BenchResult:
    """Compile `system`, time its step in C, and run the Pinocchio reference beside it,
    alternating the two `rounds` times (each run itself the median of 7 batches).

    A law without ``<name>_step`` is timed through ``<name>_step_x`` (as csrc/mac_bench.c
    does); the reference computes the rigid torque-driven laws only, so it is not run for
    the voltage and flexible-joint laws (``no_reference`` says so; no ratio)."""
    with tempfile.TemporaryDirectory(prefix="mac-bench-") as tmp:
        tmp = Path(tmp)
        res = compile_stages(system, tmp / "out", log=lambda m: None)
        cdir = tmp / "out" / "c"
        meta = json.loads((tmp / "out" / "controller.json").read_text())
        # <name>_step exists for relative degree 2 with x = [q, qd] (csrc/mac_driver.h)
        has_step = all(int(r) == 2 for r in meta["relative_degree"]) and len(meta["state_names"]) == 2 * system.nq \
            and not meta["nmeas"]
        entry = "step" if has_step else "step_x"
        act = actuation(system)
        no_reference = None
        if act != "torque":
            no_reference = (f"the reference in csrc/reference computes rigid torque-driven laws only; "
                            f"this law's actuation is {act}")
            anchor = False
        elif system.object is not None and system.object.hinges:
            no_reference = ("the reference in csrc/reference has no hinge grasps (their passive joints "
                            "and 5-D load distribution)")
            anchor = False
        elif meta.get("law") == "direct":
            no_reference = ("the reference in csrc/reference computes the exact linearizing laws; this "
                            "one is a sliding-mode law (time the closed chain without the surface beside it)")
            anchor = False
        elif meta["nmeas"]:
            no_reference = ("the reference in csrc/reference computes the task-space law without "
                            "contact; time the system without task.force beside it")
            anchor = False

        def build(exe: Path, flags: list[str]) -> Path:
            run_compiler([*compiler_command(), *flags, *driver_defines(system.name), "-I", cdir, CSRC / "mac_bench.c",
                          *sorted(cdir.glob("*.c")), "-o", exe, "-lm"], tmp)
            return exe

        exe = build(tmp / "bench", BENCH_FLAGS)

        said = []

        def ours() -> float:
            r = subprocess.run([str(exe), str(iterations)], capture_output=True, text=True, check=True)
            st = re.search(r"status_or=(\d+)", r.stdout)
            if st and int(st.group(1)) and not said:  # a damped, held or clipped path was timed too
                said.append(log(f"{system.name}: the timed ticks' status bits {int(st.group(1))} (not only "
                                "the exact law)"))
            return float(re.search(r"step_tick_us=([\d.]+)", r.stdout).group(1))

        # valgrind decodes no AVX-512: count instructions of a build without -march=native
        instr = _callgrind(build(tmp / "bench_cg", [f for f in BENCH_FLAGS if f != "-march=native"]),
                           f"{system.name}_{entry}", 2000)
        anchor_us = step_us = None
        mine, theirs = [], []
        ref = None
        if anchor:
            try:
                ref = [str(reference_binary()), str(write_reference_config(system, tmp)), str(iterations)]
            except ReferenceUnavailable as exc:
                log(f"no Pinocchio reference: {exc}")
        if ref is not None:
            # both sides alternate `rounds` times; medians, so that a slow spell of the
            # machine does not fall on one side only
            for _ in range(rounds):
                mine.append(ours())
                a = subprocess.run(ref, capture_output=True, text=True)
                m = re.search(r"reference_tick_us=([\d.]+)", a.stdout)
                if not m:
                    log(f"the Pinocchio reference did not run: {a.stderr.strip()[-400:]}")
                    break
                theirs.append(float(m.group(1)))
            step_us = float(np.median(mine))
            anchor_us = float(np.median(theirs)) if theirs else None
        if step_us is None:
            step_us = float(np.median([ours() for _ in range(rounds)]))
    rounds_ratio = [t / m for m, t in zip(mine, theirs)] if anchor_us is not None else []
    return BenchResult(system.name, step_us, anchor_us, instr, dict(res.timings), rounds_ratio, entry=entry,
                       real=system.codegen.real, no_reference=no_reference)
