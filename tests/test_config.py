"""Configuration: every key and type checked, errors that name the key, per-joint values."""

import numpy as np
import pytest

from exopin.errors import ConfigError
from exopin.io.config import load_config, per_joint

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


def test_defaults_load_and_are_complete():
    config = load_config()
    assert config["scenario"]["uncertainty"] == 0.2
    assert config["scenario"]["control_dt"] == 0.001
    assert config["patient"]["model"] == "active"


def test_user_file_merges_over_defaults(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[scenario]\nseed = 7\n[patient]\nstiffness = 50.0\n")
    config = load_config(path)
    assert config["scenario"]["seed"] == 7
    assert config["scenario"]["duration"] == 10.0  # untouched default
    assert config["patient"]["stiffness"] == 50.0


def test_several_user_files_merge_in_order(tmp_path):
    robot, gains = tmp_path / "robot.toml", tmp_path / "gains.toml"
    robot.write_text("[scenario]\nseed = 7\nduration = 3.0\n[controllers.ctc]\nKp = 10.0\n")
    gains.write_text("[scenario]\nseed = 8\n[controllers.ctc]\nKv = 2.0\n")
    config = load_config([robot, gains])
    assert config["scenario"]["seed"] == 8  # the later file wins
    assert config["scenario"]["duration"] == 3.0  # what it does not name stays
    assert config["controllers"]["ctc"] == {"Kp": 10.0, "Kv": 2.0}  # tables merge key by key
    assert load_config([gains, robot])["scenario"]["seed"] == 7
    assert load_config([]) == load_config()


def test_anti_windup_is_on_by_default_and_the_paper_law_file_turns_it_off():
    from pathlib import Path

    from exopin.io.config import PAPER_LAW_CONFIG
    from exopin.scenario import build_robot, gains_for

    root = Path(__file__).resolve().parents[1]
    paper = load_config(PAPER_LAW_CONFIG)
    both = load_config([PAPER_LAW_CONFIG, root / "configs" / "asmc_anti_windup.toml"])
    paper_gains, default, on_again = (
        gains_for("asmc", c, build_robot(c)) for c in (paper, load_config(), both)
    )
    assert default.anti_windup and not paper_gains.anti_windup and on_again.anti_windup
    assert paper_gains.rho == default.rho and paper_gains.phi == default.phi  # tuned gains kept


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[scenario]\nduratoin = 3.0\n", r"unknown configuration key scenario\.duratoin"),
        ("[scenrio]\nseed = 1\n", r"unknown configuration table \[scenrio\]"),
        ('[scenario]\nseed = "one"\n', r"scenario\.seed = 'one' has the wrong type"),
        ("[patient]\nstiffness = [1, 'a']\n", r"patient\.stiffness .* wrong type"),
        ("[scenario\nseed = 1\n", "not valid TOML"),
    ],
)
def test_bad_files_name_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_missing_file():
    with pytest.raises(ConfigError, match="does not exist"):
        load_config("/nonexistent/config.toml")


def test_per_joint_forms():
    np.testing.assert_array_equal(per_joint(2.0, JOINTS, "x"), [2, 2, 2])
    np.testing.assert_array_equal(per_joint([1, 2, 3], JOINTS, "x"), [1, 2, 3])
    np.testing.assert_array_equal(
        per_joint({"knee_flexion": 5.0, "default": 1.0}, JOINTS, "x"), [1, 1, 5]
    )
    with pytest.raises(ConfigError, match="3 joints"):
        per_joint([1, 2], JOINTS, "x")
    with pytest.raises(ConfigError, match="no value for joint"):
        per_joint({"knee_flexion": 5.0}, JOINTS, "x")


def test_per_joint_names_parts_and_default():
    """Exact name, else the longest part of the name, else default; unmatched keys are fine."""
    table = {"hip_flexion": 1.0, "hip": 2.0, "knee": 3.0, "ankle": 4.0, "default": 9.0}
    np.testing.assert_array_equal(per_joint(table, JOINTS, "x"), [2.0, 1.0, 3.0])
    human = ("left_hip_X", "left_hip_Y", "left_knee_Z")
    np.testing.assert_array_equal(per_joint(table, human, "x"), [2.0, 2.0, 3.0])
    np.testing.assert_array_equal(per_joint({"default": 5.0}, human, "x"), [5.0, 5.0, 5.0])
    with pytest.raises(ConfigError, match="left_hip_X, left_hip_Y"):
        per_joint({"knee": 1.0}, human, "x")


