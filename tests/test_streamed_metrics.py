"""A study's runs keep their measures, not their logs: the same measures, bit for bit.

:class:`exopin.simulation.metrics.MetricsAccumulator` computes :func:`compute_metrics` from a run
fed block by block; ``run_batch(..., logs=False)`` (what a study's worker calls) keeps one block of
logs and feeds it as it fills. These tests check the accumulator against the measures' plain
definitions (means over the whole run, with the steady window and the torque's total variation
crossing block boundaries), a streamed batch against the full logs of the same runs (stopped,
saturating and diverging members included), and that the memory of a streamed batch does not grow
with the duration as the full logs do.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from exopin.errors import SimulationDiverged
from exopin.io.config import load_config
from exopin.scenario import CONTROLLER_NAMES
from exopin.simulation.comparison import assemble_run
from exopin.simulation.loop import run_batch
from exopin.simulation.metrics import (
    METRIC_KEYS,
    METRICS_BLOCK,
    MetricsAccumulator,
    RunMetrics,
    compute_metrics,
)
from exopin.studies.montecarlo import run_specs
from exopin.studies.runs import evaluate_batch
from exopin.studies.sampling import draw_samples

#: 2.5 s at 1 kHz: two whole blocks and a part; the steady window (t ≥ 1.1 s) starts in the
#: second block and runs across the boundary into the third.
DURATION = 2.5


def _plain_measures(t, period, limit, q, q_r, q_d, qd, tau, tau_cmd, tau_e, z2):
    """The definitions of docs/method/metrics.md#measures, over the whole arrays at once."""
    steady = t >= period
    err, err_d = np.degrees(q - q_r), np.degrees(q - q_d)

    def rms(x):
        return np.sqrt(np.mean(np.square(x), axis=0))

    return {
        "rms_error_deg": rms(err),
        "max_abs_error_deg": np.max(np.abs(err), axis=0),
        "rms_error_steady_deg": rms(err[steady]),
        "mean_abs_error_steady_deg": np.mean(np.abs(err[steady]), axis=0),
        "rms_error_desired_deg": rms(err_d[steady]),
        "mean_abs_error_desired_deg": np.mean(np.abs(err_d[steady]), axis=0),
        "interaction_rms_nm": rms(tau_e[steady]),
        "interaction_peak_nm": np.max(np.abs(tau_e), axis=0),
        "torque_rms_nm": rms(tau[steady]),
        "torque_peak_nm": np.max(np.abs(tau), axis=0),
        "saturation_fraction": np.mean(np.abs(tau_cmd) >= limit, axis=0),
        "chattering": np.mean(np.abs(np.diff(tau[steady], axis=0)), axis=0) / (t[1] - t[0]),
        "observer_rms_velocity_error": rms(z2[steady] - qd[steady]),
    }


def _signals(ticks, joints, seed=0):
    rng = np.random.default_rng(seed)
    names = ("q", "q_r", "q_d", "qd", "tau", "tau_cmd", "tau_e", "z2")
    signals = {name: rng.standard_normal((ticks, joints)) for name in names}
    signals["tau"] *= 30.0  # some of the commands reach the limits below
    signals["tau_cmd"] = signals["tau"] * 1.2
    return signals


@pytest.mark.parametrize("joints", [1, 2, 3, 6])
def test_the_measures_fed_block_by_block_are_their_definitions(joints):
    ticks, dt, period = 3000, 0.001, 1.1  # three blocks; the steady window crosses a boundary
    t = np.arange(ticks) * dt
    limit = np.full(joints, 40.0)
    signals = _signals(ticks, joints)
    expected = _plain_measures(t, period, limit, **signals)
    accumulator = MetricsAccumulator(t, period, limit)
    accumulator.add(0, **signals)
    got = accumulator.result()
    assert list(got) == list(METRIC_KEYS)
    for key in METRIC_KEYS:
        if joints > 1:  # NumPy adds the rows of an (m, n) array in order: the same sums exactly
            assert got[key] == [float(x) for x in expected[key]], key
        else:  # a (K, 1) column is summed pairwise: equal to rounding
            np.testing.assert_allclose(got[key], expected[key], rtol=1e-12, err_msg=key)
    assert 0.0 < got["saturation_fraction"][0] < 1.0  # the limits are really reached sometimes


def test_a_run_fed_as_it_goes_equals_the_run_fed_whole():
    ticks, period = 2 * METRICS_BLOCK + 300, 1.5
    t = np.arange(ticks) * 0.001
    signals = _signals(ticks, 3, seed=4)
    whole = MetricsAccumulator(t, period, np.full(3, 40.0))
    whole.add(0, **signals)
    pieces = MetricsAccumulator(t, period, np.full(3, 40.0))
    for k0 in range(0, ticks, METRICS_BLOCK):
        pieces.add(k0, **{key: a[k0 : k0 + METRICS_BLOCK] for key, a in signals.items()})
    assert pieces.result() == whole.result()


def test_a_run_shorter_than_a_cycle_is_measured_over_all_of_it():
    t = np.arange(500) * 0.001
    signals = _signals(500, 3, seed=2)
    accumulator = MetricsAccumulator(t, 1.1, np.full(3, 40.0))
    accumulator.add(0, **signals)
    expected = _plain_measures(t, -1.0, np.full(3, 40.0), **signals)  # steady = every tick
    assert accumulator.result()["chattering"] == [float(x) for x in expected["chattering"]]


