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
