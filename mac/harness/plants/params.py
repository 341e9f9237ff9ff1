"""The plants' actual link parameters (``params``) and the joints' friction.

Every plant takes ``params``, its links' actual parameters (absolute values, in the link frames
of its Pinocchio model; :func:`mac.harness.plants.nominal_params` gives the nominal ones), and
applies them by :func:`apply_params` after the perturbation.  Joint friction the controller does
not model, ``tau_f = b qd + fc tanh(qd / FRICTION_EPS)`` per joint (viscous b, N m s/rad; Coulomb
fc, N m, smoothed over ``FRICTION_EPS`` = 0.05 rad/s so that the fixed-step RK4 stays stable: its
slope fc / (eps I) on a joint of inertia I must stay well below 2.8 / dt), opposes the torque on
the links in every plant: the arms' own (``arms[].friction``, which the law compensates) unless
``params`` gives ``viscous`` / ``coulomb`` for the arm (a campaign's draw), none without either.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ...describe.data import FRICTION_SMOOTHING

#: the rate over which the Coulomb friction's sign is smoothed (tanh), rad/s (m/s): the law's
FRICTION_EPS = FRICTION_SMOOTHING
#: the friction fields of ``params`` (per arm, one value per joint, >= 0)
FRICTION_FIELDS = ("viscous", "coulomb")
#: the elastic joints' actual stiffness in ``params`` (per arm, one value per joint, > 0, N m/rad
#: or N/m; read by the plants of flexible joints, :func:`stiffness_params`)
STIFFNESS_FIELD = "joint_stiffness"
#: the DC motors' actual electrical constants in ``params`` (per arm, one value per joint: kt
#: N m/A, ke V s/rad, R ohm, L H; read by the voltage plant, :func:`motor_params`)
MOTOR_FIELDS = ("torque_constant", "back_emf", "resistance", "inductance")


def joint_friction(qd: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray) -> np.ndarray:
    """The joints' friction torques b qd + fc tanh(qd / FRICTION_EPS) (N m, N), opposing the
    motion: they are subtracted from the torque on the links."""
    return viscous * qd + coulomb * np.tanh(qd / FRICTION_EPS)


# ------------------------------------------------------------------ per-sample link parameters
#
# ``params`` = {arm_name: {"mass": (n,), "com": (n, 3), "inertia": (n, 3, 3)},
#               "object": {"mass": float, "com": (3,), "inertia": (3, 3)}}
# the plant's actual link parameters, absolute values, in the link frames of the plant's
# Pinocchio model (n = the arm's joints; com = the lever from the joint frame, inertia about
# the centre of mass); any key (arm, object, field) may be absent: the model's value.

def _check_params(params, slots: dict) -> None:
    """ValueError for an unknown arm or field, or a value of the wrong shape."""
    if params is None:
        return
    for name, p in params.items():
        if name not in slots:
            raise ValueError(f"params: {name!r} is neither an arm of the system nor 'object' "
                             f"(expected keys among {sorted(slots)})")
        if not isinstance(p, dict):
            raise ValueError(f"params[{name!r}]: expected a mapping of mass, com, inertia")
        n = len(slots[name][1])
        obj = name == "object"
        shapes = {"mass": () if obj else (n,), "com": (3,) if obj else (n, 3),
                  "inertia": (3, 3) if obj else (n, 3, 3)}
        if not obj:
            shapes.update({k: (n,) for k in (*FRICTION_FIELDS, STIFFNESS_FIELD, *MOTOR_FIELDS)})
        for k, v in p.items():
            if k not in shapes:
                raise ValueError(f"params[{name!r}]: unknown field {k!r} (expected {', '.join(shapes)})")
            if np.shape(v) != shapes[k]:
                raise ValueError(f"params[{name!r}][{k!r}]: expected shape {shapes[k]}, got {np.shape(v)}")
            if k in FRICTION_FIELDS and not np.all(np.asarray(v, float) >= 0):
                raise ValueError(f"params[{name!r}][{k!r}]: expected friction coefficients >= 0, got {v!r}")
            if k == STIFFNESS_FIELD and not np.all(np.asarray(v, float) > 0):
                raise ValueError(f"params[{name!r}][{k!r}]: expected stiffnesses > 0, got {v!r}")
            # (an inductance may be 0: the model without one keeps it 0 at any relative error)
            if k in MOTOR_FIELDS and not np.all(np.asarray(v, float) >= 0 if k == "inductance" else
                                                np.asarray(v, float) > 0):
                raise ValueError(f"params[{name!r}][{k!r}]: expected motor constants > 0, got {v!r}")


def apply_params(params, slots: dict) -> None:
    """Set the inertias of `slots` ({name: (pin.Model, [joint ids])}) from `params` (the
    layout above): ``pin.Inertia(mass, com, inertia)``, the model's value where a key is absent."""
    _check_params(params, slots)
    if not params:
        return
    for name, p in params.items():
        model, ids = slots[name]
        for k, j in enumerate(ids):
            I = model.inertias[j]
            pick = (lambda key, nominal: np.asarray(p[key], float)) if name == "object" else \
                   (lambda key, nominal: np.asarray(p[key], float)[k])
            mass = float(pick("mass", None)) if "mass" in p else I.mass
            com = pick("com", None).copy() if "com" in p else I.lever.copy()
            inertia = pick("inertia", None).copy() if "inertia" in p else I.inertia.copy()
            model.inertias[j] = pin.Inertia(mass, com, inertia)


