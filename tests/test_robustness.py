"""Monte Carlo studies: sampling, statistics, determinism across backends, resume, divergence."""

import filecmp
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from exopin.errors import ConfigError, ExopinError
from exopin.io.config import load_config
from exopin.scenario import build_robot, build_world
from exopin.simulation.metrics import METRIC_KEYS
from exopin.studies import (
    InlineBackend,
    PoolBackend,
    RunResult,
    ScenarioDistribution,
    Study,
    describe,
    draw_sample,
    draw_samples,
    paired,
    proportion,
    run_study,
    samples_csv,
    summarise_study,
    verdicts,
    write_outputs,
)
from exopin.studies.montecarlo import StudyResult

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


@pytest.fixture(scope="module")
def base():
    return load_config(None, {"scenario.duration": 0.5})


def tiny(base, **kw):
    """The lead's tiny study: 2 samples, 2 controllers, 0.5 s runs (one trajectory)."""
    args = {"samples": 2, "seed": 7, "trajectories": ("natural",)} | kw
    return Study(base, ("imp-asmc", "ctc"), **args)


# --- sampling -------------------------------------------------------------------------------


def test_sample_i_does_not_depend_on_n_and_streams_differ(base):
    few = draw_samples(base, JOINTS, 3, 2)
    many = draw_samples(base, JOINTS, 3, 9)
    assert [s.overrides for s in few] == [s.overrides for s in many[:2]]
    assert draw_sample(base, JOINTS, 3, 5).overrides == many[5].overrides
    seeds = {
        stream: {s.scenario_seed for s in draw_samples(base, JOINTS, 3, 20, stream)}
        for stream in ("study", "train", "test")
    }
    assert not seeds["study"] & seeds["train"] and not seeds["train"] & seeds["test"]
    assert draw_samples(base, JOINTS, 4, 2)[0].overrides != few[0].overrides


def test_sample_distributions(base):
    """The draws follow the stated laws (KS tests) and keep B_h/K_h; a sample builds a world."""
    dist = ScenarioDistribution()
    samples = draw_samples(base, JOINTS, 11, 400)
    lag = np.array([s.overrides["patient.lag_fraction"] for s in samples])
    k_h = np.array([s.overrides["patient.stiffness"] for s in samples])
    b_h = np.array([s.overrides["patient.damping"] for s in samples])
    amp = np.array([s.overrides["patient.amplitude_scale"] for s in samples])
    bound = np.array([s.overrides["disturbance.amplitude"] for s in samples])
    k0, b0 = np.array([150.0, 150.0, 80.0]), np.array([5.0, 5.0, 3.0])
    a0, d0 = np.array([0.9, 0.9, 0.8]), np.array([3.0, 5.0, 3.0])
    lo, hi = dist.lag_fraction
    # KS p > 1e-3: a right law fails this one time in 1000 (these draws are seeded: measured
    # p = 0.16, 0.98 and 0.68); a wrong one, e.g. K_h uniform instead of log-uniform, gives
    # p = 2e-33 on these 1200 draws
    assert stats.kstest(lag, stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3
    log_factor = np.log(k_h / k0).ravel()
    lo, hi = np.log(dist.stiffness_scale)
    assert stats.kstest(log_factor, stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3
    # one factor for K_h and B_h: measured 2.5e-16 relative (a ratio each side, ~1 ulp)
    np.testing.assert_allclose(b_h / b0, k_h / k0, rtol=1e-12)
    lo, hi = dist.amplitude_scale
    assert stats.kstest((amp / a0).ravel(), stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3
    # the stated range itself (measured 0.501 to 1.498)
    assert np.all((bound / d0 >= 0.5) & (bound / d0 <= 1.5))

    config = samples[0].apply(base)
    assert base["patient"]["stiffness"] != config["patient"]["stiffness"]  # base untouched
    world = build_world(config, build_robot(config))
    np.testing.assert_array_equal(world.patient.K_h, samples[0].overrides["patient.stiffness"])


def test_bad_distribution_is_a_config_error():
    with pytest.raises(ConfigError, match="low <= high"):
        ScenarioDistribution(lag_fraction=(0.1, 0.0))


# --- statistics -----------------------------------------------------------------------------


def test_describe_closed_forms_and_nan_rows():
    values = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0], [np.nan, np.nan]])
    d = describe(values)
    # default rtol 1e-7 here: small exact arithmetic, measured ≤ 4.4e-16 off
    np.testing.assert_allclose(d["mean"], [2.5, 25.0])
    np.testing.assert_allclose(d["std"], [math.sqrt(5 / 3), 10 * math.sqrt(5 / 3)])
    np.testing.assert_allclose(d["p95"], [3.85, 38.5])  # linear: 3 + 0.85 (4 − 3)
    np.testing.assert_allclose(d["worst"], [4.0, 40.0])


