"""The arms' chains from DH tables (built-in or written), payloads, and motors and joint
stiffness (``arms[]``)."""
from __future__ import annotations

import dataclasses
import difflib
import types
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from .. import laws as _laws, schema as _schema
from ..laws import actuation as _actuation
from ..schema import MAX_INERTIA
from .text import _clip, _join, _num, _show
from .data import _clean, _rot, Arm, Controller, homogeneous, Joint, Motors
from .reader import _Reader
from .urdf import FORMATS, _urdf_joints


DATA = Path(__file__).parent.parent / "data"



def builtin_tables() -> list[str]:
    """Names of the built-in DH tables (``mac/data/*.yaml``)."""
    return _schema.builtin_tables()


_DH = "arms[].dh"
_ROW = "arms[].dh[]"


def _dh_table(rd: _Reader, node: Any, key: str) -> tuple[str, list[Mapping]]:
    """Return (convention, links) from a DH table mapping or a list of standard rows."""
    spec = _schema.key(_DH)
    most = spec.count[1]
    if isinstance(node, list):
        if not node or len(node) > most:
            raise rd.fail(key, f"expected a non-empty list of at most {most} DH rows; got "
                               f"{len(node)}")
        return "standard", node
    node = rd.block(node, key, spec)
    cs = spec.child("convention")
    conv = rd.choice(cs.get(node), _join(key, "convention"), cs.choices)
    links = node["links"]
    most = spec.child("links").count[1]
    if not isinstance(links, list) or not links or len(links) > most:
        raise rd.fail(_join(key, "links"), f"expected a non-empty list of at most {most} DH "
                                           f"rows; got {_show(links)}")
    return conv, links


def _dh_joints(rd: _Reader, conv: str, links: list, key: str, trusted: bool,
               armature: bool) -> tuple[list[Joint], np.ndarray]:
    """DH rows -> chain joints and the last link frame in the last joint frame.

    Standard DH (Denavit-Hartenberg):  ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
    link frame i at the distal end of link i.  Modified DH (Craig):
    ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``, link frame i on joint i.
    As in the Robotics Toolbox, the joint variable is theta = q + offset (revolute) or
    d = q + offset (prismatic).  The part of A_i before the joint motion becomes the joint
    placement; the part after it is carried to the next joint (and to the tip).
    """
    joints: list[Joint] = []
    carry = np.eye(4)  # link frame i-1 in joint frame i-1
    spec = _schema.key(_ROW)
    s = spec.child
    for i, row in enumerate(links):
        k = f"{key}[{i}]"
        row = rd.block(row, k, spec)
        kind = rd.choice(s("joint").get(row), _join(k, "joint"), s("joint").choices)
        num = lambda name, **b: rd.value(s(name).get(row), _join(k, name), s(name), **b)
        a, alpha = num("a"), num("alpha")
        offset = num("offset", unit="rad" if kind == "revolute" else "m")
        if kind == "revolute":
            if "theta" in row:
                raise rd.fail(_join(k, "theta"), "a revolute joint's theta is its variable; "
                                                 "give a constant angle as 'offset'")
            d, theta = num("d"), 0.0
        else:
            if "d" in row:
                raise rd.fail(_join(k, "d"), "a prismatic joint's d is its variable; "
                                             "give a constant length as 'offset'")
            d, theta = 0.0, num("theta")
        Rz = lambda ang: homogeneous(_rot("z", ang), (0, 0, 0))
        Tz = lambda s: homogeneous(np.eye(3), (0, 0, s))
        if conv == "standard":
            # joint frame = link frame i-1 * Rz(offset | theta) Tz(d part before the motion)
            pre = Rz(offset) if kind == "revolute" else Rz(theta) @ Tz(offset)
            post = homogeneous(np.eye(3), (a, 0, 0)) @ homogeneous(_rot("x", alpha), (0, 0, 0))
            post = (Tz(d) @ post) if kind == "revolute" else post
        else:
            pre = homogeneous(_rot("x", alpha), (0, 0, 0)) @ homogeneous(np.eye(3), (a, 0, 0)) @ (
                Tz(d) @ Rz(offset) if kind == "revolute" else Rz(theta) @ Tz(offset))
            post = np.eye(4)
        placement = _clean(carry @ pre)
        # a built-in table may give a mass of 0 (the PUMA's unmeasured link 1)
        mass = num("m", **({"positive": False, "nonnegative": True} if trusted else {}))
        r = rd.values(row["r"], _join(k, "r"), s("r"))
        # the built-in tables are published data (the PUMA's lumped link 3 breaks the
        # triangle inequality); written rows must describe physical bodies
        inertia = rd.inertia(row["I"], _join(k, "I"), definite=not trusted, physical=not trusted)
        # inertial data are in link frame i = joint frame i * post
        Rp, pp = post[:3, :3], post[:3, 3]
        motor = {name: row[name] for name in ("Jm", "G", "B", "Tc", "tau_max") if name in row}
        for name in ("Jm", "G", "B"):
            if name in motor:
                motor[name] = num(name)
        if "Tc" in motor:
            motor["Tc"] = tuple(rd.values(motor["Tc"], _join(k, "Tc"), s("Tc")))
        if "tau_max" in motor:
            motor["tau_max"] = num("tau_max")
        qlim = None
        if "qlim" in row:
            qlim = tuple(rd.values(row["qlim"], _join(k, "qlim"), s("qlim")))
            if not qlim[0] < qlim[1]:
                raise rd.fail(_join(k, "qlim"), f"expected [lower, upper] with lower < upper; "
                                                f"got [{_num(qlim[0])}, {_num(qlim[1])}]")
        arm_val = 0.0
        if armature:
            if "Jm" not in motor or "G" not in motor:
                raise rd.fail(k, "armature: true needs the motor inertia 'Jm' and gear ratio 'G'")
            arm_val = motor["Jm"] * motor["G"] ** 2  # rotor inertia reflected through the gear
            if not 0 <= arm_val <= MAX_INERTIA:
                raise rd.fail(k, f"expected a reflected rotor inertia Jm G^2 in [0, "
                                 f"{_num(MAX_INERTIA)}] kg m^2; got {_num(arm_val)}")
        joints.append(Joint(name=f"joint{i + 1}", kind=kind, axis=np.array([0.0, 0.0, 1.0]),
                            placement=placement, mass=mass, com=Rp @ r + pp,
                            inertia=Rp @ inertia @ Rp.T, armature=arm_val, qlim=qlim,
                            motor=motor))
        carry = post
    return joints, _clean(carry)


