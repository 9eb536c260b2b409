"""The performance table is computed from the benchmark's figures: ratios, floors and verdicts."""

from __future__ import annotations

import re

from exopin.studies.performance import TARGETS, performance_markdown


def _result(per_world_64=0.004, single_ratio=3.0, stacked=0.5):
    bare = 0.020  # s per simulated s: a 20 µs tick
    per_world = {1: 0.06, 64: per_world_64}
    return {
        "machine": {
            "python": "3.x",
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
    }


def _text(**kw):
    return performance_markdown(_result(**kw), TARGETS, "exopin benchmark")


def test_the_floor_and_the_split_of_a_tick_follow_from_the_figures():
    text = _text()
    # four stacked ABA calls of 0.5 µs on a 20 µs tick: 2.0 µs = 0.10×
    assert "The four calls of a tick are 2.0 µs = 0.10× the bare loop's tick" in text
    # B = 64 at 4 ms per simulated s: 4.0 µs a tick, 2.0 µs of ABA and 2.0 µs (0.10×) else
    assert "At B = 64 a world's tick costs 4.0 µs: 2.0 µs of ABA and 2.0 µs (0.10×" in text
    # the stages: 20 + 12 + 4 + 2 = 38 µs = 1.90× the bare tick
    assert "add up to 38.0 µs = 1.90× the bare tick" in text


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
