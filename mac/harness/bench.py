"""`mac bench`: per-tick time of the generated ``<name>_step`` in C, beside Pinocchio.

The controller is compiled with the flags of the Pinocchio reference in
``shared/anchors/run.sh`` (``-O3 -march=native``) and timed by ``csrc/mac_bench.c`` (median
of repeated batches); the reference computes the same task-space feedback linearization
with Pinocchio's C++ algorithms and is run in the same invocation, so the ratio compares
like with like on this machine.  A DH arm is handed to the reference as a URDF written from
its chain.  ``valgrind --tool=callgrind`` counts the instructions of one tick when valgrind
is installed (repeatable, unlike times).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..build import compiler, driver_defines, run_compiler
from ..describe import Arm, System
from ..emit import CSRC
from ..model import euler_zyx

__all__ = ["BenchResult", "bench", "find_anchors", "write_urdf"]

BENCH_FLAGS = ["-std=c99", "-O3", "-march=native", "-DNDEBUG"]


@dataclass
class BenchResult:
    """Timings of one system (microseconds per tick, seconds per compile stage)."""
    name: str
    step_us: float
    anchor_us: float | None
    instructions: float | None
    stages: dict[str, float] = field(default_factory=dict)
    round_ratios: list[float] = field(default_factory=list)

    @property
    def ratio(self) -> float | None:
        """Pinocchio time / mac time (> 1: mac is faster)."""
        return None if self.anchor_us is None else self.anchor_us / self.step_us

    def summary(self) -> str:
        parts = [f"{self.name}: <name>_step {self.step_us:.3f} us/tick"]
        if self.instructions is not None:
            parts.append(f"{self.instructions:,.0f} instructions/tick (callgrind)")
        if self.anchor_us is not None:
            spread = (f" (rounds {min(self.round_ratios):.2f}-{max(self.round_ratios):.2f}x)"
                      if len(self.round_ratios) > 1 else "")
            parts.append(f"Pinocchio reference {self.anchor_us:.3f} us/tick, ratio {self.ratio:.2f}x{spread}")
        parts.append("compile " + ", ".join(f"{k} {v:.2f} s" for k, v in self.stages.items()))
        return "; ".join(parts)


def find_anchors(start: Path | None = None) -> Path | None:
    """The ``shared/anchors`` folder: $MAC_ANCHORS, else beside a parent of the repository."""
    if os.environ.get("MAC_ANCHORS"):
        return Path(os.environ["MAC_ANCHORS"])
    here = (start or Path(__file__)).resolve()
    for p in here.parents:
        cand = p / "shared" / "anchors" / "run.sh"
        if cand.is_file():
            return cand.parent
    return None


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


def _callgrind(exe: Path, name: str, ticks: int) -> float | None:
    if shutil.which("valgrind") is None:
        return None
    out = exe.with_suffix(".cg")
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        f"--toggle-collect={name}_step", str(exe), str(ticks), "1"],
                       capture_output=True, text=True)
    if r.returncode != 0 or not out.exists():
        return None
    m = re.search(r"^(?:summary|totals):\s+(\d+)", out.read_text(), re.M)
    return int(m.group(1)) / (ticks + ticks // 10) if m else None


def bench(system: System, *, iterations: int = 200000, anchor: bool = True, rounds: int = 3,
          log=print) -> BenchResult:
    """Compile `system`, time its step in C, and run the Pinocchio reference beside it,
    alternating the two `rounds` times (each run itself the median of 7 batches)."""
    from ..compiler import compile_stages

    with tempfile.TemporaryDirectory(prefix="mac-bench-") as tmp:
        tmp = Path(tmp)
        res = compile_stages(system, tmp / "out", log=lambda m: None)
        cdir = tmp / "out" / "c"
        def build(exe: Path, flags: list[str]) -> Path:
            run_compiler([compiler(), *flags, *driver_defines(system.name), "-I", cdir, CSRC / "mac_bench.c",
                          *sorted(cdir.glob("*.c")), "-o", exe, "-lm"], tmp)
            return exe

        exe = build(tmp / "bench", BENCH_FLAGS)

        def ours() -> float:
            r = subprocess.run([str(exe), str(iterations)], capture_output=True, text=True, check=True)
            return float(re.search(r"step_tick_us=([\d.]+)", r.stdout).group(1))

        # valgrind decodes no AVX-512: count instructions of a build without -march=native
        instr = _callgrind(build(tmp / "bench_cg", [f for f in BENCH_FLAGS if f != "-march=native"]),
                           system.name, 2000)
        anchor_us = step_us = None
        anchors = find_anchors() if anchor else None
        closed = system.controller.formulation == "closed_chain"
        if anchors is not None and (len(system.arms) == 1 or closed):
            # the reference takes one arm's URDF (m identical arms for a closed chain)
            arm = system.arms[0]
            if arm.urdf is not None and arm.urdf_root is None and np.allclose(arm.tool, np.eye(4)):
                urdf, tip = arm.urdf, arm.urdf_tip
            else:
                urdf = tmp / "arm.urdf"
                tip = write_urdf(arm, urdf)
            cmd = ["bash", str(anchors / "run.sh"), str(urdf), tip, str(iterations)]
            cmd += [str(len(system.arms))] if closed else []
            # both sides alternate `rounds` times; medians, so that a slow spell of the
            # machine does not fall on one side only
            mine, theirs = [], []
            for _ in range(rounds):
                mine.append(ours())
                a = subprocess.run(cmd, capture_output=True, text=True)
                m = re.search(r"(?:taskspace|closedchain)_tick_us=([\d.]+)", a.stdout)
                if not m:
                    log(f"the Pinocchio reference did not run: {a.stderr.strip()[-400:]}")
                    break
                theirs.append(float(m.group(1)))
            step_us = float(np.median(mine))
            anchor_us = float(np.median(theirs)) if theirs else None
        elif anchor and anchors is None:
            log("shared/anchors not found (set MAC_ANCHORS): no Pinocchio reference")
        if step_us is None:
            step_us = float(np.median([ours() for _ in range(rounds)]))
    rounds_ratio = [t / m for m, t in zip(mine, theirs)] if anchor_us is not None else []
    return BenchResult(system.name, step_us, anchor_us, instr, dict(res.timings), rounds_ratio)
