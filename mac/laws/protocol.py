"""The protocol of a control law: everything a stage or the harness may ask of a law.

A law is a package ``mac/laws/<name>/``: its ``__init__.py`` holds its :class:`Law` (light: no
CasADi, and no NumPy at import, which its methods load where they use it: mac.schema reads the
registry, so describe, the CLI, ``mac schema`` and ``import mac`` stay fast), its ``keys.py``
the reading of its own ``controller:`` keys (:meth:`Law.read_options`), its ``law.py`` the
feedback built with CasADi (``build(system, model, warn) -> ControlLaw | DirectLaw``), and
beside them what is only its own.  The stages call the methods below and never compare a
formulation's name; a new law overrides what differs and is one line of
:data:`mac.laws.PACKAGES` (docs/architecture.md, "Adding a law").  What the harness asks of a
law (its run's start, its report lines, metrics and plots) is the other half of the protocol,
:class:`mac.harness.lawharness.LawHarness`, which a law overrides in ``mac/laws/<name>/harness.py``
(the harness is the layer above the laws; the spec never imports it).
"""
from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ..files import CSRC
from .options import LawOptions

if TYPE_CHECKING:
    import numpy as np

    from ..describe import OptionsContext
    from ..describe.reader import _Reader
    from ..describe import Simulation, System
    from ..model import Model
    from .base import ControlLaw, DirectLaw

__all__ = ["Law", "POSE_NAMES", "jacobian_ratio"]


#: fail(key, message) -> the exception to raise (a DescribeError naming the file, a CampaignError)
Fail = Callable[[str, str], Exception]


#: the pose outputs per ``task.orientation``
POSE_NAMES = {"zyx": ("x", "y", "z", "yaw", "pitch", "roll"), "none": ("x", "y", "z"),
              "planar": ("x", "y", "yaw")}


def jacobian_ratio(J: np.ndarray) -> float:
    """sigma_min / sigma_max of J (0 when J is not finite or zero)."""
    import numpy as np  # not at import: mac.schema reads the registry (mac schema stays light)

    if not np.all(np.isfinite(J)):
        return 0.0
    sv = np.linalg.svd(J, compute_uv=False)
    return float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0


