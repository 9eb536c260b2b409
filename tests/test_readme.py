"""The README's generated blocks (exopin.readme, scripts/sync_readme.py) and stale results."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from exopin import readme
from exopin.readme import ReadmeError

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "sync_readme.py"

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
    from exopin.study.study import source_digest

    origin = readme.provenance(["scripts/x.py", "--flag"])
    assert origin["source"] == source_digest()
    assert origin["command"] == "python scripts/x.py --flag"
    if (ROOT / ".git").exists():
        assert len(origin["commit"]) == 40
        assert isinstance(origin["uncommitted_changes"], bool)


def test_the_readme_blocks_of_the_repository_equal_their_files():
    """The committed README and viz/ agree (what CI checks, here without the reproduction)."""
    readme.check(ROOT / "README.md", readme.README_BLOCKS)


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
    """The deterministic reproduction (seed 1), regenerated now, writes exactly the compact files
    committed in viz/ (tables and metrics at 4 significant digits): numbers cannot drift from
    the code. Fails with the diff; regenerate with `python scripts/reproduce_paper.py --out
    results/paper --gallery viz && python scripts/sync_readme.py`."""
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"), "--out",
         str(tmp_path / "paper"), "--gallery", str(tmp_path / "gallery"), "--no-plots"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
        env={**__import__("os").environ, "TQDM_DISABLE": "1"},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    from exopin.paper import GALLERY_FILES

    diffs = readme.compare_outputs(tmp_path / "gallery", ROOT / "viz", GALLERY_FILES)
    assert diffs == [], "\n".join(diffs)
