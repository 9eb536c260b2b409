"""exopin design (scripts/design_impedance.py): a certified design, or exit 2, one line, nothing."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "design_impedance.py"

INFEASIBLE = """
[impedance]
alpha = 4.0
tolerance = 0.1
[impedance.joints.knee_flexion]
K_d = { phase = [0.0, 0.45, 0.6, 0.88, 0.92], value = [350.0, 350.0, 80.0, 80.0, 350.0] }
"""


@pytest.fixture(scope="module")
def script():
    """The command the script runs (its parser and main)."""
    from exopin.cli import cmd_design

    return cmd_design


def test_writes_a_certified_design_and_its_figure(script, tmp_path, capsys):
    out = tmp_path / "res" / "imp.npz"
    assert script.main(["--out", str(out), "--grid", "100", "--plot"]) == 0
    text = capsys.readouterr().out
    assert "CERTIFIED" in text and "Floquet" in text and "compile" in text
    assert out.is_file() and out.with_suffix(".png").is_file()
    with np.load(out) as data:
        assert bool(data["certified"]) and tuple(data["joint_names"])[-1] == "knee_flexion"


def test_fixed_alpha_and_paper_conditions(script, tmp_path, capsys):
    out = tmp_path / "imp.npz"
    args = ["--out", str(out), "--grid", "60", "--alpha", "9", "--conditions", "paper"]
    assert script.main(args) == 0
    with np.load(out) as data:
        assert float(data["alpha"]) == 9.0 and str(data["conditions"]) == "paper"
        # a positive margin is the condition met (the sign is the verdict)
        assert float(data["paper_margin_32"]) > 0 and float(data["margin_32"]) > 0
    assert "paper (32)" in capsys.readouterr().out


def test_help_documents_the_toml_schema(script):
    text = script.parser().format_help()
    for key in ("[impedance]", "tolerance", "[impedance.joints.knee_flexion]", "--alpha"):
        assert key in text


def test_infeasible_target_exits_2_with_one_line_and_writes_nothing(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(INFEASIBLE)
    out = tmp_path / "imp.npz"
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--config", str(config), "--grid", "100", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "(33')" in lines[0] and "knee_flexion" in lines[0] and "To relax" in lines[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_unknown_solver_and_bad_config_key_exit_2(tmp_path, script):
    from exopin.errors import ConfigError, SolverError

    with pytest.raises(SolverError, match="installed SDP solvers"):
        script.main(["--solver", "NOPE", "--out", str(tmp_path / "x.npz")])
    config = tmp_path / "c.toml"
    config.write_text("[impedance]\nstiffness = 3\n")
    with pytest.raises(ConfigError, match="impedance.stiffness"):
        script.main(["--config", str(config), "--out", str(tmp_path / "x.npz")])
    assert not (tmp_path / "x.npz").exists()
