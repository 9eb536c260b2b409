r"""Pareto fronts of every controller under ideal and realistic drives: no weight tilts them.

The single-objective tuning (:mod:`exopin.studies.tuning`) picks one point on each controller's
trade-off between tracking, interaction and torque smoothness, and the comparison moves with the
weights. Here every controller gets its whole front, the same way:

- **Controllers**: all seven (:data:`CONTROLLERS`), each tuned on itself (a pure variant and its
  impedance variant get separate fronts), in the **search space of today's tuning**: the
  multipliers of the ω_c = 25 rad/s rule of its inner controller, log-uniform in [×0.25, ×4]
  (:data:`exopin.studies.tuning.SEARCH_SPACES`), rounded to 3 significant digits before a trial is
  simulated; the rule itself is the first trial.
- **Objectives** (:data:`OBJECTIVES`, all minimised; joint means of one run after the first
  cycle, averaged over the training runs):

  1. *tracking*: RMS(θ − θ_track) [deg] against what each controller tracks (θ_r inside the
     impedance, θ_d for the pure variants), as :class:`exopin.studies.objective.Objective`;
  2. *interaction*: RMS τ_e [N·m];
  3. *smoothness*: the total variation per second of the **commanded** torque, clipped at the
     effort limits, TV(τ_cmd)/T = mean_k |τ_cmd,k+1 − τ_cmd,k| / dt [N·m/s]
     (:func:`command_smoothness`): the mean slew rate the drive is asked for, in the unit of a
     drive's rate limit (``[actuator] rate_limit``). The command, not the delivered torque: a
     rate-limited drive smooths what it delivers, and a drive engineer judges what it is asked.

- **Constraints**, not penalties (``optuna.Trial.set_constraint``, feasible when every value is
  ≤ 0, :func:`constraints`): (a) saturation: averaged over the runs, the largest share of ticks
  a joint's command spends at its effort limit exceeds ``saturation_limit`` (1 %, the threshold
  of today's objective); (b) a safety stop (:mod:`exopin.control.supervisor`) or a divergence in
  any run. An infeasible trial is never on a front.
- **Optimiser**: Optuna's TPE sampler in its multi-objective form (multivariate, seeded, with
  the trials' constraints), not NSGA-II. Reason: the budget is a few tens of trials per
  controller; NSGA-II with a population of that size runs a handful of generations, close to
  random search, while TPE models the trials after its start-up trials; and it is the sampler of
  today's single-objective tuning. Measured with ``exopin tune --pareto --controller
  imp-asmc,imp-smc,asmc --gait natural --drive ideal`` (40 trials, 6 training samples, seed 0)
  and the same with ``--sampler nsga2`` (population 10): held-out hypervolumes TPE 0.666,
  0.506, 0.602 against NSGA-II 0.665, 0.428, 0.599 for IMP-ASMC, IMP-SMC, ASMC: level on two,
  TPE ahead on the third.
- **Budget**: the same trials, sampler seed and training samples (stream ``"train"`` of
  :mod:`exopin.studies.sampling`) for every controller, per gait and drive, through the batched
  closed loop (:func:`exopin.studies.runs.evaluate_batch`).
- **Held-out fronts**: every feasible non-dominated training trial is run on other samples
  (stream ``"test"``); a point whose held-out runs break a constraint is dropped from the
  held-out front. A controller's front is the non-dominated set of the held-out means.
- **Hypervolume** against one reference point for every controller, gait and drive,
  :data:`REFERENCE` = (2°, 20 N·m, 2·10⁴ N·m/s): each objective is divided by its reference value,
  so the hypervolume is the share of the box [0, r] the front dominates (0 … 1). Bootstrap 95 %
  intervals over the held-out samples: the samples are resampled with replacement (the same
  resamples for every controller of a gait and drive, so differences are paired), the mean
  objectives of each front point recomputed, and the front's hypervolume with them (percentile
  intervals, :data:`BOOTSTRAP` resamples, seeded).
- **Claims as dominance questions** (:func:`claims`), worded by the project's verdict rule
  (:func:`exopin.reports.verdicts.decide`: holds / does not hold / undecided from the interval).

Not resumable: a study is a pure function of its inputs and takes minutes; nothing is journalled,
so no stale result can be reused.
"""

from __future__ import annotations

import copy
import functools
import math
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exopin.errors import ConfigError
from exopin.io.config import require
from exopin.scenario.gains import ABSOLUTE_KEYS
from exopin.simulation.resources import DEFAULT_BATCH
from exopin.studies.executor import Backend, InlineBackend
from exopin.studies.extra import import_studies_module
from exopin.studies.hypervolume import dominated_share, hypervolume, non_dominated
from exopin.studies.montecarlo import impedance_tables, run_specs, validate
from exopin.studies.runs import RunResult, balanced_batch, batches, evaluate_batch
from exopin.studies.sampling import Sample, draw_samples
from exopin.studies.tuning import SEARCH_SPACES, _round, check_budget, gains_table

