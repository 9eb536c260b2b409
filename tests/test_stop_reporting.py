"""A safety stop is visible wherever a result is shown: metrics.json, table.md, figures, console.

The stopping scenario: a patient who pushes +80 N·m at the knee from t = 0.75 s for 0.4 s. The
cuff torque crosses the knee's 45 N·m threshold at the first tick of the push (t = 0.750 s, the
push is a step) and stays above it, so the interaction stop fires at the 100th tick above it
(interaction_time = 0.1 s at 1 kHz): t = 0.750 + 0.099 = 0.849 s, printed as 0.85 s.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exopin.io.config import load_config
from exopin.reports.figures import torque_figure, tracking_figure
from exopin.simulation.comparison import format_table, run_comparison, stop_lines, write_outputs
from exopin.simulation.metrics import compute_metrics, stop_metrics, truncated

ROOT = Path(__file__).resolve().parents[1]
PUSH = {
    "patient.resist_torque": {"knee": 80.0, "default": 0.0},
    "patient.resist_start": 0.75,
    "patient.resist_duration": 0.4,
}
STOP_S = 0.849


@pytest.fixture(scope="module")
def stopped():
    config = load_config(None, {"scenario.duration": 1.2, **PUSH})
    return run_comparison(config, ["asmc"], workers=1)


@pytest.fixture(scope="module")
def quiet():
    return run_comparison(load_config(None, {"scenario.duration": 0.3}), ["asmc"], workers=1)


def test_metrics_json_lists_the_events_and_the_metrics_before_the_stop(stopped, tmp_path):
    write_outputs(stopped, tmp_path, plots=False)
    entry = json.loads((tmp_path / "metrics.json").read_text())["controllers"]["asmc"]
    stops = [e for e in entry["events"] if e["stop"]]
    assert len(stops) == 1
    assert stops[0]["kind"] == "interaction" and stops[0]["joint"] == "knee_flexion"
    # the tick's time stamp (measured exact; 1e-12 s ≪ one 1 ms tick), and a value over the
    # 45 N·m threshold (measured 74.6 N·m)
    assert stops[0]["time"] == pytest.approx(STOP_S, abs=1e-12) and stops[0]["value"] > 45.0
    assert entry["stopped_at_s"] == pytest.approx(STOP_S, abs=1e-12)
    assert (entry["stop_kind"], entry["stop_joint"]) == ("interaction", "knee_flexion")
    # Up to the stop: the 849 ticks t = 0 … 0.848 s, the last with the controller's torque.
    log = stopped.logs["asmc"]
    before = truncated(log, 849)
    assert len(before.t) == 849 and before.t[-1] == pytest.approx(0.848)  # k·dt, measured exact
    assert entry["metrics_before_stop"] == compute_metrics(before)
    # The whole run's numbers are unchanged and, after 0.35 s of the damping mode, far worse.
    assert entry["rms_error_deg"] == stopped.metrics["asmc"]["rms_error_deg"]
    # measured 23.8° against 1.85° (12.9×): the stop's damping mode lets the knee go
    assert entry["rms_error_deg"][2] > 5.0 * entry["metrics_before_stop"]["rms_error_deg"][2]


def test_a_run_without_a_stop_reports_none(quiet):
    entry = quiet.to_json()["controllers"]["asmc"]
    assert entry["events"] == [] and entry["stopped_at_s"] is None
    assert stop_metrics(quiet.logs["asmc"])["metrics_before_stop"] is None
    assert stop_lines(quiet) == [] and "†" not in format_table(quiet)


def test_table_md_marks_the_stopped_controller_and_warns(stopped, quiet, tmp_path):
    write_outputs(stopped, tmp_path / "stopped", plots=False)
    text = (tmp_path / "stopped" / "table.md").read_text()
    assert text.count("| ASMC † |") == 13  # one row per metric table
    assert "ASMC: stopped at 0.85 s (interaction, knee_flexion)" in text
    assert "describe the supervisor's damping stop mode, not the controller" in text
    write_outputs(quiet, tmp_path / "quiet", plots=False)
    assert "†" not in (tmp_path / "quiet" / "table.md").read_text()
    table = format_table(stopped)
    assert "asmc†" in table and "stopped at 0.85 s (interaction, knee_flexion)" in table


def _stop_lines_at(fig, t):
    return [
        line
        for ax in fig.axes
        for line in ax.get_lines()
        if len(line.get_xdata()) == 2 and np.all(np.asarray(line.get_xdata()) == t)
    ]


def test_figures_draw_a_vertical_line_at_the_stop(stopped, quiet):
    import matplotlib.pyplot as plt

    log = stopped.logs["asmc"]
    fig = torque_figure(log, "torques")
    assert len(_stop_lines_at(fig, STOP_S)) == 3  # one per joint panel
    fig2 = tracking_figure({"asmc": log}, "asmc", [], "tracking")
    assert len(_stop_lines_at(fig2, STOP_S)) == 6  # angles and errors, three joints each
    fig3 = torque_figure(quiet.logs["asmc"], "torques")
    assert sum(len(ax.get_lines()) for ax in fig3.axes) == 3 * 3  # τ and the two limits only
    for f in (fig, fig2, fig3):
        plt.close(f)


def test_simulate_prints_one_line_per_stop_on_stderr(tmp_path):
    cfg = tmp_path / "push.toml"
    cfg.write_text(
        "[scenario]\nduration = 1.0\n[patient]\n"
        "resist_torque = { knee = 80.0, default = 0.0 }\n"
        "resist_start = 0.75\nresist_duration = 0.4\n"
    )
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), "--config", str(cfg)]
        + ["--controller", "asmc", "--workers", "1", "--out", str(out), "--no-plots"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert "stop: asmc, interaction at knee_flexion, 0.85 s" in lines
    assert any(line.startswith("warning: asmc's metrics after 0.85 s describe") for line in lines)
    assert "asmc†" in result.stdout
    stops = json.loads((out / "metrics.json").read_text())["controllers"]["asmc"]["events"]
    # the same stop read back from the printed file (default rel 1e-6 for the printing)
    assert [(e["kind"], e["time"]) for e in stops] == [("interaction", pytest.approx(STOP_S))]
