"""The closed loop: closed forms and invariants of whole runs (short horizons)."""

import copy

import numpy as np
import pytest

from exopin.errors import SimulationDiverged
from exopin.io.config import load_config
from exopin.scenario import build_world, make_controller
from exopin.simulation.loop import run
from exopin.simulation.metrics import METRIC_KEYS, compute_metrics


def ideal_config(duration=2.2, dt=1e-3):
    """No uncertainty, disturbance, noise or patient; true-state feedback; θ(0) = θ_d(0)."""
    return load_config(
        overrides={
            "scenario.duration": duration,
            "scenario.control_dt": dt,
            "scenario.uncertainty": 0.0,
            "scenario.initial_offset_deg": 0.0,
            "scenario.ideal_sensing": True,
            "patient.model": "passive",
            "disturbance.amplitude": 0.0,
            "noise.encoder_std_deg": 0.0,
            "noise.encoder_counts": 0,
            "noise.cuff_std": 0.0,
        }
    )


def _ctc_error(dt):
    config = ideal_config(dt=dt)
    world = build_world(config)
    log = run(world, make_controller("ctc", world.robot, config))
    return np.max(np.abs(log.q - log.q_d))


def test_ctc_on_the_exact_model_tracks_with_an_error_of_order_dt():
    """Zero-order hold costs O(dt): halving the control period halves the tracking error."""
    coarse, fine = _ctc_error(2e-3), _ctc_error(1e-3)
    print(
        f"CTC, exact model: max |θ − θ_d| = {np.degrees(coarse):.2e} deg at 2 ms, "
        f"{np.degrees(fine):.2e} deg at 1 ms"
    )
    assert np.degrees(fine) < 0.05  # the stated tolerance at 1 kHz; measured 0.013°
    # O(dt): ideal ratio 2 for dt halved, measured 1.96; O(dt²) would give 4, O(1) 1.
    assert 1.5 < coarse / fine < 2.8


def test_same_seed_same_result_bit_for_bit():
    config = load_config(overrides={"scenario.duration": 0.6})
    logs = []
    for _ in range(2):
        world = build_world(config)
        logs.append(run(world, make_controller("smc", world.robot, config)))
    for key in ("q", "qd", "tau", "tau_e", "z2"):
        assert np.array_equal(getattr(logs[0], key), getattr(logs[1], key)), key
    other = copy.deepcopy(config)
    other["scenario"]["seed"] = 2
    world = build_world(other)
    changed = run(world, make_controller("smc", world.robot, other))
    assert not np.array_equal(changed.q, logs[0].q)


def test_common_random_numbers_one_config_builds_the_same_world_twice():
    """Every controller of a comparison sees the same plant, disturbance and noise: each
    controller's world is built anew from the one config, and comes out the same."""
    config = load_config(overrides={"scenario.duration": 0.3})
    a, b = build_world(config), build_world(config)
    assert np.array_equal(a.tau_d, b.tau_d)
    assert np.array_equal(a.encoder_noise, b.encoder_noise)
    assert np.array_equal(a.cuff_noise, b.cuff_noise)
    for i in range(1, a.true_model.njoints):
        assert a.true_model.inertias[i] == b.true_model.inertias[i]


def test_divergence_names_controller_and_time():
    config = load_config(overrides={"scenario.duration": 3.0, "scenario.divergence_limit_rad": 0.3})
    config["controllers"]["ctc"] = {"Kp": 1.0, "Kv": 0.1}
    world = build_world(config)
    with pytest.raises(SimulationDiverged, match=r"'ctc' diverged at t = \d"):
        run(world, make_controller("ctc", world.robot, config))


def test_metrics_of_a_short_run_are_consistent():
    config = load_config(overrides={"scenario.duration": 2.5})
    world = build_world(config)
    log = run(world, make_controller("asmc", world.robot, config))
    m = compute_metrics(log)
    assert set(m) == set(METRIC_KEYS)
    for key in METRIC_KEYS:
        assert len(m[key]) == 3 and all(np.isfinite(m[key]))
    # RMS never exceeds the peak; the steady window is part of the whole run. The 1e-12 is
    # rounding slack for the case of equality (values of order 1 to 10, ~100 ulp).
    for j in range(3):
        assert m["rms_error_deg"][j] <= m["max_abs_error_deg"][j] + 1e-12
        assert m["rms_error_steady_deg"][j] <= m["max_abs_error_deg"][j] + 1e-12
        assert m["interaction_rms_nm"][j] <= m["interaction_peak_nm"][j] + 1e-12
    # a pure controller tracks θ_d: both error measures agree (θ_r = θ_d: measured identical;
    # the default rtol 1e-7 only allows for rounding, the values differ by 0.03° to 0.5°)
    np.testing.assert_allclose(m["rms_error_steady_deg"], m["rms_error_desired_deg"])