def _arm(rd: _Reader, node: Any, key: str, base_dir: Path) -> Arm:
    node = rd.block(node, key, _schema.key("arms[]"))
    name = rd.identifier(node["name"], _join(key, "name"))
    given = [k for k in ("dh", "urdf", "mjcf") if k in node]
    if len(given) > 1:  # named at the second: the key that should not be there
        raise rd.fail(_join(key, given[1]), f"expected one of 'dh', 'urdf' or 'mjcf'; the arm "
                                            f"already has '{given[0]}'")
    if not given:
        raise rd.fail(key, "expected exactly one of 'dh' (a DH table), 'urdf' (a URDF file) or "
                           "'mjcf' (a MuJoCo MJCF file)")
    base = rd.placement(node.get("base"), _join(key, "base"))
    tool = rd.placement(node.get("tool"), _join(key, "tool"))
    armature = _schema.key("arms[].armature").get(node)
    if not isinstance(armature, bool):
        raise rd.fail(_join(key, "armature"), f"expected true or false; got {_show(armature)}")
    if "dh" in node:
        for k in ("tip", "root"):
            if k in node:
                raise rd.fail(_join(key, k), "only a URDF or MJCF arm has tip/root frames; a DH arm's "
                                             "tip is its last link frame (move it with 'tool')")
        dh = node["dh"]
        if isinstance(dh, str):
            if dh not in _schema.key(_DH).choices:
                near = difflib.get_close_matches(dh, builtin_tables(), n=1)
                raise rd.fail(_join(key, "dh"), f"unknown DH table '{dh}'"
                              + (f" (did you mean '{near[0]}'?)" if near else "")
                              + f"; built-in tables: {', '.join(builtin_tables())}")
            table_file = DATA / f"{dh}.yaml"
            trd = _Reader(table_file)
            conv, links = _dh_table(trd, yaml.safe_load(table_file.read_text()), "")
            joints, last = _dh_joints(trd, conv, links, "links", True, armature)
            source = f"dh:{dh}"
        else:
            conv, links = _dh_table(rd, dh, _join(key, "dh"))
            lk = _join(key, "dh") + ("" if isinstance(dh, list) else ".links")
            joints, last = _dh_joints(rd, conv, links, lk, False, armature)
            source = "dh:inline"
        first = joints[0]
        joints[0] = Joint(**{**first.__dict__, "placement": _clean(base @ first.placement)})
        arm = Arm(name=name, joints=tuple(joints), tip=_clean(last @ tool), base=base, tool=tool,
                  source=source)
    else:
        fmt = given[0]
        what = FORMATS[fmt][0]
        if "tip" not in node:
            raise rd.fail(_join(key, "tip"), f"missing required key (the {what} frame whose pose is the output)")
        if armature:
            raise rd.fail(_join(key, "armature"), f"a {what} arm takes its armature from the {what} file")
        joints, tip, upath = _urdf_joints(rd, node, key, base_dir, base, tool, fmt)
        arm = Arm(name=name, joints=tuple(joints), tip=tip, base=base, tool=tool,
                  source=f"{fmt}:{node[fmt]}", urdf_tip=node["tip"], urdf_root=node.get("root"),
                  **{fmt: upath})
    arm = _payload(rd, node.get("payload"), _join(key, "payload"), arm)
    return _friction(rd, node.get("friction"), _join(key, "friction"), _actuators(rd, node, key, arm))


