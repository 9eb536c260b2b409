"""One run of a study: its specification, the function a worker calls, and its result.

A run is one controller on one trajectory in one sampled scenario. Its result depends only on its
:class:`RunSpec` (the full configuration of the run, the controller's name and the tabulated
impedance), never on the worker, the process or the order: this is what makes a study give the
same per-sample results on 1 worker, 2 workers or a Dask cluster.

A run that diverges (:class:`~exopin.errors.SimulationDiverged`) is a result, not a failure: it is
returned with ``diverged = True`` and every metric NaN. Any other error stops the study.

Inside a worker, BLAS is limited to one thread (``threadpoolctl``): the loop's matrices are 3×3 to
9×9, and a multi-threaded OpenBLAS call on a machine whose cores are all busy (every worker is)
waits for a scheduler slice for each small product; measured on this 2-core machine with both cores
loaded, one 9×9 ``scipy.linalg.expm`` took 15 ms with two BLAS threads and 0.2 ms with one.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from exopin.control import TabulatedImpedance
from exopin.errors import ConfigError, SimulationDiverged
from exopin.simulation.metrics import METRIC_KEYS, compute_metrics
from exopin.simulation.resources import DEFAULT_BATCH  # noqa: F401 - re-exported for the study


@dataclass(frozen=True, eq=False)
class RunSpec:
    """Everything one run depends on.

    Attributes:
        sample: the sample's index.
        trajectory: the trajectory's name (also set in ``config``).
        controller: the controller's name.
        config: the run's full configuration (base, sample values, trajectory).
        impedance: the impedance tabulated on the control grid (IMP-* and ASTSM), or None.
    """

    sample: int
    trajectory: str
    controller: str
    config: dict[str, Any]
    impedance: TabulatedImpedance | None = None

    @property
    def run_id(self) -> str:
        """``"<sample>/<trajectory>/<controller>"``: the run's key in the journal."""
        return run_id(self.sample, self.trajectory, self.controller)


def run_id(sample: int, trajectory: str, controller: str) -> str:
    """The key of a run in a study's journal."""
    return f"{int(sample):05d}/{trajectory}/{controller}"


@dataclass(eq=False)
class RunResult:
    """The metrics of one run (:mod:`exopin.simulation.metrics`), or its divergence.

    Attributes:
        sample, trajectory, controller: what ran.
        diverged: whether the run was stopped by :class:`~exopin.errors.SimulationDiverged`.
        diverged_at: the simulated time of the divergence [s], or None.
        metrics: each metric key to one value per joint (NaN when diverged).
        stop: the kind of the safety supervisor's first stop (``"interaction"``,
            ``"saturation"``, ``"range_of_motion"``; :mod:`exopin.control.supervisor`), or None. A
            stopped run goes on to the end in the supervisor's stop mode, so its metrics include
            that.
        stopped_at: the simulated time of that stop [s], or None.
        simulated_s: simulated time [s] (the duration, or the time of divergence).
        wall_time_s: wall-clock time of the run in its worker [s] (not part of the result proper:
            the only field that differs between two executions of the same run).
    """

    sample: int
    trajectory: str
    controller: str
    diverged: bool
    diverged_at: float | None
    metrics: dict[str, list[float]] = field(default_factory=dict)
    stop: str | None = None
    stopped_at: float | None = None
    simulated_s: float = 0.0
    wall_time_s: float = 0.0

    @property
    def run_id(self) -> str:
        """The run's key in the journal."""
        return run_id(self.sample, self.trajectory, self.controller)

    def saturated(self) -> list[bool]:
        """Per joint: whether the commanded torque reached the effort limit at any tick."""
        return [bool(s > 0.0) for s in self.metrics["saturation_fraction"]]

    def to_json(self) -> dict[str, Any]:
        """A JSON object (NaN written as null), read back exactly by :meth:`from_json`."""
        return {
            "run": self.run_id,
            "sample": self.sample,
            "trajectory": self.trajectory,
            "controller": self.controller,
            "diverged": self.diverged,
            "diverged_at": self.diverged_at,
            "stop": self.stop,
            "stopped_at": self.stopped_at,
            "simulated_s": self.simulated_s,
            "wall_time_s": self.wall_time_s,
            "metrics": {
                k: [None if math.isnan(x) else x for x in v] for k, v in self.metrics.items()
            },
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RunResult:
        """The inverse of :meth:`to_json`."""
        metrics = {
            k: [math.nan if x is None else float(x) for x in v] for k, v in data["metrics"].items()
        }
        return cls(
            sample=int(data["sample"]),
            trajectory=str(data["trajectory"]),
            controller=str(data["controller"]),
            diverged=bool(data["diverged"]),
            diverged_at=None if data["diverged_at"] is None else float(data["diverged_at"]),
            metrics=metrics,
            stop=data.get("stop"),
            stopped_at=None if data.get("stopped_at") is None else float(data["stopped_at"]),
            simulated_s=float(data["simulated_s"]),
            wall_time_s=float(data["wall_time_s"]),
        )


_single_threaded = False


def _limit_blas_threads() -> None:
    global _single_threaded
    if not _single_threaded:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1)
        _single_threaded = True


