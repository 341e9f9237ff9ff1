"""The schema (mac/schema.py) is the validator's: every key it documents is accepted, every
other key is refused, its ranges are the ones the validator enforces, and the documents made
from it (the table of docs/system-file.md, schema/mac-system.schema.json) are current and
accept every example."""
from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

import mac
from mac import schema
from mac.describe import DescribeError, system_from_dict
from mac.schema import NO_DEFAULT

from conftest import ROOT

jsonschema = pytest.importorskip("jsonschema")

EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
_ROW = {"a": 0.5, "alpha": 0, "m": 1.0, "r": [-0.25, 0, 0], "I": [0.01, 0.02, 0.02]}
_MOTOR = {"gear": 50, "rotor_inertia": 1e-4, "torque_constant": 0.1, "back_emf": 0.1,
          "resistance": 1.0, "inductance": 1e-3}


def _base(path: str) -> dict:
    """A minimal valid file in which `path` can be set: one 3-joint planar DH arm (nq = ny =
    3); two planar3 arms holding an object for a closed-chain key, and in leader/follower mode
    for its keys; a UR5 for URDF keys."""
    if path.startswith("object.grasps.<arm>.joint"):
        # a hinge grasp: spatial (zyx) arms, two PUMA 560 holding a box
        return {"name": "demo", "controller": {"formulation": "closed_chain"},
                "arms": [{"name": "left", "dh": "puma560", "base": {"xyz": [0, 0.55, 0]}},
                         {"name": "right", "dh": "puma560", "base": {"xyz": [0, -0.55, 0]}}],
                "object": {"mass": 1.0, "inertia": [0.1, 0.1, 0.1],
                           "grasps": {"left": {"xyz": [0, 0.15, 0]}, "right": {"xyz": [0, -0.15, 0]}}}}
    if path.startswith(("object.constraint", "controller.sliding", "controller.adaptation", "simulate.plant.object")):
        # an object on a surface (002, 003): two planar3 arms, the object on a ring
        form = "variable_structure" if path.startswith("controller.sliding.") and \
            path.rsplit(".", 1)[1] in ("epsilon", "boundary", "bounds") else "adaptive_sliding_mode"
        return {"name": "demo", "task": {"orientation": "planar"},
                "controller": {"formulation": form},
                "arms": [{"name": "left", "dh": "planar3", "base": {"xyz": [-1, 0, 0]}},
                         {"name": "right", "dh": "planar3", "base": {"xyz": [1, 0, 0]}}],
                "object": {"mass": 1.0, "inertia": [0.1, 0.1, 0.1],
                           "grasps": {"left": None, "right": None},
                           "constraint": {"surface": "sqrt(x**2 + y**2) - 1",
                                          "coordinates": ["atan2(y, x)", "yaw"]}},
                # the start on the ring (the sliding laws need it: issue 24); the point example
                # [0, 0.1, 0] puts the contact 0.1 m above the object's origin
                "simulate": {"object_pose": [0, 0.9 if path == "object.constraint.point" else 1, 0]}}
    if path.split(".")[0] == "object" or path in ("controller.load_weights",
                                                  "controller.internal_wrench") \
            or path.startswith("controller.internal_wrench."):
        return {"name": "demo", "task": {"orientation": "planar"},
                "controller": {"formulation": "closed_chain"},
                "arms": [{"name": "left", "dh": "planar3", "base": {"xyz": [-1, 0, 0]}},
                         {"name": "right", "dh": "planar3", "base": {"xyz": [1, 0, 0]}}],
                "object": {"mass": 1.0, "inertia": [0.1, 0.1, 0.1],
                           "grasps": {"left": None, "right": None}}}
    if path.startswith(("task.frame", "task.weights")):  # a task frame, weights: a spatial arm's hybrid outputs
        pytest.importorskip("pinocchio")
        import yaml
        doc = yaml.safe_load((ROOT / "examples" / "ur5_hybrid.yaml").read_text())
        doc.pop("simulate")
        if path.startswith("task.weights."):  # (an axis of task.force to weigh)
            doc["task"]["weights"] = {"z": [1.0, 0.0005]}
        return doc
    if path == "environment[].surface.expression":  # a curved surface (no point, normal): its example's Panda
        pytest.importorskip("pinocchio")
        import yaml
        doc = yaml.safe_load((ROOT / "examples" / "panda_curved.yaml").read_text())
        doc.pop("simulate")
        return doc
    if path in ("environment[].force_from", "simulate.measurement.noise.joint_torque"):
        # the wrench from joint torques: a 6-joint arm without a wrist sensor (its example)
        pytest.importorskip("pinocchio")
        import yaml
        doc = yaml.safe_load((ROOT / "examples" / "ur5_hybrid_joint_torques.yaml").read_text())
        doc["simulate"] = {"rate": 1000.0}  # (noise needs a sampled controller)
        return doc
    if path == "controller.passivity.k_f":  # 004's law holding an object: its example's chain
        import yaml
        return yaml.safe_load((ROOT / "examples" / "two_planar3_flexible_passivity.yaml").read_text())
    if path.startswith("controller.passivity"):  # 004's passivity law: a flexible planar arm
        return {"name": "demo", "task": {"orientation": "planar"},
                "controller": {"formulation": "flexible_passivity"},
                "arms": [{"name": "arm", "dh": [dict(_ROW) for _ in range(3)], "joint_stiffness": 1e3,
                          "motors": [{"gear": 50, "rotor_inertia": 1e-4} for _ in range(3)]}]}
    if path in ("controller.leader", "controller.offset", "controller.follower") or \
            path.startswith(("controller.coordinator", "controller.corrector")):
        # (a corrector, loop 3, needs the plan follower)
        plan = {"follower": "plan"} if path.startswith("controller.corrector") else {}
        return {"name": "demo", "task": {"orientation": "planar"},
                "controller": {"formulation": "leader_follower", "leader": "left", **plan},
                "arms": [{"name": "left", "dh": "planar3", "base": {"xyz": [-1, 0, 0]}},
                         {"name": "right", "dh": "planar3", "base": {"xyz": [1, 0, 0]}}]}
    if path == "arms[].mjcf":  # (its example, relative to examples/schema_test.yaml)
        pytest.importorskip("mujoco")
        return {"name": "demo", "arms": [{"name": "arm", "mjcf": "mjcf/ur5-style.xml", "tip": "tool0"}]}
    if path in ("arms[].tip", "arms[].root", "arms[].urdf"):
        pytest.importorskip("pinocchio")
        return {"name": "demo", "arms": [{"name": "arm", "urdf": UR5, "tip": "tool0"}]}
    doc = {"name": "demo", "task": {"orientation": "planar"},
           "arms": [{"name": "arm", "dh": [dict(_ROW) for _ in range(3)]}]}
    if path.split(".")[0].split("[")[0] in ("environment", "sensors") or path.startswith("task.force") or \
            path in ("simulate.measurement.noise.wrench", "simulate.measurement.noise.moment"):  # (a sensor's readings)
        # a force output: the plane the tip touches and the wrist sensor it needs
        doc["task"]["force"] = {"arm": ["y"]}
        doc["environment"] = copy.deepcopy(schema.key("environment").example)
        doc["sensors"] = copy.deepcopy(schema.key("sensors").example)
        if path.endswith(".held_by"):  # a surface the second arm holds
            doc["arms"].append({"name": "arm2", "dh": [dict(_ROW) for _ in range(3)],
                                "base": {"xyz": [0, 3, 0]}})
    if path.startswith("arms[].dh."):  # the {convention, links} form
        doc["arms"][0]["dh"] = {"links": doc["arms"][0]["dh"]}
    if path.startswith("arms[].payload."):  # its mass is required
        doc["arms"][0]["payload"] = {"mass": 1.0}
    if path == "arms[].armature":  # needs Jm and G in every row
        doc["arms"][0]["dh"] = "puma560"
    if path.startswith("arms[].motors[]") or path in ("arms[].joint_stiffness", "controller.input",
                                                       "controller.sampled"):
        # one motor per joint, with every key a flexible joint or input: voltage needs
        doc["arms"][0]["motors"] = [dict(_MOTOR) for _ in range(3)]
    if path == "controller.sampled":  # the voltage law's (or the flexible joints')
        doc["controller"] = {"input": "voltage"}
    if path in ("simulate.measurement.noise.theta", "simulate.measurement.noise.theta_d",
                "simulate.plant.joint_stiffness"):
        doc["arms"][0].update(motors=[dict(_MOTOR) for _ in range(3)], joint_stiffness=1e3)  # the motors' readings
    if path == "simulate.plan.via_fractions":  # (one per via point)
        doc["simulate"] = {"plan": {"via": [[0.01, 0.0, 0.0]]}}
    if path == "simulate.plan.start":  # (with limits only: the move's end follows from them)
        doc["simulate"] = {"plan": {"limits": {"velocity": [1.0, 1.0, 1.0]}}}
    if path == "simulate.measurement.noise.i":
        doc["arms"][0]["motors"] = [dict(_MOTOR) for _ in range(3)]
        doc["controller"] = {"input": "voltage"}
    return doc


