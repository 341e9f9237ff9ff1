"""Shared fixtures: example-robot-data URDFs and small system files written on the fly."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ERD = "package://example-robot-data/robots"


def write_system(tmp_path: Path, doc: dict, name: str = "system.yaml") -> Path:
    """Write `doc` as a YAML system file in `tmp_path` and return its path."""
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


@pytest.fixture
def system_file(tmp_path):
    return lambda doc, name="system.yaml": write_system(tmp_path, doc, name)
