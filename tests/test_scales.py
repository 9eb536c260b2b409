"""Per-joint scales and the gains built on them, checked against independent computations.

A leg whose every mass and inertia is doubled (lengths unchanged) has exactly twice the effective
inertia; the rule must then give it twice the torque gains (Γ, SMC's K) and the same acceleration
gains (CTC, ASTSM's super-twisting gains), and the patient and interaction limits twice the torques.
"""

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from exopin.errors import ConfigError
from exopin.io.config import load_config
from exopin.model.robot import default_urdf, load_robot
from exopin.model.scales import joint_scales, reference_joints
from exopin.reference import load_reference
from exopin.scenario import build_world, gains_for, scales_for

ROOT = Path(__file__).resolve().parents[1]


def _heavier_leg(tmp_path: Path, factor: float) -> Path:
    """The shipped URDF with every mass and inertia element multiplied by ``factor``."""
    text = default_urdf().read_text()

    def scale(match):
        return f'{match.group(1)}="{float(match.group(2)) * factor!r}"'

    text = re.sub(r'\b(value|ixx|iyy|izz|ixy|ixz|iyz)="([-0-9.eE+]+)"', scale, text)
    path = tmp_path / "heavy.urdf"
    path.write_text(text)
    return path


def test_the_shipped_leg_is_its_own_reference():
    robot = load_robot(default_urdf())
    scales = joint_scales(robot)
    assert scales.columns == ("hip_abduction", "hip_flexion", "knee_flexion")
    np.testing.assert_array_equal(scales.size_ratio, 1.0)  # exactly: the same computation
    np.testing.assert_array_equal(scales.drive_ratio, 1.0)
    np.testing.assert_array_equal(scales.switching_scale, 1.0)


def test_effective_inertia_is_the_cycle_mean_of_the_inverse_diagonal():
    """Independently: CRBA and a dense inverse at 100 phases of the natural gait."""
    robot = load_robot(default_urdf())
    reference = load_reference("natural", robot.joint_names, period=1.1)
    q = reference.evaluate(np.arange(100) / 100 * 1.1)[0]
    data = robot.model.createData()
    values = []
    for qk in q:
        m = pin.crba(robot.model, data, qk)
        m = np.triu(m) + np.triu(m, 1).T
        values.append(1.0 / np.diag(np.linalg.inv(m)))
    expected = np.mean(values, axis=0)
    # two paths (computeMinverse against CRBA and a dense inverse) agree to rounding: measured
    # 4.4e-16 relative; 1e-12 allows for another BLAS, a different sampling would be ≥ 1e-4 off
    np.testing.assert_allclose(joint_scales(robot).inertia, expected, rtol=1e-12)
    # the hip abduction joint carries the whole leg about x: the largest of the three
    assert expected[0] > expected[1] > expected[2] > 0.0


def test_a_leg_twice_as_heavy_gets_twice_the_torque_gains_and_the_same_accelerations(tmp_path):
    light = load_config()
    heavy = load_config(None, {"robot.urdf": str(_heavier_leg(tmp_path, 2.0))})
    gains = {}
    for label, config in (("light", light), ("heavy", heavy)):
        from exopin.scenario import build_robot

        robot = build_robot(config)
        scales = scales_for(config, robot)
        gains[label] = {n: gains_for(n, config, robot, scales) for n in ("asmc", "smc", "astsm")}
        gains[label]["size"] = scales.size_ratio
    # doubling every mass doubles M(θ) exactly in binary: measured exactly 2; 1e-9 is slack
    # for the rounding of the inverse, and the tolerances below are of the same kind (measured
    # exact, default rtol 1e-7 where none is given)
    np.testing.assert_allclose(gains["heavy"]["size"], 2.0, rtol=1e-9)
    light_g, heavy_g = gains["light"], gains["heavy"]
    # torques scale with the inertia: Γ_j = 4 ω_c M̄_j · multiplier, K_j = ρ̄ s_j · multiplier
    np.testing.assert_allclose(heavy_g["asmc"].Gamma, np.multiply(2.0, light_g["asmc"].Gamma))
    np.testing.assert_allclose(heavy_g["smc"].K, np.multiply(2.0, light_g["smc"].K))
    # accelerations do not: ASTSM's gains and ASMC's sliding surface are the same
    np.testing.assert_allclose(heavy_g["astsm"].alpha0, light_g["astsm"].alpha0, rtol=1e-9)
    assert heavy_g["asmc"].lambda1 == light_g["asmc"].lambda1
    # κ stays 1 (no joint is lighter than the adult knee)
    np.testing.assert_array_equal(heavy_g["asmc"].Lambda_scale, 1.0)


def test_the_world_scales_the_patient_and_limits_with_the_size(tmp_path):
    worlds = {}
    for factor in (1.0, 2.0):
        config = load_config(
            None, {"robot.urdf": str(_heavier_leg(tmp_path, factor)), "scenario.duration": 0.1}
        )
        worlds[factor] = build_world(config)
    light, heavy = worlds[1.0], worlds[2.0]
    # exact factors of 2 (measured exact; 1e-9 and 1e-12 are rounding slack)
    np.testing.assert_allclose(heavy.patient.K_h, 2.0 * light.patient.K_h, rtol=1e-9)
    np.testing.assert_allclose(
        heavy.supervisor.tau_e_limit, 2.0 * light.supervisor.tau_e_limit, rtol=1e-9
    )
    # the disturbance follows the drives, whose limits are the same: unchanged
    np.testing.assert_allclose(heavy.tau_d, light.tau_d, rtol=1e-12)
    off = load_config(
        None,
        {"robot.urdf": str(_heavier_leg(tmp_path, 2.0)), "scenario.duration": 0.1,
         "scenario.scale_to_robot": False},
    )  # fmt: skip
    np.testing.assert_array_equal(build_world(off).patient.K_h, light.patient.K_h)


def test_a_light_ankle_is_switched_no_harder_per_unit_inertia_than_the_adult_knee():
    robot = load_robot(ROOT / "tests/data/family/exo_leg_4dof_active_ankle.urdf")
    scales = joint_scales(robot)
    knee = reference_joints()["knee_flexion"].inertia
    ankle = scales.columns.index("ankle_flexion")
    # κ = M̄_ankle / M̄_knee below 1 (measured equal; approx's default rel 1e-6)
    assert scales.switching_scale[ankle] == pytest.approx(scales.inertia[ankle] / knee)
    # a 1 kg foot: M̄ ≈ 0.0071 kg·m² vs 0.149, κ measured 0.048
    assert scales.switching_scale[ankle] < 0.1


def test_a_physical_gain_where_a_multiplier_belongs_is_refused():
    config = load_config()
    config["controllers"]["asmc"]["Gamma"] = 1038.39  # exopin 0.1's physical Γ of hip abduction
    from exopin.scenario import build_robot

    with pytest.raises(ConfigError, match="multiplier of the rule"):
        gains_for("asmc", config, build_robot(config))