def test_shipped_gains_are_the_tuned_gains():
    """The gains in configs/default.toml are those of configs/tuned_gains.toml (scripts/tune.py)."""
    import tomllib

    from exopin.io.config import DEFAULT_CONFIG
    from exopin.scenario import build_robot, gains_for

    tuned_file = DEFAULT_CONFIG.parent / "tuned_gains.toml"
    tuned = tomllib.loads(tuned_file.read_text(encoding="utf-8"))["controllers"]
    config = load_config()
    assert set(tuned) == {"asmc", "smc", "ctc", "astsm"}
    assert config["controllers"] == tuned  # every table, key and value, nothing else
    robot = build_robot(config)
    for name in tuned:
        gains_for(name, config, robot)  # and they are valid gains


def test_unknown_gain_is_an_error():
    from exopin.scenario import build_robot, gains_for

    config = load_config()
    config["controllers"]["ctc"]["Kd"] = 3.0
    with pytest.raises(ConfigError, match=r"controllers\.ctc\.Kd"):
        gains_for("ctc", config, build_robot(config))


def test_rule_gains_config_is_the_gains_classes_defaults():
    """configs/rule_gains.toml (the untuned rule) equals the gains classes' documented defaults."""
    import dataclasses
    from pathlib import Path

    from exopin.control import ASMCGains, ASTSMGains, CTCGains, SMCGains
    from exopin.scenario import build_robot, gains_for

    config = load_config(Path(__file__).resolve().parents[1] / "configs" / "rule_gains.toml")
    robot = build_robot(config)
    for name, cls in (
        ("asmc", ASMCGains),
        ("smc", SMCGains),
        ("ctc", CTCGains),
        ("astsm", ASTSMGains),
    ):
        shipped, rule = gains_for(name, config, robot), cls()
        for field in dataclasses.fields(cls):
            if not field.init or field.name == "anti_windup":  # a switch, not a rule gain
                continue
            a, b = getattr(shipped, field.name), getattr(rule, field.name)
            if isinstance(b, str) or b is None:
                assert a == b, (name, field.name)
            else:
                # the class defaults are printed to 5 significant digits: rtol 1e-4 (measured
                # ≤ 7.4e-5 relative, at ASMC's λ)
                np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-4)


# Paths resolve against the folder of the file that names them --------------------------------


def test_relative_urdf_resolves_beside_the_config_file(tmp_path, monkeypatch):
    from exopin.model.robot import default_urdf
    from exopin.scenario import build_robot

    folder, elsewhere = tmp_path / "cfg", tmp_path / "elsewhere"
    folder.mkdir(), elsewhere.mkdir()
    (folder / "leg.urdf").write_bytes(default_urdf().read_bytes())
    (folder / "gait.csv").write_text("percent,hip_flexion\n0,1\n50,3\n100,1\n")
    (folder / "my.toml").write_text(
        '[robot]\nurdf = "leg.urdf"\n[scenario]\ntrajectory = "gait.csv"\n'
    )
    monkeypatch.chdir(elsewhere)
    config = load_config(folder / "my.toml")
    assert config["robot"]["urdf"] == str(folder / "leg.urdf")
    assert config["scenario"]["trajectory"] == str(folder / "gait.csv")
    assert build_robot(config).urdf_path == (folder / "leg.urdf").resolve()


def test_a_later_file_resolves_against_its_own_folder(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    (tmp_path / "a" / "one.toml").write_text('[robot]\nurdf = "x.urdf"\n')
    (tmp_path / "b" / "two.toml").write_text('[robot]\nurdf = "sub/y.urdf"\n')
    config = load_config([tmp_path / "a" / "one.toml", tmp_path / "b" / "two.toml"])
    assert config["robot"]["urdf"] == str(tmp_path / "b" / "sub" / "y.urdf")  # even if missing


def test_names_stay_names_and_command_line_paths_use_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "h.toml").write_text('[robot]\nurdf = "human"\n[scenario]\ntrajectory = "second"\n')
    config = load_config(tmp_path / "h.toml")
    assert config["robot"]["urdf"] == "human" and config["scenario"]["trajectory"] == "second"
    monkeypatch.chdir(tmp_path)
    config = load_config(None, {"robot.urdf": "mine.urdf", "scenario.trajectory": "schwartz:Fast"})
    assert config["robot"]["urdf"] == str(tmp_path / "mine.urdf")
    assert config["scenario"]["trajectory"] == "schwartz:Fast"