class Law:
    """One control law: the formulation it answers, the arms it drives, and its hooks.

    Attributes
    ----------
    name : str
        The package under mac.laws (``mac.laws.<name>.law`` builds it).
    formulation : str
        The value of ``controller.formulation`` it answers.
    actuation : str
        ``torque``, ``voltage`` or ``flexible`` (:func:`mac.laws.actuation`).
    contact : bool
        It is the formulation's law for measured contact wrenches (``task.force``, ``sensors``).
    options : type
        Its typed options (a :class:`~mac.laws.options.LawOptions`).
    holds_object : bool
        The arms hold one object whose pose is the output (one closed chain), instead of each
        arm's tip pose being its own outputs.
    on_surface : bool
        The held object slides on a rigid surface (``object.constraint``, 002 and 003): the
        outputs are its motion coordinates on the surface and the normal force.
    pairs : bool
        Two arms whose outputs are compared (leader/follower, 001 eq. 24-31): the references
        drive the leader's outputs only.
    summary : str
        One line for the registry's table and ``mac explain``.
    tables : tuple of str
        The papers' tables this law reproduces (``mac simulate --table``, :mod:`mac.harness.paper`).
    keys : tuple of mac.keys.Key
        The ``controller:`` keys only this law's formulation has, declared beside its spec
        with ``applies_to=<its formulation>`` (:func:`mac.laws.law_keys`: the schema hangs
        them under ``controller``, so describe, ``mac explain``, the key table and the JSON
        Schema know them); :meth:`read_options` reads them.
    unused : dict of str to str
        The schema's shared ``controller:`` keys (``poles``, ``lq``, ``period``,
        ``null_damping``, ``hold_compensation``) this law does not take, each with why.  A key
        that no law of a formulation takes does not apply to it (:func:`mac.laws.takes`: the
        key table, the JSON Schema), and describe refuses it with that reason.
    status_words : str
        What the status lines call it: a run without a status bit applied it on every tick
        (:func:`mac.harness.simulate.status_summary`).
    default : bool
        Its formulation is what a file that names none gets for arms of its actuation (free
        arms, no contact), unless the file's controller block sets a key of :attr:`unused`
        (then the schema's default): :func:`mac.laws.default_formulation`.
    runtime_parameters : bool
        It takes ``codegen.runtime_parameters`` (describe refuses them for a law that does not).
    joint_friction : bool
        It compensates the arms' joint friction (``arms[].friction``): its model and torque
        come from :func:`mac.model.rnea` and the arm's bias, which carry it; describe refuses
        the key for a law without it.
    """
    name: str = ""
    formulation: str = ""
    actuation: str = "torque"
    contact: bool = False
    options: type = LawOptions
    holds_object: bool = False
    on_surface: bool = False
    pairs: bool = False
    summary: str = ""
    tables: tuple[str, ...] = ()
    keys: tuple = ()
    unused: dict[str, str] = {}
    status_words: str = "the exact linearizing law"
    default: bool = False
    #: the law takes codegen.runtime_parameters (its linearization and input map are built with
    #: the model's parameter symbols, :class:`mac.model.RuntimeParameters`)
    runtime_parameters: bool = False
    joint_friction: bool = False

    def __repr__(self) -> str:
        return f"<law {self.name}: {self.formulation}/{self.actuation}{' with contact' if self.contact else ''}>"

    # -- describe --------------------------------------------------------------------------
    def read_options(self, rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> LawOptions:
        """This law's typed options from the ``controller:`` keys describe leaves to it.

        describe (:func:`mac.describe.system_from_dict`) calls it on the formulation's first law
        (:func:`mac.laws.formulation`: every law of a formulation reads its keys alike) once the
        arms (with the passive joints of hinge grasps), the object and
        ``controller.torque_limits`` are read.  A law with keys of its own checks them and
        fills them in `extra` (its package's ``keys`` module: loaded here, not with the
        registry), then returns this default.

        Parameters
        ----------
        rd : mac.describe.reader._Reader
            The file's reader: ``rd.fail(key, expected)`` is the error to raise (naming the
            file and the key path); ``rd.block``, ``rd.values`` read against the schema's keys.
        extra : dict
            The ``controller:`` keys other than formulation, input, poles and lq, checked
            against the schema (that they apply to this formulation; booleans, numbers in
            range), ``torque_limits`` resolved and a ``singular_threshold`` at its default
            dropped.
        context : mac.describe.OptionsContext
            What is read so far: ``arms``, ``object`` (None without one), ``task``,
            ``controller`` (the design keys, as :meth:`read_surface` left them; the hook may
            replace it) and ``node`` (the ``controller:`` block as written).

        Returns
        -------
        LawOptions
            ``self.options(**extra)``: its :attr:`options` type, the dataclass defaults for
            what the file leaves out.

        Raises
        ------
        DescribeError
            ``rd.fail(key, expected)`` for a key this law refuses or a value out of its range.
        """
        return self.options(**extra)

    def read_surface(self, rd: "_Reader", extra: dict[str, Any], context: "OptionsContext") -> None:
        """Read the keys this law takes with a held object's surface (an :attr:`on_surface` law:
        its gains, which replace pole placement and the LQ loop), in `extra` as
        :meth:`read_options` does.

        describe calls it as soon as ``object.constraint`` is read (``context.object.constraint``),
        before the arms' torque limits and :meth:`read_options`; `context` holds the arms, the
        object, the task, the controller (which it may replace: the LQ loop dropped) and the
        block as written.  Default: nothing to read."""

    def check_contact(self, rd: "_Reader", context: "OptionsContext") -> None:
        """Refuse contact keys this law cannot use (raise ``rd.fail(key, expected)``).

        describe calls it when the file has ``task.force``, ``environment`` or ``sensors`` and
        the formulation has a law for contact (:attr:`contact`), before it checks them against
        the arms; ``context`` then also holds ``environment``, ``sensors``, ``task.force`` and
        the typed options (``context.controller.options``).  Default: nothing to refuse."""

    # -- compile ---------------------------------------------------------------------------
    def build(self, system: "System", model: "Model",
              warn: Callable[[str], None] | None = None) -> "ControlLaw | DirectLaw":
        """The feedback of `system` (``mac.laws.<name>.law.build``); with
        ``controller.lq.integral`` every output has integral action (``integral_rows``: the
        channel one degree up on [int(e), e, ..], its LQ gain on that chain)."""
        law = importlib.import_module(f"mac.laws.{self.name}.law").build(system, model, warn)
        lq = system.controller.lq
        if lq is not None and lq.get("integral") and hasattr(law, "integral_rows"):
            law.integral_rows = sorted(set(law.integral_rows) | set(range(law.nv)))
        return law

    # -- simulate --------------------------------------------------------------------------
    def check_simulation(self, system: "System", sim: "Simulation | None", fail: Fail) -> None:
        """Refuse a ``simulate:`` block this law cannot start from (raise ``fail(key, why)``);
        `sim` None: the file has none (the default run, chosen later, is checked again).

        A held object's chain starts from the object's pose, at rest (q0 is the guess of
        the closure's inverse kinematics)."""
        if not self.holds_object or sim is None:
            return
        if sim.object_pose is None:
            raise fail("simulate.object_pose", "missing: a closed-chain simulation starts from the "
                       "object's pose (q0 is the guess of the closure IK)")
        import numpy as np

        if np.any(np.asarray(sim.qd0) != 0):
            raise fail("simulate.qd0", "expected zeros: the closed-chain plant starts at rest")

    def reference_rows(self, system: "System") -> tuple[np.ndarray, np.ndarray] | None:
        """The indices of the outputs the references drive and of those that follow them, in
        the plant's stacked y; None: the references drive every output."""
        return None

    def internal_outputs(self, system: "System") -> int:
        """How many outputs follow the motion outputs as commanded internal wrenches (held at
        their command by the reference); 0 for most laws."""
        return 0

    def internal_command(self, system: "System") -> np.ndarray:
        """The commanded values of :meth:`internal_outputs` (k,)."""
        import numpy as np

        return np.zeros(self.internal_outputs(system))

    def output_names(self, system: "System") -> list[str]:
        """Names of the outputs y in order: x, y, z, yaw, pitch, roll (``zyx``), x, y, z
        (``none``), x, y, yaw (``planar``), prefixed by the arm's name with several arms."""
        per = POSE_NAMES[system.task.orientation]
        if len(system.arms) == 1:
            return list(per)
        return [f"{a.name} {n}" for a in system.arms for n in per]

    def conditioning(self, system: "System", model: "Model", q: np.ndarray) -> float:
        """sigma_min / sigma_max of the output Jacobian at `q` (the start search's measure: 0
        at a singularity or where the output map is not finite)."""
        import numpy as np

        return jacobian_ratio(model.output_jacobian(np.asarray(q, dtype=float)))

    def default_run_refusal(self, system: "System") -> str | None:
        """Why a system without a ``simulate:`` block has no default run (None: it has one)."""
        return None

    def plant_sensors(self, plant: Any) -> int:
        """How many sensor values the controller reads from `plant` each tick."""
        return int(getattr(plant, "nmeas", 0))

    # -- emit ------------------------------------------------------------------------------
    #: the law's own parts of the C runtime: files of its package ``mac/laws/<name>/`` that fill
    #: slots of the shared tick (:meth:`runtime`)
    runtime_parts: tuple[str, ...] = ()

    def runtime(self, built: "ControlLaw | DirectLaw") -> tuple[Path, ...]:
        """The C runtime of the controller `built` (this law's build), as the parts
        :func:`mac.emit.runtime_source` assembles, in order: ``csrc/mac_runtime.inc`` (every
        controller), the tick of `built` (``built.runtime_base``: the exact linearization's or
        the direct law's), this law's own parts (:attr:`runtime_parts`), then the shared parts
        that the flags of `built` select (``built.runtime_parts``: csrc/mac_xe.inc, ...)."""
        own = Path(importlib.import_module(f"mac.laws.{self.name}").__file__).parent
        return ((CSRC / "mac_runtime.inc", CSRC / built.runtime_base) + tuple(own / p for p in self.runtime_parts)
                + tuple(CSRC / p for p in built.runtime_parts))

    # -- campaign --------------------------------------------------------------------------
    def campaign_refusal(self, system: "System") -> str | None:
        """Why ``mac campaign`` cannot run this law (None: it can)."""
        return None
