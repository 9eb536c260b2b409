"""Every legged model of example-robot-data either runs a controller for 1 s or is refused cleanly.

``--urdf NAME`` alone is refused for a model with a floating base, with one line that names the
revolute joints and gives a two-line configuration for one leg
(:func:`exopin.model.robot.suggest_leg`); that configuration, written to a file, then either runs
CTC for 1 s through ``scripts/simulate.py`` or is refused with one line (an exopin error: a
divergence, an empty range of motion...). A model that cannot be loaded at all (an SDF model
without SDF support) is refused with one line too. Nothing is written in ``--out`` when a run is
refused. The whole walk takes about 15 s.
"""

import json
import math

import pytest

from exopin.errors import ExopinError, RobotError
from exopin.model.robot import _LEG_WORDS, _example_robot_data_model, suggest_leg

erd = pytest.importorskip("example_robot_data")

#: The models of example-robot-data with legs: joints named hip, knee, leg, thigh, calf, HFE...
#: (checked against the installed catalogue by test_the_list_is_the_catalogues_legged_models),
#: and cassie, whose SDF description this Pinocchio may not read.
LEGGED = (
    "a1", "alexander", "anymal", "anymal_c", "anymal_kinova", "b1", "b1_z1", "bolt", "cassie",
    "centauro", "g1", "g1_with_hands", "go1", "go2", "human", "hyq", "icub", "icub_reduced",
    "laikago", "quadruped", "romeo", "simple_humanoid", "simple_humanoid_classical", "solo12",
    "solo8", "talos", "talos_box", "talos_full", "talos_full_box", "talos_legs",
)  # fmt: skip
#: Models whose suggested leg must run (the humanoids the issue names, of an adult's size).
MUST_RUN = {"talos_legs", "talos", "human", "g1", "icub"}


def _simulate():
    from exopin.cli.cmd_simulate import main  # what scripts/simulate.py runs

    return main


def _run(main, out, *args):
    main([*args, "--controller", "ctc", "--duration", "1", "--no-plots", "--workers", "1",
          "--out", str(out)])  # fmt: skip


def _is_sdf(name):
    cls = erd.ROBOTS[name]
    return bool(getattr(cls, "sdf_filename", "")) and not getattr(cls, "urdf_filename", "")


def test_the_list_is_the_catalogues_legged_models():
    legged = set()
    for name in erd.ROBOTS:
        try:
            model = _example_robot_data_model(name)[0]
        except RobotError:
            assert _is_sdf(name), name  # only a model Pinocchio cannot read may fail to load
            legged.add(name)  # the SDF model of the catalogue is cassie, a biped
            continue
        if any(_LEG_WORDS.search(joint) for joint in model.names[1:]):
            legged.add(name)
    assert legged == set(LEGGED)


@pytest.mark.parametrize("name", LEGGED)
def test_every_legged_model_runs_or_says_why(name, tmp_path, capsys):
    main = _simulate()
    out = tmp_path / "out"
    with pytest.raises(ExopinError) as refused:
        _run(main, out, "--urdf", name)
    message = str(refused.value)
    assert "\n" not in message and not out.exists()
    if _is_sdf(name) and not hasattr(__import__("pinocchio"), "buildModelFromSdf"):
        assert "SDF" in message and "URDF" in message
        return
    assert "choose the joints to actuate" in message and "revolute joints:" in message
    guess = suggest_leg(_example_robot_data_model(name)[0])
    assert guess is not None
    line = guess.toml(name)
    assert line in message  # the example in the message is the one run below
    config = tmp_path / "leg.toml"
    config.write_text(line + "\n")
    try:
        _run(main, out, "--config", str(config))
    except ExopinError as exc:
        assert name not in MUST_RUN, f"{name}: {exc}"
        # exopin.cli.common.run prints any message on one line (a TOML fix may span lines here)
        assert str(exc).strip() and not out.exists()
        return
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["controllers"]) == {"ctc"}
    # it ran to the end and its numbers are numbers (a NaN is written as null)
    errors = metrics["controllers"]["ctc"]["rms_error_deg"]
    assert len(errors) == 2 and all(isinstance(e, float) and math.isfinite(e) for e in errors)
    assert metrics["scenario"]["config"]["robot"]["joints"] == [guess.hip, guess.knee]
    capsys.readouterr()


def test_talos_legs_limits_are_repaired_not_a_traceback():
    """talos_legs' loader sets velocityLimit only; Pinocchio's reduction refused the lower bound."""
    from exopin.model.robot import load_robot

    robot = load_robot("talos_legs", joints=["leg_left_3_joint", "leg_left_4_joint"])
    assert robot.n == 2 and (robot.velocity_limits > 0).all()  # the repaired limits are usable


def test_suggested_legs_get_clinical_signs_from_the_geometry():
    """The guess for human (its axes as the clinical ones) and for iCub (whose root frame faces
    backwards: x posterior, y right; knee flexion negative) yields joints whose roles and signs
    exopin.model.roles finds; iCub's hip flexes positive (range −44°..132°), its knee negative."""
    from exopin.model.robot import load_robot
    from exopin.model.roles import identify_joints

    expected = {
        "human": ("left_hip_Z", "left_knee_Z", 1, 1),
        "icub": ("l_hip_pitch", "l_knee", 1, -1),
    }
    for name, (hip, knee, hip_sign, knee_sign) in expected.items():
        guess = suggest_leg(_example_robot_data_model(name)[0])
        assert (guess.hip, guess.knee) == (hip, knee)
        roles = identify_joints(load_robot(name, joints=[guess.hip, guess.knee]))
        assert [(r.column, r.sign, r.side) for r in roles] == [
            ("hip_flexion", hip_sign, "left"),
            ("knee_flexion", knee_sign, "left"),
        ]
