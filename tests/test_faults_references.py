"""Fault injection: implausible gait references are refused or warned with the number, and blamed.

Each case runs ``scripts/simulate.py`` on a tiny run (0.3 s, CTC, no plots) with a hand-made gait
file; the bad-input contract is :func:`faults.assert_refused`'s. A warning must be one
``warning:`` line and the run must go on (exit 0).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from faults import assert_refused, run_script, snapshot

from exopin.errors import SimulationDiverged, TrajectoryError
from exopin.io.config import load_config
from exopin.reference import available_references
from exopin.reference.checks import ReferenceWarning, check_table
from exopin.reference.files import parse_csv
from exopin.reference.normative import schwartz_table
from exopin.scenario import build_world, make_controller
from exopin.simulation.loop import run

TINY = ("--duration", "0.3", "--controller", "ctc", "--no-plots")
JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


def gait_csv(path, percent=None, scale=1.0, knee_offset=0.0, phase_scale=1.0):
    """A gait CSV of the natural gait (Schwartz, Free speed) with one fault injected."""
    table = schwartz_table("Free")
    rows = np.column_stack([table.column(j) for j in JOINTS]) * scale
    rows[:, 2] += knee_offset
    phase = table.percent * phase_scale if percent is None else percent
    keep = slice(None) if percent is None else slice(0, len(percent))
    lines = ["percent," + ",".join(JOINTS)]
    lines += [
        f"{p:.6g}," + ",".join(f"{v:.6g}" for v in r)
        for p, r in zip(phase, rows[keep], strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def simulate(tmp_path, trajectory, *extra):
    out = tmp_path / "out"
    result = run_script(
        "simulate.py", "--trajectory", trajectory, *TINY, "--out", out, *extra, cwd=tmp_path
    )
    return result, out


def warning_lines(result):
    return [line for line in result.stderr.splitlines() if line.startswith("warning: ")]


def test_a_clean_file_runs_without_a_reference_warning(tmp_path):
    result, out = simulate(tmp_path, gait_csv(tmp_path / "gait.csv"))
    assert result.returncode == 0, result.stderr[-2000:]
    assert not [w for w in warning_lines(result) if "gait.csv" in w], result.stderr


def test_radians_in_a_degrees_csv_are_warned_with_the_span(tmp_path):
    result, out = simulate(tmp_path, gait_csv(tmp_path / "rad.csv", scale=np.pi / 180))
    assert result.returncode == 0, result.stderr[-2000:]
    lines = [w for w in warning_lines(result) if "look like radians" in w]
    assert lines, result.stderr
    assert "knee_flexion spans only 0.9" in " ".join(lines), lines  # 55° → 0.96 "deg"
    assert "Traceback" not in result.stderr


def test_radians_in_a_mot_file_marked_in_degrees_are_warned(tmp_path):
    table = schwartz_table("Free")
    names = ["time", "hip_adduction_r", "hip_flexion_r", "knee_angle_r"]
    cols = [-table.column("hip_abduction"), table.column("hip_flexion")]
    cols.append(-table.column("knee_flexion"))
    body = [
        "\t".join(f"{v:.6g}" for v in (p / 100, *np.radians([c[i] for c in cols])))
        for i, p in enumerate(table.percent)
    ]
    text = "gait\nversion=1\ninDegrees=yes\nendheader\n" + "\t".join(names) + "\n"
    (tmp_path / "rad.mot").write_text(text + "\n".join(body) + "\n")
    result, _ = simulate(tmp_path, tmp_path / "rad.mot")
    assert result.returncode == 0, result.stderr[-2000:]
    assert any("inDegrees=no" in w for w in warning_lines(result)), result.stderr


def test_percent_written_as_a_fraction_is_refused(tmp_path):
    path = gait_csv(tmp_path / "frac.csv", phase_scale=0.01)
    result, out = simulate(tmp_path, path)
    assert_refused(result, "looks like a fraction", {out: {}})
    assert "runs from 0 to 1" in result.stderr


def test_a_table_covering_half_the_cycle_is_refused(tmp_path):
    path = gait_csv(tmp_path / "half.csv", percent=np.arange(0.0, 51.0, 2.0))
    result, out = simulate(tmp_path, path)
    assert_refused(result, "partial cycle", {out: {}})
    assert "cover 0..50 %" in result.stderr


def test_a_coarse_whole_cycle_is_not_a_partial_one():
    table = parse_csv("percent,knee_flexion\n0,5\n25,20\n50,10\n75,60\n", "coarse.csv")
    check_table(table)  # the gap 75 → 100 % is the table's own step: no refusal
    with pytest.raises(TrajectoryError, match="partial cycle"):
        check_table(parse_csv("percent,knee_flexion\n0,5\n10,20\n20,10\n30,60\n", "p.csv"))


def test_a_knee_reference_60_degrees_past_its_limit_is_refused(tmp_path):
    result, out = simulate(tmp_path, gait_csv(tmp_path / "far.csv", knee_offset=120.0))
    assert_refused(result, "past its upper limit 120.0 deg", {out: {}})
    assert "knee_flexion reaches 17" in result.stderr, result.stderr  # 60° past 120°


def test_a_reference_30_rad_past_the_limits_is_refused_not_blamed_on_the_gains(tmp_path):
    result, out = simulate(tmp_path, gait_csv(tmp_path / "rad30.csv", knee_offset=1719.0))
    assert_refused(result, "past its upper limit", {out: {}})
    assert "gains" not in result.stderr


def test_a_reference_a_little_past_its_limit_is_clipped_with_a_warning(tmp_path):
    result, out = simulate(tmp_path, gait_csv(tmp_path / "near.csv", knee_offset=75.0))
    assert result.returncode == 0, result.stderr[-2000:]
    lines = [w for w in warning_lines(result) if "past its upper limit" in w]
    assert lines and "the motion limits clip it" in lines[0], result.stderr
    assert "% of the cycle" in lines[0]


def test_a_reference_past_its_limit_without_motion_limits_is_warned(tmp_path):
    (tmp_path / "off.toml").write_text("[limits]\nenabled = false\n[safety]\nenabled = false\n")
    path = gait_csv(tmp_path / "near.csv", knee_offset=75.0)
    result, _ = simulate(tmp_path, path, "--config", tmp_path / "off.toml")
    assert result.returncode == 0, result.stderr[-2000:]
    assert any("limits.enabled = false" in w for w in warning_lines(result)), result.stderr


@pytest.mark.parametrize("name", available_references())
def test_every_shipped_reference_passes_every_check_silently(name):
    config = load_config(None, {"scenario.trajectory": name, "scenario.duration": 0.1})
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceWarning)
        build_world(config)


def _diverging_world(reference_offset: float):
    config = load_config(None, {"scenario.duration": 0.05, "safety.enabled": False})
    world = build_world(config)
    world.q_d = world.q_d + reference_offset
    world.q0 = world.q0 + 30.0  # already past ‖θ‖ < 10 rad: diverges at the first tick
    world.motion_limits = None
    return world, make_controller("ctc", world.robot, config, None)


def test_divergence_on_an_implausible_reference_blames_the_reference():
    world, controller = _diverging_world(30.0)
    with pytest.raises(SimulationDiverged, match="the reference itself is implausible") as info:
        run(world, controller)
    assert "lower the gains" not in str(info.value)
    assert "outside its range of motion" in str(info.value)


def test_divergence_on_a_plausible_reference_still_points_at_the_gains():
    world, controller = _diverging_world(0.0)
    with pytest.raises(SimulationDiverged, match="lower the gains") as info:
        run(world, controller)
    assert "reference itself" not in str(info.value)


def test_the_out_folder_of_a_refused_reference_keeps_its_previous_outputs(tmp_path):
    good, out = simulate(tmp_path, gait_csv(tmp_path / "gait.csv"))
    assert good.returncode == 0, good.stderr[-2000:]
    before = snapshot(out)
    result, _ = simulate(tmp_path, gait_csv(tmp_path / "frac.csv", phase_scale=0.01))
    assert_refused(result, "fraction", {out: before})