@lru_cache(maxsize=8)
def _robot(key: str):
    from exopin.scenario import build_robot

    return build_robot({"robot": json.loads(key)})


@lru_cache(maxsize=16)
def _reference(robot_key: str, key: str):
    from exopin.scenario import build_reference

    config = json.loads(key)
    return build_reference(config, _robot(robot_key))


def evaluate_run(spec: RunSpec) -> RunResult:
    """Run ``spec`` and return its metrics: the batch of one of :func:`evaluate_batch`."""
    return evaluate_batch([spec])[0]


def evaluate_batch(
    specs: Sequence[RunSpec],
    extra_metrics: Callable[[Any], Mapping[str, Sequence[float]]] | None = None,
) -> list[RunResult]:
    """Run ``specs`` as one batch of the closed loop (the function every worker calls).

    The specs must name one controller on one trajectory (what :func:`batches` groups); each
    keeps its own sampled plant, patient, noise and gains. The loop computes the measures as it
    goes and keeps one block of logs (``run_batch(..., logs=False)``); with ``extra_metrics`` it
    keeps the batch's full logs until it ends. A run's result does not depend on
    the batch it ran in (the loop is bit-identical per run,
    :func:`exopin.simulation.loop.run_batch`). The nominal robot and the reference are built once
    per process and reused (they depend only on the ``[robot]`` table and on the trajectory, period
    and joint mapping). ``wall_time_s`` of each run is the batch's wall time divided by its size.
    ``extra_metrics`` (a module-level function of a finished run's log, e.g. the Pareto study's
    torque smoothness) adds its per-joint values to each finished run's metrics.
    """
    from exopin.simulation.comparison import assemble_run
    from exopin.simulation.loop import run_batch

    _limit_blas_threads()
    specs = list(specs)
    # Only the measures are kept (the loop feeds them block by block and keeps no full log),
    # unless an extra measure needs the log.
    keep_logs = extra_metrics is not None
    worlds, controllers = [], []
    for spec in specs:
        config = spec.config
        robot_key = json.dumps(config.get("robot", {}), sort_keys=True)
        scenario = config["scenario"]
        reference_key = json.dumps(
            {
                "scenario": {"trajectory": scenario["trajectory"], "period": scenario["period"]},
                "trajectory": config.get("trajectory", {}),
            },
            sort_keys=True,
        )
        robot = _robot(robot_key)
        world, controller = assemble_run(
            config,
            spec.controller,
            robot=robot,
            reference=_reference(robot_key, reference_key),
            impedance=spec.impedance,
            streamed=not keep_logs,
        )
        worlds.append(world)
        controllers.append(controller)
    start = time.perf_counter()
    outcomes = run_batch(worlds, controllers, logs=keep_logs)
    wall = (time.perf_counter() - start) / len(specs)
    results = []
    for spec, world, outcome in zip(specs, worlds, outcomes, strict=True):
        n = world.robot.n
        if isinstance(outcome, SimulationDiverged):
            results.append(
                RunResult(
                    spec.sample,
                    spec.trajectory,
                    spec.controller,
                    diverged=True,
                    diverged_at=float(outcome.time),
                    metrics={k: [math.nan] * n for k in METRIC_KEYS},
                    simulated_s=float(outcome.time),
                    wall_time_s=wall,
                )
            )
            continue
        stops = [e for e in outcome.events if e.get("stop")]
        results.append(
            RunResult(
                spec.sample,
                spec.trajectory,
                spec.controller,
                diverged=False,
                diverged_at=None,
                metrics=(
                    {**compute_metrics(outcome), **extra_metrics(outcome)}
                    if keep_logs
                    else outcome.metrics
                ),
                stop=str(stops[0]["kind"]) if stops else None,
                stopped_at=float(stops[0]["time"]) if stops else None,
                simulated_s=float(len(world.t) * world.dt),
                wall_time_s=wall,
            )
        )
    return results


def balanced_batch(size: int, runs: int, workers: int) -> int:
    """The batch size to use: at most ``size``, and small enough that every worker gets work.

    ``runs`` are split over ``workers``; the results do not depend on the size.
    """
    return max(1, min(int(size), math.ceil(max(int(runs), 1) / max(int(workers), 1))))


def batches(specs: Sequence[RunSpec], size: int) -> list[list[RunSpec]]:
    """The specs in batches of at most ``size``, each of one controller on one trajectory.

    In the order of ``specs`` within each (trajectory, controller), groups in the order they
    first appear; a result never depends on the batching (each run is bit-identical alone).
    """
    if int(size) != size or size < 1:
        raise ConfigError(f"the batch size must be a positive integer, got {size!r}")
    groups: dict[tuple[str, str], list[RunSpec]] = {}
    for spec in specs:
        groups.setdefault((spec.trajectory, spec.controller), []).append(spec)
    out = []
    for group in groups.values():
        out.extend(group[i : i + int(size)] for i in range(0, len(group), int(size)))
    return out
