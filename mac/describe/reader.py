"""Reading a system file: the bounded YAML loader (file size, node count, depth, aliases,
duplicate keys) and :class:`_Reader`, typed access to the tree that names the file and the
key path on error."""
from __future__ import annotations

import difflib
import math
import os
import stat
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from .. import schema as _schema
from ..errors import DescribeError
from ..schema import MAX_INERTIA, MAX_NAME_LENGTH
from .text import _clip, _join, _num, _show
from .expressions import parse_expression
from .names import identifier_problem
from .data import Placement


class _Reader:
    """Typed access to a YAML tree that reports the file and the key path on error."""

    def __init__(self, file: str | os.PathLike) -> None:
        self.file = str(file)
        # inertias must be those of physical bodies, except in a planar task, where only the
        # moment about the plane's normal acts and files leave the others as placeholders
        self.physical = True

    def fail(self, key: str, expected: str) -> DescribeError:
        return DescribeError(self.file, key, expected)

    def mapping(self, node: Any, key: str, allowed: Sequence[str],
                required: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(node, Mapping):
            raise self.fail(key, f"expected a mapping with keys {', '.join(allowed)}; got {_show(node)}")
        for k in node:
            if k not in allowed:
                near = difflib.get_close_matches(str(k), allowed, n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else ""
                raise self.fail(_join(key, k), f"unknown key{hint}; expected one of {', '.join(allowed)}")
        for k in required:
            if k not in node:
                raise self.fail(_join(key, k), "missing required key")
        return node

    def block(self, node: Any, key: str, spec: _schema.Key) -> Mapping[str, Any]:
        """A mapping with the keys of `spec` (mac.schema), its required ones present."""
        return self.mapping(node, key, spec.names, spec.required_names)

    def value(self, node: Any, key: str, spec: _schema.Key, **bounds: Any) -> float:
        """A number in the range of `spec` (mac.schema); `bounds` override its bounds."""
        return self.number(node, key, **{**spec.bounds(), **bounds})

    def values(self, node: Any, key: str, spec: _schema.Key, sizes: Sequence[int] | None = None,
               **bounds: Any) -> np.ndarray:
        """A list of numbers in the range of `spec`, of `sizes` or the spec's fixed sizes."""
        return self.vector(node, key, spec.sizes if sizes is None else sizes,
                           **{**spec.bounds(), **bounds})

    def number(self, node: Any, key: str, *, positive: bool = False, nonnegative: bool = False,
               lo: float | None = None, hi: float | None = None, unit: str = "") -> float:
        """A finite number, optionally in a range.

        `positive` / `nonnegative` / `lo` bound it below (> 0, >= 0, >= lo); `hi` bounds it
        above, or bounds |v| when there is no lower bound.  `unit` is for the message.
        """
        if isinstance(node, bool):
            raise self.fail(key, f"expected a number; got {_show(node)}")
        if isinstance(node, (int, float)):
            try:
                v = float(node)
            except OverflowError:
                raise self.fail(key, f"expected a finite number; got {_show(node)}") from None
        elif isinstance(node, str):
            try:
                v = float(parse_expression(node).evalf())
            except (ValueError, TypeError, OverflowError) as exc:
                raise self.fail(key, f"expected a number or a constant expression such as "
                                     f"'pi/2'; {exc}") from None
        else:
            raise self.fail(key, f"expected a number; got {_show(node)}")
        if not math.isfinite(v):
            raise self.fail(key, f"expected a finite number; got {v}")
        low = 0.0 if positive or nonnegative else lo
        ok = (not positive or v > 0) and (low is None or v >= low) and \
            (hi is None or (v <= hi if low is not None else abs(v) <= hi))
        if not ok:
            u = f" {unit}" if unit else ""
            if hi is None:
                want = "a positive number" if positive else f"a number >= {_num(low)}{u}"
            elif low is None:
                want = f"a number in [-{_num(hi)}, {_num(hi)}]{u}"
            else:
                want = f"a number in {'(' if positive else '['}{_num(low)}, {_num(hi)}]{u}"
            raise self.fail(key, f"expected {want}; got {_num(v)}")
        return v

    def vector(self, node: Any, key: str, sizes: Sequence[int], **bounds: Any) -> np.ndarray:
        """A list of numbers of one of the lengths `sizes`; `bounds` as for :meth:`number`."""
        if not isinstance(node, (list, tuple)) or len(node) not in sizes:
            want = " or ".join(str(s) for s in sizes)
            raise self.fail(key, f"expected a list of {want} numbers; got {_show(node)}")
        return np.array([self.number(v, f"{key}[{i}]", **bounds) for i, v in enumerate(node)])

    def choice(self, node: Any, key: str, options: Sequence[str]) -> str:
        if node not in options:
            raise self.fail(key, f"expected one of {', '.join(map(str, options))}; got {_show(node)}")
        return node

    def identifier(self, node: Any, key: str, *, file_name: bool = False) -> str:
        """A name that becomes part of C symbols (and, with `file_name`, of file names)."""
        problem = identifier_problem(node, file_name=file_name)
        if problem:
            raise self.fail(key, f"expected a C identifier (ASCII letters, digits and '_', starting "
                                 f"with a letter, at most {MAX_NAME_LENGTH} characters); "
                                 f"got {_show(node)}: {problem}")
        return node

    def placement(self, node: Any, key: str) -> np.ndarray:
        if node is None:
            return np.eye(4)
        spec = _schema.key("arms[].base")
        node = self.block(node, key, spec)
        xs, rs = spec.child("xyz"), spec.child("rpy")
        xyz = self.values(xs.get(node), _join(key, "xyz"), xs)
        rpy = self.values(rs.get(node), _join(key, "rpy"), rs)
        return Placement(tuple(xyz), tuple(rpy)).matrix

    def inertia(self, node: Any, key: str, *, definite: bool = True, physical: bool = True) -> np.ndarray:
        """[Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] -> symmetric (3, 3)."""
        v = self.values(node, key, _schema.key("object.inertia"))
        ixy, ixz, iyz = v[3:] if len(v) == 6 else (0.0, 0.0, 0.0)
        inertia = np.array([[v[0], ixy, ixz], [ixy, v[1], iyz], [ixz, iyz, v[2]]])
        check_inertia(inertia, lambda what: self.fail(key, what), definite=definite,
                      physical=physical and self.physical)
        return inertia


def check_inertia(inertia: np.ndarray, fail, *, definite: bool = True, physical: bool = True) -> None:
    """Raise ``fail(message)`` unless `inertia` (3, 3) is symmetric positive (semi)definite,
    with eigenvalues of at most :data:`MAX_INERTIA`, and, if `physical`, principal moments
    that satisfy the triangle inequality (I1 + I2 >= I3: the moments of a real body are
    sums of m (y^2 + z^2) and the like)."""
    if not np.all(np.isfinite(inertia)):
        raise fail("expected a finite inertia tensor")
    eig = np.linalg.eigvalsh(inertia)
    scale = max(1.0, float(np.max(np.abs(eig))))
    show = ", ".join(_num(float(f"{e:.4g}")) for e in eig)
    if definite and eig.min() <= 1e-12 * scale:
        raise fail(f"expected a positive definite inertia tensor; its eigenvalues are {show} kg m^2")
    if not definite and eig.min() < -1e-12 * scale:
        raise fail(f"expected a positive semidefinite inertia tensor; its eigenvalues are {show} kg m^2")
    if eig.max() > MAX_INERTIA:
        raise fail(f"expected principal moments of at most {_num(MAX_INERTIA)} kg m^2; its "
                   f"eigenvalues are {show} kg m^2")
    if physical and eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise fail(f"expected principal moments of a physical body (I1 + I2 >= I3, the triangle "
                   f"inequality); its eigenvalues are {show} kg m^2")


MAX_FILE_BYTES = 1 << 20
"""Largest system file read (1 MiB); real ones are a few KB."""
MAX_YAML_NODES = 20_000
"""Most YAML nodes a system file may hold, counted with every alias expanded."""
MAX_YAML_DEPTH = 40
"""Deepest nesting of YAML collections, aliases expanded."""


def read_text_file(path: Path, what: str = "system file") -> str:
    """Read a regular UTF-8 file of at most :data:`MAX_FILE_BYTES`, without ever blocking.

    A FIFO, a device (``/dev/zero``), a directory or an oversized file is refused before it
    is read: the file is opened non-blocking and checked with ``fstat`` on the open
    descriptor (so a file swapped after a ``stat`` cannot slip through), then read with a
    bounded ``read``.

    Raises
    ------
    DescribeError
        At the top level of `path`.
    """
    fail = lambda msg: DescribeError(path, "", msg)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise fail(f"expected a readable {what}; {exc.strerror or exc}") from None
    except ValueError as exc:  # an embedded NUL in the name
        raise fail(f"expected a readable {what}; {exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a character device" if stat.S_ISCHR(st.st_mode) else
                    "a block device" if stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise fail(f"expected a regular {what}; got {kind}")
        if st.st_size > MAX_FILE_BYTES:
            raise fail(f"expected a {what} of at most {MAX_FILE_BYTES} bytes; got {st.st_size} bytes")
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise fail(f"expected a readable {what}; {exc.strerror or exc}") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_FILE_BYTES:  # it grew after fstat
        raise fail(f"expected a {what} of at most {MAX_FILE_BYTES} bytes; got more")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise fail(f"expected UTF-8 text; got byte 0x{data[exc.start]:02x} at line {line} "
                   f"(offset {exc.start})") from None


class _SystemLoader(yaml.SafeLoader):
    """PyYAML's safe loader with bounded work: at most :data:`MAX_YAML_NODES` nodes are
    composed and :data:`MAX_YAML_DEPTH` levels nested, so that a hostile file costs little
    before it is refused (aliases and duplicate keys are checked by :func:`_check_tree`)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent, index):  # noqa: ANN001, ANN201 (PyYAML's signature)
        self._nodes += 1
        mark = self.peek_event().start_mark
        if self._nodes > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(
                None, None, f"expected at most {MAX_YAML_NODES} YAML nodes; the file has more", mark)
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"expected at most {MAX_YAML_DEPTH} nested levels; got more", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _check_tree(root: yaml.Node, loader: _SystemLoader, file: Path) -> None:
    """Refuse duplicate keys, recursive aliases and alias bombs in a composed YAML tree.

    Sizes and heights are memoized per node, so an alias costs one lookup however large the
    value it stands for (a 381-byte file can stand for 9^9 strings).
    """
    memo: dict[int, tuple[int, int]] = {}
    active: set[int] = set()

    def visit(node: yaml.Node, key: str) -> tuple[int, int]:
        i = id(node)
        if i in memo:
            return memo[i]
        if i in active:
            raise DescribeError(file, key, "expected a tree; this alias stands for a value that "
                                           "contains it (a recursive alias)")
        active.add(i)
        size, height = 1, 0
        children: list[tuple[yaml.Node, str]] = []
        if isinstance(node, yaml.SequenceNode):
            children = [(c, f"{key}[{k}]") for k, c in enumerate(node.value)]
        elif isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for kn, vn in node.value:
                if kn.tag == _MERGE_TAG:  # '<<: *base' may be overridden by explicit keys
                    children.append((vn, key))
                    continue
                if not isinstance(kn, yaml.ScalarNode):
                    raise DescribeError(file, key, "expected plain keys (names); got a "
                                        f"complex key at line {kn.start_mark.line + 1}")
                k = loader.construct_object(kn)
                try:
                    hash(k)
                except TypeError:
                    raise DescribeError(file, key, f"expected plain keys (names); got {_show(k)}") from None
                if k in seen:
                    raise DescribeError(file, _join(key, k), f"duplicate key (lines {seen[k]} and "
                                        f"{kn.start_mark.line + 1}); expected every key once")
                seen[k] = kn.start_mark.line + 1
                children.append((vn, _join(key, k)))
                size += 1
        for c, ck in children:
            s, h = visit(c, ck)
            size, height = size + s, max(height, h + 1)
            if size > MAX_YAML_NODES:
                raise DescribeError(file, key, f"expected at most {MAX_YAML_NODES} YAML nodes once "
                                    "aliases are expanded; this value expands to more (an alias bomb?)")
            if height > MAX_YAML_DEPTH:
                raise DescribeError(file, key, f"expected at most {MAX_YAML_DEPTH} nested levels "
                                    "once aliases are expanded; got more")
        active.discard(i)
        memo[i] = (size, height)
        return size, height

    visit(root, "")


def load_yaml(path: Path) -> Any:
    """Read a YAML file with bounded work; refuse duplicate keys and alias bombs.

    Returns
    -------
    The document (None for an empty file).

    Raises
    ------
    DescribeError
        Naming the file and, for duplicate keys and large aliased values, the key path.
    """
    text = read_text_file(path)
    loader = _SystemLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_tree(node, loader, path)
        return loader.construct_document(node)
    except DescribeError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise DescribeError(path, "", f"expected valid YAML{where}: "
                                      f"{getattr(exc, 'problem', None) or exc}") from None
    except (ValueError, OverflowError, RecursionError) as exc:
        # PyYAML's constructors raise these for 5000-digit integers or dates like 2020-13-45
        raise DescribeError(path, "", f"expected valid YAML values; {_clip(str(exc), 120)}") from None
    finally:
        loader.dispose()
