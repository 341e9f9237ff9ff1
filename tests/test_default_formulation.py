"""The formulation of a file that names none (mac.laws.default_formulation): free arms with
elastic joints get 004's law, flexible_passivity, unless the controller block sets a key that
law does not take; every other file gets the schema's default, task_space."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import mac
from mac.laws import default_formulation, law_of, unused

ROOT = Path(__file__).resolve().parents[1]


def _load(tmp_path, name: str, edit) -> "mac.System":
    d = yaml.safe_load((ROOT / "examples" / name).read_text())
    edit(d)
    (tmp_path / name).write_text(yaml.safe_dump(d))
    return mac.load_system(tmp_path / name)


def _drop(*keys):
    def edit(d):
        for k in keys:
            d.get("controller", {}).pop(k, None)
        if not d.get("controller"):
            d.pop("controller", None)
    return edit


def test_free_elastic_arms_default_to_004s_law(tmp_path):
    s = _load(tmp_path, "ur5_flexible.yaml", _drop("formulation", "poles", "lq"))
    assert s.controller.formulation == "flexible_passivity" and law_of(s).name == "flexible_passivity"


@pytest.mark.parametrize("key", sorted(unused("flexible_passivity")))
def test_a_key_004s_law_does_not_take_keeps_the_exact_law(key):
    # the block's keys say which law it means: poles, lq, ... are the linearizing laws'
    assert default_formulation("flexible", {key: None}) is None
    assert default_formulation("flexible", {"torque_limits": None}) == "flexible_passivity"


def test_poles_without_formulation_stay_task_space(tmp_path):
    s = _load(tmp_path, "ur5_flexible.yaml", _drop("formulation"))  # keeps poles and lq
    assert s.controller.formulation == "task_space" and law_of(s).name == "flexible_joint"


def test_a_key_of_another_formulation_keeps_the_schema_default(tmp_path):
    def edit(d):
        _drop("formulation", "poles", "lq")(d)
        d["controller"] = {"sampled": True}  # task_space's key (the sampled-data design)
    s = _load(tmp_path, "ur5_flexible.yaml", edit)
    assert s.controller.formulation == "task_space" and law_of(s).name == "flexible_joint"


def test_named_formulations_and_rigid_arms_are_unchanged(tmp_path):
    assert mac.load_system(ROOT / "examples" / "ur5_flexible.yaml").controller.formulation == "task_space"
    s = _load(tmp_path, "ur5.yaml", _drop("formulation", "poles", "lq"))
    assert s.controller.formulation == "task_space"
    assert default_formulation("torque") is None and default_formulation("voltage") is None


def test_arms_holding_an_object_keep_the_schema_default(tmp_path):
    # an elastic chain names its formulation (closed_chain): without it, describe says so
    with pytest.raises(mac.DescribeError, match="controller.formulation|object"):
        _load(tmp_path, "two_planar3_flexible.yaml", _drop("formulation"))
