"""A comparison: several controllers in one world, in parallel, with metrics, logs and figures.

:func:`run_comparison` runs one comparison; :func:`submit_comparison` starts one in a pool of
:func:`worker_pool` that other work shares (``scripts/simulate.py`` draws its figures there,
``scripts/reproduce_paper.py`` runs its two trajectories there). The controllers run in batches
of the closed loop (``--batch``, by default all in one), each batch in a worker that rebuilds the
same world from the same seed, so the results do not depend on the batches or the workers; the
outputs are written atomically into one directory: ``metrics.json``, one ``NAME.npz`` log per
controller, the figures as PNG and the comparison table as Markdown.

A safety stop is reported everywhere a result is shown: in ``metrics.json`` (each controller's
``events``, ``stopped_at_s`` and ``metrics_before_stop``), as a ``†`` on the controller's rows of
the console table (:func:`format_table`) and of ``table.md`` with a note under them, as a vertical
line on the figures, and as one ``stop:`` line per stop plus a warning on stderr
(:func:`stop_lines`): after a stop the supervisor's stop mode drives the leg, so the run's metrics
describe partly that mode, not the controller.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exopin.cli.common import write_text_atomic
from exopin.control import Controller, TabulatedImpedance
from exopin.errors import ConfigError, SimulationDiverged
from exopin.model.feasibility import demand_report
from exopin.model.robot import Robot
from exopin.reference import GaitTrajectory
from exopin.scenario import (
    build_impedance,
    build_reference,
    build_robot,
    build_world,
    impedance_summary,
    impedance_table,
    make_controller,
    uses_impedance,
)
from exopin.simulation.log import RunLog
from exopin.simulation.loop import World, run_batch
from exopin.simulation.metrics import METRIC_KEYS, compute_metrics, stop_metrics


@dataclass(eq=False)
class Comparison:
    """The result of one comparison.

    Attributes:
        scenario: every input (configuration, URDF hash, joint names, impedance certificate).
        logs: the run log of each controller, by name.
        metrics: the per-joint measures of each controller (:mod:`exopin.simulation.metrics`), by
        name.
    """

    scenario: dict[str, Any]
    logs: dict[str, RunLog] = field(default_factory=dict)
    metrics: dict[str, dict[str, list[float]]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The content of ``metrics.json``.

        Per controller: the metrics, ``wall_time_s``, the supervisor's ``events`` (kind, joint,
        time, stop, value) and :func:`~exopin.simulation.metrics.stop_metrics` (``stopped_at_s``,
        ``stop_kind``, ``stop_joint``: None without a stop; ``metrics_before_stop``).
        """
        controllers = {}
        for name, values in self.metrics.items():
            log = self.logs[name]
            controllers[name] = {
                **values,
                "wall_time_s": log.wall_time_s,
                "events": list(log.events),
                **stop_metrics(log),
            }
        return {"scenario": self.scenario, "controllers": controllers}


def assemble_run(
    config: Mapping[str, Any],
    name: str,
    impedance_file: str | None = None,
    *,
    robot: Robot | None = None,
    reference: GaitTrajectory | None = None,
    impedance: TabulatedImpedance | None = None,
    streamed: bool = False,
) -> tuple[World, Controller]:
    """The world and the controller of one run of controller ``name`` in ``config``.

    Args:
        config: a validated configuration.
        name: a controller name (:data:`exopin.scenario.CONTROLLER_NAMES`).
        impedance_file: a designed impedance (``.npz``); None: the certified default design.
        robot: the nominal robot, already built from this same ``config`` (reused across runs);
            None builds it. The world (everything random) is always drawn anew.
        reference: θ_d, already built from ``config`` for ``robot``; None builds it.
        impedance: the impedance tabulated on the control grid (used by IMP-* and ASTSM only);
            None designs or loads it.
        streamed: the run will keep only its measures (``run_batch(..., logs=False)``), which
            the memory check of its world counts.
    """
    robot = build_robot(config) if robot is None else robot
    reference = build_reference(config, robot) if reference is None else reference
    world = build_world(config, robot, reference, streamed=streamed)
    if not uses_impedance(name):
        impedance = None
    elif impedance is None:
        design = build_impedance(config, robot, reference.period, impedance_file)
        impedance = impedance_table(design, reference.period, world.dt)
    return world, make_controller(name, robot, config, impedance)


