"""Firmware-grade C: sanitizers, fuzzing, singular configurations (compiles C)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import mac
from mac.build import CFLAGS, compiler
from mac.emit import CSRC

from conftest import EXAMPLES

SAN = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


def _fuzz_binary(outdir: Path, name: str, exe: Path) -> Path:
    cdir = outdir / "c"
    r = subprocess.run([compiler(), *CFLAGS, *SAN, f"-DMAC_BENCH_NAME={name}", f"-DMAC_BENCH_UPPER={name.upper()}",
                        f'-DMAC_BENCH_HEADER="{name}.h"', "-I", str(cdir), str(CSRC / "mac_fuzz.c"),
                        *sorted(str(p) for p in cdir.glob("*.c")), "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


@pytest.mark.parametrize("example, singular", [
    # PUMA 560 with the wrist stretched (q5 = 0: joints 4 and 6 aligned)
    ("puma560", [0.1, 0.7, 2.9, 0.2, 0.0, 1.4]),
    ("two_puma560", None),
])
def test_fuzz_under_sanitizers(tmp_path, example, singular):
    mac.compile(EXAMPLES / f"{example}.yaml", tmp_path / "out", log=lambda m: None, build=False)
    name = mac.load_system(EXAMPLES / f"{example}.yaml").name
    exe = _fuzz_binary(tmp_path / "out", name, tmp_path / "fuzz")
    args = [str(exe), "4000"] + ([str(v) for v in singular] if singular else [])
    r = subprocess.run(args, capture_output=True, text=True, env={"ASAN_OPTIONS": "detect_leaks=0",
                                                                  "UBSAN_OPTIONS": "print_stacktrace=1"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr
    counts = {int(l.split()[1].rstrip(":")): int(l.split()[2]) for l in r.stdout.splitlines() if l.startswith("status")}
    assert r.stdout.strip().endswith("failures 0")
    assert counts.get(0, 0) > 0                                  # ordinary ticks
    assert sum(v for s, v in counts.items() if s & 2) >= 500     # every non-finite input flagged
    if singular:
        assert sum(v for s, v in counts.items() if s & 1) > 0    # the stretched wrist is reported