def _set(doc: dict, path: str, value: Any) -> tuple[dict, str]:
    """`doc` with `value` at schema path `path` (item 0 of a list, the first arm for
    ``<arm>``); returns it and the file's key path (``arms[0].dh[0].m``)."""
    parts = path.replace("[]", ".[]").split(".")
    node: Any = doc
    where = ""
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if part == "[]":
            if last:
                node[:] = [value]
            elif not node:
                node.append({})
            key, where = 0, f"{where}[0]"
        else:
            if part.startswith("<"):
                part = next(iter(node)) if node else "left"
            key, where = part, f"{where}.{part}" if where else part
            if last:
                node[key] = value
            elif node.get(key) is None:
                node[key] = {}
        if not last:
            node = node[key]
    return doc, where


def _leaf_keys() -> list[tuple[str, schema.Key]]:
    return [(p, k) for p, k, same in schema.keys() if same is None and k.kind not in ("any",)]


def _doc_for(path: str, key: schema.Key) -> dict:
    """:func:`_base`, with the sibling a conditional key needs (theta: joint prismatic)."""
    doc = _base(path)
    if key.when and key.when[1] is not None:
        doc, _ = _set(doc, path.rsplit(".", 1)[0] + "." + key.when[0], key.when[1])
    return doc


def _load(doc: dict):
    return system_from_dict(copy.deepcopy(doc), ROOT / "examples" / "schema_test.yaml")


