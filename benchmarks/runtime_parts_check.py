"""The C runtime by parts (issue 25, item 4): the preprocessed runtime of every golden is unchanged.

For every example of :data:`mac.harness.golden.EXAMPLES` this preprocesses the generated runtime
translation unit (``generated/<ex>/c/<name>_runtime.c``, ``gcc -E -P`` with ``-I`` on its folder)
of the working tree and of a git revision (the goldens as committed there, by default HEAD), splits
both into C tokens, and compares them token by token.  Splitting the runtime into parts changes the
runtime files' text but must not change what the compiler sees.

    python benchmarks/runtime_parts_check.py [--against REV] [--show N] [--all]

With ``--all`` it also compiles every ``examples/*.yaml`` and the variants of :data:`VARIANTS`
(the options the goldens do not use: force integrals, hold compensation, torque limits, the
closed chain's free internal wrench) and preprocesses each twice: with the runtime it emits now
and with the runtime files of `REV`'s ``csrc/`` (``mac_runtime.inc``, ``mac_direct.inc``) in
its place, the rest of the sources the same.

Exits 0 when every example gives the same tokens, 1 otherwise (printing the first differences).
"""
from __future__ import annotations

import argparse
import difflib
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mac.harness.golden import EXAMPLES  # noqa: E402

# C tokens: identifiers/keywords, numbers (with suffixes and exponents), strings, chars, punctuators
_TOKEN = re.compile(r"""[A-Za-z_]\w*|\.?\d(?:[eEpP][-+]|[\w.])*|"(?:\\.|[^"\\])*"|'(?:\\.|[^'\\])*'"""
                    r"""|<<=|>>=|->|\+\+|--|<<|>>|<=|>=|==|!=|&&|\|\||[-+*/%&|^!=<>]=|##|\.\.\.|\S""")


def tokens(cdir: Path) -> list[str]:
    """The tokens of ``<name>_runtime.c`` in `cdir` after ``gcc -E -P -I cdir``."""
    src = next(cdir.glob("*_runtime.c"))
    out = subprocess.run(["gcc", "-std=c99", "-E", "-P", "-I", str(cdir), str(src)], check=True,
                         capture_output=True, text=True).stdout
    return _TOKEN.findall(out)


def checkout(rev: str, ex: str, dest: Path) -> Path:
    """generated/<ex>/c/ as committed at `rev`, written into `dest`."""
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", f"{rev}:generated/{ex}/c"],
                           check=True, capture_output=True, text=True).stdout.split()
    dest.mkdir(parents=True)
    for n in names:
        data = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:generated/{ex}/c/{n}"],
                              check=True, capture_output=True).stdout
        (dest / n).write_bytes(data)
    return dest


#: examples with options the goldens leave out: (example, (old, new) edits of its text)
VARIANTS = {
    "puma560_hold_limits": ("puma560", [("  formulation: task_space\n",
                                         "  formulation: task_space\n  hold_compensation: true\n  torque_limits: [100, 100, 100, 20, 20, 20]\n")]),
    "ur5_hybrid_integral": ("ur5_hybrid", [("  formulation: task_space\n",
                                            "  formulation: task_space\n  force_integral: true\n")]),
    "two_planar3_free": ("two_planar3", [("  formulation: closed_chain\n",
                                          "  formulation: closed_chain\n  internal_wrench: free\n")]),
    "two_ur5_lf_push_limits": ("two_ur5_lf_push", [("  formulation: leader_follower\n",
                                                    "  formulation: leader_follower\n  torque_limits: true\n")]),
    "two_planar3_circle_limits": ("two_planar3_circle", [("  formulation: variable_structure\n",
                                                          "  formulation: variable_structure\n  torque_limits: [50, 50, 50, 50, 50, 50]\n")]),
}


def compare(old: list[str], new: list[str], label: str, show: int) -> bool:
    """Print whether `old` and `new` are the same tokens (else the first `show` differences)."""
    if old == new:
        print(f"{label}: same {len(new)} tokens")
        return True
    print(f"{label}: DIFFERENT ({len(old)} tokens before, {len(new)} now)")
    shown = 0
    for op, i1, i2, j1, j2 in difflib.SequenceMatcher(None, old, new, autojunk=False).get_opcodes():
        if op != "equal" and shown < show:
            print(f"  {op} old[{i1}:{i2}] {' '.join(old[i1:i2])[:200]!r} -> new[{j1}:{j2}] "
                  f"{' '.join(new[j1:j2])[:200]!r}")
            shown += 1
    return False


def every_example(rev: str, tmp: Path, show: int) -> int:
    """--all: the examples and VARIANTS, today's runtime against `rev`'s csrc/ runtime files."""
    from mac.compiler import compile_stages

    old_files = {n: subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:csrc/{n}"], check=True,
                                   capture_output=True).stdout for n in ("mac_runtime.inc", "mac_direct.inc")}
    cases = {p.stem: (p.stem, []) for p in sorted((ROOT / "examples").glob("*.yaml"))} | VARIANTS
    bad = 0
    for label, (ex, edits) in cases.items():
        text = (ROOT / "examples" / f"{ex}.yaml").read_text()
        for a, b in edits:
            assert a in text, (ex, a)
            text = text.replace(a, b, 1)
        src = tmp / "all" / f"{label}.yaml"
        src.parent.mkdir(parents=True, exist_ok=True)
        src.write_text(text)
        out = tmp / "all" / label
        try:
            compile_stages(src, out, log=lambda m: None, build=False)
        except Exception as e:  # an example that does not compile here (a missing URDF package)
            print(f"{label}: skipped ({type(e).__name__}: {str(e)[:120]})")
            continue
        new = tokens(out / "c")
        for n, data in old_files.items():
            (out / "c" / n).write_bytes(data)
        bad += not compare(tokens(out / "c"), new, label, show)
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="HEAD", help="the git revision whose goldens to compare with")
    ap.add_argument("--show", type=int, default=20, help="differing tokens to print per example")
    ap.add_argument("--all", action="store_true", help="also every example and VARIANTS, against REV's csrc/")
    args = ap.parse_args(argv)
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for ex in EXAMPLES:
            old = tokens(checkout(args.against, ex, Path(tmp) / ex))
            bad += not compare(old, tokens(ROOT / "generated" / ex / "c"), f"generated/{ex}", args.show)
        if args.all:
            bad += every_example(args.against, Path(tmp), args.show)
    print("all examples give the same tokens" if not bad else f"{bad} example(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
