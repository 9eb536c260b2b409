"""Every shipped exoskeleton model runs every controller, with its own joint count and names."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from exopin.errors import RobotError
from exopin.io.config import load_config
from exopin.model.plant import Plant
from exopin.model.robot import PassiveJoint, load_robot
from exopin.scenario import (
    CONTROLLER_NAMES,
    build_impedance,
    build_reference,
    build_robot,
    build_world,
    impedance_table,
    make_controller,
    uses_impedance,
)
from exopin.simulation.loop import run
from exopin.simulation.metrics import compute_metrics

ROOT = Path(__file__).resolve().parents[1]
MODELS = {
    "configs/exo_leg_3dof.toml": 3,
    "configs/exo_leg_2dof_sagittal.toml": 2,
    "configs/exo_leg_4dof_ankle.toml": 3,
    "configs/human_left_leg.toml": 3,
    "tests/data/child_leg.toml": 3,  # written fresh, with joint names of its own
}


@pytest.mark.parametrize(("model", "n"), MODELS.items())
def test_every_controller_tracks_within_4deg_steady_rms_on_every_shipped_model(model, n):
    config = load_config(ROOT / model, {"scenario.duration": 2.4})
    robot = build_robot(config)
    assert robot.n == n
    reference = build_reference(config, robot)
    world = build_world(config, robot, reference)
    design = build_impedance(config, robot, reference.period)
    assert design.certificate.certified
    table = impedance_table(design, reference.period, world.dt)
    for name in CONTROLLER_NAMES:
        log = run(
            world, make_controller(name, robot, config, table if uses_impedance(name) else None)
        )
        m = compute_metrics(log)
        assert log.q.shape == (len(world.t), n)
        # The steady RMS error (after the start) is below the largest initial offset the runs
        # start from (4°, the knee's; 2° to 3° elsewhere): the loop reduced the error, it did
        # not merely stay bounded (the bound was 15°). Measured at most 2.05° (CTC, knee of
        # the 2-DOF sagittal leg); 1.95× margin.
        assert max(m["rms_error_steady_deg"]) < 4.0, (model, name, m["rms_error_steady_deg"])
        assert all(np.isfinite(m["chattering"]))


def test_human_left_leg_signs_are_clinical():
    """+flexion moves the foot forward, +abduction moves the left foot left, +knee moves it back."""
    robot = load_robot("human", joints=["left_hip_Z", "left_hip_X", "left_knee_Z"])
    model, data = robot.model, robot.model.createData()
    foot = model.getFrameId("left_foot")

    def where(q):
        pin.framesForwardKinematics(model, data, np.asarray(q, float))
        return data.oMf[foot].translation.copy()

    rest = where([0, 0, 0])
    # 0.3 rad about the hip swings a foot ~0.87 m below it by 0.26 m (measured), about the knee
    # by 0.13 m: the thresholds take most of that in the right direction; a wrong sign moves
    # the foot the other way
    assert where([0.3, 0, 0])[0] > rest[0] + 0.2  # hip flexion: forward
    assert where([0, 0.3, 0])[1] > rest[1] + 0.2  # left hip abduction: to the left (+y)
    assert where([0, 0, 0.3])[0] < rest[0] - 0.1  # knee flexion: backward


def test_passive_ankle_is_in_the_plant_only():
    robot = load_robot(
        ROOT / "urdf" / "exo_leg_4dof_ankle.urdf",
        joints=["hip_abduction", "hip_flexion", "knee_flexion"],
        passive={"ankle_flexion": PassiveJoint(60.0, 0.0, 0.5)},
    )
    assert robot.n == 3 and robot.plant.nq == 4
    assert list(robot.passive_index) == [3]
    # the controllers' model carries the foot's mass locked to the shank
    # the URDF's link masses (approx's default rel 1e-6 for the summation; measured exact)
    assert sum(robot.link_masses().values()) == pytest.approx(0.5 + 8.78 + 11.58 + 1.2)


def test_passive_spring_conserves_energy_and_holds_the_foot():
    robot = load_robot(
        ROOT / "urdf" / "exo_leg_4dof_ankle.urdf",
        joints=["hip_abduction", "hip_flexion", "knee_flexion"],
        passive={"ankle_flexion": PassiveJoint(60.0, 0.0, 0.0)},
    )
    plant = Plant(
        robot.plant,
        dt=5e-4,
        effort_limit=np.inf,
        actuated=robot.actuated_index,
        passive=([3], [60.0], [0.0], [0.0]),
    )
    plant.reset(np.array([0.1, 0.4, 0.5, 0.2]), np.array([0.0, 1.0, -1.0, 2.0]))
    e0 = plant.energy()
    for _ in range(4000):  # 2 s, unactuated, undamped: kinetic + gravity + spring is conserved
        plant.step(np.zeros(3))
    # RK4 at 0.5 ms: measured 5.0e-9 relative after 2 s; 1e-7 (was 1e-6) leaves 20×
    assert abs(plant.energy() - e0) / abs(e0) < 1e-7
    # with damping and the leg held still, the foot settles where the spring balances gravity
    held = Plant(
        robot.plant,
        dt=1e-3,
        effort_limit=np.inf,
        actuated=robot.actuated_index,
        passive=([3], [60.0], [0.0], [1.0]),
    )
    held.reset(np.zeros(4))
    g_full = lambda q: pin.computeGeneralizedGravity(robot.plant, robot.plant.createData(), q)  # noqa: E731
    for _ in range(3000):
        held.step(g_full(held.q)[:3])  # the actuators hold the leg against gravity
    ankle = held.q[3]
    # static balance at the ankle: spring torque −k θ equals the foot's gravity torque G_ankle(θ)
    # (0.58 N·m here); after 3 s of damping the residual is measured 3.1e-7 N·m, so 1e-5 N·m
    # (was 1e-3) leaves 30×
    assert -60.0 * ankle == pytest.approx(g_full(held.q)[3], abs=1e-5)
    assert abs(np.degrees(ankle)) < 1.0  # a stiff spring holds the light foot: measured 0.56°


def test_zero_effort_limit_is_refused_unless_configured():
    with pytest.raises(RobotError, match="ankle_flexion have no positive effort limit"):
        load_robot(ROOT / "urdf" / "exo_leg_4dof_ankle.urdf")
    robot = load_robot(
        ROOT / "urdf" / "exo_leg_4dof_ankle.urdf", effort_limits={"ankle_flexion": 20.0}
    )
    assert robot.effort_limits[3] == 20.0


@pytest.mark.parametrize("anti_windup", [False, True])
def test_asmc_anti_windup_keeps_the_4dof_leg_under_10pct_saturation_and_1deg_error(
    tmp_path, anti_windup
):
    """With the untuned rule gains (configs/rule_gains.toml) IMP-ASMC winds up on the 4-DOF leg:
    its hip sits at the 150 N·m limit and its error grows; with anti-windup it tracks."""
    text = (ROOT / "configs" / "exo_leg_4dof_ankle.toml").read_text()
    text = text.replace('"urdf/', f'"{ROOT.as_posix()}/urdf/')
    rules = (ROOT / "configs" / "rule_gains.toml").read_text()
    flag = "true" if anti_windup else "false"
    text += "\n" + rules.replace(
        "[controllers.asmc]\n", f"[controllers.asmc]\nanti_windup = {flag}\n"
    )
    (tmp_path / "leg.toml").write_text(text)
    config = load_config(tmp_path / "leg.toml", {"scenario.duration": 1.5})
    robot = build_robot(config)
    reference = build_reference(config, robot)
    world = build_world(config, robot, reference)
    design = build_impedance(config, robot, reference.period)
    ctrl = make_controller(
        "imp-asmc", robot, config, impedance_table(design, reference.period, world.dt)
    )
    metrics = compute_metrics(run(world, ctrl))
    hip = robot.joint_names.index("hip_flexion")
    saturated, error = metrics["saturation_fraction"][hip], metrics["rms_error_steady_deg"][hip]
    if anti_windup:
        # measured 2.4 % saturated and 0.23° steady RMS: 4× and 4× margins
        assert saturated < 0.1 and error < 1.0, (saturated, error)
    else:
        # winds up: at the limit until the supervisor stops it (0.2 s at the limit within its
        # 0.5 s window, about 13 % of the 1.5 s run), and far off the reference (measured
        # 13.3 % and 11.0°)
        assert saturated > 0.1 and error > 1.0, (saturated, error)