#: Every controller gets a front (each tuned on itself).
CONTROLLERS = ("imp-asmc", "asmc", "imp-smc", "smc", "imp-ctc", "ctc", "astsm")
#: The objectives, all minimised.
OBJECTIVES = ("tracking_deg", "interaction_nm", "smoothness_nm_s")
#: The short names of the objectives (``--bound smoothness<=2000``) and their units.
SHORT = {
    "tracking": "tracking_deg",
    "interaction": "interaction_nm",
    "smoothness": "smoothness_nm_s",
}
UNITS = {"tracking_deg": "deg", "interaction_nm": "N·m", "smoothness_nm_s": "N·m/s"}
#: The common reference point of the hypervolume, and the scale of each objective.
REFERENCE = (2.0, 20.0, 2.0e4)
#: "A front dominates another": more than this share of the other's points are dominated.
DOMINANCE_SHARE = 0.95
#: Bootstrap resamples of the held-out samples.
BOOTSTRAP = 1000
#: The preferences ``--prefer`` picks a front point by: the objective it minimises.
PREFERENCES = {
    "accurate": "tracking_deg",
    "compliant": "interaction_nm",
    "smooth": "smoothness_nm_s",
}
#: The drives: a name, and the file of its ``[actuator]`` table (None: the configuration's own,
#: ideal by default). ``realistic`` is configs/drive_realistic.toml of the source checkout.
DRIVE_FILES = {"ideal": None, "realistic": "configs/drive_realistic.toml"}
#: The source checkout (the folder of pyproject.toml).
ROOT = Path(__file__).resolve().parents[3]
#: The metric :func:`command_smoothness` adds to a run's metrics.
SMOOTHNESS_KEY = "command_tv_nm_s"


def command_smoothness(log: Any) -> dict[str, list[float]]:
    """TV per second of the commanded torque clipped at the limits, per joint [N·m/s] (steady).

    ``log`` is a finished run's :class:`~exopin.simulation.log.RunLog`; the window is that of
    :func:`exopin.simulation.metrics.compute_metrics` (after the first cycle; all of a shorter
    run).
    """
    steady = log.steady()
    if steady.sum() < 2:
        steady = np.ones_like(steady)
    limit = np.asarray(log.effort_limit, dtype=float)
    cmd = np.clip(log.tau_cmd[steady], -limit, limit)
    tv = np.mean(np.abs(np.diff(cmd, axis=0)), axis=0) / log.dt
    return {SMOOTHNESS_KEY: [float(x) for x in tv]}


_evaluate = functools.partial(evaluate_batch, extra_metrics=command_smoothness)


@dataclass(frozen=True)
class ParetoSettings:
    """The budget, the samples and the questions' levels, the same for every controller.

    Attributes:
        trials: optimiser trials per controller, gait and drive (the first is the rule).
        train_samples: training scenarios (stream ``"train"``); one run per sample and trial.
        test_samples: held-out scenarios (stream ``"test"``), for every front point.
        train_duration, test_duration: simulated time of a training / held-out run [s].
        seed: the seed of the samples, of the sampler and of the bootstrap.
        startup_trials: TPE's random trials before it models the objectives.
        bootstrap: resamples of the held-out samples for the intervals.
        saturation_limit: the mean over runs of the largest share of ticks at a limit allowed.
        smoothness_level: "at equal smoothness": each front's best tracking among its points
            with smoothness ≤ this [N·m/s].
        tracking_level: "at equal tracking": each front's lowest interaction among its points
            with tracking ≤ this [deg] (the paper's 0.5° target).
        sampler: ``"tpe"`` (multi-objective TPE, the default) or ``"nsga2"`` (for comparison).
        batch: runs one closed loop advances together (results do not depend on it).
    """

    trials: int = 40
    train_samples: int = 6
    test_samples: int = 8
    train_duration: float = 3.3
    test_duration: float = 5.5
    seed: int = 0
    startup_trials: int = 10
    bootstrap: int = BOOTSTRAP
    saturation_limit: float = 0.01
    smoothness_level: float = 2000.0
    tracking_level: float = 0.5
    sampler: str = "tpe"
    batch: int = DEFAULT_BATCH

    def __post_init__(self):
        check_budget(self)
        require(self.test_duration > 0.0, "--test-duration must be positive [s]")
        require(self.bootstrap >= 1, f"--bootstrap must be at least 1, got {self.bootstrap}")
        require(self.smoothness_level > 0.0, "--smoothness-level must be positive [N·m/s]")
        require(self.tracking_level > 0.0, "--tracking-level must be positive [deg]")
        require(self.sampler in ("tpe", "nsga2"), f"--sampler {self.sampler!r}: tpe or nsga2")


