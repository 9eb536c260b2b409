"""The performance table is computed from the benchmark's figures: ratios, floors and verdicts."""

from __future__ import annotations

import re

from exopin.studies.performance import STAGES, TARGETS, performance_markdown


def _result(per_world_64=0.004, single_ratio=3.0, stacked=0.5):
    bare = 0.020  # s per simulated s: a 20 µs tick
    per_world = {1: 0.06, 64: per_world_64}
    return {
        "machine": {
            "environment": {"python": "3.x"},
            "cpus": 2,
            "load_average_at_start": [0.0] * 3,
            "load_average_at_end": [0.0] * 3,
        },
        "step_us": {"imp-asmc": 12.0, "asmc": 9.0, "observer": 4.0, "patient": 2.0},
        "batch": {
            "bare": bare,
            "single": single_ratio * bare,
            "single_ratio": single_ratio,
            "per_world": per_world,
            "per_world_ratio": {b: v / bare for b, v in per_world.items()},
            "bytes_per_run_and_simulated_s": 1e6,
            "streamed_bytes_per_run_and_simulated_s": 2.5e5,
        },
        "aba_us": {"loop_of_aba_us": 1.0, "stacked_aba_us": stacked, "stack_size": 16},
        "stages": {
            # as the JSON holds them: the sizes as strings
            "1": _stages(aba=8.0, rk4=12.0, law=10.0, observer=4.0, loop=26.0),
            "64": _stages(aba=2.0, rk4=1.0, law=0.5, observer=0.25, loop=0.25),
            "numpy_call_us": {"(3,)": 0.5, "(64, 3)": 0.64},
        },
    }


def _stages(**us):
    stages = dict.fromkeys(STAGES, 0.0) | us
    total = sum(stages.values())
    return {"stages_us": stages, "timed_us": total, "plain_us": 0.9 * total}


def _text(**kw):
    return performance_markdown(_result(**kw), TARGETS, "exopin benchmark")


def test_the_floor_and_the_split_of_a_tick_follow_from_the_figures():
    text = _text()
    # four stacked ABA calls of 0.5 µs on a 20 µs tick: 2.0 µs = 0.10×
    assert "The four calls of a tick are 2.0 µs = 0.10× the bare loop's tick" in text
    # the stages in place, against the 20 µs bare tick: ABA 8 µs = 0.400× at B = 1
    assert "| plant: ABA, four calls per tick (one per stack of runs) | 8.00 µs = 0.400× | " in text
    assert "| the loop's own work (measurement, checks, logs) | 26.00 µs = 1.300× | " in text
    # the totals: 60 µs at B = 1 (3.000×), 4 µs at B = 64 (0.200×); without the timers 0.9×
    assert "(without the timers: 54.0 and 3.60 µs) | 60.00 µs = 3.000× | 4.00 µs = 0.200× |" in text
    # stages that cost nothing at either size get no row
    assert "supervisor" not in text


def test_what_the_targets_leave_the_stages_follows_from_the_figures():
    text = _text()
    # B = 64: the plant 2 + 1 = 3 µs = 0.150×; 0.25 × 20 = 5 µs leaves 2 µs; the rest cost 1 µs
    assert "At B = 64 the plant alone costs 3.00 µs = 0.150× the bare tick" in text
    assert "leaves 2.00 µs for every other stage, which cost 1.00 µs" in text
    # B = 1: the plant 20 µs = 1.00×, the rest 40 µs = 2.00×; 2 × 20 − 20 leaves 20 µs
    assert "At B = 1 the plant costs 20.0 µs = 1.00× and the other stages 40.0 µs = 2.00×" in text
    assert "target leaves them 20.0 µs" in text
    # 20 µs / 0.5 µs = 40 calls; 2 µs × 64 / 0.64 µs = 200 calls
    assert "about 40 such calls a tick at B = 1 and 200 at B = 64" in text


