"""A Monte Carlo study: controllers × trajectories × sampled scenarios, run anywhere, resumable.

A study is a pure function of its inputs (:meth:`Study.inputs`): the robot's URDF, the
trajectories, the base configuration, the impedance, the study seed and sample distribution, and
the code, fix every run's result, whatever executes it (:mod:`.executor`) and in whatever order.
Every controller sees the same samples, so comparisons are paired. With an output directory the
study keeps a journal that records those inputs (:mod:`.journal`) and resumes only a journal made
with the same ones.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib.metadata
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import exopin
from exopin.control import TabulatedImpedance
from exopin.io.config import require
from exopin.model.robot import default_urdf, repo_root
from exopin.reference.files import READERS
from exopin.scenario import (
    build_impedance,
    build_reference,
    build_robot,
    build_world,
    impedance_table,
    uses_impedance,
)
from exopin.scenario.nominal import resolve_path
from exopin.simulation.resources import check_work, run_size
from exopin.studies.executor import Backend, InlineBackend
from exopin.studies.journal import Journal
from exopin.studies.runs import (
    DEFAULT_BATCH,
    RunResult,
    RunSpec,
    balanced_batch,
    batches,
    evaluate_batch,
)
from exopin.studies.sampling import Sample, ScenarioDistribution, draw_samples

#: Bump when the meaning of a stored run or the components of :meth:`Study.inputs` change
#: (invalidates older study directories). 2: the journal records the inputs of its runs.
STUDY_FORMAT = 2

#: The libraries whose version is an input of every run (their numerics are the results').
LIBRARIES = ("numpy", "scipy", "pin")

#: ``progress(done, running, waiting)``: runs finished (with those from the journal), executing,
#: and not started; called at the start and after every finished run.
Progress = Callable[[int, int, int], None]


@dataclass(frozen=True, eq=False)
class Study:
    """The definition of a study.

    Attributes:
        config: the base configuration (validated, :func:`exopin.io.config.load_config`); its
            ``scenario.seed`` and ``scenario.trajectory`` are replaced per sample and run.
        controllers: controller names.
        samples: the number of sampled scenarios N.
        seed: the study seed (root of every sample's draws).
        trajectories: the references, each run on every sample.
        distribution: the sample distribution.
        stream: the sample stream (``"study"``; the tuning uses ``"train"`` and ``"test"``).
        impedance_file: a designed impedance ``.npz`` (None: the certified default design).
    """

    config: Mapping[str, Any]
    controllers: tuple[str, ...]
    samples: int
    seed: int = 0
    trajectories: tuple[str, ...] = ("natural", "second")
    distribution: ScenarioDistribution = field(default_factory=ScenarioDistribution)
    stream: str = "study"
    impedance_file: str | None = None

    def __post_init__(self):
        require(int(self.samples) >= 1, f"--samples must be at least 1, got {self.samples}")
        require(bool(self.controllers), "a study needs at least one controller")
        require(bool(self.trajectories), "a study needs at least one trajectory")
        twice = sorted({c for c in self.controllers if self.controllers.count(c) > 1})
        require(
            not twice,
            f"controller {', '.join(twice)} is listed twice; give each controller once",
        )
        check_distinct_trajectories(self.trajectories)

    def inputs(self, impedance: Mapping[str, TabulatedImpedance] | None = None) -> dict[str, Any]:
        """Everything a run's result depends on, as JSON values (the journal's inputs record).

        Components: ``format``; ``robot`` (the URDF's path and the SHA-256 of its contents, or an
        example-robot-data model and the package's version); ``trajectory:<name>`` for each
        trajectory (a file's path and the SHA-256 of its contents, or the reference's name);
        ``impedance_file`` (path and SHA-256, or None for the certified default);
        ``impedance:<name>`` (the SHA-256 of the tabulated impedance each trajectory runs with);
        ``config`` (the merged configuration, without the per-sample ``scenario.seed`` and the
        per-run ``scenario.trajectory``); ``seed``, ``stream`` and ``distribution``; ``exopin``
        (the version), ``source`` (:func:`source_digest`) and ``libraries`` (numpy, scipy,
        Pinocchio versions). Not the number of samples or the controllers: sample i never
        depends on them, so a study can be extended in place.

        Args:
            impedance: the tabulated impedance of each trajectory (:func:`impedance_tables`).
        """
        config = json.loads(json.dumps(dict(self.config)))
        for key in ("seed", "trajectory"):
            config.get("scenario", {}).pop(key, None)
        out: dict[str, Any] = {
            "format": STUDY_FORMAT,
            "robot": robot_input(self.config),
        }
        for trajectory in self.trajectories:
            out[f"trajectory:{trajectory}"] = trajectory_input(trajectory)
        out["impedance_file"] = (
            None if self.impedance_file is None else _file_input(Path(self.impedance_file))
        )
        for trajectory, table in sorted((impedance or {}).items()):
            digest = hashlib.sha256()
            for array in (table.Md, table.Cd, table.Kd):
                digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
            out[f"impedance:{trajectory}"] = digest.hexdigest()
        out |= {
            "config": config,
            "seed": int(self.seed),
            "stream": self.stream,
            "distribution": self.distribution.to_json(),
            "exopin": exopin.__version__,
            "source": source_digest(),
            "libraries": library_versions(),
        }
        return out

    def fingerprint(self, impedance: Mapping[str, TabulatedImpedance] | None = None) -> str:
        """SHA-256 of :meth:`inputs` (one string for ``summary.json``)."""
        payload = json.dumps(self.inputs(impedance), sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()

    def describe(self) -> dict[str, Any]:
        """The study's definition, for ``study.json`` and ``summary.json``."""
        sc = self.config["scenario"]
        return {
            "seed": int(self.seed),
            "samples": int(self.samples),
            "stream": self.stream,
            "controllers": list(self.controllers),
            "trajectories": list(self.trajectories),
            "uncertainty": float(sc["uncertainty"]),
            "uncertainty_mode": str(sc.get("uncertainty_mode", "uniform")),
            "duration_s": float(sc["duration"]),
            "distribution": self.distribution.to_json(),
            "impedance_file": self.impedance_file,
            "config": json.loads(json.dumps(dict(self.config))),
        }


def _display(path: Path) -> str:
    """A path as a message shows it: relative to the repository when inside it."""
    path = path.resolve()
    try:
        return str(path.relative_to(repo_root()))
    except ValueError:
        return str(path)


def _file_input(path: Path) -> dict[str, str]:
    """``{"file": path, "sha256": digest of its bytes}``."""
    return {"file": _display(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def robot_input(config: Mapping[str, Any]) -> dict[str, str]:
    """The robot component of :meth:`Study.inputs`, resolved as :func:`build_robot` does."""
    source = config.get("robot", {}).get("urdf")
    if source is None:
        return {"urdf": _display(default_urdf()), "sha256": _file_input(default_urdf())["sha256"]}
    text = str(source)
    path = resolve_path(text) if text.endswith(".urdf") else Path(text)
    if path.suffix.lower() == ".urdf" or path.exists() or "/" in text:
        found = _file_input(path)
        return {"urdf": found["file"], "sha256": found["sha256"]}
    try:
        version = importlib.metadata.version("example-robot-data")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a declared dependency
        version = "unknown"
    return {"model": f"example-robot-data:{text}", "version": version}


def trajectory_file(name: str) -> Path | None:
    """The file a trajectory names, or None for a named reference (as :func:`load_reference`)."""
    key = name.strip().lower()
    if key in ("natural", "second") or key.startswith(("schwartz:", "opensim:")):
        return None
    path = Path(name)
    return path if path.suffix.lower() in READERS or path.exists() else None


def trajectory_input(name: str) -> dict[str, str]:
    """A trajectory's component of :meth:`Study.inputs`: its file's contents, or its name."""
    path = trajectory_file(name)
    return {"named": name.strip().lower()} if path is None else _file_input(path)


#: Named references that are one reference under two names.
_SAME_REFERENCE = {"schwartz:free": "natural"}


def check_distinct_trajectories(trajectories: Sequence[str]) -> None:
    """Refuse a trajectory given twice: the same name (any case) or the same file.

    A duplicate would count every run of it twice and narrow the intervals, so it is refused
    rather than merged (the user may have meant another trajectory).

    Raises:
        ConfigError: two entries that resolve to the same reference.
    """
    first: dict[str, str] = {}
    for name in trajectories:
        path = trajectory_file(name)
        if path is None:
            key = name.strip().lower()
            key = "named:" + _SAME_REFERENCE.get(key, key)
        else:
            key = f"file:{path.resolve()}"
        require(
            key not in first,
            f"--trajectory gives the same reference twice ({first.get(key)!r} and {name!r}); "
            "give each trajectory once",
        )
        first[key] = name


@functools.cache
def source_digest() -> str:
    """SHA-256 over exopin's source: every ``.py`` file of the package and its shipped data.

    Computed once per process (a running study is not affected by later edits). Any edit of the
    package, a docstring included, is a change of code: a study made before is not resumed.
    """
    package = Path(exopin.__file__).resolve().parent
    files = [p for p in package.rglob("*.py") if "__pycache__" not in p.parts]
    files += [
        p
        for p in (package / "data").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    ]
    digest = hashlib.sha256()
    for path in sorted(set(files)):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


@functools.cache
def library_versions() -> dict[str, str]:
    """The versions of :data:`LIBRARIES` (``pin`` is Pinocchio's distribution)."""
    out = {}
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover - built from source
            out[name] = "unknown"
    return out


def impedance_tables(
    config: Mapping[str, Any],
    trajectories: Sequence[str],
    impedance_file: str | None = None,
) -> dict[str, TabulatedImpedance]:
    """The certified impedance on the control grid for each trajectory's gait period.

    Built once in the calling process and shipped with every run, so that every worker uses the
    very same profile (never re-designed on a worker). Trajectories of one period share a design,
    except under ``[impedance] objective = "compliant"`` (without a design file): its expected
    load comes from the gait, so each trajectory gets the design for its own gait.
    """
    from exopin.scenario.compliance import objective_of

    robot = build_robot(config)
    per_gait = impedance_file is None and objective_of(config) == "compliant"
    out: dict[str, TabulatedImpedance] = {}
    designed: dict[tuple[float, str | None], TabulatedImpedance] = {}
    dt = float(config["scenario"]["control_dt"])
    for trajectory in trajectories:
        reference = build_reference(config, robot, trajectory)
        period = reference.period
        key = (period, trajectory if per_gait else None)
        if key not in designed:
            gait = config
            if per_gait:
                gait = copy.deepcopy(config)
                gait["scenario"]["trajectory"] = trajectory
            design = build_impedance(gait, robot, period, impedance_file)
            designed[key] = impedance_table(design, period, dt)
        out[trajectory] = designed[key]
    return out


def run_specs(
    config: Mapping[str, Any],
    samples: Sequence[Sample],
    controllers: Sequence[str],
    trajectories: Sequence[str],
    impedance: Mapping[str, TabulatedImpedance] | None = None,
) -> list[RunSpec]:
    """Every run (sample × trajectory × controller), in a fixed order."""
    specs = []
    for sample in samples:
        sample_config = sample.apply(config)
        for trajectory in trajectories:
            cfg = copy.deepcopy(sample_config)
            cfg["scenario"]["trajectory"] = trajectory
            for name in controllers:
                table = impedance[trajectory] if impedance and uses_impedance(name) else None
                specs.append(RunSpec(sample.index, trajectory, name, cfg, table))
    return specs


def validate(
    config: Mapping[str, Any], trajectories: Sequence[str], streamed: bool = True
) -> tuple[str, ...]:
    """Build the base world of every trajectory (bad input fails here); return the joint names.

    ``streamed``: the study's runs keep only their measures (False for a study whose extra
    measure reads the logs, the Pareto study's), which the memory check of a run counts.
    """
    robot = build_robot(config)
    for trajectory in trajectories:
        cfg = copy.deepcopy(dict(config))
        cfg["scenario"] = {**cfg["scenario"], "trajectory": trajectory}
        build_world(cfg, robot, build_reference(cfg, robot), streamed=streamed)
    return tuple(robot.joint_names)


@dataclass(eq=False)
class StudyResult:
    """The runs of a study and how long they took.

    Attributes:
        study: the definition.
        joint_names: the robot's active joints.
        samples: the sampled scenarios.
        results: every run of the study, in the order of :func:`run_specs`.
        timing: ``wall_s``, ``runs``, ``simulated_s`` and ``throughput`` (simulated seconds per
            wall second) of the runs executed by this call, ``workers`` and ``backend``.
        fingerprint: the study's fingerprint (:meth:`Study.fingerprint`).
        previous_journal: where ``fresh`` moved the directory's old journal, or None.
    """

    study: Study
    joint_names: tuple[str, ...]
    samples: list[Sample]
    results: list[RunResult]
    timing: dict[str, Any]
    fingerprint: str = ""
    previous_journal: str | None = None

    def grouped(self) -> dict[tuple[str, str], list[RunResult]]:
        """The runs of each (trajectory, controller)."""
        out: dict[tuple[str, str], list[RunResult]] = {}
        for r in self.results:
            out.setdefault((r.trajectory, r.controller), []).append(r)
        return out


def run_study(
    study: Study,
    out_dir: str | Path | None = None,
    backend: Backend | None = None,
    progress: Progress | None = None,
    fresh: bool = False,
    batch: int = DEFAULT_BATCH,
) -> StudyResult:
    """Run every run of ``study`` not yet in ``out_dir``'s journal.

    Args:
        study: the definition.
        out_dir: the study directory (journal and resume); None keeps nothing on disk.
        backend: where runs execute (default: this process).
        progress: called with (done, running, waiting) at the start and after each run.
        fresh: start again in ``out_dir``: its old journal is moved aside (``runs.old.jsonl``),
            not resumed (:mod:`.journal`).
        batch: runs per batch of the closed loop at most (:func:`~exopin.studies.runs.batches`;
            fewer when the work would not fill every worker): the backend ships batches, not
            runs. The results do not depend on it.

    Raises:
        ConfigError: bad input (before any run starts).
        InputsChanged: ``out_dir`` holds a journal made with other inputs (nothing is written).
    """
    config = study.config
    joint_names = validate(config, study.trajectories)
    # Refuse work that memory or the time bound cannot hold (warn of long work) before drawing.
    check_work(
        run_size(config, len(joint_names), streamed=True),  # evaluate_batch keeps the measures
        int(study.samples) * len(study.trajectories) * len(study.controllers),
        1 if backend is None else backend.workers,
        what="the study",
        batch=batch,
    )
    samples = draw_samples(
        config, joint_names, study.seed, study.samples, study.stream, study.distribution
    )
    # Built even if no controller needs it: it is part of the inputs, so that adding an
    # impedance controller to a study directory later is an extension, not another study.
    tables = impedance_tables(config, study.trajectories, study.impedance_file)
    specs = run_specs(config, samples, study.controllers, study.trajectories, tables)
    inputs = study.inputs(tables)
    fingerprint = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    journal = None
    done: dict[str, RunResult] = {}
    if out_dir is not None:
        journal = Journal(out_dir, inputs, study.describe(), fresh=fresh)
        done = journal.load()
    todo = [s for s in specs if s.run_id not in done]
    backend = InlineBackend() if backend is None else backend
    total, finished, simulated = len(specs), len(specs) - len(todo), 0.0

    def report(count: int) -> None:
        if progress:
            running = min(backend.workers, len(todo) - count)
            progress(finished + count, running, len(todo) - count - running)

    report(0)
    start = time.perf_counter()
    count = 0
    size = balanced_batch(batch, len(todo), backend.workers)
    for _, chunk in backend.map_unordered(evaluate_batch, batches(todo, size)):
        for result in chunk:
            if journal is not None:
                journal.append(result)
            done[result.run_id] = result
            simulated += result.simulated_s
            count += 1
        report(count)
    wall = time.perf_counter() - start
    timing = {
        "runs": len(todo),
        "wall_s": wall,
        "simulated_s": simulated,
        "throughput": simulated / wall if wall > 0 and todo else None,
        "workers": backend.workers,
        "backend": backend.name,
        "batch": size,
        "total_runs": total,
    }
    results = [done[s.run_id] for s in specs]
    previous = None if journal is None or journal.previous is None else str(journal.previous)
    return StudyResult(study, joint_names, samples, results, timing, fingerprint, previous)
