"""Fair automatic tuning of the inner-loop gains: one optimiser, one budget, one objective for all.

The paper's baselines were "tuned to optimize their performance" by hand; a fair comparison
needs one procedure and one budget (docs/method/metrics.md#fair-comparison). Here every inner
controller gets exactly the same treatment:

- **What is tuned**: 2–4 scalar multipliers per controller, each scaling one group of gains of
  the common ω_c = 25 rad/s rule evaluated with each joint's own scales (:data:`RULE_GAINS`,
  :mod:`exopin.scenario.gains`), log-uniform in [×0.25, ×4] (:data:`SEARCH_SPACES`); the
  multipliers are what the tuned configuration stores, so they carry over to a robot of another
  size. Only inner-loop gains: the impedance stays the certified design, since tuning it against
  tracking error would simply stiffen it.
- **On which variant**: the impedance variant (IMP-ASMC, IMP-SMC, IMP-CTC; ASTSM, which runs
  inside the fixed impedance): the paper's claims are about the impedance controllers, and inside
  the impedance loop the inner controller tracks θ_r, whose derivatives carry the patient's
  torque; the pure variants share the tuned gains.
- **Objective** (:class:`Objective`, the same for all, weights stated there): RMS tracking error
  against the reference each controller tracks (θ_r), RMS interaction torque τ_e and control
  effort (RMS τ and the total variation of τ per second), each averaged over the joints and the
  training runs; a diverged run costs a large finite penalty, a saturating run an added one.
- **Optimiser and budget**: Optuna's TPE sampler (multivariate), seeded, with the rule itself as
  the first trial; the same number of trials, the same sampler seed and the same training
  samples (stream ``"train"`` of :mod:`exopin.studies.sampling`, short runs of a few gait cycles)
  for every controller, so the same number of simulations.
- **Held-out evaluation**: the rule and the tuned gains on other samples (stream ``"test"``),
  with full-length runs.

Multipliers are rounded to 3 significant digits before a trial is simulated, so the multipliers
written to the tuned configuration are exactly those that were evaluated.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from exopin.errors import ConfigError
from exopin.io.config import require
from exopin.scenario.gains import ABSOLUTE_KEYS
from exopin.simulation.resources import DEFAULT_BATCH, check_batch
from exopin.studies.executor import Backend, InlineBackend
from exopin.studies.extra import import_studies_module
from exopin.studies.montecarlo import impedance_tables, run_specs, validate
from exopin.studies.objective import Objective
from exopin.studies.runs import RunResult, balanced_batch, batches, evaluate_batch
from exopin.studies.sampling import Sample, draw_samples

#: The rule the multipliers scale, as a ``[controllers.<name>]`` table: every multiplier 1, i.e.
#: each controller's ω_c = 25 rad/s rule evaluated with each joint's own scales
#: (:mod:`exopin.scenario.gains`; ``configs/rule_gains.toml``).
RULE_GAINS: dict[str, dict[str, Any]] = {}


@dataclass(frozen=True)
class GainGroup:
    """One tuned multiplier: the gains it scales and its log-uniform range."""

    name: str
    keys: tuple[str, ...]
    low: float = 0.25
    high: float = 4.0


#: The search space of each inner controller (every range ×0.25 … ×4, log-uniform).
SEARCH_SPACES: dict[str, tuple[GainGroup, ...]] = {
    "asmc": (
        GainGroup("Gamma", ("Gamma",)),  # Γ of eq 15 [N·m·s/rad]
        GainGroup("lambda", ("lambda1", "lambda2")),  # the sliding surface of eq 9
        GainGroup("rho", ("rho",)),  # adaptation rates of eq 17
        GainGroup("phi", ("phi",)),  # tanh width of sgn(S) [rad/s]
    ),
    "smc": (GainGroup("Lambda_s", ("Lambda_s",)), GainGroup("K", ("K",))),
    "ctc": (GainGroup("Kp", ("Kp",)), GainGroup("Kv", ("Kv",))),
    "astsm": (
        GainGroup("Lambda", ("Lambda",)),  # sliding surface
        GainGroup("alpha", ("alpha0", "alpha_min")),  # super-twisting gain α and its floor
        GainGroup("epsilon", ("epsilon",)),  # β = 2εα + λ + 4ε²
        GainGroup("mu", ("mu",)),  # the adaptation's target band on |s| [rad/s]
    ),
}

RULE_GAINS.update(
    {name: {key: 1.0 for g in space for key in g.keys} for name, space in SEARCH_SPACES.items()}
)

#: The variant each inner controller is tuned on (see the module docstring).
TUNED_VARIANT = {"asmc": "imp-asmc", "smc": "imp-smc", "ctc": "imp-ctc", "astsm": "astsm"}


def _round(x: float, digits: int) -> float:
    return float(f"{x:.{digits}g}")


def gains_table(name: str, multipliers: Mapping[str, float]) -> dict[str, Any]:
    """The ``[controllers.<name>]`` table of ``multipliers`` (by group name; 1 for the rule).

    Each group's multiplier, rounded to 3 significant digits, is written to every key of the
    group: the table's values are the multipliers themselves (:mod:`exopin.scenario.gains`).
    """
    if name not in SEARCH_SPACES:
        raise ConfigError(f"unknown inner controller {name!r}; choose from asmc, smc, ctc, astsm")
    return {
        key: _round(float(multipliers.get(group.name, 1.0)), 3)
        for group in SEARCH_SPACES[name]
        for key in group.keys
    }


@dataclass(frozen=True)
class TuningSettings:
    """The budget and the samples, the same for every controller.

    Attributes:
        trials: optimiser trials per controller (the first is the rule itself).
        train_samples: training scenarios (stream ``"train"``); each trial runs every one on
            every trajectory, so a controller's budget is trials × train_samples × trajectories
            simulations.
        test_samples: held-out scenarios (stream ``"test"``).
        train_duration: simulated time of a training run [s] (3.3 s: three 1.1 s cycles).
        test_duration: of a held-out run [s] (None: the configuration's, 10 s by default).
        trajectories: the references of every run.
        seed: the seed of the samples and of the optimiser's sampler.
        startup_trials: TPE's random trials before it models the objective.
    """

    trials: int = 32
    train_samples: int = 8
    test_samples: int = 8
    train_duration: float = 3.3
    test_duration: float | None = None
    trajectories: tuple[str, ...] = ("natural", "second")
    seed: int = 0
    startup_trials: int = 10
    batch: int = DEFAULT_BATCH

    def __post_init__(self):
        check_budget(self)


def check_budget(settings) -> None:
    """The checks a tuning and a Pareto study share: batch, trials, samples, training duration.

    Raises:
        ConfigError: naming the option that is out of range.
    """
    check_batch(settings.batch)
    require(settings.trials >= 1, f"--trials must be at least 1, got {settings.trials}")
    require(settings.train_samples >= 1, "--train-samples must be at least 1")
    require(settings.test_samples >= 1, "--test-samples must be at least 1")
    require(settings.train_duration > 0.0, "--train-duration must be positive [s]")


@dataclass(eq=False)
class ControllerTuning:
    """The outcome for one inner controller.

    Attributes:
        name: the inner controller; variant: the controller that was simulated.
        multipliers: the best multipliers (rounded as evaluated); gains: the tuned table.
        train_rule, train_tuned: training cost of the rule and of the tuned gains.
        test_rule, test_tuned: held-out cost of the rule and of the tuned gains.
        test_terms: held-out means of the objective's terms (and divergences), rule and tuned.
        simulations: training simulations spent (the budget).
        history: every trial's multipliers and cost, in order.
    """

    name: str
    variant: str
    multipliers: dict[str, float]
    gains: dict[str, Any]
    train_rule: float
    train_tuned: float
    test_rule: float
    test_tuned: float
    test_terms: dict[str, dict[str, float]]
    simulations: int
    history: list[dict[str, Any]] = field(default_factory=list)


class _Evaluator:
    """Costs of gains on fixed samples: the runs go through the study's backend."""

    def __init__(self, config, name, samples: list[Sample], duration, settings, tables, backend):
        self.name, self.variant = name, TUNED_VARIANT[name]
        self.batch = settings.batch
        self.config = copy.deepcopy(dict(config))
        self.config["scenario"] = {**self.config["scenario"], "duration": float(duration)}
        self.samples, self.settings, self.tables, self.backend = samples, settings, tables, backend

    def results(self, gains: Mapping[str, Any]) -> list[RunResult]:
        cfg = copy.deepcopy(self.config)
        # the tuned multipliers replace the table; its scale-free keys (ASMC's q, sgn,
        # anti_windup) stay as configured
        kept = {
            k: v
            for k, v in cfg.get("controllers", {}).get(self.name, {}).items()
            if k in ABSOLUTE_KEYS[self.name]
        }
        cfg["controllers"] = {
            **cfg.get("controllers", {}),
            self.name: {**kept, **copy.deepcopy(gains)},
        }
        specs = run_specs(
            cfg, self.samples, [self.variant], self.settings.trajectories, self.tables
        )
        size = balanced_batch(self.batch, len(specs), self.backend.workers)
        done = {
            r.run_id: r
            for _, chunk in self.backend.map_unordered(evaluate_batch, batches(specs, size))
            for r in chunk
        }
        return [done[spec.run_id] for spec in specs]


def tune_controller(
    name: str,
    config: Mapping[str, Any],
    settings: TuningSettings | None = None,
    objective: Objective | None = None,
    backend: Backend | None = None,
    progress: Callable[[str, int, float], None] | None = None,
) -> ControllerTuning:
    """Tune the multipliers of inner controller ``name`` (see the module docstring).

    Args:
        name: ``asmc``, ``smc``, ``ctc`` or ``astsm``.
        config: the base configuration (its ``[controllers]`` tables are replaced by the rule).
        settings: budget and samples (default :class:`TuningSettings`).
        objective: the objective (default :class:`Objective`).
        backend: where the simulations run (default: this process).
        progress: called with (name, trials done, best cost so far) after every trial.
    """
    optuna = import_studies_module("optuna", "tuning the inner controllers (exopin tune)")

    if name not in SEARCH_SPACES:
        raise ConfigError(f"unknown inner controller {name!r}; choose from asmc, smc, ctc, astsm")
    settings = settings or TuningSettings()
    objective = objective or Objective()
    backend = backend or InlineBackend()
    joints = validate(config, settings.trajectories)
    train = draw_samples(config, joints, settings.seed, settings.train_samples, "train")
    test = draw_samples(config, joints, settings.seed, settings.test_samples, "test")
    tables = impedance_tables(config, settings.trajectories)
    train_eval = _Evaluator(config, name, train, settings.train_duration, settings, tables, backend)
    test_duration = settings.test_duration or float(config["scenario"]["duration"])
    test_eval = _Evaluator(config, name, test, test_duration, settings, tables, backend)

    space = SEARCH_SPACES[name]
    distributions = {
        g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=True) for g in space
    }
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=settings.seed, n_startup_trials=settings.startup_trials, multivariate=True
        )
    study = optuna.create_study(direction="minimize", sampler=sampler)
    study.enqueue_trial({g.name: 1.0 for g in space})
    history = []
    for i in range(settings.trials):
        trial = study.ask(distributions)
        multipliers = {k: _round(v, 3) for k, v in trial.params.items()}
        cost = objective.cost(train_eval.results(gains_table(name, multipliers)))
        study.tell(trial, cost)
        history.append({"trial": i, "multipliers": multipliers, "cost": cost})
        if progress:
            progress(name, i + 1, min(h["cost"] for h in history))
    best = min(history, key=lambda h: (h["cost"], h["trial"]))
    # the scale-free keys of the configured table (ASMC's q, sgn, anti_windup) go with the gains
    kept = {
        k: v
        for k, v in config.get("controllers", {}).get(name, {}).items()
        if k in ABSOLUTE_KEYS[name]
    }
    rule = gains_table(name, {})
    tuned = {**kept, **gains_table(name, best["multipliers"])}
    test_rule = objective.summary(test_eval.results(rule))
    test_tuned = objective.summary(test_eval.results(tuned))
    return ControllerTuning(
        name=name,
        variant=TUNED_VARIANT[name],
        multipliers=best["multipliers"],
        gains=tuned,
        train_rule=history[0]["cost"],
        train_tuned=best["cost"],
        test_rule=test_rule["cost"],
        test_tuned=test_tuned["cost"],
        test_terms={"rule": test_rule, "tuned": test_tuned},
        simulations=settings.trials * len(train) * len(settings.trajectories),
        history=history,
    )


