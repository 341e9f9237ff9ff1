"""Stage 6, build: compile the generated C and load it into Python.

The sources of ``OUTDIR/c/`` are compiled with the firmware flags (C99, ``-Wall -Wextra
-Wpedantic -Werror``) into one shared library, ``OUTDIR/lib/_mac_<name>_<hash>.so``, named by
the hash of its sources so that two different builds never share a name inside one process
(``dlopen`` caches by path).  :class:`Controller` binds it with :mod:`ctypes`: the library
has a plain C API (no Python headers needed), and ctypes ships with Python, so nothing is
hand-written where a library exists.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["BuildError", "CFLAGS", "build_shared", "Controller", "driver_defines", "load", "target_cflags"]

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


def target_cflags(target: str, opt: str = "-O2") -> list[str]:
    """The firmware flags (CFLAGS) for a cross target of TARGETS, at optimization `opt`."""
    return [*TARGETS[target], *(f for f in CFLAGS if not f.startswith("-O")), opt]


def driver_defines(name: str) -> list[str]:
    """-D flags that point the drivers in csrc/ (bench, fuzz, firmware main) at controller `name`."""
    return [f"-DMAC_BENCH_NAME={name}", f"-DMAC_BENCH_UPPER={name.upper()}", f'-DMAC_BENCH_HEADER="{name}.h"']


class BuildError(RuntimeError):
    """A failed compiler run: carries the command, the folder (kept) and stderr."""

    def __init__(self, command: Sequence[str], folder: Path, stderr: str) -> None:
        self.command, self.folder, self.stderr = list(command), Path(folder), stderr
        super().__init__(f"build failed in {folder}:\n$ {' '.join(map(str, command))}\n{stderr}")


def compiler() -> str:
    """The C compiler: $CC, else cc."""
    return os.environ.get("CC") or shutil.which("cc") or "gcc"


def run_compiler(cmd: Sequence[str], folder: Path) -> None:
    """Run a compiler command; raise :class:`BuildError` with its stderr on failure."""
    r = subprocess.run([str(c) for c in cmd], cwd=folder, capture_output=True, text=True)
    if r.returncode != 0:
        raise BuildError(cmd, folder, r.stderr + r.stdout)


def build_shared(cdir: Path, libdir: Path, name: str, extra_flags: Sequence[str] = ()) -> Path:
    """Compile every ``.c`` of `cdir` into a shared library in `libdir`.

    Returns
    -------
    Path
        ``libdir/_mac_<name>_<hash>.so``.
    """
    sources = sorted(Path(cdir).glob("*.c"))
    h = hashlib.sha256()
    for p in sorted(Path(cdir).iterdir()):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    libdir.mkdir(parents=True, exist_ok=True)
    out = libdir / f"_mac_{name}_{h.hexdigest()[:16]}.so"
    if not out.exists():
        run_compiler([compiler(), *CFLAGS, *extra_flags, "-fPIC", "-shared", "-o", out.resolve(),
                      *[s.resolve() for s in sources], "-lm"], Path(cdir))
    return out


class Controller:
    """The compiled controller of an output folder, behind the methods of the contract.

    Parameters
    ----------
    outdir : path
        A folder written by :func:`mac.compile` (``c/``, ``lib/``, ``controller.json``).

    Notes
    -----
    Model methods (``mass_matrix``, ``bias``, ``gravity``, ``output``, ``output_jacobian``,
    ``output_drift``, ``tip_pose``) call the generated C of ``<name>_model.c``;
    ``alpha``, ``beta``, ``transform`` and ``step`` call the runtime.  ``last_status`` holds
    the status bits of the last runtime call (0 = ok; see ``status_codes``); on a non-finite
    input or a singular output map alpha, beta and z come back as zeros with the bit set.
    """

    def __init__(self, outdir: str | os.PathLike) -> None:
        self.outdir = Path(outdir)
        meta_path = self.outdir / "controller.json"
        if not meta_path.is_file():
            raise FileNotFoundError(f"{self.outdir} holds no compiled controller (controller.json missing)")
        self.meta = json.loads(meta_path.read_text())
        m = self.meta
        self.name, self.nq, self.ny, self.nu, self.nz = m["name"], m["nq"], m["ny"], m["nu"], m["nz"]
        self.status_codes = m["status"]
        self.arms = m["arms"]
        lib = build_shared(self.outdir / "c", self.outdir / "lib", self.name)
        self.library = lib
        self._lib = ctypes.CDLL(str(lib.resolve()))
        self._real = ctypes.c_float if m["real"] == "float" else ctypes.c_double
        self._np = np.float32 if m["real"] == "float" else np.float64
        R = ctypes.POINTER(self._real)
        fn = lambda s: getattr(self._lib, f"{self.name}_{s}")
        fn("work_size").restype = ctypes.c_size_t
        self._work = ctypes.create_string_buffer(int(fn("work_size")()))
        self._step = fn("step")
        self._step.argtypes = [ctypes.c_void_p, self._real, R, R, R, R, R, R]
        self._step.restype = ctypes.c_int
        self._feedback = fn("feedback")
        self._feedback.argtypes = [ctypes.c_void_p, R, R, R, R, R]
        self._feedback.restype = ctypes.c_int
        self._init = fn("init")
        self._init.argtypes = [ctypes.c_void_p]
        self._model: dict[str, tuple] = {}
        for fname, info in m["model_functions"].items():
            f = getattr(self._lib, fname)
            f.restype = ctypes.c_int
            f.argtypes = [ctypes.POINTER(R), ctypes.POINTER(R), ctypes.POINTER(ctypes.c_int), R, ctypes.c_int]
            iw = (ctypes.c_int * info["sz_iw"])()
            w = (self._real * info["sz_w"])()
            self._model[fname[len(self.name) + 1:]] = (f, info, iw, w)
        self.last_status = 0
        self.reset()

    # ------------------------------------------------------------------ plumbing
    def _arr(self, x, n: int):
        a = np.ascontiguousarray(np.asarray(x, dtype=self._np).reshape(-1))
        if a.size != n:
            raise ValueError(f"expected {n} values, got {a.size}")
        return a

    def _ptr(self, a: np.ndarray):
        return a.ctypes.data_as(ctypes.POINTER(self._real))

    def _call_model(self, key: str, *args) -> list[np.ndarray]:
        f, info, iw, w = self._model[key]
        R = ctypes.POINTER(self._real)
        ins = [self._arr(a, n) for a, n in zip(args, [self.nq, self.nq])]
        outs = [np.zeros(int(np.prod(s)), dtype=self._np) for s in info["out_shapes"]]
        arg = (R * max(info["sz_arg"], 1))(*[self._ptr(a) for a in ins])
        res = (R * max(info["sz_res"], 1))(*[self._ptr(o) for o in outs])
        if f(arg, res, iw, w, 0) != 0:
            raise RuntimeError(f"{self.name}_{key} failed")
        return [o.reshape(s[::-1]).T.astype(float) for o, s in zip(outs, info["out_shapes"])]

    # ------------------------------------------------------------------ the contract
    def reset(self) -> None:
        """Re-initialize the work struct (drops the held torque)."""
        self._init(self._work)
        self.last_status = 0

    def step(self, t: float, q, qd, yd, yd_dot, yd_ddot) -> np.ndarray:
        """Joint torques for the state (q, qd) and the references at time t (s); the status
        bits go to ``last_status``."""
        q, qd = self._arr(q, self.nq), self._arr(qd, self.nq)
        yd, ydd, yddd = self._arr(yd, self.ny), self._arr(yd_dot, self.ny), self._arr(yd_ddot, self.ny)
        tau = np.zeros(self.nu, dtype=self._np)
        self.last_status = int(self._step(self._work, float(t), self._ptr(q), self._ptr(qd), self._ptr(yd),
                                          self._ptr(ydd), self._ptr(yddd), self._ptr(tau)))
        return tau.astype(float)

    def _fb(self, q, qd):
        q, qd = self._arr(q, self.nq), self._arr(qd, self.nq)
        alpha = np.zeros(self.nu, dtype=self._np)
        beta = np.zeros(self.nu * self.ny, dtype=self._np)
        z = np.zeros(self.nz, dtype=self._np)
        self.last_status = int(self._feedback(self._work, self._ptr(q), self._ptr(qd), self._ptr(alpha),
                                              self._ptr(beta), self._ptr(z)))
        return alpha.astype(float), beta.reshape(self.ny, self.nu).T.astype(float), z.astype(float)

    def alpha(self, q, qd) -> np.ndarray:
        """alpha(x), shape (nu,)."""
        return self._fb(q, qd)[0]

    def beta(self, q, qd) -> np.ndarray:
        """beta(x), shape (nu, ny)."""
        return self._fb(q, qd)[1]

    def transform(self, q, qd) -> np.ndarray:
        """z = T(x), shape (nz,): per output [y_i, y_i']."""
        return self._fb(q, qd)[2]

    def mass_matrix(self, q) -> np.ndarray:
        return self._call_model("mass_matrix", q)[0]

    def bias(self, q, qd) -> np.ndarray:
        return self._call_model("bias", q, qd)[0].ravel()

    def gravity(self, q) -> np.ndarray:
        return self._call_model("gravity", q)[0].ravel()

    def output(self, q) -> np.ndarray:
        return self._call_model("output", q)[0].ravel()

    def output_jacobian(self, q) -> np.ndarray:
        return self._call_model("output_jacobian", q)[0]

    def output_drift(self, q, qd) -> np.ndarray:
        return self._call_model("output_drift", q, qd)[0].ravel()

    def tip_pose(self, q, arm: str | int = 0) -> np.ndarray:
        i = self.arms.index(arm) if isinstance(arm, str) else arm
        return self._call_model("tip_pose", q)[i]


def load(outdir: str | os.PathLike) -> Controller:
    """Load a compiled controller folder (builds its library if it is missing)."""
    return Controller(outdir)


# ----------------------------------------------------------------------------- Cortex-M

TARGETS = {
    "cortex-m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
}
CROSS_CC = "arm-none-eabi-gcc"


def cross_compile(outdir: str | os.PathLike, target: str = "cortex-m4f", opt: str = "-O2") -> dict:
    """Compile ``OUTDIR/c/`` for a microcontroller and measure the controller's footprint.

    Objects go to ``OUTDIR/<target>/``.  The controller is ``<name>_control.o`` and
    ``<name>_runtime.o``; ``<name>_model.o`` (model functions for checks) is reported apart.

    Returns
    -------
    dict
        ``flash`` (.text + .rodata, bytes), ``ram`` (.data + .bss + the work struct), ``work``
        (sizeof the work struct), ``model_flash``, per-object section sizes and the flags.
    """
    outdir = Path(outdir)
    meta = json.loads((outdir / "controller.json").read_text())
    name = meta["name"]
    flags = [*target_cflags(target, opt), "-ffunction-sections", "-fdata-sections"]
    if shutil.which(CROSS_CC) is None:
        raise BuildError([CROSS_CC], outdir, f"{CROSS_CC} not found: apt-get install gcc-arm-none-eabi "
                                             "libnewlib-arm-none-eabi")
    obj_dir = outdir / target
    obj_dir.mkdir(exist_ok=True)
    cdir = outdir / "c"
    sizes = {}
    for src in sorted(cdir.glob("*.c")):
        obj = obj_dir / (src.stem + ".o")
        run_compiler([CROSS_CC, *flags, "-c", src.resolve(), "-o", obj.resolve()], cdir)
        out = subprocess.run(["arm-none-eabi-size", "-A", str(obj)], capture_output=True, text=True, check=True).stdout
        sec = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
        for line in out.splitlines():
            m = re.match(r"^\.(text|rodata|data|bss)\S*\s+(\d+)", line)
            if m:
                sec[m.group(1)] += int(m.group(2))
        sizes[src.stem] = sec
    probe = obj_dir / "work_size.c"
    probe.write_text(f'#include "{name}.h"\nchar mac_work_bytes[sizeof({name}_work)];\n')
    run_compiler([CROSS_CC, *flags, "-I", cdir.resolve(), "-c", probe.resolve(), "-o", (obj_dir / "work_size.o").resolve()], cdir)
    nm = subprocess.run(["arm-none-eabi-nm", "-S", str(obj_dir / "work_size.o")], capture_output=True, text=True, check=True).stdout
    work = int(nm.split()[1], 16)
    ctrl = [sizes[f"{name}_control"], sizes[f"{name}_runtime"]]
    return {"target": target, "flags": flags, "work": work,
            "flash": sum(s["text"] + s["rodata"] for s in ctrl),
            "ram": sum(s["data"] + s["bss"] for s in ctrl) + work,
            "model_flash": sizes[f"{name}_model"]["text"] + sizes[f"{name}_model"]["rodata"],
            "objects": sizes}
