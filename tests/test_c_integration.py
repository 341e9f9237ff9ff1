"""The generated C as firmware engineers use it: two controllers of different precision in
one program, a C++ caller, CMake and make builds, symbol prefixes, no mutable static data,
-ffast-math (compiles C)."""
from __future__ import annotations

import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest

import mac
from mac.build import CFLAGS, compiler_command, driver_defines
from mac.emit import CSRC

from conftest import EXAMPLES

Q_PUMA = [0.1, 0.7, 2.9, 0.2, 0.6, 1.4]
Q_UR5 = [0.3, -1.2, 1.5, -0.4, 1.1, 0.2]
QD = [0.1, -0.2, 0.3, 0.1, 0.0, -0.1]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A double PUMA 560 and a float UR5, compiled, with their Python bindings."""
    root = tmp_path_factory.mktemp("pair")
    puma = mac.compile(EXAMPLES / "puma560.yaml", root / "puma", log=lambda m: None)
    ur5 = mac.load_system(EXAMPLES / "ur5.yaml")
    import dataclasses
    ur5f = dataclasses.replace(ur5, codegen=dataclasses.replace(ur5.codegen, real="float"))
    ur5c = mac.compile(ur5f, root / "ur5f", log=lambda m: None)
    return root, puma, ur5c


def _main_source(lang: str) -> str:
    """A main that steps both controllers once and prints status and torques."""
    cast = "static_cast<{t}>" if lang == "c++" else "({t})"
    body = []
    for name, q in (("puma560", Q_PUMA), ("ur5", Q_UR5)):
        t = f"{name}_real"
        arr = lambda v: ", ".join(cast.format(t=t) + f"({x})" for x in v)
        body.append(textwrap.indent(textwrap.dedent(f"""\
            {{
              {name}_work w;
              {t} q[6] = {{{arr(q)}}}, qd[6] = {{{arr(QD)}}}, zero[6] = {{0}}, yd[6], tau[6];
              int i, s;
              for (i = 0; i < 6; ++i) yd[i] = {cast.format(t=t)}(0.01 * (i + 1));
              {name}_init(&w);
              s = {name}_step(&w, 0, q, qd, yd, zero, zero, tau);
              printf("{name} %d", s);
              for (i = 0; i < 6; ++i) printf(" %.17g", (double)tau[i]);
              printf("\\n");
            }}
            """), "  "))
    return ("#include <stdio.h>\n#include \"puma560.h\"\n#include \"ur5.h\"\n"
            "int main(void) {\n" + "".join(body) + "  return 0;\n}\n")


def _objects(root: Path, tmp_path: Path) -> dict[str, list[Path]]:
    """Every source of both controllers compiled warning-free to an object, each in its own
    folder (its headers beside it, as a firmware build does); per folder, the objects."""
    out: dict[str, list[Path]] = {}
    for d in ("puma", "ur5f"):
        for s in sorted((root / d / "c").glob("*.c")):
            o = tmp_path / f"{d}_{s.stem}.o"
            r = subprocess.run([*compiler_command(), *CFLAGS, "-c", str(s), "-o", str(o)], cwd=s.parent,
                               capture_output=True, text=True)
            assert r.returncode == 0 and r.stderr == "", r.stderr
            out.setdefault(d, []).append(o)
    return out


def _link_and_run(link: list[str], main: Path, root: Path, tmp_path: Path, puma, ur5c) -> None:
    """Link `main` with both controllers' objects by `link` (a compiler and its flags), warning-
    free, run it and check each controller's torques against its own binding."""
    objs = [str(o) for os_ in _objects(root, tmp_path).values() for o in os_]
    exe = tmp_path / main.stem
    r = subprocess.run([*link, "-I", str(root / "puma" / "c"), "-I", str(root / "ur5f" / "c"), str(main), *objs,
                        "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    _check_output(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout,
                  _expected(puma, ur5c))


def _expected(puma, ur5c) -> dict[str, np.ndarray]:
    out = {}
    for name, ctrl, q in (("puma560", puma, Q_PUMA), ("ur5", ur5c, Q_UR5)):
        ctrl.reset()
        yd = 0.01 * np.arange(1, 7)
        out[name] = np.concatenate([[0], ctrl.step(0.0, q, QD, yd, np.zeros(6), np.zeros(6))])
        out[name][0] = ctrl.last_status
    return out


def _check_output(text: str, expected: dict[str, np.ndarray]) -> None:
    got = {l.split()[0]: np.array([float(v) for v in l.split()[1:]]) for l in text.splitlines()}
    assert set(got) == set(expected)
    for name, ref in expected.items():
        assert got[name][0] == ref[0] == 0
        # the same C, the same compiler: equal but for the optimization level's contractions
        np.testing.assert_allclose(got[name][1:], ref[1:], rtol=1e-12 if name == "puma560" else 1e-5,
                                   atol=1e-9 * np.abs(ref[1:]).max())


def test_double_and_float_controllers_in_one_program(pair, tmp_path):
    """Each controller has its own real type: a double PUMA 560 and a float UR5 link into
    one program, compile warning-free and each gives its own binding's torques (a shared
    mac_real typedef gave -2.8e16 N m here)."""
    root, puma, ur5c = pair
    main = tmp_path / "main.c"
    main.write_text(_main_source("c"))
    _link_and_run([*compiler_command(), *CFLAGS], main, root, tmp_path, puma, ur5c)


@pytest.mark.skipif(shutil.which("g++") is None, reason="no C++ compiler")
def test_cpp_caller_links_against_the_c_objects(pair, tmp_path):
    """<name>.h has extern "C" guards: a C++ main links against objects a C compiler made."""
    root, puma, ur5c = pair
    main = tmp_path / "main.cpp"
    main.write_text(_main_source("c++").replace("#include <stdio.h>", "#include <cstdio>"))
    _link_and_run(["g++", "-std=c++11", "-Wall", "-Wextra", "-Wpedantic", "-Werror"], main, root, tmp_path,
                  puma, ur5c)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="no cmake")
