"""The plant of a system (:func:`make_plant`) and its nominal and scaled link parameters.

:func:`make_plant` picks the plant by :func:`mac.laws.actuation` and by the system's law
(:func:`mac.laws.formulation`: whether its arms hold an object); :func:`nominal_params` reads
the nominal plant's link parameters, :func:`scaled_params` the per-arm "actual" sets of 001's
Table 2.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ...laws import actuation, formulation
from .box import BoxPlant
from .closed_chain import ClosedChainPlant
from .contact import ContactPlant
from .flexible import FlexiblePlant
from .flexible_closed_chain import FlexibleClosedChainPlant
from .motor import MotorPlant
from .params import _read_params
from .rigid import Plant
from .surface import SurfacePlant

if TYPE_CHECKING:
    from ...describe import System


def make_plant(system: System, perturbation: float = 0.0, params=None, contact=None,
               torque_scale: float = 1.0):
    """The plant of `system`: by :func:`mac.laws.actuation` and whether the arms hold an object.

    `perturbation` scales the links' (and the object's) masses and inertias by 1 + p;
    `params` then sets the actual values where it gives them (:func:`nominal_params`'s layout:
    ``{arm: {"mass": (n,), "com": (n, 3), "inertia": (n, 3, 3)}, "object": {"mass", "com",
    "inertia"}}``, absolute, the model's link frames; absent keys keep the model's value);
    `contact`: keyword arguments of :class:`ContactPlant` (``environment``, ``sensor_noise``,
    ``sensor_bias``, ``seed``) for a system with an environment or sensors; `torque_scale`:
    the actuators' gain of a torque-driven free arm's :class:`Plant` (ValueError elsewhere).
    An object on a surface (``object.constraint``) gets :class:`SurfacePlant` (its object
    ``simulate.plant.object`` where the file gives one)."""
    act = actuation(system)
    closed = formulation(system).holds_object
    if torque_scale != 1.0:
        if closed or act != "torque" or system.environment or system.sensors or contact:
            raise ValueError("torque_scale: an actuator gain is simulated for torque-driven free "
                             "arms without contact (Plant) only")
        return Plant(system, perturbation, params, torque_scale)
    if closed:
        if act == "voltage":
            raise ValueError("a closed chain of voltage-driven arms has no plant yet (the motor "
                             "plant is for free arms)")
        if system.object.constraint is not None:  # the object on a surface (002, 003)
            if act != "torque":
                raise ValueError("an object on a surface (object.constraint) has a plant for "
                                 "torque-driven rigid arms only (SurfacePlant)")
            return SurfacePlant(system, perturbation, params=params)
        return (FlexibleClosedChainPlant if act == "flexible" else ClosedChainPlant)(system, perturbation,
                                                                                    params=params)
    if params and "object" in params:
        raise ValueError("params: 'object' is for a closed chain; these arms hold no object")
    if act == "torque" and (system.environment or system.sensors):
        contact = dict(contact or {})
        if contact.get("box") is not None:
            return BoxPlant(system, perturbation, params, **contact)
        contact.pop("box", None)
        return ContactPlant(system, perturbation, params, **contact)
    if contact:
        raise ValueError("contact options (environment, sensor_noise, ...) need a system with "
                         "environment or sensors")
    return {"torque": Plant, "voltage": MotorPlant, "flexible": FlexiblePlant}[act](system, perturbation, params)


def scaled_params(system: System, errors: "dict[str, float]") -> dict:
    """The nominal link parameters (:func:`nominal_params`) with each named arm's masses and
    inertias times ``1 + errors[arm]`` (its centres of mass unchanged): the per-arm
    "actual" parameter sets of 001's Table 2, in the layout of ``params``."""
    p = nominal_params(system)
    for arm, e in errors.items():
        p[arm] = {"mass": p[arm]["mass"] * (1 + e), "inertia": p[arm]["inertia"] * (1 + e)}
    return p


def nominal_params(system: System) -> dict:
    """The plant's link parameters of `system` as its model has them (no perturbation), in
    the layout of ``params`` (:func:`make_plant`): ``{arm: {"mass": (n,), "com": (n, 3),
    "inertia": (n, 3, 3)}, "object": {...}}`` (the object only for a closed chain).
    ``make_plant(system, params=nominal_params(system))`` is the nominal plant exactly."""
    return _read_params(make_plant(system).param_slots())
