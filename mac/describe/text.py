"""Short texts for messages: numbers, key paths, and bounded reprs of hostile values."""
from __future__ import annotations

import math
from typing import Any, Mapping


def _num(x: float) -> str:
    """A number for a message: 1e+06 -> 1e6."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _opt(node: Any) -> Any:
    """An optional block: absent or null means its defaults; anything else is checked as given."""
    return {} if node is None else node


def _join(key: str, k: Any) -> str:
    k = _clip(str(k), 40)  # a key of a hostile file may be megabytes long
    return f"{key}.{k}" if key else k


def _clip(text: str, limit: int) -> str:
    """`text` cut to `limit` characters."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


class _Full(Exception):
    """The bounded repr of :func:`_show` has its characters."""


def _show(node: Any, limit: int = 60) -> str:
    """A short repr of `node` that costs O(limit) however large or nested `node` is."""
    out: list[str] = []
    room = [limit + 1]

    def put(text: str) -> None:
        out.append(text[:room[0]])
        room[0] -= len(text)
        if room[0] <= 0:
            raise _Full

    def walk(x: Any, depth: int) -> None:
        if depth > 8:
            put("...")
        elif isinstance(x, Mapping):
            put("{")
            for i, (k, v) in enumerate(x.items()):
                put(", " if i else "")
                walk(k, depth + 1)
                put(": ")
                walk(v, depth + 1)
            put("}")
        elif isinstance(x, (list, tuple)):
            put("[" if isinstance(x, list) else "(")
            for i, v in enumerate(x):
                put(", " if i else "")
                walk(v, depth + 1)
            put("]" if isinstance(x, list) else ")")
        elif isinstance(x, (str, bytes)):
            put(repr(x[:room[0]]))
        elif isinstance(x, int) and not isinstance(x, bool) and x.bit_length() > 200:
            put(f"<an integer of about {int(x.bit_length() * math.log10(2)) + 1} digits>")
        else:
            put(repr(x))

    try:
        walk(node, 0)
    except _Full:
        pass
    text = "".join(out)
    return text if len(text) <= limit else text[:limit - 3] + "..."
