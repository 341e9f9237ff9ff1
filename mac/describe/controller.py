"""The ``controller:`` block's design keys (formulation, input, poles, LQ, torque limits); the
law's own options are read by its package (:meth:`mac.laws.protocol.Law.read_options`)."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .. import laws as _laws
from .. import schema as _schema
from ..schema import LQ_RATIO_MAX
from .text import _num, _opt, _show
from .data import Arm, Controller
from .reader import _Reader
from .poles import parse_poles


_CONTROLLER_KEYS = _schema.key("controller").names
_FORMULATION_ONLY = {c.name: c.formulations for c in _schema.key("controller").children
                     if c.applies_to}


def _controller(rd: _Reader, node: Any, actuation: str | None = None) -> tuple[Controller, dict[str, Any]]:
    """The controller block, and its formulation's options as checked so far (a dict that
    :func:`_torque_limits` and the law's :meth:`~mac.laws.protocol.Law.read_options` complete).
    `actuation`: the free arms' (``flexible`` for elastic joints), whose default formulation
    (:func:`mac.laws.default_formulation`) a block that names none gets; None: arms holding an
    object, or contact (the schema's default)."""
    S = _schema.key
    node = rd.block(node, "controller", S("controller"))
    fs = S("controller.formulation")
    preferred = None if actuation is None or "formulation" in node else _laws.default_formulation(actuation, node)
    if preferred and any(k in _FORMULATION_ONLY and preferred not in _FORMULATION_ONLY[k] for k in node):
        preferred = None  # a key of another formulation's (controller.sampled): the block means that one
    form = preferred or rd.choice(fs.get(node), "controller.formulation", fs.choices)
    for k, why in _laws.unused(form).items():  # the shared keys its laws do not take (Law.unused)
        if k in node:
            raise rd.fail(f"controller.{k}", f"not used by controller.formulation {form} ({why}); remove the key")
    ins = S("controller.input")
    act_in = rd.choice(ins.get(node), "controller.input", ins.choices)
    num = lambda n, path, **b: rd.value(S(path).get(n), path, S(path), **b)
    explicit = None
    if isinstance(node.get("poles"), list):
        explicit = _pole_list(rd, node["poles"])
        poles: Mapping[str, Any] = {}
    elif node.get("poles") is not None and not isinstance(node.get("poles"), Mapping):
        raise rd.fail("controller.poles", "expected a mapping with keys zeta, omega_n or a list of "
                                          f"poles (rad/s); got {_show(node['poles'])}")
    else:
        poles = rd.block(_opt(node.get("poles")), "controller.poles", S("controller.poles"))
    zeta = num(poles, "controller.poles.zeta")
    omega = num(poles, "controller.poles.omega_n")
    lq = None
    if "lq" not in node or node["lq"] is not None:
        if node.get("lq") is False:
            raise rd.fail("controller.lq", "expected a mapping {q, r, horizon}; write 'lq: null' to "
                                           "switch the LQ loop off")
        lq = _lq_block(rd, _opt(node.get("lq")), "controller.lq")
    if lq is not None and lq.get("integral") and explicit is not None:
        raise rd.fail("controller.lq.integral", "expected poles {zeta, omega_n} with the integral "
                      "(each channel has one pole more than the list gives)")
    extra = {k: node[k] for k in node if k not in ("formulation", "input", "poles", "lq")}
    for k in extra:  # an option of the other formulation would be silently ignored
        if k in _FORMULATION_ONLY and form not in _FORMULATION_ONLY[k]:
            raise rd.fail(f"controller.{k}", f"applies to controller.formulation "
                          f"{' or '.join(_FORMULATION_ONLY[k])} only; this file uses {form} (remove the key)")
    if "null_damping" in extra:
        extra["null_damping"] = num(extra, "controller.null_damping")
    if "period" in extra:
        extra["period"] = num(extra, "controller.period")
    if "force_integral" in extra:
        fi = extra["force_integral"]
        if not isinstance(fi, bool):
            raise rd.fail("controller.force_integral", f"expected true or false; got {_show(fi)}")
        if fi and explicit is not None:
            raise rd.fail("controller.force_integral", "expected poles {zeta, omega_n} with the force "
                          "integral (its channel has one pole more than the list gives)")
    if "hold_compensation" in extra:
        hc = extra["hold_compensation"]
        if not isinstance(hc, bool):
            raise rd.fail("controller.hold_compensation", f"expected true or false; got {_show(hc)}")
    if "sampled" in extra:
        sd = extra["sampled"]
        if not isinstance(sd, bool):
            raise rd.fail("controller.sampled", f"expected true or false; got {_show(sd)}")
        if sd and extra.get("hold_compensation"):
            raise rd.fail("controller.sampled", "expected hold_compensation false with it: the sampled "
                          "law is designed for the zero-order hold, extrapolating it would undo that")
    if "singular_threshold" in extra:
        ts = S("controller.singular_threshold")
        th = num(extra, "controller.singular_threshold")
        if th >= ts.range.hi:
            raise rd.fail("controller.singular_threshold", "expected a conditioning threshold in "
                          f"{ts.range.text()} (about sigma_min / sigma_max of the decoupling matrix); got {th:g}")
        extra["singular_threshold"] = th
    return Controller(formulation=form, zeta=zeta, omega_n=omega, lq=lq, input=act_in,
                      poles=explicit), extra


def _lq_block(rd: _Reader, node: Any, key: str) -> dict[str, Any]:
    """An LQ loop's weights ``{q, r, horizon[, q_rate][, integral]}`` (``controller.lq``, and the
    coordinator's ``controller.coordinator``: 001 eq. 14-16 and 30-31), q / r bounded;
    ``integral: true`` (controller.lq) puts each output error's integral in its state."""
    S = _schema.key
    n = rd.block(node, key, S(key))
    num = lambda k: rd.value(S(f"{key}.{k}").get(n), f"{key}.{k}", S(f"{key}.{k}"))
    lq = {"q": num("q"), "r": num("r"), "horizon": None if n.get("horizon") is None else num("horizon")}
    if n.get("q_rate") is not None:  # only where given: files without it keep their digest
        lq["q_rate"] = num("q_rate")
        if lq["q_rate"] > LQ_RATIO_MAX * lq["r"]:
            raise rd.fail(f"{key}.q_rate", f"expected q_rate / r <= {_num(LQ_RATIO_MAX)}; "
                          f"got q_rate / r = {_num(lq['q_rate'] / lq['r'])}")
    if n.get("integral") is not None:  # controller.lq only (the coordinator's block has no such key)
        if not isinstance(n["integral"], bool):
            raise rd.fail(f"{key}.integral", f"expected true or false; got {_show(n['integral'])}")
        if n["integral"]:  # only where true: files without it keep their digest
            lq["integral"] = True
    if lq["q"] > LQ_RATIO_MAX * lq["r"]:
        raise rd.fail(key, f"expected q / r <= {_num(LQ_RATIO_MAX)} (LQ gains up to "
                      f"about sqrt(q / r) = 1e6, a well-conditioned Riccati solve); got "
                      f"q / r = {_num(lq['q'] / lq['r'])}")
    return lq


def _pole_list(rd: _Reader, node: list) -> tuple[float | tuple[float, float], ...]:
    """``controller.poles: [p1, ..., pr]``: real poles, or [re, im] pairs of complex ones with
    their conjugates (as :func:`mac.describe.poles.parse_poles` takes them), every real part < 0."""
    spec = _schema.key("controller.poles")
    item = spec.items
    lo, most = spec.count
    if not lo <= len(node) <= most:
        raise rd.fail("controller.poles", f"expected a list of {lo} to {most} poles (one per "
                      f"integrator of a channel); got {len(node)}")
    out: list[float | tuple[float, float]] = []
    for i, p in enumerate(node):
        k = f"controller.poles[{i}]"
        if isinstance(p, list):
            re, im = (float(v) for v in rd.values(p, k, item))
        else:
            re, im = rd.value(p, k, item), 0.0
        if not re < 0:
            raise rd.fail(k, f"expected a pole in the open left half-plane (real part < 0, a "
                             f"stable channel); got {_num(re)}" + (f" + {_num(im)}j" if im else ""))
        out.append((re, im) if im else re)
    try:
        parse_poles(out, len(out))
    except ValueError as exc:
        raise rd.fail("controller.poles", f"expected complex poles in conjugate pairs; {exc}") from None
    return tuple(out)


def _torque_limits(rd: _Reader, extra: dict[str, Any], arms: list[Arm]) -> None:
    """controller.torque_limits: true (the arms' data: tau_max of DH rows, URDF effort limits)
    or a list of limits per joint (N m / N); saturates the output with a status bit."""
    ts = _schema.key("controller.torque_limits")
    tl = ts.get(extra)
    extra.pop("torque_limits", None)
    if tl is False or tl is None:
        return
    nq = sum(a.nq for a in arms)
    if tl is True:
        # a hinge grasp's passive joint has no actuator: any positive limit (its torque is 0)
        vals = [1.0 if j.passive else j.motor.get("tau_max") for a in arms for j in a.joints]
        missing = [f"{a.name}.{j.name}" for a in arms for j in a.joints if not j.passive
                   and (not j.motor.get("tau_max") or not np.isfinite(j.motor["tau_max"]))]
        if missing:
            raise rd.fail("controller.torque_limits", "true needs a torque limit for every joint "
                          f"(DH 'tau_max' or URDF effort); missing for {', '.join(missing)}; "
                          "or give a list of limits")
        lim = np.array(vals, dtype=float)
    else:
        # |limit| bounded first, the sign checked below with its own message
        lim = rd.vector(tl, "controller.torque_limits", (nq,), hi=ts.range.hi, unit=ts.unit)
    if np.any(lim <= 0):
        raise rd.fail("controller.torque_limits", f"expected positive limits; got {lim.tolist()}")
    extra["torque_limits"] = lim
