"""The paper's experiment in one call: seven controllers, two trajectories, Table 2 and verdicts."""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from exopin.cli import write_text_atomic
from exopin.errors import ConfigError
from exopin.experiment import format_table, submit_comparison, worker_pool, write_outputs
from exopin.figures import markdown_table
from exopin.scenario import CONTROLLER_NAMES
from exopin.verdicts import judge

TRAJECTORIES = ("natural", "second")
TABLE2_CONTROLLERS = ("imp-asmc", "imp-smc", "imp-ctc", "astsm")


def reproduce(
    config: Mapping[str, Any],
    out_dir: str | Path,
    plots: bool = True,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> str:
    """Run all seven controllers on both trajectories; write every output; return the report.

    The fourteen runs, the figures and the log files share one pool of ``workers`` processes
    (default one per core): the second trajectory's runs start as soon as a worker is free.

    Raises:
        ConfigError: the runs are not longer than one gait cycle (nothing is run or written).
    """
    out = Path(out_dir)
    sc = config["scenario"]
    duration, period = float(sc["duration"]), float(sc.get("period", 1.1))
    if not duration > period:  # Table 2 and the verdicts are "after the first cycle": empty
        raise ConfigError(
            f"scenario.duration = {duration:g} s is not longer than one gait cycle "
            f"(T = {period:g} s): the paper's metrics (Table 2, the verdicts) are taken after "
            f"the first cycle and would be empty; give --duration of at least {2 * period:g} s"
        )
    sections = []
    configs = {}
    for trajectory in TRAJECTORIES:
        cfg = copy.deepcopy(dict(config))
        cfg["scenario"] = {**cfg["scenario"], "trajectory": trajectory}
        configs[trajectory] = cfg
    with worker_pool(workers) as pool:
        pending = {t: submit_comparison(c, CONTROLLER_NAMES, pool=pool) for t, c in configs.items()}
        comparisons = {}
        for trajectory, started in pending.items():
            comparisons[trajectory] = started.result(progress)
            write_outputs(comparisons[trajectory], out / trajectory, plots=plots, pool=pool)
    for trajectory, comparison in comparisons.items():
        cfg = configs[trajectory]
        joints = comparison.scenario["joint_names"]
        log = comparison.logs["imp-asmc"]
        steady = log.steady()
        velocity_rms = np.sqrt(np.mean(log.qd_d[steady] ** 2, axis=0)).tolist()
        verdicts = judge(comparison.metrics, velocity_rms)
        table2 = markdown_table(
            comparison.metrics,
            joints,
            "mean_abs_error_steady_deg",
            TABLE2_CONTROLLERS,
            f"Table 2 ({trajectory} gait): mean absolute tracking error after the first cycle "
            "[deg], against the reference each controller tracks (θ_r)",
        )
        table2_d = markdown_table(
            comparison.metrics,
            joints,
            "mean_abs_error_desired_deg",
            TABLE2_CONTROLLERS,
            f"Against the therapist's θ_d ({trajectory} gait) [deg]",
        )
        sections.append(
            f"## {trajectory} gait (seed {cfg['scenario']['seed']}, uncertainty "
            f"{cfg['scenario']['uncertainty']:.0%}, patient {cfg['patient']['model']})\n\n"
            + table2
            + "\n"
            + table2_d
            + "\n"
            + "\n".join(f"- {v.line()}" for v in verdicts)
            + "\n\n```\n"
            + format_table(comparison)
            + "\n```\n"
        )
    report = "# exopin reproduction of Bakhtiari et al. (2024)\n\n" + "\n".join(sections)
    write_text_atomic(out / "report.md", report)
    return report
