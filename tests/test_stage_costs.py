"""The benchmark's split of a tick (``stage_costs``) times the loop without changing it.

``exopin benchmark`` says where a tick's time goes by wrapping each stage of one batch in a timer.
Those figures only mean something if the wrapped batch is the batch every study runs (the same
results, bit for bit) and if every stage is timed at every tick, once.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.simulation.loop import run_batch
from exopin.simulation.metrics import METRICS_BLOCK
from exopin.studies.performance import (
    STAGES,
    default_config,
    sampled_worlds,
    stage_costs,
    timed_batch,
)


def _config(duration: float) -> dict:
    config = default_config()
    return {**config, "scenario": {**config["scenario"], "duration": duration}}


@pytest.fixture(scope="module")
def imp_asmc():
    return sampled_worlds(_config(0.3), 3, "imp-asmc")


@pytest.mark.parametrize("logs", [True, False])
def test_a_timed_batch_gives_the_results_of_the_batch_bit_for_bit(imp_asmc, logs):
    worlds, controllers = imp_asmc
    plain = run_batch(worlds, controllers, logs=logs)
    *_, timed = timed_batch(worlds, controllers, logs=logs)
    assert len(timed) == len(plain) == 3
    for a, b in zip(plain, timed, strict=True):
        if logs:
            for signal in ("q", "qd", "tau", "tau_cmd", "tau_e", "q_r", "z1", "z2", "z3"):
                np.testing.assert_array_equal(getattr(a, signal), getattr(b, signal))
        else:
            assert a.metrics == b.metrics


@pytest.mark.parametrize("logs", [True, False])
def test_every_stage_is_timed_once_a_tick(imp_asmc, logs):
    worlds, controllers = imp_asmc
    ticks = len(worlds[0].t)
    _, seconds, calls, _ = timed_batch(worlds, controllers, logs=logs)
    substeps = worlds[0].substeps
    assert calls["aba"] == 4 * substeps * ticks  # RK4: four stages a step
    for stage in ("plant", "controller", "law", "observer", "patient", "supervisor"):
        assert calls[stage] == ticks, stage
    # a study's measures are fed once a block, and the run's last (partial) block
    assert calls["measures"] == (0 if logs else math.ceil(ticks / METRICS_BLOCK))
    assert all(value >= 0.0 for value in seconds.values())
    assert seconds["aba"] < seconds["plant"]  # the ABA calls are inside the plant's step
    assert seconds["law"] < seconds["controller"]  # the law is inside the impedance loop


def test_a_controller_without_impedance_is_all_law():
    split = stage_costs(_config(0.2), 2, name="asmc", repeats=1)
    us = split["stages_us"]
    assert us["impedance"] == 0.0 and us["law"] > 0.0
    assert split["calls"]["law"] == 0  # no inner law: the controller's step is the law
    assert split["calls"]["controller"] == split["ticks"]
    assert set(us) == set(STAGES)
    assert all(value >= 0.0 for key, value in us.items() if key != "loop")
