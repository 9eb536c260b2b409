"""A family of robots exopin was not tuned on: every controller works on each, out of the box.

Each member of ``tests/data/family/family.toml`` is run exactly as a user would run it,
``python scripts/simulate.py --urdf X --controller all --duration 6`` (``--config`` only where a
URDF cannot say enough: the joints of a multi-leg model, the passive ankle's spring), and every
controller must meet :func:`exopin.studies.family.acceptance_failures`'s criteria on every joint: no
safety stop, saturation on fewer than 1 % of the ticks, the torque's total variation per second
below 1000× its RMS, and IMP-ASMC's steady RMS tracking error below 1°.

The gains are the shipped multipliers of each controller's rule, evaluated with each joint's own
scales (exopin.model.scales); nothing in the family's files names a gain.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exopin.studies.family import acceptance_failures, load_family

ROOT = Path(__file__).resolve().parents[1]
FAMILY = {m.name: m for m in load_family(ROOT / "tests" / "data" / "family" / "family.toml")}


def run_member(member, out):
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), *member.simulate_args()]
        + ["--controller", "all", "--duration", "6", "--no-plots", "--out", str(out)],
        cwd=out.parent,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads((out / "metrics.json").read_text()), result.stderr


@pytest.mark.parametrize("name", sorted(FAMILY))
def test_every_controller_runs_without_stop_saturation_or_bang_bang_and_imp_asmc_within_1deg(
    name, tmp_path
):
    metrics, stderr = run_member(FAMILY[name], tmp_path / "out")
    assert "stop:" not in stderr, stderr
    assert len(metrics["controllers"]) == 7
    assert acceptance_failures(metrics) == []


def _results(**changes):
    """A one-joint, one-controller metrics.json content that passes, with ``changes``."""
    m = {
        "rms_error_steady_deg": [0.5],
        "saturation_fraction": [0.0],
        "chattering": [500.0],
        "torque_rms_nm": [1.0],
        "events": [],
    }
    m.update(changes)
    return {"scenario": {"joint_names": ["knee"]}, "controllers": {"imp-asmc": m}}


def test_acceptance_criteria_fail_on_each_violation_alone():
    assert acceptance_failures(_results()) == []
    stop = {"kind": "saturation", "joint": "knee", "time": 2.31, "stop": True, "value": 1.0}
    assert acceptance_failures(_results(events=[stop])) == [
        "imp-asmc: stopped at 2.31 s (saturation, knee)"
    ]
    assert acceptance_failures(_results(events=[{**stop, "stop": False}])) == []  # a report only
    assert "saturated 1.0%" in acceptance_failures(_results(saturation_fraction=[0.01]))[0]
    assert acceptance_failures(_results(saturation_fraction=[0.0099])) == []
    # TV/s over RMS: 1000 N·m/s on 1 N·m RMS is at the bound
    assert "1000× RMS" in acceptance_failures(_results(chattering=[1000.0]))[0]
    assert acceptance_failures(_results(chattering=[999.0])) == []
    assert "1.00 deg" in acceptance_failures(_results(rms_error_steady_deg=[1.0]))[0]
    smc = _results(rms_error_steady_deg=[3.0])
    smc["controllers"] = {"smc": smc["controllers"]["imp-asmc"]}
    assert acceptance_failures(smc) == []  # the error bound is IMP-ASMC's only


def test_the_family_spans_sizes_and_sign_conventions():
    """At least eight members, from a child's leg to a large adult's, and joints whose positive
    angle is against the clinical direction (extension- or adduction-positive axes)."""
    from exopin.model.roles import identify_joints
    from exopin.scenario import build_robot

    assert len(FAMILY) >= 8
    mass, signs = {}, []
    for name, member in FAMILY.items():
        robot = build_robot(member.load_config())
        mass[name] = sum(robot.link_masses().values())
        signs += [r.sign for r in identify_joints(robot)]
    # measured 5.74 kg, 20.86 kg and 21.6 kg: a child's leg under half an adult's (0.28×)
    assert mass["child"] < 0.5 * mass["adult"] < mass["adult"] < mass["large_adult"]
    # measured 7 of the 27 joints against the clinical direction
    assert signs.count(-1) >= 4 and np.isin(signs, (-1, 1)).all()