def test_shipped_configs_still_find_the_shipped_urdfs(tmp_path, monkeypatch):
    """configs/*.toml name urdf/... relative to the checkout: that stays found from anywhere."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(tmp_path)
    config = load_config(root / "configs" / "exo_leg_2dof_sagittal.toml")
    assert config["robot"]["urdf"] == str(root / "urdf" / "exo_leg_2dof_sagittal.urdf")
    assert load_config()["robot"]["urdf"] == str(root / "urdf" / "exo_leg_3dof.urdf")


def test_simulate_from_another_folder_reads_the_urdf_beside_the_config(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from exopin.model.robot import default_urdf

    root = Path(__file__).resolve().parents[1]
    folder, elsewhere = tmp_path / "cfg", tmp_path / "elsewhere"
    folder.mkdir(), elsewhere.mkdir()
    (folder / "leg.urdf").write_bytes(default_urdf().read_bytes())
    (folder / "my.toml").write_text('[robot]\nurdf = "leg.urdf"\n')
    result = subprocess.run(
        [sys.executable, str(root / "scripts" / "simulate.py"), "--config", str(folder / "my.toml"),
         "--controller", "ctc", "--duration", "0.2", "--no-plots", "--out", "out"],
        cwd=elsewhere, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    metrics = (elsewhere / "out" / "metrics.json").read_text()
    assert str(folder / "leg.urdf") in metrics


# Per-joint lists follow the order of [robot] joints ---------------------------------------------

#: The human model's left leg listed out of Pinocchio's order (hip_Z, hip_X, knee_Z).
HUMAN_LISTED = ["left_knee_Z", "left_hip_Z", "left_hip_X"]


def _human(tmp_path, extra=""):
    path = tmp_path / "human.toml"
    path.write_text(
        f'[robot]\nurdf = "human"\njoints = {HUMAN_LISTED!r}\n'.replace("'", '"') + extra
    )
    return load_config(path)


def test_per_joint_lists_follow_the_listed_order(tmp_path):
    from exopin.scenario import build_robot

    config = _human(tmp_path, "[scenario]\ninitial_offset_deg = [4.0, 2.0, -3.0]\n")
    robot = build_robot(config)
    assert robot.joint_names == ("left_hip_Z", "left_hip_X", "left_knee_Z")  # model order
    assert robot.joint_names.listed == tuple(HUMAN_LISTED)
    offsets = config["scenario"]["initial_offset_deg"]
    np.testing.assert_array_equal(per_joint(offsets, robot.joint_names, "x"), [2.0, -3.0, 4.0])
    # a table by name and a number need no order
    table = {"left_knee_Z": 4.0, "left_hip_Z": 2.0, "left_hip_X": -3.0}
    np.testing.assert_array_equal(per_joint(table, robot.joint_names, "x"), [2.0, -3.0, 4.0])
    # the model's own order is the identity, and plain names keep model order
    np.testing.assert_array_equal(per_joint([1, 2, 3], tuple(robot.joint_names), "x"), [1, 2, 3])
    text = robot.summary()
    assert "follow the order of [robot] joints: left_knee_Z, left_hip_Z, left_hip_X" in text


def test_the_world_uses_the_listed_order(tmp_path):
    """The same leg listed in two orders, with its lists in each order: the same world."""
    from exopin.scenario import build_reference, build_robot, build_world

    mapping = (
        '[trajectory.mapping]\nleft_hip_Z = "hip_flexion"\nleft_hip_X = "hip_abduction"\n'
        'left_knee_Z = "knee_flexion"\n'
    )
    worlds = []
    for joints, offset, stiffness in (
        (HUMAN_LISTED, [4.0, 2.0, -3.0], [30.0, 10.0, 20.0]),
        (["left_hip_Z", "left_hip_X", "left_knee_Z"], [2.0, -3.0, 4.0], [10.0, 20.0, 30.0]),
    ):
        path = tmp_path / f"{joints[0]}.toml"
        path.write_text(
            f'[robot]\nurdf = "human"\njoints = {joints!r}\n'.replace("'", '"')
            + f"[scenario]\ninitial_offset_deg = {offset}\nduration = 0.1\n"
            + f"[patient]\nstiffness = {stiffness}\n"
            + mapping
        )
        config = load_config(path)
        robot = build_robot(config)
        worlds.append(build_world(config, robot, build_reference(config, robot)))
    listed, ordered = worlds
    # degrees → rad → degrees: measured 2.2e-16 relative (default rtol 1e-7); a swapped joint
    # would be off by ≥ 1°
    np.testing.assert_allclose(np.degrees(listed.q0 - listed.q_d[0]), [2.0, -3.0, 4.0])
    np.testing.assert_array_equal(listed.q0, ordered.q0)
    np.testing.assert_array_equal(listed.patient.K_h, ordered.patient.K_h)
    assert listed.patient.K_h[2] > listed.patient.K_h[0]  # the knee got 30, not 20


def test_a_list_of_the_wrong_length_names_the_expected_order(tmp_path):
    from exopin.scenario import build_robot

    robot = build_robot(_human(tmp_path))
    with pytest.raises(ConfigError, match=r"in the order of \[robot\] joints \(left_knee_Z, "):
        per_joint([1.0, 2.0], robot.joint_names, "patient.stiffness")
