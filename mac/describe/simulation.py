"""The ``simulate:`` block and the checks ``mac simulate`` also applies to its options."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import laws as _laws
from .. import schema as _schema
from ..schema import MAX_STEPS, PERTURBATION
from .text import _num, _opt, _show
from .data import GraspedObject, Measurement, Plan, Simulation
from .reader import _Reader
from .reference_file import CsvError, read_reference_csv


def _simulation(rd: _Reader, node: Any, nq: int, ny: int, pairs: bool = False,
                base: Path | None = None) -> Simulation:
    """The ``simulate:`` block; `pairs`: two arms compared (:attr:`mac.laws.protocol.Law.pairs`),
    whose ``table`` columns are the leader's and the follower's errors [a, b] (a number p:
    [p, p]; default: Table 2 of 001's); `base`: the folder ``simulate.reference`` is relative
    to (the system file's)."""
    k = "simulate"
    spec = _schema.key(k)
    S = spec.child
    node = rd.block(node, k, spec)
    sizes = {"nq": nq, "ny": ny}
    vec = lambda key: rd.values(node[key], f"{k}.{key}", S(key),
                                [sizes.get(n, n) for n in S(key).sizes]) if key in node else None
    q0 = vec("q0")
    qd0 = vec("qd0")
    rate = S("rate").get(node)
    mt = vec("move_time")
    mt_given = mt is not None
    if mt is not None and not 0 <= mt[0] < mt[1]:
        raise rd.fail(f"{k}.move_time", f"expected [t0, tf] with 0 <= t0 < tf; got {list(mt)}")
    table = node.get("table")
    most = S("table").count[1]
    if table is not None and not isinstance(table, list):
        raise rd.fail(f"{k}.table", f"expected a list of relative parameter errors; got {_show(table)}")
    if table is not None and len(table) > most:
        raise rd.fail(f"{k}.table", f"expected at most {most} parameter errors; got {len(table)}")
    perturb = lambda v, key: check_perturbation(rd.number(v, key), lambda m: rd.fail(key, m))

    def column(v: Any, key: str) -> float | tuple[float, float]:
        if isinstance(v, list):
            if not pairs:
                pair = " or ".join(f for f in _laws.formulations() if _laws.formulation(f).pairs)
                raise rd.fail(key, f"expected a relative parameter error (a pair [leader, follower] is for "
                                   f"controller.formulation {pair}); got {_show(v)}")
            if len(v) != 2:
                raise rd.fail(key, f"expected [leader, follower]: two relative parameter errors; got {_show(v)}")
            return (perturb(v[0], f"{key}[0]"), perturb(v[1], f"{key}[1]"))
        p = perturb(v, key)
        return (p, p) if pairs else p

    if table is None:
        table = _schema.TABLE2_COLUMNS if pairs else tuple(S("table").default)
    else:
        table = tuple(column(v, f"{k}.table[{i}]") for i, v in enumerate(table))
    perturbation = perturb(S("perturbation").get(node), f"{k}.perturbation")
    dt = rd.value(S("dt").get(node), f"{k}.dt", S("dt"))
    duration = rd.value(S("duration").get(node), f"{k}.duration", S("duration"))
    if duration / dt > MAX_STEPS:
        raise rd.fail(f"{k}.duration", f"expected at most {MAX_STEPS} integration steps "
                      f"(duration / dt); got {_num(duration / dt)}")
    if rate is not None:
        # the unit is left out of the message: check_rate says what a rate must be
        rate = check_rate(rd.value(rate, f"{k}.rate", S("rate"), unit=""), dt,
                          lambda m: rd.fail(f"{k}.rate", m))
        if 1.0 / rate > duration:
            raise rd.fail(f"{k}.rate", f"expected a control rate of at least one tick in the run, >= "
                          f"1 / duration = {_num(float(f'{1.0 / duration:.6g}'))} Hz; got {_num(rate)} Hz")
    mt = S("move_time").default if mt is None else mt
    window = vec("window")
    if window is not None and not 0 <= window[0] < window[1] <= duration:
        raise rd.fail(f"{k}.window", f"expected [t0, t1] with 0 <= t0 < t1 <= duration "
                      f"({_num(duration)} s); got {[_num(float(v)) for v in window]}")
    torque_scale = rd.value(S("torque_scale").get(node), f"{k}.torque_scale", S("torque_scale"))
    plant_object = None
    pn = rd.block(_opt(node.get("plant")), f"{k}.plant", S("plant"))
    if pn.get("object") is not None:
        on = rd.block(pn["object"], f"{k}.plant.object", S("plant").child("object"))
        po = S("plant").child("object")
        mass = rd.value(on["mass"], f"{k}.plant.object.mass", po.child("mass")) if "mass" in on else None
        inertia = rd.inertia(on["inertia"], f"{k}.plant.object.inertia") if "inertia" in on else None
        plant_object = (mass, inertia)
    ks = S("plant").child("joint_stiffness")
    plant_stiffness = check_perturbation(rd.number(ks.get(pn), f"{k}.plant.joint_stiffness"),
                                         lambda m: rd.fail(f"{k}.plant.joint_stiffness", m))
    measurement = _measurement(rd, node.get("measurement"), rate, S("measurement"))
    plan = _plan(rd, node.get("plan"), ny, S("plan"), explicit_time=mt_given)
    reference = reference_file = None
    if node.get("reference") is not None:
        reference, reference_file = _reference(rd, node, ny, base)
    return Simulation(
        q0=np.zeros(nq) if q0 is None else q0, qd0=np.zeros(nq) if qd0 is None else qd0,
        duration=duration, dt=dt, rate=rate,
        offset=vec("offset"), move=vec("move"), object_pose=vec("object_pose"),
        move_time=(float(mt[0]), float(mt[1])), perturbation=perturbation, table=table,
        window=None if window is None else (float(window[0]), float(window[1])),
        torque_scale=float(torque_scale), plant_object=plant_object, plant_stiffness=plant_stiffness,
        measurement=measurement, plan=plan, reference=reference, reference_file=reference_file)


def _plan(rd: _Reader, node: Any, ny: int, spec, explicit_time: bool) -> Plan | None:
    """``simulate.plan``: None when absent."""
    k = "simulate.plan"
    if node is None:
        return None
    node = rd.block(node, k, spec)
    orientation = spec.child("orientation").get(node)
    if orientation not in spec.child("orientation").choices:
        raise rd.fail(f"{k}.orientation", f"expected one of {', '.join(spec.child('orientation').choices)}; "
                      f"got {_show(orientation)}")
    via = node.get("via")
    vs = spec.child("via")
    if via is None:
        via = []
    if not isinstance(via, list):
        raise rd.fail(f"{k}.via", f"expected a list of via points, each {ny} numbers; got {_show(via)}")
    if len(via) > vs.count[1]:
        raise rd.fail(f"{k}.via", f"expected at most {vs.count[1]} via points; got {len(via)}")
    pts = [rd.values(v, f"{k}.via[{i}]", vs.items, [ny]) for i, v in enumerate(via)]
    fractions = ()
    if node.get("via_fractions") is not None:
        key, fs = f"{k}.via_fractions", spec.child("via_fractions")
        if not pts:
            raise rd.fail(key, "applies with simulate.plan.via only (a fraction per via point)")
        f = rd.values(node["via_fractions"], key, fs, [len(pts)])
        if not (np.all(f < 1) and np.all(np.diff(f) > 0)):
            got = ", ".join(_num(float(v)) for v in f)
            raise rd.fail(key, f"expected fractions of the move in (0, 1), increasing; got [{got}]")
        fractions = tuple(float(v) for v in f)
    limits = None
    ls = spec.child("limits")
    ln = rd.block(_opt(node.get("limits")), f"{k}.limits", ls)
    if node.get("limits") is not None:
        limits = {n: rd.values(ln[n], f"{k}.limits.{n}", ls.child(n), [ny]) for n in ls.names if n in ln}
        if not limits:
            raise rd.fail(f"{k}.limits", f"expected at least one of {', '.join(ls.names)}; got none")
        if explicit_time:
            raise rd.fail("simulate.move_time", "expected no move_time with simulate.plan.limits (the limits "
                          "set the move's duration; its start is simulate.plan.start)")
    if "start" in node and limits is None:
        raise rd.fail(f"{k}.start", "applies with simulate.plan.limits only (else move_time gives the start)")
    start = rd.value(spec.child("start").get(node), f"{k}.start", spec.child("start"))
    return Plan(orientation=orientation, via=np.array(pts, float).reshape(len(pts), ny), limits=limits,
                start=float(start), fractions=fractions)


def _reference(rd: _Reader, node: Any, ny: int, base: Path | None):
    """``simulate.reference``: the CSV file's times and outputs; refused beside the keys it replaces."""
    k = "simulate.reference"
    v = node["reference"]
    if not isinstance(v, str) or not v.strip():
        raise rd.fail(k, f"expected a CSV file's path (relative to the system file); got {_show(v)}")
    for other in ("offset", "move", "move_time", "plan"):
        if node.get(other) is not None:
            raise rd.fail(k, f"expected either a reference file or simulate.{other} (the file gives the "
                          "whole reference); got both")
    p = Path(v)
    if not p.is_absolute():
        p = (base if base is not None else Path(rd.file).parent) / p
    try:
        data = read_reference_csv(p, ny)
    except CsvError as exc:
        raise rd.fail(k, str(exc)) from None
    return data, str(p)


def _measurement(rd: _Reader, node: Any, rate: float | None, spec) -> Measurement | None:
    """``simulate.measurement``: None when absent or every option is off."""
    k = "simulate.measurement"
    node = rd.block(_opt(node), k, spec)
    if not node:
        return None
    if rate is None:
        raise rd.fail(k, "expected a sampled controller (simulate.rate): the readings are taken once per tick")
    ns = spec.child("noise")
    nn = rd.block(_opt(node.get("noise")), f"{k}.noise", ns)
    noise = {n: rd.value(v, f"{k}.noise.{n}", ns.child(n)) for n, v in nn.items()}
    whole = {}
    for n in ("encoder", "delay", "seed"):
        c = spec.child(n)
        v = rd.value(c.get(node), f"{k}.{n}", c)
        if v != int(v):
            raise rd.fail(f"{k}.{n}", f"expected a whole number; got {_num(v)}")
        whole[n] = int(v)
    out = Measurement(noise={n: v for n, v in noise.items() if v > 0}, **whole)
    return None if not out.noise and not out.encoder and not out.delay else out


#: How far the plant's object (``simulate.plant.object``) may be from the controller's estimate:
#: its mass and largest principal moment at most this many times the estimate's.
PLANT_OBJECT_FACTOR = 100.0


def _check_plant_object(rd: _Reader, obj: GraspedObject, plant: tuple) -> None:
    """``simulate.plant.object``: the true object a model error away from the controller's
    estimate, its mass and largest principal moment at most PLANT_OBJECT_FACTOR times the
    estimate's (a 1e6 kg object on an estimate of 20 kg is another object: the arms cannot
    move it, and the plant's solve failed)."""
    hi = PLANT_OBJECT_FACTOR
    mass, inertia = plant
    if mass is not None and mass > hi * obj.mass:
        raise rd.fail("simulate.plant.object.mass", f"expected at most {_num(hi)} x object.mass = "
                      f"{_num(float(f'{hi * obj.mass:.6g}'))} kg (the true object a model error away from "
                      f"the controller's); got {_num(mass)}")
    if inertia is not None:
        ev_plant = np.linalg.eigvalsh(np.asarray(inertia, float))
        ev_est = np.linalg.eigvalsh(np.asarray(obj.inertia, float))
        if ev_plant.max() > hi * max(ev_est.max(), 1e-12):
            raise rd.fail("simulate.plant.object.inertia", f"expected principal moments at most {_num(hi)} "
                          f"x the largest of object.inertia ({ev_est.max():.3g} kg m^2: the true object a "
                          f"model error away from the controller's); got {ev_plant.max():.3g} kg m^2")


def check_perturbation(p: float, fail) -> float:
    """A plant parameter error p in (-1, 10]: masses and inertias become x (1 + p) > 0."""
    lo, hi = PERTURBATION
    if not (math.isfinite(p) and lo < p <= hi):
        raise fail(f"expected a relative parameter error in ({_num(lo)}, {_num(hi)}] (plant "
                   f"masses and inertias x (1 + error) must stay positive); got {_num(p)}")
    return p


def check_rate(rate: float, dt: float, fail) -> float:
    """A control rate whose period is a whole number k >= 1 of integration steps dt.

    The simulation holds each torque for k RK4 steps (zero-order hold), so the rate must be
    1/(k dt): 1000, 500, 333.33..., 250 Hz for dt = 1 ms.
    """
    per = 1.0 / (rate * dt) if math.isfinite(rate) and rate > 0 else float("nan")
    if not math.isfinite(per) or round(per) < 1 or abs(per - round(per)) > 1e-9 * max(1.0, per):
        near = [1.0 / (k * dt) for k in (max(1, math.floor(per)), max(1, math.ceil(per)))] \
            if math.isfinite(per) and per < 1e15 else [1.0 / dt]
        raise fail(f"expected a control rate whose period is a whole number k >= 1 of integration "
                   f"steps dt = {_num(dt)} s, 1/(k dt) such as "
                   f"{' or '.join(sorted({_num(float(f'{v:.6g}')) for v in near}, key=float))} Hz; "
                   f"got {_num(rate)} Hz (1/(rate dt) = {_num(float(f'{per:.6g}'))})")
    return rate