@pytest.mark.parametrize("path,key", [pytest.param(p, k, id=p) for p, k in _leaf_keys()
                                      if k.example is not NO_DEFAULT])
def test_every_documented_key_is_accepted(path, key):
    value = copy.deepcopy(key.example)
    if path == "object.constraint.coordinates[]":  # the list needs all ny - 1 of them
        path, value = "object.constraint.coordinates", [value, "yaw"]
    doc = _doc_for(path, key)
    if path.startswith("object.constraint.surfaces"):  # in place of surface; k of them take k coordinates
        c = doc["object"]["constraint"]
        c.pop("surface")
        c["surfaces"] = []
        doc["controller"]["formulation"] = "variable_structure"  # (the adaptive law takes one surface)
        if path == "object.constraint.surfaces":
            c["coordinates"] = ["yaw"]
    doc, _ = _set(doc, path, value)
    _load(doc)


def test_every_value_key_has_an_example():
    """So the test above covers every key the file can hold (mappings through their keys)."""
    missing = [p for p, k in _leaf_keys() if k.example is NO_DEFAULT and not k.children
               and k.kind != "list" and not p.endswith("[]")]
    assert not missing


_MAPPINGS = [p for p, k, same in schema.keys() if same is None and (k.children or k.values)
             and k.kind != "dh"] + ["", "arms[].dh"]