@dataclass(eq=False)
class Front:
    """One controller's tuning on one gait under one drive, and its held-out front.

    Attributes:
        controller, gait, drive: what was tuned where.
        trials: every trial in order: ``multipliers``, ``objectives`` (training means),
            ``constraints`` (≤ 0 feasible: saturation excess, stopped or diverged runs) and
            ``feasible``.
        front: the trial indices of the feasible non-dominated training trials.
        test: held-out objectives per front point and sample, (P, S, 3).
        test_feasible: whether each front point's held-out runs were all feasible, (P,).
        simulations: training simulations spent (the budget) and held-out ones.
        wall_s: wall time of the tuning and the held-out runs [s].
    """

    controller: str
    gait: str
    drive: str
    trials: list[dict[str, Any]]
    front: list[int]
    test: np.ndarray
    test_feasible: np.ndarray
    simulations: dict[str, int]
    wall_s: float = 0.0
    kept: dict[str, Any] = field(default_factory=dict)

    @property
    def inner(self) -> str:
        """The inner controller whose gains are tuned (``imp-asmc`` → ``asmc``)."""
        return self.controller.removeprefix("imp-")

    def test_means(self) -> np.ndarray:
        """Held-out mean objectives of each front point, (P, 3) (NaN for a dropped point)."""
        means = self.test.mean(axis=1) if self.test.size else np.zeros((0, 3))
        means[~self.test_feasible] = np.nan
        return means

    def held_out_front(self) -> list[int]:
        """Indices into :attr:`front` of the held-out front (feasible, non-dominated means)."""
        means = self.test_means()
        return [int(i) for i in np.flatnonzero(non_dominated(means))] if len(means) else []

    def gains(self, point: int) -> dict[str, Any]:
        """The ``[controllers.<inner>]`` table of front point ``point`` (index into front)."""
        trial = self.trials[self.front[point]]
        return {**self.kept, **gains_table(self.inner, trial["multipliers"])}


def run_objectives(result: RunResult) -> np.ndarray:
    """The three objectives of one run (joint means; NaN when it diverged)."""
    if result.diverged:
        return np.full(3, math.nan)
    m = result.metrics
    return np.array(
        [
            np.mean(m["rms_error_steady_deg"]),
            np.mean(m["interaction_rms_nm"]),
            np.mean(m[SMOOTHNESS_KEY]),
        ]
    )


def saturation(results: Sequence[RunResult]) -> float:
    """The mean over runs of the largest share of ticks a joint's command is at its limit.

    A diverged run counts as 1.
    """
    return float(
        np.mean(
            [1.0 if r.diverged else float(max(r.metrics["saturation_fraction"])) for r in results]
        )
    )


def constraints(results: Sequence[RunResult], saturation_limit: float) -> list[float]:
    """Optuna's constraint values of a set of runs (feasible when both are ≤ 0).

    [:func:`saturation` minus ``saturation_limit``: on average over the scenarios no joint's
    command at its limit on more than that share of the ticks (today's per-run rule of
    :class:`~exopin.studies.objective.Objective`, averaged: one hard scenario where the patient
    pulls the hip to its limit at each step does not by itself exclude gains); the number of runs
    stopped by the safety supervisor (whose own saturation rule stops a command held at the
    limit) or diverged].
    """
    stopped = sum(1 for r in results if r.diverged or r.stop is not None)
    return [saturation(results) - saturation_limit, float(stopped)]


def feasible(results: Sequence[RunResult], saturation_limit: float) -> bool:
    """Whether a set of runs meets both constraints."""
    return all(c <= 0.0 for c in constraints(results, saturation_limit))


def trial_objectives(results: Sequence[RunResult]) -> list[float]:
    """The trial's objectives: the means over its finished runs.

    When none finished, 10 × the reference point: a finite value the sampler can rank (such a
    trial is infeasible anyway).
    """
    values = np.array([run_objectives(r) for r in results])
    finished = values[~np.isnan(values).any(axis=1)]
    if len(finished) == 0:
        return [10.0 * r for r in REFERENCE]
    return [float(x) for x in finished.mean(axis=0)]


