"""Every command and code block of the README runs as written (in a temporary folder that
holds a link to examples/): its bash lines, its Python blocks, its C snippet inside a small
main, and its complete system files.

The set-up commands' `pip install ... &&` prefix is dropped (the environment running the
tests is that install) and the test command itself is not run again (it is this run).
"""
from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

import mac
from mac.build import CFLAGS, compiler_command

from conftest import ROOT

README = ROOT / "README.md"
_FENCE = re.compile(r"^```(\w+)[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)


def _blocks() -> list[tuple[str, str, int]]:
    text = README.read_text()
    return [(m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1) for m in _FENCE.finditer(text)]


def _params(lang: str, marks=()):
    return [pytest.param(body, id=f"{lang}@L{line}", marks=marks) for kind, body, line in _blocks() if kind == lang]


def _commands(body: str) -> list[str]:
    """The block's commands: comments dropped, the install prefix dropped, the test run skipped."""
    out = []
    for line in body.replace("\\\n", " ").splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        line = re.sub(r"^python -m pip install [^&]*&&\s*", "", line)
        if "python -m pytest" in line:
            continue
        out.append(line)
    return out


@pytest.fixture
def workdir(tmp_path):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    return tmp_path


def test_the_readme_has_blocks_of_every_kind():
    kinds = [k for k, _, _ in _blocks()]
    assert kinds.count("bash") >= 3 and "python" in kinds and "c" in kinds and "yaml" in kinds


@pytest.mark.parametrize("body", _params("bash", pytest.mark.slow))
def test_bash_block_runs(body, workdir):
    cmds = _commands(body)
    for cmd in cmds:
        r = subprocess.run(["bash", "-e", "-c", cmd], cwd=workdir, capture_output=True, text=True, timeout=1800)
        assert r.returncode == 0, f"$ {cmd}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


@pytest.mark.parametrize("body", _params("python"))
def test_python_block_runs(body, workdir):
    r = subprocess.run([sys.executable, "-c", body], cwd=workdir, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]


@pytest.mark.parametrize("body", _params("c"))
def test_c_block_compiles_and_runs(body, workdir):
    """The snippet inside int main(void), against the controller it includes; it must compile
    warning-free under the firmware flags and return status 0."""
    header = re.search(r'#include "(\w+)\.h"', body).group(1)
    example = {"puma560": "puma560", "ur5": "ur5"}[header]
    out = workdir / "c-out"
    mac.compile(ROOT / "examples" / f"{example}.yaml", out, log=lambda m: None, build=False)
    includes = "\n".join(l for l in body.splitlines() if l.startswith("#include"))
    code = "\n".join(l for l in body.splitlines() if not l.startswith("#include"))
    main = workdir / "main.c"
    main.write_text(f"#include <stdio.h>\n{includes}\nint main(void) {{\n{textwrap.indent(code, '  ')}\n"
                    f'  printf("%d\\n", s);\n  return s;\n}}\n')
    exe = workdir / "main"
    r = subprocess.run([*compiler_command(), *CFLAGS, "-I", str(out / "c"), *sorted(map(str, (out / "c").glob("*.c"))),
                        str(main), "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "0"


@pytest.mark.parametrize("body", _params("yaml"))
def test_yaml_block_is_a_valid_system_file_or_a_fragment_of_one(body, workdir):
    """A complete block (name and arms) loads; a fragment at least parses as YAML."""
    doc = yaml.safe_load(body)
    assert isinstance(doc, dict)
    if "name" in doc and "arms" in doc:
        p = workdir / "system.yaml"
        p.write_text(body)
        system = mac.load_system(p)
        assert system.nq == sum(a.nq for a in system.arms) > 0