@pytest.mark.parametrize("path", _MAPPINGS, ids=lambda p: p or "<top>")
def test_a_key_not_in_the_schema_is_refused(path):
    k = schema.key(path)
    doc = _doc_for(path + ".x", k)
    if path and k.children and isinstance(k.example, dict) and k.kind != "dh":
        doc, _ = _set(doc, path, copy.deepcopy(k.example))
    target = f"{path}.zz_unknown" if path else "zz_unknown"
    doc, where = _set(doc, target, 1)
    with pytest.raises(DescribeError) as err:
        _load(doc)
    assert err.value.key == where, err.value


def _bad_values(k: schema.Key) -> list[float]:
    r = k.range
    out = []
    if r is not None and r.hi is not None:
        out.append(r.hi * 2 if r.hi > 0 else r.hi + 1)
    if r is not None and r.lo is not None:
        out.append(r.lo / 10 if r.lo > 0 else r.lo - 1 if r.lo < 0 else -1.0)
    return out


@pytest.mark.parametrize("path,key", [pytest.param(p, k, id=p) for p, k in _leaf_keys()
                                      if k.kind in ("number", "numbers") and k.range
                                      and k.example is not NO_DEFAULT])
def test_the_documented_range_is_the_enforced_one(path, key):
    """Just outside either end of the documented range the validator refuses, naming it."""
    for bad in _bad_values(key):
        doc = _doc_for(path, key)
        if key.kind == "numbers":
            n = len(key.example) if isinstance(key.example, list) else 3
            value: Any = [bad] * n
        else:
            value = bad
        doc, where = _set(doc, path, value)
        with pytest.raises(DescribeError) as err:
            _load(doc)
        assert err.value.key.startswith(where), err.value
        ends = [schema._num(v) for v in (key.range.lo, key.range.hi) if v is not None]
        if key.range.lo == 0 and key.range.lo_open:
            ends.append("positive")
        assert any(e in err.value.expected for e in ends), err.value


def test_the_validator_reads_its_key_lists_from_the_schema():
    from mac import describe
    assert describe._TOP_KEYS == schema.ROOT.names
    assert describe._CONTROLLER_KEYS == schema.key("controller").names
    free, lf = ("task_space", "leader_follower"), ("leader_follower",)
    sliding = ("variable_structure", "adaptive_sliding_mode")
    holding = ("closed_chain",) + sliding + ("flexible_passivity",)  # (004's law: a held-object variant)
    designed = ("task_space", "closed_chain", "leader_follower")  # poles, LQ: not the direct laws'
    # the formulations this test knows: a law added later checks its own keys (its tests), and
    # its formulation is left out here, so adding it touches no other law's test
    known = set(free + sliding + holding + designed + ("flexible_passivity",))
    seen = {k: tuple(f for f in v if f in known) for k, v in describe._FORMULATION_ONLY.items()}
    seen = {k: v for k, v in seen.items() if v}
    assert seen == {"poles": designed, "lq": designed,
                                          "load_weights": holding,
                                          "internal_wrench": holding,
                                          "hold_compensation": designed + sliding,
                                          "force_integral": ("task_space",),
                                          "sampled": ("task_space",),
                                          # (period: every formulation takes it, flexible_passivity
                                          # with a held object; so it is no formulation's only)
                                          "null_damping": designed + sliding,
                                          "leader": lf, "offset": lf, "coordinator": lf,
                                          "follower": lf, "corrector": lf,
                                          "sliding": sliding, "adaptation": ("adaptive_sliding_mode",),
                                          "passivity": ("flexible_passivity",)}


# ----------------------------------------------------------------------------- documents

