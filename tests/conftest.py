"""Shared fixtures: example-robot-data URDFs and small system files written on the fly."""
from __future__ import annotations

from pathlib import Path

import numpy as np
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


def damped_solve(A, rhs, cond, eps):
    """The runtime's damped least squares A' (A A' + l^2 I)^-1 rhs, written out independently:
    l^2 = 1e-4 tr(A A') / n (1 - (c / eps)^2) for a conditioning estimate c < eps (README)."""
    AAt = A @ A.T
    n = len(AAt)
    return A.T @ np.linalg.solve(AAt + 1e-4 * np.trace(AAt) / n * (1 - (max(cond, 0) / eps) ** 2) * np.eye(n), rhs)