class _Runs:
    """Runs of one controller on one gait on fixed samples, for any number of gain tables."""

    def __init__(self, config, controller, gait, samples, duration, tables, backend, batch):
        self.controller, self.gait, self.samples = controller, gait, list(samples)
        self.config = copy.deepcopy(dict(config))
        self.config["scenario"] = {**self.config["scenario"], "duration": float(duration)}
        self.tables, self.backend, self.batch = tables, backend, batch
        inner = controller.removeprefix("imp-")
        configured = self.config.get("controllers", {}).get(inner, {})
        self.inner = inner
        self.kept = {k: v for k, v in configured.items() if k in ABSOLUTE_KEYS[inner]}

    def results(self, tables: Sequence[Mapping[str, Any]]) -> list[list[RunResult]]:
        """For each gain table, its run on every sample (in the samples' order)."""
        specs, owner = [], []
        for g, gains in enumerate(tables):
            cfg = copy.deepcopy(self.config)
            cfg["controllers"] = {
                **cfg.get("controllers", {}),
                self.inner: {**self.kept, **copy.deepcopy(dict(gains))},
            }
            for spec in run_specs(cfg, self.samples, [self.controller], [self.gait], self.tables):
                specs.append(spec)
                owner.append(g)
        size = balanced_batch(self.batch, len(specs), self.backend.workers)
        position = {id(s): i for i, s in enumerate(specs)}
        done: list[RunResult | None] = [None] * len(specs)
        for batch, chunk in self.backend.map_unordered(_evaluate, batches(specs, size)):
            for spec, result in zip(batch, chunk, strict=True):
                done[position[id(spec)]] = result
        out: list[list[RunResult]] = [[] for _ in tables]
        for g, result in zip(owner, done, strict=True):
            out[g].append(result)
        return out