def fold_inertia(m1: float, c1: np.ndarray, I1: np.ndarray, m2: float, c2: np.ndarray,
                 I2: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Two rigidly joined bodies as one: (mass, centre of mass, inertia about it), all in one
    frame (the parallel-axis theorem, I_c + m (|r|^2 1 - r r'))."""
    m = m1 + m2
    c = (m1 * np.asarray(c1) + m2 * np.asarray(c2)) / m
    shift = lambda r: float(r @ r) * np.eye(3) - np.outer(r, r)
    return m, c, np.asarray(I1) + m1 * shift(np.asarray(c1) - c) + np.asarray(I2) + m2 * shift(np.asarray(c2) - c)


def _payload(rd: _Reader, node: Any, key: str, arm: Arm) -> Arm:
    """``arms[].payload``: the load's inertia folded into the last joint's body."""
    if node is None:
        return arm
    S = _schema.key
    node = rd.block(node, key, S("arms[].payload"))
    mass = rd.value(node["mass"], _join(key, "mass"), S("arms[].payload.mass"))
    com = rd.values(S("arms[].payload.com").get(node), _join(key, "com"), S("arms[].payload.com"))
    inertia = rd.inertia(node["inertia"], _join(key, "inertia")) if "inertia" in node else np.zeros((3, 3))
    R, p = arm.tip[:3, :3], arm.tip[:3, 3]
    last = arm.joints[-1]
    m, c, I = fold_inertia(last.mass, last.com, last.inertia, mass, R @ com + p, R @ inertia @ R.T)
    joints = arm.joints[:-1] + (Joint(**{**last.__dict__, "mass": m, "com": c, "inertia": _clean(I)}),)
    return dataclasses.replace(arm, joints=joints, payload=(mass, com, inertia))


def _friction(rd: _Reader, node: Any, key: str, arm: Arm) -> Arm:
    """``arms[].friction``: per joint viscous b and Coulomb fc (a number for every joint or a
    list); which laws compensate it is checked once the controller block is read."""
    if node is None:
        return arm
    S = _schema.key
    node = rd.block(node, key, S("arms[].friction"))
    out = []
    for field_ in ("viscous", "coulomb"):
        spec, k = S(f"arms[].friction.{field_}"), _join(key, field_)
        v = spec.get(node)
        out.append(rd.values(v, k, spec, (arm.nq,)) if isinstance(v, list) else np.full(arm.nq, rd.value(v, k, spec)))
    if arm.motors is not None or arm.joint_stiffness is not None:
        raise rd.fail(key, "expected no friction with motors or joint_stiffness: the voltage and "
                      "flexible-joint laws' models carry the motors' own viscous friction B; a "
                      "link-side friction is for rigid torque-driven arms")
    return dataclasses.replace(arm, friction=tuple(out))


_MOTORS = "arms[].motors"
#: The smallest motor constants (SI units) a file may give, above the schema's 0 (issue 24):
#: below them the motor's equations leave double precision (an inductance of 5e-324 is 1 / 0).
MIN_MOTOR = {"rotor_inertia": 1e-12, "torque_constant": 1e-9, "back_emf": 1e-9, "resistance": 1e-9,
             "inductance": 1e-9}
#: The softest joint spring, N m/rad (N/m).
MIN_JOINT_STIFFNESS = 1e-3
_MOTOR_KEYS = _schema.key(_MOTORS).items.names
NEEDS = {"flexible": ("gear", "rotor_inertia"),
         "voltage": ("gear", "rotor_inertia", "torque_constant", "back_emf", "resistance", "inductance")}
"""The motor keys each actuation's model uses (:func:`mac.laws.actuation`)."""


def _actuators(rd: _Reader, node: Mapping, key: str, arm: Arm) -> Arm:
    """`arm` with its ``motors`` and ``joint_stiffness`` (``arms[].motors``,
    ``arms[].joint_stiffness``); which keys a model needs is checked by
    :func:`_check_actuation` once the controller block is read."""
    motors = _motors(rd, node.get("motors"), _join(key, "motors"), arm.nq)
    stiffness = None
    if node.get("joint_stiffness") is not None:
        ks = _schema.key("arms[].joint_stiffness")
        k = _join(key, "joint_stiffness")
        v = node["joint_stiffness"]
        stiffness = rd.values(v, k, ks, (arm.nq,)) if isinstance(v, list) else \
            np.full(arm.nq, rd.value(v, k, ks))
        if np.any(stiffness < MIN_JOINT_STIFFNESS):
            i = int(np.argmax(stiffness < MIN_JOINT_STIFFNESS))
            raise rd.fail(k + (f"[{i}]" if isinstance(v, list) else ""),
                          f"expected a number in [{_num(MIN_JOINT_STIFFNESS)}, {_num(_schema.MAX_STIFFNESS)}] "
                          "N m/rad: the flexible-joint law divides by K (its gains grow as 1 / K); got "
                          f"{_num(float(stiffness[i]))}")
    if _schema.key("arms[].armature").get(node) is True and (motors or stiffness is not None):
        raise rd.fail(_join(key, "armature"), "expected armature: false with motors or "
                      "joint_stiffness: their rotor inertia is the motors' rotor_inertia (G^2 Jm "
                      "would be counted twice)")
    if arm.file is not None and (motors or stiffness is not None) and any(j.armature for j in arm.joints):
        what = FORMATS[arm.file_format][0]
        raise rd.fail(_join(key, "motors" if motors else "joint_stiffness"),
                      f"the {what} gives the joints an armature ({', '.join(_num(j.armature) for j in arm.joints)}"
                      f" kg m^2) and the motors' rotor_inertia would count it twice; expected a "
                      f"{what} without armature")
    return dataclasses.replace(arm, motors=motors, joint_stiffness=stiffness)


def _motors(rd: _Reader, node: Any, key: str, n: int) -> Motors | None:
    """``arms[].motors``: a built-in table's name, a list of one mapping per joint, or one
    mapping for every joint; a key is given for every joint or for none."""
    if node is None:
        return None
    spec = _schema.key(_MOTORS)
    source = "inline"
    if isinstance(node, str):
        if node not in spec.choices:
            near = difflib.get_close_matches(node, spec.choices, n=1)
            raise rd.fail(key, f"unknown motor table '{_clip(node, 40)}'"
                          + (f" (did you mean '{near[0]}'?)" if near else "")
                          + f"; built-in motor tables: {', '.join(spec.choices)}")
        table_file = DATA / f"{node}{_schema.MOTOR_SUFFIX}.yaml"
        table = yaml.safe_load(table_file.read_text())["motors"]
        if len(table) != n:
            raise rd.fail(key, f"the motor table '{node}' has {len(table)} motors; expected one "
                               f"per joint of this arm ({n})")
        trd = _Reader(table_file)
        entries = [(trd, m, f"motors[{i}]") for i, m in enumerate(table)]
        source = f"builtin:{node}"
    elif isinstance(node, Mapping):
        entries = [(rd, node, key)] * n
    elif isinstance(node, list):
        if len(node) != n:
            raise rd.fail(key, f"expected {n} motor mappings (one per joint) or one mapping for "
                               f"every joint; got a list of {len(node)}")
        entries = [(rd, m, f"{key}[{i}]") for i, m in enumerate(node)]
    else:
        raise rd.fail(key, "expected a motor table's name, a list of mappings (one per joint) or "
                           f"one mapping for every joint; got {_show(node)}")
    item = spec.items
    cols: dict[str, list[float | None]] = {k: [] for k in _MOTOR_KEYS}
    checked: dict[int, Mapping] = {}
    for r, m, k in entries:
        if id(m) not in checked:  # one mapping for every joint is read once
            m = r.block(m, k, item)
            checked[id(m)] = {c.name: r.value(m[c.name], _join(k, c.name), c) if c.name in m else
                              (None if c.default is _schema.NO_DEFAULT else float(c.default))
                              for c in item.children}
            for c, lo in MIN_MOTOR.items():
                v = checked[id(m)].get(c)
                if v is not None and v < lo and not (c == "inductance" and v == 0):
                    unit = item.child(c).unit
                    raise r.fail(_join(k, c), f"expected a number in [{_num(lo)}, {_num(_schema.MAX_MOTOR)}] "
                                 f"{unit}" + (" or 0 (no electrical state)" if c == "inductance" else "")
                                 + f": smaller, the motor's equations (kt ke / R, 1 / L) leave double "
                                 f"precision; got {_num(v)}")
            if checked[id(m)]["gear"] == 0:
                raise r.fail(_join(k, "gear"), "expected a non-zero gear ratio (motor angle = "
                                               "gear x joint angle); got 0")
        for c, v in checked[id(m)].items():
            cols[c].append(v)
    for c, vs in cols.items():
        if any(v is None for v in vs) and any(v is not None for v in vs):
            i = vs.index(None)
            r, _, k = entries[i]
            raise r.fail(_join(k, c), f"missing: {c} is given for other joints of this arm; "
                                      "expected it for every joint or for none")
    arr = {c: None if vs[0] is None else np.array(vs, dtype=float) for c, vs in cols.items()}
    return Motors(**arr, source=source)


def _check_actuation(rd: _Reader, arms: list[Arm], arm_nodes: list, controller: Controller) -> None:
    """Flexible joints in every arm or in none, torque-driven; the actuation supported by the
    formulation (the law registry, :data:`mac.laws.REGISTRY`); the motor keys its model uses."""
    flexible = [a.joint_stiffness is not None for a in arms]
    if any(flexible) and not all(flexible):
        i, j = flexible.index(False), flexible.index(True)
        raise rd.fail(f"arms[{i}].joint_stiffness", f"missing: arm '{arms[j].name}' has flexible "
                      "joints (joint_stiffness); expected every arm flexible or none")
    if any(flexible) and controller.input == "voltage":
        raise rd.fail("controller.input", "expected torque with flexible joints (joint_stiffness): "
                      "their model is driven by the link-side motor torque; the voltage law is for "
                      "rigid joints")
    act = _actuation(types.SimpleNamespace(arms=arms, controller=controller))
    form = controller.formulation
    if act not in _laws.actuations_of(form):
        where = "controller.input" if act == "voltage" else "arms[0].joint_stiffness"
        has = [f for f in _laws.formulations() if act in _laws.actuations_of(f)]
        alt = "input: torque" if act == "voltage" else "rigid joints (no joint_stiffness)"
        raise rd.fail(where, f"the {act} law exists for controller.formulation "
                      f"{' and '.join(has) or 'none'} only; this file uses {form} "
                      f"(expected {' or '.join(has + [alt])})")
    rubbed = [i for i, a in enumerate(arms) if a.friction is not None]
    if rubbed and not any(law.joint_friction for law in _laws.laws_of(form) if law.actuation == act):
        raise rd.fail(f"arms[{rubbed[0]}].friction", f"controller.formulation {form} does not compensate "
                      f"joint friction; expected one of {', '.join(_laws.formulations(joint_friction=True))}, "
                      "or no friction key")
    if act == "torque":
        return
    why = "controller.input voltage needs" if act == "voltage" else "flexible joints (joint_stiffness) need"
    for i, a in enumerate(arms):
        if a.motors is None:
            raise rd.fail(f"arms[{i}].motors", f"missing: {why} every arm's motors with "
                          f"{', '.join(NEEDS[act])}")
        for c in NEEDS[act]:
            if getattr(a.motors, c) is None:
                where = f"arms[{i}].motors" + ("[0]" if isinstance(arm_nodes[i]["motors"], list) else "")
                raise rd.fail(_join(where, c), f"missing: {why} the motors' {c} (every joint's)")


#: The entries of one arm's runtime payload (codegen.runtime_parameters ``arms.<arm>.payload``),
#: in order: the mass (kg), the centre of mass in the tip frame (m) and the inertia about it,
#: tip-frame axes (kg m^2), its six entries xx, xy, xz, yy, yz, zz.
PAYLOAD_ENTRIES = ("mass", "com[0]", "com[1]", "com[2]", "inertia[0]", "inertia[1]", "inertia[2]",
                   "inertia[3]", "inertia[4]", "inertia[5]")
#: The entries of ``controller.poles`` as a runtime parameter, after the payloads.
POLE_ENTRIES = ("zeta", "omega_n")
#: The held object's runtime parameters (``object.mass``, ``object.inertia``) and their
#: entries' names: its mass (kg), and its inertia about the centre of mass, object-frame axes
#: (kg m^2; xx, xy, xz, yy, yz, zz), after the payloads, in this order.
OBJECT_ENTRIES = {"object.mass": ("object.mass",),
                  "object.inertia": tuple(f"object.inertia[{i}]" for i in range(6))}


def _poles_refusal(controller: Controller) -> str | None:
    """Why ``controller.poles`` cannot be a runtime parameter of `controller` (None: it can)."""
    if controller.poles is not None:
        return "an explicit list of poles; expected controller.poles {zeta, omega_n}"
    lq = controller.lq
    if lq is not None and lq.get("horizon") is not None:
        return ("the finite-horizon LQ table is integrated from the poles at compile time; expected "
                "controller.lq.horizon: null (the steady-state gain, solved again at run time) or "
                "controller.lq: null with runtime poles")
    if lq is not None and lq.get("integral"):
        return ("controller.lq.integral's third-order channels take their LQ gain from a compile-time "
                "Riccati solve; expected no integral with runtime poles")
    if getattr(controller.options, "sampled", False):
        return "controller.sampled's gains are discretized at compile time"
    return None


def payload_entries(arm: Arm) -> tuple[np.ndarray, list[str]]:
    """The default values (10,) and names of arm `arm`'s runtime payload (:data:`PAYLOAD_ENTRIES`):
    the file's payload, or none (a mass of 0)."""
    mass, com, inertia = arm.payload if arm.payload is not None else (0.0, np.zeros(3), np.zeros((3, 3)))
    I = np.asarray(inertia, dtype=float)
    values = np.array([mass, *np.asarray(com, dtype=float), I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])
    return values, [f"arms.{arm.name}.payload.{e}" for e in PAYLOAD_ENTRIES]


def object_entries(obj) -> dict[str, np.ndarray]:
    """The default values of the held object `obj`'s runtime parameters, by key path of
    :data:`OBJECT_ENTRIES` (its entries' order): the mass (1,) and the inertia (6,)."""
    I = np.asarray(obj.inertia, dtype=float)
    return {"object.mass": np.array([obj.mass]),
            "object.inertia": np.array([I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]])}


def _runtime_parameters(rd: _Reader, node: Any, arms: list[Arm], controller: Controller,
                        holds_object: bool = False) -> tuple[str, ...]:
    """``codegen.runtime_parameters``: distinct key paths of the accepted forms (``arms.<arm>.payload``,
    ``object.mass`` and ``object.inertia`` when the arms hold an object, ``controller.poles`` in
    the form {zeta, omega_n} with the LQ loop off or steady)."""
    key = "codegen.runtime_parameters"
    most = _schema.key(key).count[1]
    if not isinstance(node, list) or len(node) > most:
        raise rd.fail(key, f"expected a list of at most {most} key paths; got {_show(node)}")
    poles = _poles_refusal(controller)
    accepted = ([f"arms.{a.name}.payload" for a in arms] + (list(OBJECT_ENTRIES) if holds_object else [])
                + ([] if poles else ["controller.poles"]))
    why_not = {**({} if holds_object else dict.fromkeys(OBJECT_ENTRIES, "the arms hold no object")),
               **({"controller.poles": poles} if poles else {})}
    out: list[str] = []
    for i, path in enumerate(node):
        k = f"{key}[{i}]"
        if not isinstance(path, str):
            raise rd.fail(k, f"expected a key path ({', '.join(accepted)}); got {_show(path)}")
        if path in out:
            raise rd.fail(k, f"'{_clip(path, 40)}' is listed twice")
        if path not in accepted:
            why = why_not.get(path)
            raise rd.fail(k, (f"'{path}' is not a runtime parameter ({why})" if why else
                              f"unknown runtime parameter '{_clip(path, 40)}'")
                          + f"; accepted: {', '.join(accepted)}")
        out.append(path)
    return tuple(out)