def tuned_config_text(
    tunings: Sequence[ControllerTuning],
    settings: TuningSettings,
    objective: Objective,
    command: str = "python scripts/tune.py",
) -> str:
    """The tuned gains as a configuration the simulator reads (``--config FILE.toml``)."""
    import tomlkit

    doc = tomlkit.document()
    o = objective
    header = [
        f"Inner-loop gains tuned by `{command}` (exopin.studies.tuning): every controller the same "
        "way.",
        f"Optuna TPE (multivariate), sampler seed {settings.seed}, {settings.trials} trials "
        "(the first: the ω_c = 25 rad/s rule);",
        f"each trial = {settings.train_samples} training samples × "
        f"{len(settings.trajectories)} trajectories ({', '.join(settings.trajectories)}) × "
        f"{settings.train_duration:g} s runs; held-out: {settings.test_samples} other samples.",
        "Tuned on the impedance variant (imp-asmc, imp-smc, imp-ctc, astsm); pure ones share it.",
        f"J = {o.w_error:g}/deg·RMS e_track + {o.w_interaction:g}/(N·m)·RMS τ_e + "
        f"{o.w_torque:g}/(N·m)·RMS τ + {o.w_chattering:g}/(N·m/s)·TV(τ)/s",
        f"(joint means, after the first cycle); diverged run J = {o.divergence_penalty:g}, "
        f"saturating (> {o.saturation_limit:.0%} of ticks) +{o.saturation_penalty:g}.",
    ]
    for line in header:
        doc.add(tomlkit.comment(line))
    controllers = tomlkit.table(is_super_table=True)
    for t in tunings:
        table = tomlkit.table()
        mult = ", ".join(f"{k} ×{v:g}" for k, v in t.multipliers.items())
        table.add(tomlkit.comment(f"tuned on {t.variant}: {mult}; {t.simulations} simulations"))
        table.add(
            tomlkit.comment(
                f"J train {t.train_rule:.4g} (rule) -> {t.train_tuned:.4g}; "
                f"held-out {t.test_rule:.4g} -> {t.test_tuned:.4g}"
            )
        )
        for key, value in t.gains.items():
            if isinstance(value, dict):
                inline = tomlkit.inline_table()
                inline.update(value)
                table.add(key, inline)
            else:
                table.add(key, value)
        controllers.add(t.name, table)
    doc.add("controllers", controllers)
    return tomlkit.dumps(doc)