def test_the_committed_json_schema_is_current():
    committed = (ROOT / "schema" / "mac-system.schema.json").read_text()
    assert committed == schema.json_text(), "regenerate with: python -m mac.schema"


def test_the_json_schema_is_a_draft_2020_12_schema():
    s = json.loads((ROOT / "schema" / "mac-system.schema.json").read_text())
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(s)


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_every_example_validates_against_the_json_schema(example):
    v = jsonschema.Draft202012Validator(schema.json_schema())
    errors = [f"{list(e.path)}: {e.message}" for e in v.iter_errors(yaml.safe_load(example.read_text()))]
    assert not errors


@pytest.mark.parametrize("change", [
    {"simulate": {"dtt": 1}},                                     # unknown key
    {"controller": {"load_weights": 1}},                          # closed_chain only
    {"controller": {"poles": {"omega_n": 1e9}}},                  # out of range
    {"task": {"orientation": "xyz"}},                             # not a choice
    {"name": "mac_demo"},                                         # the runtime's names
    {"arms": [{"name": "arm", "dh": "puma560", "urdf": "x.urdf"}]},  # both sources
], ids=["unknown", "formulation", "range", "choice", "name", "two-sources"])
def test_the_json_schema_refuses_what_mac_refuses(change):
    doc = {"name": "demo", "arms": [{"name": "arm", "dh": "puma560"}], **change}
    with pytest.raises(DescribeError):
        _load(doc)
    assert list(jsonschema.Draft202012Validator(schema.json_schema()).iter_errors(doc))


def test_the_docs_table_is_current():
    """The table of docs/system-file.md (the system-file page of the docs site)."""
    text = (ROOT / schema.MARKDOWN_PAGE).read_text()
    a = text.index(schema.MARKDOWN_BEGIN) + len(schema.MARKDOWN_BEGIN)
    b = text.index(schema.MARKDOWN_END)
    assert text[a:b].strip("\n") == schema.markdown(), "regenerate with: python -m mac.schema"


# ----------------------------------------------------------------------------- commands

