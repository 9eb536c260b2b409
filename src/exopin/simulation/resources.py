"""How much memory and time a run or a study will need, estimated before it starts; worker counts.

A run tabulates everything on its control grid: the World holds arrays of shape (K, n) (θ_d, θ̇_d,
θ̈_d, θ_h, τ_d, encoder and cuff noise, the patient's tables) and the run logs ten more (θ, θ̇,
θ_r, θ̇_r, τ, τ_cmd, τ_e, ẑ1..ẑ3), plus the controller's own signals and the impedance logs, with
K = duration / control_dt ticks and n joints. Measured with ``tracemalloc`` on the shipped 3-DOF
leg (4 s runs): a world holds 12-14 float64 per tick and joint, and a run peaks at 27 (CTC) to 42
(IMP-ASMC) with its metrics; :data:`FLOATS_PER_TICK_JOINT` takes 64 for the margin. An actuator
delay of d ticks keeps a (d + 1, n) delay line, and the impedance is tabulated over one gait
period (3 n × n matrices per tick).

The time of a run is ticks × (:data:`TICK_S` + substeps × :data:`SUBSTEP_S`), measured once on a
2-core machine (2 s runs of CTC, ASMC, ASTSM and IMP-ASMC: 0.066-0.080 ms per tick with one RK4
substep, 0.26-0.28 ms with ten), plus :data:`RUN_OVERHEAD_S` to build its world. It is an
estimate within a factor of about two (a loaded machine is slower, a fast one quicker).

The bounds (each overridable by an environment variable, documented in the messages):

- memory: a run, or the runs a pool holds at once, may need at most ``EXOPIN_MAX_MEMORY_GB``
  (default :data:`DEFAULT_MAX_MEMORY_GB` GiB, and never more than the memory available now,
  unless the variable is set); above it the work is refused with the estimate and what to change;
- time: work estimated above :data:`LONG_WORK_S` gets one warning; above ``EXOPIN_MAX_HOURS``
  (default :data:`DEFAULT_MAX_HOURS` h; 0 = no bound) it is refused.

Workers: :func:`cap_workers` refuses fewer than one and caps the count at the cores this process
may use and at the number of jobs (``--workers 1000`` on 2 cores starts 2 processes).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from exopin.errors import ConfigError

__all__ = [
    "DEFAULT_MAX_HOURS",
    "DEFAULT_MAX_MEMORY_GB",
    "LONG_WORK_S",
    "LongWorkWarning",
    "RunSize",
    "available_cores",
    "cap_workers",
    "check_comparison",
    "check_workers",
    "check_run",
    "check_work",
    "format_bytes",
    "format_seconds",
    "run_size",
]

GIB = float(2**30)
#: float64 values per tick and joint a run needs at its peak (measured 27-42, with margin).
FLOATS_PER_TICK_JOINT = 64
#: The same for a run of a study that keeps only its measures (``run_batch(..., logs=False)``):
#: its world's inputs (reference, noise, disturbance) and the batch's stacked copies of them; the
#: logs are one block of ticks, whatever the duration (measured 21 with tracemalloc on batches of
#: 8 runs of 10 s and 20 s, 2026-12-15; with margin).
STREAMED_FLOATS_PER_TICK_JOINT = 32
#: float64 values per tick and joint a kept run log holds (ten logged signals plus θ_d, θ̇_d...).
LOG_FLOATS_PER_TICK_JOINT = 20
#: Seconds per control tick (controller, observer, bookkeeping) [s].
TICK_S = 6e-5
#: Seconds per RK4 plant substep [s].
SUBSTEP_S = 2.5e-5
#: Seconds to build one run's world and controller [s].
RUN_OVERHEAD_S = 0.3
#: In a batch, per run and tick: the part of a tick that does not shrink with the batch (the plant's
#: four ABA calls, one per run, and what is per run in the stages), per plant substep and per
#: control tick [s]; the rest (TICK_S, SUBSTEP_S) is paid once per batch. Measured with
#: ``python scripts/benchmark.py`` (a 1,400-run study: 13 µs per run and tick on one worker).
BATCH_SUBSTEP_S = 8e-6
BATCH_TICK_S = 3e-6
#: Seconds to build one run of a batch (the batch's impedance and robot are shared) [s].
BATCH_RUN_OVERHEAD_S = 0.03
#: Work estimated longer than this gets a warning [s].
LONG_WORK_S = 600.0
#: Runs per batch of a study by default (``--batch``): chosen by measurement. ``python
#: scripts/benchmark.py`` times B = 1 ... 256: the cost per run and tick falls steeply up to 32
#: and little after (about 15 % from 32 to 64); the 1,400-run robustness study on 2 workers took
#: 74.6 s with batches of 32 and 69.4 s with 64 (``exopin.studies.performance.study_throughput``,
#: 2026-12-15, 2 cores), and on a slower 2-core machine on 2026-12-25 93.3 s with 32 against
#: 91.2 and 88.9 s with 64 (a first run with 32, 109.8 s, shared the machine). A study's run
#: holds its inputs and one block of logs, not its whole log (:meth:`RunSize.memory_bytes` with
#: ``streamed``: about 8 MB per 10 s run), and 64 would halve the longest study that fits the
#: default memory bound on 2 workers (to runs of about 40 s); 32 keeps it at about 85 s for 3 to
#: 7 % more time.
DEFAULT_BATCH = 32
DEFAULT_MAX_MEMORY_GB = 4.0
DEFAULT_MAX_HOURS = 24.0
MEMORY_ENV = "EXOPIN_MAX_MEMORY_GB"
HOURS_ENV = "EXOPIN_MAX_HOURS"


class LongWorkWarning(UserWarning):
    """Work that will take long (printed as one ``warning:`` line by the scripts)."""


def format_bytes(value: float) -> str:
    """``value`` bytes in GiB or MiB, for messages."""
    if value >= GIB:
        return f"{value / GIB:.3g} GiB"
    return f"{value / 2**20:.3g} MiB"


def format_seconds(value: float) -> str:
    """``value`` seconds in s, min, h or days, for messages."""
    if value < 120:
        return f"{value:.0f} s"
    if value < 7200:
        return f"{value / 60:.0f} min"
    if value < 3 * 86400:
        return f"{value / 3600:.1f} h"
    return f"{value / 86400:.3g} days"


@dataclass(frozen=True)
class RunSize:
    """The sizes that fix one run's memory and time.

    Attributes:
        steps: control ticks K (a float: it may be astronomically large before it is refused).
        joints: active joints n.
        substeps: RK4 plant steps per tick.
        delay_ticks: the actuator's transport delay d.
        table_ticks: control ticks in one gait period (the impedance table's length).
        streamed: the run keeps only its measures, not its log (a study's runs).
    """

    steps: float
    joints: int
    substeps: float = 1.0
    delay_ticks: float = 0.0
    table_ticks: float = 0.0
    streamed: bool = False

    @property
    def memory_bytes(self) -> float:
        """Peak memory of one run [bytes]."""
        n = self.joints
        floats = STREAMED_FLOATS_PER_TICK_JOINT if self.streamed else FLOATS_PER_TICK_JOINT
        return 8.0 * (
            floats * self.steps * n + (self.delay_ticks + 1.0) * n + 3.0 * self.table_ticks * n * n
        )

    @property
    def log_bytes(self) -> float:
        """Memory of one run's log kept after it ends [bytes]."""
        return 8.0 * LOG_FLOATS_PER_TICK_JOINT * self.steps * self.joints

    @property
    def seconds(self) -> float:
        """Estimated wall time of one run [s]."""
        return RUN_OVERHEAD_S + self.steps * (TICK_S + self.substeps * SUBSTEP_S)

    def seconds_in_batch(self, batch: int) -> float:
        """Estimated wall time of one run of a batch of ``batch`` runs [s] (1: :attr:`seconds`)."""
        if batch <= 1:
            return self.seconds
        tick = TICK_S / batch + BATCH_TICK_S
        substep = SUBSTEP_S / batch + BATCH_SUBSTEP_S
        return BATCH_RUN_OVERHEAD_S + self.steps * (tick + self.substeps * substep)


def _number(value: Any, default: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return default
    return out if not math.isnan(out) else default


def run_size(
    config: Mapping[str, Any], joints: int, period: float | None = None, streamed: bool = False
) -> RunSize:
    """The :class:`RunSize` of one run of ``config`` on a robot of ``joints`` active joints.

    ``streamed``: the run keeps only its measures (a study's). Values that are not numbers count
    as neutral here (their own checks name them).
    """
    sc = config.get("scenario", {})
    dt = _number(sc.get("control_dt"), 0.001)
    dt = dt if dt > 0.0 else 0.001
    duration = max(_number(sc.get("duration"), 0.0), 0.0)
    period = _number(sc.get("period", 1.1) if period is None else period, 1.1)
    act = config.get("actuator", {}) or {}
    return RunSize(
        steps=duration / dt,
        joints=int(joints),
        substeps=max(_number(sc.get("plant_substeps"), 1.0), 1.0),
        delay_ticks=max(_number(act.get("delay_ticks", 0), 0.0), 0.0),
        table_ticks=max(period, 0.0) / dt,
        streamed=bool(streamed),
    )


def memory_limit() -> tuple[float, str]:
    """The memory bound [bytes] and where it comes from (for messages).

    Raises:
        ConfigError: ``EXOPIN_MAX_MEMORY_GB`` is set but not a positive number.
    """
    text = os.environ.get(MEMORY_ENV)
    if text:
        value = _number(text, math.nan)
        if not value > 0.0:
            raise ConfigError(f"{MEMORY_ENV}={text!r} must be a positive number of GiB")
        return value * GIB, f"{MEMORY_ENV}={text}"
    bound, why = DEFAULT_MAX_MEMORY_GB * GIB, f"the default bound of {DEFAULT_MAX_MEMORY_GB:g} GiB"
    available = _available_memory()
    if available is not None and available < bound:
        bound, why = available, f"the memory available now ({format_bytes(available)})"
    return bound, why


def _available_memory() -> float | None:
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil is a dependency of the test suite only
        return None
    return float(psutil.virtual_memory().available)


def time_limit() -> float:
    """The time bound [s] of one piece of work (``inf``: none).

    Raises:
        ConfigError: ``EXOPIN_MAX_HOURS`` is set but not a number >= 0.
    """
    text = os.environ.get(HOURS_ENV)
    if not text:
        return DEFAULT_MAX_HOURS * 3600.0
    value = _number(text, math.nan)
    if not value >= 0.0:
        raise ConfigError(f"{HOURS_ENV}={text!r} must be a number of hours >= 0 (0 = no bound)")
    return math.inf if value == 0.0 else value * 3600.0


def _what_to_change(size: RunSize) -> str:
    return (
        f"{size.steps:.4g} control ticks (scenario.duration / scenario.control_dt) × "
        f"{size.joints} joint(s)"
        + (f", an actuator delay line of {size.delay_ticks:.4g} ticks" if size.delay_ticks else "")
        + "; shorten --duration / scenario.duration, raise scenario.control_dt or lower "
        "actuator.delay_ticks"
    )


def check_run(size: RunSize, processes: int = 1) -> None:
    """Refuse a run whose memory (× ``processes`` running at once) is above the bound.

    Raises:
        ConfigError: with the estimate, the bound and what to change.
    """
    need = size.memory_bytes * max(int(processes), 1)
    bound, why = memory_limit()
    if need > bound:
        each = f" ({processes} at once)" if processes > 1 else ""
        raise ConfigError(
            f"this run would need about {format_bytes(need)} of memory{each}, more than "
            f"{why}: {_what_to_change(size)}"
            + (", or use fewer --workers or a smaller --batch" if processes > 1 else "")
            + f" (or set {MEMORY_ENV} to allow more)"
        )
    # Time: one run alone longer than the bound can never finish in it, whatever the workers.
    seconds = size.seconds
    limit = time_limit()
    if seconds > limit:
        raise ConfigError(
            f"one run would take about {format_seconds(seconds)} ({size.steps:.4g} ticks × "
            f"{size.substeps:.4g} plant substep(s)), more than the bound of "
            f"{format_seconds(limit)}: shorten the duration or lower scenario.plant_substeps "
            f"(or set {HOURS_ENV}, 0 = no bound)"
        )


def check_work(
    size: RunSize,
    runs: int,
    workers: int = 1,
    keep_logs: bool = False,
    what: str = "the work",
    batch: int = 1,
) -> float:
    """Check ``runs`` runs of ``size`` on ``workers`` processes; warn if long; return seconds.

    Args:
        size: one run's size (:func:`run_size`).
        runs: how many runs.
        workers: processes running them at once.
        keep_logs: the caller keeps every run's log until the end (a comparison does).
        what: names the work in messages ("the study", "the comparison").
        batch: runs each worker advances together (their memory is held at once).

    Raises:
        ConfigError: the memory of the runs running at once (and the kept logs) is above the
            bound, or the estimated time above ``EXOPIN_MAX_HOURS``.
    """
    runs = max(int(runs), 0)
    if runs == 0:
        return 0.0
    parallel = max(1, min(int(workers), runs))
    check_run(size, max(1, min(int(workers) * max(int(batch), 1), runs)))
    if keep_logs:
        need = size.memory_bytes * parallel + size.log_bytes * runs
        bound, why = memory_limit()
        if need > bound:
            raise ConfigError(
                f"{what} would keep about {format_bytes(need)} of run logs in memory "
                f"({runs} runs), more than {why}: {_what_to_change(size)}, or run fewer "
                f"controllers (or set {MEMORY_ENV} to allow more)"
            )
    each = max(1, min(int(batch), math.ceil(runs / parallel)))  # as run_study balances them
    seconds = math.ceil(runs / parallel) * size.seconds_in_batch(each)
    detail = (
        f"{runs} run(s) of {size.steps:.4g} ticks × {size.substeps:.4g} plant substep(s) on "
        f"{parallel} worker(s)"
    )
    limit = time_limit()
    if seconds > limit:
        raise ConfigError(
            f"{what} would take about {format_seconds(seconds)} ({detail}), more than the bound "
            f"of {format_seconds(limit)}: use fewer samples, controllers or trajectories, a "
            f"shorter duration or fewer plant substeps, more workers (--scheduler), or set "
            f"{HOURS_ENV} (0 = no bound)"
        )
    if seconds > LONG_WORK_S:
        warnings.warn(
            f"{what} will take about {format_seconds(seconds)} ({detail}; an estimate within a "
            "factor of two)",
            LongWorkWarning,
            stacklevel=2,
        )
    return seconds


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def cap_workers(workers: int | None, jobs: int | None = None, option: str = "--workers") -> int:
    """The processes to start for ``workers`` requested and ``jobs`` to do.

    None means one per core. More than the cores is capped at the cores (with a warning: the
    extra processes would only compete for them and each costs about 200 MB); more than the jobs
    is capped at the jobs.

    Raises:
        ConfigError: ``workers`` is not an integer >= 1.
    """
    cores = available_cores()
    if workers is None:
        count = cores
    else:
        count = check_workers(workers, option)
        if count > cores:
            warnings.warn(
                f"{option} {count} is more than the {cores} core(s) of this machine; using "
                f"{cores} (more processes would only compete for the cores)",
                LongWorkWarning,
                stacklevel=2,
            )
            count = cores
    if jobs is not None:
        count = min(count, max(int(jobs), 1))
    return max(count, 1)


def check_batch(batch: Any, option: str = "--batch") -> int:
    """``batch`` (runs advanced together by one closed loop) as an int >= 1.

    Raises:
        ConfigError: it is not a whole number >= 1.
    """
    try:
        ok = not isinstance(batch, bool) and int(batch) == batch and batch >= 1
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigError(
            f"{option} must be at least 1, got {batch!r} (a whole number of runs advanced "
            "together; the results do not depend on it)"
        )
    return int(batch)


def check_workers(workers: Any, option: str = "--workers") -> int:
    """``workers`` as an int, checked to be a whole number >= 1.

    Raises:
        ConfigError: it is not.
    """
    try:
        ok = not isinstance(workers, bool) and int(workers) == workers and workers >= 1
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigError(
            f"{option} must be at least 1, got {workers!r} (a whole number of processes; "
            f"default: one per core, {available_cores()} here)"
        )
    return int(workers)


def check_comparison(
    config: Mapping[str, Any], runs: int, workers: int | None = None, what: str = "the comparison"
) -> float:
    """:func:`check_work` for ``runs`` runs of ``config`` whose logs are all kept (a comparison).

    Args:
        config: a validated configuration (its robot is built, cached, for the joint count).
        runs: the runs (controllers × trajectories).
        workers: ``--workers`` (None: one per core); capped as :func:`cap_workers` does.
        what: names the work in messages.

    Returns:
        The estimated wall time [s].

    Raises:
        ConfigError: the work is above a bound, or ``workers`` is below 1.
    """
    from exopin.scenario import build_robot

    robot = build_robot(config)
    cores = available_cores()
    count = cores if workers is None else min(check_workers(workers), cores)
    return check_work(run_size(config, robot.n), runs, count, keep_logs=True, what=what)
