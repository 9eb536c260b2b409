"""Fault injection: studies that know their inputs (issue 19).

A study directory's journal records the inputs of its runs; a rerun into the same ``--out`` with
other inputs (a file edited in place, a changed value, a journal from elsewhere) must refuse with
one ``error:`` line naming what changed and leave the previous outputs as they were; ``--fresh``
starts again; an unchanged rerun resumes. A trajectory or controller given twice is refused.

The messages are matched up to the first change they name: the exopin source is an input too, so
a source file edited between the two runs of a test adds "the exopin source code changed".
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from faults import ROOT, assert_refused, run_script, snapshot

from exopin.reference.sources import reference_table

#: The tiny study of every test (one run of about 0.3 simulated seconds).
TINY = (
    "--samples",
    "1",
    "--duration",
    "0.3",
    "--controller",
    "ctc",
    "--no-plots",
    "--workers",
    "1",
)


def study(cwd: Path, out: str = "out", *args, trajectory: str = "natural"):
    """Run the tiny study into ``cwd/out``; the completed process."""
    return run_script(
        "robustness.py", *TINY, "--trajectory", trajectory, "--out", out, *args, cwd=cwd
    )


def made(cwd: Path, out: str = "out", *args, trajectory: str = "natural") -> dict[str, str]:
    """Run the tiny study (it must succeed); the snapshot of its output directory."""
    result = study(cwd, out, *args, trajectory=trajectory)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "1 runs now (0 from the journal)" in result.stdout, result.stdout
    return snapshot(cwd / out)


def resumed(result) -> None:
    """An unchanged rerun: exit 0 and no new run."""
    # "the exopin source code changed" here means a source file was edited during the test.
    assert result.returncode == 0, result.stderr[-2000:]
    assert "0 runs now (1 from the journal)" in result.stdout, result.stdout


def write_gait_csv(path: Path, shift_deg: float = 0.0) -> Path:
    """The natural reference as a CSV file (every angle + ``shift_deg``)."""
    table = reference_table("natural")
    rows = ["percent," + ",".join(table.columns)]
    for p, values in zip(table.percent, table.degrees, strict=True):
        rows.append(",".join([repr(float(p))] + [repr(float(v) + shift_deg) for v in values]))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


# --- stale or foreign results are refused ----------------------------------------------------


def test_urdf_edited_in_place_is_refused(tmp_path):
    urdf = tmp_path / "leg.urdf"
    shutil.copy(ROOT / "urdf" / "exo_leg_3dof.urdf", urdf)
    (tmp_path / "robot.toml").write_text(f'[robot]\nurdf = "{urdf}"\n', encoding="utf-8")
    before = made(tmp_path, "out", "--config", "robot.toml")
    text = urdf.read_text(encoding="utf-8")
    assert '<mass value="8.78"/>' in text
    urdf.write_text(text.replace('<mass value="8.78"/>', '<mass value="9.5"/>'), encoding="utf-8")
    result = study(tmp_path, "out", "--config", "robot.toml")
    assert_refused(
        result, f"was made with other inputs (the URDF {urdf} changed", {tmp_path / "out": before}
    )
    assert "--fresh" in result.stderr


def test_trajectory_file_edited_in_place_is_refused(tmp_path):
    gait = write_gait_csv(tmp_path / "gait.csv")
    before = made(tmp_path, trajectory="gait.csv")
    resumed(study(tmp_path, trajectory="gait.csv"))  # unchanged: resumed
    before = snapshot(tmp_path / "out")
    write_gait_csv(gait, shift_deg=1.0)
    result = study(tmp_path, trajectory="gait.csv")
    assert_refused(result, f"the trajectory file {gait} changed", {tmp_path / "out": before})


def test_impedance_file_replaced_in_place_is_refused(tmp_path):
    """The --impedance file swapped for another valid design (made for T = 1.25 s)."""
    from exopin.io.config import load_config
    from exopin.scenario import build_impedance, build_robot

    config = load_config(None)
    robot = build_robot(config)
    imp = build_impedance(config, robot, config["scenario"]["period"]).save(tmp_path / "imp.npz")
    before = made(tmp_path, "out", "--impedance", "imp.npz")
    build_impedance(config, robot, 1.25).save(imp)
    result = study(tmp_path, "out", "--impedance", "imp.npz")
    assert_refused(
        result, f"(the impedance file {imp.resolve()} changed", {tmp_path / "out": before}
    )
    assert "the impedance design for natural changed" in result.stderr


def test_study_json_deleted_and_seed_changed_is_refused(tmp_path):
    made(tmp_path)
    (tmp_path / "out" / "study.json").unlink()
    before = snapshot(tmp_path / "out")
    result = study(tmp_path, "out", "--seed", "1")
    assert_refused(result, "(the seed 0 → 1", {tmp_path / "out": before})


def test_study_json_deleted_unchanged_still_resumes(tmp_path):
    made(tmp_path)
    (tmp_path / "out" / "study.json").unlink()
    resumed(study(tmp_path))  # the journal knows its inputs
    assert (tmp_path / "out" / "study.json").is_file()  # and its readable copy is back


def test_another_studys_journal_swapped_in_is_refused(tmp_path):
    made(tmp_path, "a")  # seed 0
    made(tmp_path, "b", "--seed", "1")
    shutil.copy(tmp_path / "a" / "runs.jsonl", tmp_path / "b" / "runs.jsonl")
    before = snapshot(tmp_path / "b")
    result = study(tmp_path, "b", "--seed", "1")  # b's own study.json says seed 1: the journal wins
    assert_refused(result, "b was made with other inputs (the seed 0 → 1", {tmp_path / "b": before})


def test_two_journals_joined_are_refused(tmp_path):
    made(tmp_path, "a")
    made(tmp_path, "b", "--seed", "1")
    joined = (tmp_path / "a" / "runs.jsonl").read_text() + (
        tmp_path / "b" / "runs.jsonl"
    ).read_text()
    (tmp_path / "a" / "runs.jsonl").write_text(joined)
    before = snapshot(tmp_path / "a")
    assert_refused(
        study(tmp_path, "a"), "the journals of two studies joined", {tmp_path / "a": before}
    )


def test_journal_without_inputs_record_is_refused(tmp_path):
    """A journal of an older exopin (runs only): its runs cannot be told apart, never reused."""
    made(tmp_path)
    journal = tmp_path / "out" / "runs.jsonl"
    lines = journal.read_text().splitlines(keepends=True)
    assert lines[0].startswith('{"inputs"')
    journal.write_text("".join(lines[1:]))
    (tmp_path / "out" / "study.json").unlink()
    before = snapshot(tmp_path / "out")
    assert_refused(study(tmp_path), "does not record the inputs", {tmp_path / "out": before})


def test_run_of_an_unlisted_trajectory_is_refused(tmp_path):
    """A run line edited to another trajectory than the inputs record lists."""
    made(tmp_path)
    journal = tmp_path / "out" / "runs.jsonl"
    head, run = journal.read_text().splitlines(keepends=True)
    journal.write_text(head + run.replace('"natural"', '"second"').replace("/natural/", "/second/"))
    before = snapshot(tmp_path / "out")
    result = study(tmp_path, trajectory="natural,second")
    assert_refused(result, "a run of trajectory 'second'", {tmp_path / "out": before})


def test_study_json_without_journal_is_checked(tmp_path):
    """No journal, but study.json says other inputs: the directory holds another study."""
    made(tmp_path)
    (tmp_path / "out" / "runs.jsonl").unlink()
    before = snapshot(tmp_path / "out")
    assert_refused(
        study(tmp_path, "out", "--seed", "3"), "the seed 0 → 3", {tmp_path / "out": before}
    )


@pytest.mark.parametrize(
    ("first", "then", "message"),
    [
        (
            "uncertainty = 0.1",
            "uncertainty = 0.15",
            "the configuration: scenario.uncertainty 0.1 → 0.15",
        ),
        ("period = 1.1", "period = 1.2", "scenario.period 1.1 → 1.2"),
    ],
)
def test_config_value_changed_is_refused(tmp_path, first, then, message):
    user = tmp_path / "user.toml"
    user.write_text(f"[scenario]\n{first}\n", encoding="utf-8")
    before = made(tmp_path, "out", "--config", "user.toml")
    user.write_text(f"[scenario]\n{then}\n", encoding="utf-8")
    assert_refused(
        study(tmp_path, "out", "--config", "user.toml"), message, {tmp_path / "out": before}
    )


def test_command_line_value_changed_is_refused(tmp_path):
    before = made(tmp_path)
    result = run_script(
        "robustness.py", *TINY[:2], "--duration", "0.4", *TINY[4:], "--trajectory", "natural",
        "--out", "out", cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, "scenario.duration 0.3 → 0.4", {tmp_path / "out": before})


def test_seed_changed_is_refused(tmp_path):
    before = made(tmp_path)
    result = study(tmp_path, "out", "--seed", "1")
    assert_refused(
        result,
        "out was made with other inputs (the seed 0 → 1",
        {tmp_path / "out": before},
    )
    assert "use another --out, or --fresh to start again" in result.stderr


# --- what still works --------------------------------------------------------------------------


def test_unchanged_resume_resumes_and_extension_extends(tmp_path):
    made(tmp_path)
    resumed(study(tmp_path))
    more = study(tmp_path, trajectory="natural,second")  # a new trajectory: only its runs
    assert more.returncode == 0 and "1 runs now (1 from the journal)" in more.stdout, more.stderr
    again = study(tmp_path, trajectory="natural,second")
    assert again.returncode == 0 and "0 runs now (2 from the journal)" in again.stdout


def test_fresh_starts_again_and_keeps_the_old_journal(tmp_path):
    made(tmp_path)
    old_journal = (tmp_path / "out" / "runs.jsonl").read_bytes()
    assert study(tmp_path, "out", "--seed", "1").returncode == 2
    fresh = study(tmp_path, "out", "--seed", "1", "--fresh")
    assert fresh.returncode == 0, fresh.stderr[-2000:]
    assert "1 runs now (0 from the journal)" in fresh.stdout
    assert "previous journal is out/runs.old.jsonl" in fresh.stdout
    assert (tmp_path / "out" / "runs.old.jsonl").read_bytes() == old_journal
    assert (tmp_path / "out" / "study.old.json").is_file()
    clean = made(tmp_path, "clean", "--seed", "1")  # nothing of seed 0 mixed in
    assert snapshot(tmp_path / "out")["samples.csv"] == clean["samples.csv"]
    resumed(study(tmp_path, "out", "--seed", "1"))


def test_fresh_on_an_empty_directory_just_runs(tmp_path):
    result = study(tmp_path, "out", "--fresh")
    assert result.returncode == 0 and "1 runs now (0 from the journal)" in result.stdout
    assert "previous journal" not in result.stdout
    assert not (tmp_path / "out" / "runs.old.jsonl").exists()


# --- duplicates are refused --------------------------------------------------------------------


@pytest.mark.parametrize(
    "trajectories",
    ["natural,natural", "natural,NATURAL", "natural,schwartz:Free", "gait.csv,./gait.csv"],
)
def test_duplicate_trajectory_is_refused(tmp_path, trajectories):
    write_gait_csv(tmp_path / "gait.csv")
    result = study(tmp_path, trajectory=trajectories)
    assert_refused(result, "--trajectory gives the same reference twice", {tmp_path / "out": {}})


@pytest.mark.parametrize("controllers", ["ctc,ctc", "ctc,CTC", "imp-asmc,ctc,imp-asmc"])
def test_duplicate_controller_is_refused(tmp_path, controllers):
    result = run_script(
        "robustness.py", *TINY[:4], "--controller", controllers, *TINY[6:], "--out", "out",
        cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, "twice; give each controller once", {tmp_path / "out": {}})


def test_tune_refuses_duplicates(tmp_path):
    out = tmp_path / "t.toml"
    common = ("--trials", "1", "--train-samples", "1", "--test-samples", "1", "--workers", "1")
    result = run_script("tune.py", "--controller", "ctc,ctc", *common, "--out", out, cwd=tmp_path)
    assert_refused(result, "--controller gives ctc twice", {out: {}})
    result = run_script(
        "tune.py", "--controller", "ctc", "--trajectory", "natural,natural", *common, "--out", out,
        cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, "--trajectory gives the same reference twice", {out: {}})


def test_simulate_refuses_a_duplicate_controller(tmp_path):
    result = run_script(
        "simulate.py", "--controller", "ctc,ctc", "--duration", "0.3", "--no-plots", "--out", "out",
        cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, "--controller gives ctc twice", {tmp_path / "out": {}})
