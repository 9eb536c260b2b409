import numpy as np
import pytest

from exopin.errors import ConfigError, ImpedanceError
from exopin.impedance.settings import load_impedance_config, parse_impedance_table
from exopin.impedance.targets import ImpedanceTargets, default_rule

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")

EXAMPLE = """
[robot]
urdf = "ignored by the impedance parser"

[impedance]
period = 1.2
conditions = "paper"
alpha = 7.5
grid = 120
tolerance = { K_d = 0.3 }
weights = 2.0

[impedance.margins]
eps_33 = 8.0

[impedance.bounds]
K_d = [10.0, 900.0]

[impedance.joints.knee_flexion]
K_d = { phase = [0.0, 0.5, 0.7, 1.0], value = [300.0, 300.0, 90.0, 300.0] }
C_d = 22.0

[impedance.matrices]
M_d = [[2.0, 0.0, 0.0], [0.0, 1.5, 0.1], [0.0, 0.1, 1.0]]
"""


def test_the_documented_schema_parses(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(EXAMPLE)
    config = load_impedance_config(path, JOINTS)
    s, t = config.settings, config.targets
    assert (s.period, s.conditions, s.alpha, s.grid) == (1.2, "paper", 7.5, 120)
    assert s.margins.eps_33 == 8.0 and s.margins.eps_32 == 0.5
    assert t.tolerance["K_d"] == 0.3 and t.tolerance["C_d"] == 0.5
    assert t.weights == {"M_d": 2.0, "C_d": 2.0, "K_d": 2.0}
    assert t.bounds["K_d"] == (10.0, 900.0)
    k = t.K_d([0.25, 0.85])
    # φ = 0.85 is half-way from 0.7 (90) to 1.0 (300) on the piecewise-linear schedule;
    # approx's default rel 1e-6 allows for the rounding of (0.85 − 0.7)/0.3
    assert k[0, 2, 2] == 300.0 and k[1, 2, 2] == pytest.approx(90 + (300 - 90) * 0.5)
    assert t.C_d([0.9])[0, 2, 2] == 22.0
    default = ImpedanceTargets.default(JOINTS)
    np.testing.assert_array_equal(t.K_d([0.3])[0, :2, :2], default.K_d([0.3])[0, :2, :2])
    assert t.M_d([0.4])[0, 1, 2] == 0.1 and not t.is_diagonal


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"colour": 1}, "impedance.colour"),
        ({"grid": "many"}, "impedance.grid"),
        ({"grid": True}, "impedance.grid"),
        ({"alpha": -1.0}, "impedance.alpha"),
        ({"conditions": "mine"}, "impedance.conditions"),
        ({"margins": {"eps_34": 1.0}}, "impedance.margins.eps_34"),
        ({"bounds": {"K_d": [5.0]}}, "impedance.bounds.K_d"),
        ({"tolerance": {"K_d": "wide"}}, "impedance.tolerance.K_d"),
        ({"joints": {"ankle": {"K_d": 100.0}}}, "impedance.joints.ankle"),
        ({"joints": {"knee_flexion": {"stiffness": 1.0}}}, "impedance.joints.knee_flexion"),
        ({"joints": {"knee_flexion": {"K_d": {"phase": [0.0]}}}}, "needs both"),
        ({"matrices": {"K_d": [[1.0, 0.0], [0.0, 1.0]]}}, "3×3"),
        (
            {"matrices": {"K_d": 300.0 * np.eye(3)}, "joints": {"knee_flexion": {"K_d": 1.0}}},
            "give it one way",
        ),
    ],
)
def test_unknown_keys_and_wrong_types_name_the_key(table, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        parse_impedance_table(table, JOINTS)


def test_bad_targets_are_impedance_errors_naming_what_is_wrong():
    bad = {"joints": {"knee_flexion": {"K_d": {"phase": [0.0, 1.0], "value": [300.0, 200.0]}}}}
    with pytest.raises(ImpedanceError, match="not periodic"):
        parse_impedance_table(bad, JOINTS)
    asym = {"matrices": {"K_d": [[300.0, 10.0, 0.0], [0.0, 300.0, 0.0], [0.0, 0.0, 300.0]]}}
    with pytest.raises(ImpedanceError, match="not symmetric"):
        parse_impedance_table(asym, JOINTS)
    indef = {"matrices": {"C_d": [[10.0, 20.0, 0.0], [20.0, 10.0, 0.0], [0.0, 0.0, 10.0]]}}
    with pytest.raises(ImpedanceError, match="not positive definite"):
        parse_impedance_table(indef, JOINTS)
    with pytest.raises(ConfigError, match="does not exist"):
        load_impedance_config("/nonexistent/x.toml", JOINTS)


def test_default_rule_by_joint_name():
    assert default_rule("hip_abduction") == "abduction"
    assert default_rule("left_hip_adduction") == "abduction"
    assert default_rule("knee_flexion") == "knee"
    assert default_rule("ankle_dorsiflexion") == "ankle"
    assert default_rule("hip_flexion") == "hip"
    assert default_rule("left_hip_Y") == "hip"
    assert default_rule("elbow") == "generic"
