"""The typed options of every formulation (``controller:`` keys other than ``formulation``,
``poles`` and ``lq``), validated and filled in by :mod:`mac.describe` and the laws' ``keys``
modules.

Kept apart from the law modules so that describe can build them without loading CasADi; like
the laws' specs it imports neither NumPy nor :mod:`mac.schema` (the schema reads the law
registry for its formulations: ``mac schema`` stays light, and no import circle).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

if TYPE_CHECKING:
    import numpy as np

__all__ = ["ClosedChainOptions", "ConstrainedOptions", "LawOptions", "LeaderFollowerOptions", "NULL_DAMPING",
           "TaskSpaceOptions"]

NULL_DAMPING = 10.0
"""The default of ``controller.null_damping``, 1/s (the schema's key takes it from here)."""


def _no_offset() -> "np.ndarray":
    import numpy as np  # when a leader/follower option is built, not at import

    return np.zeros(0)


@dataclass(frozen=True)
class LawOptions:
    """Options every formulation has.

    Attributes
    ----------
    singular_threshold : float or None
        Conditioning estimate below which a tick is damped; None: the default of the real
        type (``mac.schema.SINGULAR_THRESHOLD``).
    torque_limits : ndarray (nu,) or None
        Saturation limits, N m or N; None: no saturation.
    hold_compensation : bool
        The runtime extrapolates each tick's input by half a tick (``u + (u - u_last) / 2``)
        against the zero-order hold's lag (docs/laws/motor_voltage.md, "Sampled data").
    """
    singular_threshold: float | None = None
    torque_limits: np.ndarray | None = None
    hold_compensation: bool = field(default=False, metadata={"digest": "omit default"})


@dataclass(frozen=True)
class TaskSpaceOptions(LawOptions):
    """``formulation: task_space``: one or several independent arms.

    Attributes
    ----------
    null_damping : float
        A redundant arm's self-motion damping, 1/s: H = -null_damping qd (000, eq. 12).
    force_integral : bool
        Integral action on the force outputs (``mac.laws.hybrid``).
    period : float
        The tick period the integrals use (``force_integral``, ``controller.lq.integral``), s;
        with ``sampled`` the tick the law is discretized over.
    sampled : bool
        The law designed for the zero-order hold over ``period``: the held input takes each
        motor's current (voltage input, ``mac.laws.motor_voltage.law``) or its rate (flexible
        joints, ``mac.laws.flexible_joint.law``) exactly to the continuous law's end-of-tick
        value (docs/laws/motor_voltage.md and flexible_joint.md, "Sampled data").
    """
    null_damping: float = NULL_DAMPING
    force_integral: bool = field(default=False, metadata={"digest": "omit default"})
    period: float = field(default=0.001, metadata={"digest": "omit default"})
    sampled: bool = field(default=False, metadata={"digest": "omit default"})


@dataclass(frozen=True)
class ClosedChainOptions(LawOptions):
    """``formulation: closed_chain``: several arms holding one object.

    Attributes
    ----------
    load_weights : ndarray (nu,) or None
        W of the minimum weighted-energy distribution (002, eq. 36-37).
    internal_wrench : dict of str to ndarray (6,), or 'free'
        Each arm's commanded internal wrench on the object (object frame, N and N m), or
        'free' for the pure minimum weighted-energy distribution.
    null_damping : float
        A redundant chain's self-motion damping, 1/s: each arm with more joints than object
        coordinates takes H_i = -null_damping theta_i' in its Jacobian's null space (000, eq.
        12); no role in a non-redundant chain (and not in its digest at the default).
    period : float
        The tick period the integral of ``controller.lq.integral`` uses, s (not in the
        digest at the default).
    """
    load_weights: np.ndarray | None = None
    internal_wrench: Mapping[str, np.ndarray] | str = field(default_factory=dict)
    null_damping: float = field(default=NULL_DAMPING, metadata={"digest": "omit default"})
    period: float = field(default=0.001, metadata={"digest": "omit default"})


@dataclass(frozen=True)
class LeaderFollowerOptions(TaskSpaceOptions):
    """``formulation: leader_follower``: two arms or more, each linearized and decoupled on its own
    (001, "coordinated control of distinguished arms", eq. 24-31).

    Attributes
    ----------
    leader : str
        The arm that tracks the references (robot "a").
    offset : ndarray (k * followers,)
        The constant d of each follower, in file order (output coordinates, m and rad):
        e_rel = y_follower - y_leader - d.
    coordinator : mapping or None
        ``{q, r, horizon}`` of the optimal coordinator on [e_rel, e_rel'] (001, eq. 30-31);
        None: the follower's PD alone (loop 1 of 001 Fig. 3 off).
    follower : str
        ``measured``: the follower's target is the leader's measured output plus d; ``plan``:
        the leader's desired output (the references) plus d (001 Fig. 3).
    corrector : mapping or None
        ``{q, r, horizon}`` of the follower's own LQ corrector on its tracking error (loop 3 of
        001 Fig. 3; ``plan`` only); None: none.
    """
    leader: str = ""
    offset: np.ndarray = field(default_factory=_no_offset)
    coordinator: Mapping | None = None
    # (new keys: their defaults leave the digests of files without them unchanged)
    follower: str = field(default="measured", metadata={"digest": "omit default"})
    corrector: Mapping | None = field(default=None, metadata={"digest": "omit default"})


@dataclass(frozen=True)
class ConstrainedOptions(ClosedChainOptions):
    """``formulation: variable_structure`` (002) or ``adaptive_sliding_mode`` (003): the held
    object slides on a rigid surface (``object.constraint``).

    Attributes
    ----------
    period : float
        The tick period the force integral and the adaptation accumulate over, s.
    sliding : mapping of str to ndarray (ny,)
        ``lambda``, ``R``, ``epsilon``, ``boundary``, ``bounds`` per output in output order
        (motion coordinates, then f_n): 002 eq. 22-25 (003 eq. 38-42: lambda, R as K_d, the
        force entry of lambda as K_lambda).
    adaptation : mapping or None
        ``{gamma, bounds, boundary}`` of 003 eq. 40-41 (adaptive_sliding_mode only).
    """
    internal_wrench: Mapping[str, np.ndarray] | str = "free"
    period: float = 0.001
    sliding: Mapping = field(default_factory=dict)
    adaptation: Mapping | None = None