def test_a_plant_beyond_the_target_leaves_the_other_stages_nothing():
    result = _result()
    result["stages"]["64"] = _stages(aba=5.0, rk4=1.0, law=0.5)  # 6 µs > 5 µs
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "leaves nothing for the other stages" in text
    assert "and 0 at B = 64" in text


def test_the_machine_and_its_libraries_are_named():
    result = _result()
    result["machine"]["environment"] |= {"numpy": "9.9", "pin": "8.8", "cpu": "Some CPU"}
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "(Python 3.x, NumPy 9.9, Pinocchio 8.8, 2 CPUs, Some CPU; load average" in text


def test_the_memory_of_a_run_is_stated_with_and_without_its_logs():
    text = _text()
    assert "1.00 MB per simulated second with its full logs" in text
    assert "0.25 MB with its measures only" in text


def test_the_verdicts_compare_with_the_targets():
    met = _text(per_world_64=0.2 * 0.020, single_ratio=1.5)
    missed = _text(per_world_64=0.5 * 0.020, single_ratio=3.0)
    assert re.search(r"B = 64.*0\.200× bare \| ≤ 0\.25×: met", met)
    assert re.search(r"1\.50× bare \| ≤ 2×: met", met)
    assert re.search(
        r"B = 64.*0\.500× bare \| ≤ 0\.25×: \*\*missed\*\* \(2\.0× the bound\)", missed
    )
    assert re.search(r"3\.00× bare \| ≤ 2×: \*\*missed\*\* \(1\.5× the bound\)", missed)


def test_the_reproduction_verdict_rests_on_the_median_and_every_run_is_listed():
    result = _result()
    # one slow run of three: the median (9.0 s) meets the 10 s target, the slow run is shown
    result["paper_reproduction_samples_s"] = [12.5, 9.0, 8.3]
    result["paper_reproduction_s"] = 9.0
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "| 9.0 s (median of 3 runs: 8.3, 9.0, 12.5 s) | ≤ 10 s: met |" in text
    result["paper_reproduction_samples_s"] = [12.5, 11.0, 8.3]
    result["paper_reproduction_s"] = 11.0
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "| 11.0 s (median of 3 runs: 8.3, 11.0, 12.5 s) | ≤ 10 s: **missed**" in text
    # a record of one run (an older JSON) is shown as that run alone
    del result["paper_reproduction_samples_s"]
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "| 11.0 s | ≤ 10 s: **missed**" in text


def test_the_stages_at_b256_split_the_other_stages_into_fixed_cost_and_work():
    result = _result()
    # the other stages: 1.0 µs a run at B = 64 and 0.52 at B = 256: w + c/B gives
    # w = (4 × 0.52 − 1.0)/3 = 0.36 µs and c = 64 × (1.0 − 0.36) = 40.96 µs a tick
    result["stages"]["256"] = _stages(aba=2.0, rk4=0.52, law=0.27, observer=0.15, loop=0.1)
    text = performance_markdown(result, TARGETS, "exopin benchmark")
    assert "| stage | B = 1 | B = 64 | B = 256 |" in text
    assert "| 12.00 µs = 0.600× | 1.00 µs = 0.050× | 0.52 µs = 0.026× |" in text  # RK4's row
    assert "(without the timers: 54.0, 3.60 and 2.74 µs)" in text
    assert "still cost 0.52 µs a run (against 1.00 µs at B = 64)" in text
    assert "the tick is 0.152× the bare one" in text  # 3.04 µs of 20 µs
    assert "a fixed cost c of 41 µs a tick, shared by the batch, and 0.36 µs a run" in text
    # the floor: the plant's 2.52 µs at B = 256 and the work 0.36 µs: 2.88 µs = 0.144×
    assert "with the plant's 2.52 µs at B = 256 that floor is 0.144× the bare tick" in text
    # without B = 256 the table has the two columns it had
    assert "B = 256" not in _text()