def run_controllers(
    config: Mapping[str, Any], names: Sequence[str], impedance_file: str | None = None
) -> list[RunLog]:
    """Run controllers ``names`` in the one world of ``config``, as one batch of the closed loop.

    The world is drawn once and shared (every controller sees the same plant, patient,
    disturbance and noise, as in separate runs: the draws depend on the seed only), the impedance
    is designed or loaded once. Each log is bit-identical to that controller's run alone.

    Raises:
        SimulationDiverged: a run diverged (the first, in the order of ``names``).
    """
    robot = build_robot(config)
    reference = build_reference(config, robot)
    world = build_world(config, robot, reference)
    table = None
    if any(uses_impedance(n) for n in names):
        design = build_impedance(config, robot, reference.period, impedance_file)
        table = impedance_table(design, reference.period, world.dt)
    controllers = [make_controller(n, robot, config, table) for n in names]
    logs = run_batch([world] * len(controllers), controllers)
    for log in logs:
        if isinstance(log, SimulationDiverged):
            raise log
    return logs


def chunks(names: Sequence[str], size: int) -> list[list[str]]:
    """``names`` in consecutive batches of at most ``size``."""
    if int(size) != size or size < 1:
        raise ConfigError(f"--batch must be a positive integer, got {size!r}")
    size = int(size)
    return [list(names[i : i + size]) for i in range(0, len(names), size)]


@contextmanager
def worker_pool(workers: int | None = None, jobs: int | None = None) -> Iterator[Executor | None]:
    """A process pool of ``workers`` processes (default one per core, at most ``jobs``).

    Yields None when there would be one worker only: callers then work in this process. The
    count is capped at the cores and the jobs (:func:`exopin.simulation.resources.cap_workers`;
    fewer than one is refused). If the block raises (a run diverged, Ctrl-C, SIGTERM), the work not
    yet started is cancelled and the workers are terminated, not waited for; a worker whose parent
    dies (SIGKILL) exits by itself (:func:`exopin.studies.executor.init_worker`).

    Raises:
        ConfigError: ``workers`` is not a whole number >= 1.
    """
    from exopin.simulation.resources import cap_workers
    from exopin.studies.executor import init_worker, stop_pool

    workers = cap_workers(workers, jobs)
    if workers <= 1:
        yield None
        return
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=init_worker, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


#: Controllers per batch of a comparison by default (``--batch``): all seven in one batch, chosen
#: by measurement (``python scripts/benchmark.py``); ``reproduce_paper.py`` runs one batch per
#: trajectory, one per worker.
DEFAULT_COMPARISON_BATCH = 7


@dataclass(eq=False)
class PendingComparison:
    """A comparison whose batches are submitted (or, without a pool, not yet run)."""

    config: Mapping[str, Any]
    controllers: list[str]
    impedance_file: str | None
    scenario: dict[str, Any]
    batches: list[list[str]]
    futures: list[Future] | None

    def result(self, progress: Callable[[str], None] | None = None) -> Comparison:
        """Wait for (or do) every batch; ``progress`` is called with each name as its run ends."""
        out = Comparison(scenario=self.scenario)
        for i, names in enumerate(self.batches):
            if self.futures is None:
                logs = run_controllers(self.config, names, self.impedance_file)
            else:
                logs = self.futures[i].result()
            for name, log in zip(names, logs, strict=True):
                out.logs[name] = log
                if progress:
                    progress(name)
        for name in self.controllers:
            out.metrics[name] = compute_metrics(out.logs[name])
        return out


def submit_comparison(
    config: Mapping[str, Any],
    controllers: Sequence[str],
    impedance_file: str | None = None,
    pool: Executor | None = None,
    batch: int = DEFAULT_COMPARISON_BATCH,
) -> PendingComparison:
    """Check the inputs of a comparison here, then submit its batches to ``pool`` (if any).

    Several comparisons submitted to one pool keep every worker busy until the last run ends
    (``scripts/reproduce_paper.py`` runs its two trajectories so).
    """
    # Validate everything in this process first: a bad input fails before any run starts.
    parts = chunks(list(controllers), batch)
    robot = build_robot(config)
    reference = build_reference(config, robot)
    build_world(config, robot, reference)
    design = None
    if any(uses_impedance(n) for n in controllers):
        design = build_impedance(config, robot, reference.period, impedance_file)
    scenario = describe_scenario(config, robot, reference, design)
    futures = None
    if pool is not None:
        futures = [pool.submit(run_controllers, config, names, impedance_file) for names in parts]
    return PendingComparison(config, list(controllers), impedance_file, scenario, parts, futures)


