"""Explicit closed-loop poles (``controller.poles`` as a list): validated when a file is read
and again by the design stage, which places them (:func:`mac.design.design_channel`)."""
from __future__ import annotations

import math
import numbers
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["check_r", "parse_poles"]


def check_r(r: Any) -> int:
    if isinstance(r, bool) or not isinstance(r, numbers.Integral) or r < 1:
        raise ValueError(f"relative degree r must be an integer >= 1, got {r!r}")
    return int(r)


def _pole(p: Any, i: int) -> complex:
    if isinstance(p, bool):
        raise ValueError(f"poles[{i}]: expected a number, [re, im] or a complex, got {p!r}")
    if isinstance(p, numbers.Number):
        z = complex(p)
    elif isinstance(p, Sequence) and not isinstance(p, (str, bytes)) and len(p) == 2 \
            and all(isinstance(x, numbers.Real) and not isinstance(x, bool) for x in p):
        z = complex(float(p[0]), float(p[1]))
    else:
        raise ValueError(f"poles[{i}]: expected a number, [re, im] or a complex, got {p!r}")
    if not (math.isfinite(z.real) and math.isfinite(z.imag)):
        raise ValueError(f"poles[{i}]: {p!r} is not finite")
    return z


def parse_poles(poles: Sequence[Any], r: int) -> np.ndarray:
    """Validate an explicit list of r closed-loop poles of one channel.

    Parameters
    ----------
    poles : sequence of length r
        Each entry is one pole (rad/s): a real number, a Python complex, or a pair
        ``[re, im]`` (the form usable from YAML: ``poles: [[-4, 3], [-4, -3], -10]``).  A
        complex pole must be listed together with its conjugate (``[-4, 3]`` and ``[-4, -3]``;
        matched to 1e-9 of the pole's modulus, then made exact conjugates).
    r : int
        The channel's relative degree.

    Returns
    -------
    ndarray (r,) complex
        The poles, sorted by real part then imaginary part.

    Raises
    ------
    ValueError
        Not a list of r poles, a non-finite pole, a pole not in the open left half-plane
        (real part >= 0), or a complex pole without its conjugate.
    """
    r = check_r(r)
    if isinstance(poles, (str, bytes, Mapping)) or not isinstance(poles, Sequence) \
            and not isinstance(poles, np.ndarray):
        raise ValueError(f"poles: expected a list of {r} poles, got {poles!r}")
    vals = [_pole(p, i) for i, p in enumerate(list(poles))]
    if len(vals) != r:
        raise ValueError(f"poles: expected {r} poles (one per integrator of the r = {r} channel), "
                         f"got {len(vals)}: {list(poles)!r}")
    for i, z in enumerate(vals):
        if not z.real < 0:
            raise ValueError(f"poles[{i}] = {z:g} is not in the open left half-plane (real part "
                             "must be < 0 for a stable channel)")
    # complex poles in conjugate pairs, so that prod (s - p_i) has real coefficients
    upper = [i for i, z in enumerate(vals) if z.imag > 0]
    lower = [i for i, z in enumerate(vals) if z.imag < 0]
    out = [z for z in vals if z.imag == 0]
    for i in upper:
        z = vals[i]
        best = min(lower, key=lambda j: abs(vals[j] - z.conjugate()), default=None)
        if best is None or abs(vals[best] - z.conjugate()) > 1e-9 * abs(z):
            raise ValueError(f"poles[{i}] = {z:g} has no conjugate {z.conjugate():g} in the list "
                             "(complex poles come in conjugate pairs)")
        lower.remove(best)
        m = 0.5 * (z + vals[best].conjugate())
        out += [m, m.conjugate()]
    if lower:
        z = vals[lower[0]]
        raise ValueError(f"poles[{lower[0]}] = {z:g} has no conjugate {z.conjugate():g} in the "
                         "list (complex poles come in conjugate pairs)")
    return np.array(sorted(out, key=lambda z: (z.real, z.imag)), dtype=complex)