def _sampler(optuna, settings: ParetoSettings):
    """The sampler; both read the constraints each trial sets (``Trial.set_constraint``)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if settings.sampler == "nsga2":
            population = max(4, min(50, settings.trials // 4))
            return optuna.samplers.NSGAIISampler(seed=settings.seed, population_size=population)
        return optuna.samplers.TPESampler(
            seed=settings.seed, n_startup_trials=settings.startup_trials, multivariate=True
        )


def tune_front(
    controller: str,
    config: Mapping[str, Any],
    gait: str,
    drive: str = "ideal",
    settings: ParetoSettings | None = None,
    backend: Backend | None = None,
    samples: tuple[list[Sample], list[Sample]] | None = None,
    tables: Mapping[str, Any] | None = None,
    progress: Callable[[str, int], None] | None = None,
) -> Front:
    """Tune ``controller`` on ``gait`` for three objectives and run its front on held-out samples.

    Args:
        controller: one of :data:`CONTROLLERS`.
        config: the configuration with the drive's ``[actuator]`` table in it.
        gait: the trajectory.
        drive: the drive's name (recorded).
        settings: budget and samples (default :class:`ParetoSettings`).
        backend: where the simulations run (default: this process).
        samples: (train, test) samples, drawn if None (streams ``"train"``, ``"test"``).
        tables: the impedance tabulated per trajectory, computed if None.
        progress: called with (controller, trials done) after every trial.
    """
    optuna = import_studies_module("optuna", "the Pareto tuning (exopin tune --pareto)")
    if controller not in CONTROLLERS:
        raise ConfigError(
            f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}"
        )
    settings = settings or ParetoSettings()
    backend = backend or InlineBackend()
    start = time.perf_counter()
    if samples is None:
        joints = validate(config, (gait,), streamed=False)
        samples = (
            draw_samples(config, joints, settings.seed, settings.train_samples, "train"),
            draw_samples(config, joints, settings.seed, settings.test_samples, "test"),
        )
    train, test = samples
    tables = impedance_tables(config, (gait,)) if tables is None else tables
    common = (controller, gait)
    train_runs = _Runs(config, *common, train, settings.train_duration, tables, backend,
                       settings.batch)  # fmt: skip
    test_runs = _Runs(config, *common, test, settings.test_duration, tables, backend,
                      settings.batch)  # fmt: skip
    space = SEARCH_SPACES[train_runs.inner]
    distributions = {
        g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=True) for g in space
    }
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(directions=["minimize"] * 3, sampler=_sampler(optuna, settings))
    study.enqueue_trial({g.name: 1.0 for g in space})
    trials = []
    for i in range(settings.trials):
        trial = study.ask(distributions)
        multipliers = {k: _round(v, 3) for k, v in trial.params.items()}
        results = train_runs.results([gains_table(train_runs.inner, multipliers)])[0]
        values = trial_objectives(results)
        cons = constraints(results, settings.saturation_limit)
        trial.set_constraint("saturation", cons[0])
        trial.set_constraint("stops", cons[1])
        study.tell(trial, values)
        trials.append(
            {
                "trial": i,
                "multipliers": multipliers,
                "objectives": values,
                "constraints": cons,
                "feasible": all(c <= 0.0 for c in cons),
            }
        )
        if progress:
            progress(controller, i + 1)
    ok = [t["trial"] for t in trials if t["feasible"]]
    values = np.array([trials[i]["objectives"] for i in ok]).reshape(-1, 3)
    front = [ok[i] for i in np.flatnonzero(non_dominated(values))] if ok else []
    # identical multipliers (rounded) would be the same point twice: keep the first
    unique, seen = [], set()
    for i in front:
        key = tuple(sorted(trials[i]["multipliers"].items()))
        if key not in seen:
            seen.add(key)
            unique.append(i)
    front = unique
    held = test_runs.results(
        [gains_table(train_runs.inner, trials[i]["multipliers"]) for i in front]
    )
    S = len(test)
    test_values = np.array([[run_objectives(r) for r in runs] for runs in held]).reshape(-1, S, 3)
    test_feasible = np.array([feasible(runs, settings.saturation_limit) for runs in held], bool)
    return Front(
        controller=controller,
        gait=gait,
        drive=drive,
        trials=trials,
        front=front,
        test=test_values,
        test_feasible=test_feasible,
        simulations={"train": settings.trials * len(train), "test": len(front) * S},
        wall_s=time.perf_counter() - start,
        kept=dict(train_runs.kept),
    )


# ---------------------------------------------------------------------------- the analysis


def normalised(points: np.ndarray) -> np.ndarray:
    """Objectives divided by the reference point (the reference becomes (1, 1, 1))."""
    return np.asarray(points, dtype=float) / np.asarray(REFERENCE)


def bootstrap_indices(
    samples: int, resamples: int, seed: int, key: Sequence[int] = ()
) -> np.ndarray:
    """The resampled sample indices, (resamples, samples), from ``(seed, *key)``."""
    rng = np.random.default_rng([int(seed), 17, *[int(k) for k in key]])
    return rng.integers(0, samples, size=(int(resamples), int(samples)))


def resampled_means(front: Front, indices: np.ndarray) -> np.ndarray:
    """Mean objectives of each held-out-feasible front point per resample, (B, P', 3)."""
    kept = front.test[front.test_feasible]  # (P', S, 3)
    if len(kept) == 0:
        return np.zeros((len(indices), 0, 3))
    return kept[:, indices, :].mean(axis=2).transpose(1, 0, 2)


def _interval(values: np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return math.nan, math.nan
    low, high = np.percentile(v, [2.5, 97.5])
    return float(low), float(high)


def best_within(points: np.ndarray, objective: int, bound_objective: int, level: float) -> float:
    """The lowest ``objective`` among ``points`` whose ``bound_objective`` is ≤ ``level``.

    NaN when no point is within the level (see :func:`_paired`).
    """
    if len(points) == 0:
        return math.nan
    ok = points[:, bound_objective] <= level
    return float(points[ok, objective].min()) if ok.any() else math.nan


def _paired(a, b, objective: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two fronts' values within a level, for a comparison.

    A front without a point within the level counts as the reference point's value (as bad as
    the hypervolume allows) when the other front has one; when neither has, the comparison is
    undefined (the mask returned, NaN in the quantity).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    neither = np.isnan(a) & np.isnan(b)
    ref = float(REFERENCE[objective])
    return np.where(np.isnan(a), ref, a), np.where(np.isnan(b), ref, b), neither


@dataclass
class GaitDrive:
    """Every controller's front on one gait under one drive, with its bootstrap."""

    gait: str
    drive: str
    fronts: dict[str, Front]
    indices: np.ndarray

    def means(self, name: str) -> np.ndarray:
        """Held-out means of the held-out-feasible front points of ``name``, (P', 3)."""
        f = self.fronts[name]
        return f.test[f.test_feasible].mean(axis=1) if f.test_feasible.any() else np.zeros((0, 3))

    def boot(self, name: str) -> np.ndarray:
        """Resampled means (B, P', 3) of ``name`` (cached)."""
        cache = self.__dict__.setdefault("_boot", {})
        if name not in cache:
            cache[name] = resampled_means(self.fronts[name], self.indices)
        return cache[name]

    def hypervolumes(self) -> dict[str, dict[str, float]]:
        """Per controller: the held-out front's hypervolume and its bootstrap interval."""
        out = {}
        for name in self.fronts:
            est = hypervolume(normalised(self.means(name)), (1.0, 1.0, 1.0))
            boot = self.boot_hv(name)
            low, high = _interval(boot)
            points = len(_front_of(self.means(name)))
            out[name] = {"estimate": est, "low": low, "high": high, "points": points}
        return out

    def boot_hv(self, name: str) -> np.ndarray:
        """The hypervolume of ``name``'s front in every resample, (B,) (cached)."""
        cache = self.__dict__.setdefault("_hv", {})
        if name not in cache:
            b = self.boot(name)
            cache[name] = np.array([hypervolume(normalised(p), (1.0, 1.0, 1.0)) for p in b])
        return cache[name]


def _front_of(points: np.ndarray) -> np.ndarray:
    """The non-dominated points of ``points`` (P, 3)."""
    return points[non_dominated(points)] if len(points) else points


def _quantity(label: str, estimate: float, boot: np.ndarray, n: int) -> dict[str, Any]:
    """One compared quantity with its bootstrap interval (NaN when the estimate is undefined)."""
    from exopin.reports.verdicts import interval

    low, high = (math.nan, math.nan) if math.isnan(estimate) else _interval(boot)
    return interval(label, "all joints", estimate, low, high, n)


def claims(data: GaitDrive, settings: ParetoSettings) -> list[Any]:
    """The paper's claims as dominance questions on one gait and drive, with their verdicts.

    1. IMP-ASMC's front against IMP-SMC's: (a) a larger hypervolume, the difference's interval
       above 0; (b) dominance: the share of IMP-SMC's (held-out, non-dominated) front points that
       some IMP-ASMC point dominates, its interval above :data:`DOMINANCE_SHARE`.
    2. At equal smoothness (τ_cmd TV/s ≤ ``smoothness_level``) IMP-ASMC tracks best of the
       impedance controllers: its best tracking minus each other's, every interval below 0.
    3. At equal tracking (≤ ``tracking_level``) IMP-ASMC's interaction is at most half of ASMC's:
       the ratio of the lowest interactions, its interval below 0.5.
    4. At equal tracking, impedance lowers interaction: IMP-ASMC / ASMC and IMP-SMC / SMC below 1.

    "Within a level": a front without a point there counts as the reference point's value when
    the other front has one; when neither has, the quantity is undefined (NaN: undecided).
    Claims that need a controller that did not run are left out.
    """
    from exopin.reports.verdicts import Verdict

    have = set(data.fronts)
    n = int(data.indices.shape[1])
    where = f"{data.gait} gait, {data.drive} drive, {n} held-out samples"
    tag = {"gait": data.gait, "method": f"bootstrap over held-out samples ({len(data.indices)})"}
    out = []
    if {"imp-asmc", "imp-smc"} <= have:
        a, b = data.boot_hv("imp-asmc"), data.boot_hv("imp-smc")
        hv = data.hypervolumes()
        diff = hv["imp-asmc"]["estimate"] - hv["imp-smc"]["estimate"]
        share = dominated_share(data.means("imp-asmc"), _front_of(data.means("imp-smc")))
        shares = np.array(
            [
                dominated_share(p, _front_of(q))
                for p, q in zip(data.boot("imp-asmc"), data.boot("imp-smc"), strict=True)
            ]
        )
        q = _quantity("HV(IMP-ASMC) − HV(IMP-SMC)", diff, a - b, n)
        hv_text = (
            f"HV {hv['imp-asmc']['estimate']:.4g} vs {hv['imp-smc']['estimate']:.4g}, "
            f"difference {diff:.3g} [{q['low']:.3g}, {q['high']:.3g}]"
        )
        out.append(
            Verdict.judged(
                f"IMP-ASMC's front has a larger hypervolume than IMP-SMC's ({where})",
                [q],
                0.0,
                "above",
                detail=hv_text,
                name="IMP-ASMC's front has the larger hypervolume (vs IMP-SMC)",
                **tag,
            )
        )
        d = _quantity("share of IMP-SMC's front dominated", share, shares, n)
        out.append(
            Verdict.judged(
                f"IMP-ASMC's front dominates IMP-SMC's: more than {DOMINANCE_SHARE:.0%} of "
                f"IMP-SMC's front points dominated by one of IMP-ASMC's ({where})",
                [d],
                DOMINANCE_SHARE,
                "above",
                detail=f"share {share:.2f} [{d['low']:.2f}, {d['high']:.2f}]; {hv_text}",
                name="IMP-ASMC's front dominates IMP-SMC's",
                **tag,
            )
        )
    level = settings.smoothness_level
    others = [c for c in ("imp-smc", "imp-ctc", "astsm") if c in have]
    if "imp-asmc" in have and others:

        def tracking(name, points):
            return best_within(points, 0, 2, level)

        est = {c: tracking(c, data.means(c)) for c in ("imp-asmc", *others)}
        boot = {c: np.array([tracking(c, p) for p in data.boot(c)]) for c in ("imp-asmc", *others)}
        quantities = []
        for c in others:
            ea, ec, e_neither = _paired(est["imp-asmc"], est[c], 0)
            ba, bc, b_neither = _paired(boot["imp-asmc"], boot[c], 0)
            value = math.nan if e_neither else float(ea - ec)
            quantities.append(
                _quantity(f"IMP-ASMC − {c.upper()}", value, np.where(b_neither, np.nan, ba - bc), n)
            )
        every = {c: tracking(c, data.means(c)) for c in data.fronts}
        reached = {c: v for c, v in every.items() if not math.isnan(v)}
        best = min(reached, key=reached.get) if reached else "none"
        out.append(
            Verdict.judged(
                f"at equal smoothness (τ_cmd TV ≤ {level:g} N·m/s) IMP-ASMC tracks best of the "
                f"impedance controllers ({where})",
                quantities,
                0.0,
                "below",
                detail=(
                    "best tracking within the level [deg]: "
                    + ", ".join(
                        f"{c} {v:.3g}" if not math.isnan(v) else f"{c} none"
                        for c, v in every.items()
                    )
                    + f"; best of all: {best} (none: no front point within the level)"
                ),
                name="at equal smoothness, IMP-ASMC tracks best",
                **tag,
            )
        )
    e = settings.tracking_level

    def interaction(points):
        return best_within(points, 1, 0, e)

    def ratio(a: str, b: str) -> dict[str, Any]:
        ea, eb, e_neither = _paired(interaction(data.means(a)), interaction(data.means(b)), 1)
        ba, bb, b_neither = _paired(
            [interaction(p) for p in data.boot(a)], [interaction(p) for p in data.boot(b)], 1
        )
        value = math.nan if e_neither else float(ea / eb)
        return _quantity(
            f"{a.upper()} / {b.upper()}", value, np.where(b_neither, np.nan, ba / bb), n
        )

    if {"imp-asmc", "asmc"} <= have:
        q = ratio("imp-asmc", "asmc")
        out.append(
            Verdict.judged(
                f"at equal tracking (≤ {e:g}°) IMP-ASMC's interaction is at most half of "
                f"ASMC's ({where})",
                [q],
                0.5,
                "below",
                name="at equal tracking, IMP-ASMC's interaction ≤ half of ASMC's",
                **tag,
            )
        )
    pairs = [(a, b) for a, b in (("imp-asmc", "asmc"), ("imp-smc", "smc")) if {a, b} <= have]
    if pairs:
        out.append(
            Verdict.judged(
                f"at equal tracking (≤ {e:g}°) impedance lowers interaction ({where})",
                [ratio(a, b) for a, b in pairs],
                1.0,
                "below",
                name="at equal tracking, impedance lowers interaction",
                **tag,
            )
        )
    return out


# ---------------------------------------------------------------------------- picking a point


def parse_bound(text: str) -> tuple[str, float]:
    """``"smoothness<=2000"`` → (``"smoothness_nm_s"``, 2000.0).

    Raises:
        ConfigError: not ``OBJECTIVE<=NUMBER`` with a known objective and a positive number.
    """
    m = re.fullmatch(r"\s*([a-z]+)\s*<=\s*([-+0-9.eE]+)\s*", text)
    if not m or m.group(1) not in SHORT:
        raise ConfigError(
            f"--bound {text!r} must be OBJECTIVE<=VALUE with OBJECTIVE one of "
            f"{', '.join(SHORT)} (e.g. smoothness<=2000)"
        )
    try:
        value = float(m.group(2))
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"--bound {text!r}: the value must be a positive number")
    return SHORT[m.group(1)], value


def pick(points: np.ndarray, prefer: str, bound: tuple[str, float] | None = None) -> int | None:
    """The index of the point of ``points`` (P, 3) that ``prefer`` asks for, within ``bound``.

    ``prefer`` minimises its objective (:data:`PREFERENCES`); ties go to the lower sum of the
    normalised objectives, then to the lower index. Points with a NaN are skipped; None when no
    point is within the bound.
    """
    if prefer not in PREFERENCES:
        raise ConfigError(f"--prefer {prefer!r}: choose from {', '.join(PREFERENCES)}")
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    ok = ~np.isnan(p).any(axis=1)
    if bound is not None:
        ok &= p[:, OBJECTIVES.index(bound[0])] <= bound[1]
    if not ok.any():
        return None
    k = OBJECTIVES.index(PREFERENCES[prefer])
    total = normalised(p).sum(axis=1)
    candidates = np.flatnonzero(ok)
    return int(min(candidates, key=lambda i: (p[i, k], total[i], i)))


# ---------------------------------------------------------------------------- the whole study


def drive_table(name: str) -> dict[str, Any] | None:
    """The ``[actuator]`` table of drive ``name`` (None: the configuration's own).

    ``name`` is ``ideal``, ``realistic`` (configs/drive_realistic.toml of the source checkout)
    or a TOML file with an ``[actuator]`` table (validated like any configuration).

    Raises:
        ConfigError: an unknown name, or a file that is not a valid configuration.
    """
    from exopin.io.config import load_config

    if name in DRIVE_FILES:
        rel = DRIVE_FILES[name]
        if rel is None:
            return None
        path = ROOT / rel
        if not path.is_file():
            raise ConfigError(
                f"--drive {name}: {rel} is not here ({path}); it ships with the source checkout: "
                "give its path instead (--drive ideal,PATH/drive_realistic.toml)"
            )
    else:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(
                f"--drive {name!r}: neither ideal, realistic nor a TOML file; give one of those"
            )
    return dict(load_config(path)["actuator"])


def drive_name(name: str) -> str:
    """A drive's name in outputs: ``ideal``, ``realistic`` or the file's stem."""
    return name if name in DRIVE_FILES else Path(name).stem


def with_drive(config: Mapping[str, Any], table: Mapping[str, Any] | None) -> dict[str, Any]:
    """``config`` with its ``[actuator]`` table replaced by ``table`` (None: unchanged)."""
    out = copy.deepcopy(dict(config))
    if table is not None:
        out["actuator"] = copy.deepcopy(dict(table))
    return out


def run_pareto(
    config: Mapping[str, Any],
    controllers: Sequence[str] = CONTROLLERS,
    gaits: Sequence[str] = ("natural", "second"),
    drives: Sequence[str] = ("ideal", "realistic"),
    settings: ParetoSettings | None = None,
    backend: Backend | None = None,
    progress: Callable[[str, str, str, int], None] | None = None,
) -> list[GaitDrive]:
    """Every controller's front on every gait under every drive (see the module docstring).

    The training and held-out samples are drawn once per gait from the base configuration, so
    every controller and drive sees the same scenarios; the impedance is tabulated once per gait.
    """
    settings = settings or ParetoSettings()
    backend = backend or InlineBackend()
    tables_by_drive = {d: drive_table(d) for d in drives}
    joints = validate(config, tuple(gaits), streamed=False)
    for table in tables_by_drive.values():
        validate(with_drive(config, table), tuple(gaits), streamed=False)  # a bad drive fails first
    samples = (
        draw_samples(config, joints, settings.seed, settings.train_samples, "train"),
        draw_samples(config, joints, settings.seed, settings.test_samples, "test"),
    )
    tables = impedance_tables(config, tuple(gaits))
    out = []
    for d_index, d in enumerate(drives):
        cfg = with_drive(config, tables_by_drive[d])
        for g_index, gait in enumerate(gaits):
            fronts = {}
            for c in controllers:
                fronts[c] = tune_front(
                    c, cfg, gait, drive_name(d), settings, backend, samples, tables,
                    progress=None if progress is None else
                    (lambda name, i, d=d, gait=gait: progress(drive_name(d), gait, name, i)),
                )  # fmt: skip
            indices = bootstrap_indices(
                settings.test_samples, settings.bootstrap, settings.seed, (d_index, g_index)
            )
            out.append(GaitDrive(gait, drive_name(d), fronts, indices))
    return out


def report(
    studies: Sequence[GaitDrive],
    settings: ParetoSettings,
    drives: Mapping[str, Mapping[str, Any] | None],
    prefer: Sequence[str] = tuple(PREFERENCES),
    bound: tuple[str, float] | None = None,
) -> dict[str, Any]:
    """The study as JSON values: settings, every trial, fronts, hypervolumes, verdicts, picks."""
    out: dict[str, Any] = {
        "settings": asdict(settings),
        "objectives": list(OBJECTIVES),
        "reference": dict(zip(OBJECTIVES, REFERENCE, strict=True)),
        "drives": {k: None if v is None else dict(v) for k, v in drives.items()},
        "studies": [],
    }
    for s in studies:
        hv = s.hypervolumes()
        entry = {"gait": s.gait, "drive": s.drive, "controllers": {}, "hypervolume": hv}
        for name, f in s.fronts.items():
            means = f.test_means()
            held = f.held_out_front()
            picks = {}
            for p in prefer:
                i = pick(means, p, bound)
                picks[p] = (
                    None
                    if i is None
                    else {
                        "point": i,
                        "objectives": means[i].tolist(),
                        "multipliers": f.trials[f.front[i]]["multipliers"],
                        "gains": f.gains(i),
                    }
                )
            entry["controllers"][name] = {
                "trials": f.trials,
                "front": f.front,
                "test_means": means.tolist(),
                "test_feasible": f.test_feasible.tolist(),
                "held_out_front": held,
                "simulations": f.simulations,
                "wall_s": f.wall_s,
                "picks": picks,
            }
        entry["verdicts"] = [v.to_json() for v in claims(s, settings)]
        out["studies"].append(entry)
    return out