def test_the_accumulator_refuses_ticks_out_of_order_or_not_on_block_boundaries():
    ticks = 2 * METRICS_BLOCK + 10
    t = np.arange(ticks) * 0.001
    signals = _signals(ticks, 3)
    accumulator = MetricsAccumulator(t, 1.1, np.full(3, 40.0))

    def part(k0, k1):
        return {key: a[k0:k1] for key, a in signals.items()}

    with pytest.raises(ValueError, match="in order"):
        accumulator.add(METRICS_BLOCK, **part(METRICS_BLOCK, 2 * METRICS_BLOCK))  # skips a block
    with pytest.raises(ValueError, match="multiples"):
        accumulator.add(0, **part(0, 100))  # ends inside a block, not at the end of the run
    accumulator.add(0, **part(0, METRICS_BLOCK))
    with pytest.raises(ValueError, match="were fed"):
        accumulator.result()


def test_a_grid_whose_steady_ticks_are_not_its_last_is_refused():
    # the steady window is read as the slice of a block from its first steady tick on
    t = np.arange(2000)[::-1] * 0.001  # decreasing: t ≥ T holds for the first ticks
    with pytest.raises(ValueError, match="must increase"):
        MetricsAccumulator(t, 1.1, np.full(3, 40.0))


def _config(**overrides):
    return load_config(None, {"scenario.duration": DURATION, **overrides})


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_a_streamed_batch_gives_the_measures_of_the_full_logs(name):
    configs = [_config(**{"scenario.seed": seed}) for seed in (1, 2)]
    members = [assemble_run(c, name) for c in configs]
    full = run_batch([w for w, _ in members], [c for _, c in members])
    members = [assemble_run(c, name) for c in configs]
    streamed = run_batch([w for w, _ in members], [c for _, c in members], logs=False)
    for log, kept in zip(full, streamed, strict=True):
        assert isinstance(kept, RunMetrics) and not hasattr(kept, "tau")
        assert kept.metrics == compute_metrics(log)
        assert kept.events == log.events and kept.controller == log.controller
    assert streamed[0].metrics != streamed[1].metrics  # two different runs


def test_stopped_saturating_and_diverging_members_are_measured_as_with_full_logs():
    configs = [
        _config(**{"safety.interaction_limit": 0.5}),  # stopped by the supervisor
        _config(**{"controllers.asmc.Gamma": 50.0}),  # saturates
        _config(**{"scenario.divergence_limit_rad": 0.46}),  # diverges at about 0.1 s
        _config(),
    ]
    members = [assemble_run(c, "imp-asmc") for c in configs]
    full = run_batch([w for w, _ in members], [c for _, c in members])
    members = [assemble_run(c, "imp-asmc") for c in configs]
    streamed = run_batch([w for w, _ in members], [c for _, c in members], logs=False)
    assert isinstance(full[2], SimulationDiverged) and isinstance(streamed[2], SimulationDiverged)
    assert str(streamed[2]) == str(full[2])
    for b in (0, 1, 3):
        assert streamed[b].metrics == compute_metrics(full[b]), b
        assert streamed[b].events == full[b].events, b
    assert streamed[0].events and streamed[0].events[0]["stop"]
    assert streamed[1].metrics["saturation_fraction"] != [0.0, 0.0, 0.0]


def test_a_studys_worker_keeps_the_measures_of_the_run_alone():
    config = _config(**{"scenario.duration": 1.2})
    samples = draw_samples(config, ("hip_abduction", "hip_flexion", "knee_flexion"), 0, 2)
    specs = run_specs(config, samples, ["asmc"], ["natural"])
    results = evaluate_batch(specs)
    for spec, result in zip(specs, results, strict=True):
        world, controller = assemble_run(spec.config, "asmc")
        alone = run_batch([world], [controller])[0]
        assert result.to_json()["metrics"] == compute_metrics(alone)


def _peak(duration, logs):
    members = [assemble_run(_config(**{"scenario.duration": duration, "scenario.seed": s}),
                            "asmc") for s in (1, 2)]  # fmt: skip
    tracemalloc.start()
    run_batch([w for w, _ in members], [c for _, c in members], logs=logs)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_the_logs_of_a_streamed_batch_do_not_grow_with_the_duration():
    full = _peak(4.0, True) - _peak(2.0, True)
    streamed = _peak(4.0, False) - _peak(2.0, False)
    # per simulated second, the full logs hold about 20 values per tick and joint; a streamed
    # batch only the stacked copy of its inputs, about 6
    assert full > 0 and streamed < 0.5 * full, (full, streamed)


def test_a_studys_memory_check_counts_runs_that_keep_only_their_measures(monkeypatch):
    from exopin.errors import ConfigError
    from exopin.simulation.resources import GIB, MEMORY_ENV, run_size
    from exopin.studies import Study, run_study

    config = _config(**{"scenario.duration": 0.3})
    full, streamed = (run_size(config, 3, streamed=s).memory_bytes for s in (False, True))
    assert streamed < 0.75 * full
    study = Study(config, ("asmc",), samples=1, seed=0, trajectories=("natural",))
    # a bound between the two estimates: a study is run, since its runs keep no log ...
    monkeypatch.setenv(MEMORY_ENV, f"{(streamed + full) / 2 / GIB:.9f}")
    assert len(run_study(study).results) == 1
    # ... and refused once even its runs' inputs do not fit
    monkeypatch.setenv(MEMORY_ENV, f"{streamed / 2 / GIB:.9f}")
    with pytest.raises(ConfigError, match=MEMORY_ENV):
        run_study(study)
