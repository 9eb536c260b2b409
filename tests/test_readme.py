"""The generated blocks of the README and the docs (exopin.reports.readme, sync_readme.py), stale
results, and the prose that carries no typed measurement."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import unicodedata
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

from exopin.reports import readme
from exopin.reports.readme import ReadmeError

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "sync_readme.py"
#: The docs folder of a repository made by a test, and its results pages (written so that no
#: path of them reads as a citation of a page of the real docs: tests/test_docs.py).
DOCS_DIR = "docs"
PAGES = f"{DOCS_DIR}/results"

TABLE = "| a | b |\n|---|---|\n| 1 | 2 |\n"
DOC = """# Title

Some prose.

<!-- generated: viz/t.md -->
| a | b |
|---|---|
| 1 | 9 |
<!-- end generated -->

More prose.

- a list item:

  <!-- generated: viz/t.md -->
  <!-- end generated -->
"""


def _sync_script(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)],
        capture_output=True, text=True, timeout=120, cwd=cwd,
    )  # fmt: skip


@pytest.fixture()
def doc(tmp_path) -> Path:
    (tmp_path / "viz").mkdir()
    (tmp_path / "viz" / "t.md").write_text(TABLE)
    path = tmp_path / "README.md"
    path.write_text(DOC)
    return path


def test_sync_replaces_each_block_with_its_file_indented_like_its_marker(doc):
    assert readme.sync(doc) == ["viz/t.md"]
    text = doc.read_text()
    assert text.startswith("# Title\n\nSome prose.\n\n<!-- generated: viz/t.md -->\n\n| a | b |")
    assert "| 1 | 9 |" not in text  # the typed row is gone
    assert "|---|---|\n| 1 | 2 |\n\n<!-- end generated -->\n\nMore prose." in text
    # inside the list item: the file's lines get the marker's two spaces
    assert text.endswith(
        "  <!-- generated: viz/t.md -->\n\n  | a | b |\n  |---|---|\n  | 1 | 2 |\n\n"
        "  <!-- end generated -->\n"
    )
    assert readme.sync(doc) == []  # idempotent: a second sync changes nothing
    readme.check(doc)


def test_check_names_the_block_that_drifted_and_writes_nothing(doc):
    readme.sync(doc)
    (doc.parent / "viz" / "t.md").write_text(TABLE.replace("2", "3"))
    before = doc.read_text()
    with pytest.raises(ReadmeError, match=r"README.md's generated block viz/t.md differs"):
        readme.check(doc)
    assert doc.read_text() == before


def test_the_script_check_exits_non_zero_with_one_line_naming_the_block(doc):
    result = _sync_script(
        "--readme", doc, "--gallery", doc.parent / "viz", "--check", cwd=doc.parent
    )
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert errors == [
        "error: README.md's generated block viz/t.md differs from the file; "
        "run python scripts/sync_readme.py"
    ]
    result = _sync_script("--readme", doc, "--gallery", doc.parent / "viz", cwd=doc.parent)
    assert result.returncode == 0, result.stderr
    assert "rewrote viz/t.md" in result.stdout
    result = _sync_script(
        "--readme", doc, "--gallery", doc.parent / "viz", "--check", cwd=doc.parent
    )
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<!-- generated: viz/t.md -->\n| x |\n", r"README.md:1: .* viz/t.md has no closing"),
        ("| x |\n<!-- end generated -->\n", r"README.md:2: '<!-- end generated -->' without"),
        (
            "<!-- generated: viz/t.md -->\n<!-- generated: viz/t.md -->\n<!-- end generated -->\n",
            r"README.md:2: a generated block opens inside the block of viz/t.md \(line 1\)",
        ),
        ("<!-- generated viz/t.md -->\n", r"README.md:1: malformed marker"),
        (
            "<!-- generated: viz/gone.md -->\n<!-- end generated -->\n",
            r"README.md:1: the generated block names viz/gone.md, which does not exist",
        ),
    ],
    ids=["no-end", "no-begin", "nested", "malformed", "missing-file"],
)
def test_a_malformed_block_or_a_missing_file_is_an_error_with_one_line(doc, text, message):
    doc.write_text(text)
    with pytest.raises(ReadmeError, match=message) as info:
        readme.sync(doc)
    assert "\n" not in str(info.value)
    assert doc.read_text() == text  # nothing written


def test_a_required_block_that_is_missing_is_an_error(doc):
    with pytest.raises(ReadmeError, match=r"README.md has no generated block for viz/other.md"):
        readme.check(doc, required=["viz/t.md", "viz/other.md"])


def test_prose_that_mentions_a_marker_is_not_a_block(doc):
    doc.write_text("Blocks sit between `<!-- generated: FILE -->` and `<!-- end generated -->`.\n")
    assert readme.parse_blocks(doc.read_text()) == []


def test_compare_outputs_returns_a_diff_per_file_that_differs(tmp_path):
    fresh, committed = tmp_path / "fresh", tmp_path / "viz"
    for folder in (fresh, committed):
        folder.mkdir()
        (folder / "same.md").write_text(TABLE)
    (fresh / "new.md").write_text("| 1 | 2 |\n")
    (committed / "new.md").write_text("| 1 | 3 |\n")
    diffs = readme.compare_outputs(fresh, committed, ["same.md", "new.md"])
    assert len(diffs) == 1
    assert "-| 1 | 3 |" in diffs[0] and "+| 1 | 2 |" in diffs[0]
    with pytest.raises(ReadmeError, match="absent.md does not exist"):
        readme.compare_outputs(fresh, committed, ["absent.md"])


def test_stale_flags_files_made_with_another_source_or_none(tmp_path):
    gallery = tmp_path / "viz"
    gallery.mkdir()
    for name in ("current.md", "old.md", "unknown.md", "untracked.png", "exact.md"):
        (gallery / name).write_text("x\n")
    (gallery / "with_own.json").write_text(json.dumps({"provenance": {"source": "now"}}))
    readme.record_provenance(gallery, ["current.md"], {"source": "now", "commit": "a" * 40})
    readme.record_provenance(gallery, ["old.md"], {"source": "then", "commit": "b" * 40})
    readme.record_provenance(gallery, ["unknown.md"], None, "results/summary.json")
    warnings = readme.stale(gallery, exact=["exact.md"], current="now")
    assert [w.split()[1] for w in warnings] == ["viz/old.md", "viz/unknown.md", "viz/untracked.png"]
    assert "another exopin source (sha256 then, commit bbbbbbbbbbbb" in warnings[0]
    assert "made from results/summary.json, which records no source hash" in warnings[1]
    assert "records no provenance" in warnings[2]
    assert all("regenerate with: python scripts/" in w for w in warnings)


def test_provenance_records_the_source_hash_of_this_checkout():
    from exopin.studies.montecarlo import source_digest

    origin = readme.provenance(["scripts/x.py", "--flag"])
    assert origin["source"] == source_digest()
    assert origin["command"] == "python scripts/x.py --flag"
    if (ROOT / ".git").exists():
        assert len(origin["commit"]) == 40
        assert isinstance(origin["uncommitted_changes"], bool)


def test_the_blocks_of_the_repository_documents_equal_their_files():
    """The committed README, docs pages and viz/ agree (what CI checks, without the
    reproduction), and every document of DOCUMENTS has the blocks it must have."""
    checked = readme.check_all(ROOT)
    assert set(readme.DOCUMENTS) <= set(checked)
    assert all(name == "README.md" or name.startswith("docs/") for name in checked)
    shown = {
        (Path(name).parent / block.path).as_posix()
        for name in checked
        for block in readme.parse_blocks((ROOT / name).read_text(encoding="utf-8"), name)
    }
    shown = {os.path.normpath(path) for path in shown}
    for name, files in readme.DOCUMENTS.items():
        assert set(files) <= shown, f"{name} lacks {set(files) - shown}"


@pytest.fixture()
def repo(tmp_path) -> Path:
    """A repository with a README, a results page (listed in DOCUMENTS), another page with a block
    and a page without one."""
    (tmp_path / "viz").mkdir()
    (tmp_path / "viz" / "t.md").write_text(TABLE)
    (tmp_path / "README.md").write_text("# R\n\nNo block.\n")
    pages = tmp_path / "docs" / "results"
    pages.mkdir(parents=True)
    block = "<!-- generated: ../../viz/t.md -->\n<!-- end generated -->\n"
    (pages / "listed.md").write_text(f"# Listed\n\n{block}")
    (pages / "other.md").write_text(f"# Other\n\n{block}")
    (tmp_path / "docs" / "plain.md").write_text("# Plain\n")
    return tmp_path


def test_the_documents_are_the_listed_ones_and_every_page_with_a_block(repo, monkeypatch):
    monkeypatch.setattr(readme, "DOCUMENTS", {"README.md": (), f"{PAGES}/listed.md": ("viz/t.md",)})
    assert [p.relative_to(repo).as_posix() for p in readme.documents(repo)] == [
        "README.md",
        f"{PAGES}/listed.md",
        f"{PAGES}/other.md",  # not listed, but it has a block
    ]
    assert readme.required_blocks(repo / f"{PAGES}/listed.md", repo) == ("../../viz/t.md",)
    assert readme.required_blocks(repo / f"{PAGES}/other.md", repo) == ()
    with pytest.raises(ReadmeError, match=rf"differ from their files in {PAGES}/listed.md \("):
        readme.check_all(repo)  # the blocks are empty
    assert readme.sync_all(repo) == {
        "README.md": [],
        f"{PAGES}/listed.md": ["../../viz/t.md"],
        f"{PAGES}/other.md": ["../../viz/t.md"],
    }
    assert "| 1 | 2 |" in (repo / f"{PAGES}/listed.md").read_text()
    assert readme.check_all(repo) == [
        "README.md",
        f"{PAGES}/listed.md",
        f"{PAGES}/other.md",
    ]
    (repo / "viz" / "t.md").write_text(TABLE.replace("2", "3"))
    with pytest.raises(ReadmeError) as info:
        readme.check_all(repo)
    assert str(info.value) == (
        f"generated blocks differ from their files in {PAGES}/listed.md (../../viz/t.md); "
        f"{PAGES}/other.md (../../viz/t.md); run python scripts/sync_readme.py"
    )


def test_a_listed_document_that_is_missing_or_lacks_its_block_is_an_error(repo, monkeypatch):
    monkeypatch.setattr(readme, "DOCUMENTS", {f"{PAGES}/gone.md": ("viz/t.md",)})
    with pytest.raises(ReadmeError, match=f"{PAGES}/gone.md does not exist; it must hold"):
        readme.documents(repo)
    monkeypatch.setattr(readme, "DOCUMENTS", {f"{DOCS_DIR}/plain.md": ("viz/t.md",)})
    with pytest.raises(ReadmeError, match=r"plain.md has no generated block for ../viz/t.md"):
        readme.check_all(repo)


def test_every_regeneration_command_names_a_script_and_options_it_has():
    """REGENERATE stays true: each command runs a script of scripts/ whose verb has every option
    the command gives (the scripts are thin wrappers of exopin.cli.cmd_<verb>)."""
    import importlib
    import shlex

    for pattern, command in readme.REGENERATE:
        for part in command.split(" && "):
            argv = shlex.split(part)
            assert argv[0] == "python" and argv[1].startswith("scripts/"), (pattern, part)
            script = (ROOT / argv[1]).read_text(encoding="utf-8")
            module = re.search(r"from (exopin\.cli\.cmd_\w+) import main", script)
            assert module, f"{argv[1]} is not a wrapper of an exopin.cli.cmd_<verb> module"
            known = importlib.import_module(module.group(1)).parser()._option_string_actions
            given = [a.split("=")[0] for a in argv[2:] if a.startswith("--")]
            assert [a for a in given if a not in known] == [], (pattern, part)


def test_study_tables_format_a_summary_and_a_safety_report():
    summary = {
        "statistics": {
            "natural": {
                "imp-asmc": {
                    "metrics": {
                        "rms_error_steady_deg": {
                            "mean": [0.194, 1.0, 2.0], "p95": [0.07, 0.5, 1.0],
                            "worst": [4.326, 24.7, 15.7],
                        },
                        "interaction_rms_nm": {"mean": [3.24, 8.8, 8.0], "p95": [7.0, 17.5, 14.8]},
                    },
                    "stopped": {"fraction": 0.04, "ci_low": 0.011, "ci_high": 0.0993},
                    "stop_kinds": {"chattering": 4},
                    "objective": {"cost": 4.0066},
                }
            }
        }
    }  # fmt: skip
    table = readme.robustness_table(summary, "natural")
    assert table.splitlines()[2] == (
        "| IMP-ASMC | 0.19 (0.07; 4.33) / 1.00 (0.50; 24.70) / 2.00 (1.00; 15.70) | "
        "3.2 (7.0) / 8.8 (17.5) / 8.0 (14.8) | 4 % [1, 10] (chattering 4) | 4.01 |"
    )
    with pytest.raises(ReadmeError, match="no 'second' gait"):
        readme.robustness_table(summary, "second")
    run = {"metrics": {"rms_error_steady_deg": [0.0284, 0.2452, 0.4596]}, "events": []}
    stop = {"kind": "saturation", "joint": "hip_flexion", "time": 0.337, "stop": True}
    safety = {
        "realism": {
            "runs": {
                "asmc": {"off": run, "on": {**run, "events": [stop]}},
                "ctc": {"off": run, "on": run},
            }
        }
    }
    assert readme.realism_table(safety).splitlines()[2:] == [
        "| CTC | 0.028, 0.245, 0.460 | 0.028, 0.245, 0.460 |",  # ran to the end: first
        "| ASMC | 0.028, 0.245, 0.460 | safety stop at 0.34 s (saturation, hip flexion) |",
    ]


def test_a_fresh_paper_reproduction_equals_the_committed_one(tmp_path):
    """The deterministic reproduction (seed 1), regenerated now, writes the compact files
    committed in viz/ (tables and metrics at 4 significant digits): numbers cannot drift from
    the code. In the numerical environment the committed files were made in (recorded in
    viz/provenance.json: the processor's BLAS kernels, the libraries' versions), exactly. In
    another, every line's text exactly (the verdicts) and every number within
    REPRODUCTION_RTOL beyond its printed precision, with a warning naming what differs: the
    last bits of the impedance design move with the BLAS kernels and a sliding-mode loop carries
    them into the printed digits (exopin.reports.environment; `exopin reproduce
    --kernel-spread` measures how far). Fails with the differences; regenerate with `python
    scripts/reproduce_paper.py --out results/paper --gallery viz && python
    scripts/sync_readme.py`."""
    import subprocess
    import sys

    from exopin.reports.environment import differences, numerical_environment

    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"), "--out",
         str(tmp_path / "paper"), "--gallery", str(tmp_path / "gallery"), "--no-plots"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
        env={**__import__("os").environ, "TQDM_DISABLE": "1"},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    from exopin.studies.paper import GALLERY_FILES

    entry = readme.read_manifest(ROOT / "viz")["files"].get(GALLERY_FILES[0]) or {}
    made = entry.get("provenance") or {}
    changed = differences(made.get("environment"), numerical_environment())
    if not changed:
        diffs = readme.compare_outputs(tmp_path / "gallery", ROOT / "viz", GALLERY_FILES)
        assert diffs == [], "\n".join(diffs)
        return
    text, numbers = readme.number_differences(tmp_path / "gallery", ROOT / "viz", GALLERY_FILES)
    beyond = [
        f"{where} ({value:.1%})" for value, where in numbers if value > readme.REPRODUCTION_RTOL
    ]
    assert text == [] and beyond == [], "\n".join(text + beyond)
    warnings.warn(
        f"viz/ was made in another numerical environment ({'; '.join(changed)}): the paper "
        f"reproduction was compared within {readme.REPRODUCTION_RTOL:.0%} (largest difference "
        f"{max((v for v, _ in numbers), default=0.0):.1%}), not bit for bit",
        stacklevel=1,
    )


def test_numbers_are_compared_beyond_their_printed_precision(tmp_path):
    fresh, committed = tmp_path / "fresh", tmp_path / "committed"
    fresh.mkdir()
    committed.mkdir()
    (committed / "t.md").write_text("| A | 0.25, 140 | 1,400 runs |\n- **holds**: x 3.12e+03\n")
    (fresh / "t.md").write_text("| A | 0.26, 133 | 1,500 runs |\n- **does not hold**: x 3.15e+03\n")
    text, numbers = readme.number_differences(fresh, committed, ["t.md"])
    # 0.25 -> 0.26 is one unit of the last digit: nothing beyond the printed precision
    found = dict((where.split(": ", 1)[1], value) for value, where in numbers)
    assert found == {"0.25 -> 0.26": 0.0, "140 -> 133": pytest.approx(6 / 140),
                     "1,400 -> 1,500": pytest.approx(99 / 1500)}  # fmt: skip
    # a changed verdict is text, whatever its numbers
    assert len(text) == 1 and "t.md:2: the text differs" in text[0]
    (fresh / "t.md").write_text("| A | 0.25, 140 | 1,400 runs |\n")
    text, _ = readme.number_differences(fresh, committed, ["t.md"])
    assert text == ["t.md: 1 lines, the committed file has 2"]
    with pytest.raises(readme.ReadmeError, match="does not exist"):
        readme.number_differences(fresh, committed, ["missing.md"])


def test_the_numerical_environment_names_the_blas_kernels_in_use():
    import os
    import subprocess
    import sys

    from exopin.reports.environment import differences, numerical_environment

    here = numerical_environment()
    assert {"numpy", "scipy", "pin", "cvxpy", "clarabel", "blas", "cpu", "simd"} <= set(here)
    assert differences(here, dict(here)) == []
    assert differences(here, {**here, "blas": "other"}) == [f"blas: {here['blas']} -> other"]
    assert differences(None, here) == ["the result records no numerical environment"]
    import platform

    if "openblas" not in here["blas"] or platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip(f"not OpenBLAS on x86-64 here ({here['blas']}, {platform.machine()})")
    other = subprocess.run(
        [sys.executable, "-c", "from exopin.reports.environment import numerical_environment "
         "as e; print(e()['blas'])"],
        env={**os.environ, "OPENBLAS_CORETYPE": "Sandybridge"}, capture_output=True, text=True,
        check=True,
    )  # fmt: skip
    # the kernel OpenBLAS was told to use (every x86-64 processor with AVX can run it)
    assert "Sandybridge" in other.stdout
    assert other.stdout.strip() != here["blas"] or "Sandybridge" in here["blas"]


def test_the_safety_report_tables_show_each_section():
    run = {
        "safety": {"safety_stops": 0, "first_stop_s": None, "first_stop_kind": None},
        "effort": {
            "patient_work_per_cycle_j": [-1.4419, -11.672],
            "robot_assist_fraction": [0.4817, 0.6254],
            "robot_resist_fraction": [0.5145, 0.3733],
        },
    }
    stopped = {**run, "safety": {"safety_stops": 1, "first_stop_s": 2.314,
                                 "first_stop_kind": "saturation"}}  # fmt: skip
    stop = {"kind": "interaction", "joint": "knee_flexion", "time": 3.179, "stop": True}
    safety = {
        "joint_names": ["hip_flexion", "knee_flexion"],
        "default": {"imp-asmc": run, "asmc": stopped},
        "resist": {
            "onset_s": 3.08, "torque_nm": 80.0, "configured_s": 0.1,
            "runs": {"imp-asmc": {"events": [stop], "delay_s": 0.099, "peak_nm": 88.44},
                     "ctc": {"events": [], "delay_s": None, "peak_nm": 20.0}},
        },
        "smooth_start": {
            "ctc": {
                "0.0": {"torque_rate_peak_first_second": [123621.6, 72498.1],
                        "initial_torque_nm": [150.0, 100.0]},
                "0.5": {"torque_rate_peak_first_second": [46708.1, 14433.5],
                        "initial_torque_nm": [44.21, 19.31]},
            }
        },
        "energy": {
            "cycles": 10,
            "no_tank": {"produced_j": 7.0634, "net_j": 5.757, "input_j": 46.599,
                        "dissipated_j": 51.87, "by_joint_j": [1.92, 5.5],
                        "by_phase_j": [0.05, 2.4], "interaction_rms_nm": [7.541, 7.583],
                        "interaction_peak_nm": [15.26, 15.73]},
            "tanks": {"budget 0.5 J (no harvest)": {
                "maximum_j": 0.51, "produced_j": 0.8698, "held_ticks": 8638, "min_tank_j": 0.01,
                "interaction_rms_nm": [6.474, 7.194], "interaction_peak_nm": [15.12, 15.78]}},
        },
    }  # fmt: skip
    effort = readme.effort_table(safety).splitlines()
    assert effort[0] == "Default scenario, per joint (hip flexion, knee flexion):"
    assert effort[4:] == [
        "| IMP-ASMC | 0 | -1.44, -11.67 | 0.48, 0.63 | 0.51, 0.37 |",
        "| ASMC | 1 (saturation at 2.31 s) | -1.44, -11.67 | 0.48, 0.63 | 0.51, 0.37 |",
    ]
    resist = readme.resist_table(safety)
    assert resist.startswith("A scripted patient adds +80 N·m at the knee from t = 3.080 s")
    assert "configured to trip after 100 ms" in resist
    assert resist.splitlines()[-2:] == [
        "| IMP-ASMC | interaction, knee flexion | 3.179 | 99 | 88.4 |",
        "| CTC | none | — | — | 20.0 |",
    ]
    start = readme.start_table(safety).splitlines()
    assert start[0].startswith("The first second, abrupt start → 0.5 s smooth start, per joint")
    assert start[-1] == "| CTC | 123,622 → 46,708 / 72,498 → 14,434 | 150.0, 100.0 → 44.2, 19.3 |"
    energy = readme.energy_table(safety)
    assert "produces 7.06 J (net 5.76 J) against 46.6 J of patient input and 51.9 J" in energy
    assert "per 50 % of the cycle (from heel strike) 0.05, 2.40 J" in energy
    assert energy.splitlines()[-1] == (
        "| budget 0.5 J (no harvest) | 0.87 | 8,638 | 0.01 | 6.47, 7.19 | 15.12, 15.78 |"
    )
    del safety["joint_names"]  # a report written before it recorded them
    assert "per joint, in the robot's joint order" in readme.effort_table(safety)
    for table, number in ((readme.resist_table, 2), (readme.energy_table, 5)):
        with pytest.raises(ReadmeError, match=f"with section {number}"):
            table({})


def test_the_robustness_verdicts_are_judged_again_from_the_summary():
    """A summary written before its verdicts carried intervals still gets words from them."""
    entry = {"n": 100, "mean_difference": -0.654, "ci_low": -0.901, "ci_high": -0.407,
             "relative": -0.171}  # fmt: skip
    never = {"fraction": 0.0, "ci_low": 0.0, "ci_high": 0.0362, "n": 100}
    summary = {
        "study": {"fingerprint": "f" * 64, "seed": 0, "samples": 100, "uncertainty": 0.2,
                  "duration_s": 10.0, "controllers": ["imp-asmc", "asmc"]},
        "joint_names": ["hip_flexion"],
        "statistics": {"natural": {
            "imp-asmc": {"diverged": never, "stopped": {**never, "fraction": 0.04,
                                                        "ci_low": 0.011, "ci_high": 0.0993}},
            "asmc": {"diverged": never, "stopped": never},
        }},
        "paired": {"natural": {"imp-asmc vs asmc": {"interaction_rms_nm": [entry]}}},
        "timing": {"runs": 200, "wall_s": 69.4, "workers": 2, "backend": "process-pool"},
        "verdicts": [{"claim": "a stored verdict", "holds": None, "detail": "inconclusive"}],
    }  # fmt: skip
    text = readme.robustness_verdicts(summary)
    assert "| impedance lowers interaction torque, IMP-ASMC vs ASMC | natural | **holds** |" in text
    assert "| IMP-ASMC never diverges and is never stopped by the safety supervisor | natural | " \
        "**does not hold** |" in text  # fmt: skip
    assert "a stored verdict" not in text and "inconclusive" not in text
    assert "200 runs on 2 worker(s) (process-pool) in 69 s; diverged: 0 (95 % CI of each " \
        "controller and gait: [0, 0.0362])." in text  # fmt: skip
    assert text.endswith("IMP-ASMC vs ASMC on the natural gait -17 %.\n")


def _script(name: str, *args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / name), *map(str, args)],
        capture_output=True, text=True, timeout=300, cwd=cwd,
    )  # fmt: skip


def test_the_committed_impedance_designs_equal_a_fresh_design(tmp_path):
    """The default design and the paper's are deterministic: their tables, regenerated now, are
    the committed ones (numbers at 4 significant digits), so the README cannot drift from them."""
    for name, extra in (
        ("impedance_corrected.md", ()),
        ("impedance_paper.md", ("--conditions", "paper")),
    ):
        result = _script(
            "design_impedance.py", *extra, "--out", tmp_path / "design.npz", "--gallery",
            tmp_path / "viz", cwd=tmp_path,
        )  # fmt: skip
        assert result.returncode == 0, result.stderr[-2000:]
        assert readme.compare_outputs(tmp_path / "viz", ROOT / "viz", [name]) == []
    manifest = readme.read_manifest(tmp_path / "viz")["files"]
    assert manifest["impedance_paper.md"]["regenerate"] == readme.regenerate_hint(
        "impedance_paper.md"
    )
    assert "--conditions paper" in manifest["impedance_paper.md"]["provenance"]["command"]


def test_the_impedance_experiment_writes_its_table(tmp_path):
    result = _script(
        "impedance_experiment.py", "--samples", 12, "--climb-starts", 1, "--climb-steps", 2,
        "--gallery", tmp_path, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    text = (tmp_path / "impedance_experiment.md").read_text()
    assert text.startswith("Written by `scripts/impedance_experiment.py --gallery` (12 random")
    rows = [
        line.split(" | ")
        for line in text.splitlines()
        if line.startswith("| ") and "---" not in line
    ]
    assert [r[0] for r in rows[1:]] == [
        "| both sets",
        "| the paper's only",
        "| the corrected only",
        "| neither",
    ]
    assert sum(int(r[1]) for r in rows[1:]) == 12
    assert "impedance_experiment.md" in readme.read_manifest(tmp_path)["files"]


# -- the README's prose repeats no typed measurement ----------------------------------------------
#
# The rule: every measured number of the README comes from a file a script writes. The tables are
# generated blocks; the prose around them (outside the blocks and fenced code; inline code, link
# targets and HTML comments skipped) may cite a number only if a committed result of viz/ holds it,
# a shipped configuration sets it (src/exopin/configs/*.toml, configs/*.toml), or it is one of the
# INPUTS below, each checked against the code or file it comes from.

#: A number as the README writes it: a sign (also U+2212), thousands separators, decimals, and a
#: power of ten as ·10⁻⁵ (or 10⁻⁴ alone).
NUMBER = re.compile(r"[+\-−]?\d+(?:,\d{3})*(?:\.\d+)?(?:(?:·10)?[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?")
#: Digits that are no quantity, struck out before the search.
NOT_QUANTITIES = tuple(
    re.compile(p, re.MULTILINE)
    for p in (
        r"\b\d+-(?:DOF|joint)\b",  # DOF and joint counts (3-DOF leg, 1-joint profiles)
        r"\b\d+×\d+\b",  # matrix sizes (3×3 targets)
        r"(?:\beqs?|§|\bFigs?|\bTable|\bTheorem|\bAssumption)\.?\s*\d+(?:\s*[–,-]\s*\d+)*",
        r"\b\d+\(\d+\):\d+[–-]\d+",  # a journal's volume(issue):pages
        r"\(\d+'?\)",  # the paper's condition numbers (32), (33')
        r"^\s*\d+\.\s",  # list numbering
        r"#\d+",  # issue numbers
        r"\b(?:exopin|Python ≥|Pinocchio)\s*\d+(?:\.\d+)+",  # versions
        r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b",  # commit hashes
        r"(?:\b[A-Z][\w.-]*,?|\bal\.)\s+(?:19|20)\d\d\b|\((?:19|20)\d\d\)",  # years of citations
        r"\bCC BY(?:-SA)? \d\.\d",  # licences
    )
)
SKIPPED = (
    re.compile(r"`[^`]*`"),  # inline code: commands, options, file names
    re.compile(r"\]\([^)]*\)"),  # link targets
    re.compile(r"<!--.*?-->"),  # HTML comments
)
SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")


def _tuning_header() -> str:
    """The command line tuned_gains.toml records (its first comment line)."""
    path = ROOT / "src" / "exopin" / "configs" / "tuned_gains.toml"
    return path.read_text(encoding="utf-8").splitlines()[0]


def _option(text: str, name: str) -> float:
    return float(re.search(rf"--{name} (\S+)", text).group(1))


def _inputs() -> dict[str, tuple[str, Any]]:
    """Phrases of the README's prose whose numbers are inputs: phrase → (where from, check)."""
    import inspect

    from exopin.control.asmc import ASMCGains
    from exopin.impedance.certificate import MIN_DENSE_FACTOR
    from exopin.impedance.targets import DEFAULT_SCHEDULES
    from exopin.io.config import load_config
    from exopin.reference.checks import GROSS_EXCESS_DEG
    from exopin.reports.figures import OBSERVER_START_OFFSET
    from exopin.scenario.gains import OMEGA_C
    from exopin.simulation import resources
    from exopin.studies import family
    from exopin.studies.objective import Objective
    from exopin.studies.paper import METRICS_DIGITS
    from exopin.studies.sampling import ScenarioDistribution
    from exopin.studies.tuning import GainGroup

    config = load_config(None)
    header = _tuning_header()
    trials, train, test = (_option(header, k) for k in ("trials", "train-samples", "test-samples"))
    duration = _option(header, "train-duration")
    objective, group, dist = Objective(), GainGroup("x", ("x",)), ScenarioDistribution()
    sliding = inspect.signature(ASMCGains.from_bandwidth).parameters["sliding_factor"].default
    rules = ("abduction", "hip", "knee")
    ratios = [
        c / (2 * math.sqrt(k * m))
        for rule in rules
        for m, c, k in zip(*DEFAULT_SCHEDULES[rule][1:], strict=True)
    ]
    realism = _safety_report_realism()
    from exopin.studies import statistics

    confidence = {
        inspect.signature(f).parameters["confidence"].default
        for f in (statistics.paired, statistics.mean_interval, statistics.ratio)
    }
    from exopin.simulation.comparison import DEFAULT_COMPARISON_BATCH

    return {
        "--batch`, default 32": (
            "exopin.simulation.resources.DEFAULT_BATCH",
            resources.DEFAULT_BATCH == 32,
        ),
        "`--batch 7`": (
            "exopin.simulation.comparison.DEFAULT_COMPARISON_BATCH",
            DEFAULT_COMPARISON_BATCH == 7,
        ),
        "1 kHz": ("1 / [scenario] control_dt", config["scenario"]["control_dt"] == 1e-3),
        "17-bit": ("[noise] encoder_counts = 2^17", config["noise"]["encoder_counts"] == 2**17),
        "ω_c = 25 rad/s": ("exopin.scenario.gains.OMEGA_C", OMEGA_C == 25.0),
        "4 ω_c": ("ASMC's rule: ASMCGains.from_bandwidth's sliding_factor", sliding == 4.0),
        "budget of 512 simulations": (
            "tuned_gains.toml's command: --trials × --train-samples × 2 gaits",
            trials * train * 2 == 512,
        ),
        "32 trials × 8 training samples × 2 gaits = 512 simulations of 3.3 s": (
            "tuned_gains.toml's command: --trials, --train-samples, --train-duration",
            (trials, train, duration) == (32, 8, 3.3),
        ),
        "trained on 8 sampled scenarios": ("tuned_gains.toml: --train-samples", train == 8),
        "checked on 8 held-out": ("tuned_gains.toml: --test-samples", test == 8),
        "Held-out: 8 other samples": ("tuned_gains.toml: --test-samples", test == 8),
        "0.05/N·m RMS τ_e + 0.01/N·m RMS τ + 10⁻⁴ s/N·m": (
            "exopin.studies.objective.Objective's weights",
            (objective.w_interaction, objective.w_torque, objective.w_chattering)
            == (0.05, 0.01, 1e-4),
        ),
        "0.05/(N·m) · RMS τ_e + 0.01/(N·m) · RMS τ + 10⁻⁴/(N·m/s)": (
            "exopin.studies.objective.Objective's weights",
            (objective.w_interaction, objective.w_torque, objective.w_chattering)
            == (0.05, 0.01, 1e-4),
        ),
        "a diverged run costs 100, a run saturating on more than 1 % of ticks +10": (
            "exopin.studies.objective.Objective's penalties",
            (objective.divergence_penalty, objective.saturation_limit, objective.saturation_penalty)
            == (100.0, 0.01, 10.0),
        ),
        "×0.25…×4": (
            "exopin.studies.tuning.GainGroup's range",
            (group.low, group.high) == (0.25, 4.0),
        ),
        "2–4 multipliers": (
            "exopin.studies.tuning.SEARCH_SPACES",
            {
                len(v)
                for v in __import__("exopin.studies.tuning").studies.tuning.SEARCH_SPACES.values()
            }
            == {2, 4},
        ),
        "4 GiB": (
            "exopin.simulation.resources.DEFAULT_MAX_MEMORY_GB",
            resources.DEFAULT_MAX_MEMORY_GB == 4,
        ),
        "(default 24)": (
            "exopin.simulation.resources.DEFAULT_MAX_HOURS",
            resources.DEFAULT_MAX_HOURS == 24,
        ),
        "above 10 minutes": (
            "exopin.simulation.resources.LONG_WORK_S",
            resources.LONG_WORK_S == 600,
        ),
        "more than 30°": ("exopin.reference.checks.GROSS_EXCESS_DEG", GROSS_EXCESS_DEG == 30),
        "4 significant digits": ("exopin.studies.paper.METRICS_DIGITS", METRICS_DIGITS == 4),
        "10/ω0 = 50 ms": (
            "[observer] omega0: 10 time constants",
            10 / config["observer"]["omega0"] == 0.05,
        ),
        "+1 rad/s off": (
            "exopin.reports.figures.OBSERVER_START_OFFSET",
            OBSERVER_START_OFFSET == 1.0,
        ),
        "150 times a second": (
            "[safety] chattering_limit: 300 effort limits/s is two limits per swing",
            config["safety"]["chattering_limit"] == 2 * 150,
        ),
        "damping ratio ≈ 0.6–0.7": (
            "exopin.impedance.targets.DEFAULT_SCHEDULES: C/(2√(KM)) of the leg's three rules",
            0.6 <= min(ratios) and max(ratios) < 0.75,
        ),
        "U(0.85, 1.15)": (
            "ScenarioDistribution.amplitude_scale",
            dist.amplitude_scale == (0.85, 1.15),
        ),
        "U(0, 0.08)": ("ScenarioDistribution.lag_fraction", dist.lag_fraction == (0.0, 0.08)),
        "LogU(0.5, 2)": (
            "ScenarioDistribution.stiffness_scale",
            dist.stiffness_scale == (0.5, 2.0),
        ),
        "U(0.5, 1.5)": (
            "ScenarioDistribution.disturbance_scale",
            dist.disturbance_scale == (0.5, 1.5),
        ),
        "K_d* stance → swing 500 → 350 (hip abduction), 400 → 150 (hip flexion), 350 → 80": (
            "exopin.impedance.targets.DEFAULT_SCHEDULES: the K_d range of each rule",
            [(max(DEFAULT_SCHEDULES[r][3]), min(DEFAULT_SCHEDULES[r][3])) for r in rules]
            == [(500, 350), (400, 150), (350, 80)],
        ),
        "exact 95 % intervals": (
            "exopin.studies.statistics: the confidence of the intervals",
            confidence == {0.95},
        ),
        "a grid 10× finer": (
            "exopin.impedance.certificate.MIN_DENSE_FACTOR",
            MIN_DENSE_FACTOR == 10,
        ),
        "fewer than 1 % of the ticks": (
            "exopin.studies.family.MAX_SATURATION",
            family.MAX_SATURATION == 0.01,
        ),
        "below 1000× its RMS": (
            "exopin.studies.family.MAX_VARIATION_RATIO",
            family.MAX_VARIATION_RATIO == 1000,
        ),
        "steady RMS error below 1°": (
            "exopin.studies.family.MAX_IMP_ASMC_ERROR_DEG",
            family.MAX_IMP_ASMC_ERROR_DEG == 1,
        ),
        "2-tick delay, 20 Hz lag, friction 1 N·m·s/rad + 2 N·m at the hip, 0.5 + 1 at the knee": (
            "exopin.reports.safety_report.REALISM",
            realism["actuator.delay_ticks"] == 2
            and realism["actuator.bandwidth_hz"] == 20
            and (realism["actuator.viscous"]["hip"], realism["actuator.coulomb"]["hip"]) == (1, 2)
            and (realism["actuator.viscous"]["knee"], realism["actuator.coulomb"]["knee"])
            == (0.5, 1),
        ),
    }


