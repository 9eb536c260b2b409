from pathlib import Path

import numpy as np
import pytest

from exopin.model.robot import default_urdf, load_robot


@pytest.fixture(scope="session")
def leg():
    """The shipped 3-DOF leg."""
    return load_robot(default_urdf())


def write_urdf(path: Path, body: str, name: str = "test_robot") -> Path:
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}\n</robot>\n')
    return path


def random_spd_coefficients(rng, m, n, base, amp):
    """m random symmetric positive-definite n×n matrices base·I + AAᵀ (spline coefficients)."""
    out = np.empty((m, n, n))
    for j in range(m):
        a = amp * rng.standard_normal((n, n))
        out[j] = base * np.eye(n) + a @ a.T
    return out