def run_comparison(
    config: Mapping[str, Any],
    controllers: Sequence[str],
    impedance_file: str | None = None,
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    batch: int = DEFAULT_COMPARISON_BATCH,
) -> Comparison:
    """Run every controller of ``controllers`` in the world of ``config``.

    Args:
        config: a validated configuration (:func:`exopin.io.config.load_config`).
        controllers: controller names (:data:`exopin.scenario.CONTROLLER_NAMES`).
        impedance_file: a designed impedance (``.npz``) for the IMP-* controllers and ASTSM; None
            uses the certified default design.
        workers: processes (default: one per core, at most one per batch).
        progress: called with each controller's name when its run ends.
        batch: controllers per batch of the closed loop (the results do not depend on it).
    """
    parts = chunks(list(controllers), batch)
    with worker_pool(workers, len(parts)) as pool:
        return submit_comparison(config, controllers, impedance_file, pool, batch).result(progress)


def describe_scenario(config, robot, reference, design) -> dict[str, Any]:
    """Every input of a comparison, for ``metrics.json``."""
    out: dict[str, Any] = {
        "config": _jsonable(config),
        "urdf": str(robot.urdf_path),
        "urdf_sha256": robot.urdf_sha256,
        "robot_source": robot.source,
        "joint_names": list(robot.joint_names),
        "effort_limits_nm": robot.effort_limits.tolist(),
        "trajectory": str(config["scenario"]["trajectory"]),
        "period_s": reference.period,
        "python": platform.python_version(),
    }
    out["reference_demand"] = demand_report(robot, reference)
    if design is not None:
        out["impedance"] = impedance_summary(design)
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


STOP_MARK = "†"