def test_paired_interval_is_the_t_interval_and_detects_a_shift():
    rng = np.random.default_rng(0)
    b = rng.uniform(1.0, 2.0, 30)
    d = 0.1 + rng.normal(0.0, 0.05, 30)
    p = paired(b + d, b)
    half = stats.t.ppf(0.975, 29) * d.std(ddof=1) / math.sqrt(30)
    # the same sums of 30 differences of order 0.1 (ulp 1.4e-17): measured 0, 7e-17 and 0;
    # abs 1e-14 and 1e-12 (for t.ppf) are rounding slack
    assert p.n == 30 and p.mean_difference == pytest.approx(d.mean(), abs=1e-14)
    assert p.median_difference == pytest.approx(np.median(d), abs=1e-14)
    assert (p.ci_low, p.ci_high) == pytest.approx((d.mean() - half, d.mean() + half), abs=1e-12)
    # a shift of 2 standard deviations in all 30 pairs: measured p = 1.9e-9 (the exact
    # Wilcoxon minimum for n = 30, all signs alike)
    assert p.direction() == "higher" and p.wilcoxon_p < 1e-4
    assert paired(b, b + d).direction() == "lower"
    flat = paired(b + rng.normal(0.0, 0.05, 30), b)
    # no shift: measured p = 0.40; 0.01 is where "tie" stops being a fair reading
    assert flat.direction() == "tie" and flat.wilcoxon_p > 0.01
    with_nan = paired(np.r_[b + d, np.nan], np.r_[b, 1.0])
    # the NaN pair dropped: the same 30 pairs, measured equal (approx's default rel 1e-6)
    assert with_nan.n == 30 and with_nan.mean_difference == pytest.approx(p.mean_difference)


def test_proportion_clopper_pearson_closed_form():
    p = proportion(0, 100)
    assert p["fraction"] == 0 and p["ci_low"] == 0
    # k = 0: 1 − (α/2)^(1/n); scipy's beta quantile against the closed form, measured 3.9e-13
    # relative
    assert p["ci_high"] == pytest.approx(1 - 0.025 ** (1 / 100), rel=1e-9)


def _fake(controller, sample, error, tau_e, diverged=False):
    metrics = {k: [1.0, 1.0, 1.0] for k in METRIC_KEYS}
    metrics["saturation_fraction"] = [0.0, 0.0, 0.0]
    metrics["rms_error_steady_deg"] = [error] * 3
    metrics["interaction_rms_nm"] = [tau_e] * 3
    if diverged:
        metrics = {k: [math.nan] * 3 for k in METRIC_KEYS}
    return RunResult(sample, "natural", controller, diverged, 0.2 if diverged else None, metrics)


def _fake_study(base, errors, diverged_sample=None):
    controllers = tuple(errors)
    study = Study(base, controllers, samples=20, trajectories=("natural",))
    results = []
    for i in range(20):
        for name, (error, tau_e) in errors.items():
            noise = 0.01 * math.sin(7.0 * i + len(name))
            dead = name == "imp-asmc" and i == diverged_sample
            results.append(_fake(name, i, error + noise, tau_e + noise, dead))
    return StudyResult(study, JOINTS, draw_samples(base, JOINTS, 0, 20), results, {})


