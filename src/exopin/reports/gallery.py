"""The gallery (``viz/``): the default scenario's figures and animation, the studies' tables.

:func:`make_gallery` writes Fig 3, 5, 6 and Table 2 of the shipped default comparison (all seven
controllers, natural gait, 10 s, seed 1; or a comparison already written by ``exopin simulate``),
the recorded Meshcat animation of IMP-ASMC on the natural gait, indexed by ``README.md``; and
:func:`study_tables` the README's tables of the robustness study (``robustness_<gait>.md``,
``robustness_verdicts.md``, from its ``summary.json``) and of the safety report
(``safety_<section>.md``, from its JSON), each kept as it is if its source is not there. Every
file's provenance is recorded in the gallery's manifest (``provenance.json``).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

#: The figures of the gallery and their captions.
FIGURES = {
    "fig3_tracking.png": "Fig 3: tracking of IMP-ASMC (θ, θ_d, θ_r) and the tracking errors "
    "θ − θ_r of IMP-ASMC, IMP-SMC, IMP-CTC and ASTSM",
    "fig5_torques.png": "Fig 5: the joint torques of IMP-ASMC against the actuator limits",
    "fig6_interaction.png": "Fig 6: interaction torques τ_e, impedance vs pure (IMP-ASMC vs ASMC, "
    "IMP-SMC vs SMC)",
}
#: The recorded animation of the gallery.
ANIMATION = "imp-asmc_natural.html"
#: The studies' tables (:func:`study_tables`) and the gallery's manifest of provenance.
STUDY_TABLES = (
    "robustness_natural.md",
    "robustness_second.md",
    "robustness_verdicts.md",
    "safety_effort.md",
    "safety_resist.md",
    "safety_start.md",
    "safety_realism.md",
    "safety_energy.md",
)
MANIFEST = "provenance.json"


def gallery_files(tables_only: bool = False) -> tuple[str, ...]:
    """The files :func:`make_gallery` (or, with ``tables_only``, :func:`study_tables`) may write."""
    names = () if tables_only else (*FIGURES, ANIMATION, "README.md")
    return (*names, *STUDY_TABLES, MANIFEST)


def make_gallery(
    out: str | Path,
    source: str | Path | None = None,
    results: str | Path = "results/gallery",
    workers: int | None = None,
    robustness: str | Path = "results/robustness",
    safety: str | Path = "results/safety.json",
    command: Sequence[str] | None = None,
    progress: Callable[[str], None] | None = None,
    emit: Callable[[str], None] = print,
) -> Path:
    """Write the gallery into ``out``: the figures, Table 2, the animation, the studies' tables.

    Args:
        out: the gallery folder.
        source: a results folder of ``exopin simulate`` to reuse (all seven controllers, or at
            least IMP-ASMC, ASMC, IMP-SMC and SMC, on the natural gait); None runs the comparison
            on the shipped defaults into ``results``.
        results: where the new runs are written.
        workers: processes of the new runs (default: one per core).
        robustness: the robustness study whose ``summary.json`` gives its tables.
        safety: the safety report's JSON that gives ``safety_*.md``.
        command: the command line recorded as the files' provenance (default ``sys.argv``).
        progress: called with each controller's name when its new run ends.
        emit: where the lines go.

    Returns:
        ``out`` as a Path.

    Raises:
        ExopinError: ``source`` is not a complete comparison of the natural gait.
    """
    from exopin import viz
    from exopin.cli.common import atomic_path, write_text_atomic
    from exopin.errors import ExopinError
    from exopin.io.config import load_config
    from exopin.reports import figures
    from exopin.reports.readme import provenance, record_provenance
    from exopin.scenario import CONTROLLER_NAMES, build_robot
    from exopin.simulation.comparison import check_complete, run_comparison, write_outputs
    from exopin.simulation.log import RunLog
    from exopin.simulation.metrics import compute_metrics
    from exopin.studies.paper import TABLE2_CONTROLLERS

    start = time.perf_counter()
    if source:
        results = Path(source)
        if not (results / "metrics.json").is_file():
            raise ExopinError(f"{results} has no metrics.json; run exopin simulate --out DIR")
        check_complete(results)  # not a set whose writer was stopped midway
    else:
        results = Path(results)
        config = load_config(None)
        emit(f"running {len(CONTROLLER_NAMES)} controllers on the shipped defaults ...")
        comparison = run_comparison(config, CONTROLLER_NAMES, workers=workers, progress=progress)
        write_outputs(comparison, results)
    scenario = json.loads((results / "metrics.json").read_text())["scenario"]
    names = [n for n in CONTROLLER_NAMES if (results / f"{n}.npz").is_file()]
    missing = {"imp-asmc", "asmc", "imp-smc", "smc"} - set(names)
    if missing or scenario["trajectory"] != "natural":
        raise ExopinError(
            f"{results} holds {names} on the {scenario['trajectory']!r} gait; the gallery needs "
            "the natural gait and at least imp-asmc, asmc, imp-smc and smc"
        )
    logs = {name: RunLog.load(results / f"{name}.npz") for name in names}
    metrics = {name: compute_metrics(log) for name, log in logs.items()}
    config = scenario["config"]
    robot = build_robot(config)

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        figures.write_figures(logs, tmp, "natural")
        for name in FIGURES:
            with atomic_path(out / name) as target:
                shutil.copyfile(Path(tmp) / name, target)
    joints = scenario["joint_names"]
    table2 = (
        figures.markdown_table(
            metrics,
            joints,
            "mean_abs_error_steady_deg",
            TABLE2_CONTROLLERS,
            "Table 2 (natural gait): mean absolute tracking error after the first cycle [deg], "
            "against the reference each controller tracks (θ_r)",
        )
        + "\n"
        + figures.markdown_table(
            metrics,
            joints,
            "mean_abs_error_desired_deg",
            TABLE2_CONTROLLERS,
            "Against the therapist's θ_d (natural gait) [deg]",
        )
    )
    html = viz.record_html(out / ANIMATION, robot, {"imp-asmc": logs["imp-asmc"]})
    write_text_atomic(out / "README.md", gallery_readme(scenario, table2, html.stat().st_size))
    if source:  # made from another run's logs: what produced them is not known here
        record_provenance(out, [*FIGURES, ANIMATION, "README.md"], None, str(results))
    else:
        record_provenance(
            out,
            [*FIGURES, ANIMATION, "README.md"],
            provenance(sys.argv if command is None else command),
        )
    study_tables(out, robustness, safety, emit)
    total = sum(f.stat().st_size for f in out.iterdir() if f.is_file())
    emit(f"wrote {out}/ ({total / 1e6:.1f} MB) in {time.perf_counter() - start:.0f} s:")
    for f in sorted(out.iterdir()):
        emit(f"  {f.name:<28s} {f.stat().st_size / 1e6:6.2f} MB")
    return out


def gallery_readme(scenario: dict, table2: str, html_bytes: int) -> str:
    """The gallery's index (``README.md``): the animation, the figures, Table 2.

    Args:
        scenario: the comparison's scenario (``metrics.json``).
        table2: Table 2 in Markdown.
        html_bytes: the animation's size.
    """
    cfg = scenario["config"]["scenario"]
    patient = scenario["config"]["patient"]["model"]
    lines = [
        "# Gallery",
        "",
        "What exopin's shipped default scenario looks like: the 3-DOF leg on the natural gait "
        f"(Schwartz 2008), {cfg['duration']:g} s, {cfg['uncertainty']:.0%} parameter "
        f"uncertainty (seed {cfg['seed']}), an {patient} patient in the cuffs, all seven "
        "controllers. Regenerated by one command from the root of the repository:",
        "",
        "```bash",
        "python scripts/make_gallery.py",
        "```",
        "",
        "(`--from DIR` reuses a comparison written by `python scripts/simulate.py --out DIR`.)",
        "",
        "## The animation",
        "",
        f"[`{ANIMATION}`]({ANIMATION}) ({html_bytes / 1e6:.1f} MB): IMP-ASMC walking, drawn by "
        "Pinocchio's Meshcat visualiser and saved as Meshcat's self-contained page. Download it "
        "and open it in any browser with WebGL, offline: no server, no network. The solid leg is "
        "the exoskeleton at the simulated θ, the translucent green leg the therapist's θ_d; the "
        "sphere at each joint grows and turns red with the interaction torque |τ_e| (full red at "
        "the run's peak, printed in the legend). The violet θ_r (the compliant reference) is in "
        "the scene, hidden: Open Controls › Scene › exopin › imp-asmc › theta_r. The animation "
        "plays once in real time; Open Controls › Animations replays it, and its time slider "
        "scrubs it. The mouse orbits (left), pans (right) and zooms (wheel).",
        "",
        "The same, live, for any run: `python scripts/simulate.py --controller imp-asmc,asmc "
        "--viz` (prints the URL to open).",
        "",
        "## Figures",
        "",
    ]
    for name, caption in FIGURES.items():
        lines += [f"**{caption}**", "", f"![{caption}]({name})", ""]
    lines += [
        "## Table 2",
        "",
        table2,
        "(the paper reproduction's, with the paper's law: [`table2.md`](table2.md), and the "
        "README's tables of both gaits [`paper_natural.md`](paper_natural.md), "
        "[`paper_second.md`](paper_second.md), written by `python scripts/reproduce_paper.py "
        "--out results/paper --gallery viz`)",
        "",
    ]
    return "\n".join(lines)


def study_tables(
    out: str | Path,
    robustness: str | Path = "results/robustness",
    safety: str | Path = "results/safety.json",
    emit: Callable[[str], None] = print,
) -> list[str]:
    """Write the README's tables of the robustness study and the safety report, if present.

    A table whose source is missing (or, for a safety table, whose section the report did not
    run) is kept as it is, and a line on stderr says so.

    Args:
        out: the gallery folder.
        robustness: the study folder (its ``summary.json``).
        safety: the safety report's JSON (``exopin safety --json``).
        emit: where the lines of what was written go.

    Returns:
        The tables written.
    """
    from exopin.cli.common import write_text_atomic
    from exopin.errors import ExopinError
    from exopin.reports.readme import (
        SAFETY_TABLES,
        record_provenance,
        robustness_table,
        robustness_verdicts,
    )

    out = Path(out)
    written: list[str] = []
    summary_path = Path(robustness) / "summary.json"
    if summary_path.is_file():
        summary = _load_json(summary_path, ExopinError)
        tables = {
            f"robustness_{trajectory}.md": robustness_table(summary, trajectory)
            for trajectory in summary.get("statistics", {})
        }
        tables["robustness_verdicts.md"] = robustness_verdicts(summary)
        for name, text in tables.items():
            write_text_atomic(out / name, text)
        record_provenance(out, list(tables), summary.get("provenance"), summary_path.as_posix())
        written += list(tables)
        emit(f"wrote {', '.join(tables)} from {summary_path}")
    else:
        print(f"kept the robustness tables: {summary_path} does not exist", file=sys.stderr)
    safety_path = Path(safety)
    if safety_path.is_file():
        safety = _load_json(safety_path, ExopinError)
        names = []
        for name, table in SAFETY_TABLES.items():
            try:
                text = table(safety)
            except ExopinError as exc:  # a report run with some sections only
                print(f"kept {name}: {exc}", file=sys.stderr)
                continue
            write_text_atomic(out / name, text)
            names.append(name)
        record_provenance(out, names, safety.get("provenance"), safety_path.as_posix())
        written += names
        emit(f"wrote {', '.join(names)} from {safety_path}")
    else:
        print(f"kept the safety tables: {safety_path} does not exist", file=sys.stderr)
    return written


def _load_json(path: Path, error: type[Exception]) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise error(f"{path} is not valid JSON ({exc.msg}, line {exc.lineno})") from exc
