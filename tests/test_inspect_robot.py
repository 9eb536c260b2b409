"""scripts/inspect_robot.py and exopin.model.inspection: the report and a config it accepts."""

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin

from exopin.io.config import load_config
from exopin.model.inspection import inspect_robot
from exopin.model.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
PITCH = ROOT / "tests" / "data" / "family" / "exo_2dof_pitch.urdf"


def run_script(name, *args, cwd):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / name), *args],
        cwd=cwd, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_report_numbers():
    robot = load_robot(PITCH)
    config = load_config(None, {"robot.urdf": str(PITCH)})
    reports = inspect_robot(robot, config)
    hip, knee = reports
    assert (hip.mapping.column, hip.mapping.sign, hip.schedule) == ("hip_flexion", -1.0, "hip")
    assert (knee.mapping.column, knee.mapping.sign, knee.schedule) == ("knee_flexion", -1.0, "knee")
    # the knee's effective inertia never exceeds the shank's inertia about the knee axis
    # (I_yy + m c², the parallel-axis value) and the hip's exceeds it
    shank = robot.model.inertias[2]
    about_knee = shank.inertia[1, 1] + shank.mass * shank.lever[2] ** 2
    # 1e-9 kg·m² (and N·m below): rounding slack at equality; measured 0.159 against 0.277, and
    # the hip's 0.72
    assert knee.inertia[2] <= about_knee + 1e-9 and hip.inertia[0] > about_knee
    assert knee.inertia[0] <= knee.inertia[1] <= knee.inertia[2]
    # the gravity torque of the knee is at most m g c (shank horizontal)
    assert knee.gravity_peak <= shank.mass * 9.81 * abs(shank.lever[2]) + 1e-9  # 8.8 ≤ 11.1
    assert hip.effort_limit == 120.0 and knee.effort_limit == 80.0
    assert 0.0 < hip.demand_fraction < 1.0  # within the drive (measured 0.40)
    # the gravity at neutral is zero (the leg hangs straight down)
    g0 = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.neutral())
    np.testing.assert_allclose(g0, 0.0, atol=1e-9)  # measured exactly 0; rounding slack


def test_write_config_then_simulate(tmp_path):
    out = tmp_path / "my.toml"
    result = run_script("inspect_robot.py", "--urdf", str(PITCH), "--write-config", str(out),
                        cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "sign -1" in result.stdout and "effective inertia" in result.stdout
    data = tomllib.loads(out.read_text())
    assert data["robot"]["joints"] == ["HipPitch", "KneePitch"]
    assert data["trajectory"]["mapping"]["HipPitch"] == {"column": "hip_flexion", "sign": -1}
    assert data["trajectory"]["mapping"]["KneePitch"] == {"column": "knee_flexion", "sign": -1}
    assert data["impedance"] == {}
    sim = run_script("simulate.py", "--config", str(out), "--duration", "0.3", "--controller",
                     "ctc", "--no-plots", "--out", str(tmp_path / "run"), cwd=tmp_path)  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    assert "joint HipPitch: column hip_flexion, sign -1, schedule hip" in sim.stdout
    assert (tmp_path / "run" / "metrics.json").is_file()


def test_example_robot_data_model(tmp_path):
    result = run_script(
        "inspect_robot.py",
        "--urdf",
        "g1",
        "--joints",
        "left_hip_pitch_joint,left_hip_roll_joint,left_knee_joint",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert 'left_hip_roll_joint = { column = "hip_abduction", sign = 1 }' in result.stdout
    assert 'left_hip_pitch_joint = { column = "hip_flexion", sign = -1 }' in result.stdout


def test_bad_input_one_line_and_nothing_written(tmp_path):
    out = tmp_path / "my.toml"
    for args in (
        ["--urdf", str(tmp_path / "missing.urdf")],
        ["--urdf", str(PITCH), "--joints", "HipPitch,Nope"],
    ):
        result = run_script("inspect_robot.py", *args, "--write-config", str(out), cwd=tmp_path)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        assert not out.exists()