def _mac(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mac", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)


def test_mac_schema_prints_every_key():
    r = _mac("schema")
    assert r.returncode == 0
    listed = {line.split()[0] for line in r.stdout.splitlines() if line and not line[0].isspace()}
    assert {p for p, _, _ in schema.keys()} <= listed


def test_mac_schema_json_and_markdown():
    assert _mac("schema", "--json").stdout == schema.json_text()
    assert _mac("schema", "--markdown").stdout == schema.markdown() + "\n"


def test_mac_explain_one_key():
    r = _mac("explain", "controller.lq.horizon")
    assert r.returncode == 0
    assert r.stdout.splitlines()[0] == "controller.lq.horizon"
    assert "unit:    s" in r.stdout and "[0.001, 10000]" in r.stdout and "steady-state" in r.stdout
    r = _mac("explain", "arms[1].dh[0].m")
    assert r.returncode == 0 and r.stdout.startswith("arms[].dh[].m") and "kg" in r.stdout
    assert _mac("explain", "arms[].dh.links[].m").stdout.startswith(
        "arms[].dh.links[].m (documented as arms[].dh[].m)")


def test_mac_explain_an_unknown_key_says_what_was_meant():
    r = _mac("explain", "controller.lq.horizn")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().splitlines() == [
        "mac: error: unknown key 'controller.lq.horizn' (did you mean 'controller.lq.horizon'?); "
        "'mac schema' lists every key (see mac explain --help)"]


def test_mac_schema_stays_light():
    """mac schema and mac explain do not load NumPy or SymPy (mac --help stays fast)."""
    code = ("import sys; from mac.cli import main; main(['schema']); main(['explain', 'name']); "
            "print(sorted(m for m in ('numpy', 'sympy', 'casadi') if m in sys.modules), file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stderr.strip() == "[]", r.stderr


def test_mac_explain_shows_a_mappings_default_as_its_keys_defaults(tmp_path):
    """controller.poles absent means {zeta, omega_n} at their defaults: mac explain says so
    (it printed '-'), with the values a system file without poles is loaded with."""
    r = _mac("explain", "controller.poles")
    default = next(line for line in r.stdout.splitlines() if line.startswith("  default:"))
    p = tmp_path / "s.yaml"
    p.write_text("name: demo\narms: [{name: arm, dh: puma560}]\n")
    c = mac.load_system(p).controller
    assert default == f"  default: {{zeta: {c.zeta:g}, omega_n: {c.omega_n:g}}}" == "  default: {zeta: 1, omega_n: 10}"


def test_the_formulations_are_the_law_registrys():
    """The formulation list is kept once, in mac.laws.REGISTRY: the schema's lists (and so the
    keys' applies_to) follow the laws' attributes."""
    from mac import laws
    assert schema.FORMULATIONS == laws.formulations() == schema.key("controller.formulation").choices
    # (the formulations of the laws this test knows: a law added later is its own tests' to check)
    known = {"task_space", "closed_chain", "leader_follower", "variable_structure", "adaptive_sliding_mode",
             "flexible_passivity"}
    assert known <= set(laws.formulations())
    mine = lambda fs: tuple(f for f in fs if f in known)
    # (a formulation has the attributes when one of its laws has them all: flexible_passivity has
    # a free-arm law and a held-object law)
    where = lambda **a: tuple(f for f in laws.formulations() if f in known
                              and any(all(getattr(law, k) == v for k, v in a.items()) for law in laws.laws_of(f)))
    assert mine(schema.HOLDING) == where(holds_object=True) == ("closed_chain", "variable_structure",
                                                                "adaptive_sliding_mode", "flexible_passivity")
    assert mine(schema.CONSTRAINED) == where(on_surface=True) == ("variable_structure", "adaptive_sliding_mode")
    assert mine(laws.formulations(holds_object=False)) == where(holds_object=False) == (
        "task_space", "leader_follower", "flexible_passivity")
    assert schema.key("object").formulations == schema.HOLDING


def test_the_law_registry_is_light():
    """mac.schema imports the law registry: its specs, protocol and options load neither NumPy
    nor SymPy nor CasADi (their methods load NumPy where they use it), and import in any order."""
    for first in ("mac.laws", "mac.schema", "mac.laws.options"):
        code = (f"import sys, {first}, mac.schema, mac.laws; "
                "print(sorted(m for m in ('numpy', 'sympy', 'casadi') if m in sys.modules))")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 0 and r.stdout.strip() == "[]", (first, r.stdout, r.stderr)


def test_a_law_declares_its_own_keys():
    """A law's keys live beside its spec (Law.keys) and the schema hangs them under controller:
    leader/follower's leader, offset and coordinator are its spec's objects, known to describe's
    checks, the key table and the JSON Schema like any other key."""
    from mac import laws

    lf = laws.leader_follower.LAW
    assert [k.name for k in lf.keys] == ["leader", "offset", "coordinator", "follower", "corrector"]
    for k in lf.keys:  # declared without applies_to: it is the formulations of the laws that have it
        got = schema.key(f"controller.{k.name}")
        assert (got.meaning, got.kind, got.children) == (k.meaning, k.kind, k.children)
        assert got.formulations == ("leader_follower",)
    # a key a law inherits from the spec it derives from applies to both formulations
    assert schema.key("controller.sliding").formulations == ("variable_structure", "adaptive_sliding_mode")
    assert schema.key("controller.adaptation").formulations == ("adaptive_sliding_mode",)
    assert schema.key("controller.force_integral").formulations == ("task_space",)
    assert [k.name for k in laws.law_keys()].count("leader") == 1  # the contact law's too, once
    assert '"leader"' in json.dumps(schema.json_schema())
    assert "| `controller.coordinator.q` |" in schema.markdown()