def friction_params(params, arms) -> tuple[np.ndarray, np.ndarray] | None:
    """(viscous, coulomb) stacked over `arms` (the system's): per arm, `params`' where it gives
    them, else the arm's own ``arms[].friction``, else zeros; None when neither gives any."""
    params = params or {}
    if not any(k in params.get(a.name, {}) for a in arms for k in FRICTION_FIELDS) \
            and all(a.friction is None for a in arms):
        return None

    def field(a, i, k):
        if k in params.get(a.name, {}):
            return np.asarray(params[a.name][k], float)
        return np.array(a.friction[i], float) if a.friction is not None else np.zeros(a.nq)

    viscous, coulomb = (np.concatenate([field(a, i, k) for a in arms]) for i, k in enumerate(FRICTION_FIELDS))
    return viscous, coulomb


def stiffness_params(params, arms, nominal: np.ndarray) -> np.ndarray:
    """K of every joint (nq,) stacked over `arms`: ``params[arm]["joint_stiffness"]`` where
    given, else the arm's part of `nominal` (the system's)."""
    out, k = np.array(nominal, dtype=float), 0
    for a in arms:
        got = (params or {}).get(a.name, {}).get(STIFFNESS_FIELD)
        if got is not None:
            out[k:k + a.nq] = np.asarray(got, dtype=float)
        k += a.nq
    return out


def motor_params(params, arms, nominal: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """kt, ke, R, L of every joint (nq,) each, stacked over `arms`: ``params[arm][field]``
    where given (:data:`MOTOR_FIELDS`), else the arm's part of `nominal` (the system's)."""
    out = {f: np.array(nominal[f], dtype=float) for f in MOTOR_FIELDS}
    k = 0
    for a in arms:
        for f in MOTOR_FIELDS:
            got = (params or {}).get(a.name, {}).get(f)
            if got is not None:
                out[f][k:k + a.nq] = np.asarray(got, dtype=float)
        k += a.nq
    return out


def _read_params(slots: dict) -> dict:
    out = {}
    for name, (model, ids) in slots.items():
        I = [model.inertias[j] for j in ids]
        if name == "object":
            out[name] = {"mass": float(I[0].mass), "com": I[0].lever.copy(), "inertia": I[0].inertia.copy()}
        else:
            out[name] = {"mass": np.array([i.mass for i in I]), "com": np.array([i.lever for i in I]),
                         "inertia": np.array([i.inertia for i in I])}
    return out