def test_verdicts_follow_the_intervals(base):
    good = {"imp-asmc": (0.2, 3.0), "imp-smc": (0.4, 3.1), "asmc": (0.15, 5.0)}
    lines = {v.claim: v for v in verdicts(summarise_study(_fake_study(base, good)))}
    tracking = next(v for c, v in lines.items() if "lowest tracking" in c)
    assert tracking.holds is True
    assert next(v for c, v in lines.items() if "IMP-ASMC vs ASMC" in c).holds is True
    bad = {"imp-asmc": (0.5, 3.0), "imp-smc": (0.4, 3.1), "asmc": (0.15, 5.0)}
    summary = summarise_study(_fake_study(base, bad, diverged_sample=3))
    lines = {v.claim: v for v in verdicts(summary)}
    assert next(v for c, v in lines.items() if "lowest tracking" in c).holds is False
    robust = next(v for c, v in lines.items() if "never diverges" in c)
    assert robust.holds is False and "diverged 0.05 of 20" in robust.detail
    assert summary["statistics"]["natural"]["imp-asmc"]["diverged"]["fraction"] == 0.05
    assert summary["paired"]["natural"]["imp-asmc vs imp-smc"]["rms_error_steady_deg"][0]["n"] == 19


# --- running: determinism, resume, divergence -----------------------------------------------


def test_same_results_inline_pool_and_dask(base, tmp_path):
    """Per-sample results depend only on the sample: 1 worker, 2 workers, a Dask LocalCluster."""
    from distributed import LocalCluster

    from exopin.studies import DaskBackend

    study = tiny(base)
    one = run_study(study, tmp_path / "one")
    with PoolBackend(2) as pool:
        two = run_study(study, tmp_path / "two", backend=pool)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with DaskBackend(cluster.scheduler_address) as dask:
            assert dask.workers == 2
            on_dask = run_study(study, tmp_path / "dask", backend=dask)
    reference = samples_csv(one)
    assert samples_csv(two) == reference and samples_csv(on_dask) == reference
    assert len(reference.splitlines()) == 1 + 2 * 2 * 3  # header + samples × controllers × joints
    for result in (two, on_dask):
        for a, b in zip(one.results, result.results, strict=True):
            assert a.metrics == b.metrics and a.run_id == b.run_id


class _Interrupted(Exception):
    pass


class _StopAfter(InlineBackend):
    """An inline backend interrupted after ``k`` items (as by Ctrl-C).

    With ``batch=1`` an item is a run; with a larger batch, a batch of runs.
    """

    def __init__(self, k):
        self.k = k

    def map_unordered(self, fn, items):
        for i, pair in enumerate(super().map_unordered(fn, items)):
            if i == self.k:
                raise _Interrupted
            yield pair


def test_interrupted_study_resumes_and_other_study_is_refused(base, tmp_path):
    study = tiny(base)
    with pytest.raises(_Interrupted):
        run_study(study, tmp_path, backend=_StopAfter(3), batch=1)
    journal = tmp_path / "runs.jsonl"
    # 1 + 3: the journal's first line records the study's inputs (issue 19), then one per run.
    assert len(journal.read_text().splitlines()) == 1 + 3
    with journal.open("a") as f:
        f.write('{"run": "00001/natural/ct')  # a line cut short by the interruption
    resumed = run_study(study, tmp_path)
    assert resumed.timing["runs"] == 1 and resumed.timing["total_runs"] == 4
    fresh = run_study(study, tmp_path / "fresh")
    assert samples_csv(resumed) == samples_csv(fresh)
    again = run_study(study, tmp_path)
    assert again.timing["runs"] == 0

    extended = run_study(tiny(base, samples=3), tmp_path)  # more samples: only the new ones run
    assert extended.timing["runs"] == 2
    # The refusal now names what changed (issue 19) instead of "holds another study".
    with pytest.raises(ConfigError, match=r"made with other inputs \(the seed 7 → 8\)"):
        run_study(tiny(base, seed=8), tmp_path)
    other = load_config(None, {"scenario.duration": 0.5, "scenario.uncertainty": 0.1})
    with pytest.raises(ConfigError, match="scenario.uncertainty 0.2 → 0.1"):
        run_study(tiny(other), tmp_path)