def _safety_report_realism() -> dict:
    from exopin.reports.safety_report import REALISM

    return REALISM


def _value(token: str) -> float:
    """The value of a number as written (thousands separators, U+2212, ·10⁻⁵)."""
    token = token.replace("−", "-").replace(",", "")
    digits = token.rstrip("⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
    power = token[len(digits) :].translate(SUPERSCRIPT)
    if not power:
        return float(token)
    if digits.endswith("·10"):  # 3.8·10⁻⁵
        return float(digits[: -len("·10")]) * 10.0 ** int(power)
    return float(digits) ** int(power)  # 10⁻⁴


#: What follows a number: its unit (or a percent sign), if any.
UNIT = re.compile(r"[ \t]*([%°]|[^\W\d_][\w·/]*)?")


def _blank(match: re.Match) -> str:
    """A struck-out span, as long as it was (positions keep their line) and without digits."""
    return re.sub(r"\S", " ", match.group())


def _numbers(text: str) -> list[tuple[int, str, str]]:
    """The numbers of a text that are quantities: (position, number, the unit that follows)."""
    for pattern in (*SKIPPED, *NOT_QUANTITIES):
        text = pattern.sub(_blank, text)
    out = []
    for match in NUMBER.finditer(text):
        start, end = match.span()
        before = text[start - 1] if start else " "
        if before.isalnum() or before in "_." or unicodedata.category(before).startswith("M"):
            continue  # part of a name: RK4, ẑ2, fig4, α0
        after = text[end] if end < len(text) else " "
        unit = UNIT.match(text, end).group(1) or ""
        if after.isalnum() or after == "_":
            if unit not in UNITS:
                continue  # part of a name: 2nd, 3D
        out.append((start, match.group(), unit))
    return out


#: The units a number may be written glued to (10s, 5ms); any other glued letters make a name.
UNITS = ("ms", "s", "Hz", "kHz", "m", "kg", "MB", "GiB", "J", "min", "h")


def _candidates(token: str, unit: str) -> list[float]:
    """The values a number may stand for: itself; a percentage as a fraction; ms as s."""
    value = abs(_value(token))
    out = [value]
    if unit == "%":
        out.append(value / 100)
    elif unit == "ms":
        out.append(value / 1000)
    return out


def _collect(value: Any, out: set[float], skip: tuple[str, ...] = ()) -> None:
    """Every number of a JSON or TOML value (numbers inside its strings too), into ``out``."""
    if isinstance(value, bool):
        return
    if isinstance(value, int | float):
        out.add(abs(float(value)))
    elif isinstance(value, str):
        out.update(abs(_value(t)) for _, t, _ in _numbers(value))
    elif isinstance(value, dict):
        for k, v in value.items():
            if k not in skip:
                _collect(v, out, skip)
    elif isinstance(value, list | tuple):
        for v in value:
            _collect(v, out, skip)


def _result_numbers(gallery: Path = ROOT / "viz") -> dict[str, set[float]]:
    """The numbers of each committed result of the gallery, by file name (not the manifest)."""
    out: dict[str, set[float]] = {}
    for path in sorted(gallery.iterdir()):
        numbers: set[float] = set()
        if path.suffix == ".md":
            numbers.update(abs(_value(t)) for _, t, _ in _numbers(path.read_text(encoding="utf-8")))
        elif path.suffix == ".json" and path.name != readme.MANIFEST:  # not hashes and commands
            _collect(json.loads(path.read_text(encoding="utf-8")), numbers, skip=("provenance",))
        else:
            continue
        out[path.name] = numbers
    return out


def _config_numbers() -> set[float]:
    """The values of the shipped configurations (not their comments)."""
    import tomllib

    out: set[float] = set()
    for folder in (ROOT / "src" / "exopin" / "configs", ROOT / "configs"):
        for path in sorted(folder.glob("*.toml")):
            _collect(tomllib.loads(path.read_text(encoding="utf-8")), out)
    return out


def _prose(text: str) -> str:
    """``text`` with its generated blocks and fenced code blanked (every position stays)."""
    inside = {i for b in readme.parse_blocks(text) for i in range(b.begin, b.end + 1)}
    lines, fenced = text.split("\n"), False
    for i, line in enumerate(lines):
        fence = line.lstrip().startswith("```")
        if fence or fenced or i in inside:
            lines[i] = " " * len(line)
        if fence:
            fenced = not fenced
    return "\n".join(lines)


def _strike(text: str, phrase: str) -> str:
    """``text`` with ``phrase`` blanked wherever it occurs, across line breaks too."""
    words = [re.escape(w) for w in phrase.split()]
    return re.sub(r"\s+".join(words), _blank, text)


#: A section of a document: from one ``## `` heading to the next.
SECTION = re.compile(r"^## ", re.MULTILINE)
#: A gallery file named in a document (a generated block, a link, inline code), from any folder.
GALLERY_NAME = re.compile(r"\bviz/([\w.-]+\.(?:md|json))")
#: The documents whose prose may carry no typed measurement: the README, the home page, Getting
#: started and every results page (docs/mutation.md is written by tools/mutation.py). The pages of
#: docs/method/ and docs/guides/ are not checked: they carry equations, inputs and commands, and no
#: measured result (they link to the results pages for those; read before excluding them).
CHECKED_DOCUMENTS = ("README.md", "docs/index.md", "docs/getting-started.md", "docs/results/*.md")


def _checked_documents() -> list[Path]:
    out: list[Path] = []
    for pattern in CHECKED_DOCUMENTS:
        found = sorted(ROOT.glob(pattern))
        assert found, f"{pattern} matches no file; update CHECKED_DOCUMENTS"
        out += found
    return out


def typed_numbers(
    text: str,
    results: Mapping[str, set[float]],
    config: set[float],
    inputs: Sequence[str],
    name: str = "README.md",
) -> list[str]:
    """The numbers of the prose of ``text`` that nothing allowed holds, as ``NAME:LINE: NUMBER
    UNIT``.

    Allowed: a value of the shipped configuration (``config``), a number in an ``inputs`` phrase,
    and a number of a committed result (``results``, by file name) that the same section
    (``## `` heading) names, by a generated block or a mention of ``viz/FILE``: a number of a
    section cites the tables it shows or points at, not any number of the gallery.
    """
    prose = _prose(text)
    for phrase in inputs:
        prose = _strike(prose, phrase)
    starts = [0, *(m.start() for m in SECTION.finditer(text)), len(text)]
    out = []
    for begin, end in zip(starts, starts[1:], strict=False):
        named = set(GALLERY_NAME.findall(text, begin, end))
        known = config.union(*(results.get(name, set()) for name in named))
        for position, token, unit in _numbers(prose[begin:end]):
            values = _candidates(token, unit)
            if not any(math.isclose(v, k, rel_tol=1e-9) for v in values for k in known):
                line = prose.count("\n", 0, begin + position) + 1
                out.append(f"{name}:{line}: {token} {unit}".rstrip())
    return out


def test_every_input_the_documents_cite_equals_its_source():
    """Each allowed input phrase is in the prose of a checked document and equals the code or file
    it comes from."""
    prose = "\n".join(_prose(p.read_text(encoding="utf-8")) for p in _checked_documents())
    for phrase, (source, equal) in _inputs().items():
        assert _strike(prose, phrase) != prose, (
            f"the input {phrase!r} ({source}) is in no checked document; drop it from _inputs"
        )
        assert equal, f"the documents' {phrase!r} differs from {source}"


def test_the_prose_of_the_readme_and_the_docs_carries_no_typed_measurement():
    """Every number of the prose of the README and of the checked docs pages is in a committed
    result its section shows or names, a shipped configuration, or a checked input: a measured
    number is shown by a generated block, never typed."""
    results, config, inputs = _result_numbers(), _config_numbers(), list(_inputs())
    found = []
    for path in _checked_documents():
        name = path.relative_to(ROOT).as_posix()
        found += typed_numbers(path.read_text(encoding="utf-8"), results, config, inputs, name)
    assert found == [], (
        "numbers typed into the prose that no committed result of their section holds (show them "
        "through a generated block of viz/, or drop them): " + "; ".join(found)
    )


def test_a_typed_timing_in_the_prose_is_found():
    """The check can fail: a measurement typed into the prose, outside any block, is reported;
    the same number inside fenced code is not prose, and a number of a table is allowed only in
    the section that shows or names the table."""
    text = (ROOT / "docs" / "results" / "performance.md").read_text(encoding="utf-8")
    results, config, inputs = _result_numbers(), _config_numbers(), list(_inputs())
    assert typed_numbers(text, results, config, inputs) == []
    line = "A 10 s run takes 0.123 s on this machine."
    typed = text.replace("# Performance\n", f"# Performance\n\n{line}\n", 1)
    assert typed_numbers(typed, results, config, inputs, "p.md") == [
        f"p.md:{typed.splitlines().index(line) + 1}: 0.123 s"
    ]
    fenced = text.replace("# Performance\n", "# Performance\n\n```\n0.123 s\n```\n", 1)
    assert typed_numbers(fenced, results, config, inputs) == []
    table = {"t.md": {1696.0, 0.65, 0.9, 0.41, 3.8e-5}}
    assert typed_numbers("see viz/t.md: 1,696 s and 7.6 min\n", table, set(), []) == [
        "README.md:1: 7.6 min"
    ]
    assert typed_numbers("## A\n\nviz/t.md\n\n## B\n\n1,696 s\n", table, set(), []) == [
        "README.md:7: 1,696 s"  # the table is named in another section
    ]
    # a docs page names the gallery from its own folder
    assert typed_numbers("<!-- generated: ../../viz/t.md -->\n<!-- end generated -->\n1,696 s\n",
                         table, set(), []) == []  # fmt: skip
    prose = "viz/t.md: −0.65 [−0.90, +0.41], 20 % of 3.8·10⁻⁵, but not 1.5·10⁻¹⁶\n"
    assert typed_numbers(prose, table, {0.2, 0.0}, []) == ["README.md:1: 1.5·10⁻¹⁶"]


def test_provenance_records_the_installed_command_as_exopin_verb():
    assert readme.provenance(["/venv/bin/exopin", "design", "--gallery", "viz"])["command"] == (
        "exopin design --gallery viz"
    )
    script = str(ROOT / "scripts" / "design_impedance.py")
    assert readme.provenance([script, "--gallery", "viz"])["command"] == (
        "python scripts/design_impedance.py --gallery viz"
    )
