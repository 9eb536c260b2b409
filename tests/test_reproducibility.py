"""`exopin reproduce --kernel-spread`: how far the reproduction moves with the BLAS kernels.

The committed tables are checked bit for bit only where the numerical environment is theirs
(tests/test_readme.py); elsewhere within a tolerance that this command measures. Its own
machinery must then be exact where nothing changes: the reproduction again under the kernel
OpenBLAS picks anyway differs in no number.
"""

from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path

import pytest

from exopin.reports import readme
from exopin.reports.environment import numerical_environment
from exopin.studies.reproducibility import SPREAD_FILE, spread_markdown

ROOT = Path(__file__).resolve().parents[1]


def _row(kernel, numbers, largest, worst=(), text=()):
    return {
        "kernel": kernel,
        "blas": f"openblas 0.3.30 {kernel}; openblas 0.3.31 {kernel}",
        "text_differences": list(text),
        "numbers_differing": numbers,
        "largest_relative_difference": largest,
        "worst": list(worst),
    }


def test_the_spread_table_shows_each_kernel_and_the_tolerance():
    rows = [
        _row("Sandybridge", 109, 0.0307, ["paper_metrics.json:485: 132.7 -> 137.0 (3.07%)"]),
        _row("Haswell", 0, 0.0),
    ]
    text = spread_markdown(rows, "openblas 0.3.30 Haswell", "exopin reproduce --kernel-spread x")
    assert "Measured by `exopin reproduce --kernel-spread x` on this machine" in text
    assert "(OpenBLAS's own choice: Haswell)" in text
    assert "| Sandybridge | 109 | 3.1% | `paper_metrics.json:485: 132.7 -> 137.0` |" in text
    assert "| Haswell | 0 | 0.0% | `none` |" in text
    assert "Lines whose text differs (a verdict, a name): 0." in text
    assert f"allows {readme.REPRODUCTION_RTOL:.0%}" in text


def _reproduce(*args, cwd):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"), *map(str, args)],
        capture_output=True, text=True, timeout=600, cwd=cwd,
    )  # fmt: skip


def test_the_reproduction_under_the_default_kernel_differs_in_no_number(tmp_path):
    blas = numerical_environment()["blas"]
    if "openblas" not in blas or platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip(f"not OpenBLAS on x86-64 here ({blas})")
    kernel = blas.split(";")[0].split()[-1]  # the kernel OpenBLAS picks on this processor
    short = ("--duration", 1.5)
    made = _reproduce("--out", tmp_path / "out", "--gallery", tmp_path / "viz", "--no-plots",
                      *short, cwd=tmp_path)  # fmt: skip
    assert made.returncode == 0, made.stderr[-2000:]
    spread = _reproduce("--kernel-spread", kernel, "--gallery", tmp_path / "viz", *short,
                        cwd=tmp_path)  # fmt: skip
    assert spread.returncode == 0, spread.stderr[-2000:]
    assert f"{kernel} (" in spread.stdout and "0 numbers differ" in spread.stdout
    table = (tmp_path / "viz" / SPREAD_FILE).read_text(encoding="utf-8")
    assert f"| {kernel} | 0 | 0.0% | `none` |" in table
    entry = readme.read_manifest(tmp_path / "viz")["files"][SPREAD_FILE]
    assert "--kernel-spread" in entry["provenance"]["command"]
    assert entry["provenance"]["environment"] == numerical_environment()


def test_the_spread_needs_the_files_it_compares_with(tmp_path):
    out = _reproduce("--kernel-spread", "Sandybridge", cwd=tmp_path)
    assert out.returncode == 2 and "give --gallery" in out.stderr
    assert "Traceback" not in out.stderr
    out = _reproduce("--kernel-spread", "Sandybridge", "--gallery", tmp_path, cwd=tmp_path)
    assert out.returncode == 2 and "has no paper_natural.md" in out.stderr
    assert not (tmp_path / SPREAD_FILE).exists()
