"""A comparison and its outputs: the same results and files with or without a process pool."""

import pickle
import re
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from exopin.errors import ConfigError, ExopinError, JointNotFound, SimulationDiverged
from exopin.io.config import load_config
from exopin.simulation.comparison import run_comparison, submit_comparison, write_outputs
from exopin.simulation.log import RunLog

CONTROLLERS = ["imp-asmc", "asmc", "imp-smc", "smc"]
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def config():
    return load_config(None, {"scenario.duration": 0.4})


@pytest.fixture(scope="module")
def comparison(config):
    return run_comparison(config, CONTROLLERS, workers=1)


def test_pooled_runs_equal_the_runs_in_this_process_bit_for_bit(config, comparison):
    with ProcessPoolExecutor(max_workers=2) as pool:
        pooled = submit_comparison(config, CONTROLLERS, pool=pool).result()
    assert list(pooled.logs) == CONTROLLERS
    for name in CONTROLLERS:
        a, b = comparison.logs[name], pooled.logs[name]
        for key in ("q", "qd", "tau", "tau_e", "z2", "q_r"):
            assert np.array_equal(getattr(a, key), getattr(b, key)), (name, key)
        assert comparison.metrics[name] == pooled.metrics[name]


def test_outputs_written_through_a_pool_are_the_same_files(tmp_path, comparison):
    here = write_outputs(comparison, tmp_path / "here", plots=True)
    with ProcessPoolExecutor(max_workers=2) as pool:
        pooled = write_outputs(comparison, tmp_path / "pool", plots=True, pool=pool)
    names = sorted(p.name for p in here)
    assert names == sorted(p.name for p in pooled)
    assert {"fig3_tracking.png", "fig6_interaction.png", "imp-asmc.npz"} <= set(names)
    for name in names:
        a, b = tmp_path / "here" / name, tmp_path / "pool" / name
        if name.endswith(".npz"):  # zip members carry their write time: compare the arrays
            la, lb = RunLog.load(a), RunLog.load(b)
            assert np.array_equal(la.tau, lb.tau) and la.extra.keys() == lb.extra.keys()
        else:
            assert a.read_bytes() == b.read_bytes(), name
    assert sorted(p.name for p in (tmp_path / "pool").iterdir()) == names  # no temporary left


def test_a_written_log_reads_back_exactly(tmp_path, comparison):
    from dataclasses import fields

    log = comparison.logs["imp-asmc"]
    log.save(tmp_path / "log.npz")
    back = RunLog.load(tmp_path / "log.npz")
    for f in fields(RunLog):
        a, b = getattr(log, f.name), getattr(back, f.name)
        if f.name == "extra":
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
        elif isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), f.name
        else:
            assert a == b or list(a) == list(b), f.name


def test_the_reproduction_draws_fig4_in_a_worker_as_this_process_draws_it(tmp_path):
    """Fig 4 is drawn by a worker and written by the main process: the same bytes, no temp."""
    import copy

    from exopin.io.config import PAPER_LAW_CONFIG
    from exopin.reports.figures import write_observer_start
    from exopin.studies.paper import TRAJECTORIES, reproduce

    config = load_config([PAPER_LAW_CONFIG], {"scenario.duration": 1.2})
    out = tmp_path / "paper"
    reproduce(config, out, plots=True, workers=2)
    natural = copy.deepcopy(config)
    natural["scenario"]["trajectory"] = TRAJECTORIES[0]
    here = write_observer_start(natural, tmp_path / "here.png")
    assert (out / "fig4_observer.png").read_bytes() == here.read_bytes()
    assert not [p.name for p in out.rglob(".*")]  # no temporary or staging file left
    for trajectory in TRAJECTORIES:
        assert {"imp-asmc.npz", "metrics.json", "table.md"} <= {
            p.name for p in (out / trajectory).iterdir()
        }


class RecordingPool:
    """An executor that only records what is submitted to it."""

    def __init__(self):
        self.submitted = []

    def submit(self, fn, *args):
        self.submitted.append(fn)
        raise AssertionError("a run was submitted")


def test_bad_input_fails_before_any_run_is_submitted():
    config = load_config(None, {"robot.urdf": "no/such/leg.urdf"})
    pool = RecordingPool()
    with pytest.raises(ExopinError, match="does not exist"):
        submit_comparison(config, CONTROLLERS, pool=pool)
    assert pool.submitted == []


@pytest.mark.parametrize(
    "error",
    [
        SimulationDiverged("imp-asmc", 0.627, "joint angles left the limit"),
        JointNotFound("knee", ["hip", "ankle"]),
        ConfigError("scenario.duration = -1 must be positive"),
    ],
)
def test_errors_cross_process_boundaries_intact(error):
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    assert vars(copy) == vars(error)


def test_a_run_diverging_in_a_worker_is_reported_on_one_line(tmp_path):
    cfg = tmp_path / "tight.toml"
    cfg.write_text("[scenario]\nduration = 1.0\ndivergence_limit_rad = 0.5\n")
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), "--config", str(cfg)]
        + ["--controller", "asmc,ctc", "--workers", "2", "--out", str(out), "--no-plots"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert re.fullmatch(r"error: controller '(asmc|ctc)' diverged at t = [0-9.]+ s: .*", last)
    assert "Traceback" not in result.stderr and not out.exists()
