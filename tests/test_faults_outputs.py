"""Fault injection, files that are whole or absent (issue 19).

- A damaged impedance file (truncated, empty, random bytes, not a zip, a corrupt member, NaN or
  a string inside, wrong shapes) is refused with one ``error:`` line naming it, by every script
  that reads one.
- A damaged entry of the default-design cache is designed again with one ``warning:`` line and
  replaced (checksummed), never an error.
- Every unwritable output path of every script (a file where a folder is wanted, a folder where
  a file is wanted, a path under a file, a read-only folder, a device) is refused before any work.
- An output directory is written as one unit: a failure or a kill while writing leaves the
  previous set intact; a kill while the set is being swapped in leaves it marked incomplete.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from faults import ROOT, assert_refused, run_script, snapshot

from exopin.cli.common import check_output_dir, check_output_file
from exopin.errors import ImpedanceError, OutputError
from exopin.impedance import ImpedanceTargets, design_impedance, load_design
from exopin.impedance.default import default_design
from exopin.impedance.result import CHECKSUM_KEY, ImpedanceDesign, payload_digest

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")  # the shipped leg's
TINY = ("--duration", "0.3", "--no-plots")
#: A refusal of a bad output path comes before any work: well under the time of any run.
FAST_S = 20.0


@pytest.fixture(scope="module")
def good_npz(tmp_path_factory) -> Path:
    """A certified design of the shipped leg's joints, saved as a file."""
    design = design_impedance(ImpedanceTargets.default(JOINTS), 1.1, grid=100)
    return design.save(tmp_path_factory.mktemp("impedance") / "good.npz")


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _damaged(good: Path, kind: str, where: Path) -> Path:
    """A damaged copy of ``good``: one of :data:`DAMAGE`."""
    raw = good.read_bytes()
    out = where / f"{kind}.npz"
    if kind == "truncated":
        out.write_bytes(raw[: len(raw) // 2])
    elif kind == "empty":
        out.write_bytes(b"")
    elif kind == "random":
        out.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "text":
        out.write_text("period,alpha\n1.1,2.0\n")
    elif kind == "flipped":  # a corrupt zip member: its CRC fails
        data = bytearray(raw)
        data[len(data) // 2] ^= 0xFF
        out.write_bytes(bytes(data))
    else:
        arrays = _arrays(good)
        if kind == "nan-coefficient":
            arrays["coef_Kd"] = arrays["coef_Kd"].copy()
            arrays["coef_Kd"][3, 1, 1] = np.nan
        elif kind == "nan-sample":  # the samples are not what the controller uses, still damage
            arrays["Md"] = arrays["Md"].copy()
            arrays["Md"][7, 0, 0] = np.nan
        elif kind == "inf-period":
            arrays["period"] = np.array(np.inf)
        elif kind == "string-alpha":
            arrays["alpha"] = np.array("fast")
        elif kind == "wrong-shape":
            arrays["coef_Cd"] = arrays["coef_Cd"][:, :2, :]
        elif kind == "huge-grid":  # would allocate 10^10 phases if trusted
            arrays["grid"] = np.array(10**9)
        else:
            raise AssertionError(kind)
        np.savez(out, **arrays)
    return out


DAMAGE = (
    "truncated", "empty", "random", "text", "flipped", "nan-coefficient", "nan-sample",
    "inf-period", "string-alpha", "wrong-shape", "huge-grid",
)  # fmt: skip


@pytest.mark.parametrize("kind", DAMAGE)
def test_a_damaged_impedance_file_is_refused_with_one_line_naming_it(good_npz, tmp_path, kind):
    bad = _damaged(good_npz, kind, tmp_path)
    with pytest.raises(ImpedanceError) as caught:
        load_design(bad, joint_names=JOINTS)
    message = str(caught.value)
    assert repr(str(bad)) in message and "\n" not in message, message
    assert load_design(good_npz, joint_names=JOINTS).certified  # the intact file still loads


@pytest.mark.parametrize("kind", ["truncated", "empty", "random", "nan-coefficient", "flipped"])
def test_simulate_refuses_a_damaged_impedance_file(good_npz, tmp_path, kind):
    bad = _damaged(good_npz, kind, tmp_path)
    out = tmp_path / "out"
    result = run_script(
        "simulate.py", "--controller", "imp-ctc", *TINY, "--impedance", bad, "--out", out,
        cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, bad.name, untouched={out: {}})
    assert not out.exists()


@pytest.mark.parametrize("kind", ["truncated", "string-alpha"])
def test_robustness_refuses_a_damaged_impedance_file(good_npz, tmp_path, kind):
    bad = _damaged(good_npz, kind, tmp_path)
    out = tmp_path / "study"
    result = run_script(
        "robustness.py", "--controller", "imp-ctc", "--samples", "1", "--duration", "0.3",
        "--trajectory", "natural", "--no-plots", "--workers", "1", "--impedance", bad,
        "--out", out, cwd=tmp_path,
    )  # fmt: skip
    assert_refused(result, bad.name)
    assert not (out / "summary.json").exists()


def test_a_checksum_mismatch_is_refused_even_when_the_file_is_consistent(good_npz, tmp_path):
    arrays = _arrays(good_npz)
    assert arrays[CHECKSUM_KEY] == payload_digest(arrays)  # written by save
    arrays["objective"] = arrays["objective"] + 1.0  # nothing but the checksum sees this
    np.savez(tmp_path / "edited.npz", **arrays)
    with pytest.raises(ImpedanceError, match="checksum"):
        ImpedanceDesign.load(tmp_path / "edited.npz")
    del arrays[CHECKSUM_KEY]  # a file without one (written before it existed) is accepted...
    np.savez(tmp_path / "legacy.npz", **arrays)
    assert ImpedanceDesign.load(tmp_path / "legacy.npz").certified
    with pytest.raises(ImpedanceError, match="no sha256 checksum"):  # ...unless it is required
        ImpedanceDesign.load(tmp_path / "legacy.npz", require_checksum=True)


def _damage_cache_entry(entry: Path, kind: str) -> None:
    if kind == "truncated":
        entry.write_bytes(entry.read_bytes()[:1000])
    elif kind == "random":
        entry.write_bytes(np.random.default_rng(1).bytes(2000))
    elif kind == "empty":
        entry.write_bytes(b"")
    elif kind in ("checksum", "no-checksum"):
        arrays = _arrays(entry)
        if kind == "checksum":
            arrays["design_factor"] = np.array(3.0)
        else:
            del arrays[CHECKSUM_KEY]
        with open(entry, "wb") as handle:
            np.savez(handle, **arrays)
    elif kind == "folder":
        entry.unlink()
        entry.mkdir()
    else:
        raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["truncated", "random", "empty", "checksum", "no-checksum"])
def test_a_damaged_cache_entry_is_designed_again_with_a_warning(tmp_path, monkeypatch, kind):
    monkeypatch.setenv("EXOPIN_CACHE_DIR", str(tmp_path))
    first = default_design(JOINTS, 1.1)
    (entry,) = tmp_path.glob("impedance-default-*.npz")
    _damage_cache_entry(entry, kind)
    with pytest.warns(UserWarning, match="cached default impedance is damaged") as caught:
        again = default_design(JOINTS, 1.1)
    assert len(caught) == 1
    assert str(entry) in str(caught[0].message)
    assert again.certified
    np.testing.assert_array_equal(again.profile.K_d.coefficients, first.profile.K_d.coefficients)
    repaired = _arrays(entry)  # replaced by a whole entry with a valid checksum
    assert repaired[CHECKSUM_KEY] == payload_digest(repaired)
    assert load_design(entry, 1.1, JOINTS, require_checksum=True).certified


def test_a_damaged_cache_entry_costs_a_script_one_warning_line_not_an_error(tmp_path):
    env = {**os.environ, "EXOPIN_CACHE_DIR": str(tmp_path / "cache")}
    args = ("--controller", "imp-ctc", *TINY, "--workers", "1")
    clean = run_script("simulate.py", *args, "--out", tmp_path / "a", cwd=tmp_path, env=env)
    assert clean.returncode == 0, clean.stderr[-2000:]
    assert "warning: the cached" not in clean.stderr
    (entry,) = (tmp_path / "cache").glob("impedance-default-*.npz")
    for kind in ("truncated", "folder"):
        _damage_cache_entry(entry, kind)
        out = tmp_path / f"b-{kind}"
        result = run_script("simulate.py", *args, "--out", out, cwd=tmp_path, env=env)
        assert result.returncode == 0, result.stderr[-2000:]
        warned = [ln for ln in result.stderr.splitlines() if ln.startswith("warning: the cached")]
        assert len(warned) == 1 and "Traceback" not in result.stderr, result.stderr[-2000:]
        metrics = json.loads((out / "metrics.json").read_text())["controllers"]["imp-ctc"]
        before = json.loads((tmp_path / "a" / "metrics.json").read_text())["controllers"]
        del metrics["wall_time_s"], before["imp-ctc"]["wall_time_s"]
        assert metrics == before["imp-ctc"]  # the same design again
        if kind == "folder":  # not ours to delete: designed every time, still no error
            assert entry.is_dir()
    entry.rmdir()
    run_script("simulate.py", *args, "--out", tmp_path / "c", cwd=tmp_path, env=env)
    again = run_script("simulate.py", *args, "--out", tmp_path / "d", cwd=tmp_path, env=env)
    assert again.returncode == 0 and "warning: the cached" not in again.stderr  # repaired


# ---- unwritable output paths: refused before any work -------------------------------------------


@pytest.fixture
def read_only(tmp_path):
    """A folder that cannot be written, even by root (immutable); skipped where impossible."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    (folder / "old.txt").write_text("old\n")
    if os.geteuid() == 0:
        made = subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
        if made.returncode != 0:
            pytest.skip("root, and chattr +i is not available: nothing is read-only")
    else:
        folder.chmod(0o555)
    yield folder
    if os.geteuid() == 0:
        subprocess.run(["chattr", "-i", str(folder)], capture_output=True)
    folder.chmod(0o755)


def _paths(tmp_path: Path, read_only: Path) -> dict[str, Path]:
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder\n")
    a_dir = tmp_path / "a-dir"
    a_dir.mkdir(exist_ok=True)
    fifo = tmp_path / "a-fifo"  # not a regular file (as /dev/null: never replace a device)
    if not fifo.exists():
        os.mkfifo(fifo)
    return {
        "file-as-dir": a_file,
        "under-a-file": a_file / "sub" / "x",
        "read-only": read_only,
        "under-read-only": read_only / "new",
        "dir-as-file": a_dir,
        "device": fifo,
    }


#: (script, its other options, the option naming an output, what it must be, cases).
OUTPUT_CASES = [
    ("simulate.py", ["--controller", "ctc", *TINY], "--out", "dir",
     ["file-as-dir", "under-a-file", "read-only", "under-read-only"]),
    ("simulate.py", ["--controller", "ctc", *TINY, "--out", "{tmp}/o"], "--record", "html",
     ["under-a-file", "read-only", "dir-as-file"]),
    ("reproduce_paper.py", ["--duration", "0.3", "--no-plots"], "--out", "dir",
     ["file-as-dir", "under-a-file", "read-only"]),
    ("design_impedance.py", ["--grid", "20"], "--out", "npz",
     ["dir-as-file", "under-a-file", "read-only", "device"]),
    ("design_impedance.py", ["--grid", "20", "--out", "{tmp}/d.npz"], "--plot", "png",
     ["dir-as-file", "read-only"]),
    ("robustness.py", ["--samples", "1", "--duration", "0.3", "--no-plots"], "--out", "dir",
     ["file-as-dir", "under-a-file", "read-only"]),
    ("tune.py", ["--controller", "ctc", "--trials", "1", "--train-samples", "1",
                 "--test-samples", "1"], "--out", "toml",
     ["dir-as-file", "under-a-file", "read-only"]),
    ("tune.py", ["--controller", "ctc", "--trials", "1", "--out", "{tmp}/t.toml"], "--report",
     "json", ["dir-as-file", "under-a-file"]),
    ("safety_report.py", ["--duration", "0.3", "--sections", "1"], "--json", "json",
     ["dir-as-file", "under-a-file", "read-only", "device"]),
    ("benchmark.py", ["--duration", "0.3", "--skip-paper"], "--json", "json",
     ["dir-as-file", "under-a-file", "read-only"]),
    ("make_gallery.py", [], "--out", "dir", ["file-as-dir", "under-a-file", "read-only"]),
    ("make_gallery.py", ["--out", "{tmp}/g"], "--results", "dir", ["file-as-dir", "read-only"]),
    ("robot_family.py", ["--duration", "0.3"], "--out", "dir", ["file-as-dir", "read-only"]),
    ("inspect_robot.py", [], "--write-config", "toml", ["dir-as-file", "under-a-file",
                                                        "read-only"]),
]  # fmt: skip


def _cases():
    for script, other, option, kind, cases in OUTPUT_CASES:
        for case in cases:
            yield pytest.param(script, other, option, kind, case, id=f"{script}{option}-{case}")


@pytest.mark.parametrize(("script", "other", "option", "kind", "case"), list(_cases()))
def test_an_unwritable_output_is_refused_before_any_work(
    tmp_path, read_only, script, other, option, kind, case
):
    path = _paths(tmp_path, read_only)[case]
    if kind != "dir" and case in ("read-only", "under-read-only"):
        path = path / f"out.{kind}"  # a file in a folder that cannot be written
    before = snapshot(tmp_path)
    other = [str(a).replace("{tmp}", str(tmp_path)) for a in other]
    start = time.perf_counter()
    result = run_script(script, *other, option, path, cwd=tmp_path, timeout=120)
    elapsed = time.perf_counter() - start
    assert_refused(result, option, untouched={tmp_path: before})
    assert result.stdout == "", result.stdout[-1000:]  # nothing ran: nothing was printed
    assert elapsed < FAST_S, elapsed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-dir", "a-fifo", "a-file", "read-only"]
    assert (tmp_path / "a-fifo").is_fifo()


def test_the_checks_themselves(tmp_path, read_only):
    paths = _paths(tmp_path, read_only)
    for case in ("file-as-dir", "under-a-file", "read-only", "under-read-only"):
        with pytest.raises(OutputError):
            check_output_dir(paths[case], create=False)
    for case in ("dir-as-file", "under-a-file", "device"):
        with pytest.raises(OutputError):
            check_output_file(paths[case])
    with pytest.raises(OutputError):
        check_output_file(read_only / "x.json")
    with pytest.raises(OutputError):
        check_output_file("")
    # writable ones pass and write nothing: not even the folders they will need
    assert check_output_dir(tmp_path / "new" / "deeper", create=False) == tmp_path / "new/deeper"
    assert check_output_file(tmp_path / "new" / "x.json") == tmp_path / "new" / "x.json"
    assert not (tmp_path / "new").exists()
    (tmp_path / "exists.json").write_text("{}")
    check_output_file(tmp_path / "exists.json")
    assert (tmp_path / "exists.json").read_text() == "{}"


# ---- an output directory written as one unit -----------------------------------------------------


@pytest.fixture(scope="module")
def comparisons():
    """Two small comparisons: the previous set (ctc, asmc) and a new one (ctc only)."""
    from exopin.io.config import load_config
    from exopin.simulation.comparison import run_comparison

    config = load_config(None, {"scenario.duration": 0.3})
    return run_comparison(config, ["ctc", "asmc"], workers=1), run_comparison(
        config, ["ctc"], workers=1
    )


def test_a_failure_while_writing_leaves_the_previous_set_intact(tmp_path, monkeypatch, comparisons):
    from exopin.simulation import comparison as experiment
    from exopin.simulation.log import RunLog

    previous, new = comparisons
    out = tmp_path / "out"
    experiment.write_outputs(previous, out, plots=True)
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    assert {"ctc.npz", "asmc.npz", "metrics.json", "table.md", "notes.txt"} <= set(before)

    real = RunLog.save

    def failing(self, path):  # the disk fills up while the log is written
        real(self, path)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(RunLog, "save", failing)
    with pytest.raises(OSError, match="No space"):
        experiment.write_outputs(new, out, plots=False)
    monkeypatch.setattr(RunLog, "save", real)
    monkeypatch.setattr(experiment, "stop_notes", lambda *a, **k: 1 / 0)  # the table fails
    with pytest.raises(ZeroDivisionError):
        experiment.write_outputs(new, out, plots=False)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging folder left


def test_a_new_set_replaces_the_previous_one_and_nothing_else(tmp_path, comparisons):
    from exopin.simulation.comparison import INCOMPLETE_MARKER, write_outputs

    previous, new = comparisons
    out = tmp_path / "out"
    written = write_outputs(previous, out, plots=True)
    assert any(p.name.startswith("fig") for p in written)
    (out / "notes.txt").write_text("mine\n")
    (out / "study").mkdir()
    (out / "study" / "runs.jsonl").write_text("{}\n")
    written = write_outputs(new, out, plots=False)
    names = sorted(p.name for p in out.iterdir())
    # the old asmc log and the old figures are gone (they would mix with the new metrics)
    assert names == ["ctc.npz", "metrics.json", "notes.txt", "study", "table.md"]
    assert sorted(p.name for p in written) == ["ctc.npz", "metrics.json", "table.md"]
    assert json.loads((out / "metrics.json").read_text())["controllers"].keys() == {"ctc"}
    assert (out / "study" / "runs.jsonl").read_text() == "{}\n"
    assert not (out / INCOMPLETE_MARKER).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_sets_written_together_are_the_sets_written_one_by_one(tmp_path, comparisons):
    from concurrent.futures import ProcessPoolExecutor

    from exopin.simulation.comparison import write_output_sets, write_outputs

    previous, new = comparisons
    alone = [
        write_outputs(c, tmp_path / "alone" / k, plots=True)
        for k, c in (("a", previous), ("b", new))
    ]
    with ProcessPoolExecutor(max_workers=2) as pool:
        sets = [(previous, tmp_path / "together" / "a"), (new, tmp_path / "together" / "b")]
        together = write_output_sets(sets, plots=True, pool=pool)
    for one, both in zip(alone, together, strict=True):
        assert [p.name for p in one] == [p.name for p in both]
        assert any(p.name.startswith("fig") for p in both)
        for a, b in zip(one, both, strict=True):  # the same bytes: logs, tables and figures
            assert a.read_bytes() == b.read_bytes(), b
    for folder in ("alone", "together"):
        assert sorted(p.name for p in (tmp_path / folder).iterdir()) == ["a", "b"]


def test_a_failure_in_the_second_set_leaves_it_untouched_and_no_staging_folder(
    tmp_path, monkeypatch, comparisons
):
    from exopin.simulation import comparison as experiment

    previous, new = comparisons
    first, second = tmp_path / "first", tmp_path / "second"
    experiment.write_outputs(new, second, plots=False)
    before = snapshot(second)
    real, calls = experiment._stage_outputs, []

    def failing(*args):  # the second set's tables fail after the first set is staged
        calls.append(args)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*args)

    monkeypatch.setattr(experiment, "_stage_outputs", failing)
    with pytest.raises(OSError, match="No space"):
        experiment.write_output_sets([(previous, first), (previous, second)], plots=False)
    assert len(calls) == 2
    assert not first.exists()  # staged, never committed: nothing of it appears
    assert snapshot(second) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["second"]  # no staging folder left


KILLER = """
import os, signal, sys
from exopin.simulation import comparison as experiment
from exopin.io.config import load_config
from exopin.simulation.comparison import run_comparison, write_outputs
from exopin.simulation.log import RunLog

phase, out = sys.argv[1], sys.argv[2]
config = load_config(None, {"scenario.duration": 0.3})
comparison = run_comparison(config, ["ctc"], workers=1)
comparison.scenario["seed_note"] = "new"
if phase == "staging":  # killed while the logs are compressed
    RunLog.save = lambda self, path: os.kill(os.getpid(), signal.SIGKILL)
else:  # killed between two renames of the swap
    real_commit, real_replace = experiment._commit, os.replace
    state = {"commit": False, "renames": 0}

    def commit(*args):
        state["commit"] = True
        return real_commit(*args)

    def replace(src, dst):
        if state["commit"] and not str(dst).endswith(experiment.INCOMPLETE_MARKER):
            state["renames"] += 1
            if state["renames"] == 2:
                os.kill(os.getpid(), signal.SIGKILL)
        return real_replace(src, dst)

    experiment._commit, os.replace = commit, replace
write_outputs(comparison, out, plots=False)
"""


@pytest.mark.parametrize("phase", ["staging", "swap"])
def test_a_kill_midway_leaves_the_previous_set_or_a_marked_one(tmp_path, comparisons, phase):
    from exopin.errors import OutputError
    from exopin.simulation.comparison import INCOMPLETE_MARKER, check_complete, write_outputs

    previous, _ = comparisons
    out = tmp_path / "out"
    write_outputs(previous, out, plots=False)
    before = snapshot(out)
    script = tmp_path / "killer.py"
    script.write_text(textwrap.dedent(KILLER))
    result = subprocess.run(
        [sys.executable, str(script), phase, str(out)], capture_output=True, text=True,
        timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert result.returncode == -signal.SIGKILL, result.stderr[-2000:]
    if phase == "staging":
        assert snapshot(out) == before  # the previous set, whole
        check_complete(out)
        assert any(".incoming-" in p.name for p in tmp_path.iterdir())  # the dead one's stage
    else:
        assert (out / INCOMPLETE_MARKER).exists()  # a mix, but marked so
        assert snapshot(out) != before
        with pytest.raises(OutputError, match="incomplete"):
            check_complete(out)
        gallery = run_script("make_gallery.py", "--from", out, "--out", tmp_path / "g", cwd=ROOT)
        assert_refused(gallery, "incomplete", untouched={tmp_path / "g": {}})
    write_outputs(previous, out, plots=False)  # the next write makes it whole again
    assert not (out / INCOMPLETE_MARKER).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killer.py", "out"]  # stage cleaned
    assert json.loads((out / "metrics.json").read_text())["controllers"].keys() == {"ctc", "asmc"}


def test_a_simulate_run_killed_while_writing_leaves_the_previous_set(tmp_path):
    """SIGKILL a real simulate.py while it writes: the previous set is intact (or marked)."""
    out = tmp_path / "out"
    args = ["--controller", "ctc", "--duration", "0.3", "--workers", "1", "--out", out]
    first = run_script("simulate.py", *args, "--no-plots", cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    before = snapshot(out)
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), *map(str, args)],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    staging = tmp_path  # the stage appears beside out: kill as soon as it does
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if any(".incoming-" in p.name for p in staging.iterdir()):
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    from exopin.simulation.comparison import INCOMPLETE_MARKER

    assert proc.returncode == -signal.SIGKILL  # killed while writing (the figures take seconds)
    assert (out / INCOMPLETE_MARKER).exists() or snapshot(out) == before
