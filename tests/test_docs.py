"""Every command and code block of the documentation runs as written: README.md and every page
of docs/ (the MkDocs site), each block named by its file and line.  They run in a temporary
folder that holds a link to examples/: the bash lines, the Python blocks, the C snippets
inside a small main, the Makefiles of an application, and the complete system files.

The set-up commands' `pip install ... &&` prefix is dropped (the environment running the
tests is that install) and the test command itself is not run again (it is this run).  Bash
blocks are slow (they compile and simulate the examples); a Python block whose first line is
a comment starting with `# slow` is too.  Blocks that are not meant to run (output, shell
sessions, pseudo-code) are fenced as `text`, which nothing here runs.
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
DOCS = ROOT / "docs"
_FENCE = re.compile(r"^```(\w+)[ \t]*\n(.*?)^```[ \t]*$", re.M | re.S)


def pages() -> list[Path]:
    """README.md, then every Markdown page of docs/ in path order."""
    return [README, *sorted(DOCS.rglob("*.md"))]


def _blocks() -> list[tuple[str, str, str]]:
    """(language, body, 'file:line') of every fenced block with a language."""
    out = []
    for page in pages():
        text = page.read_text()
        name = page.relative_to(ROOT).as_posix()
        out += [(m.group(1), m.group(2), f"{name}:{text.count(chr(10), 0, m.start()) + 1}")
                for m in _FENCE.finditer(text)]
    return out


def _params(lang: str, marks=()):
    out = []
    for kind, body, where in _blocks():
        if kind != lang:
            continue
        slow = lang == "python" and body.lstrip().startswith("# slow")
        out.append(pytest.param(body, id=where, marks=pytest.mark.slow if slow else marks))
    return out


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


def test_the_docs_have_blocks_of_every_kind():
    kinds = [k for k, _, _ in _blocks()]
    assert kinds.count("bash") >= 3 and "python" in kinds and "c" in kinds and "yaml" in kinds and "make" in kinds


def test_the_readme_keeps_the_test_command():
    """.ci/run reads the bash block after the test-command marker (awk); it must stay the one
    command that installs the test extra and runs the whole suite."""
    text = README.read_text()
    after = text[text.index("<!-- test-command"):]
    block = re.search(r"^```bash\n(.*?)^```", after, re.M | re.S).group(1).strip()
    assert block == "python -m pip install '.[test]' -c constraints.txt && python -m pytest"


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


def _example(name: str) -> str:
    return {"puma560": "puma560", "ur5": "ur5", "ur5_planned": "ur5_planned"}[name]


@pytest.mark.parametrize("body", _params("c"))
def test_c_block_compiles_and_runs(body, workdir):
    """The snippet inside int main(void), against the controller it includes; it must compile
    warning-free under the firmware flags and return status 0."""
    header = re.search(r'#include "(\w+)\.h"', body).group(1)
    out = workdir / "c-out"
    mac.compile(ROOT / "examples" / f"{_example(header)}.yaml", out, log=lambda m: None, build=False)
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


@pytest.mark.parametrize("body", _params("make"))
def test_makefile_block_builds_the_application(body, workdir):
    """An application's Makefile that includes a controller's ``OUTDIR/c/<name>.mk``: with the
    controller compiled there (C only) and a main.c that calls it, plain ``make`` (the
    Makefile's default goal) builds the application, which runs."""
    m = re.search(r"^include\s+(\S+)/c/(\w+)\.mk\s*$", body, re.M)
    outdir, name = m.group(1), m.group(2)
    mac.compile(ROOT / "examples" / f"{_example(name)}.yaml", workdir / outdir, log=lambda m: None, build=False)
    (workdir / "main.c").write_text(
        f'#include "{name}.h"\nint main(void) {{\n  static {name}_work w;\n  {name}_init(&w);\n  return 0;\n}}\n')
    (workdir / "Makefile").write_text(body)
    r = subprocess.run(["make"], cwd=workdir, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    apps = [p for p in workdir.iterdir() if p.is_file() and p.stat().st_mode & 0o111 and p.suffix == ""]
    assert apps, f"plain make built no program:\n{r.stdout}"
    for app in apps:
        assert subprocess.run([str(app)], timeout=60).returncode == 0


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
