"""Fault injection: resource bounds, worker counts, clean shutdown, runs shorter than a cycle.

Work too big for the memory (or the time bound) is refused before it starts, with the estimate
(:mod:`exopin.simulation.resources`); long work gets one warning; ``--workers`` below 1 is refused
and above the cores capped; SIGTERM and SIGKILL of a study leave no worker behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings

import psutil
import pytest
from faults import ROOT, assert_refused, run_script

from exopin.errors import ConfigError
from exopin.reports.verdicts import judge
from exopin.simulation.resources import (
    LongWorkWarning,
    RunSize,
    available_cores,
    cap_workers,
    check_run,
    check_work,
)

TINY = ("--duration", "0.3", "--controller", "ctc", "--no-plots")


def simulate(tmp_path, *args, env=None):
    out = tmp_path / "out"
    full = None if env is None else {**os.environ, **env}
    return run_script("simulate.py", *args, "--out", out, cwd=tmp_path, env=full), out


def config_file(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_a_huge_duration_is_refused_with_the_memory_estimate(tmp_path):
    result, out = simulate(tmp_path, "--duration", "1e7", "--controller", "ctc", "--no-plots")
    assert_refused(result, "of memory", {out: {}})
    assert "GiB" in result.stderr and "--duration" in result.stderr


def test_a_tiny_control_period_is_refused(tmp_path):
    cfg = config_file(tmp_path, "[scenario]\ncontrol_dt = 1e-9\n")
    result, out = simulate(tmp_path, *TINY, "--config", cfg)
    assert_refused(result, "control_dt", {out: {}})
    assert "of memory" in result.stderr


def test_a_huge_actuator_delay_is_refused(tmp_path):
    cfg = config_file(tmp_path, "[actuator]\ndelay_ticks = 100000000000\n")
    result, out = simulate(tmp_path, *TINY, "--config", cfg)
    assert_refused(result, "delay line", {out: {}})


def test_a_huge_substep_count_is_refused_with_the_time_estimate(tmp_path):
    cfg = config_file(tmp_path, "[scenario]\nplant_substeps = 10000000000\n")
    result, out = simulate(tmp_path, *TINY, "--config", cfg)
    assert_refused(result, "would take about", {out: {}})
    assert "plant_substeps" in result.stderr


def test_a_huge_sample_count_is_refused_before_drawing_the_samples(tmp_path):
    out = tmp_path / "study"
    start = time.perf_counter()
    result = run_script(
        "robustness.py", "--samples", "100000000", "--duration", "10", "--controller", "ctc",
        "--trajectory", "natural", "--workers", "1", "--no-plots", "--out", out, cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, "the study would take about", {out: {}})
    assert time.perf_counter() - start < 60


def test_the_memory_bound_can_be_lowered_and_a_bad_bound_is_refused(tmp_path):
    result, out = simulate(tmp_path, *TINY, env={"EXOPIN_MAX_MEMORY_GB": "0.0001"})
    assert_refused(result, "EXOPIN_MAX_MEMORY_GB=0.0001", {out: {}})
    result, out = simulate(tmp_path, *TINY, env={"EXOPIN_MAX_MEMORY_GB": "lots"})
    assert_refused(result, "EXOPIN_MAX_MEMORY_GB", {out: {}})


def test_the_time_bound_can_be_raised(monkeypatch):
    size = RunSize(steps=1e4, joints=3, substeps=1e8)
    with pytest.raises(ConfigError, match="one run would take"):
        check_run(size)
    monkeypatch.setenv("EXOPIN_MAX_HOURS", "0")
    check_run(size)  # 0 = no bound


def test_long_work_gets_one_warning_and_short_work_none():
    size = RunSize(steps=10_000, joints=3)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_work(size, 10, 2)
    assert not caught
    with pytest.warns(LongWorkWarning, match="will take about") as caught:
        check_work(size, 10_000, 2, what="the study")
    assert len(caught) == 1


@pytest.mark.parametrize("workers", ["0", "-3"])
@pytest.mark.parametrize("script", ["simulate.py", "robustness.py"])
def test_fewer_than_one_worker_is_refused(tmp_path, script, workers):
    out = tmp_path / "out"
    extra = ("--samples", "1", "--trajectory", "natural") if script == "robustness.py" else ()
    result = run_script(script, *TINY, *extra, "--workers", workers, "--out", out, cwd=tmp_path)
    assert_refused(result, f"--workers must be at least 1, got {workers}", {out: {}})


@pytest.mark.parametrize("batch", ["0", "-2"])
@pytest.mark.parametrize(
    "script", ["simulate.py", "robustness.py", "reproduce_paper.py", "tune.py"]
)
def test_a_batch_below_one_run_is_refused_before_any_work(tmp_path, script, batch):
    out = tmp_path / ("out.toml" if script == "tune.py" else "out")
    extra = {
        "robustness.py": ("--samples", "1", "--trajectory", "natural", *TINY),
        "simulate.py": TINY,
        "reproduce_paper.py": ("--duration", "3"),
        "tune.py": ("--trials", "1", "--train-samples", "1", "--test-samples", "1"),
    }[script]
    result = run_script(script, *extra, "--batch", batch, "--out", out, cwd=tmp_path)
    assert_refused(result, f"--batch must be at least 1, got {batch}", {out: {}})
    assert "runs:" not in result.stderr  # refused before any progress bar


def test_workers_are_capped_at_the_cores_and_the_work():
    from exopin.simulation.comparison import worker_pool

    cores = available_cores()
    with pytest.warns(LongWorkWarning, match="more than the"):
        assert cap_workers(1000) == cores
    assert cap_workers(1000 if cores > 1 else 1, jobs=1) == 1
    with pytest.warns(LongWorkWarning), worker_pool(1000, jobs=2) as pool:
        assert pool is None or pool._max_workers <= min(cores, 2)


def test_a_run_shorter_than_a_gait_cycle_is_refused_where_steady_metrics_are_asked(tmp_path):
    out = tmp_path / "paper"
    result = run_script(
        "reproduce_paper.py", "--duration", "0.5", "--no-plots", "--out", out, cwd=tmp_path
    )
    assert_refused(result, "not longer than one gait cycle", {out: {}})


def test_a_verdict_without_a_steady_window_is_na_not_nan():
    metrics = {"imp-asmc": {"observer_rms_velocity_error": [0.1], "saturation_fraction": [0.0],
                            "torque_peak_nm": [1.0], "rms_error_steady_deg": [0.1]}}  # fmt: skip
    lines = [v.line() for v in judge(metrics, [float("nan")])]
    observer = [line for line in lines if "observer" in line]
    assert observer and observer[0].startswith("[  n/a]"), lines
    assert "nan" not in " ".join(lines)


def _as_in_a_terminal() -> None:
    """Give the study the signal dispositions of a terminal's foreground job: SIGINT by default.

    A job started with ``&`` from a non-interactive shell (``pytest ... &``, a CI step sent to
    the background) inherits SIGINT ignored, and Python then leaves it ignored: the study would
    rightly run to its end. Ctrl-C at a terminal reaches a process whose SIGINT is not ignored,
    which is the case under test.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_study(tmp_path):
    """A study long enough to be killed mid-run: 16 single runs of 30 s, about 20 s on 2 workers
    (4 batched runs of 3 s once finished before the signal came)."""
    process = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "robustness.py"), "--samples", "16",
         "--duration", "30", "--batch", "1", "--controller", "imp-asmc", "--workers", "2",
         "--no-plots", "--trajectory", "natural", "--out", str(tmp_path / "study")],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_as_in_a_terminal,
    )  # fmt: skip
    parent = psutil.Process(process.pid)
    deadline = time.time() + 120
    workers = []
    while time.time() < deadline and process.poll() is None:
        workers = [
            p for p in parent.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())
        ]
        if len(workers) >= 2:
            break
        time.sleep(0.1)
    assert len(workers) >= 2, "the study's workers never started"
    time.sleep(1.0)  # let them pick up runs
    return process, parent.children(recursive=True)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGINT])
def test_a_killed_study_leaves_no_process_behind_and_its_pipes_close(tmp_path, sig):
    process, family = _start_study(tmp_path)
    process.send_signal(sig)
    start = time.time()
    out, err = process.communicate(timeout=20)  # returns only when every holder closed the pipes
    assert time.time() - start < 15
    _, alive = psutil.wait_procs(family, timeout=5)
    assert not alive, [p.cmdline() for p in alive]
    if sig != signal.SIGKILL:
        assert process.returncode == (143 if sig == signal.SIGTERM else 130), err[-2000:]
        assert "Traceback" not in err, err[-2000:]