def _first_stops(results: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The first stop event of each stopped controller of ``metrics.json``'s content."""
    out = {}
    for name, entry in results["controllers"].items():
        stops = [e for e in entry.get("events", ()) if e["stop"]]
        if stops:
            out[name] = stops[0]
    return out


def _stop_mode(results: Mapping[str, Any]) -> str:
    return str(results["scenario"].get("config", {}).get("safety", {}).get("stop_mode", "damping"))


def stop_notes(comparison: Comparison | Mapping[str, Any], upper: bool = False) -> list[str]:
    """One sentence per stopped controller: when, why, and what its metrics then describe.

    Args:
        comparison: a comparison, or the content of its ``metrics.json``.
        upper: name the controllers in capitals (as the Markdown tables do).
    """
    results = comparison.to_json() if isinstance(comparison, Comparison) else comparison
    mode = _stop_mode(results)
    return [
        f"{STOP_MARK} {name.upper() if upper else name}: stopped at {e['time']:.2f} s "
        f"({e['kind']}, {e['joint']}); its metrics after the stop describe the supervisor's "
        f"{mode} stop mode, not the controller (metrics.json: metrics_before_stop)"
        for name, e in _first_stops(results).items()
    ]


def stop_lines(comparison: Comparison | Mapping[str, Any], label: str | None = None) -> list[str]:
    """The console report of the safety stops: a ``stop:`` line per stop and a warning per run.

    Args:
        comparison: a comparison, or the content of its ``metrics.json``.
        label: added to each controller's name (e.g. the trajectory), or None.
    """
    results = comparison.to_json() if isinstance(comparison, Comparison) else comparison
    mode = _stop_mode(results)
    lines = []
    for name, entry in results["controllers"].items():
        shown = name if label is None else f"{name} ({label})"
        stops = [e for e in entry.get("events", ()) if e["stop"]]
        for e in stops:
            lines.append(f"stop: {shown}, {e['kind']} at {e['joint']}, {e['time']:.2f} s")
        if stops:
            lines.append(
                f"warning: {shown}'s metrics after {stops[0]['time']:.2f} s describe the safety "
                f"supervisor's {mode} stop mode, not the controller (metrics.json: "
                "metrics_before_stop has them up to the stop)"
            )
    return lines


def format_table(comparison: Comparison, keys: Sequence[str] | None = None) -> str:
    """The comparison as a text table: a row per controller and metric, a column per joint.

    A controller the safety supervisor stopped is marked ``†``, with a note under the table.
    """
    keys = keys or (
        "rms_error_steady_deg",
        "mean_abs_error_steady_deg",
        "rms_error_desired_deg",
        "interaction_rms_nm",
        "torque_peak_nm",
        "saturation_fraction",
        "chattering",
    )
    joints = comparison.scenario["joint_names"]
    width = max(12, *(len(j) for j in joints))
    lines = [f"{'controller':<10s} {'metric':<28s} " + " ".join(f"{j:>{width}s}" for j in joints)]
    stopped = {name for name, log in comparison.logs.items() if log.stops}
    for name, values in comparison.metrics.items():
        shown = f"{name}{STOP_MARK}" if name in stopped else name
        for key in keys:
            cells = " ".join(f"{v:>{width}.3f}" for v in values[key])
            lines.append(f"{shown:<10s} {key:<28s} {cells}")
        lines.append(
            f"{shown:<10s} {'wall_time_s':<28s} {comparison.logs[name].wall_time_s:>{width}.2f}"
        )
    if stopped:
        lines.extend(stop_notes(comparison))
    return "\n".join(lines)


#: The marker of an output directory whose set of files is being replaced (:func:`write_outputs`).
INCOMPLETE_MARKER = ".incomplete"


def write_outputs(
    comparison: Comparison,
    out_dir: str | Path,
    plots: bool = True,
    pool: Executor | None = None,
) -> list[Path]:
    """Write ``metrics.json``, the logs, the table and (optionally) the figures; return paths.

    With a ``pool``, the figures are drawn in its workers.

    The set is written as one unit. Every file is first written (each atomically) into a staging
    folder beside ``out_dir`` (``.NAME.incoming-PID-XXXX``); a failure or a kill while writing,
    which is where the time goes, leaves ``out_dir`` exactly as it was (the next call removes a
    staging folder whose process is gone). Then:

    - ``out_dir`` does not exist: the staging folder is renamed to it, one atomic step.
    - ``out_dir`` exists: it cannot be swapped as a whole, because it may hold what is not this
      set's (``--out results``, the default, holds ``results/paper`` and a running study in
      ``results/robustness``, and a ``--record`` page may sit there). So a marker
      :data:`INCOMPLETE_MARKER` is written in it first, the staged files are renamed into it one
      by one, the files of a previous set that this set does not produce (another run's logs
      and figures: ``metrics.json``, ``table.md``, ``CONTROLLER.npz``, ``fig*.png``) are
      removed, and the marker is removed last. Only renames happen between the marker's
      writing and its removal (milliseconds); a kill there leaves the folder marked incomplete
      (:func:`check_complete`), never a silent mix. Nothing else in the folder is touched.

    Raises:
        OutputError: ``out_dir`` cannot be written (checked before anything is drawn).
    """
    return write_output_sets([(comparison, out_dir)], plots, pool)[0]


def write_output_sets(
    sets: Sequence[tuple[Comparison, str | Path]],
    plots: bool = True,
    pool: Executor | None = None,
) -> list[list[Path]]:
    """:func:`write_outputs` of several comparisons, each into its folder; the paths of each set.

    Every folder is checked first, then every set is staged (its figures submitted to ``pool``
    before the next set's logs and tables are written), then each is committed as one unit in
    turn. The workers so draw the figures of all the sets without waiting for one set's to end.
    A failure anywhere leaves every folder not yet committed as it was, and no staging folder.

    Raises:
        OutputError: a folder cannot be written (checked before anything is drawn).
    """
    from exopin.cli.common import check_output_dir
    from exopin.reports.figures import wait_figures

    outs = [Path(out_dir) for _, out_dir in sets]
    for out in outs:
        check_output_dir(out, create=False)
    stages: list[Path] = []
    try:
        staged = []
        for (comparison, _), out in zip(sets, outs, strict=True):
            stages.append(_staging_dir(out))
            staged.append(_stage_outputs(comparison, stages[-1], plots, pool))
        written = []
        for out, stage, (files, drawing) in zip(outs, stages, staged, strict=True):
            names = [p.name for p in [*files, *wait_figures(drawing)]]
            _commit(stage, out, names)
            written.append([out / name for name in names])
        return written
    finally:
        for stage in stages:
            if stage.exists():
                shutil.rmtree(stage, ignore_errors=True)


def _stage_outputs(
    comparison: Comparison, stage: Path, plots: bool, pool: Executor | None
) -> tuple[list[Path], list]:
    """Write one set into ``stage``: submit its figures, write its logs and tables.

    Returns the files written and the figures still being drawn (:func:`write_output_sets`).
    """
    from exopin.reports import figures

    drawing = []
    if plots:  # the workers draw while this process writes the rest
        drawing = figures.submit_figures(
            comparison.logs, stage, comparison.scenario["trajectory"], pool
        )
    logs = [stage / f"{name}.npz" for name in comparison.logs]
    for path, log in zip(logs, comparison.logs.values(), strict=True):
        log.save(path)  # milliseconds each: sending a log to a worker would cost more
    metrics, table = stage / "metrics.json", stage / "table.md"
    results = comparison.to_json()
    write_text_atomic(metrics, json.dumps(results, indent=2) + "\n")
    joints = comparison.scenario["joint_names"]
    marks = {name: f" {STOP_MARK}" for name in _first_stops(results)}
    text = "\n".join(
        figures.markdown_table(
            comparison.metrics, joints, key, list(comparison.metrics), f"**{key}**", marks
        )
        for key in METRIC_KEYS
    )
    notes = stop_notes(results, upper=True)
    if notes:  # under the tables: which runs were stopped, and what their numbers then mean
        text += "\n**Safety stops**\n\n" + "".join(f"- {note}\n" for note in notes)
    write_text_atomic(table, text)
    return [*logs, metrics, table], drawing


def check_complete(out_dir: str | Path) -> Path:
    """Refuse an output directory whose set of files was being replaced when its writer died.

    Raises:
        OutputError: ``out_dir`` holds the :data:`INCOMPLETE_MARKER` of :func:`write_outputs`.
    """
    from exopin.errors import OutputError

    out = Path(out_dir)
    if (out / INCOMPLETE_MARKER).exists():
        raise OutputError(
            f"{str(out)!r} is incomplete: a run was stopped while replacing its files (it holds "
            f"{INCOMPLETE_MARKER}); run it again to write a whole set"
        )
    return out


#: The files of a previous output set that :func:`write_outputs` removes when its new set does
#: not produce them (beside the controllers' ``NAME.npz`` logs).
_SET_FILES = ("metrics.json", "table.md")


def _previous_set(out: Path) -> list[str]:
    """The files of ``out`` that a comparison's output set consists of."""
    from exopin.scenario import CONTROLLER_NAMES

    logs = {f"{name}.npz" for name in CONTROLLER_NAMES}
    return sorted(
        p.name
        for p in out.iterdir()
        if p.is_file()
        and (
            p.name in _SET_FILES
            or p.name in logs
            or (p.name.startswith("fig") and p.suffix == ".png")
        )
    )


def _staging_dir(out: Path) -> Path:
    """A new staging folder beside ``out`` (inside it if its parent cannot be written).

    Staging folders left by a process that no longer runs (killed while writing) are removed.
    """
    import tempfile

    absolute = Path(os.path.abspath(out))
    parent = absolute.parent
    prefix = f".{absolute.name or 'out'}.incoming-"
    for old in parent.glob(prefix + "*"):
        pid = old.name[len(prefix) :].split("-")[0]
        if old.is_dir() and pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    parent.mkdir(parents=True, exist_ok=True)
    try:
        return Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=parent))
    except OSError:
        out.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=f".incoming-{os.getpid()}-", dir=out))


def _alive(pid: int) -> bool:
    """True if process ``pid`` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by another user
        return True
    return True


def _commit(stage: Path, out: Path, names: Sequence[str]) -> None:
    """Put the staged files ``names`` in place of ``out``'s set (:func:`write_outputs`)."""
    from exopin.cli.common import write_text_atomic as write

    umask = os.umask(0)
    os.umask(umask)
    stage.chmod(0o777 & ~umask)  # mkdtemp makes it private; an output folder gets the usual mode
    if not out.exists() and stage.parent == Path(os.path.abspath(out)).parent:
        os.rename(stage, out)  # one atomic step: the whole set appears at once
        return
    marker = out / INCOMPLETE_MARKER
    write(marker, json.dumps({"writer": os.getpid(), "files": list(names)}, indent=1) + "\n")
    stale = [name for name in _previous_set(out) if name not in set(names)]
    for name in names:
        os.replace(stage / name, out / name)
    for name in stale:
        (out / name).unlink(missing_ok=True)
    marker.unlink()
