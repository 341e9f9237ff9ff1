"""The vocabulary of the system file's keys: :class:`Key` (one key: its type, meaning, unit,
range, default, the formulations it applies to) and :class:`Range`.

:mod:`mac.schema` declares the file's tree with them; a law declares its own keys with them
beside its spec (:attr:`mac.laws.protocol.Law.keys`), and the schema hangs those under
``controller``.  Imports nothing of mac: the laws' specs sit above it.
"""
from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
from typing import Any

__all__ = ["HORIZON", "Key", "LQ_Q_MAX", "LQ_R", "MAX_FORCE", "MAX_LENGTH", "MAX_NAME_LENGTH", "NO_DEFAULT", "Range"]

MAX_NAME_LENGTH = 40
MAX_FORCE = 1e9           # N or N m: torque limits, internal wrenches
MAX_LENGTH = 1e3          # m: DH a and d, centres of mass, placements
LQ_Q_MAX = 1e10
LQ_R = (1e-10, 1e10)
HORIZON = (1e-3, 1e4)     # s


class _NoDefault:
    """The default of a key that has none (required, or absent means "not used")."""

    def __repr__(self) -> str:
        return "NO_DEFAULT"


NO_DEFAULT: Any = _NoDefault()


def _num(x: float) -> str:
    """A number as the validator's messages write it: 1e+06 -> 1e6."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


@dataclass(frozen=True)
class Range:
    """The interval a number must lie in.

    Without `lo`, `hi` bounds the magnitude: ``|v| <= hi`` (the interval ``[-hi, hi]``).
    `lo_open` / `hi_open` exclude the end points.
    """
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def bounds(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`mac.describe._Reader.number` for this range (an open
        upper end is left to the caller, which explains it in its own words)."""
        out: dict[str, Any] = {}
        if self.lo is not None:
            if self.lo_open and self.lo == 0:
                out["positive"] = True
            elif self.lo == 0:
                out["nonnegative"] = True
            elif not self.lo_open:
                out["lo"] = self.lo
        if self.hi is not None and not self.hi_open:
            out["hi"] = self.hi
        return out

    def text(self) -> str:
        """``(0, 1e6]``, ``[-1e3, 1e3]``, ``> 0``."""
        if self.lo is None:
            return "" if self.hi is None else f"[-{_num(self.hi)}, {_num(self.hi)}]"
        if self.hi is None:
            return f"{'>' if self.lo_open else '>='} {_num(self.lo)}"
        return (f"{'(' if self.lo_open else '['}{_num(self.lo)}, {_num(self.hi)}"
                f"{')' if self.hi_open else ']'}")

    def json(self) -> dict[str, float]:
        """JSON Schema keywords of the interval."""
        out: dict[str, float] = {}
        lo = -self.hi if self.lo is None and self.hi is not None else self.lo
        if lo is not None:
            out["exclusiveMinimum" if self.lo_open else "minimum"] = lo
        if self.hi is not None:
            out["exclusiveMaximum" if self.hi_open else "maximum"] = self.hi
        return out


