"""Flash and RAM of every example's float controller on a Cortex-M4F, speed-first and
size-first (``codegen.optimize``), in one table (issue 28).

Each example is copied with ``codegen.real: float`` (the float copy where the example is
double) and ``codegen.optimize`` speed, then size, compiled (no host library) and
cross-compiled by :func:`mac.build.cross_compile`: flash is .text + .rodata of
``<name>_control.o`` and ``<name>_runtime.o``; "linked" the same after a relocatable
``--gc-sections`` link that keeps every global function of ``<name>_runtime.o``; RAM is
.data + .bss + the work struct.  Needs arm-none-eabi-gcc.

    python benchmarks/firmware_size.py                      # every example (about 7 min on 2 cores)
    python benchmarks/firmware_size.py puma560_float ur5_flexible two_puma560_slide
    python benchmarks/firmware_size.py --json sizes.json    # also the numbers as JSON
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

#: issue 28's targets: example -> (flash bytes, RAM bytes or None)
TARGETS = {"puma560_float": (12 * 1024, 512), "ur5_flexible": (48 * 1024, None),
           "two_puma560_slide": (64 * 1024, None)}


def measure(example: str, optimize: str, work: Path) -> dict:
    """Compile the float copy of `example` with codegen.optimize `optimize`; its footprint."""
    from mac.build import cross_compile
    from mac.compiler import compile_stages

    doc = yaml.safe_load((EXAMPLES / f"{example}.yaml").read_text())
    doc["codegen"] = {**(doc.get("codegen") or {}), "real": "float", "optimize": optimize}
    d = work / f"{example}.{optimize}"
    d.mkdir()
    for extra in EXAMPLES.iterdir():  # files the examples name relative to themselves
        if extra.is_dir():  # examples/mjcf/ of the MJCF arms
            shutil.copytree(extra, d / extra.name)
        elif extra.suffix not in (".yaml", ".yml"):
            shutil.copy(extra, d / extra.name)
    src = d / f"{example}.yaml"
    src.write_text(yaml.safe_dump(doc, sort_keys=False))
    t0 = time.perf_counter()
    compile_stages(src, d / "out", log=lambda m: None, build=False, target="cortex-m4f")
    r = cross_compile(d / "out", "cortex-m4f")
    return {"flash": r["flash"], "flash_linked": r["flash_linked"], "ram": r["ram"],
            "control": sum(r["objects"][k]["text"] + r["objects"][k]["rodata"]
                           for k in r["objects"] if k.endswith("_control")),
            "seconds": round(time.perf_counter() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("examples", nargs="*", help="example names (default: every examples/*.yaml)")
    p.add_argument("--json", help="also write the numbers to this file")
    a = p.parse_args(argv)
    names = a.examples or sorted(p.stem for p in EXAMPLES.glob("*.yaml"))
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            rows[name] = {}
            for opt in ("speed", "size"):
                try:
                    rows[name][opt] = measure(name, opt, Path(tmp))
                except Exception as e:  # noqa: BLE001 - a row says why it has no numbers
                    rows[name][opt] = {"error": f"{type(e).__name__}: {str(e).splitlines()[0][:100]}"}
            print(_row(name, rows[name]), flush=True)
    print()
    print("| example (float) | speed flash | speed linked | size flash | size linked | RAM (speed / size) | issue 28 target |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        print(_row(name, rows[name]))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


def _row(name: str, r: dict) -> str:
    def f(opt: str, k: str) -> str:
        v = r[opt].get(k)
        return f"{v:,} B" if v is not None else "-"
    err = "; ".join(f"{o}: {r[o]['error']}" for o in ("speed", "size") if "error" in r[o])
    tgt = ""
    if name in TARGETS and "error" not in r["size"]:
        fl, ram = TARGETS[name]
        got = r["size"]["flash"]  # the objects, as docs/firmware.md measures (the linked figure is smaller)
        tgt = f"<= {fl:,} B" + (f", RAM <= {ram} B" if ram else "") + ": "
        ok = got <= fl and (ram is None or r["size"]["ram"] <= ram)
        tgt += "met" if ok else f"missed by {got - fl:,} B"
    rams = [r[o].get("ram") for o in ("speed", "size")]  # the size build's staged laws use more
    ram = " / ".join(f"{v:,} B" for v in dict.fromkeys(v for v in rams if v is not None)) or "-"
    return (f"| {name} | {f('speed', 'flash')} | {f('speed', 'flash_linked')} | {f('size', 'flash')} | "
            f"{f('size', 'flash_linked')} | {ram} | {tgt or err} |")


if __name__ == "__main__":
    sys.exit(main())
