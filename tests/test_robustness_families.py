"""benchmarks/robustness.py's families: every family has a --families name, the names are
distinct, and every example it names is in examples/ (the table's rows rerun by name)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _robustness():
    spec = importlib.util.spec_from_file_location("robustness", ROOT / "benchmarks" / "robustness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_family_has_a_distinct_short_name_and_an_existing_example():
    r = _robustness()
    assert list(r.SHORT) == list(r.FAMILIES)
    assert len(set(r.SHORT.values())) == len(r.SHORT)
    for example in r.FAMILIES.values():
        name = example if isinstance(example, str) else example[0]
        assert (ROOT / "examples" / name).is_file(), name
    # issue 27's forms are families (docs/robustness.md, "Issue 27's forms")
    for name in ("ur5_tool_frame.yaml", "ur5_face.yaml", "panda_curved.yaml", "ur5_hybrid_joint_torques.yaml",
                 "two_planar3_corner.yaml", "two_puma560_edge.yaml", "two_planar3_moving_floor.yaml",
                 "two_puma560_slide_adaptive.yaml", "two_puma560_table2.yaml", "three_ur5_leader_follower.yaml"):
        assert name in r.FAMILIES.values(), name
