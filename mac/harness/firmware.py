"""A minimal firmware image of a controller, run on an emulated Cortex-M4F (QEMU MPS2-AN386).

The image is the controller (``<name>_control.c``, ``<name>_runtime.c``), the startup and
linker script of ``csrc/firmware/``, and a main that feeds stored states to ``<name>_step``
and prints the torques through semihosting.  Used by the tests to compare the chip's
torques with the host build's.
"""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

from ..build import CROSS_CC, driver_defines, optimize_flag, run_compiler, target_cflags
from ..files import CSRC

__all__ = ["build_image", "run_image", "write_states", "write_states_x"]

QEMU = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-semihosting-config",
        "enable=on,target=native", "-kernel"]


def _literal(real: str):
    """A C literal of the value the host binding hands the controller: a float build's value is
    rounded to single precision first (as ctypes does), then printed with the 9 significant
    digits that give that float back.  (Printing the double with 10 digits and letting the C
    compiler round the decimal differed by one ulp where the double lies near the midpoint of
    two floats: about 1 value in 1000, and the flexible-joint law's torque moves by
    K x 1 ulp of theta, 1e-2 N m on the UR5.)"""
    if real == "float":
        return lambda v: f"{float(np.float32(v)):.8e}f"
    return lambda v: f"{v:.17e}"


def write_states(path: Path, real: str, t, q, qd, yd, ydd, yddd) -> None:
    """``states.h``: the stored inputs of the firmware main, one row per tick."""
    lit = _literal(real)

    def arr(name, rows):
        rows = np.atleast_2d(np.asarray(rows, dtype=float))
        body = ",\n".join("  {" + ", ".join(lit(v) for v in r) + "}" for r in rows)
        return f"static const mac_real {name}[{rows.shape[0]}][{rows.shape[1]}] = {{\n{body}\n}};\n"
    tt = ", ".join(lit(v) for v in np.asarray(t, dtype=float))
    path.write_text(f"#define MAC_STATES {len(t)}\nstatic const mac_real mac_t[{len(t)}] = {{{tt}}};\n"
                    + arr("mac_q", q) + arr("mac_qd", qd) + arr("mac_yd", yd) + arr("mac_ydd", ydd)
                    + arr("mac_yddd", yddd))


def write_states_x(path: Path, real: str, t, x, ref, meas=None) -> None:
    """``states.h`` for ``<name>_step_x``: per tick the state x (nx,), the references
    (nref,: ny rows of rmax + 1 values, row-major) and, for a law that reads sensors, their
    values meas (nmeas,)."""
    lit = _literal(real)

    def arr(name, rows):
        rows = np.asarray(rows, dtype=float).reshape(len(t), -1)
        body = ",\n".join("  {" + ", ".join(lit(v) for v in r) + "}" for r in rows)
        return f"static const mac_real {name}[{rows.shape[0]}][{rows.shape[1]}] = {{\n{body}\n}};\n"
    tt = ", ".join(lit(v) for v in np.asarray(t, dtype=float))
    path.write_text(f"#define MAC_STATES {len(t)}\n#define MAC_STATES_X 1\n"
                    + ("#define MAC_STATES_MEAS 1\n" if meas is not None else "")
                    + f"static const mac_real mac_t[{len(t)}] = {{{tt}}};\n" + arr("mac_x", x) + arr("mac_ref", ref)
                    + (arr("mac_meas", meas) if meas is not None else ""))


def build_image(outdir: Path, work: Path, target: str = "cortex-m4f") -> Path:
    """Link the firmware image ``work/firmware.elf`` (states.h must be in `work`)."""
    outdir, work = Path(outdir), Path(work)
    meta = json.loads((outdir / "controller.json").read_text())
    name = meta["name"]
    fw = CSRC / "firmware"
    cdir = (outdir / "c").resolve()
    srcs = [fw / "startup.c", fw / "main.c", cdir / f"{name}_control.c", cdir / f"{name}_runtime.c"]
    elf = work / "firmware.elf"
    run_compiler([CROSS_CC, *target_cflags(target, optimize_flag(meta)), *driver_defines(name), "-I", cdir, "-I", work.resolve(),
                  "--specs=rdimon.specs", "-nostartfiles", "-T", fw / "mps2.ld",
                  "-Wl,--gc-sections", *srcs, "-o", elf.resolve(), "-lm"], work)
    return elf


def run_image(elf: Path, timeout: float = 120.0) -> list[tuple[int, np.ndarray]]:
    """Run the image under QEMU; returns (status, torques) per stored tick."""
    r = subprocess.run([*QEMU, str(elf)], capture_output=True, text=True, timeout=timeout)
    lines = r.stdout.strip().splitlines()
    if not lines or lines[-1] != "done":
        raise RuntimeError(f"firmware did not finish: {r.stdout[-500:]}{r.stderr[-500:]}")
    return [(int(l.split()[0]), np.array([float(v) for v in l.split()[1:]])) for l in lines[:-1]]
