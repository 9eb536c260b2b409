#!/usr/bin/env python
"""Regenerate the gallery in viz/: Fig 3, 5, 6 and Table 2 of the shipped default comparison, and
the recorded Meshcat animation of IMP-ASMC on the natural gait, indexed by viz/README.md; and the
README's tables of the longer studies: robustness_<gait>.md and robustness_verdicts.md from the
robustness study's summary.json, safety_<section>.md (effort, resist, start, realism, energy) from
the safety report's JSON (each kept as it is if its source is not there).

Runs all seven controllers on the shipped defaults (natural gait, 10 s, seed 1; about a minute per
core), or reuses a comparison already written by scripts/simulate.py with --from DIR. Records in
viz/provenance.json the commit and source hash each file was produced with (for a study's table:
those its summary records), so that `python scripts/sync_readme.py --stale` can flag stale ones.
The paper reproduction's tables (table2.md, paper_*.md) are written by
`scripts/reproduce_paper.py --gallery viz`.

Examples:
    python scripts/make_gallery.py                         # run, write results/gallery and viz/
    python scripts/make_gallery.py --from results          # reuse results/ (all seven controllers)
    python scripts/make_gallery.py --tables-only           # only the studies' tables (no runs)
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from exopin.cli.common import run

FIGURES = {
    "fig3_tracking.png": "Fig 3: tracking of IMP-ASMC (θ, θ_d, θ_r) and the tracking errors "
    "θ − θ_r of IMP-ASMC, IMP-SMC, IMP-CTC and ASTSM",
    "fig5_torques.png": "Fig 5: the joint torques of IMP-ASMC against the actuator limits",
    "fig6_interaction.png": "Fig 6: interaction torques τ_e, impedance vs pure (IMP-ASMC vs ASMC, "
    "IMP-SMC vs SMC)",
}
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--from", dest="source", help="a results directory to reuse (no new runs)")
    p.add_argument("--results", default="results/gallery", help="where new runs are written")
    p.add_argument("--out", default="viz", help="the gallery folder (default viz/)")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument(
        "--robustness",
        default="results/robustness",
        help="the robustness study whose summary.json gives robustness_<gait>.md and "
        "robustness_verdicts.md (default results/robustness)",
    )
    p.add_argument(
        "--safety",
        default="results/safety.json",
        help="the safety report (scripts/safety_report.py --json) that gives safety_*.md "
        "(default results/safety.json)",
    )
    p.add_argument(
        "--tables-only",
        action="store_true",
        help="only regenerate the studies' tables (no runs, figures or animation)",
    )
    args = p.parse_args(argv)
    from exopin.cli.common import check_output_dir, check_output_file

    # Every output is checked before the runs: --results (unless reused), --out and its files.
    if not args.source and not args.tables_only:
        check_output_dir(args.results, create=False, option="--results")
    check_output_dir(args.out, create=False)
    names = () if args.tables_only else (*FIGURES, ANIMATION, "README.md")
    for name in (*names, *STUDY_TABLES, MANIFEST):
        check_output_file(Path(args.out) / name)
    if args.tables_only:
        study_tables(args)
        return 0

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
    if args.source:
        results = Path(args.source)
        if not (results / "metrics.json").is_file():
            raise ExopinError(f"{results} has no metrics.json; run scripts/simulate.py --out DIR")
        check_complete(results)  # not a set whose writer was stopped midway
    else:
        results = Path(args.results)
        config = load_config(None)
        print(f"running {len(CONTROLLER_NAMES)} controllers on the shipped defaults ...")
        write_outputs(run_comparison(config, CONTROLLER_NAMES, workers=args.workers), results)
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

    out = Path(args.out)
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
    write_text_atomic(out / "README.md", readme(scenario, table2, html.stat().st_size))
    if args.source:  # made from another run's logs: what produced them is not known here
        record_provenance(out, [*FIGURES, ANIMATION, "README.md"], None, str(results))
    else:
        record_provenance(out, [*FIGURES, ANIMATION, "README.md"], provenance(sys.argv))
    study_tables(args)
    total = sum(f.stat().st_size for f in out.iterdir() if f.is_file())
    print(f"wrote {out}/ ({total / 1e6:.1f} MB) in {time.perf_counter() - start:.0f} s:")
    for f in sorted(out.iterdir()):
        print(f"  {f.name:<28s} {f.stat().st_size / 1e6:6.2f} MB", file=sys.stdout)
    return 0


def readme(scenario: dict, table2: str, html_bytes: int) -> str:
    """The gallery's index."""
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


def study_tables(args: argparse.Namespace) -> None:
    """Write the README's tables of the robustness study and the safety report, if present."""
    from exopin.cli.common import write_text_atomic
    from exopin.errors import ExopinError
    from exopin.reports.readme import (
        SAFETY_TABLES,
        record_provenance,
        robustness_table,
        robustness_verdicts,
    )

    out = Path(args.out)
    summary_path = Path(args.robustness) / "summary.json"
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
        print(f"wrote {', '.join(tables)} from {summary_path}")
    else:
        print(f"kept the robustness tables: {summary_path} does not exist", file=sys.stderr)
    safety_path = Path(args.safety)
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
        print(f"wrote {', '.join(names)} from {safety_path}")
    else:
        print(f"kept the safety tables: {safety_path} does not exist", file=sys.stderr)


def _load_json(path: Path, error: type[Exception]) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise error(f"{path} is not valid JSON ({exc.msg}, line {exc.lineno})") from exc


if __name__ == "__main__":
    run(main)