def test_cmake_builds_the_static_libraries(pair, tmp_path):
    """OUTDIR/c/CMakeLists.txt: add_subdirectory + target_link_libraries(app <name>)."""
    root, puma, ur5c = pair
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(_main_source("c"))
    (app / "CMakeLists.txt").write_text(textwrap.dedent(f"""\
        cmake_minimum_required(VERSION 3.13)
        project(app C)
        add_subdirectory({root / 'puma' / 'c'} puma)
        add_subdirectory({root / 'ur5f' / 'c'} ur5)
        add_executable(app main.c)
        target_link_libraries(app PRIVATE puma560 ur5)
        """))
    b = tmp_path / "b"
    flags = " ".join(f for f in CFLAGS if f != "-std=c99")
    subprocess.run(["cmake", "-S", str(app), "-B", str(b), f"-DCMAKE_C_FLAGS={flags}", "-DCMAKE_BUILD_TYPE=Release"],
                   check=True, capture_output=True)
    r = subprocess.run(["cmake", "--build", str(b)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (b / "puma" / "libpuma560.a").is_file() and (b / "ur5" / "libur5.a").is_file()
    _check_output(subprocess.run([str(b / "app")], capture_output=True, text=True, check=True).stdout,
                  _expected(puma, ur5c))


def _make_app(root: Path, tmp_path: Path) -> Path:
    app = tmp_path / "mk"
    app.mkdir()
    (app / "main.c").write_text(_main_source("c"))
    (app / "Makefile").write_text(
        f"PUMA560_BUILD := out/puma\nUR5_BUILD := out/ur5\n"
        f"include {root / 'puma' / 'c' / 'puma560.mk'}\ninclude {root / 'ur5f' / 'c' / 'ur5.mk'}\n"
        "app: main.c $(PUMA560_LIB) $(UR5_LIB)\n"
        "\t$(CC) $(CFLAGS) $(PUMA560_CFLAGS) $(UR5_CFLAGS) main.c $(PUMA560_LIB) $(UR5_LIB) -lm -o $@\n"
        "libs: $(PUMA560_LIB) $(UR5_LIB)\n")
    return app


def test_make_fragment_builds_the_static_libraries(pair, tmp_path):
    """OUTDIR/c/<name>.mk: include it at the top, link $(<NAME>_LIB); plain make (no goal)
    builds the includer's first target, the app, not the first library (the fragments leave
    .DEFAULT_GOAL as they found it)."""
    root, puma, ur5c = pair
    app = _make_app(root, tmp_path)
    cc = " ".join(compiler_command())
    flags = " ".join(f for f in CFLAGS if f != "-std=c99")
    r = subprocess.run(["make", "-C", str(app), f"CC={cc}", f"CFLAGS={flags}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "warning" not in r.stderr
    _check_output(subprocess.run([str(app / "app")], capture_output=True, text=True, check=True).stdout,
                  _expected(puma, ur5c))


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no Cortex-M toolchain")
def test_make_fragment_cross_compiles_for_cortex_m(pair, tmp_path):
    root, puma, ur5c = pair
    app = _make_app(root, tmp_path)
    from mac.build import target_cflags
    r = subprocess.run(["make", "-C", str(app), "libs", "CC=arm-none-eabi-gcc", "AR=arm-none-eabi-ar",
                        "CFLAGS=" + " ".join(f for f in target_cflags("cortex-m4f") if f != "-std=c99")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    out = subprocess.run(["arm-none-eabi-objdump", "-f", str(app / "out" / "ur5" / "libur5.a")],
                         capture_output=True, text=True, check=True).stdout
    assert "elf32-littlearm" in out


def test_symbols_are_prefixed_and_there_is_no_mutable_static_data(pair, tmp_path):
    """Every external symbol of the objects carries the controller's prefix (nm), and no
    object has .data or .bss: the only state is the caller's work struct."""
    root, puma, ur5c = pair
    objects = _objects(root, tmp_path)
    for d, name in (("puma", "puma560"), ("ur5f", "ur5")):
        for o in objects[d]:
            syms = subprocess.run(["nm", "-g", "--defined-only", str(o)], capture_output=True, text=True,
                                  check=True).stdout.split("\n")
            names = [l.split()[-1] for l in syms if l.strip()]
            assert names and all(n.startswith(f"{name}_") for n in names), [n for n in names if not n.startswith(name)]
            sizes = subprocess.run(["size", "-A", str(o)], capture_output=True, text=True, check=True).stdout
            data = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.data|\.bss)\S*\s+(\d+)", sizes, re.M)}
            assert sum(data.values()) == 0, (o.name, data)


@pytest.mark.parametrize("flags", [["-O2", "-ffast-math"], ["-Ofast"]])
def test_nan_guards_survive_fast_math(tmp_path, flags):
    """-ffast-math lets the compiler assume no NaN exists (x - x == 0 folds to true): the
    runtime tests the bit pattern instead, so fuzzing with NaN and inf still gives finite,
    flagged torques (71,298 of 325,000 calls returned non-finite torques before)."""
    mac.compile(EXAMPLES / "puma560.yaml", tmp_path / "out", log=lambda m: None, build=False)
    cdir = tmp_path / "out" / "c"
    exe = tmp_path / "fuzz"
    r = subprocess.run([*compiler_command(), "-std=c99", *flags, *driver_defines("puma560"), "-I", str(cdir),
                        str(CSRC / "mac_fuzz.c"), *sorted(str(p) for p in cdir.glob("*.c")), "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe), "20000", *map(str, [0.1, 0.7, 2.9, 0.2, 0.0, 1.4])], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:]
    assert r.stdout.strip().endswith("failures 0")
    assert int(r.stdout.split("non-finite inputs")[1].split()[0]) > 1000


#: the laws without <name>_step (issue 11): voltage input (r = 3), flexible joints (r = 4), two
#: flexible arms holding an object; the closed chain in the slow tier
STATE_SPACE_LAWS = ["puma560_voltage", "ur5_flexible", pytest.param("two_planar3_flexible", marks=pytest.mark.slow)]


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("example", STATE_SPACE_LAWS)
def test_state_space_laws_are_warning_free_prefixed_and_static_free(tmp_path, example, real):
    """The laws without step compile warning-free as C99 (-Wall -Wextra -Wpedantic -Werror) in
    double and float, every external symbol carries the prefix, and no object has .data or
    .bss (as the rigid controllers above)."""
    import dataclasses

    system = mac.load_system(EXAMPLES / f"{example}.yaml")
    system = dataclasses.replace(system, codegen=dataclasses.replace(system.codegen, real=real))
    mac.compile(system, tmp_path / "out", log=lambda m: None, build=False)
    cdir = tmp_path / "out" / "c"
    srcs = sorted(cdir.glob("*.c"))
    assert {s.stem for s in srcs} >= {f"{system.name}_control", f"{system.name}_runtime"}
    for s in srcs:
        o = tmp_path / f"{s.stem}.o"
        r = subprocess.run([*compiler_command(), *CFLAGS, "-c", str(s), "-o", str(o)], cwd=cdir,
                           capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", r.stderr
        syms = subprocess.run(["nm", "-g", "--defined-only", str(o)], capture_output=True, text=True,
                              check=True).stdout.split("\n")
        names = [l.split()[-1] for l in syms if l.strip()]
        assert names and all(n.startswith(f"{system.name}_") for n in names), names
        sizes = subprocess.run(["size", "-A", str(o)], capture_output=True, text=True, check=True).stdout
        data = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.data|\.bss)\S*\s+(\d+)", sizes, re.M)}
        assert sum(data.values()) == 0, (o.name, data)
    header = (cdir / f"{system.name}.h").read_text()
    assert f"{system.name}_step_x(" in header and f"{system.name}_step(" not in header


def test_bench_times_a_law_without_step():
    """`mac bench` times <name>_step_x for a law without step and reports its tick and
    instruction count alone: the Pinocchio reference computes rigid torque-driven laws only
    (no ratio is made up)."""
    from mac.harness.bench import bench

    notes = []
    res = bench(mac.load_system(EXAMPLES / "puma560_voltage.yaml"), iterations=2000, rounds=1, log=notes.append)
    assert res.entry == "step_x" and res.step_us > 0
    assert res.anchor_us is None and res.ratio is None and "voltage" in res.no_reference
    assert "<name>_step_x" in res.summary() and "no Pinocchio reference" in res.summary()
    assert notes == []  # the bench's ticks ran the exact law (status 0 on every one)
    if shutil.which("valgrind"):
        assert res.instructions is not None and 5000 < res.instructions < 100000, res.instructions
