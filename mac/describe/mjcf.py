"""MJCF arms (``arms[].mjcf``): what MuJoCo's own compiler says of a file Pinocchio reads.

Pinocchio parses the file (``buildModelFromMJCF``) and :mod:`mac.describe.urdf` reduces it
to the root -> tip chain with the URDF arms' checks: one reading of the chain, and the model
stage's numbers are Pinocchio's inertias as they are for a URDF.  MuJoCo compiles the same
file here, for what Pinocchio's model does not hold or reads otherwise, and refuses

* a file MuJoCo does not compile (it is not the user's MuJoCo model then);
* a body whose inertia MuJoCo derives from its geoms (no ``<inertial>``, or
  ``compiler inertiafromgeom="true"``): the two parsers derive it differently (meshes);
* passive joint forces on the chain (``damping``, ``frictionloss``, ``stiffness``), gravity
  compensation (``gravcomp``), tendons with passive forces: mac's model is the rigid bodies
  and the armature, so the exact law would leave them uncancelled;
* a locked joint (off the chain) with ``ref`` not 0: Pinocchio holds it at q = 0, MuJoCo's
  plant welds its body at the file's pose, q = ref;
* a joint equality coupling a chain joint (as the URDF's mimic joints), and the other
  equality constraints (closed loops mac does not model).

The MuJoCo plant (:mod:`mac.harness.mujoco_plant`) then loads the file itself.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .text import _clip, _num

__all__ = ["check_mjcf", "compile_mjcf"]


def compile_mjcf(path: Path, fail) -> tuple[Any, Any]:
    """MuJoCo's spec and compiled model of `path`.

    Parameters
    ----------
    path : Path
    fail : callable
        ``fail(key, message)`` -> exception to raise.

    Returns
    -------
    spec : mujoco.MjSpec
    model : mujoco.MjModel
    """
    try:
        import mujoco
    except ImportError:
        raise fail("mjcf", "an MJCF arm is checked with MuJoCo's compiler; expected MuJoCo "
                           "installed (python -m pip install 'mac[mujoco]')") from None
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        return spec, spec.compile()
    except Exception as exc:  # MuJoCo raises ValueError with the element and line
        said = " ".join(str(exc).split())
        raise fail("mjcf", f"MuJoCo could not compile {path.name}: {_clip(said, 200)}") from None


def check_mjcf(path: Path, full: Any, chain: list[int], fail) -> None:
    """Refuse what Pinocchio's reading of an MJCF file would get wrong (the module docstring).

    Parameters
    ----------
    path : Path
    full : pinocchio.Model
        Pinocchio's model of the whole file.
    chain : list of int
        Joint ids (of `full`) of the root -> tip chain, root first.
    fail : callable
        ``fail(key, message)`` -> exception to raise; the key ``mjcf`` or ``mjcf<joint>``.
    """
    import mujoco

    spec, m = compile_mjcf(path, fail)
    obj, name = mujoco.mjtObj, mujoco.mj_id2name
    if spec.compiler.inertiafromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE:
        raise fail("mjcf", f"{path.name} sets compiler inertiafromgeom=\"true\" (MuJoCo derives every "
                           "inertia from the geoms); expected the bodies' <inertial> elements")
    for b in spec.bodies[1:]:
        bid = mujoco.mj_name2id(m, obj.mjOBJ_BODY, b.name) if b.name else -1
        if bid > 0 and not b.explicitinertial and m.body_mass[bid] > 0:
            raise fail("mjcf", f"body '{b.name}' of {path.name} has no <inertial> (MuJoCo derives its "
                               f"{_num(float(m.body_mass[bid]))} kg from its geoms, which Pinocchio "
                               "reads otherwise); expected an explicit <inertial>")
        if bid > 0 and m.body_gravcomp[bid] != 0:
            raise fail("mjcf", f"body '{b.name}' of {path.name} has gravcomp "
                               f"{_num(float(m.body_gravcomp[bid]))}; expected 0 (mac's law "
                               "compensates gravity itself)")
    on_chain = {full.names[j] for j in chain}
    for j in range(m.njnt):
        jn = name(m, obj.mjOBJ_JOINT, j)
        dof, adr = m.jnt_dofadr[j], m.jnt_qposadr[j]
        if jn in on_chain:
            for what, v in (("damping", m.dof_damping[dof]), ("frictionloss", m.dof_frictionloss[dof]),
                            ("stiffness", m.jnt_stiffness[j])):
                if np.any(np.asarray(v) != 0):
                    raise fail(f"mjcf<{jn}>", f"joint '{jn}' of {path.name} has {what} "
                               f"{_num(float(np.ravel(v)[0]))}; expected 0: mac's model is the rigid "
                               "bodies and the armature, without joint friction or springs")
        elif m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) and m.qpos0[adr] != 0:
            raise fail(f"mjcf<{jn}>", f"joint '{jn}' of {path.name} is off the chain, held at 0, and has "
                       f"ref {_num(float(m.qpos0[adr]))}; expected ref 0 (MuJoCo would hold it at ref)")
    for t in range(m.ntendon):
        if m.tendon_stiffness[t] != 0 or m.tendon_damping[t] != 0 or m.tendon_frictionloss[t] != 0:
            raise fail("mjcf", f"tendon '{name(m, obj.mjOBJ_TENDON, t)}' of {path.name} has passive "
                               "forces; expected tendons without stiffness, damping or frictionloss")
    for e in range(m.neq):
        en = name(m, obj.mjOBJ_EQUALITY, e) or f"#{e}"
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            raise fail("mjcf", f"equality '{en}' of {path.name} is a {mujoco.mjtEq(m.eq_type[e]).name[5:].lower()} "
                               "constraint; expected none but joint couplings off the chain (mac "
                               "models serial chains)")
        pair = [name(m, obj.mjOBJ_JOINT, int(i)) for i in (m.eq_obj1id[e], m.eq_obj2id[e]) if i >= 0]
        if on_chain.intersection(pair):
            raise fail("mjcf", f"equality '{en}' of {path.name} couples joints {' and '.join(pair)}, "
                               "one on the root -> tip chain; coupled joints are not modelled "
                               "(expected independent joints: choose a tip before the coupled joints)")