def test_a_study_interrupted_between_batches_keeps_each_finished_batchs_runs(base, tmp_path):
    study = tiny(base, samples=4)  # 4 samples × 2 controllers: batches of 2 of one controller
    with pytest.raises(_Interrupted):
        run_study(study, tmp_path, backend=_StopAfter(1), batch=2)
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 2  # the inputs, then the two runs of the one finished batch
    resumed = run_study(study, tmp_path, batch=2)
    fresh = run_study(study, tmp_path / "fresh", batch=3)
    assert samples_csv(resumed) == samples_csv(fresh)


def test_divergence_is_a_result(base, tmp_path):
    config = load_config(None, {"scenario.duration": 0.3, "scenario.divergence_limit_rad": 0.05})
    result = run_study(tiny(config, samples=1), tmp_path)
    assert all(r.diverged and r.diverged_at == 0.0 for r in result.results)
    assert all(math.isnan(v) for r in result.results for v in r.metrics["rms_error_deg"])
    write_outputs(result, tmp_path, plots=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    entry = summary["statistics"]["natural"]["imp-asmc"]
    assert (
        entry["diverged"]["fraction"] == 1.0
        and entry["metrics"]["rms_error_deg"]["mean"] == [None] * 3
    )
    assert (tmp_path / "box_natural.png").stat().st_size > 0


def test_safety_stop_is_recorded(base, tmp_path):
    overrides = {"scenario.duration": 0.3, "safety.interaction_limit": 0.01}
    config = load_config(None, overrides | {"safety.interaction_time": 0.005})
    result = run_study(tiny(config, samples=1), tmp_path)
    # stopped inside the 0.3 s run, after its start
    assert all(r.stop == "interaction" and 0.0 < r.stopped_at < 0.3 for r in result.results)
    summary = summarise_study(result)
    entry = summary["statistics"]["natural"]["ctc"]
    assert entry["stopped"]["fraction"] == 1.0 and entry["stop_kinds"] == {"interaction": 1}
    assert ",interaction," in samples_csv(result)
    resumed = run_study(tiny(config, samples=1), tmp_path)  # read back from the journal
    assert [r.stopped_at for r in resumed.results] == [r.stopped_at for r in result.results]


# --- command line ---------------------------------------------------------------------------


def run_script(*args, cwd):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "robustness.py"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _script_main():
    from exopin.cli.cmd_robustness import main  # what scripts/robustness.py runs

    return main


def test_bad_input_one_line_exit_2_nothing_written(tmp_path):
    out = tmp_path / "out"
    result = run_script("--controller", "pid", "--out", str(out), "--no-plots", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "unknown controller 'pid'" in last
    assert "Traceback" not in result.stderr and not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--samples", "0"], "--samples must be at least 1"),
        (["--duration", "-1"], r"scenario\.duration = -1\.0 must be positive"),
        (["--workers", "0"], "--workers must be at least 1"),
        (["--trajectory", "nowhere.csv"], "nowhere.csv"),
    ],
)
def test_bad_input_is_an_exopin_error_before_anything_is_written(tmp_path, args, message):
    out = tmp_path / "out"
    with pytest.raises(ExopinError, match=message):
        _script_main()([*args, "--out", str(out), "--no-plots"])
    assert not out.exists()


def test_script_writes_table_summary_and_resumes(tmp_path):
    args = ["--controller", "ctc", "--samples", "1", "--duration", "0.3", "--workers", "1"]
    args += ["--trajectory", "natural", "--out", str(tmp_path / "out"), "--no-plots"]
    first = run_script(*args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    for name in ("samples.csv", "summary.json", "table.md", "runs.jsonl", "study.json"):
        assert (tmp_path / "out" / name).is_file()
    copy = tmp_path / "first.csv"
    copy.write_bytes((tmp_path / "out" / "samples.csv").read_bytes())
    second = run_script(*args, cwd=tmp_path)
    assert second.returncode == 0 and "0 runs now (1 from the journal)" in second.stdout
    assert filecmp.cmp(copy, tmp_path / "out" / "samples.csv", shallow=False)