@dataclass(frozen=True)
class Key:
    """One key of the system file (or the items of a list, the values of a name mapping).

    Attributes
    ----------
    name : str
        The key as written; ``[]`` for the items of a list, ``<arm>`` for values keyed by name.
    kind : str
        ``mapping``, ``list``, ``number``, ``numbers`` (a list of numbers), ``inertia``,
        ``choice``, ``bool``, ``identifier``, ``string``, ``any``, ``dh`` (a table name, a
        list of rows or a table mapping) or ``motors`` (a table name, a list of `items` or one
        item).  A ``mapping`` with `items` also takes a list of them (``controller.poles``).
    meaning : str
        One or two sentences.
    unit : str
        SI unit of the value (of every element of a list of numbers); empty if none.
    default : object
        What an absent key means (also what the validator uses), or :data:`NO_DEFAULT`.  A
        gain of the sliding laws, one per output (``controller.sliding.lambda``, ``R``), has
        the pair (motion coordinates' value, f_n's) (:func:`_per_output`).
    default_text : str
        The default in words, when it is not a constant (``zeros``, ``the URDF's root link``).
    range : Range or None
        Interval of a number (of every element of a list of numbers).
    sizes : tuple
        Allowed lengths of a list of numbers: ints, or ``'nq'`` (joints of all arms), ``'ny'``
        (outputs), ``'nq/arm'``.
    choices : tuple of str
        The allowed values of a choice.
    required : bool
    nullable : bool
        ``null`` is accepted (it means the default, or "off" where `meaning` says so).
    applies_to : str, tuple of str, or None
        The ``controller.formulation`` (or formulations) the key belongs to; the validator
        refuses it in the others.
    when : tuple (sibling, value) or None
        The key is allowed only when the sibling key has `value` (None: when it is present; a
        tuple of siblings with None: when one of them is).
    children : tuple of Key
        The keys of a mapping, in the order of the validator's messages.
    items : Key or None
        The schema of every item of a list.
    values : Key or None
        The schema of every value of a mapping keyed by (arm) names.
    count : tuple (min, max) or None
        Allowed number of items of a list.
    example : object
        A valid value (tests/test_schema.py sets each key to it in a minimal file).
    message_unit : str or None
        The unit the validator's range message names, when it differs from `unit`.
    scalar : bool
        A list of numbers that also takes one number for every element.
    also : tuple of str
        Other accepted values besides the kind's (``true``/``false`` of torque_limits, ...).
    """
    name: str
    kind: str
    meaning: str
    unit: str = ""
    default: Any = NO_DEFAULT
    default_text: str = ""
    range: Range | None = None
    sizes: tuple = ()
    choices: tuple = ()
    required: bool = False
    nullable: bool = False
    applies_to: str | tuple[str, ...] | None = None
    when: tuple[str | tuple[str, ...], str | None] | None = None
    children: tuple["Key", ...] = ()
    items: "Key | None" = None
    values: "Key | None" = None
    count: tuple[int, int] | None = None
    example: Any = NO_DEFAULT
    message_unit: str | None = None
    scalar: bool = False
    also: tuple = ()

    # -- what the validator reads

    @property
    def formulations(self) -> tuple[str, ...]:
        """The formulations the key applies to (empty: every one)."""
        a = self.applies_to
        return () if not a else (a,) if isinstance(a, str) else tuple(a)

    @property
    def names(self) -> tuple[str, ...]:
        """The keys a mapping allows, in order."""
        return tuple(c.name for c in self.children)

    @property
    def required_names(self) -> tuple[str, ...]:
        """The keys a mapping requires, in order."""
        return tuple(c.name for c in self.children if c.required)

    def child(self, name: str) -> "Key":
        """The child key `name` (KeyError if there is none)."""
        for c in self.children:
            if c.name == name:
                return c
        raise KeyError(name)

    def bounds(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`mac.describe._Reader.number` / ``vector``: the range
        and the unit its message names."""
        out = self.range.bounds() if self.range else {}
        unit = self.unit if self.message_unit is None else self.message_unit
        if unit:
            out["unit"] = unit
        return out

    def get(self, node: Any) -> Any:
        """`node`'s value of this key, or the default (a fresh copy of a list)."""
        if isinstance(node, Mapping) and self.name in node:
            return node[self.name]
        d = self.default
        return list(d) if isinstance(d, (list, tuple)) else d

    # -- what the documentation says

    def type_text(self, long: bool = False) -> str:
        """The type in words; `long` spells out what an expression is."""
        rng = f" in {self.range.text()}" if self.range and self.range.text() else ""
        k = self.kind
        if k == "number":
            out = "number" + rng
        elif k in ("numbers", "inertia"):
            sizes = " or ".join(str(s) for s in self.sizes)
            out = f"list of {sizes} numbers{rng}"
            if self.scalar:
                every = (" (every joint)" if any(str(s).startswith("nq") for s in self.sizes) else
                         " (every output)" if "ny" in self.sizes else "")
                out = f"number{rng}{every}, or a {out}"
        elif k == "choice":
            out = " | ".join(self.choices)
        elif k == "bool":
            out = "true | false"
        elif k == "identifier":
            out = f"C identifier (<= {MAX_NAME_LENGTH} chars)"
        elif k == "string":
            out = "string"
        elif k == "any":
            out = "any (not read)"
        elif k == "list":
            n = f" of {self.count[0]}..{self.count[1]}" if self.count else ""
            out = f"list{n}"
        elif k == "dh":
            out = "table name | list of rows | {convention, links}"
        elif k == "motors":
            out = "table name | list of mappings (one per joint) | mapping (every joint)"
        elif k == "mapping" and self.items is not None and self.values is not None:
            n = f" of {self.count[0]}..{self.count[1]}" if self.count else ""
            out = f"list{n} | mapping {self.values.name} -> list"
        elif k == "mapping" and self.items is not None:
            n = f" of {self.count[0]}..{self.count[1]}" if self.count else ""
            out = "mapping {" + ", ".join(self.names) + "} | list" + n
        elif self.values is not None and not self.children:
            v = self.values
            out = f"mapping {v.name} -> " + ("{" + ", ".join(v.names) + "}" if v.children else
                                             f"({v.type_text()})")
        else:
            out = "mapping"
        for a in self.also:
            out += f" | {a}"
        if self.nullable:
            out += " | null"
        if self.required:
            out += ", required"
        if long and k in ("number", "numbers", "inertia"):
            out += "; a number may be a constant expression (pi/2, -160*deg)"
        return out

    def default_words(self) -> str:
        """The default in words ('' when there is none)."""
        if self.default_text:
            return self.default_text
        if self.default is NO_DEFAULT:
            # a mapping whose every key has a default defaults to them (controller.poles)
            kids = self.children if self.kind == "mapping" and not self.required else ()
            if kids and all(k.default is not NO_DEFAULT and not k.default_text for k in kids):
                return "{" + ", ".join(f"{k.name}: {_yaml(k.default)}" for k in kids) + "}"
            return ""
        return _yaml(self.default)

    def condition(self) -> str:
        """When the key applies ('' always)."""
        parts = []
        if self.applies_to:
            parts.append(f"controller.formulation {' or '.join(self.formulations)} only")
        if self.when:
            sib, val = self.when
            sib = " or ".join(sib) if isinstance(sib, tuple) else sib
            parts.append(f"only with {sib}" if val is None else f"only when {sib} is {val}")
        return "; ".join(parts)


def _yaml(v: Any) -> str:
    """A default as YAML writes it."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return _num(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_yaml(x) for x in v) + "]"
    return str(v)


def _lq_defaults(k: Key) -> Key:
    """An LQ loop's block whose default is its weights' defaults (q_rate, which defaults to q,
    left out, and controller.lq's switch ``integral``, off): ``{q: 100, r: 0.01, horizon: null}``."""
    kids = [c for c in k.children if c.default is not NO_DEFAULT and c.name != "integral"]
    return dataclasses.replace(k, default_text="{" + ", ".join(f"{c.name}: {_yaml(c.default)}" for c in kids) + "}")


def _lq_keys(on: str, horizon: str, example_horizon: float, integral: bool = False) -> tuple[Key, ...]:
    """The weights of an LQ loop on the error columns `on` (controller.lq, the coordinator);
    with `integral` also the key ``integral`` (controller.lq only: the error's integral in the
    corrector's state)."""
    return (
        Key("q", "number", f"State weight (Q = q I on {on} per channel).",
            range=Range(0, LQ_Q_MAX), default=100.0, example=1e4),
        Key("r", "number", "Input weight (R = r).", range=Range(*LQ_R), default=0.01, example=0.1),
        Key("q_rate", "number", "State weight of the error's derivatives: Q = diag(q, "
            "q_rate, ..., q_rate) on [e, e', ...] per channel (001 eq. 14 leaves Q "
            "any positive semidefinite matrix; 0 weights the error alone).",
            range=Range(0, LQ_Q_MAX), default_text="q (Q = q I)", example=0.0),
        Key("horizon", "number", f"{horizon}; null: the steady-state gain.", unit="s",
            range=Range(*HORIZON), default=None, default_text="null (the steady-state gain)",
            nullable=True, message_unit="s (or null: the steady-state gain)", example=example_horizon)
    ) + ((Key("integral", "bool", "Integral action on every output: the integral of each output's "
              "error joins the corrector's state, [int(e), e, ..., e^(r-1)], with the channel "
              "polynomial one degree up, (s^2 + 2 zeta omega_n s + omega_n^2)(s + omega_n)^(r-1), "
              "and the LQ gain of that chain (the same Riccati equation); summed each tick over "
              "controller.period, held while a torque is clipped or the tick is held (no windup). "
              "Removes the steady error a wrong model leaves. Needs poles {zeta, omega_n}; not for "
              "leader_follower.", default=False, example=True),) if integral else ())


def _per_output(k: Key, motion: float, force: float) -> Key:
    """`k` (a list of numbers, one per output of an object on a surface) whose default is
    `motion` for every motion coordinate and `force` for f_n (002 sec. 4): its default is the
    pair (motion, force), which the sliding laws' reader spreads over the outputs."""
    return dataclasses.replace(k, default=(motion, force), default_text=(
        f"{_num(motion)} per motion coordinate, {_num(force)} for f_n (002 sec. 4)"))
