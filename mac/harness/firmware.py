"""A minimal firmware image of a controller, run on an emulated Cortex-M4F (QEMU MPS2-AN386).

The image is the controller (``<name>_control.c``, ``<name>_runtime.c``), the startup and
linker script of ``csrc/firmware/``, and a main that feeds stored states to ``<name>_step``
and prints the torques through semihosting.  Used by the tests to compare the chip's
torques with the host build's, and by ``mac compile --target cortex-m4f`` and
benchmarks/target_tick.py to count the instructions of one tick on the emulated chip
(:func:`tick_instructions`).
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..build import CROSS_CC, driver_defines, optimize_flag, run_compiler, target_cflags
from ..files import CSRC

__all__ = ["build_image", "run_image", "run_example", "ICOUNT", "write_states", "write_states_x", "count_calls", "tick_states",
           "tick_instructions", "tick_budget", "tick_summary", "long_instructions", "have_qemu", "CLOCK_HZ", "HEADROOM"]

#: the Cortex-M4F clock the tick time is quoted at (an STM32F4's 168 MHz) and the share of each
#: control period the tick may take (50 % headroom)
CLOCK_HZ = 168e6
HEADROOM = 0.5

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


def build_image(outdir: Path, work: Path, target: str = "cortex-m4f", defines: tuple[str, ...] = (),
                main: str = "main.c") -> Path:
    """Link the firmware image ``work/firmware.elf`` (states.h must be in `work`); `defines`
    go to the compiler (``-DMAC_TICK_COUNT``: main prints the status only, so that an
    instruction trace holds little beyond the ticks); `main` is the file of csrc/firmware/
    holding main() (``example_tick.c``: :func:`run_example`)."""
    outdir, work = Path(outdir), Path(work)
    meta = json.loads((outdir / "controller.json").read_text())
    name = meta["name"]
    fw = CSRC / "firmware"
    cdir = (outdir / "c").resolve()
    srcs = [fw / "startup.c", fw / main, cdir / f"{name}_control.c", cdir / f"{name}_runtime.c"]
    elf = work / "firmware.elf"
    run_compiler([CROSS_CC, *target_cflags(target, optimize_flag(meta)), *driver_defines(name), *defines,
                  "-I", cdir, "-I", work.resolve(),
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


#: QEMU's instruction counter for the example firmware: each instruction 2^3 = 8 ns of the
#: virtual clock (deterministic time, the SysTick's 25 MHz count every 5 instructions), and
#: the clock warped over WFI's sleep (no host time in the run)
ICOUNT = ["-icount", "shift=3,sleep=off"]


def run_example(outdir: Path, work: Path, t, x, refs, rate: float = 1000.0,
                timeout: float = 300.0) -> tuple[list[tuple[int, np.ndarray]], dict]:
    """Build and run the example firmware (``csrc/firmware/example_tick.c``: SysTick at `rate`
    Hz calling ``<name>_step_x`` on the feedback struct a simulated driver fills from the
    stored states) on the emulated Cortex-M4F.

    Parameters
    ----------
    outdir : Path
        A compiled controller (no sensors: ``meas`` is not stored).
    work : Path
        An empty folder for states.h and the image.
    t : array (n,), s; x : array (n, nx); refs : array (n, ny, rmax + 1)
        The driver's samples, one per tick.
    rate : float
        The control rate, Hz (a divisor of the 25 MHz core clock).

    Returns
    -------
    ticks : list of (int, ndarray (nu,))
        The command struct after each tick: status and torques.
    worst : dict
        The last line: ``counts`` (the worst tick in SysTick counts), ``period`` (counts per
        period), ``core_hz``, ``rate``, ``ticks``, ``stale``.
    """
    outdir, work = Path(outdir), Path(work)
    meta = json.loads((outdir / "controller.json").read_text())
    real = "float" if "typedef float" in (outdir / "c" / f"{meta['name']}.h").read_text() else "double"
    write_states_x(work / "states.h", real, t, x, refs)
    elf = build_image(outdir, work, defines=(f"-DMAC_RATE_HZ={int(rate)}u",), main="example_tick.c")
    r = subprocess.run([*QEMU[:-1], *ICOUNT, "-kernel", str(elf)], capture_output=True, text=True, timeout=timeout)
    lines = r.stdout.strip().splitlines()
    m = re.match(r"worst tick (\d+) SysTick counts of (\d+) per period \((\d+) Hz core clock, (\d+) Hz rate\), "
                 r"(\d+) ticks, (\d+) stale$", lines[-2] if len(lines) > 1 else "")
    if not lines or lines[-1] != "done" or m is None:
        raise RuntimeError(f"example firmware did not finish: {r.stdout[-500:]}{r.stderr[-500:]}")
    worst = dict(zip(("counts", "period", "core_hz", "rate", "ticks", "stale"), map(int, m.groups())))
    return [(int(l.split()[0]), np.array([float(v) for v in l.split()[1:]])) for l in lines[:-2]], worst


def _symbols(elf: Path) -> dict[str, tuple[int, int]]:
    """(address, size) of each function of `elf` (``arm-none-eabi-nm -S``; the Thumb bit cleared)."""
    out = subprocess.run(["arm-none-eabi-nm", "-S", str(elf)], capture_output=True, text=True, check=True).stdout
    syms = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 4 and f[2] in "tT":
            syms[f[3]] = (int(f[0], 16) & ~1, int(f[1], 16))
    return syms


def long_instructions(elf: Path) -> set[int]:
    """Addresses of the instructions of `elf` that take 14 cycles on the Cortex-M4F (VDIV.F32
    and VSQRT.F32; Cortex-M4 TRM, table 7-1), from ``arm-none-eabi-objdump -d``."""
    out = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    pcs = set()
    for line in out.splitlines():
        f = line.split("\t")
        # "    1a2:\tee80 0a20 \tvdiv.f32\ts0, s0, s1"
        if len(f) >= 3 and f[0].strip().endswith(":") and f[2].strip().split(".")[0] in ("vdiv", "vsqrt"):
            pcs.add(int(f[0].strip()[:-1], 16))
    return pcs


def _one_insn_per_block() -> list[str]:
    """QEMU's option for one instruction per translation block: ``-singlestep`` up to 8.0,
    ``-accel tcg,one-insn-per-tb=on`` from 8.1 (which deprecated the former)."""
    out = subprocess.run([QEMU[0], "--version"], capture_output=True, text=True).stdout
    m = re.search(r"version (\d+)\.(\d+)", out)
    if m and (int(m.group(1)), int(m.group(2))) >= (8, 1):
        return ["-accel", "tcg,one-insn-per-tb=on"]
    return ["-singlestep"]


def count_calls(elf: Path, function: str, caller: str = "main", timeout: float = 300.0,
                log: Path | None = None, marked: set[int] | None = None):
    """The instructions executed by each call of `function` from `caller` in the image `elf`
    on the emulated Cortex-M4F.

    QEMU runs the image with one instruction per translation block (``-singlestep``; from
    QEMU 8.1 ``-accel tcg,one-insn-per-tb=on``) and
    logs every block it executes (``-d exec,nochain``: no chaining of blocks, so that every
    execution is logged): one log line per executed instruction, deterministic (no timer, no
    host time).  A call counts from the first instruction of `function` up to the return into
    `caller`: `function`'s own instructions and all it calls (libm included), its ``bx lr``
    or ``pop {pc}`` too; not the caller's argument set-up and ``bl``.  A skipped instruction
    of an IT block counts (the M4 issues it).

    Parameters
    ----------
    elf : Path
        An image of :func:`build_image` (or any image linked with csrc/firmware/).
    function, caller : str
        Function names of the image; `caller` must call `function` directly.
    log : Path, optional
        Where QEMU writes its trace (deleted afterwards); default beside `elf`.

    marked : set of int, optional
        Addresses (e.g. :func:`long_instructions`) whose executions are counted apart too.

    Returns
    -------
    numpy.ndarray, shape (ncalls,), int
        Instructions per call, in call order; with `marked` also the executions of the marked
        instructions per call, shape (ncalls,).
    """
    elf = Path(elf)
    marks = marked or set()
    syms = _symbols(elf)
    for f in (function, caller):
        if f not in syms:
            raise RuntimeError(f"{elf}: no function {f}")
    entry = syms[function][0]
    lo, size = syms[caller]
    log = Path(log) if log is not None else elf.with_suffix(".trace")
    try:
        trace = [*_one_insn_per_block(), "-d", "exec,nochain", "-D", str(log)]
        r = subprocess.run([*QEMU[:-1], *trace, "-kernel", str(elf)],
                           capture_output=True, text=True, timeout=timeout)
        if not r.stdout.strip().endswith("done"):
            raise RuntimeError(f"firmware did not finish: {r.stdout[-500:]}{r.stderr[-500:]}")
        counts, hits, n, m = [], [], -1, 0  # n < 0: outside a call
        with open(log) as fh:
            for line in fh:
                # "Trace 0: 0x... [flags/pc/cs_base/cflags] symbol": the pc is the second field
                b = line.find("[")
                fields = line[b + 1:].split("/", 2) if b >= 0 else ()
                if len(fields) < 2:  # not a block's line (an interrupt's, say)
                    continue
                pc = int(fields[1], 16)
                if n < 0:
                    if pc == entry:
                        n, m = 1, 0
                elif lo <= pc < lo + size:
                    counts.append(n)
                    hits.append(m)
                    n = -1
                else:
                    n += 1
                    m += pc in marks
    finally:
        log.unlink(missing_ok=True)
    counts = np.array(counts, dtype=np.int64)
    return counts if marked is None else (counts, np.array(hits, dtype=np.int64))


def tick_states(ctrl, system, n: int = 32):
    """`n` states of a closed-loop run for counting a tick: the samples, evenly spaced, of
    :func:`mac.harness.simulate.run_scenario` of `ctrl` on the system's plant (its
    ``simulate:`` block, else the default move), with their reference rows and, for a law
    that reads sensors, the readings of the run.

    Returns
    -------
    t : numpy.ndarray, shape (n,), s
    x : numpy.ndarray, shape (n, nx)
    refs : numpy.ndarray, shape (n, ny, rmax + 1)
    meas : numpy.ndarray, shape (n, nmeas), or None
    """
    from .simulate import run_scenario, scenario_reference

    res = run_scenario(ctrl, system)
    pick = np.linspace(0, len(res.t) - 1, n).round().astype(int)
    rmax = max(ctrl.relative_degree)
    ref = scenario_reference(system, res.q[0], rmax)
    refs = np.array([np.array([np.asarray(r, float) for r in ref(res.t[k])[:rmax + 1]]).T for k in pick])
    meas = None
    if res.normal_force is not None:
        meas = np.asarray(res.normal_force, float).reshape(len(res.t), -1)[pick]
    elif system.sensors:
        meas = np.asarray(res.wrench, float)[pick]
    return np.asarray(res.t, float)[pick], np.asarray(res.x, float)[pick], refs, meas


def tick_instructions(outdir: Path, work: Path, t, x, refs, meas=None) -> tuple[np.ndarray, np.ndarray]:
    """Instructions per call of ``<name>_step_x`` of the controller in `outdir` (compiled
    ``codegen.real: float`` or double; the image is -O2, or -Os for ``codegen.optimize: size``,
    as ``mac compile --target``) at each
    stored state, the states fed in order (each tick's persistent state carried on), on the
    emulated Cortex-M4F (:func:`count_calls`).  `work`: an empty folder for the image.

    Returns
    -------
    counts : numpy.ndarray, shape (n,), int
        Instructions per tick.
    long : numpy.ndarray, shape (n,), int
        Of them VDIV.F32 and VSQRT.F32 (14 cycles each, :func:`long_instructions`).
    """
    outdir, work = Path(outdir), Path(work)
    meta = json.loads((outdir / "controller.json").read_text())
    work.mkdir(parents=True, exist_ok=True)
    real = "float" if "typedef float" in (outdir / "c" / f"{meta['name']}.h").read_text() else "double"
    write_states_x(work / "states.h", real, t, x, refs, meas)
    elf = build_image(outdir, work, defines=("-DMAC_TICK_COUNT",))
    counts, long = count_calls(elf, f"{meta['name']}_step_x", marked=long_instructions(elf))
    if len(counts) != len(t):
        raise RuntimeError(f"{elf}: {len(counts)} calls of {meta['name']}_step_x counted, {len(t)} states stored")
    return counts, long


def tick_budget(counts, long=None, clock: float = CLOCK_HZ, headroom: float = HEADROOM) -> dict:
    """What ticks of `counts` instructions mean at `clock` Hz: with one instruction per
    cycle (the M4's best case, so a lower bound of the cycles) the tick time of the mean and
    the largest count, and the largest control rate whose period the largest tick fills to
    ``1 - headroom``.  With `long` (the VDIV/VSQRT of each tick) also ``cycles_max``, the
    largest of counts + 13 long: still a lower bound (14 cycles each, the rest 1).

    Returns
    -------
    dict
        ``mean``, ``max`` (instructions), ``t_mean``, ``t_max`` (s), ``rate`` (Hz), and with
        `long` ``long_max`` and ``cycles_max``.
    """
    counts = np.asarray(counts)
    mean, mx = float(counts.mean()), int(counts.max())
    r = {"mean": mean, "max": mx, "t_mean": mean / clock, "t_max": mx / clock, "rate": (1.0 - headroom) * clock / mx}
    if long is not None:
        long = np.asarray(long)
        r["long_max"] = int(long.max())
        r["cycles_max"] = int((counts + 13 * long).max())
    return r


def tick_summary(system, outdir: Path, n: int = 32) -> str:
    """The lines ``mac compile --target cortex-m4f`` prints about the tick of the controller in
    `outdir` (`system` compiled): the instructions of ``<name>_step_x`` per tick on the
    emulated chip over `n` states of a closed-loop run (:func:`tick_states`), mean and max;
    the tick time at :data:`CLOCK_HZ` and the largest control rate with 50 % headroom; or why
    there is no count (no qemu-system-arm; no default closed-loop run)."""
    import tempfile

    from ..build import load
    from .simulate import NoDefaultError

    if not have_qemu():
        return "tick: qemu-system-arm not found, no instruction count (apt-get install qemu-system-arm)"
    ctrl = load(outdir)
    try:
        states = tick_states(ctrl, system, n)
    except NoDefaultError as e:
        return f"tick: no closed-loop run to take states from ({e}): no instruction count"
    with tempfile.TemporaryDirectory(prefix="mac-tick-") as work:
        counts, long = tick_instructions(outdir, Path(work), *states)
    b = tick_budget(counts, long)
    mhz = CLOCK_HZ / 1e6
    real = "float" if "typedef float" in (Path(outdir) / "c" / f"{ctrl.name}.h").read_text() else "double"
    soft = "" if real == "float" else " (a double build: software doubles on the single-precision FPU)"
    opt = optimize_flag(json.loads((Path(outdir) / "controller.json").read_text()))
    return (f"tick on the emulated Cortex-M4F (QEMU mps2-an386, {opt}, {len(counts)} states of a closed-loop run)"
            f"{soft}: {ctrl.name}_step_x executes {b['mean']:,.0f} instructions mean, {b['max']:,} max "
            f"({b['long_max']} of them VDIV/VSQRT)\n"
            f"  at {mhz:.0f} MHz: at least {b['t_max'] * 1e6:.1f} us a tick (mean {b['t_mean'] * 1e6:.1f} us) "
            f"and a control rate of at most {b['rate'] / 1e3:.1f} kHz with {HEADROOM * 100:.0f} % headroom\n"
            f"  (an instruction count, not a cycle count: 1 instruction per cycle is the M4's best case; "
            f"VDIV/VSQRT take 14 cycles (at least {b['cycles_max']:,} cycles), loads 2, taken branches 2-4, "
            f"and flash wait states at {mhz:.0f} MHz add more where the flash accelerator misses)")


def have_qemu() -> bool:
    """Whether qemu-system-arm is on PATH."""
    return shutil.which(QEMU[0]) is not None
